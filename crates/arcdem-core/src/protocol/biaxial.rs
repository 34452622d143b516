//! Biaxial shearing with rigid boundaries (Tong et al. 2013 §2.2; docs/theory.md §3.1, §4.1).
//!
//! The bottom platen moves up at v = ε̇ H0, the top platen is fixed, both are free to move
//! horizontally (a servo to zero net tangential force). The lateral walls keep σ3 by servo
//! control (target σ3 × current height). **Rigid A**: the laterals also move up at v (their
//! 10° friction drags the specimen); **Rigid B**: the laterals are free vertically (zero net
//! tangential force). Measurements (compression positive): ε1 = (H0 − H)/H0,
//! εv = (A0 − A)/A0 with A = W H the area inside the walls, σ1 = ½(F_top + F_bottom)/W,
//! σ3 = ½(F_left + F_right)/H, e = A/A_s − 1, the inertial number I = ε̇ d̄/√(p/ρ) with
//! p = ½(σ1 + σ3), and the unbalanced-force ratio. The loading rate comes from a target
//! inertial number at p = σ3 unless given: ε̇ = I √(σ3/ρ)/d̄ (GDR MiDi 2004; I < 10⁻³ is
//! quasi-static).

use super::specimen::{set_servo_targets, solid_area};
use crate::boundary::AxisControl;
use crate::dynamics::LocalDamping;
pub use crate::measure::shear::BiaxialRecord;
use crate::measure::shear::{self, ShearStatistics};
use crate::measure::{coordination_number, friction_angle, WallStresses, BOTTOM, LEFT, RIGHT, TOP};
use crate::{SimError, World};
use serde::{Deserialize, Serialize};

/// The affine velocity field spanned by the four walls (bottom/top platens set v_y at their
/// heights, the laterals v_x at theirs): the frame of local damping while shearing.
pub fn mean_deformation(world: &World) -> crate::world::VelocityField {
    let w = &world.walls;
    let (yb, yt) = (w[BOTTOM].point.y, w[TOP].point.y);
    let (xl, xr) = (w[LEFT].point.x, w[RIGHT].point.x);
    let (vb, vt) = (w[BOTTOM].velocity.y, w[TOP].velocity.y);
    let (vl, vr) = (w[LEFT].velocity.x, w[RIGHT].velocity.x);
    crate::world::VelocityField {
        v0: crate::Vec2::new(vl, vb),
        origin: crate::Vec2::new(xl, yb),
        gradient: [[(vr - vl) / (xr - xl), 0.0], [0.0, (vt - vb) / (yt - yb)]],
    }
}

/// Quasi-static limit of the inertial number.
pub const QUASI_STATIC_INERTIAL_NUMBER: f64 = 1e-3;

/// The lateral boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// Lateral walls move vertically with the bottom platen.
    RigidA,
    /// Lateral walls free to move vertically.
    RigidB,
}

impl Boundary {
    /// Parse `rigid_a` / `rigid_b`.
    pub fn parse(s: &str) -> Option<Boundary> {
        match s {
            "rigid_a" => Some(Boundary::RigidA),
            "rigid_b" => Some(Boundary::RigidB),
            _ => None,
        }
    }
    /// The config name.
    pub fn name(&self) -> &'static str {
        match self {
            Boundary::RigidA => "rigid_a",
            Boundary::RigidB => "rigid_b",
        }
    }
}

/// Parameters of a biaxial shear (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BiaxialParams {
    /// Lateral boundary.
    pub boundary: Boundary,
    /// Confining pressure σ3 (Pa).
    pub pressure: f64,
    /// Stop at this axial strain.
    pub max_axial_strain: f64,
    /// Axial strain rate ε̇ (1/s).
    pub strain_rate: f64,
    /// The platen speeds up smoothly from rest over this much axial strain (0 = starts at
    /// full speed). A platen started at speed v sends a compression wave of stress ≈ ρ_b c v
    /// through the specimen (ρ_b bulk density, c wave speed): at v = 0.6 m/s on the 240 mm
    /// specimen that is 3.6 σ3 at the bottom platen while the top still reads σ3.
    #[serde(default)]
    pub ramp_strain: f64,
    /// Servo relaxation factor α.
    pub relaxation: f64,
    /// Local damping α_d.
    pub local_damping: f64,
    /// Record every this much axial strain.
    pub record_strain: f64,
    /// Mean particle size d̄ (m), for the inertial number.
    pub mean_size: f64,
    /// Particle density ρ (kg/m³), for the inertial number.
    pub density: f64,
    /// Interparticle friction μ.
    pub friction: f64,
    /// Particle–wall friction μ_w.
    pub wall_friction: f64,
}

impl BiaxialParams {
    /// ε̇ = I √(σ3/ρ) / d̄.
    pub fn strain_rate_for(inertial_number: f64, pressure: f64, density: f64, size: f64) -> f64 {
        inertial_number * (pressure / density).sqrt() / size
    }
}

/// A biaxial shear in progress (with the world, a checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Biaxial {
    /// Parameters.
    pub params: BiaxialParams,
    /// Initial height H0 (m).
    pub h0: f64,
    /// Initial area A0 (m²).
    pub area0: f64,
    /// Solid area A_s (m²).
    pub solid_area: f64,
    /// Platen speed v = ε̇ H0 (m/s), reached after the ramp.
    pub platen_speed: f64,
    /// Duration of the speed ramp t_r = 2 ε_r H0 / v (s); the smoothstep ramp covers ε_r.
    #[serde(default)]
    pub ramp_time: f64,
    /// Simulated time at the start (s).
    pub start_time: f64,
    /// Records so far.
    pub records: Vec<BiaxialRecord>,
    /// Strain of the next record.
    pub next_record: f64,
    /// Reached `max_axial_strain`.
    pub done: bool,
}

impl super::Stage for Biaxial {
    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), super::StageError> {
        Ok(Biaxial::advance(self, world, steps)?)
    }

    fn is_done(&self) -> bool {
        self.done
    }

    fn report(&self, world: &World) -> super::Progress {
        super::Progress {
            fraction: self.progress(world),
            message: match self.records.last() {
                Some(r) => format!(
                    "ε1 = {:.2} %, σ1/σ3 = {:.3}, εv = {:.2} %",
                    100.0 * self.axial_strain(world),
                    r.stress_ratio,
                    100.0 * r.volumetric_strain
                ),
                None => String::new(),
            },
        }
    }
}

impl Biaxial {
    /// Set the walls for shearing. The first record is taken after the first step, so that a
    /// specimen loaded from a file (whose last-step wall forces are not saved) records exactly
    /// what the one still in memory would.
    pub fn start(params: BiaxialParams, world: &mut World) -> Biaxial {
        let ws = WallStresses::of(world);
        let v = params.strain_rate * ws.height;
        // free to move: zero net tangential force, learning the speed that takes
        let free = |max_speed: f64| AxisControl::Servo {
            target: 0.0,
            relaxation: params.relaxation,
            max_speed,
            memory: 1e-3,
        };
        // the laterals follow the specimen's dilation: learn that speed (no steady lag)
        let lateral = AxisControl::Servo {
            target: 0.0,
            relaxation: params.relaxation,
            max_speed: 2.0 * v,
            memory: 1e-3,
        };
        // the bottom platen's speed, and in Rigid A the laterals' vertical one, come from the
        // ramp (`set_platen_speed` below)
        let w = &mut world.walls;
        w[TOP].normal_control = AxisControl::Velocity { speed: 0.0 };
        w[BOTTOM].tangential_control = free(v);
        w[TOP].tangential_control = free(v);
        for k in [LEFT, RIGHT] {
            w[k].normal_control = lateral;
            if params.boundary == Boundary::RigidB {
                // free laterals may move faster than the platen, so that the speed limit
                // never holds a shear force on them
                w[k].tangential_control = free(4.0 * v);
            }
        }
        for wall in w.iter_mut() {
            wall.friction = params.wall_friction;
        }
        world.params.friction = params.friction;
        world.params.local_damping = params.local_damping;
        world.params.damping_mode = LocalDamping::All;
        world.params.gravity = crate::Vec2::ZERO;
        set_servo_targets(world, params.pressure);
        let b = Biaxial {
            h0: ws.height,
            area0: ws.area(),
            solid_area: solid_area(world),
            platen_speed: v,
            ramp_time: if v > 0.0 {
                2.0 * params.ramp_strain * ws.height / v
            } else {
                0.0
            },
            start_time: world.time,
            records: Vec::new(),
            next_record: 0.0,
            done: false,
            params,
        };
        b.set_platen_speed(world);
        b
    }

    /// Fraction of the full platen speed now: the smoothstep s(x) = x²(3 − 2x) of
    /// x = (t − t0)/t_r, so that speed and acceleration start from zero without a jump in the
    /// speed; ∫₀¹ s = ½, so the ramp covers ε_r of axial strain.
    pub fn speed_fraction(&self, world: &World) -> f64 {
        if self.ramp_time <= 0.0 {
            return 1.0;
        }
        let x = ((world.time - self.start_time) / self.ramp_time).clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    }

    /// Set the prescribed wall speeds for the coming step (bottom platen, and the laterals'
    /// vertical motion in Rigid A: the tangent of the left wall is +y, of the right wall −y)
    /// from the ramp.
    fn set_platen_speed(&self, world: &mut World) {
        let v = self.platen_speed * self.speed_fraction(world);
        let w = &mut world.walls;
        w[BOTTOM].normal_control = AxisControl::Velocity { speed: v };
        if self.params.boundary == Boundary::RigidA {
            w[LEFT].tangential_control = AxisControl::Velocity { speed: v };
            w[RIGHT].tangential_control = AxisControl::Velocity { speed: -v };
        }
    }

    /// Axial strain now.
    pub fn axial_strain(&self, world: &World) -> f64 {
        (self.h0 - WallStresses::of(world).height) / self.h0
    }

    /// Fraction done.
    pub fn progress(&self, world: &World) -> f64 {
        (self.axial_strain(world) / self.params.max_axial_strain).clamp(0.0, 1.0)
    }

    fn record(&mut self, world: &World) {
        let ws = WallStresses::of(world);
        let area = ws.area();
        let p = 0.5 * (ws.sigma1 + ws.sigma3);
        let rate = self.params.strain_rate * self.speed_fraction(world);
        let inertial = if p > 0.0 {
            rate * self.params.mean_size / (p / self.params.density).sqrt()
        } else {
            f64::INFINITY
        };
        let w = &world.walls;
        self.records.push(BiaxialRecord {
            step: world.step_index,
            time: world.time - self.start_time,
            axial_strain: (self.h0 - ws.height) / self.h0,
            volumetric_strain: (self.area0 - area) / self.area0,
            sigma1: ws.sigma1,
            sigma3: ws.sigma3,
            stress_ratio: ws.sigma1 / ws.sigma3,
            void_ratio: area / self.solid_area - 1.0,
            coordination_number: coordination_number(world),
            inertial_number: inertial,
            unbalanced_ratio: world.unbalanced_force_ratio(),
            damping_power_ratio: {
                let input = world.wall_power();
                if input > 0.0 {
                    world.local_damping_power() / input
                } else {
                    0.0
                }
            },
            width: ws.width,
            height: ws.height,
            wall_stress: ws.wall,
            wall_shear: [
                w[BOTTOM].tangential_force(),
                w[TOP].tangential_force(),
                w[LEFT].tangential_force(),
                w[RIGHT].tangential_force(),
            ],
        });
        self.next_record += self.params.record_strain;
    }

    /// Advance by up to `steps` steps (stops early when done).
    pub fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), SimError> {
        for _ in 0..steps {
            if self.done {
                return Ok(());
            }
            set_servo_targets(world, self.params.pressure);
            if self.ramp_time > 0.0 {
                self.set_platen_speed(world);
            }
            world.params.damping_frame = mean_deformation(world);
            world.step()?;
            let eps = self.axial_strain(world);
            if eps >= self.next_record - 1e-12 || eps >= self.params.max_axial_strain {
                self.record(world);
                if eps >= self.params.max_axial_strain {
                    self.done = true;
                }
            }
        }
        Ok(())
    }

    /// The peak of σ1/σ3 (after the first record): (index, ratio); see [`shear::peak`].
    pub fn peak(&self) -> Option<(usize, f64)> {
        shear::peak(&self.records)
    }

    /// The peak of the running mean of σ1/σ3 over `window` of axial strain (after the first
    /// record): (index, mean ratio); see [`shear::smoothed_peak`]. A window of 0 gives the raw
    /// peak.
    pub fn smoothed_peak(&self, window: f64) -> Option<(usize, f64)> {
        shear::smoothed_peak(&self.records, window)
    }

    /// The statistics of the records so far (peaks, residual, contraction, servo error, wall
    /// imbalance, damping), with the smoothed peak over `window` of axial strain.
    pub fn statistics(&self, window: f64) -> ShearStatistics {
        ShearStatistics::of(
            &self.records,
            self.params.pressure,
            self.params.max_axial_strain,
            window,
        )
    }

    /// Peak friction angle φp = asin((R − 1)/(R + 1)) (rad).
    pub fn peak_friction_angle(&self) -> Option<f64> {
        self.peak().map(|(_, r)| friction_angle(r))
    }
}
