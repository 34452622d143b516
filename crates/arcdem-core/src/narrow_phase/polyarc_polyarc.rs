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

/// Where a touching pair's next step looks first (temporal coherence): the arc pair of a
/// two-crossing lens ([`certified_lens`]), or the arc pairs (A arc, B arc) of the two crossings
/// of an overlap that spans one arc junction of A, of B, or one of each
/// ([`certified_junction`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum ArcHint {
    /// No hint: the full path.
    #[default]
    None,
    /// A lens on arc i of A and arc j of B.
    Lens(u8, u8),
    /// The two crossings' arc pairs (A arc, B arc), in their order along A (the full path's
    /// sort).
    Junction([(u8, u8); 2]),
}

impl ArcHint {
    /// The lens arcs, if the hint is a lens.
    #[inline]
    pub fn lens(self) -> LensArcs {
        match self {
            ArcHint::Lens(i, j) => Some((i, j)),
            _ => None,
        }
    }
}

impl From<LensArcs> for ArcHint {
    fn from(l: LensArcs) -> Self {
        l.map_or(ArcHint::None, |(i, j)| ArcHint::Lens(i, j))
    }
}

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
    let (result, gap, hint) =
        polyarc_polyarc_near_hints(a, ca, ra, b, cb, rb, touching, lens_arcs.into());
    (result, gap, hint.lens())
}

/// [`polyarc_polyarc_near_hinted`] with the junction hints as well: a hint
/// [`ArcHint::Junction`] (the two crossings' arc pairs at the last step) is tried by
/// [`certified_junction`], which returns the full path's result when it proves that no other
/// arc pair can cross. Returns the hint for the next step (a lens or a junction contact's
/// arcs); as with the lens hint, any value gives the same result.
#[allow(clippy::too_many_arguments)]
pub fn polyarc_polyarc_near_hints(
    a: &[WorldArc],
    ca: Vec2,
    ra: f64,
    b: &[WorldArc],
    cb: Vec2,
    rb: f64,
    touching: bool,
    hint: ArcHint,
) -> (
    Result<Option<ContactGeometry>, GeometryFailure>,
    f64,
    ArcHint,
) {
    if touching {
        match hint {
            ArcHint::Lens(i, j) => {
                if let Some(g) = certified_lens(a, b, i as usize, j as usize) {
                    return (Ok(Some(g)), 0.0, hint);
                }
            }
            ArcHint::Junction(h) => {
                // a contact only: a zero-area or failed result takes the full path (for its
                // gap bound and hint)
                let mut found = ArcHint::None;
                if let Some(Ok(Some(g))) = certified_junction(a, b, h, &mut found) {
                    return (Ok(Some(g)), 0.0, found);
                }
            }
            ArcHint::None => {}
        }
    }
    let mut found = ArcHint::None;
    let d = cb - ca;
    let n = d.norm();
    if n == 0.0 || a.len() > 64 || b.len() > 64 {
        let result = overlap_hinted(a, b, ALL_ARCS, ALL_ARCS, true, &mut found);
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
            return (Ok(None), lo_b - hi_a, ArcHint::None);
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
        return (Ok(None), separation_by_arcs(a, b, u), ArcHint::None);
    }
    match overlap_hinted(a, b, mask_a, mask_b, true, &mut found) {
        Ok(None) => (Ok(None), separation_by_arcs(a, b, u), ArcHint::None),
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

/// The hint of a two-crossing overlap that is not a lens on one arc pair: the crossings' arc
/// pairs when they are on one arc or two adjacent arcs of each body ([`certified_junction`]
/// takes nothing else), else none.
fn junction_hint(c0: &Crossing, c1: &Crossing, na: usize, nb: usize) -> ArcHint {
    let arcs = |c: &Crossing| Some((u8::try_from(c.a.arc).ok()?, u8::try_from(c.b.arc).ok()?));
    let adjacent =
        same_or_adjacent(c0.a.arc, c1.a.arc, na) && same_or_adjacent(c0.b.arc, c1.b.arc, nb);
    match (arcs(c0), arcs(c1)) {
        (Some(p), Some(q)) if p != q && adjacent => ArcHint::Junction([p, q]),
        _ => ArcHint::None,
    }
}

/// Whether arcs `x` and `y` of a body of `n` arcs are one arc or neighbours along its outline.
#[inline]
fn same_or_adjacent(x: usize, y: usize, n: usize) -> bool {
    x == y || (x + 1) % n == y || (y + 1) % n == x
}

/// Whether arc `w` misses the disc D (centre `m`, radius `rho`): its circle does, or (with
/// `cone`) its range of directions misses the cone of directions from its centre to D
/// (docs/theory.md §1.4, "Temporal coherence"; the test of [`certified_lens`]).
#[inline(always)]
fn misses_disc(w: &WorldArc, m: Vec2, rho: f64, cone: bool) -> bool {
    let pi = std::f64::consts::PI;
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
}

/// The overlap of a contact that spans one arc junction of A, or of B, or one of each, when
/// it is provably all of A ∩ B (docs/theory.md §1.4, "Junction contacts"): the full path's
/// result, bit for bit, without the masks and the loop over every arc pair. `h` holds the arc
/// pairs of the two crossings at the last step. The involved arcs (one or two adjacent arcs of
/// each body, each of span < π) are crossed pair by pair in the full path's order, and there
/// must be exactly two crossings, E entering B and X leaving it; A's outline from E forward
/// to X must stay on E's arc or pass one junction into the next arc, and B's from X forward
/// to E likewise; each of these two chains must turn by less than a right angle (its end
/// normals u₀, u₁ with u₀ × u₁ ≥ 0 and u₀ · u₁ > 10⁻⁹), so that every point P of it sees the
/// chord EX at an angle ∠EPX ≥ π − (the turn) ≥ π/2, i.e. lies in the disc D on EX as
/// diameter; the chord must be at least 10⁻⁴ of the largest radius; and every arc that is not
/// involved must miss D (inflated as in [`certified_lens`]). Then the only points of ∂B on
/// A's chain are E and X (no other arc of B reaches D, and the involved pairs cross only
/// there), so A's chain lies in B, and likewise B's chain in A; the closed curve of the two
/// chains lies on ∂(A ∩ B), a single closed curve (A ∩ B is convex), and so is all of it:
/// every crossing of the full path lies on it, inside D, where no other arc reaches. The full
/// path therefore finds exactly these crossings (the same [`arc_arc_crossings`] calls, in the
/// same order) and hands them to the same [`crossings_overlap`]. `None` when a condition
/// fails (the caller then runs the full path); `found` is set to the next step's hint.
fn certified_junction(
    a: &[WorldArc],
    b: &[WorldArc],
    h: [(u8, u8); 2],
    found: &mut ArcHint,
) -> Option<Result<Option<ContactGeometry>, GeometryFailure>> {
    let pi = std::f64::consts::PI;
    let (na, nb) = (a.len(), b.len());
    let [(i0, j0), (i1, j1)] = h.map(|(i, j)| (i as usize, j as usize));
    if i0.max(i1) >= na || j0.max(j1) >= nb || (i0 == i1 && j0 == j1) {
        return None;
    }
    // the involved arcs of each body, ascending: one, or two adjacent ones
    let involved = |x: usize, y: usize, n: usize| -> Option<ArrayVec<usize, 2>> {
        if !same_or_adjacent(x, y, n) {
            return None;
        }
        let mut v = ArrayVec::new();
        v.push(x.min(y));
        if x != y {
            v.push(x.max(y));
        }
        Some(v)
    };
    let (ia, jb) = (involved(i0, i1, na)?, involved(j0, j1, nb)?);
    if ia.iter().any(|&i| !(a[i].span < pi)) || jb.iter().any(|&j| !(b[j].span < pi)) {
        return None;
    }
    let mut cr: ArrayVec<Crossing, MAX_CROSS> = ArrayVec::new();
    for &i in &ia {
        for &j in &jb {
            // the full path's bounding-circle test, then the same call
            let rb = a[i].br + b[j].br;
            if (a[i].bc - b[j].bc).norm2() > rb * rb {
                continue;
            }
            arc_arc_crossings(&a[i], i, &b[j], j, &mut cr);
        }
    }
    if cr.len() != 2 || cr[0].entering == cr[1].entering {
        return None;
    }
    let (e, x) = if cr[0].entering {
        (&cr[0], &cr[1])
    } else {
        (&cr[1], &cr[0])
    };
    // A from E forward to X, B from X forward to E: on one arc, or across one junction
    let onward = |from: usize, to: usize, n: usize| from == to || (from + 1) % n == to;
    if !onward(e.a.arc, x.a.arc, na) || !onward(x.b.arc, e.b.arc, nb) {
        return None;
    }
    let quarter = |u0: Vec2, u1: Vec2| (u0.cross(u1) >= 0.0) & (u0.dot(u1) > 1e-9);
    if !quarter(e.a.u, x.a.u) || !quarter(x.b.u, e.b.u) {
        return None;
    }
    let scale = largest_radius(a, b);
    let chord = (x.a.p - e.a.p).norm();
    if !(chord >= 1e-4 * scale) {
        return None;
    }
    let m = (e.a.p + x.a.p) * 0.5;
    let rho = 0.5 * chord * (1.0 + 1e-6) + 1e-8 * scale;
    let others_a = a
        .iter()
        .enumerate()
        .all(|(k, w)| ia.contains(&k) || misses_disc(w, m, rho, true));
    let others_b = b
        .iter()
        .enumerate()
        .all(|(k, w)| jb.contains(&k) || misses_disc(w, m, rho, true));
    if !(others_a && others_b) {
        return None;
    }
    if cr[0].a.arc == cr[1].a.arc && cr[0].b.arc == cr[1].b.arc {
        // a lens after all: the full path's lens shortcut
        return Some(crossings_overlap(a, b, &mut cr, true, found));
    }
    Some(junction_overlap(a, b, cr[0], cr[1], scale, found))
}

/// [`crossings_overlap`] for the two crossings `c0`, `c1` (in the order found) of a certified
/// junction contact, one entering B and one leaving it, not on one arc pair: the general
/// path's operations on two crossings, without its sorts. With two crossings, one entering,
/// the general path walks from the entering one E whatever their order along A, and the
/// next crossing after the exit X along B is E; the positions along the arcs are read only
/// by a walk that stays on one arc (and by the order along A, which decides the hint's
/// order), so only those are computed.
fn junction_overlap(
    a: &[WorldArc],
    b: &[WorldArc],
    mut c0: Crossing,
    mut c1: Crossing,
    scale: f64,
    hint: &mut ArcHint,
) -> Result<Option<ContactGeometry>, GeometryFailure> {
    if c0.a.arc == c1.a.arc {
        c0.a.t = a[c0.a.arc].param(c0.a.u);
        c1.a.t = a[c1.a.arc].param(c1.a.u);
    }
    if c0.b.arc == c1.b.arc {
        c0.b.t = b[c0.b.arc].param(c0.b.u);
        c1.b.t = b[c1.b.arc].param(c1.b.u);
    }
    let (e, x) = if c0.entering { (&c0, &c1) } else { (&c1, &c0) };
    // from zero, as the general path sums it
    let ln = Vec2::ZERO + (x.a.p - e.a.p).rperp();
    let chord = ln.norm();
    if chord <= 1e-14 * scale {
        return Ok(None); // a grazing contact
    }
    let normal = ln / chord;
    let p1 = e.a.p;
    let mut region = Region::new(p1, normal);
    region.walk(a, e.a, x.a, true);
    region.walk(b, x.b, e.b, false);
    if region.overflow {
        return Err(GeometryFailure::RegionOverflow);
    }
    let result = closed(&region, chord, normal, p1, x.a.p, 2);
    if result.is_some() {
        // the general path's (stable) sort along A, then its hint
        let key = |c: &Crossing| (c.a.arc, c.a.t);
        let swap = key(&c1).partial_cmp(&key(&c0)) == Some(std::cmp::Ordering::Less);
        *hint = if swap {
            junction_hint(&c1, &c0, a.len(), b.len())
        } else {
            junction_hint(&c0, &c1, a.len(), b.len())
        };
    }
    Ok(result)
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
    let misses = |w: &WorldArc| misses_disc(w, m, rho, cone);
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
    let mut hint = ArcHint::None;
    let result = overlap_hinted(a, b, mask_a, mask_b, use_lens, &mut hint);
    if let Some(l) = hint.lens() {
        *lens_arcs = Some(l);
    }
    result
}

/// [`overlap_with`], setting `hint` to the lens arcs when the result is a lens, or to the
/// crossings' arc pairs when it is a junction contact ([`ArcHint::Junction`]).
fn overlap_hinted(
    a: &[WorldArc],
    b: &[WorldArc],
    mask_a: u64,
    mask_b: u64,
    use_lens: bool,
    hint: &mut ArcHint,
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
    crossings_overlap(a, b, &mut cr, use_lens, hint)
}

/// The overlap of A and B from all the crossings of their outlines (`cr`, in the order the
/// arc pairs were visited: A's arcs ascending, then B's), setting `hint` as
/// [`overlap_hinted`] does.
fn crossings_overlap(
    a: &[WorldArc],
    b: &[WorldArc],
    cr: &mut ArrayVec<Crossing, MAX_CROSS>,
    use_lens: bool,
    hint: &mut ArcHint,
) -> Result<Option<ContactGeometry>, GeometryFailure> {
    use GeometryFailure::*;
    let n = cr.len();
    if n < 2 {
        return Ok(None);
    }
    let scale = largest_radius(a, b);
    if n == 2 && use_lens {
        if let Some(lens) = lens(a, b, &cr[0], &cr[1], scale) {
            if lens.is_some() {
                *hint = u8::try_from(cr[0].a.arc)
                    .ok()
                    .zip(u8::try_from(cr[0].b.arc).ok())
                    .into();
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
    let result = closed(&region, chord, normal, p1, at(1).a.p, m as u8);
    if m == 2 && result.is_some() {
        *hint = junction_hint(&cr[0], &cr[1], a.len(), b.len());
    }
    Ok(result)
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
pub(super) mod tests {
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
    pub(crate) fn xorshift(mut seed: u64) -> impl FnMut() -> f64 {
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

    /// The bits of every field of a result (so that −0.0 and +0.0 differ).
    fn result_bits(
        r: &Result<Option<ContactGeometry>, GeometryFailure>,
    ) -> Result<Option<([u64; 11], u8)>, GeometryFailure> {
        r.map(|o| {
            o.map(|g| {
                let v = [
                    g.area, g.chord, g.normal.x, g.normal.y, g.point.x, g.point.y, g.depth, g.p1.x,
                    g.p1.y, g.p2.x, g.p2.y,
                ];
                (v.map(f64::to_bits), g.crossings)
            })
        })
    }

    /// Junction contacts (two crossings on one arc or two adjacent arcs of each body, not one
    /// arc pair) at the overlaps of packed grains away from the origin, at depths from 10⁻¹⁶
    /// to 10⁻³ of the grain size: the full path gives them a junction hint, and whenever
    /// [`certified_junction`] certifies one its result is the full path's bit for bit, with
    /// the same hint for the next step; nearly all of those deeper than 10⁻⁷ of the size are
    /// certified. Any hint — the right one, a junction hint of random arcs, out-of-range arcs
    /// — gives `polyarc_polyarc_near_hints` the full path's result, next hint and gap bound
    /// bit for bit.
    #[test]
    fn junction_contacts_are_the_full_paths_bit_for_bit() {
        let mut rnd = xorshift(0x5851_f42d_4c95_7f2d);
        let sizes = [4e-3, 2e-3, 1e-3];
        let origin = Vec2::new(0.0731, 0.1917);
        let (mut junctions, mut certified, mut typical, mut typical_certified) = (0, 0, 0, 0);
        let (mut both_sides, mut b_only) = (0, 0);
        for k in 0..20_000 {
            let (ma, mb) = (sizes[k % 3], sizes[(k / 3) % 3]);
            let (ta, mut tb) = (rnd() * 6.3, rnd() * 6.3);
            let (a, ra) = placed(ma, origin, ta);
            let exponent = -16.0 + 13.0 * rnd();
            let depth = ma.min(mb) * 10f64.powf(exponent);
            // the contact normal near a junction of A (every other pose: within about the
            // overlap's angular width, ~√(depth / size)) or anywhere, and B turned so that a
            // junction of its own faces A (one pose in three)
            let width = 4.0 * 10f64.powf(exponent / 2.0);
            let jitter = |x: f64| width * (x - 0.5);
            let dir = if k % 2 == 0 {
                let e = a[(rnd() * 4.0) as usize % 4].e;
                e.y.atan2(e.x) + jitter(rnd())
            } else {
                rnd() * 6.3
            };
            let u = Vec2::new(dir.cos(), dir.sin());
            if k % 3 == 0 {
                let (b0, _) = placed(mb, Vec2::ZERO, tb);
                let e = b0[(rnd() * 4.0) as usize % 4].e;
                tb += (-u.y).atan2(-u.x) - e.y.atan2(e.x) + jitter(rnd());
            }
            let (b0, _) = placed(mb, Vec2::ZERO, tb);
            let at = |arcs: &[WorldArc], n: Vec2| {
                let w = arcs.iter().find(|w| w.contains(n)).unwrap();
                w.c + n * w.r
            };
            let cb = at(&a, u) - at(&b0, -u) - u * depth;
            let (b, rb) = placed(mb, cb, tb);
            let mut hint = ArcHint::None;
            let full = overlap_hinted(&a, &b, ALL_ARCS, ALL_ARCS, true, &mut hint);
            let (plain, plain_gap) = polyarc_polyarc_near_gap(&a, origin, ra, &b, cb, rb, true);
            assert_eq!(result_bits(&full), result_bits(&plain), "pose {k}");
            if let ArcHint::Junction(h) = hint {
                junctions += 1;
                both_sides += (h[0].0 != h[1].0 && h[0].1 != h[1].1) as usize;
                b_only += (h[0].0 == h[1].0) as usize;
                typical += (exponent > -7.0) as usize;
                let mut next = ArcHint::None;
                if let Some(r) = certified_junction(&a, &b, h, &mut next) {
                    certified += 1;
                    typical_certified += (exponent > -7.0) as usize;
                    assert_eq!(result_bits(&r), result_bits(&full), "pose {k}: certified");
                    assert_eq!(next, hint, "pose {k}: the next hint");
                }
            }
            // the right hint, random junction hints (some out of range), a lens hint
            let mut r = || (rnd() * 5.0) as u8;
            let hints = [
                hint,
                ArcHint::Junction([(r(), r()), (r(), r())]),
                ArcHint::Junction([(r(), r()), (r(), r())]),
                ArcHint::Lens(r(), r()),
            ];
            for h in hints {
                let (got, gap, next) =
                    polyarc_polyarc_near_hints(&a, origin, ra, &b, cb, rb, true, h);
                assert_eq!(
                    gap.to_bits(),
                    plain_gap.to_bits(),
                    "pose {k}: gap, hint {h:?}"
                );
                assert_eq!(
                    result_bits(&got),
                    result_bits(&plain),
                    "pose {k}: hint {h:?}"
                );
                assert_eq!(next, hint, "pose {k}: next hint, given {h:?}");
            }
        }
        assert!(
            junctions > 5_000
                && both_sides > 500
                && b_only > 1_000
                && typical > 2_000
                && typical_certified * 10 > typical * 9,
            "{junctions} junction contacts ({both_sides} across a junction of each body, \
             {b_only} of B only, {typical} at depths over 10⁻⁷ of the size), {certified} \
             certified ({typical_certified} of those at depths over 10⁻⁷)"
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

    /// A junction contact on hand-built arcs (not closed outlines): A's two tangent arcs meet
    /// at the origin (normal +y), B's arc dips across the junction. Certified, it is the full
    /// path's result; with a small cap of B poking through A's chain at the junction it is
    /// turned down (the cap reaches the disc on the chord), and the hint still gives the full
    /// path's (different) result; a deep contact whose chain on A turns by more than a right
    /// angle is turned down too.
    #[test]
    fn junction_contacts_with_another_arc_inside_or_a_wide_turn_are_not_certified() {
        let a = [
            arc(Vec2::new(0.0, -1.0), 1.0, 60.0, 90.0),
            arc(Vec2::new(0.0, -0.5), 0.5, 90.0, 120.0),
        ];
        let dip = arc(Vec2::new(0.0, 0.999), 1.0, 240.0, 300.0);
        let cap = arc(Vec2::new(0.0, 0.0), 5e-4, 180.0, 360.0);
        let hint_of = |a: &[WorldArc], b: &[WorldArc]| {
            let mut hint = ArcHint::None;
            let full = overlap_hinted(a, b, ALL_ARCS, ALL_ARCS, true, &mut hint);
            (full, hint)
        };
        let b = [dip];
        let (full, hint) = hint_of(&a, &b);
        let ArcHint::Junction(h) = hint else {
            panic!("not a junction contact: {hint:?}, {full:?}")
        };
        let mut next = ArcHint::None;
        let certified = certified_junction(&a, &b, h, &mut next).expect("certified");
        assert_eq!(result_bits(&certified), result_bits(&full));
        assert!(matches!(full, Ok(Some(_))));
        // the cap: more crossings, another overlap; the same hint is turned down
        let b = [dip, cap];
        let (full_cap, _) = hint_of(&a, &b);
        assert_ne!(result_bits(&full_cap), result_bits(&full));
        assert!(certified_junction(&a, &b, h, &mut next).is_none());
        let (ca, cb) = (Vec2::new(0.0, -0.5), Vec2::new(0.0, 0.5));
        let plain = polyarc_polyarc_near_gap(&a, ca, 0.6, &b, cb, 0.6, true).0;
        let hinted = polyarc_polyarc_near_hints(&a, ca, 0.6, &b, cb, 0.6, true, hint);
        assert_eq!(result_bits(&hinted.0), result_bits(&plain));
        // a chain on A from about 49° to 166° (B dips to y = −0.5): a turn of 117°
        let a = [
            arc(Vec2::new(0.0, -1.0), 1.0, 0.0, 90.0),
            arc(Vec2::new(0.0, -0.5), 0.5, 90.0, 180.0),
        ];
        let b = [arc(Vec2::new(0.0, 0.5), 1.0, 200.0, 340.0)];
        let (full, hint) = hint_of(&a, &b);
        let ArcHint::Junction(h) = hint else {
            panic!("not a junction contact: {hint:?}, {full:?}")
        };
        assert!(certified_junction(&a, &b, h, &mut next).is_none());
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
