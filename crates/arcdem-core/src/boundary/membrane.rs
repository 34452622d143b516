//! The flexible (membrane) lateral boundary of a biaxial test (Tong et al. 2013 §3;
//! docs/theory.md §3.2).
//!
//! **The chain.** On each side the membrane is a polyline through points on the true outlines
//! of the outermost particles, from the top platen to the bottom platen. It is found as the
//! boundary of an **α-shape** (a rolling probe of radius r, below the smallest grain's
//! half-width): the outlines of the particles near the previous chain are sampled at most 1.5 r
//! apart, the platens likewise, the points triangulated (Delaunay, the `spade` crate), and the
//! region a probe of radius r reaches from outside is flooded: it passes from triangle to
//! triangle through an edge longer than 2 r. Triangles with a vertex on a deeper particle (a
//! particle away from the boundary band, represented by its centroid only) or with all three
//! vertices on one particle are solid. The boundary between the flooded region and the solid
//! is walked counter-clockwise around the specimen; the run of particle points from the top
//! platen down to the bottom platen is the left chain, the run from the bottom platen up to
//! the top platen the right one. Any gap wide enough for the smallest grain (> 2 r) lets the
//! probe in, so the grain behind it becomes part of the chain: a chain of centroids would let
//! it slip out.
//!
//! **Between detections** the chain keeps its topology: every node is a body-fixed point of
//! its particle and moves with it. It is detected again every `interval` steps, and at once
//! when a chain edge has grown longer than `max_gap` (the width of the smallest grain) or a
//! node has gone beyond a platen.
//!
//! **Pressure.** With the closed polygon taken counter-clockwise (left chain down, bottom
//! platen, right chain up, top platen), edge a → b carries F = σ3 (b − a)^⊥ (the inward normal
//! times σ3 times the length, per unit thickness), half applied at each end node, on its
//! particle, with the torque (x_node − x_particle) × F/2. The end edges join the chain to the
//! platen lines (the node's vertical projection onto the platen, owned by no particle) and give
//! their whole force to the particle's node. Each side's resultant is then σ3 (E_end − E_start)^⊥:
//! σ3 H horizontally (H the platen distance) and σ3 Δx vertically, to round-off.
//!
//! **Measures.** The area A of the closed polygon (through the outline points, so no
//! half-particle band is added), the averaged width w̄ = A/H, its centroid.

use crate::math::Vec2;
use crate::measure::{BOTTOM, TOP};
use crate::{SimError, World};
use serde::{Deserialize, Serialize};
use spade::handles::FixedDirectedEdgeHandle;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};
use std::collections::HashSet;

/// Parameters of a membrane (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MembraneParams {
    /// Confining pressure σ3 (Pa).
    pub pressure: f64,
    /// Probe radius r of the α-shape (m): below the smallest grain's half-width.
    pub probe_radius: f64,
    /// Detect the chain again every this many steps.
    pub interval: u64,
    /// Detect again at once when a chain edge is longer than this (m).
    pub max_gap: f64,
    /// Depth of the band of particles sampled around the previous chain (m); deeper
    /// particles are represented by their centroids as solid.
    pub band: f64,
}

/// A chain node: a body-fixed point of a particle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Particle id.
    pub particle: u32,
    /// The point in the particle's body frame (m, relative to its centroid).
    pub offset: Vec2,
}

/// The membrane: the two chains and what happened to them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Membrane {
    /// Parameters.
    pub params: MembraneParams,
    /// Left chain, from the top platen down to the bottom platen.
    pub left: Vec<Node>,
    /// Right chain, from the bottom platen up to the top platen.
    pub right: Vec<Node>,
    /// Detections so far (the first included).
    pub detections: u64,
    /// Of which triggered by the chain itself (an edge longer than `max_gap`, a node beyond a
    /// platen) rather than the interval.
    pub stretched_detections: u64,
    /// Step of the last detection.
    pub detected_at: u64,
    /// Particles found with their centroid outside the previous chain's polygon at a
    /// detection (they had crossed the chain between detections), summed over detections.
    pub crossings: u64,
    /// Particles found outside the polygon at a detection farther than `band` from it: they
    /// have left the specimen through the membrane (sorted ids, all detections; none in a
    /// sound test).
    pub escaped: Vec<u32>,
    /// Loose grains: outside the polygon at the last detection but within `band` of it (an
    /// island of the α-shape, a grain with a gap wider than the probe all round). The
    /// membrane presses each back with σ3 times its width across the push, towards the
    /// nearest point of the polygon, until a detection finds it in the chain (sorted ids).
    #[serde(default)]
    pub loose: Vec<u32>,
    /// Particles that carry membrane loads now (their external force and torque are the
    /// membrane's).
    loaded: Vec<u32>,
}

/// Who a sample point of the α-shape belongs to.
#[derive(Clone, Copy, Debug)]
enum Owner {
    Particle(u32, Vec2),
    Top,
    Bottom,
    /// A particle deeper than the band, by its centroid: solid.
    Deep,
}

#[derive(Clone, Copy, Debug)]
struct Sample {
    at: Point2<f64>,
    owner: Owner,
}

impl HasPosition for Sample {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.at
    }
}

/// World position of a node.
#[inline]
fn node_at(world: &World, n: &Node) -> Vec2 {
    let i = n.particle as usize;
    world.particles.pos[i] + n.offset.rotate(world.particles.angle[i])
}

/// Shoelace area (m², positive counter-clockwise) and centroid of a closed polygon.
pub fn polygon_area_centroid(poly: &[Vec2]) -> (f64, Vec2) {
    let (mut a2, mut cx, mut cy) = (0.0, 0.0, 0.0);
    let o = poly.first().copied().unwrap_or(Vec2::ZERO);
    for k in 0..poly.len() {
        let (p, q) = (poly[k] - o, poly[(k + 1) % poly.len()] - o);
        let c = p.cross(q);
        a2 += c;
        cx += (p.x + q.x) * c;
        cy += (p.y + q.y) * c;
    }
    if a2 == 0.0 {
        return (0.0, o);
    }
    (0.5 * a2, o + Vec2::new(cx, cy) * (1.0 / (3.0 * a2)))
}

/// True when `p` lies inside the closed polygon (even–odd rule).
pub fn inside_polygon(poly: &[Vec2], p: Vec2) -> bool {
    let mut inside = false;
    let n = poly.len();
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// The point of the closed polygon's outline nearest to `p`.
fn nearest_on(poly: &[Vec2], p: Vec2) -> Vec2 {
    let mut best = (f64::INFINITY, p);
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let e = b - a;
        let t = ((p - a).dot(e) / e.norm2().max(1e-300)).clamp(0.0, 1.0);
        let q = a + e * t;
        let d = (q - p).norm2();
        if d < best.0 {
            best = (d, q);
        }
    }
    best.1
}

/// The heights of the bottom and top platens, or why there are none.
fn platens(world: &World) -> Result<(f64, f64), String> {
    let w = &world.walls;
    if w.len() < 2 {
        return Err(format!(
            "the specimen has lost a platen (the world has {} walls; the membrane needs the bottom and top platens)",
            w.len()
        ));
    }
    let (b, t) = (&w[BOTTOM], &w[TOP]);
    if (b.normal.y - 1.0).abs() > 1e-9 || (t.normal.y + 1.0).abs() > 1e-9 {
        return Err("the platens are not horizontal (bottom normal +y, top normal −y)".into());
    }
    let (yb, yt) = (b.point.y, t.point.y);
    if !(yt > yb) {
        return Err(format!(
            "the top platen ({:.3} mm) is not above the bottom platen ({:.3} mm)",
            yt * 1e3,
            yb * 1e3
        ));
    }
    Ok((yb, yt))
}

/// Particles within about `depth` of any of `refs` (a grid of cells of size `depth`: a
/// particle is in the band when a reference point lies in its cell or the eight around it).
fn band_of(world: &World, refs: &[Vec2], depth: f64) -> Vec<bool> {
    let cell = |p: Vec2| ((p.x / depth).floor() as i64, (p.y / depth).floor() as i64);
    let cells: HashSet<(i64, i64)> = refs.iter().map(|&p| cell(p)).collect();
    world
        .particles
        .pos
        .iter()
        .map(|&p| {
            let (i, j) = cell(p);
            (-1..=1).any(|di| (-1..=1).any(|dj| cells.contains(&(i + di, j + dj))))
        })
        .collect()
}

/// The left and right chains.
type Chains = (Vec<Node>, Vec<Node>);

/// Trace the two chains: the α-shape of the outlines of the particles with `sampled` set
/// (and of the platens), the others being solid by their centroids. Err(why) when no chain
/// from platen to platen exists on a side; Ok(None) when the probe reached a deep particle
/// (the band was too thin: sample everything).
fn trace(world: &World, sampled: &[bool], probe: f64) -> Result<Option<Chains>, String> {
    let (yb, yt) = platens(world)?;
    let spacing = 1.5 * probe;
    let outlines: Vec<Vec<Vec2>> = world
        .shapes
        .iter()
        .map(|s| s.outline_samples(spacing))
        .collect();
    let p = &world.particles;
    let mut pts = Vec::new();
    let (mut xmin, mut xmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..p.len() {
        if !sampled[i] {
            let c = p.pos[i];
            if c.y > yb && c.y < yt {
                pts.push(Sample {
                    at: Point2::new(c.x, c.y),
                    owner: Owner::Deep,
                });
            }
            continue;
        }
        let (s, c) = p.angle[i].sin_cos();
        for &o in &outlines[p.shape[i] as usize] {
            let q = p.pos[i] + o.rotate_cs(c, s);
            // points pushed into or beyond a platen belong to it
            if q.y > yb && q.y < yt {
                xmin = xmin.min(q.x);
                xmax = xmax.max(q.x);
                pts.push(Sample {
                    at: Point2::new(q.x, q.y),
                    owner: Owner::Particle(i as u32, o),
                });
            }
        }
    }
    if !(xmax > xmin) {
        return Err("no particle lies between the platens".into());
    }
    // the platens, reaching well beyond the particles so the probe goes round their ends
    let (x0, x1) = (xmin - 10.0 * probe, xmax + 10.0 * probe);
    let m = ((x1 - x0) / spacing).ceil() as usize;
    for k in 0..=m {
        let x = x0 + (x1 - x0) * k as f64 / m as f64;
        pts.push(Sample {
            at: Point2::new(x, yt),
            owner: Owner::Top,
        });
        pts.push(Sample {
            at: Point2::new(x, yb),
            owner: Owner::Bottom,
        });
    }
    let tri: DelaunayTriangulation<Sample> = DelaunayTriangulation::bulk_load(pts)
        .map_err(|e| format!("the α-shape's triangulation failed ({e:?})"))?;

    // solid faces: a deep particle's centroid, or all three points on one particle
    let nf = tri.num_all_faces();
    let mut blocked = vec![false; nf];
    let mut deep = vec![false; nf];
    for f in tri.inner_faces() {
        let v = f.vertices().map(|v| v.data().owner);
        let has_deep = v.iter().any(|o| matches!(o, Owner::Deep));
        let one = match v {
            [Owner::Particle(a, _), Owner::Particle(b, _), Owner::Particle(c, _)] => {
                a == b && b == c
            }
            _ => false,
        };
        blocked[f.index()] = has_deep || one;
        deep[f.index()] = has_deep;
    }
    // flood the outside: through edges longer than the probe's diameter
    let gap2 = 4.0 * probe * probe;
    let mut outside = vec![false; nf];
    let outer = tri.outer_face();
    outside[outer.index()] = true;
    let hull: Vec<_> = tri
        .directed_edges()
        .filter(|e| e.face().is_outer())
        .collect();
    let mut queue = vec![outer.fix()];
    while let Some(f) = queue.pop() {
        let face = tri.face(f);
        let edges: Vec<_> = match face.as_inner() {
            Some(inner) => inner.adjacent_edges().to_vec(),
            None => hull.clone(),
        };
        for e in edges {
            let g = e.rev().face();
            let gi = g.index();
            if outside[gi] || e.length_2() <= gap2 {
                continue;
            }
            if blocked[gi] {
                // the probe fits through and meets a deep particle: the band was too thin
                if deep[gi] {
                    return Ok(None);
                }
                continue;
            }
            outside[gi] = true;
            queue.push(g.fix());
        }
    }
    // the boundary: directed edges with the solid on their left and the outside on their
    // right, walked counter-clockwise around the solid. Every loop that touches the top
    // platen is walked (an island by a platen, a grain cut off by a gap, has one too); the
    // specimen's is the one with a run down from the top platen to the bottom one.
    let is_boundary = |e: &spade::handles::DirectedEdgeHandle<Sample, (), (), ()>| {
        !outside[e.face().index()] && outside[e.rev().face().index()]
    };
    let limit = tri.num_directed_edges();
    let mut walked: HashSet<FixedDirectedEdgeHandle> = HashSet::new();
    let mut best: Option<(usize, usize, Chains)> = None;
    for start in tri.directed_edges() {
        if !is_boundary(&start)
            || !matches!(start.from().data().owner, Owner::Top)
            || walked.contains(&start.fix())
        {
            continue;
        }
        let start_fix = start.fix();
        let mut owners = Vec::new();
        let mut e = start;
        loop {
            walked.insert(e.fix());
            owners.push(e.from().data().owner);
            // the next boundary edge out of e's end: turn through the solid faces around it
            let mut c = e.next();
            let mut turns = 0;
            while !outside[c.rev().face().index()] {
                c = c.rev().next();
                turns += 1;
                if turns > limit {
                    return Err("the α-shape's boundary could not be followed".into());
                }
            }
            e = c;
            if e.fix() == start_fix {
                break;
            }
            if owners.len() > limit {
                return Err("the α-shape's boundary does not close".into());
            }
        }
        if owners.iter().any(|o| matches!(o, Owner::Deep)) {
            return Ok(None);
        }
        let (lefts, rights, chains) = runs(&owners);
        let better = match &best {
            None => true,
            Some((l, r, _)) => (*l != 1 || *r != 1) && lefts == 1 && rights == 1,
        };
        if better {
            best = Some((lefts, rights, chains));
        }
    }
    let (lefts, rights, (left, right)) = best.ok_or(
        "the outline of the specimen does not reach the top platen (has the specimen lost contact with it?)",
    )?;
    for (side, n, chain) in [("left", lefts, &left), ("right", rights, &right)] {
        if n != 1 {
            return Err(format!(
                "the outline of the specimen has {n} runs from platen to platen on the {side} side (1 expected: has the specimen lost contact with a platen or split?)"
            ));
        }
        let distinct: HashSet<u32> = chain.iter().map(|n| n.particle).collect();
        if distinct.len() < 3 {
            return Err(format!(
                "too few particles on the {side} side ({} found, at least 3 needed)",
                distinct.len()
            ));
        }
    }
    Ok(Some((left, right)))
}

/// The runs of particle points of a boundary loop that starts on the top platen: those from
/// the top platen down to the bottom one (the left chain) and from the bottom up to the top
/// (the right chain); runs that start and end on one platen are pockets by it. Returns the
/// numbers of left and right runs and the last of each.
fn runs(owners: &[Owner]) -> (usize, usize, Chains) {
    let (mut left, mut right) = (Vec::new(), Vec::new());
    let (mut lefts, mut rights) = (0, 0);
    let mut run: Vec<Node> = Vec::new();
    let mut before = Owner::Top;
    for &o in owners.iter().chain(std::iter::once(&Owner::Top)) {
        match o {
            Owner::Particle(i, off) => run.push(Node {
                particle: i,
                offset: off,
            }),
            _ => {
                if !run.is_empty() {
                    match (before, o) {
                        (Owner::Top, Owner::Bottom) => {
                            lefts += 1;
                            left = std::mem::take(&mut run);
                        }
                        (Owner::Bottom, Owner::Top) => {
                            rights += 1;
                            right = std::mem::take(&mut run);
                        }
                        _ => run.clear(), // a pocket by a platen
                    }
                }
                before = o;
            }
        }
    }
    (lefts, rights, (left, right))
}

impl Membrane {
    /// Build the membrane on a specimen that still has its lateral walls (walls 2 and 3,
    /// vertical): the band around them is sampled. The caller removes the walls afterwards.
    pub fn build(params: MembraneParams, world: &World) -> Result<Membrane, SimError> {
        let err = |why: String| SimError::Membrane {
            step: world.step_index,
            why: format!("the membrane cannot be built: {why}"),
        };
        let (yb, yt) = platens(world).map_err(err)?;
        if world.walls.len() < 4 {
            return Err(err("the specimen has no lateral walls to replace".into()));
        }
        let mut refs = Vec::new();
        let m = ((yt - yb) / (0.5 * params.band)).ceil().max(1.0) as usize;
        for w in &world.walls[2..4] {
            for k in 0..=m {
                let y = yb + (yt - yb) * k as f64 / m as f64;
                refs.push(Vec2::new(w.point.x, y));
            }
        }
        let mut mem = Membrane {
            params,
            left: Vec::new(),
            right: Vec::new(),
            detections: 0,
            stretched_detections: 0,
            detected_at: world.step_index,
            crossings: 0,
            escaped: Vec::new(),
            loose: Vec::new(),
            loaded: Vec::new(),
        };
        let band = band_of(world, &refs, mem.params.band);
        mem.install(world, band).map_err(err)?;
        Ok(mem)
    }

    /// Trace with `band` sampled (falling back to every particle when the probe reaches a deep
    /// one), install the chains and update the escape list.
    fn install(&mut self, world: &World, band: Vec<bool>) -> Result<(), String> {
        let (left, right) = match trace(world, &band, self.params.probe_radius)? {
            Some(c) => c,
            None => trace(world, &vec![true; band.len()], self.params.probe_radius)?
                .ok_or("the α-shape reached no particle")?,
        };
        self.left = left;
        self.right = right;
        self.detections += 1;
        self.detected_at = world.step_index;
        let poly = self.polygon(world);
        self.loose.clear();
        for i in 0..world.particles.len() {
            let x = world.particles.pos[i];
            if inside_polygon(&poly, x) {
                continue;
            }
            if (nearest_on(&poly, x) - x).norm() <= self.params.band {
                self.loose.push(i as u32);
            } else if let Err(k) = self.escaped.binary_search(&(i as u32)) {
                self.escaped.insert(k, i as u32);
            }
        }
        Ok(())
    }

    /// Detect the chains again: the band around the current chain is sampled, and every
    /// particle outside the current polygon.
    pub fn detect(&mut self, world: &World) -> Result<(), SimError> {
        let poly = self.polygon(world);
        let refs: Vec<Vec2> = self
            .left
            .iter()
            .chain(&self.right)
            .map(|n| node_at(world, n))
            .collect();
        let mut band = band_of(world, &refs, self.params.band);
        let mut crossed = 0;
        for (i, b) in band.iter_mut().enumerate() {
            if !inside_polygon(&poly, world.particles.pos[i]) {
                *b = true;
                let known = |v: &[u32]| v.binary_search(&(i as u32)).is_ok();
                if !known(&self.escaped) && !known(&self.loose) {
                    crossed += 1;
                }
            }
        }
        self.crossings += crossed;
        self.install(world, band).map_err(|why| SimError::Membrane {
            step: world.step_index,
            why: format!("the membrane chain broke and cannot be detected again: {why}"),
        })
    }

    /// The closed polygon, counter-clockwise: the left chain's platen end on the top platen,
    /// the left chain down, its end on the bottom platen, the right chain's end there, the
    /// right chain up, its end on the top platen.
    pub fn polygon(&self, world: &World) -> Vec<Vec2> {
        let (yb, yt) = (world.walls[BOTTOM].point.y, world.walls[TOP].point.y);
        let mut poly = Vec::with_capacity(self.left.len() + self.right.len() + 4);
        for (chain, y0, y1) in [(&self.left, yt, yb), (&self.right, yb, yt)] {
            let pts: Vec<Vec2> = chain.iter().map(|n| node_at(world, n)).collect();
            if let (Some(a), Some(b)) = (pts.first(), pts.last()) {
                poly.push(Vec2::new(a.x, y0));
                poly.extend_from_slice(&pts);
                poly.push(Vec2::new(b.x, y1));
            }
        }
        poly
    }

    /// The two sides as open polylines from platen to platen (left: top → bottom, right:
    /// bottom → top), end points on the platens.
    pub fn sides(&self, world: &World) -> [Vec<Vec2>; 2] {
        let poly = self.polygon(world);
        let k = self.left.len() + 2;
        [poly[..k].to_vec(), poly[k..].to_vec()]
    }

    /// The lengths of the polygon's platen edges (m): bottom, top. Under a uniform σ3 a
    /// platen carries σ3 × its edge (the membrane's vertical resultants, σ3 Δx per side, make
    /// up the difference between the two).
    pub fn platen_widths(&self, world: &World) -> [f64; 2] {
        let at = |n: &Node| node_at(world, n).x;
        match (
            self.left.first(),
            self.left.last(),
            self.right.first(),
            self.right.last(),
        ) {
            (Some(lt), Some(lb), Some(rb), Some(rt)) => [at(rb) - at(lb), at(rt) - at(lt)],
            _ => [0.0, 0.0],
        }
    }

    /// Area A (m²) and centroid of the polygon.
    pub fn area_centroid(&self, world: &World) -> (f64, Vec2) {
        polygon_area_centroid(&self.polygon(world))
    }

    /// The pressure forces of one side's polyline: (particle, point of application, force),
    /// in chain order, and their resultant.
    fn side_loads(&self, chain: &[Node], line: &[Vec2], out: &mut Vec<(u32, Vec2, Vec2)>) -> Vec2 {
        let s = self.params.pressure;
        let mut total = Vec2::ZERO;
        let last = line.len() - 1;
        for k in 0..last {
            let f = (line[k + 1] - line[k]).perp() * s;
            total += f;
            // line[k] is chain[k − 1]; the platen ends (k = 0, last) own nothing
            let (a, b) = (k.checked_sub(1), (k < last - 1).then_some(k));
            match (a, b) {
                (Some(a), Some(b)) => {
                    out.push((chain[a].particle, line[k], f * 0.5));
                    out.push((chain[b].particle, line[k + 1], f * 0.5));
                }
                (None, Some(b)) => out.push((chain[b].particle, line[k + 1], f)),
                (Some(a), None) => out.push((chain[a].particle, line[k], f)),
                (None, None) => {}
            }
        }
        total
    }

    /// The resultant membrane force on each side (N/m): left, right.
    pub fn resultants(&self, world: &World) -> [Vec2; 2] {
        let [l, r] = self.sides(world);
        let mut scratch = Vec::new();
        [
            self.side_loads(&self.left, &l, &mut scratch),
            self.side_loads(&self.right, &r, &mut scratch),
        ]
    }

    /// The chain itself asks for a new detection: an edge longer than `max_gap`, or a node
    /// that has gone beyond a platen (turned or pushed into it).
    fn needs_detection(&self, world: &World) -> bool {
        let (yb, yt) = (world.walls[BOTTOM].point.y, world.walls[TOP].point.y);
        let beyond = self.left.iter().chain(&self.right).any(|n| {
            let y = node_at(world, n).y;
            !(y > yb && y < yt)
        });
        beyond || self.longest_edge(world) > self.params.max_gap
    }

    /// Particles outside the polygon now and farther than `band` from it, with those found so
    /// at the detections so far (sorted ids): what has left the specimen through the membrane.
    pub fn escaped_now(&self, world: &World) -> Vec<u32> {
        let poly = self.polygon(world);
        let mut v: Vec<u32> = (0..world.particles.len())
            .filter(|&i| {
                let x = world.particles.pos[i];
                !inside_polygon(&poly, x) && (nearest_on(&poly, x) - x).norm() > self.params.band
            })
            .map(|i| i as u32)
            .chain(self.escaped.iter().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The power the membrane puts into the particles (W/m): Σ F·v + τ ω over the loaded
    /// particles (negative while the specimen dilates against it).
    pub fn power(&self, world: &World) -> f64 {
        let p = &world.particles;
        self.loaded
            .iter()
            .map(|&i| {
                let i = i as usize;
                p.external_force[i].dot(p.vel[i]) + p.external_torque[i] * p.omega[i]
            })
            .sum()
    }

    /// The longest edge between two chain nodes (m).
    pub fn longest_edge(&self, world: &World) -> f64 {
        let mut longest: f64 = 0.0;
        for chain in [&self.left, &self.right] {
            for w in chain.windows(2) {
                longest = longest.max((node_at(world, &w[1]) - node_at(world, &w[0])).norm());
            }
        }
        longest
    }

    /// The membrane's loads now: (particle, point of application, force), the chains' pressure
    /// forces and the pushes on the loose grains (at their centroids).
    pub fn point_loads(&self, world: &World) -> Vec<(u32, Vec2, Vec2)> {
        let [l, r] = self.sides(world);
        let mut loads = Vec::with_capacity(2 * (l.len() + r.len()));
        self.side_loads(&self.left, &l, &mut loads);
        self.side_loads(&self.right, &r, &mut loads);
        if !self.loose.is_empty() {
            let poly = self.polygon(world);
            for &i in &self.loose {
                let k = i as usize;
                let x = world.particles.pos[k];
                if inside_polygon(&poly, x) {
                    continue; // back inside: the next detection places it
                }
                let d = nearest_on(&poly, x) - x;
                let n = d * (1.0 / d.norm().max(1e-300));
                // the grain's width across the push, in its body frame
                let shape = &world.shapes[world.particles.shape[k] as usize];
                let phi = n.perp().angle() - world.particles.angle[k];
                let width = shape.support(phi) + shape.support(phi + std::f64::consts::PI);
                loads.push((i, x, n * (self.params.pressure * width)));
            }
        }
        loads
    }

    /// Before a step: detect again when due (interval or a stretched edge), then set the
    /// membrane's external forces and torques on the chain particles (and clear those of the
    /// particles that left the chain).
    pub fn apply(&mut self, world: &mut World) -> Result<(), SimError> {
        let due = world.step_index >= self.detected_at + self.params.interval;
        if due {
            self.detect(world)?;
        } else if self.needs_detection(world) {
            self.stretched_detections += 1;
            self.detect(world)?;
        }
        let p = &mut world.particles;
        for &i in &self.loaded {
            p.external_force[i as usize] = Vec2::ZERO;
            p.external_torque[i as usize] = 0.0;
        }
        let loads = self.point_loads(world);
        let p = &mut world.particles;
        let mut loaded = Vec::with_capacity(loads.len());
        for (i, at, f) in loads {
            let k = i as usize;
            p.external_force[k] += f;
            p.external_torque[k] += (at - p.pos[k]).cross(f);
            loaded.push(i);
        }
        loaded.sort_unstable();
        loaded.dedup();
        self.loaded = loaded;
        Ok(())
    }

    /// Remove the membrane's loads from the particles.
    pub fn release(&mut self, world: &mut World) {
        for &i in &self.loaded {
            world.particles.external_force[i as usize] = Vec2::ZERO;
            world.particles.external_torque[i as usize] = 0.0;
        }
        self.loaded.clear();
    }

    /// How well the polygon envelops the specimen: (A − A_s/(1 − n))/(A_s/(1 − n)), A the
    /// polygon's area, A_s the particles' area and 1 − n the solid fraction inside the polygon
    /// measured on a raster of pitch `pitch` (m): the share of the raster points inside the
    /// polygon that lie inside a particle (outlines as 96-gons, overlaps counted once). 0 when
    /// every particle lies inside the polygon; a particle of area a left outside makes it
    /// about −a/A_s (its area counts in A_s, not in the raster).
    pub fn envelope_error(&self, world: &World, pitch: f64) -> f64 {
        let (fraction, area) =
            crate::measure::mask::solid_fraction(world, &self.polygon(world), pitch);
        let solid: f64 = (0..world.particles.len())
            .map(|i| world.shapes[world.particles.shape[i] as usize].area())
            .sum();
        let envelope = solid / fraction;
        (area - envelope) / envelope
    }

    /// The distinct particles of the two chains.
    pub fn chain_particles(&self) -> Vec<u32> {
        let mut v: Vec<u32> = self
            .left
            .iter()
            .chain(&self.right)
            .map(|n| n.particle)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }
}
