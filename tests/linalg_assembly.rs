//! Assembly into a SymmetricPattern checked against a plain dense assembly.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use stimshell::linalg::{LinalgError, SymmetricMatrix, SymmetricPattern};

/// Random elements over n equations: 1..=7 local dofs, ~15 % eliminated (None), and with probability
/// 0.3 one dof repeated inside the element (periodic wrap).
fn random_elements(rng: &mut StdRng, n: usize, n_el: usize) -> Vec<Vec<Option<usize>>> {
    (0..n_el)
        .map(|_| {
            let nloc = rng.random_range(1..=7);
            let mut dofs: Vec<Option<usize>> =
                (0..nloc).map(|_| (rng.random::<f64>() > 0.15).then(|| rng.random_range(0..n))).collect();
            if nloc >= 2 && rng.random::<f64>() < 0.3 {
                let (a, b) = (rng.random_range(0..nloc), rng.random_range(0..nloc));
                dofs[a] = dofs[b].or(Some(rng.random_range(0..n)));
                dofs[b] = dofs[a];
            }
            dofs
        })
        .collect()
}

/// Symmetric row-major local matrix; integer values keep every floating-point sum exact.
fn random_local(rng: &mut StdRng, nloc: usize, integer: bool) -> Vec<f64> {
    let mut m = vec![0.0; nloc * nloc];
    for a in 0..nloc {
        for b in a..nloc {
            let v = if integer { rng.random_range(-9..=9) as f64 } else { rng.random_range(-1.0..1.0) };
            m[a * nloc + b] = v;
            m[b * nloc + a] = v;
        }
    }
    m
}

/// Reference: A = Σ_e Σ_{a,b} local[a][b] e_{g(a)} e_{g(b)}ᵀ over kept dofs, in a dense matrix.
fn dense_assembly(n: usize, els: &[Vec<Option<usize>>], locals: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut d = vec![vec![0.0; n]; n];
    for (dofs, loc) in els.iter().zip(locals) {
        let nloc = dofs.len();
        for a in 0..nloc {
            for b in 0..nloc {
                if let (Some(i), Some(j)) = (dofs[a], dofs[b]) {
                    d[i][j] += loc[a * nloc + b];
                }
            }
        }
    }
    d
}

fn assemble(p: &SymmetricPattern, locals: &[Vec<f64>]) -> SymmetricMatrix {
    let mut m = p.zeros();
    for (e, loc) in locals.iter().enumerate() {
        p.add_element(&mut m, e, loc);
    }
    m
}

#[test]
fn to_dense_equals_dense_assembly_exactly() {
    let mut rng = StdRng::seed_from_u64(1);
    for &(n, n_el) in &[(1, 3), (5, 4), (30, 40), (120, 300)] {
        let els = random_elements(&mut rng, n, n_el);
        let locals: Vec<_> = els.iter().map(|d| random_local(&mut rng, d.len(), true)).collect();
        let p = SymmetricPattern::new(n, &els).unwrap();
        let m = assemble(&p, &locals);
        assert_eq!(p.to_dense(&m), dense_assembly(n, &els, &locals), "n = {n}");
        assert_eq!(p.n(), n);
        // Pattern = structurally coupled pairs (i ≥ j) plus the whole diagonal.
        let mut coupled = vec![vec![false; n]; n];
        for dofs in &els {
            for i in dofs.iter().flatten() {
                for j in dofs.iter().flatten() {
                    coupled[*i.max(j)][*i.min(j)] = true;
                }
            }
        }
        let expect: usize = (0..n).map(|i| (0..i).filter(|&j| coupled[i][j]).count() + 1).sum();
        assert_eq!(p.nnz(), expect);
    }
}

#[test]
fn periodic_duplicate_dof_sums_all_four_entries() {
    // Element with dofs [0, 0]: A_00 = l00 + l01 + l10 + l11.
    let p = SymmetricPattern::new(1, &[vec![Some(0), Some(0)]]).unwrap();
    let mut m = p.zeros();
    p.add_element(&mut m, 0, &[1.0, 2.0, 2.0, 5.0]);
    assert_eq!(p.to_dense(&m), vec![vec![10.0]]);
}

#[test]
fn mul_vec_matches_dense_matvec() {
    let mut rng = StdRng::seed_from_u64(2);
    for &(n, n_el) in &[(7, 5), (200, 500)] {
        let els = random_elements(&mut rng, n, n_el);
        let locals: Vec<_> = els.iter().map(|d| random_local(&mut rng, d.len(), false)).collect();
        let p = SymmetricPattern::new(n, &els).unwrap();
        let m = assemble(&p, &locals);
        let d = dense_assembly(n, &els, &locals);
        let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut y = vec![f64::NAN; n];
        p.mul_vec(&m, &x, &mut y);
        for i in 0..n {
            let yi: f64 = (0..n).map(|j| d[i][j] * x[j]).sum();
            let scale: f64 = (0..n).map(|j| (d[i][j] * x[j]).abs()).sum::<f64>().max(1e-300);
            assert!((y[i] - yi).abs() <= 1e-14 * scale, "row {i}: {} vs {yi}", y[i]);
        }
        let diag = p.diagonal(&m);
        assert!((0..n).all(|i| (diag[i] - d[i][i]).abs() <= 1e-14 * (1.0 + d[i][i].abs())));
    }
}

#[test]
fn add_assign_scale_fill_zero() {
    let mut rng = StdRng::seed_from_u64(3);
    let n = 40;
    let els = random_elements(&mut rng, n, 60);
    let p = SymmetricPattern::new(n, &els).unwrap();
    let la: Vec<_> = els.iter().map(|d| random_local(&mut rng, d.len(), true)).collect();
    let lb: Vec<_> = els.iter().map(|d| random_local(&mut rng, d.len(), true)).collect();
    let (mut a, b) = (assemble(&p, &la), assemble(&p, &lb));
    a.add_assign(&b);
    a.scale(0.5);
    let (da, db) = (dense_assembly(n, &els, &la), dense_assembly(n, &els, &lb));
    let got = p.to_dense(&a);
    for i in 0..n {
        for j in 0..n {
            assert_eq!(got[i][j], 0.5 * (da[i][j] + db[i][j]));
        }
    }
    a.fill_zero();
    assert!(a.values().iter().all(|&v| v == 0.0));
}

#[test]
fn out_of_range_dof_is_an_error() {
    let err = SymmetricPattern::new(3, &[vec![Some(0), Some(3)]]).unwrap_err();
    assert!(matches!(err, LinalgError::DofOutOfRange { element: 0, local: 1, dof: 3, n: 3 }));
    assert!(err.to_string().contains("out of range"));
}

#[test]
#[should_panic(expected = "different SymmetricPattern")]
fn matrix_of_other_pattern_is_rejected() {
    let p = SymmetricPattern::new(2, &[vec![Some(0), Some(1)]]).unwrap();
    let q = SymmetricPattern::new(2, &[vec![Some(0), Some(1)]]).unwrap();
    let mut m = q.zeros();
    p.add_element(&mut m, 0, &[1.0; 4]);
}

/// Elements of whole functions (three consecutive equations each, in random local order, so
/// both orientations of an off-diagonal block occur) take the per-function scatter map; mixed
/// in, elements with an eliminated DOF or a DOF tied to another function's take the per-DOF
/// one. Both against the dense assembly, exactly (integer values).
#[test]
fn whole_function_elements_assemble_like_dense() {
    let mut rng = StdRng::seed_from_u64(7);
    for &(functions, n_el) in &[(1, 2), (6, 8), (40, 120)] {
        let n = 3 * functions;
        let els: Vec<Vec<Option<usize>>> = (0..n_el)
            .map(|_| {
                let nf = rng.random_range(1..=5.min(functions));
                let mut chosen: Vec<usize> = Vec::new();
                while chosen.len() < nf {
                    let f = rng.random_range(0..functions);
                    if !chosen.contains(&f) {
                        chosen.push(f);
                    }
                }
                let mut dofs: Vec<Option<usize>> =
                    chosen.iter().flat_map(|f| (0..3).map(move |i| Some(3 * f + i))).collect();
                match rng.random_range(0..10) {
                    0 => dofs[rng.random_range(0..3 * nf)] = None,
                    1 => dofs[rng.random_range(0..3 * nf)] = Some(rng.random_range(0..n)),
                    _ => {}
                }
                dofs
            })
            .collect();
        let locals: Vec<_> = els.iter().map(|d| random_local(&mut rng, d.len(), true)).collect();
        let p = SymmetricPattern::new(n, &els).unwrap();
        assert_eq!(p.to_dense(&assemble(&p, &locals)), dense_assembly(n, &els, &locals), "{functions} functions");
    }
}
