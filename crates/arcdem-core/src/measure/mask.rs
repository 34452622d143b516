//! Masks: polygons whose vertices are attached to particles, and what is measured inside them
//! (Tong et al. 2013 §3.1, §3.3; docs/theory.md §5). Compression positive.
//!
//! **Stress, half-branch rule** (Love–Weber, Bagi 1996): every force a particle p receives —
//! from another particle, a wall or the membrane — acts at a point x_c and is carried by the
//! *half-branch* from the centroid x_p to x_c. The mask's stress is
//! σ = −(1/A) Σ λ (x_c − x_p) ⊗ F, λ the fraction of the half-branch's length inside the
//! polygon (area A), symmetrised. A particle crossing the mask's edge moves its half-branches
//! out gradually, so σ does not jump. The **centroid rule** counts the half-branches of the
//! particles whose centroid is inside, whole (λ = 1 or 0): the classical form, reported beside it.
//! **Strain** from the vertices: H = (1/A_ref) ∮ u ⊗ n ds over the reference polygon (u linear
//! along each edge: exact for an affine motion), ε = −½(H + Hᵀ); εv = 1 − A/A_ref. When a mask
//! is redefined, the strains of its earlier definitions are added (εv composed by area ratios).

use crate::boundary::{inside_polygon, polygon_area_centroid};
use crate::math::Vec2;
use crate::measure::{friction_angle, Fabric};
use crate::World;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Why a mask cannot be set up: the message names the mask.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MaskError {
    /// Fewer than three distinct vertices (before or after attaching them to particles).
    #[error("mask \"{name}\": {what} has {count} distinct vertices, at least 3 are needed")]
    TooFewVertices {
        /// mask name
        name: String,
        /// the polygon as given, or attached
        what: &'static str,
        /// vertices
        count: usize,
    },
    /// Two edges cross.
    #[error("mask \"{name}\": {what} is self-intersecting (edges {a} and {b} cross)")]
    SelfIntersecting {
        /// mask name
        name: String,
        /// the polygon as given, or attached
        what: &'static str,
        /// first edge
        a: usize,
        /// second edge
        b: usize,
    },
    /// A vertex lies outside the specimen.
    #[error("mask \"{name}\": vertex {vertex} at ({x:.2}, {y:.2}) mm or the edge from it lies outside the specimen")]
    Outside {
        /// mask name
        name: String,
        /// vertex index
        vertex: usize,
        /// x (mm)
        x: f64,
        /// y (mm)
        y: f64,
    },
    /// Too few particles inside.
    #[error("mask \"{name}\" holds {found} particles, at least {need} are needed (make it larger or lower masks.min_particles)")]
    TooFewParticles {
        /// mask name
        name: String,
        /// particles with their centroid inside
        found: usize,
        /// the minimum
        need: usize,
    },
}

/// A mask attached to particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mask {
    /// Name (`whole`, `up`, `mid`, `bottom` or the config's).
    pub name: String,
    /// The particles whose centroids are the vertices, counter-clockwise.
    pub vertices: Vec<u32>,
    /// The vertices' positions when the mask was (re)defined (m).
    pub reference: Vec<Vec2>,
    /// Strain of the earlier definitions (compression positive), added to the present one.
    pub strain_before: [[f64; 2]; 2],
    /// Π A/A_ref of the earlier definitions (1 for none).
    pub area_ratio_before: f64,
    /// Times redefined.
    pub redefinitions: u32,
}

/// What a mask measures at one moment (SI, compression positive).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaskMeasure {
    /// Area of the polygon (m²).
    pub area: f64,
    /// Stress by the half-branch rule (Pa): [[σxx, σxy], [σxy, σyy]].
    pub stress: [[f64; 2]; 2],
    /// Stress by the centroid rule (Pa).
    pub stress_centroid: [[f64; 2]; 2],
    /// Major and minor principal stresses (Pa) and the major's direction (rad from +x).
    pub principal: [f64; 3],
    /// σ1/σ3 of the principal stresses.
    pub stress_ratio: f64,
    /// Mobilised friction angle asin((σ1 − σ3)/(σ1 + σ3)) (rad).
    pub friction_angle: f64,
    /// Strain since the first definition (compression positive): [[εxx, εxy], [εxy, εyy]].
    pub strain: [[f64; 2]; 2],
    /// Volumetric strain 1 − A/A_0 (composed over redefinitions).
    pub volumetric_strain: f64,
    /// Void ratio inside, particles clipped against the polygon (raster).
    pub void_ratio: f64,
    /// Particles with their centroid inside.
    pub particles: usize,
    /// Mean contacts of those particles.
    pub coordination_number: f64,
    /// Long-axis fabric of those particles.
    pub orientation: Fabric,
    /// Contact-normal fabric of the particle contacts with their point inside.
    pub contacts: Fabric,
    /// Vertex particles with fewer than two contacts (a vertex that rattles; 0 normally).
    pub rattling_vertices: usize,
    /// The attached polygon is still simple (false: its numbers are not trustworthy).
    pub valid: bool,
    /// Times the mask was redefined before this measure.
    #[serde(default)]
    pub redefinitions: u32,
}

/// A mask to set up at the start of shearing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MaskShape {
    /// `whole` (the specimen less one largest grain length all round), `up`, `mid`,
    /// `bottom` (0.6 W × 0.2 H, centred at 0.8, 0.5 and 0.2 H): Tong et al.'s Figures 9 and 14.
    Preset {
        /// the preset's name
        name: String,
    },
    /// A polygon, its points relative to the specimen's bottom-left corner at the start of
    /// shearing (m).
    Polygon {
        /// the mask's name
        name: String,
        /// vertices (m)
        points: Vec<Vec2>,
    },
}

impl MaskShape {
    /// The mask's name.
    pub fn name(&self) -> &str {
        match self {
            MaskShape::Preset { name } | MaskShape::Polygon { name, .. } => name,
        }
    }
}

/// The preset names.
pub const PRESETS: [&str; 4] = ["whole", "up", "mid", "bottom"];

/// The masks of a test and how they are measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaskParams {
    /// The masks.
    pub shapes: Vec<MaskShape>,
    /// Fewest particles a mask may hold.
    pub min_particles: usize,
    /// Vertices per side of a preset rectangle.
    pub vertices_per_side: usize,
    /// Flexible boundary: redefine the whole mask every this much axial strain (0 = never).
    pub redefine_strain: f64,
    /// Pitch of the void-ratio raster (m).
    pub pitch: f64,
}

impl Default for MaskParams {
    fn default() -> Self {
        MaskParams {
            shapes: Vec::new(),
            min_particles: 30,
            vertices_per_side: 6,
            redefine_strain: 0.04,
            pitch: 1e-4,
        }
    }
}

/// The polygon of a mask shape in a specimen of bounding box [x0, y0, x1, y1] (m), `grain`
/// its largest grain length; a preset's rectangle has `per_side` vertices a side. None for an
/// unknown preset.
pub fn shape_polygon(
    shape: &MaskShape,
    bounds: [f64; 4],
    grain: f64,
    per_side: usize,
) -> Option<Vec<Vec2>> {
    let [x0, y0, x1, y1] = bounds;
    let (w, h) = (x1 - x0, y1 - y0);
    let rect = |a: f64, b: f64, c: f64, d: f64| {
        let corners = [
            Vec2::new(a, b),
            Vec2::new(c, b),
            Vec2::new(c, d),
            Vec2::new(a, d),
        ];
        let n = per_side.max(1);
        let mut v = Vec::with_capacity(4 * n);
        for k in 0..4 {
            let (p, q) = (corners[k], corners[(k + 1) % 4]);
            for j in 0..n {
                v.push(p + (q - p) * (j as f64 / n as f64));
            }
        }
        v
    };
    let band = |yc: f64| {
        rect(
            x0 + 0.2 * w,
            y0 + (yc - 0.1) * h,
            x0 + 0.8 * w,
            y0 + (yc + 0.1) * h,
        )
    };
    match shape {
        MaskShape::Preset { name } => match name.as_str() {
            "whole" => Some(rect(x0 + grain, y0 + grain, x1 - grain, y1 - grain)),
            "up" => Some(band(0.8)),
            "mid" => Some(band(0.5)),
            "bottom" => Some(band(0.2)),
            _ => None,
        },
        MaskShape::Polygon { points, .. } => {
            Some(points.iter().map(|&p| p + Vec2::new(x0, y0)).collect())
        }
    }
}

/// `n` points following a closed counter-clockwise outline at `depth` inside it: points
/// evenly spaced along it by length, each moved along the inward normal of the outline
/// smoothed over ± `depth` of length (a membrane chain is jagged at the grain scale).
pub fn inset_outline(outline: &[Vec2], depth: f64, n: usize) -> Vec<Vec2> {
    let m = outline.len();
    let mut cum = vec![0.0; m + 1];
    for k in 0..m {
        cum[k + 1] = cum[k] + (outline[(k + 1) % m] - outline[k]).norm();
    }
    let total = cum[m];
    let at = |s: f64| {
        let s = s.rem_euclid(total);
        let k = cum
            .partition_point(|&c| c <= s)
            .saturating_sub(1)
            .min(m - 1);
        let (a, b) = (outline[k], outline[(k + 1) % m]);
        let len = cum[k + 1] - cum[k];
        a + (b - a) * if len > 0.0 { (s - cum[k]) / len } else { 0.0 }
    };
    (0..n)
        .map(|j| {
            let s = total * j as f64 / n as f64;
            let t = at(s + depth) - at(s - depth);
            let inward = t.perp() * (1.0 / t.norm().max(1e-300));
            at(s) + inward * depth
        })
        .collect()
}

/// The masks' measures at one record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaskRecord {
    /// Step index.
    pub step: u64,
    /// Axial strain ε1 of the test.
    pub axial_strain: f64,
    /// One per mask, in the masks' order.
    pub measures: Vec<MaskMeasure>,
}

/// The first pair of crossing edges of a closed polygon, if any.
pub fn crossing_edges(poly: &[Vec2]) -> Option<(usize, usize)> {
    let n = poly.len();
    let seg = |k: usize| (poly[k], poly[(k + 1) % n]);
    for a in 0..n {
        for b in a + 2..n {
            if a == 0 && b == n - 1 {
                continue; // neighbours through the closing vertex
            }
            let ((p, q), (r, s)) = (seg(a), seg(b));
            let d = (q - p).cross(s - r);
            if d == 0.0 {
                continue;
            }
            let t = (r - p).cross(s - r) / d;
            let u = (r - p).cross(q - p) / d;
            if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
                return Some((a, b));
            }
        }
    }
    None
}

/// True when the segment a → b crosses an edge of the closed polygon.
fn edge_leaves(poly: &[Vec2], a: Vec2, b: Vec2) -> bool {
    let n = poly.len();
    (0..n).any(|k| {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        let d = (b - a).cross(q - p);
        if d == 0.0 {
            return false;
        }
        let t = (p - a).cross(q - p) / d;
        let u = (p - a).cross(b - a) / d;
        (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)
    })
}

/// The fraction of the segment a → b inside the closed polygon.
pub fn inside_fraction(poly: &[Vec2], a: Vec2, b: Vec2) -> f64 {
    let n = poly.len();
    let e = b - a;
    let mut ts = [0.0f64; 34];
    let mut m = 0usize;
    let mut extra: Vec<f64> = Vec::new();
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        let f = q - p;
        let d = e.cross(f);
        if d == 0.0 {
            continue;
        }
        let t = (p - a).cross(f) / d;
        let u = (p - a).cross(e) / d;
        if t > 0.0 && t < 1.0 && (0.0..=1.0).contains(&u) {
            if m < ts.len() {
                ts[m] = t;
                m += 1;
            } else {
                extra.push(t);
            }
        }
    }
    if m == 0 {
        return if inside_polygon(poly, a + e * 0.5) {
            1.0
        } else {
            0.0
        };
    }
    let mut all: Vec<f64> = ts[..m].iter().copied().chain(extra).collect();
    all.push(0.0);
    all.push(1.0);
    all.sort_by(f64::total_cmp);
    all.windows(2)
        .filter(|w| w[1] > w[0] && inside_polygon(poly, a + e * (0.5 * (w[0] + w[1]))))
        .map(|w| w[1] - w[0])
        .sum()
}

/// Every force on every particle with its point of application: (particle, point, force on
/// the particle) for the particle contacts (both sides), the wall contacts and the `extra`
/// point loads (e.g. the membrane's).
pub fn point_loads(world: &World, extra: &[(u32, Vec2, Vec2)]) -> Vec<(usize, Vec2, Vec2)> {
    let mut v = Vec::new();
    for (c, pr) in world.contacts.iter().zip(&world.neighbours.pairs) {
        if c.active {
            v.push((pr[1] as usize, c.point, c.force));
            v.push((pr[0] as usize, c.point, -c.force));
        }
    }
    for w in world.wall_forces() {
        v.push((w.particle, w.point, w.force));
    }
    v.extend(extra.iter().map(|&(i, x, f)| (i as usize, x, f)));
    v
}

/// The raster of points of pitch `pitch` over a polygon's bounding box (x0, y0)–(x1, y1):
/// `nx` × `ny` cell centres, row by row, and which of them lie inside the polygon.
#[derive(Clone, Debug)]
pub struct Raster {
    /// The polygon's least x (m).
    pub x0: f64,
    /// The polygon's least y (m).
    pub y0: f64,
    /// The polygon's greatest x (m).
    pub x1: f64,
    /// The polygon's greatest y (m).
    pub y1: f64,
    /// The spacing of the points (m).
    pub pitch: f64,
    /// Cells per row.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Cell (k, j) at `j * nx + k`: its centre inside the polygon.
    pub inside: Vec<bool>,
}

impl Raster {
    /// The raster of `poly` (closed, either orientation) at `pitch` (m, > 0).
    pub fn of_polygon(poly: &[Vec2], pitch: f64) -> Raster {
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for q in poly {
            (x0, y0, x1, y1) = (x0.min(q.x), y0.min(q.y), x1.max(q.x), y1.max(q.y));
        }
        let nx = ((x1 - x0) / pitch) as usize + 1;
        let ny = ((y1 - y0) / pitch) as usize + 1;
        let mut r = Raster {
            x0,
            y0,
            x1,
            y1,
            pitch,
            nx,
            ny,
            inside: vec![false; nx * ny],
        };
        // the polygon row by row: its crossings of each row, sorted, bound the inside spans
        let mut xs = Vec::new();
        for j in 0..ny {
            let y = r.centre(0, j).y;
            xs.clear();
            for m in 0..poly.len() {
                let (a, b) = (poly[m], poly[(m + 1) % poly.len()]);
                if (a.y > y) != (b.y > y) {
                    xs.push(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
                }
            }
            xs.sort_by(f64::total_cmp);
            for span in xs.chunks_exact(2) {
                let ka = ((span[0] - x0) / pitch - 0.5).ceil().max(0.0) as usize;
                let kb = ((span[1] - x0) / pitch - 0.5).floor();
                if kb < 0.0 {
                    continue;
                }
                for k in ka..=(kb as usize).min(nx - 1) {
                    r.inside[j * nx + k] = true;
                }
            }
        }
        r
    }

    /// The centre of cell (k, j).
    #[inline]
    pub fn centre(&self, k: usize, j: usize) -> Vec2 {
        Vec2::new(
            self.x0 + (k as f64 + 0.5) * self.pitch,
            self.y0 + (j as f64 + 0.5) * self.pitch,
        )
    }
}

/// Rows of the raster per work item of [`solid_fraction`] (never changes the result).
const SOLID_BAND: usize = 32;

/// The solid fraction inside a closed polygon: the share of the points of a raster of pitch
/// `pitch` (m) inside it that lie inside a particle (outlines as 96-gons, overlaps counted
/// once). Also returns the polygon's area.
pub fn solid_fraction(world: &World, poly: &[Vec2], pitch: f64) -> (f64, f64) {
    assert!(
        pitch > 0.0,
        "solid_fraction: the raster pitch must be positive, got {pitch}"
    );
    let (area, _) = polygon_area_centroid(poly);
    let mut raster = Raster::of_polygon(poly, pitch);
    let mut inside = std::mem::take(&mut raster.inside);
    let (x0, y0, x1, y1) = (raster.x0, raster.y0, raster.x1, raster.y1);
    let (nx, ny) = (raster.nx, raster.ny);
    let at = |k: usize, j: usize| raster.centre(k, j);
    let total = inside.iter().filter(|&&b| b).count();
    let outlines: Vec<Vec<Vec2>> = world.shapes.iter().map(|s| s.polygon(96)).collect();
    let p = &world.particles;
    // the particles whose bounding box meets the raster: (id, columns k0..k1, rows j0..j1)
    let boxes: Vec<(usize, [usize; 4])> = (0..p.len())
        .filter_map(|i| {
            let r = world.bounding_radius(i);
            let c = p.pos[i];
            if c.x + r < x0 || c.x - r > x1 || c.y + r < y0 || c.y - r > y1 {
                return None;
            }
            let k0 = ((c.x - r - x0) / pitch).max(0.0) as usize;
            let k1 = (((c.x + r - x0) / pitch).max(0.0) as usize + 1).min(nx);
            let j0 = ((c.y - r - y0) / pitch).max(0.0) as usize;
            let j1 = (((c.y + r - y0) / pitch).max(0.0) as usize + 1).min(ny);
            Some((i, [k0, k1, j0, j1]))
        })
        .collect();
    // bands of SOLID_BAND rows, each with the particles whose rows reach it, marked in
    // parallel: a cell is solid when some particle's outline holds its centre, each band
    // counts its own cells once, so the count is the serial scan's for any thread count
    let bands = ny.div_ceil(SOLID_BAND);
    let mut in_band: Vec<Vec<usize>> = vec![Vec::new(); bands];
    for (n, &(_, [_, _, j0, j1])) in boxes.iter().enumerate() {
        for list in &mut in_band[j0 / SOLID_BAND..j1.div_ceil(SOLID_BAND).min(bands)] {
            list.push(n);
        }
    }
    let solid: usize = inside
        .par_chunks_mut(SOLID_BAND * nx)
        .zip(in_band.par_iter())
        .enumerate()
        .map(|(band, (cells, list))| {
            let first = band * SOLID_BAND;
            let last = first + cells.len() / nx;
            let (mut solid, mut g) = (0usize, Vec::new());
            for &n in list {
                let (i, [k0, k1, j0, j1]) = boxes[n];
                let c = p.pos[i];
                let (sn, cs) = p.angle[i].sin_cos();
                g.clear();
                g.extend(
                    outlines[p.shape[i] as usize]
                        .iter()
                        .map(|q| c + q.rotate_cs(cs, sn)),
                );
                for j in j0.max(first)..j1.min(last) {
                    for k in k0..k1 {
                        let cell = &mut cells[(j - first) * nx + k];
                        if !*cell {
                            continue;
                        }
                        let q = at(k, j);
                        if (0..g.len())
                            .all(|m| (g[(m + 1) % g.len()] - g[m]).cross(q - g[m]) >= 0.0)
                        {
                            *cell = false; // counted once
                            solid += 1;
                        }
                    }
                }
            }
            solid
        })
        .sum();
    (solid as f64 / total.max(1) as f64, area)
}

fn symmetric(s: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let xy = 0.5 * (s[0][1] + s[1][0]);
    [[s[0][0], xy], [xy, s[1][1]]]
}

/// Principal values (major, minor) and the major's direction of a symmetric 2 × 2 tensor.
pub fn principal(s: &[[f64; 2]; 2]) -> [f64; 3] {
    let avg = 0.5 * (s[0][0] + s[1][1]);
    let half = 0.5 * (s[0][0] - s[1][1]);
    let r = (half * half + s[0][1] * s[0][1]).sqrt();
    [avg + r, avg - r, 0.5 * (2.0 * s[0][1]).atan2(2.0 * half)]
}

impl Mask {
    /// Attach the polygon `given` (m, either orientation) to the particles of `world`: each
    /// vertex goes to the nearest particle with at least two contacts. Refused when it has
    /// fewer than three vertices, crosses itself, has a vertex outside `specimen` (the
    /// specimen's outline), or holds fewer than `min_particles` particles.
    pub fn attach(
        name: &str,
        given: &[Vec2],
        world: &World,
        specimen: &[Vec2],
        min_particles: usize,
    ) -> Result<Mask, MaskError> {
        let name = name.to_string();
        let mut poly: Vec<Vec2> = given.to_vec();
        poly.dedup();
        if poly.len() < 3 {
            return Err(MaskError::TooFewVertices {
                name,
                what: "the polygon as given",
                count: poly.len(),
            });
        }
        if polygon_area_centroid(&poly).0 < 0.0 {
            poly.reverse();
        }
        if let Some((a, b)) = crossing_edges(&poly) {
            return Err(MaskError::SelfIntersecting {
                name,
                what: "the polygon as given",
                a,
                b,
            });
        }
        for (k, v) in poly.iter().enumerate() {
            let next = poly[(k + 1) % poly.len()];
            if !inside_polygon(specimen, *v) || edge_leaves(specimen, *v, next) {
                return Err(MaskError::Outside {
                    name,
                    vertex: k,
                    x: v.x * 1e3,
                    y: v.y * 1e3,
                });
            }
        }
        let p = &world.particles;
        let mut vertices = Vec::with_capacity(poly.len());
        for &v in &poly {
            let nearest = (0..p.len())
                .filter(|&i| p.contacts[i] >= 2)
                .min_by(|&a, &b| (p.pos[a] - v).norm2().total_cmp(&(p.pos[b] - v).norm2()));
            match nearest {
                Some(i) => vertices.push(i as u32),
                None => {
                    return Err(MaskError::TooFewParticles {
                        name,
                        found: 0,
                        need: min_particles,
                    })
                }
            }
        }
        // one vertex per particle: a particle met again further on would pinch the polygon
        let mut seen = std::collections::HashSet::new();
        vertices.retain(|&i| seen.insert(i));
        let mut attached: Vec<Vec2> = vertices.iter().map(|&i| p.pos[i as usize]).collect();
        if polygon_area_centroid(&attached).0 < 0.0 {
            vertices.reverse();
            attached.reverse();
        }
        if attached.len() < 3 {
            return Err(MaskError::TooFewVertices {
                name,
                what: "the polygon attached to particles",
                count: attached.len(),
            });
        }
        if let Some((a, b)) = crossing_edges(&attached) {
            return Err(MaskError::SelfIntersecting {
                name,
                what: "the polygon attached to particles",
                a,
                b,
            });
        }
        let found = (0..p.len())
            .filter(|&i| inside_polygon(&attached, p.pos[i]))
            .count();
        if found < min_particles {
            return Err(MaskError::TooFewParticles {
                name,
                found,
                need: min_particles,
            });
        }
        Ok(Mask {
            name,
            vertices,
            reference: attached,
            strain_before: [[0.0; 2]; 2],
            area_ratio_before: 1.0,
            redefinitions: 0,
        })
    }

    /// Redefine the mask on a new polygon (same name), carrying its strain so far.
    pub fn redefine(
        &self,
        given: &[Vec2],
        world: &World,
        specimen: &[Vec2],
        min_particles: usize,
    ) -> Result<Mask, MaskError> {
        let mut m = Mask::attach(&self.name, given, world, specimen, min_particles)?;
        m.strain_before = self.strain(world);
        m.area_ratio_before = self.area_ratio_before
            * polygon_area_centroid(&self.polygon(world)).0
            / polygon_area_centroid(&self.reference).0;
        m.redefinitions = self.redefinitions + 1;
        Ok(m)
    }

    /// The polygon now: the vertex particles' centroids.
    pub fn polygon(&self, world: &World) -> Vec<Vec2> {
        self.vertices
            .iter()
            .map(|&i| world.particles.pos[i as usize])
            .collect()
    }

    /// The strain since the first definition (compression positive).
    pub fn strain(&self, world: &World) -> [[f64; 2]; 2] {
        let now = self.polygon(world);
        let r = &self.reference;
        let n = r.len();
        let a0 = polygon_area_centroid(r).0;
        let mut h = [[0.0; 2]; 2];
        for k in 0..n {
            let j = (k + 1) % n;
            let u = ((now[k] - r[k]) + (now[j] - r[j])) * 0.5;
            let e = r[j] - r[k];
            let nrm = Vec2::new(e.y, -e.x); // outward normal × length (counter-clockwise)
            h[0][0] += u.x * nrm.x;
            h[0][1] += u.x * nrm.y;
            h[1][0] += u.y * nrm.x;
            h[1][1] += u.y * nrm.y;
        }
        let s = symmetric(h);
        let b = self.strain_before;
        [
            [b[0][0] - s[0][0] / a0, b[0][1] - s[0][1] / a0],
            [b[1][0] - s[1][0] / a0, b[1][1] - s[1][1] / a0],
        ]
    }

    /// Measure the mask now. `loads` from [`point_loads`]; `pitch` of the void-ratio raster.
    pub fn measure(&self, world: &World, loads: &[(usize, Vec2, Vec2)], pitch: f64) -> MaskMeasure {
        let poly = self.polygon(world);
        let p = &world.particles;
        let inside: Vec<bool> = (0..p.len())
            .map(|i| inside_polygon(&poly, p.pos[i]))
            .collect();
        let (mut s, mut sc) = ([[0.0; 2]; 2], [[0.0; 2]; 2]);
        for &(i, x, f) in loads {
            let b = x - p.pos[i];
            let lam = inside_fraction(&poly, p.pos[i], x);
            let c = if inside[i] { 1.0 } else { 0.0 };
            let t = [[b.x * f.x, b.x * f.y], [b.y * f.x, b.y * f.y]];
            for r in 0..2 {
                for q in 0..2 {
                    s[r][q] -= lam * t[r][q];
                    sc[r][q] -= c * t[r][q];
                }
            }
        }
        let (fraction, area) = solid_fraction(world, &poly, pitch);
        let scale = 1.0 / area;
        let s = symmetric(s).map(|row| row.map(|v| v * scale));
        let sc = symmetric(sc).map(|row| row.map(|v| v * scale));
        let pr = principal(&s);
        // a mask with no compressive minor stress has no ratio (NaN, left out of the peaks)
        let ratio = if pr[1] > 0.0 { pr[0] / pr[1] } else { f64::NAN };
        let ids: Vec<usize> = (0..p.len()).filter(|&i| inside[i]).collect();
        let coordination =
            ids.iter().map(|&i| p.contacts[i] as f64).sum::<f64>() / ids.len().max(1) as f64;
        let normals: Vec<f64> = world
            .contacts
            .iter()
            .filter(|c| c.active && inside_polygon(&poly, c.point))
            .map(|c| c.normal.angle())
            .collect();
        MaskMeasure {
            area,
            stress: s,
            stress_centroid: sc,
            principal: pr,
            stress_ratio: ratio,
            friction_angle: friction_angle(ratio),
            strain: self.strain(world),
            volumetric_strain: 1.0
                - self.area_ratio_before * area / polygon_area_centroid(&self.reference).0,
            void_ratio: (1.0 - fraction) / fraction,
            particles: ids.len(),
            coordination_number: coordination,
            orientation: super::orientation_fabric(world, &ids),
            contacts: super::fabric::axial_fabric(&normals, 2.0),
            rattling_vertices: self
                .vertices
                .iter()
                .filter(|&&i| p.contacts[i as usize] < 2)
                .count(),
            valid: crossing_edges(&poly).is_none(),
            redefinitions: self.redefinitions,
        }
    }
}
