//! C¹ poles of the displacement field (`geometry::pole`): at a cap's pole, a disc's centre and
//! both poles of a closed sphere and capsule, every field of the space is single-valued and
//! differentiable at the pole. Reference: a C¹ field has one gradient there, so its
//! derivative across the pole along each direction v is one linear map G of the reference
//! tangent, `∂_u u(pole, v) = G ∂_u X(pole, v)` for all v; G is fitted by least squares over
//! 97 directions and the misfit measured. A field that is only continuous there (the pole's
//! row tied, the next row free) misfits by O(1). The closed direction's periodic cubic field
//! carries the circle's tangent (in the azimuth, `geometry::arc_length`) to O(h⁴): the misfit
//! falls by 16 per halving of h (measured 3.5e-5, 2.2e-6, 1.3e-7 on 16, 32, 64 elements; on the
//! NURBS parameter, whose speed is only C¹ at the arcs' joints, it was O(h²): 1.3e-4 on 64).

use nalgebra::{DMatrix, Matrix3x2};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::f64::consts::TAU;
use stimshell::geometry::mesh::{Edge, Mesh};
use stimshell::geometry::{self, Patch};
use stimshell::shell::V3;

/// Relative misfit of the best G, and the spread of the field's value over the pole (m, for
/// values of order one).
fn misfit(mesh: &Mesh, end: f64, u: &[f64]) -> (f64, f64) {
    let pole = mesh.pole_at(if end == 0.0 { Edge::U0 } else { Edge::U1 }).expect("a C¹ pole");
    let axes = pole.axes.map(|a| a.normalize());
    let (mut rows, mut values) = (Vec::new(), Vec::new());
    for k in 0..97 {
        // Spread over the elements' local positions (a uniform grid may sit on the fit's zeros).
        let uv = [end, (0.37 + k as f64 * 0.618_033_988_749_895).fract()];
        let (functions, basis) = mesh.basis_in(mesh.cell_of(uv), uv);
        let field = |w: &[f64]| {
            functions
                .iter()
                .zip(w)
                .fold(V3::zeros(), |acc, (f, n)| acc + V3::from_column_slice(&u[3 * f..3 * f + 3]) * *n)
        };
        let t = mesh.reference_frame(uv).a[0];
        rows.push(([t.dot(&axes[0]), t.dot(&axes[1])], field(&basis.d[0])));
        values.push(field(&basis.n));
    }
    // Least squares: ∂_u u = G₂ (t·e₁, t·e₂), G₂ 3×2.
    let a = DMatrix::from_fn(rows.len(), 2, |i, j| rows[i].0[j]);
    let b = DMatrix::from_fn(rows.len(), 3, |i, j| rows[i].1[j]);
    let g = (a.transpose() * &a).cholesky().unwrap().solve(&(a.transpose() * &b));
    let g = Matrix3x2::from_fn(|i, j| g[(j, i)]);
    let scale = rows.iter().map(|(_, d)| d.norm()).fold(0.0, f64::max);
    let err = rows.iter().map(|(t, d)| (g * nalgebra::Vector2::new(t[0], t[1]) - d).norm()).fold(0.0, f64::max);
    let spread = values.iter().map(|v| (v - values[0]).norm()).fold(0.0, f64::max);
    (err / scale, spread)
}

fn random_field(mesh: &Mesh, seed: u64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..3 * mesh.n_functions()).map(|_| rng.random_range(-1.0..1.0)).collect()
}

fn cases() -> Vec<(&'static str, Patch, Vec<f64>)> {
    vec![
        ("spherical cap 60°", geometry::spherical_cap(1.3, 60f64.to_radians()).unwrap(), vec![0.0]),
        ("disc", geometry::annulus(0.0, 0.8, TAU, false).unwrap(), vec![0.0]),
        ("closed sphere", geometry::spherical_cap(1.0, 180f64.to_radians()).unwrap(), vec![0.0, 1.0]),
        ("capsule", geometry::capsule(1.0, 2.0).unwrap(), vec![0.0, 1.0]),
    ]
}

#[test]
fn every_field_is_c1_at_the_poles() {
    for (name, patch, ends) in cases() {
        let mut previous = f64::NAN;
        for nv in [16, 32, 64] {
            let mesh = Mesh::new(patch.clone(), 3, [6, nv], None).unwrap();
            assert_eq!(mesh.poles.len(), ends.len(), "{name}: poles");
            let [nu, _] = mesh.shape();
            assert_eq!(mesh.n_functions(), (nu - 2 * ends.len()) * nv + 3 * ends.len(), "{name}: functions");
            for &end in &ends {
                let (err, spread) = (0..3)
                    .map(|s| misfit(&mesh, end, &random_field(&mesh, s)))
                    .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
                eprintln!("{name} nv = {nv}, pole u = {end}: gradient misfit {err:.2e}, value spread {spread:.1e}");
                assert!(spread < 1e-14, "{name}: the value at the pole is not single-valued: {spread:e}");
                // Measured 1.29e-7 at 64 elements, ratios 15.6 to 16.4 per halving.
                assert!(nv < 64 || err < 2e-7, "{name} nv = {nv}: not C¹ at u = {end}: {err:e}");
                if end == 0.0 {
                    assert!(!(previous / err < 14.0), "{name} nv = {nv}: misfit {previous:e} → {err:e}");
                    previous = err;
                }
            }
        }
    }
}
