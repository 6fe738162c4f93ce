//! Figures and CSV export (`stimshell plot`, `stimshell export`): the pixels and SVG elements
//! drawn are checked against the data that produced them, the CSV is read back.

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;
use stimshell::results::plot::{self, chart::Frame, Format, Kind, Request};

/// Branch colours as the figures draw them (Okabe–Ito blue and vermillion) and the reference grey.
const BLUE: [u8; 3] = [0, 114, 178];
const VERMILLION: [u8; 3] = [213, 94, 0];
const GREY: [u8; 3] = [128, 128, 128];

/// A scratch directory, removed when the test passes (kept for inspection when it fails).
struct Tmp(PathBuf);

impl std::ops::Deref for Tmp {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn tmp(tag: &str) -> Tmp {
    let d = std::env::temp_dir().join(format!("stimshell-plot-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Tmp(d)
}

/// A step of a synthetic result: parameter p, outputs, stability, energies, eigenvalues.
fn step(p: f64, values: Value, stable: bool, kind: &str) -> Value {
    json!({"parameter": p, "values": values, "stable": stable, "kind": kind, "negative_eigenvalues": if stable {0} else {1},
           "energy": -p * p, "stretching_energy": 0.1 * p, "bending_energy": p * p,
           "lowest_eigenvalues": [1.0 - 2.0 * p, 3.0 + p]})
}

/// A study fragment with the parameter `k` (a constant) and an output `w` in m.
fn study(plot: Option<Value>) -> Value {
    let mut s = json!({"name": "synthetic", "constants": {"k": 0.0},
        "parameter": {"name": "k", "path": "/constants/k", "start": 0.0, "end": 1.0, "steps": 20},
        "outputs": [{"name": "w", "type": "displacement", "at": "c", "component": "z"}]});
    if let Some(p) = plot {
        s["plot"] = p;
    }
    s
}

/// Branch 0: w = p for p = 0, 0.05, ..., 1, stable up to p = 0.5 (steps 0..=10), unstable after.
fn diagonal_steps() -> Vec<Value> {
    (0..=20).map(|i| i as f64 / 20.0).map(|p| step(p, json!({"w": p}), p <= 0.5 + 1e-12, "regular")).collect()
}

fn write_result(dir: &Path, doc: &Value) {
    std::fs::write(dir.join("result.json"), serde_json::to_string_pretty(doc).unwrap()).unwrap();
}

/// RGB image of a PNG file.
fn decode(path: &Path) -> (usize, usize, Vec<u8>) {
    let img = image::open(path).unwrap();
    assert!(matches!(img, image::DynamicImage::ImageRgb8(_)), "plotters writes 8-bit RGB");
    let rgb = img.to_rgb8();
    (rgb.width() as usize, rgb.height() as usize, rgb.into_raw())
}

struct Image {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn open(path: &Path) -> Self {
        let (w, h, rgb) = decode(path);
        Image { w, h, rgb }
    }
    fn is(&self, col: i64, row: i64, c: [u8; 3]) -> bool {
        if col < 0 || row < 0 || col as usize >= self.w || row as usize >= self.h {
            return false;
        }
        let i = 3 * (row as usize * self.w + col as usize);
        self.rgb[i..i + 3] == c
    }
    /// Colour `c` within `r` pixels of (col, row).
    fn near(&self, (col, row): (f64, f64), r: i64, c: [u8; 3]) -> bool {
        let (x, y) = (col.round() as i64, row.round() as i64);
        (-r..=r).any(|dx| (-r..=r).any(|dy| self.is(x + dx, y + dy, c)))
    }
    /// Pixels of colour `c` inside the plotting area.
    fn pixels(&self, f: &Frame, c: [u8; 3]) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        for row in f.rows.0..f.rows.1 {
            for col in f.columns.0..f.columns.1 {
                if self.is(col as i64, row as i64, c) {
                    out.push((col as f64, row as f64));
                }
            }
        }
        out
    }
}

fn render(dir: &Path, req: &Request) -> Vec<plot::Rendered> {
    plot::plot(dir, req).unwrap_or_else(|e| panic!("plot failed: {e}"))
}

fn diagram_of(y: &str, format: Format) -> Request {
    Request { y: vec![y.into()], format: Some(format), ..Request::new(Kind::Diagram) }
}

#[test]
fn diagram_png_draws_the_line_y_equals_x_where_the_data_puts_it() {
    let dir = tmp("diag-png");
    write_result(
        &dir,
        &json!({"study": study(None), "branches": [{"id": 0, "parent_event": null, "steps": diagonal_steps()}], "events": []}),
    );
    let out = render(&dir, &diagram_of("w", Format::Png));
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].path, dir.join("plots/diagram_w.png"));
    let f = &out[0].frame;
    let img = Image::open(&out[0].path);
    assert_eq!((img.w, img.h), (1200, 800));
    // Every data point lies on a pixel of the branch colour.
    for i in 0..=20 {
        let p = i as f64 / 20.0;
        assert!(img.near(f.to_pixel(p, p), 3, BLUE), "no branch pixel at p = {p} ({:?})", f.to_pixel(p, p));
    }
    // The branch colour is the line: nearly all its pixels within 6 px of the diagonal (the
    // rest is the legend swatch), and enough of them for a 4 px stroke across the area.
    let px = img.pixels(f, BLUE);
    let (a, b) = (f.to_pixel(0.0, 0.0), f.to_pixel(1.0, 1.0));
    let dist =
        |(x, y): (f64, f64)| ((b.1 - a.1) * (x - a.0) - (b.0 - a.0) * (y - a.1)).abs() / (b.0 - a.0).hypot(b.1 - a.1);
    let on_line = px.iter().filter(|p| dist(**p) < 6.0).count();
    let length = (b.0 - a.0).hypot(b.1 - a.1);
    assert!(on_line as f64 > 2.0 * length, "only {on_line} line pixels over {length:.0} px");
    assert!(
        on_line as f64 > 0.9 * px.len() as f64,
        "{} of {} branch pixels off the line",
        px.len() - on_line,
        px.len()
    );
    // Stable half solid, unstable half dashed: sample along the line's centre.
    let coverage = |p0: f64, p1: f64| {
        let n = 400;
        let hits = (0..n)
            .map(|k| p0 + (p1 - p0) * k as f64 / n as f64)
            .filter(|p| img.near(f.to_pixel(*p, *p), 1, BLUE))
            .count();
        hits as f64 / n as f64
    };
    let (solid, dashed) = (coverage(0.02, 0.48), coverage(0.52, 0.98));
    assert!(solid > 0.99, "stable stretch not solid: {solid}");
    assert!((0.3..0.9).contains(&dashed), "unstable stretch not dashed: coverage {dashed}");
}

/// Points of every `<polyline>` stroked with `colour`.
fn polylines(svg: &str, colour: &str) -> Vec<Vec<(i32, i32)>> {
    svg.split("<polyline")
        .skip(1)
        .filter(|e| e.contains(&format!("stroke=\"{colour}\"")))
        .map(|e| {
            let pts = e.split("points=\"").nth(1).unwrap().split('"').next().unwrap();
            pts.split_whitespace()
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

/// Text content of every `<text>` element (plotters writes it on its own line).
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .map(|e| e.split_once('>').unwrap().1.split("</text>").next().unwrap().trim().to_string())
        .collect()
}

/// Two branches, a bifurcation and a target, plus an analytic reference.
fn two_branch_result() -> Value {
    let mut b0 = diagonal_steps();
    b0[4]["kind"] = "target".into();
    let b1: Vec<Value> =
        (0..=10).map(|i| 0.5 + i as f64 / 20.0).map(|p| step(p, json!({"w": 1.0 - p}), true, "regular")).collect();
    let refs =
        json!({"references": [{"label": "line w = 0.5 p", "y": "w", "expression": "0.5*p", "range": [0.0, 1.0]}]});
    json!({"study": study(Some(refs)),
        "branches": [{"id": 0, "parent_event": null, "steps": b0}, {"id": 1, "parent_event": 0, "steps": b1}],
        "events": [{"kind": "bifurcation", "parameter": 0.5, "values": {"w": 0.5}, "step": 10, "branch": 0}]})
}

#[test]
fn diagram_svg_has_solid_and_dashed_polylines_markers_and_text() {
    let dir = tmp("diag-svg");
    write_result(&dir, &two_branch_result());
    let out = render(&dir, &diagram_of("w", Format::Svg));
    assert_eq!(out[0].path, dir.join("plots/diagram_w.svg"));
    let svg = std::fs::read_to_string(&out[0].path).unwrap();
    assert!(!svg.contains("<image"), "SVG must be vector only");
    let blue = polylines(&svg, "#0072B2");
    // Stable stretch: steps 0..=10 in one polyline; unstable: many 2-point dashes; the legend
    // swatch is one more 2-point line.
    assert!(
        blue.iter().any(|l| l.len() == 11),
        "no 11-point solid polyline: {:?}",
        blue.iter().map(Vec::len).collect::<Vec<_>>()
    );
    let dashes = blue.iter().filter(|l| l.len() <= 3).count();
    assert!(dashes >= 10, "only {dashes} dashes on the unstable stretch");
    // The solid polyline goes up and to the right (y = x; SVG rows grow downward).
    let solid = blue.iter().find(|l| l.len() == 11).unwrap();
    assert!(solid.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 < w[0].1));
    let f = &out[0].frame;
    let (c0, r0) = f.to_pixel(0.0, 0.0);
    assert!(
        (solid[0].0 as f64 - c0).abs() <= 2.0 && (solid[0].1 as f64 - r0).abs() <= 2.0,
        "{:?} vs {:?}",
        solid[0],
        (c0, r0)
    );
    // Branch 1 is stable throughout: one 11-point polyline in its own colour, going down.
    let verm = polylines(&svg, "#D55E00");
    let b1 = verm.iter().find(|l| l.len() == 11).expect("branch 1 polyline");
    assert!(b1.windows(2).all(|w| w[1].0 > w[0].0 && w[1].1 > w[0].1));
    // Reference: a 201-point grey polyline.
    assert!(polylines(&svg, "#808080").iter().any(|l| l.len() == 201), "no reference curve");
    // Text as text: axis labels with units, legend entries, event tag.
    let t = texts(&svg);
    for want in
        ["k", "w (m)", "branch 0", "branch 1 (from B0)", "unstable", "bifurcation", "target", "line w = 0.5 p", "B0"]
    {
        assert!(t.iter().any(|x| x == want), "SVG lacks text {want}: {t:?}");
    }
    assert!(svg.contains("<text") && svg.contains("font-family=\"DejaVu Sans, sans-serif\""));
    // Markers: the target ring (branch colour, unfilled) and the bifurcation square (black).
    assert!(svg.contains("<circle") && svg.contains("stroke=\"#0072B2\""));
    assert!(svg.split("<rect").skip(1).any(|r| r.contains("fill=\"#000000\"")), "no bifurcation square");
}

#[test]
fn axis_label_overrides_and_output_file() {
    let dir = tmp("labels");
    write_result(&dir, &two_branch_result());
    let req = Request {
        xlabel: Some("curvature k̄ (1/m)".into()),
        ylabel: Some("deflection".into()),
        out: Some(dir.join("fig.svg")),
        ..diagram_of("w", Format::Svg)
    };
    let out = render(&dir, &Request { format: None, ..req });
    assert_eq!(out[0].path, dir.join("fig.svg"));
    let svg = std::fs::read_to_string(dir.join("fig.svg")).unwrap();
    let t = texts(&svg);
    assert!(t.contains(&"curvature k̄ (1/m)".to_string()) && t.contains(&"deflection".to_string()), "{t:?}");
}

#[test]
fn eigenvalue_and_energy_figures() {
    let dir = tmp("eig");
    write_result(&dir, &two_branch_result());
    let out = render(&dir, &Request { format: Some(Format::Svg), ..Request::new(Kind::Eigenvalues) });
    let svg = std::fs::read_to_string(&out[0].path).unwrap();
    assert!(texts(&svg).contains(&"eigenvalues ω of (K_T, M) (N/m³)".to_string()));
    // Zero line: a black 2-point polyline at y = 0 across the plotting area.
    let f = &out[0].frame;
    let zero_row = f.to_pixel(0.0, 0.0).1;
    assert!(polylines(&svg, "#000000")
        .iter()
        .any(|l| l.len() == 2 && (l[0].1 as f64 - zero_row).abs() <= 1.0 && l[0].1 == l[1].1));
    // Two eigenvalues per step: two solid 11-point runs on branch 0 (the stable half).
    assert_eq!(polylines(&svg, "#0072B2").iter().filter(|l| l.len() == 11).count(), 2);
    // ω₁ = 1 − 2p at p = 0.25 is 0.5: on the PNG the branch colour is there.
    let png = render(&dir, &Request { format: Some(Format::Png), ..Request::new(Kind::Eigenvalues) });
    let img = Image::open(&png[0].path);
    assert!(img.near(png[0].frame.to_pixel(0.25, 0.5), 3, BLUE));
    // Energy: one figure per energy, default names.
    let out = render(&dir, &Request::new(Kind::Energy));
    let names: Vec<_> = out.iter().map(|r| r.path.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["energy_energy.png", "energy_stretching_energy.png", "energy_bending_energy.png"]);
    // Bending energy p² at p = 0.3 on branch 0.
    let img = Image::open(&out[2].path);
    assert!(img.near(out[2].frame.to_pixel(0.3, 0.09), 3, BLUE));
}

#[test]
fn critical_curve_skips_error_points() {
    let dir = tmp("crit");
    let mut doc = two_branch_result();
    doc["study"]["material"] = json!({"thickness": 0.01});
    doc["critical_curve"] = json!({"path": "/material/thickness", "parameter": "/constants/k", "points": [
        {"value": 0.01, "critical": 0.2, "kind": "fold", "multiplicity": 1},
        {"value": 0.02, "error": "no fold or bifurcation in the parameter range"},
        {"value": 0.03, "critical": 0.6, "kind": "bifurcation", "multiplicity": 1},
        {"value": 0.04, "critical": 0.9, "kind": "bifurcation", "multiplicity": 1}]});
    write_result(&dir, &doc);
    let out = render(&dir, &Request { format: Some(Format::Svg), ..Request::new(Kind::Critical) });
    let svg = std::fs::read_to_string(&out[0].path).unwrap();
    let t = texts(&svg);
    assert!(t.contains(&"thickness (m)".to_string()) && t.contains(&"critical k".to_string()), "{t:?}");
    assert!(polylines(&svg, "#0072B2").iter().any(|l| l.len() == 3), "the curve joins the three critical points");
    let png = render(&dir, &Request { format: Some(Format::Png), ..Request::new(Kind::Critical) });
    let img = Image::open(&png[0].path);
    // The fold marker (black) at (0.01, 0.2); nothing at the error point's value but the line.
    assert!(img.near(png[0].frame.to_pixel(0.01, 0.2), 2, [0, 0, 0]));
    assert!(img.near(png[0].frame.to_pixel(0.03, 0.6), 2, [0, 0, 0]));
}

#[test]
fn bench_is_log_log_with_one_series_per_problem() {
    let dir = tmp("bench");
    let rows = json!([
        {"problem": "scordelis_lo", "elements": [4, 4], "equations": 100, "wall_s": 0.01, "assembly_s": 0.0, "factorization_s": 0.0, "value": 0.28, "reference": 0.3006, "relative_error": -0.069},
        {"problem": "scordelis_lo", "elements": [8, 8], "equations": 300, "wall_s": 0.05, "assembly_s": 0.0, "factorization_s": 0.0, "value": 0.3, "reference": 0.3006, "relative_error": -1.8e-3},
        {"problem": "scordelis_lo", "elements": [16, 16], "equations": 1006, "wall_s": 0.21, "assembly_s": 0.0, "factorization_s": 0.0, "value": 0.3, "reference": 0.3006, "relative_error": -5.3e-5},
        {"problem": "clamped_disc_buckling", "elements": [8, 16], "equations": 419, "wall_s": 5.5, "assembly_s": 0.0, "factorization_s": 0.0, "value": 14.68, "reference": 14.682, "relative_error": 3.2e-5},
        {"problem": "clamped_disc_buckling", "elements": [12, 24], "equations": 915, "wall_s": 11.3, "assembly_s": 0.0, "factorization_s": 0.0, "value": 14.68, "reference": 14.682, "relative_error": 4.6e-6}]);
    std::fs::write(dir.join("bench.json"), rows.to_string()).unwrap();
    let out = render(&dir, &Request::new(Kind::Bench));
    let f = &out[0].frame;
    assert!(f.log);
    // Whole decades, no point on the frame: 10⁻³ … 10² s (0.01 … 11.3), 10⁻⁶ … 10⁻¹ (4.6e-6 … 0.069).
    assert_eq!((f.x, f.y), ((-3.0, 2.0), (-6.0, -1.0)));
    let img = Image::open(&out[0].path);
    for (t, e, c) in [(0.01, 0.069, BLUE), (0.21, 5.3e-5, BLUE), (5.5, 3.2e-5, VERMILLION), (11.3, 4.6e-6, VERMILLION)]
    {
        assert!(img.near(f.to_pixel(t, e), 2, c), "no point at ({t}, {e})");
    }
    let svg =
        render(&dir, &Request { x: Some("equations".into()), format: Some(Format::Svg), ..Request::new(Kind::Bench) });
    let text = std::fs::read_to_string(&svg[0].path).unwrap();
    let t = texts(&text);
    for want in ["unknowns", "|relative error|", "10⁻³", "10²", "scordelis_lo", "clamped_disc_buckling"] {
        assert!(t.iter().any(|x| x == want), "SVG lacks text {want}: {t:?}");
    }
    assert_eq!(polylines(&text, "#0072B2").iter().filter(|l| l.len() == 3).count(), 1);
}

/// Splits RFC 4180 text into records of fields.
fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let (mut rows, mut row, mut field, mut quoted) = (Vec::new(), Vec::new(), String::new(), false);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => row.push(std::mem::take(&mut field)),
            ('\r', false) => {}
            ('\n', false) => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (c, _) => field.push(c),
        }
    }
    rows
}

#[test]
fn csv_round_trips_the_numbers() {
    let dir = tmp("csv");
    let mut doc = two_branch_result();
    // Awkward names and values: a comma and a quote in a name, a null, tiny and huge numbers.
    doc["branches"][0]["steps"][3]["values"] =
        json!({"w": 1.234567890123e-300, "a,\"b\"": 6.02214076e23, "gone": null});
    doc["branches"][0]["steps"][5]["lowest_eigenvalues"] = json!([0.1]);
    write_result(&dir, &doc);
    let text = plot::export(&dir, None).unwrap();
    assert!(text.ends_with("\r\n"));
    let rows = parse_csv(&text);
    let head = &rows[0];
    let col = |name: &str| head.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}: {head:?}"));
    assert_eq!(
        &head[..9],
        [
            "step",
            "branch",
            "parameter",
            "kind",
            "stable",
            "negative_eigenvalues",
            "energy",
            "stretching_energy",
            "bending_energy"
        ]
    );
    assert_eq!(rows.len(), 1 + 21 + 11);
    let close = |cell: &str, want: f64| {
        let got: f64 = cell.parse().unwrap_or_else(|_| panic!("not a number: {cell:?}"));
        assert!((got - want).abs() <= 1e-12 * want.abs(), "{got} != {want}");
    };
    let src = |b: usize, s: usize| doc["branches"][b]["steps"][s].clone();
    for (r, (b, s)) in rows[1..].iter().zip((0..21).map(|s| (0, s)).chain((0..11).map(|s| (1, s)))) {
        let st = src(b, s);
        assert_eq!(r.len(), head.len());
        assert_eq!(r[col("branch")], b.to_string());
        close(&r[col("parameter")], st["parameter"].as_f64().unwrap());
        close(&r[col("energy")], st["energy"].as_f64().unwrap());
        close(&r[col("bending_energy")], st["bending_energy"].as_f64().unwrap());
        assert_eq!(r[col("stable")], st["stable"].as_bool().unwrap().to_string());
        match st["values"]["w"].as_f64() {
            Some(w) => close(&r[col("w")], w),
            None => assert_eq!(r[col("w")], ""),
        }
        let eig = st["lowest_eigenvalues"].as_array().unwrap();
        close(&r[col("lowest_eigenvalue_1")], eig[0].as_f64().unwrap());
        match eig.get(1) {
            Some(v) => close(&r[col("lowest_eigenvalue_2")], v.as_f64().unwrap()),
            None => assert_eq!(r[col("lowest_eigenvalue_2")], ""),
        }
    }
    let r3 = &rows[4];
    close(&r3[col("w")], 1.234567890123e-300);
    close(&r3[col("a,\"b\"")], 6.02214076e23);
    assert_eq!(r3[col("gone")], "");
    assert!(text.contains("\"a,\"\"b\"\"\""), "quoted header");
    // One branch: only its rows.
    let one = parse_csv(&plot::export(&dir, Some(1)).unwrap());
    assert_eq!(one.len(), 12);
    assert!(one[1..].iter().all(|r| r[1] == "1"));
}

fn exe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_stimshell"))
}

/// Runs the binary; returns the exit code and stderr.
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = exe().args(args).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_input_exits_with_2_and_says_why() {
    let dir = tmp("errors");
    let d = dir.to_str().unwrap();
    let (code, err) = run(&["plot", d]);
    assert_eq!(code, Some(2));
    assert!(err.contains("result.json") && !err.contains("panicked"), "{err}");
    write_result(&dir, &two_branch_result());
    let (code, err) = run(&["plot", d, "--y", "nope"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("unknown --y `nope`") && err.contains("available: w"), "{err}");
    let (code, err) = run(&["plot", d, "--kind", "critical"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("critical_curve"), "{err}");
    let (code, err) = run(&["export", d, "--branch", "7"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no branch 7") && err.contains("branches: 0, 1"), "{err}");
    let mut doc = two_branch_result();
    doc["branches"][1]["steps"] = json!([]);
    write_result(&dir, &doc);
    let (code, err) = run(&["export", d, "--branch", "1"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("branch 1 has no steps"), "{err}");
    std::fs::write(dir.join("result.json"), "{not json").unwrap();
    let (code, err) = run(&["plot", d]);
    assert_eq!(code, Some(2));
    assert!(err.contains("not a valid stimshell result file"), "{err}");
    let (code, _) = run(&["plot", d, "--kind", "bench"]);
    assert_eq!(code, Some(2));
}

#[test]
fn cli_plot_and_export_write_their_files() {
    let dir = tmp("cli");
    write_result(&dir, &two_branch_result());
    let d = dir.to_str().unwrap();
    let out = exe().args(["plot", d, "--format", "svg"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.join("plots/diagram_w.svg").is_file());
    let out = exe().args(["export", d, "--out", "-"]).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("step,branch,parameter,"));
}

fn reference_study(plot: Value) -> String {
    let mut s: Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/plate_natural_curvature.json"))
            .unwrap(),
    )
    .unwrap();
    s["plot"] = plot;
    s.to_string()
}

#[test]
fn study_plot_references_are_validated_with_their_paths() {
    let ok = reference_study(
        json!({"references": [{"label": "limit", "y": "mean_curvature", "expression": "0.7525*p + 0*k"}]}),
    );
    stimshell::study::parse(&ok, "t").expect("p and the stepped constant k are known");
    let expect = |plot: Value, path: &str, needle: &str| {
        let err = stimshell::study::parse(&reference_study(plot), "t").expect_err("should be rejected");
        assert!(
            err.errors.iter().any(|e| e.path == path && e.message.contains(needle)),
            "expected {path} / {needle:?}, got:\n{err}"
        );
    };
    expect(
        json!({"references": [{"label": "x", "y": "mean_curvature", "expression": "0.75*q"}]}),
        "/plot/references/0/expression",
        "unknown variable `q`",
    );
    expect(
        json!({"references": [{"label": "x", "y": "mean_curvature", "expression": "0.75*(p"}]}),
        "/plot/references/0/expression",
        "cannot parse",
    );
    expect(
        json!({"references": [{"label": "x", "y": "nope", "expression": "p"}]}),
        "/plot/references/0/y",
        "not an output",
    );
    expect(
        json!({"references": [{"label": "x", "y": "mean_curvature", "expression": "p", "range": [1, 0]}]}),
        "/plot/references/0/range",
        "from < to",
    );
    expect(
        json!({"references": [{"label": "x", "y": "mean_curvature", "expression": "p", "colour": "red"}]}),
        "/plot/references/0/colour",
        "unknown field `colour`",
    );
    expect(json!({"refs": []}), "/plot/refs", "unknown field `refs`");
}

#[test]
fn cantilever_run_matches_its_exact_elastica_on_the_figure() {
    let loaded =
        stimshell::study::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/cantilever_moment.json")).unwrap();
    let dir = tmp("cantilever");
    stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let out = render(&dir, &diagram_of("w_tip", Format::Png));
    let (img, f) = (Image::open(&out[0].path), &out[0].frame);
    // The grey reference is drawn on top of the computed curve: grey pixels at the exact
    // W(p) = 12 (1 − cos 2πp)/(2πp), and the computed curve (blue) right there too.
    for p in [0.15, 0.3, 0.45, 0.6, 0.85] {
        let w = 12.0 * (1.0 - (2.0 * std::f64::consts::PI * p).cos()) / (2.0 * std::f64::consts::PI * p);
        assert!(img.near(f.to_pixel(p, w), 2, GREY), "no reference pixel at p = {p}");
        assert!(img.near(f.to_pixel(p, w), 4, BLUE), "computed curve away from the exact one at p = {p}");
    }
    // Eigenvalues and energies render from the same run; the CSV has every step.
    render(&dir, &Request::new(Kind::Eigenvalues));
    render(&dir, &Request::new(Kind::Energy));
    let rows = parse_csv(&plot::export(&dir, None).unwrap());
    let result: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let steps: usize =
        result["branches"].as_array().unwrap().iter().map(|b| b["steps"].as_array().unwrap().len()).sum();
    assert_eq!(rows.len(), 1 + steps);
    assert!(rows[0].contains(&"values.bending_energy".to_string()), "an output named like a fixed column is prefixed");
}
