//! What the patch model offers to post-processing (`model::fields`), against closed forms: the
//! area average of the curvatures of an exact cylinder, and the picture grid's parameter lines.

use stimshell::model::ShellModel;

#[path = "common/shipped.rs"]
mod shipped;

fn scordelis(n: usize) -> ShellModel {
    ShellModel::new(&shipped::shipped_on("scordelis_lo.json", [n, n]), 1.0, None).unwrap()
}

#[test]
fn the_area_average_of_a_cylinders_curvatures_is_exact() {
    // Scordelis–Lo: R = 25, an exact NURBS cylinder: |H| = 1/(2R), K = 0 everywhere, so their
    // averages are exact up to round-off (measured: H off by 2.1e-17, K = 0 exactly).
    let m = scordelis(4);
    let [h, k] = m.area_average(&vec![0.0; m.full_len()], |f| [f.mean_curvature(), f.gaussian_curvature()]).unwrap();
    assert!((h.abs() - 1.0 / 50.0).abs() < 2e-16, "H = {h}");
    assert!(k.abs() < 1e-18, "K = {k}");
}

#[test]
fn the_picture_grid_has_element_boundaries_as_lines() {
    let m = scordelis(4);
    for line in m.parameter_lines(2) {
        // Four equal elements of the unit parameter interval, two intervals each.
        assert_eq!(line.len(), 9);
        for (k, t) in line.iter().enumerate() {
            assert!((t - k as f64 / 8.0).abs() < 1e-15, "line {k} at {t}");
        }
    }
    assert_eq!(m.control_net(), [7, 7]);
    assert_eq!(m.full_len(), 3 * 49);
}
