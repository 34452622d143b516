//! ParaView snapshots of a shear (VTK XML unstructured grids through the `vtkio` crate, and a
//! `.pvd` time series of each, written here: a PVD is a dozen lines of XML that vtkio does not
//! produce). Every `vtk.interval_strain` of axial strain, at the start and at the end:
//!
//! - `vtk/particles_KKKK.vtu`: each particle's outline as a polygon (24 sides), with its id,
//!   size class, long-axis angle, rotation since the start of shearing, velocity, angular
//!   velocity, contact count and stress σ_p = −(1 − n)/A_p Σ (x_c − x_p) ⊗ F (its share of the
//!   Love–Weber sum; A_p its area, n the porosity inside the walls or the membrane, so that the
//!   area-weighted mean is the specimen's stress), with p = ½ tr σ_p and q = σ1 − σ3 (kPa);
//! - `vtk/contacts_KKKK.vtu`: a line per active contact between the two centroids (wall
//!   contacts: the centroid to the contact point), with the contact point, normal, normal and
//!   tangential force (N/m) and whether it slides: the force chains;
//! - `vtk/boundary_KKKK.vtu`: the walls (lines across the specimen), the membrane's chains
//!   (polylines) and the masks (polygons), with `kind` 0 wall, 1 membrane, 2 mask and `index`.
//!
//! `particles.pvd`, `contacts.pvd` and `boundary.pvd` in the run folder list the snapshots with
//! the axial strain (%) as their time. All coordinates in mm (z = 0).

use crate::output::write_atomic;
use anyhow::{Context, Result};
use arcdem_core::protocol::Biaxial;
use arcdem_core::{Vec2, World};
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

/// The three series.
pub const SERIES: [&str; 3] = ["particles", "contacts", "boundary"];

struct Grid {
    points: Vec<f64>,
    connectivity: Vec<u64>,
    offsets: Vec<u64>,
    types: Vec<CellType>,
    cell: Vec<Attribute>,
}

impl Grid {
    fn new() -> Self {
        Grid {
            points: Vec::new(),
            connectivity: Vec::new(),
            offsets: Vec::new(),
            types: Vec::new(),
            cell: Vec::new(),
        }
    }
    fn cell(&mut self, pts: &[Vec2], kind: CellType) {
        for p in pts {
            let k = (self.points.len() / 3) as u64;
            self.points.extend([p.x * 1e3, p.y * 1e3, 0.0]);
            self.connectivity.push(k);
        }
        self.offsets.push(self.connectivity.len() as u64);
        self.types.push(kind);
    }
    fn scalar(&mut self, name: &str, v: Vec<f64>) {
        self.cell.push(Attribute::scalars(name, 1).with_data(v));
    }
    fn vector(&mut self, name: &str, v: Vec<Vec2>) {
        let flat: Vec<f64> = v.iter().flat_map(|q| [q.x, q.y, 0.0]).collect();
        self.cell.push(Attribute::vectors(name).with_data(flat));
    }
    fn tensor(&mut self, name: &str, v: Vec<[[f64; 2]; 2]>) {
        let flat: Vec<f64> = v
            .iter()
            .flat_map(|s| [s[0][0], s[0][1], 0.0, s[1][0], s[1][1], 0.0, 0.0, 0.0, 0.0])
            .collect();
        self.cell.push(Attribute::tensors(name).with_data(flat));
    }
    fn write(self, path: &Path, title: &str) -> Result<()> {
        let vtk = Vtk {
            version: Version::new((1, 0)),
            byte_order: ByteOrder::LittleEndian,
            title: title.to_string(),
            file_path: None,
            data: DataSet::inline(UnstructuredGridPiece {
                points: self.points.into(),
                cells: Cells {
                    cell_verts: VertexNumbers::XML {
                        connectivity: self.connectivity,
                        offsets: self.offsets,
                    },
                    types: self.types,
                },
                data: Attributes {
                    point: Vec::new(),
                    cell: self.cell,
                },
            }),
        };
        // written beside and renamed into place (vtkio picks the format by the extension)
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("vtk");
        let tmp = path.with_file_name(format!("{stem}.tmp.vtu"));
        vtk.export(&tmp)
            .map_err(|e| anyhow::anyhow!("writing {}: {e:?}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
        Ok(())
    }
}

/// Write snapshot number `k` of shear `b` (files under `out/vtk`) and bring the `.pvd` series
/// in `out` up to date with `strains` (the axial strain of every snapshot so far, k included).
pub fn write_snapshot(
    out: &Path,
    k: usize,
    world: &World,
    b: &Biaxial,
    strains: &[f64],
) -> Result<()> {
    let dir = out.join("vtk");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let p = &world.particles;
    let n = p.len();
    let loads = b.point_loads(world);
    // porosity inside the specimen, for the particles' stresses
    let area = b.area(world);
    let fraction = if area > 0.0 { b.solid_area / area } else { 1.0 };
    let mut stress = vec![[[0.0; 2]; 2]; n];
    for &(i, x, f) in &loads {
        let r = x - p.pos[i];
        let s = &mut stress[i];
        s[0][0] -= r.x * f.x;
        s[0][1] -= 0.5 * (r.x * f.y + r.y * f.x);
        s[1][1] -= r.y * f.y;
    }
    for (i, s) in stress.iter_mut().enumerate() {
        let a = world.shapes[p.shape[i] as usize].area() / fraction;
        s[1][0] = s[0][1];
        for row in s.iter_mut() {
            for v in row.iter_mut() {
                *v /= a * 1e3; // kPa
            }
        }
    }
    // particles
    let mut g = Grid::new();
    let outlines: Vec<Vec<Vec2>> = world.shapes.iter().map(|s| s.polygon(24)).collect();
    for i in 0..n {
        let pts: Vec<Vec2> = outlines[p.shape[i] as usize]
            .iter()
            .map(|q| p.pos[i] + q.rotate(p.angle[i]))
            .collect();
        g.cell(&pts, CellType::Polygon);
    }
    g.scalar("id", (0..n).map(|i| i as f64).collect());
    g.scalar("size_class", p.shape.iter().map(|&s| s as f64).collect());
    g.scalar(
        "orientation_deg",
        p.angle
            .iter()
            .map(|a| a.rem_euclid(std::f64::consts::PI).to_degrees())
            .collect(),
    );
    g.scalar(
        "rotation_deg",
        (0..n)
            .map(|i| (p.angle[i] - b.angle0.get(i).copied().unwrap_or(p.angle[i])).to_degrees())
            .collect(),
    );
    g.vector("velocity_m_s", p.vel.clone());
    g.scalar("angular_velocity_rad_s", p.omega.clone());
    g.scalar("contacts", p.contacts.iter().map(|&c| c as f64).collect());
    g.scalar(
        "mean_stress_kpa",
        stress.iter().map(|s| 0.5 * (s[0][0] + s[1][1])).collect(),
    );
    g.scalar(
        "deviator_stress_kpa",
        stress
            .iter()
            .map(|s| {
                let h = 0.5 * (s[0][0] - s[1][1]);
                2.0 * (h * h + s[0][1] * s[0][1]).sqrt()
            })
            .collect(),
    );
    g.tensor("stress_kpa", stress);
    g.write(
        &dir.join(format!("particles_{k:04}.vtu")),
        "arcdem particles",
    )?;
    // contacts: particle pairs, then walls
    let mut g = Grid::new();
    let (mut point, mut normal, mut fnv, mut ftv, mut force, mut slide) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for (c, pr) in world.contacts.iter().zip(&world.neighbours.pairs) {
        if !c.active {
            continue;
        }
        g.cell(
            &[p.pos[pr[0] as usize], p.pos[pr[1] as usize]],
            CellType::Line,
        );
        point.push(c.point * 1e3);
        normal.push(c.normal);
        fnv.push(c.normal_force);
        ftv.push(c.tangential_force);
        force.push(c.force);
        slide.push(c.sliding as u8 as f64);
    }
    for w in world.wall_forces() {
        // as for a pair: the line from the particle to the wall's point, the normal from the
        // first to the second, the force on the second (the wall): −(the wall's on the particle)
        g.cell(&[p.pos[w.particle], w.point], CellType::Line);
        let nrm = -world.walls[w.wall].normal;
        point.push(w.point * 1e3);
        normal.push(nrm);
        fnv.push((-w.force).dot(nrm));
        ftv.push((-w.force).dot(nrm.perp()));
        force.push(-w.force);
        slide.push(0.0);
    }
    g.vector("contact_point_mm", point);
    g.vector("normal", normal);
    g.scalar("normal_force_n_per_m", fnv);
    g.scalar("tangential_force_n_per_m", ftv);
    g.vector("force_n_per_m", force);
    g.scalar("sliding", slide);
    g.write(&dir.join(format!("contacts_{k:04}.vtu")), "arcdem contacts")?;
    // boundary: walls, membrane, masks
    let mut g = Grid::new();
    let (mut kind, mut index) = (Vec::new(), Vec::new());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for i in 0..n {
        let r = world.bounding_radius(i);
        (x0, x1) = (x0.min(p.pos[i].x - r), x1.max(p.pos[i].x + r));
        (y0, y1) = (y0.min(p.pos[i].y - r), y1.max(p.pos[i].y + r));
    }
    for (k, w) in world.walls.iter().enumerate() {
        // the wall line across the particles' extent
        let t = w.tangent();
        let span = (x1 - x0).max(y1 - y0);
        let c = w.point + t * (Vec2::new(0.5 * (x0 + x1), 0.5 * (y0 + y1)) - w.point).dot(t);
        g.cell(
            &[c - t * (0.6 * span), c + t * (0.6 * span)],
            CellType::Line,
        );
        kind.push(0.0);
        index.push(k as f64);
    }
    if let Some(m) = &b.membrane {
        for (k, side) in m.sides(world).into_iter().enumerate() {
            g.cell(&side, CellType::PolyLine);
            kind.push(1.0);
            index.push(k as f64);
        }
    }
    for (k, m) in b.masks.iter().enumerate() {
        g.cell(&m.polygon(world), CellType::Polygon);
        kind.push(2.0);
        index.push(k as f64);
    }
    g.scalar("kind", kind);
    g.scalar("index", index);
    g.write(&dir.join(format!("boundary_{k:04}.vtu")), "arcdem boundary")?;
    for series in SERIES {
        let mut x = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (j, e) in strains.iter().enumerate() {
            x.push_str(&format!(
                "    <DataSet timestep=\"{:.6}\" group=\"\" part=\"0\" file=\"vtk/{series}_{j:04}.vtu\"/>\n",
                100.0 * e
            ));
        }
        x.push_str("  </Collection>\n</VTKFile>\n");
        write_atomic(&out.join(format!("{series}.pvd")), x.as_bytes())?;
    }
    Ok(())
}
