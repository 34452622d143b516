//! The O(N²) reference broad phase: the test oracle for the cell grid.
use crate::math::Vec2;

/// All pairs (i < j) with |x_i − x_j| < R_i + R_j + skin, sorted.
pub fn all_pairs(pos: &[Vec2], radius: &[f64], skin: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let r = radius[i] + radius[j] + skin;
            if (pos[i] - pos[j]).norm2() < r * r {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}
