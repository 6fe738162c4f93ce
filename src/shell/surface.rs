//! A surface material given by two-dimensional moduli: stretching by an area modulus χ and a
//! shear modulus μ (N/m), bending in the Helfrich form on the current surface,
//! `W da = [(κ/2)(2H − 2c₀)² + κ_G K] da`, with bending modulus κ and Gaussian modulus κ_G (N·m) and the spontaneous mean curvature c₀
//! (1/m, > 0 bending toward +a₃ like `b_αβ`). Unlike the Koiter bending of a thin plate, whose
//! Gaussian modulus is tied to Poisson's ratio (κ_G = (ν − 1)D), κ_G is free here, and because
//! `∫ K da` is a boundary term (Gauss–Bonnet) it acts only through free edges. A stress-free
//! sphere of curvature c_S in the Koiter form is the Helfrich surface with
//! `c₀ = c_S (1 + κ_G/(2κ))` (THEORY §7; [`spontaneous_of_sphere`]).
//!
//! The kernel calls [`terms`] and [`hessian`] at each point: the energy density is a function of
//! the current metric and curvature alone, so its derivatives with respect to the strains
//! `(ε, κ)` enter the kernel's frame contraction exactly like the resultants of a section.

use super::{Forms, Voigt};
use nalgebra::{Matrix6, Vector6};

/// Helfrich bending moduli of a surface material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Helfrich {
    /// Bending modulus κ, N·m.
    pub bending: f64,
    /// Gaussian modulus κ_G, N·m.
    pub gaussian: f64,
    /// Spontaneous mean curvature c₀, 1/m.
    pub spontaneous: f64,
}

impl Helfrich {
    /// No bending at all (the rate of constant moduli).
    pub fn zero() -> Self {
        Helfrich { bending: 0.0, gaussian: 0.0, spontaneous: 0.0 }
    }

    /// The energy's coefficients `c` in `W √det A = c₁ P² d^(−3/2) + c₂ P d^(−1/2) + c₃ d^(1/2)
    /// + c₄ β d^(−1/2)` with `d = det a`, `P = a^αβ b_αβ d` and `β = det b`.
    fn coefficients(&self) -> [f64; 4] {
        let (k, c) = (self.bending, self.spontaneous);
        [0.5 * k, -2.0 * k * c, 2.0 * k * c * c, self.gaussian]
    }

    /// The coefficients' rates for the moduli's rates `rate` (the same p-derivative of each).
    fn coefficient_rates(&self, rate: &Helfrich) -> [f64; 4] {
        let (k, c, dk, dc) = (self.bending, self.spontaneous, rate.bending, rate.spontaneous);
        [0.5 * dk, -2.0 * (dk * c + k * dc), 2.0 * (dk * c * c + 2.0 * k * c * dc), rate.gaussian]
    }
}

/// The spontaneous curvature c₀ (1/m) of the Helfrich surface that behaves as a shell whose
/// stress-free shape is a sphere of curvature `sphere` (1/m), THEORY §7.
pub fn spontaneous_of_sphere(h: &Helfrich, sphere: f64) -> f64 {
    sphere * (1.0 + h.gaussian / (2.0 * h.bending))
}

/// Energy per reference area (J/m²) and its strain derivatives `n = ∂W/∂ε` (N/m, stress Voigt)
/// and `m = ∂W/∂κ` (N, stress Voigt) at a point of reference forms `reference` and current forms
/// `current`; `κ = B − b` as in the kernel.
pub fn terms(h: &Helfrich, reference: &Forms, current: &Forms) -> (f64, Voigt, Voigt) {
    let p = Point::new(reference, current);
    let (w, g, _) = p.value_gradient(&h.coefficients());
    let ge = p.strain_gradient(&g);
    (w, ge.fixed_rows::<3>(0).into(), ge.fixed_rows::<3>(3).into())
}

/// [`terms`]' `(n, m)` for the rates `rate` of the moduli (per unit of a parameter p).
pub fn rate_terms(h: &Helfrich, rate: &Helfrich, reference: &Forms, current: &Forms) -> (Voigt, Voigt) {
    let p = Point::new(reference, current);
    let ge = p.strain_gradient(&p.value_gradient(&h.coefficient_rates(rate)).1);
    (ge.fixed_rows::<3>(0).into(), ge.fixed_rows::<3>(3).into())
}

/// `∂²W/∂e∂e` for `e = (ε, κ)` (strain Voigt components, 6×6, symmetric).
pub fn hessian(h: &Helfrich, reference: &Forms, current: &Forms) -> Matrix6<f64> {
    let p = Point::new(reference, current);
    let c = h.coefficients();
    let (d, pp, beta) = (p.d, p.p, p.beta);
    let s = 1.0 / p.sa;
    // Second partials of W in (d, P, β).
    let w_dd = s
        * (3.75 * c[0] * pp * pp * d.powf(-3.5) + 0.75 * c[1] * pp * d.powf(-2.5) - 0.25 * c[2] * d.powf(-1.5)
            + 0.75 * c[3] * beta * d.powf(-2.5));
    let w_dp = s * (-3.0 * c[0] * pp * d.powf(-2.5) - 0.5 * c[1] * d.powf(-1.5));
    let w_db = s * (-0.5 * c[3] * d.powf(-1.5));
    let w_pp = s * (2.0 * c[0] * d.powf(-1.5));
    let [w_d, w_p, w_b] = p.value_gradient(&c).2;
    let [gd, gp, gb] = p.gradients();
    let mut hx = w_dd * gd * gd.transpose()
        + w_pp * gp * gp.transpose()
        + w_dp * (gd * gp.transpose() + gp * gd.transpose())
        + w_db * (gd * gb.transpose() + gb * gd.transpose());
    // The Hessians of d, P and β in x = (a₁₁, a₂₂, a₁₂, b₁₁, b₂₂, b₁₂), times W's partials.
    for (i, j, v) in [(0, 1, w_d), (2, 2, -2.0 * w_d), (1, 3, w_p), (0, 4, w_p), (2, 5, -2.0 * w_p)] {
        hx[(i, j)] += v;
        if i != j {
            hx[(j, i)] += v;
        }
    }
    for (i, j, v) in [(3, 4, w_b), (5, 5, -2.0 * w_b)] {
        hx[(i, j)] += v;
        if i != j {
            hx[(j, i)] += v;
        }
    }
    let t = Matrix6::from_diagonal(&STRAIN_TO_FORMS);
    t * hx * t
}

/// `∂x/∂e` for `x = (a₁₁, a₂₂, a₁₂, b₁₁, b₂₂, b₁₂)` and `e = (ε₁₁, ε₂₂, 2ε₁₂, κ₁₁, κ₂₂, 2κ₁₂)`:
/// `a = A + 2ε`, `b = B − κ` (diagonal).
const STRAIN_TO_FORMS: Vector6<f64> = Vector6::new(2.0, 2.0, 1.0, -1.0, -1.0, -0.5);

/// The invariants of a point's current forms that the energy is written in.
struct Point {
    /// Current forms `(a₁₁, a₂₂, a₁₂, b₁₁, b₂₂, b₁₂)`.
    x: [f64; 6],
    /// `det a`.
    d: f64,
    /// `a₂₂ b₁₁ + a₁₁ b₂₂ − 2 a₁₂ b₁₂ = 2H det a`.
    p: f64,
    /// `det b`.
    beta: f64,
    /// `√det A` of the reference (the energy is per reference area).
    sa: f64,
}

impl Point {
    fn new(reference: &Forms, current: &Forms) -> Self {
        let (a, b) = (current.metric, current.curvature);
        let x = [a[0], a[1], a[2], b[0], b[1], b[2]];
        let d = a[0] * a[1] - a[2] * a[2];
        let p = a[1] * b[0] + a[0] * b[1] - 2.0 * a[2] * b[2];
        let beta = b[0] * b[1] - b[2] * b[2];
        Point { x, d, p, beta, sa: reference.jacobian }
    }

    /// The gradients of d, P and β in x.
    fn gradients(&self) -> [Vector6<f64>; 3] {
        let [a11, a22, a12, b11, b22, b12] = self.x;
        [
            Vector6::new(a22, a11, -2.0 * a12, 0.0, 0.0, 0.0),
            Vector6::new(b22, b11, -2.0 * b12, a22, a11, -2.0 * a12),
            Vector6::new(0.0, 0.0, 0.0, b22, b11, -2.0 * b12),
        ]
    }

    /// W per reference area for the coefficients `c`, its gradient in x and its partials in
    /// (d, P, β).
    fn value_gradient(&self, c: &[f64; 4]) -> (f64, Vector6<f64>, [f64; 3]) {
        let (d, p, beta, s) = (self.d, self.p, self.beta, 1.0 / self.sa);
        let (r, r3) = (d.sqrt(), d * d.sqrt());
        let w = s * (c[0] * p * p / r3 + c[1] * p / r + c[2] * r + c[3] * beta / r);
        let w_d = s * (-1.5 * c[0] * p * p / (r3 * d) - 0.5 * c[1] * p / r3 + 0.5 * c[2] / r - 0.5 * c[3] * beta / r3);
        let w_p = s * (2.0 * c[0] * p / r3 + c[1] / r);
        let w_b = s * c[3] / r;
        let [gd, gp, gb] = self.gradients();
        (w, gd * w_d + gp * w_p + gb * w_b, [w_d, w_p, w_b])
    }

    /// A gradient in x as a gradient in the strains e.
    fn strain_gradient(&self, g: &Vector6<f64>) -> Vector6<f64> {
        g.component_mul(&STRAIN_TO_FORMS)
    }
}

/// A surface material: Helfrich bending and isotropic stretching by the area modulus χ and the
/// shear modulus μ (N/m), `W_m = (χ/2)(tr ε)² + μ (ε:ε − ½(tr ε)²)` on the reference metric.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceMaterial {
    /// Bending moduli and spontaneous curvature.
    pub helfrich: Helfrich,
    /// Area (2-D bulk) modulus χ, N/m.
    pub area: f64,
    /// Shear modulus μ, N/m.
    pub shear: f64,
}

impl SurfaceMaterial {
    /// `(χ, μ)` (N/m) of a two-dimensional Young's modulus `young` (N/m) and Poisson's ratio
    /// `poisson` ∈ (−1, 1): `χ = Y/(2(1 − ν))`, `μ = Y/(2(1 + ν))`.
    pub fn moduli_of_young(young: f64, poisson: f64) -> (f64, f64) {
        (young / (2.0 * (1.0 - poisson)), young / (2.0 * (1.0 + poisson)))
    }

    /// The two-dimensional Young's modulus `Y = 4χμ/(χ + μ)`, N/m.
    pub fn young(&self) -> f64 {
        4.0 * self.area * self.shear / (self.area + self.shear)
    }

    /// The section on the reference forms: membrane `A = C(λ = χ − μ, μ)`, no Koiter bending
    /// (`D = 0`), the Helfrich part.
    pub fn section(&self, reference: &Forms) -> super::Section {
        let g = reference.metric_inverse();
        super::Section::with(
            super::elasticity_voigt(&g, self.area - self.shear, self.shear),
            nalgebra::Matrix3::zeros(),
            nalgebra::Matrix3::zeros(),
            Some(self.helfrich),
        )
    }
}
