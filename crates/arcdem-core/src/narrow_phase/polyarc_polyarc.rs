//! Polyarc–polyarc contact geometry (docs/theory.md §1.4), exact for overlaps that span arc
//! junctions and for more than two outline crossings.

use super::region::{sort_along_outline, support, OutlinePoint, Region, WorldArc};
use super::{ContactGeometry, GeometryFailure};
use crate::math::Vec2;
use arrayvec::ArrayVec;

const MAX_CROSS: usize = 16;

#[derive(Clone, Copy, Debug)]
struct Crossing {
    a: OutlinePoint,
    b: OutlinePoint,
    entering: bool,
}

/// Intersections of the circles of arcs `ai` and `bj` that lie on both arcs. Returns false
/// when a crossing had to be dropped because `out` is full.
#[inline(always)]
fn arc_arc_crossings(
    ai: &WorldArc,
    ia: usize,
    bj: &WorldArc,
    ib: usize,
    out: &mut ArrayVec<Crossing, MAX_CROSS>,
) -> bool {
    let d = bj.c - ai.c;
    let d2 = d.norm2();
    let rs = ai.r + bj.r;
    let rd = ai.r - bj.r;
    if d2 >= rs * rs || d2 <= rd * rd {
        return true; // apart, or one circle inside the other: the two circles do not cross
    }
    let dist = d2.sqrt(); // > 0: d2 > rd² ≥ 0
    if dist <= rd.abs() {
        return true; // round-off of the square root at the nested limit
    }
    let nrm = d / dist;
    // s = r_i − a computed without cancellation; h² = s (2 r_i − s)
    let s = (bj.r - dist + ai.r) * (bj.r + dist - ai.r) / (2.0 * dist);
    let a = ai.r - s;
    let h2 = s * (2.0 * ai.r - s);
    if h2 <= 0.0 {
        return true;
    }
    let h = h2.sqrt();
    let pn = nrm.perp();
    let mut complete = true;
    for sign in [1.0, -1.0] {
        let rel = nrm * a + pn * (sign * h);
        let ua = rel * ai.ir;
        let ub = (rel - d) * bj.ir;
        if ai.contains(ua) && bj.contains(ub) {
            if out.is_full() {
                complete = false;
                continue;
            }
            let p = ai.c + rel;
            // entering B when A's CCW tangent points against B's outward normal
            let entering = ua.perp().dot(ub) < 0.0;
            // the positions along the arcs (`t`) are filled in only where the crossings are
            // sorted (see `overlap`); the two-crossing lens does without them
            out.push(Crossing {
                a: OutlinePoint {
                    arc: ia,
                    t: 0.0,
                    u: ua,
                    p,
                },
                b: OutlinePoint {
                    arc: ib,
                    t: 0.0,
                    u: ub,
                    p,
                },
                entering,
            });
        }
    }
    complete
}

/// Contact geometry of two convex polyarcs given by their world arcs, or `None` when their
/// outlines do not cross (apart, touching at a point, or — pathologically — one inside the
/// other, which the caller's bounding-circle test and overlap checks must rule out).
pub fn polyarc_polyarc(a: &[WorldArc], b: &[WorldArc]) -> Option<ContactGeometry> {
    overlap(a, b, ALL_ARCS, ALL_ARCS).ok().flatten()
}

/// Every arc of a body (bit k set: arc k may cross the other body).
const ALL_ARCS: u64 = u64::MAX;

/// [`polyarc_polyarc`] for two bodies with reference points `ca`, `cb` and bounding radii
/// `ra`, `rb` about them, with a cheap rejection first (the same result, faster on packed
/// grains). Along u = (cb − ca)/|cb − ca| body A lies in x·u ≤ h_A (its support) and B in
/// x·u ≥ l_B = −support_B(−u): the bodies are apart when h_A < l_B (a separating axis), and an
/// arc whose bounding circle lies wholly outside the other body's half-plane or bounding circle
/// cannot cross that body's outline, so its arc pairs are skipped.
pub fn polyarc_polyarc_near(
    a: &[WorldArc],
    ca: Vec2,
    ra: f64,
    b: &[WorldArc],
    cb: Vec2,
    rb: f64,
) -> Option<ContactGeometry> {
    polyarc_polyarc_near_checked(a, ca, ra, b, cb, rb)
        .ok()
        .flatten()
}

/// [`polyarc_polyarc_near`], telling a failed geometry (an overlap whose crossings could not
/// be paired or held, see [`GeometryFailure`]) apart from no contact.
pub fn polyarc_polyarc_near_checked(
    a: &[WorldArc],
    ca: Vec2,
    ra: f64,
    b: &[WorldArc],
    cb: Vec2,
    rb: f64,
) -> Result<Option<ContactGeometry>, GeometryFailure> {
    polyarc_polyarc_near_gap(a, ca, ra, b, cb, rb, false).0
}

/// [`polyarc_polyarc_near_checked`], also returning a lower bound on the distance between the
/// two bodies (m) when they do not touch: their separation along the centre line, or else along
/// the axis of [`separation_by_arcs`]; 0 when neither separates them (or they touch). Two
/// convex bodies are at least as far apart as their separation along any axis.
///
/// With `touching` (the pair touched at the last step, so it most likely still does) the
/// separating-axis test is skipped and the arcs are kept against bounds of the supports taken
/// from the arcs' bounding circles: a few more arc pairs reach the cheap bounding-circle test
/// of [`overlap`], none that could cross is left out either way, so the crossings, and the
/// result, are the same bits — but for bodies apart by round-off (about an ulp along the
/// centre line), where the skipped test would have said "apart" and the crossings may give
/// a contact of an area near 10⁻²⁴ r².
pub fn polyarc_polyarc_near_gap(
    a: &[WorldArc],
    ca: Vec2,
    ra: f64,
    b: &[WorldArc],
    cb: Vec2,
    rb: f64,
    touching: bool,
) -> (Result<Option<ContactGeometry>, GeometryFailure>, f64) {
    let (result, gap, _) = polyarc_polyarc_near_hinted(a, ca, ra, b, cb, rb, touching, None);
    (result, gap)
}

/// The arcs (index in A, index in B) of a two-crossing lens: where the next step looks first.
pub type LensArcs = Option<(u8, u8)>;

/// [`polyarc_polyarc_near_gap`] with a hint of temporal coherence: `lens_arcs`, the arc pair
/// whose two crossings made the contact at the last step. When that arc pair still makes a
/// lens and [`certified_lens`] proves that no other arc pair can cross, the lens is the whole
/// overlap and is returned without the masks and the loop over every arc pair — the same
/// crossings, the same [`lens`] operations, so the same bits as the full path. Otherwise the
/// full path runs. Also returns the arcs of the lens found, if the contact is one (the hint for
/// the next step). The hint is used only with `touching` (whose caveat it shares: it skips
/// the separating-axis test, see [`polyarc_polyarc_near_gap`]) and only changes the work: any
/// value gives the same result.
#[allow(clippy::too_many_arguments)]
pub fn polyarc_polyarc_near_hinted(
    a: &[WorldArc],
    ca: Vec2,
    ra: f64,
    b: &[WorldArc],
    cb: Vec2,
    rb: f64,
    touching: bool,
    lens_arcs: LensArcs,
) -> (
    Result<Option<ContactGeometry>, GeometryFailure>,
    f64,
    LensArcs,
) {
    if let (true, Some((i, j))) = (touching, lens_arcs) {
        if let Some(g) = certified_lens(a, b, i as usize, j as usize) {
            return (Ok(Some(g)), 0.0, lens_arcs);
        }
    }
    let mut found = None;
    let d = cb - ca;
    let n = d.norm();
    if n == 0.0 || a.len() > 64 || b.len() > 64 {
        let result = overlap_with(a, b, ALL_ARCS, ALL_ARCS, true, &mut found);
        return (result, 0.0, found);
    }
    let u = d / n;
    let (hi_a, lo_b) = if touching {
        // bounds of the supports from the arcs' bounding circles (each arc lies in its
        // circle): h_A ≤ max (c·u + r), l_B ≥ min (c·u − r); looser than the supports, so the
        // masks keep every arc the exact values would, and a few more
        let hi = a
            .iter()
            .map(|w| w.bc.dot(u) + w.br)
            .fold(f64::NEG_INFINITY, f64::max);
        let lo = b
            .iter()
            .map(|w| w.bc.dot(u) - w.br)
            .fold(f64::INFINITY, f64::min);
        (hi, lo)
    } else {
        let (hi_a, lo_b) = (support(a, u), -support(b, -u));
        if hi_a < lo_b {
            return (Ok(None), lo_b - hi_a, None);
        }
        (hi_a, lo_b)
    };
    let mut mask_a = 0u64;
    for (k, w) in a.iter().enumerate() {
        let reach = w.br + rb;
        let keep = (w.bc.dot(u) + w.br >= lo_b) & ((w.bc - cb).norm2() <= reach * reach);
        mask_a |= (keep as u64) << k;
    }
    let mut mask_b = 0u64;
    for (k, w) in b.iter().enumerate() {
        let reach = w.br + ra;
        let keep = (w.bc.dot(u) - w.br <= hi_a) & ((w.bc - ca).norm2() <= reach * reach);
        mask_b |= (keep as u64) << k;
    }
    if mask_a == 0 || mask_b == 0 {
        return (Ok(None), separation_by_arcs(a, b, u), None);
    }
    match overlap_with(a, b, mask_a, mask_b, true, &mut found) {
        Ok(None) => (Ok(None), separation_by_arcs(a, b, u), None),
        other => (other, 0.0, found),
    }
}

/// The largest arc radius of the two bodies (m): the length scale of the round-off
/// tolerances. Equals `fold(0.0, f64::max)` for non-NaN radii; written as a select, which
/// compiles to plain maxima.
#[inline]
pub(super) fn largest_radius(a: &[WorldArc], b: &[WorldArc]) -> f64 {
    let mut m = 0.0;
    for w in a.iter().chain(b) {
        m = if w.r > m { w.r } else { m };
    }
    m
}

/// The two-crossing lens of arcs `i` of A and `j` of B, when it is provably the whole overlap
/// (docs/theory.md §1.4, "Temporal coherence"): the two arcs' circles cross at two points E
/// and X, the chord EX is at least 10⁻⁴ of the largest radius (below that the crossings'
/// round-off, ε r²/h for a half-chord h, would approach the margin below), every other arc
/// misses the disc D on the chord EX as diameter (inflated by a relative 10⁻⁶ and 10⁻⁸ of the
/// largest radius against round-off) — its circle misses D, or its range of directions misses
/// the cone from its centre to D — and E, X make a [`lens`] (one entering, one leaving, both
/// pieces forward within arcs of span < π). Both pieces are minor arcs on the chord EX, so
/// both lie in D (Thales). No other arc meets D, so the only points of ∂B on A's piece are E
/// and X (two circles meet twice at most), and likewise for B's piece; in particular the arcs
/// next to i and j miss D, so neither E nor X is a junction (which the full path would find
/// from two arc pairs). So A's piece lies in B and B's piece in A, and the closed curve they
/// form lies on ∂(A ∩ B) — a single closed curve, since A ∩ B is convex — and so is all of it:
/// there are no other crossings. The full path would find exactly these two crossings (by the
/// same [`arc_arc_crossings`] call) and hand them to the same [`lens`]. `None` whenever a
/// condition fails (the caller then runs the full path).
#[inline]
fn certified_lens(a: &[WorldArc], b: &[WorldArc], i: usize, j: usize) -> Option<ContactGeometry> {
    certified_lens_with(a, b, i, j, true)
}

/// [`certified_lens`], for the tests of the lane kernel.
#[cfg(test)]
pub(super) fn certified_lens_for_tests(
    a: &[WorldArc],
    b: &[WorldArc],
    i: usize,
    j: usize,
) -> Option<ContactGeometry> {
    certified_lens(a, b, i, j)
}

/// [`certified_lens`], with or without the direction-cone test (the tests count the lenses
/// that need it).
#[inline]
fn certified_lens_with(
    a: &[WorldArc],
    b: &[WorldArc],
    i: usize,
    j: usize,
    cone: bool,
) -> Option<ContactGeometry> {
    let (ai, bj) = (a.get(i)?, b.get(j)?);
    let pi = std::f64::consts::PI;
    if !(ai.span < pi && bj.span < pi) {
        return None;
    }
    let mut cr: ArrayVec<Crossing, MAX_CROSS> = ArrayVec::new();
    arc_arc_crossings(ai, i, bj, j, &mut cr);
    if cr.len() != 2 {
        return None;
    }
    let scale = largest_radius(a, b);
    let (e, x) = (cr[0].a.p, cr[1].a.p);
    let chord = (x - e).norm();
    if !(chord >= 1e-4 * scale) {
        return None;
    }
    let m = (e + x) * 0.5;
    let rho = 0.5 * chord * (1.0 + 1e-6) + 1e-8 * scale;
    // `w` misses D: its circle does (D's centre is farther than ρ from it), or its normal
    // range misses the cone of directions from its centre to the points of D (axis
    // d = m − c, half-angle ψ with sin ψ = ρ/|d| < 1/2). A range R of span under π meets
    // that cone exactly when d lies in R or an end u of R lies within ψ of d, i.e.
    // u·d ≥ |d| cos ψ = √(|d|² − ρ²): for u·d > 0, (u·d)² ≥ |d|² − ρ² (docs/theory.md §1.4,
    // "Temporal coherence"). No root nor division; the test says "meets" for a relative
    // 10⁻¹² more than that (round-off of the products), and ρ's own margins cover the
    // round-off of the crossings, as before.
    let misses = |w: &WorldArc| {
        let d = m - w.c;
        let d2 = d.norm2();
        let (out, inn) = (w.r + rho, w.r - rho);
        if (d2 > out * out) | ((inn > 0.0) & (d2 < inn * inn)) {
            return true;
        }
        if !cone || !(d2 > 4.0 * rho * rho) || !(w.span < pi) {
            return false;
        }
        let cos2 = (d2 - rho * rho) * (1.0 - 1e-12);
        let near = |u: Vec2| {
            let k = u.dot(d);
            (k > 0.0) & (k * k >= cos2)
        };
        !(w.contains(d) | near(w.s) | near(w.e))
    };
    let others_a = a.iter().enumerate().all(|(k, w)| k == i || misses(w));
    let others_b = b.iter().enumerate().all(|(k, w)| k == j || misses(w));
    if !(others_a && others_b) {
        return None;
    }
    // the chord is the lens's own (|x − e| = |rperp(±(x − e))|, the same bits)
    lens_with_chord(a, b, &cr[0], &cr[1], scale, Some(chord))?
}

/// A separation of two bodies that the centre line does not separate (0 when none is found):
/// along the line through the centres of A's arc that supports it along `u` and B's arc that
/// supports it along −u, the closest points' normal when those arcs hold them; up to four
/// axes, each from the last one's arcs (the first axis that separates them wins). Any axis
/// gives a valid bound (the bodies are at least that far apart). Two tries left 770 of an oval
/// world's candidate pairs per step without a bound, to be evaluated again at every step;
/// eight leave 314 (docs/performance.md, "Eighth round"), and so do four: on OVAL10K every
/// separation found was found by the third axis, and the 314 pairs left cycle through their
/// eight axes without one (tenth round). The bound only lets the pass skip a pair's
/// evaluation, so the number of tries changes the work, never a result.
fn separation_by_arcs(a: &[WorldArc], b: &[WorldArc], mut u: Vec2) -> f64 {
    for _ in 0..4 {
        let (Some(ia), Some(ib)) = (supporting_arc(a, u), supporting_arc(b, -u)) else {
            return 0.0;
        };
        let d = b[ib].c - a[ia].c;
        let n = d.norm();
        if !(n > 0.0) {
            return 0.0;
        }
        u = d / n;
        let gap = -support(b, -u) - support(a, u);
        if gap > 0.0 {
            return gap;
        }
    }
    0.0
}

/// The arc whose normal range holds `u` (the first, at a junction).
fn supporting_arc(arcs: &[WorldArc], u: Vec2) -> Option<usize> {
    arcs.iter().position(|w| w.contains(u))
}

/// The overlap of the arcs of `a` and `b` selected by the masks: `Ok(None)` when the outlines
/// do not cross (or only graze), an error when they cross in a way no convex overlap can.
fn overlap(
    a: &[WorldArc],
    b: &[WorldArc],
    mask_a: u64,
    mask_b: u64,
) -> Result<Option<ContactGeometry>, GeometryFailure> {
    overlap_with(a, b, mask_a, mask_b, true, &mut None)
}

/// [`overlap`], with or without the two-crossing [`lens`] shortcut (the tests compare them);
/// `lens_arcs` is set to the arc pair of the lens when the result is one.
fn overlap_with(
    a: &[WorldArc],
    b: &[WorldArc],
    mask_a: u64,
    mask_b: u64,
    use_lens: bool,
    lens_arcs: &mut LensArcs,
) -> Result<Option<ContactGeometry>, GeometryFailure> {
    use GeometryFailure::*;
    let mut cr: ArrayVec<Crossing, MAX_CROSS> = ArrayVec::new();
    let mut complete = true;
    for (i, ai) in a.iter().enumerate() {
        if mask_a & (1 << (i & 63)) == 0 {
            continue;
        }
        for (j, bj) in b.iter().enumerate() {
            if mask_b & (1 << (j & 63)) == 0 {
                continue;
            }
            // arcs whose bounding circles are apart cannot cross
            let rb = ai.br + bj.br;
            if (ai.bc - bj.bc).norm2() > rb * rb {
                continue;
            }
            complete &= arc_arc_crossings(ai, i, bj, j, &mut cr);
        }
    }
    if !complete {
        return Err(TooManyCrossings);
    }
    let n = cr.len();
    if n < 2 {
        return Ok(None);
    }
    let scale = largest_radius(a, b);
    if n == 2 && use_lens {
        if let Some(lens) = lens(a, b, &cr[0], &cr[1], scale) {
            if lens.is_some() {
                *lens_arcs = u8::try_from(cr[0].a.arc)
                    .ok()
                    .zip(u8::try_from(cr[0].b.arc).ok());
            }
            return Ok(lens);
        }
    }
    for c in cr.iter_mut() {
        c.a.t = a[c.a.arc].param(c.a.u);
        c.b.t = b[c.b.arc].param(c.b.u);
    }
    let m = sort_along_outline(&mut cr[..n], |c| &c.a, scale);
    if m < 2 {
        return Ok(None); // touching at a junction, found from both arcs
    }
    if m % 2 == 1 {
        return Err(UnpairedCrossings);
    }
    let cr = &cr[..m];
    // Entries and exits must alternate along A; rotate so that cr[0] is an entry.
    let first_entry = cr
        .iter()
        .position(|c| c.entering)
        .ok_or(UnpairedCrossings)?;
    let at = |k: usize| &cr[(first_entry + k) % m];
    for k in 0..m {
        if at(k).entering != (k % 2 == 0) {
            return Err(UnpairedCrossings);
        }
    }
    // Area-gradient normal ℓn = Σ rperp(exit − entry) over the A pieces.
    let mut ln = Vec2::ZERO;
    for k in (0..m).step_by(2) {
        ln += (at(k + 1).a.p - at(k).a.p).rperp();
    }
    let chord = ln.norm();
    if chord <= 1e-14 * scale {
        return Ok(None); // a grazing contact
    }
    let normal = ln / chord;
    // B order of the crossings, to find where each B piece ends.
    let mut border = [0usize; MAX_CROSS];
    for (k, o) in border.iter_mut().enumerate().take(m) {
        *o = k;
    }
    let bkey = |k: usize| (cr[k].b.arc, cr[k].b.t);
    border[..m].sort_by(|&x, &y| {
        bkey(x)
            .partial_cmp(&bkey(y))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let p1 = at(0).a.p;
    let mut region = Region::new(p1, normal);
    for k in (0..m).step_by(2) {
        let entry = at(k);
        let exit = at(k + 1);
        region.walk(a, entry.a, exit.a, true);
        // next crossing after `exit` in B's counter-clockwise order
        let exit_idx = (first_entry + k + 1) % m;
        let pos = border[..m]
            .iter()
            .position(|&q| q == exit_idx)
            .ok_or(UnpairedCrossings)?;
        let next = &cr[border[(pos + 1) % m]];
        if !next.entering {
            return Err(UnpairedCrossings);
        }
        region.walk(b, exit.b, next.b, false);
    }
    if region.overflow {
        return Err(RegionOverflow);
    }
    Ok(closed(&region, chord, normal, p1, at(1).a.p, m as u8))
}

/// The common overlap of two crossings on one pair of arcs, one entering B and one leaving
/// it, with A's piece inside B running forward along A's arc and B's piece inside A forward
/// along B's: a lens bounded by two arc pieces (docs/theory.md §1.4). Returns `None` when the
/// crossings are not of that kind (the general path then handles them), else what the
/// general path returns for them, computed by the same operations in the same order, without
/// sorting the crossings or walking the outlines: the same bits. "Forward along the arc" is
/// decided by the sign of a cross product, which for arcs spanning less than π orders two
/// directions inside the arc as the general path's sort keys do (to round-off at coinciding
/// points, where the overlap has no area).
#[inline]
fn lens(
    a: &[WorldArc],
    b: &[WorldArc],
    c0: &Crossing,
    c1: &Crossing,
    scale: f64,
) -> Option<Option<ContactGeometry>> {
    lens_with_chord(a, b, c0, c1, scale, None)
}

/// [`lens`], given the chord |p(c1) − p(c0)| on A when the caller has it already (the same
/// value, one square root less on the way to the normal).
#[inline]
fn lens_with_chord(
    a: &[WorldArc],
    b: &[WorldArc],
    c0: &Crossing,
    c1: &Crossing,
    scale: f64,
    known_chord: Option<f64>,
) -> Option<Option<ContactGeometry>> {
    if c0.a.arc != c1.a.arc || c0.b.arc != c1.b.arc || c0.entering == c1.entering {
        return None;
    }
    let (entry, exit) = if c0.entering { (c0, c1) } else { (c1, c0) };
    let (ai, bj) = (&a[entry.a.arc], &b[entry.b.arc]);
    // spans under π only: at exactly π two crossings at the arc's two ends have a cross
    // product of round-off sign
    let forward = |w: &WorldArc, from: Vec2, to: Vec2| {
        w.is_full() || (w.span < std::f64::consts::PI && from.cross(to) >= 0.0)
    };
    if !forward(ai, entry.a.u, exit.a.u) || !forward(bj, exit.b.u, entry.b.u) {
        return None;
    }
    let tol = 1e-12 * scale;
    // from zero, as the general path sums it (a −0.0 component becomes +0.0 there)
    let ln = Vec2::ZERO + (exit.a.p - entry.a.p).rperp();
    // x² + y² = y² + x² and (−x)² = x²: a known |p1 − p0| is ln's norm bit for bit
    let chord = known_chord.unwrap_or_else(|| ln.norm());
    debug_assert_eq!(chord.to_bits(), ln.norm().to_bits());
    if chord <= tol {
        // touching at a point found twice (the general path keeps one crossing), or grazing
        return Some(None);
    }
    let normal = ln / chord;
    let p1 = entry.a.p;
    let mut region = Region::new(p1, normal);
    region.vertex(p1);
    region.segment_of(ai, entry.a.u, exit.a.u, true);
    region.vertex(exit.b.p);
    region.segment_of(bj, exit.b.u, entry.b.u, false);
    Some(closed(&region, chord, normal, p1, exit.a.p, 2))
}

/// The contact of a walked overlap region: `None` when it is too thin to have an area in
/// floating point.
#[inline]
fn closed(
    region: &Region,
    chord: f64,
    normal: Vec2,
    p1: Vec2,
    p2: Vec2,
    crossings: u8,
) -> Option<ContactGeometry> {
    let (area, point) = region.finish();
    if !(area > 0.0) {
        return None;
    }
    Some(ContactGeometry {
        area,
        chord,
        normal,
        point,
        depth: (region.max_along - region.min_along).max(0.0),
        p1,
        p2,
        crossings,
    })
}

/// Fast path for two discs (centres `ca`, `cb`, radii `ra`, `rb`). With `with_area = false`
/// only the normal, depth and contact point are computed (the area and chord are left 0), which
/// is all a depth-based law such as the linear spring–dashpot needs. The contact point is the
/// lens centroid when the area is computed, otherwise the middle of the overlap on the centre
/// line.
#[inline(always)]
pub fn disc_disc(ca: Vec2, ra: f64, cb: Vec2, rb: f64, with_area: bool) -> Option<ContactGeometry> {
    let d = cb - ca;
    let d2 = d.norm2();
    let rs = ra + rb;
    if d2 >= rs * rs || d2 == 0.0 {
        return None;
    }
    let dist = d2.sqrt();
    let normal = d / dist;
    let depth = rs - dist;
    let mid = ca + normal * (ra - 0.5 * depth);
    let mut g = ContactGeometry {
        area: 0.0,
        chord: 0.0,
        normal,
        point: mid,
        depth,
        p1: mid,
        p2: mid,
        crossings: 2,
    };
    if with_area && dist > (ra - rb).abs() {
        let s = (rb - dist + ra) * (rb + dist - ra) / (2.0 * dist);
        let a = ra - s;
        let h = (s * (2.0 * ra - s)).max(0.0).sqrt();
        let ta = 2.0 * h.atan2(a);
        let tb = 2.0 * h.atan2(dist - a);
        let seg = |r: f64, t: f64| 0.5 * r * r * crate::math::theta_minus_sin(t);
        let (sa, sb) = (seg(ra, ta), seg(rb, tb));
        // segment centroids on the centre line, measured from the chord
        let off = |r: f64, t: f64, sarea: f64| {
            if sarea > 0.0 {
                4.0 * r * (0.5 * t).sin().powi(3) / (3.0 * crate::math::theta_minus_sin(t))
            } else {
                r
            }
        };
        let chord_mid = ca + normal * a;
        // segment of A lies beyond the chord towards B: centroid at Ca + n·offA
        let xa = ca + normal * off(ra, ta, sa);
        let xb = cb - normal * off(rb, tb, sb);
        g.area = sa + sb;
        g.point = if g.area > 0.0 {
            (xa * sa + xb * sb) / g.area
        } else {
            chord_mid
        };
        g.chord = 2.0 * h;
        g.p1 = chord_mid - normal.perp() * h;
        g.p2 = chord_mid + normal.perp() * h;
    }
    Some(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::{EndArc, Oval};

    /// An oval of half-axes `major` × `major`/2 placed at `pos`, and its bounding radius.
    fn placed(major: f64, pos: Vec2, angle: f64) -> (Vec<WorldArc>, f64) {
        let s = Oval::new(major, major / 2.0, EndArc::AreaPreserving)
            .unwrap()
            .polyarc()
            .unwrap();
        let mut out = Vec::new();
        let (sn, cs) = angle.sin_cos();
        WorldArc::place(&s, pos, cs, sn, &mut out);
        (out, s.bounding_radius())
    }

    /// Uniform numbers in [0, 1) from a xorshift generator seeded with `seed` (≠ 0).
    fn xorshift(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Every arc pair (i of A, j of B) as a lens hint.
    fn every_hint(a: &[WorldArc], b: &[WorldArc]) -> impl Iterator<Item = (usize, usize)> {
        let nb = b.len();
        (0..a.len()).flat_map(move |i| (0..nb).map(move |j| (i, j)))
    }

    /// The lens shortcut and the touching hint give the general path's bits (`==` on f64, so a
    /// −0.0 against +0.0 passes; the normals' zero signs are compared as bits) on random oval
    /// pairs from deep overlaps to near touching, symmetric poses included.
    #[test]
    fn lens_and_touching_hint_match_the_general_path_bit_for_bit() {
        let mut rnd = xorshift(0x9e37_79b9_7f4a_7c15);
        let sizes = [4e-3, 2e-3, 1e-3];
        let (mut lenses, mut contacts, mut must_reject) = (0, 0, 0);
        for k in 0..40_000 {
            let (ma, mb) = (sizes[k % 3], sizes[(k / 3) % 3]);
            // every 8th pose axis-aligned (vertical chords, zero components)
            let snap = |x: f64| {
                if k % 8 == 0 {
                    (x * 4.0).round() * std::f64::consts::FRAC_PI_2
                } else {
                    x
                }
            };
            let (ta, tb, dir) = (snap(rnd() * 6.3), snap(rnd() * 6.3), snap(rnd() * 6.3));
            let r = (0.25 + 0.75 * rnd()) * (ma + mb);
            let cb = Vec2::new(r * dir.cos(), r * dir.sin());
            let ((a, ra), (b, rb)) = (placed(ma, Vec2::ZERO, ta), placed(mb, cb, tb));
            let general = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, false, &mut None);
            let fast = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut None);
            let bits = |g: &Result<Option<ContactGeometry>, GeometryFailure>| {
                g.map(|o| o.map(|g| (g.normal.x.to_bits(), g.normal.y.to_bits())))
            };
            assert_eq!(general, fast, "pose {k}");
            assert_eq!(bits(&general), bits(&fast), "pose {k}: zero signs");
            let (plain, hinted) = (
                polyarc_polyarc_near_gap(&a, Vec2::ZERO, ra, &b, cb, rb, false).0,
                polyarc_polyarc_near_gap(&a, Vec2::ZERO, ra, &b, cb, rb, true).0,
            );
            assert_eq!(plain, hinted, "pose {k}: touching hint");
            assert_eq!(plain, general, "pose {k}: masks");
            let mut found = None;
            let _ = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut found);
            // every arc pair as the hint; count the hints whose two circles do make a lens
            // although it is not the overlap (more crossings elsewhere): for two ovals that
            // needs a junction inside the lens, and none of these poses has one (asserted
            // below; the hand-built tests further down make such lenses)
            let scale = largest_radius(&a, &b);
            for (i, j) in every_hint(&a, &b) {
                let hint = Some((i as u8, j as u8));
                let coherent =
                    polyarc_polyarc_near_hinted(&a, Vec2::ZERO, ra, &b, cb, rb, true, hint);
                assert_eq!(coherent.0, plain, "pose {k}: lens hint {hint:?}");
                assert_eq!(
                    bits(&coherent.0),
                    bits(&plain),
                    "pose {k}: zero signs, hint {hint:?}"
                );
                assert_eq!(
                    coherent.2, found,
                    "pose {k}: the lens's arcs, hint {hint:?}"
                );
                let mut cr = ArrayVec::new();
                arc_arc_crossings(&a[i], i, &b[j], j, &mut cr);
                if cr.len() == 2
                    && matches!(lens(&a, &b, &cr[0], &cr[1], scale), Some(Some(_)))
                    && found != hint
                {
                    must_reject += 1;
                }
            }
            if let Ok(Some(g)) = general {
                contacts += 1;
                lenses += (g.crossings == 2) as usize;
            }
        }
        assert!(
            contacts > 10_000 && lenses > contacts / 2 && must_reject == 0,
            "{contacts} contacts, {lenses} with two crossings, {must_reject} false lens hints"
        );
    }

    /// Temporal coherence at the overlaps of packed grains, away from the origin (world
    /// coordinates of a specimen) and at depths from 10⁻¹⁶ to 10⁻³ of the grain size: every
    /// arc pair as the hint gives the full path's result bit for bit and the same lens arcs;
    /// most lenses are certified (else the shortcut would buy nothing), and some only by the
    /// direction-cone test (the contacts near an arc junction).
    #[test]
    fn certified_lens_is_the_full_paths_lens_at_small_overlaps() {
        let mut rnd = xorshift(0x2545_f491_4f6c_dd1d);
        let sizes = [4e-3, 2e-3, 1e-3];
        let origin = Vec2::new(0.1037, 0.2113);
        let (mut lenses, mut certified, mut by_cone, mut typical, mut typical_certified) =
            (0, 0, 0, 0, 0);
        for k in 0..20_000 {
            let (ma, mb) = (sizes[k % 3], sizes[(k / 3) % 3]);
            let (ta, tb, dir) = (rnd() * 6.3, rnd() * 6.3, rnd() * 6.3);
            let u = Vec2::new(dir.cos(), dir.sin());
            let ((a, ra), (b0, _)) = (placed(ma, origin, ta), placed(mb, Vec2::ZERO, tb));
            // B touching A where A's outward normal is u, then pushed in by a small depth
            let at = |arcs: &[WorldArc], n: Vec2| {
                let w = arcs.iter().find(|w| w.contains(n)).unwrap();
                w.c + n * w.r
            };
            let exponent = -16.0 + 13.0 * rnd();
            let depth = ma.min(mb) * 10f64.powf(exponent);
            let cb = at(&a, u) - at(&b0, -u) - u * depth;
            let (b, rb) = placed(mb, cb, tb);
            let plain = polyarc_polyarc_near_gap(&a, origin, ra, &b, cb, rb, true).0;
            let mut found = None;
            let full = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut found);
            assert_eq!(full, plain, "pose {k}");
            if let Some((i, j)) = found {
                lenses += 1;
                typical += (exponent > -7.0) as usize;
                if let Some(g) = certified_lens(&a, &b, i as usize, j as usize) {
                    certified += 1;
                    typical_certified += (exponent > -7.0) as usize;
                    assert_eq!(Ok(Some(g)), full, "pose {k}: certified lens");
                    if certified_lens_with(&a, &b, i as usize, j as usize, false).is_none() {
                        by_cone += 1;
                    }
                }
            }
            for (i, j) in every_hint(&a, &b) {
                let hint = Some((i as u8, j as u8));
                let coherent = polyarc_polyarc_near_hinted(&a, origin, ra, &b, cb, rb, true, hint);
                assert_eq!(coherent.0, plain, "pose {k}: lens hint {hint:?}");
                assert_eq!(
                    coherent.2, found,
                    "pose {k}: the lens's arcs, hint {hint:?}"
                );
            }
        }
        assert!(
            lenses > 15_000 && typical_certified > typical * 9 / 10 && by_cone > 100,
            "{lenses} lenses ({typical} at depths over 10⁻⁷ of the size), {certified} certified \
             ({typical_certified} of those at depths over 10⁻⁷, {by_cone} by the cone test)"
        );
    }

    /// An arc by its circle and its range of outward normals (degrees, counter-clockwise).
    fn arc(c: Vec2, r: f64, from_deg: f64, to_deg: f64) -> WorldArc {
        let dir = |d: f64| Vec2::new(d.to_radians().cos(), d.to_radians().sin());
        let (s, e) = (dir(from_deg), dir(to_deg));
        let span = (to_deg - from_deg).to_radians();
        let (p, q) = (c + s * r, c + e * r);
        WorldArc {
            c,
            r,
            ir: 1.0 / r,
            s,
            e,
            span,
            bc: (p + q) * 0.5,
            br: 0.5 * (q - p).norm() * (1.0 + 1e-9),
        }
    }

    /// A lens whose A piece is crossed by a third arc (a small cap of B poking through it):
    /// the hinted pair still makes a lens, but it is not the overlap, and the certificate
    /// must turn it down (without the certificate the shortcut would return the lens). The arc
    /// sets are artificial (not closed outlines): a unit test of the certificate.
    #[test]
    fn a_lens_crossed_by_another_arc_is_not_certified() {
        let a = [arc(Vec2::new(0.0, -1.0), 1.0, 60.0, 120.0)];
        let b = [
            arc(Vec2::new(0.0, 0.999), 1.0, 240.0, 300.0),
            arc(Vec2::new(0.0, 0.0), 5e-4, 180.0, 360.0),
        ];
        let mut cr = ArrayVec::new();
        arc_arc_crossings(&a[0], 0, &b[0], 0, &mut cr);
        assert_eq!(cr.len(), 2);
        let scale = largest_radius(&a, &b);
        assert!(matches!(lens(&a, &b, &cr[0], &cr[1], scale), Some(Some(_))));
        assert!(certified_lens(&a, &b, 0, 0).is_none());
        let full = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut None);
        assert_ne!(full, Ok(lens(&a, &b, &cr[0], &cr[1], scale).unwrap()));
        let (ca, cb) = (Vec2::new(0.0, -0.5), Vec2::new(0.0, 0.5));
        let plain = polyarc_polyarc_near_gap(&a, ca, 0.6, &b, cb, 0.6, true).0;
        let hinted = polyarc_polyarc_near_hinted(&a, ca, 0.6, &b, cb, 0.6, true, Some((0, 0)));
        assert_eq!(hinted.0, plain);
    }

    /// The direction-cone half of the certificate (the arc sets artificial, as above): a third
    /// arc of B on a circle through the lens, its centre far from it (so the cone test runs),
    /// is turned down when its directions reach into the cone — wholly inside it (only the
    /// test of the arc's ends catches that) or across it — and passes when they stay clear of
    /// it, where the certified lens is the full path's result. And a lens whose chord is under
    /// 10⁻⁴ of the largest radius is never certified.
    #[test]
    fn the_cone_test_turns_down_arcs_that_reach_the_lens_and_tiny_chords() {
        let a = [arc(Vec2::new(0.0, -1.0), 1.0, 60.0, 120.0)];
        let j = arc(Vec2::new(0.0, 0.999), 1.0, 240.0, 300.0);
        // circle k passes through the origin, on A's piece; its centre is 0.5 away (ρ ≈ 0.032)
        let k = |from: f64, to: f64| arc(Vec2::new(0.5, 0.0), 0.5, from, to);
        for (from, to) in [(179.0, 181.0), (170.0, 190.0)] {
            let b = [j, k(from, to)];
            assert!(certified_lens(&a, &b, 0, 0).is_none(), "arc {from}..{to}");
            let full = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut None);
            let mut cr = ArrayVec::new();
            arc_arc_crossings(&a[0], 0, &b[0], 0, &mut cr);
            let alone = lens(&a, &b, &cr[0], &cr[1], largest_radius(&a, &b)).unwrap();
            assert!(
                alone.is_some() && full != Ok(alone),
                "arc {from}..{to} crosses A's piece"
            );
        }
        // arcs clear of the axis (≈ 180°) whose end lies within ψ ≈ 3.6° of it: only the test
        // of the ends against the cone (u·d ≥ |d| cos ψ) turns them down; 5° away certifies
        for (from, to) in [(150.0, 177.5), (182.5, 210.0)] {
            let b = [j, k(from, to)];
            assert!(certified_lens(&a, &b, 0, 0).is_none(), "arc {from}..{to}");
        }
        for (from, to) in [(150.0, 175.0), (185.0, 210.0)] {
            let b = [j, k(from, to)];
            let certified = certified_lens(&a, &b, 0, 0);
            assert!(certified.is_some(), "arc {from}..{to} clear of the cone");
            let full = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut None);
            assert_eq!(Ok(certified), full, "arc {from}..{to}");
        }
        let b = [j, k(200.0, 260.0)];
        let certified = certified_lens(&a, &b, 0, 0);
        assert!(certified.is_some(), "an arc clear of the cone");
        assert!(
            certified_lens_with(&a, &b, 0, 0, false).is_none(),
            "needs the cone test"
        );
        let full = overlap_with(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut None);
        assert_eq!(Ok(certified), full);
        // a lens of half-chord 10⁻⁶ r: a lens, but too thin to certify
        let thin = [arc(Vec2::new(0.0, 1.0 - 1e-12), 1.0, 240.0, 300.0)];
        let mut cr = ArrayVec::new();
        arc_arc_crossings(&a[0], 0, &thin[0], 0, &mut cr);
        assert_eq!(cr.len(), 2);
        assert!(matches!(
            lens(&a, &thin, &cr[0], &cr[1], 1.0),
            Some(Some(_))
        ));
        assert!(certified_lens(&a, &thin, 0, 0).is_none());
    }
}
