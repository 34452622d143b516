//! Masks (docs/theory.md §5): the half-branch stress of a uniformly loaded lattice against the
//! walls' and wherever the mask sits, the two stress rules side by side, the exact strain of an
//! affine motion, and the masks that are refused at set-up.

use arcdem_core::boundary::Wall;
use arcdem_core::contact::law::LawSpec;
use arcdem_core::measure::mask::{point_loads, Mask, MaskError};
use arcdem_core::shape::Polyarc;
use arcdem_core::{Vec2, World, WorldParams};

const R: f64 = 1e-3;
const N: usize = 20;
const DELTA: f64 = 2e-6; // overlap depth of neighbours

/// Area of the cap of a disc of radius R cut off at depth h.
fn cap(h: f64) -> f64 {
    R * R * ((R - h) / R).acos() - (R - h) * (2.0 * R * h - h * h).sqrt()
}

/// A square lattice of N × N discs overlapping their neighbours by DELTA, inside four walls
/// that overlap the outer discs by the depth whose cap equals the neighbours' lens (two caps of
/// DELTA/2): every contact carries the same force, the state of a uniform isotropic stress
/// F/(2R − DELTA). One step computes the forces (Δt tiny: nothing moves).
fn lattice() -> World {
    let shapes = vec![Polyarc::disc(R).unwrap()];
    let params = WorldParams {
        dt: 1e-15,
        skin: 0.2 * R,
        ..WorldParams::default()
    };
    let mut w = World::new(shapes, LawSpec::default().build().unwrap(), params);
    let a = 2.0 * R - DELTA;
    let (mut lo, mut hi) = (0.0, DELTA);
    for _ in 0..100 {
        let m = 0.5 * (lo + hi);
        if cap(m) < 2.0 * cap(0.5 * DELTA) {
            lo = m;
        } else {
            hi = m;
        }
    }
    let h = 0.5 * (lo + hi);
    let far = (N - 1) as f64 * a + R - h;
    // discs at x, y = k a; walls at −(R − h) and (N − 1) a + (R − h)
    w.add_wall(Wall::new(
        Vec2::new(0.0, -(R - h)),
        Vec2::new(0.0, 1.0),
        0.0,
    ));
    w.add_wall(Wall::new(Vec2::new(0.0, far), Vec2::new(0.0, -1.0), 0.0));
    w.add_wall(Wall::new(
        Vec2::new(-(R - h), 0.0),
        Vec2::new(1.0, 0.0),
        0.0,
    ));
    w.add_wall(Wall::new(Vec2::new(far, 0.0), Vec2::new(-1.0, 0.0), 0.0));
    for j in 0..N {
        for i in 0..N {
            w.add_particle(0, Vec2::new(i as f64 * a, j as f64 * a), 0.0, 7800.0);
        }
    }
    w.step().unwrap();
    w
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Vec2> {
    vec![
        Vec2::new(x0, y0),
        Vec2::new(x1, y0),
        Vec2::new(x1, y1),
        Vec2::new(x0, y1),
    ]
}

fn specimen_outline(w: &World) -> Vec<Vec2> {
    let far = w.walls[1].point.y;
    let near = w.walls[0].point.y;
    rect(near, near, far, far)
}

#[test]
fn a_uniform_isotropic_lattice_reads_the_wall_stress_in_any_mask() {
    let w = lattice();
    // precondition: every contact carries the same force
    let f: Vec<f64> = w
        .contacts
        .iter()
        .filter(|c| c.active)
        .map(|c| c.normal_force)
        .collect();
    let f0 = f[0];
    assert!(f.iter().all(|x| (x - f0).abs() < 1e-9 * f0));
    let side = w.walls[1].point.y - w.walls[0].point.y;
    let wall_stress = w.walls[0].normal_force() / side;
    let expected = f0 / (2.0 * R - DELTA);
    // (the walls' overlap is matched to the lens by bisection on the cap: 3e-5 off)
    assert!(
        (wall_stress - expected).abs() < 1e-4 * expected,
        "{wall_stress} vs {expected}"
    );
    let loads = point_loads(&w, &[]);
    let a = 2.0 * R - DELTA;
    // masks of 8 × 8 spacings at three places, corners on lattice sites (the vertex
    // particles): both rules count exactly n² sites' worth of branches (docs/theory.md §5.1)
    for (k, (x0, y0)) in [(2.0, 2.0), (9.0, 5.0), (4.0, 10.0)]
        .into_iter()
        .enumerate()
    {
        let poly = rect(x0 * a, y0 * a, (x0 + 8.0) * a, (y0 + 8.0) * a);
        let m = Mask::attach(&format!("m{k}"), &poly, &w, &specimen_outline(&w), 10).unwrap();
        let s = m.measure(&w, &loads, 0.05 * R);
        for (what, t) in [("half-branch", s.stress), ("centroid", s.stress_centroid)] {
            let err = ((t[0][0] - expected) / expected)
                .abs()
                .max(((t[1][1] - expected) / expected).abs());
            assert!(err < 1e-9, "{what} mask {k}: {t:?} vs {expected}");
            assert!(t[0][1].abs() < 1e-9 * expected);
        }
        assert!(s.valid && s.rattling_vertices == 0 && s.particles >= 64);
        assert!((s.stress_ratio - 1.0).abs() < 1e-9);
        // the lattice's void ratio: (a² − πR²)/(πR²) less the overlaps, within the raster's
        let e = (a * a - std::f64::consts::PI * R * R) / (std::f64::consts::PI * R * R);
        assert!((s.void_ratio - e).abs() < 0.01, "{} vs {e}", s.void_ratio);
    }
}

#[test]
fn the_half_branch_rule_does_not_jump_when_a_particle_crosses_the_edge() {
    let mut w = lattice();
    let loads = point_loads(&w, &[]);
    let a = 2.0 * R - DELTA;
    let m = Mask::attach(
        "edge",
        &rect(2.0 * a, 2.0 * a, 10.0 * a, 10.0 * a),
        &w,
        &specimen_outline(&w),
        10,
    )
    .unwrap();
    // particle (10, 6) sits on the right edge; slide it (and its contact points with it)
    // across the edge in 40 small steps: the centroid rule jumps once by a whole particle's
    // share, the half-branch rule moves by a sliver each step
    let id = 6 * N + 10;
    let mut loads = loads;
    let (mut half, mut cent) = (Vec::new(), Vec::new());
    for k in 0..=40 {
        let dx = (k as f64 - 20.0) / 40.0 * 0.5 * a;
        let base = Vec2::new(10.0 * a + dx, 6.0 * a);
        let shift = base - w.particles.pos[id];
        w.particles.pos[id] = base;
        for l in loads.iter_mut() {
            if l.0 == id {
                l.1 += shift;
            }
        }
        let s = m.measure(&w, &loads, 0.1 * R);
        half.push(s.stress[0][0]);
        cent.push(s.stress_centroid[0][0]);
    }
    let steps = |v: &[f64]| {
        v.windows(2)
            .map(|p| (p[1] - p[0]).abs())
            .fold(0.0, f64::max)
    };
    let (jump_half, jump_cent) = (steps(&half), steps(&cent));
    assert!(jump_cent > 0.0);
    assert!(
        jump_half < 0.1 * jump_cent,
        "half-branch {jump_half:.3e}, centroid {jump_cent:.3e}"
    );
}

#[test]
fn the_strain_of_an_affine_motion_is_exact() {
    let mut w = lattice();
    let a = 2.0 * R - DELTA;
    let poly = rect(2.0 * a, 3.0 * a, 15.0 * a, 12.0 * a);
    let m = Mask::attach("affine", &poly, &w, &specimen_outline(&w), 10).unwrap();
    // x → x + L x with L = [[−0.01, 0.004], [0.002, 0.02]]: ε = −sym(L)
    let l = [[-0.01, 0.004], [0.002, 0.02]];
    for q in w.particles.pos.iter_mut() {
        *q = Vec2::new(
            q.x + l[0][0] * q.x + l[0][1] * q.y,
            q.y + l[1][0] * q.x + l[1][1] * q.y,
        );
    }
    let e = m.strain(&w);
    let want = [[0.01, -0.003], [-0.003, -0.02]];
    for r in 0..2 {
        for c in 0..2 {
            assert!((e[r][c] - want[r][c]).abs() < 1e-12, "{e:?}");
        }
    }
    // a rigid rotation strains nothing (to second order in the angle) …
    let mut w2 = lattice();
    for q in w2.particles.pos.iter_mut() {
        *q = q.rotate(1e-4);
    }
    let e = m.strain(&w2);
    assert!(e.iter().flatten().all(|v| v.abs() < 1e-8), "{e:?}");
    // … and a redefinition carries the strain so far
    let m2 = m.redefine(&poly, &w, &specimen_outline(&w), 10).unwrap();
    let e2 = m2.strain(&w);
    assert!((e2[0][0] - 0.01).abs() < 1e-12 && m2.redefinitions == 1);
}

#[test]
fn bad_masks_are_refused_naming_the_mask() {
    let w = lattice();
    let a = 2.0 * R - DELTA;
    let out = specimen_outline(&w);
    let bow = vec![
        Vec2::new(2.0 * a, 2.0 * a),
        Vec2::new(10.0 * a, 10.0 * a),
        Vec2::new(10.0 * a, 2.0 * a),
        Vec2::new(2.0 * a, 10.0 * a),
    ];
    let e = Mask::attach("bow", &bow, &w, &out, 10).unwrap_err();
    assert!(matches!(e, MaskError::SelfIntersecting { .. }));
    assert!(e.to_string().contains("mask \"bow\""), "{e}");
    let outside = rect(-5.0 * a, 2.0 * a, 5.0 * a, 8.0 * a);
    let e = Mask::attach("wide", &outside, &w, &out, 10).unwrap_err();
    assert!(matches!(e, MaskError::Outside { vertex: 0, .. }), "{e}");
    let small = rect(2.0 * a, 2.0 * a, 4.0 * a, 4.0 * a);
    let e = Mask::attach("small", &small, &w, &out, 10).unwrap_err();
    assert!(
        e.to_string().contains("mask \"small\" holds 4 particles"),
        "{e}"
    );
    let line = vec![Vec2::new(a, a), Vec2::new(2.0 * a, a)];
    let e = Mask::attach("line", &line, &w, &out, 10).unwrap_err();
    assert!(matches!(e, MaskError::TooFewVertices { count: 2, .. }));
}

#[test]
fn a_wall_contact_point_is_where_the_grain_touches_the_wall() {
    // a disc pressed into a frictional floor and dragged sideways: its wall force has a
    // tangential part, so the point is found from the torque, not just the foot of the centre
    let shapes = vec![Polyarc::disc(R).unwrap()];
    let params = WorldParams {
        dt: 1e-7,
        skin: 0.2 * R,
        ..WorldParams::default()
    };
    let mut w = World::new(shapes, LawSpec::default().build().unwrap(), params);
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.5));
    let id = w.add_particle(0, Vec2::new(3.0 * R, R - 1e-5), 0.0, 7800.0);
    let mut x = 0.0;
    for _ in 0..20 {
        w.particles.vel[id] = Vec2::new(0.01, 0.0);
        w.particles.omega[id] = 0.0;
        w.particles.pos[id].y = R - 1e-5;
        x = w.particles.pos[id].x; // where the step computes the contact
        w.step().unwrap();
    }
    let f = w.wall_forces();
    assert_eq!(f.len(), 1);
    let c = f[0];
    assert!(
        c.force.x.abs() > 1e-3 * c.force.y,
        "no tangential force: {:?}",
        c.force
    );
    // the overlap's centroid lies below the centre, less than the depth (1e-5 m) into the
    // wall; the point found is where the force's line of action through it meets the wall line
    let slack = 1e-5 * (c.force.x / c.force.y).abs();
    assert!(
        (c.point.x - x).abs() <= slack + 1e-15,
        "{:?} vs x = {x}",
        c.point
    );
    assert!(c.point.y.abs() < 1e-15);
}

/// The raster solid fraction by a plain serial scan, particle after particle: the algorithm of
/// `solid_fraction` before it ran in parallel bands of rows, kept here as the reference (the
/// polygon's raster itself is the library's `Raster`, which did not change).
fn solid_fraction_serial(world: &World, poly: &[Vec2], pitch: f64) -> f64 {
    let r = arcdem_core::measure::mask::Raster::of_polygon(poly, pitch);
    let (x0, y0, x1, y1, nx, ny) = (r.x0, r.y0, r.x1, r.y1, r.nx, r.ny);
    let at = |k: usize, j: usize| r.centre(k, j);
    let mut inside = r.inside.clone();
    let total = inside.iter().filter(|&&b| b).count();
    let p = &world.particles;
    let mut solid = 0usize;
    for i in 0..p.len() {
        let (r, c) = (world.bounding_radius(i), p.pos[i]);
        if c.x + r < x0 || c.x - r > x1 || c.y + r < y0 || c.y - r > y1 {
            continue;
        }
        let (sn, cs) = p.angle[i].sin_cos();
        let g: Vec<Vec2> = world.shapes[p.shape[i] as usize]
            .polygon(96)
            .iter()
            .map(|q| c + q.rotate_cs(cs, sn))
            .collect();
        let k0 = ((c.x - r - x0) / pitch).max(0.0) as usize;
        let k1 = (((c.x + r - x0) / pitch).max(0.0) as usize + 1).min(nx);
        let j0 = ((c.y - r - y0) / pitch).max(0.0) as usize;
        let j1 = (((c.y + r - y0) / pitch).max(0.0) as usize + 1).min(ny);
        for j in j0..j1 {
            for k in k0..k1 {
                let q = at(k, j);
                if inside[j * nx + k]
                    && (0..g.len()).all(|m| (g[(m + 1) % g.len()] - g[m]).cross(q - g[m]) >= 0.0)
                {
                    inside[j * nx + k] = false;
                    solid += 1;
                }
            }
        }
    }
    solid as f64 / total.max(1) as f64
}

/// The raster solid fraction, computed in parallel bands of rows, is the serial scan's number
/// exactly, on 1 and 2 threads, for ovals of the paper's three sizes at random poses (some
/// overlapping, some astride the mask's edge) in a tilted quadrilateral mask; and for the
/// lattice of discs it is the closed form's (a 96-gon's area per cell of side 2R − δ, less the
/// lens of each neighbour pair) within 5 × 10⁻⁴ (the raster's error at a pitch of R/50; the
/// 96-gon's shortfall from π R² is 7 × 10⁻⁴, the lenses' share 6 × 10⁻⁵).
#[test]
fn the_parallel_solid_fraction_is_the_serial_scan_exactly() {
    use rand::{Rng, SeedableRng};
    let shapes: Vec<_> = [2e-3, 1e-3, 0.5e-3]
        .map(|a| {
            arcdem_core::shape::Oval::new(a, a / 2.0, arcdem_core::shape::EndArc::AreaPreserving)
                .unwrap()
                .polyarc()
                .unwrap()
        })
        .to_vec();
    let mut w = World::new(
        shapes,
        LawSpec::default().build().unwrap(),
        WorldParams::default(),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..900 {
        let pos = Vec2::new(rng.gen_range(0.0..0.06), rng.gen_range(0.0..0.04));
        w.add_particle(rng.gen_range(0..3), pos, rng.gen_range(0.0..6.3), 7800.0);
    }
    let poly = [
        Vec2::new(0.004, 0.003),
        Vec2::new(0.055, 0.008),
        Vec2::new(0.05, 0.037),
        Vec2::new(0.008, 0.031),
    ];
    let pitch = 1e-4;
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| arcdem_core::measure::mask::solid_fraction(&w, &poly, pitch).0)
    };
    let want = solid_fraction_serial(&w, &poly, pitch);
    assert!(want > 0.3 && want < 0.95, "{want}");
    assert_eq!(on(1).to_bits(), want.to_bits());
    assert_eq!(on(2).to_bits(), want.to_bits());

    let lat = lattice();
    let a = 2.0 * R - DELTA;
    // whole cells: the discs sit at k a, so the cells' edges at (k + ½) a
    let (lo, hi) = (2.5 * a, (N as f64 - 3.5) * a);
    let inner = rect(lo, lo, hi, hi);
    let got = arcdem_core::measure::mask::solid_fraction(&lat, &inner, 0.02 * R).0;
    assert_eq!(
        got.to_bits(),
        solid_fraction_serial(&lat, &inner, 0.02 * R).to_bits()
    );
    // the outlines are 96-gons: 48 R² sin(2π/96) each, less two lenses (four caps) per cell
    let gon = 48.0 * R * R * (2.0 * std::f64::consts::PI / 96.0).sin();
    let closed = (gon - 4.0 * cap(0.5 * DELTA)) / (a * a);
    assert!(
        (got - closed).abs() < 5e-4 * closed,
        "{got} against {closed}"
    );
}
