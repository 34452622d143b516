//! Dynamics: conservation laws in free collisions, restitution, sliding on an incline, a pile
//! at rest, and the stress servo.
mod common;
use arcdem_core::boundary::{AxisControl, Wall};
use arcdem_core::contact::law::{
    damping_ratio_for_restitution, LawSpec, LinearSpringDashpot, OverlapAreaLaw,
};
use arcdem_core::dynamics::LocalDamping;
use arcdem_core::math::Vec2;
use arcdem_core::shape::{EndArc, Oval, Polyarc};
use arcdem_core::{World, WorldParams};
use common::{oval, settling_params};

const RHO: f64 = 7800.0;

fn area_law(zeta: f64) -> LawSpec {
    LawSpec::OverlapArea(OverlapAreaLaw {
        damping_ratio: zeta,
        ..Default::default()
    })
}

fn momenta(w: &World) -> (Vec2, f64) {
    let p = &w.particles;
    let mut lin = Vec2::ZERO;
    let mut ang = 0.0;
    for i in 0..p.len() {
        lin += p.vel[i] * p.mass[i];
        ang += p.mass[i] * p.pos[i].cross(p.vel[i]) + p.inertia[i] * p.omega[i];
    }
    (lin, ang)
}

#[test]
fn free_oblique_collision_conserves_momentum_and_angular_momentum() {
    let params = WorldParams {
        dt: 2e-7,
        friction: 0.5774,
        ..Default::default()
    };
    let mut w = World::new(
        vec![oval(2e-3), oval(1e-3)],
        area_law(0.3).build().unwrap(),
        params,
    );
    let a = w.add_particle(0, Vec2::new(0.0, 0.0), 0.4, RHO);
    let b = w.add_particle(1, Vec2::new(3.2e-3, 0.8e-3), -0.7, RHO);
    w.particles.vel[a] = Vec2::new(0.3, 0.05);
    w.particles.vel[b] = Vec2::new(-0.4, -0.1);
    w.particles.omega[a] = 20.0;
    w.particles.omega[b] = -35.0;
    let (l0, h0) = momenta(&w);
    let mut touched = 0;
    for _ in 0..40_000 {
        w.step().unwrap();
        touched += w.active_contacts();
    }
    assert!(touched > 100, "the particles must collide");
    let (l1, h1) = momenta(&w);
    assert!(
        (l1 - l0).norm() <= 1e-12 * l0.norm().max(1e-3),
        "linear momentum {l0:?} → {l1:?}"
    );
    assert!(
        (h1 - h0).abs() <= 1e-10 * h0.abs().max(1e-6),
        "angular momentum {h0} → {h1}"
    );
}

/// Steps `w` `steps` times; returns the relative change of its kinetic energy and the number of
/// steps with a contact.
fn collide(w: &mut World, steps: usize) -> (f64, usize) {
    let e0 = w.kinetic_energy();
    let mut in_contact = 0;
    for _ in 0..steps {
        w.step().unwrap();
        in_contact += (w.active_contacts() > 0) as usize;
    }
    assert_eq!(w.active_contacts(), 0, "they must have separated");
    assert!(in_contact > 100, "they must have collided");
    (w.kinetic_energy() / e0 - 1.0, in_contact)
}

/// Without damping or friction the area law stores and gives back the collision's energy;
/// what the integrator loses is the error of central differences. They conserve not the energy
/// but a modified one, E (1 + O((ωΔt)²)), and leave an error O((ωΔt)²) after separation,
/// ω = π/T_c the contact's effective frequency (T_c its duration, here counted in steps:
/// ωΔt = π/n_c). Measured coefficients of (ωΔt)² over Δt = 0.5–4 × 10⁻⁷ s (n_c = 75–1450):
/// head-on at most 1/540 (1.0e-7 at Δt = 10⁻⁷, n_c = 300), oblique and spinning at most 1/42
/// (−1.8e-6 at n_c = 363), shrinking as Δt → 0 (the frictionless oval contact is conservative).
/// The bounds are (ωΔt)²/250 and (ωΔt)²/20: 4.4e-7 and 3.7e-6 at Δt = 10⁻⁷.
#[test]
fn elastic_collisions_conserve_energy_without_damping() {
    let params = WorldParams {
        dt: 1e-7,
        ..Default::default()
    };
    // head-on, symmetric
    let mut w = World::new(
        vec![oval(2e-3)],
        area_law(0.0).build().unwrap(),
        params.clone(),
    );
    let a = w.add_particle(0, Vec2::new(0.0, 0.0), 0.0, RHO);
    let b = w.add_particle(0, Vec2::new(4.5e-3, 0.0), 0.0, RHO);
    w.particles.vel[a] = Vec2::new(0.5, 0.0);
    w.particles.vel[b] = Vec2::new(-0.5, 0.0);
    let (de, n) = collide(&mut w, 20_000);
    let bound = (std::f64::consts::PI / n as f64).powi(2) / 250.0;
    println!("head-on: ΔE/E = {de:.3e} over {n} contact steps, bound {bound:.2e}");
    assert!(de.abs() < bound, "head-on ΔE/E = {de:e}, bound {bound:e}");
    assert!(w.particles.vel[a].x < 0.0, "A must bounce back");

    // oblique and spinning, frictionless
    let mut w = World::new(
        vec![oval(2e-3), oval(1e-3)],
        area_law(0.0).build().unwrap(),
        params,
    );
    let a = w.add_particle(0, Vec2::new(0.0, 0.0), 0.3, RHO);
    let b = w.add_particle(1, Vec2::new(3.4e-3, 1.0e-3), 1.1, RHO);
    w.particles.vel[a] = Vec2::new(0.4, 0.0);
    w.particles.vel[b] = Vec2::new(-0.4, 0.0);
    w.particles.omega[b] = 50.0;
    let (de, n) = collide(&mut w, 40_000);
    let bound = (std::f64::consts::PI / n as f64).powi(2) / 20.0;
    println!("oblique: ΔE/E = {de:.3e} over {n} contact steps, bound {bound:.2e}");
    assert!(de.abs() < bound, "oblique ΔE/E = {de:e}, bound {bound:e}");
}

#[test]
fn normal_impact_restitution_matches_dashpot_closed_form() {
    let (r, k) = (0.5e-3, 1e5);
    let d = Polyarc::disc(r).unwrap();
    let m = RHO * d.area();
    let mstar = m / 2.0;
    let omega0 = (k / mstar).sqrt();
    let omega_dt = 0.005;
    for &zeta in &[0.05, 0.2] {
        let gamma = 2.0 * zeta * omega0;
        let law = LawSpec::Linear(LinearSpringDashpot {
            normal_stiffness: k,
            tangential_stiffness: 0.0,
            normal_damping: gamma,
            tangential_damping: 0.0,
        });
        let params = WorldParams {
            dt: omega_dt / omega0,
            ..Default::default()
        };
        let mut w = World::new(vec![d.clone()], law.build().unwrap(), params);
        let a = w.add_particle(0, Vec2::new(0.0, 0.0), 0.0, RHO);
        let b = w.add_particle(0, Vec2::new(2.0 * r + 1e-6, 0.0), 0.0, RHO);
        w.particles.vel[a] = Vec2::new(0.1, 0.0);
        w.particles.vel[b] = Vec2::new(-0.1, 0.0);
        for _ in 0..4000 {
            w.step().unwrap();
        }
        let e = (w.particles.vel[b].x - w.particles.vel[a].x) / 0.2;
        // δ(t) = (v0/ω_d) e^{−ζω0 t} sin ω_d t; without tension the contact ends where
        // k δ + m*γ δ' = 0, i.e. tan ω_d t* = −2ζ√(1−ζ²)/(1−2ζ²) (Schwager & Pöschel 2007),
        // and e = e^{−ζω0 t*} |cos ω_d t* − ζ/√(1−ζ²) sin ω_d t*|.
        let sq = (1.0 - zeta * zeta).sqrt();
        let wd = omega0 * sq;
        let phase = std::f64::consts::PI - (2.0 * zeta * sq / (1.0 - 2.0 * zeta * zeta)).atan();
        let tstar = phase / wd;
        let closed = (-zeta * omega0 * tstar).exp() * (phase.cos() - zeta / sq * phase.sin()).abs();
        // the dashpot acts on the velocity of the last half step, a lag of Δt/2: a first-order
        // error O(ζω0Δt) in e. Measured e/closed − 1 = −0.50 ζω0Δt (ζ = 0.05) and −0.68 ζω0Δt
        // (ζ = 0.2) at ω0Δt = 0.005; the bound is 1.5 ζω0Δt.
        let err = e / closed - 1.0;
        println!(
            "ζ = {zeta}: e/closed − 1 = {err:.3e} = {:.3} ζω0Δt",
            err / (zeta * omega_dt)
        );
        assert!(
            err.abs() < 1.5 * zeta * omega_dt,
            "ζ = {zeta}: e = {e}, closed form {closed}"
        );
        // the classic formula (contact ending at δ = 0) is the lower bound
        let classic = (-zeta * std::f64::consts::PI / sq).exp();
        assert!(e > classic);
        assert!((damping_ratio_for_restitution(classic) - zeta).abs() < 1e-12);
    }
}

/// An oval on a frictional floor under gravity tilted by `incline` (≡ an inclined wall).
/// It starts at its rolled equilibrium — the line from the contact to the centroid parallel to
/// gravity: tan θ = h sin ψ / (r2 − h cos ψ), h = r2 − b — so that it neither rocks nor rolls.
/// Returns (velocity along the slope at t = 0.1 s, at 0.2 s, spin at 0.2 s).
fn incline_run(incline_deg: f64) -> (f64, f64, f64) {
    let mu = 10f64.to_radians().tan();
    let o = Oval::new(2e-3, 1e-3, EndArc::AreaPreserving).unwrap();
    let (r2, h) = (o.r2, o.h());
    let th = incline_deg.to_radians();
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let psi = 0.5 * (lo + hi);
        if h * psi.sin() / (r2 - h * psi.cos()) < th.tan() {
            lo = psi;
        } else {
            hi = psi;
        }
    }
    let psi = -0.5 * (lo + hi);
    let params = WorldParams {
        dt: 1e-6,
        gravity: Vec2::new(9.81 * th.sin(), -9.81 * th.cos()),
        ..Default::default()
    };
    let mut w = World::new(
        vec![o.polyarc().unwrap()],
        area_law(0.5).build().unwrap(),
        params,
    );
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), mu));
    let centre = Vec2::new(0.0, r2 - 1.4e-8);
    let i = w.add_particle(0, centre + Vec2::new(0.0, -h).rotate(psi), psi, RHO);
    let n = (0.1 / w.params.dt) as usize;
    for _ in 0..n {
        w.step().unwrap();
    }
    let v1 = w.particles.vel[i].x;
    for _ in 0..n {
        w.step().unwrap();
    }
    (v1, w.particles.vel[i].x, w.particles.omega[i])
}

#[test]
fn oval_slides_on_incline_exactly_above_wall_friction_angle() {
    // sticking, only the contact springs' elastic creep moves it: measured |v| = 0.8e-6 and
    // 1.3e-6 m/s, ω = 1.3e-3 rad/s; bounds 3e-6 m/s and 3e-3 rad/s (were 1e-4 and 0.1)
    let (v1, v2, spin) = incline_run(9.5);
    println!("stick: v = {v1:.2e}, {v2:.2e} m/s, ω = {spin:.2e} rad/s");
    assert!(
        v1.abs() < 3e-6 && v2.abs() < 3e-6 && spin.abs() < 3e-3,
        "at 9.5° the oval must stick, v = {v1}, {v2}, ω = {spin}"
    );
    let (v1, v2, spin) = incline_run(10.5);
    let th = 10.5f64.to_radians();
    let acc = 9.81 * (th.sin() - 10f64.to_radians().tan() * th.cos());
    let measured = (v2 - v1) / 0.1;
    // rigid sliding is exact; what is left is the rocking on the contact springs, measured
    // −2.25e-4 (the bound was 2e-2)
    println!(
        "slide: a/closed − 1 = {:.2e}, ω = {spin:.2e}",
        measured / acc - 1.0
    );
    assert!(
        (measured / acc - 1.0).abs() < 5e-4,
        "sliding acceleration {measured}, closed form g(sin θ − μ cos θ) = {acc}"
    );
    assert!(
        spin.abs() < 1.0,
        "a sliding oval does not roll (small rocking only, measured 0.42 rad/s), ω = {spin}"
    );
}

fn box_walls(w: &mut World, width: f64, height: f64, mu: f64) {
    w.add_wall(Wall::new(Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0), mu));
    w.add_wall(Wall::new(Vec2::new(width, 0.0), Vec2::new(-1.0, 0.0), mu));
    w.add_wall(Wall::new(Vec2::new(0.0, height), Vec2::new(0.0, -1.0), mu));
    w.add_wall(Wall::new(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), mu));
}

/// Ovals on a loose lattice in a box, ready to fall.
pub fn oval_rain(cols: usize, rows: usize) -> World {
    let shapes = vec![oval(2e-3), oval(1.5e-3), oval(1.2e-3)];
    let mut w = World::new(shapes, area_law(0.3).build().unwrap(), settling_params());
    let pitch = 4.4e-3;
    for r in 0..rows {
        for c in 0..cols {
            let k = r * cols + c;
            let shape = [0, 1, 2, 2][k % 4];
            let x = pitch * (c as f64 + 0.6) + if r % 2 == 0 { 0.0 } else { 0.3e-3 };
            w.add_particle(
                shape,
                Vec2::new(x, pitch * (r as f64 + 0.6)),
                0.7 * k as f64,
                RHO,
            );
        }
    }
    box_walls(
        &mut w,
        pitch * (cols as f64 + 0.2),
        pitch * (rows as f64 + 3.0),
        10f64.to_radians().tan(),
    );
    w
}

#[test]
fn pile_of_ovals_comes_to_rest_under_gravity() {
    // The pile settles through a few avalanches whose timing depends on the last bits of the
    // arithmetic (a change of round-off moved the last one from 0.3 s to 0.6 s): it must be at
    // rest — kinetic energy per particle tiny against its potential energy per mm of height,
    // unbalanced force under 1 % — at five checks in a row, 0.05 s apart (0.2 s of calm, longer
    // than the quiet spell before the last avalanche), within 1.2 s.
    let mut w = oval_rain(8, 6);
    w.params.dt = 0.2 * w.critical_time_step(0.01);
    let n = w.particles.len() as f64;
    let m: f64 = w.particles.mass.iter().sum::<f64>() / n;
    let check = (0.05 / w.params.dt) as usize;
    let at_rest = |w: &World| {
        w.kinetic_energy() / n < 1e-4 * m * 9.81 * 1e-3 && w.unbalanced_force_ratio() < 0.01
    };
    let mut calm = 0;
    while calm < 5 {
        for _ in 0..check {
            w.step().unwrap();
        }
        calm = if at_rest(&w) { calm + 1 } else { 0 };
        assert!(
            w.time < 1.2,
            "not at rest by 1.2 s: KE per particle {}, unbalanced ratio {}",
            w.kinetic_energy() / n,
            w.unbalanced_force_ratio()
        );
    }
    // at rest the floor carries the whole weight
    let weight: f64 = w.particles.mass.iter().sum::<f64>() * 9.81;
    assert!((w.walls[0].normal_force() / weight - 1.0).abs() < 0.01);
    let z = 2.0 * w.active_contacts() as f64 / n;
    assert!(z > 2.0, "coordination {z}");
}

#[test]
fn stress_servo_holds_target_force() {
    // an oval squeezed between a fixed floor and a servo-controlled lid, no gravity
    let o = oval(2e-3);
    let params = WorldParams {
        dt: 2e-7,
        local_damping: 0.7,
        damping_mode: LocalDamping::All,
        ..Default::default()
    };
    let mut w = World::new(vec![o], area_law(0.3).build().unwrap(), params);
    w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.2));
    let lid = w.add_wall(Wall::new(
        Vec2::new(0.0, 2.05e-3),
        Vec2::new(0.0, -1.0),
        0.2,
    ));
    w.add_particle(0, Vec2::new(0.0, 1e-3), 0.0, RHO);
    let target = 200.0; // N/m
    w.walls[lid].normal_control = AxisControl::Servo {
        target,
        relaxation: 0.5,
        max_speed: 0.05,
        memory: 0.0,
    };
    for _ in 0..50_000 {
        w.step().unwrap();
    }
    let f = w.walls[lid].normal_force();
    assert!(
        (f / target - 1.0).abs() < 0.005,
        "lid force {f} vs target {target}"
    );
    assert!(
        (w.walls[0].normal_force() / target - 1.0).abs() < 0.005,
        "floor carries the same force"
    );
    assert!(w.walls[lid].velocity.norm() < 1e-4);
}

#[test]
fn local_damping_power_of_a_falling_oval_is_alpha_m_g_v() {
    // a free oval under gravity with local damping α on every particle: the unbalanced force is
    // m g, the damped acceleration (1 − α) g, and the damping dissipates α m g |v|
    let alpha = 0.4;
    let g = 9.81;
    let params = WorldParams {
        dt: 1e-5,
        gravity: Vec2::new(0.0, -g),
        local_damping: alpha,
        damping_mode: LocalDamping::All,
        ..Default::default()
    };
    let mut w = World::new(vec![oval(2e-3)], area_law(0.0).build().unwrap(), params);
    w.add_particle(0, Vec2::ZERO, 0.3, RHO);
    let m = w.particles.mass[0];
    for _ in 0..1000 {
        w.step().unwrap();
    }
    let v = w.particles.vel[0].y;
    // the first step starts at rest (sign(v) = 0: undamped), the other 999 are damped
    let expected = -g * 1e-5 * (1.0 + (1.0 - alpha) * 999.0);
    assert!((v / expected - 1.0).abs() < 1e-9, "v = {v} vs {expected}");
    let p = w.local_damping_power();
    assert!(
        (p / (alpha * m * g * v.abs()) - 1.0).abs() < 1e-9,
        "P = {p}"
    );
    assert_eq!(w.wall_power(), 0.0);
    // undamped, nothing is dissipated
    w.params.local_damping = 0.0;
    assert_eq!(w.local_damping_power(), 0.0);
}
