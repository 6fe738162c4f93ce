//! Names of free rigid motions: "translation along x", "rotation about z through (0.25, 0.25,
//! 0)". The free space (orthonormal combinations of the six motions of [`super::rigid`]) is
//! split into pure translations (combinations without rotation) and rotations; each part gets
//! a basis that uses the Cartesian axes wherever they lie in it, and each rotation axis the
//! point of it nearest the origin (from the translation that accompanies the rotation, made
//! perpendicular to the axis and to the free translations).

use crate::shell::V3;
use nalgebra::Vector6;

/// One name per free motion (as many as `free`); `centre` and `size` are those of the motion
/// columns (`ω × (X − centre)/size`).
pub fn describe(free: &[Vector6<f64>], centre: V3, size: f64) -> Vec<String> {
    if free.is_empty() {
        return Vec::new();
    }
    let (t, r) = super::rigid::parts(free);
    let rtr = r.transpose() * &r;
    let eig = nalgebra::SymmetricEigen::new(rtr);
    let k = free.len();
    let pure: Vec<usize> = (0..k).filter(|&i| eig.eigenvalues[i] <= 1e-12).collect();
    let translations: Vec<V3> =
        pure.iter().map(|&i| V3::from_iterator((&t * eig.eigenvectors.column(i)).iter().copied())).collect();
    let rotations: Vec<V3> = (0..k)
        .filter(|i| !pure.contains(i))
        .map(|i| V3::from_iterator((&r * eig.eigenvectors.column(i)).iter().copied()))
        .collect();
    let tdirs = axis_basis(&translations);
    let mut names: Vec<String> = tdirs.iter().map(|d| format!("translation along {}", axis_name(d))).collect();
    let pinv = r.clone().pseudo_inverse(1e-9).expect("a positive tolerance");
    for w in axis_basis(&rotations) {
        let mut shift: V3 = &t * (&pinv * w);
        for d in tdirs.iter().chain(std::iter::once(&w)) {
            shift -= d * d.dot(&shift);
        }
        // A point of the axis: the one nearest the origin, so that axes through the origin read (0, 0, 0).
        let on_axis = centre + w.cross(&shift) * size;
        let p = on_axis - w * w.dot(&on_axis);
        names.push(format!("rotation about {} through {}", axis_name(&w), point(&p, size)));
    }
    names
}

/// An orthonormal basis of the span of `vectors` that takes the Cartesian axes lying in it
/// first (x, y, z order).
fn axis_basis(vectors: &[V3]) -> Vec<V3> {
    let span = orthonormal(vectors.to_vec());
    let mut basis: Vec<V3> = Vec::new();
    for k in 0..3 {
        let e = V3::ith(k, 1.0);
        let inside: f64 = span.iter().map(|s| s.dot(&e).powi(2)).sum();
        if inside > 1.0 - 1e-9 {
            basis.push(e);
        }
    }
    let mut rest = basis.clone();
    rest.extend(span);
    let all = orthonormal(rest);
    all.into_iter().take(vectors.len().min(3)).collect()
}

/// Gram–Schmidt, dropping dependent vectors.
fn orthonormal(vectors: Vec<V3>) -> Vec<V3> {
    let mut out: Vec<V3> = Vec::new();
    for mut v in vectors {
        for b in &out {
            v -= b * b.dot(&v);
        }
        if v.norm() > 1e-6 {
            out.push(v.normalize());
        }
    }
    out
}

/// "x", "y", "z" for a (signed) Cartesian axis, else the vector.
fn axis_name(d: &V3) -> String {
    for (k, name) in ["x", "y", "z"].iter().enumerate() {
        if d[k].abs() > 1.0 - 1e-9 {
            return name.to_string();
        }
    }
    format!("({}, {}, {})", number(d[0], 1.0), number(d[1], 1.0), number(d[2], 1.0))
}

/// "(x, y, z)" with 4 decimals, zero below 10⁻⁹ of `scale`.
fn point(p: &V3, scale: f64) -> String {
    format!("({}, {}, {})", number(p[0], scale), number(p[1], scale), number(p[2], scale))
}

fn number(x: f64, scale: f64) -> String {
    if x.abs() <= 1e-9 * scale {
        return "0".into();
    }
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}
