//! Dynamics: local damping, the time-step estimate and the integrator.
//!
//! **Integrator**: explicit central differences (symplectic Euler / leapfrog, as PFC),
//! v ← v + (F + F_d)/m Δt, x ← x + v Δt, and likewise ω, θ with the torque M and inertia I.
//!
//! **Local (non-viscous) damping** (Cundall 1987; docs/theory.md §4.3): per degree of freedom,
//! F_d = −α |F| sign(v), M_d = −α |M| sign(ω), with F the unbalanced force. A body in free fall
//! under α = 0.7 would fall at 0.3 g, so the mode [`LocalDamping::Contacting`] applies it only to
//! particles that touch something, which leaves free fall undamped.
//!
//! **Critical time step** (docs/theory.md §2.3): Δt = β min(√(m/k), √(I/(k R_b²))) over all
//! particles, k the normal tangent stiffness of the flattest arc pair of that particle at a
//! reference overlap depth; the rotational term matters for elongated grains
//! (I/(m a²) = 0.3125 for a = 2b).

use serde::{Deserialize, Serialize};

/// When local damping acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LocalDamping {
    /// Never.
    #[default]
    Off,
    /// On every particle (PFC's classic form).
    All,
    /// Only on particles with at least one contact (free fall stays undamped).
    Contacting,
}

impl LocalDamping {
    /// Whether damping acts on a particle with `contacts` contacts.
    #[inline]
    pub fn applies(self, contacts: u32) -> bool {
        match self {
            LocalDamping::Off => false,
            LocalDamping::All => true,
            LocalDamping::Contacting => contacts > 0,
        }
    }
}

/// F_d for one degree of freedom: −α|F| sign(v) (0 when v = 0 or NaN), for α ≥ 0.
#[inline]
pub fn local_damping_force(alpha: f64, force: f64, velocity: f64) -> f64 {
    debug_assert!(!(alpha < 0.0), "local damping α = {alpha} < 0");
    // the magnitude α|F| given the sign opposite to v's, with no branch on that sign (which
    // is unpredictable): −(α|F|) is bit for bit (−α)|F|, as rounding is symmetric in sign;
    // v = ±0 (and NaN) give 0
    let magnitude = alpha * force.abs();
    if velocity.abs() > 0.0 {
        magnitude.copysign(-velocity)
    } else {
        0.0
    }
}

/// The critical time step of one particle for contact stiffness `k` (N/m²):
/// min(√(m/k), √(I/(k R_b²))).
#[inline]
pub fn particle_time_scale(mass: f64, inertia: f64, bounding_radius: f64, k: f64) -> f64 {
    (mass / k)
        .sqrt()
        .min((inertia / (k * bounding_radius * bounding_radius)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::local_damping_force;

    /// The branch-free form is −α|F| sign(v) bit for bit, as the three-way branch wrote it:
    /// over random values of both signs, zeros of both signs, infinities, subnormals, NaN,
    /// and tiny and huge magnitudes (α in [0, 1], zero included).
    #[test]
    fn local_damping_is_minus_alpha_abs_f_sign_v_bit_for_bit() {
        let reference = |alpha: f64, f: f64, v: f64| {
            if v > 0.0 {
                -alpha * f.abs()
            } else if v < 0.0 {
                alpha * f.abs()
            } else {
                0.0
            }
        };
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let mantissa = (x >> 11) as f64 / (1u64 << 53) as f64;
            let exponent = ((x & 0x3f) as i32) - 40;
            let value = mantissa * 2f64.powi(exponent);
            match x % 16 {
                0 => 0.0,
                1 => -0.0,
                2 => f64::INFINITY,
                3 => f64::NEG_INFINITY,
                4 => 5e-324 * (1 + (x >> 40) % 1000) as f64, // subnormal
                5 => f64::NAN,
                _ if x & 0x40 == 0 => -value,
                _ => value,
            }
        };
        for _ in 0..100_000 {
            let (alpha, f, v) = (next().abs().min(1.0), next(), next());
            let (got, want) = (local_damping_force(alpha, f, v), reference(alpha, f, v));
            // a NaN force gives a NaN either way (its sign bit is not specified)
            let same = got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan());
            assert!(
                same,
                "α {alpha:e}, F {f:e}, v {v:e}: {got:e} against {want:e}"
            );
        }
    }
}
