//! The flexible boundary's chain and pressure (docs/theory.md §3.2): which particles the
//! α-shape picks, the exact resultant of a uniform pressure, the polygon as the specimen's
//! envelope, nodes that move with their particles, and the errors of a membrane that cannot
//! be built.

use arcdem_core::boundary::{
    inside_polygon, polygon_area_centroid, Membrane, MembraneParams, Wall,
};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::shape::Polyarc;
use arcdem_core::{SimError, Vec2, World, WorldParams};

const R: f64 = 1e-3; // big discs
const S: f64 = 0.3e-3; // the small disc in a notch of the left side
const COLS: usize = 5;
const ROWS: usize = 10;
const SIGMA: f64 = 1e5;

/// A square lattice of touching discs (radius 1 mm, 5 × 10) between platens at y = 0 and
/// y = 20 mm and laterals at x = −0.2 and 10 mm, with a small disc (0.3 mm) sitting in the
/// notch between two discs of the left column, outside the line of their centres. Returns the
/// world and the small disc's id.
fn lattice() -> (World, usize) {
    let shapes = vec![Polyarc::disc(R).unwrap(), Polyarc::disc(S).unwrap()];
    let mut w = World::new(
        shapes,
        LawSpec::default().build().unwrap(),
        WorldParams::default(),
    );
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.0));
    w.add_wall(Wall::new(
        Vec2::new(0.0, 2.0 * R * ROWS as f64),
        Vec2::new(0.0, -1.0),
        0.0,
    ));
    w.add_wall(Wall::new(Vec2::new(-0.2e-3, 0.0), Vec2::new(1.0, 0.0), 0.0));
    w.add_wall(Wall::new(
        Vec2::new(2.0 * R * COLS as f64, 0.0),
        Vec2::new(-1.0, 0.0),
        0.0,
    ));
    for j in 0..ROWS {
        for i in 0..COLS {
            let c = Vec2::new(R * (1 + 2 * i) as f64, R * (1 + 2 * j) as f64);
            w.add_particle(0, c, 0.0, 7800.0);
        }
    }
    // touching the discs at (1, 9) and (1, 11) mm from outside
    let d = R + S;
    let x = R - (d * d - R * R).sqrt();
    let small = w.add_particle(1, Vec2::new(x, 10.0 * R), 0.0, 7800.0);
    (w, small)
}

fn params() -> MembraneParams {
    MembraneParams {
        pressure: SIGMA,
        probe_radius: 0.8 * S,
        interval: 100,
        max_gap: 2.0 * S,
        band: 4.0 * R,
    }
}

fn column(i: usize) -> Vec<u32> {
    (0..ROWS).map(|j| (j * COLS + i) as u32).collect()
}

#[test]
fn the_chain_runs_over_the_outermost_particles_and_catches_a_grain_in_a_notch() {
    let (w, small) = lattice();
    let m = Membrane::build(params(), &w).unwrap();
    let left: Vec<u32> = m.left.iter().map(|n| n.particle).collect();
    let right: Vec<u32> = m.right.iter().map(|n| n.particle).collect();
    // a chain through centroids would pass the notch at x = 1 mm and leave the small disc out
    assert!(left.contains(&(small as u32)), "left chain {left:?}");
    for id in column(0) {
        assert!(
            left.contains(&id),
            "left column disc {id} missing: {left:?}"
        );
    }
    for id in column(COLS - 1) {
        assert!(right.contains(&id), "right column disc {id} missing");
    }
    for i in 1..COLS - 1 {
        for id in column(i) {
            assert!(
                !left.contains(&id) && !right.contains(&id),
                "inner disc {id}"
            );
        }
    }
    // the left chain goes down, the right one up; nodes lie on their particles' outlines
    let [l, r] = m.sides(&w);
    assert!(l.first().unwrap().y > l.last().unwrap().y);
    assert!(r.first().unwrap().y < r.last().unwrap().y);
    for n in m.left.iter().chain(&m.right) {
        let rad = if n.particle as usize == small { S } else { R };
        assert!((n.offset.norm() - rad).abs() < 1e-12 * rad);
    }
    assert!(m.escaped.is_empty());
}

#[test]
fn each_side_carries_sigma3_times_its_projected_length_to_round_off() {
    let (w, _) = lattice();
    let m = Membrane::build(params(), &w).unwrap();
    let h = 2.0 * R * ROWS as f64;
    let [l, r] = m.sides(&w);
    let [fl, fr] = m.resultants(&w);
    // σ3 (E_end − E_start)^⊥: horizontal σ3 H, vertical σ3 Δx
    let el = (*l.last().unwrap() - l[0]).perp() * SIGMA;
    let er = (*r.last().unwrap() - r[0]).perp() * SIGMA;
    let tol = 1e-12 * SIGMA * h;
    assert!((fl - el).norm() < tol && (fr - er).norm() < tol);
    assert!((fl.x - SIGMA * h).abs() < tol, "left {fl:?}");
    assert!((fr.x + SIGMA * h).abs() < tol, "right {fr:?}");
    // the loads the particles get add up to the same, and their torques to the moment of
    // the pressure about each centroid
    let mut w = w;
    let mut m = m;
    m.apply(&mut w).unwrap();
    let p = &w.particles;
    let total = p.external_force.iter().fold(Vec2::ZERO, |a, &f| a + f);
    assert!((total - (fl + fr)).norm() < tol, "{total:?}");
    // moments about the origin: half of each edge's force at each end node has the moment of
    // the pressure on that edge (its resultant at the midpoint); an end edge's whole force
    // sits at its particle's node
    let mut expected = 0.0;
    for side in [&l, &r] {
        let last = side.len() - 2;
        for k in 0..=last {
            let f = (side[k + 1] - side[k]).perp() * SIGMA;
            let at = match k {
                0 => side[1],
                k if k == last => side[last],
                _ => (side[k] + side[k + 1]) * 0.5,
            };
            expected += at.cross(f);
        }
    }
    let moment: f64 = (0..p.len())
        .map(|i| p.external_torque[i] + p.pos[i].cross(p.external_force[i]))
        .sum();
    assert!(
        (moment - expected).abs() < 1e-12 * SIGMA * h * h,
        "{moment} vs {expected}"
    );
    // a disc pressed along its own outline feels no torque (each chord's force passes through
    // the centre); only an edge bridging two particles turns them, by at most
    // R × σ3 × (its length) / 2
    let max_torque = p
        .external_torque
        .iter()
        .map(|t| t.abs())
        .fold(0.0, f64::max);
    let bridge = m.params.max_gap;
    assert!(max_torque <= R * SIGMA * bridge, "torque {max_torque}");
    assert!(max_torque > 0.0);
}

#[test]
fn the_polygon_envelops_every_particle() {
    let (w, small) = lattice();
    let m = Membrane::build(params(), &w).unwrap();
    let poly = m.polygon(&w);
    let (area, centre) = polygon_area_centroid(&poly);
    // every outline, less the caps the polygon's chords cut off between samples (1.5 r
    // apart: a sagitta of R (1 − cos(π/m)), m samples round the disc), lies inside the polygon
    let spacing = 1.5 * params().probe_radius;
    for i in 0..w.particles.len() {
        let rad = if i == small { S } else { R };
        let m = (std::f64::consts::TAU * rad / spacing).ceil();
        let inner = rad * (std::f64::consts::PI / m).cos() * (1.0 - 1e-9);
        for k in 0..64 {
            let q = w.particles.pos[i] + Vec2::from_angle(k as f64 * 0.0982) * inner;
            assert!(inside_polygon(&poly, q), "particle {i} sticks out at {q:?}");
        }
    }
    // the envelope of the lattice: the rectangle less at most the full scallops between the
    // discs of the two outer columns and the lateral lines, (2 − π/2) R² a disc, plus the
    // small disc
    let (wd, h) = (2.0 * R * COLS as f64, 2.0 * R * ROWS as f64);
    let scallops = 2.0 * ROWS as f64 * (2.0 - std::f64::consts::FRAC_PI_2) * R * R;
    assert!(
        area < wd * h && area > wd * h - scallops,
        "area {area} outside ({}, {})",
        wd * h - scallops,
        wd * h
    );
    assert!((centre.y - 0.5 * h).abs() < 0.01 * h);
    // the raster check of the envelope: every particle inside, so the polygon's area is the
    // particles' over the solid fraction inside it (to the raster's and the chords' error)
    let err = m.envelope_error(&w, 0.02e-3);
    assert!(err.abs() < 0.005, "envelope error {err}");
    // an inner disc (no node of the chain) moved out beside the specimen: the polygon holds
    // less solid than the particles' area, the error drops by about its area over A_s
    let mut w2 = World::from_state(
        w.shapes.clone(),
        LawSpec::default().build().unwrap(),
        &w.state(),
    )
    .unwrap();
    let inner = 2 * COLS + 2;
    w2.particles.pos[inner] = Vec2::new(-3.0 * R, 5.0 * R);
    let out = m.envelope_error(&w2, 0.02e-3);
    let a = std::f64::consts::PI * R * R;
    let solid = (COLS * ROWS) as f64 * a + std::f64::consts::PI * S * S;
    assert!(
        (out - err + a / solid).abs() < 0.1 * a / solid,
        "{out} vs {err}"
    );
}

#[test]
fn nodes_move_with_their_particles() {
    let (mut w, _) = lattice();
    let m = Membrane::build(params(), &w).unwrap();
    w.truncate_walls(2);
    let (a0, c0) = m.area_centroid(&w);
    // a rigid rotation of every particle about its own centroid turns the nodes with it
    for k in 0..w.particles.len() {
        w.particles.angle[k] += 0.3;
    }
    let (a1, c1) = m.area_centroid(&w);
    assert!(((a1 - a0) / a0).abs() < 0.02, "{a0} → {a1}");
    assert!((c1 - c0).norm() < 1e-3 * R + 0.05 * R);
    for n in &m.left {
        let i = n.particle as usize;
        let q = m.polygon(&w);
        let at = w.particles.pos[i] + n.offset.rotate(w.particles.angle[i]);
        assert!(q.iter().any(|p| (*p - at).norm() < 1e-15));
    }
    // a rigid translation moves the polygon and keeps its area (the platens stay: move the
    // particles within them)
    for k in 0..w.particles.len() {
        w.particles.pos[k].x += 0.1 * R;
    }
    let (a2, c2) = m.area_centroid(&w);
    assert!(((a2 - a1) / a1).abs() < 1e-12);
    assert!((c2.x - c1.x - 0.1 * R).abs() < 1e-12);
}

#[test]
fn a_membrane_that_cannot_be_built_says_why_and_names_the_step() {
    // a platen lost
    let (mut w, _) = lattice();
    w.walls.remove(1);
    let e = Membrane::build(params(), &w).unwrap_err();
    assert!(matches!(e, SimError::Membrane { step: 0, .. }));
    assert!(e.to_string().contains("step 0:"), "{e}");
    // the top platen lifted off the specimen: no chain runs from platen to platen
    let (mut w, _) = lattice();
    w.walls[1].point.y += 5.0 * R;
    let e = Membrane::build(params(), &w).unwrap_err().to_string();
    assert!(
        e.contains("cannot be built") && e.contains("lost contact with it"),
        "{e}"
    );
    // the bottom platen dropped away: the outline runs down from the top platen and never
    // reaches it
    let (mut w, _) = lattice();
    w.walls[0].point.y -= 5.0 * R;
    let e = Membrane::build(params(), &w).unwrap_err().to_string();
    assert!(e.contains("0 runs from platen to platen"), "{e}");
    // a side of too few particles
    let shapes = vec![Polyarc::disc(R).unwrap()];
    let mut w = World::new(
        shapes,
        LawSpec::default().build().unwrap(),
        WorldParams::default(),
    );
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.0));
    w.add_wall(Wall::new(
        Vec2::new(0.0, 2.0 * R),
        Vec2::new(0.0, -1.0),
        0.0,
    ));
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(1.0, 0.0), 0.0));
    w.add_wall(Wall::new(
        Vec2::new(4.0 * R, 0.0),
        Vec2::new(-1.0, 0.0),
        0.0,
    ));
    w.add_particle(0, Vec2::new(R, R), 0.0, 7800.0);
    w.add_particle(0, Vec2::new(3.0 * R, R), 0.0, 7800.0);
    let e = Membrane::build(params(), &w).unwrap_err().to_string();
    assert!(e.contains("too few particles"), "{e}");
}

#[test]
fn shoelace_area_and_inside_test_of_a_square() {
    let sq = [
        Vec2::new(0.0, 0.0),
        Vec2::new(2.0, 0.0),
        Vec2::new(2.0, 2.0),
        Vec2::new(0.0, 2.0),
    ];
    let (a, c) = polygon_area_centroid(&sq);
    assert_eq!(a, 4.0);
    assert!((c - Vec2::new(1.0, 1.0)).norm() < 1e-15);
    assert!(inside_polygon(&sq, Vec2::new(0.5, 1.5)));
    assert!(!inside_polygon(&sq, Vec2::new(2.5, 1.0)));
}
