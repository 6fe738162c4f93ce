//! Running a study: the shell model as a [`Problem`] with the study parameter bound to a JSON
//! pointer (or the load factor), load stepping, outputs and result files.

use crate::linalg::{Inertia, LdltSolver};
use crate::model::{ModelError, ShellModel};
use crate::output;
use crate::problem::{norm, Problem, ProblemError};
use crate::results::{ResultWriter, StepRecord, Timing};
use crate::shell::Order;
use crate::solver::{self, NewtonSettings, SteppingSettings};
use crate::study::{self, LoadedStudy, Study};
use std::path::Path;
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
    stepped_support: Option<usize>,
    parameter: f64,
    /// Typical size of the parameter (|end − start|), for difference steps.
    step_scale: f64,
    solver: LdltSolver,
    /// Accumulated costs.
    pub timing: Timing,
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
        let binding = if p.path == "load_factor" { Binding::LoadFactor } else { Binding::Pointer(p.path.clone()) };
        let stepped_support = p.path.strip_prefix("/supports/").and_then(|r| r.split('/').next()).and_then(|i| i.parse().ok());
        let (study, lf) = bound_study(&loaded.json, &binding, p.start)?;
        let model = ShellModel::new(&study, lf, stepped_support)?;
        let solver = LdltSolver::new(&model.pattern)?;
        let timing = Timing { equations: model.n_equations(), elements: model.mesh.elements.len(), tangent_nnz: model.pattern.nnz(), ..Default::default() };
        let step_scale = (p.end - p.start).abs().max(f64::MIN_POSITIVE);
        Ok(ShellProblem { model, study, json: loaded.json.clone(), binding, stepped_support, parameter: p.start, step_scale, solver, timing })
    }

    /// Sets the parameter, rebuilding the parameter-dependent data when it changed.
    pub fn set_parameter(&mut self, p: f64) -> Result<(), ModelError> {
        if p == self.parameter {
            return Ok(());
        }
        let (study, lf) = bound_study(&self.json, &self.binding, p)?;
        self.model.reconfigure(&study, lf, self.stepped_support)?;
        self.study = study;
        self.parameter = p;
        Ok(())
    }
}

/// The study and load factor at parameter value `p`.
fn bound_study(json: &serde_json::Value, b: &Binding, p: f64) -> Result<(Study, f64), ModelError> {
    Ok(match b {
        Binding::LoadFactor => (study::from_value(json)?, p),
        Binding::Pointer(ptr) => (study::with_value(json, ptr, p)?, 1.0),
    })
}

impl Problem for ShellProblem {
    fn dim(&self) -> usize {
        self.model.n_equations()
    }

    fn residual(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        self.set_parameter(p).map_err(fatal)?;
        let t = Instant::now();
        let a = self.model.assemble(u, Order::Residual).map_err(fatal)?;
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        self.timing.residual_evaluations += 1;
        Ok(a.residual)
    }

    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Inertia, ProblemError> {
        self.set_parameter(p).map_err(fatal)?;
        let t = Instant::now();
        let a = self.model.assemble(u, Order::Tangent).map_err(fatal)?;
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let k = a.tangent.expect("tangent requested");
        let inertia = self.solver.factorize(&self.model.pattern, &k).map_err(|e| ProblemError::Recoverable(e.to_string()))?;
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        self.timing.factorizations += 1;
        self.timing.factor_nnz = self.solver.factor_nnz();
        Ok(inertia)
    }

    fn solve(&self, b: &mut [f64]) {
        self.solver.solve_in_place(b);
    }

    fn residual_scale(&mut self, p: f64) -> Result<f64, ProblemError> {
        let zero = vec![0.0; self.dim()];
        let r = self.residual(&zero, p)?;
        Ok(norm(&r))
    }

    fn parameter_derivative(&mut self, u: &[f64], p: f64) -> Result<Vec<f64>, ProblemError> {
        let linear = self.binding == Binding::LoadFactor && !self.model.config.dofs.prescribes_nonzero();
        let (pa, pb) = if linear { (0.0, 1.0) } else {
            let h = 1e-6 * p.abs().max(self.step_scale);
            (p - h, p + h)
        };
        // R is affine in the load factor (without prescribed displacements): the difference of
        // two evaluations is exact; otherwise a central difference (error O(h²)).
        let ra = self.residual(u, pa)?;
        let rb = self.residual(u, pb)?;
        self.set_parameter(p).map_err(fatal)?;
        Ok(ra.iter().zip(&rb).map(|(a, b)| (b - a) / (pb - pa)).collect())
    }

    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        self.set_parameter(p).map_err(fatal)?;
        Ok(self.model.assemble(u, Order::Energy).map_err(fatal)?.energy.total())
    }
}

/// Summary of a finished run.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Accepted steps.
    pub steps: Vec<StepRecord>,
    /// Costs.
    pub timing: Timing,
    /// "completed", or "stopped: REASON" when stepping failed before the end.
    pub status: String,
}

/// Runs a loaded study, streaming each accepted step to `out/steps.jsonl` and writing
/// `out/result.json` at the end (also when stepping stops early). `log` gets one line per step.
pub fn run(loaded: &LoadedStudy, out: &Path, log: &mut dyn FnMut(&str)) -> Result<RunSummary, String> {
    let t0 = Instant::now();
    let mut problem = ShellProblem::new(loaded).map_err(|e| e.to_string())?;
    let mut writer = ResultWriter::create(out).map_err(|e| format!("cannot write to {}: {e}", out.display()))?;
    let s = &loaded.study;
    let settings = SteppingSettings {
        newton: NewtonSettings { tolerance: s.solver.tolerance, max_iterations: if s.solver.linear { 1 } else { s.solver.max_iterations } },
        max_cuts: s.solver.max_step_cuts,
        linear: s.solver.linear,
    };
    log(&format!("{}: {} equations, {} elements", s.name, problem.dim(), problem.model.mesh.elements.len()));
    let pname = s.parameter.name.clone();
    let result = {
        let mut on_step = |step: &solver::Step, pr: &mut ShellProblem| -> Result<(), String> {
            pr.set_parameter(step.p).map_err(|e| e.to_string())?;
            let a = pr.model.assemble(&step.solution.u, Order::Energy).map_err(|e| e.to_string())?;
            let values = output::evaluate(&pr.study, &pr.model, &step.solution.u, &a.energy)?;
            let rec = StepRecord {
                parameter: step.p,
                values,
                newton_iterations: step.solution.iterations,
                residual_norm: step.solution.residual_norm,
                residual_scale: step.solution.scale,
                step_cuts: step.cuts,
            };
            log(&format!("  {pname} = {:.6e}  newton {}  |R| = {:.2e}", step.p, rec.newton_iterations, rec.residual_norm));
            writer.push(0, rec).map_err(|e| format!("writing steps.jsonl: {e}"))
        };
        let p = &s.parameter;
        solver::step_parameter(&mut problem, p.start, p.end, p.steps, settings, &mut on_step).map_err(|e| e.to_string())
    };
    let status = match &result {
        Ok(()) => "completed".to_string(),
        Err(e) => format!("stopped: {e}"),
    };
    problem.timing.total_s = t0.elapsed().as_secs_f64();
    writer.finish(&loaded.json, &status, &problem.timing).map_err(|e| format!("writing result.json: {e}"))?;
    Ok(RunSummary { steps: writer.records().to_vec(), timing: problem.timing.clone(), status })
}

