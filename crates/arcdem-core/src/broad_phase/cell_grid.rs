//! Uniform cell grid: cell size ≥ 2 R_max + s, so every candidate of a particle lies in its own
//! or one of the 8 neighbouring cells. Particles are binned by a counting sort; each particle
//! then scans the 9 cells for partners j > i (in parallel over particles).
use crate::math::Vec2;
use rayon::prelude::*;

/// Candidate pairs (i < j) with |x_i − x_j| < R_i + R_j + skin, sorted by (i, j).
pub fn cell_grid_pairs(pos: &[Vec2], radius: &[f64], skin: f64) -> Vec<[u32; 2]> {
    let n = pos.len();
    if n < 2 {
        return Vec::new();
    }
    let rmax = radius.iter().copied().fold(0.0, f64::max);
    let cell = (2.0 * rmax + skin).max(1e-300);
    let (mut lo, mut hi) = (pos[0], pos[0]);
    for p in pos {
        lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
        hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
    }
    // Cap the grid size so that a few far-away particles cannot blow up memory.
    let max_cells = (4 * n).max(64) as f64;
    let mut cell = cell;
    while ((hi.x - lo.x) / cell + 1.0) * ((hi.y - lo.y) / cell + 1.0) > max_cells {
        cell *= 1.5;
    }
    let nx = ((hi.x - lo.x) / cell) as usize + 1;
    let ny = ((hi.y - lo.y) / cell) as usize + 1;
    let cell_of = |p: Vec2| -> (usize, usize) {
        let cx = (((p.x - lo.x) / cell) as usize).min(nx - 1);
        let cy = (((p.y - lo.y) / cell) as usize).min(ny - 1);
        (cx, cy)
    };
    let mut start = vec![0u32; nx * ny + 1];
    let cells: Vec<(usize, usize)> = pos.iter().map(|&p| cell_of(p)).collect();
    for &(cx, cy) in &cells {
        start[cy * nx + cx + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; n];
    for (i, &(cx, cy)) in cells.iter().enumerate() {
        let c = cy * nx + cx;
        members[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    let per_particle: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (cx, cy) = cells[i];
            let mut out = Vec::new();
            for yy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                for xx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                    let c = yy * nx + xx;
                    for &j in &members[start[c] as usize..start[c + 1] as usize] {
                        if (j as usize) <= i {
                            continue;
                        }
                        let r = radius[i] + radius[j as usize] + skin;
                        if (pos[i] - pos[j as usize]).norm2() < r * r {
                            out.push(j);
                        }
                    }
                }
            }
            out.sort_unstable();
            out
        })
        .collect();
    let total = per_particle.iter().map(Vec::len).sum();
    let mut pairs = Vec::with_capacity(total);
    for (i, js) in per_particle.iter().enumerate() {
        pairs.extend(js.iter().map(|&j| [i as u32, j]));
    }
    pairs
}
