//! The **linear spring–dashpot** with Coulomb friction, for comparisons with disc codes.
//!
//! F_n = k_n δ − m* γ_n v_n (δ the overlap depth, v_n < 0 approaching), clipped at 0;
//! F_t = spring − m* γ_t v_t with the spring k_t updated incrementally and the total limited to
//! μ F_n (the spring is rescaled when sliding). This is LAMMPS's `gran/hooke/history` model in 2D.
//! For a binary collision the restitution is e = exp(−ζπ/√(1 − ζ²)), ζ = γ_n/(2ω0),
//! ω0 = √(k_n/m*).

use super::{ContactForce, ContactLaw, PairMotion};
use crate::narrow_phase::ContactGeometry;
use crate::param::{non_negative, positive, InvalidParameter};
use serde::{Deserialize, Serialize};

/// Parameters of the linear spring–dashpot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinearSpringDashpot {
    /// Normal spring k_n (N/m per unit thickness, i.e. N/m²).
    pub normal_stiffness: f64,
    /// Tangential spring k_t (N/m²).
    pub tangential_stiffness: f64,
    /// Mass-scaled normal damping γ_n (1/s).
    pub normal_damping: f64,
    /// Mass-scaled tangential damping γ_t (1/s).
    pub tangential_damping: f64,
}

impl Default for LinearSpringDashpot {
    fn default() -> Self {
        LinearSpringDashpot {
            normal_stiffness: 1e5,
            tangential_stiffness: 2e5 / 7.0,
            normal_damping: 0.0,
            tangential_damping: 0.0,
        }
    }
}

impl LinearSpringDashpot {
    pub(crate) fn validate(&self) -> Result<(), InvalidParameter> {
        positive("contact.law.normal_stiffness", self.normal_stiffness)?;
        non_negative(
            "contact.law.tangential_stiffness",
            self.tangential_stiffness,
        )?;
        non_negative("contact.law.normal_damping", self.normal_damping)?;
        non_negative("contact.law.tangential_damping", self.tangential_damping)
    }
}

impl ContactLaw for LinearSpringDashpot {
    fn name(&self) -> &'static str {
        "linear"
    }
    fn as_linear(&self) -> Option<&LinearSpringDashpot> {
        Some(self)
    }
    fn needs_area(&self) -> bool {
        false
    }
    #[inline]
    fn force(&self, g: &ContactGeometry, m: &PairMotion, history: f64) -> ContactForce {
        let fn_ = (self.normal_stiffness * g.depth - m.mass * self.normal_damping * m.vn).max(0.0);
        let damp = m.mass * self.tangential_damping * m.vt;
        let mut spring = history - self.tangential_stiffness * m.vt * m.dt;
        let mut total = spring - damp;
        let limit = m.friction * fn_;
        let sliding = total.abs() > limit;
        if sliding {
            total = limit.copysign(total);
            spring = total + damp;
        }
        ContactForce {
            normal: fn_,
            tangential: total,
            history: spring,
            normal_stiffness: self.normal_stiffness,
            tangential_stiffness: self.tangential_stiffness,
            normal_damping: m.mass * self.normal_damping,
            sliding,
        }
    }
    fn stiffness_at(&self, _depth: f64, _r1: f64, _r2: f64) -> f64 {
        self.normal_stiffness
    }
}
