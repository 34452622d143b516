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

/// The first non-finite particle and the first particle beyond a wall (lowest ids), or none.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct StateScan {
    pub(super) non_finite: Option<usize>,
    pub(super) escaped: Option<usize>,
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
        StateScan {
            non_finite: (!finite).then_some(i),
            escaped: walls.iter().any(|w| w.distance(pos) < 0.0).then_some(i),
        }
    }

    /// The first of each over two scans (independent of the order of merging).
    #[inline]
    pub(super) fn merge(a: Self, b: Self) -> Self {
        let first = |x: Option<usize>, y: Option<usize>| match (x, y) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, None) => x,
            (None, y) => y,
        };
        StateScan {
            non_finite: first(a.non_finite, b.non_finite),
            escaped: first(a.escaped, b.escaped),
        }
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
        if let Some(i) = scan.non_finite {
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
        if let Some(i) = scan.escaped {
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
