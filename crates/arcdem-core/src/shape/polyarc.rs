//! The general convex **polyarc**: a closed, tangent-continuous (G1) chain of circular arcs.
//!
//! Arc k, in body coordinates, is `p(φ) = c_k + r_k u(φ)` for φ ∈ [φ_k^s, φ_k^e] with
//! `u(φ) = (cos φ, sin φ)`; φ is the angle of the **outward normal**, so arcs run
//! counter-clockwise. G1 continuity at the junction of arcs k and k+1 means
//! φ_k^e = φ_{k+1}^s (mod 2π) and c_{k+1} = c_k + (r_k − r_{k+1}) u(φ_k^e); a convex polyarc's
//! normal ranges add up to exactly 2π (docs/theory.md §1.1).
//!
//! On construction the arcs are validated and shifted so that the body origin is the centroid.
//! Mass properties come from Green's theorem (docs/theory.md §1.3), evaluated per arc with 16-point
//! Gauss–Legendre quadrature on sub-arcs of at most π/4 (exact to round-off for these smooth
//! trigonometric integrands):
//!
//! A = ½∮(x dy − y dx),  x̄ = (1/A)∮½x² dy,  ȳ = −(1/A)∮½y² dx,  J_O = ⅓∮(x³ dy − y³ dx),
//! J_G = J_O − A|x̄|².

use crate::math::{wrap_2pi, Vec2};
use crate::shape::ShapeError;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// One convex circular arc in body coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arc {
    /// Centre of the arc's circle (m, body frame).
    pub centre: Vec2,
    /// Radius (m), > 0.
    pub radius: f64,
    /// Outward-normal angle where the arc starts (rad).
    pub start: f64,
    /// Outward-normal angle where the arc ends (rad), `end > start`; `end − start` is the span.
    pub end: f64,
}

impl Arc {
    /// Angular span of the arc (rad).
    pub fn span(&self) -> f64 {
        self.end - self.start
    }
    /// Point of the arc at normal angle φ.
    pub fn point(&self, phi: f64) -> Vec2 {
        self.centre + Vec2::from_angle(phi) * self.radius
    }
    /// True if the normal angle φ lies in the arc's range (inclusive, φ taken mod 2π).
    pub fn contains_angle(&self, phi: f64) -> bool {
        let span = self.span();
        if span >= TAU - 1e-15 {
            return true;
        }
        let t = wrap_2pi(phi - self.start);
        t <= span || t >= TAU - 1e-14
    }
}

/// A validated convex polyarc with its mass properties per unit density and thickness.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyarc {
    arcs: Vec<Arc>,
    area: f64,
    polar_moment: f64,
    bounding_radius: f64,
    /// The centroid of the arcs as given, before they were shifted to the centroid.
    original_centroid: Vec2,
    /// Unit outward normals at each arc's start and end (body frame), derived from the arcs.
    end_normals: Vec<(Vec2, Vec2)>,
    /// A circle containing each arc (body frame centre, radius): see [`Polyarc::arc_bounds`].
    arc_bounds: Vec<(Vec2, f64)>,
    /// Each arc's 1 / radius and span: see [`Polyarc::arc_constants`].
    arc_constants: Vec<(f64, f64)>,
    /// The largest arc radius: see [`Polyarc::largest_arc_radius`].
    largest_arc_radius: f64,
    /// The arcs as world arcs of the body at the origin, unturned (the values above, copied):
    /// what [`crate::narrow_phase::WorldArc::placed`] moves and turns.
    body_arcs: Vec<crate::narrow_phase::WorldArc>,
}

/// Relative tolerance of the closure and tangency checks.
const GEOM_TOL: f64 = 1e-9;

impl Polyarc {
    /// Validate a chain of arcs (given counter-clockwise) and build the polyarc.
    ///
    /// Errors name the arc and the failed condition: a non-positive or non-finite radius, a
    /// non-positive span, a junction whose normals differ (not tangent), a gap between
    /// consecutive arcs (not closed), or normal ranges that do not add up to 2π (not convex).
    pub fn new(arcs: Vec<Arc>) -> Result<Self, ShapeError> {
        if arcs.is_empty() {
            return Err(ShapeError::Invalid(
                "a polyarc needs at least one arc".into(),
            ));
        }
        let mut size: f64 = 0.0;
        for (k, a) in arcs.iter().enumerate() {
            if !(a.radius.is_finite() && a.radius > 0.0) {
                return Err(ShapeError::Invalid(format!(
                    "arc {k}: radius must be finite and > 0, got {}",
                    a.radius
                )));
            }
            if !(a.centre.is_finite() && a.start.is_finite() && a.end.is_finite()) {
                return Err(ShapeError::Invalid(format!(
                    "arc {k}: non-finite centre or angle"
                )));
            }
            if a.span() <= 0.0 {
                return Err(ShapeError::Invalid(format!(
                    "arc {k}: end angle {} must exceed start angle {} (arcs run counter-clockwise)",
                    a.end, a.start
                )));
            }
            size = size.max(a.centre.norm() + a.radius);
        }
        let total: f64 = arcs.iter().map(Arc::span).sum();
        if (total - TAU).abs() > 1e-9 {
            return Err(ShapeError::Invalid(format!(
                "normal ranges add up to {:.9} rad, not 2π: the chain is not a closed convex curve",
                total
            )));
        }
        let n = arcs.len();
        for k in 0..n {
            let a = &arcs[k];
            let b = &arcs[(k + 1) % n];
            if n > 1 {
                let dphi = wrap_2pi(b.start - a.end);
                let dphi = dphi.min(TAU - dphi);
                if dphi > 1e-9 {
                    return Err(ShapeError::Invalid(format!(
                        "arcs {k} and {}: normals differ by {:.3e} rad at the junction (not tangent)",
                        (k + 1) % n,
                        dphi
                    )));
                }
                let gap = (a.point(a.end) - b.point(b.start)).norm();
                if gap > GEOM_TOL * size {
                    return Err(ShapeError::Invalid(format!(
                        "arcs {k} and {}: end and start points are {:.3e} m apart (not closed)",
                        (k + 1) % n,
                        gap
                    )));
                }
            }
        }
        let (area, first, j_o) = green_integrals(&arcs);
        if !(area > 0.0) {
            return Err(ShapeError::Invalid(format!("area {area} is not positive")));
        }
        let centroid = first / area;
        let polar_moment = j_o - area * centroid.norm2();
        let arcs: Vec<Arc> = arcs
            .into_iter()
            .map(|a| Arc {
                centre: a.centre - centroid,
                ..a
            })
            .collect();
        let bounding_radius = arcs.iter().map(arc_max_distance).fold(0.0, f64::max);
        let end_normals = arcs
            .iter()
            .map(|a| (Vec2::from_angle(a.start), Vec2::from_angle(a.end)))
            .collect::<Vec<_>>();
        let arc_bounds = arcs
            .iter()
            .zip(&end_normals)
            .map(|(a, &(s, e))| {
                let (c, r) = if a.span() <= std::f64::consts::PI {
                    (
                        a.centre + (s + e) * (0.5 * a.radius),
                        0.5 * a.radius * (s - e).norm(),
                    )
                } else {
                    (a.centre, a.radius)
                };
                (c, r + 1e-9 * a.radius)
            })
            .collect();
        let arc_constants = arcs.iter().map(|a| (1.0 / a.radius, a.span())).collect();
        let mut largest_arc_radius = 0.0;
        for a in &arcs {
            largest_arc_radius = if a.radius > largest_arc_radius {
                a.radius
            } else {
                largest_arc_radius
            };
        }
        let body_arcs = arcs
            .iter()
            .zip(&end_normals)
            .zip(&arc_bounds)
            .zip(&arc_constants)
            .map(
                |(((a, &(s, e)), &(bc, br)), &(ir, span))| crate::narrow_phase::WorldArc {
                    c: a.centre,
                    r: a.radius,
                    ir,
                    s,
                    e,
                    span,
                    bc,
                    br,
                },
            )
            .collect();
        Ok(Polyarc {
            arcs,
            area,
            polar_moment,
            bounding_radius,
            original_centroid: centroid,
            end_normals,
            arc_bounds,
            arc_constants,
            largest_arc_radius,
            body_arcs,
        })
    }

    /// A disc of radius `r`: the one-arc polyarc.
    pub fn disc(radius: f64) -> Result<Self, ShapeError> {
        Polyarc::new(vec![Arc {
            centre: Vec2::ZERO,
            radius,
            start: 0.0,
            end: TAU,
        }])
    }

    /// The arcs, body frame, centred on the centroid.
    pub fn arcs(&self) -> &[Arc] {
        &self.arcs
    }
    /// Area (m²); mass per unit thickness is ρ·area.
    pub fn area(&self) -> f64 {
        self.area
    }
    /// Polar second moment of area about the centroid, J (m⁴); I = ρ t J.
    pub fn polar_moment(&self) -> f64 {
        self.polar_moment
    }
    /// Radius of the smallest centroid-centred circle containing the shape (m).
    pub fn bounding_radius(&self) -> f64 {
        self.bounding_radius
    }
    /// Where the centroid was in the frame the arcs were given in.
    pub fn original_centroid(&self) -> Vec2 {
        self.original_centroid
    }
    /// Unit outward normals (start, end) of each arc, body frame.
    pub fn end_normals(&self) -> &[(Vec2, Vec2)] {
        &self.end_normals
    }
    /// For each arc, a circle that contains it (body frame centre, radius): the chord's
    /// midpoint and half-chord for spans ≤ π (the arc lies inside the circle on its chord,
    /// Thales), else the arc's own circle; the radius inflated by 10⁻⁹ of the arc's against
    /// round-off. Placed with the particle, it rejects arc pairs that cannot cross.
    pub fn arc_bounds(&self) -> &[(Vec2, f64)] {
        &self.arc_bounds
    }
    /// For each arc, 1 / radius and the span (rad), computed once with the shape: the values
    /// [`crate::narrow_phase::WorldArc::placed`] copies into every world arc (it computed
    /// them, by the same operations, at every placement before 385bda1).
    pub fn arc_constants(&self) -> &[(f64, f64)] {
        &self.arc_constants
    }
    /// The arcs as world arcs of the body at the origin, unturned (centres, radii, end
    /// normals, bounding circles and constants as above).
    pub(crate) fn body_arcs(&self) -> &[crate::narrow_phase::WorldArc] {
        &self.body_arcs
    }
    /// The largest of the arcs' radii (m), as the narrow phase's `largest_radius` folds it
    /// over one body's world arcs (the same comparisons from 0: the same value).
    pub fn largest_arc_radius(&self) -> f64 {
        self.largest_arc_radius
    }
    /// True for the one-arc full circle.
    pub fn is_disc(&self) -> bool {
        self.arcs.len() == 1
    }

    /// Index of the arc whose normal range contains direction angle φ.
    pub fn arc_facing(&self, phi: f64) -> usize {
        self.arcs
            .iter()
            .position(|a| a.contains_angle(phi))
            .unwrap_or(0)
    }

    /// Support point in body direction φ: `c_k + r_k u(φ)` for the arc facing φ.
    pub fn support_point(&self, phi: f64) -> Vec2 {
        self.arcs[self.arc_facing(phi)].point(phi)
    }

    /// Support function h(φ) = max over the shape of x·u(φ) (m).
    pub fn support(&self, phi: f64) -> f64 {
        self.support_point(phi).dot(Vec2::from_angle(phi))
    }

    /// Smallest support value over directions: the minimum half-width (b for an oval; m),
    /// sampled every half degree.
    pub fn min_half_width(&self) -> f64 {
        (0..720)
            .map(|k| self.support(k as f64 * std::f64::consts::TAU / 720.0))
            .fold(f64::INFINITY, f64::min)
    }

    /// Points on the outline (body frame, counter-clockwise) no more than `spacing` apart
    /// along it: every arc is cut into ⌈r·span/spacing⌉ equal pieces, junctions included. The
    /// membrane's α-shape samples particles with these (docs/theory.md §3.2).
    pub fn outline_samples(&self, spacing: f64) -> Vec<Vec2> {
        let mut pts = Vec::new();
        for a in &self.arcs {
            let m = ((a.radius * a.span() / spacing).ceil() as usize).max(1);
            for i in 0..m {
                pts.push(a.point(a.start + a.span() * i as f64 / m as f64));
            }
        }
        pts
    }

    /// The outline as a closed polygon (body frame, counter-clockwise), about `n` vertices,
    /// vertices lying exactly on the arcs and every junction included.
    pub fn polygon(&self, n: usize) -> Vec<Vec2> {
        let mut pts = Vec::with_capacity(n + self.arcs.len());
        for a in &self.arcs {
            let m = ((a.span() / TAU * n as f64).ceil() as usize).max(1);
            for i in 0..m {
                pts.push(a.point(a.start + a.span() * i as f64 / m as f64));
            }
        }
        pts
    }
}

/// Largest distance from the origin to a point of the arc.
fn arc_max_distance(a: &Arc) -> f64 {
    let cn = a.centre.norm();
    if cn < 1e-300 || a.contains_angle(a.centre.angle()) {
        cn + a.radius
    } else {
        a.point(a.start).norm().max(a.point(a.end).norm())
    }
}

/// Returns (A, ∫∫x dA as a vector, J_O) for a closed chain of arcs.
fn green_integrals(arcs: &[Arc]) -> (f64, Vec2, f64) {
    let (nodes, weights) = gauss_legendre(16);
    let (mut area, mut sx, mut sy, mut jo) = (0.0, 0.0, 0.0, 0.0);
    for a in arcs {
        let pieces = (a.span() / (PI / 4.0)).ceil().max(1.0) as usize;
        let h = a.span() / pieces as f64;
        for p in 0..pieces {
            let lo = a.start + h * p as f64;
            for (t, w) in nodes.iter().zip(&weights) {
                let phi = lo + 0.5 * h * (t + 1.0);
                let (s, c) = phi.sin_cos();
                let x = a.centre.x + a.radius * c;
                let y = a.centre.y + a.radius * s;
                let dx = -a.radius * s;
                let dy = a.radius * c;
                let wt = 0.5 * h * w;
                area += wt * 0.5 * (x * dy - y * dx);
                sx += wt * 0.5 * x * x * dy;
                sy += wt * (-0.5) * y * y * dx;
                jo += wt * (x * x * x * dy - y * y * y * dx) / 3.0;
            }
        }
    }
    (area, Vec2::new(sx, sy), jo)
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton iteration on P_n).
pub(crate) fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    // P_n(z) and P_n'(z) by the three-term recurrence.
    let legendre = |z: f64| {
        let (mut p0, mut p1) = (1.0, z);
        for k in 2..=n {
            let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
            p0 = p1;
            p1 = p2;
        }
        (p1, n as f64 * (z * p1 - p0) / (z * z - 1.0))
    };
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre(z);
            let dz = p / dp;
            z -= dz;
            if dz.abs() < 1e-15 {
                break;
            }
        }
        let (_, dp) = legendre(z);
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    (x, w)
}
