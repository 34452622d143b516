//! The certified two-crossing lens of several contacts at once (docs/performance.md, "Two
//! lenses at a time" and "Tenth round"; the geometry is docs/theory.md §1.4, "Temporal
//! coherence").
//!
//! A touching pair whose lens sits on the arc pair of the last step takes
//! `certified_lens` → `lens` in [`super::polyarc_polyarc`]: a chain of square roots and
//! divisions (the circles' crossing, the chord, the normal, the segments, the centroid) that
//! one contact cannot overlap with itself. [`certified_lens_lanes`] runs that chain for
//! [`LANES`] contacts (four in one AVX register on the x86-64-v3 build, two in an SSE2 one on
//! the baseline build) in the lanes of [`FL`], operation for operation as the scalar code (the same
//! IEEE operations in the same order, so the same bits), without branches on the lanes' data.
//! It covers the common case only — both pieces on the series branch of the segment formula
//! (pieces under 35° on arcs of span ≥ 0.62 rad), both pieces of nonzero angle — and answers
//! `None` for a lane outside it or whose certificate fails; the caller then runs the scalar
//! path, which decides that lane exactly as before. A lane it answers `Some` for has the
//! scalar lens's result, which is the full path's: with no kept clearance, it is a lane the
//! scalar certificate certifies (the same tests on the same values); with a kept clearance
//! that still holds (docs/theory.md §1.4, "Kept clearances"), the other arcs' test is
//! replaced by the clearance, which can certify a lens the scalar test's circle-or-cone
//! condition (sufficient, not necessary) would turn down, never one whose disc an arc
//! reaches.

use super::lanes::{all_lanes, mask_of, FL, LANES, M2, VL};
use super::polyarc_polyarc::largest_radius;
use super::region::WorldArc;
use super::ContactGeometry;
use crate::math::{segment_series_of, Vec2};
use std::array::from_fn;
use std::f64::consts::PI;

/// One contact: the two bodies' world arcs, the arc pair (i of A, j of B) of its lens at
/// the last step, the largest arc radius of the two bodies (`largest_radius(a, b)`, which
/// the caller has per shape: [`crate::shape::Polyarc::largest_arc_radius`]), the sum of the
/// two particles' motion bounds now (`World::motion`), and the clearance kept for this arc
/// pair ([`LensClear::default`] for none).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LensLane<'a> {
    pub a: &'a [WorldArc],
    pub b: &'a [WorldArc],
    pub i: usize,
    pub j: usize,
    pub scale: f64,
    pub moved: f64,
    pub clear: LensClear,
}

/// A disc that the arcs of a lens contact's two bodies other than its own two (i of A, j of
/// B) were all farther from than `radius` when the sum of the particles' motion bounds was
/// `motion` (docs/theory.md §1.4, "Kept clearances"). As long as the lens's disc D (centre m,
/// radius ρ) satisfies |m − centre| + ρ + (motion bound now − `motion`) < `radius` (with a
/// margin), every other arc still misses D: no point of either body has moved farther than
/// the growth of the motion bound, so an arc point in D now was in this disc then. Valid only
/// for the arc pair it was found for: the caller drops it whenever the pair is evaluated any
/// other way. The default (radius 0) holds nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LensClear {
    pub centre: Vec2,
    pub radius: f64,
    pub motion: f64,
}

/// One arc of each lane, as lanes.
#[derive(Clone, Copy)]
struct ArcL {
    c: VL,
    r: FL,
    ir: FL,
    s: VL,
    e: VL,
}

impl ArcL {
    #[inline(always)]
    fn new(w: [&WorldArc; LANES]) -> ArcL {
        ArcL {
            c: VL::from_lanes(from_fn(|l| w[l].c)),
            r: FL::from_lanes(from_fn(|l| w[l].r)),
            ir: FL::from_lanes(from_fn(|l| w[l].ir)),
            s: VL::from_lanes(from_fn(|l| w[l].s)),
            e: VL::from_lanes(from_fn(|l| w[l].e)),
        }
    }

    /// [`WorldArc::contains`] for arcs of span ≤ π (the only ones this kernel takes).
    #[inline(always)]
    fn contains(&self, d: VL) -> M2 {
        let z = FL::splat(0.0);
        self.s.cross(d).ge(z) & d.cross(self.e).ge(z)
    }
}

/// What `Region::segment` adds for a piece of `arc` from unit normal `u0` to `u1` on the series
/// branch, relative to `origin`, with the support along `d`: (area, centroid, support value,
/// lanes on the series branch with a nonzero angle). `span_ok`: the lanes whose arc spans at
/// least 0.62 rad.
#[inline(always)]
fn series_segment(arc: &ArcL, span_ok: M2, u0: VL, u1: VL, d: VL, origin: VL) -> Piece {
    let z = FL::splat(0.0);
    let (cr, dt) = (u0.cross(u1), u0.dot(u1));
    let sin_half = FL::splat(0.5) * (u1 - u0).norm();
    let series = cr.ge(z) & dt.gt(z) & sin_half.lt(FL::splat(0.3)) & span_ok;
    let positive = sin_half.gt(z);
    // Region::support: the piece's ends, or the arc's extreme point when d is in the piece
    let inside = u0.cross(d).ge(z) & d.cross(u1).ge(z);
    let q0 = arc.c + u0.scale(arc.r) - origin;
    let q1 = arc.c + u1.scale(arc.r) - origin;
    let ends = q0.dot(d).max(q1.dot(d));
    let extreme = ends.max((arc.c - origin).dot(d) + arc.r);
    let support = FL::select(inside & positive, extreme, ends);
    let p = segment_series_of(sin_half * sin_half, FL::splat);
    let area = arc.r * arc.r * sin_half * sin_half * sin_half * p;
    let dist = FL::splat(2.0) * arc.r / (FL::splat(3.0) * p);
    // Region::add_segment with minor = true
    let cos_half = FL::splat(0.5) * (u1 + u0).norm();
    let bisector = u0.scale(cos_half) + u0.perp().scale(sin_half);
    let centroid = arc.c - origin + bisector.scale(dist);
    Piece {
        area,
        centroid,
        support,
        ok: series & positive,
    }
}

/// One arc piece of the lens (see [`series_segment`]).
struct Piece {
    area: FL,
    centroid: VL,
    support: FL,
    ok: M2,
}

/// A stand-in arc for a lane that has none at an index (finite, masked out by the caller).
const FILL: WorldArc = WorldArc {
    c: Vec2::ZERO,
    r: 1.0,
    ir: 1.0,
    s: Vec2::ZERO,
    e: Vec2::ZERO,
    span: 0.0,
    bc: Vec2::ZERO,
    br: 0.0,
};

/// Arc `k` of each lane's `arcs` other than its arc `own` (the arcs before `own`, then those
/// after it; [`FILL`] past a lane's last), the lanes whose arc spans less than π, and the
/// lanes that have such an arc.
#[inline(always)]
fn other_arc_k(lanes: [&[WorldArc]; LANES], own: [usize; LANES], k: usize) -> (ArcL, M2, M2) {
    let index: [usize; LANES] = from_fn(|l| k + (k >= own[l]) as usize);
    let w: [&WorldArc; LANES] = from_fn(|l| lanes[l].get(index[l]).unwrap_or(&FILL));
    let present = mask_of(from_fn(|l| index[l] < lanes[l].len()));
    let minor = FL::from_lanes(from_fn(|l| w[l].span)).lt(FL::splat(PI));
    (ArcL::new(w), minor, present)
}

/// The lanes where every arc of `arcs` but the lens's own (`own`) misses the disc D (centre
/// `m`, radius `rho`): `certified_lens`'s `misses` test, on every lane. Only the other arcs
/// are visited (one fewer than the longer lane's count): the same tests on the same arcs as
/// visiting every arc with the lens's own masked out, as the conjunction does not depend on
/// the order. A lane whose `own` is out of range has failed already (the caller's `ok`), so
/// the arc it leaves out does not matter.
///
/// And each lane's clearance: a lower bound on the distance from `m` to every other arc
/// (+∞ for none; docs/theory.md §1.4, "Kept clearances"). The distance from a point to an
/// arc is the distance to its circle, | |d| − r | with d the point less the centre, when d
/// lies in the arc's range of directions, else the distance to the nearer end (the distance
/// to the circle's points grows with the angle from d, up to π); for an arc of span ≥ π the
/// distance to the circle alone, which is never more.
#[inline(always)]
fn others_miss(arcs: [&[WorldArc]; LANES], own: [usize; LANES], m: VL, rho: FL) -> (M2, FL) {
    let z = FL::splat(0.0);
    let n = arcs.iter().map(|a| a.len()).max().unwrap_or(0);
    let mut all = all_lanes(LANES);
    let mut clear2 = FL::splat(f64::INFINITY);
    for k in 0..n.saturating_sub(1) {
        let (w, minor, counted) = other_arc_k(arcs, own, k);
        let d = m - w.c;
        let d2 = d.norm2();
        let to_circle = d2.sqrt() - w.r;
        let (end_s, end_e) = (
            (m - (w.c + w.s.scale(w.r))).norm2(),
            (m - (w.c + w.e.scale(w.r))).norm2(),
        );
        let to_ends = FL::select(end_s.lt(end_e), end_s, end_e);
        let by_ends = minor & !w.contains(d);
        let k2 = FL::select(by_ends, to_ends, to_circle * to_circle);
        // the smaller, and a NaN once seen stays (k2 ≥ 0 unless NaN): it keeps nothing
        clear2 = FL::select(counted & (k2.lt(clear2) | !k2.ge(z)), k2, clear2);
        let (out, inn) = (w.r + rho, w.r - rho);
        let circle = d2.gt(out * out) | (inn.gt(z) & d2.lt(inn * inn));
        let gate = d2.gt(FL::splat(4.0) * rho * rho) & minor;
        let cos2 = (d2 - rho * rho) * FL::splat(1.0 - 1e-12);
        let near = |u: VL| {
            let k = u.dot(d);
            k.gt(z) & (k * k).ge(cos2)
        };
        let cone = gate & !(w.contains(d) | near(w.s) | near(w.e));
        all &= !counted | circle | cone;
    }
    (all, clear2.sqrt())
}

/// The lanes' certified lenses and their new clearances.
pub(crate) type LensAnswers = ([Option<ContactGeometry>; LANES], [Option<LensClear>; LANES]);

/// `certified_lens` for [`LANES`] contacts at once: `Some(geometry)` for a lane whose lens
/// this kernel certifies (the scalar path's result, bit for bit), `None` for a lane the caller
/// must hand to the scalar path (docs above). A lane whose kept clearance
/// ([`LensLane::clear`]) still holds skips the test of the other arcs; one whose test ran and
/// passed comes back with a new clearance to keep (`Some` in the second array), a lane that
/// kept its own or failed with `None`.
pub(crate) fn certified_lens_lanes(l: &[LensLane; LANES]) -> LensAnswers {
    let z = FL::splat(0.0);
    // the lanes' arcs i and j (any arc where a hint is out of range: the lane fails)
    let ai: [Option<&WorldArc>; LANES] = from_fn(|k| l[k].a.get(l[k].i));
    let bj: [Option<&WorldArc>; LANES] = from_fn(|k| l[k].b.get(l[k].j));
    let mut ok = mask_of(from_fn(|k| ai[k].is_some() & bj[k].is_some()));
    let ai: [&WorldArc; LANES] = from_fn(|k| ai[k].unwrap_or(&FILL));
    let bj: [&WorldArc; LANES] = from_fn(|k| bj[k].unwrap_or(&FILL));
    let minor = |w: &WorldArc| w.span < PI;
    ok &= mask_of(from_fn(|k| minor(ai[k]) & minor(bj[k])));
    let wide = |w: &WorldArc| w.span >= 0.62;
    let span_a = mask_of(from_fn(|k| wide(ai[k])));
    let span_b = mask_of(from_fn(|k| wide(bj[k])));
    let (ai, bj) = (ArcL::new(ai), ArcL::new(bj));

    // arc_arc_crossings(ai, bj): the two circles' crossings, both on both arcs
    let d = bj.c - ai.c;
    let d2 = d.norm2();
    let rs = ai.r + bj.r;
    let rd = ai.r - bj.r;
    ok &= !(d2.ge(rs * rs) | d2.le(rd * rd));
    let dist = d2.sqrt();
    ok &= !dist.le(rd.abs());
    let nrm = d.over(dist);
    let two = FL::splat(2.0);
    let s = (bj.r - dist + ai.r) * (bj.r + dist - ai.r) / (two * dist);
    let a = ai.r - s;
    let h2 = s * (two * ai.r - s);
    ok &= !h2.le(z);
    let h = h2.sqrt();
    let pn = nrm.perp();
    // sign = +1 (the first crossing pushed) and −1: sign · h is ±h exactly
    let rel_p = nrm.scale(a) + pn.scale(h);
    let rel_m = nrm.scale(a) + pn.scale(-h);
    let (ua_p, ub_p) = (rel_p.scale(ai.ir), (rel_p - d).scale(bj.ir));
    let (ua_m, ub_m) = (rel_m.scale(ai.ir), (rel_m - d).scale(bj.ir));
    ok &= ai.contains(ua_p) & bj.contains(ub_p) & ai.contains(ua_m) & bj.contains(ub_m);
    let (p_p, p_m) = (ai.c + rel_p, ai.c + rel_m);
    let enter_p = ua_p.perp().dot(ub_p).lt(z);
    let enter_m = ua_m.perp().dot(ub_m).lt(z);

    // certified_lens: the chord, the disc D on it, every other arc missing D
    debug_assert!(l.iter().all(|l| l.scale == largest_radius(l.a, l.b)));
    let scale = FL::from_lanes(from_fn(|k| l[k].scale));
    let chord = (p_m - p_p).norm();
    ok &= chord.ge(FL::splat(1e-4) * scale);
    let m = (p_p + p_m).scale(FL::splat(0.5));
    let rho = FL::splat(0.5) * chord * FL::splat(1.0 + 1e-6) + FL::splat(1e-8) * scale;
    if ok == 0 {
        return ([None; LANES], [None; LANES]);
    }
    // the kept clearance, grown by the motion since, with a relative 10⁻⁶ and 10⁻⁹ of the
    // largest radius to spare for round-off (a NaN anywhere keeps nothing)
    let kept_centre = VL::from_lanes(from_fn(|k| l[k].clear.centre));
    let kept_radius = FL::from_lanes(from_fn(|k| l[k].clear.radius));
    let since = FL::from_lanes(from_fn(|k| l[k].moved - l[k].clear.motion));
    let reach =
        ((m - kept_centre).norm() + rho + since) * FL::splat(1.0 + 1e-6) + FL::splat(1e-9) * scale;
    let kept = reach.lt(kept_radius);
    let test = ok & !kept;
    let mut clears = [None; LANES];
    if test != 0 {
        let (miss_a, clear_a) = others_miss(from_fn(|k| l[k].a), from_fn(|k| l[k].i), m, rho);
        let (miss_b, clear_b) = others_miss(from_fn(|k| l[k].b), from_fn(|k| l[k].j), m, rho);
        let passed = test & miss_a & miss_b;
        ok &= kept | passed;
        // shrunk by a relative 10⁻⁶ and 10⁻⁹ of the largest radius against round-off
        let nearer = FL::select(clear_a.lt(clear_b) | !clear_a.ge(z), clear_a, clear_b);
        let radius = (nearer * FL::splat(1.0 - 1e-6) - FL::splat(1e-9) * scale).lanes();
        let centre = m.lanes();
        for (k, c) in clears.iter_mut().enumerate() {
            if passed & (1 << k) != 0 {
                *c = Some(LensClear {
                    centre: centre[k],
                    radius: radius[k],
                    motion: l[k].moved,
                });
            }
        }
    }

    // lens: one crossing entering B, one leaving, both pieces forward
    ok &= enter_p ^ enter_m;
    let pick = |first: VL, second: VL| VL::select(enter_p, first, second);
    let (entry_ua, exit_ua) = (pick(ua_p, ua_m), pick(ua_m, ua_p));
    let (entry_ub, exit_ub) = (pick(ub_p, ub_m), pick(ub_m, ub_p));
    let (entry_p, exit_p) = (pick(p_p, p_m), pick(p_m, p_p));
    ok &= entry_ua.cross(exit_ua).ge(z) & exit_ub.cross(entry_ub).ge(z);
    let tol = FL::splat(1e-12) * scale;
    // from zero, as the scalar lens sums it (a −0.0 component becomes +0.0)
    let ln = VL::splat(Vec2::ZERO) + (exit_p - entry_p).rperp();
    ok &= !chord.le(tol);
    let normal = ln.over(chord);
    let origin = entry_p;
    let piece_a = series_segment(&ai, span_a, entry_ua, exit_ua, normal, origin);
    let piece_b = series_segment(&bj, span_b, exit_ub, entry_ub, -normal, origin);
    ok &= piece_a.ok & piece_b.ok;
    // Region: max_along from −∞ over A's piece, min_along from +∞ over B's (of −support)
    let max_along = FL::splat(f64::NEG_INFINITY).max(piece_a.support);
    let min_along = FL::splat(f64::INFINITY).min(-piece_b.support);
    let seg_area = z + piece_a.area + piece_b.area;
    let seg_moment = VL::splat(Vec2::ZERO)
        + piece_a.centroid.scale(piece_a.area)
        + piece_b.centroid.scale(piece_b.area);
    // Region::finish over the vertices p1 − origin and exit − origin
    let v0 = entry_p - origin;
    let v1 = exit_p - origin;
    let c01 = v0.cross(v1);
    let c10 = v1.cross(v0);
    let pa = z + c01 + c10;
    let pm = VL::splat(Vec2::ZERO) + (v0 + v1).scale(c01) + (v1 + v0).scale(c10);
    let poly_area = FL::splat(0.5) * pa;
    let poly_moment = pm.over(FL::splat(6.0));
    let area = poly_area + seg_area;
    let moment = poly_moment + seg_moment;
    ok &= area.gt(z);
    let point = origin + moment.over(area);
    let depth = (max_along - min_along).max(z);

    let (area, chord, depth) = (area.lanes(), chord.lanes(), depth.lanes());
    let (normal, point, p1, p2) = (
        normal.lanes(),
        point.lanes(),
        entry_p.lanes(),
        exit_p.lanes(),
    );
    let lane = |k: usize| {
        (ok & (1 << k) != 0).then_some(ContactGeometry {
            area: area[k],
            chord: chord[k],
            normal: normal[k],
            point: point[k],
            depth: depth[k],
            p1: p1[k],
            p2: p2[k],
            crossings: 2,
        })
    };
    let clears = from_fn(|k| clears[k].filter(|_| ok & (1 << k) != 0));
    (from_fn(lane), clears)
}

#[cfg(test)]
mod tests {
    use super::super::polyarc_polyarc::tests::xorshift;
    use super::*;
    use crate::narrow_phase::polyarc_polyarc_near_hinted;
    use crate::shape::Polyarc;
    use crate::shape::{EndArc, Oval};

    /// The paper's three oval sizes (major half-axes 2, 1 and 0.5 mm, aspect ratio 2).
    fn paper_ovals() -> Vec<Polyarc> {
        [2e-3, 1e-3, 0.5e-3]
            .iter()
            .map(|&a| {
                Oval::new(a, a / 2.0, EndArc::AreaPreserving)
                    .unwrap()
                    .polyarc()
                    .unwrap()
            })
            .collect()
    }

    /// `shape`'s world arcs at `pos`, turned by `t`.
    fn placed(shape: &Polyarc, pos: Vec2, t: f64) -> Vec<WorldArc> {
        let mut out = Vec::new();
        WorldArc::place(shape, pos, t.cos(), t.sin(), &mut out);
        out
    }

    /// The outline point of `arcs` whose outward normal is `n`.
    fn surface_at(arcs: &[WorldArc], n: Vec2) -> Vec2 {
        let w = arcs.iter().find(|w| w.contains(n)).unwrap();
        w.c + n * w.r
    }

    /// The bits of every field of a geometry (so that −0.0 and +0.0 differ).
    fn bits(g: &ContactGeometry) -> ([u64; 11], u8) {
        let f = |x: f64| x.to_bits();
        let v = [
            g.area, g.chord, g.normal.x, g.normal.y, g.point.x, g.point.y, g.depth, g.p1.x, g.p1.y,
            g.p2.x, g.p2.y,
        ];
        (v.map(f), g.crossings)
    }

    /// On packed-grain overlaps of the paper's three oval sizes (away from the origin, depths
    /// 10⁻⁷ to 10⁻³ of the size), with the lens arcs as the hint and, in one pose in four, a
    /// wrong hint (out of range in one of those in three), and in one pose in seven a disc as
    /// B (one arc against four in the other lanes; never certified), a number of poses that is
    /// not a multiple of the lanes (the last group repeats its last pose; run on four lanes in
    /// the x86-64-v3 build and on two in the baseline build, `.ci/run`): every lane the kernel
    /// answers is the scalar
    /// path's certified lens bit for bit, the kernel answers nearly every lane the scalar path
    /// certifies, and never one it does not.
    #[test]
    fn lenses_in_lanes_are_the_scalar_lenses_bit_for_bit() {
        let mut rnd = xorshift(0x2545_f491_4f6c_dd1d);
        let mut shapes = paper_ovals();
        shapes.push(Polyarc::disc(0.7e-3).unwrap());
        let place = |k: usize, pos: Vec2, t: f64| placed(&shapes[k], pos, t);
        let origin = Vec2::new(0.1037, 0.2113);
        let mut poses = Vec::new();
        let (mut discs, mut out_of_range) = (0, 0);
        for n in 0..12_001 {
            let (ka, kb) = (n % 3, if n % 7 == 6 { 3 } else { (n / 3) % 3 });
            discs += (kb == 3) as usize;
            let (ta, tb, dir) = (rnd() * 6.3, rnd() * 6.3, rnd() * 6.3);
            let u = Vec2::new(dir.cos(), dir.sin());
            let a = place(ka, origin, ta);
            let b0 = place(kb, Vec2::ZERO, tb);
            let size = 2e-3 * f64::min([1.0, 0.5, 0.25, 0.35][kb], [1.0, 0.5, 0.25][ka]);
            let depth = size * 10f64.powf(-7.0 + 4.0 * rnd());
            let cb = surface_at(&a, u) - surface_at(&b0, -u) - u * depth;
            let b = place(kb, cb, tb);
            let (ra, rb) = (shapes[ka].bounding_radius(), shapes[kb].bounding_radius());
            let (_, _, found) = polyarc_polyarc_near_hinted(&a, origin, ra, &b, cb, rb, true, None);
            let hint = match found {
                Some((i, j)) if n % 4 != 3 => (i as usize, j as usize),
                _ if n % 12 == 3 => {
                    out_of_range += 1;
                    (4 + (rnd() * 3.0) as usize, (rnd() * 6.0) as usize)
                }
                _ => ((rnd() * 4.0) as usize, (rnd() * b.len() as f64) as usize),
            };
            // the length scale as the pair pass gives it: from the shapes, not the arcs
            let (la, lb) = (
                shapes[ka].largest_arc_radius(),
                shapes[kb].largest_arc_radius(),
            );
            let scale = if lb > la { lb } else { la };
            assert_eq!(scale.to_bits(), largest_radius(&a, &b).to_bits());
            poses.push((a, b, ra, rb, cb, hint, scale));
        }
        let (mut scalar_certified, mut both, mut lanes) = (0, 0, 0);
        for w in poses.chunks(LANES) {
            type Pose = (
                Vec<WorldArc>,
                Vec<WorldArc>,
                f64,
                f64,
                Vec2,
                (usize, usize),
                f64,
            );
            fn lane(x: &Pose) -> LensLane<'_> {
                LensLane {
                    a: &x.0,
                    b: &x.1,
                    i: x.5 .0,
                    j: x.5 .1,
                    scale: x.6,
                    moved: 0.0,
                    clear: LensClear::default(),
                }
            }
            // a short last chunk repeats its last pose
            let (got, _) = certified_lens_lanes(&from_fn(|k| lane(&w[k.min(w.len() - 1)])));
            for (k, x) in w.iter().enumerate() {
                lanes += 1;
                let hint = Some((x.5 .0 as u8, x.5 .1 as u8));
                let (scalar, _, _) =
                    polyarc_polyarc_near_hinted(&x.0, origin, x.2, &x.1, x.4, x.3, true, hint);
                // the scalar path's certified lens: its result when the certificate holds
                let certified = super::super::polyarc_polyarc::certified_lens_for_tests(
                    &x.0, &x.1, x.5 .0, x.5 .1,
                );
                scalar_certified += certified.is_some() as usize;
                match (got[k], certified) {
                    (Some(g), Some(c)) => {
                        both += 1;
                        assert_eq!(bits(&g), bits(&c), "lane {k} of pose group {lanes}");
                        assert_eq!(Ok(Some(g)), scalar);
                    }
                    (Some(g), None) => {
                        panic!("the kernel certified what the scalar does not: {g:?}")
                    }
                    _ => {}
                }
            }
        }
        assert!(discs > 1_000 && out_of_range > 500 && lanes == 12_001);
        assert!(
            scalar_certified > lanes / 2 && both * 100 > scalar_certified * 97,
            "{lanes} lanes, {scalar_certified} certified by the scalar path, {both} by the kernel"
        );
    }
    /// Kept clearances (docs/theory.md §1.4, "Kept clearances"), on 8 000 pairs of poses of
    /// the paper's three oval sizes: a lens certified at a first pose (over 5 000 are), with
    /// its new clearance, then B moved (translated by up to 0.4 mm, mostly along the contact,
    /// and turned by up to 0.1 rad; log-uniform from 10⁻⁹ of that) with its motion bound, and
    /// tried again with the lens arcs and that clearance. At the first pose, every point of
    /// every other arc (sampled) lies at least the clearance from its centre, and the clearance
    /// is nearly the distance found by sampling; at the second, every lens the kernel answers
    /// is the full path's result bit for bit, thousands on a kept clearance and dozens on a
    /// refused one that the test of the other arcs then decided; and over a hundred of the
    /// poses turned down are still in contact but no longer a lens on arcs i and j (B's
    /// junction or another arc came in), none of them on a kept clearance (a kept lane is the
    /// full path's result, asserted). Only B moves, and one step: the motion bound's growth
    /// over many steps is the same sum.
    #[test]
    fn kept_clearances_are_safe_and_used() {
        let mut rnd = xorshift(0x9e37_79b9_7f4a_7c15);
        let shapes = paper_ovals();
        let place = |k: usize, pos: Vec2, t: f64| placed(&shapes[k], pos, t);
        // the distance from `m` to the arcs of `arcs` but `own`, by sampling each arc
        let sampled = |arcs: &[WorldArc], own: usize, m: Vec2| {
            let mut near = f64::INFINITY;
            for (_, w) in arcs.iter().enumerate().filter(|x| x.0 != own) {
                let t0 = w.s.y.atan2(w.s.x);
                for q in 0..=400 {
                    let t = t0 + w.span * q as f64 / 400.0;
                    near = near.min((w.c + Vec2::new(t.cos(), t.sin()) * w.r - m).norm());
                }
            }
            near
        };
        let origin = Vec2::new(0.1037, 0.2113);
        let (mut first, mut kept, mut refused, mut refused_other) = (0, 0, 0, 0);
        let (mut tight, mut cleared) = (0, 0);
        for n in 0..8_000 {
            let (ka, kb) = (n % 3, (n / 3) % 3);
            let (ta, tb, dir) = (rnd() * 6.3, rnd() * 6.3, rnd() * 6.3);
            let u = Vec2::new(dir.cos(), dir.sin());
            let a = place(ka, origin, ta);
            let b0 = place(kb, Vec2::ZERO, tb);
            let size = 2e-3 * f64::min([1.0, 0.5, 0.25][kb], [1.0, 0.5, 0.25][ka]);
            let depth = size * 10f64.powf(-6.0 + 3.0 * rnd());
            let cb = surface_at(&a, u) - surface_at(&b0, -u) - u * depth;
            let b = place(kb, cb, tb);
            let (ra, rb) = (shapes[ka].bounding_radius(), shapes[kb].bounding_radius());
            let (_, _, found) = polyarc_polyarc_near_hinted(&a, origin, ra, &b, cb, rb, true, None);
            let Some((i, j)) = found else { continue };
            let (i, j) = (i as usize, j as usize);
            let scale = largest_radius(&a, &b);
            fn lane<'x>(
                (a, b): (&'x [WorldArc], &'x [WorldArc]),
                (i, j, scale): (usize, usize, f64),
                moved: f64,
                clear: LensClear,
            ) -> LensLane<'x> {
                LensLane {
                    a,
                    b,
                    i,
                    j,
                    scale,
                    moved,
                    clear,
                }
            }
            let key = (i, j, scale);
            let none = LensClear::default();
            let (got, clears) = certified_lens_lanes(&from_fn(|_| lane((&a, &b), key, 0.5, none)));
            let (Some(g), Some(c)) = (got[0], clears[0]) else {
                continue;
            };
            first += 1;
            assert_eq!(c.motion, 0.5);
            let m = (g.p1 + g.p2) * 0.5;
            assert_eq!(c.centre, m);
            let near = sampled(&a, i, m).min(sampled(&b, j, m));
            assert!(
                c.radius <= near,
                "clearance {} beyond the sampled {near}",
                c.radius
            );
            tight += (c.radius > 0.999 * near - 1e-9) as usize;
            cleared += (c.radius > 10.0 * g.chord) as usize;
            // B moved: along the contact mostly, and turned
            let slide = 4e-4 * 10f64.powf(-9.0 * rnd()) * if rnd() < 0.5 { -1.0 } else { 1.0 };
            let push = 0.1 * depth * (rnd() - 0.5);
            let turn = 0.1 * 10f64.powf(-9.0 * rnd()) * if rnd() < 0.5 { -1.0 } else { 1.0 };
            let shift = u.perp() * slide - u * push;
            let (cb2, tb2) = (cb + shift, tb + turn);
            let b2 = place(kb, cb2, tb2);
            let moved = 0.5 + shift.norm() + rb * turn.abs();
            let (got2, clears2) =
                certified_lens_lanes(&from_fn(|_| lane((&a, &b2), key, moved, c)));
            let (full, _, found2) =
                polyarc_polyarc_near_hinted(&a, origin, ra, &b2, cb2, rb, false, None);
            // touching, but not a lens on arcs i and j any more
            let moved_on = full.is_ok_and(|f| f.is_some()) && found2 != Some((i as u8, j as u8));
            match (got2[0], clears2[0]) {
                (Some(g2), None) => {
                    kept += 1;
                    assert_eq!(
                        Ok(Some(g2)),
                        full,
                        "pose {n}: a kept clearance gave a wrong lens"
                    );
                }
                (Some(g2), Some(c2)) => {
                    refused += 1;
                    assert_eq!(Ok(Some(g2)), full);
                    assert_eq!(c2.motion, moved);
                }
                (None, None) => {
                    // turned down (refused and failing the other arcs' test, or failing
                    // before): count those where the overlap has moved on from the lens
                    refused_other += moved_on as usize;
                }
                (None, Some(_)) => panic!("a new clearance for a lane not certified"),
            }
        }
        assert!(first > 5_000, "{first} certified at the first pose");
        assert!(
            tight * 10 > first * 9 && cleared * 2 > first,
            "{tight}, {cleared} of {first}"
        );
        assert!(
            kept > 2_000 && refused > 50 && refused_other > 100,
            "{kept} kept, {refused} refused then certified, {refused_other} moved on, turned down"
        );
    }
    /// `others_miss`'s clearance is the distance from the point to the nearest other arc: on
    /// 1 000 × [`LANES`] random points within 1.5 bounding radii of ovals of the three sizes
    /// (inside and outside the outline), a random arc left out, against the distance found by
    /// sampling each arc at 1 000 points and 10 000 more about the nearest: never more than a
    /// relative 10⁻¹² (and 4ε of the coordinates) beyond it (a lower bound, to round-off),
    /// and, 1 µm or more from the arc, not looser than the sampling's error (10⁻⁹ of it and
    /// 10⁻¹³ m).
    #[test]
    fn clearances_are_the_distances_to_the_other_arcs() {
        let mut rnd = xorshift(0x1234_5678_9abc_def1);
        let shapes = paper_ovals();
        let origin = Vec2::new(0.1037, 0.2113);
        let (mut inside, mut by_ends) = (0, 0);
        for n in 0..1_000 {
            let k = n % 3;
            let arcs = placed(&shapes[k], origin, rnd() * 6.3);
            let own: [usize; LANES] = from_fn(|_| (rnd() * arcs.len() as f64) as usize);
            let reach = 1.5 * shapes[k].bounding_radius();
            let m: [Vec2; LANES] = from_fn(|_| {
                let (r, phi) = (reach * rnd().sqrt(), rnd() * 6.3);
                origin + Vec2::new(phi.cos(), phi.sin()) * r
            });
            let (_, clear) =
                others_miss([&arcs[..]; LANES], own, VL::from_lanes(m), FL::splat(1e-12));
            for (l, c) in clear.lanes().into_iter().enumerate() {
                let mut near = (f64::INFINITY, 0);
                for (q, w) in arcs.iter().enumerate().filter(|x| x.0 != own[l]) {
                    let t0 = w.s.y.atan2(w.s.x);
                    let dist = |s: f64| {
                        let t = t0 + w.span * s.clamp(0.0, 1.0);
                        (w.c + Vec2::new(t.cos(), t.sin()) * w.r - m[l]).norm()
                    };
                    let best = (0..=1_000)
                        .map(|s| s as f64 / 1_000.0)
                        .min_by(|x, y| dist(*x).total_cmp(&dist(*y)))
                        .unwrap();
                    // refined by 10 000 samples about the best one
                    let fine = (0..=10_000)
                        .map(|s| dist(best + (s as f64 - 5_000.0) / 5e6))
                        .fold(f64::INFINITY, f64::min);
                    // and the arc's ends as stored (its span and end normals agree to
                    // round-off only)
                    let ends = (w.c + w.s * w.r - m[l])
                        .norm()
                        .min((w.c + w.e * w.r - m[l]).norm());
                    let d = fine.min(ends);
                    if d < near.0 {
                        near = (d, q);
                    }
                }
                let w = &arcs[near.1];
                let d = m[l] - w.c;
                inside += (d.norm() < w.r) as usize;
                by_ends += !w.contains(d) as usize;
                // (the samples' own round-off: 4ε of the coordinates)
                let floor = 4.0 * f64::EPSILON * origin.norm();
                assert!(
                    c <= near.0 * (1.0 + 1e-12) + floor,
                    "pose {n}: {c} beyond {}",
                    near.0
                );
                // the sampling's own error: ≤ 10⁻¹³ m for points 1 µm or more from the arc
                // (it grows as the distance falls)
                let loose = near.0 > 1e-6 && c < near.0 * (1.0 - 1e-9) - 1e-13;
                assert!(!loose, "pose {n}: {c} short of {}", near.0);
            }
        }
        assert!(
            inside > 100 * LANES && by_ends > 100 * LANES,
            "{inside} inside, {by_ends} by the ends"
        );
    }

    /// A kept clearance holds exactly while its disc, grown by the motion since and by the
    /// centre's shift, stays inside it: on certified lenses of the three sizes, the same
    /// pose tried again with the motion bound grown by just less and just more than the room
    /// left (and with the kept centre shifted by just less and just more), is kept (no new
    /// clearance) and refused (the other arcs tested again, a new clearance) in turn.
    #[test]
    fn a_kept_clearance_holds_only_while_the_motion_fits() {
        let shapes = paper_ovals();
        let origin = Vec2::new(0.1037, 0.2113);
        let mut tried = 0;
        for n in 0..60 {
            let (ka, kb) = (n % 3, (n / 3) % 3);
            let (ta, u) = (0.37 * n as f64, Vec2::new(0.0, 1.0));
            let a = placed(&shapes[ka], origin, ta);
            let tb = 1.1 + 0.23 * n as f64;
            let b0 = placed(&shapes[kb], Vec2::ZERO, tb);
            let cb = surface_at(&a, u) - surface_at(&b0, -u) - u * 1e-6;
            let b = placed(&shapes[kb], cb, tb);
            let (ra, rb) = (shapes[ka].bounding_radius(), shapes[kb].bounding_radius());
            let (_, _, found) = polyarc_polyarc_near_hinted(&a, origin, ra, &b, cb, rb, true, None);
            let Some((i, j)) = found else { continue };
            let mk = |moved: f64, clear: LensClear| LensLane {
                a: &a,
                b: &b,
                i: i as usize,
                j: j as usize,
                scale: largest_radius(&a, &b),
                moved,
                clear,
            };
            let (got, c) = certified_lens_lanes(&from_fn(|_| mk(1.0, LensClear::default())));
            let (Some(g), Some(c)) = (got[0], c[0]) else {
                continue;
            };
            tried += 1;
            // ρ as the kernel computes it, and the room the clearance leaves around D
            let rho = 0.5 * g.chord * (1.0 + 1e-6) + 1e-8 * largest_radius(&a, &b);
            let room = (c.radius - 1e-9 * largest_radius(&a, &b)) / (1.0 + 1e-6) - rho;
            assert!(room > 0.0);
            let kept = |moved: f64, clear: LensClear| {
                let (got, new) = certified_lens_lanes(&from_fn(|_| mk(moved, clear)));
                assert_eq!(got[0], Some(g));
                new[0].is_none()
            };
            for f in [0.999, 1.001] {
                assert_eq!(kept(1.0 + f * room, c), f < 1.0, "pose {n}, motion ×{f}");
                let shifted = LensClear {
                    centre: c.centre + Vec2::new(0.6, 0.8) * (f * room),
                    ..c
                };
                assert_eq!(kept(1.0, shifted), f < 1.0, "pose {n}, shift ×{f}");
            }
        }
        assert!(tried > 40, "{tried} poses tried");
    }
}
