//! Degrees of freedom: the Cartesian displacement components of the field functions, with
//! supports eliminated (fixed, or tied to another DOF) and numbered into equations.
//!
//! Edge supports act on control-point rows: row 0 carries the edge's displacement (the open
//! basis interpolates there) and rows 0–1 its slope across the edge, so fixing row 1 too holds
//! the rotation (clamped) and tying row 1 to row 0 gives zero slope (symmetry). A clamped edge
//! whose reference normal is a Cartesian axis all along it holds only that component of row 1
//! (rotation held, in-plane stretch free); on other edges each row-1 function's displacement
//! along the reference normal at its Greville point is held (a [`Link`]), which holds the
//! rotation at those points and leaves the in-plane stretch free.
//!
//! A point support elsewhere than at a corner (where no control point interpolates) holds a
//! combination `Σ_I N_I(u, v) d_I,c = 0` of the DOFs of the functions there: one of them, the
//! one of largest N_I, is eliminated as the combination of the others' equations (a
//! [`Link`]), so that the model's unknowns still satisfy every support exactly.

use crate::geometry::mesh::{Edge, Mesh};

/// Where a support acts: an edge, or a corner point (parameters, validated to be a corner).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Place {
    /// A patch edge.
    Edge(Edge),
    /// A corner of the patch at parameters (u, v), each 0 or 1.
    Corner([f64; 2]),
    /// Any other point of the patch at parameters (u, v): its supports hold combinations of
    /// the DOFs of the functions there.
    Point([f64; 2]),
}

/// A support as the DOF map sees it (the study's supports become these in
/// `study::compile::supports`). Components are Cartesian indices 0, 1, 2 (x, y, z).
#[derive(Clone, Debug, PartialEq)]
pub enum Support {
    /// Displacement and rotation held.
    Clamped(Place),
    /// Displacement held, rotation free.
    Pinned(Place),
    /// The given displacement components held.
    Fixed(Place, Vec<usize>),
    /// Symmetry plane with Cartesian normal `normal`: that component held, the others of the
    /// first two rows tied.
    Symmetry(Place, usize),
    /// The antisymmetric class of a symmetry plane with Cartesian normal `normal` (for the
    /// stability of a symmetry-reduced model, `model::symmetry`): the components in the plane
    /// held (a mode odd across the plane), that of its normal tied across the first two rows
    /// (even, zero slope).
    Antisymmetry(Place, usize),
    /// Component `component` prescribed to `value`, m (scaled by the load factor).
    Displacement {
        /// Where.
        at: Place,
        /// Cartesian component.
        component: usize,
        /// Value at load factor 1, m.
        value: f64,
    },
    /// Nothing for the DOF map (a spring or an explicitly free edge).
    None,
}

/// Support `index` prescribes a DOF that an earlier support already holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SupportConflict {
    /// Index of the support in the list given to [`DofMap::new`].
    pub index: usize,
}

/// Map from DOFs (3 per field function, `3 I + i`) to equations.
#[derive(Clone, Debug, PartialEq)]
pub struct DofMap {
    /// Equation of each DOF, `None` when prescribed.
    pub equation: Vec<Option<usize>>,
    /// Number of equations (unknowns).
    pub n_equations: usize,
    /// Prescribed value of each DOF at load factor 1 (m); 0 for free DOFs.
    pub prescribed: Vec<f64>,
    /// Whether a prescribed value is scaled by the load factor (false when the support's value is the stepped parameter).
    pub scale_prescribed: bool,
    /// DOFs that are combinations of equations (point supports off the control points),
    /// in DOF order; their `equation` is None and their `prescribed` value 0.
    pub links: Vec<Link>,
}

/// No DOF of a point support's combination can be eliminated: other supports hold them all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unlinkable;

/// A DOF eliminated by a point support: `d = Σ factor · q[equation]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// The DOF (`3 I + i`).
    pub dof: usize,
    /// `(equation, factor)` terms.
    pub terms: Vec<(usize, f64)>,
    /// The combination `Σ w d = 0` held, `(DOF, weight)`.
    pub row: Vec<(usize, f64)>,
    /// The point (parameters) of a point support; None for a clamp's normal hold.
    pub at: Option<[f64; 2]>,
}

/// Union–find over DOFs with "fixed" roots.
struct Ties {
    parent: Vec<usize>,
    fixed: Vec<bool>,
}

impl Ties {
    fn root(&mut self, mut a: usize) -> usize {
        while self.parent[a] != a {
            self.parent[a] = self.parent[self.parent[a]];
            a = self.parent[a];
        }
        a
    }

    fn tie(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.root(a), self.root(b));
        if ra != rb {
            self.parent[rb] = ra;
            self.fixed[ra] |= self.fixed[rb];
        }
    }

    fn fix(&mut self, a: usize) {
        let r = self.root(a);
        self.fixed[r] = true;
    }
}

impl DofMap {
    /// Builds the map from the supports (of a validated study). `stepped_support` is the
    /// index of a support whose `value` is the stepped parameter (its value is then not scaled
    /// by the load factor).
    pub fn new(mesh: &Mesh, supports: &[Support], stepped_support: Option<usize>) -> Result<Self, SupportConflict> {
        let n = 3 * mesh.n_functions();
        let mut ties = Ties { parent: (0..n).collect(), fixed: vec![false; n] };
        let mut prescribed = vec![0.0; n];
        const ALL: [usize; 3] = [0, 1, 2];
        let (mut points, mut normals) = (Vec::new(), Vec::new());
        for (k, s) in supports.iter().enumerate() {
            let rows = |at: &Place, row| targets(mesh, at, row);
            match s {
                Support::Pinned(Place::Point(uv)) => points.push((k, *uv, ALL.to_vec())),
                Support::Fixed(Place::Point(uv), components) => points.push((k, *uv, components.clone())),
                Support::Clamped(at) => {
                    fix(&mut ties, &rows(at, 0), &ALL);
                    // Holding the normal displacement of row 1 holds the rotation and leaves
                    // the in-plane stretch free: one component where the normal is a Cartesian
                    // axis along the edge, else each function's normal combination (linked
                    // below); a pole's slopes and a corner's function are held whole.
                    match at {
                        Place::Edge(e) if mesh.pole_at(*e).is_none() => match cartesian_normal(mesh, *e) {
                            Some(c) => fix(&mut ties, &rows(at, 1), &[c]),
                            None => normals.extend(normal_holds(mesh, *e).into_iter().map(|w| (k, w))),
                        },
                        _ => fix(&mut ties, &rows(at, 1), &ALL),
                    }
                }
                Support::Pinned(at) => fix(&mut ties, &rows(at, 0), &ALL),
                Support::Fixed(at, components) => fix(&mut ties, &rows(at, 0), components),
                Support::Symmetry(at, normal) | Support::Antisymmetry(at, normal) => {
                    // A mode even across the plane has zero slope there (rows 0 and 1 tied), an
                    // odd one vanishes on it (row 0 held): the normal component is odd for the
                    // symmetric class, the in-plane ones for the antisymmetric class.
                    let symmetric = matches!(s, Support::Symmetry(..));
                    let (r0, r1) = (rows(at, 0), rows(at, 1));
                    for c in ALL {
                        if (c == *normal) == symmetric {
                            fix(&mut ties, &r0, &[c]);
                        } else {
                            for (a, b) in r0.iter().zip(&r1) {
                                ties.tie(3 * a + c, 3 * b + c);
                            }
                        }
                    }
                }
                Support::Displacement { at, component, value } => {
                    for f in rows(at, 0) {
                        let d = 3 * f + component;
                        let r = ties.root(d);
                        if ties.fixed[r] && prescribed[d] != *value {
                            return Err(SupportConflict { index: k });
                        }
                        ties.fix(d);
                        prescribed[d] = *value;
                    }
                }
                Support::None => {}
            }
        }
        tie_poles(mesh, &mut ties);
        let mut map = number(ties, prescribed, stepped_support.is_none());
        for (k, weights) in normals {
            map.link(&weights, None).map_err(|Unlinkable| SupportConflict { index: k })?;
        }
        for (k, uv, components) in points {
            let (functions, basis) = mesh.basis_in(mesh.cell_of(uv), uv);
            for c in components {
                let weights: Vec<(usize, f64)> = functions.iter().zip(&basis.n).map(|(f, n)| (3 * f + c, *n)).collect();
                map.link(&weights, Some(uv)).map_err(|Unlinkable| SupportConflict { index: k })?;
            }
        }
        Ok(map)
    }

    /// Holds `Σ w_k d_k = 0` over the DOFs and weights `weights` (`at`: the point of a point
    /// support): the combination written in the equations (a linked DOF by its terms,
    /// prescribed DOFs adding nothing: a held combination is zero), the equation of largest
    /// coefficient that belongs to one DOF alone (not tied to another) is eliminated, its DOF
    /// becoming a [`Link`] of the others (partial pivoting), and earlier links on it take its
    /// combination. Err when no equation can be eliminated (other supports hold them all).
    pub fn link(&mut self, weights: &[(usize, f64)], at: Option<[f64; 2]>) -> Result<(), Unlinkable> {
        let mut row: Vec<(usize, f64)> = Vec::new();
        let add = |row: &mut Vec<(usize, f64)>, e: usize, c: f64| match row.iter_mut().find(|t| t.0 == e) {
            Some(t) => t.1 += c,
            None => row.push((e, c)),
        };
        for &(d, w) in weights {
            match (self.equation[d], self.links.iter().find(|l| l.dof == d)) {
                (Some(e), _) => add(&mut row, e, w),
                (None, Some(l)) => l.terms.iter().for_each(|&(e, g)| add(&mut row, e, w * g)),
                (None, None) => {}
            }
        }
        let uses = |e: usize| self.equation.iter().filter(|x| **x == Some(e)).count();
        let (removed, pivot) = row
            .iter()
            .filter(|(e, c)| *c != 0.0 && uses(*e) == 1)
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .copied()
            .ok_or(Unlinkable)?;
        let terms: Vec<(usize, f64)> = row.iter().filter(|t| t.0 != removed).map(|&(e, c)| (e, -c / pivot)).collect();
        let dof = self.equation.iter().position(|x| *x == Some(removed)).expect("the equation's DOF");
        self.equation[dof] = None;
        // Earlier links on the eliminated equation take its combination (back substitution).
        for l in &mut self.links {
            if let Some(k) = l.terms.iter().position(|t| t.0 == removed) {
                let (_, f) = l.terms.swap_remove(k);
                terms.iter().for_each(|&(e, g)| add(&mut l.terms, e, f * g));
            }
        }
        self.links.push(Link { dof, terms, row: weights.to_vec(), at });
        self.remove_equation(removed);
        Ok(())
    }

    /// Numbers the equations after `removed` one lower (it no longer exists, nor any term on
    /// it), in the DOFs' equations and the links' terms.
    fn remove_equation(&mut self, removed: usize) {
        let shift = |e: usize| if e > removed { e - 1 } else { e };
        self.equation.iter_mut().flatten().for_each(|e| *e = shift(*e));
        self.links.iter_mut().flat_map(|l| l.terms.iter_mut()).for_each(|t| t.0 = shift(t.0));
        self.n_equations -= 1;
    }

    /// Numbers the equations anew: the equation `order[k]` becomes equation k (ties and
    /// prescribed DOFs unchanged). `order` must be a permutation of the equations.
    ///
    /// # Panics
    /// If `order` is not a permutation of `0..n_equations`.
    pub fn renumber(&mut self, order: &[usize]) {
        assert_eq!(order.len(), self.n_equations, "renumber: one position per equation");
        let mut new_of_old = vec![usize::MAX; self.n_equations];
        for (k, &e) in order.iter().enumerate() {
            assert!(new_of_old[e] == usize::MAX, "renumber: equation {e} appears twice");
            new_of_old[e] = k;
        }
        self.equation.iter_mut().flatten().for_each(|e| *e = new_of_old[*e]);
        self.links.iter_mut().flat_map(|l| l.terms.iter_mut()).for_each(|t| t.0 = new_of_old[t.0]);
    }

    /// Holds the DOFs `dofs` (and every DOF tied to one of them) at zero and numbers the
    /// remaining equations anew, in their previous order.
    pub fn hold(&mut self, dofs: &[usize]) {
        let held: Vec<usize> = dofs.iter().filter_map(|d| self.equation[*d]).collect();
        let mut new_of_old = vec![None; self.n_equations];
        let mut next = 0;
        for (e, slot) in new_of_old.iter_mut().enumerate() {
            if !held.contains(&e) {
                *slot = Some(next);
                next += 1;
            }
        }
        self.equation.iter_mut().for_each(|e| *e = e.and_then(|k| new_of_old[k]));
        for l in &mut self.links {
            l.terms.retain(|t| new_of_old[t.0].is_some());
            l.terms.iter_mut().for_each(|t| t.0 = new_of_old[t.0].expect("kept"));
        }
        self.n_equations = next;
    }

    /// True when some DOF is prescribed to a non-zero value.
    pub fn prescribes_nonzero(&self) -> bool {
        self.prescribed.iter().any(|v| *v != 0.0)
    }

    /// Full DOF vector (length 3·functions) from the equation unknowns `q` and the load factor.
    pub fn expand(&self, q: &[f64], load_factor: f64) -> Vec<f64> {
        let scale = if self.scale_prescribed { load_factor } else { 1.0 };
        let mut u: Vec<f64> = self
            .equation
            .iter()
            .zip(&self.prescribed)
            .map(|(e, p)| match e {
                Some(k) => q[*k],
                None => scale * p,
            })
            .collect();
        for l in &self.links {
            u[l.dof] = l.terms.iter().map(|(e, f)| f * q[*e]).sum();
        }
        u
    }

    /// Equation numbers of a list of functions' DOFs (local order `3 a + i`).
    pub fn equations_of(&self, functions: &[usize]) -> Vec<Option<usize>> {
        functions.iter().flat_map(|f| (0..3).map(move |i| self.equation[3 * f + i])).collect()
    }

    /// The linked DOFs among the local DOFs of `functions` (local index `3 a + i`) with their
    /// terms: empty for an element no point support reaches.
    pub fn links_of(&self, functions: &[usize]) -> Vec<(usize, &Link)> {
        if self.links.is_empty() {
            return Vec::new();
        }
        let local = |d: usize| functions.iter().position(|f| *f == d / 3).map(|a| 3 * a + d % 3);
        self.links.iter().filter_map(|l| local(l.dof).map(|i| (i, l))).collect()
    }

    /// The equations of the local DOFs of `functions` (as [`DofMap::equations_of`]) followed by
    /// one slot per term of their links: the element's row of a tangent pattern.
    pub fn element_slots(&self, functions: &[usize]) -> Vec<Option<usize>> {
        let mut slots = self.equations_of(functions);
        slots.extend(self.links_of(functions).iter().flat_map(|(_, l)| l.terms.iter().map(|t| Some(t.0))));
        slots
    }

    /// The extension of the local arrays of `functions` to their [`DofMap::element_slots`]:
    /// `(local DOF, slot, factor)` per link term, slots numbered from `3·functions.len()` on.
    pub fn extension(&self, functions: &[usize]) -> Extension {
        let n = 3 * functions.len();
        let mut terms = Vec::new();
        for (i, l) in self.links_of(functions) {
            for &(_, f) in &l.terms {
                terms.push((i, n + terms.len(), f));
            }
        }
        Extension { n, terms }
    }

    /// Adds the local array `r` of `functions`' DOFs to `global` (per equation), a linked DOF's
    /// value to its terms' equations times their factors.
    pub fn add_local(&self, functions: &[usize], r: &[f64], global: &mut [f64]) {
        for (eq, v) in self.equations_of(functions).iter().zip(r) {
            if let Some(e) = eq {
                global[*e] += v;
            }
        }
        for (i, l) in self.links_of(functions) {
            l.terms.iter().for_each(|&(e, f)| global[e] += f * r[i]);
        }
    }
}

/// How an element's local arrays (its DOFs, `n`) extend to its slots in a pattern when point
/// supports link some of them: `x_local = T x_slots` with T the identity on the first n slots
/// plus `factor` at (local DOF, slot) for each term, so a residual extends as `Tᵀ r` and a
/// tangent as `Tᵀ K T` (the linked DOFs' own slots have no equation and drop out).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Extension {
    /// Local DOFs.
    pub n: usize,
    /// `(local DOF, slot, factor)`.
    pub terms: Vec<(usize, usize, f64)>,
}

impl Extension {
    /// Whether the element has no linked DOF (its arrays are used as they are).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// `Tᵀ r` (length n + terms).
    pub fn vector(&self, r: &[f64]) -> Vec<f64> {
        let mut out = r.to_vec();
        out.extend(self.terms.iter().map(|&(i, _, f)| f * r[i]));
        out
    }

    /// `Tᵀ K T` of the row-major n×n `k` (row-major, (n + terms)²).
    pub fn matrix(&self, k: &[f64]) -> Vec<f64> {
        let (n, m) = (self.n, self.n + self.terms.len());
        // Columns first: K T (n × m), then the rows: Tᵀ (K T).
        let mut kt = vec![0.0; n * m];
        for a in 0..n {
            kt[a * m..a * m + n].copy_from_slice(&k[a * n..(a + 1) * n]);
            for &(i, slot, f) in &self.terms {
                kt[a * m + slot] = f * k[a * n + i];
            }
        }
        let mut out = vec![0.0; m * m];
        out[..n * m].copy_from_slice(&kt);
        for &(i, slot, f) in &self.terms {
            for b in 0..m {
                out[slot * m + b] = f * kt[i * m + b];
            }
        }
        out
    }
}

/// A degenerate edge (the centre of a disc, the pole of a cap) is a single point: its whole
/// control-point row must move as one, so each displacement component of the row is tied.
fn tie_poles(mesh: &Mesh, ties: &mut Ties) {
    for edge in [Edge::U0, Edge::U1, Edge::V0, Edge::V1] {
        let (across, fixed) = edge.across();
        if mesh.patch.closed[across] {
            continue;
        }
        let along = 1 - across;
        let length: f64 = (0..=8)
            .map(|k| {
                let mut uv = [0.0; 2];
                uv[across] = fixed;
                uv[along] = k as f64 / 8.0;
                mesh.reference_frame(uv).a[along].norm()
            })
            .sum();
        let size = mesh.reference_frame([0.5, 0.5]).a[across].norm();
        if length <= 1e-12 * size {
            let row = mesh.edge_row(edge, 0);
            for c in 0..3 {
                for f in &row[1..] {
                    ties.tie(3 * row[0] + c, 3 * f + c);
                }
            }
        }
    }
}

/// The normal displacement `d_f · A₃ = 0` of each function f of an edge's second row, A₃ the
/// reference normal at the edge point of f's Greville abscissa along it: a clamp's rotation on
/// an edge whose normal turns (the rim of a cylinder), as DOF weights for [`DofMap::link`].
fn normal_holds(mesh: &Mesh, edge: Edge) -> Vec<Vec<(usize, f64)>> {
    let (across, fixed) = edge.across();
    let greville = mesh.bases[1 - across].greville();
    mesh.edge_row(edge, 1)
        .iter()
        .zip(&greville)
        .filter_map(|(f, g)| {
            let mut uv = [0.0; 2];
            uv[across] = fixed;
            uv[1 - across] = *g;
            let n = crate::shell::Forms::new(mesh.reference_frame(uv)).ok()?.normal;
            Some((0..3).map(|c| (3 * f + c, n[c])).collect())
        })
        .collect()
}

/// The Cartesian axis the reference normal follows all along an edge, if any (flat plates,
/// generators of a cylinder aligned with an axis...).
pub fn cartesian_normal(mesh: &Mesh, edge: Edge) -> Option<usize> {
    let (across, fixed) = edge.across();
    let mut axis = None;
    for k in 0..=16 {
        let mut uv = [0.0; 2];
        uv[across] = fixed;
        uv[1 - across] = k as f64 / 16.0;
        let n = crate::shell::Forms::new(mesh.reference_frame(uv)).ok()?.normal;
        let c = (0..3).find(|&c| (n[c].abs() - 1.0).abs() < 1e-12)?;
        if axis.is_some_and(|a| a != c) {
            return None;
        }
        axis = Some(c);
    }
    axis
}

/// Functions of row `row` of an edge, or the function of a corner point.
fn targets(mesh: &Mesh, at: &Place, row: usize) -> Vec<usize> {
    match at {
        Place::Edge(edge) => mesh.edge_row(*edge, row),
        Place::Corner(uv) => vec![mesh.corner_function(*uv)],
        Place::Point(_) => Vec::new(),
    }
}

fn fix(ties: &mut Ties, functions: &[usize], components: &[usize]) {
    for f in functions {
        for c in components {
            ties.fix(3 * f + c);
        }
    }
}

/// Equation numbers in DOF order for the free roots; tied DOFs share their root's equation.
fn number(mut ties: Ties, prescribed: Vec<f64>, scale_prescribed: bool) -> DofMap {
    let n = ties.parent.len();
    let mut root_eq = vec![None; n];
    let mut next = 0;
    let mut equation = vec![None; n];
    for d in 0..n {
        let r = ties.root(d);
        if ties.fixed[r] {
            continue;
        }
        let e = *root_eq[r].get_or_insert_with(|| {
            next += 1;
            next - 1
        });
        equation[d] = Some(e);
    }
    DofMap { equation, n_equations: next, prescribed, scale_prescribed, links: Vec::new() }
}

/// How a model numbers its equations. The factorization eliminates them in this order when
/// it is a fill-reducing one, and then needs neither its own ordering nor a permuted copy of
/// the tangent (Scordelis–Lo 128², p = 3: 59 MB).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EquationOrder {
    /// [`EquationOrder::NestedDissection`] from [`NESTED_DISSECTION_MIN`] equations on,
    /// [`EquationOrder::Natural`] below (where AMD's fill is as low or lower).
    #[default]
    Auto,
    /// Function by function along the control net, u fastest (the DOF map's own numbering);
    /// the factorization orders them by AMD.
    Natural,
    /// Function by function in [`nested_dissection`]'s order, on an open patch (natural on a
    /// closed one).
    NestedDissection,
}

/// Equations from which [`EquationOrder::Auto`] numbers them by nested dissection. Measured
/// against AMD (docs/benchmarks.md, "LDLᵀ options"): numeric factorization 0.87–0.96× at
/// 1.3·10⁴ unknowns, 0.74–0.92× at 5·10⁴, 0.86–0.91× at 2·10⁵; mixed (0.83–1.08×) at 10³.
pub const NESTED_DISSECTION_MIN: usize = 10_000;

impl EquationOrder {
    /// The elimination order (`order[k]` = the equation of `dofs` eliminated k-th) this choice
    /// gives on `mesh`, or `None` to keep the DOF map's numbering.
    pub fn order(self, mesh: &Mesh, dofs: &DofMap) -> Option<Vec<usize>> {
        match self {
            EquationOrder::Natural => None,
            EquationOrder::Auto if dofs.n_equations < NESTED_DISSECTION_MIN => None,
            EquationOrder::Auto | EquationOrder::NestedDissection => nested_dissection(mesh, dofs),
        }
    }
}

/// Boxes of the control net with at most this many functions are ordered as they are.
const DISSECTION_LEAF: usize = 64;

/// Nested-dissection elimination order (`order[k]` = equation eliminated k-th) of the
/// equations of an open patch on its tensor-product control net, function by function (the
/// three DOFs of a function stay together); `None` on a closed (periodic) direction, where
/// one cut does not separate the net.
///
/// Two functions of degree p couple when their indices differ by at most p in both directions,
/// so p consecutive columns (or rows) of control points separate the net: the box is cut along
/// its longer side, both halves are ordered first (recursively) and the separator last.
pub fn nested_dissection(mesh: &Mesh, dofs: &DofMap) -> Option<Vec<usize>> {
    let b = &mesh.bases;
    if b[0].is_periodic() || b[1].is_periodic() {
        return None;
    }
    let p = b[0].degree().max(b[1].degree());
    let [nu, nv] = mesh.shape();
    let mut functions = Vec::with_capacity(nu * nv);
    dissect(p, [0, nu], [0, nv], &mut |i, j| functions.push(mesh.function(i, j)));
    let mut seen = vec![false; dofs.n_equations];
    let mut order = Vec::with_capacity(dofs.n_equations);
    for f in functions {
        for q in dofs.equation[3 * f..3 * f + 3].iter().flatten() {
            if !std::mem::replace(&mut seen[*q], true) {
                order.push(*q);
            }
        }
    }
    (order.len() == dofs.n_equations).then_some(order)
}

/// Visits the functions of the box `[i0, i1) × [j0, j1)` in nested-dissection order.
fn dissect(p: usize, i: [usize; 2], j: [usize; 2], visit: &mut dyn FnMut(usize, usize)) {
    let (wi, wj) = (i[1] - i[0], j[1] - j[0]);
    // A cut needs at least one function on each side of its p separator columns.
    let can_cut = |w: usize| w >= p + 2;
    let rows = |i: [usize; 2], j: [usize; 2], visit: &mut dyn FnMut(usize, usize)| {
        for jj in j[0]..j[1] {
            for ii in i[0]..i[1] {
                visit(ii, jj);
            }
        }
    };
    if wi * wj <= DISSECTION_LEAF || !(can_cut(wi) || can_cut(wj)) {
        rows(i, j, visit);
    } else if (wi >= wj && can_cut(wi)) || !can_cut(wj) {
        let m = i[0] + (wi - p) / 2;
        dissect(p, [i[0], m], j, visit);
        dissect(p, [m + p, i[1]], j, visit);
        rows([m, m + p], j, visit);
    } else {
        let m = j[0] + (wj - p) / 2;
        dissect(p, i, [j[0], m], visit);
        dissect(p, i, [m + p, j[1]], visit);
        rows(i, [m, m + p], visit);
    }
}
