//! Stability of an equilibrium (THEORY §5): the lowest eigenvalues of the second variation,
//! `K_T φ = ω M φ` with M the L² Gram matrix of the displacement basis, by ARPACK in
//! shift-invert mode around σ = 0 reusing the tangent's own factorization. The count of
//! negative eigenvalues comes from the LDLᵀ inertia (Sylvester) and needs no eigen-solve.

use crate::path::problem::{Factorization, Problem};
use stimshell_arpack::{eigs_shift_invert_which, ArpackError, Eigenpairs, Options, Which};

/// The lowest eigenvalues (nearest zero) of the tangent at a state.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// Eigenvalues ω nearest 0, ascending (N/m³ for displacements with M in m²).
    pub values: Vec<f64>,
    /// The eigenvector of the first value (a warm start for the next step).
    pub first_vector: Vec<f64>,
    /// Operator applications ARPACK needed (one triangular solve pair each).
    pub solves: usize,
}

/// The `k` eigenvalues of `K(u, p) φ = ω M φ` that tell the stability of a state: its m negative
/// eigenvalues (m from the LDLᵀ inertia; the min(m, k) nearest zero) and then the smallest
/// positive ones, ascending — so the count of negative values recorded is min(m, k) and agrees
/// with the inertia. (The k eigenvalues nearest zero alone can miss a negative one farther from
/// zero than k positive ones.) Factorizes K at (u, p) itself (the caller's factorization
/// afterwards is of this state, shifted where K is singular). Where K is singular to machine
/// precision (a located critical point) the shift-invert is about σ = −10³ε·(spectral scale)
/// instead of 0: above the round-off of the zero eigenvalue, far below the others. `warm` is a
/// start vector.
pub fn lowest_eigenvalues<P: Problem>(
    pr: &mut P,
    u: &[f64],
    p: f64,
    k: usize,
    warm: Option<&[f64]>,
) -> Result<Spectrum, String> {
    let n = pr.dim();
    if k == 0 || n < k + 2 {
        return Err(format!("{k} eigenvalues need at least {} unknowns, the model has {n}", k + 2));
    }
    if let Some(bad) = u.iter().find(|x| !x.is_finite()) {
        return Err(format!("the state is not finite ({bad})"));
    }
    let (sigma, f) = crate::path::problem::factorize_or_shifted(pr, u, p).map_err(|e| e.to_string())?;
    let warm = warm.filter(|w| w.len() == n && w.iter().any(|x| *x != 0.0));
    let below = f.inertia.negative;
    let negative = below.min(k);
    let mut values = Vec::with_capacity(k);
    let mut vectors = Vec::with_capacity(k);
    let mut solves = 0;
    let parts = [(Which::SmallestAlgebraic, negative), (Which::LargestAlgebraic, k - negative)];
    for (which, count) in parts.into_iter().filter(|(_, c)| *c > 0) {
        // Without negative eigenvalues the k just above σ are the k nearest it: one solve.
        let which = if below == 0 { Which::LargestMagnitude } else { which };
        let pairs = shifted_pairs(pr, &f, sigma, which, count, warm)?;
        solves += pairs.op_applications;
        values.extend(pairs.values);
        vectors.extend(pairs.vectors);
    }
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let nearest = order.iter().copied().min_by(|&a, &b| values[a].abs().total_cmp(&values[b].abs()));
    let first_vector = nearest.map(|i| vectors[i].clone()).unwrap_or_default();
    Ok(Spectrum { values: order.iter().map(|&i| values[i]).collect(), first_vector, solves })
}

/// The negative eigenvalue of `K φ = ω M φ` nearest zero and its mode, with the factorization
/// `f` of K (σ = 0; its inertia must count at least one negative eigenvalue): the most negative
/// θ = 1/ω. Where an eigenvalue crosses zero inside a step this is the crossing one at the end
/// where it is negative; the positive eigenvalues nearest zero may be rigid motions held by weak
/// springs.
pub fn negative_nearest_zero<P: Problem>(pr: &P, f: &Factorization) -> Result<(Vec<f64>, f64), String> {
    if f.inertia.negative == 0 {
        return Err("the tangent has no negative eigenvalue".into());
    }
    let mut pairs = shifted_pairs(pr, f, 0.0, Which::SmallestAlgebraic, 1, None)?;
    match (pairs.values.pop(), pairs.vectors.pop()) {
        (Some(omega), Some(phi)) if omega < 0.0 => Ok((phi, omega)),
        (omega, _) => Err(format!("the eigen-solve for the negative eigenvalue nearest zero returned {omega:?}")),
    }
}

/// `count` eigenpairs at the `which` end of θ = 1/(ω − σ) by ARPACK's shift-invert with the
/// factorization `f` of K − σM (see [`shifted_eigenpairs`]).
fn shifted_pairs<P: Problem>(
    pr: &P,
    f: &Factorization,
    sigma: f64,
    which: Which,
    count: usize,
    warm: Option<&[f64]>,
) -> Result<Eigenpairs, String> {
    let s = pr.spectral_scale();
    let deflation = pr.deflation();
    // With a deflation the operator is P (K − σM)⁻¹ Pᵀ on M x (see `Deflation`).
    let mut solve = |x: &mut [f64]| {
        if let Some(d) = deflation {
            d.project_dual(x);
        }
        pr.solve(f, x);
        if let Some(d) = deflation {
            d.project(x);
        }
    };
    shifted_eigenpairs(pr.dim(), (sigma, s), which, count, warm, &mut solve, &mut |x, y| pr.apply_mass(x, y))
}

/// `count` eigenpairs of K φ = ω M φ (n unknowns) at the `which` end of θ = 1/(ω − σ) by
/// ARPACK's shift-invert, with `solve` applying (K − σM)⁻¹ in place and `mass` M. ARPACK sees
/// K/s with s = `scale` (the spectral scale), so that its Lanczos values are O(1) whatever the
/// units (a modulus of 1e-200 Pa would otherwise drive LAPACK's scaling out of range):
/// (K − σM)⁻¹ = (K/s − (σ/s)M)⁻¹ / s, and the eigenvalues come back times s.
pub fn shifted_eigenpairs(
    n: usize,
    (sigma, scale): (f64, f64),
    which: Which,
    count: usize,
    warm: Option<&[f64]>,
    solve: &mut dyn FnMut(&mut [f64]),
    mass: &mut dyn FnMut(&[f64], &mut [f64]),
) -> Result<Eigenpairs, String> {
    // First a small Lanczos basis, 2·nev + 2 vectors (at least 8), for at most 30 restarts: a
    // warm-started call costs at least ncv operator applications, and with the previous step's
    // vector the restarts are few (roof 24×24, 28 per-step calls for 3 values: 686 applications
    // against 861 with the large basis, the same eigenvalues to 1.3e-13 of their scale). A
    // clustered spectrum (the axially compressed cylinder's pairs) does not converge in it: then
    // max(4·nev + 1, 20) vectors, the basis that always served.
    let base = Options { tol: 1e-10, start: warm.map(|w| w.to_vec()), ..Options::new(count) };
    let small = Options { ncv: Some((2 * count + 2).max(8).min(n)), max_iterations: 30, ..base.clone() };
    let large = Options { ncv: Some((4 * count + 1).max(20).min(n)), ..base };
    let mut applied = 0;
    let mut scaled = |x: &mut [f64]| {
        applied += 1;
        solve(x);
        x.iter_mut().for_each(|v| *v *= scale);
    };
    let first = eigs_shift_invert_which(n, sigma / scale, which, &small, &mut scaled, mass);
    let mut pairs = match first {
        Ok(pairs) => pairs,
        Err(ArpackError::NoConvergence { .. } | ArpackError::NoShifts) => {
            eigs_shift_invert_which(n, sigma / scale, which, &large, &mut scaled, mass).map_err(|e| e.to_string())?
        }
        Err(e) => return Err(e.to_string()),
    };
    // Both attempts' applications (each one triangular solve pair).
    pairs.op_applications = applied;
    pairs.values.iter_mut().for_each(|v| *v *= scale);
    if let Some(bad) = pairs.values.iter().find(|v| !v.is_finite()) {
        return Err(format!("the eigen-solve returned a non-finite eigenvalue ({bad})"));
    }
    Ok(pairs)
}

/// The eigenpair of index `index` (ascending from 0) of K φ = ω M φ, given the factorization of
/// K − σM through `solve` and its count `below` of eigenvalues under σ (its inertia): the
/// `below − index` nearest under σ, or the `index − below + 1` nearest above, by one
/// shift-invert solve ([`shifted_eigenpairs`]); the eigenvector is M-normalized.
pub fn eigenpair_of_index(
    n: usize,
    (sigma, scale): (f64, f64),
    below: usize,
    index: usize,
    solve: &mut dyn FnMut(&mut [f64]),
    mass: &mut dyn FnMut(&[f64], &mut [f64]),
) -> Result<(f64, Vec<f64>), String> {
    let (which, count) = if index < below {
        (Which::SmallestAlgebraic, below - index)
    } else {
        (Which::LargestAlgebraic, index - below + 1)
    };
    if n < count + 2 {
        return Err(format!("eigenvalue {index} needs at least {} unknowns, the class has {n}", count + 2));
    }
    let pairs = shifted_eigenpairs(n, (sigma, scale), which, count, None, solve, mass)?;
    // Under σ the wanted one is the farthest below of those found, above σ the farthest above.
    let pick = |a: &usize, b: &usize| pairs.values[*a].total_cmp(&pairs.values[*b]);
    let k = if index < below { (0..pairs.values.len()).min_by(pick) } else { (0..pairs.values.len()).max_by(pick) };
    let k = k.ok_or("the eigen-solve returned no eigenpair")?;
    Ok((pairs.values[k], pairs.vectors[k].clone()))
}
