//! Multilayers and the dielectric film reduced to natural forms (THEORY §3), against
//! Timoshenko's bilayer formula and closed forms, and a bilayer strip solved end to end.

use rand::{rngs::StdRng, Rng, SeedableRng};
use std::path::Path;
use stimshell::shell::material::Multilayer;
use stimshell::shell::stimulus::{dielectric_stretch, equivalent_monolayer};
use stimshell::study::{self, runner};
use stimshell::study::{LayerSpec, MaterialSpec};

fn bilayer(t1: f64, t2: f64, e1: f64, e2: f64, x1: f64, x2: f64) -> Multilayer {
    let layer = |thickness, young, x| LayerSpec { thickness, young, expansion: [x, 0.0] };
    let spec = MaterialSpec {
        poisson: Some(0.3),
        young: None,
        thickness: None,
        layers: Some(vec![layer(t1, e1, x1), layer(t2, e2, x2)]),
        plies: None,
        direction: None,
        surface: None,
    };
    stimshell::study::compile::section_model(&spec).layers().unwrap().clone()
}

#[test]
fn bilayer_curvature_matches_timoshenko_and_bends_away_from_the_expanding_side() {
    let mut rng = StdRng::seed_from_u64(3);
    for _ in 0..50 {
        let (t2, e2) = (rng.random_range(0.1..2.0), rng.random_range(0.5..5.0));
        let (m, n) = (rng.random_range(0.1..10.0), rng.random_range(0.05..20.0));
        let (t1, e1) = (m * t2, n * e2);
        let (x1, x2) = (rng.random_range(-0.05..0.05), rng.random_range(-0.05..0.05));
        let s = bilayer(t1, t2, e1, e2, x1, x2);
        let (lam, kap) = equivalent_monolayer(&s, 1.0);
        let t = t1 + t2;
        let de = x2 - x1;
        let timoshenko =
            6.0 * de * (1.0 + m).powi(2) / (t * (3.0 * (1.0 + m).powi(2) + (1.0 + m * n) * (m * m + 1.0 / (m * n))));
        // Layer 2 is on top (+a₃): expanding more (Δe > 0) curls toward −a₃, k̄ < 0.
        assert!((kap[0] + timoshenko).abs() < 1e-12 * timoshenko.abs().max(1e-12), "k = {} vs -{timoshenko}", kap[0]);
        let mean = (e1 * t1 * x1 + e2 * t2 * x2) / (e1 * t1 + e2 * t2);
        assert!((lam[0] - 1.0 - mean).abs() < 1e-14, "stretch {} vs {}", lam[0] - 1.0, mean);
        assert_eq!((lam[1], kap[1]), (1.0, 0.0));
    }
    let equal = bilayer(0.5, 0.5, 1.0, 1.0, 0.0, 0.02);
    assert!((equivalent_monolayer(&equal, 1.0).1[0] + 3.0 * 0.02 / 2.0).abs() < 1e-15);
}

#[test]
fn equivalent_moduli_of_a_homogeneous_stack_are_the_material_moduli() {
    let s = bilayer(0.3, 0.7, 2.0, 2.0, 0.0, 0.0);
    let (em, eb) = s.equivalent_young();
    assert!((em - 2.0).abs() < 1e-14 && (eb - 2.0).abs() < 1e-14, "{em} {eb}");
    assert!((s.neutral - 0.5).abs() < 1e-15);
    // A stiff bottom layer moves the neutral plane down: z_n = Σ E_i ∫z / Σ E_i t_i.
    let s = bilayer(0.5, 0.5, 3.0, 1.0, 0.0, 0.0);
    assert!((s.neutral - (3.0 * 0.125 + 1.0 * 0.375) / 2.0).abs() < 1e-15);
}

#[test]
fn incompressible_dielectric_film_carries_the_resultant_eps_v2_over_t() {
    // THEORY §3, §6: ν = ½ gives N = t E e / (1 − ν) = ε V² / t.
    let spec = MaterialSpec {
        poisson: Some(0.5),
        young: Some(1.0e6),
        thickness: Some(1.0e-4),
        layers: None,
        plies: None,
        direction: None,
        surface: None,
    };
    let s = stimshell::study::compile::section_model(&spec).layers().unwrap().clone();
    let (eps, v) = (4.0 * 8.854e-12, 300.0);
    let lam = dielectric_stretch(&s, v, eps);
    let e = 0.5 * (lam * lam - 1.0);
    let n = 1.0e-4 * 1.0e6 * e / (1.0 - 0.5);
    let expected = eps * v * v / 1.0e-4;
    assert!((n - expected).abs() < 1e-12 * expected, "N = {n}, expected {expected}");
}

#[test]
fn free_bilayer_strip_rolls_into_the_stress_free_arc() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/bilayer_strip.json");
    let loaded = study::load(&path).unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-bilayer-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    let last = s.steps.last().unwrap();
    // Natural stretch 1 + e/2 = 1.005 along the strip, curvature −3e/(2t) = −1.5 per current
    // length: an arc of length 1.005, tip w = −(1 − cos(1.5·1.005))/1.5; H = −0.75.
    let (k, len): (f64, f64) = (1.5, 1.005);
    let w = -(1.0 - (k * len).cos()) / k;
    let h = last.values["mean_curvature"];
    assert!((h + 0.75).abs() < 1e-5, "H = {h}");
    assert!((last.values["w_tip"] - w).abs() < 1e-5, "w_tip = {} vs {w}", last.values["w_tip"]);
    // Stress-free: the strain energy is round-off and discretization of the arc only, far below
    // the bending energy scale ½ D k² A = 9.4e-3 J.
    assert!(last.values["strain_energy"] < 1e-7, "energy {}", last.values["strain_energy"]);
}
