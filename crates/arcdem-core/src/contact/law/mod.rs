//! The contact-law trait, the shared Cundall–Strack friction, and the registry.
//!
//! Every law works **per unit thickness**: forces in N/m, normal stiffnesses in N/m² (a force
//! per metre per metre of overlap), the area stiffness K_A in N/m³. A law returns the normal force
//! F_n ≥ 0 (repulsive, along **n** on B) and the tangential force F_t along **t** = perp(**n**),
//! so that the force on B is F_n **n** + F_t **t** and the force on A its opposite.
//!
//! Adding a law = one file in this folder + one arm in [`LawSpec::build`].

mod equivalent_depth;
mod linear;
mod overlap_area;

pub use equivalent_depth::EquivalentDepthLaw;
pub use linear::LinearSpringDashpot;
pub use overlap_area::OverlapAreaLaw;

use crate::narrow_phase::ContactGeometry;
use crate::param::InvalidParameter;
use serde::{Deserialize, Serialize};

/// Relative motion of B with respect to A at the contact point, and the pair's data.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairMotion {
    /// Normal relative velocity (m/s), (v_B − v_A)·n: negative when approaching.
    pub vn: f64,
    /// Tangential relative velocity (m/s), (v_B − v_A)·t.
    pub vt: f64,
    /// Effective mass m* = m_A m_B/(m_A + m_B) (kg/m); the particle's mass for a wall.
    pub mass: f64,
    /// Coulomb friction coefficient μ of this pair.
    pub friction: f64,
    /// Time step (s).
    pub dt: f64,
}

/// What a law returns for one contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    /// Normal force (N/m), ≥ 0.
    pub normal: f64,
    /// Tangential force along t (N/m); |F_t| ≤ μ F_n.
    pub tangential: f64,
    /// Tangential history to keep for the next step (N/m).
    pub history: f64,
    /// Normal tangent stiffness dF_n/dδ (N/m²), for servo gains and time steps.
    pub normal_stiffness: f64,
    /// Tangential stiffness (N/m²).
    pub tangential_stiffness: f64,
    /// Normal viscous damping coefficient c_n (N·s/m²): F_n includes −c_n v_n.
    pub normal_damping: f64,
    /// True when the Coulomb limit is reached.
    pub sliding: bool,
}

/// A contact law.
pub trait ContactLaw: Send + Sync + std::fmt::Debug {
    /// Registry name (the config's `contact.law.kind`).
    fn name(&self) -> &'static str;
    /// Does the law need the overlap area and chord? (False lets discs skip the lens.)
    fn needs_area(&self) -> bool {
        true
    }
    /// The force for one contact, given the tangential history from the last step.
    fn force(&self, geom: &ContactGeometry, motion: &PairMotion, history: f64) -> ContactForce;
    /// Normal tangent stiffness (N/m²) of two circular arcs of radii `r1`, `r2` (∞ for a wall)
    /// overlapping by `depth` (m): used for critical time-step estimates.
    fn stiffness_at(&self, depth: f64, r1: f64, r2: f64) -> f64;
    /// This law as the linear spring–dashpot, if it is one: the world's pair pass then runs
    /// with the law's type known at compile time (inlined, no virtual call per contact). The
    /// same operations either way, so the same bits. Contract: return `Some` only when this
    /// law behaves exactly as the returned one, since the pass then calls the returned law
    /// instead of `self` (a wrapper that changes the force must not forward it).
    fn as_linear(&self) -> Option<&LinearSpringDashpot> {
        None
    }
    /// This law as the overlap-area law, if it is one (see [`ContactLaw::as_linear`]).
    fn as_overlap_area(&self) -> Option<&OverlapAreaLaw> {
        None
    }
}

/// Cundall–Strack friction: F_t ← F_t − k_t v_t Δt, then |F_t| ≤ μ F_n.
/// Returns (F_t, sliding). The history is a scalar along **t**, objective in 2D.
#[inline]
pub fn coulomb_spring(history: f64, kt: f64, motion: &PairMotion, normal: f64) -> (f64, bool) {
    let trial = history - kt * motion.vt * motion.dt;
    let limit = motion.friction * normal;
    if trial.abs() > limit {
        (limit.copysign(trial), true)
    } else {
        (trial, false)
    }
}

/// The common tail of the area-based laws: elastic normal force `elastic` with tangent
/// stiffness `kn`, optional dashpot c_n = 2ζ√(m* k_n), no tension, Cundall–Strack friction with
/// k_t = `tangential_ratio` × k_n.
#[inline]
pub fn elastic_force(
    elastic: f64,
    kn: f64,
    tangential_ratio: f64,
    zeta: f64,
    m: &PairMotion,
    history: f64,
) -> ContactForce {
    let cn = if zeta > 0.0 {
        dashpot(zeta, m.mass, kn)
    } else {
        0.0
    };
    let normal = (elastic - cn * m.vn).max(0.0);
    let kt = tangential_ratio * kn;
    let (ft, sliding) = coulomb_spring(history, kt, m, normal);
    ContactForce {
        normal,
        tangential: ft,
        history: ft,
        normal_stiffness: kn,
        tangential_stiffness: kt,
        normal_damping: cn,
        sliding,
    }
}

/// Viscous damping coefficient c = 2ζ√(m k) (N·s/m²) for damping ratio ζ.
#[inline]
pub fn dashpot(zeta: f64, mass: f64, stiffness: f64) -> f64 {
    2.0 * zeta * (mass * stiffness).sqrt()
}

/// Damping ratio giving a restitution coefficient e for a linear oscillator:
/// ζ = −ln e / √(π² + ln² e). e = 1 gives 0.
pub fn damping_ratio_for_restitution(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Chord of two circles of radii r1, r2 (r2 = ∞ for a line) overlapping by `depth`.
pub fn lens_chord(depth: f64, r1: f64, r2: f64) -> f64 {
    let rstar = if r2.is_finite() {
        r1 * r2 / (r1 + r2)
    } else {
        r1
    };
    2.0 * (2.0 * rstar * depth).sqrt()
}

/// A contact law as written in a config file (`[contact.law]` table, key `kind`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LawSpec {
    /// F_n = K_A·A (default).
    OverlapArea(OverlapAreaLaw),
    /// F_n = k_n·A/ℓ.
    EquivalentDepth(EquivalentDepthLaw),
    /// F_n = k_n δ − m* γ_n v_n (for discs; compare LAMMPS gran/hooke/history).
    Linear(LinearSpringDashpot),
}

impl Default for LawSpec {
    fn default() -> Self {
        LawSpec::OverlapArea(OverlapAreaLaw::default())
    }
}

impl LawSpec {
    /// The same law with every stiffness multiplied by `stiffness_scale` and, if given, the
    /// viscous damping ratio ζ replaced (for the linear law: γ_n set to 2ζ√(k_n/m*) is not
    /// possible without a mass, so its damping is kept).
    pub fn scaled(&self, stiffness_scale: f64, damping_ratio: Option<f64>) -> LawSpec {
        let mut l = self.clone();
        match &mut l {
            LawSpec::OverlapArea(o) => {
                o.area_stiffness *= stiffness_scale;
                if let Some(z) = damping_ratio {
                    o.damping_ratio = z;
                }
            }
            LawSpec::EquivalentDepth(e) => {
                e.normal_stiffness *= stiffness_scale;
                if let Some(z) = damping_ratio {
                    e.damping_ratio = z;
                }
            }
            LawSpec::Linear(k) => {
                k.normal_stiffness *= stiffness_scale;
                k.tangential_stiffness *= stiffness_scale;
            }
        }
        l
    }

    /// The registry: one arm per law.
    pub fn build(&self) -> Result<Box<dyn ContactLaw>, InvalidParameter> {
        match self {
            LawSpec::OverlapArea(l) => l.validate().map(|_| Box::new(*l) as Box<dyn ContactLaw>),
            LawSpec::EquivalentDepth(l) => {
                l.validate().map(|_| Box::new(*l) as Box<dyn ContactLaw>)
            }
            LawSpec::Linear(l) => l.validate().map(|_| Box::new(*l) as Box<dyn ContactLaw>),
        }
    }
}
