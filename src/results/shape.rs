//! `stimshell shape`: PNG pictures of deformed shapes of a run, each side by side with the
//! reference surface in the same orthographic view and scale, with a caption.
//!
//! A step's picture shows the state; an event's shows the event state plus the scaled critical
//! mode `s φ`, with `s` chosen so that the largest mode displacement on the sampling grid is
//! [`MODE_SIZE`] of the reference surface's bounding-box diagonal (the caption gives `s`).
//! What is modelled is drawn (a symmetry-reduced model stays reduced; the caption says so),
//! or with `mirror` the whole structure, mirrored across the symmetry planes.

use crate::results::mirror::SampledGrid;
use crate::results::render::{self, Canvas, Colours, Projection, View};
use crate::results::rundir::{ModeFile, PostError, RunDir};
use crate::results::series::Sampler;
use crate::results::vtk::PointArray;
use crate::shell::V3;
use crate::study::SupportSpec;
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

/// One picture to draw.
enum Picture<'a> {
    Step(usize),
    Mode(&'a ModeFile),
}

/// Draws the chosen pictures; returns the files written.
pub fn render(run: &RunDir, opts: &ShapeOptions) -> Result<Vec<PathBuf>, PostError> {
    let modes = if opts.events { run.modes()? } else { Vec::new() };
    let mut pictures: Vec<Picture> = resolve_steps(run, opts)?.into_iter().map(Picture::Step).collect();
    pictures.extend(modes.iter().map(Picture::Mode));
    if pictures.is_empty() {
        return Err(PostError::Input(format!(
            "{}: --events but the run wrote no modes (modes/*.json)",
            run.dir.display()
        )));
    }
    let mut sampler =
        if opts.mirror { Sampler::mirrored(run, opts.per_element)? } else { Sampler::new(run, opts.per_element)? };
    crate::results::fonts::register();
    let names: Vec<String> = pictures
        .iter()
        .map(|p| match p {
            Picture::Step(i) => format!("step_{i:04}"),
            Picture::Mode(m) => format!("mode_{:05}_{}", m.step, m.kind),
        })
        .collect();
    let mut written = Vec::new();
    let reference = sampler.whole(&vec![0.0; sampler.problem.model.full_len()], Vec::new(), &[]).0;
    for (pic, name) in pictures.iter().zip(&names) {
        let path = output_path(run, opts, name, pictures.len());
        let (shape, caption) = match pic {
            Picture::Step(i) => step_shape(run, &mut sampler, *i)?,
            Picture::Mode(m) => mode_shape(run, &mut sampler, m)?,
        };
        let mut lines = caption;
        lines.push(view_line(run, &opts.view, opts.mirror));
        let label = if matches!(pic, Picture::Mode(_)) { "mode" } else { "deformed" };
        picture(&path, &reference.size, &reference.points, &shape.points, &opts.view, &lines, label)?;
        written.push(path);
    }
    Ok(written)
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

/// Positions of a step's state and its caption lines.
fn step_shape(run: &RunDir, s: &mut Sampler, i: usize) -> Result<(SampledGrid, Vec<String>), PostError> {
    let u = s.full(&run.state(i)?)?;
    Ok((s.whole(&u, Vec::new(), &[]).0, vec![step_caption(run, i)]))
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

/// Positions of an event state plus the scaled mode, and the caption lines (with the scale).
fn mode_shape(run: &RunDir, s: &mut Sampler, m: &ModeFile) -> Result<(SampledGrid, Vec<String>), PostError> {
    let u = s.full(&run.state(m.step)?)?;
    let phi = s.mode_dofs(m)?;
    let reference = s.positions(&vec![0.0; phi.len()]);
    let peak = s.displacements(&phi).iter().map(|w| w.norm()).fold(0.0, f64::max);
    let scale = if peak > 0.0 { MODE_SIZE * diagonal(&reference) / peak } else { 0.0 };
    let lines = vec![
        title(run, m.parameter, &format!("{} at step {}", m.kind, m.step)),
        format!("right: event state + s·φ (critical mode), s = {scale:.3e}: largest mode displacement {:.0} % of the model size", 100.0 * MODE_SIZE),
    ];
    Ok((mirrored_mode(s, &u, &phi, scale, &m.antisymmetric_about), lines))
}

/// The event state plus `scale` times the mode, mirrored: the state even across every plane,
/// the mode odd across the planes of the edges `antisymmetric`.
fn mirrored_mode(s: &Sampler, u: &[f64], phi: &[f64], scale: f64, antisymmetric: &[String]) -> SampledGrid {
    let mode = PointArray::vectors("mode", &s.displacements(phi));
    let (mut grid, arrays) = s.whole(u, vec![mode], antisymmetric);
    for (x, m) in grid.points.iter_mut().zip(arrays[0].values.chunks_exact(3)) {
        *x += scale * V3::new(m[0], m[1], m[2]);
    }
    grid
}

/// The view and what is drawn.
fn view_line(run: &RunDir, view: &View, mirrored: bool) -> String {
    let planes: Vec<String> = run
        .loaded
        .study
        .supports
        .iter()
        .filter_map(|s| match s {
            SupportSpec::Symmetry { normal, .. } => Some(format!("{normal:?}").to_lowercase()),
            _ => None,
        })
        .collect();
    let model = if planes.is_empty() {
        "the whole model".to_string()
    } else if mirrored {
        format!("mirrored to the whole structure across the symmetry planes ⊥ {}", planes.join(", "))
    } else {
        format!("as modelled: symmetry-reduced (symmetry planes ⊥ {})", planes.join(", "))
    };
    format!("orthographic, azimuth {}°, elevation {}°; left: reference, right: same view and scale; {model}; orange: +a₃ side, blue: −a₃ side", view.azimuth_deg, view.elevation_deg)
}

pub(crate) fn number(p: f64) -> String {
    if p != 0.0 && (p.abs() < 1e-3 || p.abs() >= 1e5) {
        format!("{p:.4e}")
    } else {
        format!("{p:.6}")
    }
}

/// Bounding-box diagonal of points, m.
pub(crate) fn diagonal(x: &[V3]) -> f64 {
    let lo = x.iter().fold(V3::repeat(f64::INFINITY), |a, b| a.inf(b));
    let hi = x.iter().fold(V3::repeat(f64::NEG_INFINITY), |a, b| a.sup(b));
    (hi - lo).norm()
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
