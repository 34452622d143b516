//! Fabric measures (docs/theory.md §6.3).
//!
//! **Particle orientation**: with m = (cos θ, sin θ) the long axis of particle k,
//! F_ij = (1/N) Σ m_i m_j; the anisotropy Δ = F1 − F2 = |(1/N) Σ e^{2iθ_k}| (Curray's vector
//! magnitude, as used by Oda) and the mean direction θ̄ = ½ arg Σ e^{2iθ_k}, in [−π/2, π/2).
//! **Contact normals**: φ_ij = (1/N_c) Σ n_i n_j, with the second-order Fourier anisotropy
//! a = 2(φ1 − φ2) of E(θ) = (1/2π)[1 + a cos 2(θ − θ_a)] (Rothenburg & Bathurst 1989).

use crate::World;

/// A second-order directional fabric: magnitude and mean direction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fabric {
    /// Magnitude: Δ = F1 − F2 for orientations, a = 2(φ1 − φ2) for contact normals.
    pub magnitude: f64,
    /// Mean (major principal) direction (rad), in [−π/2, π/2).
    pub direction: f64,
    /// Number of directions averaged.
    pub count: usize,
}

fn second_order(angles: impl Iterator<Item = f64>) -> (f64, f64, usize) {
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for t in angles {
        let (s2, c2) = (2.0 * t).sin_cos();
        c += c2;
        s += s2;
        n += 1;
    }
    if n == 0 {
        return (0.0, 0.0, 0);
    }
    let (c, s) = (c / n as f64, s / n as f64);
    ((c * c + s * s).sqrt(), 0.5 * s.atan2(c), n)
}

fn wrap_half_pi(t: f64) -> f64 {
    let h = std::f64::consts::FRAC_PI_2;
    let mut t = t;
    while t >= h {
        t -= std::f64::consts::PI;
    }
    while t < -h {
        t += std::f64::consts::PI;
    }
    t
}

/// The second-order fabric of axial directions `angles` (rad), its magnitude times `factor`
/// (1 for orientations' Δ, 2 for contact normals' a).
pub fn axial_fabric(angles: &[f64], factor: f64) -> Fabric {
    let (m, d, n) = second_order(angles.iter().copied());
    Fabric {
        magnitude: factor * m,
        direction: wrap_half_pi(d),
        count: n,
    }
}

/// Long-axis orientation fabric of the given particles (Δ and θ̄).
pub fn orientation_fabric(world: &World, particles: &[usize]) -> Fabric {
    let (m, d, n) = second_order(particles.iter().map(|&i| world.particles.angle[i]));
    Fabric {
        magnitude: m,
        direction: wrap_half_pi(d),
        count: n,
    }
}

/// Contact-normal fabric of the active particle–particle contacts (a and θ_a).
pub fn contact_fabric(world: &World) -> Fabric {
    let normals: Vec<f64> = world
        .contacts
        .iter()
        .filter(|c| c.active)
        .map(|c| c.normal.angle())
        .collect();
    // ⟨cos 2θ⟩ = (a/2) cos 2θ_a for E(θ) = (1/2π)[1 + a cos 2(θ − θ_a)], so a = 2 |⟨e^{2iθ}⟩|
    axial_fabric(&normals, 2.0)
}

/// Coordination number Z = (2 N_pp + N_pw) / N over all particles: particle–particle contacts
/// count at both ends, wall contacts once.
pub fn coordination_number(world: &World) -> f64 {
    let n = world.particles.len();
    if n == 0 {
        return 0.0;
    }
    world
        .particles
        .contacts
        .iter()
        .map(|&c| c as f64)
        .sum::<f64>()
        / n as f64
}
