#![allow(dead_code)]
//! Test helpers: polygon clipping oracle, shapes, and the parameter sets several tests (and the
//! `pluviate` example, which includes this file) share.
use arcdem_core::dynamics::LocalDamping;
use arcdem_core::math::Vec2;
use arcdem_core::narrow_phase::WorldArc;
use arcdem_core::protocol::PluviationParams;
use arcdem_core::shape::{EndArc, Oval, Polyarc};
use arcdem_core::WorldParams;

/// A 1:2 area-preserving oval of major semi-axis `a` (m).
pub fn oval(a: f64) -> Polyarc {
    Oval::new(a, a / 2.0, EndArc::AreaPreserving)
        .unwrap()
        .polyarc()
        .unwrap()
}

/// A frictional pack settling under gravity: g = 9.81 m/s², Δt = 0.2 µs, μ = tan 30°, local
/// damping 0.7 on the particles in contact.
pub fn settling_params() -> WorldParams {
    WorldParams {
        gravity: Vec2::new(0.0, -9.81),
        dt: 2e-7,
        friction: 0.5774,
        local_damping: 0.7,
        damping_mode: LocalDamping::Contacting,
        ..Default::default()
    }
}

/// Pluviation of `count` grains into a container `container_width` (m) wide: 20 mm drop and
/// curtain, curtain solid fraction 0.3, random orientations, μ = tan 30°, wall μ = tan 10°,
/// settled under local damping 0.7 to a kinetic ratio 1e-6 and unbalanced ratio 1e-3 (checked
/// every 100 steps). The caller sets `max_time` and `seed`.
pub fn pluviation_params(count: usize, container_width: f64) -> PluviationParams {
    PluviationParams {
        count,
        container_width,
        drop_height: 0.02,
        curtain_height: 0.02,
        curtain_solid_fraction: 0.3,
        orientation_spread: std::f64::consts::PI,
        friction: 30f64.to_radians().tan(),
        wall_friction: 10f64.to_radians().tan(),
        rain_damping: 0.0,
        settle_damping: 0.7,
        settle_kinetic_ratio: 1e-6,
        settle_unbalanced_ratio: 1e-3,
        max_time: 5.0,
        check_every: 100,
        seed: 1,
        stiffen_to: None,
    }
}

/// Shoelace area and centroid of a simple polygon (CCW).
pub fn polygon_area_centroid(p: &[Vec2]) -> (f64, Vec2) {
    let o = p[0];
    let (mut a, mut m) = (0.0, Vec2::ZERO);
    for i in 0..p.len() {
        let u = p[i] - o;
        let v = p[(i + 1) % p.len()] - o;
        let c = u.cross(v);
        a += c;
        m += (u + v) * c;
    }
    (0.5 * a, o + m / (3.0 * a))
}

/// Polar moment of a polygon about `c`.
pub fn polygon_polar_moment(p: &[Vec2], c: Vec2) -> f64 {
    let mut j = 0.0;
    for i in 0..p.len() {
        let u = p[i] - c;
        let v = p[(i + 1) % p.len()] - c;
        let cr = u.cross(v);
        j += cr * (u.dot(u) + u.dot(v) + v.dot(v));
    }
    j / 12.0
}

/// Sutherland–Hodgman clip of `subject` by the convex CCW polygon `clip`.
pub fn clip_convex(subject: &[Vec2], clip: &[Vec2]) -> Vec<Vec2> {
    let mut out = subject.to_vec();
    for i in 0..clip.len() {
        let a = clip[i];
        let b = clip[(i + 1) % clip.len()];
        let inside = |p: Vec2| (b - a).cross(p - a) >= 0.0;
        let input = std::mem::take(&mut out);
        if input.is_empty() {
            break;
        }
        for k in 0..input.len() {
            let p = input[k];
            let q = input[(k + 1) % input.len()];
            let (ip, iq) = (inside(p), inside(q));
            if ip {
                out.push(p);
            }
            if ip != iq {
                let d = q - p;
                let t = (b - a).cross(a - p) / (b - a).cross(d);
                out.push(p + d * t);
            }
        }
    }
    out
}

/// World polygon of a shape at pos/angle.
pub fn world_polygon(s: &Polyarc, pos: Vec2, angle: f64, n: usize) -> Vec<Vec2> {
    s.polygon(n)
        .into_iter()
        .map(|p| pos + p.rotate(angle))
        .collect()
}

/// World arcs of a shape at pos/angle.
pub fn world_arcs(s: &Polyarc, pos: Vec2, angle: f64) -> Vec<WorldArc> {
    let mut v = Vec::new();
    WorldArc::place(s, pos, angle.cos(), angle.sin(), &mut v);
    v
}
