//! Drawing a [`Figure`] with plotters, to PNG (bitmap) or SVG (vector, text kept as `<text>`).
//!
//! Curves go through plotters' series (clipped to the plotting area, dashes by
//! `DashedLineSeries`); markers and the legend are drawn in pixel coordinates on the root area,
//! so that one function draws a marker both on the chart and in the legend (plotters' own
//! legend needs closures that outlive the backend, which borrows the output path).

use super::figure::{Curve, Figure, Marker, Shape, Stroke};
use super::style::*;
use super::{Format, PlotError};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Pixel coordinates (plotters-backend's `BackendCoord`, not re-exported by plotters).
type BackendCoord = (i32, i32);

/// Where the plotting area landed on the canvas and which data range it shows, so that callers
/// (and tests) can map data to pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Canvas size, px.
    pub size: (u32, u32),
    /// Pixel columns of the plotting area, [left, right).
    pub columns: (i32, i32),
    /// Pixel rows of the plotting area, [top, bottom).
    pub rows: (i32, i32),
    /// Data range of the x axis (log10 of the data when `log`).
    pub x: (f64, f64),
    /// Data range of the y axis (log10 of the data when `log`).
    pub y: (f64, f64),
    /// Axes are logarithmic.
    pub log: bool,
}

impl Frame {
    /// Pixel (column, row) of data point (x, y); approximate to a pixel.
    pub fn to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let (x, y) = if self.log { (x.log10(), y.log10()) } else { (x, y) };
        let fx = (x - self.x.0) / (self.x.1 - self.x.0);
        let fy = (y - self.y.0) / (self.y.1 - self.y.0);
        let col = self.columns.0 as f64 + fx * (self.columns.1 - self.columns.0 - 1) as f64;
        let row = self.rows.1 as f64 - 1.0 - fy * (self.rows.1 - self.rows.0 - 1) as f64;
        (col, row)
    }
}

/// Renders `fig` to `path`.
pub fn render(fig: &Figure, path: &Path, format: Format) -> Result<Frame, PlotError> {
    crate::results::fonts::register();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| PlotError::Output(format!("cannot create {}: {e}", dir.display())))?;
    }
    match format {
        Format::Png => {
            let root = BitMapBackend::new(path, SIZE).into_drawing_area();
            let frame = draw(&root, fig)?;
            root.present().map_err(|e| PlotError::Output(format!("writing {}: {e}", path.display())))?;
            Ok(frame)
        }
        Format::Svg => {
            let root = SVGBackend::new(path, SIZE).into_drawing_area();
            let frame = draw(&root, fig)?;
            root.present().map_err(|e| PlotError::Output(format!("writing {}: {e}", path.display())))?;
            Ok(frame)
        }
    }
}

fn drawing<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Output(format!("drawing failed: {e}"))
}

/// The figure in axis coordinates: log10 of positive data on log axes, other points dropped.
fn to_axes(fig: &Figure) -> Figure {
    if !fig.log {
        return fig.clone();
    }
    let t = |(x, y): (f64, f64)| (x > 0.0 && y > 0.0).then(|| (x.log10(), y.log10()));
    let mut f = fig.clone();
    for c in &mut f.curves {
        c.points = c.points.iter().filter_map(|p| t(*p)).collect();
    }
    f.markers.retain(|m| t(m.at).is_some());
    for m in &mut f.markers {
        m.at = t(m.at).unwrap_or(m.at);
    }
    f
}

/// Axis range covering `values` with 4 % margins (whole decades on log axes).
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if log {
        // Whole decades, with room so that no point sits on the frame.
        return ((lo - 0.1).floor(), (hi + 0.1).ceil());
    }
    // A constant curve still gets a readable axis around its value.
    let span = if hi > lo { hi - lo } else { lo.abs().max(1e-12) * 0.2 };
    let (lo, hi) = if hi > lo { (lo, hi) } else { (lo - span / 2.0, hi + span / 2.0) };
    (lo - 0.04 * span, hi + 0.04 * span)
}

/// Tick text of a linear axis whose range is `span` wide: the decimals its tick step needs
/// (plotters steps by 1, 2 or 5 × 10ᵏ, about a seventh of the span); scientific notation for
/// very large or small magnitudes.
fn linear_tick(v: f64, span: f64, magnitude: f64) -> String {
    if v == 0.0 || span <= 0.0 {
        return "0".into();
    }
    let raw = span / 7.0;
    let decade = 10f64.powf(raw.log10().floor());
    let step =
        [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * decade).find(|s| *s >= raw * 0.999).unwrap_or(10.0 * decade);
    if !(1e-3..1e5).contains(&magnitude) {
        let digits = ((magnitude / step).log10().floor().max(0.0) as usize).min(6);
        return format!("{v:.digits$e}");
    }
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// Tick text of a log axis at log10 value `v`: `10⁻³` at whole decades.
fn log_tick(v: f64) -> String {
    if (v - v.round()).abs() > 1e-9 {
        return format!("{:.1e}", 10f64.powf(v));
    }
    let sup = |c: char| match c {
        '-' => '⁻',
        '0' => '⁰',
        '1' => '¹',
        '2' => '²',
        '3' => '³',
        '4' => '⁴',
        '5' => '⁵',
        '6' => '⁶',
        '7' => '⁷',
        '8' => '⁸',
        _ => '⁹',
    };
    format!("10{}", (v.round() as i64).to_string().chars().map(sup).collect::<String>())
}

/// Line style of a curve.
fn line_style(c: &Curve) -> ShapeStyle {
    match c.stroke {
        Stroke::Reference => REFERENCE.stroke_width(THIN_PX),
        _ => c.colour.stroke_width(LINE_PX),
    }
}

/// A marker centred on pixel `at`.
fn draw_shape<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    shape: Shape,
    colour: RGBColor,
    at: BackendCoord,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let r = MARKER_PX;
    let (x, y) = at;
    let fill = colour.filled();
    match shape {
        Shape::Circle => root.draw(&Circle::new(at, r, fill)),
        Shape::Ring => root.draw(&Circle::new(at, r, colour.stroke_width(3))),
        Shape::Square => root.draw(&Rectangle::new([(x - r, y - r), (x + r, y + r)], fill)),
        Shape::Diamond => {
            root.draw(&Polygon::new(vec![(x, y - r - 3), (x + r + 3, y), (x, y + r + 3), (x - r - 3, y)], fill))
        }
        Shape::Triangle => root.draw(&Polygon::new(vec![(x, y - r - 2), (x + r + 2, y + r), (x - r - 2, y + r)], fill)),
    }
    .map_err(drawing)
}

/// The runs of finite points of a curve (a missing value breaks the line).
fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    points.split(|(x, y)| !(x.is_finite() && y.is_finite())).filter(|r| !r.is_empty()).map(<[_]>::to_vec).collect()
}

/// Draws the figure on `root` and returns where its plotting area is.
fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<Frame, PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(drawing)?;
    let f = to_axes(fig);
    let x = axis_range(f.points().map(|p| p.0), f.log);
    let y = axis_range(f.points().map(|p| p.1).chain(f.hlines.iter().copied()), f.log);
    let mut chart = ChartBuilder::on(root)
        .margin(24)
        .x_label_area_size(2 * LABEL_PX + 16)
        .y_label_area_size(4 * TICK_PX + 24)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(drawing)?;
    let (xspan, yspan) = (x.1 - x.0, y.1 - y.0);
    let (xmag, ymag) = (x.0.abs().max(x.1.abs()), y.0.abs().max(y.1.abs()));
    let log = f.log;
    let xfmt = move |v: &f64| if log { log_tick(*v) } else { linear_tick(*v, xspan, xmag) };
    let yfmt = move |v: &f64| if log { log_tick(*v) } else { linear_tick(*v, yspan, ymag) };
    let ticks = |(a, b): (f64, f64)| if log { ((b - a) as usize + 1).min(10) } else { 7 };
    chart
        .configure_mesh()
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(225, 225, 225).stroke_width(1))
        .axis_style(INK.stroke_width(2))
        .x_labels(ticks(x))
        .y_labels(ticks(y))
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .x_desc(f.xlabel.as_str())
        .y_desc(f.ylabel.as_str())
        .label_style((crate::results::fonts::FAMILY, TICK_PX))
        .axis_desc_style((crate::results::fonts::FAMILY, LABEL_PX))
        .draw()
        .map_err(drawing)?;
    let mut legend = Vec::new();
    for c in &f.hlines {
        chart.draw_series(LineSeries::new([(x.0, *c), (x.1, *c)], INK.stroke_width(THIN_PX))).map_err(drawing)?;
    }
    for c in &f.curves {
        draw_curve(&mut chart, c)?;
        if let Some(text) = &c.legend {
            add_entry(&mut legend, text, Glyph::Line(c.stroke, c.colour));
        }
    }
    for m in &f.markers {
        draw_marker(&chart, root, m)?;
        if let Some(text) = &m.legend {
            add_entry(&mut legend, text, Glyph::Marker(m.shape, m.colour));
        }
    }
    let data = occupied(&chart, &f);
    let (cols, rows) = chart.plotting_area().get_pixel_range();
    draw_legend(root, &legend, (cols.clone(), rows.clone()), &data)?;
    Ok(Frame { size: SIZE, columns: (cols.start, cols.end), rows: (rows.start, rows.end), x, y, log: f.log })
}

/// Pixels the figure's curves and markers cover (curves sampled every few pixels), for
/// placing the legend where it hides least.
fn occupied<DB: DrawingBackend>(chart: &Chart<'_, DB>, f: &Figure) -> Vec<BackendCoord> {
    let px = |p: &(f64, f64)| chart.backend_coord(p);
    let mut out: Vec<BackendCoord> =
        f.markers.iter().filter(|m| m.at.0.is_finite() && m.at.1.is_finite()).map(|m| px(&m.at)).collect();
    for c in &f.curves {
        for run in finite_runs(&c.points) {
            out.extend(run.first().map(px));
            for w in run.windows(2) {
                let (a, b) = (px(&w[0]), px(&w[1]));
                let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) / 4).max(1);
                out.extend((1..=n).map(|k| (a.0 + (b.0 - a.0) * k / n, a.1 + (b.1 - a.1) * k / n)));
            }
        }
    }
    out
}

type Chart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// One curve (all its finite runs).
fn draw_curve<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, c: &Curve) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let style = line_style(c);
    for run in finite_runs(&c.points) {
        match c.stroke {
            Stroke::Dashed => chart.draw_series(DashedLineSeries::new(run, DASH_PX.0, DASH_PX.1, style)),
            Stroke::Points => {
                chart
                    .draw_series(run.iter().map(|p| Circle::new(*p, MARKER_PX - 3, c.colour.filled())))
                    .map_err(drawing)?;
                chart.draw_series(LineSeries::new(run, style))
            }
            _ => chart.draw_series(LineSeries::new(run, style)),
        }
        .map_err(drawing)?;
    }
    Ok(())
}

/// One marker with its text, in pixel coordinates on the root area.
fn draw_marker<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    root: &DrawingArea<DB, Shift>,
    m: &Marker,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    if !(m.at.0.is_finite() && m.at.1.is_finite()) {
        return Ok(());
    }
    let at = chart.backend_coord(&m.at);
    draw_shape(root, m.shape, m.colour, at)?;
    if let Some(t) = &m.text {
        let pos = (at.0 + MARKER_PX + 4, at.1 - MARKER_PX - LEGEND_PX as i32);
        root.draw(&Text::new(t.clone(), pos, (crate::results::fonts::FAMILY, LEGEND_PX).into_font().color(&m.colour)))
            .map_err(drawing)?;
    }
    Ok(())
}

/// What a legend row shows left of its text.
#[derive(Clone, Copy, Debug)]
enum Glyph {
    /// A line segment in the curve's stroke.
    Line(Stroke, RGBColor),
    /// The marker.
    Marker(Shape, RGBColor),
}

/// Adds a legend row unless one with the same text exists (a branch has several runs).
fn add_entry(legend: &mut Vec<(String, Glyph)>, text: &str, glyph: Glyph) {
    if !legend.iter().any(|(t, _)| t == text) {
        legend.push((text.to_string(), glyph));
    }
}

/// Width of the glyph column of the legend, px.
const GLYPH_PX: i32 = 56;

/// The legend box in the corner of the plotting area that hides the fewest data points.
/// Drawn by hand rather than by plotters' series labels, whose legend closures must outlive
/// the backend (impossible for a backend borrowing its output path).
fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    legend: &[(String, Glyph)],
    area: (std::ops::Range<i32>, std::ops::Range<i32>),
    data: &[BackendCoord],
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    if legend.is_empty() {
        return Ok(());
    }
    let font =
        (crate::results::fonts::FAMILY, LEGEND_PX).into_font().color(&INK).pos(Pos::new(HPos::Left, VPos::Center));
    let mut text_w = 0;
    for (t, _) in legend {
        text_w = text_w.max(root.estimate_text_size(t, &font).map_err(drawing)?.0 as i32);
    }
    let row = LEGEND_PX as i32 + 10;
    let (w, h) = (GLYPH_PX + text_w + 36, row * legend.len() as i32 + 16);
    let (cols, rows) = area;
    let pad = 14;
    let corners = [
        (cols.start + pad, rows.start + pad),
        (cols.end - pad - w, rows.start + pad),
        (cols.start + pad, rows.end - pad - h),
        (cols.end - pad - w, rows.end - pad - h),
    ];
    // A marker hides under the box when its centre is within its size of the box.
    let m = MARKER_PX;
    let hidden = |(x0, y0): BackendCoord| {
        data.iter().filter(|(x, y)| (x0 - m..x0 + w + m).contains(x) && (y0 - m..y0 + h + m).contains(y)).count()
    };
    let (x0, y0) = corners.into_iter().min_by_key(|c| hidden(*c)).expect("four corners");
    root.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], WHITE.mix(0.9).filled())).map_err(drawing)?;
    root.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], RGBColor(160, 160, 160).stroke_width(2)))
        .map_err(drawing)?;
    for (i, (text, glyph)) in legend.iter().enumerate() {
        let yc = y0 + 8 + row * i as i32 + row / 2;
        let (ga, gb) = (x0 + 12, x0 + GLYPH_PX);
        let line = vec![(ga, yc), (gb, yc)];
        match *glyph {
            Glyph::Line(Stroke::Dashed, c) => {
                root.draw(&DashedPathElement::new(line, 10, 6, c.stroke_width(LINE_PX))).map_err(drawing)?
            }
            Glyph::Line(Stroke::Reference, _) => {
                root.draw(&PathElement::new(line, REFERENCE.stroke_width(THIN_PX))).map_err(drawing)?
            }
            Glyph::Line(stroke, c) => {
                root.draw(&PathElement::new(line, c.stroke_width(LINE_PX))).map_err(drawing)?;
                if stroke == Stroke::Points {
                    root.draw(&Circle::new(((ga + gb) / 2, yc), MARKER_PX - 3, c.filled())).map_err(drawing)?;
                }
            }
            Glyph::Marker(shape, c) => draw_shape(root, shape, c, ((ga + gb) / 2, yc))?,
        }
        root.draw(&Text::new(text.clone(), (x0 + GLYPH_PX + 16, yc), font.clone())).map_err(drawing)?;
    }
    Ok(())
}
