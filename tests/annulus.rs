//! Free annulus with a spherical natural metric, thickness as the parameter (THEORY §6): the
//! critical thickness and its wavenumber against an independent axisymmetric-plate Ritz
//! eigen-solution (tests/common/annulus_reference.rs, itself checked against a Hermite FEM
//! solve and the Cartesian energy).

#[path = "common/annulus_reference.rs"]
mod annulus_reference;

use std::path::Path;
use stimshell::study::{self, runner};

#[test]
fn annulus_critical_thickness_matches_the_plate_eigen_solution() {
    let (a, b, k, e, nu) = (0.3, 1.0, 0.01, 1.0, 0.3);
    let (n_ref, t_ref) = annulus_reference::governing_mode(a, b, k, e, nu, 8);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/annulus_critical_thickness.json");
    let loaded = study::load(&path).unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-annulus-{}", std::process::id()));
    let s = runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    assert_eq!(s.status, "completed");
    let bif: Vec<_> = s.events.iter().filter(|e| e.kind == "bifurcation").collect();
    assert_eq!(bif.len(), 1, "{:?}", s.events);
    let t_c = bif[0].parameter;
    println!("annulus: t_c = {t_c:.6} (reference {t_ref:.6}, n = {n_ref}), rel {:.1e}", (t_c - t_ref).abs() / t_ref);
    assert!((t_c - t_ref).abs() < 0.01 * t_ref, "t_c {t_c} vs {t_ref}");
    // Wavenumber of the shell's mode from the out-of-plane displacement of the inner control
    // ring (the free inner edge moves most; the springs hold the outer edge near w = 0).
    let mode: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(bif[0].mode.as_ref().unwrap())).unwrap()).unwrap();
    let [nu_cp, nv_cp] =
        [mode["control_net"][0].as_u64().unwrap() as usize, mode["control_net"][1].as_u64().unwrap() as usize];
    let w: Vec<f64> = (0..nv_cp).map(|j| mode["displacements"][nu_cp * j][2].as_f64().unwrap()).collect();
    let mean = w.iter().sum::<f64>() / w.len() as f64;
    let spread = w.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max);
    let n_shell = if spread < 1e-3 * mean.abs() {
        0
    } else {
        w.windows(2).filter(|x| (x[0] - mean) * (x[1] - mean) < 0.0).count() / 2
    };
    assert_eq!(n_shell, n_ref, "ring displacements {w:?}");
}
