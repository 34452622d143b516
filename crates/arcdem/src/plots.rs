//! PNG pictures: particles as their true outlines, the orientation rose diagram, and the
//! stress-ratio and volumetric-strain curves (the paper's Figure 4). Every file is drawn to a
//! temporary name and renamed into place.

use anyhow::Result;
use arcdem_core::World;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing: {e}")
}

/// DejaVu Sans (Bitstream Vera licence, `assets/DejaVuSans-LICENSE.txt`), embedded so that
/// plots need no system fonts.
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn atomic_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<()>,
) -> Result<()> {
    register_font();
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw(&root)?;
        root.present().map_err(err)?;
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// How particles are coloured.
#[derive(Clone)]
pub enum Colouring {
    /// By size class.
    Size,
    /// By long-axis orientation (a cyclic hue over 180°).
    Orientation,
    /// By a value per particle on a diverging scale: blue at −`limit`, white at 0, red at
    /// +`limit` (clipped beyond).
    Diverging {
        /// one value per particle
        values: Vec<f64>,
        /// the value drawn full red (> 0)
        limit: f64,
    },
}

fn diverging(v: f64, limit: f64) -> RGBColor {
    let t = (v / limit).clamp(-1.0, 1.0);
    let w = (255.0 * (1.0 - t.abs())) as u8;
    if t >= 0.0 {
        RGBColor(255, w, w)
    } else {
        RGBColor(w, w, 255)
    }
}

fn hue(h: f64) -> RGBColor {
    let h = h.rem_euclid(1.0) * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let m = |v: f64| (60.0 + 170.0 * v) as u8;
    RGBColor(m(r), m(g), m(b))
}

/// Draw the particles (and the walls' positions as a frame) of `world` in the box
/// [x0, x1] × [y0, y1] (m): at least 900 px wide, and large enough that the thinnest grain is
/// about 6 px across (a paper-size pack is 3 600 px wide), up to 4 000 px a side.
pub fn draw_world(
    world: &World,
    bounds: [f64; 4],
    colouring: Colouring,
    title: &str,
    path: &Path,
    overlay: &[Overlay],
) -> Result<()> {
    let [x0, y0, x1, y1] = bounds;
    let thinnest = world
        .shapes
        .iter()
        .map(|s| 2.0 * s.min_half_width())
        .fold(f64::INFINITY, f64::min);
    let (w, h) = (x1 - x0, y1 - y0);
    let scale = (880.0 / w)
        .max(6.0 / thinnest)
        .min(3980.0 / w)
        .min(3950.0 / h.max(1e-12));
    let px_w = ((w * scale) as u32 + 20).max(100);
    let font = 16.0 * (px_w as f64 / 900.0).max(1.0); // the title, with room above the grains
    let px_h = ((h * scale) as u32 + 10 + (2.5 * font) as u32).clamp(80, 4100);
    let to_px = |x: f64, y: f64| {
        (
            10 + ((x - x0) * scale) as i32,
            px_h as i32 - 10 - ((y - y0) * scale) as i32,
        )
    };
    atomic_png(path, (px_w, px_h), |root| {
        let size_colours = [
            RGBColor(31, 119, 180),
            RGBColor(255, 127, 14),
            RGBColor(44, 160, 44),
            RGBColor(214, 39, 40),
        ];
        let p = &world.particles;
        for i in 0..p.len() {
            let s = &world.shapes[p.shape[i] as usize];
            let pts: Vec<(i32, i32)> = s
                .polygon(24)
                .into_iter()
                .map(|q| {
                    let g = p.pos[i] + q.rotate(p.angle[i]);
                    to_px(g.x, g.y)
                })
                .collect();
            let c = match &colouring {
                Colouring::Size => size_colours[p.shape[i] as usize % size_colours.len()],
                Colouring::Orientation => hue(p.angle[i] / std::f64::consts::PI),
                Colouring::Diverging { values, limit } => diverging(values[i], *limit),
            };
            root.draw(&Polygon::new(pts.clone(), c.filled()))
                .map_err(err)?;
            let mut closed = pts;
            closed.push(closed[0]);
            root.draw(&PathElement::new(closed, BLACK.mix(0.6).stroke_width(1)))
                .map_err(err)?;
        }
        for o in overlay {
            let pts: Vec<(i32, i32)> = o.points.iter().map(|q| to_px(q.x, q.y)).collect();
            let (r, g, b) = o.colour;
            let width = (o.width * px_w as f64 / 900.0).max(1.0).round() as u32;
            root.draw(&PathElement::new(
                pts,
                RGBColor(r, g, b).stroke_width(width),
            ))
            .map_err(err)?;
        }
        root.draw(&Text::new(
            title.to_string(),
            (12, 4),
            ("sans-serif", font).into_font(),
        ))
        .map_err(err)?;
        Ok(())
    })
}

/// A polyline drawn over the particles of [`draw_world`] (world coordinates, m).
pub struct Overlay {
    /// The points, in order.
    pub points: Vec<arcdem_core::Vec2>,
    /// Colour (r, g, b).
    pub colour: (u8, u8, u8),
    /// Line width in pixels of a 900-pixel-wide picture.
    pub width: f64,
}

/// Rose diagram of long-axis orientations (axial data on [0°, 180°), mirrored), `bins` bins.
pub fn rose(angles: &[f64], bins: usize, title: &str, path: &Path) -> Result<()> {
    let pi = std::f64::consts::PI;
    let mut counts = vec![0usize; bins];
    for &a in angles {
        let t = a.rem_euclid(pi);
        counts[((t / pi * bins as f64) as usize).min(bins - 1)] += 1;
    }
    let total = angles.len().max(1) as f64;
    let fmax = counts.iter().copied().max().unwrap_or(1).max(1) as f64 / total;
    atomic_png(path, (600, 640), |root| {
        let (cx, cy, rmax) = (300.0, 330.0, 260.0);
        for ring in 1..=4 {
            let r = rmax * ring as f64 / 4.0;
            root.draw(&Circle::new(
                (cx as i32, cy as i32),
                r as i32,
                BLACK.mix(0.2).stroke_width(1),
            ))
            .map_err(err)?;
        }
        for (k, &c) in counts.iter().enumerate() {
            let r = rmax * (c as f64 / total) / fmax;
            for mirror in [0.0, pi] {
                let (t0, t1) = (
                    mirror + pi * k as f64 / bins as f64,
                    mirror + pi * (k + 1) as f64 / bins as f64,
                );
                let mut pts = vec![(cx as i32, cy as i32)];
                for j in 0..=8 {
                    let t = t0 + (t1 - t0) * j as f64 / 8.0;
                    pts.push(((cx + r * t.cos()) as i32, (cy - r * t.sin()) as i32));
                }
                root.draw(&Polygon::new(pts, RGBColor(31, 119, 180).mix(0.8).filled()))
                    .map_err(err)?;
            }
        }
        root.draw(&PathElement::new(
            vec![(40, cy as i32), (560, cy as i32)],
            BLACK.mix(0.4),
        ))
        .map_err(err)?;
        root.draw(&Text::new(
            title.to_string(),
            (10, 8),
            ("sans-serif", 16).into_font(),
        ))
        .map_err(err)?;
        root.draw(&Text::new(
            format!(
                "outer ring = {:.1} % of particles per {:.0}° bin",
                100.0 * fmax,
                180.0 / bins as f64
            ),
            (10, 612),
            ("sans-serif", 14).into_font(),
        ))
        .map_err(err)?;
        Ok(())
    })
}

/// One curve of [`curves`]: a label and (ε1 %, σ1/σ3, εv %) points.
pub type Curve = (String, Vec<(f64, f64, f64)>);

/// Two panels like the paper's Figure 4: σ1/σ3 against ε1 and εv against ε1 (in %), with a
/// dashed vertical line at `range_end` (ε1 in %) when given: the end of the range a comparison
/// table covers.
pub fn curves(series: &[Curve], title: &str, range_end: Option<f64>, path: &Path) -> Result<()> {
    atomic_png(path, (900, 900), |root| {
        let panels = root.split_evenly((2, 1));
        let emax = series
            .iter()
            .flat_map(|(_, s)| s.iter().map(|r| r.0))
            .fold(1e-6, f64::max);
        let rmax = series
            .iter()
            .flat_map(|(_, s)| s.iter().map(|r| r.1))
            .fold(1.0, f64::max);
        let (vmin, vmax) = series
            .iter()
            .flat_map(|(_, s)| s.iter().map(|r| r.2))
            .fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let pad = 0.1 * (vmax - vmin).max(0.1);
        let palette = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(148, 103, 189),
            RGBColor(255, 127, 14),
            RGBColor(140, 86, 75),
            RGBColor(23, 190, 207),
        ];
        let mut top = ChartBuilder::on(&panels[0])
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..emax, 0.0..rmax * 1.1)
            .map_err(err)?;
        top.configure_mesh()
            .x_desc("axial strain ε1 (%)")
            .y_desc("stress ratio σ1/σ3")
            .draw()
            .map_err(err)?;
        let mut bottom = ChartBuilder::on(&panels[1])
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..emax, (vmin - pad)..(vmax + pad))
            .map_err(err)?;
        bottom
            .configure_mesh()
            .x_desc("axial strain ε1 (%)")
            .y_desc("volumetric strain εv (%, compression +)")
            .draw()
            .map_err(err)?;
        for (k, (name, s)) in series.iter().enumerate() {
            let c = palette[k % palette.len()];
            top.draw_series(LineSeries::new(
                s.iter().map(|r| (r.0, r.1)),
                c.stroke_width(2),
            ))
            .map_err(err)?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            bottom
                .draw_series(LineSeries::new(
                    s.iter().map(|r| (r.0, r.2)),
                    c.stroke_width(2),
                ))
                .map_err(err)?;
        }
        if let Some(e) = range_end {
            let dashed = |lo: f64, hi: f64| {
                let n = 24;
                (0..n).step_by(2).map(move |k| {
                    let y = |j: usize| lo + (hi - lo) * j as f64 / n as f64;
                    PathElement::new(vec![(e, y(k)), (e, y(k + 1))], BLACK.mix(0.6))
                })
            };
            top.draw_series(dashed(0.0, rmax * 1.1)).map_err(err)?;
            bottom
                .draw_series(dashed(vmin - pad, vmax + pad))
                .map_err(err)?;
        }
        top.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        Ok(())
    })
}
