//! Polyarc–wall contact geometry (docs/theory.md §1.5): the part of the particle beyond the wall
//! line, exact across arc junctions.

use super::region::{sort_along_outline, OutlinePoint, Region, WorldArc};
use super::{ContactGeometry, GeometryFailure};
use crate::math::Vec2;

/// Contact of a particle (body A, world arcs `a`) with the wall line through `w0` whose unit
/// normal `nw` points into the specimen (B = the wall side). The geometry's normal is `−nw`
/// (from the particle into the wall), its depth the penetration of the deepest point.
pub fn polyarc_wall(a: &[WorldArc], w0: Vec2, nw: Vec2) -> Option<ContactGeometry> {
    polyarc_wall_checked(a, w0, nw).ok().flatten()
}

/// [`polyarc_wall`], telling a failed geometry (crossings of the wall line a convex body
/// cannot have) apart from no contact.
pub fn polyarc_wall_checked(
    a: &[WorldArc],
    w0: Vec2,
    nw: Vec2,
) -> Result<Option<ContactGeometry>, GeometryFailure> {
    let mut pts: [(OutlinePoint, bool); 8] = [(
        OutlinePoint {
            arc: 0,
            t: 0.0,
            u: Vec2::ZERO,
            p: Vec2::ZERO,
        },
        false,
    ); 8];
    let mut n = 0;
    let tw = nw.perp();
    for (k, arc) in a.iter().enumerate() {
        let d = (arc.c - w0).dot(nw); // signed distance of the arc centre from the wall
        if d >= arc.r {
            continue;
        }
        let hc2 = (arc.r - d) * (arc.r + d);
        if hc2 <= 0.0 {
            continue;
        }
        let hc = hc2.sqrt();
        for sign in [1.0, -1.0] {
            let rel = -nw * d + tw * (sign * hc);
            let u = rel / arc.r;
            if arc.contains(u) {
                if n == pts.len() {
                    return Err(GeometryFailure::TooManyCrossings);
                }
                let entering = u.perp().dot(nw) < 0.0;
                pts[n] = (
                    OutlinePoint {
                        arc: k,
                        t: arc.param(u),
                        u,
                        p: arc.c + rel,
                    },
                    entering,
                );
                n += 1;
            }
        }
    }
    if n < 2 {
        return Ok(None);
    }
    let scale = a.iter().map(|w| w.r).fold(0.0, f64::max);
    let m = sort_along_outline(&mut pts[..n], |x| &x.0, scale);
    if m < 2 {
        return Ok(None); // touching the line at a junction
    }
    if m != 2 || pts[0].1 == pts[1].1 {
        return Err(GeometryFailure::UnpairedCrossings);
    }
    let (entry, exit) = if pts[0].1 {
        (pts[0].0, pts[1].0)
    } else {
        (pts[1].0, pts[0].0)
    };
    let normal = -nw;
    let mut region = Region::new(entry.p, normal);
    region.walk(a, entry, exit, true);
    region.vertex(exit.p);
    // the straight edge exit → entry along the wall closes the polygon
    if region.overflow {
        return Err(GeometryFailure::RegionOverflow);
    }
    let (area, point) = region.finish();
    if !(area > 0.0) {
        return Ok(None);
    }
    let wall_along = (w0 - region.origin()).dot(normal);
    Ok(Some(ContactGeometry {
        area,
        chord: (exit.p - entry.p).norm(),
        normal,
        point,
        depth: (region.max_along - wall_along).max(0.0),
        p1: entry.p,
        p2: exit.p,
        crossings: 2,
    }))
}
