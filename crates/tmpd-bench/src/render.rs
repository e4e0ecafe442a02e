//! Pictures of scenes, paths and taut tethers (plotters, SVG or PNG by file extension).

use crate::error::{BenchError, Result};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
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
    /// The tether's anchor (a black square).
    Anchor {
        /// Where the tether is fixed.
        at: Vec2,
    },
    /// Goals in visiting order, numbered from 1 (the numbers in SVG only).
    Goals {
        /// The goals.
        points: Vec<Vec2>,
    },
    /// A layer listed in the picture's legend under `name`. A picture with a named layer gets a
    /// legend beside the map (SVG only: bitmaps have no text), which also tells base-map and
    /// added obstacles apart.
    Named {
        /// What the layer shows.
        name: String,
        /// The layer.
        layer: Box<Layer>,
    },
}

impl Layer {
    /// This layer, listed in the legend as `name`.
    pub fn named(self, name: impl Into<String>) -> Self {
        Layer::Named { name: name.into(), layer: Box::new(self) }
    }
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
const CANDIDATE: RGBColor = RGBColor(150, 150, 150);
/// Obstacles of the base map (and of scenes that do not say).
const BASE_OBSTACLE: RGBColor = RGBColor(96, 100, 112);
/// Obstacles a random scene added to the base map: a light fill with a dark rim, so the two kinds
/// differ in print and for colour-blind readers too.
const ADDED_OBSTACLE: RGBColor = RGBColor(238, 196, 128);
const ADDED_RIM: RGBColor = RGBColor(168, 120, 48);
const SIZE: u32 = 800;
/// Width of the legend column beside a map.
const LEGEND: u32 = 330;

/// Renders one scene to `.svg` or `.png` (atomically).
pub fn render_to_file(scene: &Scene, layers: Vec<Layer>, out: &Path) -> Result<()> {
    render_panels(&[Panel { title: String::new(), scene, layers }], out)
}

/// Renders panels side by side to `.svg` or `.png` (atomically).
pub fn render_panels(panels: &[Panel], out: &Path) -> Result<()> {
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    // Bitmaps get no text (captions, legend, goal numbers): plotters draws text only into SVG
    // without a font feature.
    let text = ext.as_deref() == Some("svg");
    let legend = if text && panels.iter().any(|p| has_legend(&p.layers)) { LEGEND } else { 0 };
    let caption = if text && panels.iter().any(|p| !p.title.is_empty()) { 40 } else { 0 };
    let size = ((SIZE + legend) * panels.len().max(1) as u32, SIZE + caption);
    write_atomic(out, |tmp| match ext.as_deref() {
        Some("svg") => draw_all(SVGBackend::new(tmp, size).into_drawing_area(), panels, true),
        Some("png") => draw_all(BitMapBackend::new(tmp, size).into_drawing_area(), panels, false),
        _ => Err(BenchError::PictureFormat { path: out.into(), supported: ".svg or .png" }),
    })
}

/// Renders frames as an animated `.gif` (`delay_ms` per frame, no captions), or as a strip of at most
/// `STRIP` evenly spaced frames side by side in `.svg` / `.png` (atomically).
pub fn render_animation(frames: &[Panel], out: &Path, delay_ms: u32) -> Result<()> {
    const STRIP: usize = 6;
    if frames.is_empty() {
        return Err(BenchError::NoFrames { path: out.into() });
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
            BitMapBackend::gif(tmp, size, delay_ms).map_err(|err| fail(format!("cannot start the GIF: {err:?}")))?;
        let root = backend.into_drawing_area();
        let e = |err: DrawingAreaErrorKind<_>| fail(err);
        for f in frames {
            root.fill(&WHITE).map_err(e)?;
            draw(root.clone(), f.scene, &f.layers, false)?;
            root.present().map_err(e)?;
        }
        Ok(())
    })
}

fn draw_all<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[Panel], text: bool) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(fail)?;
    for (area, panel) in root.split_evenly((1, panels.len().max(1))).into_iter().zip(panels) {
        let area = if panel.title.is_empty() || !text {
            area
        } else {
            area.titled(&panel.title, ("sans-serif", 28)).map_err(fail)?
        };
        draw(area, panel.scene, &panel.layers, text)?;
    }
    root.present().map_err(fail)?;
    Ok(())
}

fn fail(err: impl std::fmt::Debug) -> BenchError {
    BenchError::Drawing { reason: format!("{err:?}") }
}

/// Whether a picture of these layers gets a legend (when it can have text).
fn has_legend(layers: &[Layer]) -> bool {
    layers.iter().any(|l| matches!(l, Layer::Named { .. }))
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, scene: &Scene, layers: &[Layer], text: bool) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (map, legend) = if text && has_legend(layers) {
        let (w, _) = root.dim_in_pixel();
        let (map, legend) = root.split_horizontally(w.saturating_sub(LEGEND) as i32);
        (map, Some(legend))
    } else {
        (root, None)
    };
    let (lo, hi) = (scene.bounds.min, scene.bounds.max);
    let pad = 0.03 * (hi - lo).x.max((hi - lo).y);
    let area = map.margin(10, 10, 10, 10);
    let mut chart = ChartBuilder::on(&area)
        .build_cartesian_2d((lo.x - pad)..(hi.x + pad), (lo.y - pad)..(hi.y + pad))
        .map_err(fail)?;
    chart
        .draw_series(std::iter::once(Rectangle::new([xy(lo), xy(hi)], ShapeStyle::from(&BLACK).stroke_width(2))))
        .map_err(fail)?;
    for o in &scene.obstacles {
        let added = o.fixed == Some(false);
        let (fill, rim) = if added { (ADDED_OBSTACLE, ADDED_RIM) } else { (BASE_OBSTACLE, BASE_OBSTACLE) };
        let outline: Vec<(f64, f64)> = match o.shape {
            Shape::Circle { center, radius } => (0..=96)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / 96.0;
                    (center.x + radius * t.cos(), center.y + radius * t.sin())
                })
                .collect(),
            Shape::Box { center, half_extents: h } => {
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0)]
                    .into_iter()
                    .map(|(sx, sy)| (center.x + sx * h.x, center.y + sy * h.y))
                    .collect()
            }
        };
        chart.draw_series(std::iter::once(Polygon::new(outline.clone(), fill.filled()))).map_err(fail)?;
        chart.draw_series(std::iter::once(PathElement::new(outline, rim.stroke_width(2)))).map_err(fail)?;
    }
    for layer in layers {
        draw_layer(&mut chart, layer, text)?;
    }
    if let Some(legend) = legend {
        draw_legend(&legend, scene, layers)?;
    }
    Ok(())
}

fn xy(p: Vec2) -> (f64, f64) {
    (p.x, p.y)
}

fn line(points: &[Vec2]) -> Vec<(f64, f64)> {
    points.iter().map(|&p| xy(p)).collect()
}

fn goal_style() -> TextStyle<'static> {
    TextStyle::from(("sans-serif", 15).into_font()).pos(Pos::new(HPos::Center, VPos::Center))
}

fn draw_layer<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, layer: &Layer, text: bool) -> Result<()>
where
    DB::ErrorType: 'static,
{
    match layer {
        Layer::Path { points, color } => {
            let c = PALETTE[color % PALETTE.len()];
            chart.draw_series(std::iter::once(PathElement::new(line(points), c.stroke_width(2)))).map_err(fail)?;
            if let (Some(&a), Some(&b)) = (points.first(), points.last()) {
                chart
                    .draw_series([Circle::new(xy(a), 6, BLACK.filled()), Circle::new(xy(b), 6, c.filled())])
                    .map_err(fail)?;
            }
        }
        Layer::Candidates { paths } => {
            let s = CANDIDATE.mix(0.6).stroke_width(1);
            chart.draw_series(paths.iter().map(|p| PathElement::new(line(p), s))).map_err(fail)?;
        }
        Layer::Cable { points } => {
            chart.draw_series(std::iter::once(PathElement::new(line(points), BLACK.stroke_width(2)))).map_err(fail)?;
        }
        Layer::Taut { points } => {
            let s = TAUT.mix(0.8).stroke_width(4);
            chart.draw_series(std::iter::once(PathElement::new(line(points), s))).map_err(fail)?;
        }
        Layer::Anchor { at } => {
            let square = EmptyElement::at(xy(*at))
                + Rectangle::new([(-8, -8), (8, 8)], WHITE.filled())
                + Rectangle::new([(-6, -6), (6, 6)], BLACK.filled());
            chart.draw_series(std::iter::once(square)).map_err(fail)?;
        }
        Layer::Goals { points } => {
            for (k, &p) in points.iter().enumerate() {
                let marker = EmptyElement::at(xy(p))
                    + Circle::new((0, 0), 11, WHITE.filled())
                    + Circle::new((0, 0), 11, BLACK.stroke_width(2));
                if text {
                    let number = Text::new(format!("{}", k + 1), (0, 0), goal_style());
                    chart.draw_series(std::iter::once(marker + number)).map_err(fail)?;
                } else {
                    chart.draw_series(std::iter::once(marker)).map_err(fail)?;
                }
            }
        }
        Layer::Named { layer, .. } => draw_layer(chart, layer, text)?,
    }
    Ok(())
}

/// The legend: every named layer, then the kinds of obstacle the scene has.
fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, scene: &Scene, layers: &[Layer]) -> Result<()>
where
    DB::ErrorType: 'static,
{
    enum Swatch<'a> {
        Layer(&'a Layer),
        Obstacle { fill: RGBColor, rim: RGBColor },
    }
    let mut entries: Vec<(&str, Swatch)> = Vec::new();
    for l in layers {
        if let Layer::Named { name, layer } = l {
            entries.push((name, Swatch::Layer(layer)));
        }
    }
    let has = |fixed: Option<bool>| scene.obstacles.iter().any(|o| o.fixed == fixed);
    if has(Some(true)) {
        entries.push(("base-map obstacle", Swatch::Obstacle { fill: BASE_OBSTACLE, rim: BASE_OBSTACLE }));
    }
    if has(Some(false)) {
        entries.push(("added obstacle", Swatch::Obstacle { fill: ADDED_OBSTACLE, rim: ADDED_RIM }));
    }
    if has(None) {
        entries.push(("obstacle", Swatch::Obstacle { fill: BASE_OBSTACLE, rim: BASE_OBSTACLE }));
    }
    let label = TextStyle::from(("sans-serif", 19).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    let (x0, x1) = (14, 58);
    for (k, (name, swatch)) in entries.iter().enumerate() {
        let y = 40 + 36 * k as i32;
        let mid = (x0 + x1) / 2;
        match swatch {
            Swatch::Obstacle { fill, rim } => {
                area.draw(&Rectangle::new([(x0 + 6, y - 11), (x1 - 6, y + 11)], fill.filled())).map_err(fail)?;
                area.draw(&Rectangle::new([(x0 + 6, y - 11), (x1 - 6, y + 11)], rim.stroke_width(2))).map_err(fail)?;
            }
            Swatch::Layer(layer) => draw_swatch(area, layer, (x0, x1, mid, y))?,
        }
        area.draw(&Text::new(name.to_string(), (x1 + 14, y), label.clone())).map_err(fail)?;
    }
    Ok(())
}

/// A small picture of `layer` for its legend entry, between `x0` and `x1` around height `y`.
fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    layer: &Layer,
    (x0, x1, mid, y): (i32, i32, i32, i32),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    match layer {
        Layer::Path { color, .. } => {
            let c = PALETTE[color % PALETTE.len()];
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], c.stroke_width(2))).map_err(fail)?;
            area.draw(&Circle::new((x1, y), 6, c.filled())).map_err(fail)?;
        }
        Layer::Taut { .. } => {
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], TAUT.mix(0.8).stroke_width(4))).map_err(fail)?;
        }
        Layer::Cable { .. } => {
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], BLACK.stroke_width(2))).map_err(fail)?;
        }
        Layer::Candidates { .. } => {
            for dy in [-6, 0, 6] {
                let wave = vec![(x0, y + dy), (mid, y + dy - 4), (x1, y + dy)];
                area.draw(&PathElement::new(wave, CANDIDATE.mix(0.6).stroke_width(1))).map_err(fail)?;
            }
        }
        Layer::Anchor { .. } => {
            area.draw(&Rectangle::new([(mid - 6, y - 6), (mid + 6, y + 6)], BLACK.filled())).map_err(fail)?;
        }
        Layer::Goals { .. } => {
            area.draw(&Circle::new((mid, y), 11, WHITE.filled())).map_err(fail)?;
            area.draw(&Circle::new((mid, y), 11, BLACK.stroke_width(2))).map_err(fail)?;
            area.draw(&Text::new("1".to_string(), (mid, y), goal_style())).map_err(fail)?;
        }
        Layer::Named { layer, .. } => draw_swatch(area, layer, (x0, x1, mid, y))?,
    }
    Ok(())
}
