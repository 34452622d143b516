//! The stress the particle contacts carry, by the Love–Weber average (docs/theory.md §5.1):
//! σ = (1/A) Σ_c f_c ⊗ l_c over the active particle–particle contacts, with f_c the force on
//! particle B and l_c = x_B − x_A the branch vector between the centroids (Pa, per unit
//! thickness; **compression positive**: a repulsive force points along the branch). Wall
//! contacts are left out, so this is the stress inside the assembly, not at its boundary.

use crate::World;

/// σ_ij = (1/`area`) Σ_c f_i l_j (Pa) over the active particle–particle contacts of `world`,
/// as [[σ_xx, σ_xy], [σ_yx, σ_yy]]. `area` is the region's (m²).
pub fn contact_stress(world: &World, area: f64) -> [[f64; 2]; 2] {
    let p = &world.particles.pos;
    let mut s = [[0.0; 2]; 2];
    for (c, pr) in world.contacts.iter().zip(&world.neighbours.pairs) {
        if !c.active {
            continue;
        }
        let l = p[pr[1] as usize] - p[pr[0] as usize];
        s[0][0] += c.force.x * l.x;
        s[0][1] += c.force.x * l.y;
        s[1][0] += c.force.y * l.x;
        s[1][1] += c.force.y * l.y;
    }
    s.map(|row| row.map(|v| v / area))
}

/// The mean stress ½ tr σ (Pa).
pub fn mean_stress(s: &[[f64; 2]; 2]) -> f64 {
    0.5 * (s[0][0] + s[1][1])
}
