//! `stimshell shape`: PNG pictures of deformed shapes of a run, each side by side with the
//! reference surface in the same orthographic view and scale, with a caption.
//!
//! A step's picture shows the state; an event's shows the event state plus the scaled critical
//! mode `s φ`, with `s` chosen so that the largest mode displacement on the sampling grid is
//! [`MODE_SIZE`] of the reference surface's bounding-box diagonal (the caption gives `s`).
//! What is modelled is drawn (a symmetry-reduced model stays reduced; the caption says so),
//! or with `mirror` the whole structure, mirrored across the symmetry planes.

use crate::results::drawn::{self, DrawnMode};
use crate::results::render::{self, Canvas, Colours, Projection, View};
use crate::results::rundir::{PostError, RunDir};
use crate::shell::V3;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Largest drawn mode displacement as a fraction of the model size.
pub const MODE_SIZE: f64 = 0.1;
/// Pixels of one panel (width, height) and of the caption band above the panels.
const PANEL: [usize; 2] = [640, 520];
const CAPTION: usize = 84;
/// Background colour (white); anything else in a panel is the surface.
pub const BACKGROUND: [u8; 3] = [255, 255, 255];
/// +a₃ side orange, −a₃ side blue, in every panel.
const COLOURS: Colours = Colours { front: [235.0, 150.0, 70.0], back: [80.0, 140.0, 210.0] };

/// A step chosen on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepChoice {
    /// A global step index.
    Index(usize),
    /// The last recorded step.
    Last,
}

/// Parses `0,10,last`.
pub fn parse_steps(s: &str) -> Result<Vec<StepChoice>, String> {
    s.split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| match t {
            "last" => Ok(StepChoice::Last),
            _ => t
                .parse()
                .map(StepChoice::Index)
                .map_err(|_| format!("--steps: `{t}` is neither a step index nor `last`")),
        })
        .collect()
}

/// What to draw and where.
#[derive(Clone, Debug)]
pub struct ShapeOptions {
    /// Steps to draw (`None`: the last step, unless `events` is set).
    pub steps: Option<Vec<StepChoice>>,
    /// Also draw every event's mode.
    pub events: bool,
    /// View direction.
    pub view: View,
    /// Output file (several pictures: its stem gets `_step_NNNN` / `_mode_NNNNN_KIND`);
    /// default `DIR/shape/`.
    pub out: Option<PathBuf>,
    /// Sampling intervals per element and direction.
    pub per_element: usize,
    /// Mirror a symmetry-reduced model across its symmetry planes: the whole structure.
    pub mirror: bool,
}

/// Draws the chosen pictures of the run's model ([`crate::results::drawn`]); returns the files
/// written.
pub fn render(run: &RunDir, opts: &ShapeOptions) -> Result<Vec<PathBuf>, PostError> {
    let steps = resolve_steps(run, opts)?;
    let mut model = drawn::open(run, opts.per_element, opts.mirror)?;
    let modes = if opts.events { model.modes(run, false)? } else { Vec::new() };
    if steps.is_empty() && modes.is_empty() {
        return Err(PostError::Input(format!(
            "{}: --events but the run wrote no modes (modes/*.json)",
            run.dir.display()
        )));
    }
    crate::results::fonts::register();
    let count = steps.len() + modes.len();
    let view = view_line(&opts.view, &model.scope(run));
    let reference = model.reference();
    let mut written = Vec::new();
    for i in steps {
        let path = output_path(run, opts, &format!("step_{i:04}"), count);
        let shape = model.step(run, i, false)?.0;
        let lines = vec![step_caption(run, i), view.clone()];
        picture(&path, &reference.size, &reference.points, &shape.points, &opts.view, &lines, "deformed")?;
        written.push(path);
    }
    for m in &modes {
        let path = output_path(run, opts, &m.name, count);
        let (shifted, scale) = with_mode(m);
        let lines = vec![
            title(run, m.parameter, &m.what),
            format!("right: event state + s·φ (critical mode), s = {scale:.3e}: largest mode displacement {:.0} % of the model size", 100.0 * MODE_SIZE),
            view.clone(),
        ];
        picture(&path, &m.reference.size, &m.reference.points, &shifted, &opts.view, &lines, "mode")?;
        written.push(path);
    }
    Ok(written)
}

/// The event state plus s times the mode, s such that the largest mode displacement is
/// [`MODE_SIZE`] of the reference's diagonal; and s.
fn with_mode(m: &DrawnMode) -> (Vec<V3>, f64) {
    let peak = m.field.iter().map(|w| w.norm()).fold(0.0, f64::max);
    let scale = if peak > 0.0 { MODE_SIZE * drawn::diagonal(&m.reference.points) / peak } else { 0.0 };
    (m.state.points.iter().zip(&m.field).map(|(x, v)| x + scale * v).collect(), scale)
}

/// The chosen step indices, checked against the recorded range.
pub(crate) fn resolve_steps(run: &RunDir, opts: &ShapeOptions) -> Result<Vec<usize>, PostError> {
    let last = run.steps.len() - 1;
    let default = if opts.events { Vec::new() } else { vec![StepChoice::Last] };
    opts.steps
        .clone()
        .unwrap_or(default)
        .into_iter()
        .map(|c| match c {
            StepChoice::Last => Ok(last),
            StepChoice::Index(i) if i <= last => Ok(i),
            StepChoice::Index(i) => Err(PostError::Input(format!(
                "step {i} out of range: {} has steps {}",
                run.dir.display(),
                run.range_text()
            ))),
        })
        .collect()
}

pub(crate) fn output_path(run: &RunDir, opts: &ShapeOptions, name: &str, count: usize) -> PathBuf {
    match &opts.out {
        Some(f) if count == 1 => f.clone(),
        Some(f) => {
            let stem = f.file_stem().map_or("shape".into(), |s| s.to_string_lossy().into_owned());
            f.with_file_name(format!("{stem}_{name}.png"))
        }
        None => run.dir.join("shape").join(format!("{name}.png")),
    }
}

/// The caption of step `i`'s picture: study, parameter value, step, kind and branch.
pub(crate) fn step_caption(run: &RunDir, i: usize) -> String {
    let info = &run.steps[i];
    let at = format!("step {i} of {} ({}, branch {})", run.range_text(), info.kind, info.branch);
    title(run, info.parameter, &at)
}

/// `study — parameter = value — what`.
pub(crate) fn title(run: &RunDir, p: f64, what: &str) -> String {
    let study = &run.loaded.study;
    format!("{} — {} = {} — {what}", study.name, study.parameter.name, number(p))
}

/// The view and what is drawn (`scope`: [`crate::results::drawn::Drawn::scope`]).
fn view_line(view: &View, scope: &str) -> String {
    format!("orthographic, azimuth {}°, elevation {}°; left: reference, right: same view and scale; {scope}; orange: +a₃ side, blue: −a₃ side", view.azimuth_deg, view.elevation_deg)
}

pub(crate) fn number(p: f64) -> String {
    if p != 0.0 && (p.abs() < 1e-3 || p.abs() >= 1e5) {
        format!("{p:.4e}")
    } else {
        format!("{p:.6}")
    }
}

/// Renders the two panels and the caption into a PNG at `path`.
pub(crate) fn picture(
    path: &Path,
    size: &[usize; 2],
    reference: &[V3],
    shape: &[V3],
    view: &View,
    lines: &[String],
    label: &str,
) -> Result<(), PostError> {
    let out = |e: String| PostError::Output(format!("{}: {e}", path.display()));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| out(e.to_string()))?;
    }
    let (w, h) = (2 * PANEL[0], PANEL[1] + CAPTION);
    let mut canvas = Canvas::new(w, h, BACKGROUND);
    let proj = Projection::fit(view, &[reference, shape], PANEL, 24.0);
    let triangles = render::grid_triangles(*size);
    render::draw(&mut canvas, [0, CAPTION], &proj, reference, &triangles, &COLOURS);
    render::draw(&mut canvas, [PANEL[0], CAPTION], &proj, shape, &triangles, &COLOURS);
    let mut backend = BitMapBackend::new(path, (w as u32, h as u32));
    backend.blit_bitmap((0, 0), (w as u32, h as u32), &canvas.rgb).map_err(|e| out(e.to_string()))?;
    let root = backend.into_drawing_area();
    let font = |px: u32| (crate::results::fonts::FAMILY, px).into_font().color(&BLACK);
    for (k, line) in lines.iter().enumerate() {
        let px = if k == 0 { 20 } else { 14 };
        let y = if k == 0 { 8 } else { 36 + 20 * (k as i32 - 1) };
        root.draw(&Text::new(line.clone(), (12, y), font(px))).map_err(|e| out(e.to_string()))?;
    }
    for (x, text) in [(12, "reference"), (PANEL[0] as i32 + 12, label)] {
        root.draw(&Text::new(text.to_string(), (x, CAPTION as i32 + 6), font(16))).map_err(|e| out(e.to_string()))?;
    }
    // A thin divider so the two panels read as separate pictures.
    root.draw(&PathElement::new(
        vec![(PANEL[0] as i32, CAPTION as i32), (PANEL[0] as i32, h as i32)],
        RGBColor(200, 200, 200),
    ))
    .map_err(|e| out(e.to_string()))?;
    root.present().map_err(|e| out(e.to_string()))
}
