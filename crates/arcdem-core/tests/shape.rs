//! Shapes: mass properties against polygonised outlines, the oval's closed forms, validation.
mod common;
use arcdem_core::math::Vec2;
use arcdem_core::shape::{Arc, EndArc, Oval, Polyarc, ShapeSpec};
use common::*;
use std::f64::consts::PI;

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn area_preserving_oval_matches_design_table() {
    let b = 1.0;
    let o = Oval::new(2.0 * b, b, EndArc::AreaPreserving).unwrap();
    assert!((o.r1 / b - 0.6581).abs() < 5e-5, "r1/b = {}", o.r1);
    assert!((o.r2 / b - 3.4625).abs() < 5e-5, "r2/b = {}", o.r2);
    assert!((o.theta0.to_degrees() - 61.41).abs() < 5e-3);
    assert!(rel(o.area(), PI * 2.0 * b * b) < 1e-12);
    let j_ell = PI * 2.0 * b * b * (4.0 + 1.0) / 4.0;
    assert!((o.polar_moment() / j_ell - 1.0099).abs() < 5e-5);
    let osc = Oval::new(2.0, 1.0, EndArc::Osculating).unwrap();
    assert!((osc.r2 - 3.0).abs() < 1e-12 && (osc.area() / (2.0 * PI) - 0.9624).abs() < 5e-5);
}

#[test]
fn oval_closed_forms_match_quadrature_and_polygon() {
    for (a, b, rule) in [
        (2e-3, 1e-3, EndArc::AreaPreserving),
        (0.5e-3, 0.25e-3, EndArc::Osculating),
        (3.0, 1.0, EndArc::FractionOfMinor(0.3)),
    ] {
        let o = Oval::new(a, b, rule).unwrap();
        let p = o.polyarc().unwrap();
        assert!(rel(p.area(), o.area()) < 1e-12);
        assert!(rel(p.polar_moment(), o.polar_moment()) < 1e-12);
        assert!(p.original_centroid().norm() < 1e-12 * a);
        let [ea, ec, ej] = polygon_mismatch(&p.polygon(200_000), &p, Vec2::ZERO);
        println!("oval {a}×{b}: polygon area {ea:.2e}, centroid {ec:.2e}, J {ej:.2e}");
        assert!(
            ea < 2e-9 && ec < 2e-9 && ej < 2e-9,
            "{ea:e}, {ec:e}, {ej:e}"
        );
        assert!(
            rel(p.bounding_radius(), a) < 1e-12,
            "bounding radius must be a"
        );
    }
}

/// A closed G1 chain of arcs with normal ranges [b_k, b_{k+1}] (b_n = b_0 + 2π): the first
/// n − 2 radii given, the last two solved from the closure condition Σ r_k (u(e_k) − u(s_k)) = 0,
/// centres from the G1 rule c_{k+1} = c_k + (r_k − r_{k+1}) u(e_k), the first centre at `origin`.
fn g1_chain(bounds: &[f64], given: &[f64], origin: Vec2) -> Vec<Arc> {
    let n = bounds.len();
    assert_eq!(given.len(), n - 2);
    let s: Vec<f64> = bounds.to_vec();
    let e: Vec<f64> = (0..n)
        .map(|k| {
            if k + 1 < n {
                bounds[k + 1]
            } else {
                bounds[0] + 2.0 * PI
            }
        })
        .collect();
    let w: Vec<Vec2> = (0..n)
        .map(|k| Vec2::from_angle(e[k]) - Vec2::from_angle(s[k]))
        .collect();
    let mut r = given.to_vec();
    let mut rhs = Vec2::ZERO;
    for k in 0..n - 2 {
        rhs -= w[k] * r[k];
    }
    let det = w[n - 2].cross(w[n - 1]);
    r.push(rhs.cross(w[n - 1]) / det);
    r.push(w[n - 2].cross(rhs) / det);
    assert!(r.iter().all(|&x| x > 0.0), "radii {r:?}");
    let mut c = origin;
    let mut arcs = Vec::new();
    for k in 0..n {
        arcs.push(Arc {
            centre: c,
            radius: r[k],
            start: s[k],
            end: e[k],
        });
        c += Vec2::from_angle(e[k]) * (r[k] - r[(k + 1) % n]);
    }
    arcs
}

/// A lopsided 5-arc polyarc: radii 1, 3, 0.6 chosen, the last two solved (see [`g1_chain`]).
pub fn egg(offset: Vec2) -> Vec<Arc> {
    g1_chain(&[-0.8, 0.9, 2.0, 3.4, 4.6], &[1.0, 3.0, 0.6], offset)
}

/// The outline of arcs as given (not shifted to the centroid), ~`n` vertices on the arcs.
fn outline(arcs: &[Arc], n: usize) -> Vec<Vec2> {
    let mut pts = Vec::new();
    for a in arcs {
        let m = ((a.span() / (2.0 * PI) * n as f64).ceil() as usize).max(1);
        pts.extend((0..m).map(|i| a.point(a.start + a.span() * i as f64 / m as f64)));
    }
    pts
}

/// Relative mismatch of a polygon of the outline (centroid expected at `centroid`) with the
/// polyarc's area, centroid (relative to its bounding radius) and polar moment. An inscribed
/// polygon misses a segment r²Δφ³/12 per edge: relative errors ~ Δφ²/12 times a shape factor
/// (how much of the outline is on large, far arcs). Measured at 200 000 vertices: ovals
/// 3.3–6.6e-10 (area) and 4.9–9.7e-10 (J, the 3 × 1 oval), four arcs 2.2e-10 / 3.9e-10; the
/// egg at 400 000: 5.7e-11 / 1.0e-10; centroids ≤ 1.1e-11. Callers bound them by 2e-9 (were
/// 1e-6).
fn polygon_mismatch(poly: &[Vec2], p: &Polyarc, centroid: Vec2) -> [f64; 3] {
    let (pa, pc) = polygon_area_centroid(poly);
    [
        rel(pa, p.area()),
        (pc - centroid).norm() / p.bounding_radius(),
        rel(polygon_polar_moment(poly, pc), p.polar_moment()),
    ]
}

#[test]
fn general_polyarc_mass_properties_match_polygon() {
    let p = Polyarc::new(egg(Vec2::new(3.0, -2.0))).unwrap();
    assert!(
        p.original_centroid().norm() > 1.0,
        "centroid must be found, not assumed"
    );
    let poly = p.polygon(400_000);
    let [ea, ec, ej] = polygon_mismatch(&poly, &p, Vec2::ZERO);
    println!("egg: polygon area {ea:.2e}, centroid {ec:.2e}, J {ej:.2e}");
    assert!(
        ea < 2e-9 && ec < 2e-9 && ej < 2e-9,
        "{ea:e}, {ec:e}, {ej:e}"
    );
    let rb = poly.iter().map(|q| q.norm()).fold(0.0, f64::max);
    assert!(rel(p.bounding_radius(), rb) < 1e-9);
    // a shifted oval: centroid found, properties unchanged
    let o = Oval::new(3.0, 1.2, EndArc::FractionOfMinor(0.4)).unwrap();
    let shifted: Vec<Arc> = o
        .arcs()
        .into_iter()
        .map(|a| Arc {
            centre: a.centre + Vec2::new(5.0, 7.0),
            ..a
        })
        .collect();
    let q = Polyarc::new(shifted).unwrap();
    assert!((q.original_centroid() - Vec2::new(5.0, 7.0)).norm() < 1e-9);
    assert!(rel(q.polar_moment(), o.polar_moment()) < 1e-12);
}

/// Three arcs close only as a circle: the closure condition Σ r_k (u(e_k) − u(s_k)) = 0 is two
/// equations in three radii, solved by r_0 = r_1 = r_2 (the sum telescopes, e_k = s_{k+1}), so
/// every closed G1 three-arc chain has equal radii and, by the G1 rule, one common centre: a
/// disc split in three, whatever its normal ranges. Unequal radii leave a gap.
#[test]
fn three_arc_polyarcs_close_only_as_discs() {
    let bounds = [-0.5, 1.9, 3.6];
    let centre = Vec2::new(1.0, 2.0);
    let arcs = g1_chain(&bounds, &[0.7], centre);
    for a in &arcs {
        assert!((a.radius - 0.7).abs() < 1e-12, "radius {}", a.radius);
        assert!((a.centre - centre).norm() < 1e-12);
    }
    let p = Polyarc::new(arcs.clone()).unwrap();
    assert!(rel(p.area(), PI * 0.49) < 1e-13, "area {}", p.area());
    assert!(rel(p.polar_moment(), PI * 0.7f64.powi(4) / 2.0) < 1e-13);
    assert!((p.original_centroid() - centre).norm() < 1e-13);
    // the same normal ranges with unequal radii and G1 centres: open between arcs 2 and 0
    let radii = [0.7, 1.0, 0.5];
    let mut c = centre;
    let mut open = arcs;
    for k in 0..3 {
        open[k].centre = c;
        open[k].radius = radii[k];
        c += Vec2::from_angle(open[k].end) * (radii[k] - radii[(k + 1) % 3]);
    }
    let r = Polyarc::new(open);
    assert!(r.is_err(), "unequal radii cannot close");
    let e = r.unwrap_err().to_string();
    assert!(
        e.contains("arcs 2 and 0") && e.contains("not closed"),
        "{e}"
    );
}

/// Four arcs are the fewest that make a non-circular G1 polyarc. One without any symmetry
/// (four different radii, off-origin): area, centroid and polar moment against a polygon of
/// 200 000 vertices on the outline as given (see [`polygon_mismatch`] for the bound).
#[test]
fn asymmetric_four_arc_polyarc_matches_polygon() {
    let arcs = g1_chain(&[-0.4, 1.3, 2.9, 4.1], &[1.0, 2.5], Vec2::new(0.8, -1.7));
    let radii: Vec<f64> = arcs.iter().map(|a| a.radius).collect();
    for i in 0..4 {
        for j in 0..i {
            assert!((radii[i] - radii[j]).abs() > 0.1, "radii {radii:?}");
        }
    }
    let poly = outline(&arcs, 200_000);
    let p = Polyarc::new(arcs).unwrap();
    let [ea, ec, ej] = polygon_mismatch(&poly, &p, p.original_centroid());
    println!("four-arc: polygon area {ea:.2e}, centroid {ec:.2e}, J {ej:.2e}");
    assert!(
        ea < 2e-9 && ec < 2e-9 && ej < 2e-9,
        "{ea:e}, {ec:e}, {ej:e}"
    );
    assert!(
        p.original_centroid().norm() > 0.5,
        "the centroid must be found, not assumed"
    );
}

/// The tangency check, reached: a chain whose normal ranges add up to 2π and whose ends meet,
/// but whose normal jumps by +d at the junction of arcs 0 and 1 and by −d at that of arcs 1
/// and 2. (A closed chain with corners that is convex has every corner turning the same way,
/// so its normal ranges add up to less than 2π and it is refused by that check first: a closed
/// non-tangent chain whose ranges do add up to 2π has a reflex corner, and is not convex.)
#[test]
fn closed_chain_with_a_normal_jump_is_refused_as_not_tangent() {
    let d = 0.05;
    let (s, e) = ([0.0, 2.0 + d, 4.2], [2.0, 4.2 + d, 2.0 * PI]);
    let w: Vec<Vec2> = (0..3)
        .map(|k| Vec2::from_angle(e[k]) - Vec2::from_angle(s[k]))
        .collect();
    // radii that close the chain: r0 w0 + r1 w1 + r2 w2 = 0
    let rhs = -w[0];
    let det = w[1].cross(w[2]);
    let r = [1.0, rhs.cross(w[2]) / det, w[1].cross(rhs) / det];
    assert!(r.iter().all(|&x| x > 0.0), "{r:?}");
    // centres: each arc starts where the previous one ended
    let mut arcs = Vec::new();
    let mut end_point = Vec2::from_angle(s[0]) * r[0];
    for k in 0..3 {
        let centre = if k == 0 {
            Vec2::ZERO
        } else {
            end_point - Vec2::from_angle(s[k]) * r[k]
        };
        let a = Arc {
            centre,
            radius: r[k],
            start: s[k],
            end: e[k],
        };
        end_point = a.point(a.end);
        arcs.push(a);
    }
    // the premises: closed, ranges adding up to 2π
    for k in 0..3 {
        let (a, b) = (&arcs[k], &arcs[(k + 1) % 3]);
        assert!((a.point(a.end) - b.point(b.start)).norm() < 1e-14);
    }
    assert!((arcs.iter().map(Arc::span).sum::<f64>() - 2.0 * PI).abs() < 1e-14);
    let res = Polyarc::new(arcs);
    assert!(res.is_err());
    let msg = res.unwrap_err().to_string();
    assert!(
        msg.contains("arcs 0 and 1") && msg.contains("not tangent") && msg.contains("5.000e-2"),
        "{msg}"
    );
}

/// A convex closed curve with corners, the lens of two intersecting discs: its two arcs span
/// π − 2φ0 each (sin φ0 = h/R), 4φ0 short of 2π; refused as not a closed convex polyarc.
#[test]
fn lens_with_corners_is_refused_as_not_two_pi() {
    let (radius, h) = (1.0f64, 0.6f64);
    let phi0 = (h / radius).asin();
    let arcs = vec![
        Arc {
            centre: Vec2::new(0.0, -h),
            radius,
            start: phi0,
            end: PI - phi0,
        },
        Arc {
            centre: Vec2::new(0.0, h),
            radius,
            start: PI + phi0,
            end: 2.0 * PI - phi0,
        },
    ];
    for k in 0..2 {
        let (a, b) = (&arcs[k], &arcs[1 - k]);
        assert!((a.point(a.end) - b.point(b.start)).norm() < 1e-15, "closed");
    }
    let res = Polyarc::new(arcs);
    assert!(res.is_err());
    let msg = res.unwrap_err().to_string();
    let total = format!("{:.9}", 2.0 * PI - 4.0 * phi0);
    assert!(
        msg.contains(&total) && msg.contains("not 2π"),
        "{msg} (ranges add up to {total})"
    );
}

/// The error of `Polyarc::new` for the area-preserving oval's arcs after `edit`.
fn refusal(edit: impl FnOnce(&mut Vec<Arc>)) -> String {
    let mut arcs = Oval::new(2.0, 1.0, EndArc::AreaPreserving).unwrap().arcs();
    edit(&mut arcs);
    let res = Polyarc::new(arcs);
    assert!(res.is_err(), "the edited oval must be refused");
    res.unwrap_err().to_string()
}

#[test]
fn invalid_polyarcs_are_rejected_with_reasons() {
    let e = refusal(|a| a[1].radius = -1.0);
    assert!(e.contains("arc 1: radius"), "{e}");
    // shortening one range breaks the 2π total
    let e = refusal(|a| a[2].start += 0.01);
    assert!(e.contains("not 2π"), "{e}");
    // a shifted centre opens both junctions of that arc; the first one found is 1 → 2
    let e = refusal(|a| a[2].centre.x += 0.01);
    assert!(
        e.contains("arcs 1 and 2") && e.contains("not closed"),
        "{e}"
    );
    // moving a junction's normal on both sides keeps it tangent and the total 2π, but the two
    // arcs no longer meet
    let e = refusal(|a| {
        a[1].start += 0.05;
        a[0].end += 0.05;
    });
    assert!(
        e.contains("arcs 0 and 1") && e.contains("not closed"),
        "{e}"
    );
    assert!(Polyarc::new(vec![]).is_err());
    assert!(Oval::new(1.0, 1.0, EndArc::AreaPreserving).is_err());
    assert!(Oval::new(2.0, 1.0, EndArc::FractionOfMinor(1.5)).is_err());
    assert!(ShapeSpec::Disc { radius: 0.0 }.build().is_err());
}

#[test]
fn disc_and_support_points() {
    let d = Polyarc::disc(0.5).unwrap();
    assert!(rel(d.area(), PI * 0.25) < 1e-13);
    assert!(rel(d.polar_moment(), PI * 0.5f64.powi(4) / 2.0) < 1e-13);
    let o = Oval::new(2.0, 1.0, EndArc::AreaPreserving)
        .unwrap()
        .polyarc()
        .unwrap();
    assert!(rel(o.support(0.0), 2.0) < 1e-12);
    assert!(rel(o.support(PI / 2.0), 1.0) < 1e-12);
    // support function equals the max over a fine polygon in every direction
    let poly = o.polygon(100_000);
    for k in 0..36 {
        let phi = k as f64 * 0.17;
        let u = Vec2::from_angle(phi);
        let m = poly.iter().map(|p| p.dot(u)).fold(f64::MIN, f64::max);
        assert!((o.support(phi) - m).abs() < 1e-8);
    }
}
