//! A shell of revolution as a [`Problem`] of the path drivers: the axisymmetric state in one
//! parameter, with every circumferential family (twist, n = 1..=N) as a side stability class,
//! so that continuation, fold and bifurcation location work on it unchanged and report the
//! non-axisymmetric critical points with their n.

use std::cell::Cell;
use std::time::Instant;

use nalgebra::DMatrix;

use super::fourier::Family;
use super::{Discrete, Rates, RevolutionError, RevolutionModel};
use crate::linalg::{Border, LdltSolver, SymmetricMatrix, SymmetricPattern};
use crate::path::problem::{norm, Factorization, Problem, ProblemError};
use crate::results::Timing;
use crate::shell::Order;

/// Sets the model's bound data ([`super::BoundData`]: thickness, stimulus amount, …) for a
/// parameter value, or says why the value is not admissible.
pub type Setter = Box<dyn FnMut(&mut RevolutionModel, f64) -> Result<(), String>>;

/// How the parameter enters the model.
pub enum Binding {
    /// It is the load factor, which changes nothing else in the model.
    LoadFactor,
    /// It sets the model's bound data.
    Data(Setter),
}

/// A vector with the state (u, p) it was computed at.
struct AtState {
    u: Vec<f64>,
    p: f64,
    value: Vec<f64>,
}

impl AtState {
    fn at(&self, u: &[f64], p: f64) -> Option<&[f64]> {
        (self.p == p && self.u == u).then_some(&self.value[..])
    }
}

/// The factorization held for the solves.
struct Held {
    u: Vec<f64>,
    p: f64,
    outcome: Result<Factorization, String>,
    tangent: SymmetricMatrix,
    /// Under volume control, the constraint's border of the tangent.
    border: Option<Border>,
}

/// A [`RevolutionModel`] with a bound parameter, as a path problem.
pub struct RevolutionProblem {
    /// A linear analysis: every factorization is of the reference stiffness K(0, p) (the
    /// model's `load_stiffness` off).
    pub linear: bool,
    /// The model (its parameter-dependent data are set by the binding).
    pub model: RevolutionModel,
    axisymmetric: Discrete,
    sides: Vec<Discrete>,
    /// The side families' Gram matrices (their eigenvalues' mass).
    grams: Vec<SymmetricMatrix>,
    /// Per side family with at most [`DENSE_FAMILY`] unknowns the inverse of its Gram
    /// matrix's Cholesky factor (dense), for its eigenvalues without ARPACK.
    dense_grams: Vec<Option<DMatrix<f64>>>,
    /// The axisymmetric family's Gram matrix, and a solver of its own for [`RevolutionProblem::spectrum`]
    /// (the path's factorization stays held).
    axisymmetric_gram: SymmetricMatrix,
    axisymmetric_dense: Option<DMatrix<f64>>,
    spectrum_solver: LdltSolver,
    /// The state the side counts were last taken at, and each family's count and eigenvalue
    /// nearest zero (N/m³) there: the drivers count at every accepted point and the recorder
    /// asks again for the same point.
    counted: Option<(Vec<f64>, f64)>,
    counts: Vec<Option<usize>>,
    /// The point Hessians at the counted state: every side family's operator from one kernel
    /// pass.
    hessians: Option<super::PointHessians>,
    nearest: Vec<f64>,
    /// The residual scale by parameter value (the last 16).
    scales: Vec<(f64, f64)>,
    bind: Binding,
    bound: Option<f64>,
    /// The data bound for recent parameter values ([`RevolutionProblem::set`]).
    cache: Vec<(f64, super::BoundData)>,
    /// The rates of the bound data at the last parameter value they were asked for.
    rates: Option<(f64, Rates)>,
    /// The last residual and ∂R/∂p by state: the tangent's pass gives both, and the drivers
    /// ask for them at the states they factorize.
    last_residual: Option<AtState>,
    last_rate: Option<AtState>,
    solver: LdltSolver,
    side_solvers: Vec<LdltSolver>,
    held: Option<Held>,
    internal: f64,
    /// Typical parameter step (the range of the study), for the residual scale at zero load.
    step_scale: f64,
    /// max |K_ii| of the axisymmetric family's reference tangent (its mass is the identity):
    /// the scale of its eigenvalues, N/m.
    spectral: f64,
    /// Counts and times of the axisymmetric family's work (solves in cells: `solve` takes
    /// `&self`).
    timing: Timing,
    solves: Cell<usize>,
    solve_s: Cell<f64>,
    /// The family eigenvalues' solves: (solves, operator applications, seconds).
    eigen: Cell<(usize, usize, f64)>,
}

fn recoverable(e: impl std::fmt::Display) -> ProblemError {
    ProblemError::Recoverable(e.to_string())
}

impl RevolutionProblem {
    /// The problem of `model` with the parameter bound by `bind`, the side classes twist and
    /// n = 1..=`waves`, and the parameter range's size `step_scale`.
    pub fn new(model: RevolutionModel, bind: Binding, waves: usize, step_scale: f64) -> Result<Self, RevolutionError> {
        let axisymmetric = model.discrete(Family::Axisymmetric)?;
        let sides: Vec<Discrete> = std::iter::once(Family::Twist)
            .chain((1..=waves).map(Family::Wave))
            .map(|f| model.discrete(f))
            .collect::<Result<_, _>>()?;
        let solver_for = |d: &Discrete| -> Result<LdltSolver, RevolutionError> {
            let mut s = LdltSolver::new(&d.pattern)?;
            // As the patch model: only pivots at round-off of one operation are singular.
            s.set_pivot_tolerance(f64::EPSILON);
            Ok(s)
        };
        let solver = solver_for(&axisymmetric)?;
        let side_solvers = sides.iter().map(solver_for).collect::<Result<_, _>>()?;
        let grams: Vec<SymmetricMatrix> = sides.iter().map(|d| model.gram(d)).collect();
        let dense_grams = sides.iter().zip(&grams).map(|(d, m)| dense_metric(d, m)).collect();
        let (axisymmetric_gram, spectrum_solver) = (model.gram(&axisymmetric), solver_for(&axisymmetric)?);
        let axisymmetric_dense = dense_metric(&axisymmetric, &axisymmetric_gram);
        let spectral = spectral_scale(&model, &axisymmetric)?;
        let timing = Timing { tangent_assemblies: 1, ..Timing::default() };
        Ok(RevolutionProblem {
            grams,
            dense_grams,
            axisymmetric_gram,
            axisymmetric_dense,
            spectrum_solver,
            linear: false,
            counted: None,
            counts: vec![None; sides.len()],
            hessians: None,
            nearest: vec![f64::NAN; sides.len()],
            scales: Vec::new(),
            model,
            axisymmetric,
            sides,
            bind,
            bound: None,
            cache: Vec::new(),
            solver,
            side_solvers,
            held: None,
            rates: None,
            last_residual: None,
            last_rate: None,
            internal: 0.0,
            step_scale: step_scale.abs().max(f64::MIN_POSITIVE),
            spectral,
            timing,
            solves: Cell::new(0),
            solve_s: Cell::new(0.0),
            eigen: Cell::new((0, 0, 0.0)),
        })
    }

    /// Volume control (the model's volume target, which every binding of the study sets): the
    /// unknowns end with the multiplier's `μ = p/scale` ([`super::VolumeTarget`]).
    fn bordered(&self) -> bool {
        self.model.volume.is_some()
    }

    /// The pressure multiplier (Pa) of the path's `u`: zero without volume control.
    pub fn multiplier(&self, u: &[f64]) -> f64 {
        self.model.volume.map_or(0.0, |v| v.scale * u[self.axisymmetric.n_equations])
    }

    /// The coefficients of the axisymmetric state of `u`, the model's multiplier set from it.
    fn state(&mut self, u: &[f64]) -> Vec<f64> {
        self.model.multiplier = self.multiplier(u);
        self.axisymmetric.expand(&u[..self.axisymmetric.n_equations])
    }

    /// The unknowns of the axisymmetric state (r, z per meridian function) of the path's `u`.
    pub fn coefficients(&self, u: &[f64]) -> Vec<f64> {
        self.axisymmetric.expand(&u[..self.axisymmetric.n_equations])
    }

    /// Stretching and bending energy and the pressure's work at (u, p), J.
    pub fn energy_parts(&mut self, u: &[f64], p: f64) -> Result<(f64, f64, f64), String> {
        self.set(p).map_err(|e| e.to_string())?;
        let state = self.state(u);
        let a = self.model.assemble(&self.axisymmetric, &state, Order::Energy).map_err(|e| e.to_string())?;
        Ok((a.strain.stretching, a.strain.bending, a.work))
    }

    /// The coefficients (per function the family's fields) of a mode of side class `class`
    /// given in its unknowns (as [`Problem::side_eigen`] returns it).
    pub fn side_coefficients(&self, class: usize, mode: &[f64]) -> Vec<f64> {
        self.sides[class].expand(mode)
    }

    /// Every family's unstable count and eigenvalue nearest zero (N/m³, with its Gram matrix)
    /// at (u, p), the axisymmetric family first, then the side classes. A family whose
    /// operator is singular to round-off there (the point is its critical point) has no count
    /// and the eigenvalue 0.
    pub fn spectrum(&mut self, u: &[f64], p: f64) -> Result<Vec<(Family, Option<usize>, f64)>, ProblemError> {
        let mut out = Vec::with_capacity(self.sides.len() + 1);
        let own = match self.held_spectrum(u, p) {
            Some(held) => {
                self.timing.factorizations_reused += 1;
                held
            }
            None => {
                self.set(p)?;
                let state = self.state(u);
                let t = Instant::now();
                let a = self.model.assemble(&self.axisymmetric, &state, Order::Tangent).map_err(recoverable)?;
                self.timing.assembly_s += t.elapsed().as_secs_f64();
                self.timing.tangent_assemblies += 1;
                self.own_spectrum(&a)
            }
        };
        out.push(match own {
            Some((i, nearest)) => (Family::Axisymmetric, Some(i.negative), nearest),
            None => (Family::Axisymmetric, None, 0.0),
        });
        for class in 0..self.sides.len() {
            out.push(match self.side_count(u, p, class) {
                Ok(n) => (self.sides[class].family, Some(n), self.nearest[class]),
                Err(ProblemError::Recoverable(_)) => (self.sides[class].family, None, 0.0),
                Err(e) => return Err(e),
            });
        }
        Ok(out)
    }

    /// [`RevolutionProblem::own_spectrum`] from the path's factorization where it holds (u, p)
    /// (a path factorizes every point it accepts): no second assembly and factorization of
    /// the same tangent. None where it holds another state; Some(None) where it is singular.
    #[allow(clippy::option_option)]
    fn held_spectrum(&self, u: &[f64], p: f64) -> Option<Option<(crate::linalg::Inertia, f64)>> {
        let h = self.held.as_ref().filter(|h| !self.linear && h.p == p && h.u == u)?;
        let Ok(f) = &h.outcome else { return Some(None) };
        let (d, solver) = (&self.axisymmetric, &self.solver);
        let nearest = match &h.border {
            None => self.own_nearest(&h.tangent, solver),
            Some(b) => nearest_eigenvalue(d, &self.axisymmetric_gram, (self.spectral, &self.eigen), &|x| {
                constrained_solve(b, solver, x)
            }),
        };
        Some(Some((f.inertia, nearest)))
    }

    /// The axisymmetric family's inertia and eigenvalue nearest zero from its assembled tangent
    /// `a`, factorized in the spectrum's own solver: under volume control those of the second
    /// variation on the constraint's tangent space. None where the operator is singular.
    fn own_spectrum(&mut self, a: &super::Assembled) -> Option<(crate::linalg::Inertia, f64)> {
        let t = Instant::now();
        let i = self.spectrum_solver.factorize(&self.axisymmetric.pattern, a.operator.as_ref().expect("tangent order"));
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        self.timing.factorizations += 1;
        let i = i.ok()?;
        let (d, solver) = (&self.axisymmetric, &self.spectrum_solver);
        let Some(volume) = self.model.volume else {
            return Some((i, self.own_nearest(a.operator.as_ref().expect("tangent order"), solver)));
        };
        let b = border(a, solver, volume)?;
        let constrained = |x: &mut [f64]| constrained_solve(&b, solver, x);
        Some((
            b.constrained(i),
            nearest_eigenvalue(d, &self.axisymmetric_gram, (self.spectral, &self.eigen), &constrained),
        ))
    }

    /// The eigenvalue nearest zero of every side family at the last count of each (N/m³, of
    /// K φ = ω M φ with the family's Gram matrix M), in the order of [`Problem::side_classes`].
    pub fn nearest_eigenvalues(&self) -> &[f64] {
        &self.nearest
    }

    /// The axisymmetric family's eigenvalue nearest zero without a constraint, its operator `k`
    /// factorized in `solver`.
    fn own_nearest(&self, k: &SymmetricMatrix, solver: &LdltSolver) -> f64 {
        let d = &self.axisymmetric;
        match &self.axisymmetric_dense {
            Some(linv) => dense_nearest(d, k, linv, &self.eigen),
            None => nearest_eigenvalue(d, &self.axisymmetric_gram, (self.spectral, &self.eigen), &|b| {
                solver.solve_in_place(b)
            }),
        }
    }

    /// Side family `class`'s eigenvalue nearest zero, its operator `k` factorized in its solver.
    fn side_nearest(&self, class: usize, k: &SymmetricMatrix) -> f64 {
        let (d, solver) = (&self.sides[class], &self.side_solvers[class]);
        match &self.dense_grams[class] {
            Some(linv) => dense_nearest(d, k, linv, &self.eigen),
            None => {
                nearest_eigenvalue(d, &self.grams[class], (self.spectral, &self.eigen), &|b| solver.solve_in_place(b))
            }
        }
    }

    /// Every family's operator at (u, p) with its family: the axisymmetric family first, then
    /// the side classes, as [`RevolutionProblem::family_patterns`] (for the linear buckling
    /// estimate of every family).
    pub fn family_operators(&mut self, u: &[f64], p: f64) -> Result<Vec<(Family, SymmetricMatrix)>, String> {
        self.set(p).map_err(|e| e.to_string())?;
        let state = self.state(u);
        std::iter::once(&self.axisymmetric)
            .chain(&self.sides)
            .map(|d| {
                let a = self.model.assemble(d, &state, Order::Tangent).map_err(|e| e.to_string())?;
                Ok((d.family, a.operator.expect("tangent order")))
            })
            .collect()
    }

    /// Every family's operator pattern, in the order of [`RevolutionProblem::family_operators`].
    pub fn family_patterns(&self) -> Vec<&SymmetricPattern> {
        std::iter::once(&self.axisymmetric).chain(&self.sides).map(|d| &d.pattern).collect()
    }

    /// Binds the parameter value p to the model.
    pub fn set_parameter(&mut self, p: f64) -> Result<(), String> {
        self.set(p).map_err(|e| e.to_string())
    }

    /// The side classes' families, in the order of [`Problem::side_classes`].
    pub fn side_families(&self) -> Vec<Family> {
        self.sides.iter().map(|d| d.family).collect()
    }

    /// The counts and times of the work so far: the axisymmetric family's assemblies,
    /// factorizations and solves, the side families' kernel passes and factorizations, and
    /// every family eigenvalue's solve.
    pub fn costs(&self) -> Timing {
        let (eigen_solves, eigen_operator_applications, eigen_s) = self.eigen.get();
        Timing {
            solves: self.solves.get(),
            solve_s: self.solve_s.get(),
            eigen_solves,
            eigen_operator_applications,
            eigen_s,
            ..self.timing.clone()
        }
    }

    /// Binds the parameter to `p`. The path solvers alternate between a few values (p ± h for
    /// ∂R/∂p, then p): the data bound for the last three are kept and swapped back in instead
    /// of binding again (a binding sets the value on the study, validates it and evaluates what
    /// the parameter feeds: sections, natural forms or loads).
    fn set(&mut self, p: f64) -> Result<(), ProblemError> {
        if self.bound == Some(p) {
            return Ok(());
        }
        let bind = match &mut self.bind {
            Binding::LoadFactor => {
                self.model.load_factor = p;
                self.bound = Some(p);
                return Ok(());
            }
            Binding::Data(bind) => bind,
        };
        let previous = match self.cache.iter().position(|(q, _)| *q == p) {
            Some(i) => {
                let (_, data) = self.cache.remove(i);
                let old = self.model.swap_bound_data(data);
                self.bound.map(|b| (b, old))
            }
            None => {
                let old = self.bound.map(|b| (b, self.model.bound_data()));
                if let Err(m) = bind(&mut self.model, p) {
                    // A failed binding may have set part of the data: restore the bound value's.
                    if let Some((_, data)) = old {
                        self.model.swap_bound_data(data);
                    }
                    return Err(ProblemError::Recoverable(format!("at p = {p}: {m}")));
                }
                old
            }
        };
        self.cache.extend(previous);
        if self.cache.len() > 3 {
            self.cache.remove(0);
        }
        self.bound = Some(p);
        Ok(())
    }

    /// The rates of the bound data at p ([`Rates`]): the load factor's loads, or central
    /// differences of the data bound at p ± h (no assembly). None where a binding at p ± h
    /// fails (next to the end of a field's range) or the volume target moves with p.
    fn exact_rates(&mut self, p: f64) -> Option<Rates> {
        if let Some((_, r)) = self.rates.as_ref().filter(|(q, _)| *q == p) {
            return Some(r.clone());
        }
        let rates = match self.bind {
            Binding::LoadFactor => Some(Rates::of_load_factor(&self.model)),
            Binding::Data(_) => {
                let h = 1e-6 * p.abs().max(self.step_scale);
                let minus = self.set(p - h).ok().map(|_| self.model.bound_data());
                let plus = self.set(p + h).ok().map(|_| self.model.bound_data());
                self.set(p).ok()?;
                Rates::central(&minus?, &plus?, h)
            }
        };
        self.rates = rates.clone().map(|r| (p, r));
        rates
    }

    /// The residual (and with `rates` ∂R/∂p) at (u, p) in one pass, counted and kept by state.
    fn residual_pass(&mut self, u: &[f64], p: f64, rates: Option<&Rates>) -> Result<Vec<f64>, ProblemError> {
        self.set(p)?;
        let state = self.state(u);
        let t = Instant::now();
        let a =
            self.model.assemble_with_rate(&self.axisymmetric, &state, Order::Residual, rates).map_err(recoverable)?;
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        self.timing.residual_evaluations += 1;
        Ok(self.keep_pass(u, p, &a))
    }

    /// Keeps what an assembly pass at (u, p) gave besides its operator: the internal force
    /// norm, the residual (under volume control with the constraint's row) and the exact rate;
    /// returns the residual.
    fn keep_pass(&mut self, u: &[f64], p: f64, a: &super::Assembled) -> Vec<f64> {
        self.internal = norm(&a.magnitude);
        if let Some(rate) = &a.rate {
            self.keep_rate(u, p, rate.clone());
        }
        let mut r = a.residual.clone();
        if let Some(v) = self.model.volume {
            r.push(-v.scale * (a.volume - v.volume));
        }
        self.last_residual = Some(AtState { u: u.to_vec(), p, value: r.clone() });
        r
    }

    /// Keeps an exact ∂R/∂p of the shell's equations at (u, p), counted; under volume control
    /// with the constraint's rate, zero (its target does not move with p: [`Rates::central`]).
    fn keep_rate(&mut self, u: &[f64], p: f64, mut rate: Vec<f64>) {
        if self.bordered() {
            rate.push(0.0);
        }
        self.timing.rates_exact += 1;
        self.last_rate = Some(AtState { u: u.to_vec(), p, value: rate });
    }

    fn side_operator(&mut self, u: &[f64], p: f64, class: usize) -> Result<SymmetricMatrix, ProblemError> {
        self.set(p)?;
        let state = self.state(u);
        let a = self.model.assemble(&self.sides[class], &state, Order::Tangent).map_err(recoverable)?;
        Ok(a.operator.expect("tangent order"))
    }
}

impl Problem for RevolutionProblem {
    fn dim(&self) -> usize {
        self.axisymmetric.n_equations + self.bordered() as usize
    }

    /// Under volume control the last equation is the constraint `−scale (V − V̄)`.
    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        if let Some(r) = self.last_residual.as_ref().and_then(|r| r.at(u, p)) {
            return Ok(r.to_vec());
        }
        self.residual_pass(u, p, None)
    }

    /// In a linear analysis ([`RevolutionProblem::linear`]) the operator is the reference
    /// stiffness K(0, p) whatever the state.
    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Factorization, ProblemError> {
        let zero;
        let u = if self.linear {
            zero = vec![0.0; u.len()];
            &zero[..]
        } else {
            u
        };
        if let Some(h) = self.held.as_ref().filter(|h| h.p == p && h.u == u) {
            self.timing.factorizations_reused += 1;
            return h.outcome.clone().map_err(ProblemError::Recoverable);
        }
        // The exact rate costs the tangent's pass little more, and the drivers ask for it at
        // most states they factorize (the predictor, the corrector's border, a critical point).
        let rates = if self.linear { None } else { self.exact_rates(p) };
        self.set(p)?;
        let state = self.state(u);
        let t = Instant::now();
        let a = self
            .model
            .assemble_with_rate(&self.axisymmetric, &state, Order::Tangent, rates.as_ref())
            .map_err(recoverable)?;
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        self.timing.tangent_assemblies += 1;
        self.keep_pass(u, p, &a);
        self.timing.factorizations += 1;
        let t = Instant::now();
        let (solver, volume) = (&mut self.solver, self.model.volume);
        let mut border_of = None;
        let outcome = solver
            .factorize(&self.axisymmetric.pattern, a.operator.as_ref().expect("tangent order"))
            .map_err(|e| e.to_string())
            .and_then(|i| match volume.map(|v| border(&a, &*solver, v)) {
                None => Ok(i),
                Some(None) => Err("the volume constraint's bordered tangent is singular".to_string()),
                Some(Some(b)) => Ok(b.constrained(i)).inspect(|_| border_of = Some(b)),
            })
            .map(|i| Factorization::new(i, self.timing.factorizations as u64));
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        let tangent = a.operator.expect("tangent order");
        self.held = Some(Held { u: u.to_vec(), p, outcome: outcome.clone(), tangent, border: border_of });
        outcome.map_err(ProblemError::Recoverable)
    }

    /// Under volume control by block elimination on A's factorization ([`Border`]).
    fn solve(&self, f: &Factorization, b: &mut [f64]) {
        let held = self.held.as_ref().filter(|h| h.outcome.as_ref().ok() == Some(f));
        let held =
            held.unwrap_or_else(|| panic!("solve with factorization {} while the problem holds another", f.serial()));
        let t = Instant::now();
        match &held.border {
            None => self.solver.solve_in_place(b),
            Some(border) => border.solve(b, |x| self.solver.solve_in_place(x)),
        }
        self.solves.set(self.solves.get() + 1);
        self.solve_s.set(self.solve_s.get() + t.elapsed().as_secs_f64());
    }

    fn factorization_at(&self, u: &[f64], p: f64) -> Option<Factorization> {
        self.held.as_ref().filter(|h| h.p == p && h.u == u).and_then(|h| h.outcome.clone().ok())
    }

    fn factorizations(&self) -> usize {
        self.timing.factorizations
    }

    fn residual_evaluations(&self) -> usize {
        self.timing.residual_evaluations
    }

    fn apply_tangent(&self, x: &[f64], y: &mut [f64]) -> bool {
        let Some(h) = &self.held else { return false };
        let pattern = &self.axisymmetric.pattern;
        match &h.border {
            None if self.bordered() => return false,
            None => pattern.mul_vec(&h.tangent, x, y),
            Some(b) => b.apply(x, y, |x, y| pattern.mul_vec(&h.tangent, x, y)),
        }
        true
    }

    /// ‖R(0, p)‖, or where it vanishes the rate a thousandth of the parameter range away.
    /// Computed once per parameter value (one residual pass with the exact rate; the last 16
    /// values are kept).
    fn residual_scale(&mut self, p: f64) -> Result<f64, ProblemError> {
        if let Some((_, scale)) = self.scales.iter().find(|(q, _)| *q == p) {
            return Ok(*scale);
        }
        let zero = vec![0.0; self.dim()];
        // The rate first: its exact pass also gives R(0, p).
        let rate = norm(&self.parameter_derivative(&zero, p)?);
        let load = norm(&self.residual(&zero, p)?);
        let scale = load.max(1e-3 * self.step_scale * rate);
        if self.scales.len() == 16 {
            self.scales.remove(0);
        }
        self.scales.push((p, scale));
        Ok(scale)
    }

    /// Exact in one residual pass from the rates of the bound data ([`Rates`]); where they
    /// do not exist, a central difference of residuals (error O(h²), h = 1e-6 of the
    /// parameter's scale), counted in `rates_differenced`.
    fn parameter_derivative(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        if let Some(rate) = self.last_rate.as_ref().and_then(|r| r.at(u, p)) {
            return Ok(rate.to_vec());
        }
        if let Some(rates) = self.exact_rates(p) {
            self.residual_pass(u, p, Some(&rates))?;
            return Ok(self.last_rate.as_ref().expect("the pass gave the rate").value.clone());
        }
        let h = 1e-6 * p.abs().max(self.step_scale);
        let (rp, rm) = (self.residual(u, p + h)?, self.residual(u, p - h)?);
        self.set(p)?;
        self.timing.rates_differenced += 1;
        Ok(rp.iter().zip(&rm).map(|(a, b)| (a - b) / (2.0 * h)).collect())
    }

    /// The exact rate's pass gives R (`exact_rates`); once a rate had to be
    /// differenced (a moving volume target), no longer.
    fn rate_gives_residual(&self) -> bool {
        self.timing.rates_differenced == 0
    }

    fn length_scale(&self) -> f64 {
        self.model.curve.size()
    }

    fn spectral_scale(&self) -> f64 {
        self.spectral
    }

    fn internal_force_norm(&self) -> f64 {
        self.internal
    }

    /// The identity on the shell's unknowns; under volume control no mass on the multiplier,
    /// so that the drivers' eigenproblems with the bordered tangent are those of the second
    /// variation on the constraint's tangent space.
    fn apply_mass(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
        if self.bordered() {
            y[self.axisymmetric.n_equations] = 0.0;
        }
    }

    /// Under volume control without the multiplier's work: the strain energy at the held volume.
    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        self.set(p)?;
        let state = self.state(u);
        let a = self.model.assemble(&self.axisymmetric, &state, Order::Energy).map_err(recoverable)?;
        Ok(a.strain.total() - a.work)
    }

    fn side_classes(&self) -> Vec<String> {
        self.sides.iter().map(|d| d.family.label()).collect()
    }

    /// The count from the family's LDLᵀ, and its eigenvalue nearest zero with its Gram matrix
    /// (dense or by shift-invert on that LDLᵀ, [`RevolutionProblem::nearest_eigenvalues`]).
    /// The kernel's Hessians are computed once per state for all families.
    fn side_count(&mut self, u: &[f64], p: f64, class: usize) -> Result<usize, ProblemError> {
        if self.counted.as_ref().is_some_and(|(cu, cp)| *cp == p && cu == u) {
            if let Some(n) = self.counts[class] {
                self.timing.factorizations_reused += 1;
                return Ok(n);
            }
        } else {
            self.counted = Some((u.to_vec(), p));
            self.counts.iter_mut().for_each(|c| *c = None);
            self.hessians = None;
        }
        // Counted as the patch model counts its side classes: the kernel's pass for all
        // families as one tangent assembly, each family's factorization as one.
        let t = Instant::now();
        if self.hessians.is_none() {
            self.set(p)?;
            let state = self.state(u);
            self.hessians = Some(self.model.point_hessians(&state).map_err(recoverable)?);
            self.timing.tangent_assemblies += 1;
        }
        let k = self.model.operator(&self.sides[class], self.hessians.as_ref().expect("computed above"));
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let inertia = self.side_solvers[class].factorize(&self.sides[class].pattern, &k);
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        self.timing.factorizations += 1;
        let inertia = inertia.map_err(recoverable)?;
        self.nearest[class] = self.side_nearest(class, &k);
        self.counts[class] = Some(inertia.negative);
        Ok(inertia.negative)
    }

    /// From the dense symmetric eigen-decomposition of the class operator (a meridian's few
    /// hundred unknowns; the identity as Gram matrix, which moves the eigenvalues but not where
    /// they cross zero).
    fn side_eigen(&mut self, u: &[f64], p: f64, class: usize, index: usize) -> Result<(f64, Vec<f64>), ProblemError> {
        let k = self.side_operator(u, p, class)?;
        let dense = self.sides[class].pattern.to_dense(&k);
        let n = dense.len();
        let eig = DMatrix::from_fn(n, n, |i, j| dense[i][j]).symmetric_eigen();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let j = *order.get(index).ok_or_else(|| recoverable(format!("class {class} has {n} eigenvalues")))?;
        Ok((eig.eigenvalues[j], eig.eigenvectors.column(j).iter().copied().collect()))
    }
}

/// max |K_ii| of `d`'s reference tangent (at zero displacement): the scale of the eigenvalues
/// of K φ = ω φ, for round-off shifts and the location errors' floor. An error where it is
/// zero or not finite (a model without stiffness).
fn spectral_scale(model: &RevolutionModel, d: &Discrete) -> Result<f64, RevolutionError> {
    let k = model.assemble(d, &vec![0.0; 2 * model.n_functions()], Order::Tangent)?.operator.expect("tangent order");
    let max = d.pattern.diagonal(&k).iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if max > 0.0 && max.is_finite() {
        Ok(max)
    } else {
        Err(RevolutionError::Invalid(format!(
            "the reference tangent has max |K_ii| = {max:e}: its eigenvalues have no scale"
        )))
    }
}

/// The border `scale·∂V/∂q` of the tangent `a` factorized in `solver` under volume control.
/// The inverse of the volume-bordered tangent `b` on the constraint's tangent space, in place.
fn constrained_solve(b: &Border, solver: &LdltSolver, x: &mut [f64]) {
    let mut full = x.to_vec();
    full.push(0.0);
    b.solve(&mut full, |y| solver.solve_in_place(y));
    x.copy_from_slice(&full[..x.len()]);
}

fn border(a: &super::Assembled, solver: &LdltSolver, volume: super::VolumeTarget) -> Option<Border> {
    let c = a.volume_gradient.iter().map(|g| volume.scale * g).collect();
    Border::new(c, |x| solver.solve_in_place(x))
}

/// Families of at most this many unknowns take their eigenvalues from the dense problem.
const DENSE_FAMILY: usize = 32;

/// For a family of at most [`DENSE_FAMILY`] unknowns, `L⁻¹` of its Gram matrix `M = LLᵀ`
/// (dense; None above, or where M is not positive definite). Also the families too small for
/// ARPACK (under 3 unknowns) take this path.
fn dense_metric(d: &Discrete, m: &SymmetricMatrix) -> Option<DMatrix<f64>> {
    let n = d.n_equations;
    if n == 0 || n > DENSE_FAMILY {
        return None;
    }
    let dense = d.pattern.to_dense(m);
    let l = DMatrix::from_fn(n, n, |i, j| dense[i][j]).cholesky()?.l();
    l.try_inverse()
}

/// ω nearest zero of K φ = ω M φ for a family `d` with operator `k` and `linv` = L⁻¹ of its
/// Gram matrix ([`dense_metric`]): the eigenvalues of `L⁻¹ K L⁻ᵀ`, exact to round-off, and
/// cheaper than an ARPACK call at these sizes (the film on 8 elements: 23 against 38 µs per
/// family); counted as one eigen solve.
fn dense_nearest(d: &Discrete, k: &SymmetricMatrix, linv: &DMatrix<f64>, cost: &Cell<(usize, usize, f64)>) -> f64 {
    let t = Instant::now();
    let dense = d.pattern.to_dense(k);
    let n = dense.len();
    let c = linv * DMatrix::from_fn(n, n, |i, j| dense[i][j]) * linv.transpose();
    let values = ((&c + c.transpose()) * 0.5).symmetric_eigenvalues();
    let nearest = values.iter().copied().min_by(|a, b| a.abs().total_cmp(&b.abs())).unwrap_or(f64::NAN);
    let (solves, applications, seconds) = cost.get();
    cost.set((solves + 1, applications, seconds + t.elapsed().as_secs_f64()));
    nearest
}

/// ω nearest zero of K φ = ω M φ for a family `d` with Gram matrix `m` and `solve` applying
/// K⁻¹ in place (under a constraint the inverse on its tangent space, and ω the constrained
/// operator's): ARPACK's shift-invert about 0 for the largest |θ| = 1/|ω|, to its tolerance, on
/// K/`scale` (the spectral scale), its work added to `cost`. Six steps of inverse iteration,
/// used before, were off by up to 4 % where the next eigenvalue is close (the film's n = 3
/// family at 20 kV: ω₂/ω₁ = −1.6);
/// iterating them to a residual of 10⁻¹⁰ with ARPACK where twelve do not reach it was slower
/// than ARPACK alone (the film on 8 elements 10.5 against 9.6 ms). NaN where the family has
/// fewer than 3 unknowns (only under a constraint: others take [`dense_nearest`]) or ARPACK
/// fails: missing from the step record.
fn nearest_eigenvalue(
    d: &Discrete,
    m: &SymmetricMatrix,
    (scale, cost): (f64, &Cell<(usize, usize, f64)>),
    solve: &dyn Fn(&mut [f64]),
) -> f64 {
    let n = d.n_equations;
    if n < 3 {
        return f64::NAN;
    }
    let t = Instant::now();
    let pairs = crate::path::stability::shifted_eigenpairs(
        n,
        (0.0, scale),
        stimshell_arpack::Which::LargestMagnitude,
        1,
        None,
        &mut |x| solve(x),
        &mut |x, y| d.pattern.mul_vec(m, x, y),
    );
    let (solves, applications, seconds) = cost.get();
    let applied = pairs.as_ref().map_or(0, |p| p.op_applications);
    cost.set((solves + 1, applications + applied, seconds + t.elapsed().as_secs_f64()));
    pairs.ok().and_then(|p| p.values.first().copied()).unwrap_or(f64::NAN)
}
