//! The pipeline behind `arcdem pack`, `arcdem specimen`, `arcdem run` and `arcdem resume`:
//! master pack → tilt and trim → consolidation → shearing → outputs, in a run folder.
//!
//! Each stage is a library [`arcdem_core::protocol::Stage`] driven in chunks of steps with a
//! progress bar ([`driver`]); every `run.checkpoint_interval_s` of wall time the stage state and
//! the world go to `checkpoint.json` (atomically), so `arcdem resume DIR` continues where the
//! run stopped and repeats an uninterrupted run bit for bit ([`checkpoint`] holds the format and
//! the resume policy). Finished stages leave `pack.json` and `specimen.json`, which later runs
//! can reuse (`pack.file`, `specimen.file`). Config units become SI in [`crate::si`]; what is
//! written is in [`crate::report`].

mod checkpoint;
mod driver;
mod plan;
mod stages;

pub use crate::report::{PackInfo, SpecimenInfo, Summary, SMOOTHING_WINDOW_STRAIN};

use crate::config::Config;
use crate::files::SavedWorld;
use crate::output::write_atomic;
use crate::si;
use anyhow::{anyhow, bail, Context, Result};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::protocol::specimen;
use arcdem_core::protocol::{ConsolidationPhase, ParticleMix, PluviationPhase, Pouring};
use arcdem_core::World;
use checkpoint::{CheckpointInfo, StageState, CHECKPOINT};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a run folder is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    /// The master pack only.
    Pack,
    /// Pack and consolidated specimen.
    Specimen,
    /// The whole biaxial test.
    Run,
}

/// Every file a run folder can hold but its config and job (a new run removes them first).
pub const OUTPUT_FILES: [&str; 19] = [
    CHECKPOINT,
    "pack.json",
    "pack_summary.json",
    "pack.png",
    "pack_rose.png",
    "specimen.json",
    "specimen_summary.json",
    "specimen.png",
    "specimen_sizes.png",
    "specimen_rose.png",
    "history.csv",
    "summary.json",
    "curves.png",
    "final.png",
    "masks.csv",
    "masks.png",
    "particles.pvd",
    "contacts.pvd",
    "boundary.pvd",
];

/// A picture or field the localisation writes: `grid_E.png`, `rotation_E.png`,
/// `rotation_E.csv` with E a strain in % (digits and a point), or one of them half-written
/// (`rotation_E.csv.tmp`, as `write_atomic` names it).
fn is_localisation_output(name: &str) -> bool {
    let name = name.strip_suffix(".tmp").unwrap_or(name);
    let strain =
        |rest: &str| !rest.is_empty() && rest.chars().all(|c| c.is_ascii_digit() || c == '.');
    if let Some(e) = name
        .strip_prefix("grid_")
        .and_then(|r| r.strip_suffix(".png"))
    {
        return strain(e);
    }
    name.strip_prefix("rotation_")
        .and_then(|r| r.strip_suffix(".png").or_else(|| r.strip_suffix(".csv")))
        .is_some_and(strain)
}

/// Where a saved pack or specimen named in the config is read from: the path as given (absolute,
/// or relative to the working directory) when it exists there, else relative to the arcdem
/// repository this binary was built from, so that the shipped `data/…` files are found from
/// any working directory.
pub fn resolve_input(file: &str) -> PathBuf {
    let given = PathBuf::from(file);
    if given.is_absolute() || given.exists() {
        return given;
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(file);
    if shipped.exists() {
        shipped
    } else {
        given
    }
}

/// What a new run starts from.
#[allow(clippy::large_enum_variant)]
enum Start {
    Specimen(World, SpecimenInfo),
    Pack(World, PackInfo),
    Pour,
}

/// How a pipeline ended.
#[allow(clippy::large_enum_variant)] // one per run, never in a collection
pub enum Outcome {
    Pack(PackInfo),
    Specimen(SpecimenInfo),
    Run(Summary),
    /// Stopped at `--stop-at-step` with a checkpoint written.
    Stopped(u64),
}

pub struct Pipeline {
    pub cfg: Config,
    pub out: PathBuf,
    pub quiet: bool,
    pub stop_at_step: Option<u64>,
    /// Resumed with `--set`: the keys whose values differ from the run folder's config.toml
    /// (`config::changed_keys`); empty for a plain resume. Each must be `resumable` in the
    /// checkpoint's stage.
    pub changed: Vec<String>,
    mix: ParticleMix,
    law: LawSpec,
    wall_time: f64,
    clock: Instant,
}

impl Pipeline {
    pub fn new(cfg: Config, out: &Path, quiet: bool, stop_at_step: Option<u64>) -> Result<Self> {
        let mix = si::mix(&cfg);
        mix.shapes().map_err(|e| anyhow!("particles: {e}"))?;
        let law = cfg.contact.law.clone();
        Ok(Pipeline {
            cfg,
            out: out.to_path_buf(),
            quiet,
            stop_at_step,
            changed: Vec::new(),
            mix,
            law,
            wall_time: 0.0,
            clock: Instant::now(),
        })
    }

    fn elapsed(&self) -> f64 {
        self.wall_time + self.clock.elapsed().as_secs_f64()
    }

    /// The estimated free surface of the pack that `[particles]` and `[container]` would pour
    /// (flat, at the mean height less one largest grain): the deposit's mean solid fraction is
    /// 0.84–0.86 (measured: 0.86 for the paper-size pack).
    fn estimated_surface(&self) -> Result<specimen::FreeSurface> {
        let c = &self.cfg;
        let area = self.mix.mean_area().map_err(|e| anyhow!("{e}"))?;
        let width = si::mm(c.container.width_mm);
        let largest = self
            .mix
            .shapes()
            .map_err(|e| anyhow!("{e}"))?
            .iter()
            .map(|s| 2.0 * s.bounding_radius())
            .fold(0.0, f64::max);
        let height = c.particles.count as f64 * area / (0.86 * width) - largest;
        Ok(specimen::FreeSurface::flat(width, height))
    }

    /// The specimen must fit the master pack at this δ: the named pack's own free surface, or
    /// the estimate of the one the config would pour.
    fn check_fit(&self, pack: Option<(&World, &PackInfo)>) -> Result<()> {
        let c = &self.cfg;
        let (surface, what) = match pack {
            Some((w, info)) => {
                let s = specimen::FreeSurface::of(w, si::mm(info.container_width_mm));
                let what = format!(
                    "the master pack {} ({} particles in a {:.0} mm container, free surface {:.0}–{:.0} mm)",
                    c.pack.file,
                    info.particles,
                    info.container_width_mm,
                    1e3 * s.lowest(),
                    1e3 * w.particles.pos.iter().map(|q| q.y).fold(0.0, f64::max)
                );
                (s, what)
            }
            None => {
                let s = self.estimated_surface()?;
                let what = format!(
                    "the master pack (particles.count = {} in a {} mm container makes a pack about {:.0} mm high)",
                    c.particles.count,
                    c.container.width_mm,
                    s.lowest() * 1e3
                );
                (s, what)
            }
        };
        specimen::place(&surface, si::mm(c.specimen.margin_mm), &si::trim(c))
            .map(|_| ())
            .map_err(|e| {
                anyhow!("specimen does not fit {what} (specimen.width_mm × specimen.height_mm at specimen.tilt_angle_deg, specimen.margin_mm inside the walls and the surface): {e}")
            })
    }

    /// What a new run starts from, checked before anything is written: a saved specimen
    /// (`specimen.file`), a saved master pack (`pack.file`, with the fit of the specimen under
    /// its free surface), or a pack to pour (the fit under its estimated surface).
    fn prepare(&self, goal: Goal) -> Result<Start> {
        let c = &self.cfg;
        if !c.specimen.file.is_empty() && goal != Goal::Pack {
            let (w, info) = self
                .load_specimen(&resolve_input(&c.specimen.file))
                .with_context(|| format!("specimen.file = {:?}", c.specimen.file))?;
            return Ok(Start::Specimen(w, info));
        }
        if !c.pack.file.is_empty() {
            if goal == Goal::Pack {
                bail!(
                    "arcdem pack pours a master pack, but pack.file = {:?} names a saved one (the paper preset names its shipped pack): add --set pack.file=\"\" to pour a new pack",
                    c.pack.file
                );
            }
            let (w, info) = self
                .load_pack(&resolve_input(&c.pack.file))
                .with_context(|| {
                    format!(
                        "pack.file = {:?} (a relative path is looked up in the working directory, then in the arcdem repository this binary was built from; --set pack.file=\"\" pours a new pack instead)",
                        c.pack.file
                    )
                })?;
            self.check_fit(Some((&w, &info)))?;
            return Ok(Start::Pack(w, info));
        }
        if goal != Goal::Pack {
            self.check_fit(None)?;
        }
        Ok(Start::Pour)
    }

    /// Run towards `goal`, resuming from the folder's checkpoint and finished stages if `resume`.
    /// A new run checks its config and the files it names before it creates or touches the
    /// run folder: a refused run leaves nothing behind (and a folder it would reuse as it was).
    pub fn execute(&mut self, goal: Goal, resume: bool) -> Result<Outcome> {
        if !resume {
            let start = self.prepare(goal)?;
            std::fs::create_dir_all(&self.out)
                .with_context(|| format!("creating {}", self.out.display()))?;
            // a new run in an old run's folder leaves none of its results
            // (but never the pack or specimen file this run was told to start from)
            let inputs: Vec<PathBuf> = [&self.cfg.pack.file, &self.cfg.specimen.file]
                .iter()
                .filter(|f| !f.is_empty())
                .filter_map(|f| std::fs::canonicalize(resolve_input(f)).ok())
                .collect();
            // the snapshots of a former run (a folder only arcdem writes) and its pictures
            let _ = std::fs::remove_dir_all(self.out.join("vtk"));
            for e in std::fs::read_dir(&self.out).into_iter().flatten().flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if is_localisation_output(&name)
                    && !std::fs::canonicalize(e.path()).is_ok_and(|p| inputs.contains(&p))
                {
                    let _ = std::fs::remove_file(e.path());
                }
            }
            for stale in OUTPUT_FILES {
                let path = self.out.join(stale);
                let named = std::fs::canonicalize(&path).is_ok_and(|p| inputs.contains(&p));
                if !named {
                    let _ = std::fs::remove_file(path);
                }
            }
            self.write_config()?;
            write_atomic(
                &self.out.join("job.json"),
                serde_json::to_string_pretty(&serde_json::json!({ "goal": goal }))?.as_bytes(),
            )?;
            self.clock = Instant::now();
            return match start {
                Start::Specimen(w, info) => self.after_specimen(goal, Some((w, info))),
                Start::Pack(w, info) => self.after_pack(goal, Some((w, info))),
                Start::Pour => {
                    let (pl, w) = self.start_pluviation()?;
                    let pack = self.pluviate(goal, w, pl)?;
                    self.after_pack(goal, pack)
                }
            };
        }
        let ckpt_path = self.out.join(CHECKPOINT);
        if !ckpt_path.is_file() {
            let finished = match goal {
                Goal::Pack => "pack_summary.json",
                Goal::Specimen => "specimen_summary.json",
                Goal::Run => "summary.json",
            };
            if self.out.join(finished).is_file() {
                bail!(
                    "nothing to resume: {} has finished ({finished} is there, no checkpoint.json)",
                    self.out.display()
                );
            }
        }
        let mut pending: Option<(StageState, World)> = None;
        if ckpt_path.is_file() {
            let saved: SavedWorld<CheckpointInfo> =
                SavedWorld::load(&ckpt_path, "arcdem-checkpoint")?;
            self.wall_time = saved.info.wall_time_s;
            let world = saved.world()?;
            pending = Some((saved.info.stage, world));
        }
        if !self.changed.is_empty() {
            self.check_changes(goal, pending.as_ref())?;
            self.write_config()?;
        }
        self.clock = Instant::now();
        if let Some((stage, world)) = pending {
            return self.resume_stage(goal, stage, world);
        }
        // a saved specimen?
        let spec_path = self.out.join("specimen.json");
        let reuse = if !self.cfg.specimen.file.is_empty() && goal != Goal::Pack {
            Some(resolve_input(&self.cfg.specimen.file))
        } else if spec_path.is_file() && goal != Goal::Pack {
            Some(spec_path)
        } else {
            None
        };
        if let Some(path) = reuse {
            let specimen = self.load_specimen(&path)?;
            return self.after_specimen(goal, Some(specimen));
        }
        // a saved master pack?
        let pack_path = self.out.join("pack.json");
        let reuse_pack = if !self.cfg.pack.file.is_empty() {
            Some(resolve_input(&self.cfg.pack.file))
        } else if pack_path.is_file() {
            Some(pack_path)
        } else {
            None
        };
        let pack = if let Some(path) = reuse_pack {
            Some(self.load_pack(&path)?)
        } else {
            let (pl, w) = self.start_pluviation()?;
            self.pluviate(goal, w, pl)?
        };
        self.after_pack(goal, pack)
    }

    fn write_config(&self) -> Result<()> {
        write_atomic(
            &self.out.join("config.toml"),
            toml::to_string_pretty(&self.cfg)?.as_bytes(),
        )
    }

    /// Go on with the stage a checkpoint was taken in. A resume with changed settings
    /// (`self.changed`, already checked by `check_changes`) takes the limits and criteria the
    /// stage re-reads; what the stage has fixed stays the checkpoint's.
    fn resume_stage(&mut self, goal: Goal, stage: StageState, mut world: World) -> Result<Outcome> {
        let changed = !self.changed.is_empty();
        match stage {
            StageState::Shear {
                specimen,
                mut biaxial,
            } => {
                if changed {
                    // a changed test.max_axial_strain extends (or ends) the test, a changed
                    // test.record_strain the recording from here on; the loading itself
                    // (rate, ramp, damping, boundary) stays the checkpoint's: `resumable`
                    let t = &self.cfg.test;
                    biaxial.params.max_axial_strain = t.max_axial_strain;
                    biaxial.params.record_strain = t.record_strain;
                    biaxial.done = false;
                }
                self.shear(goal, world, specimen, Some(biaxial))
            }
            StageState::Consolidation { mut consolidation } => {
                if changed {
                    // new limits and criteria from the changed config; a stage that gave up
                    // at its time limit goes on
                    si::update_consolidation_limits(&self.cfg, &mut consolidation.params);
                    if consolidation.phase == ConsolidationPhase::Done && !consolidation.converged {
                        consolidation.phase = if consolidation.compaction_void_ratio.is_some() {
                            ConsolidationPhase::Equilibration
                        } else {
                            ConsolidationPhase::Compaction
                        };
                    }
                }
                let specimen = self.consolidate(goal, world, consolidation)?;
                self.after_specimen(goal, specimen)
            }
            StageState::Pack { mut pluviation } => {
                if changed {
                    si::update_pack_limits(&self.cfg, &mut pluviation);
                    if pluviation.phase == PluviationPhase::Done && !pluviation.settled {
                        pluviation.phase = if pluviation.stiffening_unfinished() {
                            PluviationPhase::Stiffening
                        } else {
                            PluviationPhase::Settling
                        };
                    }
                    if pluviation.stiffening_start.is_none() {
                        // the stiffening's target and its time step from the changed config
                        let st = si::stiffening(&self.cfg);
                        let dt = match &st {
                            Some(st) => {
                                self.cfg.run.time_step_safety * self.critical_dt(&st.law)?
                            }
                            None => 0.0,
                        };
                        pluviation
                            .set_stiffening(st, dt)
                            .map_err(|e| anyhow!("{e}"))?;
                    }
                    // the pouring law may have changed: new stiffness, new time step (a pack
                    // being stiffened already runs towards the test's law)
                    if pluviation.stiffening_start.is_none() {
                        let law = si::pack_law(&self.cfg);
                        world.set_law(law.build().map_err(|e| anyhow!("{e}"))?);
                        world.params.dt = self.cfg.run.time_step_safety * self.critical_dt(&law)?;
                    }
                }
                let pouring = Pouring {
                    pluviation,
                    density: self.mix.density,
                };
                let pack = self.pluviate(goal, world, pouring)?;
                self.after_pack(goal, pack)
            }
        }
    }

    /// Load a saved master pack, refusing one of other grains.
    fn load_pack(&self, path: &Path) -> Result<(World, PackInfo)> {
        let saved: SavedWorld<PackInfo> = SavedWorld::load(path, "arcdem-pack")?;
        self.check_mix(path, "master pack", &saved.mix)?;
        // a pack saved at another stiffness than [contact.law]'s (poured soft and not stiffened,
        // as before pack.stiffening_time_s, or stiffened to another law) is trimmed pre-stressed
        if saved.law.scaled(1.0, Some(0.0)) != self.law.scaled(1.0, Some(0.0)) && !self.quiet {
            eprintln!(
                "warning: {}: this pack's contacts are at rest under the law {:?}, not [contact.law] ({:?}): a specimen trimmed from it starts with its contact forces scaled by the stiffness ratio (pour it again with pack.stiffening_time_s > 0)",
                path.display(),
                saved.law,
                self.law
            );
        }
        Ok((saved.world()?, saved.info))
    }

    /// Load a saved specimen, refusing one that the config would half use.
    fn load_specimen(&self, path: &Path) -> Result<(World, SpecimenInfo)> {
        let saved: SavedWorld<SpecimenInfo> = SavedWorld::load(path, "arcdem-specimen")?;
        self.check_mix(path, "specimen", &saved.mix)?;
        // a loaded specimen keeps the law it was consolidated with: a different
        // [contact.law] in the config would be ignored silently, so refuse it
        if saved.law != self.law {
            bail!(
                "{}: this specimen was consolidated with the contact law {:?}, but [contact.law] says {:?}; a saved specimen keeps its own law, so make [contact.law] match the file or make a new specimen",
                path.display(),
                saved.law,
                self.law
            );
        }
        // a specimen is consolidated at one confining pressure: shearing it under another
        // σ3 would start from a state out of equilibrium with the lateral walls
        let (was, now) = (
            saved.info.confining_pressure_kpa,
            self.cfg.test.confining_pressure_kpa,
        );
        if (was - now).abs() > 1e-9 * was.abs().max(now.abs()) {
            bail!(
                "{}: this specimen was consolidated at {was} kPa, but test.confining_pressure_kpa = {now}; set it to {was}, or make a specimen at {now} kPa from the master pack (pack.file, arcdem specimen)",
                path.display()
            );
        }
        // its time step is not kept: the shear sets the config's (stages.rs `shear`)
        Ok((saved.world()?, saved.info))
    }

    /// A saved pack or specimen keeps its own grains, while the shear takes the mean size (of
    /// the inertial number) and the density from [particles]: a config describing other grains
    /// would be half used, so it is refused.
    fn check_mix(&self, path: &Path, what: &str, mix: &ParticleMix) -> Result<()> {
        if *mix != self.mix {
            bail!(
                "{}: this {what} is made of {}, but [particles] describes {}; a saved {what} keeps its own grains, so make [particles] match the file",
                path.display(),
                mix.describe(),
                self.mix.describe()
            );
        }
        Ok(())
    }

    fn stopped(&self) -> Outcome {
        Outcome::Stopped(self.stop_at_step.unwrap_or(0))
    }

    /// From a finished master pack (None: stopped on request) to the goal.
    fn after_pack(&mut self, goal: Goal, pack: Option<(World, PackInfo)>) -> Result<Outcome> {
        let Some((pack, pack_info)) = pack else {
            return Ok(self.stopped());
        };
        if goal == Goal::Pack {
            let _ = std::fs::remove_file(self.out.join(CHECKPOINT));
            return Ok(Outcome::Pack(pack_info));
        }
        let (w, c) = self.start_consolidation(&pack, &pack_info)?;
        let specimen = self.consolidate(goal, w, c)?;
        self.after_specimen(goal, specimen)
    }

    /// From a consolidated specimen (None: stopped on request) to the goal.
    fn after_specimen(
        &mut self,
        goal: Goal,
        specimen: Option<(World, SpecimenInfo)>,
    ) -> Result<Outcome> {
        let Some((world, info)) = specimen else {
            return Ok(self.stopped());
        };
        if goal == Goal::Specimen {
            let _ = std::fs::remove_file(self.out.join(CHECKPOINT));
            return Ok(Outcome::Specimen(info));
        }
        self.shear(goal, world, info, None)
    }

    fn critical_dt(&self, law: &LawSpec) -> Result<f64> {
        self.mix
            .critical_time_step(law)
            .map_err(|e| anyhow!("contact law: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::is_localisation_output;

    #[test]
    fn only_the_localisation_outputs_are_taken_for_stale() {
        for ours in [
            "grid_15.0.png",
            "rotation_15.0.png",
            "rotation_4.0.csv",
            "rotation_15.0.csv.tmp",
            "grid_2.5.png.tmp",
        ] {
            assert!(is_localisation_output(ours), "{ours}");
        }
        for theirs in [
            "rotation_notes.csv",
            "rotation_.csv",
            "rotation_15.0.txt",
            "grid_15.0.csv",
            "my_rotation_15.0.csv",
            "rotation_15.0_band.csv",
        ] {
            assert!(!is_localisation_output(theirs), "{theirs}");
        }
    }
}
