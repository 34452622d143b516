#![allow(dead_code)]
//! Test helpers: polygon clipping oracle and world builders.
use arcdem_core::math::Vec2;
use arcdem_core::narrow_phase::WorldArc;
use arcdem_core::shape::Polyarc;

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
