//! `World::step`'s stops (a particle through a wall, a runaway overlap, a non-finite state),
//! each at the right step and naming the right particle, and `World::from_state`: every
//! inconsistent state refused with a message naming the field, and a saved state continuing
//! bit for bit, tangential springs included.
mod common;
use arcdem_core::boundary::Wall;
use arcdem_core::contact::law::{LawSpec, LinearSpringDashpot};
use arcdem_core::math::Vec2;
use arcdem_core::shape::Polyarc;
use arcdem_core::world::{WallHistory, WorldState};
use arcdem_core::{SimError, World, WorldParams};
use common::{oval, settling_params};

const RHO: f64 = 7800.0;
const R: f64 = 1e-3;

/// A linear law so soft (k_n = 10⁻³ N/m²) that, over a few steps, particles move as if free.
fn feather() -> LawSpec {
    LawSpec::Linear(LinearSpringDashpot {
        normal_stiffness: 1e-3,
        tangential_stiffness: 0.0,
        normal_damping: 0.0,
        tangential_damping: 0.0,
    })
}

/// Discs of radius R at `pos` in a 30 × 20 mm box (walls: 0 floor, 1 right, 2 lid, 3 left).
fn discs_in_box(law: &LawSpec, dt: f64, pos: &[Vec2]) -> World {
    let params = WorldParams {
        dt,
        ..Default::default()
    };
    let mut w = World::new(
        vec![Polyarc::disc(R).unwrap()],
        law.build().unwrap(),
        params,
    );
    for &p in pos {
        w.add_particle(0, p, 0.0, RHO);
    }
    let (width, height) = (30e-3, 20e-3);
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.0));
    w.add_wall(Wall::new(Vec2::new(width, 0.0), Vec2::new(-1.0, 0.0), 0.0));
    w.add_wall(Wall::new(Vec2::new(0.0, height), Vec2::new(0.0, -1.0), 0.0));
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(1.0, 0.0), 0.0));
    w
}

/// Particle 2 flies at the right wall (wall 1) at 10 m/s, 1 mm a step, its centroid 3.5 mm
/// from it: 2.5, 1.5, 0.5 mm after steps 1–3, 0.5 mm beyond after step 4, where the run stops.
#[test]
fn particle_through_a_wall_stops_with_escaped_at_that_step() {
    let mut w = discs_in_box(
        &feather(),
        1e-4,
        &[
            Vec2::new(5e-3, 5e-3),
            Vec2::new(10e-3, 5e-3),
            Vec2::new(30e-3 - 3.5e-3, 10e-3),
        ],
    );
    w.particles.vel[2] = Vec2::new(10.0, 0.0);
    for _ in 0..3 {
        w.step().unwrap();
    }
    assert!((w.walls[1].distance(w.particles.pos[2]) - 0.5e-3).abs() < 1e-12);
    let e = w.step().unwrap_err();
    assert_eq!(
        e,
        SimError::Escaped {
            step: 4,
            particle: 2,
            wall: 1
        }
    );
    assert_eq!(w.step_index, 4);
    let msg = e.to_string();
    assert!(
        msg.contains("step 4") && msg.contains("particle 2") && msg.contains("wall 1"),
        "{msg}"
    );
}

/// Particles 1 and 2 (particle 0 looks on) approach at 1 m/s each, 2.01 mm apart (a 10 µm
/// gap), Δt = 10 µs: far too large a step, or far too soft a spring, to stop them. The overlap
/// the contact of step s sees is δ = 2 × 10 µm × (s − 1) − 10 µm: 490 µm at step 26, 510 µm at
/// step 27, past the limit of half the half-width (R/2 = 500 µm).
#[test]
fn particles_driven_into_each_other_stop_with_runaway_overlap() {
    let mut w = discs_in_box(
        &feather(),
        1e-5,
        &[
            Vec2::new(5e-3, 5e-3),
            Vec2::new(10e-3, 10e-3),
            Vec2::new(10e-3 + 2.01e-3, 10e-3),
        ],
    );
    w.particles.vel[1] = Vec2::new(1.0, 0.0);
    w.particles.vel[2] = Vec2::new(-1.0, 0.0);
    assert_eq!(w.params.max_overlap_ratio, 0.5);
    for s in 1..=26 {
        w.step()
            .unwrap_or_else(|e| panic!("step {s} must still run: {e}"));
    }
    let e = w.step().unwrap_err();
    let SimError::RunawayOverlap {
        step,
        particle,
        ratio,
    } = e
    else {
        panic!("expected a runaway overlap, got {e}");
    };
    assert_eq!(step, 27);
    assert!(particle == 1 || particle == 2, "particle {particle}");
    assert!((ratio - 0.51).abs() < 1e-9, "depth / half-width {ratio}");
    let msg = e.to_string();
    assert!(
        msg.contains("step 27") && msg.contains("runaway overlap 0.510"),
        "{msg}"
    );
}

/// The overlap limit against the closed form of a linear collision: two discs meeting at
/// relative speed v with a spring k overlap at most δ_max = v/ω, ω = √(k/m*). A spring giving
/// δ_max = 0.4 R lets them bounce; one giving δ_max = 0.6 R stops the run where
/// δ(t) = δ_max sin ωt first exceeds R/2, at ωt = asin(5/6), ±1 step (ωΔt = 0.01).
#[test]
fn runaway_overlap_limit_matches_linear_collision_closed_form() {
    let v = 2.0;
    let mass = RHO * Polyarc::disc(R).unwrap().area();
    let mstar = mass / 2.0;
    for (dmax, runaway) in [(0.4 * R, false), (0.6 * R, true)] {
        let omega = v / dmax;
        let law = LawSpec::Linear(LinearSpringDashpot {
            normal_stiffness: mstar * omega * omega,
            tangential_stiffness: 0.0,
            normal_damping: 0.0,
            tangential_damping: 0.0,
        });
        let dt = 0.01 / omega;
        // touching at t = 0
        let mut w = discs_in_box(
            &law,
            dt,
            &[Vec2::new(10e-3, 10e-3), Vec2::new(10e-3 + 2.0 * R, 10e-3)],
        );
        w.particles.vel[0] = Vec2::new(0.5 * v, 0.0);
        w.particles.vel[1] = Vec2::new(-0.5 * v, 0.0);
        let half_period = (std::f64::consts::PI / omega / dt).ceil() as usize;
        let mut stop = None;
        for _ in 0..half_period + 20 {
            if let Err(e) = w.step() {
                stop = Some(e);
                break;
            }
        }
        if !runaway {
            assert!(stop.is_none(), "δ_max = 0.4 R: {:?}", stop);
            assert!(w.particles.vel[0].x < 0.0, "they bounced");
            continue;
        }
        let Some(SimError::RunawayOverlap { step, particle, .. }) = stop else {
            panic!("δ_max = 0.6 R must stop the run, got {stop:?}");
        };
        // the contact of step s sees the positions after s − 1 steps
        let predicted = (5.0f64 / 6.0).asin() / (omega * dt) + 1.0;
        assert!(
            (step as f64 - predicted).abs() <= 1.0,
            "stopped at step {step}, closed form {predicted:.1}"
        );
        assert!(particle < 2, "particle {particle}");
    }
}

/// A NaN injected after five clean steps stops the run in step 6, naming the particle and the
/// quantity: a velocity, a force (through the external load), or a position (through the spin,
/// which turns the angle into NaN).
#[test]
fn non_finite_state_stops_naming_particle_quantity_and_step() {
    let pos = [
        Vec2::new(5e-3, 5e-3),
        Vec2::new(10e-3, 5e-3),
        Vec2::new(15e-3, 5e-3),
    ];
    type Poke = fn(&mut World);
    let inject: [(Poke, &str); 3] = [
        (
            |w| w.particles.vel[1] = Vec2::new(0.0, f64::NAN),
            "velocity",
        ),
        (
            |w| w.particles.external_force[1] = Vec2::new(f64::INFINITY, 0.0),
            "force",
        ),
        (|w| w.particles.omega[1] = f64::NAN, "position"),
    ];
    for (poke, what) in inject {
        let mut w = discs_in_box(&feather(), 1e-5, &pos);
        for _ in 0..5 {
            w.step().unwrap();
        }
        poke(&mut w);
        let e = w.step().unwrap_err();
        assert_eq!(
            e,
            SimError::NonFinite {
                step: 6,
                particle: 1,
                what
            }
        );
    }
}

/// A small frictional pile: nine ovals in three rows, 0.05–0.35 mm apart, thrown down at
/// 0.3 m/s with the rows sheared past each other (±0.2 m/s), damped contacts (ζ = 0.3): after
/// 20 000 steps (14 ms) both particle pairs and particle–wall contacts hold tangential springs.
fn frictional_pile() -> (World, LawSpec) {
    const STEPS: usize = 20_000;
    let law = LawSpec::default().scaled(1.0, Some(0.3));
    let shapes = vec![oval(2e-3), oval(1.5e-3)];
    let mut w = World::new(shapes.clone(), law.build().unwrap(), settling_params());
    let mut probe = World::new(shapes, law.build().unwrap(), w.params.clone());
    probe.add_particle(1, Vec2::ZERO, 0.0, RHO);
    w.params.dt = 0.2 * probe.critical_time_step(0.01);
    for k in 0..9 {
        let (c, r) = ((k % 3) as f64, (k / 3) as f64);
        let i = w.add_particle(
            k % 2,
            Vec2::new(3.2e-3 + 6.5e-3 * c + 0.4e-3 * r, 1.05e-3 + 2.1e-3 * r),
            0.02 * k as f64,
            RHO,
        );
        w.particles.vel[i] = Vec2::new(0.2 * (1.0 - r), -0.3);
    }
    let mu = 0.3;
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), mu));
    w.add_wall(Wall::new(Vec2::new(20e-3, 0.0), Vec2::new(-1.0, 0.0), mu));
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(1.0, 0.0), mu));
    for _ in 0..STEPS {
        w.step().unwrap();
    }
    println!(
        "pile: dt = {:.3e} s, {} pair springs, {} wall springs, {} contacts",
        w.params.dt,
        w.state().pairs.len(),
        w.state().wall_history.len(),
        w.active_contacts()
    );
    (w, law)
}

fn rebuild(w: &World, law: &LawSpec, state: &WorldState) -> Result<World, String> {
    World::from_state(w.shapes.clone(), law.build().unwrap(), state).map_err(|e| e.to_string())
}

/// The continuation, bit for bit: the world rebuilt from its state and the original agree after
/// 3000 more steps. The springs matter: zeroing the pair springs or dropping the wall springs
/// of the saved state makes the continuation differ.
#[test]
fn state_round_trip_continues_bit_for_bit_springs_included() {
    let (mut a, law) = frictional_pile();
    let s = a.state();
    assert!(!s.pairs.is_empty() && !s.wall_history.is_empty(), "{s:?}");
    let mut b = rebuild(&a, &law, &s).unwrap();
    let mut no_pair_springs = s.clone();
    no_pair_springs
        .pair_history
        .iter_mut()
        .for_each(|h| *h = 0.0);
    let mut c = rebuild(&a, &law, &no_pair_springs).unwrap();
    let mut no_wall_springs = s.clone();
    no_wall_springs.wall_history.clear();
    let mut d = rebuild(&a, &law, &no_wall_springs).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
    for _ in 0..3000 {
        for w in [&mut a, &mut b, &mut c, &mut d] {
            w.step().unwrap();
        }
    }
    assert_eq!(a.state_hash(), b.state_hash(), "the continuation diverged");
    assert_eq!(a.time, b.time);
    assert_eq!(a.step_index, b.step_index);
    assert_ne!(
        a.state_hash(),
        c.state_hash(),
        "pair springs made no difference"
    );
    assert_ne!(
        a.state_hash(),
        d.state_hash(),
        "wall springs made no difference"
    );
}

#[test]
fn inconsistent_states_are_refused_naming_the_field() {
    let (w, law) = frictional_pile();
    let s = w.state();
    let n = s.particles.x.len();
    let refused = |t: &WorldState| match rebuild(&w, &law, t) {
        Ok(_) => panic!("an inconsistent state was accepted"),
        Err(e) => e,
    };
    // one entry short in each particle array
    type Field = fn(&mut WorldState) -> &mut dyn Pop;
    let fields: [(&str, Field); 11] = [
        ("x", |t| &mut t.particles.x),
        ("shape", |t| &mut t.particles.shape),
        ("y", |t| &mut t.particles.y),
        ("angle", |t| &mut t.particles.angle),
        ("vx", |t| &mut t.particles.vx),
        ("vy", |t| &mut t.particles.vy),
        ("omega", |t| &mut t.particles.omega),
        ("mass", |t| &mut t.particles.mass),
        ("inertia", |t| &mut t.particles.inertia),
        ("external_fx", |t| &mut t.particles.external_fx),
        ("external_fy", |t| &mut t.particles.external_fy),
    ];
    for (name, field) in fields {
        let mut t = s.clone();
        field(&mut t).pop_one();
        let e = refused(&t);
        let named = format!("particles.{name} has");
        let x_short = format!("particles.x has {}", n - 1);
        assert!(
            e.contains(&named) || (name == "x" && e.contains(&x_short)),
            "{name}: {e}"
        );
    }
    // a shape index past the shape list
    let mut t = s.clone();
    t.particles.shape[4] = 2;
    let e = refused(&t);
    assert!(
        e.contains("particle 4") && e.contains("shape 2") && e.contains("2 shapes"),
        "{e}"
    );
    // springs without pairs
    let mut t = s.clone();
    t.pair_history.push(1.0);
    let e = refused(&t);
    assert!(e.contains("pairs") && e.contains("pair_history"), "{e}");
    // a wall spring of a particle, or at a wall, that does not exist
    for (particle, wall) in [(n as u32, 0), (0, 3)] {
        let mut t = s.clone();
        t.wall_history.push(WallHistory {
            particle,
            wall,
            value: 1.0,
        });
        let e = refused(&t);
        assert!(
            e.contains("wall_history")
                && e.contains(&format!("particle {particle}"))
                && e.contains(&format!("wall {wall}")),
            "{e}"
        );
    }
    // the untouched state is accepted
    assert!(rebuild(&w, &law, &s).is_ok());
}

/// Removing the last entry of a particle array, whatever its element type.
trait Pop {
    fn pop_one(&mut self);
}
impl<T> Pop for Vec<T> {
    fn pop_one(&mut self) {
        self.pop().expect("a non-empty array");
    }
}

/// Regression (issue 15, "friction history survives adding particles"): `World::add_particle`
/// used to replace the neighbour list, so the next rebuild merged the tangential springs
/// against an empty list: every curtain of a pluviation wiped the static friction of the whole
/// deposit. A disc pressed against a heavy one by an external force with a tangential part
/// below the Coulomb limit holds it by its spring; adding a far-away particle must leave the
/// pair's spring, and so the two discs' motion, exactly as in a world without it.
#[test]
fn adding_a_particle_keeps_the_friction_springs_of_touching_pairs() {
    let make = || {
        let params = WorldParams {
            dt: 1.0,
            friction: 0.5,
            local_damping: 0.7,
            damping_mode: arcdem_core::dynamics::LocalDamping::All,
            ..Default::default()
        };
        let mut w = World::new(
            vec![Polyarc::disc(R).unwrap()],
            LawSpec::default().build().unwrap(),
            params,
        );
        w.add_particle_with_mass(0, Vec2::ZERO, 0.0, 1e6, 1e6);
        // B cannot spin (a disc pulled along a contact would otherwise roll round A until the
        // pull is normal to the contact)
        let m = RHO * std::f64::consts::PI * R * R;
        let b = w.add_particle_with_mass(0, Vec2::new(2.0 * R, 0.0), 0.0, m, 1e6);
        // pressed on A with 100 N/m, pulled along the contact with 20 N/m (μ = 0.5)
        w.particles.external_force[b] = Vec2::new(-100.0, 20.0);
        w.params.dt = 0.2 * w.critical_time_step(0.01);
        w
    };
    let spring = |w: &World| {
        let s = w.state();
        let k = s.pairs.iter().position(|p| *p == [0, 1]);
        k.map(|k| s.pair_history[k])
    };
    let (mut a, mut b) = (make(), make());
    for _ in 0..20_000 {
        a.step().unwrap();
        b.step().unwrap();
    }
    let held = spring(&a).expect("the discs touch");
    assert!(
        (held.abs() - 20.0).abs() < 1.0,
        "the spring holds the 20 N/m pull: {held}"
    );
    a.add_particle(0, Vec2::new(0.5, 0.5), 0.0, RHO);
    for _ in 0..10 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(
        spring(&a),
        spring(&b),
        "the spring must survive the insertion"
    );
    assert_eq!(a.particles.pos[1], b.particles.pos[1]);
}
