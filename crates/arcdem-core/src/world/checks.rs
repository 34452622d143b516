//! State checks after each step: non-finite values, escapes through a wall, runaway overlaps.

use super::{World, MIN_CHUNK};
use rayon::prelude::*;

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

impl World {
    pub(super) fn check_state(&self) -> Result<(), SimError> {
        let p = &self.particles;
        let step = self.step_index;
        if let Some(i) = (0..p.len())
            .into_par_iter()
            .with_min_len(MIN_CHUNK)
            .position_first(|i| {
                !(p.pos[i].is_finite()
                    && p.vel[i].is_finite()
                    && p.omega[i].is_finite()
                    && p.angle[i].is_finite())
            })
        {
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
        if let Some(i) = p
            .pos
            .par_iter()
            .with_min_len(MIN_CHUNK)
            .position_first(|x| walls.iter().any(|w| w.distance(*x) < 0.0))
        {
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
