//! The fast kernel (`add_point`, frame-Hessian contraction) against the original pair-loop
//! kernel (`add_point_reference`) at random states for 9, 16 and 25 local functions (degrees
//! 2, 3, 4). Both evaluate the same bilinear forms in a different order, so they agree to
//! round-off: a few ε times the number of summed terms, far below the 1e-13 bound.

use nalgebra::Vector3;
use rand::{rngs::StdRng, Rng, SeedableRng};
use stimshell::shell::*;

#[path = "common/kernel_reference.rs"]
mod kernel_reference;

use kernel_reference::add_point_reference;

fn rv(rng: &mut StdRng, s: f64) -> V3 {
    Vector3::new(rng.random_range(-s..s), rng.random_range(-s..s), rng.random_range(-s..s))
}

type Out = (Energy, Vec<f64>, Vec<f64>);
type Kernel = fn(&Forms, &Forms, &Section, &Natural, &BasisDerivs, f64, Order, &mut Energy, &mut [f64], &mut [f64]);

/// Random point with n local functions; returns (fast, reference) outputs for `order`.
fn compare(seed: u64, n: usize, order: Order) -> (Out, Out) {
    let mut rng = StdRng::seed_from_u64(seed);
    let a1 = Vector3::new(1.3, 0.1, 0.2) + rv(&mut rng, 0.2);
    let a2 = Vector3::new(-0.2, 0.9, 0.1) + rv(&mut rng, 0.2);
    let frame = SurfaceFrame { a: [a1, a2], da: [rv(&mut rng, 0.8), rv(&mut rng, 0.8), rv(&mut rng, 0.8)] };
    let basis: Vec<Vec<f64>> = (0..5).map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
    let b = BasisDerivs { d: [&basis[0], &basis[1]], dd: [&basis[2], &basis[3], &basis[4]] };
    let rf = Forms::new(frame).unwrap();
    let section = Section::layered(&rf, (0.7, 1.1), (0.5, 0.9), 0.3);
    let natural = Natural::from_forms(&rf, rf.metric + rv(&mut rng, 0.1), rf.curvature + rv(&mut rng, 0.5), 1.3);
    let u: Vec<f64> = (0..3 * n).map(|_| rng.random_range(-0.15..0.15)).collect();
    let cur = Forms::new(current_frame(&frame, &b, &u)).unwrap();
    let nd = 3 * n;
    let run = |f: Kernel| {
        // Start from nonzero buffers: the kernel must accumulate, not overwrite.
        let (mut e, mut r, mut k) = (Energy::default(), vec![0.5; nd], vec![0.25; nd * nd]);
        f(&rf, &cur, &section, &natural, &b, 0.7, order, &mut e, &mut r, &mut k);
        (e, r, k)
    };
    (run(add_point), run(add_point_reference))
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    max_abs(&d) / max_abs(b)
}

#[test]
fn tangent_matches_reference_for_degrees_2_to_4() {
    let mut worst = 0.0f64;
    for n in [9, 16, 25] {
        for seed in 0..10 {
            let ((e, r, k), (e0, r0, k0)) = compare(1000 * n as u64 + seed, n, Order::Tangent);
            let (dr, dk) = (rel_diff(&r, &r0), rel_diff(&k, &k0));
            assert_eq!(e, e0, "n {n} seed {seed}: energies differ");
            assert!(dr < 1e-13 && dk < 1e-13, "n {n} seed {seed}: residual {dr:e}, tangent {dk:e}");
            worst = worst.max(dk);
            let nd = 3 * n;
            for p in 0..nd {
                for q in 0..p {
                    assert_eq!(
                        k[p * nd + q],
                        k[q * nd + p],
                        "n {n} seed {seed}: K not exactly symmetric at ({p}, {q})"
                    );
                }
            }
        }
    }
    eprintln!("max |ΔK| / max |K| = {worst:e}");
}

#[test]
fn residual_order_matches_reference_and_leaves_tangent_alone() {
    for n in [9, 16, 25] {
        let ((e, r, k), (e0, r0, _)) = compare(77 + n as u64, n, Order::Residual);
        assert_eq!(e, e0);
        assert!(rel_diff(&r, &r0) < 1e-13, "n {n}: residual {:e}", rel_diff(&r, &r0));
        assert!(k.iter().all(|&x| x == 0.25), "n {n}: Order::Residual touched the tangent");
        let ((e, r, _), _) = compare(77 + n as u64, n, Order::Energy);
        assert_eq!(e, e0);
        assert!(r.iter().all(|&x| x == 0.5), "n {n}: Order::Energy touched the residual");
    }
}
