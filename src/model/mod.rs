//! A shell model on one patch: mesh, DOFs, per-point section and natural strains, loads; the
//! assembly of energy, residual, tangent and parameter rate from the shell kernel.
//!
//! Entry points: [`ShellModel::new`] builds the discretization (mesh, DOF structure, tangent
//! pattern and scatter map, once) and a [`Configuration`] (the parameter-dependent data);
//! [`ShellModel::assemble`] / [`ShellModel::assemble_with_rate`] evaluate a state. A study
//! parameter is applied by rebuilding the configuration ([`configure`], or only the
//! [`Parts`] it changes with [`Configuration::update`] / [`ShellModel::reconfigure_parts`]).
//! For a stimulus or material parameter, [`point_rates`] turns the configurations at p ± h into
//! per-Gauss-point rates of the section and natural data, and the assembly then returns the
//! exact `∂R/∂p` of those rates in the same pass as the residual:
//!
//! ```no_run
//! # use stimshell::model::*; use stimshell::shell::Order; use stimshell::study::Study;
//! # fn f(mut model: ShellModel, at: impl Fn(f64) -> Study, p: f64, q: &[f64]) -> Result<(), ModelError> {
//! let h = 1e-6 * p.abs().max(1.0);
//! let parts = Parts::for_pointer("/stimulus/curvature");
//! let mut minus = model.config.clone();
//! minus.update(&model.mesh, &at(p - h), parts)?;
//! let mut plus = model.config.clone();
//! plus.update(&model.mesh, &at(p + h), parts)?;
//! model.reconfigure_parts(&at(p), parts)?;
//! let rates = point_rates(&minus, &plus, h); // None: the parameter also changes loads or supports
//! let a = model.assemble_with_rate(q, Order::Tangent, rates.as_ref())?;
//! let dr_dp = a.rate; // Some(∂R/∂p) when `rates` was Some
//! # Ok(()) }
//! ```

pub mod axisymmetric;
pub mod fields;
mod helpers;
pub mod pressure;
pub mod problem;
pub mod reactions;
pub mod reflection;
pub mod symmetry;

pub use pressure::pressure_stiffness_note;

use crate::geometry::mesh::{gather, Edge, EdgePoint, LocalBasis, Mesh, MeshError};
use crate::geometry::{self, Patch};
use crate::linalg::{SymmetricMatrix, SymmetricPattern};
use crate::shell::dofs::{DofMap, EquationOrder, Extension};
use crate::shell::loads::{self, EdgeLoad};
use crate::shell::material::SectionModel;
use crate::shell::{self, Energy, Forms, Natural, NaturalRate, Order, RateRequest, Section, SectionRate, V3};
use crate::study::expr::PointVars;
use crate::study::{FieldError, GeometrySpec, LoadSpec, Study};
use std::sync::Mutex;

/// Errors building or evaluating a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A study field is unusable (with its path).
    #[error("{}: {}", .0.path, .0.message)]
    Field(FieldError),
    /// The current state is inadmissible (a degenerate element): Newton must cut the step.
    #[error("inadmissible state: {0}")]
    Inadmissible(String),
    /// Linear algebra failure.
    #[error("linear algebra: {0}")]
    Linalg(#[from] crate::linalg::LinalgError),
}

impl From<FieldError> for ModelError {
    fn from(e: FieldError) -> Self {
        ModelError::Field(e)
    }
}

/// Energies of a state, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyParts {
    /// Stretching and bending strain energy (with stimulus), J.
    pub strain: Energy,
    /// Work of the loads, J (potential = −work; pressure term exact on closed surfaces only).
    pub work: f64,
}

impl EnergyParts {
    /// Total potential energy, J.
    pub fn total(&self) -> f64 {
        self.strain.total() - self.work
    }
}

/// Result of an assembly.
pub struct Assembled {
    /// Energies.
    pub energy: EnergyParts,
    /// Residual at the equations (N).
    pub residual: Vec<f64>,
    /// Tangent at the equations (N/m), when asked for.
    pub tangent: Option<SymmetricMatrix>,
    /// Per equation, the sum of the magnitudes of the element contributions to the residual
    /// (its norm is the internal force scale of the convergence test).
    pub magnitude: Vec<f64>,
    /// `∂R/∂p` at the equations (N per unit of p) for the [`PointRates`] given to
    /// [`ShellModel::assemble_with_rate`] (None without them, or for `Order::Energy`).
    pub rate: Option<Vec<f64>>,
}

/// Rates with respect to a scalar parameter p of the per-Gauss-point data of a
/// [`Configuration`] (index as [`Mesh::points`]), for [`ShellModel::assemble_with_rate`]: all
/// else (loads, supports, load factor) is taken as independent of p. Built by [`point_rates`],
/// or directly where the dependence is known analytically.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRates {
    /// `∂(section)/∂p` per Gauss point.
    pub sections: Vec<SectionRate>,
    /// `∂(natural data)/∂p` per Gauss point.
    pub naturals: Vec<NaturalRate>,
}

/// The per-point rates `(plus − minus)/(2h)` of the configurations at p − h and p + h: a central
/// difference of the section and natural data only (O(points) work, no kernel, no assembly;
/// truncation O(h²), exact where they are linear in p). None when anything else differs between
/// the two (loads, traction, pressure, point and edge loads, edge moments, springs, DOF map and
/// prescribed values, load factor, load-stiffness flag) or the point counts differ: then `∂R/∂p`
/// has parts these rates do not carry and the caller keeps the difference of two residuals.
pub fn point_rates(minus: &Configuration, plus: &Configuration, h: f64) -> Option<PointRates> {
    let same_rest = minus.traction == plus.traction
        && minus.pressure == plus.pressure
        && minus.closure == plus.closure
        && minus.load_factor == plus.load_factor
        && minus.load_stiffness == plus.load_stiffness
        && minus.points == plus.points
        && minus.edges == plus.edges
        && minus.moments == plus.moments
        && minus.closures == plus.closures
        && minus.springs == plus.springs
        && minus.dofs == plus.dofs;
    let same_size = minus.sections.len() == plus.sections.len() && minus.naturals.len() == plus.naturals.len();
    if !(same_rest && same_size && h > 0.0 && h.is_finite()) {
        return None;
    }
    Some(PointRates {
        sections: minus.sections.iter().zip(&plus.sections).map(|(a, b)| SectionRate::central(a, b, h)).collect(),
        naturals: minus.naturals.iter().zip(&plus.naturals).map(|(a, b)| NaturalRate::central(a, b, h)).collect(),
    })
}

/// Which parts of a [`Configuration`] to rebuild ([`Configuration::update`]). Each names the
/// study fields it depends on; a parameter needs the parts its field feeds
/// ([`Parts::for_pointer`]). The load factor is not a part: set [`Configuration::load_factor`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Parts {
    /// The section per Gauss point and the section model: `/material` (thickness, Young's
    /// modulus, Poisson's ratio, layers).
    pub sections: bool,
    /// The natural strains and density ratio per Gauss point: `/stimulus`, `/constants` (the
    /// stimulus expressions) and `/material` (a `layers` stimulus's equivalent monolayer and a
    /// dielectric stretch depend on the section model).
    pub naturals: bool,
    /// Surface traction, pressure, point forces, edge forces and edge moments, and whether the
    /// tangent carries load stiffness: `/loads`, `/points` (where point forces act),
    /// `/solver/linear`.
    pub loads: bool,
    /// The supports: DOF map with prescribed values, and springs: `/supports`, `/points`
    /// (supported corners, spring points). The equation structure must stay that of the model.
    pub dofs: bool,
}

impl Parts {
    /// Everything (what [`configure`] builds).
    pub const ALL: Parts = Parts { sections: true, naturals: true, loads: true, dofs: true };

    /// The parts a study field at JSON pointer `pointer` can change: `/stimulus/…`, `/constants/…`
    /// → naturals; `/material/…` → sections and naturals; `/loads/…` → loads; `/supports/…` →
    /// dofs; `/points/…` → loads and dofs; `load_factor` → none; anything else → all.
    pub fn for_pointer(pointer: &str) -> Parts {
        let none = Parts::default();
        let head = pointer.split('/').nth(1).unwrap_or("");
        match (pointer, head) {
            ("load_factor", _) => none,
            (_, "stimulus" | "constants") => Parts { naturals: true, ..none },
            (_, "material") => Parts { sections: true, naturals: true, ..none },
            (_, "loads") => Parts { loads: true, ..none },
            (_, "supports") => Parts { dofs: true, ..none },
            (_, "points") => Parts { loads: true, dofs: true, ..none },
            _ => Parts::ALL,
        }
    }
}

/// Edge load with its Gauss point.
#[derive(Clone, Debug, PartialEq)]
struct EdgeItem {
    point: EdgePoint,
    load: EdgeLoad,
}

/// Linear spring at a point of an element: energy ½ k Σ_c (u(θ)·e_c)².
#[derive(Clone, Debug, PartialEq)]
struct Spring {
    element: usize,
    n: Vec<f64>,
    components: Vec<usize>,
    stiffness: f64,
}

/// Point force at an arbitrary point.
#[derive(Clone, Debug, PartialEq)]
struct PointLoad {
    functions: Vec<usize>,
    n: Vec<f64>,
    force: V3,
}

/// Elements whose contributions are computed in parallel before being added in order: enough
/// work per wave for the threads, a bounded amount of memory (a cubic element's tangent is 18 kB).
pub const WAVE: usize = 256;

/// Elements per parallel task: large enough that taking one costs nothing, small enough that
/// the threads finish a wave together.
const TASK: usize = 8;

/// One element's energy, residual, local tangent (row-major; symmetric as the pattern reads
/// it) and parameter rate before scattering, and its gathered displacements: buffers reused
/// across elements and assemblies.
#[derive(Debug)]
struct Local {
    energy: EnergyParts,
    ul: Vec<f64>,
    r: Vec<f64>,
    k: Vec<f64>,
    rate: Vec<f64>,
    batch: shell::TangentBatch,
    basis: LocalBasis,
    status: Result<(), ModelError>,
}

impl Default for Local {
    fn default() -> Self {
        Local {
            energy: EnergyParts::default(),
            ul: Vec::new(),
            r: Vec::new(),
            k: Vec::new(),
            rate: Vec::new(),
            batch: shell::TangentBatch::default(),
            basis: LocalBasis::default(),
            status: Ok(()),
        }
    }
}

/// The buffers of [`ShellModel::assemble_with_rate`]: one [`Local`] per element of a wave, one
/// for the serial loads (edge moments, point forces).
#[derive(Debug, Default)]
struct Scratch {
    wave: Vec<Local>,
    serial: Local,
}

/// Equations of the local DOFs (`3 a + i`, None when prescribed) of every element, then of every
/// edge-moment pseudo-element (index `elements + k`, as in the tangent's pattern): computed once
/// at model build, since the equation structure of a model is fixed.
#[derive(Clone, Debug)]
struct ScatterMap {
    ptr: Vec<usize>,
    eq: Vec<Option<usize>>,
}

impl ScatterMap {
    fn new(element_dofs: &[Vec<Option<usize>>]) -> Self {
        let mut ptr = vec![0];
        ptr.extend(element_dofs.iter().scan(0, |n, d| {
            *n += d.len();
            Some(*n)
        }));
        ScatterMap { ptr, eq: element_dofs.concat() }
    }

    fn of(&self, e: usize) -> &[Option<usize>] {
        &self.eq[self.ptr[e]..self.ptr[e + 1]]
    }
}

/// `out = [u[3f + i] for f in functions for i in 0..3]`, reusing `out`'s allocation.
fn gather_into(functions: &[usize], u: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.extend(functions.iter().flat_map(|f| u[3 * f..3 * f + 3].iter().copied()));
}

/// `v` resized to `n` zeros, keeping its allocation.
fn zeroed(v: &mut Vec<f64>, n: usize) -> &mut [f64] {
    v.clear();
    v.resize(n, 0.0);
    &mut v[..]
}

/// Parameter-dependent data: sections, natural strains, loads.
#[derive(Clone, Debug)]
pub struct Configuration {
    /// Section per Gauss point.
    pub sections: Vec<Section>,
    /// Natural strains per Gauss point.
    pub naturals: Vec<Natural>,
    /// Sum of dead surface tractions, N/m².
    pub traction: V3,
    /// Sum of follower pressures, Pa.
    pub pressure: f64,
    /// The point x₀ of the cones that close the shell for the pressure (`closed_by`), m.
    pub closure: Option<V3>,
    /// Load factor.
    pub load_factor: f64,
    /// The section model.
    pub section_model: SectionModel,
    points: Vec<PointLoad>,
    edges: Vec<Vec<EdgeItem>>,
    /// The edges' closing cones of a pressure closed by its edges, each one pseudo-element
    /// after the edge moments (index `mesh elements + moments + k`).
    closures: Vec<loads::EdgeClosure>,
    /// Edge moments, each assembled as one pseudo-element (index `mesh elements + k` in the
    /// tangent's pattern) over the functions of its edge.
    moments: Vec<loads::EdgeMoment>,
    springs: Vec<Spring>,
    /// DOF map (prescribed values may depend on the parameter).
    pub dofs: DofMap,
    /// Include the load stiffness of follower pressure and edge moments in the tangent
    /// (false for a linear analysis, whose operator is the unloaded reference stiffness).
    pub load_stiffness: bool,
    /// The support whose value is the stepped parameter (see [`DofMap::new`]).
    stepped_support: Option<usize>,
    /// The elimination order the equations are numbered in (`order[k]`: the DOF map's own
    /// equation numbered k), when the model chose one ([`EquationOrder`]); every DOF map
    /// rebuilt for this model is numbered by it too.
    order: Option<std::sync::Arc<Vec<usize>>>,
}

/// A shell model: discretization fixed, configuration set per parameter value.
pub struct ShellModel {
    /// Field mesh.
    pub mesh: Mesh,
    /// Sparsity pattern of the tangent on the equations.
    pub pattern: SymmetricPattern,
    /// Current configuration.
    pub config: Configuration,
    /// Element-local to equation indices.
    scatter: ScatterMap,
    /// Per element and pseudo-element (the scatter map's order), how its local arrays extend
    /// to its slots where point supports link DOFs (empty for all others).
    extensions: Vec<Extension>,
    /// Buffers of one assembly, reused across assemblies.
    scratch: Mutex<Scratch>,
    /// The threads that share its element waves.
    helpers: helpers::Helpers,
}

/// The equations of every element's local DOFs on `dofs`, then of every edge moment's
/// pseudo-element: what a tangent pattern on that DOF map is built from.
fn element_equations(
    mesh: &Mesh,
    moments: &[loads::EdgeMoment],
    closures: &[loads::EdgeClosure],
    dofs: &DofMap,
) -> Vec<Vec<Option<usize>>> {
    element_functions(mesh, moments, closures).map(|f| dofs.element_slots(f)).collect()
}

/// How every element's and pseudo-element's local arrays extend to their slots on `dofs`.
fn element_extensions(
    mesh: &Mesh,
    moments: &[loads::EdgeMoment],
    closures: &[loads::EdgeClosure],
    dofs: &DofMap,
) -> Vec<Extension> {
    element_functions(mesh, moments, closures).map(|f| dofs.extension(f)).collect()
}

/// Adds element `e`'s local matrix `local` to `m` on `pattern`, extended to its slots by `ext`.
fn add_extended(pattern: &SymmetricPattern, m: &mut SymmetricMatrix, e: usize, ext: &Extension, local: &[f64]) {
    match ext.is_empty() {
        true => pattern.add_element(m, e, local),
        false => pattern.add_element(m, e, &ext.matrix(local)),
    }
}

/// An element's mass matrix on its 3·nf DOFs (row-major, into `local`) from its scalar Gram
/// matrix `scalar` (nf × nf): `∫ N_a N_b dA` on each component's diagonal.
fn component_mass(nf: usize, scalar: &[f64], local: &mut Vec<f64>) {
    let nd = 3 * nf;
    local.clear();
    local.resize(nd * nd, 0.0);
    for (ab, v) in scalar.iter().enumerate() {
        let (a, b) = (ab / nf, ab % nf);
        (0..3).for_each(|i| local[(3 * a + i) * nd + 3 * b + i] = *v);
    }
}

/// The functions of every element, then of every edge moment's and closing cone's
/// pseudo-element, in the tangent pattern's element order.
fn element_functions<'a>(
    mesh: &'a Mesh,
    moments: &'a [loads::EdgeMoment],
    closures: &'a [loads::EdgeClosure],
) -> impl Iterator<Item = &'a [usize]> {
    let elements = mesh.elements.iter().map(|e| &e.functions[..]);
    let moments = moments.iter().map(|m| &m.functions[..]);
    elements.chain(moments).chain(closures.iter().map(|c| &c.functions[..]))
}

/// The closing cones of every edge the patch has ([`Mesh::boundary_edges`]; a pressure closed by
/// its edges).
fn edge_closures(mesh: &Mesh) -> Vec<loads::EdgeClosure> {
    let sign = |e: Edge| if matches!(e, Edge::U0 | Edge::V1) { 1.0 } else { -1.0 };
    mesh.boundary_edges()
        .into_iter()
        .map(|(edge, edge_points)| {
            let along = 1 - edge.across().0;
            let functions = mesh.edge_row(edge, 0);
            let points: Vec<loads::ClosurePoint> = edge_points
                .iter()
                .map(|ep| {
                    let local = &mesh.elements[ep.element].functions;
                    let pick = |v: &[f64]| {
                        let at = |f: &usize| local.iter().position(|g| g == f).map_or(0.0, |k| v[k]);
                        functions.iter().map(at).collect::<Vec<_>>()
                    };
                    loads::ClosurePoint {
                        n: pick(&ep.basis.n),
                        t: pick(&ep.basis.d[along]),
                        x: mesh.reference_point(ep.uv),
                        xt: ep.frame.a[along],
                        wt: ep.length / ep.frame.a[along].norm(),
                        ds: ep.length,
                    }
                })
                .collect();
            let length = points.iter().map(|p| p.ds).sum();
            loads::EdgeClosure { functions, points, length, sign: sign(edge) }
        })
        .collect()
}

/// Builds the reference patch of a study.
pub fn build_patch(g: &GeometrySpec) -> Result<Patch, FieldError> {
    let r = |d: f64| d.to_radians();
    let full = |d: f64| if (d - 360.0).abs() < 1e-12 { std::f64::consts::TAU } else { r(d) };
    let res = match g {
        GeometrySpec::Rectangle { lx, ly } => geometry::rectangle(*lx, *ly),
        GeometrySpec::CylindricalPanel { radius, length, angle_deg, from_deg } => {
            let from = from_deg.map_or(-0.5 * r(*angle_deg), r);
            geometry::cylindrical_panel_from(*radius, *length, from, r(*angle_deg))
        }
        GeometrySpec::Cylinder { radius, length } => geometry::cylinder(*radius, *length),
        GeometrySpec::Annulus { inner, outer, angle_deg, slit } => {
            geometry::annulus(*inner, *outer, full(*angle_deg), *slit)
        }
        GeometrySpec::SphericalPatch { radius, polar_deg, azimuth_deg } => geometry::spherical_patch(
            *radius,
            polar_deg.map(r),
            [r(azimuth_deg[0]), r(azimuth_deg[0]) + full(azimuth_deg[1] - azimuth_deg[0])],
        ),
        GeometrySpec::SphericalCap { radius, polar_angle_deg } => geometry::spherical_cap(*radius, r(*polar_angle_deg)),
        GeometrySpec::Hemisphere { radius } => geometry::hemisphere(*radius),
        GeometrySpec::SphericalZone { radius, polar_min_deg, polar_max_deg } => {
            geometry::spherical_zone(*radius, r(*polar_min_deg), r(*polar_max_deg))
        }
        GeometrySpec::Capsule { radius, length } => geometry::capsule(*radius, *length),
        GeometrySpec::BarrelLobe { radius, length, bulge, angle_deg } => {
            geometry::barrel_lobe(*radius, *length, *bulge, full(*angle_deg))
        }
        GeometrySpec::ControlNet { degree, knots, points, weights, closed } => {
            geometry::from_control_net(*degree, knots.clone(), points.clone(), weights.clone(), *closed)
        }
    };
    res.map_err(|e| FieldError::new("/geometry", e.to_string()))
}

/// The mesh of `study`'s geometry and discretization with its imperfection, with the field of a
/// mismatch.
pub fn build_mesh(study: &Study) -> Result<Mesh, FieldError> {
    let patch = build_patch(&study.geometry)?;
    let d = &study.discretization;
    let mut mesh = Mesh::new(patch, d.degree, d.elements, d.quadrature).map_err(|e| match e {
        MeshError::Alignment { dir, .. } => FieldError::new(format!("/discretization/elements/{dir}"), e.to_string()),
        e => FieldError::new("/geometry", e.to_string()),
    })?;
    if let Some(shift) = crate::study::compile::imperfection(&mesh, study)? {
        mesh.perturb(shift)
            .map_err(|e| FieldError::new("/imperfection/amplitude", format!("the imperfect surface: {e}")))?;
    }
    Ok(mesh)
}

impl ShellModel {
    /// Builds the discretization and the configuration of `study` at load factor `load_factor`.
    pub fn new(study: &Study, load_factor: f64, stepped_support: Option<usize>) -> Result<Self, ModelError> {
        Self::on_mesh(build_mesh(study)?, study, load_factor, stepped_support)
    }

    /// [`ShellModel::new`] with the equations numbered by `order` (`new` takes
    /// [`EquationOrder::Auto`]).
    pub fn with_order(
        study: &Study,
        load_factor: f64,
        stepped_support: Option<usize>,
        order: EquationOrder,
    ) -> Result<Self, ModelError> {
        Self::on_mesh_ordered(build_mesh(study)?, study, load_factor, stepped_support, order)
    }

    /// [`ShellModel::new`] on a mesh already built from `study` ([`build_mesh`]; admission
    /// checks it first and hands it on, so that a large model's mesh is built once).
    pub fn on_mesh(
        mesh: Mesh,
        study: &Study,
        load_factor: f64,
        stepped_support: Option<usize>,
    ) -> Result<Self, ModelError> {
        Self::on_mesh_ordered(mesh, study, load_factor, stepped_support, EquationOrder::Auto)
    }

    /// [`ShellModel::on_mesh`] with the equations numbered by `order`.
    pub fn on_mesh_ordered(
        mesh: Mesh,
        study: &Study,
        load_factor: f64,
        stepped_support: Option<usize>,
        order: EquationOrder,
    ) -> Result<Self, ModelError> {
        let mut config = configure(&mesh, study, load_factor, stepped_support)?;
        config.order = order.order(&mesh, &config.dofs).map(std::sync::Arc::new);
        config.number_equations();
        let element_dofs = element_equations(&mesh, &config.moments, &config.closures, &config.dofs);
        let pattern = SymmetricPattern::new(config.dofs.n_equations, &element_dofs)?;
        let scatter = ScatterMap::new(&element_dofs);
        let extensions = element_extensions(&mesh, &config.moments, &config.closures, &config.dofs);
        Ok(ShellModel {
            mesh,
            pattern,
            config,
            scatter,
            extensions,
            scratch: Default::default(),
            helpers: Default::default(),
        })
    }

    /// Replaces the parameter-dependent data (same discretization and supports); returns the
    /// previous configuration (callers may keep it for reuse).
    pub fn reconfigure(
        &mut self,
        study: &Study,
        load_factor: f64,
        stepped_support: Option<usize>,
    ) -> Result<Configuration, ModelError> {
        let mut c = configure(&self.mesh, study, load_factor, stepped_support)?;
        c.order = self.config.order.clone();
        c.number_equations();
        self.replace_config(c)
    }

    /// [`ShellModel::reconfigure`] rebuilding only `parts` of the current configuration from
    /// `study` (same load factor and stepped support); returns the previous configuration.
    pub fn reconfigure_parts(&mut self, study: &Study, parts: Parts) -> Result<Configuration, ModelError> {
        let mut c = self.config.clone();
        c.update(&self.mesh, study, parts)?;
        self.replace_config(c)
    }

    /// Installs `c` after checking that it keeps the model's equation structure and load items
    /// (the pattern and scatter map were built for them).
    fn replace_config(&mut self, c: Configuration) -> Result<Configuration, ModelError> {
        let same_moments = c.moments.len() == self.config.moments.len()
            && c.moments.iter().zip(&self.config.moments).all(|(a, b)| a.functions == b.functions)
            && c.closures.len() == self.config.closures.len();
        if c.dofs.equation != self.config.dofs.equation || c.dofs.links != self.config.dofs.links || !same_moments {
            return Err(FieldError::new("/parameter/path", "the parameter changes the supports' DOF structure").into());
        }
        Ok(std::mem::replace(&mut self.config, c))
    }

    /// True when the equations are numbered in a fill-reducing elimination order
    /// ([`EquationOrder`]): the factorization takes them as they are.
    pub fn equations_in_elimination_order(&self) -> bool {
        self.config.order.is_some()
    }

    /// A solver for this model's tangents, its symbolic analysis done: in the equations' own
    /// order when they are numbered in an elimination order, by AMD otherwise.
    pub fn tangent_solver(&self) -> Result<crate::linalg::LdltSolver, crate::linalg::LinalgError> {
        let ordering = if self.equations_in_elimination_order() {
            crate::linalg::FillOrdering::Identity
        } else {
            crate::linalg::FillOrdering::Amd
        };
        crate::linalg::LdltSolver::with_options(
            &self.pattern,
            crate::linalg::LdltOptions { ordering, ..Default::default() },
        )
    }

    /// Number of unknowns.
    pub fn n_equations(&self) -> usize {
        self.config.dofs.n_equations
    }

    /// Full DOF vector from the unknowns.
    pub fn full(&self, q: &[f64]) -> Vec<f64> {
        self.config.dofs.expand(q, self.config.load_factor)
    }

    /// Energy, residual and (for `Order::Tangent`) tangent at the unknowns `q`
    /// ([`ShellModel::assemble_with_rate`] without rates).
    pub fn assemble(&self, q: &[f64], order: Order) -> Result<Assembled, ModelError> {
        self.assemble_with_rate(q, order, None)
    }

    /// Energy, residual, (for `Order::Tangent`) tangent and, given the per-point `rates` of the
    /// configuration's data with respect to a parameter p, `∂R/∂p` ([`Assembled::rate`]; not
    /// for `Order::Energy`), all in one pass over the elements at the unknowns `q`.
    ///
    /// Deterministic for any thread count: element contributions are computed in parallel in
    /// waves of [`WAVE`] elements into buffers owned by the model, then added in element order
    /// by one thread, so every sum has the same operands in the same order whatever the number
    /// of threads. (The buffers are reused: allocating them per element on the workers and
    /// freeing them here cost 30 % of the assembly time through glibc's per-thread arenas.)
    /// Nothing is allocated per element or Gauss point; the local tangent is scattered through
    /// the pattern's precomputed map, and symmetrized only where a follower pressure adds its
    /// non-symmetric load stiffness (the shell kernel's and the springs' are exactly symmetric).
    ///
    /// # Panics
    /// If `rates` does not have one entry per Gauss point.
    pub fn assemble_with_rate(
        &self,
        q: &[f64],
        order: Order,
        rates: Option<&PointRates>,
    ) -> Result<Assembled, ModelError> {
        if let Some(r) = rates {
            let n = self.mesh.points.len();
            assert!(r.sections.len() == n && r.naturals.len() == n, "assemble_with_rate: {n} point rates expected");
        }
        let rates = rates.filter(|_| order != Order::Energy);
        let u = self.full(q);
        let neq = self.n_equations();
        let mut total = Assembled {
            energy: EnergyParts::default(),
            residual: vec![0.0; neq],
            tangent: (order == Order::Tangent).then(|| self.pattern.zeros()),
            magnitude: vec![0.0; neq],
            rate: rates.map(|_| vec![0.0; neq]),
        };
        let mut scratch = self.scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let Scratch { wave, serial } = &mut *scratch;
        self.for_each_element(&u, order, rates, wave, |e, l| self.scatter(e, l, &mut total))?;
        self.add_point_loads(&u, serial, &mut total);
        self.add_edge_moments(&u, order, serial, &mut total);
        self.add_closures(&u, order, serial, &mut total);
        Ok(total)
    }

    /// Hands every element's local terms at full DOFs `u` to `add`, in element order. They are
    /// computed in parallel in waves of [`WAVE`] elements into the buffers `locals` and added by
    /// one thread, so every sum has the same operands in the same order whatever the number of
    /// threads (rayon's configured count, `RAYON_NUM_THREADS`, or the pool a caller installs).
    /// A local tangent carrying a follower pressure's load stiffness is symmetrized.
    fn for_each_element(
        &self,
        u: &[f64],
        order: Order,
        rates: Option<&PointRates>,
        locals: &mut Vec<Local>,
        mut add: impl FnMut(usize, &Local),
    ) -> Result<(), ModelError> {
        let n_el = self.mesh.elements.len();
        let symmetrize_local = self.pressure_stiffness(order);
        let threads = rayon::current_num_threads().max(1);
        locals.resize_with(WAVE.min(n_el), Local::default);
        for first in (0..n_el).step_by(WAVE) {
            let wave = &mut locals[..WAVE.min(n_el - first)];
            let compute = |start: usize, task: &mut [Local]| {
                for (i, l) in task.iter_mut().enumerate() {
                    l.status = self.element_into(first + start + i, u, order, rates, l);
                    if symmetrize_local && l.status.is_ok() {
                        symmetrize(&mut l.k);
                    }
                }
            };
            // Tasks of TASK elements taken in turn by this thread and the model's helpers (a
            // small model's wave runs 11 % faster than on rayon's pool, whose idle workers spin
            // between its assemblies).
            let helpers = threads.min(wave.len().div_ceil(TASK)) - 1;
            let tasks = std::sync::Mutex::new(wave.chunks_mut(TASK).enumerate());
            let work = || loop {
                let next = tasks.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).next();
                let Some((t, task)) = next else { break };
                compute(t * TASK, task);
            };
            self.helpers.run(helpers, &work);
            for (i, l) in wave.iter_mut().enumerate() {
                std::mem::replace(&mut l.status, Ok(()))?;
                add(first + i, l);
            }
        }
        Ok(())
    }

    /// The tangent pattern of another DOF map of this model (a stability class's), built like
    /// the model's own: the mesh's elements, then its edge-moment pseudo-elements.
    pub fn pattern_on(&self, dofs: &DofMap) -> Result<SymmetricPattern, ModelError> {
        let element_dofs = element_equations(&self.mesh, &self.config.moments, &self.config.closures, dofs);
        Ok(SymmetricPattern::new(dofs.n_equations, &element_dofs)?)
    }

    /// How every element's and pseudo-element's local arrays extend to their slots on another
    /// DOF map ([`ShellModel::pattern_on`]'s element order; empty where no link reaches).
    pub fn extensions_on(&self, dofs: &DofMap) -> Vec<Extension> {
        element_extensions(&self.mesh, &self.config.moments, &self.config.closures, dofs)
    }

    /// The tangent at full DOFs `u` on other DOF maps' patterns ([`ShellModel::pattern_on`]),
    /// each given with its extensions ([`ShellModel::extensions_on`]), in one pass over the
    /// elements: the operators of the stability classes of a symmetry-reduced model
    /// (`model::symmetry`).
    pub fn tangents_on(
        &self,
        u: &[f64],
        maps: &[(&SymmetricPattern, &[Extension])],
    ) -> Result<Vec<SymmetricMatrix>, ModelError> {
        let mut k: Vec<SymmetricMatrix> = maps.iter().map(|(p, _)| p.zeros()).collect();
        let add = |k: &mut Vec<SymmetricMatrix>, e: usize, local: &[f64]| {
            for ((p, ext), m) in maps.iter().zip(k.iter_mut()) {
                add_extended(p, m, e, &ext[e], local);
            }
        };
        let mut scratch = self.scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let Scratch { wave, serial } = &mut *scratch;
        self.for_each_element(u, Order::Tangent, None, wave, |e, l| add(&mut k, e, &l.k))?;
        let n_el = self.mesh.elements.len();
        for (i, m) in self.config.moments.iter().enumerate() {
            if self.edge_moment_terms(m, u, Order::Tangent, serial).1 {
                add(&mut k, n_el + i, &serial.k);
            }
        }
        let first = n_el + self.config.moments.len();
        for (i, c) in self.config.closures.iter().enumerate() {
            if self.closure_terms(c, u, Order::Tangent, serial).1 {
                add(&mut k, first + i, &serial.k);
            }
        }
        Ok(k)
    }

    /// True when the element tangents of `order` carry a follower pressure's load stiffness.
    fn pressure_stiffness(&self, order: Order) -> bool {
        order == Order::Tangent && self.config.load_stiffness && self.config.pressure != 0.0
    }

    /// The edge moments' residual, load stiffness and work (one pseudo-element each).
    fn add_edge_moments(&self, u: &[f64], order: Order, l: &mut Local, total: &mut Assembled) {
        let n_el = self.mesh.elements.len();
        for (k, m) in self.config.moments.iter().enumerate() {
            let (work, with_k) = self.edge_moment_terms(m, u, order, l);
            total.energy.work += work;
            self.add_local(n_el + k, &l.r, None, if with_k { &l.k } else { &[] }, total);
        }
    }

    /// The edges' closing cones' residual, load stiffness and work (one pseudo-element each,
    /// after the edge moments).
    fn add_closures(&self, u: &[f64], order: Order, l: &mut Local, total: &mut Assembled) {
        let first = self.mesh.elements.len() + self.config.moments.len();
        for (k, c) in self.config.closures.iter().enumerate() {
            let (work, with_k) = self.closure_terms(c, u, order, l);
            total.energy.work += work;
            self.add_local(first + k, &l.r, None, if with_k { &l.k } else { &[] }, total);
        }
    }

    /// One closing cone's residual and (for `Order::Tangent` with load stiffness) tangent into
    /// `l.r` and `l.k` ([`ShellModel::pseudo_terms`]); returns its work and whether the tangent
    /// was made.
    fn closure_terms(&self, cl: &loads::EdgeClosure, u: &[f64], order: Order, l: &mut Local) -> (f64, bool) {
        let p = self.config.load_factor * self.config.pressure;
        self.pseudo_terms(&cl.functions, u, order, l, |ul, r, k| cl.add(ul, p, r, k))
    }

    /// One edge moment's residual and (for `Order::Tangent` with load stiffness) tangent into
    /// `l.r` and `l.k`; returns its work and whether the tangent was made.
    fn edge_moment_terms(&self, m: &loads::EdgeMoment, u: &[f64], order: Order, l: &mut Local) -> (f64, bool) {
        let lf = self.config.load_factor;
        self.pseudo_terms(&m.functions, u, order, l, |ul, r, k| m.add(ul, lf, r, k).0)
    }

    /// A pseudo-element's (edge moment's, closing cone's) local terms over `functions` at full
    /// DOFs `u`: `add(ul, residual, tangent)` fills them and returns the work. The tangent is
    /// asked for `Order::Tangent` with load stiffness and symmetrized (an edge rotation's
    /// Hessian is not symmetric: the symmetric solver uses ½(K + Kᵀ); a cone's is, to round-off).
    fn pseudo_terms(
        &self,
        functions: &[usize],
        u: &[f64],
        order: Order,
        l: &mut Local,
        add: impl FnOnce(&[f64], &mut [f64], Option<&mut [f64]>) -> f64,
    ) -> (f64, bool) {
        gather_into(functions, u, &mut l.ul);
        let nd = l.ul.len();
        let with_k = order == Order::Tangent && self.config.load_stiffness;
        let r = zeroed(&mut l.r, nd);
        let kl = zeroed(&mut l.k, if with_k { nd * nd } else { 0 });
        let work = add(&l.ul, r, with_k.then_some(&mut *kl));
        if with_k {
            symmetrize(kl);
        }
        (work, with_k)
    }

    /// Adds element `e`'s contributions to the global arrays.
    fn scatter(&self, e: usize, l: &Local, total: &mut Assembled) {
        total.energy.strain += l.energy.strain;
        total.energy.work += l.energy.work;
        let with_rate = total.rate.is_some() && !l.rate.is_empty();
        self.add_local(e, &l.r, with_rate.then_some(&l.rate[..]), &l.k, total);
    }

    /// Adds the local residual `r`, rate and tangent `k` (when the assembly makes one) of
    /// element or pseudo-element `e` to `total`, extended to its slots where point supports
    /// link its DOFs.
    fn add_local<'a>(&self, e: usize, r: &'a [f64], rate: Option<&'a [f64]>, k: &[f64], total: &mut Assembled) {
        let eqs = self.scatter.of(e);
        let ext = &self.extensions[e];
        let extended = |v: &'a [f64]| -> std::borrow::Cow<'a, [f64]> {
            if ext.is_empty() {
                v.into()
            } else {
                ext.vector(v).into()
            }
        };
        add_vector(eqs, &extended(r), &mut total.residual, Some(&mut total.magnitude));
        if let (Some(out), Some(rate)) = (total.rate.as_mut(), rate) {
            add_vector(eqs, &extended(rate), out, None);
        }
        if let Some(t) = total.tangent.as_mut().filter(|_| !k.is_empty()) {
            add_extended(&self.pattern, t, e, ext, k);
        }
    }

    /// Local residual and tangent (row-major, unsymmetrized) of element `e` at full DOFs `u`.
    pub fn element(
        &self,
        e: usize,
        u: &[f64],
        order: Order,
        energy: &mut EnergyParts,
    ) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let mut l = Local::default();
        self.element_into(e, u, order, None, &mut l)?;
        energy.strain += l.energy.strain;
        energy.work += l.energy.work;
        Ok((l.r, l.k))
    }

    /// Local `∂R/∂p` of element `e` at full DOFs `u` for the per-point `rates` (the element's
    /// part of [`Assembled::rate`], local order `3 a + i`).
    pub fn element_rate(&self, e: usize, u: &[f64], rates: &PointRates) -> Result<Vec<f64>, ModelError> {
        let mut l = Local::default();
        self.element_into(e, u, Order::Residual, Some(rates), &mut l)?;
        Ok(l.rate)
    }

    /// Element `e`'s energy, residual, tangent (row-major, unsymmetrized; for `Order::Tangent`)
    /// and rate (given `rates`) at full DOFs `u` into the buffers of `l` (resized and zeroed here).
    fn element_into(
        &self,
        e: usize,
        u: &[f64],
        order: Order,
        rates: Option<&PointRates>,
        l: &mut Local,
    ) -> Result<(), ModelError> {
        let el = &self.mesh.elements[e];
        gather_into(&el.functions, u, &mut l.ul);
        let nd = l.ul.len();
        let rates = rates.filter(|_| order != Order::Energy);
        l.energy = EnergyParts::default();
        let Local { energy, ul, r, k, rate, batch, basis, .. } = l;
        let (ul, r) = (&ul[..], zeroed(r, nd));
        let k = zeroed(k, if order == Order::Tangent { nd * nd } else { 0 });
        let rate = zeroed(rate, if rates.is_some() { nd } else { 0 });
        let c = &self.config;
        batch.start(el.functions.len());
        for qi in el.points.clone() {
            let qp = &self.mesh.points[qi];
            self.mesh.point_basis_into(e, qi, basis);
            let b = basis.derivs();
            let frame = shell::current_frame(&qp.reference.frame, &b, ul);
            let cur = Forms::new(frame)
                .map_err(|err| ModelError::Inadmissible(format!("element {e} at (u, v) = {:?}: {err}", qp.uv)))?;
            let request =
                rates.map(|p| RateRequest { section: &p.sections[qi], natural: &p.naturals[qi], out: &mut *rate });
            let point = shell::PointData {
                reference: &qp.reference,
                current: &cur,
                section: &c.sections[qi],
                natural: &c.naturals[qi],
                basis: b,
                weight: qp.area,
            };
            let hess = shell::add_point_terms(&point, order, &mut energy.strain, r, request);
            if let Some(h) = hess {
                batch.push(&h, &b);
            }
            if order == Order::Energy {
                continue;
            }
            let lf = c.load_factor;
            if c.traction != V3::zeros() {
                energy.work += loads::add_dead(&basis.n, &c.traction, ul, lf * qp.area, r);
            }
            if c.pressure != 0.0 {
                let x = qp.x + loads::displacement(&basis.n, ul);
                let tk = (order == Order::Tangent && c.load_stiffness).then_some(&mut *k);
                energy.work += c.add_pressure(&frame, &x, basis, lf * qp.param_weight, r, tk);
            }
        }
        batch.add_to(k);
        for sp in c.springs.iter().filter(|s| s.element == e) {
            let w = loads::displacement(&sp.n, ul);
            for &comp in &sp.components {
                // Counted with the loads' potential (total energy), not the shell's strain energy.
                energy.work -= 0.5 * sp.stiffness * w[comp] * w[comp];
                for (a, na) in sp.n.iter().enumerate() {
                    r[3 * a + comp] += sp.stiffness * w[comp] * na;
                    if order == Order::Tangent {
                        // Each pair once, written to both places: exactly symmetric.
                        for (b, nb) in sp.n.iter().enumerate().skip(a) {
                            let v = sp.stiffness * na * nb;
                            k[(3 * a + comp) * nd + 3 * b + comp] += v;
                            if b != a {
                                k[(3 * b + comp) * nd + 3 * a + comp] += v;
                            }
                        }
                    }
                }
            }
        }
        for item in &c.edges[e] {
            energy.work += loads::add_edge(&item.point, &item.load, ul, c.load_factor, r);
        }
        Ok(())
    }

    fn add_point_loads(&self, u: &[f64], l: &mut Local, total: &mut Assembled) {
        let c = &self.config;
        for p in &c.points {
            gather_into(&p.functions, u, &mut l.ul);
            let r = zeroed(&mut l.r, l.ul.len());
            total.energy.work += loads::add_dead(&p.n, &p.force, &l.ul, c.load_factor, r);
            c.dofs.add_local(&p.functions, r, &mut total.residual);
            let magnitudes: Vec<f64> = r.iter().map(|x| x.abs()).collect();
            c.dofs.add_local(&p.functions, &magnitudes, &mut total.magnitude);
        }
    }

    /// The rotations of every edge-moment point at unknowns `q`, unwrapped into continuous ones
    /// from `reference` (the rotations at a nearby state of the same path, rad; empty = the
    /// reference configuration, all zero), and the work they add to [`ShellModel::assemble`]'s,
    /// which sees each rotation only modulo 2π (an `atan2` from a fixed direction): returns
    /// (the continuous rotations, the work correction in J). A path step turns an edge by much
    /// less than π, so taking the nearest 2π-branch to the reference follows the rotation
    /// through any number of turns.
    pub fn unwrapped_edge_rotations(&self, q: &[f64], reference: &[f64]) -> (Vec<f64>, f64) {
        let u = self.full(q);
        let c = &self.config;
        let mut out = Vec::with_capacity(c.moments.len());
        let mut extra = 0.0;
        for (k, m) in c.moments.iter().enumerate() {
            let mut scratch = vec![0.0; 3 * m.functions.len()];
            let (_, theta) = m.add(&gather(&m.functions, &u), c.load_factor, &mut scratch, None);
            let before = reference.get(k).copied().unwrap_or(0.0);
            let continuous = theta + ((before - theta) / std::f64::consts::TAU).round() * std::f64::consts::TAU;
            // The assembled work is c θ with θ ∈ (−π, π]; the continuous rotation adds c (θ_cont − θ).
            extra += c.load_factor * m.moment * m.length * (continuous - theta);
            out.push(continuous);
        }
        (out, extra)
    }

    /// The L² Gram ("mass") matrix of the displacement basis on the equations,
    /// `M_(I,i)(J,j) = δ_ij ∫ N_I N_J dA` (reference area, m²), in the tangent's pattern.
    pub fn mass_matrix(&self) -> SymmetricMatrix {
        self.mass_matrix_on(&self.pattern, &self.extensions)
    }

    /// [`ShellModel::mass_matrix`] on another DOF map's `pattern` (see [`ShellModel::tangents_on`]).
    pub fn mass_matrix_on(&self, pattern: &SymmetricPattern, extensions: &[Extension]) -> SymmetricMatrix {
        let mut m = pattern.zeros();
        let (mut basis, mut scalar, mut local) = (LocalBasis::default(), Vec::new(), Vec::new());
        for e in 0..self.mesh.elements.len() {
            let nf = self.element_mass(e, &mut basis, &mut scalar);
            component_mass(nf, &scalar, &mut local);
            add_extended(pattern, &mut m, e, &extensions[e], &local);
        }
        m
    }

    /// The diagonal of [`ShellModel::mass_matrix`] (one value per equation, m²) without the
    /// matrix.
    pub fn mass_diagonal(&self) -> Vec<f64> {
        let mut diag = vec![0.0; self.n_equations()];
        let (mut basis, mut scalar) = (LocalBasis::default(), Vec::new());
        for e in 0..self.mesh.elements.len() {
            let nf = self.element_mass(e, &mut basis, &mut scalar);
            let eqs = self.scatter.of(e);
            if !self.extensions[e].is_empty() {
                self.add_linked_mass_diagonal(e, nf, &scalar, &mut diag);
                continue;
            }
            // A pair of functions adds to a diagonal entry where both carry the same equation
            // (a = b, or a periodic seam's duplicate).
            for (ab, v) in scalar.iter().enumerate() {
                let (a, b) = (ab / nf, ab % nf);
                for i in 0..3 {
                    if let (Some(q), true) = (eqs[3 * a + i], eqs[3 * a + i] == eqs[3 * b + i]) {
                        diag[q] += v;
                    }
                }
            }
        }
        diag
    }

    /// [`ShellModel::mass_diagonal`]'s share of element `e` (scalar Gram matrix `scalar`, nf
    /// functions) whose DOFs point supports link: the diagonal of its extended matrix `TᵀMT`,
    /// each pair of slots on the same equation.
    fn add_linked_mass_diagonal(&self, e: usize, nf: usize, scalar: &[f64], diag: &mut [f64]) {
        let mut local = Vec::new();
        component_mass(nf, scalar, &mut local);
        let (ext, eqs) = (&self.extensions[e], self.scatter.of(e));
        let m = ext.matrix(&local);
        let n = eqs.len();
        for a in 0..n {
            for b in 0..n {
                if let (Some(q), true) = (eqs[a], eqs[a] == eqs[b]) {
                    diag[q] += m[a * n + b];
                }
            }
        }
    }

    /// Element `e`'s scalar Gram matrix `∫ N_a N_b dA` (nf × nf, row-major) into `scalar`;
    /// returns nf.
    fn element_mass(&self, e: usize, basis: &mut LocalBasis, scalar: &mut Vec<f64>) -> usize {
        let el = &self.mesh.elements[e];
        let nf = el.functions.len();
        scalar.clear();
        scalar.resize(nf * nf, 0.0);
        for qi in el.points.clone() {
            self.mesh.point_basis_into(e, qi, basis);
            let w = self.mesh.points[qi].area;
            for (row, na) in scalar.chunks_exact_mut(nf).zip(&basis.n) {
                row.iter_mut().zip(&basis.n).for_each(|(s, nb)| *s += w * na * nb);
            }
        }
        nf
    }
}

/// `global[eqs[a]] += local[a]` (and `magnitude[eqs[a]] += |local[a]|`) over the free local DOFs.
fn add_vector(eqs: &[Option<usize>], local: &[f64], global: &mut [f64], mut magnitude: Option<&mut Vec<f64>>) {
    for (eq, v) in eqs.iter().zip(local) {
        if let Some(q) = eq {
            global[*q] += v;
            if let Some(m) = magnitude.as_deref_mut() {
                m[*q] += v.abs();
            }
        }
    }
}

/// `½(K + Kᵀ)`: the global load stiffness of a follower pressure is symmetric up to boundary
/// terms that vanish where the boundary is held (THEORY §4), so the symmetric solver uses this part.
fn symmetrize(k: &mut [f64]) {
    let n = (k.len() as f64).sqrt().round() as usize;
    for i in 0..n {
        for j in i + 1..n {
            let m = 0.5 * (k[i * n + j] + k[j * n + i]);
            k[i * n + j] = m;
            k[j * n + i] = m;
        }
    }
}

/// Parameter-dependent data of a study on a mesh: every [`Parts`] built from `study`, at load
/// factor `load_factor`, with `stepped_support` the support whose value is the stepped parameter.
pub fn configure(
    mesh: &Mesh,
    study: &Study,
    load_factor: f64,
    stepped_support: Option<usize>,
) -> Result<Configuration, ModelError> {
    let mut c = Configuration {
        sections: Vec::new(),
        naturals: Vec::new(),
        traction: V3::zeros(),
        pressure: 0.0,
        closure: None,
        load_factor,
        section_model: crate::study::compile::section_model(&study.material),
        points: Vec::new(),
        edges: Vec::new(),
        moments: Vec::new(),
        closures: Vec::new(),
        springs: Vec::new(),
        dofs: crate::study::compile::dof_map(mesh, study, stepped_support)?,
        load_stiffness: !study.solver.linear,
        stepped_support,
        order: None,
    };
    c.update(mesh, study, Parts { dofs: false, ..Parts::ALL })?;
    c.springs = springs(mesh, study);
    Ok(c)
}

impl Configuration {
    /// The pressure's residual and tangent at a point of parameter weight `w` (times the load
    /// factor): on the surface alone ([`loads::add_pressure`]) or on the body closed by the cones
    /// from its `closure` ([`loads::add_closed_pressure`]). Returns the work.
    #[allow(clippy::too_many_arguments)]
    fn add_pressure(
        &self,
        frame: &shell::SurfaceFrame,
        x: &V3,
        basis: &LocalBasis,
        w: f64,
        r: &mut [f64],
        tk: Option<&mut [f64]>,
    ) -> f64 {
        match &self.closure {
            None => loads::add_pressure(frame, x, basis, self.pressure, w, r, tk),
            Some(x0) => loads::add_closed_pressure(frame, x, x0, basis, self.pressure, w, r, tk),
        }
    }

    /// Rebuilds `parts` from `study` on `mesh`, keeping everything else (the load factor and the
    /// stepped support too). With [`Parts::ALL`] the result equals [`configure`]'s; a part left
    /// out keeps its data even where `study` changed the fields it depends on (see [`Parts`]).
    /// The section model is always taken from `study` (O(layers)).
    ///
    /// Errors: a stimulus that cannot be evaluated (`/stimulus`), a support or load that is
    /// inconsistent (its path). On an error `self` may be partly updated.
    pub fn update(&mut self, mesh: &Mesh, study: &Study, parts: Parts) -> Result<(), ModelError> {
        self.section_model = crate::study::compile::section_model(&study.material);
        if parts.sections {
            self.update_sections(mesh)?;
        }
        if parts.naturals {
            self.update_naturals(mesh, study)?;
        }
        if parts.loads {
            self.update_loads(mesh, study)?;
        }
        if parts.dofs {
            self.dofs = crate::study::compile::dof_map(mesh, study, self.stepped_support)?;
            self.number_equations();
            self.springs = springs(mesh, study);
        }
        Ok(())
    }

    /// Numbers a DOF map just built by the model's elimination order (a map with another
    /// number of equations is left as it is: installing it fails on its structure anyway).
    fn number_equations(&mut self) {
        if let Some(order) = self.order.as_deref().filter(|o| o.len() == self.dofs.n_equations) {
            self.dofs.renumber(order);
        }
    }

    /// Sections per Gauss point from the section model (`/material`).
    fn update_sections(&mut self, mesh: &Mesh) -> Result<(), ModelError> {
        self.sections.clear();
        for qp in &mesh.points {
            let section = self
                .section_model
                .section(&qp.reference, &at_point(qp))
                .map_err(|m| FieldError::new("/material/direction", m))?;
            self.sections.push(section);
        }
        Ok(())
    }

    /// Natural data per Gauss point from `/stimulus`, `/constants` and the section model.
    fn update_naturals(&mut self, mesh: &Mesh, study: &Study) -> Result<(), ModelError> {
        let stimulus =
            crate::study::compile::stimulus(study, &self.section_model).map_err(|m| FieldError::new("/stimulus", m))?;
        self.naturals.clear();
        for qp in &mesh.points {
            let at = at_point(qp);
            self.naturals.push(stimulus.natural(&qp.reference, &at).map_err(|m| FieldError::new("/stimulus", m))?);
        }
        Ok(())
    }

    /// Loads from `/loads` (at the points of `/points`) and the load-stiffness flag from
    /// `/solver/linear`.
    fn update_loads(&mut self, mesh: &Mesh, study: &Study) -> Result<(), ModelError> {
        self.traction = V3::zeros();
        self.pressure = 0.0;
        self.closure = None;
        self.points.clear();
        self.edges = vec![Vec::new(); mesh.elements.len()];
        self.moments.clear();
        self.closures.clear();
        self.load_stiffness = !study.solver.linear;
        for (i, l) in study.loads.iter().enumerate() {
            add_load(mesh, study, l, &format!("/loads/{i}"), self)?;
        }
        Ok(())
    }
}

/// The position variables (x, y, z, u, v, …) of a Gauss point for the study's fields.
pub fn at_point(qp: &crate::geometry::mesh::QuadPoint) -> PointVars {
    PointVars::new([qp.x[0], qp.x[1], qp.x[2]], qp.uv)
}

/// Springs of the study's supports, attached to the element containing their point.
fn springs(mesh: &Mesh, study: &Study) -> Vec<Spring> {
    study
        .supports
        .iter()
        .filter_map(|s| match s {
            crate::study::SupportSpec::Spring { at, stiffness, components } => {
                let uv = study.points[at].uv;
                let cell = mesh.cell_of(uv);
                let (_, b) = mesh.basis_in(cell, uv);
                Some(Spring {
                    element: mesh.element_index(cell),
                    n: b.n,
                    components: components.iter().map(|c| c.index()).collect(),
                    stiffness: *stiffness,
                })
            }
            _ => None,
        })
        .collect()
}

fn add_load(mesh: &Mesh, study: &Study, l: &LoadSpec, path: &str, c: &mut Configuration) -> Result<(), ModelError> {
    let v3 = |a: &[f64; 3]| V3::new(a[0], a[1], a[2]);
    match l {
        LoadSpec::SurfaceLoad { traction } => c.traction += v3(traction),
        LoadSpec::Pressure { value, closed_by } => {
            let closure = closed_by.map(|b| match b {
                crate::study::ClosureSpec::Point(x0) => V3::from(x0),
                crate::study::ClosureSpec::Edges => V3::zeros(),
            });
            let edges = matches!(closed_by, Some(crate::study::ClosureSpec::Edges));
            if c.pressure != 0.0 && (c.closure != closure || edges == c.closures.is_empty()) {
                return Err(FieldError::new(
                    format!("{path}/closed_by"),
                    "all pressures of a study must be closed by the same point, or all by their edges (or none)",
                )
                .into());
            }
            c.pressure += value;
            c.closure = closure;
            if edges && c.closures.is_empty() {
                c.closures = edge_closures(mesh);
            }
        }
        LoadSpec::PointForce { at, force } => {
            let uv = study.points[at].uv;
            let (functions, b) = mesh.basis_in(mesh.cell_of(uv), uv);
            c.points.push(PointLoad { functions, n: b.n, force: v3(force) });
        }
        LoadSpec::EdgeForce { at, force } => {
            for point in mesh.edge_points(Edge::parse(at).expect("validated edge")) {
                c.edges[point.element].push(EdgeItem { point, load: EdgeLoad::Force(v3(force)) });
            }
        }
        LoadSpec::EdgeMoment { at, moment, axis } => {
            let edge = Edge::parse(at).expect("validated edge");
            c.moments.push(edge_moment(mesh, edge, *moment, v3(axis).normalize(), path)?);
        }
        LoadSpec::Volume { .. } => {
            return Err(FieldError::new(
                format!("{path}/type"),
                "volume control is in the model of revolution only (\"model\": \"axisymmetric\" on a geometry of revolution)",
            )
            .into())
        }
    }
    Ok(())
}

/// The edge moment of `moment` per length about `axis` on `edge`: the weights of its mean
/// transverse tangent over the functions of the edge.
fn edge_moment(mesh: &Mesh, edge: Edge, moment: f64, axis: V3, path: &str) -> Result<loads::EdgeMoment, ModelError> {
    let across = edge.across().0;
    let points = mesh.edge_points(edge);
    let length: f64 = points.iter().map(|pt| pt.length).sum();
    let mut weights: std::collections::BTreeMap<usize, f64> = Default::default();
    let mut mean = V3::zeros();
    for pt in &points {
        mean += pt.frame.a[across] * (pt.length / length);
        for (f, d) in mesh.elements[pt.element].functions.iter().zip(&pt.basis.d[across]) {
            *weights.entry(*f).or_insert(0.0) += d * pt.length / length;
        }
    }
    weights.retain(|_, w| *w != 0.0);
    let p = mean - axis * axis.dot(&mean);
    if !(p.norm() > 1e-9 * mean.norm()) {
        return Err(FieldError::new(
            format!("{path}/axis"),
            "is parallel to the edge's mean transverse tangent (or that tangent vanishes): the rotation about it is undefined",
        )
        .into());
    }
    Ok(loads::EdgeMoment {
        functions: weights.keys().copied().collect(),
        weights: weights.values().copied().collect(),
        mean,
        axis,
        reference: p.normalize(),
        moment,
        length,
    })
}

impl ShellModel {
    /// ∂R/∂λ at the unknowns `q`, λ the load factor, N per unit factor: the loads alone at unit
    /// factor (the shell's internal forces and the springs do not depend on λ), with the
    /// follower loads at the current state. Exact and without the kernel; with prescribed
    /// displacements (which scale with λ) R is not affine in λ and this is not its derivative.
    pub fn load_rate(&self, q: &[f64]) -> Vec<f64> {
        let u = self.full(q);
        let c = &self.config;
        let mut rate = vec![0.0; self.n_equations()];
        let mut add = |functions: &[usize], r: &[f64]| c.dofs.add_local(functions, r, &mut rate);
        let (mut r, mut basis) = (Vec::new(), LocalBasis::default());
        for (e, el) in self.mesh.elements.iter().enumerate() {
            if c.traction == V3::zeros() && c.pressure == 0.0 && c.edges[e].is_empty() {
                continue;
            }
            let ul = gather(&el.functions, &u);
            r.clear();
            r.resize(ul.len(), 0.0);
            for qi in el.points.clone() {
                let qp = &self.mesh.points[qi];
                self.mesh.point_basis_into(e, qi, &mut basis);
                if c.traction != V3::zeros() {
                    loads::add_dead(&basis.n, &c.traction, &ul, qp.area, &mut r);
                }
                if c.pressure != 0.0 {
                    let frame = shell::current_frame(&qp.reference.frame, &basis.derivs(), &ul);
                    let x = qp.x + loads::displacement(&basis.n, &ul);
                    c.add_pressure(&frame, &x, &basis, qp.param_weight, &mut r, None);
                }
            }
            for item in &c.edges[e] {
                loads::add_edge(&item.point, &item.load, &ul, 1.0, &mut r);
            }
            add(&el.functions, &r);
        }
        for p in &c.points {
            let mut r = vec![0.0; 3 * p.functions.len()];
            loads::add_dead(&p.n, &p.force, &gather(&p.functions, &u), 1.0, &mut r);
            add(&p.functions, &r);
        }
        for m in &c.moments {
            let mut r = vec![0.0; 3 * m.functions.len()];
            m.add(&gather(&m.functions, &u), 1.0, &mut r, None);
            add(&m.functions, &r);
        }
        for cl in &c.closures {
            let mut r = vec![0.0; 3 * cl.functions.len()];
            cl.add(&gather(&cl.functions, &u), c.pressure, &mut r, None);
            add(&cl.functions, &r);
        }
        rate
    }
}
