//! `--dry-run`: what a run would build, checked as the run would check it (config, saved files,
//! the fit of the specimen at δ), with rough estimates of its size and time, and no physics and
//! no files.

use super::{Goal, Pipeline, Start};
use crate::si;
use anyhow::{anyhow, Result};
use arcdem_core::protocol::specimen;
use arcdem_core::protocol::BiaxialParams;
use std::fmt::Write;

/// Particle-steps per second and thread of a whole shear, measured end to end: the basis of
/// the time estimates (× 2 × 0.9 on two threads). The paper preset's shear to 15 % ran at
/// 239 steps/s × 11 326 grains = 2.7 M/s on 2 threads (commit 541d251, docs/performance.md
/// "Fourth round"), OVAL10K's shear to 4 % at 1.36–1.47 M/s on one thread beside another run
/// (docs/experiments/2026-12-20-time-step.md).
const RATE_PER_THREAD: f64 = 1.4e6;

fn duration(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

impl Pipeline {
    /// The plan of a run towards `goal`, as text; refused like the run itself would be.
    pub fn plan(&self, goal: Goal) -> Result<String> {
        let start = self.prepare(goal)?;
        let c = &self.cfg;
        let threads = rayon::current_num_threads() as f64;
        let rate = RATE_PER_THREAD * threads.min(2.0) * if threads > 1.0 { 0.9 } else { 1.0 };
        let mut out = String::new();
        let mut total = 0.0;
        let mean_area = self.mix.mean_area().map_err(|e| anyhow!("{e}"))?;
        writeln!(out, "grains: {}", self.mix.describe())?;
        let pack_particles = match &start {
            Start::Specimen(_, info) => {
                writeln!(
                    out,
                    "specimen: {} (saved): {} particles, {:.1} × {:.1} mm, δ = {}°, e = {:.4}; no pack, no consolidation",
                    c.specimen.file, info.particles, info.width_mm, info.height_mm, info.tilt_angle_deg, info.void_ratio
                )?;
                None
            }
            Start::Pack(w, info) => {
                writeln!(
                    out,
                    "master pack: {} (saved): {} particles in a {:.0} mm container, free surface at {:.1} mm (lowest), e = {:.3}",
                    c.pack.file,
                    info.particles,
                    info.container_width_mm,
                    specimen::free_surface(w, si::mm(info.container_width_mm)) * 1e3,
                    info.void_ratio
                )?;
                None
            }
            Start::Pour => {
                let n = c.particles.count as f64;
                // scaled from the measured pours: 65 s for 1 300 particles on 2 threads, 50 min
                // for 30 000 (docs/performance.md), t ∝ N^1.4; one thread 1.8× slower; the
                // stiffening at rest and the second settling double the steps (measured)
                let stiffen = si::stiffening(c).is_some();
                let t = 65.0
                    * (n / 1300.0).powf(1.4)
                    * if threads > 1.0 { 1.0 } else { 1.8 }
                    * if stiffen { 2.0 } else { 1.0 };
                let surface = self.estimated_surface()?;
                writeln!(
                    out,
                    "master pack: pour {} particles into a {} mm container (about {:.0} mm high){}: roughly {}",
                    c.particles.count,
                    c.container.width_mm,
                    surface.lowest() * 1e3,
                    if stiffen {
                        format!(", stiffen to [contact.law] over {} s", c.pack.stiffening_time_s)
                    } else {
                        ", kept at the pouring stiffness (a trimmed specimen starts pre-stressed)".to_string()
                    },
                    duration(t)
                )?;
                total += t;
                Some(n)
            }
        };
        let _ = pack_particles;
        if goal == Goal::Pack {
            writeln!(out, "total: roughly {}", duration(total))?;
            return Ok(out);
        }
        // the consolidation's step (the run's) and the shear's (test.time_step_safety, else
        // the run's)
        let critical = self.critical_dt(&self.law)?;
        let dt_specimen = c.run.time_step_safety * critical;
        let dt = c.shear_time_step_safety() * critical;
        let (spec_particles, height) = match &start {
            Start::Specimen(_, info) => (info.particles as f64, si::mm(info.height_mm)),
            _ => {
                let t = si::trim(c);
                let (s, co) = t.tilt.abs().sin_cos();
                writeln!(
                    out,
                    "specimen: tilt by δ = {}°, trim {} × {} mm (spans {:.1} × {:.1} mm of the pack; fits), about {:.0} particles at e = {}; consolidate to σ3 = {} kPa (at most {} s simulated, {:.0} steps of Δt = {:.3e} s)",
                    c.specimen.tilt_angle_deg,
                    c.specimen.width_mm,
                    c.specimen.height_mm,
                    (t.width * co.abs() + t.height * s.abs()) * 1e3,
                    (t.width * s.abs() + t.height * co.abs()) * 1e3,
                    t.width * t.height / (1.0 + c.specimen.target_void_ratio) / mean_area,
                    c.specimen.target_void_ratio,
                    c.test.confining_pressure_kpa,
                    c.specimen.max_time_s,
                    c.specimen.max_time_s / dt_specimen,
                    dt_specimen
                )?;
                (
                    t.width * t.height / (1.0 + c.specimen.target_void_ratio) / mean_area,
                    t.height,
                )
            }
        };
        if goal == Goal::Specimen {
            writeln!(
                out,
                "total: roughly {} + the consolidation",
                duration(total)
            )?;
            return Ok(out);
        }
        let b: BiaxialParams = si::biaxial(c, &self.mix)?;
        let strain = b.max_axial_strain + b.ramp_strain.min(b.max_axial_strain);
        let steps = strain / (b.strain_rate * dt);
        let t = spec_particles * steps / rate;
        total += t;
        writeln!(
            out,
            "shear: {} at ε̇ = {:.3e} /s (platen {:.3} mm/s) to ε1 = {} ({:.2e} steps of Δt = {:.3e} s): roughly {} at {:.1e} particle-steps/s",
            b.boundary.name(),
            b.strain_rate,
            b.strain_rate * height * 1e3,
            b.max_axial_strain,
            steps,
            dt,
            duration(t),
            rate
        )?;
        if b.boundary == arcdem_core::protocol::Boundary::Flexible {
            let hold = b.flexible.hold_max_time / dt;
            writeln!(
                out,
                "membrane: the lateral walls replaced by a membrane (probe {} × the smallest half-width, detected every {} steps); before shearing a hold of at most {} s ({:.2e} steps, up to {}; measured: about 5 000 steps on the default specimen, 11 700 on the paper-size OVAL10K at β = 0.33; a membrane step costs about what a rigid-wall step does)",
                b.flexible.probe_ratio,
                b.flexible.interval,
                b.flexible.hold_max_time,
                hold,
                duration(spec_particles * hold / rate)
            )?;
        }
        writeln!(
            out,
            "total: roughly {} + the consolidation (rough: the rates of docs/performance.md, {} thread{})",
            duration(total),
            threads,
            if threads == 1.0 { "" } else { "s" }
        )?;
        Ok(out)
    }
}
