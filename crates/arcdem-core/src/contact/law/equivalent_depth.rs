//! The **equivalent-depth** variant of the area law: F_n = k_n · A/ℓ.
//!
//! A/ℓ → 2δ/3 for two circles, so the law is linear in the overlap depth δ with tangent
//! stiffness ≈ ⅔ k_n, independent of the curvature of the touching arcs (docs/theory.md §2.2).

use super::{elastic_force, ContactForce, ContactLaw, PairMotion};
use crate::narrow_phase::ContactGeometry;
use crate::param::{non_negative, positive, InvalidParameter};
use serde::{Deserialize, Serialize};

/// Parameters of the equivalent-depth law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EquivalentDepthLaw {
    /// k_n (N/m²): F_n = k_n A/ℓ.
    pub normal_stiffness: f64,
    /// k_t / (⅔ k_n), dimensionless.
    pub tangential_ratio: f64,
    /// Viscous normal damping ratio ζ.
    pub damping_ratio: f64,
}

impl Default for EquivalentDepthLaw {
    fn default() -> Self {
        EquivalentDepthLaw {
            normal_stiffness: 6.75e8,
            tangential_ratio: 0.5,
            damping_ratio: 0.0,
        }
    }
}

impl EquivalentDepthLaw {
    pub(crate) fn validate(&self) -> Result<(), InvalidParameter> {
        positive("contact.law.normal_stiffness", self.normal_stiffness)?;
        positive("contact.law.tangential_ratio", self.tangential_ratio)?;
        non_negative("contact.law.damping_ratio", self.damping_ratio)
    }
}

impl ContactLaw for EquivalentDepthLaw {
    fn name(&self) -> &'static str {
        "equivalent_depth"
    }
    fn force(&self, g: &ContactGeometry, m: &PairMotion, history: f64) -> ContactForce {
        let kn = 2.0 / 3.0 * self.normal_stiffness;
        elastic_force(
            self.normal_stiffness * g.equivalent_depth(),
            kn,
            self.tangential_ratio,
            self.damping_ratio,
            m,
            history,
        )
    }
    fn stiffness_at(&self, _depth: f64, _r1: f64, _r2: f64) -> f64 {
        2.0 / 3.0 * self.normal_stiffness
    }
}
