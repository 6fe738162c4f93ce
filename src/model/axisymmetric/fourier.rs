//! The displacement families of a shell of revolution and how each enters the kernel's frame.
//!
//! At θ = 0 the rotating basis (e_r, e_θ, e_z) is the Cartesian one, and the frame of the
//! surface `x = r(s) e_r(θ) + z(s) e_z` is `a₁ = (r', 0, z')`, `a₂ = (0, r, 0)`,
//! `x,11 = (r'', 0, z'')`, `x,22 = (−r, 0, 0)`, `x,12 = (0, r', 0)`. A perturbation
//! `δx = v_r cos nθ e_r + v_θ sin nθ e_θ + v_z cos nθ e_z` (with e_r,θ = e_θ, e_θ,θ = −e_r) has
//! frame components that are each a multiple of cos nθ or of sin nθ; on an axisymmetric state
//! without chirality the energy's Hessian at every θ is the one at θ = 0 in the rotating
//! basis, so the θ-integral of the second variation is exactly `π (Y_cᵀ H Y_c + Y_sᵀ H Y_s)`
//! (the cosine and sine parts) for n ≥ 1, and `2π Y_cᵀ H Y_c` for n = 0. The same table gives
//! the axisymmetric state's own residual and tangent (n = 0, fields v_r, v_z) and the rigid
//! twist family (n = 0, field v_θ, whose components are the sine ones).

use std::f64::consts::PI;

/// Components of the extended frame `z = (x, a₁, a₂, x,11, x,22, x,12)`, 3 each (r, θ, z).
pub const COMPONENTS: usize = 18;

/// Offsets of the six vectors in the extended frame.
pub const X: usize = 0;
/// Offset of a₁.
pub const A1: usize = 3;
/// Offset of a₂.
pub const A2: usize = 6;
/// Offset of x,11.
pub const X11: usize = 9;
/// Offset of x,22.
pub const X22: usize = 12;
/// Offset of x,12.
pub const X12: usize = 15;

/// A displacement field of the meridian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// v_r (m): along e_r.
    Radial,
    /// v_θ (m): along e_θ.
    Circumferential,
    /// v_z (m): along the axis.
    Axial,
}

/// A family of displacements that the second variation about an axisymmetric state decouples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// n = 0 in v_r, v_z: the axisymmetric state itself (the path's unknowns).
    Axisymmetric,
    /// n = 0 in v_θ: twist about the axis.
    Twist,
    /// n ≥ 1: `(v_r cos nθ, v_θ sin nθ, v_z cos nθ)` (the sine family gives the same operator).
    Wave(usize),
}

impl Family {
    /// The fields, in the order of the unknowns of one function.
    pub fn fields(&self) -> &'static [Field] {
        match self {
            Family::Axisymmetric => &[Field::Radial, Field::Axial],
            Family::Twist => &[Field::Circumferential],
            Family::Wave(_) => &[Field::Radial, Field::Circumferential, Field::Axial],
        }
    }

    /// The circumferential wave number n.
    pub fn wave_number(&self) -> usize {
        match self {
            Family::Wave(n) => *n,
            _ => 0,
        }
    }

    /// The θ-integrals `(∫cos² nθ, ∫sin² nθ)` weighting the cosine and sine components (the
    /// twist family's components are the sine ones of the table, with sin → 1).
    pub fn theta_weights(&self) -> (f64, f64) {
        match self {
            Family::Axisymmetric => (2.0 * PI, 0.0),
            Family::Twist => (0.0, 2.0 * PI),
            Family::Wave(_) => (PI, PI),
        }
    }

    /// Its name in results: `n=0`, `twist`, `n=3`.
    pub fn label(&self) -> String {
        match self {
            Family::Axisymmetric => "n=0".into(),
            Family::Twist => "twist".into(),
            Family::Wave(n) => format!("n={n}"),
        }
    }
}

/// Whether extended-frame component k is a cosine one (else sine) in the wave table.
pub const fn is_cosine(k: usize) -> bool {
    let (vector, c) = (k / 3 * 3, k % 3);
    let along_theta = c == 1;
    if vector == A2 || vector == X12 {
        along_theta
    } else {
        !along_theta
    }
}

/// [`is_cosine`] of every extended-frame component.
pub const COSINE: [bool; COMPONENTS] = {
    let mut table = [false; COMPONENTS];
    let mut k = 0;
    while k < COMPONENTS {
        table[k] = is_cosine(k);
        k += 1;
    }
    table
};

/// The entries `(component, derivative order, factor)` of a field's function in the extended
/// frame at wave number n: the component is `factor × N^(order)` for the function N.
pub fn entries(field: Field, n: usize) -> Vec<(usize, usize, f64)> {
    let n = n as f64;
    match field {
        Field::Radial => vec![
            (X, 0, 1.0),
            (A1, 1, 1.0),
            (A2, 0, -n),
            (A2 + 1, 0, 1.0),
            (X11, 2, 1.0),
            (X22, 0, -(n * n + 1.0)),
            (X22 + 1, 0, -2.0 * n),
            (X12, 1, -n),
            (X12 + 1, 1, 1.0),
        ],
        Field::Circumferential => vec![
            (X + 1, 0, 1.0),
            (A1 + 1, 1, 1.0),
            (A2, 0, -1.0),
            (A2 + 1, 0, n),
            (X11 + 1, 2, 1.0),
            (X22, 0, -2.0 * n),
            (X22 + 1, 0, -(1.0 + n * n)),
            (X12, 1, -1.0),
            (X12 + 1, 1, n),
        ],
        Field::Axial => vec![
            (X + 2, 0, 1.0),
            (A1 + 2, 1, 1.0),
            (A2 + 2, 0, -n),
            (X11 + 2, 2, 1.0),
            (X22 + 2, 0, -n * n),
            (X12 + 2, 1, -n),
        ],
    }
    .into_iter()
    .filter(|e| e.2 != 0.0)
    .collect()
}

/// The entries of each of `family`'s fields, in the order of [`Family::fields`].
pub fn table(family: Family) -> Vec<Vec<(usize, usize, f64)>> {
    family.fields().iter().map(|f| entries(*f, family.wave_number())).collect()
}
