//! BsplineBasis against a plain recursive Cox–de Boor definition.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use stimshell::geometry::spline::{BsplineBasis, SplineError};

/// N_{i,p}(u) by the Cox–de Boor recursion, half-open intervals, 0/0 := 0.
fn cox(i: usize, p: usize, u: f64, t: &[f64]) -> f64 {
    if p == 0 {
        return if t[i] <= u && u < t[i + 1] { 1.0 } else { 0.0 };
    }
    let mut v = 0.0;
    if t[i + p] > t[i] {
        v += (u - t[i]) / (t[i + p] - t[i]) * cox(i, p - 1, u, t);
    }
    if t[i + p + 1] > t[i + 1] {
        v += (t[i + p + 1] - u) / (t[i + p + 1] - t[i + 1]) * cox(i + 1, p - 1, u, t);
    }
    v
}

/// k-th derivative by the recursive derivative formula
/// N'_{i,p} = p [N_{i,p-1}/(t_{i+p}-t_i) - N_{i+1,p-1}/(t_{i+p+1}-t_{i+1})].
fn cox_d(i: usize, p: usize, k: usize, u: f64, t: &[f64]) -> f64 {
    if k == 0 {
        return cox(i, p, u, t);
    }
    if k > p {
        return 0.0;
    }
    let mut v = 0.0;
    if t[i + p] > t[i] {
        v += cox_d(i, p - 1, k - 1, u, t) / (t[i + p] - t[i]);
    }
    if t[i + p + 1] > t[i + 1] {
        v -= cox_d(i + 1, p - 1, k - 1, u, t) / (t[i + p + 1] - t[i + 1]);
    }
    p as f64 * v
}

/// Random clamped knot vector on (a, b) with interior multiplicities 1..=max(p,1).
fn random_knots(rng: &mut StdRng, p: usize, a: f64, b: f64) -> Vec<f64> {
    let n_int = rng.random_range(0..6);
    let mut interior: Vec<f64> = (0..n_int).map(|_| rng.random_range(a..b)).collect();
    interior.sort_by(f64::total_cmp);
    let mut k = vec![a; p + 1];
    for u in interior {
        let m = rng.random_range(1..=p.max(1));
        k.extend(std::iter::repeat_n(u, m));
    }
    k.extend(std::iter::repeat_n(b, p + 1));
    k
}

/// Max error of eval vs the recursion over all functions (zero ones included), scaled per
/// derivative order by the largest reference magnitude on that order (derivatives grow like
/// (p/h)^k, so an absolute tolerance would be meaningless).
fn max_rel_error(basis: &BsplineBasis, t: &[f64], u: f64, nd: usize, wrap: usize) -> f64 {
    let p = basis.degree();
    let n_ext = t.len() - p - 1;
    let bv = basis.eval(u, nd);
    let mut worst = 0.0f64;
    for k in 0..=nd {
        let mut reference = vec![0.0; basis.n_functions()];
        for i in 0..n_ext {
            reference[i % wrap] += cox_d(i, p, k, u, t);
        }
        let mut got = vec![0.0; basis.n_functions()];
        for (j, &g) in bv.indices.iter().enumerate() {
            got[g] += bv.ders[k][j];
        }
        let scale = reference.iter().fold(1.0f64, |m, r| m.max(r.abs()));
        for (r, g) in reference.iter().zip(&got) {
            worst = worst.max((r - g).abs() / scale);
        }
    }
    worst
}

#[test]
fn open_basis_matches_cox_de_boor() {
    let mut rng = StdRng::seed_from_u64(7);
    let mut worst = 0.0f64;
    for trial in 0..60 {
        let p = trial % 6;
        let (a, b) = (rng.random_range(-2.0..1.0), rng.random_range(1.5..4.0));
        let t = random_knots(&mut rng, p, a, b);
        let basis = BsplineBasis::open(p, t.clone()).unwrap();
        assert_eq!(basis.n_functions(), t.len() - p - 1);
        for _ in 0..50 {
            let u = rng.random_range(a..b);
            worst = worst.max(max_rel_error(&basis, &t, u, 3, usize::MAX));
        }
    }
    println!("open basis vs Cox-de Boor, orders 0..=3: max scaled error {worst:.2e}");
    assert!(worst < 1e-12, "{worst}");
}

#[test]
fn partition_of_unity_and_derivative_sums() {
    let mut rng = StdRng::seed_from_u64(8);
    let bases = [
        BsplineBasis::open_uniform(3, 7, (0.0, 2.0)).unwrap(),
        BsplineBasis::open_from_breakpoints(2, &[0.0, 0.1, 0.5, 0.55, 1.0]).unwrap(),
        BsplineBasis::periodic_uniform(3, 6, (0.0, 1.0)).unwrap(),
        BsplineBasis::periodic_from_breakpoints(2, &[-1.0, -0.2, 0.3, 0.35, 2.0]).unwrap(),
    ];
    let mut worst = 0.0f64;
    for basis in &bases {
        let (a, b) = basis.domain();
        for _ in 0..200 {
            let bv = basis.eval(rng.random_range(a..=b), 2);
            worst = worst.max((bv.ders[0].iter().sum::<f64>() - 1.0).abs());
            for k in 1..=2 {
                let s: f64 = bv.ders[k].iter().sum();
                let scale: f64 = bv.ders[k].iter().map(|d| d.abs()).sum();
                worst = worst.max(s.abs() / scale.max(1.0));
            }
        }
    }
    println!("partition of unity: max error {worst:.2e}");
    assert!(worst < 1e-13);
}

/// Independent extended knot vector of a periodic basis and the recursion's periodic sum.
#[test]
fn periodic_basis_matches_cox_de_boor_sum() {
    let mut rng = StdRng::seed_from_u64(9);
    let mut worst = 0.0f64;
    for p in 1..=4 {
        let m = p + 1 + rng.random_range(0..4);
        let mut bps: Vec<f64> = (0..=m).map(|_| rng.random_range(0.0..3.0)).collect();
        bps.sort_by(f64::total_cmp);
        let basis = BsplineBasis::periodic_from_breakpoints(p, &bps).unwrap();
        assert_eq!(basis.n_functions(), m);
        assert_eq!(basis.n_elements(), m);
        let period = bps[m] - bps[0];
        let ext: Vec<f64> = (0..=m + 2 * p)
            .map(|k| {
                let k = k as isize - p as isize;
                bps[k.rem_euclid(m as isize) as usize] + period * k.div_euclid(m as isize) as f64
            })
            .collect();
        for _ in 0..100 {
            let u = rng.random_range(bps[0]..bps[m]);
            worst = worst.max(max_rel_error(&basis, &ext, u, 2, m));
        }
    }
    println!("periodic basis vs Cox-de Boor periodic sum: max scaled error {worst:.2e}");
    assert!(worst < 1e-12);
}

/// C^{p-1} across the seam: each wrapped function's derivatives 0..p-1 agree at a and b.
#[test]
fn periodic_seam_continuity() {
    let mut worst = 0.0f64;
    for p in 1..=5 {
        let bps: Vec<f64> = [0.0, 0.3, 0.45, 1.0, 1.2, 1.9, 2.2, 3.0].to_vec();
        let basis = BsplineBasis::periodic_from_breakpoints(p, &bps).unwrap();
        let nf = basis.n_functions();
        let last = basis.n_elements() - 1;
        let at_a = basis.eval_in_element(0, 0.0, p);
        let at_b = basis.eval_in_element(last, 3.0, p);
        for k in 0..=p {
            let mut va = vec![0.0; nf];
            let mut vb = vec![0.0; nf];
            for (j, &g) in at_a.indices.iter().enumerate() {
                va[g] += at_a.ders[k][j];
            }
            for (j, &g) in at_b.indices.iter().enumerate() {
                vb[g] += at_b.ders[k][j];
            }
            let scale = va.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            let jump = va.iter().zip(&vb).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale;
            if k < p {
                worst = worst.max(jump);
            } else {
                assert!(jump > 1e-3, "degree {p}: the p-th derivative should jump at a non-uniform seam");
            }
        }
    }
    println!("periodic seam: max scaled jump of derivatives 0..p-1: {worst:.2e}");
    assert!(worst < 1e-12);
}

#[test]
fn elements_and_breakpoints() {
    let basis = BsplineBasis::open(2, vec![0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 2.0, 2.0, 2.0]).unwrap();
    assert_eq!(basis.breakpoints(), vec![0.0, 0.5, 1.0, 2.0]);
    assert_eq!(basis.n_elements(), 3);
    assert_eq!(basis.n_functions(), 6);
    assert_eq!(basis.domain(), (0.0, 2.0));
    assert_eq!(basis.element_of(0.0), 0);
    assert_eq!(basis.element_of(0.5), 1);
    assert_eq!(basis.element_of(2.0), 2);
    assert_eq!(basis.eval(0.7, 0).indices, vec![2, 3, 4]);
    // One-sided at the double knot 0.5: from the left, N_2 (index 2) is 1 at 0.5.
    let left = basis.eval_in_element(0, 0.5, 0);
    assert_eq!(left.indices, vec![0, 1, 2]);
    assert!((left.ders[0][2] - 1.0).abs() < 1e-15);
    let per = BsplineBasis::periodic_uniform(2, 4, (0.0, 1.0)).unwrap();
    assert_eq!(per.eval(0.9, 0).indices, vec![3, 0, 1]);
    assert_eq!(per.element_of(1.0), 3);
    assert_eq!(per.element_of(1.3), 1); // wrapped by the period
    let (x, y) = (per.eval(0.3, 2), per.eval(1.3, 2));
    assert_eq!(x.indices, y.indices);
    for k in 0..=2 {
        for j in 0..3 {
            assert!((x.ders[k][j] - y.ders[k][j]).abs() < 1e-12);
        }
    }
}

#[test]
fn bad_input_is_rejected() {
    let e = BsplineBasis::open(2, vec![0.0, 0.0, 1.0, 1.0]).unwrap_err();
    assert!(matches!(e, SplineError::Knots(_)), "{e}");
    let e = BsplineBasis::open(2, vec![0.0, 0.0, 0.0, 0.5, 0.4, 1.0, 1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("nondecreasing"), "{e}");
    let e = BsplineBasis::open(2, vec![0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("multiplicity 3"), "{e}");
    let e = BsplineBasis::open(1, vec![0.0, 0.0, 0.0, 1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("first knot"), "{e}");
    let e = BsplineBasis::open_uniform(2, 0, (0.0, 1.0)).unwrap_err();
    assert!(e.to_string().contains("at least 1 element"), "{e}");
    let e = BsplineBasis::open_uniform(2, 3, (1.0, 1.0)).unwrap_err();
    assert_eq!(e, SplineError::Domain(1.0, 1.0));
    let e = BsplineBasis::open_from_breakpoints(2, &[0.0, 0.5, 0.5, 1.0]).unwrap_err();
    assert!(e.to_string().contains("strictly increasing"), "{e}");
    let e = BsplineBasis::periodic_uniform(3, 3, (0.0, 1.0)).unwrap_err();
    assert_eq!(e, SplineError::TooFewElements { degree: 3, min: 4, got: 3 });
    let e = BsplineBasis::open(2, vec![0.0, 0.0, 0.0, f64::NAN, 1.0, 1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
}

/// Greville abscissae reproduce the identity: Σ g_i N_i(u) = u (linear precision), open and
/// periodic (the periodic sum is taken with the unwrapped abscissae, i.e. modulo the period).
#[test]
fn greville_linear_precision() {
    let mut rng = StdRng::seed_from_u64(10);
    let open = BsplineBasis::open(3, vec![0.0, 0.0, 0.0, 0.0, 0.2, 0.2, 0.7, 1.5, 1.5, 1.5, 1.5]).unwrap();
    let g = open.greville();
    assert_eq!(g.len(), open.n_functions());
    assert_eq!((g[0], g[g.len() - 1]), (0.0, 1.5));
    let mut worst = 0.0f64;
    for _ in 0..100 {
        let u = rng.random_range(0.0..1.5);
        let bv = open.eval(u, 1);
        let x: f64 = bv.indices.iter().zip(&bv.ders[0]).map(|(&i, n)| g[i] * n).sum();
        let dx: f64 = bv.indices.iter().zip(&bv.ders[1]).map(|(&i, n)| g[i] * n).sum();
        worst = worst.max((x - u).abs()).max((dx - 1.0).abs());
    }
    let per = BsplineBasis::periodic_from_breakpoints(2, &[0.0, 0.3, 0.5, 0.9, 1.0]).unwrap();
    let g = per.greville();
    assert!(g.iter().all(|&x| (0.0..1.0).contains(&x)), "{g:?}");
    for _ in 0..100 {
        let u = rng.random_range(0.0..1.0);
        let bv = per.eval(u, 0);
        // Unwrap each abscissa to the copy nearest u before summing.
        let x: f64 = bv.indices.iter().zip(&bv.ders[0]).map(|(&i, n)| (g[i] + (u - g[i]).round()) * n).sum();
        worst = worst.max((x - u).abs());
    }
    println!("greville linear precision: max error {worst:.2e}");
    assert!(worst < 1e-14);
}
