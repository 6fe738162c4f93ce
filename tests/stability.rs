//! Stability along the path: inertia tracking, bifurcation detection, location and
//! classification, against classical buckling loads (THEORY §5, §6).

#[path = "common/shipped.rs"]
mod shipped;
use serde_json::json;
use shipped::shipped;
use stimshell::study;
use stimshell::study::runner::{self, RunSummary};

fn run(doc: &serde_json::Value, tag: &str) -> RunSummary {
    let loaded = study::parse(&doc.to_string(), tag).unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-stab-{tag}-{}", std::process::id()));
    runner::run(&loaded, &dir, &mut |_| {}).unwrap()
}

/// Simply supported square plate (side 1) in uniaxial compression N along x: u_x held on x = 0,
/// dead compressive edge force on x = 1, w = 0 on all edges, one corner held in y.
fn ss_plate(elements: usize, n_ref: f64) -> serde_json::Value {
    json!({
        "name": "ss_plate", "geometry": {"type": "rectangle", "lx": 1.0, "ly": 1.0},
        "discretization": {"degree": 3, "elements": [elements, elements]},
        "material": {"young": 1.0e4, "poisson": 0.3, "thickness": 0.01},
        "points": {"c": {"uv": [0.0, 0.0]}, "mid": {"uv": [0.5, 0.5]}},
        "supports": [
            {"type": "fixed", "at": "u0", "components": ["x", "z"]},
            {"type": "fixed", "at": "u1", "components": ["z"]},
            {"type": "fixed", "at": "v0", "components": ["z"]},
            {"type": "fixed", "at": "v1", "components": ["z"]},
            {"type": "fixed", "at": "c", "components": ["y"]}
        ],
        "loads": [{"type": "edge_force", "at": "u1", "force": [-n_ref, 0.0, 0.0]}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 4},
        "outputs": [{"name": "w_mid", "type": "displacement", "at": "mid", "component": "z"}]
    })
}

#[test]
fn simply_supported_plate_buckles_at_k_equals_4() {
    let d = 1.0e4 * 1e-6 / (12.0 * (1.0 - 0.09));
    let n_c = 4.0 * std::f64::consts::PI.powi(2) * d; // k = 4 for a square (m = 1)
    println!("SS square plate, uniaxial compression: elements  N_c/(pi^2 D/b^2)  error");
    let mut errors = Vec::new();
    for n in [4, 8, 12] {
        let s = run(&ss_plate(n, 1.5 * n_c), &format!("ss{n}"));
        assert_eq!(s.status, "completed");
        let bif: Vec<_> = s.events.iter().filter(|e| e.kind == "bifurcation").collect();
        assert!(!bif.is_empty(), "no bifurcation detected");
        let e = bif[0];
        let k = e.parameter * 1.5 * n_c / (std::f64::consts::PI.powi(2) * d);
        let err = (k - 4.0) / 4.0;
        println!("{n:>8}  {k:.6}  {err:+.2e}");
        // A symmetry-breaking bifurcation of the flat state: the mode is orthogonal to the load.
        assert!(e.alignment.unwrap() < 1e-6, "alignment {:?}", e.alignment);
        assert_eq!(e.negative_eigenvalues, Some([0, 1]));
        assert_eq!(e.multiplicity, Some(1));
        errors.push(err.abs());
    }
    // Degree 3 converges by 8×8 (8 and 12 agree to 2e-5); what remains, 3.6e-4 below the linear
    // k = 4, is the nonlinear model's prebuckling shortening N_c/(Et) = 3.6e-4 of the plate.
    let strain = n_c / (1.0e4 * 0.01);
    assert!(errors[2] < 5e-3, "k = 4 within 0.5 %: {errors:?}");
    assert!((errors[2] - errors[1]).abs() < 5e-5, "mesh-converged: {errors:?}");
    assert!(errors[2] < 2.0 * strain, "deviation {} vs prebuckling strain {strain}", errors[2]);
}

#[test]
fn plate_under_isotropic_natural_curvature_breaks_symmetry_at_a_bifurcation() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/plate_natural_curvature.json");
    let mut d: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    d["stimulus"] = json!({"type": "isotropic", "curvature": "k"});
    d["parameter"]["end"] = 0.05.into();
    d["parameter"]["targets"] = json!([]);
    d["continuation"] = json!({"ds": 0.002, "ds_max": 0.01});
    d["discretization"]["elements"] = json!([8, 8]);
    let s = run(&d, "plate-iso");
    assert_eq!(s.status, "completed");
    // The quarter's own (symmetric) class has one bifurcation; its antisymmetric classes have
    // theirs (tests/symmetry_classes.rs checks them against the whole plate).
    let own = Some("u0 symmetric, v0 symmetric".to_string());
    let bif: Vec<_> = s.events.iter().filter(|e| e.kind == "bifurcation" && e.family == own).collect();
    assert_eq!(bif.len(), 1, "events {:?}", s.events);
    let e = bif[0];
    // The spherical branch loses stability at k L²/t of order 10 (full side L = 1, t = 1e-3).
    let kl2t = e.parameter / 1e-3;
    println!("symmetry breaking at k L^2/t = {kl2t:.3}, alignment {:.1e}", e.alignment.unwrap());
    // Here the attainable accuracy is set by the round-off of K itself: the thin plate's
    // membrane stiffness is ~1e9 of its bending stiffness, so ω is known only to ~1e-15 (the
    // value ARPACK finds at the located point, against ω ≈ 2e-8 at the start), i.e. to ~4e-8 in p
    // with dω/dp ≈ −2.5e-6; the corrector fails that close to the singular point and bisection
    // finishes the location.
    assert_location_accurate(&s, e, None, 1e-7);
    assert!(kl2t > 5.0 && kl2t < 40.0, "k L²/t = {kl2t}");
    assert!(e.alignment.unwrap() < 1e-6);
    // Beyond it the symmetric branch is unstable.
    assert!(s.steps.last().unwrap().stable == Some(false));
}

/// The lowest eigenvalues of K_T φ = ω M φ that the runner records agree with a dense
/// generalized eigen-decomposition (Cholesky of M) of the same assembled matrices.
#[test]
fn recorded_lowest_eigenvalues_match_a_dense_generalized_eigensolver() {
    use nalgebra::{DMatrix, SymmetricEigen};
    use stimshell::path::problem::Problem;
    let d = json!({
        "name": "eig", "geometry": {"type": "cylindrical_panel", "radius": 2.0, "length": 2.0, "angle_deg": 60.0},
        "discretization": {"degree": 2, "elements": [3, 3]},
        "material": {"young": 1.0e3, "poisson": 0.3, "thickness": 0.05},
        "supports": [{"type": "pinned", "at": "v0"}, {"type": "pinned", "at": "v1"}],
        "loads": [{"type": "surface_load", "traction": [0.0, 0.0, -0.5]}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 2},
        "stability": {"eigenvalues": 4},
        "outputs": []
    });
    let loaded = study::parse(&d.to_string(), "eig").unwrap();
    let mut pr = stimshell::model::problem::ShellProblem::new(&loaded).unwrap();
    let n = pr.dim();
    let u: Vec<f64> = (0..n).map(|i| 1e-3 * ((i * 37 % 11) as f64 / 11.0 - 0.5)).collect();
    let spec = stimshell::path::stability::lowest_eigenvalues(&mut pr, &u, 0.7, 4, None).unwrap();
    pr.set_parameter(0.7).unwrap();
    let a = pr.model.assemble(&u, stimshell::shell::Order::Tangent).unwrap();
    let k = pr.model.pattern.to_dense(a.tangent.as_ref().unwrap());
    let m = pr.model.pattern.to_dense(&pr.model.mass_matrix());
    let km = DMatrix::from_fn(n, n, |i, j| k[i][j]);
    let mm = DMatrix::from_fn(n, n, |i, j| m[i][j]);
    let l = mm.cholesky().unwrap().l();
    let li = l.clone().try_inverse().unwrap();
    let c = &li * km * li.transpose();
    let mut w: Vec<f64> = SymmetricEigen::new(0.5 * (&c + c.transpose())).eigenvalues.iter().copied().collect();
    w.sort_by(|x, y| x.abs().total_cmp(&y.abs()));
    let mut nearest: Vec<f64> = w[..4].to_vec();
    nearest.sort_by(f64::total_cmp);
    for (a, b) in spec.values.iter().zip(&nearest) {
        assert!((a - b).abs() < 1e-8 * b.abs(), "ARPACK {a} vs dense {b}");
    }
}

#[test]
fn linear_buckling_estimate_of_the_simply_supported_plate() {
    let d_stiff = 1.0e4 * 1e-6 / (12.0 * (1.0 - 0.09));
    let n_c = 4.0 * std::f64::consts::PI.powi(2) * d_stiff;
    let mut d = ss_plate(8, 1.5 * n_c);
    d["stability"] = json!({"linear_buckling": 2, "eigenvalues": 0});
    d["continuation"] = json!({"max_steps": 1});
    let loaded = study::parse(&d.to_string(), "lb").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-stab-lb-{}", std::process::id()));
    let _ = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let lb = &r["linear_buckling"];
    let lambda = lb["critical_parameters"][0].as_f64().unwrap_or_else(|| panic!("{lb}"));
    let k = lambda * 1.5 * n_c / (std::f64::consts::PI.powi(2) * d_stiff);
    println!("linear buckling: k = {k:.6}, next {}", lb["critical_parameters"][1]);
    // Linear theory about the unloaded plate: k = 4 (the discretization error of 8×8 degree 3 is ~1e-5).
    assert!((k - 4.0).abs() < 0.005 * 4.0, "k = {k}");
    // The second mode (m = 2): k = (2/1 + 1/2)² = 6.25.
    let k2 = lb["critical_parameters"][1].as_f64().unwrap() * 1.5 * n_c / (std::f64::consts::PI.powi(2) * d_stiff);
    assert!((k2 - 6.25).abs() < 0.01 * 6.25, "k2 = {k2}");
}

/// The same simply supported plate as a quarter (symmetry planes through its centre, x = ½ and
/// y = ½, on the quarter's edges u0 and v0): its own class holds only the modes symmetric about
/// both planes (m, n odd), the class antisymmetric about x = ½ those with m even. The linear
/// estimate over every class finds k = 4 (m = 1) in the own class and k = 6.25 (m = 2) in that
/// one, as the whole plate's.
#[test]
fn linear_buckling_of_a_quarter_plate_covers_every_symmetry_class() {
    let d_stiff = 1.0e4 * 1e-6 / (12.0 * (1.0 - 0.09));
    let n_c = 4.0 * std::f64::consts::PI.powi(2) * d_stiff;
    let d = json!({
        "name": "ss_quarter", "geometry": {"type": "rectangle", "lx": 0.5, "ly": 0.5},
        "discretization": {"degree": 3, "elements": [8, 8]},
        "material": {"young": 1.0e4, "poisson": 0.3, "thickness": 0.01},
        "supports": [
            {"type": "symmetry", "at": "u0", "normal": "x"},
            {"type": "symmetry", "at": "v0", "normal": "y"},
            {"type": "fixed", "at": "u1", "components": ["z"]},
            {"type": "fixed", "at": "v1", "components": ["z"]}
        ],
        "loads": [{"type": "edge_force", "at": "u1", "force": [-1.5 * n_c, 0.0, 0.0]}],
        "parameter": {"name": "lf", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 4},
        "stability": {"linear_buckling": 3, "eigenvalues": 0},
        "continuation": {"max_steps": 1},
        "outputs": []
    });
    let loaded = study::parse(&d.to_string(), "lbq").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-stab-lbq-{}", std::process::id()));
    let _ = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let lb = &r["linear_buckling"];
    let k = |i: usize| {
        lb["critical_parameters"][i].as_f64().unwrap() * 1.5 * n_c / (std::f64::consts::PI.powi(2) * d_stiff)
    };
    println!(
        "quarter plate: k = {:.6} ({}), {:.6} ({}), {:.6} ({})",
        k(0),
        lb["classes"][0],
        k(1),
        lb["classes"][1],
        k(2),
        lb["classes"][2]
    );
    assert_eq!(lb["classes"][0], "u0 symmetric, v0 symmetric", "{lb}");
    assert_eq!(lb["classes"][1], "u0 antisymmetric, v0 symmetric", "{lb}");
    assert_eq!(lb["classes"][2], "u0 symmetric, v0 symmetric", "{lb}");
    // Measured 1.0e-6, 2.2e-5 and 1.5e-4 from k = 4, 6.25 and (3 + 1/3)² (m = 3) on 8×8.
    let m3 = (3.0f64 + 1.0 / 3.0).powi(2);
    for (i, exact, tol) in [(0, 4.0, 1e-5), (1, 6.25, 2.2e-4), (2, m3, 1.5e-3)] {
        assert!((k(i) / exact - 1.0).abs() < tol, "k{i} = {} vs {exact}", k(i));
    }
}

/// A simple bifurcation located to |Δp| ≤ `rel` relative (by `method` when given), checked
/// independently: the lowest eigenvalue ARPACK records at the event, divided by its slope
/// dω/dp between the neighbouring steps, is the distance to the true critical point.
fn assert_location_accurate(
    s: &RunSummary,
    e: &stimshell::results::EventRecord,
    method: Option<stimshell::path::continuation::Location>,
    rel: f64,
) {
    if let Some(m) = method {
        assert_eq!(e.located_by, Some(m), "{e:?}");
    }
    let tol = rel * e.parameter.abs();
    assert!(e.parameter_error.unwrap() <= tol, "error estimate {:?}", e.parameter_error);
    let steps = &s.steps;
    let omega = |i: usize| steps[i].lowest_eigenvalues.as_ref().map(|w| w[0]).unwrap();
    let (i, j) = (e.step - 1, e.step + 1);
    let slope = (omega(j) - omega(i)) / (steps[j].parameter - steps[i].parameter);
    let distance = omega(e.step) / slope;
    println!(
        "  located by {:?}: estimate {:.1e}, ω/(dω/dp) = {distance:.1e} (p = {:.6e})",
        e.located_by,
        e.parameter_error.unwrap(),
        e.parameter
    );
    assert!(distance.abs() <= tol, "ω = {} at the event: {distance:e} from the critical point", omega(e.step));
}

#[test]
fn clamped_circular_plate_under_radial_compression() {
    let d = shipped("clamped_disc_compression.json");
    let loaded = study::parse(&d.to_string(), "disc").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-stab-disc-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    // N = E t e/(1 − ν) against N_c = 14.682 D/R² (j₁,₁², axisymmetric, simple).
    let dd = 1.0 * 1e-6 / (12.0 * (1.0 - 0.09));
    let k_of = |e: f64| 1.0 * 0.01 * e / (1.0 - 0.3) / dd;
    let bif: Vec<_> = s.events.iter().filter(|e| e.kind == "bifurcation").collect();
    assert_eq!(bif.len(), 1, "{:?}", s.events);
    let k = k_of(bif[0].parameter);
    println!("clamped disc: k = {k:.5} (14.682), multiplicity {:?}", bif[0].multiplicity);
    assert!((k - 14.682).abs() < 0.01 * 14.682, "k = {k}");
    assert_eq!(bif[0].multiplicity, Some(1));
    assert_location_accurate(&s, bif[0], Some(stimshell::path::continuation::Location::TestFunction), 1e-8);
    // The linear buckling estimate agrees: the flat prestressed state is the prebuckling state.
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let lb = r["linear_buckling"]["critical_parameters"][0].as_f64().unwrap();
    assert!((k_of(lb) - 14.682).abs() < 0.01 * 14.682, "linear buckling k = {}", k_of(lb));
    // The next, the n = 1 pair with slope at the centre, at j₂,₁² = 26.3746: measured 26.3787
    // (+1.6e-4) on the shipped 8×16 mesh with the C¹ centre and the azimuth as parameter
    // (27.034, +2.5 %, on the NURBS parameter, whose circle the field carries to O(h²) only).
    for k in 1..3 {
        let lb = k_of(r["linear_buckling"]["critical_parameters"][k].as_f64().unwrap());
        println!("clamped disc: linear buckling {k}: k = {lb:.5} (26.3746)");
        assert!((lb / 26.3746 - 1.0).abs() < 1.6e-3, "n = 1: k = {lb}");
    }
}

#[test]
fn dielectric_film_buckles_at_the_critical_voltage() {
    let d = shipped("dielectric_film.json");
    let loaded = study::parse(&d.to_string(), "film").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-stab-film-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    // THEORY §6: V_c = (t²/R) √(k E / (9 ε₀ε_r)), k = 14.682, for an incompressible film.
    let (t, r, e, eps): (f64, f64, f64, f64) = (0.01, 1.0, 1.0e6, 3.5416e-11);
    let vc = t * t / r * (14.682 * e / (9.0 * eps)).sqrt();
    let bif: Vec<_> = s.events.iter().filter(|e| e.kind == "bifurcation").collect();
    assert!(!bif.is_empty(), "{:?}", s.events);
    println!("dielectric film: V_c = {:.1} V, formula {vc:.1} V", bif[0].parameter);
    assert!((bif[0].parameter - vc).abs() < 0.01 * vc);
}

/// The film's crossing located from four different step sequences (5, 7, 11 and 13 steps: other
/// brackets, other secant iterates): each pair agrees within the sum of their reported
/// `parameter_error` (measured: 5 and 13 steps 4.1e-6 V apart, reported 3.3e-7 and 4.1e-6 — the
/// eigenvalue's round-off over its slope is the floor of the first), and each error is within the
/// issue's 1e-9 relative.
#[test]
fn located_crossings_agree_within_their_reported_errors() {
    let located: Vec<(f64, f64)> = [5, 7, 11, 13]
        .iter()
        .map(|&n| {
            let mut d = shipped("dielectric_film.json");
            d["parameter"]["steps"] = json!(n);
            let s = run(&d, &format!("film-steps-{n}"));
            let e = s.events.iter().find(|e| e.kind == "bifurcation").expect("the film buckles");
            (e.parameter, e.parameter_error.expect("a located point reports its error"))
        })
        .collect();
    for (i, &(p, e)) in located.iter().enumerate() {
        assert!(e <= 1e-9 * p, "V_c = {p}: error {e:e}");
        for &(q, f) in &located[i + 1..] {
            assert!((p - q).abs() <= e + f, "V_c = {p} ± {e:e} and {q} ± {f:e} disagree");
        }
    }
}

#[test]
fn branch_switching_reaches_the_cylindrical_plate_without_imposed_anisotropy() {
    let mut d = shipped("plate_natural_curvature.json");
    d["stimulus"] = json!({"type": "isotropic", "curvature": "k"});
    d["parameter"]["end"] = 0.2.into();
    d["parameter"]["targets"] = json!([]);
    d["continuation"] = json!({"ds": 0.002, "ds_max": 0.02, "branch_depth": 1});
    d["discretization"]["elements"] = json!([8, 8]);
    d["stability"] = json!({"eigenvalues": 0});
    let loaded = study::parse(&d.to_string(), "switch").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-stab-switch-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let branches = r["branches"].as_array().unwrap();
    assert_eq!(branches.len(), 3, "the spherical branch and the two new directions");
    // The two cylindrical branches are mirror images with equal energies: no Maxwell point
    // between them (there were 32 from interpolation noise before).
    assert!(
        s.events.iter().all(|e| e.kind != "maxwell"),
        "{:?}",
        s.events.iter().filter(|e| e.kind == "maxwell").collect::<Vec<_>>()
    );
    let last = |b: &serde_json::Value| b["steps"].as_array().unwrap().last().unwrap().clone();
    // The symmetric (spherical-cap) branch goes on unstable with both curvatures alike.
    assert_eq!(last(&branches[0])["stable"], false);
    for b in &branches[1..] {
        assert_eq!(b["parent_event"], 0);
        assert_eq!(b["status"], "completed");
        let st = last(b);
        let k = st["parameter"].as_f64().unwrap();
        let h = st["values"]["mean_curvature"].as_f64().unwrap() / k;
        let g = st["values"]["gaussian_curvature"].as_f64().unwrap() / (k * k);
        println!("branch {}: k = {k}, H/k = {h:.4}, K/k^2 = {g:.4}, stable {}", b["id"], st["stable"]);
        // Cylindrical: stable, H/k near (1+ν)/2 = 0.75 (k L²/t = 200 here), Gaussian curvature small.
        assert_eq!(st["stable"], true);
        assert!((h - 0.75).abs() < 0.05 && g < 0.2, "H/k = {h}, K/k² = {g}");
    }
}

#[test]
fn critical_voltage_against_thickness_follows_t_squared() {
    let mut d = shipped("dielectric_film.json");
    d["parameter"]["end"] = 100000.0.into();
    d["stability"] = json!({"eigenvalues": 0});
    d["continuation"] = json!({"max_steps": 12});
    d["critical_curve"] = json!({"path": "/material/thickness", "values": [0.01, 0.02]});
    d["discretization"]["elements"] = json!([6, 12]);
    let loaded = study::parse(&d.to_string(), "curve").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-stab-curve-{}", std::process::id()));
    let _ = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let curve: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("critical_curve.json")).unwrap()).unwrap();
    let pts = curve["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    let (e, eps): (f64, f64) = (1.0e6, 3.5416e-11);
    for p in pts {
        let t = p["value"].as_f64().unwrap();
        let v = p["critical"].as_f64().unwrap_or_else(|| panic!("{p}"));
        let formula = t * t * (14.682 * e / (9.0 * eps)).sqrt();
        println!("t = {t}: V_c = {v:.1} V, formula {formula:.1} V");
        assert!((v - formula).abs() < 0.01 * formula, "{p}");
        assert_eq!(p["kind"], "bifurcation");
    }
}

#[test]
fn snap_bracelet_stability_limit_approaches_the_inextensible_value_as_it_thins() {
    // Branch I (unrolling, same generators) of the open half tube loses stability at
    // kR = 1/(1+ν) = 2/3 in the inextensible limit (THEORY §6, here with the outward-normal
    // sign). Thicker shells stretch and lose it earlier; as t/R falls the limit rises toward
    // 2/3. (On this 8×8 mesh t/R = 0.005 is no longer resolved: its boundary layer √(tR) is
    // below the element size, so the sweep stops at 0.01.)
    let mut d = shipped("cylinder_natural_curvature.json");
    d["stability"] = json!({"eigenvalues": 0});
    d["continuation"] = json!({"max_steps": 60});
    d["parameter"]["end"] = 0.8.into();
    d["critical_curve"] = json!({"path": "/material/thickness", "values": [0.04, 0.02, 0.01]});
    let loaded = study::parse(&d.to_string(), "bracelet-trend").unwrap();
    let curve = stimshell::path::critical_curve::critical_curve(
        &loaded,
        loaded.study.critical_curve.as_ref().unwrap(),
        &mut |_| {},
    );
    let k: Vec<f64> = curve["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["critical"].as_f64().unwrap_or_else(|| panic!("{p}")))
        .collect();
    println!("bracelet stability limit kR at t/R = 0.04, 0.02, 0.01: {k:?} (inextensible 2/3)");
    assert!(k[0] < k[1] && k[1] < k[2], "monotone toward 2/3: {k:?}");
    assert!(k.iter().all(|x| *x < 2.0 / 3.0 + 1e-3));
    assert!((k[2] - 2.0 / 3.0).abs() < 0.03, "thinnest within 0.03 of 2/3: {k:?}");
}

/// Stretches of consecutive stable steps along a branch: (first p, last p).
fn stable_stretches(steps: &[stimshell::results::StepRecord]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut open = false;
    for r in steps.iter().filter(|r| r.branch == 0) {
        match (r.stable == Some(true), open) {
            (true, false) => out.push((r.parameter, r.parameter)),
            (true, true) => out.last_mut().unwrap().1 = r.parameter,
            _ => {}
        }
        open = r.stable == Some(true);
    }
    out
}

#[test]
fn snap_bracelet_bistable_window_and_maxwell_point_widen_toward_the_inextensible_values() {
    // The whole S-shaped path of the open half tube from the unrolling branch I (k = 0) to the
    // rolled-the-other-way branch II (k up to 1.5): stable, unstable, stable. The bistable window
    // is where both are stable; inextensibly it is 1/3 < kR < 2/3 for ν = ½ with the energies
    // equal at kR = 1/2 (THEORY §6, outward-normal sign). Stretching narrows the window for
    // thicker shells: as t/R falls from 0.04 to 0.02 both ends move out toward 1/3 and 2/3
    // (measured: [0.462, 0.530] → [0.445, 0.566]), and the Maxwell point stays within 0.01 of
    // 1/2 (0.497, 0.509). (t/R = 0.01 is under-resolved on this mesh for the II → I front.)
    let mut windows = Vec::new();
    for t in [0.04, 0.02] {
        let mut d = shipped("cylinder_natural_curvature.json");
        d["material"]["thickness"] = t.into();
        d["stability"] = json!({"eigenvalues": 0});
        let s = run(&d, &format!("bracelet-window-{t}"));
        assert_eq!(s.status, "completed");
        let runs = stable_stretches(&s.steps);
        assert_eq!(runs.len(), 2, "branch I and branch II: {runs:?}");
        let (one, two) = (runs[0], runs[1]);
        assert_eq!(one.0, 0.0);
        assert_eq!(two.1, 1.5, "branch II reaches the end of the range");
        // The snap: a fold ends each stable stretch (branch I loses stability, branch II when
        // followed back).
        let folds: Vec<f64> = s.events.iter().filter(|e| e.kind == "fold").map(|e| e.parameter).collect();
        assert!(folds.iter().any(|f| (f - one.1).abs() < 1e-3), "fold at the end of branch I {one:?}: {folds:?}");
        let window = (two.0, one.1);
        assert!(window.0 < window.1, "bistable: {window:?}");
        let maxwell: Vec<f64> = s.events.iter().filter(|e| e.kind == "maxwell").map(|e| e.parameter).collect();
        println!("t/R = {t}: stable {runs:?}, window {window:?}, Maxwell {maxwell:?}");
        assert_eq!(maxwell.len(), 1);
        assert!(maxwell[0] > window.0 && maxwell[0] < window.1);
        assert!((maxwell[0] - 0.5).abs() < 0.015, "Maxwell point {} vs 1/2", maxwell[0]);
        // It carries the outputs of branch I there (for diagrams), between its neighbours'.
        let ev = s.events.iter().find(|e| e.kind == "maxwell").unwrap();
        let opening = ev.values["opening"];
        let near: Vec<f64> = s
            .steps
            .iter()
            .filter(|r| {
                r.branch == 0
                    && r.stable == Some(true)
                    && r.parameter <= one.1
                    && (r.parameter - maxwell[0]).abs() < 0.1
            })
            .map(|r| r.values["opening"])
            .collect();
        let (lo, hi) = near.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        assert!(
            opening >= lo && opening <= hi,
            "opening {opening} outside branch I's values {lo}..{hi} near the Maxwell point"
        );
        windows.push(window);
    }
    assert!(windows[1].0 < windows[0].0 && windows[0].0 > 1.0 / 3.0, "lower end falls toward 1/3: {windows:?}");
    assert!(windows[1].1 > windows[0].1 && windows[1].1 < 2.0 / 3.0, "upper end rises toward 2/3: {windows:?}");
}

/// Linear buckling where the multiplier of largest magnitude is negative: a simply supported
/// square plate under tension T = 10N along x and compression N along y. Classical plate theory
/// (THEORY §5: D(α² + β²)² = λ(Nβ² − Tα²), α = mπ/a, β = nπ/b) gives the smallest positive
/// λ·N/(Dπ²/b²) = min (m² + n²)²/(n² − 10m²) = 676/15 = 45.07 (m = 1, n = 5), while the load
/// reversed buckles at λ·N/(Dπ²/b²) = −4/9 (m = 1, n = 1), a hundred times closer to zero.
#[test]
fn linear_buckling_finds_the_positive_multipliers_when_a_negative_one_dominates() {
    let d_stiff = 1.0e4 * 1e-6 / (12.0 * (1.0 - 0.09));
    let unit = std::f64::consts::PI.powi(2) * d_stiff; // N = 1 × Dπ²/b²
    let k_of = |lambda: f64| lambda; // λ in units of Dπ²/(b² N) with N = unit
    let mut ks = Vec::new();
    let meshes = [12, 16, 24];
    let mut second = 0.0;
    for n in meshes {
        let mut d = ss_plate(n, 0.0);
        d["supports"] = json!([
            {"type": "fixed", "at": "u0", "components": ["x", "z"]},
            {"type": "fixed", "at": "u1", "components": ["z"]},
            {"type": "fixed", "at": "v0", "components": ["y", "z"]},
            {"type": "fixed", "at": "v1", "components": ["z"]}
        ]);
        d["loads"] = json!([
            {"type": "edge_force", "at": "u1", "force": [10.0 * unit, 0.0, 0.0]},
            {"type": "edge_force", "at": "v1", "force": [0.0, -unit, 0.0]}
        ]);
        d["stability"] = json!({"linear_buckling": 3, "eigenvalues": 0});
        d["continuation"] = json!({"max_steps": 1});
        let loaded = study::parse(&d.to_string(), "lbt").unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-stab-lbt{n}-{}", std::process::id()));
        let _ = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
        let lb = &r["linear_buckling"];
        let lambda = lb["multipliers"][0].as_f64().unwrap_or_else(|| panic!("{lb}"));
        println!("{n}x{n}: λ N/(Dπ²/b²) = {:.5} (classical 45.0667), next {}", k_of(lambda), lb["multipliers"][1]);
        ks.push(k_of(lambda));
        second = lb["multipliers"][1].as_f64().unwrap();
    }
    // Measured: errors 0.215, 0.0626, 0.0114 on 12², 16², 24², i.e. the rate h⁴ = h^{2(p−1)} of
    // cubic isogeometric eigenvalues (4.3 and 4.2), and 2.5e-4 relative on 24².
    let exact = 676.0 / 15.0;
    let err: Vec<f64> = ks.iter().map(|k| k - exact).collect();
    let rate = |i: usize| (err[i] / err[i + 1]).ln() / (meshes[i + 1] as f64 / meshes[i] as f64).ln();
    assert!(err.iter().all(|e| *e > 0.0), "from above: {ks:?}");
    assert!((3.7..4.7).contains(&rate(0)) && (3.7..4.7).contains(&rate(1)), "rates {} {}", rate(0), rate(1));
    assert!(err[2] < 5e-4 * exact, "{ks:?}");
    // The next multiplier is the (1, 4) mode: (1 + 16)²/(16 − 10) = 48.17.
    assert!((second - 289.0 / 6.0).abs() < 5e-4 * 48.17, "second {second}");
}
