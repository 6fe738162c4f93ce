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
    /// Global field functions, local order `a + (p+1) b`.
    pub functions: Vec<usize>,
    /// Its Gauss points in [`Mesh::points`].
    pub points: Range<usize>,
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
        let mut mesh = Mesh { patch, bases, elements: Vec::new(), points: Vec::new(), gauss, weights, tables };
        mesh.build_elements()?;
        Ok(mesh)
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
        for first in (0..n).step_by(WAVE) {
            let this = &*self;
            let wave: Vec<_> = (first..n.min(first + WAVE))
                .into_par_iter()
                .map(|e| this.element_points([e % nu, e / nu], &brk))
                .collect();
            for (k, b) in wave.into_iter().enumerate() {
                let e = first + k;
                let (functions, points) = b?;
                let start = self.points.len();
                self.points.extend(points);
                self.elements.push(Element { cell: [e % nu, e / nu], functions, points: start..self.points.len() });
            }
        }
        Ok(())
    }

    /// The functions and Gauss points of element `cell` between the breakpoints `brk`.
    fn element_points(
        &self,
        [i, j]: [usize; 2],
        brk: &[Vec<f64>; 2],
    ) -> Result<(Vec<usize>, Vec<QuadPoint>), MeshError> {
        let rule = [
            gauss_legendre(self.gauss, brk[0][i], brk[0][i + 1]),
            gauss_legendre(self.gauss, brk[1][j], brk[1][j + 1]),
        ];
        let mut points = Vec::with_capacity(rule[0].len() * rule[1].len());
        for &(v, wv) in &rule[1] {
            for &(u, wu) in &rule[0] {
                let s = self.patch.surface.eval_derivs(u, v);
                let frame = SurfaceFrame { a: [s.xu, s.xv], da: [s.xuu, s.xvv, s.xuv] };
                let reference = Forms::new(frame).map_err(|source| MeshError::Degenerate { uv: [u, v], source })?;
                let param_weight = wu * wv;
                let area = param_weight * reference.jacobian;
                points.push(QuadPoint { uv: [u, v], param_weight, area, x: s.x, reference });
            }
        }
        Ok((self.cell_functions([i, j]), points))
    }

    /// Global functions of element `cell`, local order `a + (p+1) b`.
    fn cell_functions(&self, [i, j]: [usize; 2]) -> Vec<usize> {
        self.tensor_functions(&self.tables[0][i * self.gauss], &self.tables[1][j * self.gauss])
    }

    /// Global functions of the tensor product of two 1-D evaluations, local order `a + (p+1) b`.
    fn tensor_functions(&self, bu: &BasisValues, bv: &BasisValues) -> Vec<usize> {
        let nu = self.bases[0].n_functions();
        bv.indices.iter().flat_map(|&jv| bu.indices.iter().map(move |&iu| iu + nu * jv)).collect()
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
    }

    /// [`Mesh::point_basis_into`] into new buffers.
    pub fn point_basis(&self, e: usize, qi: usize) -> LocalBasis {
        let mut b = LocalBasis::default();
        self.point_basis_into(e, qi, &mut b);
        b
    }

    /// Number of field functions (control points of the displacement).
    pub fn n_functions(&self) -> usize {
        self.bases[0].n_functions() * self.bases[1].n_functions()
    }

    /// Functions per direction.
    pub fn shape(&self) -> [usize; 2] {
        [self.bases[0].n_functions(), self.bases[1].n_functions()]
    }

    /// Global function index of (i along u, j along v).
    pub fn function(&self, i: usize, j: usize) -> usize {
        i + self.bases[0].n_functions() * j
    }

    /// Element index of cell (i, j).
    pub fn element_index(&self, cell: [usize; 2]) -> usize {
        cell[0] + self.bases[0].n_elements() * cell[1]
    }

    /// Global functions and local basis of element `cell` at `uv`.
    pub fn basis_in(&self, cell: [usize; 2], uv: [f64; 2]) -> (Vec<usize>, LocalBasis) {
        let [bu, bv] = [0, 1].map(|d| field_values(&self.bases[d], self.weights[d].as_deref(), cell[d], uv[d]));
        (self.tensor_functions(&bu, &bv), LocalBasis::tensor(&bu, &bv))
    }

    /// Element containing `uv` (a point on an element boundary goes to the upper element, the
    /// last one at the domain end).
    pub fn cell_of(&self, uv: [f64; 2]) -> [usize; 2] {
        [self.bases[0].element_of(uv[0]), self.bases[1].element_of(uv[1])]
    }

    /// Reference surface derivatives at `uv`.
    pub fn reference_frame(&self, uv: [f64; 2]) -> SurfaceFrame {
        let s = self.patch.surface.eval_derivs(uv[0], uv[1]);
        SurfaceFrame { a: [s.xu, s.xv], da: [s.xuu, s.xvv, s.xuv] }
    }

    /// Control points of the reference surface in the field basis, `X = Σ R_J P_J`, when the
    /// field is isoparametric in both directions (None otherwise). Index `i + n_u j`.
    pub fn isoparametric_net(&self) -> Option<Vec<V3>> {
        if self.weights.iter().any(|w| w.is_none()) {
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
