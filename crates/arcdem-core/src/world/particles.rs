//! Particle storage: the struct of arrays [`Particles`] and its saved form [`ParticleState`].
//!
//! The live per-particle arrays are listed **once**, in the `particle_arrays!` invocation below:
//! the struct, its row type, `push`, `retain_indices` and the length list all come from it, so a
//! new per-particle quantity is added in one place. If it is also part of the continuation
//! state, it goes into [`ParticleState`] and its conversions `saved`, `row` and
//! `ParticleState::lengths`, all in this file, and the round-trip test below checks that every
//! saved field comes back.

use crate::math::Vec2;
use serde::{Deserialize, Serialize};

macro_rules! particle_arrays {
    ($( $(#[$doc:meta])* $vis:vis $name:ident : $ty:ty = $default:expr ),* $(,)?) => {
        /// Particle state, struct of arrays (index = particle id).
        #[derive(Clone, Debug, Default)]
        pub struct Particles {
            $( $(#[$doc])* $vis $name: Vec<$ty>, )*
        }

        /// One particle's row of [`Particles`], as [`Particles::push`] takes it.
        #[derive(Clone, Copy, Debug)]
        pub(crate) struct ParticleRow {
            $( pub(crate) $name: $ty, )*
        }

        impl ParticleRow {
            /// A particle at rest with no loads and no contacts (fields left at their default).
            pub(crate) fn at_rest() -> Self {
                ParticleRow { $( $name: $default, )* }
            }
        }

        impl Particles {
            /// Append one particle.
            pub(crate) fn push(&mut self, row: ParticleRow) {
                $( self.$name.push(row.$name); )*
            }

            /// Keep the particles at `idx` (ascending), in that order.
            pub(crate) fn retain_indices(&mut self, idx: &[usize]) {
                $( self.$name = idx.iter().map(|&i| self.$name[i]).collect(); )*
            }

            /// The length of every array, by name (all equal in a consistent state).
            #[allow(dead_code)]
            pub(crate) fn lengths(&self) -> Vec<(&'static str, usize)> {
                vec![$( (stringify!($name), self.$name.len()), )*]
            }
        }
    };
}

particle_arrays! {
    /// Centroid position (m).
    pub pos: Vec2 = Vec2::ZERO,
    /// Orientation of the body x axis (rad).
    pub angle: f64 = 0.0,
    /// Velocity (m/s).
    pub vel: Vec2 = Vec2::ZERO,
    /// Angular velocity (rad/s, CCW positive).
    pub omega: f64 = 0.0,
    /// Mass per unit thickness (kg/m).
    pub mass: f64 = 0.0,
    /// Moment of inertia per unit thickness (kg·m).
    pub inertia: f64 = 0.0,
    /// Index into the world's shape list.
    pub shape: u32 = 0,
    /// Unbalanced force of the last step (N/m), before damping.
    pub force: Vec2 = Vec2::ZERO,
    /// Unbalanced torque of the last step (N·m/m), before damping.
    pub torque: f64 = 0.0,
    /// Extra force applied each step (N/m), e.g. membrane pressure; cleared by nobody.
    pub external_force: Vec2 = Vec2::ZERO,
    /// Extra torque applied each step (N·m/m), e.g. membrane pressure acting off the centroid;
    /// cleared by nobody.
    pub external_torque: f64 = 0.0,
    /// Number of contacts (particles and walls) in the last step.
    pub contacts: u32 = 0,
    /// Bounding radius of the particle's shape (m), cached from the shape.
    pub(crate) bounding: f64 = 0.0,
    /// Smallest half-width of the particle's shape (m), cached from the shape: the scale of
    /// the runaway-overlap check.
    pub(crate) half_width: f64 = 0.0,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// The saved form of the continuation state (see [`ParticleState`]).
    pub fn saved(&self) -> ParticleState {
        ParticleState {
            shape: self.shape.clone(),
            x: self.pos.iter().map(|q| q.x).collect(),
            y: self.pos.iter().map(|q| q.y).collect(),
            angle: self.angle.clone(),
            vx: self.vel.iter().map(|q| q.x).collect(),
            vy: self.vel.iter().map(|q| q.y).collect(),
            omega: self.omega.clone(),
            mass: self.mass.clone(),
            inertia: self.inertia.clone(),
            external_fx: self.external_force.iter().map(|q| q.x).collect(),
            external_fy: self.external_force.iter().map(|q| q.y).collect(),
            external_torque: self.external_torque.clone(),
        }
    }
}

/// Particle arrays of a [`crate::world::WorldState`] (index = particle id; SI units): the
/// continuation state of [`Particles`] (forces, contact counts and cached shape data are
/// recomputed by the next step).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleState {
    /// Shape index.
    pub shape: Vec<u32>,
    /// Centroid x (m).
    pub x: Vec<f64>,
    /// Centroid y (m).
    pub y: Vec<f64>,
    /// Long-axis angle (rad, CCW from +x).
    pub angle: Vec<f64>,
    /// Velocity x (m/s).
    pub vx: Vec<f64>,
    /// Velocity y (m/s).
    pub vy: Vec<f64>,
    /// Angular velocity (rad/s).
    pub omega: Vec<f64>,
    /// Mass per unit thickness (kg/m).
    pub mass: Vec<f64>,
    /// Moment of inertia per unit thickness (kg·m).
    pub inertia: Vec<f64>,
    /// External force x (N/m).
    pub external_fx: Vec<f64>,
    /// External force y (N/m).
    pub external_fy: Vec<f64>,
    /// External torque (N·m/m); absent (empty) in files written before it existed, read as 0.
    #[serde(default)]
    pub external_torque: Vec<f64>,
}

impl ParticleState {
    /// The length of every array, by name.
    pub fn lengths(&self) -> Vec<(&'static str, usize)> {
        let mut v = vec![
            ("shape", self.shape.len()),
            ("x", self.x.len()),
            ("y", self.y.len()),
            ("angle", self.angle.len()),
            ("vx", self.vx.len()),
            ("vy", self.vy.len()),
            ("omega", self.omega.len()),
            ("mass", self.mass.len()),
            ("inertia", self.inertia.len()),
            ("external_fx", self.external_fx.len()),
            ("external_fy", self.external_fy.len()),
        ];
        if !self.external_torque.is_empty() {
            v.push(("external_torque", self.external_torque.len()));
        }
        v
    }

    /// Row `i` of the saved arrays, at rest otherwise (the shape's cached data is filled in
    /// by the world that adds it).
    pub(crate) fn row(&self, i: usize) -> ParticleRow {
        ParticleRow {
            pos: Vec2::new(self.x[i], self.y[i]),
            angle: self.angle[i],
            vel: Vec2::new(self.vx[i], self.vy[i]),
            omega: self.omega[i],
            mass: self.mass[i],
            inertia: self.inertia[i],
            shape: self.shape[i],
            external_force: Vec2::new(self.external_fx[i], self.external_fy[i]),
            external_torque: self.external_torque.get(i).copied().unwrap_or(0.0),
            ..ParticleRow::at_rest()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saved_form_round_trips_every_saved_field() {
        let mut p = Particles::default();
        for i in 0..3 {
            let f = i as f64;
            p.push(ParticleRow {
                pos: Vec2::new(f, 2.0 * f),
                angle: 0.1 * f,
                vel: Vec2::new(-f, 3.0),
                omega: 4.0 + f,
                mass: 1.0 + f,
                inertia: 0.5 + f,
                shape: i,
                external_force: Vec2::new(7.0, -f),
                external_torque: 0.25 * f,
                ..ParticleRow::at_rest()
            });
        }
        let s = p.saved();
        assert!(s.lengths().iter().all(|&(_, n)| n == 3));
        let mut q = Particles::default();
        for i in 0..3 {
            q.push(s.row(i));
        }
        assert_eq!(q.saved(), s);
        q.retain_indices(&[0, 2]);
        assert_eq!(q.pos, vec![Vec2::new(0.0, 0.0), Vec2::new(2.0, 4.0)]);
        assert!(q.lengths().iter().all(|&(_, n)| n == 2));
    }
}
