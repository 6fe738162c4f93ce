//! Sparse symmetric indefinite factorization `P A Pᵀ = L D Lᵀ` (faer, supernodal Bunch–Kaufman).
//!
//! # Pivoting
//! faer's `factorize_numeric_intranode_lblt` applies Bunch–Kaufman (partial pivoting with a diagonal
//! search) *within each supernode*: pivots are 1×1 or 2×2 blocks, but a pivot cannot move across
//! supernodes. For element-assembled matrices all dofs of a node share one column structure and
//! therefore one supernode, so within-node pivoting (e.g. a zero diagonal coupled to a sibling dof)
//! is always available. The supernodal path is forced because faer's simplicial path silently
//! ignores pivoting.
//!
//! # Zero pivots and inertia
//! A pivot — a 1×1 entry of D or an eigenvalue of a 2×2 block of D — is *small* when
//! `|pivot| ≤ τ · max_ij |a_ij|` (τ = [`LdltOptions::pivot_tolerance`], default
//! [`default_pivot_tolerance`]`(n)` = 10·n·ε) or when it is not finite. If any pivot is small,
//! [`LdltSolver::factorize`] returns [`LinalgError::Singular`] (the factor would produce inf/NaN or
//! garbage in a solve), carrying the inertia with the small pivots counted as `zero`. On success
//! `Inertia::zero == 0` and, by Sylvester's law of inertia, `negative` is the number of negative
//! eigenvalues of A.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::lblt::factor::LbltParams;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalIntranodeLbltRef, CholeskySymbolicParams, IntranodeLbltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::{Conj, MatMut, Par, Side, Spec};

use super::{LinalgError, SymmetricMatrix, SymmetricPattern};

/// Default relative pivot tolerance τ(n) = 10·n·ε (ε = f64::EPSILON).
///
/// Why it grows with n: for an exactly singular matrix the computed "zero" pivot is the last pivot
/// of a matrix perturbed by round-off ε‖A‖, i.e. about ε‖A‖ / v², with v the null vector's component
/// at the last eliminated equation, and v² can be as small as 1/n. Measured (free-free Laplacians,
/// AMD): 2-D n = 400 … 90 000 gave 1.5e-14 … 6e-12 ·max|a_ij| (≈ 0.3·n·ε at most), 1-D n = 4000 gave
/// 3e-14. Conversely a regular matrix has |pivot| ≥ |λ_min| for its last pivot and pivots below
/// n·ε·‖A‖ cannot be resolved in double precision anyway, so little is lost by calling them zero.
pub fn default_pivot_tolerance(n: usize) -> f64 {
    10.0 * n.max(1) as f64 * f64::EPSILON
}

/// Sylvester inertia of a factorized symmetric matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Inertia {
    /// Number of negative eigenvalues.
    pub negative: usize,
    /// Number of (numerically) zero eigenvalues: pivots below the tolerance.
    pub zero: usize,
    /// Number of positive eigenvalues.
    pub positive: usize,
}

/// Options of [`LdltSolver::with_options`]; the default is AMD with the default tolerance and
/// [`Parallelism::Auto`].
#[derive(Clone, Debug, Default)]
pub struct LdltOptions {
    /// Relative pivot tolerance τ (see the module docs); `None` = [`default_pivot_tolerance`]`(n)`.
    pub pivot_tolerance: Option<f64>,
    /// Fill-reducing ordering of the elimination.
    pub ordering: FillOrdering,
    /// Threads of the numeric factorization.
    pub parallel: Parallelism,
}

/// The order in which a factorization eliminates the equations.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum FillOrdering {
    /// faer's approximate minimum degree, computed in the symbolic analysis.
    #[default]
    Amd,
    /// The equations' own order (they are numbered in a fill-reducing order already): faer
    /// then works on the matrix itself, without a permuted copy of it.
    Identity,
    /// `perm[k]` is the equation eliminated k-th (e.g. a nested dissection).
    Custom(Vec<usize>),
}

/// Threads of the numeric factorization (faer's `Par`). faer's supernodal Bunch–Kaufman visits
/// the supernodes one after another; threads only split the dense updates and dense pivoted
/// factorizations inside a supernode, which pays for large supernodes only. A threaded
/// factorization differs from the one-thread one in the last bits (measured: up to 1e-12
/// relative in the solution), so results depend on the choice.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Parallelism {
    /// One thread.
    Seq,
    /// faer splits the work `n` ways on rayon's pool (0: rayon's current pool size).
    Rayon(usize),
    /// One thread below [`PARALLEL_FACTOR_NNZ`] factor entries, [`AUTO_THREADS`]-way above
    /// (a fixed split, not the pool size), chosen after the symbolic analysis.
    #[default]
    Auto,
}

/// Factor entries from which [`Parallelism::Auto`] factorizes with threads; `None`: never.
/// On the 2-core machine measured (`stimshell bench`, docs/benchmarks.md, "LDLᵀ options")
/// two threads were slower than one at every size from 10³ to 2·10⁵ unknowns, so `Auto` is
/// one thread there.
pub const PARALLEL_FACTOR_NNZ: Option<usize> = None;

/// The split of [`Parallelism::Auto`] above the threshold.
pub const AUTO_THREADS: usize = 2;

impl Parallelism {
    /// faer's `Par` for a factor of `factor_nnz` entries.
    fn resolve(self, factor_nnz: usize) -> Par {
        match (self, PARALLEL_FACTOR_NNZ) {
            (Parallelism::Seq, _) => Par::Seq,
            (Parallelism::Rayon(n), _) => Par::rayon(n),
            (Parallelism::Auto, Some(t)) if factor_nnz >= t => Par::rayon(AUTO_THREADS),
            (Parallelism::Auto, _) => Par::Seq,
        }
    }
}

/// Diagnostics of the last numeric factorization.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FactorStats {
    /// Number of 2×2 pivot blocks Bunch–Kaufman chose.
    pub two_by_two_blocks: usize,
    /// Smallest pivot magnitude (2×2 blocks contribute their eigenvalues).
    pub min_abs_pivot: f64,
    /// max |a_ij| of the factorized matrix (the tolerance's scale).
    pub max_abs_entry: f64,
}

/// Outcome of one numeric factorization.
#[derive(Clone, Copy, Debug)]
struct Numeric {
    inertia: Inertia,
    stats: FactorStats,
    /// Whether `solve_in_place` may be used (no small pivot).
    solvable: bool,
}

/// Sparse symmetric indefinite factorization `P A Pᵀ = L D Lᵀ` with Bunch–Kaufman 1×1/2×2 pivots
/// inside supernodes. Symbolic analysis once per pattern, numeric factorization repeated.
pub struct LdltSolver {
    pattern_id: u64,
    n: usize,
    pivot_tolerance: f64,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    /// Sub-diagonal of the 2×2 blocks of D (0 marks a 1×1 pivot), in pivoted order.
    subdiag: Vec<f64>,
    /// Pivoting permutation chosen by Bunch–Kaufman (within supernodes), forward and inverse.
    piv_fwd: Vec<usize>,
    piv_inv: Vec<usize>,
    /// Workspace of the numeric factorization, allocated once.
    work: MemBuffer,
    /// Threads of the numeric factorization.
    par: Par,
    numeric: Option<Numeric>,
}

impl LdltSolver {
    /// Symbolic analysis (AMD ordering, elimination tree, supernodes) of the pattern, once.
    pub fn new(pattern: &SymmetricPattern) -> Result<Self, LinalgError> {
        Self::with_options(pattern, LdltOptions::default())
    }

    /// Like [`LdltSolver::new`] with a custom pivot tolerance and/or ordering.
    pub fn with_options(pattern: &SymmetricPattern, opts: LdltOptions) -> Result<Self, LinalgError> {
        let n = pattern.n();
        let params = CholeskySymbolicParams {
            // Bunch–Kaufman only exists on the supernodal path (see module docs).
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let lower = pattern.symbolic().as_ref();
        let symbolic = match &opts.ordering {
            FillOrdering::Amd => factorize_symbolic_cholesky(lower, Side::Lower, SymmetricOrdering::Amd, params)?,
            FillOrdering::Identity => {
                // faer 0.24 reads an unpermuted structure as the upper triangle whatever the
                // side (it converts only permuted ones), so it gets the upper one here; the
                // numeric factorizations take the lower triangle as it is.
                let upper = lower.transpose().to_col_major()?;
                factorize_symbolic_cholesky(upper.as_ref(), Side::Upper, SymmetricOrdering::Identity, params)?
            }
            FillOrdering::Custom(fwd) => {
                let inv = inverse_permutation(fwd, n)?;
                let perm = PermRef::new_checked(fwd, &inv, n);
                factorize_symbolic_cholesky(lower, Side::Lower, SymmetricOrdering::Custom(perm), params)?
            }
        };
        let par = opts.parallel.resolve(symbolic_factor_nnz(&symbolic));
        let req = symbolic.factorize_numeric_intranode_lblt_scratch::<f64>(par, lblt_params());
        let work = MemBuffer::try_new(req).map_err(|_| LinalgError::OutOfMemory)?;
        Ok(Self {
            par,
            pattern_id: pattern.id(),
            n,
            pivot_tolerance: opts.pivot_tolerance.unwrap_or_else(|| default_pivot_tolerance(n)),
            l_values: vec![0.0; symbolic.len_val()],
            subdiag: vec![0.0; n],
            piv_fwd: vec![0; n],
            piv_inv: vec![0; n],
            symbolic,
            work,
            numeric: None,
        })
    }

    /// Numeric factorization of `m`, reusing the symbolic analysis. Works for indefinite matrices.
    ///
    /// Returns the inertia. A pivot below the relative tolerance gives [`LinalgError::Singular`]
    /// (not inf/NaN); after that `solve_in_place` panics until a successful factorization.
    pub fn factorize(&mut self, pattern: &SymmetricPattern, m: &SymmetricMatrix) -> Result<Inertia, LinalgError> {
        self.numeric = None;
        if pattern.id() != self.pattern_id || m.pattern_id() != self.pattern_id {
            let found = if pattern.id() != self.pattern_id { pattern.id() } else { m.pattern_id() };
            return Err(LinalgError::PatternMismatch { expected: self.pattern_id, found });
        }
        let scale = max_abs_entry(pattern, m)?;
        // Stale 2×2 markers would be misread: faer leaves `subdiag` untouched for a zero column.
        self.subdiag.fill(0.0);
        self.symbolic.factorize_numeric_intranode_lblt(
            &mut self.l_values,
            &mut self.subdiag,
            &mut self.piv_fwd,
            &mut self.piv_inv,
            pattern.as_faer_lower(m),
            Side::Lower,
            self.par,
            MemStack::new(&mut self.work),
            lblt_params(),
        );
        let scan = self.scan_pivots(scale * self.pivot_tolerance);
        let numeric = Numeric {
            inertia: scan.inertia,
            stats: FactorStats {
                two_by_two_blocks: scan.two_by_two,
                min_abs_pivot: scan.min_abs,
                max_abs_entry: scale,
            },
            solvable: scan.first_small.is_none(),
        };
        self.numeric = Some(numeric);
        match scan.first_small {
            None => Ok(scan.inertia),
            Some((step, pivot)) => Err(LinalgError::Singular {
                equation: self.original_equation(step),
                step,
                pivot,
                tolerance: scale * self.pivot_tolerance,
                relative_tolerance: self.pivot_tolerance,
                small_pivots: scan.inertia.zero,
                inertia: scan.finite.then_some(scan.inertia),
            }),
        }
    }

    /// Solves `A x = b` in place with the last factorization (x overwrites b).
    ///
    /// # Panics
    /// If there is no successful factorization or `rhs.len() != n`.
    pub fn solve_in_place(&self, rhs: &mut [f64]) {
        assert!(
            self.numeric.is_some_and(|n| n.solvable),
            "LdltSolver::solve_in_place without a successful (non-singular) factorization"
        );
        assert_eq!(rhs.len(), self.n, "solve_in_place: rhs length");
        let req = self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        let mut mem = MemBuffer::new(req);
        let rhs = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        self.lblt_ref().solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut mem));
    }

    /// Inertia of the last factorization (also after a `Singular` one, with small pivots as `zero`;
    /// `None` before any factorization or after a pattern mismatch / non-finite input).
    pub fn inertia(&self) -> Option<Inertia> {
        self.numeric.map(|n| n.inertia)
    }

    /// Diagnostics of the last factorization.
    pub fn stats(&self) -> Option<FactorStats> {
        self.numeric.map(|n| n.stats)
    }

    /// Non-zeros of L (strict lower triangle of the supernodal factor plus the unit diagonal), for
    /// benchmarks. Structural: explicit zeros from supernode amalgamation are included.
    pub fn factor_nnz(&self) -> usize {
        symbolic_factor_nnz(&self.symbolic)
    }

    /// Whether the numeric factorization uses threads (after [`Parallelism::Auto`]'s choice).
    pub fn is_parallel(&self) -> bool {
        self.par != Par::Seq
    }

    /// Number of supernodes of the symbolic factorization.
    pub fn n_supernodes(&self) -> usize {
        self.supernodal().n_supernodes()
    }

    /// Relative pivot tolerance τ in use.
    pub fn pivot_tolerance(&self) -> f64 {
        self.pivot_tolerance
    }

    /// Changes τ for subsequent factorizations.
    pub fn set_pivot_tolerance(&mut self, tol: f64) {
        self.pivot_tolerance = tol;
    }

    /// The supernodal symbolic structure (always supernodal: it is forced in `with_options`).
    fn supernodal(&self) -> &faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky<usize> {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => s,
            SymbolicCholeskyRaw::Simplicial(_) => unreachable!("supernodal path is forced"),
        }
    }

    fn piv_perm(&self) -> PermRef<'_, usize> {
        // The arrays come straight from faer's factorization, so they form a valid permutation.
        PermRef::new_checked(&self.piv_fwd, &self.piv_inv, self.n)
    }

    fn lblt_ref(&self) -> IntranodeLbltRef<'_, usize, f64> {
        IntranodeLbltRef::new(&self.symbolic, &self.l_values, &self.subdiag, self.piv_perm())
    }

    /// Original equation eliminated at position `step` (fill-reducing ∘ pivoting permutation).
    fn original_equation(&self, step: usize) -> usize {
        let k = self.piv_fwd[step];
        match self.symbolic.perm() {
            Some(p) => p.arrays().0[k],
            None => k,
        }
    }

    /// Walks the 1×1 and 2×2 blocks of D: inertia, smallest pivot, first small pivot.
    fn scan_pivots(&self, abs_tol: f64) -> PivotScan {
        let sn = SupernodalIntranodeLbltRef::new(self.supernodal(), &self.l_values, &self.subdiag, self.piv_perm());
        let mut scan = PivotScan::new();
        for s in 0..self.supernodal().n_supernodes() {
            let node = sn.supernode(s);
            let (start, d) = (node.start(), node.val());
            let mut j = 0;
            while j < d.ncols() {
                let k = start + j;
                if self.subdiag[k] != 0.0 && j + 1 < d.ncols() {
                    let (lo, hi) = eig_2x2(d[(j, j)], self.subdiag[k], d[(j + 1, j + 1)]);
                    scan.push(k, lo, abs_tol);
                    scan.push(k, hi, abs_tol);
                    scan.two_by_two += 1;
                    j += 2;
                } else {
                    scan.push(k, d[(j, j)], abs_tol);
                    j += 1;
                }
            }
        }
        scan
    }
}

/// Non-zeros of L of a (supernodal) symbolic factorization, see [`LdltSolver::factor_nnz`].
fn symbolic_factor_nnz(symbolic: &SymbolicCholesky<usize>) -> usize {
    let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else { unreachable!("supernodal path is forced") };
    let (begin, end) = (sn.supernode_begin(), sn.supernode_end());
    (0..sn.n_supernodes())
        .map(|s| {
            let w = end[s] - begin[s];
            w * (w + 1) / 2 + sn.supernode(s).pattern().len() * w
        })
        .sum()
}

/// Accumulator of [`LdltSolver::scan_pivots`].
struct PivotScan {
    inertia: Inertia,
    two_by_two: usize,
    min_abs: f64,
    first_small: Option<(usize, f64)>,
    finite: bool,
}

impl PivotScan {
    fn new() -> Self {
        Self { inertia: Inertia::default(), two_by_two: 0, min_abs: f64::INFINITY, first_small: None, finite: true }
    }

    /// Classifies one pivot (eigenvalue of a D block) at elimination step `k`.
    fn push(&mut self, k: usize, p: f64, abs_tol: f64) {
        self.finite &= p.is_finite();
        self.min_abs = self.min_abs.min(p.abs());
        if p.is_nan() || p.abs() <= abs_tol {
            self.inertia.zero += 1;
            if self.first_small.is_none() {
                self.first_small = Some((k, p));
            }
        } else if p < 0.0 {
            self.inertia.negative += 1;
        } else {
            self.inertia.positive += 1;
        }
    }
}

/// Eigenvalues of the symmetric block [[a, b], [b, c]], returned as (smaller magnitude, larger).
/// The small one is det / big, which avoids the cancellation of `mean − radius`.
fn eig_2x2(a: f64, b: f64, c: f64) -> (f64, f64) {
    let mean = 0.5 * (a + c);
    let rad = (0.5 * (a - c)).hypot(b);
    let big = if mean >= 0.0 { mean + rad } else { mean - rad };
    if big == 0.0 {
        return (0.0, 0.0);
    }
    ((a * c - b * b) / big, big)
}

/// max |a_ij| over stored entries; rejects NaN/∞ up front, because faer would propagate them.
fn max_abs_entry(pattern: &SymmetricPattern, m: &SymmetricMatrix) -> Result<f64, LinalgError> {
    let mut max = 0.0f64;
    let mut bad = None;
    pattern.for_each_entry(m, |i, j, v| {
        if !v.is_finite() && bad.is_none() {
            bad = Some((i, j, v));
        }
        max = max.max(v.abs());
    });
    match bad {
        Some((row, col, value)) => Err(LinalgError::NonFinite { row, col, value }),
        None => Ok(max),
    }
}

/// Inverse of a custom ordering, validating that it is a permutation of 0..n.
fn inverse_permutation(fwd: &[usize], n: usize) -> Result<Vec<usize>, LinalgError> {
    if fwd.len() != n {
        return Err(LinalgError::InvalidOrdering(format!("length {} ≠ n = {n}", fwd.len())));
    }
    let mut inv = vec![usize::MAX; n];
    for (k, &i) in fwd.iter().enumerate() {
        if i >= n || inv[i] != usize::MAX {
            return Err(LinalgError::InvalidOrdering(format!("entry {k} = {i} is out of range or repeated")));
        }
        inv[i] = k;
    }
    Ok(inv)
}

/// Bunch–Kaufman parameters: faer's defaults (partial pivoting with diagonal search, blocked).
fn lblt_params() -> Spec<LbltParams, f64> {
    Spec::default()
}
