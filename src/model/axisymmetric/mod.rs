//! The axisymmetric shell of revolution: a meridian `(r(s), z(s))` revolved about the z axis,
//! the nonlinear axisymmetric state in the radial and axial displacements, and the second
//! variation about that state for each circumferential wave number, all from the one shell
//! kernel ([`crate::shell::frame_terms`]) contracted with the frame table of [`fourier`].
//!
//! The displacements use the meridian's own rational basis after refinement (isogeometric),
//! so the geometry and the rigid motions are represented exactly: a body no end holds has
//! exactly zero-energy rigid modes, which [`ends::remove_rigid`] takes out of each family.
//! Lengths in m, forces in N, pressure in Pa along +a₃ (a₃ = a₁×a₂/|a₁×a₂|, a₁ along the
//! meridian, a₂ = r e_θ).

pub mod ends;
pub mod fourier;
pub mod problem;
pub mod study;

use std::f64::consts::PI;

use crate::geometry::curve::{sub, PlaneCurve, RationalValues};
use crate::geometry::quadrature::gauss_legendre;
use crate::geometry::spline::{BsplineBasis, SplineError};
use crate::linalg::{LinalgError, SymmetricMatrix, SymmetricPattern};
use crate::shell::material::SectionModel;
use crate::shell::stimulus::Stimulus;
use crate::shell::{
    self, loads, Energy, Forms, Natural, NaturalRate, Order, Section, SectionRate, ShellError, SurfaceFrame, V3,
};
use crate::study::expr::PointVars;
use ends::{End, Substitutions};
use fourier::{Family, COMPONENTS};

/// Why a model of revolution cannot be built or evaluated.
#[derive(Debug, thiserror::Error)]
pub enum RevolutionError {
    /// The meridian or its refinement is invalid.
    #[error("meridian: {0}")]
    Spline(#[from] SplineError),
    /// An argument is out of range (the message names it and the accepted range).
    #[error("{0}")]
    Invalid(String),
    /// A degenerate surface point in the current state.
    #[error("meridian point s = {s}: {err}")]
    Degenerate { s: f64, err: ShellError },
    /// The tangent's pattern.
    #[error("{0}")]
    Linalg(#[from] LinalgError),
}

/// A quadrature point of the meridian.
#[derive(Clone, Debug)]
struct Point {
    element: usize,
    s: f64,
    basis: RationalValues,
    reference: Forms,
    /// Quadrature weight × |A₁×A₂| (reference area per radian of θ), m².
    area: f64,
    /// Quadrature weight in s alone (the pressure's ã₃ carries the area).
    weight: f64,
}

/// A matrix by the nonzeros `(column, value)` of each row.
type SparseRows = Vec<Vec<(usize, f64)>>;

/// One family's unknowns: the coefficient substitutions of its end conditions, each element's
/// equations and the map from them to the element's coefficients, and the tangent's pattern.
#[derive(Debug)]
pub struct Discrete {
    /// The family.
    pub family: Family,
    /// Number of equations (free coefficients).
    pub n_equations: usize,
    /// Each coefficient's expansion in the equations.
    expansion: Vec<Vec<(usize, f64)>>,
    /// Per element: its equations, and T (element coefficients × those equations) by the
    /// nonzeros `(column, value)` of each row (a coefficient is one equation, or a few where an
    /// end condition ties them).
    elements: Vec<(Vec<usize>, SparseRows)>,
    /// The operator's pattern.
    pub pattern: SymmetricPattern,
    /// How its operator contracts a point's extended Hessian ([`Contraction`]).
    contraction: Contraction,
}

impl Discrete {
    /// The coefficients (per function `nf` fields) of the unknowns `q`.
    pub fn expand(&self, q: &[f64]) -> Vec<f64> {
        self.expansion.iter().map(|e| e.iter().map(|&(k, f)| f * q[k]).sum()).collect()
    }

    /// Element `e`'s vector `local` (on its coefficients) in its equations, `Tᵀ local`, handed
    /// to `add` as (equation, value).
    fn reduce(&self, e: usize, local: &[f64], mut add: impl FnMut(usize, f64)) {
        let (eqs, rows) = &self.elements[e];
        let mut sums = vec![0.0; eqs.len()];
        for (row, l) in rows.iter().zip(local) {
            row.iter().for_each(|&(j, t)| sums[j] += t * l);
        }
        eqs.iter().zip(sums).for_each(|(&eq, v)| add(eq, v));
    }

    /// Adds element `e`'s matrix `local` (row-major, on its coefficients) to `m` on the
    /// element's equations: `Tᵀ local T`.
    fn add_element(&self, m: &mut SymmetricMatrix, e: usize, local: &[f64]) {
        let (ne, rows) = (self.elements[e].0.len(), &self.elements[e].1);
        let ncl = rows.len();
        // Tᵀ local T over T's nonzeros.
        let mut reduced = vec![0.0; ne * ne];
        for (a, ra) in rows.iter().enumerate() {
            for (b, rb) in rows.iter().enumerate() {
                let l = local[a * ncl + b];
                if l == 0.0 {
                    continue;
                }
                for &(i, ti) in ra {
                    for &(j, tj) in rb {
                        reduced[i * ne + j] += ti * l * tj;
                    }
                }
            }
        }
        self.pattern.add_element(m, e, &reduced);
    }
}

/// Energy, residual and tangent of the axisymmetric state, or a family's operator.
#[derive(Debug)]
pub struct Assembled {
    /// Strain energy, J.
    pub strain: Energy,
    /// Work of the given loads (the pressure's volume type, exact on closed surfaces), J;
    /// without a volume control's multiplier, whose work is not the potential's.
    pub work: f64,
    /// Residual in the equations of [`Family::Axisymmetric`] (empty for other families), N.
    pub residual: Vec<f64>,
    /// Per equation the sum of the magnitudes of its contributions, N.
    pub magnitude: Vec<f64>,
    /// The operator (for `Order::Tangent`).
    pub operator: Option<SymmetricMatrix>,
    /// Under volume control ([`RevolutionModel::volume`]) the volume's gradient `∂V/∂q` in the
    /// equations of [`Family::Axisymmetric`] (m² per unit of the unknowns): the residual of a
    /// unit pressure with its sign reversed. Empty otherwise.
    pub volume_gradient: Vec<f64>,
    /// Under volume control (residual and tangent orders) the enclosed volume about the
    /// target's apex ([`RevolutionModel::enclosed_volume`]), m³; zero otherwise.
    pub volume: f64,
    /// `∂R/∂p` in the equations of [`Family::Axisymmetric`] (N per unit of p) for the
    /// [`Rates`] given to [`RevolutionModel::assemble_with_rate`]; None without them.
    pub rate: Option<Vec<f64>>,
}

/// Rates with respect to a scalar parameter p of a [`RevolutionModel`]'s bound data
/// ([`BoundData`]), for the exact `∂R/∂p` of [`RevolutionModel::assemble_with_rate`]: the
/// residual is linear in the pressure and the dead loads, and the kernel gives the rest from
/// the rates of each point's section and natural data. Under volume control the target must
/// not depend on p (the multiplier is an unknown).
#[derive(Clone, Debug)]
pub struct Rates {
    sections: Vec<SectionRate>,
    naturals: Vec<NaturalRate>,
    /// `∂(λ P)/∂p`, Pa per unit of p.
    pressure: f64,
    /// `∂(λ F)/∂p` of each dead load, per unit of p.
    dead: DeadLoads,
}

impl Rates {
    /// The rates of the load factor λ of `m`: its loads at λ = 1, nothing else.
    pub fn of_load_factor(m: &RevolutionModel) -> Self {
        Rates {
            sections: vec![SectionRate::zero(); m.points.len()],
            naturals: vec![NaturalRate::zero(); m.points.len()],
            pressure: m.pressure,
            dead: m.dead,
        }
    }

    /// Central differences `(plus − minus)/(2h)` of the data bound at p − h and p + h (of one
    /// model; truncation O(h²), exact where they are linear in p). None when the volume target
    /// differs between them: then `∂R/∂p` has a part these rates do not carry.
    pub fn central(minus: &BoundData, plus: &BoundData, h: f64) -> Option<Self> {
        if minus.volume != plus.volume || minus.sections.len() != plus.sections.len() || !(h > 0.0 && h.is_finite()) {
            return None;
        }
        let s = 0.5 / h;
        let (dm, dp) = (minus.dead.scaled(minus.load_factor), plus.dead.scaled(plus.load_factor));
        Some(Rates {
            sections: minus.sections.iter().zip(&plus.sections).map(|(a, b)| SectionRate::central(a, b, h)).collect(),
            naturals: minus.naturals.iter().zip(&plus.naturals).map(|(a, b)| NaturalRate::central(a, b, h)).collect(),
            pressure: (plus.load_factor * plus.pressure - minus.load_factor * minus.pressure) * s,
            dead: DeadLoads {
                traction: (dp.traction - dm.traction) * s,
                end_forces: std::array::from_fn(|k| (dp.end_forces[k] - dm.end_forces[k]) * s),
                pole_forces: std::array::from_fn(|k| (dp.pole_forces[k] - dm.pole_forces[k]) * s),
            },
        })
    }
}

/// A prescribed enclosed volume, the pressure its Lagrange multiplier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeTarget {
    /// The volume to hold, m³ (about the axis point at height `z0`, as
    /// [`RevolutionModel::enclosed_volume`]).
    pub volume: f64,
    /// The height of the cones' apex on the axis, m.
    pub z0: f64,
    /// The stiffness per volume (N/m³) that scales the constraint's row and the multiplier's
    /// unknown `μ = p/scale` (m) to the units of the other equations and unknowns.
    pub scale: f64,
}

/// A sampled 3-D surface of a shell of revolution ([`RevolutionModel::surface`]).
#[derive(Clone, Debug)]
pub struct Surface {
    /// Points along the meridian and around the axis.
    pub size: [usize; 2],
    /// Current positions, m (meridian fastest).
    pub points: Vec<V3>,
    /// Displacement of the axisymmetric state, m.
    pub displacement: Vec<V3>,
    /// The mode's 3-D field (empty without a mode), per unit of its coefficients.
    pub mode: Vec<V3>,
}

/// A shell of revolution about the z axis.
#[derive(Debug)]
pub struct RevolutionModel {
    /// The meridian in the refined space of the displacements.
    pub curve: PlaneCurve,
    basis: BsplineBasis,
    points: Vec<Point>,
    sections: Vec<Section>,
    naturals: Vec<Natural>,
    /// Conditions at s = 0 and s = 1.
    pub ends: [End; 2],
    /// Pressure at load factor 1, Pa along +a₃.
    pub pressure: f64,
    /// Dead loads along the axis (+z) at load factor 1.
    pub dead: DeadLoads,
    /// Whether the operator carries the follower pressure's load stiffness (not in a linear
    /// analysis, whose operator is the unloaded reference stiffness).
    pub load_stiffness: bool,
    /// Load factor.
    pub load_factor: f64,
    /// A prescribed enclosed volume (volume control) instead of a given pressure.
    pub volume: Option<VolumeTarget>,
    /// The volume's Lagrange multiplier, Pa along +a₃: a pressure added to the given one, set
    /// from the state by the problem.
    pub multiplier: f64,
}

/// What a parameter binding sets in a [`RevolutionModel`]: its sections, natural forms, loads and
/// load factor, kept for a parameter value the path solvers come back to.
#[derive(Clone, Debug)]
pub struct BoundData {
    sections: Vec<Section>,
    naturals: Vec<Natural>,
    pressure: f64,
    dead: DeadLoads,
    load_factor: f64,
    volume: Option<VolumeTarget>,
}

/// Dead loads of a shell of revolution along its axis (+z), at load factor 1: the axisymmetric
/// ones of the 2-D model's loads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeadLoads {
    /// Per reference area (self-weight along the axis), N/m².
    pub traction: f64,
    /// Per reference length of each end circle (s = 0, s = 1), N/m; not at a pole.
    pub end_forces: [f64; 2],
    /// At each end that is a pole, N.
    pub pole_forces: [f64; 2],
}

impl DeadLoads {
    /// Every load times `f`.
    fn scaled(&self, f: f64) -> DeadLoads {
        DeadLoads {
            traction: f * self.traction,
            end_forces: self.end_forces.map(|x| f * x),
            pole_forces: self.pole_forces.map(|x| f * x),
        }
    }
}

impl RevolutionModel {
    /// The meridian `curve` (points (r, z), r ≥ 0) refined to `degree` (≥ 2, for the C¹ fields
    /// of a Kirchhoff–Love shell) with `per_span` elements in each of its spans, the material,
    /// and the end conditions. An end at r = 0 must be a [`End::Pole`] and only there.
    pub fn new(
        curve: &PlaneCurve,
        degree: usize,
        per_span: usize,
        section: &SectionModel,
        ends: [End; 2],
    ) -> Result<Self, RevolutionError> {
        if degree < 2 {
            return Err(RevolutionError::Invalid(format!("degree must be >= 2 (C¹ fields), got {degree}")));
        }
        let curve = curve.refined(degree, per_span)?;
        let basis = curve.basis()?;
        let size = curve.size();
        for (k, (end, p)) in ends.iter().zip([curve.pts[0], curve.pts[curve.pts.len() - 1]]).enumerate() {
            let on_axis = p[0].abs() <= 1e-12 * size;
            if on_axis != (*end == End::Pole) {
                return Err(RevolutionError::Invalid(format!(
                    "ends/{k}: {end:?} at r = {} (a pole is exactly the end on the axis, r = 0)",
                    p[0]
                )));
            }
        }
        let points = meridian_points(&curve, &basis)?;
        let naturals = vec![Natural::none(); points.len()];
        let mut model = RevolutionModel {
            curve,
            basis,
            points,
            sections: Vec::new(),
            naturals,
            ends,
            pressure: 0.0,
            dead: DeadLoads::default(),
            load_stiffness: true,
            load_factor: 1.0,
            volume: None,
            multiplier: 0.0,
        };
        model.set_section(section).map_err(RevolutionError::Invalid)?;
        Ok(model)
    }

    /// Its parameter-dependent data ([`BoundData`]).
    pub fn bound_data(&self) -> BoundData {
        let (sections, naturals) = (self.sections.clone(), self.naturals.clone());
        BoundData {
            sections,
            naturals,
            pressure: self.pressure,
            dead: self.dead,
            load_factor: self.load_factor,
            volume: self.volume,
        }
    }

    /// Sets its parameter-dependent data to `data` (of this model), returning the previous.
    pub fn swap_bound_data(&mut self, data: BoundData) -> BoundData {
        BoundData {
            sections: std::mem::replace(&mut self.sections, data.sections),
            naturals: std::mem::replace(&mut self.naturals, data.naturals),
            pressure: std::mem::replace(&mut self.pressure, data.pressure),
            dead: std::mem::replace(&mut self.dead, data.dead),
            load_factor: std::mem::replace(&mut self.load_factor, data.load_factor),
            volume: std::mem::replace(&mut self.volume, data.volume),
        }
    }

    /// The section at every point from `section` (its thickness, layers and Poisson's ratio).
    pub fn set_section(&mut self, section: &SectionModel) -> Result<(), String> {
        // Its sections are isotropic layers (laminates are refused), which read no position.
        let at = PointVars::new([0.0; 3], [0.0; 2]);
        self.sections = self.points.iter().map(|p| section.section(&p.reference, &at)).collect::<Result<_, _>>()?;
        Ok(())
    }

    /// The natural forms at every point from `stimulus`, evaluated at θ = 0: position
    /// `(r, 0, z)`, parameters `(s, 0)`. The caller makes sure the stimulus is axisymmetric.
    pub fn set_stimulus(&mut self, stimulus: &Stimulus) -> Result<(), String> {
        self.set_stimulus_at(stimulus, &|s, r, z| PointVars::new([r, 0.0, z], [s, 0.0]))
    }

    /// [`RevolutionModel::set_stimulus`] with the variables of the expressions at meridian
    /// parameter s, radius r and height z given by `vars` (a study's own axes and parameters).
    pub fn set_stimulus_at(
        &mut self,
        stimulus: &Stimulus,
        vars: &dyn Fn(f64, f64, f64) -> PointVars,
    ) -> Result<(), String> {
        self.naturals = self.naturals_of(stimulus, vars)?;
        Ok(())
    }

    /// The natural forms of `stimulus` at every point, with the variables of `vars` (see
    /// [`RevolutionModel::set_stimulus_at`]), without setting them.
    pub fn naturals_of(
        &self,
        stimulus: &Stimulus,
        vars: &dyn Fn(f64, f64, f64) -> PointVars,
    ) -> Result<Vec<Natural>, String> {
        self.points
            .iter()
            .map(|p| {
                let x = self.curve.point(&p.basis).x;
                stimulus.natural(&p.reference, &vars(p.s, x[0], x[1]))
            })
            .collect()
    }

    /// Number of meridian functions (control points).
    pub fn n_functions(&self) -> usize {
        self.curve.pts.len()
    }

    /// Number of meridian elements.
    pub fn n_elements(&self) -> usize {
        self.basis.n_elements()
    }

    /// The unknowns of `family`: end conditions, rigid motions removed when no end holds the
    /// body, the pattern of its operator.
    pub fn discrete(&self, family: Family) -> Result<Discrete, RevolutionError> {
        let nf = family.fields().len();
        let m = self.n_functions();
        let mut subs = Substitutions::new(nf * m);
        for (k, end) in self.ends.iter().enumerate() {
            let (i0, i1) = if k == 0 { (0, 1) } else { (m - 1, m - 2) };
            ends::apply(&mut subs, family, *end, (i0, i1), self.end_normal(k));
        }
        self.join_smoothly(&mut subs, nf);
        ends::remove_rigid(&mut subs, &ends::rigid_motions(family, &self.curve.pts));
        let (n_equations, expansion) = subs.equations();
        let p = self.basis.degree();
        let mut elements = Vec::with_capacity(self.n_elements());
        let bps = self.basis.breakpoints();
        for (e, &start) in bps.iter().take(self.n_elements()).enumerate() {
            let first = self.basis.eval_in_element(e, start, 0).indices[0];
            let coefs: Vec<usize> = (first * nf..(first + p + 1) * nf).collect();
            let mut eqs: Vec<usize> = coefs.iter().flat_map(|&c| expansion[c].iter().map(|t| t.0)).collect();
            eqs.sort_unstable();
            eqs.dedup();
            let rows: SparseRows = coefs
                .iter()
                .map(|&c| {
                    let mut row = vec![0.0; eqs.len()];
                    for &(k, f) in &expansion[c] {
                        row[eqs.binary_search(&k).expect("listed above")] += f;
                    }
                    row.into_iter().enumerate().filter(|(_, v)| *v != 0.0).collect()
                })
                .collect();
            elements.push((eqs, rows));
        }
        let dofs: Vec<Vec<Option<usize>>> =
            elements.iter().map(|(e, _)| e.iter().map(|&k| Some(k)).collect()).collect();
        let pattern = SymmetricPattern::new(n_equations, &dofs)?;
        let contraction = Contraction::new(&fourier::table(family), family.theta_weights());
        Ok(Discrete { family, n_equations, expansion, elements, pattern, contraction })
    }

    /// The refined meridian's (non-rational) B-spline basis: with [`PlaneCurve::rational`] on
    /// [`RevolutionModel::curve`] it gives the displacement functions.
    pub fn basis(&self) -> &BsplineBasis {
        &self.basis
    }

    /// The quadrature points `(element, s, weight in s)`.
    pub fn quadrature(&self) -> Vec<(usize, f64, f64)> {
        self.points.iter().map(|p| (p.element, p.s, p.weight)).collect()
    }

    /// C¹ in arc length across the meridian's own breakpoints where its refined basis is only
    /// C⁰ (the rational quadratic arcs' joints, where the curve is C¹ but its homogeneous form
    /// is not, and the joints of [`PlaneCurve::join`]): each field's slope per unit length from
    /// the left equals that from the right. The geometry and the rigid motions satisfy it, so
    /// they stay in the space.
    fn join_smoothly(&self, subs: &mut Substitutions, nf: usize) {
        let p = self.basis.degree();
        let mut values = RationalValues::default();
        for s in self.curve.breakpoints().into_iter().filter(|&s| s > 0.0 && s < 1.0) {
            if self.curve.knots.iter().filter(|&&k| k == s).count() < p {
                continue;
            }
            let right = self.basis.element_of(s);
            let mut slope: Vec<(usize, f64)> = Vec::new();
            for (element, sign) in [(right - 1, 1.0), (right, -1.0)] {
                self.curve.rational(&self.basis, element, s, &mut values);
                let speed = self.curve.point(&values).d1.norm();
                slope.extend(values.ders[1].iter().enumerate().map(|(a, d)| (values.first + a, sign * d / speed)));
            }
            for f in 0..nf {
                let terms: Vec<(usize, f64)> = slope.iter().map(|&(i, d)| (ends::coefficient(nf, i, f), d)).collect();
                subs.constrain(&terms);
            }
        }
    }

    /// The reference meridian normal (r, z components of A₃) at end k (0: s = 0, 1: s = 1).
    fn end_normal(&self, k: usize) -> [f64; 2] {
        let d = if k == 0 {
            sub(self.curve.pts[1], self.curve.pts[0])
        } else {
            sub(self.curve.pts[self.n_functions() - 1], self.curve.pts[self.n_functions() - 2])
        };
        // A₃ ∝ A₁ × A₂ = r (−z' e_r + r' e_z).
        let len = d[0].hypot(d[1]);
        [-d[1] / len, d[0] / len]
    }

    /// Energy, residual (for `Family::Axisymmetric`) and, for `Order::Tangent`, the operator of
    /// `d`'s family at the axisymmetric state with coefficients `state` (r, z per function).
    pub fn assemble(&self, d: &Discrete, state: &[f64], order: Order) -> Result<Assembled, RevolutionError> {
        self.assemble_with_rate(d, state, order, None)
    }

    /// [`RevolutionModel::assemble`] with, for [`Family::Axisymmetric`] and `rates` (of this
    /// model's points), also `∂R/∂p` in the same pass ([`Assembled::rate`]).
    pub fn assemble_with_rate(
        &self,
        d: &Discrete,
        state: &[f64],
        order: Order,
        rates: Option<&Rates>,
    ) -> Result<Assembled, RevolutionError> {
        let nf = d.family.fields().len();
        let entries = fourier::table(d.family);
        let axisymmetric = d.family == Family::Axisymmetric;
        let volume_controlled = axisymmetric && self.volume.is_some() && order != Order::Energy;
        let rates = rates.filter(|_| axisymmetric && order != Order::Energy);
        let mut out = Assembled {
            strain: Energy::default(),
            work: 0.0,
            residual: vec![0.0; if axisymmetric { d.n_equations } else { 0 }],
            magnitude: vec![0.0; if axisymmetric { d.n_equations } else { 0 }],
            operator: (order == Order::Tangent).then(|| d.pattern.zeros()),
            volume_gradient: vec![0.0; if volume_controlled { d.n_equations } else { 0 }],
            volume: 0.0,
            rate: rates.map(|_| vec![0.0; d.n_equations]),
        };
        let apex = V3::new(0.0, 0.0, self.volume.map_or(0.0, |v| v.z0));
        let p = self.basis.degree();
        let ncl = nf * (p + 1);
        for e in 0..d.elements.len() {
            let mut k_local = vec![0.0; ncl * ncl];
            let mut r_local = vec![0.0; ncl];
            let mut v_local = vec![0.0; if volume_controlled { ncl } else { 0 }];
            let mut rate_local = vec![0.0; if rates.is_some() { ncl } else { 0 }];
            for (qi, pt) in self.points.iter().enumerate().filter(|(_, pt)| pt.element == e) {
                let (frame, x) = self.current_frame(pt, state);
                let cur = Forms::new(frame).map_err(|err| RevolutionError::Degenerate { s: pt.s, err })?;
                let mut energy = Energy::default();
                let terms = shell::frame_terms(
                    &pt.reference,
                    &cur,
                    &self.sections[qi],
                    &self.naturals[qi],
                    pt.area,
                    order,
                    &mut energy,
                    rates.map(|r| (&r.sections[qi], &r.naturals[qi])),
                );
                out.strain.stretching += 2.0 * PI * energy.stretching;
                out.strain.bending += 2.0 * PI * energy.bending;
                let given = self.load_factor * self.pressure;
                let (pg, ph, _) = loads::pressure_terms(&frame, &x, given + self.multiplier, pt.weight);
                let nt = frame.a[0].cross(&frame.a[1]);
                out.work += 2.0 * PI * given * pt.weight * x.dot(&nt) / 3.0;
                if volume_controlled {
                    out.volume += 2.0 * PI * pt.weight * (x - apex).dot(&nt) / 3.0;
                }
                let Some(terms) = terms else { continue };
                let mut g = [0.0; COMPONENTS];
                g[..9].copy_from_slice(&pg);
                g[3..].iter_mut().zip(&terms.gradient).for_each(|(a, b)| *a += b);
                let b = frame_map(&entries, &pt.basis, nf);
                if axisymmetric {
                    add_transposed(&b, &g, 2.0 * PI, &mut r_local);
                }
                if let (Some(rates), Some(kernel)) = (rates, &terms.rate) {
                    // The pressure's gradient −p w ã₃ is linear in p.
                    let mut g = [0.0; COMPONENTS];
                    (0..3).for_each(|i| g[i] = -rates.pressure * pt.weight * nt[i]);
                    g[3..].iter_mut().zip(kernel).for_each(|(a, b)| *a += b);
                    add_transposed(&b, &g, 2.0 * PI, &mut rate_local);
                }
                if volume_controlled {
                    // ∂V/∂x = w ã₃ (the unit pressure's gradient reversed), on x only.
                    add_transposed(&b, nt.as_slice(), 2.0 * PI * pt.weight, &mut v_local);
                }
                if let Some(h) = &terms.hessian {
                    add_operator(&d.contraction, &pt.basis, &self.extended_hessian(h, &ph), &mut k_local);
                }
            }
            if let (Some(rates), Some(rate)) = (rates, out.rate.as_mut()) {
                self.add_dead_loads(e, state, (&rates.dead, 1.0), &mut rate_local);
                d.reduce(e, &rate_local, |eq, v| rate[eq] += v);
            }
            if axisymmetric {
                out.work += self.add_dead_loads(e, state, (&self.dead, self.load_factor), &mut r_local);
                d.reduce(e, &r_local, |eq, v| {
                    out.residual[eq] += v;
                    out.magnitude[eq] += v.abs();
                });
                if volume_controlled {
                    d.reduce(e, &v_local, |eq, v| out.volume_gradient[eq] += v);
                }
            }
            if let Some(op) = out.operator.as_mut() {
                d.add_element(op, e, &k_local);
            }
        }
        Ok(out)
    }

    /// The second variation at every point of the axisymmetric state `state` in the extended
    /// frame: the kernel's part of every family's operator, which [`RevolutionModel::operator`]
    /// contracts with a family's frame map (the kernel once for all families at a state).
    pub fn point_hessians(&self, state: &[f64]) -> Result<PointHessians, RevolutionError> {
        let pressure = self.load_factor * self.pressure + self.multiplier;
        let hessians = self.points.iter().enumerate().map(|(qi, pt)| {
            let (frame, x) = self.current_frame(pt, state);
            let cur = Forms::new(frame).map_err(|err| RevolutionError::Degenerate { s: pt.s, err })?;
            let (section, natural, mut energy) = (&self.sections[qi], &self.naturals[qi], Energy::default());
            let terms =
                shell::frame_terms(&pt.reference, &cur, section, natural, pt.area, Order::Tangent, &mut energy, None);
            let h = terms.and_then(|t| t.hessian).expect("tangent order gives the Hessian");
            Ok(self.extended_hessian(&h, &loads::pressure_terms(&frame, &x, pressure, pt.weight).1))
        });
        Ok(PointHessians(hessians.collect::<Result<_, RevolutionError>>()?))
    }

    /// The operator of `d`'s family from the point Hessians of a state (as
    /// [`RevolutionModel::assemble`] gives it there in `Order::Tangent`).
    pub fn operator(&self, d: &Discrete, hessians: &PointHessians) -> SymmetricMatrix {
        let ncl = d.family.fields().len() * (self.basis.degree() + 1);
        let mut op = d.pattern.zeros();
        let mut local = vec![0.0; ncl * ncl];
        for e in 0..d.elements.len() {
            local.fill(0.0);
            for (pt, h) in self.points.iter().zip(&hessians.0).filter(|(pt, _)| pt.element == e) {
                add_operator(&d.contraction, &pt.basis, h, &mut local);
            }
            d.add_element(&mut op, e, &local);
        }
        op
    }

    /// The kernel's Hessian `h` (on a₁ … x,12) with the pressure's load stiffness `ph` (on
    /// x, a₁, a₂) where the operator carries it, in the extended frame, without the products of
    /// a cosine and a sine component (which integrate to zero over θ).
    fn extended_hessian(&self, h: &shell::FrameHessian, ph: &[[f64; 9]; 9]) -> Extended {
        let same = |k: usize, l: usize| fourier::COSINE[k] == fourier::COSINE[l];
        let mut m = Extended::zeros();
        for l in 3..COMPONENTS {
            for k in 3..COMPONENTS {
                if same(k, l) {
                    m[(k, l)] = h.get(k - 3, l - 3);
                }
            }
        }
        if self.load_stiffness {
            for l in 0..9 {
                for k in 0..9 {
                    if same(k, l) {
                        m[(k, l)] += ph[k][l];
                    }
                }
            }
        }
        m
    }

    /// Element `e`'s part of the residual of the dead loads `dead` at load factor `lf` (−F·N,
    /// local coefficients r, z per function) added to `r_local`, and their work at the
    /// axisymmetric state `state`, J.
    fn add_dead_loads(&self, e: usize, state: &[f64], (dead, lf): (&DeadLoads, f64), r_local: &mut [f64]) -> f64 {
        let mut work = 0.0;
        if dead.traction != 0.0 {
            for pt in self.points.iter().filter(|pt| pt.element == e) {
                let q = 2.0 * PI * pt.area * lf * dead.traction;
                for (a, n) in pt.basis.ders[0].iter().enumerate() {
                    r_local[2 * a + 1] -= q * n;
                    work += q * n * state[2 * (pt.basis.first + a) + 1];
                }
            }
        }
        let last = self.n_elements() - 1;
        let p = self.basis.degree();
        let ends = [(0, 0, 0), (1, last, p)];
        for (k, _, local) in ends.into_iter().filter(|x| x.1 == e) {
            let function = if k == 0 { 0 } else { self.n_functions() - 1 };
            let r_end = self.curve.pts[function][0];
            let force = lf * (2.0 * PI * r_end * dead.end_forces[k] + dead.pole_forces[k]);
            r_local[2 * local + 1] -= force;
            work += force * state[2 * function + 1];
        }
        work
    }

    /// ⅓∮(x − z₀e_z)·(a₁×a₂) dA over the current surface of revolution of the axisymmetric
    /// state `state`, m³ (the pressure's potential per unit pressure): the volume enclosed by it
    /// and the cones from the axis point at height `z0` to its edge circles. A point off the
    /// axis changes nothing but through its height (∮a₃ dA lies along the axis).
    pub fn enclosed_volume(&self, state: &[f64], z0: f64) -> f64 {
        let origin = V3::new(0.0, 0.0, z0);
        let sum: f64 = self
            .points
            .iter()
            .map(|pt| {
                let (frame, x) = self.current_frame(pt, state);
                pt.weight * (x - origin).dot(&frame.a[0].cross(&frame.a[1]))
            })
            .sum();
        2.0 * PI * sum / 3.0
    }

    /// Area averages (over the reference area) of the mean and Gaussian curvature of the
    /// current surface of the axisymmetric state `state`, 1/m and 1/m².
    pub fn average_curvatures(&self, state: &[f64]) -> Result<(f64, f64), RevolutionError> {
        let (mut area, mut h, mut k) = (0.0, 0.0, 0.0);
        for pt in &self.points {
            let cur = Forms::new(self.current_frame(pt, state).0)
                .map_err(|err| RevolutionError::Degenerate { s: pt.s, err })?;
            area += pt.area;
            h += pt.area * cur.mean_curvature();
            k += pt.area * cur.gaussian_curvature();
        }
        Ok((h / area, k / area))
    }

    /// Reference position and displacement (Cartesian, m) of the point at meridian parameter s
    /// and azimuth θ (rad) in the axisymmetric state `state`.
    pub fn point_at(&self, state: &[f64], s: f64, theta: f64) -> (V3, V3) {
        let mut values = RationalValues::default();
        self.curve.rational(&self.basis, self.basis.element_of(s), s, &mut values);
        let x = self.curve.point(&values).x;
        let (mut ur, mut uz) = (0.0, 0.0);
        for (a, n) in values.ders[0].iter().enumerate() {
            ur += n * state[2 * (values.first + a)];
            uz += n * state[2 * (values.first + a) + 1];
        }
        let (c, sn) = (theta.cos(), theta.sin());
        (V3::new(x[0] * c, x[0] * sn, x[1]), V3::new(ur * c, ur * sn, uz))
    }

    /// The full 3-D surface of the axisymmetric state `state` for pictures and VTK: a grid of
    /// `per_element` intervals per meridian element by `n_theta` intervals around the axis
    /// (meridian fastest), its points (reference + displacement, m), the displacement, and —
    /// given a family's coefficients (`nf` fields per function) — the 3-D field of that family's
    /// mode `v_r cos nθ e_r + v_θ sin nθ e_θ + v_z cos nθ e_z` (the twist: `v_θ e_θ`).
    pub fn surface(
        &self,
        state: &[f64],
        mode: Option<(Family, &[f64])>,
        per_element: usize,
        n_theta: usize,
    ) -> Surface {
        let bps = self.basis.breakpoints();
        let s_values: Vec<f64> = bps
            .windows(2)
            .enumerate()
            .flat_map(|(e, w)| {
                let first = usize::from(e > 0);
                (first..=per_element).map(move |k| w[0] + (w[1] - w[0]) * k as f64 / per_element as f64)
            })
            .collect();
        // Along the meridian once: the reference (r, z), the displacement (u_r, u_z) and the
        // mode's amplitudes (radial, circumferential, axial) at each sample.
        let mut values = RationalValues::default();
        let meridian: Vec<([f64; 2], [f64; 2], [f64; 3])> = s_values
            .iter()
            .map(|&s| {
                self.curve.rational(&self.basis, self.basis.element_of(s), s, &mut values);
                let x = self.curve.point(&values).x;
                let combine = |coef: &[f64], nf: usize, f: usize| -> f64 {
                    values.ders[0].iter().enumerate().map(|(a, n)| n * coef[nf * (values.first + a) + f]).sum()
                };
                let amplitudes = mode.map_or([0.0; 3], |(family, coef)| {
                    let fields = family.fields();
                    let amp = |field: fourier::Field| {
                        fields.iter().position(|f| *f == field).map_or(0.0, |f| combine(coef, fields.len(), f))
                    };
                    [fourier::Field::Radial, fourier::Field::Circumferential, fourier::Field::Axial].map(amp)
                });
                ([x[0], x[1]], [combine(state, 2, 0), combine(state, 2, 1)], amplitudes)
            })
            .collect();
        let (mut points, mut displacement, mut field) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..=n_theta {
            let theta = 2.0 * PI * j as f64 / n_theta as f64;
            let (c, sn) = (theta.cos(), theta.sin());
            let (er, et, ez) = (V3::new(c, sn, 0.0), V3::new(-sn, c, 0.0), V3::new(0.0, 0.0, 1.0));
            for &(x, w, [radial, circumferential, axial]) in &meridian {
                let u = er * w[0] + ez * w[1];
                points.push(er * x[0] + ez * x[1] + u);
                displacement.push(u);
                if let Some((family, _)) = mode {
                    let n = family.wave_number() as f64;
                    let (cn, sn_) = ((n * theta).cos(), (n * theta).sin());
                    field.push(match family {
                        Family::Twist => et * circumferential,
                        _ => er * (radial * cn) + et * (circumferential * sn_) + ez * (axial * cn),
                    });
                }
            }
        }
        Surface { size: [s_values.len(), n_theta + 1], points, displacement, mode: field }
    }

    /// The Gram matrix `∫ δx·δx dA` of `d`'s family in its unknowns (m² per unit of the
    /// unknowns' product): the mass of its eigenvalues, so that they are in N/m³ and compare
    /// across families (the θ-integrals are the family's, as in its operator).
    pub fn gram(&self, d: &Discrete) -> SymmetricMatrix {
        // The Gram "Hessian" is δx·δx: only the entries on x (components 0..3) contribute.
        let on_x = fourier::table(d.family).into_iter().map(|list| list.into_iter().filter(|e| e.0 < 3).collect());
        let contraction = Contraction::new(&on_x.collect::<Vec<Vec<_>>>(), d.family.theta_weights());
        let ncl = d.family.fields().len() * (self.basis.degree() + 1);
        let mut m = d.pattern.zeros();
        for e in 0..d.elements.len() {
            let mut local = vec![0.0; ncl * ncl];
            for pt in self.points.iter().filter(|pt| pt.element == e) {
                let h = Extended::from_fn(|k, l| if k == l && k < 3 { pt.area } else { 0.0 });
                add_operator(&contraction, &pt.basis, &h, &mut local);
            }
            d.add_element(&mut m, e, &local);
        }
        m
    }

    /// The current frame at θ = 0 (Cartesian = rotating basis) and position of a point.
    fn current_frame(&self, pt: &Point, state: &[f64]) -> (SurfaceFrame, V3) {
        let [n0, n1, n2] = &pt.basis.ders;
        let mut f = [[0.0; 2]; 3];
        for (a, i) in (pt.basis.first..pt.basis.first + n0.len()).enumerate() {
            let c = [self.curve.pts[i][0] + state[2 * i], self.curve.pts[i][1] + state[2 * i + 1]];
            for (k, n) in [n0[a], n1[a], n2[a]].iter().enumerate() {
                f[k][0] += n * c[0];
                f[k][1] += n * c[1];
            }
        }
        (revolution_frame(f), V3::new(f[0][0], 0.0, f[0][1]))
    }
}

/// The frame at θ = 0 of the surface of revolution of `(r, z)`, `(r', z')`, `(r'', z'')`.
fn revolution_frame(f: [[f64; 2]; 3]) -> SurfaceFrame {
    let [[r, _], [r1, z1], [r2, z2]] = f;
    SurfaceFrame {
        a: [V3::new(r1, 0.0, z1), V3::new(0.0, r, 0.0)],
        da: [V3::new(r2, 0.0, z2), V3::new(-r, 0.0, 0.0), V3::new(0.0, r1, 0.0)],
    }
}

/// The quadrature points (p + 1 Gauss points per element) with their reference forms.
fn meridian_points(curve: &PlaneCurve, basis: &BsplineBasis) -> Result<Vec<Point>, RevolutionError> {
    let bps = basis.breakpoints();
    let mut points = Vec::new();
    for e in 0..basis.n_elements() {
        for (s, w) in gauss_legendre(basis.degree() + 1, bps[e], bps[e + 1]) {
            let mut values = RationalValues::default();
            curve.rational(basis, e, s, &mut values);
            let c = curve.point(&values);
            let frame = revolution_frame([[c.x[0], c.x[1]], [c.d1[0], c.d1[1]], [c.d2[0], c.d2[1]]]);
            let reference = Forms::new(frame).map_err(|err| RevolutionError::Degenerate { s, err })?;
            points.push(Point { element: e, s, basis: values, area: w * reference.jacobian, weight: w, reference });
        }
    }
    Ok(points)
}

/// The map B (18 × ncl, row-major) from an element's coefficients (function a, field f at
/// column `nf a + f`) to the extended frame at a point.
fn frame_map(entries: &[Vec<(usize, usize, f64)>], basis: &RationalValues, nf: usize) -> Vec<f64> {
    let nfun = basis.ders[0].len();
    let ncl = nf * nfun;
    let mut b = vec![0.0; COMPONENTS * ncl];
    for (f, list) in entries.iter().enumerate() {
        for &(k, order, factor) in list {
            for a in 0..nfun {
                b[k * ncl + nf * a + f] += factor * basis.ders[order][a];
            }
        }
    }
    b
}

/// The second variation at a point in the extended frame (x, a₁, a₂, x,11, x,22, x,12).
type Extended = nalgebra::SMatrix<f64, COMPONENTS, COMPONENTS>;

/// The second variation of a state at every point in the extended frame
/// ([`RevolutionModel::point_hessians`]).
#[derive(Clone, Debug)]
pub struct PointHessians(Vec<Extended>);

/// `out += scale · Bᵀ g` for the first `g.len()` rows of the frame map `b` (18 × out.len(),
/// row-major): a point's gradient on the element's coefficients.
fn add_transposed(b: &[f64], g: &[f64], scale: f64, out: &mut [f64]) {
    let ncl = out.len();
    for (c, o) in out.iter_mut().enumerate() {
        *o += scale * g.iter().enumerate().map(|(k, gk)| b[k * ncl + c] * gk).sum::<f64>();
    }
}

/// A family's frame map B grouped by field and derivative order (group `3f + order`: the
/// extended-frame components that the order-th derivative of a function of field f enters,
/// with their factors, [`fourier::entries`]), as the products that `C = Gᵀ W h G` takes of a
/// point's extended Hessian h: for every pair of groups i ≤ j and components r of i, s of j
/// whose h_rs can be nonzero (both cosine or both sine), the factor `w_r f_r f_s`.
#[derive(Debug)]
struct Contraction {
    /// Fields of the family.
    fields: usize,
    /// `(i · 3·fields + j, s · COMPONENTS + r, w_r f_r f_s)`: the entry of C and of h
    /// (column-major) and the factor.
    terms: Vec<(usize, usize, f64)>,
}

impl Contraction {
    fn new(entries: &[Vec<(usize, usize, f64)>], (wc, ws): (f64, f64)) -> Self {
        let mut groups = vec![Vec::new(); 3 * entries.len()];
        for (f, list) in entries.iter().enumerate() {
            for &(k, order, factor) in list {
                groups[3 * f + order].push((k, factor));
            }
        }
        let ng = groups.len();
        let weight = |r: usize| if fourier::COSINE[r] { wc } else { ws };
        let mut terms = Vec::new();
        for i in 0..ng {
            for j in i..ng {
                for &(r, fr) in &groups[i] {
                    for &(s, fs) in groups[j].iter().filter(|(s, _)| fourier::COSINE[*s] == fourier::COSINE[r]) {
                        let factor = weight(r) * fr * fs;
                        if factor != 0.0 {
                            terms.push((i * ng + j, s * COMPONENTS + r, factor));
                        }
                    }
                }
            }
        }
        Contraction { fields: entries.len(), terms }
    }
}

/// `K += w_c B_cᵀ H B_c + w_s B_sᵀ H B_s`: the θ-integral of the second variation, cosine and
/// sine components apart (their cross products integrate to zero, and `h` holds none:
/// [`RevolutionModel::extended_hessian`]), with B the frame map of the family's `contraction`
/// at the point's `basis`. A column of B is a function's derivatives times its field's
/// factors, so `K_(a,f)(b,g) = Σ_(o,o') N_a^(o) C_(fo)(go') N_b^(o')` with `C = Gᵀ W h G` on the
/// groups (at most 9 × 9): the Hessian contracted once per point, not once per pair of
/// functions. `k` is row-major on the element's coefficients (function a, field f at
/// `nf a + f`) and exactly symmetric.
fn add_operator(contraction: &Contraction, basis: &RationalValues, h: &Extended, k: &mut [f64]) {
    const MAX_GROUPS: usize = 9;
    let (nf, nfun) = (contraction.fields, basis.ders[0].len());
    let ng = 3 * nf;
    assert!(ng <= MAX_GROUPS && k.len() == (nf * nfun).pow(2), "add_operator: {ng} groups, {} values", k.len());
    let mut c_upper = [0.0; MAX_GROUPS * MAX_GROUPS];
    let h = h.as_slice();
    for &(ij, sr, factor) in &contraction.terms {
        c_upper[ij] += factor * h[sr];
    }
    let c = |i: usize, j: usize| if i <= j { c_upper[i * ng + j] } else { c_upper[j * ng + i] };
    let ncl = nf * nfun;
    let n: Vec<[f64; 3]> = (0..nfun).map(|a| [basis.ders[0][a], basis.ders[1][a], basis.ders[2][a]]).collect();
    for f in 0..nf {
        for g in 0..nf {
            let block: [[f64; 3]; 3] = std::array::from_fn(|o| std::array::from_fn(|o2| c(3 * f + o, 3 * g + o2)));
            for (a, na) in n.iter().enumerate() {
                // t_o' = Σ_o N_a^(o) C_(fo)(go').
                let t: [f64; 3] =
                    std::array::from_fn(|o2| na[0] * block[0][o2] + na[1] * block[1][o2] + na[2] * block[2][o2]);
                let row = nf * a + f;
                for (b, nb) in n.iter().enumerate().filter(|(b, _)| nf * b + g >= row) {
                    let col = nf * b + g;
                    let v = t[0] * nb[0] + t[1] * nb[1] + t[2] * nb[2];
                    k[row * ncl + col] += v;
                    if col != row {
                        k[col * ncl + row] += v;
                    }
                }
            }
        }
    }
}
