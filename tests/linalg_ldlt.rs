//! LdltSolver: solves, inertia against dense eigenvalues / known spectra, 2×2 pivoting, singularity.
//!
//! Residual bound: Bunch–Kaufman LDLᵀ is backward stable with bounded growth, so
//! ‖Ax−b‖ ≲ c·n^p·ε·‖A‖‖x‖ ≤ c·ε·κ(A)·‖b‖. The test matrices have κ ≲ 1e5, which leaves the
//! 1e-10 threshold several orders of magnitude of margin while still catching any wrong factor,
//! permutation or 2×2-block handling (those give residuals O(1)).

use faer::{Mat, Side};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use stimshell::linalg::{
    FillOrdering, Inertia, LdltOptions, LdltSolver, LinalgError, SymmetricMatrix, SymmetricPattern,
};

/// Quadrilateral cells of an nx×ny node grid with `dpn` dofs per node; nodes on the edge x = 0 are
/// constrained (None) when `clamp`. Then one 1-dof "element" per equation, used to add diagonal shifts.
fn grid(nx: usize, ny: usize, dpn: usize, clamp: bool) -> (usize, Vec<Vec<Option<usize>>>) {
    let mut eq = vec![None; nx * ny];
    let mut n = 0;
    for (node, e) in eq.iter_mut().enumerate() {
        if !(clamp && node % nx == 0) {
            *e = Some(n);
            n += dpn;
        }
    }
    let mut els = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let nodes = [j * nx + i, j * nx + i + 1, (j + 1) * nx + i, (j + 1) * nx + i + 1];
            let eq = &eq;
            els.push(nodes.iter().flat_map(|&nd| (0..dpn).map(move |c| eq[nd].map(|b| b + c))).collect());
        }
    }
    els.extend((0..n).map(|i| vec![Some(i)]));
    (n, els)
}

/// Random SPD local matrix M Mᵀ + 0.1 I (row-major).
fn spd_local(rng: &mut StdRng, k: usize) -> Vec<f64> {
    let m: Vec<f64> = (0..k * k).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut out = vec![0.0; k * k];
    for a in 0..k {
        for b in 0..k {
            out[a * k + b] = (0..k).map(|c| m[a * k + c] * m[b * k + c]).sum::<f64>();
        }
        out[a * k + a] += 0.1;
    }
    out
}

/// Assembles SPD cell matrices and the diagonal shift −σ·I (through the 1-dof elements).
fn assemble_grid(p: &SymmetricPattern, els: &[Vec<Option<usize>>], rng: &mut StdRng, sigma: f64) -> SymmetricMatrix {
    let mut m = p.zeros();
    for (e, dofs) in els.iter().enumerate() {
        if dofs.len() == 1 {
            p.add_element(&mut m, e, &[-sigma]);
        } else {
            p.add_element(&mut m, e, &spd_local(rng, dofs.len()));
        }
    }
    m
}

fn relative_residual(p: &SymmetricPattern, m: &SymmetricMatrix, x: &[f64], b: &[f64]) -> f64 {
    let mut ax = vec![0.0; b.len()];
    p.mul_vec(m, x, &mut ax);
    norm(&ax.iter().zip(b).map(|(a, b)| a - b).collect::<Vec<_>>()) / norm(b)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn solve_and_residual(s: &LdltSolver, p: &SymmetricPattern, m: &SymmetricMatrix, rng: &mut StdRng) -> f64 {
    let b: Vec<f64> = (0..p.n()).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut x = b.clone();
    s.solve_in_place(&mut x);
    relative_residual(p, m, &x, &b)
}

/// Dense eigenvalues (faer, ascending).
fn dense_eigenvalues(p: &SymmetricPattern, m: &SymmetricMatrix) -> Vec<f64> {
    let d = p.to_dense(m);
    let a = Mat::from_fn(p.n(), p.n(), |i, j| d[i][j]);
    a.self_adjoint_eigenvalues(Side::Lower).unwrap()
}

/// Inertia from eigenvalues; panics if one is too close to zero for the reference to be trusted.
fn inertia_of(eigs: &[f64]) -> Inertia {
    let scale = eigs.iter().fold(0.0f64, |a, &e| a.max(e.abs()));
    assert!(eigs.iter().all(|e| e.abs() > 1e-9 * scale), "reference eigenvalue too close to 0");
    let negative = eigs.iter().filter(|&&e| e < 0.0).count();
    Inertia { negative, zero: 0, positive: eigs.len() - negative }
}

#[test]
fn spd_and_indefinite_grids_solve_to_1e_10_with_refactorization() {
    let mut rng = StdRng::seed_from_u64(10);
    // n = 10, 90, 1134, 19_890 (the last ~20k).
    for &(nx, ny, dpn) in &[(6, 2, 1), (10, 10, 1), (22, 18, 3), (86, 78, 3)] {
        let (n, els) = grid(nx, ny, dpn, true);
        let p = SymmetricPattern::new(n, &els).unwrap();
        let mut solver = LdltSolver::new(&p).unwrap();
        let mean_diag = {
            let m = assemble_grid(&p, &els, &mut rng, 0.0);
            p.diagonal(&m).iter().sum::<f64>() / n as f64
        };
        // SPD (σ = 0) then indefinite shifts, all with the same symbolic analysis.
        for (round, frac) in [0.0, 0.3, 0.1, 0.7].into_iter().enumerate() {
            let m = assemble_grid(&p, &els, &mut rng, frac * mean_diag);
            let inertia = solver.factorize(&p, &m).unwrap();
            assert_eq!(inertia.zero, 0);
            assert_eq!(inertia.negative + inertia.positive, n);
            if frac == 0.0 {
                assert_eq!(inertia.negative, 0, "SPD matrix must have no negative pivot");
            } else if n > 100 && frac >= 0.3 {
                assert!(inertia.negative > 0, "shift {frac} should make n = {n} indefinite");
            }
            let res = solve_and_residual(&solver, &p, &m, &mut rng);
            assert!(res < 1e-10, "n = {n}, round {round}: residual {res:e}");
        }
        assert!(solver.factor_nnz() >= p.nnz());
    }
}

#[test]
fn inertia_matches_dense_eigenvalues_of_random_indefinite_matrices() {
    let mut rng = StdRng::seed_from_u64(11);
    let mut checked = 0;
    for &(nx, ny, dpn) in &[(4, 3, 1), (8, 6, 2), (11, 11, 3), (14, 13, 3)] {
        let (n, els) = grid(nx, ny, dpn, false);
        let p = SymmetricPattern::new(n, &els).unwrap();
        let mut solver = LdltSolver::new(&p).unwrap();
        for _ in 0..4 {
            // Random symmetric (not definite) cell matrices and a random diagonal.
            let mut m = p.zeros();
            for (e, dofs) in els.iter().enumerate() {
                let k = dofs.len();
                let mut l = vec![0.0; k * k];
                for a in 0..k {
                    for b in a..k {
                        let v = rng.random_range(-1.0..1.0);
                        l[a * k + b] = v;
                        l[b * k + a] = v;
                    }
                }
                p.add_element(&mut m, e, &l);
            }
            let eigs = dense_eigenvalues(&p, &m);
            let expect = inertia_of(&eigs);
            assert_eq!(solver.factorize(&p, &m).unwrap(), expect, "n = {n}");
            assert!(solve_and_residual(&solver, &p, &m, &mut rng) < 1e-10);
            checked += 1;
        }
        assert!(n <= 550);
    }
    assert_eq!(checked, 16);
}

/// Tridiagonal 1-D Laplacian (2, −1) of size n from 2-node elements with both ends eliminated, plus
/// −σ on the diagonal.
fn laplacian_1d(n: usize, sigma: f64) -> (SymmetricPattern, SymmetricMatrix) {
    let node = |k: usize| (1..=n).contains(&k).then(|| k - 1);
    let mut els: Vec<Vec<Option<usize>>> = (0..=n).map(|k| vec![node(k), node(k + 1)]).collect();
    els.extend((0..n).map(|i| vec![Some(i)]));
    let p = SymmetricPattern::new(n, &els).unwrap();
    let mut m = p.zeros();
    for e in 0..=n {
        p.add_element(&mut m, e, &[1.0, -1.0, -1.0, 1.0]);
    }
    for i in 0..n {
        p.add_element(&mut m, n + 1 + i, &[-sigma]);
    }
    (p, m)
}

fn laplacian_eigenvalue(n: usize, k: usize) -> f64 {
    2.0 - 2.0 * (k as f64 * std::f64::consts::PI / (n + 1) as f64).cos()
}

#[test]
fn shifted_1d_laplacian_inertia_counts_eigenvalues_below_shift() {
    let n = 400;
    // Cross-check the analytic spectrum against the dense eigen-decomposition once.
    let (p, m) = laplacian_1d(n, 0.0);
    let eigs = dense_eigenvalues(&p, &m);
    for k in 1..=n {
        assert!((eigs[k - 1] - laplacian_eigenvalue(n, k)).abs() < 1e-12);
    }
    let mut solver = LdltSolver::new(&p).unwrap();
    for k in [1usize, 2, 57, 200, 333, 399] {
        let (lk, lk1) = (laplacian_eigenvalue(n, k), laplacian_eigenvalue(n, k + 1));
        // Midway between λ_k and λ_{k+1}: exactly k eigenvalues below the shift.
        let (_, m) = shifted(&p, 0.5 * (lk + lk1));
        assert_eq!(solver.factorize(&p, &m).unwrap(), Inertia { negative: k, zero: 0, positive: n - k });
        assert!(solve_and_residual(&solver, &p, &m, &mut StdRng::seed_from_u64(k as u64)) < 1e-10);
    }
    // Within 1e-10 relative of an eigenvalue, on both sides. (The gap 1e-10·λ_k must exceed the
    // rounding of the diagonal 2 − σ, ~4e-16, for the shifted matrix itself to be exact enough:
    // λ_1 ≈ 6.1e-5 gives a 6e-15 gap.) Pivots stay ≫ the tolerance: the smallest pivot is roughly
    // |λ − σ| / v², v the eigenvector's entry at the last eliminated equation.
    for k in [1usize, 2, 150, 200, 311, 400] {
        let lk = laplacian_eigenvalue(n, k);
        let (_, below) = shifted(&p, lk * (1.0 - 1e-10));
        let (_, above) = shifted(&p, lk * (1.0 + 1e-10));
        assert_eq!(solver.factorize(&p, &below).unwrap().negative, k - 1, "just below λ_{k}");
        assert!(solve_and_residual(&solver, &p, &below, &mut StdRng::seed_from_u64(7)) < 1e-3);
        assert_eq!(solver.factorize(&p, &above).unwrap().negative, k, "just above λ_{k}");
    }
}

/// The same 1-D Laplacian pattern with shift σ (rebuilt values, same pattern `p`).
fn shifted(p: &SymmetricPattern, sigma: f64) -> ((), SymmetricMatrix) {
    let n = p.n();
    let mut m = p.zeros();
    for e in 0..=n {
        p.add_element(&mut m, e, &[1.0, -1.0, -1.0, 1.0]);
    }
    for i in 0..n {
        p.add_element(&mut m, n + 1 + i, &[-sigma]);
    }
    ((), m)
}

#[test]
fn custom_tolerance_and_ordering_are_used() {
    // A tolerance above every pivot turns a regular matrix into a reported Singular one, and a
    // custom (reversed) ordering gives the same inertia as AMD.
    let n = 50;
    let (p, m) = laplacian_1d(n, 0.5 * (laplacian_eigenvalue(n, 10) + laplacian_eigenvalue(n, 11)));
    let mut solver = LdltSolver::with_options(
        &p,
        LdltOptions { pivot_tolerance: Some(10.0), ordering: FillOrdering::Amd, ..Default::default() },
    )
    .unwrap();
    assert!(matches!(solver.factorize(&p, &m), Err(LinalgError::Singular { .. })));
    solver.set_pivot_tolerance(0.0);
    assert_eq!(solver.factorize(&p, &m).unwrap().negative, 10);
    let rev: Vec<usize> = (0..n).rev().collect();
    let mut solver = LdltSolver::with_options(
        &p,
        LdltOptions { pivot_tolerance: None, ordering: FillOrdering::Custom(rev), ..Default::default() },
    )
    .unwrap();
    assert_eq!(solver.factorize(&p, &m).unwrap().negative, 10);
    assert!(solve_and_residual(&solver, &p, &m, &mut StdRng::seed_from_u64(5)) < 1e-10);
    let bad = LdltSolver::with_options(
        &p,
        LdltOptions { pivot_tolerance: None, ordering: FillOrdering::Custom(vec![0; n]), ..Default::default() },
    );
    assert!(matches!(bad, Err(LinalgError::InvalidOrdering(_))));
}

/// Chain of nodes with 2 dofs each whose diagonal is identically zero: node blocks [[0, 1], [1, 0]]
/// and neighbour couplings [[0, C], [Cᵀ, 0]]. No 1×1 pivot is available at the start, so LDLᵀ
/// without pivoting breaks down; only 2×2 Bunch–Kaufman pivots can factorize it.
fn zero_diagonal_chain(nodes: usize, rng: &mut StdRng) -> (SymmetricPattern, SymmetricMatrix) {
    let dof = |k: usize| [Some(2 * k), Some(2 * k + 1)];
    let mut els: Vec<Vec<Option<usize>>> = (0..nodes).map(|k| dof(k).to_vec()).collect();
    els.extend((0..nodes - 1).map(|k| [dof(k), dof(k + 1)].concat()));
    let p = SymmetricPattern::new(2 * nodes, &els).unwrap();
    let mut m = p.zeros();
    for k in 0..nodes {
        p.add_element(&mut m, k, &[0.0, 1.0, 1.0, 0.0]);
    }
    for k in 0..nodes - 1 {
        let mut l = [0.0; 16];
        for a in 0..2 {
            for b in 2..4 {
                let v = 0.3 * rng.random_range(-1.0..1.0);
                l[a * 4 + b] = v;
                l[b * 4 + a] = v;
            }
        }
        p.add_element(&mut m, nodes + k, &l);
    }
    (p, m)
}

#[test]
fn zero_diagonal_needs_and_gets_2x2_pivots() {
    let mut rng = StdRng::seed_from_u64(12);
    for nodes in [1usize, 2, 5, 100, 240, 5000] {
        let (p, m) = zero_diagonal_chain(nodes, &mut rng);
        assert!(p.diagonal(&m).iter().all(|&d| d == 0.0));
        let mut solver = LdltSolver::new(&p).unwrap();
        let inertia = solver.factorize(&p, &m).unwrap();
        let stats = solver.stats().unwrap();
        assert!(stats.two_by_two_blocks > 0, "Bunch–Kaufman must have used 2×2 blocks");
        if 2 * nodes <= 500 {
            assert_eq!(inertia, inertia_of(&dense_eigenvalues(&p, &m)), "nodes = {nodes}");
        }
        assert!(solve_and_residual(&solver, &p, &m, &mut rng) < 1e-10, "nodes = {nodes}");
    }
}

#[test]
fn zero_diagonal_blocks_embedded_in_spd_grid() {
    // SPD grid matrix (2 dofs/node) in which every 7th node's 2×2 diagonal block is replaced by
    // [[0, 1], [1, 0]], through an extra 2-dof element per node.
    let mut rng = StdRng::seed_from_u64(13);
    let (n, mut els) = grid(12, 12, 2, false);
    let n_grid_els = els.len();
    els.extend((0..n / 2).map(|k| vec![Some(2 * k), Some(2 * k + 1)]));
    let p = SymmetricPattern::new(n, &els).unwrap();
    let mut m = p.zeros();
    for (e, dofs) in els[..n_grid_els].iter().enumerate() {
        if dofs.len() > 1 {
            p.add_element(&mut m, e, &spd_local(&mut rng, dofs.len()));
        }
    }
    let d = p.to_dense(&m);
    let picked: Vec<usize> = (0..n / 2).step_by(7).collect();
    for &k in &picked {
        let (i, j) = (2 * k, 2 * k + 1);
        let c = 1.0 - d[i][j];
        p.add_element(&mut m, n_grid_els + k, &[-d[i][i], c, c, -d[j][j]]);
    }
    let d = p.to_dense(&m);
    for &k in &picked {
        assert_eq!((d[2 * k][2 * k], d[2 * k + 1][2 * k + 1]), (0.0, 0.0));
        assert!((d[2 * k][2 * k + 1] - 1.0).abs() < 1e-15);
    }
    let mut solver = LdltSolver::new(&p).unwrap();
    let inertia = solver.factorize(&p, &m).unwrap();
    assert_eq!(inertia, inertia_of(&dense_eigenvalues(&p, &m)));
    assert!(inertia.negative > 0);
    assert!(solve_and_residual(&solver, &p, &m, &mut rng) < 1e-10);
}

#[test]
fn untouched_equation_is_reported_singular_with_its_index() {
    // Equation 3 belongs to no element: its row and column are exactly zero.
    let els = vec![vec![Some(0), Some(1)], vec![Some(1), Some(2)], vec![Some(4), Some(5)], vec![Some(2), Some(4)]];
    let p = SymmetricPattern::new(6, &els).unwrap();
    let mut m = p.zeros();
    for e in 0..els.len() {
        p.add_element(&mut m, e, &[2.0, -1.0, -1.0, 2.0]);
    }
    let mut solver = LdltSolver::new(&p).unwrap();
    match solver.factorize(&p, &m) {
        Err(LinalgError::Singular { equation, pivot, small_pivots, inertia, .. }) => {
            assert_eq!(equation, 3);
            assert_eq!(pivot, 0.0);
            assert_eq!(small_pivots, 1);
            assert_eq!(inertia, Some(Inertia { negative: 0, zero: 1, positive: 5 }));
        }
        other => panic!("expected Singular, got {other:?}"),
    }
}

#[test]
fn rank_deficient_matrices_are_singular_not_nan() {
    // Free-free 1-D Laplacian (constant null vector), and a 2-D free-free grid Laplacian of 20k dofs.
    let n = 300;
    let els: Vec<Vec<Option<usize>>> = (0..n - 1).map(|k| vec![Some(k), Some(k + 1)]).collect();
    let p = SymmetricPattern::new(n, &els).unwrap();
    let mut m = p.zeros();
    (0..n - 1).for_each(|e| p.add_element(&mut m, e, &[1.0, -1.0, -1.0, 1.0]));
    assert_singular(&p, &m, n);

    let (n2, els2) = grid(142, 141, 1, false);
    let p2 = SymmetricPattern::new(n2, &els2).unwrap();
    let mut m2 = p2.zeros();
    let lap = [2.0, -0.5, -0.5, -1.0, -0.5, 2.0, -1.0, -0.5, -0.5, -1.0, 2.0, -0.5, -1.0, -0.5, -0.5, 2.0];
    let lap: Vec<f64> = lap.iter().map(|v| v / 3.0).collect();
    for (e, d) in els2.iter().enumerate() {
        if d.len() == 4 {
            p2.add_element(&mut m2, e, &lap);
        }
    }
    assert_singular(&p2, &m2, n2);
}

fn assert_singular(p: &SymmetricPattern, m: &SymmetricMatrix, n: usize) {
    let mut solver = LdltSolver::new(p).unwrap();
    match solver.factorize(p, m) {
        Err(e @ LinalgError::Singular { .. }) => {
            let LinalgError::Singular { pivot, small_pivots, inertia, tolerance, .. } = e else { unreachable!() };
            assert!(pivot.is_finite() && pivot.abs() <= tolerance);
            assert_eq!(small_pivots, 1, "one-dimensional null space, n = {n}");
            assert_eq!(inertia, Some(Inertia { negative: 0, zero: 1, positive: n - 1 }));
            assert!(e.to_string().contains("singular"));
        }
        other => panic!("expected Singular, got {other:?}"),
    }
    assert_eq!(solver.inertia().unwrap().zero, 1);
}

#[test]
#[should_panic(expected = "without a successful")]
fn solve_after_singular_factorization_panics() {
    let p = SymmetricPattern::new(2, &[vec![Some(0), Some(1)]]).unwrap();
    let mut m = p.zeros();
    p.add_element(&mut m, 0, &[1.0, 1.0, 1.0, 1.0]);
    let mut solver = LdltSolver::new(&p).unwrap();
    assert!(solver.factorize(&p, &m).is_err());
    solver.solve_in_place(&mut [1.0, 2.0]);
}

#[test]
fn mismatched_pattern_and_non_finite_values_are_errors() {
    let els = vec![vec![Some(0), Some(1)]];
    let (p, q) = (SymmetricPattern::new(2, &els).unwrap(), SymmetricPattern::new(2, &els).unwrap());
    let mut solver = LdltSolver::new(&p).unwrap();
    assert!(matches!(solver.factorize(&q, &q.zeros()), Err(LinalgError::PatternMismatch { .. })));
    let mut m = p.zeros();
    p.add_element(&mut m, 0, &[f64::NAN, 0.0, 0.0, 1.0]);
    assert!(matches!(solver.factorize(&p, &m), Err(LinalgError::NonFinite { row: 0, col: 0, .. })));
}

#[test]
fn types_can_cross_threads() {
    // Per-thread assembly shares the pattern; solvers may be moved to worker threads.
    fn send_sync<T: Send + Sync>() {}
    fn send<T: Send>() {}
    send_sync::<SymmetricPattern>();
    send_sync::<SymmetricMatrix>();
    send::<LdltSolver>();
}
