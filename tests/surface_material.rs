//! The surface material (`material.surface`, `shell::surface`): Helfrich bending
//! `(κ/2)(2H − 2c₀)² + κ_G K` per current area with two-dimensional stretching moduli. Its
//! Gaussian term integrates to a boundary term: on a closed sphere it is 4π κ_G at every state
//! and moves neither the equilibrium nor the stability; with a free edge it sets the curvature
//! a flat disc curls to, `c₀/(1 + κ_G/(2κ))` — the conversion `c₀ = c_S (1 + κ_G/(2κ))` of
//! THEORY §7 read backwards.

use serde_json::{json, Value};
use std::f64::consts::PI;
use stimshell::geometry::curve::PlaneCurve;
use stimshell::model::axisymmetric::ends::End;
use stimshell::model::axisymmetric::fourier::Family;
use stimshell::model::axisymmetric::{Discrete, RevolutionModel};
use stimshell::shell::material::SectionModel;
use stimshell::shell::surface::{Helfrich, SurfaceMaterial};
use stimshell::shell::Order;
use stimshell::study::{self, runner};

/// A closed unit sphere (poles at both ends, outward normal) of `per_span` cubic elements per
/// 90° of meridian, of surface material `helfrich` with stretching moduli `(χ, μ)`.
fn closed_sphere(per_span: usize, helfrich: Helfrich, stretching: (f64, f64)) -> RevolutionModel {
    let meridian = PlaneCurve::unit_arc(0.0, PI).affine(|q| [q[1], q[0]]);
    let material = SectionModel::Surface(SurfaceMaterial { helfrich, area: stretching.0, shear: stretching.1 });
    RevolutionModel::new(&meridian, 3, per_span, &material, [End::Pole, End::Pole]).unwrap()
}

/// A smooth non-uniform axisymmetric state (radial and axial displacements of size 0.05) in
/// `d`'s unknowns: not a sphere, so that its curvatures vary along the meridian.
fn smooth_state(m: &RevolutionModel, d: &Discrete) -> Vec<f64> {
    let field: Vec<f64> =
        m.curve.pts.iter().flat_map(|p| [0.05 * p[0] * p[1], 0.03 * (3.0 * p[1]).sin() + 0.02 * p[0]]).collect();
    (0..d.n_equations)
        .map(|k| {
            let mut e = vec![0.0; d.n_equations];
            e[k] = 1.0;
            field[d.expand(&e).iter().position(|x| *x == 1.0).expect("a free coefficient")]
        })
        .collect()
}

/// Gauss–Bonnet on the discrete closed sphere: with κ = 0, κ_G = 1 the bending energy is
/// `∫K da = 4π` at a deformed (non-spherical) state. Only the meridian quadrature errs (the
/// θ integral is exact); measured −4.8e-7, −1.1e-8, −4.6e-11 relative at 2, 4, 8 elements per
/// span (rates 5.5, 7.9), bounds 10× at the finest two.
#[test]
fn the_gaussian_energy_of_a_closed_surface_is_four_pi() {
    let gauss = Helfrich { bending: 0.0, gaussian: 1.0, spontaneous: 0.0 };
    let mut errors = Vec::new();
    for per in [2, 4, 8] {
        let m = closed_sphere(per, gauss, (0.0, 0.0));
        let d = m.discrete(Family::Axisymmetric).unwrap();
        let q = smooth_state(&m, &d);
        let e = m.assemble(&d, &d.expand(&q), Order::Energy).unwrap().strain;
        errors.push(e.bending / (4.0 * PI) - 1.0);
        assert_eq!(e.stretching, 0.0);
    }
    eprintln!("∫K da / 4π − 1 at 2, 4, 8 elements per span: {errors:?}");
    assert!(errors[1].abs() < 1e-7 && errors[2].abs() < 5e-10, "{errors:?}");
}

/// The Gaussian term's residual on the closed sphere at a deformed state, and its second
/// variation in the Fourier families at the reference sphere, vanish up to the meridian
/// quadrature, relative to the same operators of κ = 1 with stretching moduli χ = μ = 1 N/m.
/// Measured at 2, 4, 8 elements per span: residual 6.7e-4, 1.7e-5, 6.2e-7; axisymmetric and
/// twist operators 6.1e-4, 2.8e-5, 1.6e-6; bounds 10× at the finest two. The wave families
/// n = 1, 2, 5 fall from 1.7e-4 to 1.8e-6, 3.9e-6 and 5.7e-6 and stall there (n = 5: 5.8e-6 at
/// 4): their fields are smooth at the poles to first order only, and the quadrature of the
/// first elements does not converge further; bound 10× the stalled value, far below the O(1)
/// of a term that acted.
#[test]
fn the_gaussian_term_does_not_act_on_a_closed_surface() {
    let gauss = Helfrich { bending: 0.0, gaussian: 1.0, spontaneous: 0.0 };
    let bend = Helfrich { bending: 1.0, gaussian: 0.0, spontaneous: 0.0 };
    let max = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (mut residual, mut smooth, mut waves) = (Vec::new(), Vec::new(), Vec::new());
    for per in [2, 4, 8] {
        let (mg, mb) = (closed_sphere(per, gauss, (0.0, 0.0)), closed_sphere(per, bend, (1.0, 1.0)));
        let d0 = mg.discrete(Family::Axisymmetric).unwrap();
        let deformed = d0.expand(&smooth_state(&mg, &d0));
        let (g, b) = (
            mg.assemble(&d0, &deformed, Order::Residual).unwrap(),
            mb.assemble(&d0, &deformed, Order::Residual).unwrap(),
        );
        residual.push(max(&g.residual) / max(&b.residual));
        let ratio = |f: Family| {
            let (d, sphere) = (mg.discrete(f).unwrap(), vec![0.0; deformed.len()]);
            let kg = mg.assemble(&d, &sphere, Order::Tangent).unwrap().operator.unwrap();
            let kb = mb.assemble(&d, &sphere, Order::Tangent).unwrap().operator.unwrap();
            max(kg.values()) / max(kb.values())
        };
        smooth.push(ratio(Family::Axisymmetric).max(ratio(Family::Twist)));
        waves.push([1, 2, 5].map(|n| ratio(Family::Wave(n))).into_iter().fold(0.0, f64::max));
    }
    eprintln!(
        "Gaussian / reference at 2, 4, 8 per span: residual {residual:?}, n = 0 and twist {smooth:?}, waves {waves:?}"
    );
    assert!(residual[1] < 2e-4 && residual[2] < 6e-6, "residual {residual:?}");
    assert!(smooth[1] < 3e-4 && smooth[2] < 2e-5, "n = 0 and twist {smooth:?}");
    assert!(waves[2] < 6e-5, "waves {waves:?}");
}

/// A free disc (radius 1, pole at its centre, free edge) of spontaneous curvature c₀ curls into
/// a cap of curvature `c₀/(1 + κ_G/(2κ))` (the Helfrich free-edge condition
/// `κ(2H − 2c₀) + κ_G k_n = 0` on a sphere): κ_G = 0, −0.6κ, −κ, −1.5κ give 1, 1.43, 2 and 4
/// times c₀. Small curvatures (c₀ = 2e-4 with Y = 100 N/m, κ = 1 N·m), so that the stretching
/// a cap needs is negligible: measured deviations −1.04e-8, −3.04e-8, −8.33e-8, −6.67e-7 on 8,
/// 16 and 32 elements alike (not a discretization error: they grow as the cube of the
/// curvature, the stretching's share); bounds 10×. The `sphere_curvature` input with the plate's
/// κ_G = (ν − 1)κ curls to c_S itself (the conversion).
#[test]
fn a_free_disc_curls_to_its_converted_curvature() {
    let c0 = 2e-4;
    for (kg, bound) in [(0.0, 1e-7), (-0.6, 3e-7), (-1.0, 8e-7), (-1.5, 7e-6)] {
        let h = disc(json!({"gaussian": kg, "spontaneous_curvature": c0}), 16);
        let expected = c0 / (1.0 + 0.5 * kg);
        assert!((h / expected - 1.0).abs() < bound, "κ_G = {kg}κ: H = {h:e}, expected {expected:e}");
    }
    let h = disc(json!({"gaussian": 0.3 - 1.0, "sphere_curvature": 3e-4}), 16);
    assert!((h / 3e-4 - 1.0).abs() < 3e-7, "c_S = 3e-4: H = {h:e}");
}

/// The same on the patch model: a free square plate (a quarter, symmetric about both mid-lines)
/// of surface material curls into a cap of curvature `c₀/(1 + κ_G/(2κ))` whatever its outline:
/// measured −7.8e-10 (κ_G = 0) and −6.2e-9 (κ_G = −κ) relative on 8² cubic elements (smaller
/// than the disc's: this plate, of half-width 0.5, is smaller than the disc of radius 1, and
/// the stretching a cap needs grows as the fourth power of the size); bounds 10×.
#[test]
fn a_free_square_plate_curls_to_its_converted_curvature() {
    for (kg, bound) in [(0.0, 8e-9), (-1.0, 6e-8)] {
        let d = json!({
            "name": "free_plate",
            "geometry": {"type": "rectangle", "lx": 0.5, "ly": 0.5},
            "discretization": {"degree": 3, "elements": [8, 8]},
            "material": {"surface": {"bending": 1.0, "gaussian": kg, "spontaneous_curvature": 2e-4, "young": 100.0, "poisson": 0.3}},
            "points": {"centre": {"uv": [0.0, 0.0]}},
            "supports": [
                {"type": "symmetry", "at": "u0", "normal": "x"},
                {"type": "symmetry", "at": "v0", "normal": "y"},
                {"type": "fixed", "at": "centre", "components": ["z"]}
            ],
            "parameter": {"name": "p", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
            "solver": {"method": "stepping"},
            "stability": {"eigenvalues": 0},
            "outputs": [{"name": "H", "type": "mean_curvature"}]
        });
        let loaded = study::parse(&d.to_string(), "free_plate").unwrap_or_else(|e| panic!("{e}"));
        let dir = std::env::temp_dir().join(format!("stimshell-surface-plate-{kg}-{}", std::process::id()));
        let h = runner::run(&loaded, &dir, &mut |_| {}).unwrap().steps.last().unwrap().values["H"];
        let expected = 2e-4 / (1.0 + 0.5 * kg);
        eprintln!("plate κ_G = {kg}κ: H/expected − 1 = {:e}", h / expected - 1.0);
        assert!((h / expected - 1.0).abs() < bound, "κ_G = {kg}κ: H = {h:e}, expected {expected:e}");
    }
}

/// The area-averaged mean curvature of the free disc of surface material `surface` (κ = 1 N·m,
/// Y = 100 N/m, ν = 0.3 and the given fields) on `elements` meridian elements.
fn disc(surface: Value, elements: usize) -> f64 {
    let mut material = json!({"bending": 1.0, "young": 100.0, "poisson": 0.3});
    material.as_object_mut().unwrap().extend(surface.as_object().unwrap().clone());
    let d = json!({
        "name": "free_disc",
        "model": "axisymmetric",
        "geometry": {"type": "annulus", "inner": 0.0, "outer": 1.0, "angle_deg": 360.0},
        "discretization": {"degree": 3, "elements": [elements, 8]},
        "material": {"surface": material},
        "supports": [{"type": "free", "at": "u1"}],
        "parameter": {"name": "p", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
        "solver": {"method": "stepping"},
        "stability": {"eigenvalues": 0},
        "outputs": [{"name": "H", "type": "mean_curvature"}]
    });
    let loaded = study::parse(&d.to_string(), "free_disc").unwrap_or_else(|e| panic!("{e}"));
    let tag = d["material"].to_string().replace(|c: char| !c.is_ascii_alphanumeric(), "");
    let dir = std::env::temp_dir().join(format!("stimshell-surface-disc-{tag}-{elements}-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    s.steps.last().unwrap().values["H"]
}

/// A closed sphere of surface material under external pressure buckles at the classical
/// `p_c = 4√(κY)/R²` (Zoelly's `2Et²/(R²√(3(1−ν²)))` with κ = D, Y = Et) whatever κ_G: the
/// linear-buckling pressure with κ_G = 0 and κ_G = 20κ differs by 5.3e-9 (quadrature, 48
/// elements per span; bound 5e-8), and lies 0.51 % under the classical value (terms of order
/// t/R = 1 %, as the Koiter sphere's 0.53 %; bound 1 %).
#[test]
fn the_gaussian_modulus_does_not_change_a_spheres_buckling_pressure() {
    let (kappa, young) = (0.01f64.powi(3) / (12.0 * 0.91), 0.01);
    let classical = 4.0 * (kappa * young).sqrt();
    let critical = |gaussian: f64| {
        let mut d: Value = serde_json::from_str(include_str!("../studies/sphere_external_pressure.json")).unwrap();
        d["material"] = json!({"surface": {"bending": kappa, "gaussian": gaussian * kappa,
            "spontaneous_curvature": -0.65, "young": young, "poisson": 0.3}});
        d["parameter"]["end"] = json!(6e-5);
        d["parameter"]["steps"] = json!(1);
        d["solver"] = json!({"method": "stepping"});
        let loaded = study::parse(&d.to_string(), "sphere").unwrap_or_else(|e| panic!("{e}"));
        let dir = std::env::temp_dir().join(format!("stimshell-surface-sphere-{gaussian}-{}", std::process::id()));
        runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        let result: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
        result["linear_buckling"]["critical_parameters"][0].as_f64().unwrap()
    };
    let (plain, gaussian) = (critical(0.0), critical(20.0));
    eprintln!("p_c: κ_G = 0: {plain:e}, κ_G = 20κ: {gaussian:e}, classical {classical:e}");
    assert!((gaussian / plain - 1.0).abs() < 5e-8, "{gaussian:e} vs {plain:e}");
    assert!((plain / classical - 1.0).abs() < 0.01, "{plain:e} vs {classical:e}");
}
