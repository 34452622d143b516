//! State checks after each step: non-finite values, escapes through a wall, runaway overlaps.

use super::World;
use crate::boundary::Wall;
use crate::math::Vec2;

/// The other side of a contact: a particle or a wall.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Contactee {
    /// Particle id.
    Particle(usize),
    /// Wall index.
    Wall(usize),
}

impl std::fmt::Display for Contactee {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Contactee::Particle(j) => write!(f, "particle {j}"),
            Contactee::Wall(w) => write!(f, "wall {w}"),
        }
    }
}

/// A run that has to stop: the message names the step and the particle or wall.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SimError {
    /// A position, velocity or force became NaN or infinite.
    #[error("step {step}: particle {particle} has a non-finite {what}")]
    NonFinite {
        /// step index
        step: u64,
        /// particle index
        particle: usize,
        /// which quantity
        what: &'static str,
    },
    /// A particle's centroid crossed a wall.
    #[error("step {step}: particle {particle} escaped through wall {wall}")]
    Escaped {
        /// step index
        step: u64,
        /// particle index
        particle: usize,
        /// wall index
        wall: usize,
    },
    /// More contact geometries failed (an overlap whose outline crossings could not be paired
    /// or held: the contact carried no force that step) than the world allows.
    #[error("step {step}: {count} contact geometries have failed in this run (allowed: {allowed}), the latest between particle {particle} and {other}; the contact forces are no longer trustworthy")]
    GeometryFailures {
        /// step index
        step: u64,
        /// failures so far
        count: u64,
        /// the bound ([`crate::WorldParams::max_geometry_failures`])
        allowed: u64,
        /// a particle of a failed contact of this step
        particle: usize,
        /// the other side of it
        other: Contactee,
    },
    /// The flexible membrane cannot be built or followed.
    #[error("step {step}: {why}")]
    Membrane {
        /// step index
        step: u64,
        /// what is wrong
        why: String,
    },
    /// A mask cannot be set up or redefined.
    #[error("step {step}: {why}")]
    Mask {
        /// step index
        step: u64,
        /// what is wrong
        why: String,
    },
    /// An overlap grew beyond the allowed fraction of the smaller particle's half-width.
    #[error("step {step}: runaway overlap {ratio:.3} × half-width at particle {particle} (time step too large or stiffness too low?)")]
    RunawayOverlap {
        /// step index
        step: u64,
        /// one particle of the contact
        particle: usize,
        /// depth / half-width
        ratio: f64,
    },
}

/// The first non-finite particle and the first particle beyond a wall (lowest ids), or none
/// (`usize::MAX`, so that merging two scans is two minima: the scan is folded once per particle).
#[derive(Clone, Copy, Debug)]
pub(super) struct StateScan {
    non_finite: usize,
    escaped: usize,
}

impl Default for StateScan {
    fn default() -> Self {
        StateScan {
            non_finite: usize::MAX,
            escaped: usize::MAX,
        }
    }
}

impl StateScan {
    /// Particle `i` alone.
    #[inline]
    pub(super) fn of(
        i: usize,
        pos: Vec2,
        vel: Vec2,
        omega: f64,
        angle: f64,
        walls: &[Wall],
    ) -> Self {
        let finite = pos.is_finite() && vel.is_finite() && omega.is_finite() && angle.is_finite();
        let escaped = walls.iter().any(|w| w.distance(pos) < 0.0);
        StateScan {
            non_finite: if finite { usize::MAX } else { i },
            escaped: if escaped { i } else { usize::MAX },
        }
    }

    /// The first of each over two scans (independent of the order of merging).
    #[inline]
    pub(super) fn merge(a: Self, b: Self) -> Self {
        StateScan {
            non_finite: a.non_finite.min(b.non_finite),
            escaped: a.escaped.min(b.escaped),
        }
    }

    /// The first non-finite particle, if any.
    pub(super) fn non_finite(&self) -> Option<usize> {
        (self.non_finite != usize::MAX).then_some(self.non_finite)
    }

    /// The first particle beyond a wall, if any.
    pub(super) fn escaped(&self) -> Option<usize> {
        (self.escaped != usize::MAX).then_some(self.escaped)
    }
}

impl World {
    /// Scan the state for a non-finite particle and a particle beyond a wall (the first of
    /// each, by id). [`World::step`] gets the same scan from the integration pass.
    #[cfg(test)]
    pub(super) fn scan_state(&self) -> StateScan {
        use rayon::prelude::*;
        let p = &self.particles;
        (0..p.len())
            .into_par_iter()
            .with_min_len(super::MIN_CHUNK)
            .map(|i| StateScan::of(i, p.pos[i], p.vel[i], p.omega[i], p.angle[i], &self.walls))
            .reduce(StateScan::default, StateScan::merge)
    }

    #[cfg(test)]
    pub(super) fn check_state(&self) -> Result<(), SimError> {
        self.check_scanned(self.scan_state())
    }

    /// The state checks after a step, given the scan of its particles.
    pub(super) fn check_scanned(&self, scan: StateScan) -> Result<(), SimError> {
        let p = &self.particles;
        let step = self.step_index;
        if let Some(i) = scan.non_finite() {
            let what = if !p.force[i].is_finite() {
                "force"
            } else if !p.vel[i].is_finite() {
                "velocity"
            } else {
                "position"
            };
            return Err(SimError::NonFinite {
                step,
                particle: i,
                what,
            });
        }
        let walls = &self.walls;
        if let Some(i) = scan.escaped() {
            let w = walls
                .iter()
                .position(|w| w.distance(p.pos[i]) < 0.0)
                .unwrap_or(0);
            return Err(SimError::Escaped {
                step,
                particle: i,
                wall: w,
            });
        }
        if self.geometry_failures > self.params.max_geometry_failures {
            if let Some((particle, other)) = self.first_failure_now {
                return Err(SimError::GeometryFailures {
                    step,
                    count: self.geometry_failures,
                    allowed: self.params.max_geometry_failures,
                    particle,
                    other,
                });
            }
        }
        if self.max_depth_ratio.0 > self.params.max_overlap_ratio {
            return Err(SimError::RunawayOverlap {
                step,
                particle: self.max_depth_ratio.1,
                ratio: self.max_depth_ratio.0,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::law::LawSpec;
    use crate::shape::Polyarc;
    use crate::{Vec2, WorldParams};

    #[test]
    fn the_scan_names_the_lowest_ids_in_any_merge_order() {
        let wall = crate::boundary::Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.0);
        let walls = [wall];
        let ok = Vec2::new(0.0, 1.0);
        let scan = |i: usize, pos: Vec2, vel: Vec2| StateScan::of(i, pos, vel, 0.0, 0.0, &walls);
        let parts = [
            scan(7, Vec2::new(0.0, -1.0), ok),          // beyond the wall
            scan(3, ok, Vec2::new(f64::NAN, 0.0)),      // non-finite
            scan(5, Vec2::new(0.0, -2.0), ok),          // beyond the wall
            scan(9, ok, Vec2::new(0.0, f64::INFINITY)), // non-finite
            scan(1, ok, ok),                            // healthy
        ];
        let none = StateScan::default();
        assert_eq!((none.non_finite(), none.escaped()), (None, None));
        assert_eq!(parts[4].non_finite(), None);
        assert_eq!(parts[4].escaped(), None);
        let forward = parts.iter().fold(none, |a, &b| StateScan::merge(a, b));
        let backward = parts
            .iter()
            .rev()
            .fold(none, |a, &b| StateScan::merge(b, a));
        for s in [forward, backward] {
            assert_eq!(s.non_finite(), Some(3));
            assert_eq!(s.escaped(), Some(5));
        }
    }

    #[test]
    fn too_many_failed_geometries_stop_the_run_naming_the_pair_and_step() {
        let params = WorldParams {
            max_geometry_failures: 3,
            ..Default::default()
        };
        let mut w = World::new(
            vec![Polyarc::disc(1e-3).unwrap()],
            LawSpec::default().build().unwrap(),
            params,
        );
        w.add_particle(0, Vec2::ZERO, 0.0, 7800.0);
        w.add_particle(0, Vec2::new(0.01, 0.0), 0.0, 7800.0);
        w.step().unwrap();
        assert_eq!(w.geometry_failures(), 0, "a healthy step loses nothing");
        // three failures are allowed; the fourth, in step 2, stops the run
        w.geometry_failures = 3;
        w.first_failure_now = Some((0, Contactee::Particle(1)));
        w.check_state().unwrap();
        w.geometry_failures = 4;
        let e = w.check_state().unwrap_err();
        assert!(
            matches!(
                e,
                SimError::GeometryFailures {
                    count: 4,
                    particle: 0,
                    other: Contactee::Particle(1),
                    ..
                }
            ),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains("step 1") && msg.contains("particle 0 and particle 1"),
            "{msg}"
        );
    }
}
