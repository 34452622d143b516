//! Rigid straight walls.
//!
//! A wall is the line through `point` with unit `normal` pointing **into the specimen**;
//! particles live on the side (x − point)·normal > 0. Its tangent is `perp(normal)`. The wall
//! moves with `velocity`, whose normal and tangential components each follow an
//! [`AxisControl`]. After every step the wall holds the resultant force the particles exert on
//! it (`force`, N/m), the sum of its contacts' normal and tangential tangent stiffnesses and its
//! contact count: the data a stress servo and the wall-stress measurements need.
//!
//! **Servo** (docs/theory.md §3.1, PFC's form): along the normal, with F_press = −force·normal the
//! compressive force on the wall (N/m, compression positive) and F* its target,
//!
//! v_n = G (F* − F_press),  G = α / (K_c Δt),
//!
//! K_c the sum of the normal tangent stiffnesses of the wall's contacts plus C_c/Δt, C_c the sum of
//! their viscous damping coefficients (a dashpot answers a wall displacement Δx within one step
//! with C_c Δx/Δt; leaving it out makes a damped servo wall chatter at the Nyquist frequency),
//! and α ≤ 1 the relaxation factor; |v_n| ≤ v_max. A wall without contacts approaches at v_max. Along the tangent the
//! "free to move" condition (zero net tangential force) is the servo v_t = α F_t /(K_t Δt).
//!
//! A proportional servo that has to keep moving (a lateral wall following a dilating specimen at
//! speed v) lags its target by ΔF = v K_c Δt/α — several per cent of σ3 in a fast biaxial test.
//! With `memory` λ > 0 a servo (normal or tangential) adds a learned feed-forward speed v_ff, updated every
//! step as v_ff ← v_ff + λ (v − v_ff): at a steady wall speed v_ff → v and the lag vanishes
//! (a slow integral action, time constant 1/λ steps ≫ the servo's own response of ~1/α steps).

use crate::math::Vec2;
use serde::{Deserialize, Serialize};

/// How one velocity component of a wall is set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum AxisControl {
    /// Prescribed speed along the axis (m/s; along the normal, positive moves into the specimen).
    Velocity {
        /// speed (m/s)
        speed: f64,
    },
    /// Servo to a target force along the axis (N/m). Along the normal the force is the
    /// compressive push of the particles; along the tangent it is the tangential force on the
    /// wall (target 0 = free to move).
    Servo {
        /// target force (N/m)
        target: f64,
        /// relaxation factor α (0.1–0.8 typical)
        relaxation: f64,
        /// speed limit (m/s)
        max_speed: f64,
        /// Rate λ (per step) at which the wall learns its mean speed as a feed-forward term
        /// (0 = a pure proportional servo; see [`Wall::update_velocity`]).
        #[serde(default)]
        memory: f64,
    },
}

impl Default for AxisControl {
    fn default() -> Self {
        AxisControl::Velocity { speed: 0.0 }
    }
}

/// A rigid straight wall (infinite line).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// A point on the wall line (m).
    pub point: Vec2,
    /// Unit normal pointing into the specimen.
    pub normal: Vec2,
    /// Current velocity (m/s).
    pub velocity: Vec2,
    /// Control of the normal velocity component.
    pub normal_control: AxisControl,
    /// Control of the tangential velocity component.
    pub tangential_control: AxisControl,
    /// Coulomb friction coefficient particle–wall.
    pub friction: f64,
    /// Resultant force of the particles on the wall after the last step (N/m).
    #[serde(skip)]
    pub force: Vec2,
    /// Σ normal tangent stiffness of the wall's contacts (N/m²).
    #[serde(skip)]
    pub normal_stiffness_sum: f64,
    /// Σ tangential stiffness of the wall's contacts (N/m²).
    #[serde(skip)]
    pub tangential_stiffness_sum: f64,
    /// Σ normal viscous damping coefficients of the wall's contacts (N·s/m²).
    #[serde(skip)]
    pub normal_damping_sum: f64,
    /// Number of particles touching the wall.
    #[serde(skip)]
    pub contacts: usize,
    /// Learned mean normal speed of a servo with `memory` > 0 (m/s).
    #[serde(default)]
    pub normal_feed_forward: f64,
    /// Learned mean tangential speed of a servo with `memory` > 0 (m/s).
    #[serde(default)]
    pub tangential_feed_forward: f64,
}

impl Wall {
    /// A fixed wall through `point` with inward normal `normal` (normalised here).
    pub fn new(point: Vec2, normal: Vec2, friction: f64) -> Self {
        Wall {
            point,
            normal: normal.normalized(),
            velocity: Vec2::ZERO,
            normal_control: AxisControl::default(),
            tangential_control: AxisControl::default(),
            friction,
            force: Vec2::ZERO,
            normal_stiffness_sum: 0.0,
            tangential_stiffness_sum: 0.0,
            normal_damping_sum: 0.0,
            contacts: 0,
            normal_feed_forward: 0.0,
            tangential_feed_forward: 0.0,
        }
    }

    /// Unit tangent, perp(normal).
    pub fn tangent(&self) -> Vec2 {
        self.normal.perp()
    }

    /// Compressive normal force of the particles on the wall (N/m), ≥ 0 when pushed.
    pub fn normal_force(&self) -> f64 {
        -self.force.dot(self.normal)
    }

    /// Tangential force of the particles on the wall (N/m), along `tangent()`.
    pub fn tangential_force(&self) -> f64 {
        self.force.dot(self.tangent())
    }

    /// Signed distance of a point from the wall (m), positive on the specimen side.
    pub fn distance(&self, p: Vec2) -> f64 {
        (p - self.point).dot(self.normal)
    }

    /// Set the velocity from the controls, given the last step's forces and stiffness sums.
    pub fn update_velocity(&mut self, dt: f64) {
        let (fn_, ft) = (self.normal_force(), self.tangential_force());
        let vn = axis_velocity(
            self.normal_control,
            |target| target - fn_,
            self.normal_stiffness_sum + self.normal_damping_sum / dt,
            &mut self.normal_feed_forward,
            dt,
        );
        let vt = axis_velocity(
            self.tangential_control,
            |target| ft - target,
            self.tangential_stiffness_sum,
            &mut self.tangential_feed_forward,
            dt,
        );
        self.velocity = self.normal * vn + self.tangent() * vt;
    }

    /// Move by velocity × dt.
    pub fn advance(&mut self, dt: f64) {
        self.point += self.velocity * dt;
    }
}

/// The speed along one axis: prescribed, or the servo on `error(target)` with stiffness K plus
/// the learned feed-forward `ff` (updated in place when `memory` > 0).
fn axis_velocity(
    control: AxisControl,
    error: impl Fn(f64) -> f64,
    stiffness: f64,
    ff: &mut f64,
    dt: f64,
) -> f64 {
    match control {
        AxisControl::Velocity { speed } => speed,
        AxisControl::Servo {
            target,
            relaxation,
            max_speed,
            memory,
        } => {
            let v = (*ff + servo(error(target), stiffness, relaxation, max_speed, dt))
                .clamp(-max_speed, max_speed);
            *ff += memory * (v - *ff);
            v
        }
    }
}

/// v = α e / (K Δt), limited to ±v_max; with no stiffness (no contacts) v = v_max sign(e).
fn servo(error: f64, stiffness: f64, relaxation: f64, max_speed: f64, dt: f64) -> f64 {
    let v = if stiffness > 0.0 {
        relaxation * error / (stiffness * dt)
    } else if error == 0.0 {
        0.0
    } else {
        max_speed.copysign(error)
    };
    v.clamp(-max_speed, max_speed)
}
