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

/// The reflections of a reference surface (`model::reflection`) against its known symmetries:
/// the cylindrical panel of Scordelis–Lo is symmetric about both mid-planes (u and v flips and
/// both together, no swap: its sides differ); the polar disc only under θ → −θ (the v flip, the
/// reflection y → −y); the square quarter plate geometrically under all four flips. Each map is
/// an orthogonal involution, a reflection (det −1) for one flip and a half-turn for two.
#[test]
fn reflections_are_the_surfaces_symmetries() {
    use stimshell::model::reflection::Flip;
    let flips = |m: &ShellModel| m.reflections().iter().map(|r| r.flip).collect::<Vec<_>>();
    let check = |m: &ShellModel| {
        for r in m.reflections() {
            let s = r.linear;
            assert!((s * s - nalgebra::Matrix3::identity()).norm() < 1e-12, "{:?}: S² = I", r.flip);
            let det = if r.flip == Flip::UV { 1.0 } else { -1.0 };
            assert!((s.determinant() - det).abs() < 1e-12, "{:?}: det {}", r.flip, s.determinant());
        }
    };
    let panel = scordelis(4);
    assert_eq!(flips(&panel), vec![Flip::U, Flip::V, Flip::UV]);
    check(&panel);
    let disc = ShellModel::new(&shipped::shipped_on("clamped_disc_compression.json", [4, 8]), 1.0, None).unwrap();
    assert_eq!(flips(&disc), vec![Flip::V]);
    let s = disc.reflections()[0].linear;
    assert!((s - nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, 1.0))).norm() < 1e-12, "{s}");
    let quarter = ShellModel::new(&shipped::shipped_on("plate_natural_curvature.json", [4, 4]), 1.0, None).unwrap();
    assert_eq!(flips(&quarter), vec![Flip::U, Flip::V, Flip::UV, Flip::Swap]);
    check(&quarter);
}
