//! Times the shell point kernel: `add_point` (frame-Hessian contraction) against
//! `add_point_reference` (the original pair loop), for Order::Tangent and Order::Residual at
//! n = 9, 16, 25 local functions (degrees 2, 3, 4), at random states.
//!
//! Run with `cargo run --release --example kernel_bench [repeats] [old|new]` (the last argument
//! times one kernel only, for profiling). Each timing is the minimum
//! over `repeats` (default 7) batches of the mean time per call, which filters out interference
//! from other jobs on the machine.

use nalgebra::Vector3;
use rand::{rngs::StdRng, Rng, SeedableRng};
use std::hint::black_box;
use std::time::Instant;
use stimshell::shell::*;

#[path = "../tests/common/kernel_reference.rs"]
mod kernel_reference;

use kernel_reference::add_point_reference;

type Kernel = fn(&Forms, &Forms, &Section, &Natural, &BasisDerivs, f64, Order, &mut Energy, &mut [f64], &mut [f64]);

/// A random quadrature point with n local functions.
struct Point {
    reference: Forms,
    current: Forms,
    section: Section,
    natural: Natural,
    basis: Vec<Vec<f64>>,
}

fn rv(rng: &mut StdRng, s: f64) -> V3 {
    Vector3::new(rng.random_range(-s..s), rng.random_range(-s..s), rng.random_range(-s..s))
}

fn point(n: usize, seed: u64) -> Point {
    let mut rng = StdRng::seed_from_u64(seed);
    let a1 = Vector3::new(1.3, 0.1, 0.2) + rv(&mut rng, 0.2);
    let a2 = Vector3::new(-0.2, 0.9, 0.1) + rv(&mut rng, 0.2);
    let frame = SurfaceFrame { a: [a1, a2], da: [rv(&mut rng, 0.8), rv(&mut rng, 0.8), rv(&mut rng, 0.8)] };
    let basis: Vec<Vec<f64>> = (0..5).map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
    let b = BasisDerivs { d: [&basis[0], &basis[1]], dd: [&basis[2], &basis[3], &basis[4]] };
    let reference = Forms::new(frame).unwrap();
    let section = Section::layered(&reference, (0.7, 1.1), (0.5, 0.9), 0.3);
    let natural = Natural::from_forms(&reference, reference.metric + rv(&mut rng, 0.05), reference.curvature, 1.1);
    let u: Vec<f64> = (0..3 * n).map(|_| rng.random_range(-0.1..0.1)).collect();
    let current = Forms::new(current_frame(&frame, &b, &u)).unwrap();
    Point { reference, current, section, natural, basis }
}

/// Mean ns per call over a batch of calls cycling through `points`; minimum over `repeats`.
fn time(kernel: Kernel, points: &[Point], order: Order, repeats: usize) -> f64 {
    let nd = 3 * points[0].basis[0].len();
    let (mut r, mut k) = (vec![0.0; nd], vec![0.0; nd * nd]);
    let mut e = Energy::default();
    let calls = (2_000_000 / (nd * nd)).max(200);
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        for c in 0..calls {
            let p = &points[c % points.len()];
            let b = BasisDerivs { d: [&p.basis[0], &p.basis[1]], dd: [&p.basis[2], &p.basis[3], &p.basis[4]] };
            kernel(&p.reference, &p.current, &p.section, &p.natural, &b, 0.5, order, &mut e, &mut r, &mut k);
            black_box((&mut r, &mut k));
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / calls as f64);
    }
    black_box(e);
    best
}

fn main() {
    let repeats = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(7);
    let only = std::env::args().nth(2).unwrap_or_default();
    let run = |which: &str, kernel: Kernel, points: &[Point], order| {
        if only.is_empty() || only == which {
            time(kernel, points, order, repeats)
        } else {
            f64::NAN
        }
    };
    println!("{:>6} {:>3} {:>9} {:>12} {:>12} {:>8}", "degree", "n", "order", "old ns", "new ns", "speedup");
    for (degree, n) in [(2, 9), (3, 16), (4, 25)] {
        let points: Vec<Point> = (0..8).map(|s| point(n, 100 * n as u64 + s)).collect();
        for order in [Order::Tangent, Order::Residual] {
            let old = run("old", add_point_reference, &points, order);
            let new = run("new", add_point, &points, order);
            println!("{degree:>6} {n:>3} {:>9} {old:>12.0} {new:>12.0} {:>7.1}x", format!("{order:?}"), old / new);
        }
    }
}
