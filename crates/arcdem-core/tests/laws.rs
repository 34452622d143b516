//! Each contact law on its own, driven through `ContactLaw::force` with prescribed motion: the
//! normal force against the law's closed form while two discs are pressed together and pulled
//! apart again (no hysteresis, zero at separation, never tension), the viscous normal damping
//! term's sign and size, and Cundall–Strack friction through a stick → slip → reversal cycle.
//!
//! The geometry comes from the disc fast path of the narrow phase; the reference values are
//! computed here from the closed-form lens of two circles, independently of the library.
use arcdem_core::contact::law::{
    ContactLaw, EquivalentDepthLaw, LawSpec, LinearSpringDashpot, OverlapAreaLaw, PairMotion,
};
use arcdem_core::math::Vec2;
use arcdem_core::narrow_phase::{disc_disc, ContactGeometry};

const R1: f64 = 1.0e-3;
const R2: f64 = 0.6e-3;
/// Effective mass m* (kg/m) and friction coefficient of the pair.
const MSTAR: f64 = 0.01;
const MU: f64 = 0.5;
const DT: f64 = 1e-6;

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Area and chord of the lens of two circles of radii r1, r2 whose centres are r1 + r2 − δ
/// apart: A = r1² acos(c1) + r2² acos(c2) − ½√(Heron), ℓ = √(Heron)/D.
fn lens(r1: f64, r2: f64, delta: f64) -> (f64, f64) {
    let d = r1 + r2 - delta;
    let heron = (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2);
    let c1 = (d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1);
    let c2 = (d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2);
    let area = r1 * r1 * c1.acos() + r2 * r2 * c2.acos() - 0.5 * heron.sqrt();
    (area, heron.sqrt() / d)
}

/// What a law must return at overlap δ, from its own definition.
struct Expected {
    /// Elastic normal force (N/m).
    normal: f64,
    /// Normal tangent stiffness (N/m²).
    kn: f64,
    /// Tangential stiffness (N/m²).
    kt: f64,
    /// Normal viscous damping coefficient c_n (N·s/m²).
    cn: f64,
}

fn expected(spec: &LawSpec, delta: f64) -> Expected {
    let (area, chord) = lens(R1, R2, delta);
    let dashpot = |zeta: f64, k: f64| 2.0 * zeta * (MSTAR * k).sqrt();
    match spec {
        LawSpec::OverlapArea(l) => {
            let kn = l.area_stiffness * chord;
            Expected {
                normal: l.area_stiffness * area,
                kn,
                kt: l.tangential_ratio * kn,
                cn: dashpot(l.damping_ratio, kn),
            }
        }
        LawSpec::EquivalentDepth(l) => {
            let kn = 2.0 / 3.0 * l.normal_stiffness;
            Expected {
                normal: l.normal_stiffness * area / chord,
                kn,
                kt: l.tangential_ratio * kn,
                cn: dashpot(l.damping_ratio, kn),
            }
        }
        LawSpec::Linear(l) => Expected {
            normal: l.normal_stiffness * delta,
            kn: l.normal_stiffness,
            kt: l.tangential_stiffness,
            cn: MSTAR * l.normal_damping,
        },
    }
}

/// The geometry of the two discs overlapping by δ (None once they separate), computed the way
/// the world computes it for this law (the lens only when the law needs the area).
fn geometry(law: &dyn ContactLaw, delta: f64) -> Option<ContactGeometry> {
    disc_disc(
        Vec2::ZERO,
        R1,
        Vec2::new(R1 + R2 - delta, 0.0),
        R2,
        law.needs_area(),
    )
}

fn motion(vn: f64, vt: f64) -> PairMotion {
    PairMotion {
        vn,
        vt,
        mass: MSTAR,
        friction: MU,
        dt: DT,
    }
}

/// Press the discs together to δ = 5 % of R2 in 50 steps and pull them apart again: at every
/// step the normal force and stiffness are the law's closed form, the same on the way out as
/// on the way in, with no tangential force; past contact there is no geometry, and a law given
/// an empty geometry returns no force.
fn check_loading_and_unloading(spec: &LawSpec) {
    let law = spec.build().unwrap();
    let name = law.name();
    let n = 50;
    let dmax = 0.05 * R2;
    let mut loading = Vec::new();
    let mut last = 0.0;
    for k in 1..=n {
        let delta = dmax * k as f64 / n as f64;
        let g = geometry(law.as_ref(), delta).expect("overlapping discs touch");
        // approaching at the speed that makes δ grow by dmax/n per step (no damping here)
        let f = law.force(&g, &motion(-dmax / n as f64 / DT, 0.0), 0.0);
        let e = expected(spec, delta);
        assert!(
            rel(f.normal, e.normal) < 1e-9,
            "{name}: δ = {delta:e}: F_n = {} vs closed form {}",
            f.normal,
            e.normal
        );
        assert!(
            rel(f.normal_stiffness, e.kn) < 1e-9,
            "{name}: δ = {delta:e}: k_n = {} vs {}",
            f.normal_stiffness,
            e.kn
        );
        assert!(f.normal > last, "{name}: F_n must grow with δ");
        assert_eq!((f.tangential, f.history, f.sliding), (0.0, 0.0, false));
        last = f.normal;
        loading.push(f.normal);
    }
    // unloading retraces the loading curve exactly: the normal law is elastic
    for k in (1..=n).rev() {
        let delta = dmax * k as f64 / n as f64;
        let g = geometry(law.as_ref(), delta).unwrap();
        let f = law.force(&g, &motion(dmax / n as f64 / DT, 0.0), 0.0);
        assert_eq!(
            f.normal,
            loading[k - 1],
            "{name}: unloading at δ = {delta:e}"
        );
    }
    // apart: no contact at all; touching without overlap: no force
    for gap in [0.0, 1e-9, 1e-6] {
        assert!(geometry(law.as_ref(), -gap).is_none(), "{name}: gap {gap}");
    }
    let f = law.force(&ContactGeometry::default(), &motion(0.0, 0.0), 0.0);
    assert_eq!((f.normal, f.tangential), (0.0, 0.0), "{name}");
}

/// Viscous normal damping at δ = 2 % of R2: the law adds −c_n v_n with c_n its closed form
/// (a push while approaching, v_n < 0; a pull while separating), and the total is clipped at
/// zero (no tension) when the discs separate faster than F_el / c_n.
fn check_normal_damping(spec: &LawSpec) {
    let law = spec.build().unwrap();
    let name = law.name();
    let delta = 0.02 * R2;
    let g = geometry(law.as_ref(), delta).unwrap();
    let e = expected(spec, delta);
    assert!(e.cn > 0.0, "{name}: the test needs damping on");
    let elastic = law.force(&g, &motion(0.0, 0.0), 0.0).normal;
    assert!(rel(elastic, e.normal) < 1e-9);
    // a speed at which the damping term is 30 % of the elastic force
    let v = 0.3 * e.normal / e.cn;
    let approach = law.force(&g, &motion(-v, 0.0), 0.0);
    let separate = law.force(&g, &motion(v, 0.0), 0.0);
    assert!(
        rel(approach.normal_damping, e.cn) < 1e-12,
        "{name}: c_n = {} vs {}",
        approach.normal_damping,
        e.cn
    );
    assert!(
        rel(approach.normal - elastic, e.cn * v) < 1e-9,
        "{name}: approaching adds c_n|v_n|: {} vs {}",
        approach.normal - elastic,
        e.cn * v
    );
    assert!(
        rel(elastic - separate.normal, e.cn * v) < 1e-9,
        "{name}: separating removes c_n v_n: {} vs {}",
        elastic - separate.normal,
        e.cn * v
    );
    // separating at 2 F_el / c_n: the dashpot would pull, the law gives exactly zero
    let fast = law.force(&g, &motion(2.0 * e.normal / e.cn, 0.0), 0.0);
    assert_eq!(fast.normal, 0.0, "{name}: no tension");
    // and with no normal force there is no friction, whatever the spring held
    let held = law.force(&g, &motion(2.0 * e.normal / e.cn, 0.0), 0.3 * elastic);
    assert_eq!(held.tangential, 0.0, "{name}");
}

/// Stick, slip, reversal at a fixed overlap of 2 % of R2. B moves along **t** by u per step,
/// u chosen so that k_t u = μF_n / 10.3:
/// - steps 1–10: elastic, F_t = −k_t (j u), below the Coulomb limit, not sliding;
/// - steps 11–15: F_t = −μF_n, sliding;
/// - then B moves back: F_t = −μF_n + k_t (j u) (unloading with the elastic stiffness from the
///   slip limit) for j = 1–20, not sliding, and +μF_n, sliding, from j = 21 on.
fn check_stick_slip(spec: &LawSpec) {
    let law = spec.build().unwrap();
    let name = law.name();
    let delta = 0.02 * R2;
    let g = geometry(law.as_ref(), delta).unwrap();
    let e = expected(spec, delta);
    let limit = MU * e.normal;
    let u = limit / (10.3 * e.kt);
    let mut history = 0.0;
    let step = |vt: f64, history: &mut f64| {
        let f = law.force(&g, &motion(0.0, vt), *history);
        assert!(rel(f.normal, e.normal) < 1e-9);
        assert!(
            rel(f.tangential_stiffness, e.kt) < 1e-9,
            "{name}: k_t = {} vs {}",
            f.tangential_stiffness,
            e.kt
        );
        assert!(
            f.tangential.abs() <= limit * (1.0 + 1e-12),
            "{name}: |F_t| ≤ μF_n"
        );
        *history = f.history;
        f
    };
    for j in 1..=15 {
        let f = step(u / DT, &mut history);
        if j <= 10 {
            let elastic = -e.kt * u * j as f64;
            assert!(
                rel(f.tangential, elastic) < 1e-9 && !f.sliding,
                "{name}: stick step {j}: F_t = {} vs −k_t δ_t = {elastic}",
                f.tangential
            );
        } else {
            assert!(
                rel(f.tangential, -limit) < 1e-12 && f.sliding,
                "{name}: slip step {j}: F_t = {} vs −μF_n = {}",
                f.tangential,
                -limit
            );
        }
    }
    for j in 1..=25 {
        let f = step(-u / DT, &mut history);
        if j <= 20 {
            let unloading = -limit + e.kt * u * j as f64;
            assert!(
                (f.tangential - unloading).abs() < 1e-9 * limit && !f.sliding,
                "{name}: reversal step {j}: F_t = {} vs −μF_n + k_t j u = {unloading}",
                f.tangential
            );
        } else {
            assert!(
                rel(f.tangential, limit) < 1e-12 && f.sliding,
                "{name}: reverse slip step {j}: F_t = {} vs μF_n = {limit}",
                f.tangential
            );
        }
    }
    // while sliding, pulling the discs apart lowers the limit with F_n: F_t = μF_n(δ)
    let g2 = geometry(law.as_ref(), 0.5 * delta).unwrap();
    let f = law.force(&g2, &motion(0.0, -u / DT), history);
    let e2 = expected(spec, 0.5 * delta);
    assert!(
        rel(f.tangential, MU * e2.normal) < 1e-9 && f.sliding,
        "{name}: F_t = {} vs μF_n(δ/2) = {}",
        f.tangential,
        MU * e2.normal
    );
}

fn overlap_area(zeta: f64) -> LawSpec {
    LawSpec::OverlapArea(OverlapAreaLaw {
        damping_ratio: zeta,
        ..Default::default()
    })
}

fn equivalent_depth(zeta: f64) -> LawSpec {
    LawSpec::EquivalentDepth(EquivalentDepthLaw {
        damping_ratio: zeta,
        ..Default::default()
    })
}

fn linear(gamma_n: f64) -> LawSpec {
    LawSpec::Linear(LinearSpringDashpot {
        normal_stiffness: 1e5,
        tangential_stiffness: 2e5 / 7.0,
        normal_damping: gamma_n,
        tangential_damping: 0.0,
    })
}

#[test]
fn overlap_area_law_is_k_a_times_lens_area_on_loading_and_unloading() {
    check_loading_and_unloading(&overlap_area(0.0));
}

#[test]
fn overlap_area_law_damping_is_two_zeta_root_m_k_a_chord() {
    check_normal_damping(&overlap_area(0.3));
}

#[test]
fn overlap_area_law_sticks_slips_and_reverses_with_chord_stiffness() {
    check_stick_slip(&overlap_area(0.0));
}

#[test]
fn equivalent_depth_law_is_k_n_area_over_chord_on_loading_and_unloading() {
    check_loading_and_unloading(&equivalent_depth(0.0));
}

#[test]
fn equivalent_depth_law_damping_is_two_zeta_root_m_two_thirds_k_n() {
    check_normal_damping(&equivalent_depth(0.3));
}

#[test]
fn equivalent_depth_law_sticks_slips_and_reverses_with_constant_stiffness() {
    check_stick_slip(&equivalent_depth(0.0));
}

/// A/ℓ → 2δ/3 for two circles (docs/theory.md §2.2), so at small overlap the equivalent-depth law
/// is a linear spring of stiffness ⅔ k_n, whatever the radii: the secant F_n/δ approaches the
/// tangent stiffness the law reports (to O(δ/R)).
#[test]
fn equivalent_depth_law_is_a_two_thirds_k_n_spring_at_small_overlap() {
    let spec = equivalent_depth(0.0);
    let law = spec.build().unwrap();
    for frac in [1e-4, 1e-3, 1e-2] {
        let delta = frac * R2;
        let f = law.force(
            &geometry(law.as_ref(), delta).unwrap(),
            &motion(0.0, 0.0),
            0.0,
        );
        let secant = f.normal / delta;
        assert!(
            rel(secant, f.normal_stiffness) < frac,
            "δ/R2 = {frac}: F_n/δ = {secant} vs ⅔k_n = {}",
            f.normal_stiffness
        );
    }
    let kn = EquivalentDepthLaw::default().normal_stiffness;
    assert_eq!(law.stiffness_at(1e-5, R1, R2), 2.0 / 3.0 * kn);
}

#[test]
fn linear_law_is_k_n_delta_on_loading_and_unloading() {
    let spec = linear(0.0);
    assert!(!spec.build().unwrap().needs_area(), "depth only");
    check_loading_and_unloading(&spec);
}

#[test]
fn linear_law_damping_is_m_star_gamma_n() {
    check_normal_damping(&linear(2e3));
}

#[test]
fn linear_law_sticks_slips_and_reverses_with_k_t() {
    check_stick_slip(&linear(0.0));
}

/// The linear law's tangential dashpot acts on top of the spring: F_t = spring − m*γ_t v_t, the
/// history keeps the spring alone while sticking, and when sliding the spring is rescaled so
/// that spring − m*γ_t v_t = ∓μF_n.
#[test]
fn linear_law_tangential_dashpot_adds_to_the_spring_and_is_capped() {
    let gamma_t = 500.0;
    let spec = LawSpec::Linear(LinearSpringDashpot {
        normal_stiffness: 1e5,
        tangential_stiffness: 2e5 / 7.0,
        normal_damping: 0.0,
        tangential_damping: gamma_t,
    });
    let law = spec.build().unwrap();
    let delta = 0.02 * R2;
    let g = geometry(law.as_ref(), delta).unwrap();
    let e = expected(&spec, delta);
    let vt = 1e-3;
    let damp = MSTAR * gamma_t * vt;
    let f = law.force(&g, &motion(0.0, vt), 0.0);
    let spring = -e.kt * vt * DT;
    assert!(rel(f.history, spring) < 1e-12, "history {}", f.history);
    assert!(rel(f.tangential, spring - damp) < 1e-12 && !f.sliding);
    // fast enough that the dashpot alone exceeds μF_n
    let fast = 2.0 * MU * e.normal / (MSTAR * gamma_t);
    let f = law.force(&g, &motion(0.0, fast), 0.0);
    assert!(f.sliding && rel(f.tangential, -MU * e.normal) < 1e-12);
    assert!(rel(f.history, -MU * e.normal + MSTAR * gamma_t * fast) < 1e-12);
}

/// Building a law validates it; the message names the offending parameter.
#[test]
fn law_specs_with_invalid_parameters_are_refused_naming_the_field() {
    let cases = [
        (
            LawSpec::OverlapArea(OverlapAreaLaw {
                area_stiffness: 0.0,
                ..Default::default()
            }),
            "contact.law.area_stiffness",
        ),
        (
            LawSpec::EquivalentDepth(EquivalentDepthLaw {
                damping_ratio: -0.1,
                ..Default::default()
            }),
            "contact.law.damping_ratio",
        ),
        (
            LawSpec::EquivalentDepth(EquivalentDepthLaw {
                normal_stiffness: f64::NAN,
                ..Default::default()
            }),
            "contact.law.normal_stiffness",
        ),
        (
            LawSpec::Linear(LinearSpringDashpot {
                tangential_damping: -1.0,
                ..Default::default()
            }),
            "contact.law.tangential_damping",
        ),
    ];
    for (spec, field) in cases {
        let r = spec.build();
        assert!(r.is_err(), "{spec:?} must be refused");
        let msg = r.unwrap_err().to_string();
        assert!(msg.contains(field), "{msg}");
    }
}
