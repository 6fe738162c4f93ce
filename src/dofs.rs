//! Degrees of freedom: the Cartesian displacement components of the field functions, with
//! supports eliminated (fixed, or tied to another DOF) and numbered into equations.
//!
//! Edge supports act on control-point rows: row 0 carries the edge's displacement (the open
//! basis interpolates there) and rows 0–1 its slope across the edge, so fixing row 1 too holds
//! the rotation (clamped) and tying row 1 to row 0 gives zero slope (symmetry). A clamped edge
//! whose reference normal is a Cartesian axis all along it holds only that component of row 1
//! (rotation held, in-plane stretch free); on other edges all of row 1 is held, which also
//! holds the in-plane stretch across the edge within the first element.

use crate::mesh::{Edge, Mesh};

/// Where a support acts: an edge, or a corner point (parameters, validated to be a corner).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Place {
    /// A patch edge.
    Edge(Edge),
    /// A corner of the patch at parameters (u, v), each 0 or 1.
    Corner([f64; 2]),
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

/// Functions of control-point row `row` (0 = on the edge) of an edge.
pub fn edge_row(mesh: &Mesh, edge: Edge, row: usize) -> Vec<usize> {
    let [nu, nv] = mesh.shape();
    match edge {
        Edge::U0 => (0..nv).map(|j| mesh.function(row, j)).collect(),
        Edge::U1 => (0..nv).map(|j| mesh.function(nu - 1 - row, j)).collect(),
        Edge::V0 => (0..nu).map(|i| mesh.function(i, row)).collect(),
        Edge::V1 => (0..nu).map(|i| mesh.function(i, nv - 1 - row)).collect(),
    }
}

/// The function that interpolates a corner point `uv` (validated to be a corner).
fn corner_function(mesh: &Mesh, uv: [f64; 2]) -> usize {
    let [nu, nv] = mesh.shape();
    let i = if uv[0] == 0.0 { 0 } else { nu - 1 };
    let j = if uv[1] == 0.0 { 0 } else { nv - 1 };
    mesh.function(i, j)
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
        for (k, s) in supports.iter().enumerate() {
            let rows = |at: &Place, row| targets(mesh, at, row);
            match s {
                Support::Clamped(at) => {
                    fix(&mut ties, &rows(at, 0), &ALL);
                    // Holding the normal displacement of row 1 holds the rotation and leaves
                    // the in-plane stretch free; that needs a Cartesian normal along the edge.
                    let normal = match at {
                        Place::Edge(e) => cartesian_normal(mesh, *e),
                        Place::Corner(_) => None,
                    };
                    fix(&mut ties, &rows(at, 1), normal.as_ref().map_or(&ALL[..], std::slice::from_ref));
                }
                Support::Pinned(at) => fix(&mut ties, &rows(at, 0), &ALL),
                Support::Fixed(at, components) => fix(&mut ties, &rows(at, 0), components),
                Support::Symmetry(at, normal) => {
                    fix(&mut ties, &rows(at, 0), &[*normal]);
                    let (r0, r1) = (rows(at, 0), rows(at, 1));
                    for c in ALL.iter().filter(|c| *c != normal) {
                        for (a, b) in r0.iter().zip(&r1) {
                            ties.tie(3 * a + c, 3 * b + c);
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
        Ok(number(ties, prescribed, stepped_support.is_none()))
    }

    /// True when some DOF is prescribed to a non-zero value.
    pub fn prescribes_nonzero(&self) -> bool {
        self.prescribed.iter().any(|v| *v != 0.0)
    }

    /// Full DOF vector (length 3·functions) from the equation unknowns `q` and the load factor.
    pub fn expand(&self, q: &[f64], load_factor: f64) -> Vec<f64> {
        let scale = if self.scale_prescribed { load_factor } else { 1.0 };
        self.equation
            .iter()
            .zip(&self.prescribed)
            .map(|(e, p)| match e {
                Some(k) => q[*k],
                None => scale * p,
            })
            .collect()
    }

    /// Equation numbers of a list of functions' DOFs (local order `3 a + i`).
    pub fn equations_of(&self, functions: &[usize]) -> Vec<Option<usize>> {
        functions.iter().flat_map(|f| (0..3).map(move |i| self.equation[3 * f + i])).collect()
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
            let row = edge_row(mesh, edge, 0);
            for c in 0..3 {
                for f in &row[1..] {
                    ties.tie(3 * row[0] + c, 3 * f + c);
                }
            }
        }
    }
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
        Place::Edge(edge) => edge_row(mesh, *edge, row),
        Place::Corner(uv) => vec![corner_function(mesh, *uv)],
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
    DofMap { equation, n_equations: next, prescribed, scale_prescribed }
}
