//! `stimshell vtk` and `stimshell shape` on real runs: the VTK files read back and agree with the
//! model, curvatures match closed-form states, the time series are complete and increasing, the
//! pictures show the surfaces, and bad input is rejected with exit code 2.
//!
//! Runs: the cantilever rolled by an end moment (35 steps, one bifurcation mode, ≈ 2 s) and the
//! swelling bilayer strip (13 steps, ≈ 0.5 s), each once per test process.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use stimshell::model::problem::ShellProblem;
use stimshell::results::states::StateFile;
use stimshell::study::LoadedStudy;

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_stimshell"))
}

fn study_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("studies").join(format!("{name}.json"))
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stimshell-shape-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs a study through the library, then `stimshell vtk` on its directory (once per process).
fn prepared(name: &'static str, cell: &'static OnceLock<PathBuf>) -> &'static Path {
    cell.get_or_init(|| {
        let dir = tmp(name);
        let loaded = stimshell::study::load(&study_path(name)).unwrap();
        let s = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        assert_eq!(s.status, "completed");
        let out = exe().arg("vtk").arg(&dir).output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        dir
    })
}

fn cantilever() -> &'static Path {
    static C: OnceLock<PathBuf> = OnceLock::new();
    prepared("cantilever_moment", &C)
}

/// The snap-through roof on a coarse mesh: a path with folds and bifurcations, so modes.
fn roof() -> &'static Path {
    static C: OnceLock<PathBuf> = OnceLock::new();
    prepared("panel_snap_through", &C)
}

fn bilayer() -> &'static Path {
    static C: OnceLock<PathBuf> = OnceLock::new();
    prepared("bilayer_strip", &C)
}

/// A parsed `.vts`: grid extent and arrays (name → components, values).
struct Vts {
    extent: [usize; 2],
    arrays: BTreeMap<String, (usize, Vec<f64>)>,
}

impl Vts {
    fn array(&self, name: &str) -> &(usize, Vec<f64>) {
        self.arrays.get(name).unwrap_or_else(|| panic!("no array {name}"))
    }

    /// Point `i` of array `name`.
    fn at(&self, name: &str, i: usize) -> &[f64] {
        let (k, v) = self.array(name);
        &v[k * i..k * i + k]
    }
}

/// Value of attribute `key` in an XML tag.
fn attr<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
    let start = tag.find(&format!(" {key}=\""))? + key.len() + 3;
    Some(&tag[start..start + tag[start..].find('"')?])
}

/// Reads the Points and PointData arrays (ascii DataArray elements) of a structured grid.
fn parse_vts(path: &Path) -> Vts {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.starts_with("<?xml") && text.contains(r#"<VTKFile type="StructuredGrid""#), "{}", path.display());
    let piece = &text[text.find("<Piece").unwrap()..];
    let ext: Vec<usize> =
        attr(&piece[..piece.find('>').unwrap()], "Extent").unwrap().split(' ').map(|s| s.parse().unwrap()).collect();
    let mut arrays = BTreeMap::new();
    let mut rest = piece;
    while let Some(i) = rest.find("<DataArray") {
        rest = &rest[i..];
        let close = rest.find('>').unwrap();
        let tag = &rest[..close];
        let end = rest.find("</DataArray>").unwrap();
        let values: Vec<f64> = rest[close + 1..end].split_whitespace().map(|s| s.parse().unwrap()).collect();
        let k: usize = attr(tag, "NumberOfComponents").unwrap().parse().unwrap();
        assert_eq!(values.len() % k, 0);
        arrays.insert(attr(tag, "Name").unwrap().to_string(), (k, values));
        rest = &rest[end..];
    }
    Vts { extent: [ext[1] + 1, ext[3] + 1], arrays }
}

/// (timestep, file) entries of a `.pvd`.
fn parse_pvd(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| (attr(l, "timestep").unwrap().parse().unwrap(), attr(l, "file").unwrap().to_string()))
        .collect()
}

/// (branch, parameter, kind) of every line of steps.jsonl.
fn steps(dir: &Path) -> Vec<(usize, f64, String)> {
    let text = std::fs::read_to_string(dir.join("steps.jsonl")).unwrap();
    text.lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (
                v["branch"].as_u64().unwrap() as usize,
                v["parameter"].as_f64().unwrap(),
                v["kind"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// The (step, kind) of a run's folds and bifurcations, which wrote modes.
fn mode_events(dir: &Path) -> Vec<(usize, String)> {
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let events = r["events"].as_array().unwrap();
    events
        .iter()
        .filter(|e| e["mode"].is_string())
        .map(|e| (e["step"].as_u64().unwrap() as usize, e["kind"].as_str().unwrap().to_string()))
        .collect()
}

fn loaded(name: &str) -> LoadedStudy {
    stimshell::study::load(&study_path(name)).unwrap()
}

#[test]
fn every_step_file_reads_back_and_equals_the_model() {
    let dir = cantilever();
    let (file, tail) = StateFile::open(&dir.join("states.bin")).unwrap();
    assert!(tail.is_none(), "{tail:?}");
    let states: Vec<_> = (0..file.len()).map(|i| file.read(i).unwrap()).collect();
    let mut pr = ShellProblem::new(&loaded("cantilever_moment")).unwrap();
    let grid = stimshell::results::vtk::grid(&pr.model, 4);
    assert_eq!(states.len(), steps(dir).len());
    let mut worst: f64 = 0.0;
    for (i, st) in states.iter().enumerate() {
        let vts = parse_vts(&dir.join(format!("vtk/step_{i:04}.vts")));
        assert_eq!(vts.extent, grid.size, "step {i}");
        let n = grid.uv.len();
        for name in [
            "Points",
            "displacement",
            "mean_curvature",
            "gaussian_curvature",
            "membrane_strain",
            "bending_strain",
            "elastic_membrane_strain",
            "elastic_bending_strain",
        ] {
            assert_eq!(vts.array(name).1.len() / vts.array(name).0, n, "step {i}: {name}");
        }
        pr.set_parameter(st.p).unwrap();
        let u = pr.model.full(&st.u);
        for (k, &uv) in grid.uv.iter().enumerate() {
            let (x, w) = pr.model.current_at(uv, &u);
            for c in 0..3 {
                worst =
                    worst.max((vts.at("displacement", k)[c] - w[c]).abs()).max((vts.at("Points", k)[c] - x[c]).abs());
            }
        }
    }
    println!("largest |written − model.current_at| over {} steps: {worst:e} m", states.len());
    assert!(worst <= 1e-12, "{worst:e}");
}

/// Tolerance on a curvature of a cubic C² spline field approximating a circle of curvature κ
/// with elements of length h: the curvature is a second derivative, whose relative error is
/// O((κh)²) (measured: 0.1 (κh)² for both studies below, at κh = 0.05–0.15), plus 1e-4 for the
/// membrane stretch of the extensible model (ε ≈ 6e-5 in the cantilever).
fn curvature_tolerance(kappa_h: f64) -> f64 {
    0.15 * kappa_h * kappa_h + 1e-4
}

/// Curvature of the strip rolled by the end moment M = λ Mmax: the elastica is a circle of
/// curvature κ = M/EI = λ 2π/L (32 elements, h = L/32). H = κ/2 (ν = 0: no anticlastic
/// curvature), K = 0, and κ = B − b has principal values (0, −κ).
#[test]
fn cantilever_curvature_is_the_elastica_circle() {
    let dir = cantilever();
    let l = 12.0;
    for (i, (_, p, kind)) in steps(dir).iter().enumerate() {
        if kind != "target" {
            continue;
        }
        let kappa = p * 2.0 * std::f64::consts::PI / l;
        let tol = curvature_tolerance(kappa * l / 32.0);
        let vts = parse_vts(&dir.join(format!("vtk/step_{i:04}.vts")));
        let n = vts.array("mean_curvature").1.len();
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let h = vts.at("mean_curvature", k)[0];
            worst = worst.max((h / (0.5 * kappa) - 1.0).abs());
            assert!(vts.at("gaussian_curvature", k)[0].abs() < 1e-8 * kappa * kappa, "K at point {k}");
            let b = vts.at("bending_strain", k);
            assert!(b[0].abs() < 1e-9 * kappa && (b[1] / -kappa - 1.0).abs() < tol, "κ at point {k}: {b:?}");
        }
        println!("M/Mmax = {p}: |H/(κ/2) − 1| ≤ {worst:.2e} (tolerance {tol:.2e})");
        assert!(worst < tol, "M/Mmax = {p}: {worst:e}");
    }
}

/// The swelling bilayer reaches its natural state, a stress-free arc (16 elements, h = 1/16)
/// of natural curvature k̄ = −1.5 s (H = −0.75 s, bending away from the expanding top layer)
/// and natural stretch λ̄ = 1 + 0.005 s: the elastic strains vanish (to the discretization
/// error), while the total bending strain κ = B − b is −k̄ a₁₁/A₁₁ = 1.5 s λ̄² along the strip.
#[test]
fn bilayer_elastic_strains_vanish_on_the_stress_free_arc() {
    let dir = bilayer();
    let all = steps(dir);
    let last = all.len() - 1;
    let s = all[last].1;
    assert!((s - 1.0).abs() < 1e-12);
    let (kbar, lam) = (-1.5 * s, 1.0 + 0.005 * s);
    let tol = curvature_tolerance(kbar.abs() / 16.0);
    let vts = parse_vts(&dir.join(format!("vtk/step_{last:04}.vts")));
    let n = vts.array("mean_curvature").1.len();
    let (mut dh, mut eb, mut em): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let largest = |v: &[f64]| v.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
    for k in 0..n {
        dh = dh.max((vts.at("mean_curvature", k)[0] / (0.5 * kbar) - 1.0).abs());
        let b = vts.at("bending_strain", k);
        assert!((b[0] / (-kbar * lam * lam) - 1.0).abs() < tol && b[1].abs() < 1e-9, "κ at point {k}: {b:?}");
        eb = eb.max(largest(vts.at("elastic_bending_strain", k)) / kbar.abs());
        em = em.max(largest(vts.at("elastic_membrane_strain", k)) / (0.5 * (lam * lam - 1.0)));
    }
    println!(
        "bilayer s = 1: |H/(k̄/2) − 1| ≤ {dh:.2e}, |κ − κ̄|/|k̄| ≤ {eb:.2e}, |ε − ε̄|/ε̄ ≤ {em:.2e} (tolerance {tol:.2e})"
    );
    assert!(dh < tol && eb < tol && em < 1e-3, "{dh:e} {eb:e} {em:e}");
}

#[test]
fn branch_series_lists_every_step_with_increasing_times_and_the_modes() {
    let dir = cantilever();
    let all = steps(dir);
    let pvd = parse_pvd(&dir.join("vtk/branch_0.pvd"));
    assert_eq!(pvd.len(), all.len());
    for (i, (t, file)) in pvd.iter().enumerate() {
        assert_eq!(file, &format!("step_{i:04}.vts"));
        assert!(dir.join("vtk").join(file).exists());
        // The cantilever's parameter increases monotonically, so it is the time.
        assert_eq!(*t, all[i].1);
    }
    assert!(pvd.windows(2).all(|w| w[1].0 > w[0].0), "times must increase");
    assert!(!dir.join("vtk/modes.pvd").exists(), "the cantilever has no critical point");
    // The roof's folds and bifurcations: every mode in the series at its event's step.
    let dir = roof();
    let events = mode_events(dir);
    assert!(events.len() >= 4, "{events:?}");
    let modes = parse_pvd(&dir.join("vtk/modes.pvd"));
    let expected: Vec<(f64, String)> =
        events.iter().map(|(b, k)| (*b as f64, format!("mode_{b:05}_{k}.vts"))).collect();
    assert_eq!(modes, expected);
    for (b, file) in &modes {
        let vts = parse_vts(&dir.join("vtk").join(file));
        let (k, mode) = vts.array("mode");
        assert_eq!(*k, 3);
        assert!(mode.iter().any(|v| v.abs() > 1e-6), "the mode is not zero");
        // Its points are the event state.
        let step = parse_vts(&dir.join(format!("vtk/step_{:04}.vts", *b as usize)));
        assert_eq!(vts.array("Points"), step.array("Points"));
    }
}

/// A non-monotone parameter (here: a fake series turning back) falls back to step indices.
#[test]
fn time_axis_falls_back_to_steps_when_the_parameter_turns() {
    use stimshell::results::series::{time_axis, TimeAxis};
    assert_eq!(time_axis(&[0.0, 0.1, 0.3]), TimeAxis::Parameter);
    assert_eq!(time_axis(&[0.0, 0.3, 0.2]), TimeAxis::Step);
    assert_eq!(time_axis(&[1.0, 0.5]), TimeAxis::Step);
}

/// Coloured (surface) pixels of one half of a picture below the caption: count and bounding box
/// (the white background, black text and the grey divider are not coloured).
fn silhouette(img: &image::RgbImage, right: bool) -> (usize, [u32; 4]) {
    let (w, h) = img.dimensions();
    let (x0, x1) = if right { (w / 2 + 1, w) } else { (0, w / 2 - 1) };
    let mut count = 0;
    let mut bb = [u32::MAX, u32::MAX, 0, 0];
    for y in 0..h {
        for x in x0..x1 {
            let p = img.get_pixel(x, y).0;
            let (mx, mn) = (p.iter().max().unwrap(), p.iter().min().unwrap());
            if mx - mn > 40 {
                count += 1;
                bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
            }
        }
    }
    (count, bb)
}

#[test]
fn shape_pictures_show_reference_and_deformed_surfaces() {
    let dir = cantilever();
    let out = tmp("pictures");
    let file = out.join("c.png");
    let o =
        exe().arg("shape").arg(dir).args(["--steps", "0,16", "--view", "iso", "--out"]).arg(&file).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let listed = String::from_utf8_lossy(&o.stdout).into_owned();
    for name in ["c_step_0000.png", "c_step_0016.png"] {
        assert!(listed.contains(name), "{listed}");
    }
    let load = |name: &str| image::open(out.join(name)).unwrap().to_rgb8();
    let half = load("c_step_0016.png");
    let (nl, left) = silhouette(&half, false);
    let (nr, right) = silhouette(&half, true);
    println!("M/Mmax = 0.5: reference {nl} px in {left:?}, deformed {nr} px in {right:?}");
    assert!(nl > 1000 && nr > 1000, "{nl} {nr}");
    // Rolled into a half circle the strip's x extent shrinks from L to 2/κ ≈ L/π and it rises
    // by 2/κ in z: in the iso view (x mostly to the right, z up) the deformed silhouette is
    // narrower and taller than the reference one, drawn at the same scale.
    let (wl, hl) = (left[2] - left[0], left[3] - left[1]);
    let (wr, hr) = (right[2] - right[0], right[3] - right[1]);
    assert!(wr * 2 < wl && hr > hl * 3 / 2, "reference {wl}×{hl}, deformed {wr}×{hr}");
    // Undeformed at step 0: both halves show the same silhouette.
    let start = load("c_step_0000.png");
    let ((a, l0), (b, r0)) = (silhouette(&start, false), silhouette(&start, true));
    assert!(a == b && l0[2] - l0[0] == r0[2] - r0[0], "{a} {b} {l0:?} {r0:?}");
    // A mode picture of the roof's first event.
    let (b, kind) = mode_events(roof())[0].clone();
    let o = exe()
        .arg("shape")
        .arg(roof())
        .args(["--steps", "0", "--events", "--out"])
        .arg(out.join("r.png"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let mode_png = format!("r_mode_{b:05}_{kind}.png");
    assert!(String::from_utf8_lossy(&o.stdout).contains(&mode_png), "{}", String::from_utf8_lossy(&o.stdout));
    let (nm, _) = silhouette(&load(&mode_png), true);
    assert!(nm > 1000);
}

#[test]
fn bad_input_exits_with_2_and_says_why() {
    let dir = cantilever();
    let o = exe().arg("shape").arg(dir).args(["--steps", "99"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let range = format!("0..={}", steps(dir).len() - 1);
    assert!(stderr(&o).contains("step 99 out of range") && stderr(&o).contains(&range), "{}", stderr(&o));
    let empty = tmp("empty");
    let o = exe().arg("vtk").arg(&empty).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = exe().arg("vtk").arg(&empty).arg("--study").arg(study_path("cantilever_moment")).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("states.bin: missing"), "{}", stderr(&o));
    let o = exe().arg("shape").arg(dir).args(["--steps", "1,first"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`first`"), "{}", stderr(&o));
}

/// `--mirror` draws the whole structure of a symmetry-reduced model: the half-width cantilever's
/// reference strip (L = 12, modelled width ½) seen from the top is twice as wide mirrored across
/// its centre line (the silhouette's length-to-width ratio halves; pixels make it ±1 px of the
/// width). A model without symmetry planes is refused with exit 2.
#[test]
fn mirrored_pictures_show_the_whole_width() {
    let dir = cantilever();
    let out = tmp("mirror");
    for (name, mirror) in [("half.png", false), ("whole.png", true)] {
        let mut cmd = exe();
        cmd.arg("shape").arg(dir).args(["--steps", "0", "--view", "top", "--out"]).arg(out.join(name));
        if mirror {
            cmd.arg("--mirror");
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let aspect = |name: &str| {
        let (_, bb) = silhouette(&image::open(out.join(name)).unwrap().to_rgb8(), false);
        ((bb[2] - bb[0] + 1) as f64, (bb[3] - bb[1] + 1) as f64)
    };
    let ((lh, wh), (lw, ww)) = (aspect("half.png"), aspect("whole.png"));
    let ratio = (lh / wh) / (lw / ww);
    println!("top view: half {lh}×{wh} px, mirrored {lw}×{ww} px: aspect ratio {ratio:.3}");
    let slack = 2.0 * (1.0 / wh + 1.0 / ww);
    assert!((ratio - 2.0).abs() <= 2.0 * slack, "aspect ratio {ratio} (±{slack})");
    let o = exe().arg("vtk").arg(roof()).arg("--mirror").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--mirror") && stderr(&o).contains("no symmetry planes"), "{}", stderr(&o));
}

/// A run of the model of revolution post-processed as the revolved 3-D surface: every step's
/// `.vts` is the annulus r ∈ [0.3, 1] of the study (to round-off, at the flat start), its
/// `displacement` the move from it, the located dome mode (n = 0) has a `.vts` whose `mode`
/// is the same at every azimuth and a picture; `--mirror` is refused (exit 2).
#[test]
fn a_run_of_the_model_of_revolution_is_drawn_as_its_revolved_surface() {
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(study_path("annulus_critical_thickness")).unwrap()).unwrap();
    doc["model"] = "axisymmetric".into();
    let loaded = stimshell::study::parse(&doc.to_string(), "annulus").unwrap();
    let dir = tmp("revolution");
    let s = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert!(s.events.iter().any(|e| e.kind == "bifurcation"), "{:?}", s.events);
    let o = exe().arg("vtk").arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // Every step's points less its displacement are the reference annulus, flat, r ∈ [0.3, 1].
    for step in [0, s.steps.len() - 1] {
        let v = parse_vts(&dir.join(format!("vtk/step_{step:04}.vts")));
        let reference: Vec<[f64; 3]> = (0..v.extent[0] * v.extent[1])
            .map(|i| std::array::from_fn(|k| v.at("Points", i)[k] - v.at("displacement", i)[k]))
            .collect();
        let radii: Vec<f64> = reference.iter().map(|p| p[0].hypot(p[1])).collect();
        let (lo, hi) = radii.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(*r), b.max(*r)));
        assert!((lo - 0.3).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12, "step {step}: radii {lo} .. {hi}");
        assert!(reference.iter().all(|p| p[2].abs() < 1e-12), "step {step}: not flat");
    }
    let modes = parse_pvd(&dir.join("vtk/modes.pvd"));
    assert_eq!(modes.len(), 1, "{modes:?}");
    let m = parse_vts(&dir.join("vtk").join(&modes[0].1));
    let [nu, ntheta] = m.extent;
    let peak = (0..nu * ntheta).map(|i| m.at("mode", i)[2].abs()).fold(0.0, f64::max);
    for iu in 0..nu {
        let w = |it: usize| m.at("mode", iu + nu * it)[2];
        let spread = (0..ntheta).map(|it| (w(it) - w(0)).abs()).fold(0.0, f64::max);
        assert!(
            peak > 0.0 && spread <= 1e-12 * peak,
            "meridian point {iu}: the n = 0 mode varies by {spread:e} of {peak:e}"
        );
    }
    let o = exe().arg("shape").arg(&dir).arg("--events").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let (n, _) = silhouette(&image::open(dir.join("shape/mode_event_0.png")).unwrap().to_rgb8(), true);
    assert!(n > 1000, "{n}");
    let o = exe().arg("vtk").arg(&dir).arg("--mirror").output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// A run killed mid-write: no result.json, a half-written last state. `vtk` asks for the study
/// file, then writes every complete step.
#[test]
fn a_crashed_run_is_post_processed_from_its_complete_steps() {
    let dir = cantilever();
    let crashed = tmp("crashed");
    std::fs::copy(dir.join("steps.jsonl"), crashed.join("steps.jsonl")).unwrap();
    let bytes = std::fs::read(dir.join("states.bin")).unwrap();
    std::fs::write(crashed.join("states.bin"), &bytes[..bytes.len() - 100]).unwrap();
    let o = exe().arg("vtk").arg(&crashed).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--study"), "{}", stderr(&o));
    let o = exe().arg("vtk").arg(&crashed).arg("--study").arg(study_path("cantilever_moment")).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("incomplete"), "{}", stderr(&o));
    let n = steps(dir).len();
    assert_eq!(parse_pvd(&crashed.join("vtk/branch_0.pvd")).len(), n - 1);
    assert!(!crashed.join(format!("vtk/step_{:04}.vts", n - 1)).exists());
}

/// The principal strains are invariants: a sheared, stretched parameterization of a plane
/// carrying the Cartesian strain diag(0.03, −0.01) gives exactly those values.
#[test]
fn principal_values_do_not_depend_on_the_parameterization() {
    use stimshell::shell::{Forms, SurfaceFrame, Voigt, V3};
    let (a1, a2) = (V3::new(2.0, 0.0, 0.0), V3::new(0.6, 0.5, 0.0));
    let reference = Forms::new(SurfaceFrame { a: [a1, a2], da: [V3::zeros(); 3] }).unwrap();
    // Covariant components x_αβ = a_α·E·a_β of the Cartesian strain E.
    let e = |p: V3, q: V3| 0.03 * p[0] * q[0] - 0.01 * p[1] * q[1];
    let x = Voigt::new(e(a1, a1), e(a2, a2), 2.0 * e(a1, a2));
    let [p1, p2] = stimshell::results::surface_fields::principal_values(&reference, x);
    assert!((p1 - 0.03).abs() < 1e-15 && (p2 + 0.01).abs() < 1e-15, "{p1} {p2}");
}

#[test]
fn named_views_are_right_handed_and_as_documented() {
    use stimshell::results::render::View;
    use stimshell::shell::V3;
    for (name, right, up) in [
        ("top", [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ("front", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ("side", [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
    ] {
        let [r, u, t] = View::named(name).unwrap().axes();
        assert!((r - V3::from(right)).norm() < 1e-12 && (u - V3::from(up)).norm() < 1e-12, "{name}");
        assert!((r.cross(&u) - t).norm() < 1e-12, "{name}: right × up = toward the viewer");
    }
    assert!(View::named("diagonal").is_none());
}

/// A unit square seen from +z fills exactly its projection, in the +a₃ (front) colour.
#[test]
fn a_square_seen_from_the_top_fills_its_projection() {
    use stimshell::results::render::{draw, grid_triangles, Canvas, Colours, Projection, View};
    use stimshell::shell::V3;
    let pts = [V3::new(0.0, 0.0, 0.0), V3::new(1.0, 0.0, 0.0), V3::new(0.0, 1.0, 0.0), V3::new(1.0, 1.0, 0.0)];
    let proj = Projection::fit(&View::named("top").unwrap(), &[&pts], [40, 40], 10.0);
    let mut c = Canvas::new(40, 40, [255; 3]);
    draw(
        &mut c,
        [0, 0],
        &proj,
        &pts,
        &grid_triangles([2, 2]),
        &Colours { front: [200.0, 0.0, 0.0], back: [0.0, 0.0, 200.0] },
    );
    let px = |x: usize, y: usize| [0, 1, 2].map(|k| c.rgb[3 * (x + 40 * y) + k]);
    let red = |x: usize, y: usize| px(x, y)[0] > 100 && px(x, y)[2] < 50;
    // The square spans pixels 10..30 in both directions.
    assert!(red(11, 11) && red(28, 28) && red(20, 20) && red(11, 28));
    assert_eq!(px(0, 0), [255; 3]);
    assert_eq!(px(35, 20), [255; 3]);
    assert_eq!(px(20, 8), [255; 3]);
}

#[test]
fn step_lists_parse() {
    use stimshell::results::shape::{parse_steps, StepChoice};
    assert_eq!(parse_steps("0, 10,last"), Ok(vec![StepChoice::Index(0), StepChoice::Index(10), StepChoice::Last]));
    assert!(parse_steps("first").is_err());
}
