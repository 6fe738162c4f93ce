//! Times `ShellModel::assemble` (residual and tangent separately) on a study at a random state,
//! and, when the study's parameter is a stimulus or material field, the residual with its exact
//! parameter rate. Usage: `cargo run --release --example assembly_bench -- STUDY.json [REPEATS]`.
//! Prints the minimum and median wall time over the repeats (set `RAYON_NUM_THREADS` to fix the
//! thread count).

use rand::{rngs::StdRng, Rng, SeedableRng};
use std::time::Instant;
use stimshell::model::ShellModel;
use stimshell::shell::Order;
use stimshell::study;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: assembly_bench STUDY.json [REPEATS]");
    let repeats: usize = args.get(2).map_or(20, |r| r.parse().expect("repeats"));
    let text = std::fs::read_to_string(path).expect("read study");
    let loaded = study::parse(&text, path).unwrap_or_else(|e| panic!("{e}"));
    let m = ShellModel::new(&loaded.study, 1.0, None).expect("model");
    let n = m.n_equations();
    let size = m.mesh.points.iter().map(|q| q.x.norm()).fold(0.0f64, f64::max);
    let mut rng = StdRng::seed_from_u64(1);
    let q: Vec<f64> = (0..n).map(|_| rng.random_range(-1e-3..1e-3) * size).collect();
    println!("{path}: {} elements, {n} equations, {} threads", m.mesh.elements.len(), rayon::current_num_threads());
    for (name, order) in [("residual", Order::Residual), ("tangent", Order::Tangent)] {
        let mut times: Vec<f64> = (0..repeats)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(m.assemble(&q, order).expect("assemble"));
                t.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!("  {name:9}: min {:8.3} ms, median {:8.3} ms", 1e3 * times[0], 1e3 * times[repeats / 2]);
    }
}
