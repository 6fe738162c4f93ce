//! Self-test of the independent annulus reference (tests/common/annulus_reference.rs).

#[path = "common/annulus_reference.rs"]
mod annulus_reference;

use annulus_reference::*;
use nalgebra::DVector;
use std::f64::consts::PI;

fn rel(x: f64, y: f64) -> f64 {
    (x - y).abs() / y.abs().max(1e-300)
}

/// Case 1 of the brief: a/b = 0.3, K b² = 0.01, ν = 0.3, E = 1, b = 1.
const A1: f64 = 0.3;
const K1: f64 = 0.01;
const NU1: f64 = 0.3;

#[test]
fn gauss_legendre_integrates_polynomials_and_rationals() {
    let (x, w) = gauss_legendre(40);
    let s: f64 = w.iter().sum();
    assert!((s - 2.0).abs() < 1e-14);
    let i8: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(8)).sum();
    assert!((i8 - 2.0 / 9.0).abs() < 1e-14);
    // ∫_{-1}^{1} dx/(2+x) = ln 3
    let ir: f64 = x.iter().zip(&w).map(|(x, w)| w / (2.0 + x)).sum();
    assert!((ir - 3f64.ln()).abs() < 1e-14);
}

#[test]
fn basis_derivatives_consistent() {
    // FD check of dφ/dξ and d²φ/dξ² for the doubly integrated Legendre basis.
    let deg = 20;
    for &xi in &[-0.93, -0.4, 0.1, 0.77] {
        let h = 1e-5;
        let f0 = basis_xi(xi, deg);
        let fp = basis_xi(xi + h, deg);
        let fm = basis_xi(xi - h, deg);
        for k in 0..=deg {
            let d1 = (fp[k][0] - fm[k][0]) / (2.0 * h);
            let d2 = (fp[k][1] - fm[k][1]) / (2.0 * h);
            let tol = 1e-6 * (1.0 + f0[k][1].abs() + f0[k][2].abs());
            assert!((d1 - f0[k][1]).abs() < tol, "k={k} d1 {d1} vs {}", f0[k][1]);
            assert!((d2 - f0[k][2]).abs() < tol, "k={k} d2 {d2} vs {}", f0[k][2]);
        }
    }
}

/// The THEORY prestress: equilibrium (rσ_rr)' = σ_θθ, free edges σ_rr(a) = σ_rr(b) = 0, and
/// compatibility with the natural hoop strain ε̄_θθ = sin(√K r)/(√K r) − 1 ≈ −K r²/6 (ε̄_rr = 0):
/// d(r e_θθ)/dr − e_rr = K r²/2 for the elastic strains e = C⁻¹σ (any ν).
#[test]
fn prestress_is_equilibrated_free_and_compatible() {
    let (a, b, k, e) = (0.3, 1.0, 0.01, 2.0);
    assert!(prestress(a, a, b, k, e).0.abs() < 1e-16);
    assert!(prestress(b, a, b, k, e).0.abs() < 1e-16);
    for &nu in &[0.0, 0.3, 0.5] {
        for i in 1..20 {
            let r = a + (b - a) * i as f64 / 20.0;
            let h = 1e-5;
            let f = |r: f64| r * prestress(r, a, b, k, e).0;
            let deq = (f(r + h) - f(r - h)) / (2.0 * h);
            let (srr, stt) = prestress(r, a, b, k, e);
            assert!((deq - stt).abs() < 1e-9 * e * k, "equilibrium at r={r}");
            let ett = |r: f64| {
                let (srr, stt) = prestress(r, a, b, k, e);
                (stt - nu * srr) / e
            };
            let err = (srr - nu * stt) / e;
            let dre = ((r + h) * ett(r + h) - (r - h) * ett(r - h)) / (2.0 * h);
            assert!((dre - err - k * r * r / 2.0).abs() < 1e-9 * k, "compatibility at r={r}");
        }
    }
}

/// Independent check of the polar, θ-integrated plate bending and prestress forms: evaluate the
/// Cartesian integrands D-free `(Δw)² − 2(1−ν)(w,xx w,yy − w,xy²)` and `σ^αβ w,α w,β` by central
/// finite differences in x, y of w(x, y) = W(r) cos nθ, integrate over θ (trapezoid, exact for
/// these trigonometric polynomials), and compare with the code's 1-D forms.
#[test]
fn polar_forms_match_cartesian_finite_differences() {
    // Test functions W(r) with analytic derivatives.
    type F = fn(f64) -> [f64; 3];
    let funcs: [F; 3] = [
        |r| [(0.8 * r).exp(), 0.8 * (0.8 * r).exp(), 0.64 * (0.8 * r).exp()],
        |r| [0.3 + 0.7 * r - 0.2 * r * r + 0.5 * r.powi(3), 0.7 - 0.4 * r + 1.5 * r * r, -0.4 + 3.0 * r],
        |r| [(2.1 * r).sin(), 2.1 * (2.1 * r).cos(), -4.41 * (2.1 * r).sin()],
    ];
    let (a, b, k, e) = (0.3, 1.0, 0.01, 1.0);
    let mut worst: f64 = 0.0;
    for n in 0..=5usize {
        for &nu in &[0.0, 0.3, 0.5] {
            for (fi, wf) in funcs.iter().enumerate() {
                for &r0 in &[0.35, 0.6, 0.95] {
                    let w = |x: f64, y: f64| {
                        let r = (x * x + y * y).sqrt();
                        let th = y.atan2(x);
                        wf(r)[0] * (n as f64 * th).cos()
                    };
                    let m = 64;
                    let h = 2e-4;
                    let mut bend = 0.0;
                    let mut pre = 0.0;
                    for j in 0..m {
                        let th = 2.0 * PI * j as f64 / m as f64;
                        let (x, y) = (r0 * th.cos(), r0 * th.sin());
                        let w0 = w(x, y);
                        let wxx = (w(x + h, y) - 2.0 * w0 + w(x - h, y)) / (h * h);
                        let wyy = (w(x, y + h) - 2.0 * w0 + w(x, y - h)) / (h * h);
                        let wxy =
                            (w(x + h, y + h) - w(x + h, y - h) - w(x - h, y + h) + w(x - h, y - h)) / (4.0 * h * h);
                        let wx = (w(x + h, y) - w(x - h, y)) / (2.0 * h);
                        let wy = (w(x, y + h) - w(x, y - h)) / (2.0 * h);
                        let lap = wxx + wyy;
                        bend += (lap * lap - 2.0 * (1.0 - nu) * (wxx * wyy - wxy * wxy)) * (2.0 * PI / m as f64);
                        let (srr, stt) = prestress(r0, a, b, k, e);
                        let (c, s) = (th.cos(), th.sin());
                        let sxx = srr * c * c + stt * s * s;
                        let syy = srr * s * s + stt * c * c;
                        let sxy = (srr - stt) * s * c;
                        pre += (sxx * wx * wx + 2.0 * sxy * wx * wy + syy * wy * wy) * (2.0 * PI / m as f64);
                    }
                    let wv = wf(r0);
                    let bend_code = bending_bilinear(n, nu, r0, wv, wv);
                    let pre_code = prestress_bilinear(n, r0, prestress(r0, a, b, k, e), wv, wv);
                    let sb = bend_code.abs().max(1.0);
                    let sp = pre_code.abs().max(1e-3 * k);
                    let eb = (bend - bend_code).abs() / sb;
                    let ep = (pre - pre_code).abs() / sp;
                    worst = worst.max(eb).max(ep);
                    assert!(eb < 1e-5, "bending n={n} nu={nu} f={fi} r={r0}: FD {bend} vs code {bend_code}");
                    assert!(ep < 1e-5, "prestress n={n} nu={nu} f={fi} r={r0}: FD {pre} vs code {pre_code}");
                }
            }
        }
    }
    println!("polar vs Cartesian FD: worst relative mismatch {worst:.2e}");
}

/// The dropped functions really are rigid modes: A and S annihilate W = const (n = 0) and the
/// tilt W = r (n = 1), so removing them does not change the Rayleigh quotient.
#[test]
fn rigid_modes_are_null_in_both_forms() {
    let (a, b, k, e, nu, deg) = (0.3, 1.0, 0.01, 1.0, 0.3, 16);
    let h = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    for (n, z) in [(0usize, [1.0, 0.0]), (1usize, [mid, h])] {
        let (am, sm) = assemble(a, b, k, e, nu, n, deg);
        let mut zv = DVector::<f64>::zeros(deg + 1);
        zv[0] = z[0];
        zv[1] = z[1];
        let az = &am * &zv;
        let sz = &sm * &zv;
        let na = am.norm();
        let ns = sm.norm();
        assert!(az.norm() < 1e-12 * na, "n={n}: |A z| = {}", az.norm());
        assert!(sz.norm() < 1e-12 * ns, "n={n}: |S z| = {}", sz.norm());
    }
}

#[test]
fn convergence_in_degree() {
    let (b, e) = (1.0, 1.0);
    for n in [2usize, 3] {
        let t24 = critical_thickness_with_degree(A1 * b, b, K1 / (b * b), e, NU1, n, 24).unwrap();
        let t32 = critical_thickness_with_degree(A1 * b, b, K1 / (b * b), e, NU1, n, 32).unwrap();
        println!("n={n}: P=24 {t24:.15e}  P=32 {t32:.15e}  rel {:.2e}", rel(t24, t32));
        assert!(rel(t24, t32) < 1e-9, "n={n}: {t24} vs {t32}");
        // Ritz bound: converges from below (up to round-off)
        assert!(t24 <= t32 * (1.0 + 1e-12));
    }
    // All n = 0..6 in both cases of the report, looser degree pairs.
    for &(ar, nu) in &[(0.3, 0.3), (0.1, 0.5)] {
        for n in 0..=6usize {
            let p = critical_thickness_with_degree(ar, 1.0, 0.01, 1.0, nu, n, 24);
            let q = critical_thickness_with_degree(ar, 1.0, 0.01, 1.0, nu, n, 40);
            match (p, q) {
                (Some(p), Some(q)) => assert!(rel(p, q) < 1e-9, "a/b={ar} n={n}: {p} vs {q}"),
                (None, None) => {}
                _ => panic!("a/b={ar} n={n}: buckling flag changes with degree: {p:?} {q:?}"),
            }
        }
    }
}

#[test]
fn scaling_laws() {
    for n in 0..=4usize {
        let t0 = critical_thickness(A1, 1.0, K1, 1.0, NU1, n).unwrap();
        // t_c ∝ √K
        let tk = critical_thickness(A1, 1.0, 2.0 * K1, 1.0, NU1, n).unwrap();
        assert!(rel(tk / t0, 2f64.sqrt()) < 1e-10, "n={n} K: {}", tk / t0);
        // independent of E
        let te = critical_thickness(A1, 1.0, K1, 7.3e10, NU1, n).unwrap();
        assert!(rel(te, t0) < 1e-10, "n={n} E: {te} vs {t0}");
        // a, b scaled by s at fixed K: t_c scales as s² (t_c = c √K b²)
        let s = 3.7;
        let ts = critical_thickness(A1 * s, s, K1, 1.0, NU1, n).unwrap();
        assert!(rel(ts / t0, s * s) < 1e-10, "n={n} size: {}", ts / t0);
        // and with K b² held fixed, t_c ∝ b
        let tb = critical_thickness(A1 * s, s, K1 / (s * s), 1.0, NU1, n).unwrap();
        assert!(rel(tb / t0, s) < 1e-10, "n={n} size@Kb2: {}", tb / t0);
    }
}

/// At t = t_c the critical mode has zero second variation; slightly above t_c it is positive
/// and slightly below negative (evaluated with an independent point-wise quadrature of the 1-D
/// forms on the mode returned by the solver).
#[test]
fn second_variation_changes_sign_at_tc() {
    let (a, b, k, e, nu) = (A1, 1.0, K1, 1.0, NU1);
    for n in [0usize, 2, 3] {
        let sol = solve(a, b, k, e, nu, n, DEFAULT_DEGREE);
        let tc = sol.mu_max.sqrt();
        // returns (bending part, prestress part) of the second variation at thickness t
        let q = |t: f64| {
            // trapezoid with many points, independent of the Gauss rule used in assembly
            let m = 20000;
            let d = e * t.powi(3) / (12.0 * (1.0 - nu * nu));
            let (mut sb, mut sp) = (0.0, 0.0);
            for i in 0..=m {
                let r = a + (b - a) * i as f64 / m as f64;
                let wt = if i == 0 || i == m { 0.5 } else { 1.0 } * (b - a) / m as f64;
                let w = eval_mode(a, b, &sol.coeffs, r);
                let sig = prestress(r, a, b, k, e);
                sb += wt * r * d * bending_bilinear(n, nu, r, w, w);
                sp += wt * r * t * prestress_bilinear(n, r, sig, w, w);
            }
            (sb, sp)
        };
        let (qb, qp) = q(tc);
        assert!(qb > 0.0 && qp < 0.0);
        assert!((qb + qp).abs() < 1e-7 * qb, "n={n}: bending {qb}, prestress {qp}");
        let qs = |t: f64| {
            let (x, y) = q(t);
            x + y
        };
        assert!(qs(1.01 * tc) > 0.0 && qs(0.99 * tc) < 0.0, "n={n}");
    }
}

#[test]
fn report_values() {
    for &(ar, nu) in &[(0.3, 0.3), (0.1, 0.5)] {
        println!("a/b = {ar}, K b^2 = 0.01, nu = {nu}, b = 1, E = 1:");
        for n in 0..=6usize {
            let t = critical_thickness(ar, 1.0, 0.01, 1.0, nu, n);
            match t {
                Some(t) => println!("  n={n}: t_c = {t:.12e}   c = t_c/(sqrt(K) b^2) = {:.12}", t / 0.1),
                None => println!("  n={n}: no buckling"),
            }
        }
        let (ng, tg) = governing_mode(ar, 1.0, 0.01, 1.0, nu, 12);
        println!("  governing (n<=12): n = {ng}, t_c = {tg:.12e}");
    }
}

/// Cross-check with a completely different discretization: C¹ piecewise-cubic Hermite finite
/// elements in r (uniform mesh, 6-point Gauss per element; its eigenvalue error is O(h⁴) and its
/// round-off grows like h⁻⁴, so ~100 elements is the sweet spot), rigid modes removed by W(a) = 0
/// instead of by dropping global polynomials. Uses only the (finite-difference-verified) 1-D
/// forms and the prestress, not the Ritz basis, quadrature or solver.
fn hermite_fem_tc(a: f64, b: f64, k: f64, e: f64, nu: f64, n: usize, ne: usize) -> Option<f64> {
    use nalgebra::DMatrix;
    let ndof = 2 * (ne + 1);
    let mut am = DMatrix::<f64>::zeros(ndof, ndof);
    let mut sm = DMatrix::<f64>::zeros(ndof, ndof);
    let gx = [
        -0.932_469_514_203_152,
        -0.661_209_386_466_264_5,
        -0.238_619_186_083_196_9,
        0.238_619_186_083_196_9,
        0.661_209_386_466_264_5,
        0.932_469_514_203_152,
    ];
    let gw = [
        0.171_324_492_379_170_3,
        0.360_761_573_048_138_6,
        0.467_913_934_572_691,
        0.467_913_934_572_691,
        0.360_761_573_048_138_6,
        0.171_324_492_379_170_3,
    ];
    let dfac = e / (12.0 * (1.0 - nu * nu));
    let l = (b - a) / ne as f64;
    for el in 0..ne {
        let r0 = a + l * el as f64;
        for q in 0..6 {
            let s = 0.5 * (gx[q] + 1.0);
            let wq = 0.5 * gw[q] * l;
            let r = r0 + s * l;
            let sh = [
                [1.0 - 3.0 * s * s + 2.0 * s.powi(3), (-6.0 * s + 6.0 * s * s) / l, (-6.0 + 12.0 * s) / (l * l)],
                [l * (s - 2.0 * s * s + s.powi(3)), 1.0 - 4.0 * s + 3.0 * s * s, (-4.0 + 6.0 * s) / l],
                [3.0 * s * s - 2.0 * s.powi(3), (6.0 * s - 6.0 * s * s) / l, (6.0 - 12.0 * s) / (l * l)],
                [l * (-s * s + s.powi(3)), -2.0 * s + 3.0 * s * s, (-2.0 + 6.0 * s) / l],
            ];
            let sig = prestress(r, a, b, k, e);
            for i in 0..4 {
                for j in 0..4 {
                    let (gi, gj) = (2 * el + i, 2 * el + j);
                    am[(gi, gj)] += wq * r * dfac * bending_bilinear(n, nu, r, sh[i], sh[j]);
                    sm[(gi, gj)] += wq * r * prestress_bilinear(n, r, sig, sh[i], sh[j]);
                }
            }
        }
    }
    // constrain W(a) = 0 for n = 0, 1 (complement of the rigid mode)
    let keep: Vec<usize> = (0..ndof).filter(|&i| !(n <= 1 && i == 0)).collect();
    let m = keep.len();
    let ar = DMatrix::from_fn(m, m, |i, j| am[(keep[i], keep[j])]);
    let nsr = DMatrix::from_fn(m, m, |i, j| -sm[(keep[i], keep[j])]);
    let d: Vec<f64> = (0..m).map(|i| 1.0 / ar[(i, i)].sqrt()).collect();
    let ar = DMatrix::from_fn(m, m, |i, j| d[i] * d[j] * ar[(i, j)]);
    let nsr = DMatrix::from_fn(m, m, |i, j| d[i] * d[j] * nsr[(i, j)]);
    let l = ar.cholesky().expect("FEM bending matrix not SPD").l();
    let x = l.solve_lower_triangular(&nsr).unwrap();
    let c = l.solve_lower_triangular(&x.transpose()).unwrap();
    let c = 0.5 * (&c + c.transpose());
    let mu = nalgebra::SymmetricEigen::new(c).eigenvalues.max();
    if mu > 1e-13 * k * b.powi(4) {
        Some(mu.sqrt())
    } else {
        None
    }
}

#[test]
fn ritz_matches_independent_hermite_fem() {
    for &(ar, nu) in &[(0.3, 0.3), (0.1, 0.5)] {
        for n in 0..=6usize {
            let ritz = critical_thickness(ar, 1.0, 0.01, 1.0, nu, n).unwrap();
            let f1 = hermite_fem_tc(ar, 1.0, 0.01, 1.0, nu, n, 40).unwrap();
            let f2 = hermite_fem_tc(ar, 1.0, 0.01, 1.0, nu, n, 80).unwrap();
            // O(h⁴) Richardson extrapolation
            let fr = f2 + (f2 - f1) / 15.0;
            println!(
                "a/b={ar} n={n}: Ritz {ritz:.12e}  FEM40 ({:.1e})  FEM80 ({:.1e})  Richardson ({:.1e})",
                f1 / ritz - 1.0,
                f2 / ritz - 1.0,
                fr / ritz - 1.0
            );
            assert!(rel(f2, ritz) < 3e-7, "a/b={ar} n={n}: Ritz {ritz} vs FEM80 {f2}");
            assert!(rel(fr, ritz) < 1e-8, "a/b={ar} n={n}: Ritz {ritz} vs FEM Richardson {fr}");
            // FEM is also a conforming Ritz method: a lower bound (asserted on the coarse mesh,
            // the fine one is near its round-off floor)
            assert!(f1 <= ritz * (1.0 + 1e-10), "a/b={ar} n={n}: FEM40 {f1}");
        }
    }
}
