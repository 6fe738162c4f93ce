//! Linear buckling estimate about the start state: `(K₀ + λ K_G) φ = 0`.

use crate::linalg::{Inertia, LdltSolver, LinalgError, SymmetricMatrix};
use crate::model::axisymmetric::problem::RevolutionProblem;
use crate::model::problem::ShellProblem;
use crate::path::problem::Problem;
use crate::shell::Order;

/// Linear buckling estimate about the start state (the equilibrium u₀ at the parameter's start,
/// solved here from u = 0): `(K₀ + λ K_G) φ = 0` with K₀ the tangent at u₀, and K_G = dK_T/dp
/// along the linear prebuckling path `u = u₀ + λ z`, `K₀ z = −∂R/∂p` (central difference of two
/// tangent assemblies). Returns the smallest positive λ values (parameter increments from the
/// start) and the critical parameter values, and the model's own modes `(λ, φ)` (φ in its
/// unknowns), λ ascending.
pub fn linear_buckling(pr: &mut ShellProblem, count: usize) -> Result<(serde_json::Value, Vec<Mode>), String> {
    let p0 = pr.study.parameter.start;
    let ns = crate::path::solver::NewtonSettings {
        tolerance: pr.study.solver.tolerance,
        max_iterations: pr.study.solver.max_iterations,
    };
    let h = 1e-4 * pr.step_scale;
    let [zero, up, um] = prebuckling(pr, p0, ns, h)?;
    let k_of = |pr: &mut ShellProblem, u: &[f64], p: f64| -> Result<SymmetricMatrix, String> {
        pr.set_parameter(p).map_err(|e| e.to_string())?;
        Ok(pr.model.assemble(u, Order::Tangent).map_err(|e| e.to_string())?.tangent.expect("tangent"))
    };
    let k0 = k_of(pr, &zero, p0)?;
    let kg = difference(k_of(pr, &up, p0 + h)?, k_of(pr, &um, p0 - h)?, h);
    let solver = pr.model.tangent_solver().map_err(|e| e.to_string())?;
    let model = &pr.model;
    let own_op = Operator {
        n: model.n_equations(),
        apply: &|a, x, y| model.apply(a, x, y),
        factorize: &|s, a| model.factorize(s, a),
    };
    let own_modes = modes(&own_op, &k0, kg, count, solver)?;
    let own: Vec<f64> = own_modes.iter().map(|m| m.0).collect();
    // A symmetry-reduced model's other classes: the same K₀ and K_G on their DOF maps.
    let mut classes = Vec::new();
    let labels = pr.side_classes();
    if !labels.is_empty() {
        let full = |u: &[f64]| pr.model.full(u);
        let (f0, fp, fm) = (full(&zero), full(&up), full(&um));
        let k0s = pr.class_tangents_at(&f0, p0)?;
        let kps = pr.class_tangents_at(&fp, p0 + h)?;
        let kms = pr.class_tangents_at(&fm, p0 - h)?;
        for (c, ((k0c, kpc), kmc)) in k0s.into_iter().zip(kps).zip(kms).enumerate() {
            let kgc = difference(kpc, kmc, h);
            let solver = pr.class_solver(c).map_err(|e| e.to_string())?;
            let op = Operator {
                n: pr.class_dim(c),
                apply: &|a, x, y| pr.class_apply(c, a, x, y),
                factorize: &|s, a| pr.class_factorize_with(c, s, a),
            };
            let m = multipliers(&op, &k0c, kgc, count, solver).map_err(|e| format!("class {}: {e}", labels[c]))?;
            classes.push((labels[c].clone(), m));
        }
    }
    pr.set_parameter(p0).map_err(|e| e.to_string())?;
    let mut all: Vec<(f64, Option<&str>)> = own.iter().map(|l| (*l, None)).collect();
    all.extend(classes.iter().flat_map(|(label, m)| m.iter().map(move |l| (*l, Some(label.as_str())))));
    let all = lowest(all, count)
        .ok_or("no buckling for this load direction: K_G does not soften K₀ along any mode (the largest eigenvalue of (−K_G, K₀) is ≤ 0)")?;
    let mut out = serde_json::json!({
        "about_parameter": p0,
        "multipliers": all.iter().map(|a| a.0).collect::<Vec<_>>(),
        "critical_parameters": all.iter().map(|a| p0 + a.0).collect::<Vec<_>>(),
        "method": "(K0 + lambda KG) phi = 0 with KG = dK/dp along the linear prebuckling path (central difference); the largest eigenvalues mu = 1/lambda of (-KG, K0) by ARPACK's regular-inverse mode",
    });
    if !classes.is_empty() {
        let own_label = pr.stability_classes().map(|c| c.0).unwrap_or_default();
        out["classes"] = all.iter().map(|a| a.1.unwrap_or(&own_label).to_string()).collect::<Vec<_>>().into();
        out["per_class"] = std::iter::once((own_label.clone(), own))
            .chain(classes)
            .map(|(label, m)| (label, serde_json::json!(m)))
            .collect::<serde_json::Map<_, _>>()
            .into();
    }
    Ok((out, own_modes))
}

/// The start state u₀ (Newton from u = 0 at p0) and the states u₀ ± h z along the linear
/// prebuckling direction z = −K₀⁻¹ ∂R/∂p, at which K_G is differenced.
fn prebuckling<P: Problem>(
    pr: &mut P,
    p0: f64,
    ns: crate::path::solver::NewtonSettings,
    h: f64,
) -> Result<[Vec<f64>; 3], String> {
    let n = pr.dim();
    let start =
        crate::path::solver::newton(pr, &vec![0.0; n], p0, ns, false).map_err(|e| format!("the start state: {e}"))?;
    let zero = start.u;
    let f = pr.factorize(&zero, p0).map_err(|e| e.to_string())?;
    let mut z = pr.parameter_derivative(&zero, p0).map_err(|e| e.to_string())?;
    pr.solve(&f, &mut z);
    let up: Vec<f64> = zero.iter().zip(&z).map(|(u, x)| u - h * x).collect();
    let um: Vec<f64> = zero.iter().zip(&z).map(|(u, x)| u + h * x).collect();
    Ok([zero, up, um])
}

/// [`linear_buckling`] on the model of revolution: every circumferential family's K₀ and K_G
/// (the axisymmetric state's prebuckling path), the lowest multipliers over the families with
/// their family and multiplicity (a family n ≥ 1 stands for its cosine and sine modes).
pub fn linear_buckling_revolution(
    pr: &mut RevolutionProblem,
    study: &crate::study::Study,
    count: usize,
) -> Result<serde_json::Value, String> {
    let p0 = study.parameter.start;
    let ns = crate::path::solver::NewtonSettings {
        tolerance: study.solver.tolerance,
        max_iterations: study.solver.max_iterations,
    };
    let h = 1e-4 * (study.parameter.end - p0).abs().max(f64::MIN_POSITIVE);
    let [zero, up, um] = prebuckling(pr, p0, ns, h)?;
    let k0s = pr.family_operators(&zero, p0)?;
    let kps = pr.family_operators(&up, p0 + h)?;
    let kms = pr.family_operators(&um, p0 - h)?;
    let patterns: Vec<_> = pr.family_patterns();
    let mut all: Vec<(f64, (String, usize))> = Vec::new();
    for ((((family, k0), (_, kp)), (_, km)), pattern) in k0s.into_iter().zip(kps).zip(kms).zip(patterns) {
        let kg = difference(kp, km, h);
        let solver = LdltSolver::new(pattern).map_err(|e| e.to_string())?;
        let op = Operator {
            n: pattern.n(),
            apply: &|a, x, y| pattern.mul_vec(a, x, y),
            factorize: &|s, a| s.factorize(pattern, a),
        };
        let m = multipliers(&op, &k0, kg, count, solver).map_err(|e| format!("family {}: {e}", family.label()))?;
        let multiplicity = if family.wave_number() > 0 { 2 } else { 1 };
        all.extend(m.into_iter().map(|l| (l, (family.label(), multiplicity))));
    }
    pr.set_parameter(p0)?;
    let all = lowest(all, count).ok_or("no buckling for this load direction: K_G softens no family's operator")?;
    Ok(serde_json::json!({
        "about_parameter": p0,
        "multipliers": all.iter().map(|a| a.0).collect::<Vec<_>>(),
        "critical_parameters": all.iter().map(|a| p0 + a.0).collect::<Vec<_>>(),
        "classes": all.iter().map(|a| a.1 .0.clone()).collect::<Vec<_>>(),
        "multiplicities": all.iter().map(|a| a.1 .1).collect::<Vec<_>>(),
        "method": "(K0 + lambda KG) phi = 0 per circumferential family, KG = dK/dp along the axisymmetric linear prebuckling path (central difference); the largest eigenvalues mu = 1/lambda of (-KG, K0) by ARPACK's regular-inverse mode",
    }))
}

/// The smallest positive multipliers λ of `(K₀ + λ K_G) φ = 0` on `pattern` (at most `count`,
/// ascending; none when K_G softens no mode). (−K_G) φ = μ K₀ φ with K₀ positive definite (a
/// stable start), λ = 1/μ: the smallest positive multipliers are the largest algebraic μ, which
/// ARPACK's regular-inverse mode finds directly (no shift to guess; the most negative μ, a
/// buckling under the reversed load, may dominate in magnitude without hiding them).
fn multipliers(
    op: &Operator,
    k0: &SymmetricMatrix,
    kg: SymmetricMatrix,
    count: usize,
    solver: LdltSolver,
) -> Result<Vec<f64>, String> {
    Ok(modes(op, k0, kg, count, solver)?.into_iter().map(|m| m.0).collect())
}

/// [`multipliers`] with their modes φ (in the operator's unknowns).
fn modes(
    op: &Operator,
    k0: &SymmetricMatrix,
    mut kg: SymmetricMatrix,
    count: usize,
    mut solver: LdltSolver,
) -> Result<Vec<Mode>, String> {
    let n = op.n;
    kg.scale(-1.0);
    solver.set_pivot_tolerance(f64::EPSILON);
    let inertia = (op.factorize)(&mut solver, k0).map_err(|e| format!("K₀ at the start: {e}"))?;
    if inertia.negative > 0 {
        return Err(format!(
            "K₀ at the start has {} negative eigenvalues: the start is unstable, so the linear estimate does not apply",
            inertia.negative
        ));
    }
    let mut opts = stimshell_arpack::Options::new(count.min(n.saturating_sub(2)).max(1));
    opts.ncv = Some((4 * opts.nev + 1).max(20).min(n));
    let pairs = stimshell_arpack::eigs_regular_inverse(
        n,
        stimshell_arpack::Which::LargestAlgebraic,
        &opts,
        &mut |v, w| (op.apply)(&kg, v, w),
        &mut |v| solver.solve_in_place(v),
        &mut |v, w| (op.apply)(k0, v, w),
    )
    .map_err(|e| e.to_string())?;
    Ok(modes_of(pairs))
}

/// A buckling multiplier λ and its mode φ (in the operator's unknowns).
pub type Mode = (f64, Vec<f64>);

/// The positive pairs `(λ = 1/μ, φ)` of ARPACK's `(μ, φ)`, λ ascending.
fn modes_of(pairs: stimshell_arpack::Eigenpairs) -> Vec<Mode> {
    let mut modes: Vec<Mode> =
        pairs.values.into_iter().zip(pairs.vectors).filter(|(m, _)| *m > 0.0).map(|(m, v)| (1.0 / m, v)).collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    modes
}

/// y = A x for a matrix of an operator.
type Apply<'a> = &'a dyn Fn(&SymmetricMatrix, &[f64], &mut [f64]);
/// A matrix of an operator factorized with a solver made for it: its inertia.
type Factorize<'a> = &'a dyn Fn(&mut LdltSolver, &SymmetricMatrix) -> Result<Inertia, LinalgError>;

/// How the matrices of one operator (the model's own, a symmetry class's, a family's) are
/// multiplied and factorized: the model offers these, not its pattern.
struct Operator<'a> {
    /// Unknowns.
    n: usize,
    apply: Apply<'a>,
    factorize: Factorize<'a>,
}

/// K_G = (K(u₀ + hz) − K(u₀ − hz))/(2h), a central difference along the prebuckling path.
fn difference(mut plus: SymmetricMatrix, mut minus: SymmetricMatrix, h: f64) -> SymmetricMatrix {
    plus.scale(0.5 / h);
    minus.scale(-0.5 / h);
    plus.add_assign(&minus);
    plus
}

/// The `count` (at least one) smallest multipliers of `all` (multiplier first), ascending;
/// None when there is none.
fn lowest<T>(mut all: Vec<(f64, T)>, count: usize) -> Option<Vec<(f64, T)>> {
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    all.truncate(count.max(1));
    (!all.is_empty()).then_some(all)
}
