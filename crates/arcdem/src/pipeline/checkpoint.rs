//! Checkpoints and the resume policy: what a checkpoint holds (the stage under way and the
//! world), where a resumed run picks up ([`ResumePoint`]), and which config keys
//! `arcdem resume --set` may change there ([`resumable`]; the rest are refused before anything
//! is written). The rules are documented for users in docs/cli.md (*arcdem resume*).

use super::{Goal, Pipeline};
use crate::config;
use crate::files::SavedWorld;
use crate::report::SpecimenInfo;
use anyhow::{bail, Result};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::protocol::{Biaxial, Consolidation, Pluviation, Pouring};
use arcdem_core::World;
use serde::{Deserialize, Serialize};

/// The checkpoint's file name in a run folder.
pub const CHECKPOINT: &str = "checkpoint.json";

/// The stage a checkpoint was taken in (with its state). Built only when a checkpoint is
/// written, so the size difference of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "stage", rename_all = "snake_case")]
pub enum StageState {
    /// Pouring the master pack.
    Pack { pluviation: Pluviation },
    /// Consolidating the specimen.
    Consolidation { consolidation: Consolidation },
    /// Shearing the specimen (with its consolidation report, for the summary).
    Shear {
        specimen: SpecimenInfo,
        biaxial: Biaxial,
    },
}

/// The `info` of a checkpoint file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckpointInfo {
    pub goal: Goal,
    pub wall_time_s: f64,
    pub stage: StageState,
}

/// A stage of the pipeline as the driver sees it: the library's stage, its labels, and its
/// checkpoint form.
pub trait PipelineStage: arcdem_core::protocol::Stage {
    /// Label of the progress bar.
    const LABEL: &'static str;
    /// What stopped when the stage fails ("… stopped: reason").
    const ACTION: &'static str;
    /// The checkpoint form of the stage now.
    fn snapshot(&self) -> StageState;
    /// The law the world runs with now, when the stage changes it (a pack being stiffened);
    /// None: the law the stage was started with.
    fn law_now(&self) -> Option<LawSpec> {
        None
    }
}

impl PipelineStage for Pouring {
    const LABEL: &'static str = "master pack";
    const ACTION: &'static str = "pluviation";
    fn snapshot(&self) -> StageState {
        StageState::Pack {
            pluviation: self.pluviation.clone(),
        }
    }
    fn law_now(&self) -> Option<LawSpec> {
        self.pluviation.law_now()
    }
}

impl PipelineStage for Consolidation {
    const LABEL: &'static str = "consolidation";
    const ACTION: &'static str = "consolidation";
    fn snapshot(&self) -> StageState {
        StageState::Consolidation {
            consolidation: self.clone(),
        }
    }
}

/// A shear with the specimen report its summary needs, and where its ParaView snapshots go.
pub struct Shearing {
    pub specimen: SpecimenInfo,
    pub biaxial: Biaxial,
    pub out: std::path::PathBuf,
    /// The axial strains of the localisation pictures still to draw (ascending), and the grid
    /// cells across the height.
    pub fields: Vec<f64>,
    pub grid_cells: usize,
}

impl arcdem_core::protocol::Stage for Shearing {
    fn advance(
        &mut self,
        world: &mut World,
        steps: u64,
    ) -> Result<(), arcdem_core::protocol::StageError> {
        let target = world.step_index + steps;
        loop {
            if self.biaxial.snapshot_due {
                let b = &self.biaxial;
                let k = b.snapshot_strains.len() - 1;
                crate::vtk::write_snapshot(&self.out, k, world, b, &b.snapshot_strains).map_err(
                    |e| arcdem_core::protocol::StageError::Unreachable(format!("{e:#}")),
                )?;
                self.biaxial.snapshot_due = false;
            }
            // localisation pictures once their strain is passed (the rest at the end)
            let eps = self.biaxial.axial_strain(world);
            while let Some(&e) = self.fields.first() {
                if !(eps >= e - 1e-12 || self.biaxial.done) {
                    break;
                }
                self.fields.remove(0);
                crate::report::localisation_pictures(
                    &self.out,
                    world,
                    &self.biaxial,
                    self.grid_cells,
                    e,
                )
                .map_err(|e| arcdem_core::protocol::StageError::Unreachable(format!("{e:#}")))?;
                if self.biaxial.done {
                    self.fields.clear(); // one set at the end
                }
            }
            if self.biaxial.done || world.step_index >= target {
                return Ok(());
            }
            self.biaxial.advance(world, target - world.step_index)?;
        }
    }
    fn is_done(&self) -> bool {
        self.biaxial.done && !self.biaxial.snapshot_due
    }
    fn report(&self, world: &World) -> arcdem_core::protocol::Progress {
        arcdem_core::protocol::Stage::report(&self.biaxial, world)
    }
}

impl PipelineStage for Shearing {
    const LABEL: &'static str = "shearing";
    const ACTION: &'static str = "shearing";
    fn snapshot(&self) -> StageState {
        StageState::Shear {
            specimen: self.specimen.clone(),
            biaxial: self.biaxial.clone(),
        }
    }
}

/// Where a resumed run picks up: the stage its checkpoint stopped in, or, with no checkpoint,
/// the last thing it saved (a run stopped between a stage's end and the next stage's first
/// checkpoint goes on from its `specimen.json` or `pack.json`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResumePoint {
    Pouring,
    /// The pack's stiffening at rest has begun: its target law is fixed.
    Stiffening,
    Poured,
    Consolidating,
    Consolidated,
    Shearing,
}

impl ResumePoint {
    pub fn of(stage: &StageState) -> Self {
        match stage {
            StageState::Pack { pluviation } if pluviation.stiffening_start.is_some() => {
                ResumePoint::Stiffening
            }
            StageState::Pack { .. } => ResumePoint::Pouring,
            StageState::Consolidation { .. } => ResumePoint::Consolidating,
            StageState::Shear { .. } => ResumePoint::Shearing,
        }
    }

    /// "this run …, which fixes …"
    fn describe(self) -> &'static str {
        match self {
            ResumePoint::Pouring => "stopped while pouring the master pack",
            ResumePoint::Stiffening => "stopped while stiffening its master pack at rest",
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
pub fn resumable(point: ResumePoint, key: &str) -> bool {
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
        "test.time_step_safety",
        "test.membrane_probe_ratio",
        "test.membrane_interval_steps",
        "test.membrane_hold_max_time_s",
        "run.vtk_interval_strain",
        "localisation.strains",
        "localisation.grid_cells",
    ];
    // what only the consolidation and later stages read (not the law: the pack has been
    // stiffened to it, and a specimen trimmed with another would start pre-stressed)
    let after_pack = || {
        one_of(&["run.time_step_safety", "run.local_damping"])
            || (key.starts_with("specimen.") && key != "specimen.file")
            || key.starts_with("test.")
    };
    let settle_limits = [
        "pack.max_time_s",
        "pack.settle_kinetic_ratio",
        "pack.settle_unbalanced_ratio",
    ];
    match point {
        ResumePoint::Shearing => false,
        ResumePoint::Consolidated => one_of(&shear_only) || key.starts_with("masks."),
        ResumePoint::Consolidating => {
            one_of(&shear_only)
                || key.starts_with("masks.")
                || one_of(&[
                    "specimen.max_time_s",
                    "specimen.stress_tolerance",
                    "specimen.unbalanced_ratio",
                    "specimen.max_mean_speed_mm_s",
                ])
        }
        ResumePoint::Poured => after_pack(),
        ResumePoint::Stiffening => one_of(&settle_limits) || after_pack(),
        ResumePoint::Pouring => {
            one_of(&settle_limits)
                || one_of(&[
                    "pack.stiffness_scale",
                    "pack.damping_ratio",
                    "pack.stiffening_time_s",
                ])
                || key.starts_with("contact.law.")
                || after_pack()
        }
    }
}

impl Pipeline {
    /// Write `checkpoint.json` (atomically) for `stage` in `world`.
    pub(super) fn save_checkpoint(
        &self,
        goal: Goal,
        world: &World,
        stage: StageState,
        law: &LawSpec,
    ) -> Result<()> {
        let info = CheckpointInfo {
            goal,
            wall_time_s: self.elapsed(),
            stage,
        };
        SavedWorld::capture("arcdem-checkpoint", world, &self.mix, law, info)
            .save(&self.out.join(CHECKPOINT))
    }

    /// Check a resume's changed keys (`self.changed`) against what the run has computed, before
    /// the run folder's config.toml is replaced, so that a refused change leaves the folder as
    /// it was. `pending` is the checkpoint's stage and world, if any.
    pub(super) fn check_changes(
        &self,
        goal: Goal,
        pending: Option<&(StageState, World)>,
    ) -> Result<()> {
        // A saved specimen.json or pack.json in the folder is what the run computed, unless its
        // config named a file to load instead (then the folder holds no such file of its own,
        // or its own config had no name there).
        let saved = |name: &str, key: &str, named: &str| {
            self.out.join(name).is_file()
                && (named.is_empty() || self.changed.iter().any(|k| k == key))
        };
        let point = match pending {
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
        if let Some((StageState::Shear { biaxial, .. }, world)) = pending {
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
        Ok(())
    }
}
