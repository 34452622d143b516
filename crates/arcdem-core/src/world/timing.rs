//! Wall-clock time per stage of [`World::step`], when asked for ([`World::set_phase_timing`]):
//! where a step's time goes, and which stages gain from a second thread
//! (docs/performance.md, "Eighth round"). Reading the clock changes nothing in the state.

use super::World;
use serde::ser::{Serialize, SerializeMap, Serializer};
use std::time::Instant;

/// The stages of [`World::step`], in its order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepStage {
    /// Body frame → world frame: the world arcs and the motion bounds (`place_arcs`; ≈ 0 for
    /// a world of discs).
    PlaceArcs,
    /// The neighbour list's displacement check, and its rebuilds when due.
    Neighbours,
    /// The pair pass: narrow phase and contact law of every candidate pair. In a world of
    /// discs, the fused sweep (`fused.rs`): the pairs and the force sums and integration of
    /// every particle not deferred.
    Pairs,
    /// The particle–wall contacts and each wall's sums; in a world of discs, with the wall
    /// motion (taken first there).
    Walls,
    /// Wall motion, then each particle's force sum and integration (and the state scan). In a
    /// world of discs, the deferred particles of the sweep and its end (the state swapped in).
    Integrate,
    /// The state checks on the scan (non-finite, escape, geometry failures, runaway overlap).
    Checks,
}

impl StepStage {
    /// Every stage, in step order.
    pub const ALL: [StepStage; 6] = [
        StepStage::PlaceArcs,
        StepStage::Neighbours,
        StepStage::Pairs,
        StepStage::Walls,
        StepStage::Integrate,
        StepStage::Checks,
    ];

    /// The stage's name (its JSON key).
    pub fn name(self) -> &'static str {
        match self {
            StepStage::PlaceArcs => "place_arcs",
            StepStage::Neighbours => "neighbours",
            StepStage::Pairs => "pairs",
            StepStage::Walls => "walls",
            StepStage::Integrate => "integrate",
            StepStage::Checks => "checks",
        }
    }
}

/// Seconds per stage, in step order ([`StepStage::ALL`]); serialised as an object keyed by the
/// stages' names, in that order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageSeconds(pub [f64; 6]);

impl StageSeconds {
    /// The time of one stage (s).
    pub fn get(&self, stage: StepStage) -> f64 {
        self.0[stage as usize]
    }

    /// The sum over the stages (s).
    pub fn sum(&self) -> f64 {
        self.0.iter().sum()
    }
}

impl Serialize for StageSeconds {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(6))?;
        for stage in StepStage::ALL {
            map.serialize_entry(stage.name(), &self.get(stage))?;
        }
        map.end()
    }
}

/// The time spent in each stage of [`World::step`], summed over `steps` steps. Wall-clock time
/// of the calling thread: a parallel stage counts from its start to its last thread's end (its
/// joins included), as the step waits for it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Each stage's total (s).
    pub totals: StageSeconds,
    /// Steps timed.
    pub steps: u64,
}

impl PhaseTimes {
    /// Each stage's mean time per step (s; zeros before any step).
    pub fn per_step(&self) -> StageSeconds {
        let n = self.steps.max(1) as f64;
        StageSeconds(self.totals.0.map(|t| t / n))
    }
}

/// The clock of one step: `lap(stage)` adds the time since the previous lap to that stage.
/// Off (no clock read) when the world's timing is off.
pub(super) struct Laps(Option<Instant>);

impl Laps {
    pub(super) fn start(world: &World) -> Laps {
        Laps(world.phase_times.is_some().then(Instant::now))
    }

    /// The time since the previous lap (s; `None` when timing is off), the clock restarted:
    /// for a stage timed while the world is borrowed, added later with [`Laps::add`].
    #[inline]
    pub(super) fn split(&mut self) -> Option<f64> {
        let t0 = self.0?;
        let t1 = Instant::now();
        self.0 = Some(t1);
        Some((t1 - t0).as_secs_f64())
    }

    /// Add a [`Laps::split`] to a stage.
    #[inline]
    pub(super) fn add(world: &mut World, stage: StepStage, split: Option<f64>) {
        if let (Some(dt), Some(times)) = (split, world.phase_times.as_mut()) {
            times.totals.0[stage as usize] += dt;
        }
    }

    #[inline]
    pub(super) fn lap(&mut self, world: &mut World, stage: StepStage) {
        let split = self.split();
        Laps::add(world, stage, split);
    }
}

impl World {
    /// Time each stage of every step from now on (`true`, the totals restarted from zero) or
    /// stop timing (`false`). Off by default.
    pub fn set_phase_timing(&mut self, on: bool) {
        self.phase_times = on.then(PhaseTimes::default);
    }

    /// The stages' times since timing was switched on; `None` when it is off.
    pub fn phase_times(&self) -> Option<&PhaseTimes> {
        self.phase_times.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The JSON keys are the stages' names in step order, and a mean is the total over the
    /// steps.
    #[test]
    fn stage_seconds_serialise_in_step_order() {
        let t = PhaseTimes {
            totals: StageSeconds([6.0, 5.0, 4.0, 3.0, 2.0, 1.0]),
            steps: 2,
        };
        let json = serde_json::to_string(&t.per_step()).unwrap();
        assert_eq!(
            json,
            r#"{"place_arcs":3.0,"neighbours":2.5,"pairs":2.0,"walls":1.5,"integrate":1.0,"checks":0.5}"#
        );
        assert_eq!(t.per_step().sum(), 10.5);
    }
}
