//! Fixed sparsity pattern of a symmetric operator and its values.
//!
//! Storage: the *lower* triangle (row ≥ column, diagonal included) in compressed sparse columns with
//! sorted row indices; the diagonal is always stored and is the first entry of its column. The lower
//! triangle is what faer's supernodal factorization works on, so it avoids a transpose per
//! factorization.

use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};

use super::LinalgError;

/// Scatter-map entry of a local pair that has no global position (an eliminated dof).
const NO_POS: u32 = u32::MAX;

/// Source of unique pattern ids, so that mixing matrices of different patterns is caught.
static NEXT_PATTERN_ID: AtomicU64 = AtomicU64::new(1);

/// Fixed sparsity pattern of a symmetric n×n operator assembled from elements. Built once per model.
///
/// Holds the faer symbolic CSC of the lower triangle and, per element, where its local pairs are
/// stored, so that assembly is a plain indexed add: for an element of whole free functions (three
/// DOFs of consecutive equations each, the usual case) one position per function pair and column
/// component, the 3 rows of a block being consecutive in their column; otherwise the position of
/// every local pair `(a, b)` with `a ≤ b`.
#[derive(Debug)]
pub struct SymmetricPattern {
    id: u64,
    symbolic: SymbolicSparseColMat<usize>,
    /// Local size of each element.
    nloc: Vec<usize>,
    /// `map[map_ptr[e]..map_ptr[e+1]]`: element e's map. Per DOF (`blocks[e]` false): the
    /// positions of its local pairs a ≤ b, row-major. Per function (true): the nf first equations
    /// of its functions, then for each function pair a ≤ b (row-major) the three positions of the
    /// block's first row in its three columns (see [`block_map`]).
    map_ptr: Vec<usize>,
    map: Vec<u32>,
    blocks: Vec<bool>,
    /// Extra contributions of local pairs a < b whose two dofs are the same global equation
    /// (periodic wrap): such a pair lands on a diagonal entry and must be added twice.
    /// `dup[dup_ptr[e]..dup_ptr[e+1]]` = (index a·nloc+b into the local matrix, position).
    dup_ptr: Vec<usize>,
    dup: Vec<(u32, u32)>,
}

/// Values of a matrix with a [`SymmetricPattern`], in the pattern's storage order.
#[derive(Clone, Debug)]
pub struct SymmetricMatrix {
    pattern_id: u64,
    values: Vec<f64>,
}

impl SymmetricMatrix {
    /// Sets all stored values to zero (keeps the allocation).
    pub fn fill_zero(&mut self) {
        self.values.fill(0.0);
    }

    /// `self += other`; used to reduce per-thread partial assemblies.
    ///
    /// # Panics
    /// If `other` has a different pattern.
    pub fn add_assign(&mut self, other: &SymmetricMatrix) {
        assert_eq!(self.pattern_id, other.pattern_id, "add_assign: matrices of different patterns");
        for (a, b) in self.values.iter_mut().zip(&other.values) {
            *a += b;
        }
    }

    /// `self *= s`.
    pub fn scale(&mut self, s: f64) {
        self.values.iter_mut().for_each(|v| *v *= s);
    }

    /// Stored values (lower triangle, pattern order).
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Mutable stored values (lower triangle, pattern order), e.g. for custom modifications.
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// Id of the pattern this matrix belongs to.
    pub fn pattern_id(&self) -> u64 {
        self.pattern_id
    }
}

impl SymmetricPattern {
    /// Builds the pattern from element connectivities.
    ///
    /// `element_dofs[e][a]` = global equation number of element e's local dof a, or `None` for an
    /// eliminated (constrained) dof. Duplicated global indices within one element are allowed
    /// (periodic wrap) and their contributions sum. Every diagonal entry is stored, even for an
    /// equation no element touches (that matrix is then singular, which the solver reports).
    pub fn new(n: usize, element_dofs: &[Vec<Option<usize>>]) -> Result<Self, LinalgError> {
        check_dofs(n, element_dofs)?;
        let (col_ptr, row_idx) = lower_structure(n, element_dofs);
        let nnz = row_idx.len();
        if nnz >= NO_POS as usize {
            return Err(LinalgError::PatternTooLarge { nnz, max: NO_POS as usize - 1 });
        }
        let ScatterMaps { map_ptr, map, blocks, dup_ptr, dup } = scatter_maps(&col_ptr, &row_idx, element_dofs);
        // `new_checked` validates the CSC invariants: cheap, once per model, and no `unsafe` needed.
        let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        Ok(Self {
            id: NEXT_PATTERN_ID.fetch_add(1, Ordering::Relaxed),
            symbolic,
            nloc: element_dofs.iter().map(Vec::len).collect(),
            map_ptr,
            map,
            blocks,
            dup_ptr,
            dup,
        })
    }

    /// Number of equations.
    pub fn n(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Stored non-zeros (lower triangle incl. diagonal).
    pub fn nnz(&self) -> usize {
        self.symbolic.row_idx().len()
    }

    /// Number of elements the pattern was built from.
    pub fn n_elements(&self) -> usize {
        self.nloc.len()
    }

    /// Unique id (matrices and solvers remember it to detect mix-ups).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// faer symbolic CSC of the stored lower triangle.
    pub fn symbolic(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }

    /// faer view of `m` as a lower-triangular CSC matrix (to be read as self-adjoint, `Side::Lower`).
    pub fn as_faer_lower<'a>(&'a self, m: &'a SymmetricMatrix) -> SparseColMatRef<'a, usize, f64> {
        self.check(m);
        SparseColMatRef::new(self.symbolic.as_ref(), &m.values)
    }

    /// A zero matrix with this pattern.
    pub fn zeros(&self) -> SymmetricMatrix {
        SymmetricMatrix { pattern_id: self.id, values: vec![0.0; self.nnz()] }
    }

    /// Scatter-adds element e's dense local matrix into `m`.
    ///
    /// `local` is row-major nloc×nloc (nloc = `element_dofs[e].len()`) and assumed symmetric; only its
    /// upper triangle (`a ≤ b`) is read. O(nloc²), no search, no allocation.
    ///
    /// # Panics
    /// If `local.len() != nloc²` or `m` belongs to another pattern.
    pub fn add_element(&self, m: &mut SymmetricMatrix, e: usize, local: &[f64]) {
        self.check(m);
        let nloc = self.nloc[e];
        assert_eq!(local.len(), nloc * nloc, "add_element: element {e} expects {nloc}×{nloc} values");
        let vals = &mut m.values;
        let map = &self.map[self.map_ptr[e]..self.map_ptr[e + 1]];
        if self.blocks[e] {
            add_blocks(vals, map, local, nloc / 3);
            return;
        }
        let mut pos = map.iter();
        for a in 0..nloc {
            let row = &local[a * nloc + a..(a + 1) * nloc];
            for (&v, &p) in row.iter().zip(pos.by_ref()) {
                if p != NO_POS {
                    vals[p as usize] += v;
                }
            }
        }
        for &(k, p) in &self.dup[self.dup_ptr[e]..self.dup_ptr[e + 1]] {
            vals[p as usize] += local[k as usize];
        }
    }

    /// `y = A x` using the symmetric (lower-triangle) storage.
    pub fn mul_vec(&self, m: &SymmetricMatrix, x: &[f64], y: &mut [f64]) {
        self.check(m);
        let n = self.n();
        assert!(x.len() == n && y.len() == n, "mul_vec: vectors must have length {n}");
        let (cp, ri) = (self.symbolic.col_ptr(), self.symbolic.row_idx());
        y.fill(0.0);
        for j in 0..n {
            let xj = x[j];
            // First entry of each column is the diagonal.
            let mut acc = m.values[cp[j]] * xj;
            let range = cp[j] + 1..cp[j + 1];
            for (&i, &v) in ri[range.clone()].iter().zip(&m.values[range]) {
                // SAFETY: the row indices of the pattern are below n (faer's symbolic matrix
                // checks them when the pattern is built) and x, y have length n (asserted
                // above). Unchecked, the mass products of the eigen solves (most of a small
                // model's eigen solve) take 40 % fewer instructions (8×8 cubic roof).
                unsafe {
                    *y.get_unchecked_mut(i) += v * xj;
                    acc += v * *x.get_unchecked(i);
                }
            }
            y[j] += acc;
        }
    }

    /// Dense copy (tests/debugging); `dense[i][j]`.
    pub fn to_dense(&self, m: &SymmetricMatrix) -> Vec<Vec<f64>> {
        let n = self.n();
        let mut d = vec![vec![0.0; n]; n];
        self.for_each_entry(m, |i, j, v| {
            d[i][j] = v;
            d[j][i] = v;
        });
        d
    }

    /// Diagonal entries (e.g. for scaling tolerances).
    pub fn diagonal(&self, m: &SymmetricMatrix) -> Vec<f64> {
        self.check(m);
        let cp = self.symbolic.col_ptr();
        (0..self.n()).map(|j| m.values[cp[j]]).collect()
    }

    /// Calls `f(i, j, a_ij)` for every stored entry (i ≥ j).
    pub fn for_each_entry(&self, m: &SymmetricMatrix, mut f: impl FnMut(usize, usize, f64)) {
        self.check(m);
        let (cp, ri) = (self.symbolic.col_ptr(), self.symbolic.row_idx());
        for j in 0..self.n() {
            let range = cp[j]..cp[j + 1];
            for (&i, &v) in ri[range.clone()].iter().zip(&m.values[range]) {
                f(i, j, v);
            }
        }
    }

    /// Panics if `m` was not created from this pattern (a programming error, not a runtime condition).
    fn check(&self, m: &SymmetricMatrix) {
        assert_eq!(m.pattern_id, self.id, "SymmetricMatrix belongs to a different SymmetricPattern");
    }
}

/// Rejects equation numbers outside `0..n`.
fn check_dofs(n: usize, element_dofs: &[Vec<Option<usize>>]) -> Result<(), LinalgError> {
    for (element, dofs) in element_dofs.iter().enumerate() {
        for (local, d) in dofs.iter().enumerate() {
            if let Some(dof) = *d {
                if dof >= n {
                    return Err(LinalgError::DofOutOfRange { element, local, dof, n });
                }
            }
        }
    }
    Ok(())
}

/// Equation → elements touching it, as CSR (`ptr`, `idx`), each element listed once per equation.
fn dof_to_elements(n: usize, element_dofs: &[Vec<Option<usize>>]) -> (Vec<usize>, Vec<usize>) {
    let mut last = vec![usize::MAX; n];
    let mut count = vec![0usize; n + 1];
    for (e, dofs) in element_dofs.iter().enumerate() {
        for &i in dofs.iter().flatten() {
            if last[i] != e {
                last[i] = e;
                count[i + 1] += 1;
            }
        }
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let mut fill = count.clone();
    let mut idx = vec![0usize; count[n]];
    last.fill(usize::MAX);
    for (e, dofs) in element_dofs.iter().enumerate() {
        for &i in dofs.iter().flatten() {
            if last[i] != e {
                last[i] = e;
                idx[fill[i]] = e;
                fill[i] += 1;
            }
        }
    }
    (count, idx)
}

/// CSC structure of the lower triangle: column j holds j and every i > j sharing an element with j.
fn lower_structure(n: usize, element_dofs: &[Vec<Option<usize>>]) -> (Vec<usize>, Vec<usize>) {
    let (eptr, elems) = dof_to_elements(n, element_dofs);
    // mark[i] == j ⇔ row i already recorded in column j (avoids a per-column set).
    let mut mark = vec![usize::MAX; n];
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0);
    for j in 0..n {
        let start = row_idx.len();
        row_idx.push(j);
        mark[j] = j;
        for &e in &elems[eptr[j]..eptr[j + 1]] {
            for &i in element_dofs[e].iter().flatten() {
                if i > j && mark[i] != j {
                    mark[i] = j;
                    row_idx.push(i);
                }
            }
        }
        row_idx[start + 1..].sort_unstable();
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx)
}

/// Adds the upper triangle of an element of `nf` whole functions (row-major `local`, 3nf × 3nf)
/// through its per-function `map`.
fn add_blocks(vals: &mut [f64], map: &[u32], local: &[f64], nf: usize) {
    let nd = 3 * nf;
    let (first, pairs) = map.split_at(nf);
    let mut pairs = pairs.chunks_exact(3);
    for a in 0..nf {
        for b in a..nf {
            let base = pairs.next().expect("a position triple per function pair");
            let at = |i: usize, j: usize| local[(3 * a + i) * nd + 3 * b + j];
            if a == b {
                // Column first + i holds rows first + i, first + i + 1, … (its diagonal first).
                for i in 0..3 {
                    for j in i..3 {
                        vals[(base[i] as usize) + j - i] += at(i, j);
                    }
                }
            } else if first[a] > first[b] {
                // a's rows in b's columns.
                for (j, &p) in base.iter().enumerate() {
                    (0..3).for_each(|i| vals[p as usize + i] += at(i, j));
                }
            } else {
                // b's rows in a's columns.
                for (i, &p) in base.iter().enumerate() {
                    (0..3).for_each(|j| vals[p as usize + j] += at(i, j));
                }
            }
        }
    }
}

/// Per-element scatter maps (see the field docs of [`SymmetricPattern`]).
struct ScatterMaps {
    map_ptr: Vec<usize>,
    map: Vec<u32>,
    blocks: Vec<bool>,
    dup_ptr: Vec<usize>,
    dup: Vec<(u32, u32)>,
}

/// Local matrix entries from which [`scatter_maps`] runs on rayon's pool: a small pattern (a
/// meridian's family) is built faster on one thread than the pool starts (CLI run of the
/// 4-element film on the model of revolution: 7.4 → 5.9 ms CPU), and the 2-D patch's, from
/// 32 cubic elements (74 000 entries) up, stay parallel.
const PARALLEL_MAP_ENTRIES: usize = 20_000;

/// Builds the [`ScatterMaps`] of all elements (each element's in parallel above
/// [`PARALLEL_MAP_ENTRIES`], joined in order).
fn scatter_maps(col_ptr: &[usize], row_idx: &[usize], element_dofs: &[Vec<Option<usize>>]) -> ScatterMaps {
    let map_of = |dofs: &Vec<Option<usize>>| element_map(col_ptr, row_idx, dofs);
    let entries: usize = element_dofs.iter().map(|d| d.len() * d.len()).sum();
    let per_element: Vec<ElementMap> = if entries >= PARALLEL_MAP_ENTRIES {
        element_dofs.par_iter().map(map_of).collect()
    } else {
        element_dofs.iter().map(map_of).collect()
    };
    let total: usize = per_element.iter().map(|em| em.map.len()).sum();
    let mut map = Vec::with_capacity(total);
    let mut map_ptr = Vec::with_capacity(element_dofs.len() + 1);
    let mut blocks = Vec::with_capacity(element_dofs.len());
    let (mut dup, mut dup_ptr) = (Vec::new(), Vec::with_capacity(element_dofs.len() + 1));
    map_ptr.push(0);
    dup_ptr.push(0);
    for em in per_element {
        map.extend(em.map);
        blocks.push(em.blocks);
        dup.extend(em.dup);
        map_ptr.push(map.len());
        dup_ptr.push(dup.len());
    }
    ScatterMaps { map_ptr, map, blocks, dup_ptr, dup }
}

/// One element's map (see the field docs of [`SymmetricPattern`]), whether it is per function,
/// and its duplicate pairs (local index, position).
struct ElementMap {
    map: Vec<u32>,
    blocks: bool,
    dup: Vec<(u32, u32)>,
}

/// One element's [`ElementMap`]. Its equations sorted, the rows of each one's column that
/// the element touches are found by one forward walk down that column (a merge of two sorted
/// lists) instead of a binary search per entry.
fn element_map(col_ptr: &[usize], row_idx: &[usize], dofs: &[Option<usize>]) -> ElementMap {
    let nloc = dofs.len();
    let mut order: Vec<usize> = (0..nloc).filter(|&a| dofs[a].is_some()).collect();
    order.sort_by_key(|&a| dofs[a]);
    // pos[a * nloc + b]: storage position of the entry of local DOFs a and b.
    let mut pos = vec![NO_POS; nloc * nloc];
    for (k, &b) in order.iter().enumerate() {
        let j = dofs[b].expect("free DOFs only");
        let (mut at, end) = (col_ptr[j], col_ptr[j + 1]);
        for &a in &order[k..] {
            let i = dofs[a].expect("free DOFs only");
            while at < end && row_idx[at] < i {
                at += 1;
            }
            assert!(at < end && row_idx[at] == i, "entry ({i}, {j}) missing from the pattern it was built from");
            pos[a * nloc + b] = at as u32;
            pos[b * nloc + a] = at as u32;
        }
    }
    if let Some(map) = block_map(dofs, &pos) {
        return ElementMap { map, blocks: true, dup: Vec::new() };
    }
    let mut map = Vec::with_capacity(nloc * (nloc + 1) / 2);
    let mut dup = Vec::new();
    for a in 0..nloc {
        for b in a..nloc {
            let p = pos[a * nloc + b];
            map.push(p);
            if a != b && p != NO_POS && dofs[a] == dofs[b] {
                dup.push(((a * nloc + b) as u32, p));
            }
        }
    }
    ElementMap { map, blocks: false, dup }
}

/// The per-function map of an element whose DOFs are whole functions — three free DOFs of
/// consecutive equations each, no two sharing an equation — from its per-DOF positions `pos`
/// (nloc × nloc): each function's first equation, then for each pair a ≤ b the position of the
/// block's first row in each of its three columns. None when the element is not of that kind or
/// a block's rows are not consecutive in its columns (checked entry by entry).
fn block_map(dofs: &[Option<usize>], pos: &[u32]) -> Option<Vec<u32>> {
    let (nloc, nf) = (dofs.len(), dofs.len() / 3);
    if nloc % 3 != 0 {
        return None;
    }
    let first: Vec<usize> = (0..nf)
        .map(|a| dofs[3 * a].filter(|&e| (1..3).all(|i| dofs[3 * a + i] == Some(e + i))))
        .collect::<Option<_>>()?;
    let mut sorted = first.clone();
    sorted.sort_unstable();
    // Disjoint equation ranges: no two local DOFs share an equation (no duplicates to double).
    if sorted.windows(2).any(|w| w[1] < w[0] + 3) {
        return None;
    }
    let at = |r: usize, c: usize| pos[r * nloc + c] as usize;
    let mut map: Vec<u32> = first.iter().map(|&e| e as u32).collect();
    map.reserve(3 * nf * (nf + 1) / 2);
    for a in 0..nf {
        for b in a..nf {
            for k in 0..3 {
                // The block entry (i, j) at offset d from the stored base: down a column of the
                // diagonal block from its diagonal, or a's rows in b's column k (or b's in a's).
                let rows_of_a = first[a] > first[b];
                let entry = |d: usize| match (a == b, rows_of_a) {
                    (true, _) => (k, k + d),
                    (false, true) => (d, k),
                    (false, false) => (k, d),
                };
                let (i0, j0) = entry(0);
                let base = at(3 * a + i0, 3 * b + j0);
                let len = if a == b { 3 - k } else { 3 };
                let consecutive = (0..len).all(|d| {
                    let (i, j) = entry(d);
                    at(3 * a + i, 3 * b + j) == base + d
                });
                if !consecutive {
                    return None;
                }
                map.push(base as u32);
            }
        }
    }
    Some(map)
}
