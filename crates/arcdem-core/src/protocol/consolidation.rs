//! Isotropic consolidation to σ3 with four servo walls (physics.md §3.1, §4.1) [P].
//!
//! Every wall is servo-controlled to σ3 × its current side length (PFC's servo, see
//! [`crate::boundary::Wall`]). **Reaching the target void ratio**: the specimen is first
//! compacted with a reduced interparticle (and wall) friction μ_c (default 0); as soon as the
//! void ratio e = (A_walls − A_s)/A_s reaches the target, the friction is restored to
//! μ = tan 30°, μ_w = tan 10° and the specimen re-equilibrated. If it comes to equilibrium at μ_c
//! with e still above target + tolerance, the mix cannot reach the target at this pressure and
//! the stage fails with the reached value. **Equilibrium**: every wall within
//! `stress_tolerance` of σ3, unbalanced-force ratio below `unbalanced_ratio`, mean particle
//! speed below `max_mean_speed`.

use super::specimen::{set_servo_targets, solid_area, void_ratio};
use super::StageError;
use crate::boundary::AxisControl;
use crate::dynamics::LocalDamping;
use crate::measure::WallStresses;
use crate::World;
use serde::{Deserialize, Serialize};

/// Parameters of a consolidation (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConsolidationParams {
    /// Confining pressure σ3 (Pa).
    pub pressure: f64,
    /// Target void ratio.
    pub target_void_ratio: f64,
    /// Accepted deviation from the target.
    pub void_ratio_tolerance: f64,
    /// Friction μ_c while compacting (particles and walls).
    pub compaction_friction: f64,
    /// Interparticle friction μ afterwards.
    pub friction: f64,
    /// Particle–wall friction μ_w afterwards.
    pub wall_friction: f64,
    /// Relative wall-stress tolerance of the equilibrium.
    pub stress_tolerance: f64,
    /// Unbalanced-force ratio of the equilibrium.
    pub unbalanced_ratio: f64,
    /// Mean particle speed of the equilibrium (m/s).
    pub max_mean_speed: f64,
    /// Wall speed limit (m/s).
    pub max_wall_speed: f64,
    /// Servo relaxation factor α.
    pub relaxation: f64,
    /// Local damping α_d.
    pub local_damping: f64,
    /// Give up after this simulated time (s).
    pub max_time: f64,
    /// Steps between checks.
    pub check_every: u64,
}

/// Where a consolidation is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConsolidationPhase {
    /// Reduced friction, walls closing in.
    Compaction,
    /// Friction restored, waiting for equilibrium.
    Equilibration,
    /// Finished (see `converged`).
    Done,
}

/// A consolidation in progress (with the world, a checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Consolidation {
    /// Parameters.
    pub params: ConsolidationParams,
    /// Phase.
    pub phase: ConsolidationPhase,
    /// Solid area A_s (m²).
    pub solid_area: f64,
    /// Simulated time at the start (s).
    pub start_time: f64,
    /// Void ratio when the friction was restored.
    pub compaction_void_ratio: Option<f64>,
    /// Equilibrium reached at the end.
    pub converged: bool,
}

/// The equilibrium measures of a four-wall specimen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Equilibrium {
    /// Largest |σ_wall − σ3|/σ3 over the four walls.
    pub stress_error: f64,
    /// Unbalanced-force ratio.
    pub unbalanced_ratio: f64,
    /// Mean particle speed (m/s).
    pub mean_speed: f64,
    /// Void ratio.
    pub void_ratio: f64,
}

impl Equilibrium {
    /// Measure.
    pub fn of(world: &World, pressure: f64, solid: f64) -> Equilibrium {
        let ws = WallStresses::of(world);
        let n = world.particles.len().max(1) as f64;
        Equilibrium {
            stress_error: ws
                .wall
                .iter()
                .map(|s| (s - pressure).abs() / pressure)
                .fold(0.0, f64::max),
            unbalanced_ratio: world.unbalanced_force_ratio(),
            mean_speed: world.particles.vel.iter().map(|v| v.norm()).sum::<f64>() / n,
            void_ratio: void_ratio(world, solid),
        }
    }
}

impl Consolidation {
    /// Put the four walls under servo control and the world in compaction mode.
    pub fn start(params: ConsolidationParams, world: &mut World) -> Consolidation {
        for w in &mut world.walls {
            w.normal_control = AxisControl::Servo {
                target: 0.0,
                relaxation: params.relaxation,
                max_speed: params.max_wall_speed,
            };
            w.tangential_control = AxisControl::Velocity { speed: 0.0 };
            w.friction = params.compaction_friction;
        }
        world.params.friction = params.compaction_friction;
        world.params.local_damping = params.local_damping;
        world.params.damping_mode = LocalDamping::All;
        set_servo_targets(world, params.pressure);
        Consolidation {
            solid_area: solid_area(world),
            start_time: world.time,
            phase: ConsolidationPhase::Compaction,
            compaction_void_ratio: None,
            converged: false,
            params,
        }
    }

    /// The equilibrium measures now.
    pub fn equilibrium(&self, world: &World) -> Equilibrium {
        Equilibrium::of(world, self.params.pressure, self.solid_area)
    }

    fn balanced(&self, q: &Equilibrium) -> bool {
        let p = &self.params;
        q.stress_error < p.stress_tolerance
            && q.unbalanced_ratio < p.unbalanced_ratio
            && q.mean_speed < p.max_mean_speed
    }

    fn restore_friction(&mut self, world: &mut World, e: f64) {
        world.params.friction = self.params.friction;
        for w in &mut world.walls {
            w.friction = self.params.wall_friction;
        }
        self.compaction_void_ratio = Some(e);
        self.phase = ConsolidationPhase::Equilibration;
    }

    /// Advance by up to `steps` steps (stops early when done).
    pub fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), StageError> {
        let every = self.params.check_every.max(1);
        for _ in 0..steps {
            if self.phase == ConsolidationPhase::Done {
                return Ok(());
            }
            set_servo_targets(world, self.params.pressure);
            world.step()?;
            if world.step_index % every != 0 {
                continue;
            }
            let q = self.equilibrium(world);
            let p = self.params.clone();
            match self.phase {
                ConsolidationPhase::Compaction => {
                    if q.void_ratio <= p.target_void_ratio {
                        self.restore_friction(world, q.void_ratio);
                    } else if self.balanced(&q) {
                        if q.void_ratio <= p.target_void_ratio + p.void_ratio_tolerance {
                            self.restore_friction(world, q.void_ratio);
                        } else {
                            return Err(StageError::Unreachable(format!(
                                "the specimen came to equilibrium at void ratio {:.4} with friction {:.1}° during compaction, above the target {} + {}: this mix cannot reach it at this pressure (lower specimen.compaction_friction_deg or raise specimen.target_void_ratio)",
                                q.void_ratio,
                                p.compaction_friction.atan().to_degrees(),
                                p.target_void_ratio,
                                p.void_ratio_tolerance
                            )));
                        }
                    }
                }
                ConsolidationPhase::Equilibration => {
                    if self.balanced(&q) {
                        self.converged = true;
                        self.phase = ConsolidationPhase::Done;
                    }
                }
                ConsolidationPhase::Done => {}
            }
            if world.time - self.start_time > p.max_time {
                self.phase = ConsolidationPhase::Done;
            }
        }
        Ok(())
    }
}
