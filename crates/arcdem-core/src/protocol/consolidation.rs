//! Isotropic consolidation to σ3 with four servo walls (docs/theory.md §3.1, §4.1) \[P\].
//!
//! Every wall is servo-controlled to σ3 × its current side length (PFC's servo, see
//! [`crate::boundary::Wall`]). **Reaching the target void ratio** \[P\]: the void ratio at which a
//! packing comes to rest under σ3 falls as its friction falls (for the paper's mix at 200 kPa,
//! e ≈ 0.25 at 30° and well below 0.19 frictionless, measured). The specimen is therefore
//! compacted in **stages of decreasing friction**: each stage runs to equilibrium at friction
//! μ_c (walls within 4× the stress tolerance, unbalanced-force ratio within 4× its limit,
//! particles at rest), starting from the test's μ = tan 30° and lowering μ_c by a quarter per
//! stage down to the floor `compaction_friction` (wall friction min(μ_c, μ_w)). As soon as
//! e ≤ target + ½ tolerance with the walls carrying σ3 (within 4× the tolerance), the friction
//! is restored to μ, μ_w and the specimen
//! re-equilibrated; a packing already at rest under σ3 only stiffens when friction is added,
//! so e changes little. If the floor is reached at rest with e still above target + tolerance,
//! the mix cannot reach the target at this pressure and the stage fails with the reached value.
//! **Equilibrium** (the end): every wall within `stress_tolerance` of σ3, unbalanced-force ratio
//! below `unbalanced_ratio`, mean particle speed below `max_mean_speed`.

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
    /// Simulated time of the compaction phase (s).
    pub compaction_time: Option<f64>,
    /// Friction μ_c of the current compaction stage.
    pub friction: f64,
    /// Compaction stages so far (friction reductions).
    pub stages: u32,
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
    /// Mean speed of the particles with at least two contacts (m/s; rattlers excluded).
    pub mean_speed: f64,
    /// Void ratio.
    pub void_ratio: f64,
}

/// The mean speed of the particles with at least two contacts (m/s): rattlers (no contacts)
/// carry no force and keep their speed, so they are left out.
pub fn mean_contact_speed(world: &World) -> f64 {
    let p = &world.particles;
    let (mut sum, mut n) = (0.0, 0usize);
    for i in 0..p.len() {
        if p.contacts[i] >= 2 {
            sum += p.vel[i].norm();
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

impl Equilibrium {
    /// Measure.
    pub fn of(world: &World, pressure: f64, solid: f64) -> Equilibrium {
        let ws = WallStresses::of(world);
        Equilibrium {
            stress_error: ws
                .wall
                .iter()
                .map(|s| (s - pressure).abs() / pressure)
                .fold(0.0, f64::max),
            unbalanced_ratio: world.unbalanced_force_ratio(),
            mean_speed: mean_contact_speed(world),
            void_ratio: void_ratio(world, solid),
        }
    }
}

impl super::Stage for Consolidation {
    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), StageError> {
        Consolidation::advance(self, world, steps)
    }

    fn is_done(&self) -> bool {
        self.phase == ConsolidationPhase::Done
    }

    fn report(&self, world: &World) -> super::Progress {
        let q = self.equilibrium(world);
        super::Progress {
            fraction: ((world.time - self.start_time) / self.params.max_time).min(1.0),
            message: format!(
                "{:?}: e = {:.4} (target {}), wall error {:.2} %, ubf {:.1e}",
                self.phase,
                q.void_ratio,
                self.params.target_void_ratio,
                100.0 * q.stress_error,
                q.unbalanced_ratio
            ),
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
                memory: 0.0,
            };
            w.tangential_control = AxisControl::Velocity { speed: 0.0 };
            w.friction = params.wall_friction;
        }
        world.params.friction = params.friction;
        world.params.local_damping = params.local_damping;
        world.params.damping_mode = LocalDamping::All;
        set_servo_targets(world, params.pressure);
        Consolidation {
            solid_area: solid_area(world),
            start_time: world.time,
            phase: ConsolidationPhase::Compaction,
            compaction_void_ratio: None,
            compaction_time: None,
            friction: params.friction,
            stages: 0,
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

    fn set_friction(world: &mut World, mu: f64, mu_wall: f64) {
        world.params.friction = mu;
        for w in &mut world.walls {
            w.friction = mu_wall;
        }
    }

    fn restore_friction(&mut self, world: &mut World, e: f64) {
        Self::set_friction(world, self.params.friction, self.params.wall_friction);
        self.compaction_time = Some(world.time - self.start_time);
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
            if !world.step_index.is_multiple_of(every) {
                continue;
            }
            let q = self.equilibrium(world);
            let p = self.params.clone();
            match self.phase {
                ConsolidationPhase::Compaction => {
                    // a stage at friction μ_c ends at (looser) equilibrium: walls within 4× the
                    // tolerance, unbalanced-force ratio within 4× its limit, particles at rest
                    let stage_done = q.stress_error < 4.0 * p.stress_tolerance
                        && q.unbalanced_ratio < 4.0 * p.unbalanced_ratio
                        && q.mean_speed < p.max_mean_speed;
                    // the void ratio counts once the walls carry σ3 (a specimen passes through
                    // the target while the walls close in)
                    let loaded = q.stress_error < 4.0 * p.stress_tolerance;
                    if loaded && q.void_ratio <= p.target_void_ratio + 0.5 * p.void_ratio_tolerance
                    {
                        self.restore_friction(world, q.void_ratio);
                    } else if stage_done {
                        if self.friction <= p.compaction_friction {
                            return Err(StageError::Unreachable(format!(
                                "the specimen came to equilibrium at void ratio {:.4} with friction lowered to {:.1}°, above the target {} + {}: this mix cannot reach it at this pressure (lower specimen.compaction_friction_deg or raise specimen.target_void_ratio)",
                                q.void_ratio,
                                self.friction.atan().to_degrees(),
                                p.target_void_ratio,
                                p.void_ratio_tolerance
                            )));
                        }
                        // next stage: lower the friction by a quarter (to the floor at the end)
                        let next = 0.75 * self.friction;
                        self.friction = if next < p.compaction_friction + 0.01 {
                            p.compaction_friction
                        } else {
                            next
                        };
                        self.stages += 1;
                        Self::set_friction(
                            world,
                            self.friction,
                            self.friction.min(p.wall_friction),
                        );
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
