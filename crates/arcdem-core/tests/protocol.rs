//! The test protocols on small specimens: pluviation bedding, tilt and trim, consolidation to
//! σ3, biaxial shearing (servo, force balance, Rigid A vs B, φp), and exact save/resume.
//!
//! Why one file of ~600 lines: the tests share one pluviated pack and one consolidated
//! specimen (`OnceLock`), and every integration-test file is its own process, so a split would
//! pour the pack once per file (about 15 s each).
mod common;
use arcdem_core::boundary::AxisControl;
use arcdem_core::contact::law::LawSpec;
use arcdem_core::dynamics::LocalDamping;
use arcdem_core::measure::{
    contact_stress, friction_angle, mean_stress, orientation_fabric, WallStresses, BOTTOM, LEFT,
    RIGHT, TOP,
};
use arcdem_core::protocol::specimen::{self, Rect};
use arcdem_core::protocol::*;
use arcdem_core::world::WorldState;
use arcdem_core::{Vec2, World, WorldParams};
use common::pluviation_params;
use std::sync::OnceLock;

/// Two sizes of 1:2 ovals (major axes 4 and 3 mm), steel: big enough for a large time step.
fn mix() -> ParticleMix {
    ParticleMix::ovals(&[4e-3, 3e-3], 0.5, &[1.0, 1.0], 7800.0)
}

const WIDTH: f64 = 0.045;

/// One pluviated pack shared by the tests of this file.
fn pack() -> &'static World {
    static PACK: OnceLock<World> = OnceLock::new();
    PACK.get_or_init(|| {
        let m = mix();
        let params = PluviationParams {
            max_time: 3.0,
            seed: 7,
            // poured at 1 % of the test's stiffness, then brought to it at rest
            stiffen_to: Some(arcdem_core::protocol::pluviation::Stiffening {
                law: LawSpec::default(),
                from_scale: 0.01,
                damping_ratio: 0.3,
                duration: 0.02,
            }),
            ..pluviation_params(500, WIDTH)
        };
        let law = LawSpec::default().scaled(0.01, Some(0.3));
        let (mut pl, mut w) =
            Pluviation::start(params, &m, m.shapes().unwrap(), &law, 0.25).unwrap();
        while pl.phase != PluviationPhase::Done {
            pl.advance(&mut w, m.density, 10_000).unwrap();
        }
        assert!(pl.settled, "the test pack did not settle");
        w
    })
}

fn test_params(pack: &World) -> WorldParams {
    WorldParams {
        gravity: Vec2::ZERO,
        dt: 1.0,
        local_damping: 0.7,
        damping_mode: LocalDamping::All,
        friction: 30f64.to_radians().tan(),
        skin: pack.params.skin,
        max_overlap_ratio: 0.5,
        damping_frame: Default::default(),
        ..WorldParams::default()
    }
}

fn trimmed(tilt: f64, size: f64) -> World {
    let p = pack();
    let law = LawSpec::default();
    let trim = specimen::Trim {
        tilt,
        width: size,
        height: size,
        wall_friction: 10f64.to_radians().tan(),
    };
    let centre = specimen::place(&specimen::FreeSurface::of(p, WIDTH), 0.004, &trim).unwrap();
    let mut w =
        specimen::tilt_and_trim(p, centre, &trim, law.build().unwrap(), test_params(p)).unwrap();
    let mut probe = World::new(w.shapes.clone(), law.build().unwrap(), w.params.clone());
    probe.add_particle(1, Vec2::ZERO, 0.0, 7800.0);
    w.params.dt = 0.25 * probe.critical_time_step(0.01);
    w
}

/// One consolidated specimen (δ = 0, 100 kPa) shared by the shearing tests.
fn consolidated() -> &'static (World, Consolidation) {
    static SPEC: OnceLock<(World, Consolidation)> = OnceLock::new();
    SPEC.get_or_init(|| {
        let mut w = trimmed(0.0, 0.03);
        let params = ConsolidationParams {
            pressure: 1e5,
            target_void_ratio: 0.21,
            void_ratio_tolerance: 0.03,
            compaction_friction: 0.0,
            friction: 30f64.to_radians().tan(),
            wall_friction: 10f64.to_radians().tan(),
            stress_tolerance: 0.005,
            unbalanced_ratio: 1e-3,
            max_mean_speed: 1e-3,
            max_wall_speed: 0.05,
            relaxation: 0.5,
            local_damping: 0.7,
            max_time: 1.0,
            check_every: 100,
        };
        let mut c = Consolidation::start(params, &mut w);
        while c.phase != ConsolidationPhase::Done {
            c.advance(&mut w, 10_000).unwrap();
        }
        (w, c)
    })
}

#[test]
fn pluviated_pack_has_a_horizontal_bedding_plane() {
    let p = pack();
    let all: Vec<usize> = (0..p.particles.len()).collect();
    let f = orientation_fabric(p, &all);
    // random initial orientations (Δ ≈ 1/√N ≈ 0.04) end preferentially horizontal
    assert!(f.magnitude > 0.15, "fabric magnitude {}", f.magnitude);
    assert!(
        f.direction.to_degrees().abs() < 10.0,
        "mean direction {}°",
        f.direction.to_degrees()
    );
    // at rest: the walls carry the weight, Σ_w F_w,y = −W (F_w the particles' force on wall w).
    // The side walls' friction is signed: the pack rises a little as its contacts are stiffened
    // (the overlaps shrink), so the walls' friction ends up pulling the grains down and the
    // floor carries more than the weight (1.45 W measured here), which an |F_y| sum would
    // miss.
    let weight: f64 = p.particles.mass.iter().sum::<f64>() * 9.81;
    let floor = -p.walls.iter().map(|w| w.force.y).sum::<f64>();
    assert!(
        (floor - weight).abs() < 0.02 * weight,
        "walls carry {floor}, weight {weight}"
    );
}

/// A synthetic anisotropic "pack" (lattice, orientations around 0° ± 25°) for the geometry of
/// tilt and trim, with enough particles that the fabric direction is sharp.
fn lattice_pack() -> World {
    let m = mix();
    let mut w = World::new(
        m.shapes().unwrap(),
        LawSpec::default().build().unwrap(),
        WorldParams::default(),
    );
    let mut k = 0u64;
    for iy in 0..100 {
        for ix in 0..60 {
            k = k
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (k >> 11) as f64 / (1u64 << 53) as f64;
            let th = (u - 0.5) * 50f64.to_radians();
            w.add_particle(
                ix % 2,
                Vec2::new(0.0025 + 0.005 * ix as f64, 0.0025 + 0.005 * iy as f64),
                th,
                7800.0,
            );
        }
    }
    w
}

#[test]
fn tilting_turns_the_bedding_plane_by_delta() {
    let p = lattice_pack();
    let region = Rect {
        x0: 0.0,
        y0: 0.0,
        x1: 0.3,
        y1: 0.5,
    };
    for delta in [0.0f64, 30.0, 45.0, 60.0, 90.0] {
        let d = delta.to_radians();
        let trim = specimen::Trim {
            tilt: d,
            width: 0.12,
            height: 0.24,
            wall_friction: 0.1,
        };
        let w = specimen::tilt_and_trim(
            &p,
            region.centre(),
            &trim,
            LawSpec::default().build().unwrap(),
            WorldParams::default(),
        )
        .unwrap();
        let all: Vec<usize> = (0..w.particles.len()).collect();
        let f = orientation_fabric(&w, &all);
        let err = (f.direction - d + std::f64::consts::FRAC_PI_2).rem_euclid(std::f64::consts::PI)
            - std::f64::consts::FRAC_PI_2;
        assert!(
            err.to_degrees().abs() < 2.0,
            "δ = {delta}°: fabric at {}°",
            f.direction.to_degrees()
        );
        assert!(w.particles.len() > 1000);
        // the walls enclose every particle and touch none (placed at the outer extents)
        for i in 0..w.particles.len() {
            for wall in &w.walls {
                let s = &w.shapes[w.particles.shape[i] as usize];
                let reach = s.support((-wall.normal).angle() - w.particles.angle[i]);
                assert!(
                    wall.distance(w.particles.pos[i]) >= reach,
                    "particle {i} crosses a wall"
                );
            }
        }
        let ws = WallStresses::of(&w);
        assert!(ws.width <= 0.12 + 0.004 && ws.height <= 0.24 + 0.004);
    }
    // too large for the region at 45°: a clear error before any physics
    let e = specimen::check_fits(
        &Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 0.25,
            y1: 0.25,
        },
        45f64.to_radians(),
        0.12,
        0.24,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("needs a 254.6 × 254.6 mm region"),
        "{e}"
    );
}

#[test]
fn consolidation_ends_at_sigma3_on_every_wall() {
    let (w, c) = consolidated();
    assert!(c.converged, "consolidation did not converge");
    let ws = WallStresses::of(w);
    for (k, s) in ws.wall.iter().enumerate() {
        assert!((s - 1e5).abs() < 0.005 * 1e5, "wall {k}: {s} Pa");
    }
    let q = c.equilibrium(w);
    assert!(q.unbalanced_ratio < 1e-3);
    assert!(
        (q.void_ratio - 0.21).abs() <= 0.03,
        "void ratio {}",
        q.void_ratio
    );
    // friction was restored after compaction
    assert!((w.params.friction - 30f64.to_radians().tan()).abs() < 1e-15);
}

fn shear(boundary: Boundary, strain: f64) -> (World, Biaxial) {
    shear_with_ramp(boundary, strain, 0.0)
}

/// The shear of the consolidated specimen: σ3 = 100 kPa at I = 10⁻³, the paper's frictions.
fn shear_params(boundary: Boundary, strain: f64, ramp_strain: f64, record: f64) -> BiaxialParams {
    let m = mix();
    BiaxialParams {
        ramp_strain,
        boundary,
        pressure: 1e5,
        max_axial_strain: strain,
        strain_rate: BiaxialParams::strain_rate_for(1e-3, 1e5, 7800.0, m.mean_size().unwrap()),
        relaxation: 0.5,
        local_damping: 0.7,
        record_strain: record,
        mean_size: m.mean_size().unwrap(),
        density: 7800.0,
        friction: 30f64.to_radians().tan(),
        wall_friction: 10f64.to_radians().tan(),
        flexible: Default::default(),
        masks: Default::default(),
        snapshot_strain: 0.0,
    }
}

/// A fresh world continuing the shared consolidated specimen bit for bit.
fn consolidated_copy() -> World {
    let (w0, _) = consolidated();
    World::from_state(
        mix().shapes().unwrap(),
        LawSpec::default().build().unwrap(),
        &w0.state(),
    )
    .unwrap()
}

fn shear_with_ramp(boundary: Boundary, strain: f64, ramp_strain: f64) -> (World, Biaxial) {
    let mut w = consolidated_copy();
    let params = shear_params(boundary, strain, ramp_strain, 0.002);
    let mut b = Biaxial::start(params, &mut w).unwrap();
    while !b.done {
        b.advance(&mut w, 10_000).unwrap();
    }
    (w, b)
}

#[test]
fn shearing_holds_sigma3_balances_forces_and_reads_phi() {
    for boundary in [Boundary::RigidA, Boundary::RigidB] {
        let (w, b) = shear(boundary, 0.03);
        assert!(b.records.len() >= 15);
        // the servo holds σ3. It sets the lateral walls' speed every step from the force error
        // (gain α/(K_c Δt), with a learned feed-forward that removes the lag of a wall that has
        // to keep moving), so a record is off only by what the wall force changes within the
        // servo's response of ~1/α steps. Contacts do not step that force: they are made and
        // lost at zero overlap and load continuously (F_n ∝ A), so the old reasoning, one of the
        // 5–7 contacts per lateral wall being ~15 % of its force, does not apply at I = 1e-3.
        // Measured (150 particles): mean 0.16 % / 0.14 %, worst 0.55 % / 0.30 % (Rigid A / B;
        // the 676-particle default run of docs/validation.md: 0.52 % at every record). Bounds: 0.4 %, 1.2 %.
        let errs: Vec<f64> = b.records[2..]
            .iter()
            .map(|r| (r.sigma3 - 1e5).abs() / 1e5)
            .collect();
        let mean = errs.iter().sum::<f64>() / errs.len() as f64;
        let worst = errs.iter().copied().fold(0.0, f64::max);
        println!("{boundary:?}: σ3 error mean {mean:.2e}, worst {worst:.2e}");
        assert!(
            mean < 0.004 && worst < 0.012,
            "{boundary:?}: σ3 error mean {mean}, worst {worst}"
        );
        // quasi-static: on average over the records the walls' forces on the particles cancel
        // (vertically: platen normals and lateral friction; horizontally: lateral normals and
        // platen friction), to 1.5 % of the axial force (the absolute-velocity damping artefact
        // was 6.5 %; measured now: 0.60 % / 0.72 % vertically, 0.003 % / 0.19 % horizontally,
        // Rigid A / B: the mean inertial and damping forces of the specimen)
        let rec = &b.records[1..];
        let (mut fx, mut fy, mut scale) = (0.0, 0.0, 0.0);
        for r in rec {
            let [sb, st, sl, sr] = r.wall_stress;
            let [tb, tt, tl, tr] = r.wall_shear;
            fy += (sb - st) * r.width - tl + tr;
            // the walls' forces on the particles: the platens' tangents are −x (bottom) and +x
            // (top), so the bottom's friction on the particles is +tb along x, the top's −tt
            fx += (sl - sr) * r.height + tb - tt;
            scale += r.sigma1 * r.width;
        }
        println!(
            "{boundary:?}: mean net wall force ({:.2e}, {:.2e}) × the axial",
            fx / scale,
            fy / scale
        );
        assert!(
            fx.abs() < 0.015 * scale && fy.abs() < 0.015 * scale,
            "{boundary:?}: mean net wall force ({fx}, {fy}) vs {scale}"
        );
        // loading: the bottom platen moved up at v, the top stayed
        let h = WallStresses::of(&w).height;
        assert!(((b.h0 - h) / b.h0 - 0.03).abs() < 1e-3);
        let rise = w.walls[BOTTOM].velocity.y;
        assert!((rise - b.platen_speed).abs() < 1e-12 * b.platen_speed.max(1.0));
        assert_eq!(w.walls[TOP].velocity.y, 0.0);
        match boundary {
            // Rigid A: the laterals ride up with the bottom platen
            Boundary::RigidA => {
                assert!((w.walls[LEFT].velocity.y - b.platen_speed).abs() < 1e-12);
                assert!((w.walls[RIGHT].velocity.y - b.platen_speed).abs() < 1e-12);
            }
            // Rigid B: the laterals are free vertically: on average no vertical force on them. The
            // tangential servo drives F_t to 0 every step and learns the wall's mean speed, so
            // only its lag is left: measured 1.3e-5 / 1.6e-4 (left / right) of the normal force
            // on the pre-stressed specimen, 2.7e-4 / 4.2e-4 on the stiffened one (issue 15);
            // the bound is 1e-3 (was 2e-2)
            Boundary::RigidB => {
                for (k, side) in [(2, "left"), (3, "right")] {
                    let shear: f64 = rec.iter().map(|r| r.wall_shear[k]).sum::<f64>();
                    let normal: f64 = rec.iter().map(|r| r.wall_stress[k] * r.height).sum::<f64>();
                    println!("{side}: mean shear / normal {:.2e}", shear / normal);
                    assert!(
                        shear.abs() < 1e-3 * normal,
                        "{side}: mean shear {shear} vs normal {normal}"
                    );
                }
            }
            Boundary::Flexible => unreachable!("the membrane has its own test"),
        }
        // contraction first, and a peak that obeys sin φ = (R − 1)/(R + 1)
        let early: Vec<f64> = b
            .records
            .iter()
            .take(6)
            .map(|r| r.volumetric_strain)
            .collect();
        assert!(
            early.iter().any(|&e| e > 0.0),
            "{boundary:?}: no contraction at the start: εv = {early:?}"
        );
        // the peak: measured R = 4.62 / 4.81 (φp = 40.1° / 41.0°, Rigid A / B), docs/validation.md's
        // 656–676-particle runs under the same damping 40.0–44.4°. The peak of a small specimen
        // is one stick-slip event: ±1.5° between runs at 658 particles, so about ±3° at 150
        // (scatter ∝ 1/√N). The band φp = 34°–47° (R = 3.5–6.4) is twice that around the
        // measured peaks: a change that costs (or adds) 6° of peak strength falls out of it.
        let (_, r) = b.peak().unwrap();
        println!(
            "{boundary:?}: peak ratio {r:.3}, φp = {:.2}°, smoothed {:?}",
            b.peak_friction_angle().unwrap().to_degrees(),
            b.smoothed_peak(0.01)
        );
        // The raw peak is one stick-slip event: a change of round-off alone (issue 16's series
        // for the arc segments and the precomputed arc bounds, the same contact geometry to
        // 10⁻¹³) moved it from 4.81 to 6.46 for Rigid B (41.0° → 47.0°, smoothed 5.80), so the
        // band applies to the smoothed peak below and the raw one only has to be a plausible
        // granular peak (φ < 50°).
        assert!(r > 3.5 && r < 7.55, "{boundary:?}: peak ratio {r}");
        let phi = b.peak_friction_angle().unwrap();
        assert!((phi.sin() - (r - 1.0) / (r + 1.0)).abs() < 1e-12);
        // the smoothed peak: a window of 0 is the raw peak; a running mean never exceeds it and
        // is the mean of the records within the window around its record
        assert_eq!(b.smoothed_peak(0.0), b.peak());
        let (ks, rs) = b.smoothed_peak(0.01).unwrap();
        assert!(
            rs <= r && rs > 3.5 && rs < 6.4,
            "{boundary:?}: smoothed peak {rs} vs {r}"
        );
        let e = b.records[ks].axial_strain;
        let near: Vec<f64> = b.records[1..]
            .iter()
            .filter(|x| (x.axial_strain - e).abs() <= 0.005 + 1e-12)
            .map(|x| x.stress_ratio)
            .collect();
        assert!(near.len() >= 3);
        assert!((near.iter().sum::<f64>() / near.len() as f64 - rs).abs() < 1e-12);
        // local damping dissipates a part, never more than all, of the power the walls put in
        let d: Vec<f64> = rec.iter().map(|x| x.damping_power_ratio).collect();
        assert!(
            d.iter().all(|&x| (0.0..1.0).contains(&x)) && d.iter().any(|&x| x > 0.0),
            "{boundary:?}: damping power ratios {d:?}"
        );
    }
    assert!((friction_angle(3.0).to_degrees() - 30.0).abs() < 1e-12);
    assert!((friction_angle(5.828427124746191).to_degrees() - 45.0).abs() < 1e-9);
}

#[test]
fn saved_state_round_trips_and_resumes_bit_for_bit() {
    let (w0, _) = consolidated();
    let m = mix();
    let build = |s: &WorldState| {
        World::from_state(m.shapes().unwrap(), LawSpec::default().build().unwrap(), s).unwrap()
    };
    let mut a = build(&w0.state());
    let params = BiaxialParams {
        ramp_strain: 0.0,
        boundary: Boundary::RigidA,
        pressure: 1e5,
        max_axial_strain: 0.01,
        strain_rate: 5.0,
        relaxation: 0.5,
        local_damping: 0.7,
        record_strain: 0.001,
        mean_size: 3.5e-3,
        density: 7800.0,
        friction: 0.5,
        wall_friction: 0.2,
        flexible: Default::default(),
        masks: Default::default(),
        snapshot_strain: 0.0,
    };
    let mut ba = Biaxial::start(params, &mut a).unwrap();
    ba.advance(&mut a, 3000).unwrap();
    // save: JSON text of the world and the stage, read back
    let text = serde_json::to_string(&(a.state(), &ba)).unwrap();
    let (state, bb): (WorldState, Biaxial) = serde_json::from_str(&text).unwrap();
    // (the walls' last-step resultants are not saved: they are recomputed before use)
    assert_eq!(
        serde_json::to_string(&(&state, &bb)).unwrap(),
        text,
        "bytes round trip"
    );
    assert_eq!(state.particles, a.state().particles, "particles round trip");
    assert_eq!(bb.records, ba.records, "stage round trip");
    let mut b = build(&state);
    // a world rebuilt from the file saves to the same bytes again
    assert_eq!(
        serde_json::to_string(&b.state()).unwrap(),
        serde_json::to_string(&state).unwrap(),
        "load → save changed the file"
    );
    let mut bb = bb;
    assert_eq!(a.state_hash(), b.state_hash());
    ba.advance(&mut a, 4000).unwrap();
    bb.advance(&mut b, 4000).unwrap();
    assert_eq!(a.state_hash(), b.state_hash(), "resumed run diverged");
    assert_eq!(ba.records, bb.records);
    // the servo controls survived the trip
    assert!(matches!(
        b.walls[LEFT].normal_control,
        AxisControl::Servo { .. }
    ));
}

/// The platen speeds up from rest along the smoothstep s(x) = x²(3 − 2x): it covers the ramp
/// strain ε_r = ½ v t_r / H0 during the ramp, then runs at full speed; in Rigid A the laterals
/// follow it.
#[test]
fn platen_ramp_starts_from_rest_and_covers_the_ramp_strain() {
    let ramp = 0.004;
    let (w, b) = shear_with_ramp(Boundary::RigidA, 0.012, ramp);
    assert!(b.ramp_time > 0.0);
    assert!(
        (b.ramp_time - 2.0 * ramp * b.h0 / b.platen_speed).abs() < 1e-12 * b.ramp_time,
        "t_r = {}",
        b.ramp_time
    );
    // the record at the end of the ramp: strain ε_r (to the step), speed fraction 1
    let at_end = b
        .records
        .iter()
        .find(|r| r.time >= b.ramp_time)
        .expect("a record after the ramp");
    let before = b
        .records
        .iter()
        .rev()
        .find(|r| r.time < b.ramp_time)
        .unwrap();
    // strain at t_r from the two records around it: the platen runs at v after the ramp
    let eps_tr = at_end.axial_strain - (at_end.time - b.ramp_time) * b.platen_speed / b.h0;
    assert!(
        (eps_tr - ramp).abs() < 0.01 * ramp,
        "strain at the end of the ramp {eps_tr} vs {ramp}"
    );
    assert!(before.axial_strain < ramp);
    // the first record (one step in) has almost no strain rate: I far below the target
    assert!(b.records[0].inertial_number < 1e-3 * 1e-2);
    // after the ramp every wall speed is the full one
    assert!((b.speed_fraction(&w) - 1.0).abs() < 1e-15);
    let (bottom, left, right) = (&w.walls[0], &w.walls[2], &w.walls[3]);
    assert_eq!(
        bottom.normal_control,
        AxisControl::Velocity {
            speed: b.platen_speed
        }
    );
    assert_eq!(
        left.tangential_control,
        AxisControl::Velocity {
            speed: b.platen_speed
        }
    );
    assert_eq!(
        right.tangential_control,
        AxisControl::Velocity {
            speed: -b.platen_speed
        }
    );
}

/// The mix's description (used in the error for a saved file of other grains) is in the
/// config's terms: full axes in mm, number ratio, density.
#[test]
fn mix_description_uses_config_units() {
    assert_eq!(
        ParticleMix::paper().describe(),
        "oval 4×2, oval 2×1, oval 1×0.5 mm in the number ratio 1:1:2, 7800 kg/m³"
    );
    let discs = ParticleMix::ovals(&[3e-3], 1.0, &[1.0], 2650.0);
    assert_eq!(
        discs.describe(),
        "disc 3 mm in the number ratio 1, 2650 kg/m³"
    );
}

/// Regression (issue 15, "no pre-stress at the trim"): the pack is poured with contacts at 1 %
/// of the test's stiffness; trimmed as it lay, each contact would carry ~100× the force its
/// overlap carried in the pack (of the order of 1 MPa), and the specimen burst against its walls.
/// The pack is now stiffened at rest before it is trimmed, so right after the trim the stress
/// the contacts carry (Love–Weber, Σ f ⊗ l / A) is of the order of the overburden at the
/// specimen's centre, σ_v = ρ g (h − y_c)/(1 + e), not 100× it.
#[test]
fn trimmed_specimen_carries_the_pack_self_weight_not_a_pre_stress() {
    let p = pack();
    let surface = specimen::free_surface(p, WIDTH);
    let size = 0.03;
    let trim = specimen::Trim {
        tilt: 0.0,
        width: size,
        height: size,
        wall_friction: 0.0,
    };
    let cy = specimen::place(&specimen::FreeSurface::of(p, WIDTH), 0.004, &trim)
        .unwrap()
        .y;
    let mut w = trimmed(0.0, size);
    w.step().unwrap(); // forces of the trimmed positions
    let s = contact_stress(&w, size * size);
    let e = 0.2; // the pack's void ratio, roughly (its exact value changes σ_v by a few %)
    let sigma_v = 7800.0 * 9.81 * (surface - cy) / (1.0 + e);
    let ratio = mean_stress(&s) / sigma_v;
    println!(
        "contact stress after the trim: σxx = {:.0} Pa, σyy = {:.0} Pa (K = {:.2}), mean/σv = {ratio:.2}",
        s[0][0],
        s[1][1],
        s[0][0] / s[1][1]
    );
    // measured: mean/σv = 1.03 (64 without the stiffening); bound 0.3–3
    assert!(
        (0.3..3.0).contains(&ratio),
        "contact stress {:.0} Pa against an overburden of {sigma_v:.0} Pa (ratio {ratio:.2})",
        mean_stress(&s)
    );
    // the lateral stress: measured K = σxx/σyy = 1.20, above a poured pack's K0 ≈ 0.5: the
    // pack rises as its overlaps shrink and the container's walls hold it sideways. Of the
    // order of the overburden all the same (a few kPa, against σ3 = 200 kPa of the
    // consolidation that follows); bound 0.3–2.5
    let k = s[0][0] / s[1][1];
    assert!((0.3..2.5).contains(&k), "K = σxx/σyy = {k:.2}");
}

/// The placement of a tilted rectangle under a free surface: the paper's 240 × 120 mm specimen
/// at every δ of its Series 1 fits a 285 mm container whose surface is 280 mm high (2 mm
/// margins: the rotated rectangle needs at most 268.3 mm), the centre sits on the container's
/// centre line, and a surface a few mm too low is refused saying by how much.
#[test]
fn the_paper_specimen_fits_a_square_pack_at_every_delta_of_the_series() {
    let surface = specimen::FreeSurface::flat(0.285, 0.280);
    for delta in [0.0f64, 15.0, 26.6, 30.0, 45.0, 60.0, 63.4, 75.0, 90.0] {
        let trim = specimen::Trim {
            tilt: delta.to_radians(),
            width: 0.12,
            height: 0.24,
            wall_friction: 0.0,
        };
        let c = specimen::place(&surface, 0.002, &trim).unwrap();
        assert!((c.x - 0.1425).abs() < 1e-12, "δ = {delta}°: centre {c:?}");
        // the rotated rectangle's half height, and the slack split evenly above and below
        let (s, co) = trim.tilt.sin_cos();
        let half = 0.5 * (0.12 * s.abs() + 0.24 * co.abs());
        assert!(
            (c.y - 0.5 * (0.002 + half + 0.278 - half)).abs() < 1e-9,
            "δ = {delta}°: {c:?}"
        );
    }
    let low = specimen::FreeSurface::flat(0.285, 0.265);
    let trim = specimen::Trim {
        tilt: 26.6f64.to_radians(),
        width: 0.12,
        height: 0.24,
        wall_friction: 0.0,
    };
    let e = specimen::place(&low, 0.002, &trim).unwrap_err().to_string();
    // needs 268.3 + 4 mm of height, has 265: 7.3 mm short
    assert!(e.contains("7.3 mm too low"), "{e}");
}

/// Flexible boundary checks at one moment: every centroid inside the membrane's polygon, the
/// chain continuous (no edge wider than the smallest grain, past the step it moved in), and
/// the polygon the specimen's envelope: its area agrees with A_s/(1 − n), the solid fraction
/// 1 − n measured by rasterising the particles inside it (pitch 0.05 mm), within 1 %.
fn check_membrane(w: &World, b: &Biaxial) -> f64 {
    use arcdem_core::boundary::inside_polygon;
    let m = b.membrane.as_ref().unwrap();
    let poly = m.polygon(w);
    for i in 0..w.particles.len() {
        assert!(
            inside_polygon(&poly, w.particles.pos[i]),
            "particle {i} outside the membrane at step {}",
            w.step_index
        );
    }
    assert!(m.longest_edge(w) <= 1.05 * m.params.max_gap);
    let err = m.envelope_error(w, 0.05e-3);
    assert!(err.abs() < 0.01, "polygon against A_s/(1 − n): {err:+.4}");
    err
}

#[test]
fn the_membrane_holds_sigma3_and_shears_to_20_percent_without_losing_a_particle() {
    use arcdem_core::protocol::biaxial::platen_distance;
    let mut w = consolidated_copy();
    let params = shear_params(Boundary::Flexible, 0.2, 0.005, 0.005);
    let mut b = Biaxial::start(params, &mut w).unwrap();
    assert_eq!(w.walls.len(), 2, "the lateral walls are replaced");
    while b.holding {
        b.advance(&mut w, 1000).unwrap();
    }
    // the hold: in equilibrium under the membrane, each platen at σ3 within the tolerance
    let hold = b.hold.clone().unwrap();
    assert!(hold.converged, "{hold:?}");
    assert!(hold.platen_stress_error <= 0.005 && hold.unbalanced_ratio <= 5e-4);
    let mem = b.membrane.as_ref().unwrap();
    let h = platen_distance(&w);
    let [fl, fr] = mem.resultants(&w);
    assert!((fl.x - 1e5 * h).abs() < 1e-12 * 1e5 * h, "left {fl:?}");
    assert!((fr.x + 1e5 * h).abs() < 1e-12 * 1e5 * h, "right {fr:?}");
    check_membrane(&w, &b);
    // shearing: the checks every 2 % of axial strain
    let mut next = 0.02;
    let mut worst: f64 = 0.0;
    while !b.done {
        b.advance(&mut w, 2000).unwrap();
        if b.axial_strain(&w) >= next || b.done {
            worst = worst.max(check_membrane(&w, &b).abs());
            next += 0.02;
        }
    }
    let mem = b.membrane.as_ref().unwrap();
    assert!(mem.escaped.is_empty(), "escaped {:?}", mem.escaped);
    assert!(mem.detections > 10);
    // every record: the lateral stresses, read back from the membrane's resultants over H,
    // are σ3 to round-off
    for r in &b.records {
        assert!((r.wall_stress[2] - 1e5).abs() < 1e-6 && (r.wall_stress[3] - 1e5).abs() < 1e-6);
    }
    eprintln!(
        "worst envelope error {worst:.4}, {} detections",
        mem.detections
    );
}
