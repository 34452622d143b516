//! The three stages of the pipeline, each: set up (from the config, through [`crate::si`]),
//! drive, check that it reached its goal (else checkpoint and fail), measure and write.

use super::checkpoint::{Shearing, CHECKPOINT};
use super::{Goal, Outcome, Pipeline};
use crate::output::write_atomic;
use crate::report::{self, PackInfo, SpecimenInfo, Summary};
use crate::si;
use anyhow::{anyhow, Result};
use arcdem_core::measure::{contact_fabric, coordination_number, orientation_fabric, WallStresses};
use arcdem_core::protocol::specimen;
use arcdem_core::protocol::{Biaxial, Consolidation, Pluviation, Pouring};
use arcdem_core::World;

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

impl Pipeline {
    pub(super) fn start_pluviation(&self) -> Result<(Pouring, World)> {
        let shapes = self.mix.shapes().map_err(|e| anyhow!("{e}"))?;
        let (pluviation, world) = Pluviation::start(
            si::pluviation(&self.cfg),
            &self.mix,
            shapes,
            &si::pack_law(&self.cfg),
            self.cfg.run.time_step_safety,
        )
        .map_err(|e| anyhow!("pack: {e}"))?;
        let pouring = Pouring {
            pluviation,
            density: self.mix.density,
        };
        Ok((pouring, world))
    }

    /// Pluviate to the end; saves pack.json and its pictures. None when stopped on request.
    pub(super) fn pluviate(
        &self,
        goal: Goal,
        mut world: World,
        mut pouring: Pouring,
    ) -> Result<Option<(World, PackInfo)>> {
        let law = si::pack_law(&self.cfg);
        if !self.drive(goal, &mut world, &mut pouring, &law)? {
            return Ok(None);
        }
        let pl = &pouring.pluviation;
        if !pl.settled {
            return Err(self.give_up(
                goal,
                &world,
                &pouring,
                &law,
                format!(
                    "the master pack did not settle within pack.max_time_s = {} s (KE = {:.2e} J/m, unbalanced-force ratio {:.2e}); continue with `arcdem resume DIR --set pack.max_time_s=…`",
                    self.cfg.pack.max_time_s,
                    world.kinetic_energy(),
                    world.unbalanced_force_ratio()
                ),
            ));
        }
        // a stiffened pack is saved with the law it ended with
        let law = pl.law_now().unwrap_or(law);
        let width = pl.params.container_width;
        let surface = specimen::free_surface(&world, width);
        let all: Vec<usize> = (0..world.particles.len()).collect();
        let fabric = orientation_fabric(&world, &all);
        let below: f64 = (0..world.particles.len())
            .filter(|&i| world.particles.pos[i].y <= surface)
            .map(|i| world.shapes[world.particles.shape[i] as usize].area())
            .sum();
        let info = PackInfo {
            particles: world.particles.len(),
            class_counts: self.mix.counts(world.particles.len()),
            container_width_mm: width * 1e3,
            free_surface_mm: surface * 1e3,
            void_ratio: width * surface / below - 1.0,
            coordination_number: coordination_number(&world),
            fabric_direction_deg: deg(fabric.direction),
            fabric_magnitude: fabric.magnitude,
            settled: pl.settled,
            simulated_time_s: world.time,
            time_step_s: world.params.dt,
            steps: world.step_index,
            geometry_failures: world.geometry_failures(),
            wall_time_s: self.elapsed(),
            seed: self.cfg.seed,
        };
        report::save_stage(&self.out, "pack", &world, &self.mix, &law, &info)?;
        report::pack_pictures(&self.out, &world, width, &info)?;
        Ok(Some((world, info)))
    }

    /// Tilt and trim the specimen out of the pack, with four servo walls at σ3.
    pub(super) fn start_consolidation(
        &self,
        pack: &World,
        pack_info: &PackInfo,
    ) -> Result<(World, Consolidation)> {
        let c = &self.cfg;
        let surface = specimen::FreeSurface::of(pack, si::mm(pack_info.container_width_mm));
        let trim = si::trim(c);
        let centre = specimen::place(&surface, si::mm(c.specimen.margin_mm), &trim)
            .map_err(|e| anyhow!("specimen: {e}"))?;
        let params = si::specimen_world(c, &self.mix, pack.params.dt)?;
        let mut world = specimen::tilt_and_trim(
            pack,
            centre,
            &trim,
            self.law.build().map_err(|e| anyhow!("{e}"))?,
            params,
        )
        .map_err(|e| anyhow!("specimen: {e}"))?;
        // the test's time step, from the test's (stiffer) law
        world.params.dt = c.run.time_step_safety * self.critical_dt(&self.law)?;
        let cons = Consolidation::start(si::consolidation(c), &mut world);
        Ok((world, cons))
    }

    /// Consolidate; saves specimen.json and its pictures. None when stopped on request.
    pub(super) fn consolidate(
        &self,
        goal: Goal,
        mut world: World,
        mut cons: Consolidation,
    ) -> Result<Option<(World, SpecimenInfo)>> {
        let law = self.law.clone();
        if !self.drive(goal, &mut world, &mut cons, &law)? {
            return Ok(None);
        }
        let q = cons.equilibrium(&world);
        if !cons.converged {
            return Err(self.give_up(
                goal,
                &world,
                &cons,
                &law,
                format!(
                    "consolidation did not reach equilibrium within specimen.max_time_s = {} s (void ratio {:.4}, worst wall {:.2} % off σ3, unbalanced-force ratio {:.2e}, mean speed {:.2e} mm/s); continue with `arcdem resume DIR --set specimen.max_time_s=…` or relax the criteria",
                    cons.params.max_time,
                    q.void_ratio,
                    100.0 * q.stress_error,
                    q.unbalanced_ratio,
                    q.mean_speed * 1e3
                ),
            ));
        }
        let c = &self.cfg;
        let target = cons.params.target_void_ratio;
        let all: Vec<usize> = (0..world.particles.len()).collect();
        let f = orientation_fabric(&world, &all);
        let cf = contact_fabric(&world);
        let ws = WallStresses::of(&world);
        let info = SpecimenInfo {
            particles: world.particles.len(),
            class_counts: (0..world.shapes.len())
                .map(|k| {
                    world
                        .particles
                        .shape
                        .iter()
                        .filter(|&&s| s as usize == k)
                        .count()
                })
                .collect(),
            tilt_angle_deg: c.specimen.tilt_angle_deg,
            confining_pressure_kpa: c.test.confining_pressure_kpa,
            width_mm: ws.width * 1e3,
            height_mm: ws.height * 1e3,
            void_ratio: q.void_ratio,
            target_void_ratio: target,
            void_ratio_within_tolerance: (q.void_ratio - target).abs()
                <= c.specimen.void_ratio_tolerance,
            void_ratio_note: report::void_ratio_note(
                q.void_ratio,
                target,
                c.specimen.void_ratio_tolerance,
                cons.compaction_void_ratio,
            ),
            compaction_void_ratio: cons.compaction_void_ratio,
            compaction_time_s: cons.compaction_time,
            coordination_number: coordination_number(&world),
            fabric_direction_deg: deg(f.direction),
            fabric_magnitude: f.magnitude,
            contact_fabric_anisotropy: cf.magnitude,
            contact_fabric_direction_deg: deg(cf.direction),
            wall_stress_kpa: ws.wall.map(|s| s * 1e-3),
            max_wall_stress_error: q.stress_error,
            unbalanced_force_ratio: q.unbalanced_ratio,
            mean_speed_mm_s: q.mean_speed * 1e3,
            converged: cons.converged,
            consolidation_time_s: world.time - cons.start_time,
            time_step_s: world.params.dt,
            geometry_failures: world.geometry_failures(),
            wall_time_s: self.elapsed(),
            seed: c.seed,
        };
        if !info.void_ratio_note.is_empty() {
            eprintln!("warning: {}", info.void_ratio_note);
        }
        report::save_stage(&self.out, "specimen", &world, &self.mix, &law, &info)?;
        report::specimen_pictures(&self.out, &world, &info)?;
        Ok(Some((world, info)))
    }

    /// Shear the specimen (a new shear, or the checkpoint's `resumed` one); writes
    /// history.csv (also when stopped), summary.json and the pictures.
    pub(super) fn shear(
        &self,
        goal: Goal,
        mut world: World,
        specimen: SpecimenInfo,
        resumed: Option<Biaxial>,
    ) -> Result<Outcome> {
        let biaxial = match resumed {
            Some(b) => b,
            None => {
                // the shear's time step from the config, whatever step the specimen came with
                // (a specimen.file kept its own before 2026-12-20, and run.time_step_safety was
                // ignored): β × the law's critical step, the specimen stage's expression, so
                // the same bits when β is the specimen's; a resumed shear keeps its checkpoint's
                world.params.dt =
                    self.cfg.shear_time_step_safety() * self.critical_dt(&self.law)?;
                Biaxial::start(si::biaxial(&self.cfg, &self.mix)?, &mut world)
                    .map_err(|e| anyhow!("shearing could not start: {e}"))?
            }
        };
        // the pictures not yet drawn (a resumed shear has passed some)
        let now = if biaxial.start_time > 0.0 || !biaxial.records.is_empty() {
            biaxial.axial_strain(&world)
        } else {
            0.0
        };
        let mut fields: Vec<f64> = self
            .cfg
            .localisation
            .strains
            .iter()
            .copied()
            .filter(|&e| e > now + 1e-12)
            .collect();
        fields.sort_by(f64::total_cmp);
        let mut shearing = Shearing {
            specimen,
            biaxial,
            out: self.out.clone(),
            fields,
            grid_cells: self.cfg.localisation.grid_cells,
        };
        let ok = self.drive(goal, &mut world, &mut shearing, &self.law)?;
        let (bx, spec) = (&shearing.biaxial, &shearing.specimen);
        let out = &self.out;
        report::write_history(&out.join("history.csv"), bx)?;
        report::write_masks(&out.join("masks.csv"), bx)?;
        if !ok {
            return Ok(Outcome::Stopped(world.step_index));
        }
        let summary = Summary::of(&self.cfg, spec, bx, &world, self.elapsed());
        // a mask left out or kept at its former vertices (rattling vertices: summary.json only)
        for w in &bx.mask_notes {
            eprintln!("warning: {w}");
        }
        write_atomic(&out.join("summary.json"), summary.to_json()?.as_bytes())?;
        report::shear_pictures(out, &world, bx, spec, &summary)?;
        let _ = std::fs::remove_file(out.join(CHECKPOINT));
        Ok(Outcome::Run(summary))
    }
}
