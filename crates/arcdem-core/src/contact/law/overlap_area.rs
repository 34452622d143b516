//! The **overlap-area law** (default): F_n = K_A · A.
//!
//! A is the overlap area (m² per unit thickness), K_A the area stiffness (N/m³). The normal
//! tangent stiffness is dF_n/dδ = K_A ℓ (ℓ the chord), which grows as √δ for curved contacts.
//! After Tillemans & Herrmann (1995) and the area law PPDEM uses (Fu, Walton & Harvey 2012);
//! docs/theory.md §2.2. Optional viscous normal damping c_n = 2ζ√(m* K_A ℓ); Cundall–Strack friction
//! with k_t = ratio × K_A ℓ.
//!
//! Default K_A = 2.7×10¹² N/m³: docs/theory.md §2.2's calibration for the paper's 4 mm rods at
//! σ3 = 200 kPa (stiffness number κ ≈ 2000).

use super::{elastic_force, lens_chord, ContactForce, ContactLaw, PairMotion};
use crate::narrow_phase::ContactGeometry;
use crate::param::{non_negative, positive, InvalidParameter};
use serde::{Deserialize, Serialize};

/// Parameters of the overlap-area law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OverlapAreaLaw {
    /// Area stiffness K_A (N/m³).
    pub area_stiffness: f64,
    /// k_t / (K_A ℓ), dimensionless.
    pub tangential_ratio: f64,
    /// Viscous normal damping ratio ζ (0 = none).
    pub damping_ratio: f64,
}

impl Default for OverlapAreaLaw {
    fn default() -> Self {
        OverlapAreaLaw {
            area_stiffness: 2.7e12,
            tangential_ratio: 0.5,
            damping_ratio: 0.0,
        }
    }
}

impl OverlapAreaLaw {
    pub(crate) fn validate(&self) -> Result<(), InvalidParameter> {
        positive("contact.law.area_stiffness", self.area_stiffness)?;
        positive("contact.law.tangential_ratio", self.tangential_ratio)?;
        non_negative("contact.law.damping_ratio", self.damping_ratio)
    }
}

impl ContactLaw for OverlapAreaLaw {
    fn name(&self) -> &'static str {
        "overlap_area"
    }
    fn as_overlap_area(&self) -> Option<&OverlapAreaLaw> {
        Some(self)
    }
    #[inline]
    fn force(&self, g: &ContactGeometry, m: &PairMotion, history: f64) -> ContactForce {
        let kn = self.area_stiffness * g.chord;
        elastic_force(
            self.area_stiffness * g.area,
            kn,
            self.tangential_ratio,
            self.damping_ratio,
            m,
            history,
        )
    }
    fn stiffness_at(&self, depth: f64, r1: f64, r2: f64) -> f64 {
        self.area_stiffness * lens_chord(depth, r1, r2)
    }
}
