//! The pipeline behind `arcdem pack`, `arcdem specimen`, `arcdem run` and `arcdem resume`:
//! master pack → tilt and trim → consolidation → shearing → outputs, in a run folder.
//!
//! Each stage is driven in chunks of steps with a progress bar; every
//! `run.checkpoint_interval_s` of wall time (and when a stage ends) the stage state and the
//! world go to `checkpoint.json` (atomically), so `arcdem resume DIR` continues where the run
//! stopped and repeats an uninterrupted run bit for bit. Finished stages leave `pack.json` and
//! `specimen.json`, which later runs can reuse (`pack.file`, `specimen.file`).

use crate::config::{self, Config};
use crate::files::SavedWorld;
use crate::output::{csv_bytes, write_atomic};
use crate::plots::{self, Colouring};
use anyhow::{bail, Context, Result};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::dynamics::LocalDamping;
use arcdem_core::measure::{
    contact_fabric, coordination_number, friction_angle, orientation_fabric, WallStresses,
};
use arcdem_core::protocol::biaxial::QUASI_STATIC_INERTIAL_NUMBER;
use arcdem_core::protocol::specimen::{self, Rect};
use arcdem_core::protocol::{
    Biaxial, BiaxialParams, Boundary, Consolidation, ConsolidationParams, ConsolidationPhase,
    ParticleMix, Pluviation, PluviationParams, PluviationPhase,
};
use arcdem_core::{Vec2, World, WorldParams};
use indicatif::{ProgressBar, ProgressStyle};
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

/// The measures of a master pack (`pack.json` info, `pack_summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PackInfo {
    pub particles: usize,
    pub class_counts: Vec<usize>,
    pub container_width_mm: f64,
    pub free_surface_mm: f64,
    pub void_ratio: f64,
    pub coordination_number: f64,
    pub fabric_direction_deg: f64,
    pub fabric_magnitude: f64,
    pub settled: bool,
    pub simulated_time_s: f64,
    pub time_step_s: f64,
    pub steps: u64,
    pub wall_time_s: f64,
    pub seed: u64,
}

/// The measures of a consolidated specimen (`specimen.json` info, `specimen_summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpecimenInfo {
    pub particles: usize,
    pub class_counts: Vec<usize>,
    pub tilt_angle_deg: f64,
    pub confining_pressure_kpa: f64,
    pub width_mm: f64,
    pub height_mm: f64,
    pub void_ratio: f64,
    pub target_void_ratio: f64,
    pub void_ratio_within_tolerance: bool,
    /// Why the void ratio missed the target, and what to change ("" when within tolerance).
    #[serde(default)]
    pub void_ratio_note: String,
    pub compaction_void_ratio: Option<f64>,
    pub compaction_time_s: Option<f64>,
    pub coordination_number: f64,
    pub fabric_direction_deg: f64,
    pub fabric_magnitude: f64,
    pub contact_fabric_anisotropy: f64,
    pub contact_fabric_direction_deg: f64,
    pub wall_stress_kpa: [f64; 4],
    pub max_wall_stress_error: f64,
    pub unbalanced_force_ratio: f64,
    pub mean_speed_mm_s: f64,
    pub converged: bool,
    pub consolidation_time_s: f64,
    pub time_step_s: f64,
    pub wall_time_s: f64,
    pub seed: u64,
}

/// The stage a checkpoint was taken in (with its state). Built only when a checkpoint is
/// written, so the size difference of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "stage", rename_all = "snake_case")]
enum Stage {
    Pack {
        pluviation: Pluviation,
    },
    Consolidation {
        consolidation: Consolidation,
    },
    Shear {
        specimen: SpecimenInfo,
        biaxial: Biaxial,
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct CheckpointInfo {
    goal: Goal,
    wall_time_s: f64,
    stage: Stage,
}

/// How a pipeline ended.
pub enum Outcome {
    Pack(PackInfo),
    Specimen(SpecimenInfo),
    Run(serde_json::Value),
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

const CHECKPOINT: &str = "checkpoint.json";

/// Where a resumed run picks up: the stage its checkpoint stopped in, or, with no checkpoint,
/// the last thing it saved (a run stopped between a stage's end and the next stage's first
/// checkpoint goes on from its `specimen.json` or `pack.json`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum ResumePoint {
    Pouring,
    Poured,
    Consolidating,
    Consolidated,
    Shearing,
}

impl ResumePoint {
    fn of(stage: &Stage) -> Self {
        match stage {
            Stage::Pack { .. } => ResumePoint::Pouring,
            Stage::Consolidation { .. } => ResumePoint::Consolidating,
            Stage::Shear { .. } => ResumePoint::Shearing,
        }
    }

    /// "this run …, which fixes …"
    fn describe(self) -> &'static str {
        match self {
            ResumePoint::Pouring => "stopped while pouring the master pack",
            ResumePoint::Poured => "stopped after saving its master pack (pack.json)",
            ResumePoint::Consolidating => "stopped while consolidating",
            ResumePoint::Consolidated => "stopped after saving its specimen (specimen.json)",
            ResumePoint::Shearing => "stopped while shearing",
        }
    }
}

/// May `arcdem resume --set` change `key` in a run that picks up at `point`? What is already
/// computed fixes its inputs: the grains, the container and the pouring of a pack; the
/// pressure, friction and damping of a consolidation; the whole loading of a shear under way.
/// Such a change would be written into config.toml and then ignored (or, worse, used by the
/// later stages only), so it is refused. The limits and criteria that a stage under way
/// re-reads on resuming may change, and so may everything that only later stages use.
/// `config::BOOKKEEPING_KEYS` may always change.
fn resumable(point: ResumePoint, key: &str) -> bool {
    if config::BOOKKEEPING_KEYS.contains(&key) {
        return true;
    }
    let one_of = |keys: &[&str]| keys.contains(&key);
    // the test's keys that only the shearing reads
    let shear_only = [
        "test.boundary",
        "test.inertial_number",
        "test.axial_strain_rate",
        "test.ramp_strain",
        "test.local_damping",
    ];
    // what only the consolidation and later stages read
    let after_pack = || {
        one_of(&["run.time_step_safety", "run.local_damping"])
            || key.starts_with("contact.law.")
            || (key.starts_with("specimen.") && key != "specimen.file")
            || key.starts_with("test.")
    };
    match point {
        ResumePoint::Shearing => false,
        ResumePoint::Consolidated => one_of(&shear_only),
        ResumePoint::Consolidating => {
            one_of(&shear_only)
                || one_of(&[
                    "specimen.max_time_s",
                    "specimen.stress_tolerance",
                    "specimen.unbalanced_ratio",
                    "specimen.max_mean_speed_mm_s",
                ])
        }
        ResumePoint::Poured => after_pack(),
        ResumePoint::Pouring => {
            one_of(&[
                "pack.max_time_s",
                "pack.settle_kinetic_ratio",
                "pack.settle_unbalanced_ratio",
                "pack.stiffness_scale",
                "pack.damping_ratio",
            ]) || after_pack()
        }
    }
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

impl Pipeline {
    pub fn new(cfg: Config, out: &Path, quiet: bool, stop_at_step: Option<u64>) -> Result<Self> {
        let p = &cfg.particles;
        let axes: Vec<f64> = p.major_axes_mm.iter().map(|a| a * 1e-3).collect();
        let mix = ParticleMix::ovals(&axes, p.aspect_ratio, &p.number_ratio, p.density_kg_m3);
        mix.shapes()
            .map_err(|e| anyhow::anyhow!("particles: {e}"))?;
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

    /// Checks that need no physics: the specimen must fit the master pack at this δ.
    pub fn precheck(&self) -> Result<()> {
        let c = &self.cfg;
        if !c.specimen.file.is_empty() || !c.pack.file.is_empty() {
            return Ok(());
        }
        let area = self.mix.mean_area().map_err(|e| anyhow::anyhow!("{e}"))?;
        let width = c.container.width_mm * 1e-3;
        // the deposit's mean solid fraction is 0.84–0.86 (measured: 0.86 for the paper-size
        // pack, whose soft contacts overlap more under its own weight); the lowest point of the
        // free surface lies about one largest grain below the mean
        let largest = self
            .mix
            .shapes()
            .map_err(|e| anyhow::anyhow!("{e}"))?
            .iter()
            .map(|s| 2.0 * s.bounding_radius())
            .fold(0.0, f64::max);
        let height = c.particles.count as f64 * area / (0.86 * width) - largest;
        let m = c.specimen.margin_mm * 1e-3;
        let region = Rect {
            x0: m,
            y0: m,
            x1: width - m,
            y1: height - m,
        };
        specimen::check_fits(
            &region,
            c.specimen.tilt_angle_deg.to_radians(),
            c.specimen.width_mm * 1e-3,
            c.specimen.height_mm * 1e-3,
        )
        .map_err(|e| {
            anyhow::anyhow!(
                "specimen does not fit the master pack (particles.count = {} in a {} mm container makes a pack about {:.0} mm high): {e}",
                c.particles.count,
                c.container.width_mm,
                height * 1e3
            )
        })
    }

    fn bar(&self, label: &str) -> ProgressBar {
        let bar = if self.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(1000)
        };
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{label:>13} [{{bar:30}}] {{percent:>3}}% {{msg}} (elapsed {{elapsed}}, eta {{eta}})"
            ))
            .unwrap()
            .progress_chars("=> "),
        );
        bar
    }

    fn save_checkpoint(
        &self,
        goal: Goal,
        world: &World,
        stage: &Stage,
        law: &LawSpec,
    ) -> Result<()> {
        let info = CheckpointInfo {
            goal,
            wall_time_s: self.elapsed(),
            stage: stage.clone(),
        };
        SavedWorld::capture("arcdem-checkpoint", world, &self.mix, law, info)
            .save(&self.out.join(CHECKPOINT))
    }

    /// Run towards `goal`, resuming from the folder's checkpoint and finished stages if `resume`.
    pub fn execute(&mut self, goal: Goal, resume: bool) -> Result<Outcome> {
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("creating {}", self.out.display()))?;
        let ckpt_path = self.out.join(CHECKPOINT);
        if !resume {
            self.precheck()?;
            write_atomic(
                &self.out.join("config.toml"),
                toml::to_string_pretty(&self.cfg)?.as_bytes(),
            )?;
            write_atomic(
                &self.out.join("job.json"),
                serde_json::to_string_pretty(&serde_json::json!({ "goal": goal }))?.as_bytes(),
            )?;
            for stale in [CHECKPOINT, "pack.json", "specimen.json"] {
                let _ = std::fs::remove_file(self.out.join(stale));
            }
        }
        if resume && !ckpt_path.is_file() {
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
        let mut pending: Option<(Stage, World)> = None;
        if resume && ckpt_path.is_file() {
            let saved: SavedWorld<CheckpointInfo> =
                SavedWorld::load(&ckpt_path, "arcdem-checkpoint")?;
            self.wall_time = saved.info.wall_time_s;
            let world = saved.world()?;
            pending = Some((saved.info.stage, world));
        }
        if !self.changed.is_empty() {
            // a changed config is checked against what the run has computed before it
            // replaces the run folder's config.toml, so that a refused change leaves the
            // folder as it was. A saved specimen.json or pack.json in the folder is what the
            // run computed, unless its config named a file to load instead (then the folder
            // holds no such file of its own, or its own config had no name there).
            let saved = |name: &str, key: &str, named: &str| {
                self.out.join(name).is_file()
                    && (named.is_empty() || self.changed.iter().any(|k| k == key))
            };
            let point = match &pending {
                Some((stage, _)) => Some(ResumePoint::of(stage)),
                None if goal != Goal::Pack
                    && saved("specimen.json", "specimen.file", &self.cfg.specimen.file) =>
                {
                    Some(ResumePoint::Consolidated)
                }
                None if saved("pack.json", "pack.file", &self.cfg.pack.file) => {
                    Some(ResumePoint::Poured)
                }
                None => None,
            };
            if let Some(point) = point {
                let fixed: Vec<&str> = self
                    .changed
                    .iter()
                    .map(String::as_str)
                    .filter(|k| !resumable(point, k))
                    .collect();
                if !fixed.is_empty() {
                    bail!(
                        "resume --set {}: this run {}, which fixes {}; start a new run (arcdem run CONFIG --set ...) to change {}",
                        fixed.join(", "),
                        point.describe(),
                        if fixed.len() == 1 { "that value" } else { "those values" },
                        if fixed.len() == 1 { "it" } else { "them" },
                    );
                }
            }
            if let Some((Stage::Shear { biaxial, .. }, world)) = &pending {
                let eps = biaxial.axial_strain(world);
                let max = self.cfg.test.max_axial_strain;
                if max <= eps {
                    bail!("test.max_axial_strain = {max} but this run is at ε1 = {eps:.4} already");
                }
            }
            if point.is_some() && !self.quiet {
                let bookkeeping = self
                    .changed
                    .iter()
                    .all(|k| config::BOOKKEEPING_KEYS.contains(&k.as_str()));
                eprintln!(
                    "resuming with changed settings ({}): {}",
                    self.changed.join(", "),
                    if bookkeeping {
                        "the physics is unchanged"
                    } else {
                        "the result will differ from an uninterrupted run"
                    }
                );
            }
            write_atomic(
                &self.out.join("config.toml"),
                toml::to_string_pretty(&self.cfg)?.as_bytes(),
            )?;
        }
        self.clock = Instant::now();
        match pending {
            Some((
                Stage::Shear {
                    specimen,
                    mut biaxial,
                },
                world,
            )) => {
                if !self.changed.is_empty() {
                    // a changed test.max_axial_strain extends (or ends) the test, a changed
                    // test.record_strain the recording from here on; the loading itself
                    // (rate, ramp, damping, boundary) stays the checkpoint's: `resumable`
                    let t = &self.cfg.test;
                    biaxial.params.max_axial_strain = t.max_axial_strain;
                    biaxial.params.record_strain = t.record_strain;
                    biaxial.done = false;
                }
                return self.shear(goal, world, specimen, Some(biaxial));
            }
            Some((Stage::Consolidation { mut consolidation }, world)) => {
                if !self.changed.is_empty() {
                    // new limits and criteria from the changed config; a stage that gave up
                    // at its time limit goes on
                    let s = &self.cfg.specimen;
                    let p = &mut consolidation.params;
                    p.max_time = s.max_time_s;
                    p.stress_tolerance = s.stress_tolerance;
                    p.unbalanced_ratio = s.unbalanced_ratio;
                    p.max_mean_speed = s.max_mean_speed_mm_s * 1e-3;
                    if consolidation.phase == ConsolidationPhase::Done && !consolidation.converged {
                        consolidation.phase = if consolidation.compaction_void_ratio.is_some() {
                            ConsolidationPhase::Equilibration
                        } else {
                            ConsolidationPhase::Compaction
                        };
                    }
                }
                return match self.consolidate(goal, world, consolidation)? {
                    Some(x) => self.after_specimen(goal, x),
                    None => Ok(self.stopped()),
                };
            }
            Some((Stage::Pack { mut pluviation }, mut world)) => {
                if !self.changed.is_empty() {
                    let k = &self.cfg.pack;
                    let p = &mut pluviation.params;
                    pluviation.kinetic_limit *= k.settle_kinetic_ratio / p.settle_kinetic_ratio;
                    p.max_time = k.max_time_s;
                    p.settle_kinetic_ratio = k.settle_kinetic_ratio;
                    p.settle_unbalanced_ratio = k.settle_unbalanced_ratio;
                    if pluviation.phase == PluviationPhase::Done && !pluviation.settled {
                        pluviation.phase = PluviationPhase::Settling;
                    }
                    // the pouring law may have changed: new stiffness, new time step
                    let law = self.pack_law();
                    world.set_law(law.build().map_err(|e| anyhow::anyhow!("{e}"))?);
                    world.params.dt = self.cfg.run.time_step_safety * self.critical_dt(&law)?;
                }
                let pack = self.pluviate(goal, world, pluviation)?;
                return self.after_pack(goal, pack);
            }
            None => {}
        }
        // a saved specimen?
        let spec_path = self.out.join("specimen.json");
        let reuse = if !self.cfg.specimen.file.is_empty() {
            Some(PathBuf::from(&self.cfg.specimen.file))
        } else if resume && spec_path.is_file() && goal != Goal::Pack {
            Some(spec_path)
        } else {
            None
        };
        if let Some(path) = reuse {
            let saved: SavedWorld<SpecimenInfo> = SavedWorld::load(&path, "arcdem-specimen")?;
            self.check_mix(&path, "specimen", &saved.mix)?;
            // a loaded specimen keeps the law (and time step) it was consolidated with: a
            // different [contact.law] in the config would be ignored silently, so refuse it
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
            let w = saved.world()?;
            return self.after_specimen(goal, (w, saved.info));
        }
        // a saved master pack?
        let pack_path = self.out.join("pack.json");
        let reuse_pack = if !self.cfg.pack.file.is_empty() {
            Some(PathBuf::from(&self.cfg.pack.file))
        } else if resume && pack_path.is_file() {
            Some(pack_path)
        } else {
            None
        };
        let pack = if let Some(path) = reuse_pack {
            let saved: SavedWorld<PackInfo> = SavedWorld::load(&path, "arcdem-pack")?;
            self.check_mix(&path, "master pack", &saved.mix)?;
            Some((saved.world()?, saved.info))
        } else {
            let (pl, w) = self.start_pluviation()?;
            self.pluviate(goal, w, pl)?
        };
        self.after_pack(goal, pack)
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

    fn after_pack(&mut self, goal: Goal, pack: Option<(World, PackInfo)>) -> Result<Outcome> {
        let Some((pack, pack_info)) = pack else {
            return Ok(self.stopped());
        };
        if goal == Goal::Pack {
            let _ = std::fs::remove_file(self.out.join(CHECKPOINT));
            return Ok(Outcome::Pack(pack_info));
        }
        let (w, c) = self.start_consolidation(&pack, &pack_info)?;
        match self.consolidate(goal, w, c)? {
            Some(x) => self.after_specimen(goal, x),
            None => Ok(self.stopped()),
        }
    }

    fn after_specimen(
        &mut self,
        goal: Goal,
        (world, info): (World, SpecimenInfo),
    ) -> Result<Outcome> {
        if goal == Goal::Specimen {
            let _ = std::fs::remove_file(self.out.join(CHECKPOINT));
            return Ok(Outcome::Specimen(info));
        }
        self.shear(goal, world, info, None)
    }

    /// Drive a stage: chunks of steps, progress, checkpoints, `--stop-at-step`. Returns false
    /// when stopped on request. (The four closures are the stage's whole interface: advance,
    /// finished?, progress, and its checkpoint form.)
    #[allow(clippy::too_many_arguments)]
    fn drive<S>(
        &self,
        goal: Goal,
        label: &str,
        world: &mut World,
        stage: &mut S,
        law: &LawSpec,
        advance: impl Fn(&mut S, &mut World, u64) -> Result<()>,
        done: impl Fn(&S, &World) -> bool,
        progress: impl Fn(&S, &World) -> (f64, String),
        wrap: impl Fn(&S) -> Stage,
    ) -> Result<bool> {
        let bar = self.bar(label);
        // no terminal (a background run writing to a log): a plain line every minute instead
        let plain = !self.quiet && bar.is_hidden();
        let mut last_line = Instant::now();
        let mut last_ckpt = Instant::now();
        let chunk = 200u64;
        while !done(stage, world) {
            let mut n = chunk;
            if let Some(stop) = self.stop_at_step {
                if world.step_index >= stop {
                    self.save_checkpoint(goal, world, &wrap(stage), law)?;
                    bar.abandon();
                    return Ok(false);
                }
                n = n.min(stop - world.step_index);
            }
            advance(stage, world, n)?;
            let (f, msg) = progress(stage, world);
            bar.set_position((f * 1000.0) as u64);
            if plain && last_line.elapsed().as_secs_f64() >= 60.0 {
                eprintln!(
                    "{label}: {:5.1} % step {} — {msg} [{:.0} s]",
                    100.0 * f,
                    world.step_index,
                    self.elapsed()
                );
                last_line = Instant::now();
            }
            bar.set_message(msg);
            if last_ckpt.elapsed().as_secs_f64() >= self.cfg.run.checkpoint_interval_s {
                self.save_checkpoint(goal, world, &wrap(stage), law)?;
                last_ckpt = Instant::now();
            }
        }
        bar.finish_and_clear();
        Ok(true)
    }

    fn critical_dt(&self, law: &LawSpec) -> Result<f64> {
        self.mix
            .critical_time_step(law)
            .map_err(|e| anyhow::anyhow!("contact law: {e}"))
    }

    fn start_pluviation(&self) -> Result<(Pluviation, World)> {
        let c = &self.cfg;
        let k = &c.pack;
        let params = PluviationParams {
            count: c.particles.count,
            container_width: c.container.width_mm * 1e-3,
            drop_height: k.drop_height_mm * 1e-3,
            curtain_height: k.curtain_height_mm * 1e-3,
            curtain_solid_fraction: k.curtain_solid_fraction,
            orientation_spread: k.orientation_spread_deg.to_radians(),
            friction: k
                .friction_deg
                .unwrap_or(c.contact.friction_deg)
                .to_radians()
                .tan(),
            wall_friction: c.contact.wall_friction_deg.to_radians().tan(),
            rain_damping: 0.0,
            settle_damping: k.settle_local_damping,
            settle_kinetic_ratio: k.settle_kinetic_ratio,
            settle_unbalanced_ratio: k.settle_unbalanced_ratio,
            max_time: k.max_time_s,
            check_every: 100,
            seed: c.seed,
        };
        let shapes = self.mix.shapes().map_err(|e| anyhow::anyhow!("{e}"))?;
        Pluviation::start(
            params,
            &self.mix,
            shapes,
            &self.pack_law(),
            c.run.time_step_safety,
        )
        .map_err(|e| anyhow::anyhow!("pack: {e}"))
    }

    fn pack_law(&self) -> LawSpec {
        self.law.scaled(
            self.cfg.pack.stiffness_scale,
            Some(self.cfg.pack.damping_ratio),
        )
    }

    /// Pluviate to the end; saves pack.json and its pictures. None when stopped on request.
    fn pluviate(
        &self,
        goal: Goal,
        mut world: World,
        mut pl: Pluviation,
    ) -> Result<Option<(World, PackInfo)>> {
        let law = self.pack_law();
        let density = self.mix.density;
        let n = pl.params.count;
        let ok = self.drive(
            goal,
            "master pack",
            &mut world,
            &mut pl,
            &law,
            |s, w, k| {
                s.advance(w, density, k)
                    .map_err(|e| anyhow::anyhow!("pluviation stopped: {e}"))
            },
            |s, _| s.phase == PluviationPhase::Done,
            |s, w| {
                (
                    0.95 * s.progress()
                        + if s.phase == PluviationPhase::Raining {
                            0.0
                        } else {
                            0.05
                        },
                    format!(
                        "{} / {n} in, t = {:.3} s, KE = {:.1e} J/m",
                        s.inserted,
                        w.time,
                        w.kinetic_energy()
                    ),
                )
            },
            |s| Stage::Pack {
                pluviation: s.clone(),
            },
        )?;
        if !ok {
            return Ok(None);
        }
        if !pl.settled {
            self.save_checkpoint(
                goal,
                &world,
                &Stage::Pack {
                    pluviation: pl.clone(),
                },
                &law,
            )?;
            bail!(
                "the master pack did not settle within pack.max_time_s = {} s (KE = {:.2e} J/m, unbalanced-force ratio {:.2e}); continue with `arcdem resume DIR --set pack.max_time_s=…`",
                self.cfg.pack.max_time_s,
                world.kinetic_energy(),
                world.unbalanced_force_ratio()
            );
        }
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
            wall_time_s: self.elapsed(),
            seed: self.cfg.seed,
        };
        SavedWorld::capture("arcdem-pack", &world, &self.mix, &law, info.clone())
            .save(&self.out.join("pack.json"))?;
        write_atomic(
            &self.out.join("pack_summary.json"),
            serde_json::to_string_pretty(&info)?.as_bytes(),
        )?;
        let top = (0..world.particles.len())
            .map(|i| world.particles.pos[i].y + world.bounding_radius(i))
            .fold(0.0, f64::max);
        plots::draw_world(
            &world,
            [0.0, 0.0, width, top],
            Colouring::Size,
            &format!(
                "master pack: {} particles, Δ = {:.3}, θ̄ = {:.1}°",
                info.particles, info.fabric_magnitude, info.fabric_direction_deg
            ),
            &self.out.join("pack.png"),
        )?;
        plots::rose(
            &world.particles.angle,
            12,
            &format!(
                "master pack long axes: Δ = {:.3}, θ̄ = {:.1}°",
                info.fabric_magnitude, info.fabric_direction_deg
            ),
            &self.out.join("pack_rose.png"),
        )?;
        Ok(Some((world, info)))
    }

    fn test_params(&self, dt_world: &World) -> WorldParams {
        WorldParams {
            gravity: Vec2::ZERO,
            dt: dt_world.params.dt,
            local_damping: self.cfg.run.local_damping,
            damping_mode: LocalDamping::All,
            friction: self.cfg.contact.friction_deg.to_radians().tan(),
            skin: self.mix.skin().expect("validated"),
            max_overlap_ratio: 0.5,
            damping_frame: Default::default(),
        }
    }

    fn start_consolidation(
        &self,
        pack: &World,
        pack_info: &PackInfo,
    ) -> Result<(World, Consolidation)> {
        let c = &self.cfg;
        let s = &c.specimen;
        let region = specimen::usable_region(
            pack,
            pack_info.container_width_mm * 1e-3,
            s.margin_mm * 1e-3,
        );
        let mut params = self.test_params(pack);
        let mu_w = c.contact.wall_friction_deg.to_radians().tan();
        let trim = specimen::Trim {
            tilt: s.tilt_angle_deg.to_radians(),
            width: s.width_mm * 1e-3,
            height: s.height_mm * 1e-3,
            wall_friction: mu_w,
        };
        let mut world = specimen::tilt_and_trim(
            pack,
            &region,
            &trim,
            self.law.build().map_err(|e| anyhow::anyhow!("{e}"))?,
            params.clone(),
        )
        .map_err(|e| anyhow::anyhow!("specimen: {e}"))?;
        // the test's time step, from the test's (stiffer) law
        params.dt = c.run.time_step_safety * self.critical_dt(&self.law)?;
        world.params.dt = params.dt;
        let cp = ConsolidationParams {
            pressure: c.test.confining_pressure_kpa * 1e3,
            target_void_ratio: s.target_void_ratio,
            void_ratio_tolerance: s.void_ratio_tolerance,
            compaction_friction: s.compaction_friction_deg.to_radians().tan(),
            friction: c.contact.friction_deg.to_radians().tan(),
            wall_friction: mu_w,
            stress_tolerance: s.stress_tolerance,
            unbalanced_ratio: s.unbalanced_ratio,
            max_mean_speed: s.max_mean_speed_mm_s * 1e-3,
            max_wall_speed: s.max_wall_speed_mm_s * 1e-3,
            relaxation: c.test.servo_relaxation,
            local_damping: c.run.local_damping,
            max_time: s.max_time_s,
            check_every: 100,
        };
        let cons = Consolidation::start(cp, &mut world);
        Ok((world, cons))
    }

    /// Consolidate; saves specimen.json and its pictures. None when stopped on request.
    fn consolidate(
        &self,
        goal: Goal,
        mut world: World,
        mut cons: Consolidation,
    ) -> Result<Option<(World, SpecimenInfo)>> {
        let law = self.law.clone();
        let target = cons.params.target_void_ratio;
        let t0 = cons.start_time;
        let tmax = cons.params.max_time;
        let ok = self.drive(
            goal,
            "consolidation",
            &mut world,
            &mut cons,
            &law,
            |s, w, k| {
                s.advance(w, k)
                    .map_err(|e| anyhow::anyhow!("consolidation stopped: {e}"))
            },
            |s, _| s.phase == ConsolidationPhase::Done,
            |s, w| {
                let q = s.equilibrium(w);
                (
                    ((w.time - t0) / tmax).min(1.0),
                    format!(
                        "{:?}: e = {:.4} (target {target}), wall error {:.2} %, ubf {:.1e}",
                        s.phase,
                        q.void_ratio,
                        100.0 * q.stress_error,
                        q.unbalanced_ratio
                    ),
                )
            },
            |s| Stage::Consolidation {
                consolidation: s.clone(),
            },
        )?;
        if !ok {
            return Ok(None);
        }
        let q = cons.equilibrium(&world);
        if !cons.converged {
            self.save_checkpoint(
                goal,
                &world,
                &Stage::Consolidation {
                    consolidation: cons.clone(),
                },
                &law,
            )?;
            bail!(
                "consolidation did not reach equilibrium within specimen.max_time_s = {} s (void ratio {:.4}, worst wall {:.2} % off σ3, unbalanced-force ratio {:.2e}, mean speed {:.2e} mm/s); continue with `arcdem resume DIR --set specimen.max_time_s=…` or relax the criteria",
                tmax,
                q.void_ratio,
                100.0 * q.stress_error,
                q.unbalanced_ratio,
                q.mean_speed * 1e3
            );
        }
        let c = &self.cfg;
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
            void_ratio_note: void_ratio_note(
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
            consolidation_time_s: world.time - t0,
            time_step_s: world.params.dt,
            wall_time_s: self.elapsed(),
            seed: c.seed,
        };
        if !info.void_ratio_note.is_empty() {
            eprintln!("warning: {}", info.void_ratio_note);
        }
        SavedWorld::capture("arcdem-specimen", &world, &self.mix, &law, info.clone())
            .save(&self.out.join("specimen.json"))?;
        write_atomic(
            &self.out.join("specimen_summary.json"),
            serde_json::to_string_pretty(&info)?.as_bytes(),
        )?;
        let bounds = wall_box(&world);
        plots::draw_world(
            &world,
            bounds,
            Colouring::Orientation,
            &format!(
                "specimen δ = {}°: {} particles, e = {:.3}, Δ = {:.3}, θ̄ = {:.1}° (colour = long-axis angle)",
                info.tilt_angle_deg, info.particles, info.void_ratio, info.fabric_magnitude, info.fabric_direction_deg
            ),
            &self.out.join("specimen.png"),
        )?;
        plots::draw_world(
            &world,
            bounds,
            Colouring::Size,
            &format!("specimen δ = {}°: size classes", info.tilt_angle_deg),
            &self.out.join("specimen_sizes.png"),
        )?;
        plots::rose(
            &world.particles.angle,
            12,
            &format!(
                "specimen δ = {}°: long axes, Δ = {:.3}, θ̄ = {:.1}°",
                info.tilt_angle_deg, info.fabric_magnitude, info.fabric_direction_deg
            ),
            &self.out.join("specimen_rose.png"),
        )?;
        Ok(Some((world, info)))
    }

    fn shear(
        &self,
        goal: Goal,
        mut world: World,
        spec: SpecimenInfo,
        resumed: Option<Biaxial>,
    ) -> Result<Outcome> {
        let c = &self.cfg;
        let t = &c.test;
        let law = self.law.clone();
        let mut bx = match resumed {
            Some(b) => b,
            None => {
                let boundary = Boundary::parse(&t.boundary).expect("validated");
                let pressure = t.confining_pressure_kpa * 1e3;
                let size = self.mix.mean_size().map_err(|e| anyhow::anyhow!("{e}"))?;
                let rate = if t.axial_strain_rate > 0.0 {
                    t.axial_strain_rate
                } else {
                    BiaxialParams::strain_rate_for(
                        t.inertial_number,
                        pressure,
                        self.mix.density,
                        size,
                    )
                };
                let params = BiaxialParams {
                    boundary,
                    pressure,
                    max_axial_strain: t.max_axial_strain,
                    strain_rate: rate,
                    ramp_strain: t.ramp_strain,
                    relaxation: t.servo_relaxation,
                    local_damping: t.local_damping.unwrap_or(c.run.local_damping),
                    record_strain: t.record_strain,
                    mean_size: size,
                    density: self.mix.density,
                    friction: c.contact.friction_deg.to_radians().tan(),
                    wall_friction: c.contact.wall_friction_deg.to_radians().tan(),
                };
                Biaxial::start(params, &mut world)
            }
        };
        let spec2 = spec.clone();
        let out = self.out.clone();
        let ok = self.drive(
            goal,
            "shearing",
            &mut world,
            &mut bx,
            &law,
            |s, w, k| {
                s.advance(w, k)
                    .map_err(|e| anyhow::anyhow!("shearing stopped: {e}"))
            },
            |s, _| s.done,
            |s, w| {
                let r = s.records.last().copied();
                (
                    s.progress(w),
                    match r {
                        Some(r) => format!(
                            "ε1 = {:.2} %, σ1/σ3 = {:.3}, εv = {:.2} %",
                            100.0 * s.axial_strain(w),
                            r.stress_ratio,
                            100.0 * r.volumetric_strain
                        ),
                        None => String::new(),
                    },
                )
            },
            |s| Stage::Shear {
                specimen: spec2.clone(),
                biaxial: s.clone(),
            },
        )?;
        write_history(&out.join("history.csv"), &bx)?;
        if !ok {
            return Ok(Outcome::Stopped(world.step_index));
        }
        let summary = summary(c, &spec, &bx, &world, self.elapsed());
        write_atomic(
            &out.join("summary.json"),
            serde_json::to_string_pretty(&summary)?.as_bytes(),
        )?;
        let pts: Vec<(f64, f64, f64)> = bx
            .records
            .iter()
            .map(|r| {
                (
                    100.0 * r.axial_strain,
                    r.stress_ratio,
                    100.0 * r.volumetric_strain,
                )
            })
            .collect();
        plots::curves(
            &[(format!("δ = {}°, {}", spec.tilt_angle_deg, t.boundary), pts)],
            &format!(
                "biaxial test, σ3 = {} kPa, e0 = {:.3}, φp = {:.1}°",
                t.confining_pressure_kpa,
                spec.void_ratio,
                summary["peak_friction_angle_wall_deg"]
                    .as_f64()
                    .unwrap_or(f64::NAN)
            ),
            None,
            &out.join("curves.png"),
        )?;
        plots::draw_world(
            &world,
            wall_box(&world),
            Colouring::Orientation,
            &format!(
                "after shearing to ε1 = {:.1} %",
                100.0 * bx.axial_strain(&world)
            ),
            &out.join("final.png"),
        )?;
        let _ = std::fs::remove_file(out.join(CHECKPOINT));
        Ok(Outcome::Run(summary))
    }
}

/// The box [x0, y0, x1, y1] (m) enclosed by a specimen's four walls, for pictures.
fn wall_box(world: &World) -> [f64; 4] {
    use arcdem_core::measure::{BOTTOM, LEFT, RIGHT, TOP};
    let w = &world.walls;
    [
        w[LEFT].point.x,
        w[BOTTOM].point.y,
        w[RIGHT].point.x,
        w[TOP].point.y,
    ]
}

/// Width (axial strain) of the running mean behind the smoothed peak in summary.json.
pub const SMOOTHING_WINDOW_STRAIN: f64 = 0.005;

/// history.csv: one row per record; units in the column names.
pub const HISTORY_COLUMNS: [&str; 22] = [
    "step",
    "time_s",
    "axial_strain",
    "volumetric_strain",
    "sigma1_wall_kpa",
    "sigma3_wall_kpa",
    "stress_ratio_wall",
    "void_ratio",
    "coordination_number",
    "inertial_number",
    "unbalanced_force_ratio",
    "width_mm",
    "height_mm",
    "sigma_bottom_kpa",
    "sigma_top_kpa",
    "sigma_left_kpa",
    "sigma_right_kpa",
    "shear_bottom_n_per_m",
    "shear_top_n_per_m",
    "shear_left_n_per_m",
    "shear_right_n_per_m",
    "damping_power_ratio",
];

fn write_history(path: &Path, b: &Biaxial) -> Result<()> {
    let rows: Vec<Vec<String>> = b
        .records
        .iter()
        .map(|r| {
            vec![
                r.step.to_string(),
                format!("{:.6e}", r.time),
                format!("{:.6e}", r.axial_strain),
                format!("{:.6e}", r.volumetric_strain),
                format!("{:.4}", r.sigma1 * 1e-3),
                format!("{:.4}", r.sigma3 * 1e-3),
                format!("{:.5}", r.stress_ratio),
                format!("{:.5}", r.void_ratio),
                format!("{:.4}", r.coordination_number),
                format!("{:.4e}", r.inertial_number),
                format!("{:.4e}", r.unbalanced_ratio),
                format!("{:.5}", r.width * 1e3),
                format!("{:.5}", r.height * 1e3),
                format!("{:.4}", r.wall_stress[0] * 1e-3),
                format!("{:.4}", r.wall_stress[1] * 1e-3),
                format!("{:.4}", r.wall_stress[2] * 1e-3),
                format!("{:.4}", r.wall_stress[3] * 1e-3),
                format!("{:.4e}", r.wall_shear[0]),
                format!("{:.4e}", r.wall_shear[1]),
                format!("{:.4e}", r.wall_shear[2]),
                format!("{:.4e}", r.wall_shear[3]),
                format!("{:.4e}", r.damping_power_ratio),
            ]
        })
        .collect();
    write_atomic(path, &csv_bytes(&HISTORY_COLUMNS, &rows)?)
}

fn summary(
    c: &Config,
    spec: &SpecimenInfo,
    b: &Biaxial,
    world: &World,
    wall: f64,
) -> serde_json::Value {
    let peak = b.peak();
    let (k, r) = peak.unwrap_or((0, f64::NAN));
    let (ks, rs) = b
        .smoothed_peak(SMOOTHING_WINDOW_STRAIN)
        .unwrap_or((0, f64::NAN));
    let rec = &b.records;
    let max_i = rec
        .iter()
        .skip(1)
        .map(|r| r.inertial_number)
        .fold(0.0, f64::max);
    let servo_err = rec
        .iter()
        .skip(1)
        .map(|x| (x.sigma3 - b.params.pressure).abs() / b.params.pressure)
        .fold(0.0, f64::max);
    let last = rec.last().copied();
    let tail: Vec<f64> = rec
        .iter()
        .filter(|x| x.axial_strain >= 0.9 * b.params.max_axial_strain)
        .map(|x| x.stress_ratio)
        .collect();
    let residual = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
    let min_ev = rec
        .iter()
        .map(|x| x.volumetric_strain)
        .fold(f64::NEG_INFINITY, f64::max);
    let quasi = max_i < QUASI_STATIC_INERTIAL_NUMBER;
    let imbalance: Vec<f64> = rec
        .iter()
        .skip(1)
        .map(|x| x.vertical_imbalance().abs())
        .collect();
    let max_imb = imbalance.iter().copied().fold(0.0, f64::max);
    let mean_imb = imbalance.iter().sum::<f64>() / imbalance.len().max(1) as f64;
    let mean_damping = rec
        .iter()
        .skip(1)
        .map(|x| x.damping_power_ratio)
        .sum::<f64>()
        / (rec.len().max(2) - 1) as f64;
    serde_json::json!({
        "peak_stress_ratio_wall": r,
        "peak_friction_angle_wall_deg": friction_angle(r).to_degrees(),
        "axial_strain_at_peak_wall": rec.get(k).map(|x| x.axial_strain),
        "peak_stress_ratio_wall_smoothed": rs,
        "peak_friction_angle_wall_smoothed_deg": friction_angle(rs).to_degrees(),
        "axial_strain_at_smoothed_peak_wall": rec.get(ks).map(|x| x.axial_strain),
        "smoothing_window_strain": SMOOTHING_WINDOW_STRAIN,
        "mean_damping_power_ratio": mean_damping,
        "residual_stress_ratio_wall": residual,
        "max_contraction_volumetric_strain": min_ev,
        "final_volumetric_strain": last.map(|x| x.volumetric_strain),
        "initial_void_ratio": spec.void_ratio,
        "final_void_ratio": last.map(|x| x.void_ratio),
        "particles": world.particles.len(),
        "boundary": b.params.boundary.name(),
        // the specimen's own δ: a loaded specimen.file keeps the δ it was cut at, whatever
        // specimen.tilt_angle_deg says
        "tilt_angle_deg": spec.tilt_angle_deg,
        "confining_pressure_kpa": c.test.confining_pressure_kpa,
        "initial_fabric_direction_deg": spec.fabric_direction_deg,
        "initial_fabric_magnitude": spec.fabric_magnitude,
        "initial_width_mm": spec.width_mm,
        "initial_height_mm": spec.height_mm,
        "axial_strain_rate_per_s": b.params.strain_rate,
        "platen_speed_mm_s": b.platen_speed * 1e3,
        "max_inertial_number": max_i,
        "quasi_static": quasi,
        "quasi_static_note": if quasi {
            format!("the inertial number stayed below {QUASI_STATIC_INERTIAL_NUMBER} (max {max_i:.2e})")
        } else {
            format!("NOT quasi-static: the inertial number reached {max_i:.2e} > {QUASI_STATIC_INERTIAL_NUMBER}; lower test.inertial_number")
        },
        "max_sigma3_servo_error": servo_err,
        "max_vertical_wall_imbalance": max_imb,
        "mean_vertical_wall_imbalance": mean_imb,
        "max_axial_strain": b.params.max_axial_strain,
        "records": rec.len(),
        "steps": world.step_index,
        "time_step_s": world.params.dt,
        "wall_time_s": wall,
        "seed": c.seed,
    })
}

/// Why a consolidated specimen's void ratio `e` missed `target` ± `tol`, and what to change.
fn void_ratio_note(e: f64, target: f64, tol: f64, compaction: Option<f64>) -> String {
    if (e - target).abs() <= tol {
        String::new()
    } else if e < target {
        format!(
            "the consolidated specimen's void ratio {e:.4} is below the target {target} − {tol}{}: the trimmed specimen was denser than the target under σ3 already at the full friction, and consolidation can only compact. Pluviate a looser master pack (a higher pack.friction_deg, a larger pack.curtain_solid_fraction, a smaller pack.drop_height_mm) or change specimen.target_void_ratio",
            compaction.map(|c| format!(" (friction restored at {c:.4})")).unwrap_or_default()
        )
    } else {
        format!(
            "the consolidated specimen's void ratio {e:.4} is above the target {target} + {tol}: lower specimen.compaction_friction_deg"
        )
    }
}
