//! The shell of revolution (`model::axisymmetric`) against independent references: finite
//! differences of its energy and residual, the second variation of the full 3-D surface by
//! explicit θ quadrature of the kernel (Cartesian derivatives, not the Fourier table), the
//! closed-form expansion of a pressurized sphere, and the classical buckling pressure of a
//! complete sphere.

#[path = "common/annulus_reference.rs"]
mod annulus_reference;
#[path = "common/shipped.rs"]
mod shipped;

use std::collections::BTreeMap;
use std::f64::consts::PI;

use rand::{rngs::StdRng, Rng, SeedableRng};
use stimshell::geometry::curve::{PlaneCurve, RationalValues};
use stimshell::linalg::LdltSolver;
use stimshell::model::axisymmetric::ends::End;
use stimshell::model::axisymmetric::fourier::Family;
use stimshell::model::axisymmetric::problem::{Binding, RevolutionProblem};
use stimshell::model::axisymmetric::{Discrete, RevolutionModel};
use stimshell::path::continuation::{self, Kind, Point, Settings, Start};
use stimshell::path::problem::{norm, Problem};
use stimshell::shell::material::SectionModel;
use stimshell::shell::stimulus::{Density, Direction, Stimulus};
use stimshell::shell::{self, Energy, Forms, Natural, Order, Section, SurfaceFrame, V3};
use stimshell::study::expr::Field;
use stimshell::study::FieldSpec;

/// A homogeneous section (E = 1 Pa).
fn section(poisson: f64, thickness: f64) -> SectionModel {
    SectionModel::stacked(poisson, &[(thickness, 1.0, [0.0; 2])])
}

fn steel() -> SectionModel {
    section(0.3, 0.05)
}

/// Meridian of a sphere of radius r from polar angle 0 (the pole on +z) to `polar`, points
/// (r sin φ, r cos φ): the outward normal.
fn sphere_meridian(radius: f64, polar: f64) -> PlaneCurve {
    PlaneCurve::unit_arc(0.0, polar).affine(|q| [radius * q[1], radius * q[0]])
}

fn clamped_cap(per_span: usize) -> RevolutionModel {
    RevolutionModel::new(&sphere_meridian(1.0, PI / 3.0), 3, per_span, &steel(), [End::Pole, End::Clamped]).unwrap()
}

fn closed_sphere(radius: f64, per_span: usize, material: &SectionModel) -> RevolutionModel {
    RevolutionModel::new(&sphere_meridian(radius, PI), 3, per_span, material, [End::Pole, End::Pole]).unwrap()
}

fn potential(m: &RevolutionModel, d: &Discrete, q: &[f64]) -> f64 {
    let a = m.assemble(d, &d.expand(q), Order::Energy).unwrap();
    a.strain.total() - a.work
}

fn random(n: usize, seed: u64, amplitude: f64) -> Vec<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(-amplitude..amplitude)).collect()
}

/// Largest |a − b| over max |b|.
fn relative(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// Energy → residual → tangent by central differences at random states, on a clamped cap and
/// on a closed sphere (poles at both ends). Step h = 1e-6 on states of size 0.02: truncation
/// and round-off both near 1e-10 relative (measured 1.6e-10 and 4.8e-11 for the residual).
#[test]
fn residual_and_tangent_are_the_derivatives_of_the_energy() {
    for (name, m) in [("cap", clamped_cap(3)), ("sphere", closed_sphere(1.0, 3, &steel()))] {
        let d = m.discrete(Family::Axisymmetric).unwrap();
        let q = random(d.n_equations, 7, 0.02);
        let (err_r, err_k) = derivative_errors(&m, &d, &q);
        eprintln!("{name}: residual {err_r:.2e}, tangent {err_k:.2e} (relative to the largest entry)");
        assert!(err_r < 1e-9 && err_k < 1e-9, "{name}: residual {err_r:e}, tangent {err_k:e}");
    }
}

/// The follower pressure's residual is the gradient of −p V and its symmetric load stiffness
/// the Jacobian only after exact integration (the difference is a divergence): on a closed
/// sphere under pressure both mismatches are quadrature errors, which fall at least like h⁵
/// (measured rates 5.4 and 5.6 for the residual from 2 to 4 to 8 elements per 90° span).
#[test]
fn pressure_terms_agree_with_the_potential_to_quadrature_order() {
    let mut errors = Vec::new();
    for per in [2, 4, 8] {
        let mut m = closed_sphere(1.0, per, &steel());
        m.pressure = -0.02;
        let d = m.discrete(Family::Axisymmetric).unwrap();
        let q = smooth_state(&m, &d);
        let e = derivative_errors(&m, &d, &q);
        eprintln!("{per} elements per span: residual {:.2e}, tangent {:.2e}", e.0, e.1);
        errors.push(e);
    }
    for w in errors.windows(2) {
        let rates = ((w[0].0 / w[1].0).log2(), (w[0].1 / w[1].1).log2());
        eprintln!("rates: residual {:.2}, tangent {:.2}", rates.0, rates.1);
        assert!(rates.0 > 5.0 && rates.1 > 2.5, "rates {rates:?}");
    }
}

/// The same smooth field at every refinement: each free coefficient from the field at its
/// control point (the end conditions fix the others).
fn smooth_state(m: &RevolutionModel, d: &Discrete) -> Vec<f64> {
    let field: Vec<f64> = m.curve.pts.iter().flat_map(|p| [0.02 * p[0] * p[1], 0.01 * (3.0 * p[1]).sin()]).collect();
    (0..d.n_equations)
        .map(|k| {
            let mut e = vec![0.0; d.n_equations];
            e[k] = 1.0;
            let own = d.expand(&e).iter().position(|x| *x == 1.0).expect("a free coefficient");
            field[own]
        })
        .collect()
}

/// Relative errors of the residual against central differences of the potential and of the
/// tangent against central differences of the residual.
fn derivative_errors(m: &RevolutionModel, d: &Discrete, q: &[f64]) -> (f64, f64) {
    let a = m.assemble(d, &d.expand(q), Order::Tangent).unwrap();
    let h = 1e-6;
    let shifted = |k: usize, s: f64| {
        let mut x = q.to_vec();
        x[k] += s;
        x
    };
    let fd: Vec<f64> = (0..d.n_equations)
        .map(|k| (potential(m, d, &shifted(k, h)) - potential(m, d, &shifted(k, -h))) / (2.0 * h))
        .collect();
    let err_r = relative(&a.residual, &fd);
    let k = a.operator.unwrap();
    let mut err_k = 0.0f64;
    for j in 0..d.n_equations {
        let (rp, rm) = (
            m.assemble(d, &d.expand(&shifted(j, h)), Order::Residual).unwrap().residual,
            m.assemble(d, &d.expand(&shifted(j, -h)), Order::Residual).unwrap().residual,
        );
        let col: Vec<f64> = rp.iter().zip(&rm).map(|(p, m)| (p - m) / (2.0 * h)).collect();
        let mut e = vec![0.0; d.n_equations];
        e[j] = 1.0;
        let mut kj = vec![0.0; d.n_equations];
        d.pattern.mul_vec(&k, &e, &mut kj);
        err_k = err_k.max(relative(&kj, &col));
    }
    (err_r, err_k)
}

/// A term `amplitude(s) × trig(m θ)` of a Cartesian component of the 3-D perturbation.
struct Term {
    component: usize,
    amplitude: [f64; 3],
    m: f64,
    cosine: bool,
}

impl Term {
    /// d^a/ds^a d^b/dθ^b at θ.
    fn at(&self, a: usize, b: usize, theta: f64) -> f64 {
        let (c, s) = ((self.m * theta).cos(), (self.m * theta).sin());
        let trig = match (self.cosine, b) {
            (true, 0) => c,
            (true, 1) => -self.m * s,
            (true, _) => -self.m * self.m * c,
            (false, 0) => s,
            (false, 1) => self.m * c,
            (false, _) => -self.m * self.m * s,
        };
        self.amplitude[a] * trig
    }
}

/// The perturbation of `family` with meridian amplitudes `v = [v_r, v_θ, v_z]` (each value and
/// two s-derivatives) in Cartesian components: products of cos/sin nθ with cos/sin θ written as
/// waves of (n ± 1)θ.
fn cartesian_terms(family: Family, v: [[f64; 3]; 3]) -> Vec<Term> {
    let comb = |a: f64, b: f64| -> [f64; 3] { std::array::from_fn(|k| a * v[0][k] + b * v[1][k]) };
    match family {
        Family::Twist => vec![
            Term { component: 0, amplitude: v[1].map(|x| -x), m: 1.0, cosine: false },
            Term { component: 1, amplitude: v[1], m: 1.0, cosine: true },
        ],
        _ => {
            let n = family.wave_number() as f64;
            let (minus, plus) = (comb(0.5, -0.5), comb(0.5, 0.5));
            vec![
                Term { component: 0, amplitude: minus, m: n - 1.0, cosine: true },
                Term { component: 0, amplitude: plus, m: n + 1.0, cosine: true },
                Term { component: 1, amplitude: plus, m: n + 1.0, cosine: false },
                Term { component: 1, amplitude: minus.map(|x| -x), m: n - 1.0, cosine: false },
                Term { component: 2, amplitude: v[2], m: n, cosine: true },
            ]
        }
    }
}

/// Strain energy of the 3-D surface `X(s, θ) + ε δx(s, θ)` by the trapezoidal rule in θ
/// (exact for the second variation's trigonometric polynomial) and the model's own Gauss
/// points in s, from the kernel's energy alone.
fn energy_3d(m: &RevolutionModel, state: &[f64], family: Family, mode: &[f64], eps: f64) -> f64 {
    let nf = family.fields().len();
    let n_theta = 4 * family.wave_number() + 16;
    let mut total = 0.0;
    let mut values = RationalValues::default();
    for (e, s, w) in m.quadrature() {
        m.curve.rational(m.basis(), e, s, &mut values);
        let sum = |f: &dyn Fn(usize) -> f64, k: usize| -> f64 {
            values.ders[k].iter().enumerate().map(|(a, n)| n * f(values.first + a)).sum()
        };
        let rz: [[f64; 3]; 2] = std::array::from_fn(|c| std::array::from_fn(|k| sum(&|i| m.curve.pts[i][c], k)));
        let uz: [[f64; 3]; 2] = std::array::from_fn(|c| std::array::from_fn(|k| sum(&|i| state[2 * i + c], k)));
        let field = |f: usize| -> [f64; 3] {
            match family.fields().iter().position(|x| *x as usize == f) {
                Some(j) => std::array::from_fn(|k| sum(&|i| mode[nf * i + j], k)),
                None => [0.0; 3],
            }
        };
        let v = [field(0), field(1), field(2)];
        let terms = cartesian_terms(family, v);
        for j in 0..n_theta {
            let th = 2.0 * PI * j as f64 / n_theta as f64;
            let surface = |r: [f64; 3], z: [f64; 3]| {
                let (c, s) = (th.cos(), th.sin());
                SurfaceFrame {
                    a: [V3::new(r[1] * c, r[1] * s, z[1]), V3::new(-r[0] * s, r[0] * c, 0.0)],
                    da: [
                        V3::new(r[2] * c, r[2] * s, z[2]),
                        V3::new(-r[0] * c, -r[0] * s, 0.0),
                        V3::new(-r[1] * s, r[1] * c, 0.0),
                    ],
                }
            };
            let reference = Forms::new(surface(rz[0], rz[1])).unwrap();
            let cur_rz: [[f64; 3]; 2] = std::array::from_fn(|c| std::array::from_fn(|k| rz[c][k] + uz[c][k]));
            let mut frame = surface(cur_rz[0], cur_rz[1]);
            for t in &terms {
                let c = t.component;
                frame.a[0][c] += eps * t.at(1, 0, th);
                frame.a[1][c] += eps * t.at(0, 1, th);
                frame.da[0][c] += eps * t.at(2, 0, th);
                frame.da[1][c] += eps * t.at(0, 2, th);
                frame.da[2][c] += eps * t.at(1, 1, th);
            }
            let current = Forms::new(frame).unwrap();
            let section = Section::isotropic(&reference, 1.0, 0.3, 0.05);
            let mut energy = Energy::default();
            let weight = w * reference.jacobian * 2.0 * PI / n_theta as f64;
            shell::frame_terms(
                &reference,
                &current,
                &section,
                &Natural::none(),
                weight,
                Order::Energy,
                &mut energy,
                None,
            );
            total += energy.total();
        }
    }
    total
}

/// vᵀK_n v of every family against the second difference of the 3-D energy along the mode, at
/// a random axisymmetric state of a clamped cap: the Fourier reduction is exact, so they agree
/// to the extrapolated second difference's error (ε = 1e-2 and 2e-2 on modes of size 1e-2:
/// measured 3e-12 to 3e-11; at ε = 1e-3 round-off already gives 1e-9). The side classes'
/// operators, from the point Hessians of one kernel pass (`operator`), are the ones checked.
#[test]
fn wave_operators_are_the_second_variation_of_the_full_surface() {
    let m = clamped_cap(4);
    let axi = m.discrete(Family::Axisymmetric).unwrap();
    let state = axi.expand(&random(axi.n_equations, 3, 0.02));
    let hessians = m.point_hessians(&state).unwrap();
    for family in [Family::Axisymmetric, Family::Twist, Family::Wave(1), Family::Wave(2), Family::Wave(5)] {
        let d = m.discrete(family).unwrap();
        let v = random(d.n_equations, 11 + family.wave_number() as u64, 0.01);
        let k = match family {
            Family::Axisymmetric => m.assemble(&d, &state, Order::Tangent).unwrap().operator.unwrap(),
            _ => m.operator(&d, &hessians),
        };
        let mut kv = vec![0.0; d.n_equations];
        d.pattern.mul_vec(&k, &v, &mut kv);
        let quadratic: f64 = v.iter().zip(&kv).map(|(a, b)| a * b).sum();
        let mode = d.expand(&v);
        // Second differences at ε and 2ε, extrapolated (Richardson) to remove the ε² term.
        let e = |s: f64| energy_3d(&m, &state, family, &mode, s);
        let (e0, eps) = (e(0.0), 1e-2);
        let diff = |h: f64| (e(h) - 2.0 * e0 + e(-h)) / (h * h);
        let second = (4.0 * diff(eps) - diff(2.0 * eps)) / 3.0;
        let err = (quadratic - second).abs() / second.abs();
        eprintln!("{}: vᵀKv = {quadratic:.9e}, 3-D second difference {second:.9e}, relative {err:.1e}", family.label());
        assert!(err < 3e-10, "{}: {quadratic:e} vs {second:e}", family.label());
    }
}

/// Negative pivots of a family's operator (pivots at round-off of one operation count as
/// zero, as in the path's factorizations; an exactly singular operator counts as unstable).
fn negative_pivots(d: &Discrete, k: &stimshell::linalg::SymmetricMatrix) -> usize {
    let mut solver = LdltSolver::new(&d.pattern).unwrap();
    solver.set_pivot_tolerance(f64::EPSILON);
    solver.factorize(&d.pattern, k).map_or(1, |i| i.negative)
}

/// Newton on the axisymmetric family from `q` at the model's load; returns the solution.
fn solve(m: &RevolutionModel, d: &Discrete, mut q: Vec<f64>) -> Vec<f64> {
    let mut solver = LdltSolver::new(&d.pattern).unwrap();
    for _ in 0..30 {
        let a = m.assemble(d, &d.expand(&q), Order::Tangent).unwrap();
        let rn = a.residual.iter().map(|x| x * x).sum::<f64>().sqrt();
        let scale = a.magnitude.iter().map(|x| x * x).sum::<f64>().sqrt();
        // Relative to the internal forces; 1e-8 clears the round-off floor of a thin shell's
        // membrane terms (1.5e-9 measured on the capsule).
        if rn <= 1e-8 * scale {
            return q;
        }
        solver.factorize(&d.pattern, a.operator.as_ref().unwrap()).unwrap();
        let mut dx = a.residual;
        solver.solve_in_place(&mut dx);
        q.iter_mut().zip(&dx).for_each(|(x, d)| *x -= d);
    }
    panic!("Newton did not converge");
}

/// Internal pressure p on a closed sphere expands it uniformly by w = pR²(1−ν)/(2Et) ×
/// 1/(1 + t²/(12R²)) (membrane and the Koiter bending measure κ = w/R², linear; w/R = 1e-6
/// here, so the nonlinearity is 1e-6 relative). The scaled sphere is in the space; what remains
/// is the quadrature of the rational integrands: relative error at the equator 1.4e-4, 2.3e-6,
/// below 1e-6 for 2, 4, 8 elements per span — asserted to 3e-5 at 4.
#[test]
fn pressurized_sphere_expands_by_the_closed_form() {
    let (r, t) = (1.0, 0.01);
    let mut m = closed_sphere(r, 4, &section(0.3, t));
    let w_exact = 1e-6 * r;
    m.pressure = w_exact * 2.0 * t / (r * r * (1.0 - 0.3)) * (1.0 + t * t / (12.0 * r * r));
    let d = m.discrete(Family::Axisymmetric).unwrap();
    let q = solve(&m, &d, vec![0.0; d.n_equations]);
    let c = d.expand(&q);
    // The equator: the middle control point of the two 90° spans is there.
    let mid = m.n_functions() / 2;
    let mut values = RationalValues::default();
    let e = m.basis().element_of(0.5);
    m.curve.rational(m.basis(), e, 0.5, &mut values);
    let w: f64 = values.ders[0].iter().enumerate().map(|(a, n)| n * c[2 * (values.first + a)]).sum();
    let err = w / w_exact - 1.0;
    eprintln!("sphere: w = {w:.9e} at the equator, closed form {w_exact:.9e}, relative {err:.1e} (mid function {mid})");
    assert!(err.abs() < 3e-5, "w = {w:e}, expected {w_exact:e}");
}

/// The complete sphere under external pressure buckles at p_c = 2E t²/(R²√(3(1−ν²))) (Zoelly)
/// within 1 % at R/t = 100 (the issue's criterion): the first pressure at which any family
/// n = 0..=24 has a negative pivot, by bisection to 1e-6 with the axisymmetric state solved at
/// each value. Converged: 1.204123e-4, 1.204093e-4, 1.204093e-4 at 12, 24, 48 elements per
/// 90° span, 0.526 % under the classical value (prebuckling contraction, integer harmonic
/// degree, terms of order t/R); the critical n is 16–18 (degenerate on a sphere), not asserted.
#[test]
fn complete_sphere_buckles_at_the_classical_pressure() {
    let per_span = 24;
    let (r, t, nu) = (1.0, 0.01, 0.3);
    let mut m = closed_sphere(r, per_span, &section(nu, t));
    let classical = 2.0 * t * t / (r * r * (3.0 * (1.0 - nu * nu)).sqrt());
    let d0 = m.discrete(Family::Axisymmetric).unwrap();
    let families: Vec<Family> =
        [Family::Axisymmetric, Family::Twist].into_iter().chain((1..=24).map(Family::Wave)).collect();
    let discrete: Vec<Discrete> = families.iter().map(|f| m.discrete(*f).unwrap()).collect();
    let mut q = vec![0.0; d0.n_equations];
    let unstable = |m: &mut RevolutionModel, p: f64, q: &mut Vec<f64>| -> Option<Family> {
        m.pressure = -p;
        *q = solve(m, &d0, q.clone());
        let state = d0.expand(q);
        discrete.iter().find_map(|d| {
            let k = m.assemble(d, &state, Order::Tangent).unwrap().operator.unwrap();
            (negative_pivots(d, &k) > 0).then_some(d.family)
        })
    };
    let (mut lo, mut hi) = (0.9 * classical, 1.1 * classical);
    assert!(unstable(&mut m, lo, &mut q).is_none(), "unstable below 0.9 p_c");
    let first = unstable(&mut m, hi, &mut q).expect("stable at 1.1 p_c");
    let mut q_lo = vec![0.0; d0.n_equations];
    unstable(&mut m, lo, &mut q_lo);
    let mut critical = first;
    while hi - lo > 1e-6 * classical {
        let mid = 0.5 * (lo + hi);
        let mut trial = q_lo.clone();
        match unstable(&mut m, mid, &mut trial) {
            Some(f) => {
                hi = mid;
                critical = f;
            }
            None => {
                lo = mid;
                q_lo = trial;
            }
        }
    }
    let err = lo / classical - 1.0;
    eprintln!(
        "sphere R/t = 100: p_c = {lo:.6e} ({}), classical {classical:.6e}, relative {err:+.2e}",
        critical.label()
    );
    assert!(err.abs() < 0.01, "p_c {lo:e} vs {classical:e}");
}

/// The spherical natural metric of Gaussian curvature K on a flat meridian (THEORY §6): radial
/// natural stretch 1, hoop stretch sin(√K r)/(√K r), no natural curvature.
fn spherical_metric(k_gauss: f64) -> Stimulus {
    let constants = BTreeMap::from([("K".to_string(), k_gauss)]);
    let hoop = Field::compile(&FieldSpec::Expr("sin(sqrt(K)*r)/(sqrt(K)*r)".into()), &constants).unwrap();
    Stimulus::Principal {
        direction: Some(Direction::Parameter(0)),
        stretch: [Field::Constant(1.0), hoop],
        curvature: [Field::Constant(0.0), Field::Constant(0.0)],
        density: Density::One,
    }
}

/// The smallest thickness in (lo, hi) at which every family of `families` is stable, by
/// bisection to `tol` relative (stable at hi, unstable at lo), with the flat state solved at
/// each thickness; and the family that is unstable just below it.
fn critical_thickness(
    m: &mut RevolutionModel,
    poisson: f64,
    families: &[Family],
    (mut lo, mut hi): (f64, f64),
    tol: f64,
) -> (f64, Family) {
    let d0 = m.discrete(Family::Axisymmetric).unwrap();
    let discrete: Vec<Discrete> = families.iter().map(|f| m.discrete(*f).unwrap()).collect();
    let mut q = vec![0.0; d0.n_equations];
    let mut unstable = |m: &mut RevolutionModel, t: f64| -> Option<Family> {
        m.set_section(&section(poisson, t)).unwrap();
        q = solve(m, &d0, q.clone());
        let state = d0.expand(&q);
        discrete.iter().find_map(|d| {
            let k = m.assemble(d, &state, Order::Tangent).unwrap().operator.unwrap();
            (negative_pivots(d, &k) > 0).then_some(d.family)
        })
    };
    assert!(unstable(m, hi).is_none(), "unstable at t = {hi}");
    let mut critical = unstable(m, lo).expect("stable at the lower bound");
    while hi - lo > tol * hi {
        let mid = 0.5 * (lo + hi);
        match unstable(m, mid) {
            Some(f) => (lo, critical) = (mid, f),
            None => hi = mid,
        }
    }
    (hi, critical)
}

fn disc(per_span: usize, poisson: f64, k_gauss: f64) -> RevolutionModel {
    let meridian = PlaneCurve::line([0.0, 0.0], [1.0, 0.0]);
    let mut m = RevolutionModel::new(&meridian, 3, per_span, &section(poisson, 0.01), [End::Pole, End::Free]).unwrap();
    m.set_stimulus(&spherical_metric(k_gauss)).unwrap();
    m
}

fn families(n_max: usize) -> Vec<Family> {
    [Family::Axisymmetric, Family::Twist].into_iter().chain((1..=n_max).map(Family::Wave)).collect()
}

/// The free disc with a spherical natural metric (THEORY §6, a/b → 0) buckles below
/// t_c = c √K b² with c = 0.2295 for ν = ½ (n = 0, the issue's value, computed independently
/// by shooting). K b² = 1e-4 keeps the nonlinear prestress within 1e-4 of the linear one.
/// Measured c: 0.229508, 0.229535, 0.229537, 0.229537 on 4, 8, 16, 32 cubic elements, n = 0;
/// asserted on 16 to 2e-4 (the reference's last digit, 5e-5 absolute, relative 2.2e-4).
#[test]
fn disc_critical_thickness_constant() {
    let k = 1e-4;
    let mut m = disc(16, 0.5, k);
    let (t, family) = critical_thickness(&mut m, 0.5, &families(6), (0.1 * k.sqrt(), 0.5 * k.sqrt()), 1e-7);
    let c = t / k.sqrt();
    eprintln!("disc: c = {c:.6} ({})", family.label());
    assert_eq!(family, Family::Axisymmetric);
    assert!((c / 0.2295 - 1.0).abs() < 2.2e-4, "c = {c}");
}

/// The free annulus a/b = 0.3, ν = 0.3, K b² = 0.01 of the shipped study: critical thickness
/// and wave number against the independent axisymmetric-plate Ritz eigen-solution
/// (tests/common/annulus_reference.rs, linear prestress of THEORY §6, so it differs from the
/// nonlinear shell by O(K b²)). Measured t_c = 0.0286284, 0.0286289, 0.0286290 on 8, 16, 32
/// elements against 0.0286359 (n = 0): −2.4e-4, asserted to 2.5e-3.
#[test]
fn annulus_critical_thickness_against_the_plate_solution() {
    let (a, b, k, nu) = (0.3, 1.0, 0.01, 0.3);
    let (n_ref, t_ref) = annulus_reference::governing_mode(a, b, k, 1.0, nu, 8);
    let meridian = PlaneCurve::line([a, 0.0], [b, 0.0]);
    let per = 16;
    let mut m = RevolutionModel::new(&meridian, 3, per, &section(nu, 0.01), [End::Free, End::Free]).unwrap();
    m.set_stimulus(&spherical_metric(k)).unwrap();
    let (t, family) = critical_thickness(&mut m, nu, &families(8), (0.2 * t_ref, 2.0 * t_ref), 1e-7);
    let err = t / t_ref - 1.0;
    eprintln!(
        "annulus {per}: t_c = {t:.7} ({}), plate Ritz {t_ref:.7} (n = {n_ref}), relative {err:+.2e}",
        family.label()
    );
    assert_eq!(family.wave_number(), n_ref);
    assert!(err.abs() < 2.5e-3, "t_c {t} vs {t_ref}");
}

/// The same annulus in the 2-D patch model (the shipped study, thickness stepped down and the
/// bifurcation located) and in the model of revolution, with the spherical metric (n = 0, on
/// the shipped 8×16 cubic mesh) and the hyperbolic one (n = 2, a mode the tangent of the model
/// of revolution does not contain, on 16×32): the two models of one kernel agree on t_c and n
/// (the issue asks 0.5 %). Measured: n = 2 at 0.02836191 on 16×32 against 0.02836288 (−3.4e-5;
/// −1.5e-4 before the patch's closed direction took the azimuth as its parameter); n = 0 at
/// 0.02862836 on 8×16 against 0.02862893 (−2.0e-5). Asserted to ten times the measured
/// difference on the mesh used.
#[test]
fn annulus_critical_thickness_agrees_with_the_patch_model() {
    for (k, n, mesh, tolerance) in [(0.01, 0, [8, 16], 2e-4), (-0.01, 2, [16, 32], 3.4e-4)] {
        let mut json = shipped::shipped("annulus_critical_thickness.json");
        json["discretization"]["elements"] = serde_json::json!(mesh);
        json["constants"]["K"] = serde_json::json!(k);
        if k < 0.0 {
            json["stimulus"]["stretch"][1] = serde_json::json!("sinh(sqrt(-K)*r)/(sqrt(-K)*r)");
        }
        let loaded = stimshell::study::parse(&json.to_string(), "annulus").unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-revolution-annulus-{}-{n}", std::process::id()));
        let run = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let bif: Vec<_> = run.events.iter().filter(|e| e.kind == "bifurcation").collect();
        assert!(!bif.is_empty(), "{:?}", run.events);
        let t_patch = bif[0].parameter;
        let mut m = annulus_problem(k).model;
        let (t, family) = critical_thickness(&mut m, 0.3, &families(8), (0.5 * t_patch, 2.0 * t_patch), 1e-9);
        let diff = t_patch / t - 1.0;
        eprintln!(
            "K = {k}: patch model t_c = {t_patch:.8}, revolution {t:.8} ({}), relative {diff:+.2e}",
            family.label()
        );
        assert_eq!(family.wave_number(), n);
        assert!(diff.abs() < tolerance, "patch {t_patch} vs revolution {t}");
    }
}

/// The spherical (K > 0) or hyperbolic (K < 0) natural metric of Gaussian curvature K.
fn natural_metric(k_gauss: f64) -> Stimulus {
    if k_gauss > 0.0 {
        return spherical_metric(k_gauss);
    }
    let constants = BTreeMap::from([("K".to_string(), k_gauss)]);
    let hoop = Field::compile(&FieldSpec::Expr("sinh(sqrt(-K)*r)/(sqrt(-K)*r)".into()), &constants).unwrap();
    Stimulus::Principal {
        direction: Some(Direction::Parameter(0)),
        stretch: [Field::Constant(1.0), hoop],
        curvature: [Field::Constant(0.0), Field::Constant(0.0)],
        density: Density::One,
    }
}

/// The annulus a/b = 0.3, ν = 0.3 with a natural metric of curvature K as a path problem in
/// the thickness (twist and n = 1..=8 as side classes).
fn annulus_problem(k_gauss: f64) -> RevolutionProblem {
    let meridian = PlaneCurve::line([0.3, 0.0], [1.0, 0.0]);
    let mut m = RevolutionModel::new(&meridian, 3, 16, &section(0.3, 0.05), [End::Free, End::Free]).unwrap();
    m.set_stimulus(&natural_metric(k_gauss)).unwrap();
    let bind = Binding::Data(Box::new(|m: &mut RevolutionModel, t: f64| {
        if !(t > 0.0) {
            return Err(format!("thickness must be > 0, got {t}"));
        }
        m.set_section(&section(0.3, t)).unwrap();
        Ok(())
    }));
    RevolutionProblem::new(m, bind, 8, 0.03).unwrap()
}

fn thickness_path(pr: &mut RevolutionProblem) -> Vec<Point> {
    let set = Settings {
        ds: 0.004,
        ds_min: 1e-9,
        ds_max: 0.004,
        max_steps: 200,
        max_arclength: f64::INFINITY,
        bounds: (0.02, 0.05),
        targets: vec![],
        tolerance: 1e-9,
        max_iterations: 25,
        target_iterations: 4,
        scale: None,
        direction: -1.0,
        fold_tolerance: 1e-9,
        stop_at_event: false,
        locate: stimshell::path::continuation::Locate::ALL,
    };
    let mut points = Vec::new();
    let u0 = vec![0.0; pr.dim()];
    continuation::follow(pr, Start::Fresh { u0, p0: 0.05 }, &set, &mut |pt, _| {
        points.push(pt.clone());
        Ok(())
    })
    .unwrap();
    points
}

/// The path drivers on the model of revolution, thickness decreasing: with the hyperbolic
/// metric the flat annulus loses stability to the saddle family n = 2, a side class, which the
/// drivers locate on the path and report with its class; with the spherical metric to n = 0,
/// the path's own tangent, located by the drivers' bifurcation machinery. Both against the
/// bisection of the family counts to 1e-10 (0.0283629 and 0.0286289, n = 2 and 0): they agree
/// to the location tolerance (fold tolerance 1e-9; measured below).
#[test]
fn path_drivers_locate_axisymmetric_and_side_class_bifurcations() {
    for (k, n) in [(-0.01, 2), (0.01, 0)] {
        let mut pr = annulus_problem(k);
        let mut bisected = annulus_problem(k).model;
        let t_bisect = critical_thickness(&mut bisected, 0.3, &families(8), (0.02, 0.05), 1e-10).0;
        let points = thickness_path(&mut pr);
        let events: Vec<&Point> = points.iter().filter(|p| p.kind == Kind::Bifurcation).collect();
        for e in &events {
            let c = e.critical.as_ref().unwrap();
            let class = c.class.map_or("n=0 (path)".to_string(), |j| pr.side_classes()[j].clone());
            eprintln!("K = {k}: bifurcation at t = {:.8} in {class}, counts {:?}", e.state.p, c.negative);
        }
        let first = events.first().expect("a bifurcation");
        let class = first.critical.as_ref().unwrap().class;
        let family = class.map_or(Family::Axisymmetric, |j| pr.side_families()[j]);
        assert_eq!(family.wave_number(), n, "K = {k}");
        let err = first.state.p / t_bisect - 1.0;
        eprintln!("K = {k}: first at {:.8}, bisection {t_bisect}, relative {err:+.1e}", first.state.p);
        assert!(err.abs() < 1e-8, "K = {k}: {} vs {t_bisect}", first.state.p);
    }
}

/// A closed capsule (two hemispherical caps of radius R on a cylinder of length L), its
/// meridian joined from three curves, from the north pole down (outward normal).
fn capsule(radius: f64, length: f64, per_span: usize, thickness: f64) -> RevolutionModel {
    let h = 0.5 * length;
    let top = PlaneCurve::unit_arc(0.0, 0.5 * PI).affine(|q| [radius * q[1], h + radius * q[0]]);
    let side = PlaneCurve::line([radius, h], [radius, -h]);
    let bottom = PlaneCurve::unit_arc(0.5 * PI, PI).affine(|q| [radius * q[1], -h + radius * q[0]]);
    let meridian = PlaneCurve::join(&[top, side, bottom]).unwrap();
    RevolutionModel::new(&meridian, 3, per_span, &section(0.3, thickness), [End::Pole, End::Pole]).unwrap()
}

/// A closed capsule under internal pressure p: far from the caps the cylinder carries the
/// membrane resultants N_θ = pR, N_x = pR/2, so its radial displacement is
/// w = pR²(1 − ν/2)/(Et) (the caps' bending layer decays within a few √(Rt) = 0.1 R; the
/// middle is 20 of them away). Measured relative error +4.8e-3, −6.2e-5, −9.69e-6, −9.69e-6 on
/// 8, 16, 32, 64 elements per span: converged to the Koiter bending term of the hoop expansion,
/// t²/(12(1−ν²)R²) ≈ 9e-6 (as for the sphere); asserted on 32 to 1e-4. The joints join an arc
/// and a line of different parametric speeds: the slope is continuous per unit length there.
#[test]
fn pressurized_capsule_cylinder_takes_the_membrane_solution() {
    let (r, t, nu) = (1.0, 0.01, 0.3);
    let w_exact = 1e-6;
    let mut m = capsule(r, 4.0, 32, t);
    m.pressure = w_exact * t / (r * r * (1.0 - 0.5 * nu));
    let d = m.discrete(Family::Axisymmetric).unwrap();
    let q = solve(&m, &d, vec![0.0; d.n_equations]);
    let c = d.expand(&q);
    // The middle of the cylinder, s = 1/2 of the joined meridian.
    let mut values = RationalValues::default();
    m.curve.rational(m.basis(), m.basis().element_of(0.5), 0.5, &mut values);
    let w: f64 = values.ders[0].iter().enumerate().map(|(a, n)| n * c[2 * (values.first + a)]).sum();
    let err = w / w_exact - 1.0;
    eprintln!("capsule: w = {w:.9e}, membrane {w_exact:.9e}, relative {err:+.2e}");
    assert!(err.abs() < 1e-4, "relative error {err:e}");
}

/// A study run on the model of revolution (`model::axisymmetric::study`): the shipped
/// dielectric film (clamped disc, voltage stepped by continuation) buckles at the closed form
/// V_c = (t²/R)√(j₁,₁² E/(9ε)) (THEORY §6) — measured +1.04e-6 on 16 cubic elements, asserted
/// to 1e-5 — in the axisymmetric family (the clamped disc's first mode is axisymmetric).
#[test]
fn a_study_runs_on_the_model_of_revolution() {
    let mut json = shipped::shipped("dielectric_film.json");
    json["discretization"]["elements"] = serde_json::json!([16, 32]);
    let loaded = stimshell::study::parse(&json.to_string(), "film").unwrap();
    let (mut pr, warnings) = stimshell::model::axisymmetric::study::problem(&loaded, 16).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let set = stimshell::study::runner::continuation_settings(&loaded.study);
    let mut first = None;
    let u0 = vec![0.0; pr.dim()];
    continuation::follow(&mut pr, Start::Fresh { u0, p0: 0.0 }, &set, &mut |pt, _| {
        if pt.kind == Kind::Bifurcation && first.is_none() {
            first = Some((pt.state.p, pt.critical.as_ref().unwrap().class));
        }
        Ok(())
    })
    .unwrap();
    let (v, class) = first.expect("a bifurcation");
    let (t, r, e, eps): (f64, f64, f64, f64) = (0.01, 1.0, 1.0e6, 3.5416e-11);
    let j11 = 14.681_970_642_123_892;
    let exact = t * t / r * (j11 * e / (9.0 * eps)).sqrt();
    let err = v / exact - 1.0;
    eprintln!("film: V_c = {v:.6} (class {class:?}), closed form {exact:.6}, relative {err:+.2e}");
    assert_eq!(class, None);
    assert!(err.abs() < 1e-5, "V_c {v} vs {exact}");
    // The voltage's ∂R/∂p is exact (the natural strain's rate, no residual differences).
    let c = pr.costs();
    eprintln!(
        "film: {} factorizations, {} residuals, rates {} exact",
        c.factorizations, c.residual_evaluations, c.rates_exact
    );
    assert_eq!(c.rates_differenced, 0);
    assert!(c.rates_exact > 0);
}

/// A shipped study, an edit, and the field the refusal must name.
type Refused = (&'static str, fn(&mut serde_json::Value), &'static str);

/// What the model of revolution cannot express is refused with the field and the reason.
#[test]
fn non_axisymmetric_studies_are_refused_with_the_field() {
    let cases: [Refused; 6] = [
        (
            "annulus_critical_thickness.json",
            |j| j["supports"][0]["stiffness"] = serde_json::json!(1.0),
            "/supports/0/stiffness",
        ),
        (
            "annulus_critical_thickness.json",
            |j| j["stimulus"]["stretch"][1] = serde_json::json!("1 + 0.001*cos(2*theta)"),
            "/stimulus",
        ),
        ("dielectric_film.json", |j| j["geometry"]["angle_deg"] = serde_json::json!(180.0), "/geometry"),
        (
            "dielectric_film.json",
            |j| j["loads"] = serde_json::json!([{"type": "point_force", "at": "c", "force": [0.0, 0.0, 1.0]}]),
            "/loads/0",
        ),
        (
            "annulus_critical_thickness.json",
            |j| j["stimulus"]["direction"] = serde_json::json!([1.0, 0.0, 0.0]),
            "/stimulus/direction",
        ),
        (
            "dielectric_film.json",
            |j| j["supports"] = serde_json::json!([{"type": "fixed", "at": "u1", "components": ["z"]}]),
            "/supports/0",
        ),
    ];
    for (name, edit, field) in cases {
        let mut json = shipped::shipped(name);
        edit(&mut json);
        if json["loads"].is_array() && json.pointer("/points/c").is_none() && json["loads"][0]["at"] == "c" {
            json["points"] = serde_json::json!({"c": {"uv": [0.5, 0.0]}});
        }
        let loaded = match stimshell::study::parse(&json.to_string(), name) {
            Ok(l) => l,
            Err(e) => panic!("{field}: the edited study should be valid for the patch model: {e}"),
        };
        let err = stimshell::model::axisymmetric::study::problem(&loaded, 4).err().expect("refused");
        eprintln!("{field}: {err}");
        assert!(err.starts_with(field), "{err}");
    }
}

/// `/model` in a study: `axisymmetric` runs the model of revolution through the runner (result
/// files, events with their family, the choice in result.json), `auto` takes it where the study
/// allows and says why it did not elsewhere, and an `axisymmetric` study that is not is refused
/// as input (exit code 2) with the field, before any work.
#[test]
fn the_study_chooses_the_model() {
    let run = |json: &serde_json::Value, tag: &str| {
        let loaded = stimshell::study::parse(&json.to_string(), tag).unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-model-{tag}-{}", std::process::id()));
        let out = stimshell::study::runner::run_with(&loaded, &dir, &mut |_| {}, &Default::default());
        let result = out.as_ref().ok().map(|_| {
            serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(dir.join("result.json")).unwrap())
                .unwrap()
        });
        let _ = std::fs::remove_dir_all(&dir);
        (out, result)
    };
    let mut film = shipped::shipped("dielectric_film.json");
    film["discretization"]["elements"] = serde_json::json!([16, 32]);
    film["model"] = serde_json::json!("axisymmetric");
    let (summary, result) = run(&film, "film");
    let (summary, result) = (summary.unwrap(), result.unwrap());
    assert_eq!(result["model"]["choice"], "axisymmetric");
    let v = summary.events.iter().find(|e| e.kind == "bifurcation").unwrap().parameter;
    // The same value as the library-level run of this study above (+1.04e-6 from the closed form).
    assert!((v / 21462.048228 - 1.0).abs() < 1e-5, "V_c = {v}");

    let mut panel = shipped::shipped("panel_snap_through.json");
    panel["model"] = serde_json::json!("auto");
    panel["continuation"]["max_steps"] = serde_json::json!(3);
    let (_, result) = run(&panel, "panel");
    let result = result.unwrap();
    assert_eq!(result["model"]["choice"], "patch");
    assert!(result["model"]["reason"].as_str().unwrap().contains("/geometry"), "{}", result["model"]);

    panel["model"] = serde_json::json!("axisymmetric");
    let (refused, _) = run(&panel, "panel-refused");
    let err = refused.expect_err("refused");
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().starts_with("/geometry"), "{err}");
}

/// Branch switching on the model of revolution: past the annulus's n = 0 bifurcation both
/// domes are followed to the end of the thickness range, mirror images (mean curvature ±, the
/// same bending energy) and stable while the flat path is not — and they agree with the patch
/// model's domes from the shipped 8×16 study at t = 0.02: measured mean curvature 0.0307448
/// against 0.0307427 (6.8e-5), bending energy 5.62138e-9 against 5.62049e-9 (1.6e-4); asserted
/// to ten times that.
#[test]
fn axisymmetric_runs_follow_both_domes_as_the_patch_model_does() {
    let ends = |json: &serde_json::Value, tag: &str| -> Vec<(f64, f64, usize)> {
        let loaded = stimshell::study::parse(&json.to_string(), tag).unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-domes-{tag}-{}", std::process::id()));
        let run = stimshell::study::runner::run_with(&loaded, &dir, &mut |_| {}, &Default::default()).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        (0..3)
            .map(|b| {
                let last = run.steps.iter().rev().find(|s| s.branch == b).expect("a branch");
                assert_eq!(last.parameter, 0.02, "branch {b} ends at the bound");
                (last.values["mean_curvature"], last.values["bending_energy"], last.negative_eigenvalues.unwrap())
            })
            .collect()
    };
    let mut json = shipped::shipped("annulus_critical_thickness.json");
    json["continuation"] = serde_json::json!({"branch_depth": 1});
    let patch = ends(&json, "patch");
    json["model"] = serde_json::json!("axisymmetric");
    json["discretization"]["elements"] = serde_json::json!([16, 16]);
    let revolution = ends(&json, "revolution");
    eprintln!("patch {patch:?}\nrevolution {revolution:?}");
    assert!(revolution[0].2 > 0 && revolution[1].2 == 0 && revolution[2].2 == 0, "{revolution:?}");
    assert!((revolution[1].0 + revolution[2].0).abs() < 1e-12 && revolution[1].1 == revolution[2].1);
    let dome = |r: &[(f64, f64, usize)]| (r[1].0.abs(), r[1].1);
    let ((h_rev, e_rev), (h_patch, e_patch)) = (dome(&revolution), dome(&patch));
    assert!((h_patch / h_rev - 1.0).abs() < 7e-4, "H {h_patch} vs {h_rev}");
    assert!((e_patch / e_rev - 1.0).abs() < 1.6e-3, "bending energy {e_patch} vs {e_rev}");
}

/// The rows of the VTK point-data array `name` of `text` (a file of `results::vtk::write_grid`).
fn vtk_array(text: &str, name: &str) -> Vec<Vec<f64>> {
    let start = text.find(&format!("Name=\"{name}\"")).expect("the array");
    let body = &text[start..];
    let (open, close) = (body.find('>').unwrap() + 1, body.find("</DataArray>").unwrap());
    body[open..close]
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// A run on the model of revolution records each family's count at every step and writes every
/// event's mode as the full 3-D surface: for the hyperbolic annulus's saddle (family n = 2) the
/// normal displacement of the mode changes sign 2n = 4 times around the outer edge, and the
/// surface's points are the revolved annulus.
#[test]
fn side_class_modes_are_written_as_the_full_surface() {
    let mut json = shipped::shipped("annulus_critical_thickness.json");
    json["model"] = serde_json::json!("axisymmetric");
    json["constants"]["K"] = serde_json::json!(-0.01);
    json["stimulus"]["stretch"][1] = serde_json::json!("sinh(sqrt(-K)*r)/(sqrt(-K)*r)");
    json["discretization"]["elements"] = serde_json::json!([16, 16]);
    let loaded = stimshell::study::parse(&json.to_string(), "saddle").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-saddle-{}", std::process::id()));
    let run = stimshell::study::runner::run_with(&loaded, &dir, &mut |_| {}, &Default::default()).unwrap();
    let event = run.events.iter().find(|e| e.kind == "bifurcation").unwrap();
    assert_eq!((event.family.as_deref(), event.wave_number), (Some("n=2"), Some(2)));
    // The crossing is the cosine and the sine mode of n = 2; at the end of the range n = 3 has
    // crossed too: each family's own count, and the whole shell's with n ≥ 1 counted twice.
    assert_eq!(event.multiplicity, Some(2));
    let last = run.steps.last().unwrap();
    let families = last.families.as_ref().unwrap();
    assert_eq!((families["n=0"], families["n=2"], families["n=3"], families["n=4"]), (0, 1, 1, 0));
    assert_eq!(last.negative_eigenvalues, Some(4));
    // Each step's eigenvalue nearest zero per family (shift-invert with the family's Gram
    // matrix): n = 2 is the critical family from the start, and its eigenvalue vanishes at the
    // crossing the drivers located with the dense eigenvalues of the class operator (measured
    // 3.5e-16 against 1.9e-4 at the start, N/m³; asserted to 1e-9 of it, the location's
    // tolerance in the parameter).
    let (start, at) = (&run.steps[0], &run.steps[event.step]);
    assert_eq!(start.critical_family.as_deref(), Some("n=2"));
    let omega = |r: &stimshell::results::StepRecord| r.family_eigenvalues.as_ref().unwrap()["n=2"];
    eprintln!("n = 2: ω = {:.3e} at the start, {:.3e} at the crossing", omega(start), omega(at));
    assert!(omega(at).abs() < 1e-9 * omega(start), "{} vs {}", omega(at), omega(start));
    let text = std::fs::read_to_string(dir.join(event.mode.as_ref().unwrap())).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let extent: Vec<usize> = text
        .split("WholeExtent=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    let (nx, ny) = (extent[1] + 1, extent[3] + 1);
    let (mode, points) = (vtk_array(&text, "mode"), vtk_array(&text, "Points"));
    // The outer edge, around the axis (the last point repeats the first).
    let edge: Vec<usize> = (0..ny - 1).map(|j| j * nx + nx - 1).collect();
    let w: Vec<f64> = edge.iter().map(|&i| mode[i][2]).collect();
    let changes = (0..w.len()).filter(|&k| w[k] * w[(k + 1) % w.len()] < 0.0).count();
    let radius: Vec<f64> = edge.iter().map(|&i| points[i][0].hypot(points[i][1])).collect();
    let spread = radius.iter().fold(0.0f64, |m, r| m.max((r - radius[0]).abs()));
    eprintln!(
        "saddle: {changes} sign changes of the mode's w around the edge, edge radius {:.9} ± {spread:.1e}",
        radius[0]
    );
    assert_eq!(changes, 4);
    assert!((radius[0] - 1.0).abs() < 1e-3 && spread < 1e-12, "{radius:?}");
}

/// The shipped axially compressed cylinder (symmetry ends, R/t = 100) on the model of
/// revolution: its first crossing is the degenerate pair n = 9 (cos and sin 9θ, multiplicity 2),
/// as the patch model finds; converged in the meridian (0.9899091, 0.9899073, 0.9899072 e_c on
/// 8, 16, 32 elements). The patch model on the shipped 8×96 mesh crosses at 0.9900360 e_c,
/// +1.30e-4 (its discretization error); asserted to ten times that. About 0.5 s against 16 s for
/// the whole shipped path (three crossings) on the two models.
#[test]
fn cylinder_buckles_in_the_n_9_pair_as_in_the_patch_model() {
    let e_c = 0.01 / (3.0f64 * (1.0 - 0.09)).sqrt();
    let mut json = shipped::shipped("cylinder_axial_compression.json");
    json["stability"]["eigenvalues"] = serde_json::json!(0);
    json["continuation"]["max_steps"] = serde_json::json!(12);
    json["parameter"]["end"] = serde_json::json!(0.9905 * e_c);
    let first = |json: &serde_json::Value, tag: &str| {
        let loaded = stimshell::study::parse(&json.to_string(), tag).unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-cylinder-{tag}-{}", std::process::id()));
        let run = stimshell::study::runner::run_with(&loaded, &dir, &mut |_| {}, &Default::default()).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        run.events.into_iter().find(|e| e.kind == "bifurcation").expect("a bifurcation")
    };
    let patch = first(&json, "patch");
    json["model"] = serde_json::json!("axisymmetric");
    json["discretization"]["elements"] = serde_json::json!([16, 96]);
    let revolution = first(&json, "revolution");
    let (p, r) = (patch.parameter / e_c, revolution.parameter / e_c);
    eprintln!(
        "cylinder: patch 8x96 {p:.7} e_c (multiplicity {:?}), revolution {r:.7} e_c ({:?})",
        patch.multiplicity, revolution.family
    );
    assert_eq!(
        (revolution.family.as_deref(), revolution.multiplicity, patch.multiplicity),
        (Some("n=9"), Some(2), Some(2))
    );
    // The whole shell's unstable counts before and after, as the patch model counts them.
    assert_eq!((revolution.negative_eigenvalues, patch.negative_eigenvalues), (Some([0, 2]), Some([0, 2])));
    assert!((p / r - 1.0).abs() < 1.3e-3, "patch {p} vs revolution {r}");
}

/// A critical curve on the model of revolution: the shipped annulus's critical thickness
/// against the metric's curvature K (one path per K, stopped at its first critical point),
/// against the independent plate Ritz solution at each K (its linear prestress differs from the
/// nonlinear shell by O(K b²): the measured difference grows with K).
#[test]
fn annulus_critical_curve_on_the_model_of_revolution_against_the_plate_solution() {
    let mut json = shipped::shipped("annulus_critical_thickness.json");
    json["model"] = serde_json::json!("axisymmetric");
    json["stability"] = serde_json::json!({"eigenvalues": 0});
    let ks = [0.005, 0.01, 0.02];
    json["critical_curve"] = serde_json::json!({"path": "/constants/K", "values": ks});
    let loaded = stimshell::study::parse(&json.to_string(), "curve").unwrap();
    let dir = std::env::temp_dir().join(format!("stimshell-revolution-curve-{}", std::process::id()));
    let _ = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let text = std::fs::read_to_string(dir.join("critical_curve.json")).unwrap();
    let curve: serde_json::Value = serde_json::from_str(&text).unwrap();
    let points = curve["points"].as_array().unwrap();
    assert_eq!(points.len(), ks.len());
    for (pt, k) in points.iter().zip(ks) {
        let t = pt["critical"].as_f64().unwrap_or_else(|| panic!("{pt}"));
        let (n_ref, t_ref) = annulus_reference::governing_mode(0.3, 1.0, k, 1.0, 0.3, 8);
        let err = t / t_ref - 1.0;
        eprintln!("K = {k}: t_c = {t:.7}, plate Ritz {t_ref:.7} (n = {n_ref}), relative {err:+.2e}");
        assert_eq!((n_ref, pt.get("class")), (0, None), "{pt}");
        // Measured −1.43e-4, −2.65e-4, −5.08e-4: −0.026 K to within 12 % (the prestress
        // difference, not the mesh: 8 elements are converged to 2e-5).
        assert!(err < 0.0 && err.abs() < 0.06 * k, "K = {k}: t_c {t} vs {t_ref}");
    }
}

/// The `capsule` geometry as a study in both models: internal pressure such that the cylinder's
/// membrane solution far from the caps is w = pR²(1 − ν/2)/(Et) = 1e-5 m (see
/// `pressurized_capsule_cylinder_takes_the_membrane_solution`), the radial displacement at the
/// cylinder's middle (u = ½) recorded by each. The patch model holds the free capsule's rigid
/// motions by weak springs (1e-9 N/m; the model of revolution removes them itself and ignores
/// the springs).
#[test]
fn a_capsule_study_takes_the_membrane_solution_in_both_models() {
    let (r, t, nu) = (1.0, 0.01, 0.3);
    let w_exact = 1e-5;
    let pressure = w_exact * t / (r * r * (1.0 - 0.5 * nu));
    let spring =
        |at: &str, c: &[&str]| serde_json::json!({"type": "spring", "at": at, "stiffness": 1e-9, "components": c});
    let study = |model: &str, elements: [usize; 2]| {
        serde_json::json!({
            "name": "capsule", "model": model,
            "geometry": {"type": "capsule", "radius": r, "length": 4.0},
            "discretization": {"degree": 3, "elements": elements},
            "material": {"young": 1.0, "poisson": nu, "thickness": t},
            "points": {"north": {"uv": [0.0, 0.0]}, "south": {"uv": [1.0, 0.0]}, "mid": {"uv": [0.5, 0.0]}},
            "supports": [spring("north", &["x", "y", "z"]), spring("south", &["x", "y"]), spring("mid", &["y"])],
            "loads": [{"type": "pressure", "value": pressure}],
            "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
            "stability": {"eigenvalues": 0},
            "solver": {"tolerance": 1e-8},
            "outputs": [{"name": "w_mid", "type": "displacement", "at": "mid", "component": "x"}]
        })
    };
    let w_of = |doc: serde_json::Value, tag: &str| {
        let loaded = stimshell::study::parse(&doc.to_string(), tag).unwrap_or_else(|e| panic!("{e}"));
        let dir = std::env::temp_dir().join(format!("stimshell-capsule-{tag}-{}", std::process::id()));
        let run = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let last = run.steps.last().unwrap();
        assert_eq!(last.parameter, 1.0, "{tag}: {}", run.status);
        last.values["w_mid"]
    };
    let mut w = Vec::new();
    for (model, elements) in [("axisymmetric", [96, 32]), ("patch", [96, 32]), ("patch", [96, 64])] {
        w.push(w_of(study(model, elements), &format!("{model}{}", elements[1])));
        eprintln!(
            "capsule {model} {elements:?}: w = {:.9e}, membrane {w_exact:.9e}, relative {:+.2e}",
            w.last().unwrap(),
            w.last().unwrap() / w_exact - 1.0
        );
    }
    // Measured −1.45e-5 on the model of revolution (the Koiter bending term and w/R).
    assert!((w[0] / w_exact - 1.0).abs() < 1.5e-4, "model of revolution: {}", w[0]);
    // The patch's closed direction is parameterized by the azimuth (`geometry::arc_length`), so
    // its periodic field carries the hoop expansion to O(h⁴): measured +2.1e-6 and +8.9e-8 from
    // the model of revolution on 32 and 64 azimuthal elements (96 along the meridian; 48 there
    // give −1.4e-4, 192 give +8.1e-8). On the NURBS parameter it was +1.05e-2 and +4.8e-4.
    let (d32, d64) = (w[1] / w[0] - 1.0, w[2] / w[0] - 1.0);
    assert!(d32.abs() < 2e-5 && d64.abs() < 9e-7, "patch vs revolution: {d32:+.2e}, {d64:+.2e}");
}

/// Dead loads along the axis in both models: a cylinder (R = 1, L = 2, t = 0.01, ν = 0.3)
/// held axially at x = 0 by a symmetry plane and compressed at x = L by an edge force
/// f = E t ε (ε = 1e-5) along −x is uniformly shortened by ε, so its end moves by −εL and it
/// expands radially by νεR (membrane solution, exact up to O(ε)). The patch model holds the
/// rigid motions the plane leaves by weak springs, which the model of revolution ignores.
#[test]
fn an_axially_compressed_cylinder_takes_the_membrane_solution_in_both_models() {
    let (r, l, t, nu, strain) = (1.0, 2.0, 0.01, 0.3, 1e-5);
    let spring =
        |at: &str, c: &str| serde_json::json!({"type": "spring", "at": at, "stiffness": 1e-9, "components": [c]});
    let study = |model: &str| {
        serde_json::json!({
            "name": "cylinder_edge_force", "model": model,
            "geometry": {"type": "cylinder", "radius": r, "length": l},
            "discretization": {"degree": 3, "elements": [32, 128]},
            "material": {"young": 1.0, "poisson": nu, "thickness": t},
            "points": {"top": {"uv": [0.0, 0.5]}, "left": {"uv": [0.0, 0.25]}, "right": {"uv": [0.0, 0.75]},
                       "mid": {"uv": [0.5, 0.5]}, "end": {"uv": [1.0, 0.5]}},
            "supports": [{"type": "symmetry", "at": "u0", "normal": "x"}, spring("top", "y"), spring("left", "z"), spring("right", "z")],
            "loads": [{"type": "edge_force", "at": "u1", "force": [-t * strain, 0.0, 0.0]}],
            "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
            "stability": {"eigenvalues": 0, "symmetry_classes": "own"},
            "solver": {"tolerance": 1e-8},
            "outputs": [{"name": "w_mid", "type": "displacement", "at": "mid", "component": "z"},
                        {"name": "u_end", "type": "displacement", "at": "end", "component": "x"}]
        })
    };
    // A dead surface load q along −x instead (self-weight along the axis): N_x = −q(L − x), so
    // the end moves by −qL²/(2Et) and the middle expands by ν q (L/2) R/(Et) (w linear in x has
    // no bending; the symmetry plane's zero slope adds a layer that has decayed by the middle).
    let q = t * strain / l;
    let self_weight = serde_json::json!([{"type": "surface_load", "traction": [-q, 0.0, 0.0]}]);
    let exact = [(nu * strain * r, -strain * l), (nu * q * 0.5 * l * r / t, -q * l * l / (2.0 * t))];
    for model in ["axisymmetric", "patch"] {
        for (case, (w_exact, u_exact)) in ["edge force", "surface load"].into_iter().zip(exact) {
            let mut doc = study(model);
            if case == "surface load" {
                doc["loads"] = self_weight.clone();
            }
            let loaded = stimshell::study::parse(&doc.to_string(), model).unwrap_or_else(|e| panic!("{e}"));
            let dir = std::env::temp_dir().join(format!("stimshell-axial-{model}-{}", std::process::id()));
            let run = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
            let _ = std::fs::remove_dir_all(&dir);
            let last = run.steps.last().unwrap();
            assert_eq!(last.parameter, 1.0, "{model}: {}", run.status);
            let (w, u) = (last.values["w_mid"], last.values["u_end"]);
            let (ew, eu) = (w / w_exact - 1.0, u / u_exact - 1.0);
            eprintln!("cylinder, {case}, {model}: w_mid {w:.9e} ({ew:+.2e}), u_end {u:.9e} ({eu:+.2e})");
            // Measured within 2.0e-5 (the O(ε) of the nonlinear shell) in both cases and models,
            // on 32 meridian elements (8 do not resolve the surface load's layer at x = 0:
            // +2.9e-4 at the middle) and 128 azimuthal ones (the patch's hoop, as for the capsule).
            assert!(ew.abs() < 1e-4 && eu.abs() < 1e-4, "{case}, {model}: {ew:e}, {eu:e}");
        }
    }
}

/// A point force F at the apex of a hemisphere (R = 1, t = 0.01, ν = 0.3, base clamped, 15
/// bending lengths √(Rt) away) deflects it under the load by w = √(3(1−ν²)) F R/(4 E t²)
/// (Reissner's point-loaded shallow sphere), which the deep shell approaches within its
/// model error.
#[test]
fn a_point_force_at_the_pole_deflects_the_sphere_as_reissners_solution() {
    let (r, t, nu): (f64, f64, f64) = (1.0, 0.01, 0.3);
    let w_exact = 1e-5;
    let force = w_exact * 4.0 * t * t / (r * (3.0 * (1.0 - nu * nu)).sqrt());
    let mut w = Vec::new();
    for (model, per) in [("axisymmetric", 32), ("axisymmetric", 64), ("axisymmetric", 128), ("patch", 32)] {
        let doc = serde_json::json!({
            "name": "pinched_hemisphere", "model": model,
            "geometry": {"type": "hemisphere", "radius": r},
            "discretization": {"degree": 3, "elements": [per, 32]},
            "material": {"young": 1.0, "poisson": nu, "thickness": t},
            "points": {"apex": {"uv": [0.0, 0.0]}},
            "supports": [{"type": "clamped", "at": "u1"}],
            "loads": [{"type": "point_force", "at": "apex", "force": [0.0, 0.0, -force]}],
            "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": 1.0, "steps": 1},
            "stability": {"eigenvalues": 0},
            "solver": {"tolerance": 1e-8},
            "outputs": [{"name": "w_apex", "type": "displacement", "at": "apex", "component": "z"}]
        });
        let loaded = stimshell::study::parse(&doc.to_string(), "pinched").unwrap_or_else(|e| panic!("{e}"));
        let dir = std::env::temp_dir().join(format!("stimshell-pinched-{per}-{}", std::process::id()));
        let run = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let last = run.steps.last().unwrap();
        assert_eq!(last.parameter, 1.0, "{}", run.status);
        w.push(-last.values["w_apex"]);
        eprintln!(
            "pinched hemisphere, {model} {per}: w = {:.9e}, Reissner {w_exact:.9e}, relative {:+.2e}",
            w.last().unwrap(),
            w.last().unwrap() / w_exact - 1.0
        );
    }
    // Measured +4.1e-4, +1.15e-2, +1.41e-2 on 32, 64, 128 elements: the differences fall 4.3×
    // per halving (the point load's singular moments limit the rate), towards about +1.5 %:
    // the deep Kirchhoff–Love sphere against the shallow-shell formula. (On 16 elements −6 %;
    // on 256 the corrector does not converge at the load's first step.)
    let (d1, d2) = (w[1] - w[0], w[2] - w[1]);
    assert!(d2.abs() < 0.3 * d1.abs(), "no convergence: {w:?}");
    assert!((w[2] / w_exact - 1.0).abs() < 0.02, "{w:?}");
    // The 2-D patch model with its C¹ pole under the same point force (32×32 elements): −2.4e-5
    // from the model of revolution's 32 (and −1.2e-5 from its 64 on 64×32), so the +1.5 % is the
    // deep shell's, not either model's.
    assert!((w[3] / w[0] - 1.0).abs() < 2.5e-4, "patch {} vs revolution {}", w[3], w[0]);
}

/// Linear buckling on the model of revolution, every family: the complete sphere (R/t = 100,
/// external pressure) against Zoelly's p_c, its degeneracy (the harmonic degree's modes with
/// n ≤ l share one pressure: the families n = 15 … 18 within 1e-5, each a cos/sin pair), and
/// against the located nonlinear pressure 1.204093e-4 of
/// `complete_sphere_buckles_at_the_classical_pressure`, which lies above it by the prebuckling
/// membrane strain ε = pR(1 − ν)/(2Et) (the contracted sphere).
#[test]
fn linear_buckling_of_the_complete_sphere_on_the_model_of_revolution() {
    let doc = serde_json::json!({
        "name": "sphere_lb", "model": "axisymmetric",
        "geometry": {"type": "spherical_cap", "radius": 1.0, "polar_angle_deg": 180.0},
        "discretization": {"degree": 3, "elements": [96, 64]},
        "material": {"young": 1.0, "poisson": 0.3, "thickness": 0.01},
        "loads": [{"type": "pressure", "value": -1.0}],
        "parameter": {"name": "p", "path": "load_factor", "start": 0.0, "end": 6e-5, "steps": 1},
        "stability": {"eigenvalues": 0, "linear_buckling": 4},
        "outputs": []
    });
    let loaded = stimshell::study::parse(&doc.to_string(), "sphere-lb").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-sphere-lb-{}", std::process::id()));
    let _ = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let lb = &r["linear_buckling"];
    let p: Vec<f64> = lb["critical_parameters"]
        .as_array()
        .unwrap_or_else(|| panic!("{lb}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let classical = 2.0 * 1e-4 / (3.0f64 * 0.91).sqrt();
    eprintln!("sphere, linear buckling: {:?} ({}), {:+.3e} against Zoelly", p, lb["classes"], p[0] / classical - 1.0);
    // Measured −9.439e-3 (24 and 48 elements per 90° agree to 1e-6): within the issue's 1 %;
    // the four families within 2.2e-5 on 24 elements per 90°, 1e-6 on these 48.
    assert!((p[0] / classical - 1.0).abs() < 0.01, "{p:?}");
    assert!(p.iter().all(|x| (x / p[0] - 1.0).abs() < 1e-5), "degenerate: {p:?}");
    assert!(lb["multiplicities"].as_array().unwrap().iter().all(|m| m == 2), "{lb}");
    let strain = p[0] * (1.0 - 0.3) / (2.0 * 0.01);
    let gap = 1.204093e-4 / p[0] - 1.0 - strain;
    // Measured 1.5e-5 (ε = 4.2e-3).
    assert!(gap.abs() < 1.5e-4, "nonlinear/linear − 1 − ε = {gap:e}");
}

/// A run of the model of revolution restarts from a step of its main path (`--restart DIR
/// --from-step K`): the annulus with its dome branches, restarted in a copy before its
/// bifurcation, records the same later steps, events and branches as the uninterrupted run.
#[test]
fn a_run_of_the_model_of_revolution_restarts_from_its_main_path() {
    let mut json = shipped::shipped("annulus_critical_thickness.json");
    json["model"] = serde_json::json!("axisymmetric");
    json["continuation"] = serde_json::json!({"branch_depth": 1});
    let loaded = stimshell::study::parse(&json.to_string(), "restart").unwrap();
    let tmp =
        |tag: &str| std::env::temp_dir().join(format!("stimshell-revolution-restart-{tag}-{}", std::process::id()));
    let (whole, part) = (tmp("whole"), tmp("part"));
    let full = stimshell::study::runner::run(&loaded, &whole, &mut |_| {}).unwrap();
    let bifurcation = full.events.iter().find(|e| e.kind == "bifurcation" && e.branch == 0).expect("a bifurcation");
    assert!(bifurcation.step >= 2, "{bifurcation:?}");
    let from = bifurcation.step - 1;
    let opts = stimshell::study::runner::RunOptions { restart: Some((whole.clone(), Some(from))) };
    let again = stimshell::study::runner::run_with(&loaded, &part, &mut |_| {}, &opts).unwrap();
    assert_eq!(again.status, full.status);
    assert_eq!(again.steps.len(), full.steps.len());
    for (a, b) in again.steps.iter().zip(&full.steps) {
        assert_eq!((a.step, a.branch, &a.kind), (b.step, b.branch, &b.kind));
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1e-300);
        assert!(close(a.parameter, b.parameter), "step {}: {} vs {}", a.step, a.parameter, b.parameter);
        assert!(a.values.iter().all(|(k, v)| close(*v, b.values[k])), "step {}", a.step);
    }
    let kinds = |r: &stimshell::study::runner::RunSummary| {
        r.events.iter().map(|e| (e.kind.clone(), e.branch)).collect::<Vec<_>>()
    };
    assert_eq!(kinds(&again), kinds(&full));
    assert_eq!(again.branches.len(), full.branches.len());
    // A step of a branch is refused with the reason.
    let on_branch = full.steps.iter().find(|r| r.branch > 0).unwrap().step + 1;
    let opts = stimshell::study::runner::RunOptions { restart: Some((whole.clone(), Some(on_branch))) };
    let refused = stimshell::study::runner::run_with(&loaded, &tmp("branch"), &mut |_| {}, &opts);
    assert!(matches!(&refused, Err(e) if e.to_string().contains("main path")), "{:?}", refused.err());
}

/// Load stepping on the model of revolution: the shipped dielectric film stepped in voltage
/// counts at every step as many negative eigenvalues (the whole shell's, n ≥ 1 twice) as the
/// continuation located crossings below it.
#[test]
fn load_stepping_on_the_model_of_revolution_counts_the_located_crossings() {
    let mut json = shipped::shipped("dielectric_film.json");
    json["model"] = serde_json::json!("axisymmetric");
    let run = |json: &serde_json::Value, tag: &str| {
        let loaded = stimshell::study::parse(&json.to_string(), tag).unwrap();
        let dir = std::env::temp_dir().join(format!("stimshell-film-{tag}-{}", std::process::id()));
        let r = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        r
    };
    let path = run(&json, "continuation");
    let crossings: Vec<(f64, usize)> = path
        .events
        .iter()
        .filter(|e| e.kind == "bifurcation")
        .map(|e| (e.parameter, e.multiplicity.unwrap()))
        .collect();
    assert!(!crossings.is_empty());
    json["solver"] = serde_json::json!({"method": "stepping"});
    json["parameter"]["steps"] = serde_json::json!(10);
    let stepped = run(&json, "stepping");
    assert_eq!(stepped.status, "completed");
    assert_eq!(stepped.steps.len(), 11);
    for s in &stepped.steps {
        let below: usize = crossings.iter().filter(|(p, _)| *p < s.parameter).map(|c| c.1).sum();
        assert_eq!(s.negative_eigenvalues, Some(below), "V = {}", s.parameter);
    }
    assert!(stepped.steps.last().unwrap().negative_eigenvalues > Some(0));
}

/// A linear analysis on the model of revolution (`solver.linear`): the pressurized capsule's
/// cylinder takes the membrane solution less the Koiter bending term of the hoop expansion,
/// w = w_m (1 − t²/(12(1−ν²)R²)) (measured 4e-9 from it; the nonlinear solve adds O(w/R)), and
/// the response is exactly proportional to the load (the reference stiffness, without the
/// pressure's load stiffness).
#[test]
fn a_linear_analysis_on_the_model_of_revolution() {
    let (r, t, nu) = (1.0, 0.01, 0.3);
    let w_exact = 1e-3;
    let pressure = w_exact * t / (r * r * (1.0 - 0.5 * nu));
    let doc = serde_json::json!({
        "name": "capsule_linear", "model": "axisymmetric",
        "geometry": {"type": "capsule", "radius": r, "length": 4.0},
        "discretization": {"degree": 3, "elements": [96, 32]},
        "material": {"young": 1.0, "poisson": nu, "thickness": t},
        "points": {"mid": {"uv": [0.5, 0.0]}},
        "loads": [{"type": "pressure", "value": pressure}],
        "parameter": {"name": "lambda", "path": "load_factor", "start": 0.0, "end": 2.0, "steps": 2},
        "solver": {"linear": true},
        "stability": {"eigenvalues": 0},
        "outputs": [{"name": "w_mid", "type": "displacement", "at": "mid", "component": "x"}]
    });
    let loaded = stimshell::study::parse(&doc.to_string(), "linear").unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-capsule-linear-{}", std::process::id()));
    let run = stimshell::study::runner::run(&loaded, &dir, &mut |_| {}).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(run.status, "completed");
    let w: Vec<f64> = run.steps.iter().map(|s| s.values["w_mid"]).collect();
    let err = w[1] / w_exact - 1.0;
    eprintln!("capsule, linear: w = {w:?}, relative {err:+.3e}");
    let koiter = t * t / (12.0 * (1.0 - nu * nu) * r * r);
    assert!((err + koiter).abs() < 5e-8, "{err:e} vs −{koiter:e}");
    assert!((w[2] / w[1] - 2.0).abs() < 1e-10, "{w:?}");
}

/// Step lines write the families in their order (n = 0, twist, n = 1, 2, … 10), not in the
/// string order of the map ("n=10" before "n=2"), and read back the same.
#[test]
fn step_lines_list_the_families_in_their_order() {
    let labels = ["n=10", "n=2", "twist", "n=0", "n=1"];
    let rec = stimshell::results::StepRecord {
        families: Some(labels.iter().map(|l| (l.to_string(), 0)).collect()),
        family_eigenvalues: Some(labels.iter().map(|l| (l.to_string(), 1.0)).collect()),
        ..Default::default()
    };
    let line = serde_json::to_string(&rec).unwrap();
    for field in ["families", "family_eigenvalues"] {
        let at = line.find(&format!("\"{field}\"")).unwrap();
        let order: Vec<usize> = ["n=0", "twist", "n=1", "n=2", "n=10"]
            .iter()
            .map(|l| line[at..].find(&format!("\"{l}\"")).unwrap())
            .collect();
        assert!(order.windows(2).all(|w| w[0] < w[1]), "{field}: {line}");
    }
    let back: stimshell::results::StepRecord = serde_json::from_str(&line).unwrap();
    assert_eq!(back, rec);
}

/// A clamped spherical cap (R = 1, 40°, E = 1e3, ν = 0.3, t = 0.02) in the model of revolution
/// with a natural curvature `k` (a stimulus constant), a pressure and a dead traction along the
/// axis, as a path problem in the parameter at `pointer`.
fn cap_rate_problem(pointer: &str, p: f64) -> RevolutionProblem {
    let text = format!(
        r#"{{"name": "rate", "model": "axisymmetric",
            "geometry": {{"type": "spherical_cap", "radius": 1.0, "polar_angle_deg": 40.0}},
            "discretization": {{"degree": 3, "elements": [8, 8]}},
            "material": {{"young": 1000.0, "poisson": 0.3, "thickness": 0.02}},
            "constants": {{"k": 0.4}},
            "stimulus": {{"type": "isotropic", "stretch": "1.01 + 0.02*z", "curvature": "k*(1 + 0.3*r)"}},
            "supports": [{{"type": "clamped", "at": "u1"}}],
            "loads": [{{"type": "pressure", "value": -0.5}}, {{"type": "surface_load", "traction": [0.0, 0.0, -0.2]}}],
            "parameter": {{"name": "p", "path": "{pointer}", "start": {p}, "end": {end}, "steps": 1}},
            "outputs": []}}"#,
        end = 1.1 * p
    );
    let loaded = stimshell::study::parse(&text, "rate").unwrap();
    stimshell::model::axisymmetric::study::problem(&loaded, 4).unwrap().0
}

/// The exact ∂R/∂p of the model of revolution (the kernel's contraction of the bound data's
/// rates, the pressure's and dead loads' linear parts) against central differences of the
/// residual rebound at p ± H, at a random state, for the load factor, the thickness, a
/// stimulus constant and Young's modulus; every one exact (none differenced), and the
/// tangent's pass gives the same rate as the residual's.
#[test]
fn revolution_parameter_rate_matches_residual_differences() {
    for (pointer, p) in
        [("load_factor", 1.3), ("/material/thickness", 0.02), ("/constants/k", 0.4), ("/material/young", 1000.0)]
    {
        let mut pr = cap_rate_problem(pointer, p);
        let u: Vec<f64> = random(pr.dim(), 7, 0.01);
        let exact = pr.parameter_derivative(&u, p).unwrap();
        let difference = |pr: &mut RevolutionProblem, h: f64| -> Vec<f64> {
            let (rp, rm) = (pr.residual(&u, p + h).unwrap(), pr.residual(&u, p - h).unwrap());
            rp.iter().zip(&rm).map(|(a, b)| (a - b) / (2.0 * h)).collect()
        };
        let (e3, e4) =
            (relative(&exact, &difference(&mut pr, 1e-3 * p)), relative(&exact, &difference(&mut pr, 1e-4 * p)));
        let costs = pr.costs();
        println!("{pointer}: |rate| {:.3e}, against H = 1e-3 p: {e3:.2e}, 1e-4 p: {e4:.2e}", norm(&exact));
        assert_eq!((costs.rates_exact, costs.rates_differenced), (1, 0), "{pointer}");
        // Measured: at most 8.9e-11 (thickness, H = 1e-4 p; 8.9e-9 at 1e-3 p, the difference's
        // O(H²)), the constant k 2.8e-10 at H = 1e-3 p (round-off of the smaller step's 4.8e-9).
        assert!(e3.min(e4) < 3e-9, "{pointer}: exact rate off the differences by {e3:.2e}, {e4:.2e}");
        if pointer == "/material/thickness" {
            assert!((50.0..200.0).contains(&(e3 / e4)), "{pointer}: the error is not the difference's O(H²)");
        }
        let v: Vec<f64> = random(pr.dim(), 11, 0.01);
        pr.factorize(&v, p).unwrap();
        let in_tangent_pass = pr.parameter_derivative(&v, p).unwrap();
        let fresh = cap_rate_problem(pointer, p).parameter_derivative(&v, p).unwrap();
        assert!(relative(&in_tangent_pass, &fresh) < 1e-14, "{pointer}: tangent pass's rate differs");
    }
}

/// Under volume control with the target's ratio as the parameter the bound data's rates do
/// not carry ∂R/∂p (the constraint moves): it is differenced, said in the counts, and agrees
/// with a difference of its own residuals.
#[test]
fn revolution_rate_of_a_moving_volume_target_is_differenced() {
    let text = r#"{"name": "rate", "model": "axisymmetric",
        "geometry": {"type": "spherical_cap", "radius": 1.0, "polar_angle_deg": 180.0},
        "discretization": {"degree": 3, "elements": [8, 8]},
        "material": {"young": 1000.0, "poisson": 0.3, "thickness": 0.02},
        "loads": [{"type": "volume", "ratio": 0.9}],
        "parameter": {"name": "ratio", "path": "/loads/0/ratio", "start": 0.9, "end": 0.8, "steps": 1},
        "outputs": []}"#;
    let loaded = stimshell::study::parse(text, "rate").unwrap();
    let mut pr = stimshell::model::axisymmetric::study::problem(&loaded, 4).unwrap().0;
    let u: Vec<f64> = random(pr.dim(), 3, 0.01);
    let rate = pr.parameter_derivative(&u, 0.9).unwrap();
    let costs = pr.costs();
    assert_eq!((costs.rates_exact, costs.rates_differenced), (0, 1));
    // Only the constraint's row −scale (V − ratio V₀) moves: its rate is scale V₀, with
    // scale = E t / R² (`VolumeTarget::scale`) and V₀ = 4πR³/3 (measured 7.8e-12 relative:
    // the difference's round-off on the exact rational sphere).
    let moved = rate.iter().take(rate.len() - 1).fold(0.0f64, |m, x| m.max(x.abs()));
    let (last, expected) = (*rate.last().unwrap(), 1000.0 * 0.02 * 4.0 * PI / 3.0);
    println!(
        "constraint rate {last:.9e} against {expected:.9e} ({:.1e}), largest other {moved:.2e}",
        last / expected - 1.0
    );
    assert!((last - expected).abs() < 1e-10 * expected && moved == 0.0, "constraint rate {last:e}, others {moved:e}");
}

/// Every family's eigenvalue nearest zero in the step records (the dense problem for families
/// of up to 32 unknowns, shift-invert with the family's Gram matrix above) against two
/// references computed here from the family's operator and Gram matrix: the dense generalized
/// problem (Cholesky of M, symmetric eigenvalues of L⁻¹KL⁻ᵀ) and ARPACK's shift-invert on the
/// operator's own LDLᵀ. The dielectric film on 8 meridian elements (families of 17–27
/// unknowns: the dense path) and the annulus on 16 (57 and more: ARPACK), each at two
/// parameter values and a smooth non-equilibrium state. Measured: 7.4e-10 relative at worst
/// against either (the film's n = 2 at 20 kV, ω = 0.06 against ‖K‖ ~ 10⁴: round-off of the
/// nearly singular family); bound 7e-9. The six inverse-iteration steps used before were off
/// by 4.4e-2 there (the film's n = 3 at 20 kV, whose next eigenvalue is −1.6 times the nearest).
#[test]
fn family_eigenvalues_are_the_nearest_of_the_dense_generalized_problem() {
    use nalgebra::DMatrix;
    let mut worst = 0.0f64;
    for (name, elements) in [("dielectric_film", [8usize, 16usize]), ("annulus_critical_thickness", [16, 32])] {
        let loaded = stimshell::study::load(std::path::Path::new(&format!("studies/{name}.json"))).unwrap();
        let mut json = loaded.json.clone();
        json["model"] = serde_json::json!("axisymmetric");
        json["supports"] = serde_json::json!([]);
        json["discretization"]["elements"] = serde_json::json!(elements);
        let loaded = stimshell::study::parse(&json.to_string(), name).unwrap();
        let (mut pr, _) = stimshell::model::axisymmetric::study::problem(&loaded, elements[1] / 2).unwrap();
        let n = pr.dim();
        let (p0, p1) = (json["parameter"]["start"].as_f64().unwrap(), json["parameter"]["end"].as_f64().unwrap());
        for p in [p0 + 0.5 * (p1 - p0), p0 + 0.8 * (p1 - p0)] {
            let u: Vec<f64> = (0..n).map(|i| 1e-4 * (0.7 * i as f64).sin()).collect();
            let spectrum = pr.spectrum(&u, p).unwrap();
            let operators = pr.family_operators(&u, p).unwrap();
            let patterns = pr.family_patterns();
            for (((family, _, reported), (f, k)), pattern) in spectrum.iter().zip(&operators).zip(patterns).skip(1) {
                assert_eq!(family, f);
                let d = pr.model.discrete(*family).unwrap();
                let (kd, md) = (pattern.to_dense(k), d.pattern.to_dense(&pr.model.gram(&d)));
                let m = kd.len();
                let l = DMatrix::from_fn(m, m, |i, j| md[i][j]).cholesky().unwrap().l();
                let li = l.try_inverse().unwrap();
                let a = &li * DMatrix::from_fn(m, m, |i, j| kd[i][j]) * li.transpose();
                let eig = ((&a + a.transpose()) * 0.5).symmetric_eigen();
                let exact = eig.eigenvalues.iter().copied().min_by(|x, y| x.abs().total_cmp(&y.abs())).unwrap();
                // ARPACK on the operator's LDLᵀ, with the spectral scale of the reference tangent
                // (max |K_ii| of n = 0 at zero displacement is not needed for a 1-value solve: 1).
                let mut solver = LdltSolver::new(pattern).unwrap();
                solver.factorize(pattern, k).unwrap();
                let gram = pr.model.gram(&d);
                let lanczos = stimshell::path::stability::shifted_eigenpairs(
                    m,
                    (0.0, 1.0),
                    stimshell_arpack::Which::LargestMagnitude,
                    1,
                    None,
                    &mut |x| solver.solve_in_place(x),
                    &mut |x, y| d.pattern.mul_vec(&gram, x, y),
                )
                .unwrap()
                .values[0];
                assert!(
                    (lanczos - exact).abs() <= 7e-9 * exact.abs(),
                    "{name} at {p}: the references {lanczos} {exact}"
                );
                worst =
                    worst.max((reported - exact).abs() / exact.abs()).max((reported - lanczos).abs() / lanczos.abs());
                assert!(
                    (reported - lanczos).abs() <= 7e-9 * lanczos.abs(),
                    "{name} at {p}, {}: {reported} against ARPACK's {lanczos}",
                    family.label()
                );
                assert!(
                    (reported - exact).abs() <= 7e-9 * exact.abs(),
                    "{name} at {p}, {}: {reported} against {exact}",
                    family.label()
                );
            }
        }
    }
    eprintln!("family eigenvalues against the dense problem and ARPACK: {worst:.2e} relative at worst");
}
