//! Wall-clock time per stage of [`World::step`], when asked for ([`World::set_phase_timing`]):
//! where a step's time goes, and which stages gain from a second thread
//! (docs/performance.md, "Eighth round"). Reading the clock changes nothing in the state.

use super::World;
use serde::Serialize;
use std::time::Instant;

/// Seconds spent in each stage of [`World::step`], summed over `steps` steps, in the step's
/// order. Wall-clock time of the calling thread: a parallel stage counts from its start to
/// its last thread's end (its joins included), as the step waits for it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTimes {
    /// Body frame → world frame: the world arcs and the motion bounds (`place_arcs`).
    pub place_arcs: f64,
    /// The neighbour list's displacement check, and its rebuilds when due.
    pub neighbours: f64,
    /// The pair pass: narrow phase and contact law of every candidate pair.
    pub pairs: f64,
    /// The particle–wall contacts and each wall's sums.
    pub walls: f64,
    /// Wall motion, then each particle's force sum and integration (and the state scan).
    pub integrate: f64,
    /// The state checks on the scan (non-finite, escape, geometry failures, runaway overlap).
    pub checks: f64,
    /// Steps timed (not serialised: the JSON of a mean per step is the six stages).
    #[serde(skip)]
    pub steps: u64,
}

impl PhaseTimes {
    /// The stages' names, in step order (their JSON keys).
    pub const NAMES: [&'static str; 6] = [
        "place_arcs",
        "neighbours",
        "pairs",
        "walls",
        "integrate",
        "checks",
    ];

    /// The stages' totals in step order (s).
    pub fn totals(&self) -> [f64; 6] {
        [
            self.place_arcs,
            self.neighbours,
            self.pairs,
            self.walls,
            self.integrate,
            self.checks,
        ]
    }

    /// The mean time of each stage per step (s; zeros before any step), `steps` kept.
    pub fn per_step(&self) -> PhaseTimes {
        let mut out = *self;
        let n = self.steps.max(1) as f64;
        for (k, t) in self.totals().into_iter().enumerate() {
            *out.slot(k) = t / n;
        }
        out
    }

    fn slot(&mut self, k: usize) -> &mut f64 {
        match k {
            0 => &mut self.place_arcs,
            1 => &mut self.neighbours,
            2 => &mut self.pairs,
            3 => &mut self.walls,
            4 => &mut self.integrate,
            _ => &mut self.checks,
        }
    }
}

/// The clock of one step: `lap(k)` adds the time since the previous lap to stage k. Off (no
/// clock read) when the world's timing is off.
pub(super) struct Laps(Option<Instant>);

impl Laps {
    pub(super) fn start(world: &World) -> Laps {
        Laps(world.phase_times.is_some().then(Instant::now))
    }

    #[inline]
    pub(super) fn lap(&mut self, world: &mut World, stage: usize) {
        if let (Some(t0), Some(times)) = (self.0, world.phase_times.as_mut()) {
            let t1 = Instant::now();
            *times.slot(stage) += (t1 - t0).as_secs_f64();
            self.0 = Some(t1);
        }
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
