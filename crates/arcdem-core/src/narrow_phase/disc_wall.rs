//! Disc–wall contact: the circular segment cut off by the wall's line.

use super::ContactGeometry;
use crate::boundary::Wall;
use crate::math::Vec2;

/// Disc–wall contact, with the circular segment when the law needs the area.
pub fn disc_wall(c: Vec2, r: f64, wall: &Wall, with_area: bool) -> Option<ContactGeometry> {
    let d = wall.distance(c);
    if d >= r {
        return None;
    }
    let normal = -wall.normal;
    let depth = r - d;
    let foot = c - wall.normal * d;
    let mut g = ContactGeometry {
        area: 0.0,
        chord: 0.0,
        normal,
        point: c + normal * (r - 0.5 * depth),
        depth,
        p1: foot,
        p2: foot,
        crossings: 2,
    };
    if with_area {
        let hc = ((r - d) * (r + d)).max(0.0).sqrt();
        let theta = 2.0 * hc.atan2(d);
        let tms = crate::math::theta_minus_sin(theta);
        g.area = 0.5 * r * r * tms;
        g.chord = 2.0 * hc;
        if tms > 0.0 {
            g.point = c + normal * (4.0 * r * (0.5 * theta).sin().powi(3) / (3.0 * tms));
        }
        let t = wall.tangent();
        g.p1 = foot - t * hc;
        g.p2 = foot + t * hc;
    }
    Some(g)
}
