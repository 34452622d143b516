//! Contact geometry: exactness against polygon clipping (also across arc junctions), symmetry
//! under swapping the bodies, invariance under rigid motion, and small-overlap asymptotics.
mod common;
use arcdem_core::math::Vec2;
use arcdem_core::narrow_phase::{disc_disc, polyarc_polyarc, polyarc_polyarc_near, polyarc_wall};
use arcdem_core::shape::Polyarc;
use common::*;
use proptest::prelude::*;

/// Where B's centroid goes, in direction angle `dir` from A's centroid at the origin, for the
/// support lines of A (at angle `ta`) and B (at `tb`) normal to that direction to overlap by
/// `depth` (negative: a gap).
fn offset_for_depth(a: &Polyarc, ta: f64, b: &Polyarc, tb: f64, dir: f64, depth: f64) -> Vec2 {
    let gap = a.support(dir - ta) + b.support(dir + std::f64::consts::PI - tb);
    Vec2::from_angle(dir) * (gap - depth)
}

/// Overlap by polygon clipping: (area, centroid).
fn clipped(sa: &Polyarc, xa: Vec2, ta: f64, sb: &Polyarc, xb: Vec2, tb: f64) -> (f64, Vec2) {
    let pa = world_polygon(sa, xa, ta, 6000);
    let pb = world_polygon(sb, xb, tb, 6000);
    let c = clip_convex(&pa, &pb);
    if c.len() < 3 {
        return (0.0, Vec2::ZERO);
    }
    polygon_area_centroid(&c)
}

#[test]
fn overlap_matches_polygon_clipping_including_arc_junctions() {
    let a = oval(2e-3);
    let b = oval(1e-3);
    let mut junction_cases = 0;
    // end-to-side, side-to-side, tip-to-tip and corner configurations; deep enough that the
    // overlap spans junctions in many of them
    for k in 0..40 {
        let ta = 0.37 * k as f64;
        let tb = -0.91 * k as f64 + 0.2;
        let depth = 0.02e-3 + 0.06e-3 * (k % 6) as f64;
        let xb = offset_for_depth(&a, ta, &b, tb, 0.23 * k as f64, depth);
        let (ca, cc) = clipped(&a, Vec2::ZERO, ta, &b, xb, tb);
        let g = polyarc_polyarc(&world_arcs(&a, Vec2::ZERO, ta), &world_arcs(&b, xb, tb));
        let Some(g) = g else {
            assert!(
                ca < 1e-12 * 1e-6,
                "case {k}: clipping finds area {ca} but no contact was found"
            );
            continue;
        };
        assert!(
            ((g.area - ca) / ca).abs() < 2e-4,
            "case {k}: area {} vs clip {ca}",
            g.area
        );
        assert!(
            (g.point - cc).norm() < 1e-3 * depth.max(1e-5),
            "case {k}: centroid off by {}",
            (g.point - cc).norm()
        );
        assert!((g.p2 - g.p1).norm() > 0.0 && (g.chord - (g.p2 - g.p1).norm()).abs() < 1e-12);
        assert!(g.normal.dot(xb) > 0.0, "normal must point from A to B");
        // count overlaps that reach over a junction: an arc end point of A lies inside B
        let arcs_a = world_arcs(&a, Vec2::ZERO, ta);
        let pb = world_polygon(&b, xb, tb, 4000);
        if arcs_a.iter().any(|w| point_in_convex(w.start_point(), &pb)) {
            junction_cases += 1;
        }
    }
    assert!(
        junction_cases >= 3,
        "only {junction_cases} cases crossed a junction"
    );
}

fn point_in_convex(p: Vec2, poly: &[Vec2]) -> bool {
    (0..poly.len()).all(|i| (poly[(i + 1) % poly.len()] - poly[i]).cross(p - poly[i]) >= 0.0)
}

#[test]
fn deep_junction_overlap_tip_into_side() {
    // the tip of A pushed deep into B's flat side: A's whole end arc and both junctions inside
    let a = oval(2e-3);
    let b = oval(4e-3);
    let xa = Vec2::new(0.0, 2e-3 + 2e-3 - 0.9e-3); // A (a = 2 mm) upright above B (b = 2 mm), tip 0.9 mm deep
    let ta = std::f64::consts::FRAC_PI_2;
    let g = polyarc_polyarc(&world_arcs(&a, xa, ta), &world_arcs(&b, Vec2::ZERO, 0.0)).unwrap();
    let (ca, cc) = clipped(&a, xa, ta, &b, Vec2::ZERO, 0.0);
    assert!(((g.area - ca) / ca).abs() < 1e-5, "{} vs {ca}", g.area);
    assert!((g.point - cc).norm() < 1e-8);
    assert!(
        (g.normal - Vec2::new(0.0, -1.0)).norm() < 1e-9,
        "normal {:?}",
        g.normal
    );
    assert!((g.depth - 0.9e-3).abs() < 1e-9, "depth {}", g.depth);
}

#[test]
fn small_overlap_asymptotics_for_circles() {
    let (ra, rb) = (1.3e-3, 0.7e-3);
    let da = Polyarc::disc(ra).unwrap();
    let db = Polyarc::disc(rb).unwrap();
    for &delta in &[1e-5 * rb, 1e-4 * rb, 1e-3 * rb] {
        let xb = Vec2::new(ra + rb - delta, 0.0);
        let g = polyarc_polyarc(
            &world_arcs(&da, Vec2::ZERO, 0.3),
            &world_arcs(&db, xb, -1.0),
        )
        .unwrap();
        let ratio = g.equivalent_depth() / (2.0 * delta / 3.0);
        assert!(
            (ratio - 1.0).abs() < 1e-3,
            "A/ℓ = {ratio} × 2δ/3 at δ = {delta}"
        );
        assert!((g.depth - delta).abs() < 1e-9 * delta.max(1e-12) + 1e-18);
        let rstar = ra * rb / (ra + rb);
        let a_asym = 4.0 / 3.0 * (2.0 * rstar).sqrt() * delta.powf(1.5);
        assert!((g.area / a_asym - 1.0).abs() < 2e-3);
        // the disc fast path gives the same lens
        let f = disc_disc(Vec2::ZERO, ra, xb, rb, true).unwrap();
        assert!((f.area / g.area - 1.0).abs() < 1e-9 && (f.point - g.point).norm() < 1e-12);
        assert!((f.chord / g.chord - 1.0).abs() < 1e-9);
    }
}

#[test]
fn wall_overlap_matches_clipping_across_junctions() {
    let s = oval(4e-3);
    let w0 = Vec2::new(0.0, 0.0);
    let nw = Vec2::new(0.0, 1.0);
    for k in 0..24 {
        let th = 0.29 * k as f64;
        let pen = 0.02e-3 + 0.05e-3 * (k % 5) as f64;
        let h = s.support(-std::f64::consts::FRAC_PI_2 - th);
        let x = Vec2::new(0.3e-3, h - pen);
        let g = polyarc_wall(&world_arcs(&s, x, th), w0, nw).unwrap();
        let big = vec![
            Vec2::new(-1.0, -1.0),
            Vec2::new(1.0, -1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(-1.0, 0.0),
        ];
        let c = clip_convex(&world_polygon(&s, x, th, 20_000), &big);
        let (ca, cc) = polygon_area_centroid(&c);
        assert!(
            ((g.area - ca) / ca).abs() < 2e-4,
            "case {k}: {} vs {ca}",
            g.area
        );
        assert!((g.point - cc).norm() < 1e-3 * pen);
        assert!((g.depth - pen).abs() < 1e-12, "depth {} vs {pen}", g.depth);
        assert_eq!(g.normal, -nw);
    }
}

fn arb_pose() -> impl Strategy<Value = (f64, f64, f64, f64, f64, f64)> {
    (
        0.0..6.3f64,
        0.0..6.3f64,
        0.0..6.3f64,
        0.01f64..0.6,
        -3.0..3.0f64,
        -3.0..3.0f64,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn swapping_bodies_reverses_normal_only((ta, tb, dir, depth_frac, _x, _y) in arb_pose()) {
        let a = oval(2e-3);
        let b = oval(1e-3);
        let xb = offset_for_depth(&a, ta, &b, tb, dir, depth_frac * 0.5e-3);
        let g1 = polyarc_polyarc(&world_arcs(&a, Vec2::ZERO, ta), &world_arcs(&b, xb, tb));
        let g2 = polyarc_polyarc(&world_arcs(&b, xb, tb), &world_arcs(&a, Vec2::ZERO, ta));
        prop_assert_eq!(g1.is_some(), g2.is_some());
        if let (Some(g1), Some(g2)) = (g1, g2) {
            prop_assert!((g1.area - g2.area).abs() <= 1e-9 * g1.area);
            prop_assert!((g1.normal + g2.normal).norm() < 1e-9);
            prop_assert!((g1.point - g2.point).norm() < 1e-12);
            prop_assert!((g1.chord - g2.chord).abs() < 1e-9 * g1.chord);
            prop_assert!((g1.depth - g2.depth).abs() < 1e-9 * g1.depth.max(1e-9));
        }
    }

    #[test]
    fn invariant_under_rigid_motion((ta, tb, dir, depth_frac, x, y) in arb_pose(), rot in 0.0..6.3f64) {
        let a = oval(4e-3);
        let b = oval(2e-3);
        let xb = offset_for_depth(&a, ta, &b, tb, dir, depth_frac * 0.5e-3);
        let g = polyarc_polyarc(&world_arcs(&a, Vec2::ZERO, ta), &world_arcs(&b, xb, tb));
        let shift = Vec2::new(x, y) * 0.05;
        let xa2 = shift;
        let xb2 = xb.rotate(rot) + shift;
        let h = polyarc_polyarc(&world_arcs(&a, xa2, ta + rot), &world_arcs(&b, xb2, tb + rot));
        prop_assert_eq!(g.is_some(), h.is_some());
        if let (Some(g), Some(h)) = (g, h) {
            prop_assert!((g.area - h.area).abs() <= 1e-7 * g.area);
            prop_assert!((g.normal.rotate(rot) - h.normal).norm() < 1e-7);
            prop_assert!((g.point.rotate(rot) + shift - h.point).norm() < 1e-9);
            prop_assert!((g.depth - h.depth).abs() <= 1e-7 * g.depth.max(1e-9));
        }
    }

    /// The cheap rejection (separating axis along the centres, arcs out of reach skipped) never
    /// changes the answer: the same geometry bit for bit, in contact or apart.
    #[test]
    fn prefiltered_overlap_is_the_same((ta, tb, dir, depth_frac, _x, _y) in arb_pose(), gap_frac in -1.0..1.0f64) {
        let a = oval(4e-3);
        let b = oval(1e-3);
        // from deep overlap to a gap of a quarter of B's length, off the centre line too
        let xb = offset_for_depth(&a, ta, &b, tb, dir, depth_frac * 0.5e-3 * gap_frac.signum())
            + Vec2::from_angle(dir).perp() * (gap_frac * 0.4e-3);
        let (wa, wb) = (world_arcs(&a, Vec2::ZERO, ta), world_arcs(&b, xb, tb));
        let plain = polyarc_polyarc(&wa, &wb);
        let near = polyarc_polyarc_near(&wa, Vec2::ZERO, a.bounding_radius(), &wb, xb, b.bounding_radius());
        prop_assert_eq!(plain, near);
    }
}

/// A direction that falls between two arcs' normal ranges (their end normals meet only to
/// round-off) still gets the body's support, at the junction: an unbounded support would
/// make the separating-axis test call an overlapping pair apart.
#[test]
fn support_between_two_arcs_normal_ranges_is_the_junction() {
    use arcdem_core::narrow_phase::{support, WorldArc};
    let r = 1e-3;
    let arc = |a0: f64, a1: f64| {
        let (s, e) = (Vec2::new(a0.cos(), a0.sin()), Vec2::new(a1.cos(), a1.sin()));
        WorldArc {
            c: Vec2::ZERO,
            r,
            ir: 1.0 / r,
            s,
            e,
            span: a1 - a0,
            bc: (s + e) * (0.5 * r),
            br: r,
        }
    };
    let pi = std::f64::consts::PI;
    // a circle cut in two halves whose ranges leave a gap of 2e-9 rad at angle π
    let arcs = [arc(0.0, pi - 1e-9), arc(pi + 1e-9, 2.0 * pi)];
    let u = Vec2::new(-1.0, 0.0); // in the gap
    assert!(
        !arcs.iter().any(|a| a.contains(u)),
        "the test needs a direction in the gap"
    );
    let h = support(&arcs, u);
    assert!((h - r).abs() < 1e-12 * r, "support {h}, expected {r}");
}
