//! Running a study: the shell model as a [`Problem`] with the study parameter bound to a JSON
//! pointer (or the load factor), load stepping, outputs and result files.

use crate::continuation::{self, Critical, Point, Settings as ContSettings, Start, State, Stop};
use crate::hermite;
use crate::linalg::{Inertia, LdltSolver};
use crate::model::{Assembled, ModelError, ShellModel};
use crate::output;
use crate::problem::{norm, Problem, ProblemError};
use crate::results::{self, BranchRecord, EventRecord, ResultWriter, StepRecord, Summary, Timing};
use crate::rundir::{self, DirLock, Prefix};
use crate::shell::Order;
use crate::solver::{self, NewtonSettings, SteppingSettings};
use crate::stability;
use crate::states::{Driver, StateFile, StateHeader, StateRecord};
use crate::study::{self, LoadedStudy, Method, Study};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How the stepped parameter enters the study.
#[derive(Clone, Debug, PartialEq)]
pub enum Binding {
    /// It is the load factor.
    LoadFactor,
    /// It replaces the number at this JSON pointer.
    Pointer(String),
}

/// A study's shell model as a nonlinear problem in its parameter.
pub struct ShellProblem {
    /// The model at the last parameter value set.
    pub model: ShellModel,
    /// The study at the last parameter value set.
    pub study: Study,
    json: serde_json::Value,
    binding: Binding,
    parameter: f64,
    /// Typical size of the parameter (|end − start|), for difference steps.
    pub step_scale: f64,
    /// Internal force norm of the last residual (N).
    internal: f64,
    /// The last factorized tangent (for products with K, e.g. iterative refinement).
    tangent: Option<crate::linalg::SymmetricMatrix>,
    /// Recently used configurations by parameter value (oldest first).
    cache: Vec<(f64, crate::model::Configuration, Study)>,
    /// Size of the reference surface (bounding-box diagonal of its Gauss points), m.
    size: f64,
    /// Gram matrix of the unknowns (for eigenvalues; the reference never changes).
    mass: crate::linalg::SymmetricMatrix,
    /// max|K_ii| / max|M_ii| of the reference tangent: the scale of the eigenvalues ω, N/m³.
    spectral: f64,
    solver: LdltSolver,
    /// A second factorization for counts at side points ([`Problem::inertia_elsewhere`]), made
    /// on first use.
    side: Option<LdltSolver>,
    /// The state (u, p, shift σ) of the factorization held in `solver` and its outcome: a
    /// factorization asked for again at the same state is served from it.
    factored: Option<Factored>,
    /// Effective loads by parameter value ([`Problem::residual_scale`]), most recent last.
    loads: Vec<(f64, f64)>,
    /// R(0, 0) and the load vector at u = 0 when R is affine in the parameter (the load
    /// factor without prescribed displacements): every effective load without an assembly.
    affine_load: Option<(Vec<f64>, Vec<f64>)>,
    /// The last residual by state: asked again at the same state (the start of a path after its
    /// effective load, say), it costs no assembly.
    last_residual: Option<LastResidual>,
    /// The last ∂R/∂p by state (u, p): the path driver asks again for the rate at a point whose
    /// tangent it computed.
    rate: Option<(Vec<f64>, f64, Vec<f64>)>,
    /// The reference tangent K(0, p₀) (and its residual), assembled with the problem, until
    /// the first tangent assembly takes or passes it.
    reference: Option<(f64, Assembled)>,
    /// Solves with the factorization (a cell: [`Problem::solve`] takes `&self`).
    solves: std::cell::Cell<usize>,
    /// Time in solves, s.
    solve_s: std::cell::Cell<f64>,
    /// Accumulated costs.
    pub timing: Timing,
}

/// A residual with the state and internal force norm it was assembled at.
struct LastResidual {
    u: Vec<f64>,
    p: f64,
    r: Vec<f64>,
    internal: f64,
}

/// The state of the factorization the solver holds.
struct Factored {
    u: Vec<f64>,
    p: f64,
    sigma: f64,
    outcome: Result<Inertia, String>,
}

fn fatal(e: ModelError) -> ProblemError {
    match e {
        ModelError::Inadmissible(m) => ProblemError::Recoverable(m),
        ModelError::Linalg(e) => ProblemError::Recoverable(e.to_string()),
        e => ProblemError::Fatal(e.to_string()),
    }
}

impl ShellProblem {
    /// Builds the model at the parameter's start value.
    pub fn new(loaded: &LoadedStudy) -> Result<Self, ModelError> {
        let p = &loaded.study.parameter;
        let stepped_support =
            p.path.strip_prefix("/supports/").and_then(|r| r.split('/').next()).and_then(|i| i.parse().ok());
        let (study, lf) = bound_study(&loaded.json, &binding_of(loaded), p.start)?;
        Self::with_model(loaded, ShellModel::new(&study, lf, stepped_support)?)
    }

    /// The problem on `model`, the model [`ShellProblem::new`] would build (as admission
    /// returns it: `crate::admission::admit_model`).
    pub fn with_model(loaded: &LoadedStudy, model: ShellModel) -> Result<Self, ModelError> {
        let p = &loaded.study.parameter;
        let binding = binding_of(loaded);
        let (study, _) = bound_study(&loaded.json, &binding, p.start)?;
        let t = Instant::now();
        let mut solver = LdltSolver::new(&model.pattern)?;
        let symbolic_s = t.elapsed().as_secs_f64();
        // Report a singular tangent only when a pivot is at round-off of a single operation:
        // the path solvers work right next to singular points (folds), where the bordered
        // block elimination stays accurate with a tiny but non-zero pivot.
        solver.set_pivot_tolerance(f64::EPSILON);
        let timing = Timing {
            equations: model.n_equations(),
            elements: model.mesh.elements.len(),
            tangent_nnz: model.pattern.nnz(),
            symbolic_s,
            ..Default::default()
        };
        let step_scale = (p.end - p.start).abs().max(f64::MIN_POSITIVE);
        let mass = model.mass_matrix();
        let size = bounding_diagonal(&model);
        // The reference tangent K(0, p₀) sets the eigenvalue scale and is kept as the first
        // tangent asked for there (a linear analysis's, a path's start from u = 0).
        let t = Instant::now();
        let reference = model.assemble(&vec![0.0; model.n_equations()], Order::Tangent).ok();
        let mut timing = timing;
        timing.assembly_s += t.elapsed().as_secs_f64();
        timing.tangent_assemblies += 1;
        let spectral = reference.as_ref().map_or(1.0, |a| spectral_scale(&model, &mass, a));
        Ok(ShellProblem {
            model,
            study,
            json: loaded.json.clone(),
            binding,
            parameter: p.start,
            step_scale,
            internal: 0.0,
            tangent: None,
            cache: Vec::new(),
            size,
            mass,
            spectral,
            solver,
            side: None,
            factored: None,
            last_residual: reference.as_ref().map(|a| LastResidual {
                u: vec![0.0; a.residual.len()],
                p: p.start,
                r: a.residual.clone(),
                internal: norm(&a.magnitude),
            }),
            loads: Vec::new(),
            affine_load: None,
            rate: None,
            reference: reference.map(|a| (p.start, a)),
            solves: Default::default(),
            solve_s: Default::default(),
            timing,
        })
    }

    /// Sets the parameter, rebuilding the parameter-dependent data when it changed.
    pub fn set_parameter(&mut self, p: f64) -> Result<(), ModelError> {
        if p == self.parameter {
            return Ok(());
        }
        // The load factor changes nothing in the model but the factor itself.
        if self.binding == Binding::LoadFactor {
            self.model.config.load_factor = p;
            self.parameter = p;
            return Ok(());
        }
        // Path solvers alternate between a few values (p ± h for ∂R/∂p, then p): reuse the
        // configurations built for them instead of rebuilding every point's data.
        let (config, study) = match self.cache.iter().position(|c| c.0 == p) {
            Some(i) => {
                let (_, config, study) = self.cache.remove(i);
                (std::mem::replace(&mut self.model.config, config), std::mem::replace(&mut self.study, study))
            }
            None => {
                // Only what the bound field feeds is rebuilt (a stimulus field the natural
                // strains, a material field the sections and natural strains, …).
                let (study, _) = bound_study(&self.json, &self.binding, p)?;
                let Binding::Pointer(ptr) = &self.binding else { unreachable!("handled above") };
                let parts = crate::model::Parts::for_pointer(ptr);
                (self.model.reconfigure_parts(&study, parts)?, std::mem::replace(&mut self.study, study))
            }
        };
        self.cache.push((self.parameter, config, study));
        if self.cache.len() > 3 {
            self.cache.remove(0);
        }
        self.parameter = p;
        Ok(())
    }
}

/// The parameter binding of a study: the load factor, or a JSON pointer.
fn binding_of(loaded: &LoadedStudy) -> Binding {
    let path = &loaded.study.parameter.path;
    if path == "load_factor" {
        Binding::LoadFactor
    } else {
        Binding::Pointer(path.clone())
    }
}

/// max|K_ii| / max|M_ii| of the `reference` tangent at u = 0: the scale of the eigenvalues ω
/// of K φ = ω M φ (N/m³), for shifts that must be small against the spectrum but resolvable.
fn spectral_scale(model: &ShellModel, mass: &crate::linalg::SymmetricMatrix, reference: &Assembled) -> f64 {
    let k = reference.tangent.as_ref().expect("tangent requested");
    let max = |d: Vec<f64>| d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (kd, md) = (max(model.pattern.diagonal(k)), max(model.pattern.diagonal(mass)));
    if kd > 0.0 && md > 0.0 && (kd / md).is_finite() {
        kd / md
    } else {
        1.0
    }
}

/// Diagonal of the bounding box of the reference Gauss points, m.
fn bounding_diagonal(model: &ShellModel) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in &model.mesh.points {
        for k in 0..3 {
            lo[k] = lo[k].min(q.x[k]);
            hi[k] = hi[k].max(q.x[k]);
        }
    }
    (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt()
}

/// dR/dp at p from R at p, p + h and p + 2h (h of either sign); `_why` is the error of the
/// other side, which this replaces.
fn one_sided(r0: Vec<f64>, r1: Vec<f64>, r2: Vec<f64>, h: f64, _why: ProblemError) -> Result<Vec<f64>, ProblemError> {
    Ok((0..r0.len()).map(|i| (-3.0 * r0[i] + 4.0 * r1[i] - r2[i]) / (2.0 * h)).collect())
}

/// The study and load factor at parameter value `p`.
fn bound_study(json: &serde_json::Value, b: &Binding, p: f64) -> Result<(Study, f64), ModelError> {
    Ok(match b {
        Binding::LoadFactor => (study::from_value(json)?, p),
        Binding::Pointer(ptr) => (study::with_value(json, ptr, p)?, 1.0),
    })
}

/// A parameter value the study cannot take (outside a field's range, say) is an inadmissible
/// state: the path driver cuts its step, and stops with this reason if it cannot go on.
fn at_parameter(p: f64) -> impl Fn(ModelError) -> ProblemError {
    move |e| ProblemError::Recoverable(format!("at parameter value {p}: {e}"))
}

impl ShellProblem {
    /// Assembles the tangent at (u, p) and factorizes `K − σM` (σ = 0: K itself), unless the
    /// solver already holds that factorization.
    fn factorize_with_shift(&mut self, u: &[f64], p: f64, sigma: f64) -> Result<Inertia, ProblemError> {
        // A linear analysis has one operator, the reference stiffness K(0, p) (independent of p
        // for the load factor): its solves, inertia and eigenvalues all use that factorization.
        let zero;
        let (u, p) = if self.study.solver.linear {
            zero = vec![0.0; u.len()];
            (&zero[..], if self.affine() { 0.0 } else { p })
        } else {
            (u, p)
        };
        if let Some(f) = self.factored.as_ref().filter(|f| f.p == p && f.sigma == sigma && f.u == u) {
            self.timing.factorizations_reused += 1;
            return f.outcome.clone().map_err(ProblemError::Recoverable);
        }
        self.factored = None;
        let k = self.assemble_tangent(u, p)?;
        let t = Instant::now();
        let factorized = if sigma == 0.0 {
            self.solver.factorize(&self.model.pattern, &k)
        } else {
            let mut shifted = self.mass.clone();
            shifted.scale(-sigma);
            shifted.add_assign(&k);
            self.solver.factorize(&self.model.pattern, &shifted)
        };
        self.tangent = Some(k);
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        self.timing.factorizations += 1;
        self.timing.factor_nnz = self.solver.factor_nnz();
        let outcome = factorized.map_err(|e| e.to_string());
        self.factored = Some(Factored { u: u.to_vec(), p, sigma, outcome: outcome.clone() });
        outcome.map_err(ProblemError::Recoverable)
    }

    /// The tangent at (u, p), timed and counted (the reference tangent, assembled when the
    /// problem was built, if that is the one asked for).
    fn assemble_tangent(&mut self, u: &[f64], p: f64) -> Result<crate::linalg::SymmetricMatrix, ProblemError> {
        self.set_parameter(p).map_err(at_parameter(p))?;
        let reference = self.reference.take().filter(|(p0, _)| *p0 == p && u.iter().all(|x| *x == 0.0));
        let a = match reference {
            Some((_, a)) => a,
            None => {
                let t = Instant::now();
                let a = self.model.assemble(u, Order::Tangent).map_err(fatal)?;
                self.timing.assembly_s += t.elapsed().as_secs_f64();
                self.timing.tangent_assemblies += 1;
                a
            }
        };
        // The same pass gave the residual: a corrector that factorizes first reads it from here.
        let internal = norm(&a.magnitude);
        self.last_residual = Some(LastResidual { u: u.to_vec(), p, r: a.residual, internal });
        Ok(a.tangent.expect("tangent requested"))
    }

    /// ∂R/∂p at (u, p) and whether it is exact (no difference of residuals).
    fn rate(&mut self, u: &[f64], p: f64) -> Result<(Vec<f64>, bool), ProblemError> {
        if self.affine() {
            self.set_parameter(p).map_err(at_parameter(p))?;
            let t = Instant::now();
            let rate = self.model.load_rate(u);
            self.timing.assembly_s += t.elapsed().as_secs_f64();
            return Ok((rate, true));
        }
        let h = 1e-6 * p.abs().max(self.step_scale);
        if let Some(rates) = self.point_rates(p, h) {
            // The kernel's rate in the pass of one residual, from the rates of the point data.
            self.set_parameter(p).map_err(at_parameter(p))?;
            let t = Instant::now();
            let a = self.model.assemble_with_rate(u, Order::Residual, Some(&rates)).map_err(fatal)?;
            self.timing.assembly_s += t.elapsed().as_secs_f64();
            self.timing.residual_evaluations += 1;
            return Ok((a.rate.expect("rates requested"), true));
        }
        let (pa, pb) = (p - h, p + h);
        // A central difference (error O(h²)), or next to the end of the parameter's valid range
        // the one-sided three-point formula (also O(h²)).
        let ra = self.residual(u, pa);
        let rb = self.residual(u, pb);
        let rate = match (ra, rb) {
            (Ok(ra), Ok(rb)) => ra.iter().zip(&rb).map(|(a, b)| (b - a) / (pb - pa)).collect(),
            (Err(e), Ok(rb)) => one_sided(self.residual(u, p)?, rb, self.residual(u, 2.0 * pb - p)?, pb - p, e)?,
            (Ok(ra), Err(e)) => one_sided(self.residual(u, p)?, ra, self.residual(u, 2.0 * pa - p)?, pa - p, e)?,
            (Err(e), _) => return Err(e),
        };
        self.set_parameter(p).map_err(at_parameter(p))?;
        Ok((rate, false))
    }

    /// The rates of the per-point sections and natural strains at p (central differences of the
    /// point data at p ± h, no assembly), when nothing else depends on the parameter.
    fn point_rates(&mut self, p: f64, h: f64) -> Option<crate::model::PointRates> {
        self.set_parameter(p - h).ok()?;
        let minus = self.model.config.clone();
        self.set_parameter(p + h).ok()?;
        crate::model::point_rates(&minus, &self.model.config, h)
    }

    /// R is affine in the parameter: the load factor without prescribed displacements (the
    /// follower loads depend on u, not on the factor).
    fn affine(&self) -> bool {
        self.binding == Binding::LoadFactor && !self.model.config.dofs.prescribes_nonzero()
    }

    /// The effective load ‖R(0, p)‖ and the rate ‖R_p(0, p)‖ at p, N.
    fn load_and_rate(&mut self, p: f64) -> Result<(f64, f64), ProblemError> {
        let zero = vec![0.0; self.dim()];
        if self.affine() {
            if self.affine_load.is_none() {
                let r0 = self.residual(&zero, 0.0)?;
                let f = self.rate(&zero, 0.0)?.0;
                self.affine_load = Some((r0, f));
            }
            let (r0, f) = self.affine_load.as_ref().expect("set above");
            let load = r0.iter().zip(f).map(|(a, b)| (a + p * b).powi(2)).sum::<f64>().sqrt();
            return Ok((load, norm(f)));
        }
        let load = norm(&self.residual(&zero, p)?);
        Ok((load, norm(&self.parameter_derivative(&zero, p)?)))
    }

    /// The counts of work so far (factorizations, assemblies, solves, …) with the solves'
    /// time, which [`Problem::solve`] accumulates in cells.
    pub fn costs(&self) -> Timing {
        let mut t = self.timing.clone();
        t.solves = self.solves.get();
        t.solve_s = self.solve_s.get();
        t
    }
}

impl Problem for ShellProblem {
    fn dim(&self) -> usize {
        self.model.n_equations()
    }

    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        if let Some(last) = self.last_residual.as_ref().filter(|r| r.p == p && r.u == u) {
            self.internal = last.internal;
            return Ok(last.r.clone());
        }
        self.set_parameter(p).map_err(at_parameter(p))?;
        let t = Instant::now();
        let a = self.model.assemble(u, Order::Residual).map_err(fatal)?;
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        self.timing.residual_evaluations += 1;
        self.internal = norm(&a.magnitude);
        self.last_residual = Some(LastResidual { u: u.to_vec(), p, r: a.residual.clone(), internal: self.internal });
        Ok(a.residual)
    }

    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Inertia, ProblemError> {
        self.factorize_with_shift(u, p, 0.0)
    }

    fn factorize_shifted(&mut self, u: &[f64], p: f64, sigma: f64) -> Result<Inertia, ProblemError> {
        self.factorize_with_shift(u, p, sigma)
    }

    fn spectral_scale(&self) -> f64 {
        self.spectral
    }

    fn solve(&self, b: &mut [f64]) {
        let t = Instant::now();
        self.solver.solve_in_place(b);
        self.solve_s.set(self.solve_s.get() + t.elapsed().as_secs_f64());
        self.solves.set(self.solves.get() + 1);
    }

    fn has_factorization(&self, u: &[f64], p: f64) -> bool {
        self.factored.as_ref().is_some_and(|f| f.p == p && f.sigma == 0.0 && f.outcome.is_ok() && f.u == u)
    }

    fn factorizations(&self) -> usize {
        self.timing.factorizations
    }

    fn inertia_elsewhere(&mut self, u: &[f64], p: f64) -> Result<Inertia, ProblemError> {
        if self.factored.as_ref().is_some_and(|f| f.p == p && f.sigma == 0.0 && f.u == u) {
            return self.factorize(u, p);
        }
        if self.side.is_none() {
            let mut side = LdltSolver::new(&self.model.pattern).map_err(|e| ProblemError::Fatal(e.to_string()))?;
            side.set_pivot_tolerance(f64::EPSILON);
            self.side = Some(side);
        }
        let k = self.assemble_tangent(u, p)?;
        let t = Instant::now();
        let side = self.side.as_mut().expect("made above");
        let inertia = side.factorize(&self.model.pattern, &k);
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        self.timing.factorizations += 1;
        inertia.map_err(|e| ProblemError::Recoverable(e.to_string()))
    }

    fn apply_tangent(&self, x: &[f64], y: &mut [f64]) -> bool {
        let Some(k) = &self.tangent else { return false };
        self.model.pattern.mul_vec(k, x, y);
        true
    }

    /// The effective load ‖R(0, p)‖, or — where it vanishes, as at zero load or zero stimulus —
    /// the load a thousandth of the parameter range away, ‖R_p(0, p)‖·|range|/1000, so that the
    /// relative test never measures round-off against round-off. Computed once per parameter
    /// value (without any assembly where R is affine in p).
    fn residual_scale(&mut self, p: f64) -> Result<f64, ProblemError> {
        if let Some((_, scale)) = self.loads.iter().find(|(q, _)| *q == p) {
            return Ok(*scale);
        }
        let (load, rate) = self.load_and_rate(p)?;
        let scale = load.max(1e-3 * self.step_scale * rate);
        if self.loads.len() == 16 {
            self.loads.remove(0);
        }
        self.loads.push((p, scale));
        Ok(scale)
    }

    /// ∂R/∂p at (u, p): the load vector where R is affine in p (exact, no kernel), else a
    /// central difference of residuals; the last rate is kept by state.
    fn parameter_derivative(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        if let Some((_, _, r)) = self.rate.as_ref().filter(|(ru, rp, _)| *rp == p && ru == u) {
            return Ok(r.clone());
        }
        let (rate, exact) = self.rate(u, p)?;
        if exact {
            self.timing.rates_exact += 1;
        } else {
            self.timing.rates_differenced += 1;
        }
        self.rate = Some((u.to_vec(), p, rate.clone()));
        Ok(rate)
    }

    fn internal_force_norm(&self) -> f64 {
        self.internal
    }

    fn length_scale(&self) -> f64 {
        self.size
    }

    fn apply_mass(&self, x: &[f64], y: &mut [f64]) {
        self.model.pattern.mul_vec(&self.mass, x, y);
    }

    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        self.set_parameter(p).map_err(at_parameter(p))?;
        Ok(self.model.assemble(u, Order::Energy).map_err(fatal)?.energy.total())
    }
}

/// Summary of a finished run.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Accepted steps (including located events and targets; a restart's kept steps too).
    pub steps: Vec<StepRecord>,
    /// Located events.
    pub events: Vec<EventRecord>,
    /// Branches (the last line of each id).
    pub branches: Vec<BranchRecord>,
    /// Warnings of the run.
    pub warnings: Vec<String>,
    /// Costs.
    pub timing: Timing,
    /// "completed", or "stopped: REASON" when the main path ended early.
    pub status: String,
}

/// How a run starts.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Continue the run in this directory from its step N (None: its last complete state).
    pub restart: Option<(PathBuf, Option<usize>)>,
}

/// One line of progress.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Parameter name.
    pub name: String,
    /// Parameter value.
    pub parameter: f64,
    /// Step index.
    pub step: usize,
    /// Path step length (continuation) or parameter increment.
    pub ds: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Kind of point.
    pub kind: String,
}

/// Why a run failed before it could record results.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad input: the study, an option or a restart directory (exit code 2).
    #[error("{0}")]
    Input(String),
    /// A failure while running or writing (exit code 1).
    #[error("{0}")]
    Failed(String),
}

impl RunError {
    /// Process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            RunError::Input(_) => 2,
            RunError::Failed(_) => 1,
        }
    }
}

/// Collects the records of a run and streams them to its directory as they are found.
struct Recorder<'a> {
    writer: ResultWriter,
    steps: Vec<StepRecord>,
    events: Vec<EventRecord>,
    /// Every branch line written (a plan, then its end).
    branches: Vec<BranchRecord>,
    warnings: Vec<String>,
    log: &'a mut dyn FnMut(&Progress),
    pname: String,
    /// Branch being recorded and its depth.
    branch: usize,
    depth: usize,
    /// Start vector of the next eigen-solve.
    warm: Option<Vec<f64>>,
    /// Continuous edge rotations at the last recorded state of the path being followed (rad).
    history: Vec<f64>,
    /// The previous step of the branch being recorded (for turning points of outputs).
    previous: Option<usize>,
    /// Branches planned at bifurcations and not yet followed: id → start state.
    plans: BTreeMap<usize, State>,
}

/// Driver state of a continuation point as a state record (step and branch set on recording).
fn continuation_record(pt: &Point) -> StateRecord {
    let s = &pt.state;
    StateRecord {
        driver: Driver::Continuation,
        resumable: matches!(pt.kind, continuation::Kind::Start | continuation::Kind::Regular),
        p: s.p,
        u: s.u.clone(),
        tu: s.tu.clone(),
        tp: s.tp,
        ds: s.ds,
        s: s.s,
        w: s.w,
        steps: s.steps,
        ..Default::default()
    }
}

/// The continuation state of a record.
fn continuation_state(r: &StateRecord) -> State {
    State { u: r.u.clone(), p: r.p, tu: r.tu.clone(), tp: r.tp, ds: r.ds, s: r.s, w: r.w, steps: r.steps }
}

fn kind_name(k: continuation::Kind) -> String {
    serde_json::to_value(k).expect("kinds serialize").as_str().expect("a string").to_string()
}

impl Recorder<'_> {
    fn io<T>(&self, r: std::io::Result<T>) -> Result<T, String> {
        r.map_err(|e| format!("writing results to {}: {e}", self.writer.dir().display()))
    }

    /// Writes a branch line and keeps it.
    fn branch_line(&mut self, b: BranchRecord) -> Result<(), String> {
        let r = self.writer.branch(&b);
        self.io(r)?;
        self.branches.push(b);
        Ok(())
    }

    /// The last line of branch `id`.
    fn branch_of(&self, id: usize) -> Option<&BranchRecord> {
        self.branches.iter().rev().find(|b| b.id == id)
    }

    /// Starts recording branch `id` (its plan, or the main path).
    fn open_branch(&mut self, id: usize) {
        self.branch = id;
        self.depth = self.branch_of(id).map_or(0, |b| b.depth);
        self.previous = None;
        let parent = self.branch_of(id).and_then(|b| b.parent_event);
        (self.log)(&Progress {
            name: self.pname.clone(),
            parameter: f64::NAN,
            step: self.steps.len(),
            ds: 0.0,
            iterations: 0,
            kind: format!("branch {id} from event {}", parent.map_or(-1, |p| p as i64)),
        });
    }

    fn close_branch(&mut self, id: usize, status: &Result<Option<String>, String>) -> Result<(), String> {
        let mut line = self.branch_of(id).cloned().unwrap_or_else(|| main_branch(0));
        line.status = match status {
            Ok(None) => "completed".to_string(),
            Ok(Some(end)) => format!("completed ({end})"),
            Err(e) => format!("stopped: {e}"),
        };
        line.record = self.steps.len();
        self.branch_line(line)
    }

    /// Plans the two branches of a simple bifurcation (event `event`, recorded as step `step`).
    fn plan_branches(&mut self, pt: &Point, event: usize, step: usize, ds: f64) -> Result<(), String> {
        let Some(c) = pt.critical.as_ref().filter(|c| c.multiplicity == 1) else { return Ok(()) };
        for sign in [1.0, -1.0] {
            let Some(state) = continuation::branch_start(&pt.state, &c.mode, sign, ds) else { continue };
            let id = self.branches.iter().map(|b| b.id).max().unwrap_or(0) + 1;
            self.branch_line(BranchRecord {
                id,
                parent_event: Some(event),
                direction: sign,
                depth: self.depth + 1,
                start_step: Some(step),
                status: "planned".into(),
                record: step,
            })?;
            self.plans.insert(id, state);
        }
        Ok(())
    }

    /// Lowest eigenvalues (and the inertia, where the driver did not record it) at the state.
    fn spectrum(&mut self, pr: &mut ShellProblem, state: &StateRecord, rec: &mut StepRecord) {
        if rec.negative_eigenvalues.is_none() {
            match pr.factorize(&state.u, state.p) {
                Ok(i) => {
                    rec.negative_eigenvalues = Some(i.negative);
                    rec.stable = Some(i.negative == 0 && i.zero == 0);
                }
                Err(e) => rec.eigen_error = Some(format!("inertia: {e}")),
            }
        }
        let k = pr.study.stability.eigenvalues;
        if k == 0 {
            return;
        }
        let t = Instant::now();
        let spectrum = stability::lowest_eigenvalues(pr, &state.u, state.p, k, self.warm.as_deref());
        pr.timing.eigen_s += t.elapsed().as_secs_f64();
        pr.timing.eigen_solves += 1;
        match spectrum {
            Ok(s) => {
                pr.timing.eigen_operator_applications += s.solves;
                rec.lowest_eigenvalues = Some(s.values);
                self.warm = Some(s.first_vector);
            }
            Err(e) => rec.eigen_error = Some(e),
        }
    }

    /// Writes a critical mode as control-point displacements (JSON) and as a VTK grid.
    fn write_mode(
        &self,
        pr: &ShellProblem,
        name: &str,
        c: &Critical,
        rec: &StepRecord,
        u: &[f64],
    ) -> Result<(), String> {
        let full = pr.model.config.dofs.expand(&c.mode, 0.0);
        let [nu, nv] = pr.model.mesh.shape();
        let doc = serde_json::json!({
            "kind": rec.kind, "parameter": rec.parameter, "eigenvalue": c.eigenvalue, "alignment": c.alignment,
            "multiplicity": c.multiplicity, "control_net": [nu, nv],
            "note": "displacement of each field control point (index i + n_u j), M-normalized mode",
            "displacements": full.chunks(3).collect::<Vec<_>>(),
        });
        let path = self.writer.dir().join(name);
        std::fs::create_dir_all(path.parent().expect("modes dir")).map_err(|e| e.to_string())?;
        std::fs::write(&path, doc.to_string()).map_err(|e| format!("writing {}: {e}", path.display()))?;
        let state = pr.model.full(u);
        let grid = crate::vtk::grid(&pr.model, 4);
        let vts = path.with_extension("vts");
        crate::vtk::write_vts(&vts, &pr.model, &grid, &state, &[("mode", &full)])
            .map_err(|e| format!("writing {}: {e}", vts.display()))
    }

    /// Energies and outputs at a state; the edge rotations are unwrapped from the path's last
    /// recorded state, so the energy of an edge moment is continuous through any number of turns.
    fn evaluate(&mut self, pr: &mut ShellProblem, state: &mut StateRecord, rec: &mut StepRecord) -> Result<(), String> {
        pr.set_parameter(state.p).map_err(|e| e.to_string())?;
        let mut energy = pr.model.assemble(&state.u, Order::Energy).map_err(|e| e.to_string())?.energy;
        let (rotations, extra_work) = pr.model.unwrapped_edge_rotations(&state.u, &self.history);
        energy.work += extra_work;
        rec.values = output::evaluate(&pr.study, &pr.model, &state.u, &energy)?;
        rec.energy = Some(energy.total());
        rec.stretching_energy = Some(energy.strain.stretching);
        rec.bending_energy = Some(energy.strain.bending);
        state.history = rotations.clone();
        self.history = rotations;
        Ok(())
    }

    /// d(output)/ds along the unit path tangent by a central difference along it, or — at the
    /// edge of the parameter's valid range — the one-sided three-point formula (both O(h²)).
    fn rates(&self, pr: &mut ShellProblem, state: &StateRecord) -> Result<BTreeMap<String, f64>, String> {
        let h = 1e-4 * state.ds.max(f64::MIN_POSITIVE);
        let energies = pr.study.outputs.iter().any(|o| needs_energy(&o.kind));
        let mut at = |t: f64| -> Result<BTreeMap<String, f64>, String> {
            let u: Vec<f64> = state.u.iter().zip(&state.tu).map(|(x, d)| x + t * d).collect();
            pr.set_parameter(state.p + t * state.tp).map_err(|e| e.to_string())?;
            let mut energy = crate::model::EnergyParts::default();
            if energies {
                energy = pr.model.assemble(&u, Order::Energy).map_err(|e| e.to_string())?.energy;
                energy.work += pr.model.unwrapped_edge_rotations(&u, &state.history).1;
            }
            output::evaluate(&pr.study, &pr.model, &u, &energy)
        };
        let combine = |terms: &[(f64, &BTreeMap<String, f64>)]| -> BTreeMap<String, f64> {
            terms[0].1.keys().map(|k| (k.clone(), terms.iter().map(|(c, v)| c * v[k]).sum::<f64>() / h)).collect()
        };
        match (at(h), at(-h)) {
            (Ok(plus), Ok(minus)) => Ok(combine(&[(0.5, &plus), (-0.5, &minus)])),
            (Err(_), Ok(minus)) => {
                let (zero, minus2) = (at(0.0)?, at(-2.0 * h)?);
                Ok(combine(&[(1.5, &zero), (-2.0, &minus), (0.5, &minus2)]))
            }
            (Ok(plus), Err(_)) => {
                let (zero, plus2) = (at(0.0)?, at(2.0 * h)?);
                Ok(combine(&[(-1.5, &zero), (2.0, &plus), (-0.5, &plus2)]))
            }
            (Err(e), Err(_)) => Err(e),
        }
    }

    /// Turning points of outputs between the previous step of the branch and `rec` (a sign
    /// change of d(value)/ds), located by cubic Hermite interpolation in the path length.
    fn turning_points(&mut self, rec: &StepRecord, resolution: &BTreeMap<String, f64>) -> Result<(), String> {
        let Some(a) = self.previous.map(|i| self.steps[i].clone()) else { return Ok(()) };
        let (Some(sa), Some(sb), Some(pa), Some(pb)) = (a.arclength, rec.arclength, a.dp_ds, rec.dp_ds) else {
            return Ok(());
        };
        let h = sb - sa;
        for (name, &ra) in &a.rates {
            let Some(&rb) = rec.rates.get(name) else { continue };
            let (va, vb) = (a.values[name], rec.values[name]);
            // A rate at the noise level of its difference quotient has no sign (an energy at the
            // unloaded start, whose slope vanishes there), nor has one whose change over the step
            // is below the output's resolution (an output zero by symmetry, in round-off).
            let floor = resolution.get(name).copied().unwrap_or(0.0).max(1e-9 * va.abs().max(vb.abs()));
            let noise = (1e-9 * ((vb - va).abs() / h + ra.abs() + rb.abs())).max(floor / h.max(f64::MIN_POSITIVE));
            if !(ra * rb < 0.0 && ra.abs() > noise && rb.abs() > noise && h > 0.0) {
                continue;
            }
            let Some(t) = hermite_stationary(va, vb, ra * h, rb * h) else { continue };
            let t_linear = ra / (ra - rb);
            let p_at = |t: f64| hermite::value(a.parameter, rec.parameter, pa * h, pb * h, t);
            let values = a
                .values
                .iter()
                .filter_map(|(k, &x)| {
                    let (y, dx, dy) = (*rec.values.get(k)?, a.rates.get(k)? * h, rec.rates.get(k)? * h);
                    Some((k.clone(), hermite::value(x, y, dx, dy, t)))
                })
                .collect();
            let ev = EventRecord {
                kind: "turning_point".into(),
                parameter: p_at(t),
                values,
                step: a.step,
                branch: rec.branch,
                record: self.steps.len(),
                output: Some(name.clone()),
                parameter_error: Some((p_at(t) - p_at(t_linear)).abs()),
                notes: vec![format!(
                    "d({name})/ds changes sign between steps {} and {}: located by cubic Hermite interpolation in the path length (error estimate: the change from linear interpolation of the rate)",
                    a.step, rec.step
                )],
                ..Default::default()
            };
            let r = self.writer.event(&ev);
            self.io(r)?;
            self.events.push(ev);
        }
        Ok(())
    }

    /// Evaluates, streams and keeps a state: outputs, energies, stability, rates and turning
    /// points (continuation), and for a critical point its mode and event. Returns the index of
    /// the event it recorded, if any.
    fn record(
        &mut self,
        pr: &mut ShellProblem,
        mut state: StateRecord,
        mut rec: StepRecord,
        critical: Option<&Critical>,
    ) -> Result<Option<usize>, String> {
        let index = self.steps.len();
        (rec.step, rec.branch, state.step, state.branch) = (index, self.branch, index, self.branch);
        self.evaluate(pr, &mut state, &mut rec)?;
        if !state.tu.is_empty() {
            rec.rates = self.rates(pr, &state)?;
        }
        self.spectrum(pr, &state, &mut rec);
        state.eigen_start = self.warm.clone().unwrap_or_default();
        self.turning_points(&rec, &output_resolution(pr))?;
        let mut event = None;
        if let Some(c) = critical {
            let mode = format!("modes/step{index:05}_{}.json", rec.kind);
            let t = Instant::now();
            self.write_mode(pr, &mode, c, &rec, &state.u)?;
            pr.timing.output_s += t.elapsed().as_secs_f64();
            state.mode = c.mode.clone();
            let ev = EventRecord {
                kind: rec.kind.clone(),
                parameter: rec.parameter,
                values: rec.values.clone(),
                step: index,
                branch: self.branch,
                record: index,
                multiplicity: Some(c.multiplicity),
                eigenvalue: Some(c.eigenvalue),
                alignment: Some(c.alignment),
                negative_eigenvalues: Some([c.negative.0, c.negative.1]),
                located_by: Some(c.located_by),
                parameter_error: Some(c.parameter_error),
                factorizations: Some(c.factorizations),
                mode: Some(mode),
                notes: c.notes.clone(),
                ..Default::default()
            };
            let r = self.writer.event(&ev);
            self.io(r)?;
            event = Some(self.events.len());
            self.events.push(ev);
        }
        (self.log)(&Progress {
            name: self.pname.clone(),
            parameter: rec.parameter,
            step: index,
            ds: state.ds,
            iterations: rec.newton_iterations,
            kind: rec.kind.clone(),
        });
        let t = Instant::now();
        let r = self.writer.step(&rec, &state);
        pr.timing.output_s += t.elapsed().as_secs_f64();
        self.io(r)?;
        self.steps.push(rec);
        self.previous = Some(index);
        Ok(event)
    }
}

/// The absolute resolution of each output: 1e-9 of the model size for lengths (m), of 1/size
/// for mean curvature, 1/size² for Gaussian curvature; energies are resolved relative to their
/// own value.
fn output_resolution(pr: &ShellProblem) -> BTreeMap<String, f64> {
    use crate::study::OutputKind::*;
    let size = pr.length_scale();
    let res = |k: &crate::study::OutputKind| match k {
        Displacement { .. } | Position { .. } | Distance { .. } => 1e-9 * size,
        MeanCurvature {} => 1e-9 / size,
        GaussianCurvature {} => 1e-9 / (size * size),
        _ => 0.0,
    };
    pr.study.outputs.iter().map(|o| (o.name.clone(), res(&o.kind))).collect()
}

/// Outputs computed from the energies (the others need only the displacements).
fn needs_energy(k: &crate::study::OutputKind) -> bool {
    use crate::study::OutputKind::*;
    matches!(k, StretchingEnergy {} | BendingEnergy {} | StrainEnergy {} | ExternalPotential {} | TotalEnergy {})
}

/// The t ∈ (0, 1) where the Hermite interpolant is stationary, when its derivative (a quadratic)
/// changes sign once there.
fn hermite_stationary(a: f64, b: f64, da: f64, db: f64) -> Option<f64> {
    let (alpha, beta, gamma) = hermite::slope_coefficients(a, b, da, db);
    let roots: Vec<f64> = if alpha.abs() <= 1e-14 * (beta.abs() + gamma.abs()) {
        vec![-gamma / beta]
    } else {
        let disc = beta * beta - 4.0 * alpha * gamma;
        if disc < 0.0 {
            return None;
        }
        hermite::quadratic_roots(alpha, beta, gamma, disc).to_vec()
    };
    roots.into_iter().filter(|t| *t > 0.0 && *t < 1.0).min_by(f64::total_cmp)
}

/// The line of the main path when it starts.
fn main_branch(record: usize) -> BranchRecord {
    BranchRecord {
        id: 0,
        parent_event: None,
        direction: 1.0,
        depth: 0,
        start_step: None,
        status: "running".into(),
        record,
    }
}

/// The solver's data of an accepted point: iterations, the residual against its scale and limit,
/// halvings, round-off acceptance and the last update.
struct Solve {
    iterations: usize,
    residual: [f64; 3],
    cuts: usize,
    round_off: bool,
    update: f64,
}

/// A step record with the solver's data of a point.
fn blank(kind: &str, p: f64, s: Solve) -> StepRecord {
    StepRecord {
        parameter: p,
        newton_iterations: s.iterations,
        residual_norm: s.residual[0],
        residual_scale: s.residual[1],
        residual_limit: s.residual[2],
        step_cuts: s.cuts,
        round_off: s.round_off,
        newton_update: s.update.is_finite().then_some(s.update),
        kind: kind.into(),
        ..Default::default()
    }
}

/// Runs a loaded study into `out` (see [`run_with`]).
pub fn run(loaded: &LoadedStudy, out: &Path, log: &mut dyn FnMut(&Progress)) -> Result<RunSummary, RunError> {
    run_with(loaded, out, log, &RunOptions::default())
}

/// Runs a loaded study, streaming each accepted step, event and branch to `out` as it is found
/// and writing `out/result.json` at the end, also when the path stops early. `out` is locked for
/// the run; an earlier run there is moved to `out/previous/`, except when the run restarts from
/// it (`opts.restart` naming `out`), which keeps its records up to the restart step.
pub fn run_with(
    loaded: &LoadedStudy,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let t0 = Instant::now();
    let problem = ShellProblem::new(loaded).map_err(|e| RunError::Input(e.to_string()))?;
    run_problem(loaded, problem, t0, out, log, opts)
}

/// [`run_with`] on the model admission built and checked (`crate::admission::admit_model`).
pub fn run_admitted(
    loaded: &LoadedStudy,
    model: ShellModel,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let t0 = Instant::now();
    let problem = ShellProblem::with_model(loaded, model).map_err(|e| RunError::Input(e.to_string()))?;
    run_problem(loaded, problem, t0, out, log, opts)
}

fn run_problem(
    loaded: &LoadedStudy,
    mut problem: ShellProblem,
    t0: Instant,
    out: &Path,
    log: &mut dyn FnMut(&Progress),
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let s = &loaded.study;
    let _lock = DirLock::acquire(out).map_err(RunError::Input)?;
    let hash = rundir::study_hash(s);
    let header = StateHeader { format: 2, equations: problem.dim(), study_hash: hash.clone() };
    let mut warnings = Vec::new();
    let (writer, prefix) = match &opts.restart {
        None => {
            warnings.extend(rundir::move_previous_run(out).map_err(RunError::Failed)?);
            rundir::write_run_json(out, loaded, problem.dim()).map_err(RunError::Failed)?;
            (ResultWriter::create(out, &header).map_err(|e| RunError::Failed(e.to_string()))?, None)
        }
        Some((from, step)) => {
            let same = same_dir(from, out);
            let _from_lock = if same { None } else { Some(DirLock::acquire(from).map_err(RunError::Input)?) };
            let prefix = rundir::read_prefix(from, *step, &hash, problem.dim()).map_err(RunError::Input)?;
            if !same {
                warnings.extend(rundir::move_previous_run(out).map_err(RunError::Failed)?);
            }
            rundir::keep_prefix(from, out, &prefix).map_err(RunError::Failed)?;
            (ResultWriter::append(out).map_err(|e| RunError::Failed(e.to_string()))?, Some(prefix))
        }
    };
    for w in &warnings {
        log(&Progress {
            name: String::new(),
            parameter: f64::NAN,
            step: 0,
            ds: 0.0,
            iterations: 0,
            kind: format!("note: {w}"),
        });
    }
    let mut rec = Recorder {
        writer,
        steps: Vec::new(),
        events: Vec::new(),
        branches: Vec::new(),
        warnings,
        log,
        pname: s.parameter.name.clone(),
        branch: 0,
        depth: 0,
        warm: None,
        history: Vec::new(),
        previous: None,
        plans: BTreeMap::new(),
    };
    let mut extra = BTreeMap::new();
    if s.stability.linear_buckling > 0 {
        let b = crate::buckling::linear_buckling(&mut problem, s.stability.linear_buckling);
        extra.insert("linear_buckling".to_string(), b.unwrap_or_else(|e| serde_json::json!({"error": e})));
    }
    let stepping = s.solver.linear || s.solver.method == Method::Stepping;
    let result = match prefix {
        Some(prefix) => {
            let resumed = resume(&mut rec, prefix, out, &continuation_settings(s));
            match resumed {
                Err(e) => Err(e),
                Ok(last) if stepping => run_stepping(&mut problem, s, &mut rec, Some(last)).map(|()| None),
                Ok(last) => run_continuation(&mut problem, s, &mut rec, Some(last)),
            }
        }
        None if stepping => run_stepping(&mut problem, s, &mut rec, None).map(|()| None),
        None => run_continuation(&mut problem, s, &mut rec, None),
    };
    let status = match &result {
        Ok(None) => "completed".to_string(),
        Ok(Some(end)) => format!("completed ({end})"),
        Err(e) => format!("stopped: {e}"),
    };
    finish(loaded, out, &mut problem, rec, status, extra, t0)
}

/// Maxwell points, the critical curve and `result.json`, once the paths are done.
fn finish(
    loaded: &LoadedStudy,
    out: &Path,
    problem: &mut ShellProblem,
    mut rec: Recorder,
    status: String,
    mut extra: BTreeMap<String, serde_json::Value>,
    t0: Instant,
) -> Result<RunSummary, RunError> {
    let failed = |e: String| RunError::Failed(e);
    for mut ev in crate::maxwell::maxwell_points(&rec.steps) {
        ev.record = rec.steps.len();
        let r = rec.writer.event(&ev);
        rec.io(r).map_err(failed)?;
        rec.events.push(ev);
    }
    if let Some(cc) = &loaded.study.critical_curve {
        let curve = crate::critical_curve::critical_curve(loaded, cc, &mut *rec.log);
        let text = serde_json::to_string_pretty(&curve).expect("serializes");
        std::fs::write(out.join("critical_curve.json"), text)
            .map_err(|e| failed(format!("writing critical_curve.json: {e}")))?;
        extra.insert("critical_curve".to_string(), curve);
    }
    rec.warnings.extend(round_off_warning(&rec.steps, loaded.study.solver.tolerance));
    let mut timing = problem.costs();
    timing.total_s = t0.elapsed().as_secs_f64();
    let mut branches: Vec<BranchRecord> = Vec::new();
    for b in rec.branches.iter().rev() {
        if !branches.iter().any(|x| x.id == b.id) {
            branches.push(b.clone());
        }
    }
    branches.sort_by_key(|b| b.id);
    let summary = Summary {
        status: &status,
        steps: &rec.steps,
        events: &rec.events,
        branches: &branches,
        warnings: &rec.warnings,
        timing: &timing,
        extra: &extra,
    };
    results::write_result(out, &loaded.json, &summary).map_err(|e| failed(format!("writing result.json: {e}")))?;
    Ok(RunSummary { steps: rec.steps, events: rec.events, branches, warnings: rec.warnings, timing, status })
}

/// A note when steps were accepted at round-off: the tolerance asked for is below what double
/// precision resolves for this model, and the tolerance that would converge them by the residual
/// test.
fn round_off_warning(steps: &[StepRecord], tolerance: f64) -> Option<String> {
    let at: Vec<&StepRecord> = steps.iter().filter(|r| r.round_off).collect();
    let worst = at.iter().map(|r| r.residual_norm / r.residual_limit).fold(0.0f64, f64::max);
    (!at.is_empty()).then(|| {
        let suggested = 10f64.powf((10.0 * worst * tolerance).log10().ceil());
        format!(
            "{} of {} steps were accepted at round-off (Newton's updates stalled below 1e-12 of the state with ‖R‖ up to {worst:.1}× its limit): /solver/tolerance = {tolerance:e} is below what double precision resolves for this model; {suggested:e} would converge them by the residual test",
            at.len(),
            steps.len()
        )
    })
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Loads a restart's kept records into the recorder; returns the state to continue from.
fn resume(rec: &mut Recorder, prefix: Prefix, out: &Path, set: &ContSettings) -> Result<StateRecord, String> {
    rec.warnings.extend(prefix.warnings.iter().cloned());
    rec.steps = prefix.steps;
    rec.events = prefix.events;
    rec.branches = prefix.branches;
    let last = prefix.last;
    rec.warm = (!last.eigen_start.is_empty()).then(|| last.eigen_start.clone());
    rec.history = last.history.clone();
    rec.branch = last.branch;
    rec.depth = rec.branch_of(last.branch).map_or(0, |b| b.depth);
    rec.previous = Some(last.step);
    // Branches planned and not yet followed, from their parents' recorded states.
    let (states, _) = StateFile::open(&out.join("states.bin")).map_err(|e| e.to_string())?;
    let planned: Vec<BranchRecord> = rec
        .branches
        .iter()
        .filter(|b| b.id > last.branch && b.status == "planned" && rec.branch_of(b.id) == Some(b))
        .cloned()
        .collect();
    for b in planned {
        let step = b.start_step.ok_or("a planned branch without its start step")?;
        let parent = states.read(step).map_err(|e| e.to_string())?;
        if let Some(st) = continuation::branch_start(&continuation_state(&parent), &parent.mode, b.direction, set.ds) {
            rec.plans.insert(b.id, st);
        }
    }
    Ok(last)
}

/// Equal parameter steps (or one linear solve per step), from the start or a restart.
fn run_stepping(
    problem: &mut ShellProblem,
    s: &Study,
    rec: &mut Recorder,
    resume_from: Option<StateRecord>,
) -> Result<(), String> {
    let settings = SteppingSettings {
        newton: NewtonSettings {
            tolerance: s.solver.tolerance,
            max_iterations: if s.solver.linear { 1 } else { s.solver.max_iterations },
        },
        max_cuts: s.solver.max_step_cuts,
        linear: s.solver.linear,
    };
    let p = &s.parameter;
    if resume_from.is_none() {
        rec.branch_line(main_branch(0))?;
    }
    let start = match resume_from {
        None => solver::Resume::Fresh,
        Some(last) => {
            let prev = (last.step > 0).then(|| rec.steps[last.step - 1].parameter);
            let prev_u = match prev {
                Some(_) => Some(read_state(rec, last.step - 1)?.u),
                None => None,
            };
            solver::Resume::From {
                previous: prev.zip(prev_u),
                current: (last.p, last.u.clone()),
                target: last.target,
                cuts: last.cuts,
            }
        }
    };
    let mut on_step = |step: &solver::Step, pr: &mut ShellProblem| -> Result<(), String> {
        let state = StateRecord {
            driver: Driver::Stepping,
            resumable: true,
            p: step.p,
            u: step.solution.u.clone(),
            ds: (p.end - p.start) / p.steps as f64,
            target: step.target,
            cuts: step.cuts_after,
            ..Default::default()
        };
        let kind = if step.p == p.start { "start" } else { "step" };
        let sol = &step.solution;
        let solve = Solve {
            iterations: sol.iterations,
            residual: [sol.residual_norm, sol.scale, sol.limit],
            cuts: step.cuts,
            round_off: sol.round_off,
            update: sol.update,
        };
        let r = blank(kind, step.p, solve);
        rec.record(pr, state, r, None).map(|_| ())
    };
    let status =
        solver::step_parameter(problem, p.start, p.end, p.steps, settings, start, &mut on_step).map(|()| None).map_err(
            |e| format!("{e}; try more /solver/max_step_cuts or /solver/max_iterations, or the continuation method"),
        );
    rec.close_branch(0, &status)?;
    status.map(|_| ())
}

/// A recorded state of this run (from its states file).
fn read_state(rec: &Recorder, step: usize) -> Result<StateRecord, String> {
    let (states, _) = StateFile::open(&rec.writer.dir().join("states.bin")).map_err(|e| e.to_string())?;
    states.read(step).map_err(|e| e.to_string())
}

/// Continuation settings from the study, with defaults derived from the parameter range.
pub fn continuation_settings(s: &Study) -> ContSettings {
    let p = &s.parameter;
    let c = &s.continuation;
    let range = (p.end - p.start).abs();
    let ds = c.ds.unwrap_or(std::f64::consts::SQRT_2 * range / p.steps as f64);
    ContSettings {
        ds,
        ds_min: c.ds_min.unwrap_or(1e-6 * ds),
        ds_max: c.ds_max.unwrap_or(4.0 * ds).max(ds),
        max_steps: c.max_steps.unwrap_or(20 * p.steps + 100),
        max_arclength: c.max_arclength.unwrap_or(f64::INFINITY),
        bounds: (p.min.unwrap_or(p.start.min(p.end)), p.max.unwrap_or(p.start.max(p.end))),
        targets: p.targets.clone(),
        tolerance: s.solver.tolerance,
        max_iterations: s.solver.max_iterations,
        target_iterations: c.target_iterations.unwrap_or(6),
        scale: c.scale,
        direction: (p.end - p.start).signum(),
        fold_tolerance: 1e-9,
        stop_at_event: false,
    }
}

/// The main path and every planned branch, in id order (the order of their bifurcations), from
/// the start or from a restart's state; the main path's end (Some(why) when it came back onto
/// computed states).
fn run_continuation(
    problem: &mut ShellProblem,
    s: &Study,
    rec: &mut Recorder,
    resume_from: Option<StateRecord>,
) -> Result<Option<String>, String> {
    let set = continuation_settings(s);
    let max_depth = s.continuation.branch_depth.unwrap_or(0);
    let (mut id, mut start, mut visited) = match resume_from {
        None => {
            rec.branch_line(main_branch(0))?;
            let zero = vec![0.0; problem.dim()];
            (0, Start::Fresh { u0: zero, p0: s.parameter.start }, continuation::Visited::new(problem.dim(), 0))
        }
        Some(last) => (last.branch, Start::Restart(continuation_state(&last)), rebuild_visited(rec, problem.dim())?),
    };
    let mut main = match rec.branch_of(0).map(|b| b.status.clone()) {
        Some(st) if st == "completed" => Some(Ok(None)),
        Some(st) if st.starts_with("completed (") => {
            Some(Ok(Some(st.trim_start_matches("completed (").trim_end_matches(')').to_string())))
        }
        Some(st) => st.strip_prefix("stopped: ").map(|e| Err(e.to_string())),
        None => None,
    };
    loop {
        visited.set_branch(id);
        let status = follow_branch(problem, start, &set, rec, &mut visited, id, max_depth);
        rec.close_branch(id, &status)?;
        if let Ok(Some(end)) = &status {
            rec.warnings.push(format!("branch {id} ended: {end}"));
        }
        if id == 0 {
            main = Some(status);
        }
        let Some((next, state)) = rec.plans.pop_first() else { break };
        id = next;
        rec.history = read_state(rec, rec.branch_of(id).and_then(|b| b.start_step).unwrap_or(0))?.history;
        rec.open_branch(id);
        start = Start::Branch(state);
    }
    main.unwrap_or(Ok(None))
}

/// The visited segments of a restart's kept steps, in the order the run added them: per branch,
/// from its start (the parent event's state) through its resumable states.
fn rebuild_visited(rec: &Recorder, n: usize) -> Result<continuation::Visited, String> {
    let (states, _) = StateFile::open(&rec.writer.dir().join("states.bin")).map_err(|e| e.to_string())?;
    let mut visited = continuation::Visited::new(n, 0);
    let mut ids: Vec<usize> = rec.steps.iter().map(|r| r.branch).collect();
    ids.dedup();
    for id in ids {
        visited.set_branch(id);
        let start = rec.branch_of(id).and_then(|b| b.start_step);
        let mut previous = match start {
            Some(step) => Some(continuation_state(&states.read(step).map_err(|e| e.to_string())?)),
            None => None,
        };
        for r in rec.steps.iter().filter(|r| r.branch == id) {
            let record = states.read(r.step).map_err(|e| e.to_string())?;
            if !record.resumable {
                continue;
            }
            let state = continuation_state(&record);
            if let Some(a) = &previous {
                visited.add(a, &state, r.negative_eigenvalues);
            }
            previous = Some(state);
        }
    }
    Ok(visited)
}

/// Follows one branch, recording its points and planning the branches of its bifurcations.
/// Ok(Some(why)) when it ended on a state computed before (a closed loop or a retraced branch).
fn follow_branch(
    problem: &mut ShellProblem,
    start: Start,
    set: &ContSettings,
    rec: &mut Recorder,
    visited: &mut continuation::Visited,
    branch: usize,
    max_depth: usize,
) -> Result<Option<String>, String> {
    rec.branch = branch;
    // The branch's last recorded step (a restart continues after it).
    let mut last: Option<(f64, usize)> = rec.steps.last().filter(|r| r.branch == branch).map(|r| (r.parameter, r.step));
    let mut emit = |pt: &Point, pr: &mut ShellProblem| -> Result<(), String> {
        let solve = Solve {
            iterations: pt.iterations,
            residual: [pt.residual_norm, pt.residual_scale, pt.residual_limit],
            cuts: pt.retries,
            round_off: pt.round_off,
            update: pt.update,
        };
        let mut r = blank(&kind_name(pt.kind), pt.state.p, solve);
        r.arclength = Some(pt.state.s);
        r.dp_ds = Some(pt.state.tp);
        r.negative_eigenvalues = pt.inertia.map(|i| i.negative);
        r.stable = pt.inertia.map(|i| i.negative == 0 && i.zero == 0);
        let step = rec.steps.len();
        let event = rec.record(pr, continuation_record(pt), r, pt.critical.as_ref())?;
        last = Some((pt.state.p, step));
        if let (Some(ev), continuation::Kind::Bifurcation) = (event, pt.kind) {
            if rec.depth < max_depth {
                rec.plan_branches(pt, ev, step, set.ds)?;
            }
        }
        Ok(())
    };
    let stop = continuation::follow_with(problem, start, set, visited, &mut emit);
    let whence = || match last {
        Some((p, step)) => format!("branch {branch} after step {step} (p = {p})"),
        None => format!("branch {branch} at its start"),
    };
    match stop {
        Ok(Stop::Bound(_)) | Ok(Stop::Event(_)) => Ok(None),
        Ok(Stop::Revisited(why)) => {
            Ok(Some(last.map_or(format!("{why}, at its start"), |(_, step)| format!("{why}, after step {step}"))))
        }
        Ok(Stop::MaxSteps) => Err(format!(
            "{}: the maximum number of steps ({}) was reached; raise /continuation/max_steps or /continuation/ds_max",
            whence(),
            set.max_steps
        )),
        Ok(Stop::MaxArclength) => Err(format!(
            "{}: the maximum path length ({}) was reached; raise /continuation/max_arclength",
            whence(),
            set.max_arclength
        )),
        Err(e @ continuation::ContinuationError::StepTooSmall { .. }) => Err(format!(
            "{}: {e}; try a smaller /continuation/ds_min, a smaller /continuation/ds_max, more /solver/max_iterations, or a finer mesh",
            whence()
        )),
        Err(e) => Err(format!("{}: {e}", whence())),
    }
}
