//! Localisation fields (Tong et al. 2013 §3.2, Figures 12–13; docs/theory.md §5.4): a grid
//! painted on the specimen at the start of shearing and carried by the particles, each
//! particle's rotation since then, and an estimate of the shear band from the rotations.
//!
//! **Grid**: the nodes of a regular grid over the specimen are located, at the start of
//! shearing, in the Delaunay triangulation of the particle centroids (`spade`), with their
//! barycentric coordinates; a node's deformed position is the same combination of the three
//! centroids now (piecewise-linear: exact for an affine motion of the centroids). Nodes outside
//! the centroids' hull follow their nearest particle.
//!
//! **Band** (*choice*, docs/theory.md §5.4): under axial compression a band rising from left to
//! right ("b") is sheared so that its particles turn counter-clockwise, one falling from left to
//! right ("a") clockwise. So, with ω_i the rotation of particle i and m the median, the
//! activity of a direction θ > 0 is the counter-clockwise excess max(ω_i − m, 0), of θ < 0 the
//! clockwise excess max(m − ω_i, 0); grains that were within 3 d̄ of the bounding box of the
//! centroids at the start of shearing (they roll along the platens and the sides, and stay at
//! the edge as a flexible specimen bulges) are left out. For every direction 20° ≤ |θ| ≤ 80° (1° steps) the
//! particles are binned by their distance from a line of direction θ (bins a band-width
//! w = 6 d̄ wide, shifted by w/4; a bin with fewer than half the grains of the direction's
//! fullest bin clips a corner and is left out), and the band is the (θ, bin) whose mean activity stands
//! highest over the specimen's mean of the same activity (its *contrast*; below 1.25, or less
//! than 6 standard errors above that mean, no band is reported) and that crosses the specimen:
//! each third of its grains along it carries a third of its excess over that mean or more. Its thickness is the width of the activity profile across it at half its
//! height above that mean. A second band of the other slope with at least 0.7 × the first's contrast
//! makes the pattern "X"; else the first band's slope gives "a" (Tatsuoka et al.'s type a,
//! from the upper left towards the lower right corner) or "b".

use crate::math::Vec2;
use serde::{Deserialize, Serialize};
use spade::{DelaunayTriangulation, HasPosition, Point2, PositionInTriangulation, Triangulation};

/// A grid painted on the specimen at the start of shearing.
#[derive(Clone, Debug, PartialEq)]
pub struct PaintedGrid {
    /// Nodes per row and per column.
    pub nx: usize,
    /// Rows of nodes.
    pub ny: usize,
    /// Each node: three particle ids and their barycentric weights.
    pub weights: Vec<([usize; 3], [f64; 3])>,
}

#[derive(Clone, Copy)]
struct Site {
    at: Point2<f64>,
    id: usize,
}

impl HasPosition for Site {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.at
    }
}

impl PaintedGrid {
    /// Paint a grid of `cells` cells across the height (square cells) over `bounds`
    /// [x0, y0, x1, y1] (m), on the centroids `pos0` at the start of shearing.
    pub fn paint(pos0: &[Vec2], bounds: [f64; 4], cells: usize) -> PaintedGrid {
        let [x0, y0, x1, y1] = bounds;
        let h = (y1 - y0) / cells.max(1) as f64;
        let nx = ((x1 - x0) / h).round().max(1.0) as usize + 1;
        let ny = cells.max(1) + 1;
        let sites: Vec<Site> = pos0
            .iter()
            .enumerate()
            .map(|(id, p)| Site {
                at: Point2::new(p.x, p.y),
                id,
            })
            .collect();
        let tri: DelaunayTriangulation<Site> =
            DelaunayTriangulation::bulk_load(sites).unwrap_or_default();
        let dx = (x1 - x0) / (nx - 1) as f64;
        let mut weights = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let q = Vec2::new(x0 + i as f64 * dx, y0 + j as f64 * h);
                weights.push(Self::locate(&tri, q));
            }
        }
        PaintedGrid { nx, ny, weights }
    }

    fn locate(tri: &DelaunayTriangulation<Site>, q: Vec2) -> ([usize; 3], [f64; 3]) {
        let pt = Point2::new(q.x, q.y);
        match tri.locate(pt) {
            PositionInTriangulation::OnFace(f) => {
                let f = tri.face(f);
                let v = f.vertices();
                let p: Vec<Vec2> = v
                    .iter()
                    .map(|v| Vec2::new(v.position().x, v.position().y))
                    .collect();
                let d = (p[1] - p[0]).cross(p[2] - p[0]);
                let l1 = (q - p[0]).cross(p[2] - p[0]) / d;
                let l2 = (p[1] - p[0]).cross(q - p[0]) / d;
                (
                    [v[0].data().id, v[1].data().id, v[2].data().id],
                    [1.0 - l1 - l2, l1, l2],
                )
            }
            PositionInTriangulation::OnEdge(e) => {
                let e = tri.directed_edge(e);
                let [a, b] = e.vertices();
                let (pa, pb) = (a.position(), b.position());
                let (pa, pb) = (Vec2::new(pa.x, pa.y), Vec2::new(pb.x, pb.y));
                let t = ((q - pa).dot(pb - pa) / (pb - pa).norm2()).clamp(0.0, 1.0);
                ([a.data().id, b.data().id, a.data().id], [1.0 - t, t, 0.0])
            }
            PositionInTriangulation::OnVertex(v) => {
                let id = tri.vertex(v).data().id;
                ([id; 3], [1.0, 0.0, 0.0])
            }
            _ => {
                // outside the hull: the nearest particle carries the node
                let id = tri.nearest_neighbor(pt).map(|v| v.data().id).unwrap_or(0);
                ([id; 3], [1.0, 0.0, 0.0])
            }
        }
    }

    /// The grid's nodes now (row by row, nx a row), on the centroids `pos`.
    pub fn nodes(&self, pos: &[Vec2]) -> Vec<Vec2> {
        self.weights
            .iter()
            .map(|(ids, w)| pos[ids[0]] * w[0] + pos[ids[1]] * w[1] + pos[ids[2]] * w[2])
            .collect()
    }

    /// The grid's lines now: its rows, then its columns.
    pub fn lines(&self, pos: &[Vec2]) -> Vec<Vec<Vec2>> {
        let n = self.nodes(pos);
        let mut out = Vec::with_capacity(self.nx + self.ny);
        for j in 0..self.ny {
            out.push(n[j * self.nx..(j + 1) * self.nx].to_vec());
        }
        for i in 0..self.nx {
            out.push((0..self.ny).map(|j| n[j * self.nx + i]).collect());
        }
        out
    }
}

/// The contrast below which no band is reported.
pub const MIN_CONTRAST: f64 = 1.25;

/// How many standard errors a band's mean activity must stand above the specimen's: the best
/// of the ~10⁴ overlapping bins of a field of independent normal noise stands 2.6–3.6 above it
/// (1 000 to 11 000 grains; docs/theory.md §5.4).
pub const MIN_SIGNIFICANCE: f64 = 6.0;

/// An estimated shear band.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShearBand {
    /// Direction of the band from +x, CCW (degrees, in (−90, 90]).
    pub angle_deg: f64,
    /// Thickness across it (m).
    pub thickness: f64,
    /// Mean activity in the band over the specimen's mean of the same activity (the rotation
    /// in the band's sense of shear).
    pub contrast: f64,
    /// "a" (falling from left to right), "b" (rising) or "X" (two crossing bands).
    pub kind: String,
    /// The second band's direction when the pattern is "X" (degrees).
    pub second_angle_deg: Option<f64>,
    /// The strongest band of the other slope (more than 30° away), whether or not it makes an
    /// "X": its contrast (0 when no bin of that slope passes the significance and
    /// whole-length tests) and its direction (degrees; None when the contrast is 0). The
    /// pattern is "X" when `other_slope_contrast` ≥ [`X_PATTERN_SHARE`] × `contrast` and
    /// ≥ [`MIN_CONTRAST`]: these two show a reader the margin of that decision. Each slope's
    /// contrast is over its own sense of rotation's mean, so the two compare how far each
    /// band stands out of its own sense's background, not their strengths.
    pub other_slope_contrast: f64,
    /// The direction of that candidate (degrees), None when `other_slope_contrast` is 0.
    pub other_slope_angle_deg: Option<f64>,
}

/// A second band of the other slope with at least this share of the first's contrast makes
/// the pattern "X".
pub const X_PATTERN_SHARE: f64 = 0.7;

/// The layer along the platens and the sides (in mean grain sizes) left out of the band
/// estimate: grains there roll along the boundary and would pass for a band.
pub const BOUNDARY_LAYER_SIZES: f64 = 3.0;

/// Each third of a band's grains along it must carry at least this share of the band's
/// excess activity over the specimen's mean: a band crosses the specimen, while a layer of
/// grains rolling along one platen or one side crosses an inclined bin at one end only.
pub const MIN_THIRD_SHARE: f64 = 1.0 / 3.0;

/// Estimate the shear band from the particles' centroids `pos` now, their centroids `pos0` at
/// the start of shearing and their rotations `rotation` (rad) since then, `size` the mean grain
/// size (m). Grains that were within [`BOUNDARY_LAYER_SIZES`] sizes of the bounding box of
/// `pos0` are left out (pass `pos` again when the start is not known); None with fewer than 10
/// left, or when `pos0` and `pos` differ in length.
pub fn shear_band(pos: &[Vec2], pos0: &[Vec2], rotation: &[f64], size: f64) -> Option<ShearBand> {
    if pos.len() < 10 || !(size > 0.0) || pos0.len() != pos.len() {
        return None;
    }
    let (lo, hi) = pos0.iter().fold(
        (Vec2::new(f64::MAX, f64::MAX), Vec2::new(f64::MIN, f64::MIN)),
        |(a, b), p| {
            (
                Vec2::new(a.x.min(p.x), a.y.min(p.y)),
                Vec2::new(b.x.max(p.x), b.y.max(p.y)),
            )
        },
    );
    let layer = BOUNDARY_LAYER_SIZES * size;
    let (pos, rotation): (Vec<Vec2>, Vec<f64>) = pos
        .iter()
        .zip(pos0)
        .zip(rotation)
        .filter(|((_, q), _)| {
            q.x > lo.x + layer && q.x < hi.x - layer && q.y > lo.y + layer && q.y < hi.y - layer
        })
        .map(|((p, _), r)| (*p, *r))
        .unzip();
    let (pos, rotation) = (&pos[..], &rotation[..]);
    let n = pos.len();
    if n < 10 {
        return None;
    }
    let mut sorted = rotation.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[n / 2];
    // the sense of rotation that shears a band of each slope under compression, and each
    // sense's mean over the specimen (a sense no grain turns in has none: no band of that
    // slope)
    let ccw: Vec<f64> = rotation.iter().map(|r| (r - median).max(0.0)).collect();
    let cw: Vec<f64> = rotation.iter().map(|r| (median - r).max(0.0)).collect();
    let moments = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n as f64;
        (m, var.sqrt())
    };
    let (ccw_m, cw_m) = (moments(&ccw), moments(&cw));
    if !(ccw_m.0 + cw_m.0 > 0.0) {
        return None;
    }
    let activity = |theta: f64| {
        if theta > 0.0 {
            (&ccw, ccw_m)
        } else {
            (&cw, cw_m)
        }
    };
    let c = pos.iter().fold(Vec2::ZERO, |a, &p| a + p) * (1.0 / n as f64);
    let w = 6.0 * size;
    // (contrast, offset) of the best bin for a direction
    let best_at = |theta: f64| -> (f64, f64) {
        let (act, (mean, sd)) = activity(theta);
        if !(mean > 0.0) {
            return (0.0, 0.0);
        }
        let nrm = Vec2::new(-theta.sin(), theta.cos());
        let dir = Vec2::new(theta.cos(), theta.sin());
        let s: Vec<f64> = pos.iter().map(|&p| (p - c).dot(nrm)).collect();
        let (lo, hi) = s
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        // the bins' sums and counts
        let mut bins = Vec::new();
        let mut start = lo;
        while start + w <= hi + 1e-12 {
            let (mut sum, mut k) = (0.0, 0usize);
            for (si, ai) in s.iter().zip(act) {
                if *si >= start && *si < start + w {
                    sum += ai;
                    k += 1;
                }
            }
            bins.push((sum, k, start));
            start += 0.25 * w;
        }
        // a band crosses the specimen: a bin that clips a corner (fewer than half the grains
        // of the direction's fullest bin, or under 10) is no band, and its few grains would
        // stand out of any noise; a band's mean stands above the specimen's by
        // MIN_SIGNIFICANCE standard errors of a mean of k grains' activities; and its activity
        // runs along its whole length (each third of its grains along it, MIN_THIRD_SHARE)
        let fullest = bins.iter().map(|b| b.1).max().unwrap_or(0);
        let along_whole_length = |from: f64, excess: f64| {
            let mut g: Vec<(f64, f64)> = pos
                .iter()
                .zip(&s)
                .zip(act)
                .filter(|((_, si), _)| **si >= from && **si < from + w)
                .map(|((p, _), a)| ((*p - c).dot(dir), *a))
                .collect();
            g.sort_by(|a, b| a.0.total_cmp(&b.0));
            let third = g.len() / 3;
            third > 0
                && g.chunks(third).take(3).all(|part| {
                    let m = part.iter().map(|x| x.1).sum::<f64>() / part.len() as f64;
                    m - mean >= MIN_THIRD_SHARE * excess
                })
        };
        let mut best = (0.0, 0.0);
        for &(sum, k, start) in &bins {
            let bin_mean = sum / k.max(1) as f64;
            let significant = bin_mean - mean >= MIN_SIGNIFICANCE * sd / (k.max(1) as f64).sqrt();
            if k >= 10 && 2 * k >= fullest && significant {
                let contrast = bin_mean / mean;
                if contrast > best.0 && along_whole_length(start, bin_mean - mean) {
                    best = (contrast, start + 0.5 * w);
                }
            }
        }
        best
    };
    // inclined directions only: a horizontal or vertical line is no shear band of a
    // compression test (and the layers along the platens and the sides would pass for one)
    let scan: Vec<(f64, f64, f64)> = (-80..=-20)
        .chain(20..=80)
        .map(|d| {
            let t = (d as f64).to_radians();
            let (k, off) = best_at(t);
            (k, t, off)
        })
        .collect();
    let first = scan
        .iter()
        .copied()
        .fold((0.0, 0.0, 0.0), |b, x| if x.0 > b.0 { x } else { b });
    let (contrast, theta, offset) = first;
    // the best bin of any field beats its mean a little: a band must stand out
    if contrast < MIN_CONTRAST {
        return None;
    }
    // thickness: the activity profile across the band, its width at half height above mean
    let nrm = Vec2::new(-theta.sin(), theta.cos());
    let step = 0.5 * size;
    let (act, (mean, _)) = activity(theta);
    let profile = |s0: f64| {
        let (mut sum, mut k) = (0.0, 0usize);
        for (p, a) in pos.iter().zip(act) {
            if ((*p - c).dot(nrm) - s0).abs() < 1.5 * size {
                sum += a;
                k += 1;
            }
        }
        if k > 0 {
            sum / k as f64
        } else {
            0.0
        }
    };
    let peak = profile(offset);
    let half = mean + 0.5 * (peak - mean);
    let (mut up, mut down) = (offset, offset);
    while profile(up + step) > half && up - offset < 100.0 * size {
        up += step;
    }
    while profile(down - step) > half && offset - down < 100.0 * size {
        down -= step;
    }
    let thickness = (up - down + step).max(step);
    // a second band of the other slope
    let second = scan
        .iter()
        .copied()
        .filter(|x| {
            // the angle between the two lines (directions are axial: fold into [0, π/2])
            let d = (x.1 - theta).rem_euclid(std::f64::consts::PI);
            x.1 * theta < 0.0 && d.min(std::f64::consts::PI - d) > 30f64.to_radians()
        })
        .fold((0.0, 0.0, 0.0), |b, x| if x.0 > b.0 { x } else { b });
    let x_pattern = second.0 >= X_PATTERN_SHARE * contrast && second.0 >= MIN_CONTRAST;
    let kind = if x_pattern {
        "X"
    } else if theta < 0.0 {
        "a"
    } else {
        "b"
    };
    Some(ShearBand {
        angle_deg: theta.to_degrees(),
        thickness,
        contrast,
        kind: kind.to_string(),
        second_angle_deg: x_pattern.then(|| second.1.to_degrees()),
        other_slope_contrast: second.0,
        other_slope_angle_deg: (second.0 > 0.0).then(|| second.1.to_degrees()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> Vec<Vec2> {
        // a jittered lattice of 40 × 80 points over 0.04 × 0.08 m
        let mut v = Vec::new();
        for j in 0..80 {
            for i in 0..40 {
                let jit = ((i * 7 + j * 13) % 11) as f64 * 1e-5;
                v.push(Vec2::new(i as f64 * 1e-3 + jit, j as f64 * 1e-3 - jit));
            }
        }
        v
    }

    #[test]
    fn the_grid_of_an_affine_motion_is_affine_and_a_rotation_leaves_it_undeformed() {
        let p0 = cloud();
        let g = PaintedGrid::paint(&p0, [0.002, 0.002, 0.037, 0.077], 12);
        let n0 = g.nodes(&p0);
        // pure shear: x → (1 + e) x, y → (1 − e) y
        let e = 0.03;
        let p1: Vec<Vec2> = p0
            .iter()
            .map(|q| Vec2::new((1.0 + e) * q.x, (1.0 - e) * q.y))
            .collect();
        for (a, b) in n0.iter().zip(g.nodes(&p1)) {
            assert!((b - Vec2::new((1.0 + e) * a.x, (1.0 - e) * a.y)).norm() < 1e-12);
        }
        // a rigid rotation turns the grid without deforming it: every node's distance to the
        // first node is kept
        let p2: Vec<Vec2> = p0.iter().map(|q| q.rotate(0.3)).collect();
        let n2 = g.nodes(&p2);
        for k in 1..n0.len() {
            let d0 = (n0[k] - n0[0]).norm();
            let d2 = (n2[k] - n2[0]).norm();
            assert!((d0 - d2).abs() < 1e-12, "node {k}");
        }
    }

    /// A rotation field of bands `(direction in degrees, rotation in rad)`, 6 mm thick, through
    /// the cloud's centre.
    fn bands(p: &[Vec2], bands: &[(f64, f64)]) -> Vec<f64> {
        let c = Vec2::new(0.02, 0.04);
        p.iter()
            .map(|&q| {
                bands
                    .iter()
                    .filter(|(deg, _)| {
                        let t = deg.to_radians();
                        ((q - c).dot(Vec2::new(-t.sin(), t.cos()))).abs() < 3e-3
                    })
                    .map(|b| b.1)
                    .sum()
            })
            .collect()
    }

    #[test]
    fn a_band_of_rotating_particles_is_found_with_its_slope() {
        let p = cloud();
        // under compression a falling band turns its particles clockwise, a rising one
        // counter-clockwise
        for (deg, turn, kind) in [(-55.0f64, -0.2, "a"), (50.0, 0.2, "b"), (-35.0, -0.1, "a")] {
            let b = shear_band(&p, &p, &bands(&p, &[(deg, turn)]), 1e-3).unwrap();
            assert_eq!(b.kind, kind, "{b:?}");
            assert!((b.angle_deg - deg).abs() <= 3.0, "{b:?}");
            assert!((b.thickness - 6e-3).abs() < 3e-3, "{b:?}");
            assert!(b.second_angle_deg.is_none(), "{b:?}");
            // nothing turns in the other slope's sense: no candidate of that slope
            assert_eq!(b.other_slope_contrast, 0.0, "{b:?}");
            assert!(b.other_slope_angle_deg.is_none(), "{b:?}");
        }
        // two crossing bands, each turning its own way
        let b = shear_band(&p, &p, &bands(&p, &[(-55.0, -0.2), (55.0, 0.2)]), 1e-3).unwrap();
        assert_eq!(b.kind, "X", "{b:?}");
        let second = b.second_angle_deg.unwrap();
        assert!((b.angle_deg.abs() - 55.0).abs() <= 3.0, "{b:?}");
        assert!((second.abs() - 55.0).abs() <= 3.0, "{b:?}");
        assert!(b.angle_deg * second < 0.0, "{b:?}");
        // the other slope's candidate is the X's second band, at or above the share
        assert_eq!(b.other_slope_angle_deg, Some(second), "{b:?}");
        assert!(
            b.other_slope_contrast >= X_PATTERN_SHARE * b.contrast,
            "{b:?}"
        );
        // a falling line of particles that turn counter-clockwise beside a rising band is
        // not the rising band's conjugate (it does not shear that way): one band, type b
        let b = shear_band(&p, &p, &bands(&p, &[(55.0, 0.2), (-55.0, 0.2)]), 1e-3).unwrap();
        assert_eq!(b.kind, "b", "{b:?}");
        assert!((b.angle_deg - 55.0).abs() <= 3.0, "{b:?}");
        // a rising band beside a falling one that stands out of a clockwise background: a
        // candidate of the other slope, but short of the share an "X" needs (each slope's
        // contrast is over its own sense's mean, so the falling band needs the background)
        let rot: Vec<f64> = bands(&p, &[(-55.0, -0.04)])
            .iter()
            .enumerate()
            .map(|(i, &r)| if (i * 7919) % 10 < 3 { -0.04 } else { r })
            .zip(bands(&p, &[(55.0, 0.2)]))
            .map(|(r, up)| if up > 0.0 { up } else { r })
            .collect();
        let b = shear_band(&p, &p, &rot, 1e-3).unwrap();
        assert_eq!(b.kind, "b", "{b:?}");
        assert!((b.angle_deg - 55.0).abs() <= 3.0, "{b:?}");
        assert!(b.second_angle_deg.is_none(), "{b:?}");
        assert!(
            b.other_slope_contrast >= MIN_CONTRAST
                && b.other_slope_contrast < X_PATTERN_SHARE * b.contrast,
            "{b:?}"
        );
        assert!(
            (b.other_slope_angle_deg.unwrap() + 55.0).abs() <= 5.0,
            "{b:?}"
        );
        // no band in a uniform rotation
        assert!(shear_band(&p, &p, &vec![0.1; p.len()], 1e-3).is_none());
        // grains rolling along the bottom platen are no band (without the boundary layer
        // left out, a layer like this one came out as a band at −11°)
        let layer: Vec<f64> = p
            .iter()
            .map(|q| if q.y < 2.5e-3 { -0.3 } else { 0.0 })
            .collect();
        assert!(shear_band(&p, &p, &layer, 1e-3).is_none());
        // nor a layer thicker than the one left out (3.5 d̄ here, 6 d̄ below): its active
        // grains sit at one end of every inclined bin
        for depth in [3.5e-3, 6e-3] {
            let layer: Vec<f64> = p
                .iter()
                .map(|q| if q.y < depth { -0.3 } else { 0.0 })
                .collect();
            let b = shear_band(&p, &p, &layer, 1e-3);
            assert!(b.is_none(), "a {depth} m layer: {b:?}");
        }
        // nor the grains rolling along the sides of a specimen that has bulged: the layer left
        // out is the one at the start of shearing (a barrel 5 mm wider each side at mid-height)
        let bulged: Vec<Vec2> = p
            .iter()
            .map(|q| {
                let bulge = 5e-3 * (std::f64::consts::PI * q.y / 0.08).sin();
                Vec2::new(q.x + bulge * (q.x - 0.02) / 0.02, q.y)
            })
            .collect();
        let rolling: Vec<f64> = p
            .iter()
            .map(|q| match q.x {
                x if x < 2.5e-3 => 0.3,
                x if x > 0.0365 => -0.3,
                _ => 0.0,
            })
            .collect();
        let b = shear_band(&bulged, &p, &rolling, 1e-3);
        assert!(b.is_none(), "{b:?}");
        // … while a band through a bulged specimen is still found
        let b = shear_band(&bulged, &p, &bands(&p, &[(55.0, 0.2)]), 1e-3).unwrap();
        assert_eq!(b.kind, "b", "{b:?}");
        // start and now of different lengths: no estimate
        assert!(shear_band(&p, &p[1..], &layer, 1e-3).is_none());
        // a rising band whose grains turn clockwise is not sheared as a compression band
        // rises: it is not reported as one
        let b = shear_band(&p, &p, &bands(&p, &[(50.0, -0.2)]), 1e-3);
        assert!(
            b.as_ref()
                .is_none_or(|b| !(b.kind == "b" && (b.angle_deg - 50.0).abs() < 10.0)),
            "{b:?}"
        );
    }

    /// A reproducible noise in [−1, 1] (sum of three uniforms, roughly normal).
    fn noise(n: usize) -> Vec<f64> {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut u = move || {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| (u() + u() + u()) / 1.5 - 1.0).collect()
    }

    #[test]
    fn a_band_stands_out_of_a_noisy_field_with_its_thickness() {
        let p = cloud();
        let z = noise(p.len());
        // noise alone: nothing stands out
        let quiet: Vec<f64> = z.iter().map(|v| 0.05 * v).collect();
        assert!(
            shear_band(&p, &p, &quiet, 1e-3).is_none(),
            "{:?}",
            shear_band(&p, &p, &quiet, 1e-3)
        );
        // a 6 mm band turning by 1.5 × the noise's amplitude on top of it
        for (deg, turn, kind) in [(55.0f64, 0.075, "b"), (-60.0, -0.075, "a")] {
            let mut rot = bands(&p, &[(deg, turn)]);
            rot.iter_mut().zip(&quiet).for_each(|(r, q)| *r += q);
            let b = shear_band(&p, &p, &rot, 1e-3).unwrap();
            assert_eq!(b.kind, kind, "{b:?}");
            assert!((b.angle_deg - deg).abs() <= 4.0, "{b:?}");
            assert!((b.thickness - 6e-3).abs() < 2.5e-3, "{b:?}");
            assert!(b.contrast > 2.0 * MIN_CONTRAST, "{b:?}");
        }
    }
}
