//! Pictures of scenes, paths and taut tethers (plotters, SVG or PNG by file extension).

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use tmpd_geom::{Scene, Shape, Vec2};
use tmpd_io::write_atomic;

/// Something drawn over the scene.
#[derive(Clone)]
pub enum Layer {
    /// A robot path, coloured by palette index; its start and end are marked.
    Path {
        /// The polyline.
        points: Vec<Vec2>,
        /// Palette index.
        color: usize,
    },
    /// A taut tether (drawn thick, red).
    Taut {
        /// The polyline.
        points: Vec<Vec2>,
    },
    /// A simulated cable (black).
    Cable {
        /// The particles, anchor to robot.
        points: Vec<Vec2>,
    },
    /// Candidate paths (thin, grey).
    Candidates {
        /// The polylines.
        paths: Vec<Vec<Vec2>>,
    },
}

/// One picture of a figure: a title, a scene and what is drawn over it.
pub struct Panel<'a> {
    /// Caption drawn above the panel.
    pub title: String,
    /// The scene.
    pub scene: &'a Scene,
    /// Drawn in order.
    pub layers: Vec<Layer>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
];
const TAUT: RGBColor = RGBColor(214, 39, 40);
const OBSTACLE: RGBColor = RGBColor(120, 120, 120);
const SIZE: u32 = 800;

/// Renders one scene to `.svg` or `.png` (atomically).
pub fn render_to_file(scene: &Scene, layers: Vec<Layer>, out: &Path) -> Result<()> {
    render_panels(&[Panel { title: String::new(), scene, layers }], out)
}

/// Renders panels side by side to `.svg` or `.png` (atomically).
pub fn render_panels(panels: &[Panel], out: &Path) -> Result<()> {
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let size =
        (SIZE * panels.len().max(1) as u32, SIZE + if panels.iter().any(|p| !p.title.is_empty()) { 40 } else { 0 });
    write_atomic(out, |tmp| match ext.as_deref() {
        Some("svg") => draw_all(SVGBackend::new(tmp, size).into_drawing_area(), panels, true),
        // Bitmaps get no captions: plotters draws text only into SVG without a font feature.
        Some("png") => draw_all(BitMapBackend::new(tmp, size).into_drawing_area(), panels, false),
        _ => bail!("unsupported picture format for {} (use .svg or .png)", out.display()),
    })
}

/// Renders frames as an animated `.gif` (`delay_ms` per frame, no captions), or as a strip of at most
/// `STRIP` evenly spaced frames side by side in `.svg` / `.png` (atomically).
pub fn render_animation(frames: &[Panel], out: &Path, delay_ms: u32) -> Result<()> {
    const STRIP: usize = 6;
    if frames.is_empty() {
        bail!("no frames to draw into {}", out.display());
    }
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if ext.as_deref() != Some("gif") {
        let picked: Vec<usize> = if frames.len() <= STRIP {
            (0..frames.len()).collect()
        } else {
            (0..STRIP).map(|k| k * (frames.len() - 1) / (STRIP - 1)).collect()
        };
        let strip: Vec<Panel> = picked
            .into_iter()
            .map(|i| Panel { title: frames[i].title.clone(), scene: frames[i].scene, layers: frames[i].layers.clone() })
            .collect();
        return render_panels(&strip, out);
    }
    // Bitmaps get no captions: plotters draws text only into SVG without a font feature.
    let size = (SIZE / 2, SIZE / 2);
    write_atomic(out, |tmp| {
        let backend =
            BitMapBackend::gif(tmp, size, delay_ms).map_err(|err| anyhow!("cannot start the GIF: {err:?}"))?;
        let root = backend.into_drawing_area();
        let e = |err: DrawingAreaErrorKind<_>| anyhow!("drawing failed: {err:?}");
        for f in frames {
            root.fill(&WHITE).map_err(e)?;
            draw(root.clone(), f.scene, &f.layers)?;
            root.present().map_err(e)?;
        }
        Ok(())
    })
}

fn draw_all<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[Panel], captions: bool) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing failed: {err:?}");
    root.fill(&WHITE).map_err(e)?;
    for (area, panel) in root.split_evenly((1, panels.len().max(1))).into_iter().zip(panels) {
        let area = if panel.title.is_empty() || !captions {
            area
        } else {
            area.titled(&panel.title, ("sans-serif", 28)).map_err(e)?
        };
        draw(area, panel.scene, &panel.layers)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, scene: &Scene, layers: &[Layer]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing failed: {err:?}");
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    let pad = 0.03 * (hi - lo).x.max((hi - lo).y);
    let area = root.margin(10, 10, 10, 10);
    let mut chart = ChartBuilder::on(&area)
        .build_cartesian_2d((lo.x - pad)..(hi.x + pad), (lo.y - pad)..(hi.y + pad))
        .map_err(e)?;
    let xy = |p: Vec2| (p.x, p.y);
    chart
        .draw_series(std::iter::once(Rectangle::new([xy(lo), xy(hi)], ShapeStyle::from(&BLACK).stroke_width(2))))
        .map_err(e)?;
    for o in &scene.obstacles {
        let color = if o.fixed == Some(false) { OBSTACLE.mix(0.55) } else { OBSTACLE.mix(0.85) };
        match o.shape {
            Shape::Circle { center, radius } => {
                let pts: Vec<(f64, f64)> = (0..96)
                    .map(|k| {
                        let t = std::f64::consts::TAU * k as f64 / 96.0;
                        (center.x + radius * t.cos(), center.y + radius * t.sin())
                    })
                    .collect();
                chart.draw_series(std::iter::once(Polygon::new(pts, color.filled()))).map_err(e)?;
            }
            Shape::Box { center, half_extents } => {
                let r = Rectangle::new([xy(center - half_extents), xy(center + half_extents)], color.filled());
                chart.draw_series(std::iter::once(r)).map_err(e)?;
            }
        }
    }
    for layer in layers {
        match layer {
            Layer::Path { points, color } => {
                let c = PALETTE[color % PALETTE.len()];
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        points.iter().map(|&p| xy(p)).collect::<Vec<_>>(),
                        c.stroke_width(2),
                    )))
                    .map_err(e)?;
                if let (Some(&a), Some(&b)) = (points.first(), points.last()) {
                    chart
                        .draw_series([Circle::new(xy(a), 6, BLACK.filled()), Circle::new(xy(b), 6, c.filled())])
                        .map_err(e)?;
                }
            }
            Layer::Candidates { paths } => {
                let s = RGBColor(150, 150, 150).mix(0.6).stroke_width(1);
                chart
                    .draw_series(
                        paths.iter().map(|p| PathElement::new(p.iter().map(|&q| xy(q)).collect::<Vec<_>>(), s)),
                    )
                    .map_err(e)?;
            }
            Layer::Cable { points } => {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        points.iter().map(|&p| xy(p)).collect::<Vec<_>>(),
                        BLACK.stroke_width(2),
                    )))
                    .map_err(e)?;
            }
            Layer::Taut { points } => {
                let s = TAUT.mix(0.8).stroke_width(4);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        points.iter().map(|&p| xy(p)).collect::<Vec<_>>(),
                        s,
                    )))
                    .map_err(e)?;
            }
        }
    }
    Ok(())
}
