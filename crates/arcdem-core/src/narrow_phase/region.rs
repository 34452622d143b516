//! World-frame arcs and the accumulation of an overlap region from arc pieces.

use crate::math::{theta_minus_sin, Vec2};
use crate::shape::Polyarc;
use arrayvec::ArrayVec;
use std::f64::consts::TAU;

/// Support function h(u) = max over the body of x·u of a convex G1 polyarc given by its world
/// arcs: the support point lies on the arc whose normal range contains u.
#[inline]
pub fn support(arcs: &[WorldArc], u: Vec2) -> f64 {
    // written without data-dependent branches: which arc holds u is unpredictable
    let mut best = f64::NEG_INFINITY;
    for a in arcs {
        let v = a.circle_support(u);
        best = if a.contains(u) { best.max(v) } else { best };
    }
    if best == f64::NEG_INFINITY {
        // `u` fell between two arcs' normal ranges (their end normals meet to round-off, not
        // exactly): the support point is the junction they share, the arc end furthest along u
        for a in arcs {
            best = best.max(a.start_point().dot(u)).max(a.end_point().dot(u));
        }
    }
    best
}

/// One arc of a particle in world coordinates, with its normal range as two unit vectors so
/// that range tests need only cross products.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorldArc {
    /// Centre (m).
    pub c: Vec2,
    /// Radius (m).
    pub r: f64,
    /// 1 / radius (1/m), so that unit normals need no division.
    pub ir: f64,
    /// Unit outward normal at the arc's start.
    pub s: Vec2,
    /// Unit outward normal at the arc's end.
    pub e: Vec2,
    /// Angular span (rad).
    pub span: f64,
    /// Centre of a circle containing the arc (m): the chord midpoint for spans ≤ π (the arc
    /// then lies inside the circle on its chord, Thales), else the arc's own centre.
    pub bc: Vec2,
    /// Radius of that circle (m), inflated by 1e-9 r against round-off.
    pub br: f64,
}

impl WorldArc {
    /// The arcs of `shape` placed at `pos` with orientation given by its cosine and sine,
    /// appended to `out`.
    pub fn place(shape: &Polyarc, pos: Vec2, cos: f64, sin: f64, out: &mut Vec<WorldArc>) {
        out.extend(Self::placed(shape, pos, cos, sin));
    }

    /// The arcs of `shape` placed at `pos` (orientation as cosine and sine), one by one.
    #[inline]
    pub fn placed(
        shape: &Polyarc,
        pos: Vec2,
        cos: f64,
        sin: f64,
    ) -> impl Iterator<Item = WorldArc> + '_ {
        shape.body_arcs().iter().map(move |w| WorldArc {
            c: pos + w.c.rotate_cs(cos, sin),
            r: w.r,
            ir: w.ir,
            s: w.s.rotate_cs(cos, sin),
            e: w.e.rotate_cs(cos, sin),
            span: w.span,
            bc: pos + w.bc.rotate_cs(cos, sin),
            br: w.br,
        })
    }

    /// True if the arc spans the full circle.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.span >= TAU - 1e-12
    }

    /// Does the unit direction `d` lie in the arc's normal range (inclusive)?
    #[inline]
    pub fn contains(&self, d: Vec2) -> bool {
        // `&` rather than `&&`: both crosses are cheap, a mispredicted branch is not
        if self.span <= std::f64::consts::PI {
            (self.s.cross(d) >= 0.0) & (d.cross(self.e) >= 0.0)
        } else if self.is_full() {
            true
        } else {
            !((self.e.cross(d) > 0.0) & (d.cross(self.s) > 0.0))
        }
    }

    /// Support value c·u + r of the arc's circle along unit `u` (meaningful when `contains(u)`).
    #[inline]
    pub fn circle_support(&self, u: Vec2) -> f64 {
        self.c.dot(u) + self.r
    }

    /// Position of unit direction `u` along the arc, as a sort key that increases
    /// monotonically with the angle from the start normal (a "diamond angle" in [0, 4) for
    /// [0, 2π), no trigonometry); directions just outside the arc by round-off map to its ends.
    #[inline]
    pub fn param(&self, u: Vec2) -> f64 {
        let t = diamond_angle(self.s.dot(u), self.s.cross(u));
        if self.is_full() {
            return t;
        }
        let end = self.end_key();
        if t > end {
            // In range by construction: only round-off can put it here.
            if t - end < 4.0 - t {
                end
            } else {
                0.0
            }
        } else {
            t
        }
    }

    /// The key of the arc's end normal (see [`WorldArc::param`]).
    #[inline]
    fn end_key(&self) -> f64 {
        diamond_angle(self.s.dot(self.e), self.s.cross(self.e))
    }

    /// Point where the arc starts.
    #[inline]
    pub fn start_point(&self) -> Vec2 {
        self.c + self.s * self.r
    }
    /// Point where the arc ends.
    #[inline]
    pub fn end_point(&self) -> Vec2 {
        self.c + self.e * self.r
    }
}

/// A monotone stand-in for atan2(y, x) mapped to [0, 2π): the "diamond angle" in [0, 4).
#[inline]
fn diamond_angle(x: f64, y: f64) -> f64 {
    if y >= 0.0 {
        if x >= 0.0 {
            if x + y > 0.0 {
                y / (x + y)
            } else {
                0.0
            }
        } else {
            1.0 - x / (y - x)
        }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    }
}

/// A point on a body's outline: which arc, where along it (the sort key of
/// [`WorldArc::param`]), the outward unit normal there, and the point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct OutlinePoint {
    pub arc: usize,
    pub t: f64,
    pub u: Vec2,
    pub p: Vec2,
}

/// Sort outline crossings along body A (arc index, then parameter) and drop the duplicates
/// that a crossing at an arc junction leaves (found once on each arc): a point within
/// 10⁻¹² × `scale` of the one kept before it, and a last point equal to the first (the outline
/// closes). `on_a` gives each item's point on A. Returns how many items are kept, at the front.
pub(crate) fn sort_along_outline<T: Copy>(
    items: &mut [T],
    on_a: impl Fn(&T) -> &OutlinePoint,
    scale: f64,
) -> usize {
    let key = |x: &T| (on_a(x).arc, on_a(x).t);
    items.sort_by(|x, y| {
        key(x)
            .partial_cmp(&key(y))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let tol = 1e-12 * scale;
    let mut m = 0;
    for i in 0..items.len() {
        let dup = m > 0 && (on_a(&items[i]).p - on_a(&items[m - 1]).p).norm() <= tol;
        if !dup {
            items[m] = items[i];
            m += 1;
        }
    }
    if m > 1 && (on_a(&items[0]).p - on_a(&items[m - 1]).p).norm() <= tol {
        m -= 1;
    }
    m
}

const MAX_VERTS: usize = 48;

/// Accumulates area and first moment of a region bounded by convex arc pieces and straight
/// edges, relative to a reference point (for precision with small overlaps far from the origin).
pub(crate) struct Region {
    origin: Vec2,
    verts: ArrayVec<Vec2, MAX_VERTS>,
    seg_area: f64,
    seg_moment: Vec2,
    /// max of x·dir over the arc pieces walked with `support = true` (relative to origin)
    pub max_along: f64,
    /// min of x·dir over the arc pieces walked with `support = false`
    pub min_along: f64,
    dir: Vec2,
    pub overflow: bool,
}

impl Region {
    pub fn new(origin: Vec2, dir: Vec2) -> Self {
        Region {
            origin,
            verts: ArrayVec::new(),
            seg_area: 0.0,
            seg_moment: Vec2::ZERO,
            max_along: f64::NEG_INFINITY,
            min_along: f64::INFINITY,
            dir,
            overflow: false,
        }
    }

    #[inline]
    pub fn vertex(&mut self, p: Vec2) {
        if !self.verts.is_full() {
            self.verts.push(p - self.origin);
        } else {
            self.overflow = true;
        }
    }

    /// Add the circular segment between the chord q0q1 and the arc piece from unit normal u0 to
    /// u1 (CCW, within the arc), with the half-angle from the chord lengths
    /// |u1 − u0| = 2 sin(θ/2) and |u1 + u0| = 2 |cos(θ/2)|. Pieces under 35° (nearly all: the
    /// overlaps of touching grains are small) take the area and centroid from the series of
    /// [`crate::math::segment_series`]; larger ones from θ by one atan2.
    #[inline(always)]
    fn segment(&mut self, arc: &WorldArc, u0: Vec2, u1: Vec2, far_side: bool) {
        let (cr, dt) = (u0.cross(u1), u0.dot(u1));
        let sin_half = 0.5 * (u1 - u0).norm();
        let d = if far_side { self.dir } else { -self.dir };
        // a piece of θ < 35° on an arc spanning more (so the round-off clamp below is moot)
        if cr >= 0.0 && dt > 0.0 && sin_half < 0.3 && (arc.span >= 0.62 || arc.is_full()) {
            let inside = u0.cross(d) >= 0.0 && d.cross(u1) >= 0.0;
            self.support(arc, u0, u1, d, inside && sin_half > 0.0, far_side);
            if !(sin_half > 0.0) {
                return;
            }
            let p = crate::math::segment_series(sin_half * sin_half);
            let area = arc.r * arc.r * sin_half * sin_half * sin_half * p;
            let dist = 2.0 * arc.r / (3.0 * p);
            self.add_segment(arc, u0, u1, sin_half, true, area, dist);
            return;
        }
        let mut theta = cr.atan2(dt);
        if theta < 0.0 {
            theta += TAU;
        }
        if theta > arc.span && !arc.is_full() {
            // a piece of the arc spans at most the arc: only round-off can put it here
            theta = if theta - arc.span < TAU - theta {
                arc.span
            } else {
                0.0
            };
        }
        let inside = if theta <= std::f64::consts::PI {
            u0.cross(d) >= 0.0 && d.cross(u1) >= 0.0
        } else {
            !(u1.cross(d) > 0.0 && d.cross(u0) > 0.0)
        };
        self.support(arc, u0, u1, d, inside && theta > 0.0, far_side);
        if theta <= 0.0 {
            return;
        }
        let tms = theta_minus_sin(theta);
        let area = 0.5 * arc.r * arc.r * tms;
        let dist = 4.0 * arc.r * sin_half.powi(3) / (3.0 * tms);
        self.add_segment(
            arc,
            u0,
            u1,
            sin_half,
            theta <= std::f64::consts::PI,
            area,
            dist,
        );
    }

    /// The piece's support along `d` (`dir` for A's pieces, −`dir` for B's): an end, or the
    /// arc's extreme point when `d` lies within the piece's normal range (`extreme`).
    #[inline]
    fn support(&mut self, arc: &WorldArc, u0: Vec2, u1: Vec2, d: Vec2, extreme: bool, far: bool) {
        let q0 = arc.c + u0 * arc.r - self.origin;
        let q1 = arc.c + u1 * arc.r - self.origin;
        let mut best = q0.dot(d).max(q1.dot(d));
        if extreme {
            best = best.max((arc.c - self.origin).dot(d) + arc.r);
        }
        if far {
            self.max_along = self.max_along.max(best);
        } else {
            self.min_along = self.min_along.min(-best);
        }
    }

    /// Add a segment of `area` whose centroid lies `dist` from the arc's centre along the
    /// piece's bisector (cos(θ/2) ≥ 0 when `minor`, the piece at most a half circle).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn add_segment(
        &mut self,
        arc: &WorldArc,
        u0: Vec2,
        u1: Vec2,
        sin_half: f64,
        minor: bool,
        area: f64,
        dist: f64,
    ) {
        let cos_half = if minor {
            0.5 * (u1 + u0).norm()
        } else {
            -0.5 * (u1 + u0).norm()
        };
        let bisector = u0 * cos_half + u0.perp() * sin_half;
        let centroid = arc.c - self.origin + bisector * dist;
        self.seg_area += area;
        self.seg_moment += centroid * area;
    }

    /// [`Region::segment`] for a piece within one arc, from unit normal `u0` to `u1` (CCW).
    #[inline]
    pub(crate) fn segment_of(&mut self, arc: &WorldArc, u0: Vec2, u1: Vec2, far_side: bool) {
        self.segment(arc, u0, u1, far_side);
    }

    /// Walk the outline `arcs` counter-clockwise from `from` to `to`, adding vertices (from and
    /// every junction passed, not `to`) and arc segments.
    pub fn walk(
        &mut self,
        arcs: &[WorldArc],
        from: OutlinePoint,
        to: OutlinePoint,
        far_side: bool,
    ) {
        let n = arcs.len();
        self.vertex(from.p);
        if from.arc == to.arc && (arcs[from.arc].is_full() || to.t >= from.t) {
            self.segment(&arcs[from.arc], from.u, to.u, far_side);
            return;
        }
        let a0 = &arcs[from.arc];
        self.segment(a0, from.u, a0.e, far_side);
        let mut k = (from.arc + 1) % n;
        let mut guard = 0;
        while k != to.arc && guard <= n {
            self.vertex(arcs[k].start_point());
            self.segment(&arcs[k], arcs[k].s, arcs[k].e, far_side);
            k = (k + 1) % n;
            guard += 1;
        }
        self.vertex(arcs[to.arc].start_point());
        self.segment(&arcs[to.arc], arcs[to.arc].s, to.u, far_side);
    }

    /// Close the region and return (area, centroid in world coordinates).
    pub fn finish(&self) -> (f64, Vec2) {
        let v = &self.verts[..];
        let (mut pa, mut pm) = (0.0, Vec2::ZERO);
        // each vertex with the next, the last with the first (no integer division)
        let next = v.iter().skip(1).chain(v.first());
        for (&a, &b) in v.iter().zip(next) {
            let cr = a.cross(b);
            pa += cr;
            pm += (a + b) * cr;
        }
        let poly_area = 0.5 * pa;
        let poly_moment = pm / 6.0;
        let area = poly_area + self.seg_area;
        let moment = poly_moment + self.seg_moment;
        let centroid = if area > 0.0 {
            self.origin + moment / area
        } else {
            self.origin
        };
        (area, centroid)
    }

    /// Reference point of the accumulation.
    pub fn origin(&self) -> Vec2 {
        self.origin
    }
}
