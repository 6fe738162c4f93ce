//! The displacement field's mesh on a patch: a tensor-product C^{p−1} B-spline space on the
//! patch's parameter domain (periodic in closed directions), its elements and Gauss points with
//! basis derivatives and reference forms precomputed once.
//!
//! The geometry stays the patch's exact NURBS map. In a direction where the geometry's spline
//! space is contained in the field's (an open direction with a single geometry span, or the same
//! degree with simple knots), the field is the geometry's NURBS basis refined by degree
//! elevation and knot insertion (isoparametric: rigid-body motions are represented exactly).
//! Elsewhere — closed directions, whose exact circles have C⁰ joints — the field is a C^{p−1}
//! (periodic) B-spline basis whose element boundaries contain the geometry's breakpoints
//! (geometry-independent field): smooth across joints and seams, with rigid rotations
//! reproduced to discretization accuracy only.

use crate::geometry::pole::{smooth_pole, Pole};
use crate::geometry::quadrature::gauss_legendre;
use crate::geometry::spline::{BasisValues, BsplineBasis, SplineError};
use crate::geometry::Patch;
use crate::shell::{BasisDerivs, Forms, ShellError, SurfaceFrame, V3};
use rayon::prelude::*;
use std::ops::Range;

/// Errors building a mesh.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// Element count not compatible with the geometry's spans.
    #[error("elements in direction {dir} must be a multiple of the geometry's {spans} knot span(s) (so elements do not straddle a geometry kink), got {elements}")]
    Alignment { dir: usize, spans: usize, elements: usize },
    /// Spline construction failed.
    #[error("field basis: {0}")]
    Spline(#[from] SplineError),
    /// A degenerate geometry point inside the patch.
    #[error("reference surface at (u, v) = {uv:?}: {source}")]
    Degenerate { uv: [f64; 2], source: ShellError },
    /// Too few functions along u for the C¹ conditions of its poles.
    #[error("a pole's C¹ conditions replace two rows of field functions along u: {poles} pole(s) need at least {needed} functions along u, got {got} (use more elements or a higher degree)")]
    PoleRows { poles: usize, needed: usize, got: usize },
}

/// Basis values and derivatives of an element's local functions at one point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocalBasis {
    /// `N`.
    pub n: Vec<f64>,
    /// `[N,1, N,2]`.
    pub d: [Vec<f64>; 2],
    /// `[N,11, N,22, N,12]`.
    pub dd: [Vec<f64>; 3],
}

impl LocalBasis {
    /// Borrowed derivative view for the shell kernel.
    pub fn derivs(&self) -> BasisDerivs<'_> {
        BasisDerivs { d: [&self.d[0], &self.d[1]], dd: [&self.dd[0], &self.dd[1], &self.dd[2]] }
    }

    /// Tensor product of the two 1-D evaluations; local index `a + (p+1) b`.
    fn tensor(bu: &BasisValues, bv: &BasisValues) -> Self {
        let mut lb = LocalBasis::default();
        lb.tensor_into(bu, bv);
        lb
    }

    /// [`LocalBasis::tensor`] into these buffers (kept: no allocation once they have grown).
    fn tensor_into(&mut self, bu: &BasisValues, bv: &BasisValues) {
        let (nu, nv) = (bu.indices.len(), bv.indices.len());
        let LocalBasis { n, d, dd } = self;
        for v in std::iter::once(&mut *n).chain(d.iter_mut()).chain(dd.iter_mut()) {
            v.resize(nu * nv, 0.0);
        }
        let ([u0, u1, u2], [v0, v1, v2]) = (&bu.ders[..3], &bv.ders[..3]) else {
            unreachable!("1-D tables carry two derivatives")
        };
        outer(n, u0, v0);
        outer(&mut d[0], u1, v0);
        outer(&mut d[1], u0, v1);
        outer(&mut dd[0], u2, v0);
        outer(&mut dd[1], u0, v2);
        outer(&mut dd[2], u1, v1);
    }
}

/// `out[a + nu b] = x[a] y[b]` (nu = x.len()).
fn outer(out: &mut [f64], x: &[f64], y: &[f64]) {
    for (row, yb) in out.chunks_exact_mut(x.len()).zip(y) {
        row.iter_mut().zip(x).for_each(|(o, xa)| *o = xa * yb);
    }
}

/// A quadrature point of the surface.
#[derive(Clone, Debug)]
pub struct QuadPoint {
    /// Parameters (u, v).
    pub uv: [f64; 2],
    /// Quadrature weight in the parameter domain (dθ¹dθ²).
    pub param_weight: f64,
    /// Reference area weight `param_weight · |A₁×A₂|`, m².
    pub area: f64,
    /// Reference position, m.
    pub x: V3,
    /// Reference fundamental forms.
    pub reference: Forms,
}

/// An element: a knot-span rectangle.
#[derive(Clone, Debug)]
pub struct Element {
    /// Element indices (i along u, j along v).
    pub cell: [usize; 2],
    /// Global field functions: the tensor-product ones in local order `a + (p+1) b`, then a
    /// pole's three where the element touches the rows they replace ([`crate::geometry::pole`]).
    pub functions: Vec<usize>,
    /// Its Gauss points in [`Mesh::points`].
    pub points: Range<usize>,
    /// How its functions follow from the tensor-product ones next to a pole.
    extraction: Option<Extraction>,
}

/// An element's functions next to a pole in terms of its tensor-product ones: those kept
/// (local tensor indices, increasing), then each pole function as a combination of them.
#[derive(Clone, Debug, PartialEq)]
struct Extraction {
    kept: Vec<usize>,
    combinations: Vec<Vec<(usize, f64)>>,
}

/// An element's global functions and, next to a pole, their [`Extraction`].
type CellFunctions = (Vec<usize>, Option<Extraction>);

/// At most two poles of three functions each touch one element.
const MAX_POLE_FUNCTIONS: usize = 6;

impl Extraction {
    /// The values of the element's functions from those of the tensor-product ones, in place.
    fn apply(&self, values: &mut Vec<f64>) {
        let mut pole = [0.0; MAX_POLE_FUNCTIONS];
        for (p, c) in pole.iter_mut().zip(&self.combinations) {
            *p = c.iter().map(|(a, w)| w * values[*a]).sum();
        }
        // kept[k] ≥ k: compacting forward reads every value before it is overwritten.
        for (k, &a) in self.kept.iter().enumerate() {
            values[k] = values[a];
        }
        values.truncate(self.kept.len());
        values.extend_from_slice(&pole[..self.combinations.len()]);
    }

    fn apply_basis(&self, b: &mut LocalBasis) {
        let LocalBasis { n, d, dd } = b;
        std::iter::once(n).chain(d.iter_mut()).chain(dd.iter_mut()).for_each(|v| self.apply(v));
    }
}

/// What a field function is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FunctionKind {
    /// The tensor-product B-spline (i along u, j along v).
    Tensor([usize; 2]),
    /// Function `k` (Φ₀, Φ₁, Φ₂) of pole `pole` ([`Mesh::poles`]).
    Pole { pole: usize, k: usize },
}

/// A patch edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Edge {
    /// u = 0.
    U0,
    /// u = 1.
    U1,
    /// v = 0.
    V0,
    /// v = 1.
    V1,
}

impl Edge {
    /// From the study name `u0`, `u1`, `v0`, `v1`.
    pub fn parse(s: &str) -> Option<Edge> {
        Some(match s {
            "u0" => Edge::U0,
            "u1" => Edge::U1,
            "v0" => Edge::V0,
            "v1" => Edge::V1,
            _ => return None,
        })
    }

    /// The study name (`u0`, `u1`, `v0`, `v1`).
    pub fn name(self) -> &'static str {
        match self {
            Edge::U0 => "u0",
            Edge::U1 => "u1",
            Edge::V0 => "v0",
            Edge::V1 => "v1",
        }
    }

    /// Direction across the edge (0 for u-edges) and the fixed parameter value.
    pub fn across(self) -> (usize, f64) {
        match self {
            Edge::U0 => (0, 0.0),
            Edge::U1 => (0, 1.0),
            Edge::V0 => (1, 0.0),
            Edge::V1 => (1, 1.0),
        }
    }
}

/// A quadrature point on an edge, belonging to one element.
#[derive(Clone, Debug, PartialEq)]
pub struct EdgePoint {
    /// Element the point belongs to (its local basis is that element's).
    pub element: usize,
    /// Parameters.
    pub uv: [f64; 2],
    /// Reference length weight `dθ · |A_along|`, m.
    pub length: f64,
    /// Reference frame at the point.
    pub frame: SurfaceFrame,
    /// Local basis of the element.
    pub basis: LocalBasis,
}

/// The field mesh.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Reference geometry.
    pub patch: Patch,
    /// Field bases in u and v.
    pub bases: [BsplineBasis; 2],
    /// Elements, row by row (u fastest).
    pub elements: Vec<Element>,
    /// All surface Gauss points.
    pub points: Vec<QuadPoint>,
    /// Gauss points per direction.
    pub gauss: usize,
    /// Per direction, the field functions' NURBS weights when the field is isoparametric there.
    pub weights: [Option<Vec<f64>>; 2],
    /// Per direction, the 1-D field basis (rational where `weights` is) at the Gauss points of
    /// every element span: `tables[d][span · gauss + g]`. A point's basis is their tensor
    /// product ([`Mesh::point_basis_into`]); storing it per point instead was a quarter of a
    /// large model's memory (768 B per cubic point, 240 MB at 128² elements).
    tables: [Vec<BasisValues>; 2],
    /// The C¹ poles ([`crate::geometry::pole`]).
    pub poles: Vec<Pole>,
    /// Function of each tensor-product index `i + n_u j`, `usize::MAX` where a pole replaced it.
    numbering: Vec<usize>,
    /// What each function is.
    kinds: Vec<FunctionKind>,
    /// The imperfection's control-point shifts (`3 I + i`, m) when the reference surface was
    /// moved ([`Mesh::perturb`]).
    pub(crate) shift: Option<Vec<f64>>,
}

impl Mesh {
    /// Builds a degree-`degree` field with `elements` per direction and `gauss` points per
    /// direction and element (default degree + 1).
    pub fn new(patch: Patch, degree: usize, elements: [usize; 2], gauss: Option<usize>) -> Result<Self, MeshError> {
        let bases = [0, 1].map(|d| field_basis(&patch, d, degree, elements[d]));
        let [bu, bv] = bases;
        let bases = [bu?, bv?];
        let gauss = gauss.unwrap_or(degree + 1);
        let weights = [0, 1].map(|d| field_weights(&patch, d, &bases[d]));
        let tables = [0, 1].map(|d| gauss_tables(&bases[d], weights[d].as_deref(), gauss));
        let mut mesh = Mesh {
            patch,
            bases,
            elements: Vec::new(),
            points: Vec::new(),
            gauss,
            weights,
            tables,
            poles: Vec::new(),
            numbering: Vec::new(),
            kinds: Vec::new(),
            shift: None,
        };
        mesh.find_poles()?;
        mesh.build_elements()?;
        Ok(mesh)
    }

    /// The smooth poles of a patch closed in v (none otherwise) and the functions' numbering:
    /// the tensor-product functions the poles leave, in their order, then each pole's three.
    fn find_poles(&mut self) -> Result<(), MeshError> {
        if self.patch.closed[1] && !self.patch.closed[0] {
            let v_values =
                |v: f64| field_values(&self.bases[1], self.weights[1].as_deref(), self.bases[1].element_of(v), v);
            for end in 0..2 {
                let u = end as f64;
                let u_values = field_values(&self.bases[0], self.weights[0].as_deref(), self.bases[0].element_of(u), u);
                if let Some(p) = smooth_pole(&self.patch, &self.bases, end, &u_values, &v_values) {
                    self.poles.push(p);
                }
            }
        }
        let [nu, nv] = [self.bases[0].n_functions(), self.bases[1].n_functions()];
        let needed = 2 * self.poles.len() + 1;
        if !self.poles.is_empty() && nu < needed.max(4) {
            return Err(MeshError::PoleRows { poles: self.poles.len(), needed: needed.max(4), got: nu });
        }
        let replaced = |i: usize| self.poles.iter().any(|p| p.rows(nu).contains(&i));
        self.numbering = vec![usize::MAX; nu * nv];
        for j in 0..nv {
            for i in (0..nu).filter(|&i| !replaced(i)) {
                self.numbering[i + nu * j] = self.kinds.len();
                self.kinds.push(FunctionKind::Tensor([i, j]));
            }
        }
        for (pole, p) in self.poles.iter_mut().enumerate() {
            for k in 0..3 {
                p.functions[k] = self.kinds.len();
                self.kinds.push(FunctionKind::Pole { pole, k });
            }
        }
        Ok(())
    }

    /// Builds every element's Gauss points, element by element in parallel (each is
    /// independent), appended in element order (the result does not depend on the threads).
    /// In waves of [`WAVE`] elements into storage reserved once: a large mesh's points are
    /// most of the model's memory, and a second copy of them would double its peak.
    fn build_elements(&mut self) -> Result<(), MeshError> {
        const WAVE: usize = 512;
        let brk = [self.bases[0].breakpoints(), self.bases[1].breakpoints()];
        let nu = brk[0].len() - 1;
        let n = nu * (brk[1].len() - 1);
        self.points.reserve_exact(n * self.gauss * self.gauss);
        self.elements.reserve_exact(n);
        // The patch's parameter maps at every span's Gauss points, once (a closed direction's
        // inverts its arc length by Newton).
        let maps = [0, 1].map(|d| {
            let rules = brk[d].windows(2).flat_map(|w| gauss_legendre(self.gauss, w[0], w[1]));
            rules.map(|(t, _)| self.patch.parameter_map(d, t)).collect::<Vec<_>>()
        });
        for first in (0..n).step_by(WAVE) {
            let this = &*self;
            let wave: Vec<_> = (first..n.min(first + WAVE))
                .into_par_iter()
                .map(|e| this.element_points([e % nu, e / nu], &brk, &maps))
                .collect();
            for (k, b) in wave.into_iter().enumerate() {
                let e = first + k;
                let ((functions, extraction), points) = b?;
                let start = self.points.len();
                self.points.extend(points);
                let points = start..self.points.len();
                self.elements.push(Element { cell: [e % nu, e / nu], functions, points, extraction });
            }
        }
        Ok(())
    }

    /// The functions and Gauss points of element `cell` between the breakpoints `brk`, the
    /// patch's parameter `maps` at every span's Gauss points given.
    fn element_points(
        &self,
        [i, j]: [usize; 2],
        brk: &[Vec<f64>; 2],
        maps: &[Vec<[f64; 3]>; 2],
    ) -> Result<(CellFunctions, Vec<QuadPoint>), MeshError> {
        let rule = [
            gauss_legendre(self.gauss, brk[0][i], brk[0][i + 1]),
            gauss_legendre(self.gauss, brk[1][j], brk[1][j + 1]),
        ];
        let mut points = Vec::with_capacity(rule[0].len() * rule[1].len());
        for (gv, &(v, wv)) in rule[1].iter().enumerate() {
            for (gu, &(u, wu)) in rule[0].iter().enumerate() {
                let s = self.patch.eval_derivs_mapped([maps[0][i * self.gauss + gu], maps[1][j * self.gauss + gv]]);
                let frame = SurfaceFrame { a: [s.xu, s.xv], da: [s.xuu, s.xvv, s.xuv] };
                let reference = Forms::new(frame).map_err(|source| MeshError::Degenerate { uv: [u, v], source })?;
                let param_weight = wu * wv;
                let area = param_weight * reference.jacobian;
                points.push(QuadPoint { uv: [u, v], param_weight, area, x: s.x, reference });
            }
        }
        Ok((self.cell_functions([i, j]), points))
    }

    /// Global functions of element `cell` ([`Element::functions`]) and their extraction.
    fn cell_functions(&self, [i, j]: [usize; 2]) -> CellFunctions {
        self.tensor_functions(&self.tables[0][i * self.gauss], &self.tables[1][j * self.gauss])
    }

    /// Global functions of the tensor product of two 1-D evaluations (local order `a + (p+1) b`)
    /// and, next to a pole, how the element's functions follow from them.
    fn tensor_functions(&self, bu: &BasisValues, bv: &BasisValues) -> CellFunctions {
        let nu = self.bases[0].n_functions();
        let tensor = bv.indices.iter().flat_map(|&jv| bu.indices.iter().map(move |&iu| (iu, jv)));
        let mut functions = Vec::with_capacity(bu.indices.len() * bv.indices.len());
        let mut kept = Vec::new();
        let mut combinations: Vec<(usize, Vec<(usize, f64)>)> = Vec::new();
        for (a, (iu, jv)) in tensor.enumerate() {
            let f = self.numbering[iu + nu * jv];
            if f != usize::MAX {
                functions.push(f);
                kept.push(a);
                continue;
            }
            for p in &self.poles {
                if let Some(w) = p.weights(nu, iu, jv) {
                    for (k, wk) in w.iter().enumerate().filter(|(_, wk)| **wk != 0.0) {
                        let slot = match combinations.iter().position(|(g, _)| *g == p.functions[k]) {
                            Some(s) => s,
                            None => {
                                combinations.push((p.functions[k], Vec::new()));
                                combinations.len() - 1
                            }
                        };
                        combinations[slot].1.push((a, *wk));
                    }
                }
            }
        }
        if combinations.is_empty() {
            return (functions, None);
        }
        combinations.sort_by_key(|(g, _)| *g);
        functions.extend(combinations.iter().map(|(g, _)| *g));
        let combinations = combinations.into_iter().map(|(_, c)| c).collect();
        (functions, Some(Extraction { kept, combinations }))
    }

    /// The local basis of element `e` at its Gauss point `qi` (an index into [`Mesh::points`]
    /// within the element's range) into `out`, from the 1-D tables.
    ///
    /// # Panics
    /// If `qi` is not one of element `e`'s points.
    pub fn point_basis_into(&self, e: usize, qi: usize, out: &mut LocalBasis) {
        let el = &self.elements[e];
        assert!(el.points.contains(&qi), "point {qi} is not in element {e}");
        let l = qi - el.points.start;
        let (gu, gv) = (l % self.gauss, l / self.gauss);
        let [i, j] = el.cell;
        out.tensor_into(&self.tables[0][i * self.gauss + gu], &self.tables[1][j * self.gauss + gv]);
        if let Some(x) = &el.extraction {
            x.apply_basis(out);
        }
    }

    /// [`Mesh::point_basis_into`] into new buffers.
    pub fn point_basis(&self, e: usize, qi: usize) -> LocalBasis {
        let mut b = LocalBasis::default();
        self.point_basis_into(e, qi, &mut b);
        b
    }

    /// Number of field functions (control points of the displacement).
    pub fn n_functions(&self) -> usize {
        self.kinds.len()
    }

    /// Tensor-product functions per direction (before poles replace two rows each).
    pub fn shape(&self) -> [usize; 2] {
        [self.bases[0].n_functions(), self.bases[1].n_functions()]
    }

    /// Global function index of the tensor-product function (i along u, j along v).
    ///
    /// # Panics
    /// If a pole replaced it (see [`Mesh::edge_row`]).
    pub fn function(&self, i: usize, j: usize) -> usize {
        let f = self.numbering[i + self.bases[0].n_functions() * j];
        assert!(f != usize::MAX, "function ({i}, {j}) is replaced by a pole's");
        f
    }

    /// What function `f` is.
    pub fn kind(&self, f: usize) -> FunctionKind {
        self.kinds[f]
    }

    /// The pole at edge `edge`, when it is a C¹ pole.
    pub fn pole_at(&self, edge: Edge) -> Option<&Pole> {
        let end = match edge {
            Edge::U0 => 0,
            Edge::U1 => 1,
            _ => return None,
        };
        self.poles.iter().find(|p| p.end == end)
    }

    /// Functions of control-point row `row` (0 = on the edge) of an edge; at a C¹ pole row 0
    /// is Φ₀ (the pole's displacement) and row 1 Φ₁, Φ₂ (its slopes).
    pub fn edge_row(&self, edge: Edge, row: usize) -> Vec<usize> {
        if let Some(p) = self.pole_at(edge).filter(|_| row < 2) {
            return if row == 0 { vec![p.functions[0]] } else { p.functions[1..].to_vec() };
        }
        let [nu, nv] = self.shape();
        match edge {
            Edge::U0 => (0..nv).map(|j| self.function(row, j)).collect(),
            Edge::U1 => (0..nv).map(|j| self.function(nu - 1 - row, j)).collect(),
            Edge::V0 => (0..nu).map(|i| self.function(i, row)).collect(),
            Edge::V1 => (0..nu).map(|i| self.function(i, nv - 1 - row)).collect(),
        }
    }

    /// The function that interpolates a corner point `uv` (each 0 or 1): Φ₀ at a pole.
    pub fn corner_function(&self, uv: [f64; 2]) -> usize {
        let [nu, nv] = self.shape();
        let i = if uv[0] == 0.0 { 0 } else { nu - 1 };
        let j = if uv[1] == 0.0 { 0 } else { nv - 1 };
        match self.numbering[i + nu * j] {
            usize::MAX => self.pole_at(if uv[0] == 0.0 { Edge::U0 } else { Edge::U1 }).expect("a pole").functions[0],
            f => f,
        }
    }

    /// Each function's coefficients of the constant 1 and of the reference position X (m) in
    /// the field basis, given those of the tensor-product functions `tensor` (index
    /// `i + n_u j`): an affine field `a + B X` then has the coefficient `t a + B x` on a
    /// function with coefficients (x, t). A pole's Φ₀ carries the pole (x₀, 1), Φ₁ and Φ₂ the
    /// scaled tangent axes with no constant.
    pub fn affine_coefficients(&self, tensor: &[V3]) -> Vec<(V3, f64)> {
        let nu = self.bases[0].n_functions();
        self.kinds
            .iter()
            .map(|k| match *k {
                FunctionKind::Tensor([i, j]) => (tensor[i + nu * j], 1.0),
                FunctionKind::Pole { pole, k: 0 } => (self.poles[pole].position, 1.0),
                FunctionKind::Pole { pole, k } => (self.poles[pole].axes[k - 1], 0.0),
            })
            .collect()
    }

    /// Element index of cell (i, j).
    pub fn element_index(&self, cell: [usize; 2]) -> usize {
        cell[0] + self.bases[0].n_elements() * cell[1]
    }

    /// Global functions and local basis of element `cell` at `uv`.
    pub fn basis_in(&self, cell: [usize; 2], uv: [f64; 2]) -> (Vec<usize>, LocalBasis) {
        let [bu, bv] = [0, 1].map(|d| field_values(&self.bases[d], self.weights[d].as_deref(), cell[d], uv[d]));
        let (functions, extraction) = self.tensor_functions(&bu, &bv);
        let mut basis = LocalBasis::tensor(&bu, &bv);
        if let Some(x) = extraction {
            x.apply_basis(&mut basis);
        }
        (functions, basis)
    }

    /// Element containing `uv` (a point on an element boundary goes to the upper element, the
    /// last one at the domain end).
    pub fn cell_of(&self, uv: [f64; 2]) -> [usize; 2] {
        [self.bases[0].element_of(uv[0]), self.bases[1].element_of(uv[1])]
    }

    /// Reference surface derivatives at `uv` (with the imperfection, if any).
    pub fn reference_frame(&self, uv: [f64; 2]) -> SurfaceFrame {
        let s = self.patch.eval_derivs(uv[0], uv[1]);
        let frame = SurfaceFrame { a: [s.xu, s.xv], da: [s.xuu, s.xvv, s.xuv] };
        match &self.shift {
            None => frame,
            Some(shift) => {
                let (functions, b) = self.basis_in(self.cell_of(uv), uv);
                crate::shell::current_frame(&frame, &b.derivs(), &gather(&functions, shift))
            }
        }
    }

    /// Reference position at `uv` (with the imperfection, if any).
    pub fn reference_point(&self, uv: [f64; 2]) -> V3 {
        let x = self.patch.eval(uv[0], uv[1]);
        match &self.shift {
            None => x,
            Some(shift) => {
                let (functions, b) = self.basis_in(self.cell_of(uv), uv);
                let local = gather(&functions, shift);
                x + local.chunks_exact(3).zip(&b.n).map(|(s, n)| V3::new(s[0], s[1], s[2]) * *n).sum::<V3>()
            }
        }
    }

    /// The imperfection's control-point shifts (`3 I + i`, m), None for the perfect surface.
    pub fn imperfection(&self) -> Option<&[f64]> {
        self.shift.as_deref()
    }

    /// Control points of the reference surface in the field basis, `X = Σ R_J P_J`, when the
    /// field is isoparametric in both directions (None otherwise). Index `i + n_u j`.
    pub fn isoparametric_net(&self) -> Option<Vec<V3>> {
        if self.weights.iter().any(|w| w.is_none()) || !self.poles.is_empty() {
            return None;
        }
        let mut r = self.patch.surface.clone();
        for d in 0..2 {
            r = r.elevate_degree(d, self.bases[d].degree() - r.degree[d]).ok()?;
            for u in &self.bases[d].breakpoints()[1..self.bases[d].n_elements()] {
                if !r.knots[d].contains(u) {
                    r = r.insert_knot(d, *u, 1).ok()?;
                }
            }
        }
        (r.n == self.shape()).then(|| r.points.iter().map(|p| V3::new(p[0], p[1], p[2])).collect())
    }

    /// The edges the patch really has — across an open direction and of positive length (not a
    /// pole's point) — with their Gauss points ([`Mesh::edge_points`]).
    pub fn boundary_edges(&self) -> Vec<(Edge, Vec<EdgePoint>)> {
        let size = self.points.iter().map(|p| p.area).sum::<f64>().sqrt();
        [Edge::U0, Edge::U1, Edge::V0, Edge::V1]
            .into_iter()
            .filter(|e| !self.patch.closed[e.across().0])
            .map(|e| (e, self.edge_points(e)))
            .filter(|(_, points)| points.iter().map(|p| p.length).sum::<f64>() > 1e-9 * size)
            .collect()
    }

    /// Gauss points along an edge, each attached to its adjacent element.
    pub fn edge_points(&self, edge: Edge) -> Vec<EdgePoint> {
        let (across, fixed) = edge.across();
        let along = 1 - across;
        let brk = self.bases[along].breakpoints();
        let fixed_cell = if fixed == 0.0 { 0 } else { self.bases[across].n_elements() - 1 };
        let mut out = Vec::new();
        for k in 0..brk.len() - 1 {
            for (t, w) in gauss_legendre(self.gauss, brk[k], brk[k + 1]) {
                let mut uv = [0.0; 2];
                uv[across] = fixed;
                uv[along] = t;
                let mut cell = [0; 2];
                cell[across] = fixed_cell;
                cell[along] = k;
                let (_, basis) = self.basis_in(cell, uv);
                let frame = self.reference_frame(uv);
                let length = w * frame.a[along].norm();
                out.push(EdgePoint { element: self.element_index(cell), uv, length, frame, basis });
            }
        }
        out
    }
}

/// The displacement DOFs (`3 I + i`) of the given field functions, gathered from the full
/// DOF vector `u`, in local order `3 a + i`.
pub fn gather(functions: &[usize], u: &[f64]) -> Vec<f64> {
    functions.iter().flat_map(|f| (0..3).map(move |i| u[3 * f + i])).collect()
}

/// Field basis in direction `d`: each geometry span split into equal elements.
fn field_basis(patch: &Patch, d: usize, degree: usize, elements: usize) -> Result<BsplineBasis, MeshError> {
    let geo = patch.breakpoints(d);
    let spans = geo.len() - 1;
    if !elements.is_multiple_of(spans) {
        return Err(MeshError::Alignment { dir: d, spans, elements });
    }
    let per = elements / spans;
    let mut brk = Vec::with_capacity(elements + 1);
    for s in 0..spans {
        for k in 0..per {
            brk.push(geo[s] + (geo[s + 1] - geo[s]) * k as f64 / per as f64);
        }
    }
    brk.push(geo[spans]);
    Ok(if patch.closed[d] {
        BsplineBasis::periodic_from_breakpoints(degree, &brk)?
    } else {
        BsplineBasis::open_from_breakpoints(degree, &brk)?
    })
}

/// The 1-D basis `basis` (rationalized with `weights`) with two derivatives at the `gauss`
/// Gauss points of each element span, span by span.
fn gauss_tables(basis: &BsplineBasis, weights: Option<&[f64]>, gauss: usize) -> Vec<BasisValues> {
    let brk = basis.breakpoints();
    let mut out = Vec::with_capacity((brk.len() - 1) * gauss);
    for (k, span) in brk.windows(2).enumerate() {
        out.extend(
            gauss_legendre(gauss, span[0], span[1]).into_iter().map(|(t, _)| field_values(basis, weights, k, t)),
        );
    }
    out
}

/// The 1-D field basis `basis` (rationalized with `weights`) with two derivatives at `t` in
/// element `element`.
fn field_values(basis: &BsplineBasis, weights: Option<&[f64]>, element: usize, t: f64) -> BasisValues {
    let mut b = basis.eval_in_element(element, t, 2);
    if let Some(w) = weights {
        rationalize(&mut b, w);
    }
    b
}

/// Turns B-spline values and derivatives into those of the rational basis `N_j ω_j / W`,
/// `W = Σ N_j ω_j` (quotient rule up to second derivatives).
fn rationalize(b: &mut BasisValues, weights: &[f64]) {
    let w: Vec<f64> = b.indices.iter().map(|&i| weights[i]).collect();
    let sum = |k: usize| b.ders[k].iter().zip(&w).map(|(n, w)| n * w).sum::<f64>();
    let (w0, w1, w2) = (sum(0), sum(1), sum(2));
    for j in 0..w.len() {
        let r0 = b.ders[0][j] * w[j] / w0;
        let r1 = (b.ders[1][j] * w[j] - r0 * w1) / w0;
        let r2 = (b.ders[2][j] * w[j] - 2.0 * r1 * w1 - r0 * w2) / w0;
        b.ders[0][j] = r0;
        b.ders[1][j] = r1;
        b.ders[2][j] = r2;
    }
}

/// 1-D weights of the geometry along `dir` when its weights are a tensor product `a_i b_j`.
fn tensor_weights(patch: &Patch, dir: usize) -> Option<Vec<f64>> {
    let s = &patch.surface;
    let [nu, nv] = s.n;
    let w = |i: usize, j: usize| s.weights[i + nu * j];
    let tensor =
        (0..nu).all(|i| (0..nv).all(|j| (w(i, j) * w(0, 0) - w(i, 0) * w(0, j)).abs() <= 1e-12 * w(0, 0) * w(i, j)));
    if !tensor {
        return None;
    }
    Some(if dir == 0 { (0..nu).map(|i| w(i, 0)).collect() } else { (0..nv).map(|j| w(0, j) / w(0, 0)).collect() })
}

/// Field weights along `dir` when the geometry's space there is contained in the field's:
/// the geometry's weight function refined (degree elevation, knot insertion) onto the field's
/// knot vector. `None` means the plain B-spline field.
fn field_weights(patch: &Patch, dir: usize, field: &BsplineBasis) -> Option<Vec<f64>> {
    let s = &patch.surface;
    let (pg, p) = (s.degree[dir], field.degree());
    let geo_breaks = s.breakpoints(dir);
    let simple =
        geo_breaks[1..geo_breaks.len() - 1].iter().all(|u| s.knots[dir].iter().filter(|k| *k == u).count() == 1);
    let contained = !patch.closed[dir] && p >= pg && (geo_breaks.len() == 2 || (p == pg && simple));
    if !contained {
        return None;
    }
    let a = tensor_weights(patch, dir)?;
    // A degree-[pg, 1] strip carrying the 1-D weights, refined like the field.
    let n = a.len();
    let pts = vec![[0.0; 3]; 2 * n];
    let strip = crate::geometry::spline::NurbsSurface::new(
        [pg, 1],
        [s.knots[dir].clone(), vec![0.0, 0.0, 1.0, 1.0]],
        pts,
        [a.clone(), a].concat(),
    )
    .ok()?;
    let mut r = strip.elevate_degree(0, p - pg).ok()?;
    for u in &field.breakpoints()[1..field.n_elements()] {
        if !r.knots[0].contains(u) {
            r = r.insert_knot(0, *u, 1).ok()?;
        }
    }
    let nf = r.n[0];
    (nf == field.n_functions()).then(|| r.weights[..nf].to_vec())
}
