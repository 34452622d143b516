//! Broad phase = all pairs; results bitwise identical for 1 and 2 threads.
mod common;
use arcdem_core::boundary::Wall;
use arcdem_core::broad_phase::{all_pairs, cell_grid_pairs};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::math::Vec2;
use arcdem_core::World;
use common::{oval, settling_params};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]
    #[test]
    fn cell_grid_equals_all_pairs(seed in 0u64..1000, n in 2usize..600, skin in 0.0f64..0.5e-3) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let pos: Vec<Vec2> = (0..n).map(|_| Vec2::new(rng.gen_range(0.0..0.05), rng.gen_range(0.0..0.03))).collect();
        let radius: Vec<f64> = (0..n).map(|_| [2e-3, 1e-3, 0.5e-3][rng.gen_range(0..3)]).collect();
        prop_assert_eq!(cell_grid_pairs(&pos, &radius, skin), all_pairs(&pos, &radius, skin));
    }
}

/// A floor at y = 0 and walls at x = 0 and x = 84.5 mm (wall friction 0.176).
fn add_container(w: &mut World) {
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.176));
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(1.0, 0.0), 0.176));
    w.add_wall(Wall::new(
        Vec2::new(0.0845, 0.0),
        Vec2::new(-1.0, 0.0),
        0.176,
    ));
}

/// `f` run on a pool of `threads` threads.
fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

fn falling_pack() -> World {
    let shapes: Vec<_> = [2e-3, 1e-3, 0.5e-3].map(oval).to_vec();
    let mut w = World::new(
        shapes,
        LawSpec::default().build().unwrap(),
        settling_params(),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for r in 0..14 {
        for c in 0..20 {
            let x = 4.05e-3 * (c as f64 + 0.6);
            let k = w.add_particle(
                [0, 1, 2, 2][(r * 20 + c) % 4],
                Vec2::new(x, 4.05e-3 * (r as f64 + 0.6)),
                rng.gen_range(0.0..6.3),
                7800.0,
            );
            w.particles.vel[k] = Vec2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0));
        }
    }
    add_container(&mut w);
    w
}

/// `falling_pack` after 20 000 steps on `threads` threads: (state hash, Verlet builds).
fn pour_20000_steps(threads: usize) -> (u64, u64) {
    on_threads(threads, || {
        let mut w = falling_pack();
        let mut touched = 0;
        for _ in 0..20_000 {
            w.step().unwrap();
            touched += w.active_contacts();
        }
        assert!(
            touched > 5_000,
            "the test must exercise contacts ({touched})"
        );
        (w.state_hash(), w.neighbours.builds)
    })
}

/// 1 thread = 2 threads bit for bit, and both equal the golden state.
#[test]
fn one_and_two_threads_give_identical_states() {
    let (h1, b1) = pour_20000_steps(1);
    let (h2, b2) = pour_20000_steps(2);
    assert!(b1 > 1, "the Verlet list must be rebuilt during the run");
    assert_eq!((h1, b1), (h2, b2));
    assert_eq!(h1, GOLDEN_HASH, "golden state: got {h1:#018x}");
}

#[test]
fn non_finite_state_stops_with_step_and_particle() {
    let mut w = falling_pack();
    w.particles.vel[17] = Vec2::new(f64::NAN, 0.0);
    let e = w.step().unwrap_err().to_string();
    assert!(e.contains("step 1") && e.contains("particle 17"), "{e}");
}

/// The golden state (checked in `one_and_two_threads_give_identical_states`): the hash of
/// `falling_pack` after 20 000 steps (280 ovals falling onto a
/// floor between two walls, with contacts, friction springs and neighbour-list rebuilds),
/// first taken on 86e6d96 before the World was split into modules. Re-taken once (issue 15)
/// when `state_hash` grew to cover the whole continuation state (springs, wall velocities, the
/// servos' learned speeds, time, step, failed geometries); the trajectory itself was checked
/// unchanged then (the old position-and-velocity hash still read 0xf8b2_bab4_b1f7_e757).
/// Re-taken once more (issue 16) for the series form of the arc segments and the precomputed
/// arc bounds: the same geometry to 10⁻¹³, other last bits (docs/experiments/golden-run.md). A
/// change here means the physics (or the order of a floating-point sum) changed: update the
/// number only in a commit that says why.
const GOLDEN_HASH: u64 = 0x4e29_c151_06f4_419f;

/// The shortcuts (pairs skipped while provably apart, the particle–wall candidate list) give
/// the state of evaluating everything every step, bit for bit: through a pour with rebuilds,
/// a wall driven through the pack (the wall list's rebuild on wall motion), and poses changed
/// from outside the step (a teleport under the skin and a turn in place, which the motion
/// bounds must see).
#[test]
fn skipping_pairs_and_far_walls_changes_no_bit() {
    let run = |exhaustive: bool| {
        let mut w = falling_pack();
        w.set_exhaustive(exhaustive);
        let mut hashes = Vec::new();
        let mut touched = 0;
        for k in 0..12_000 {
            if k == 6_000 {
                // the right wall starts to push in at 0.5 m/s
                w.walls[2].normal_control =
                    arcdem_core::boundary::AxisControl::Velocity { speed: 0.5 };
            }
            if k == 8_000 {
                // moved from outside the step: a turn in place and a nudge under s/2
                w.particles.angle[17] += 1.2;
                w.particles.pos[40].x += 0.3 * w.params.skin;
            }
            w.step().unwrap();
            touched += w.active_contacts();
            if k % 1_000 == 999 {
                hashes.push(w.state_hash());
            }
        }
        assert!(
            touched > 5_000,
            "the test must exercise contacts ({touched})"
        );
        (hashes, w.neighbours.builds)
    };
    let (fast, builds) = run(false);
    let (reference, _) = run(true);
    assert!(builds > 1, "the Verlet list must be rebuilt during the run");
    assert_eq!(fast, reference);
}

/// A pair skipped for being apart is evaluated again once a particle turns from outside the
/// step: two standing 4 × 2 mm ovals 0.2 mm apart, then one turned by 0.5 rad in place
/// overlaps the other by about 0.1 mm.
#[test]
fn a_particle_turned_between_steps_is_seen_by_the_pair_skip() {
    let run = |exhaustive: bool| {
        let params = arcdem_core::WorldParams {
            skin: 1e-3,
            ..settling_params()
        };
        let mut w = World::new(
            vec![oval(2e-3)],
            LawSpec::default().build().unwrap(),
            params,
        );
        w.set_exhaustive(exhaustive);
        let half_minor = 1e-3; // the 4 × 2 mm oval's minor half-axis
        let a = w.add_particle(0, Vec2::ZERO, std::f64::consts::FRAC_PI_2, 7800.0);
        let b = w.add_particle(
            0,
            Vec2::new(2.0 * half_minor + 0.2e-3, 0.0),
            std::f64::consts::FRAC_PI_2,
            7800.0,
        );
        w.step().unwrap();
        assert_eq!(w.active_contacts(), 0, "standing side by side, apart");
        w.particles.angle[b] -= 0.5;
        w.step().unwrap();
        (w.active_contacts(), w.particles.force[a])
    };
    let (fast, reference) = (run(false), run(true));
    assert_eq!(reference.0, 1, "turned, the oval overlaps its neighbour");
    assert_eq!(fast, reference);
}

/// A pair skipped because its bounding circles are apart (the gap bound is their gap) is
/// evaluated again once a particle is moved from outside the step by 2 % more than that gap
/// (under half the skin: no rebuild), so a bound more than 2 % too large would miss the
/// contact (the test cannot see whether the skip was taken, only that it never hides one):
/// a lying 4 × 2 mm oval and, end to end with it, another (oval–oval) or a 1 mm disc
/// (oval–disc, whose pair the general pass handles), their bounding circles 0.1 mm apart, then
/// the second moved 0.102 mm toward the first: the tips overlap by 2 µm.
#[test]
fn a_particle_moved_across_the_bounding_gap_is_seen_by_the_pair_skip() {
    let disc = arcdem_core::shape::Polyarc::disc(1e-3).unwrap();
    for (second, radius) in [(oval(2e-3), 2e-3), (disc, 1e-3)] {
        let run = |exhaustive: bool| {
            let params = arcdem_core::WorldParams {
                skin: 1e-3,
                ..settling_params()
            };
            let mut w = World::new(
                vec![oval(2e-3), second.clone()],
                LawSpec::default().build().unwrap(),
                params,
            );
            w.set_exhaustive(exhaustive);
            let half_major = 2e-3; // the 4 × 2 mm oval's bounding radius
            let a = w.add_particle(0, Vec2::ZERO, 0.0, 7800.0);
            let b = w.add_particle(1, Vec2::new(half_major + radius + 0.1e-3, 0.0), 0.0, 7800.0);
            w.step().unwrap();
            assert_eq!(w.active_contacts(), 0, "end to end, apart");
            let builds = w.neighbours.builds;
            w.particles.pos[b].x -= 0.102e-3;
            w.step().unwrap();
            assert_eq!(
                w.neighbours.builds, builds,
                "moved under half the skin: no rebuild"
            );
            (w.active_contacts(), w.particles.force[a])
        };
        let (fast, reference) = (run(false), run(true));
        assert_eq!(reference.0, 1, "moved, the tips overlap");
        assert_eq!(fast, reference);
    }
}

/// A world of discs takes its own step (its pair pass with no shape lookups, no motion bounds,
/// no arcs, fused with the force sums and the integration into one sweep: world/fused.rs);
/// exhaustive, it takes the classic step with the disc pair pass; a world whose shape list
/// also holds an oval takes the general one, which reaches disc pairs through the shape
/// lookup. All give the same state bit for bit (the sweep on 1 to 4 threads, the others on 2;
/// every stripe count on one thread, with every output compared, is a unit test in
/// world/fused.rs), with
/// the linear law (no areas) and the overlap-area law (lens areas), through a pour of 600
/// discs onto walls with rebuilds (over a thousand pairs: several chunks of the pass); and
/// the linear-law state is the one the code before the disc pass gave ([`DISC_GOLDEN_HASH`]).
#[test]
fn the_disc_pair_pass_is_the_general_path_bit_for_bit() {
    let run = |law: LawSpec, unused_oval: bool, threads: usize| {
        on_threads(threads, || disc_pour(law, unused_oval, false))
    };
    // stiff enough for 1 m/s impacts of steel discs (the default 10⁵ N/m² is not)
    let linear = arcdem_core::contact::law::LinearSpringDashpot {
        normal_stiffness: 1e7,
        tangential_stiffness: 2e7 / 7.0,
        normal_damping: 1e3,
        tangential_damping: 0.0,
    };
    for law in [
        LawSpec::Linear(linear),
        LawSpec::OverlapArea(Default::default()),
    ] {
        let name = format!("{law:?}");
        let fast = run(law.clone(), false, 1);
        assert_eq!(fast, run(law.clone(), true, 2), "{name}: the general path");
        let classic = on_threads(2, || disc_pour(law.clone(), false, true));
        assert_eq!(fast, classic, "{name}: the classic step (exhaustive)");
        // a world of discs steps as stripes with deferred particles at their edges
        // (world/fused.rs): on 2–4 threads, 4 stripes of the 30 rows of 20 (at least 128
        // discs each), shared between the threads
        for threads in 2..=4 {
            assert_eq!(
                fast,
                run(law.clone(), false, threads),
                "{name}: {threads} threads"
            );
        }
        if matches!(law, LawSpec::Linear(_)) {
            let last = *fast.0.last().unwrap();
            assert_eq!(
                last, DISC_GOLDEN_HASH,
                "disc golden state: got {last:#018x}"
            );
        }
    }
}

/// The state hash of [`disc_pour`] with the linear law after 20 000 steps, from the code
/// before the disc pair pass (commit e36e19c) and unchanged by it.
const DISC_GOLDEN_HASH: u64 = 0x174a_71f1_11ff_2366;

/// 600 discs of radii 2 and 1.9 mm on a touching checkerboard, with random velocities and
/// spins, settling onto a floor between two walls for 20 000 steps: the state hash every 1 000 steps,
/// and the contact records at the end.
fn disc_pour(law: LawSpec, unused_oval: bool, exhaustive: bool) -> (Vec<u64>, Vec<String>) {
    let mut shapes: Vec<_> = [2e-3, 1.9e-3]
        .map(|r| arcdem_core::shape::Polyarc::disc(r).unwrap())
        .to_vec();
    if unused_oval {
        shapes.push(oval(2e-3));
    }
    let mut w = World::new(shapes, law.build().unwrap(), settling_params());
    w.set_exhaustive(exhaustive);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for r in 0..30 {
        for c in 0..20 {
            let k = w.add_particle(
                (r + c) % 2,
                // a checkerboard of radii 2 and 1.9 mm 3.9 mm apart: every neighbour touching
                Vec2::new(3.9e-3 * (c as f64 + 0.6), 3.9e-3 * (r as f64 + 0.6)),
                rng.gen_range(0.0..6.3),
                7800.0,
            );
            w.particles.vel[k] = Vec2::new(rng.gen_range(-0.2..0.2), rng.gen_range(-0.2..0.2));
            w.particles.omega[k] = rng.gen_range(-20.0..20.0);
        }
    }
    add_container(&mut w);
    let (mut hashes, mut touched) = (Vec::new(), 0);
    for k in 0..20_000 {
        w.step().unwrap();
        touched += w.active_contacts();
        if k % 1_000 == 999 {
            hashes.push(w.state_hash());
        }
    }
    assert!(
        touched > 1_000_000,
        "the test must exercise contacts ({touched})"
    );
    assert!(w.neighbours.builds > 1, "and rebuilds");
    assert!(
        w.neighbours.pairs.len() > 1024,
        "and several chunks of pairs"
    );
    let records: Vec<_> = w.contacts.iter().map(|c| format!("{c:?}")).collect();
    (hashes, records)
}
