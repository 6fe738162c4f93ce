//! The shell problem: a study's shell model as a [`Problem`] in its parameter, the parameter
//! bound to a JSON pointer (or the load factor), with the factorization, residual and rate
//! memos that make the path drivers' work count-exact, and their costs in [`Timing`].

use crate::linalg::{Inertia, LdltSolver};
use crate::model::{Assembled, ModelError, ShellModel};
use crate::path::problem::{norm, Deflation, Factorization, Problem, ProblemError};
use crate::results::Timing;
use crate::shell::Order;
use crate::study::{self, LoadedStudy, Study};
use std::time::Instant;

/// How the stepped parameter enters the study.
#[derive(Clone, Debug)]
pub enum Binding {
    /// It is the load factor.
    LoadFactor,
    /// It replaces the number at a JSON pointer of the study.
    Pointer(Box<study::BoundStudy>),
}

impl Binding {
    /// The parameter binding of a study: the load factor, or its JSON pointer bound.
    fn of(loaded: &LoadedStudy) -> Binding {
        match loaded.study.parameter.path.as_str() {
            "load_factor" => Binding::LoadFactor,
            path => Binding::Pointer(Box::new(study::BoundStudy::new(&loaded.json, &loaded.study, path))),
        }
    }

    /// The study and load factor at parameter value `p` (`study`: the study as read).
    fn at(&self, study: &Study, p: f64) -> Result<(Study, f64), ModelError> {
        Ok(match self {
            Binding::LoadFactor => (study.clone(), p),
            Binding::Pointer(bound) => (bound.at(p)?, 1.0),
        })
    }

    fn is_load_factor(&self) -> bool {
        matches!(self, Binding::LoadFactor)
    }
}

/// A study's shell model as a nonlinear problem in its parameter.
pub struct ShellProblem {
    /// The model at the last parameter value set.
    pub model: ShellModel,
    /// The study at the last parameter value set.
    pub study: Study,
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
    /// Gram matrix of the unknowns (for eigenvalues; the reference never changes), built on
    /// first use: a run without eigenvalues (a linear solve) never holds it.
    mass: std::cell::OnceCell<crate::linalg::SymmetricMatrix>,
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
    /// The stability classes of a symmetry-reduced model besides its own (`model::symmetry`).
    classes: Vec<SideClass>,
    /// The side classes' tangents assembled at (u, p) and not yet taken.
    class_tangents: Option<ClassTangents>,
    /// Accumulated costs.
    pub timing: Timing,
    /// The rigid motions only springs hold, left out of the own class's eigen solves (built
    /// with the Gram matrix on first use).
    deflation: std::cell::OnceCell<Option<Deflation>>,
    /// The reference surface's reflections (`model::reflection`), found when first asked.
    reflections: std::cell::OnceCell<Vec<super::reflection::Reflection>>,
}

/// Side-class tangents at a state (u, p), each taken once.
type ClassTangents = (Vec<f64>, f64, Vec<Option<crate::linalg::SymmetricMatrix>>);

/// A symmetry class with its solver and Gram matrix, and the state its solver holds.
struct SideClass {
    class: crate::model::symmetry::SymmetryClass,
    solver: LdltSolver,
    mass: std::cell::OnceCell<crate::linalg::SymmetricMatrix>,
    /// The state of the held factorization and its inertia.
    factored: Option<ClassFactored>,
}

/// The state (u, p, shift σ) of a side class's factorization and its outcome.
struct ClassFactored {
    u: Vec<f64>,
    p: f64,
    sigma: f64,
    inertia: Result<Inertia, String>,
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
    outcome: Result<Factorization, String>,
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
        let binding = Binding::of(loaded);
        let (study, lf) = binding.at(&loaded.study, p.start)?;
        let model = ShellModel::new(&study, lf, stepped_support)?;
        Self::on(loaded, binding, study, model)
    }

    /// The problem on `model`, the model [`ShellProblem::new`] would build (as admission
    /// returns it: `crate::study::admission::admit_model`).
    pub fn with_model(loaded: &LoadedStudy, model: ShellModel) -> Result<Self, ModelError> {
        let binding = Binding::of(loaded);
        let (study, _) = binding.at(&loaded.study, loaded.study.parameter.start)?;
        Self::on(loaded, binding, study, model)
    }

    /// The problem on `model`, built from `study` (the study bound at the parameter's start).
    fn on(loaded: &LoadedStudy, binding: Binding, study: Study, model: ShellModel) -> Result<Self, ModelError> {
        let p = &loaded.study.parameter;
        let t = Instant::now();
        let mut solver = model.tangent_solver()?;
        let symbolic_s = t.elapsed().as_secs_f64();
        // Report a singular tangent only when a pivot is at round-off of a single operation:
        // the path solvers work right next to singular points (folds), where the bordered
        // block elimination stays accurate with a tiny but non-zero pivot.
        solver.set_pivot_tolerance(f64::EPSILON);
        let mut timing = Timing {
            equations: model.n_equations(),
            elements: model.mesh.elements.len(),
            tangent_nnz: model.pattern.nnz(),
            symbolic_s,
            ..Default::default()
        };
        let step_scale = (p.end - p.start).abs().max(f64::MIN_POSITIVE);
        let size = bounding_diagonal(&model);
        // The reference tangent sets the eigenvalue scale and is kept as the first tangent
        // asked for there (a linear analysis's, a path's start from u = 0). A failure here is
        // the study's own reference state failing: an error, not a default.
        let t = Instant::now();
        let reference = model.assemble(&vec![0.0; model.n_equations()], Order::Tangent)?;
        timing.assembly_s += t.elapsed().as_secs_f64();
        timing.tangent_assemblies += 1;
        let spectral = spectral_scale(&model, &reference)?;
        let classes = side_classes(&model, &study)?;
        Ok(ShellProblem {
            model,
            study,
            binding,
            parameter: p.start,
            step_scale,
            internal: 0.0,
            tangent: None,
            cache: Vec::new(),
            size,
            mass: std::cell::OnceCell::new(),
            spectral,
            solver,
            side: None,
            factored: None,
            last_residual: Some(LastResidual {
                u: vec![0.0; reference.residual.len()],
                p: p.start,
                r: reference.residual.clone(),
                internal: norm(&reference.magnitude),
            }),
            loads: Vec::new(),
            affine_load: None,
            rate: None,
            reference: Some((p.start, reference)),
            solves: Default::default(),
            solve_s: Default::default(),
            classes,
            class_tangents: None,
            deflation: std::cell::OnceCell::new(),
            reflections: std::cell::OnceCell::new(),
            timing,
        })
    }

    /// The labels of the model's own stability class and of its side classes (empty without
    /// symmetry planes), and the rigid motions each side class removed.
    pub fn stability_classes(&self) -> Option<(String, Vec<(String, usize)>)> {
        if self.classes.is_empty() {
            return None;
        }
        let own = crate::model::symmetry::own_label(&crate::study::compile::supports(&self.study));
        Some((own, self.classes.iter().map(|c| (c.class.label.clone(), c.class.rigid_held)).collect()))
    }

    /// Every side class's tangent at full DOFs `u` and parameter p, in one pass (for the linear
    /// buckling estimate of every class).
    pub fn class_tangents_at(&mut self, u: &[f64], p: f64) -> Result<Vec<crate::linalg::SymmetricMatrix>, String> {
        self.assemble_class_tangents(u, p).map_err(|e| e.to_string())
    }

    /// Every side class's tangent at full DOFs `u` and p in one pass over the elements, timed
    /// and counted.
    fn assemble_class_tangents(
        &mut self,
        u: &[f64],
        p: f64,
    ) -> Result<Vec<crate::linalg::SymmetricMatrix>, ProblemError> {
        self.set_parameter(p).map_err(at_parameter(p))?;
        let maps: Vec<_> = self.classes.iter().map(|x| (&x.class.pattern, &x.class.extensions[..])).collect();
        let t = Instant::now();
        let k = self.model.tangents_on(u, &maps).map_err(fatal)?;
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        self.timing.tangent_assemblies += 1;
        Ok(k)
    }

    /// Side class `c`'s Gram matrix, built on first use.
    fn class_mass(&self, c: usize) -> &crate::linalg::SymmetricMatrix {
        let class = &self.classes[c];
        class.mass.get_or_init(|| self.model.mass_matrix_on(&class.class.pattern, &class.class.extensions))
    }

    /// Side class `class`'s number of unknowns.
    pub fn class_dim(&self, class: usize) -> usize {
        self.classes[class].class.dofs.n_equations
    }

    /// A solver for side class `class`'s matrices, its symbolic analysis done.
    pub fn class_solver(&self, class: usize) -> Result<LdltSolver, crate::linalg::LinalgError> {
        LdltSolver::new(&self.classes[class].class.pattern)
    }

    /// y = A x for a matrix `a` of side class `class` (x and y in its unknowns).
    pub fn class_apply(&self, class: usize, a: &crate::linalg::SymmetricMatrix, x: &[f64], y: &mut [f64]) {
        self.classes[class].class.pattern.mul_vec(a, x, y);
    }

    /// Factorizes a matrix `a` of side class `class` with `solver` ([`ShellProblem::class_solver`]).
    pub fn class_factorize_with(
        &self,
        class: usize,
        solver: &mut LdltSolver,
        a: &crate::linalg::SymmetricMatrix,
    ) -> Result<Inertia, crate::linalg::LinalgError> {
        solver.factorize(&self.classes[class].class.pattern, a)
    }

    /// The edges of the symmetry planes side class `class` is antisymmetric about.
    pub fn class_antisymmetric(&self, class: usize) -> Vec<&'static str> {
        self.classes[class].class.antisymmetric.iter().map(|e| e.name()).collect()
    }

    /// A side class's mode (its unknowns) as full DOFs.
    pub fn class_direction_field(&self, class: usize, mode: &[f64]) -> Vec<f64> {
        // The classes prescribe nothing but zeros.
        self.classes[class].class.dofs.expand(mode, 0.0)
    }

    /// Side class `c`'s tangent at (u, p). The drivers count every class at each accepted
    /// point in turn, so the first ask at a state assembles all classes' tangents in one pass
    /// over the elements and keeps the others' for their turn.
    fn class_tangent(&mut self, u: &[f64], p: f64, c: usize) -> Result<crate::linalg::SymmetricMatrix, ProblemError> {
        if let Some(k) = self.class_tangents.as_mut().filter(|t| t.1 == p && t.0 == u).and_then(|t| t.2[c].take()) {
            return Ok(k);
        }
        self.set_parameter(p).map_err(at_parameter(p))?;
        let full = self.model.full(u);
        let mut all: Vec<Option<_>> = self.assemble_class_tangents(&full, p)?.into_iter().map(Some).collect();
        let k = all[c].take().expect("one per class");
        self.class_tangents = Some((u.to_vec(), p, all));
        Ok(k)
    }

    /// Side class `c`'s tangent at (u, p) factorized with shift σ (K − σM), unless its solver
    /// holds that already; its inertia.
    fn class_factorize(&mut self, u: &[f64], p: f64, c: usize, sigma: f64) -> Result<Inertia, ProblemError> {
        let held = self.classes[c].factored.as_ref().filter(|f| f.p == p && f.sigma == sigma && f.u == u);
        if let Some(f) = held {
            self.timing.factorizations_reused += 1;
            return f.inertia.clone().map_err(ProblemError::Recoverable);
        }
        let mut k = self.class_tangent(u, p, c)?;
        if sigma != 0.0 {
            let mut shifted = self.class_mass(c).clone();
            shifted.scale(-sigma);
            shifted.add_assign(&k);
            k = shifted;
        }
        let t = Instant::now();
        let class = &mut self.classes[c];
        let outcome = class.solver.factorize(&class.class.pattern, &k).map_err(|e| e.to_string());
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        self.timing.factorizations += 1;
        class.factored = Some(ClassFactored { u: u.to_vec(), p, sigma, inertia: outcome.clone() });
        outcome.map_err(ProblemError::Recoverable)
    }

    /// Sets the parameter, rebuilding the parameter-dependent data when it changed.
    pub fn set_parameter(&mut self, p: f64) -> Result<(), ModelError> {
        if p == self.parameter {
            return Ok(());
        }
        let bound = match &self.binding {
            // The load factor changes nothing in the model but the factor itself.
            Binding::LoadFactor => {
                self.model.config.load_factor = p;
                self.parameter = p;
                return Ok(());
            }
            Binding::Pointer(bound) => bound,
        };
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
                let study = bound.at(p)?;
                let parts = crate::model::Parts::for_pointer(bound.pointer());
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

/// max|K_ii| / max|M_ii| of the `reference` tangent at u = 0: the scale of the eigenvalues ω
/// of K φ = ω M φ (N/m³), for shifts that must be small against the spectrum but resolvable.
/// An error when either diagonal is zero or not finite (a model without stiffness or area):
/// a scale of 1 in whatever units the study uses would set shifts that mean nothing.
fn spectral_scale(model: &ShellModel, reference: &Assembled) -> Result<f64, ModelError> {
    let k = reference.tangent.as_ref().expect("tangent requested");
    let max = |d: Vec<f64>| d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (kd, md) = (max(model.pattern.diagonal(k)), max(model.mass_diagonal()));
    if kd > 0.0 && md > 0.0 && (kd / md).is_finite() {
        Ok(kd / md)
    } else {
        Err(ModelError::Inadmissible(format!(
            "the reference state has max |K_ii| = {kd:e} and max |M_ii| = {md:e}: its eigenvalues have no scale"
        )))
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

/// A parameter value the study cannot take (outside a field's range, say) is an inadmissible
/// state: the path driver cuts its step, and stops with this reason if it cannot go on.
fn at_parameter(p: f64) -> impl Fn(ModelError) -> ProblemError {
    move |e| ProblemError::Recoverable(format!("at parameter value {p}: {e}"))
}

impl ShellProblem {
    /// Assembles the tangent at (u, p) and factorizes `K − σM` (σ = 0: K itself), unless the
    /// solver already holds that factorization.
    fn factorize_with_shift(&mut self, u: &[f64], p: f64, sigma: f64) -> Result<Factorization, ProblemError> {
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
            let mut shifted = self.mass().clone();
            shifted.scale(-sigma);
            shifted.add_assign(&k);
            self.solver.factorize(&self.model.pattern, &shifted)
        };
        self.tangent = Some(k);
        self.timing.factorization_s += t.elapsed().as_secs_f64();
        self.timing.factorizations += 1;
        self.timing.factor_nnz = self.solver.factor_nnz();
        let serial = self.timing.factorizations as u64;
        let outcome = factorized.map(|i| Factorization::new(i, serial)).map_err(|e| e.to_string());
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
                // A stimulus or material parameter's exact rate costs the tangent's pass little
                // more (the frame derivatives are shared), and the drivers ask for it at most
                // states they factorize (the predictor's tangent, the corrector's border, the
                // augmented Newton of a critical point): computed here, a later ask is free.
                let rates = self.exact_rates(p);
                self.set_parameter(p).map_err(at_parameter(p))?;
                let t = Instant::now();
                let a = self.model.assemble_with_rate(u, Order::Tangent, rates.as_ref()).map_err(fatal)?;
                self.timing.assembly_s += t.elapsed().as_secs_f64();
                self.timing.tangent_assemblies += 1;
                if let Some(rate) = a.rate.clone() {
                    self.timing.rates_exact += 1;
                    self.rate = Some((u.to_vec(), p, rate));
                }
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
        if let Some(rates) = self.exact_rates(p) {
            // The kernel's rate in the pass of one residual, from the rates of the point data.
            return Ok((self.residual_with_rate(u, p, &rates)?.1, true));
        }
        let h = 1e-6 * p.abs().max(self.step_scale);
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

    /// The point rates of a stimulus or material parameter at p, which make its ∂R/∂p exact
    /// in an assembly pass (none for the load factor, whose rate is the load vector, nor for a
    /// parameter that also moves loads or supports).
    fn exact_rates(&mut self, p: f64) -> Option<crate::model::PointRates> {
        if self.binding.is_load_factor() {
            return None;
        }
        self.point_rates(p, 1e-6 * p.abs().max(self.step_scale))
    }

    /// R and the exact ∂R/∂p at (u, p) in one residual pass, for the point `rates` at p.
    fn residual_with_rate(
        &mut self,
        u: &[f64],
        p: f64,
        rates: &crate::model::PointRates,
    ) -> Result<(Vec<f64>, Vec<f64>), ProblemError> {
        self.set_parameter(p).map_err(at_parameter(p))?;
        let t = Instant::now();
        let a = self.model.assemble_with_rate(u, Order::Residual, Some(rates)).map_err(fatal)?;
        self.timing.assembly_s += t.elapsed().as_secs_f64();
        self.timing.residual_evaluations += 1;
        // The same pass gave R: a corrector that asks for the rate first reads R from here.
        self.internal = norm(&a.magnitude);
        self.last_residual = Some(LastResidual { u: u.to_vec(), p, r: a.residual.clone(), internal: self.internal });
        Ok((a.residual, a.rate.expect("rates requested")))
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
        self.binding.is_load_factor() && !self.model.config.dofs.prescribes_nonzero()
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
        if let Some(rates) = self.exact_rates(p) {
            // R(0, p) and its exact rate in one pass.
            let (r, rate) = self.residual_with_rate(&zero, p, &rates)?;
            self.timing.rates_exact += 1;
            return Ok((norm(&r), norm(&rate)));
        }
        let load = norm(&self.residual(&zero, p)?);
        Ok((load, norm(&self.parameter_derivative(&zero, p)?)))
    }

    /// The Gram matrix of the unknowns, built on first use.
    fn mass(&self) -> &crate::linalg::SymmetricMatrix {
        self.mass.get_or_init(|| self.model.mass_matrix())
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

    fn factorize(&mut self, u: &[f64], p: f64) -> Result<Factorization, ProblemError> {
        self.factorize_with_shift(u, p, 0.0)
    }

    fn factorize_shifted(&mut self, u: &[f64], p: f64, sigma: f64) -> Result<Factorization, ProblemError> {
        self.factorize_with_shift(u, p, sigma)
    }

    fn spectral_scale(&self) -> f64 {
        self.spectral
    }

    fn solve(&self, f: &Factorization, b: &mut [f64]) {
        let held = self.factored.as_ref().and_then(|h| h.outcome.as_ref().ok());
        assert!(held == Some(f), "solve with factorization {} while the problem holds {held:?}", f.serial());
        let t = Instant::now();
        self.solver.solve_in_place(b);
        self.solve_s.set(self.solve_s.get() + t.elapsed().as_secs_f64());
        self.solves.set(self.solves.get() + 1);
    }

    fn factorization_at(&self, u: &[f64], p: f64) -> Option<Factorization> {
        let f = self.factored.as_ref().filter(|f| f.p == p && f.sigma == 0.0 && f.u == u)?;
        f.outcome.as_ref().ok().copied()
    }

    fn factorizations(&self) -> usize {
        self.timing.factorizations
    }

    fn residual_evaluations(&self) -> usize {
        self.timing.residual_evaluations
    }

    fn inertia_elsewhere(&mut self, u: &[f64], p: f64) -> Result<Inertia, ProblemError> {
        if self.factored.as_ref().is_some_and(|f| f.p == p && f.sigma == 0.0 && f.u == u) {
            return self.factorize(u, p).map(|f| f.inertia);
        }
        if self.side.is_none() {
            let mut side = self.model.tangent_solver().map_err(|e| ProblemError::Fatal(e.to_string()))?;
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

    /// A stimulus or material parameter: its exact rate comes from the kernel in one residual
    /// pass, which keeps R (a parameter that also moves loads or supports is differenced).
    fn rate_gives_residual(&self) -> bool {
        !self.binding.is_load_factor()
    }

    fn internal_force_norm(&self) -> f64 {
        self.internal
    }

    fn length_scale(&self) -> f64 {
        self.size
    }

    fn apply_mass(&self, x: &[f64], y: &mut [f64]) {
        self.model.pattern.mul_vec(self.mass(), x, y);
    }

    fn deflation(&self) -> Option<&Deflation> {
        self.deflation.get_or_init(|| spring_deflation(&self.model, &self.study, self.mass())).as_ref()
    }

    fn energy(&mut self, u: &[f64], p: f64) -> Result<f64, ProblemError> {
        self.set_parameter(p).map_err(at_parameter(p))?;
        Ok(self.model.assemble(u, Order::Energy).map_err(fatal)?.energy.total())
    }

    /// The first reflection of the reference surface ([`ShellModel::reflections`]) whose matrix on the
    /// modes is an involution with both parities: the modes' even and odd combinations.
    fn symmetry_adapted(&self, modes: &[Vec<f64>]) -> Option<(Vec<Vec<f64>>, String)> {
        let fields: Vec<Vec<f64>> = modes.iter().map(|q| self.model.direction_field(q)).collect();
        let reflections = self.reflections.get_or_init(|| self.model.reflections());
        reflections.iter().find_map(|mirror| {
            let (c, g) = self.model.reflection_matrices(mirror, &fields);
            let coefficients = super::reflection::parities(&c, &g)?;
            let adapted = coefficients.iter().map(|y| crate::path::problem::combination(modes, y)).collect();
            Some((adapted, format!("the reflection of the reference surface {}", mirror.flip.name())))
        })
    }

    /// The symmetry classes of a symmetry-reduced model besides its own (`model::symmetry`).
    fn side_classes(&self) -> Vec<String> {
        self.classes.iter().map(|c| c.class.label.clone()).collect()
    }

    fn side_count(&mut self, u: &[f64], p: f64, class: usize) -> Result<usize, ProblemError> {
        self.class_factorize(u, p, class, 0.0).map(|i| i.negative)
    }

    /// By shift-invert on the class's own factorization; where the class's tangent is singular
    /// to machine precision (its critical point) about σ = −10³ε·(spectral scale) instead.
    fn side_eigen(&mut self, u: &[f64], p: f64, class: usize, index: usize) -> Result<(f64, Vec<f64>), ProblemError> {
        let (sigma, inertia) = match self.class_factorize(u, p, class, 0.0) {
            Ok(i) => (0.0, i),
            Err(ProblemError::Recoverable(_)) => {
                let sigma = self.round_off_shift();
                (sigma, self.class_factorize(u, p, class, sigma)?)
            }
            Err(e) => return Err(e),
        };
        let t = Instant::now();
        let mass = self.class_mass(class);
        let c = &self.classes[class];
        let n = c.class.dofs.n_equations;
        let solves = std::cell::Cell::new(0);
        let pair = crate::path::stability::eigenpair_of_index(
            n,
            (sigma, self.spectral),
            inertia.negative,
            index,
            &mut |x| {
                c.solver.solve_in_place(x);
                solves.set(solves.get() + 1);
            },
            &mut |x, y| c.class.pattern.mul_vec(mass, x, y),
        );
        self.timing.eigen_s += t.elapsed().as_secs_f64();
        self.timing.eigen_solves += 1;
        self.timing.eigen_operator_applications += solves.get();
        pair.map_err(ProblemError::Recoverable)
    }
}

/// The side classes of `model` when the study has symmetry planes (none otherwise).
fn side_classes(model: &ShellModel, study: &Study) -> Result<Vec<SideClass>, ModelError> {
    if study.stability.symmetry_classes == crate::study::SymmetryClasses::Own {
        return Ok(Vec::new());
    }
    let supports = crate::study::compile::supports(study);
    let free = |dofs: &crate::shell::dofs::DofMap| crate::study::admission::free_motions(model, study, dofs);
    crate::model::symmetry::side_classes(model, &supports, free)?
        .into_iter()
        .map(|class| {
            let mut solver = LdltSolver::new(&class.pattern)?;
            solver.set_pivot_tolerance(f64::EPSILON);
            Ok(SideClass { class, solver, mass: Default::default(), factored: None })
        })
        .collect()
}

/// The deflation of the rigid motions that only the study's springs hold on `model`
/// ([`crate::model::symmetry::spring_held_motions`]) with its Gram matrix `mass`, None when the
/// supports hold them all.
fn spring_deflation(model: &ShellModel, study: &Study, mass: &crate::linalg::SymmetricMatrix) -> Option<Deflation> {
    let r = crate::model::symmetry::spring_held_motions(model, study);
    if r.is_empty() {
        return None;
    }
    let mr = r
        .iter()
        .map(|x| {
            let mut y = vec![0.0; x.len()];
            model.apply(mass, x, &mut y);
            y
        })
        .collect();
    Deflation::new(r, mr)
}
