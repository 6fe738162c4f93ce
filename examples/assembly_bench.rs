//! Times `ShellModel::assemble` (residual and tangent separately) on a study at a random state
//! of displacements 1e-3 of the model's size. Usage: `cargo run --release --example
//! assembly_bench -- STUDY.json [REPEATS] [residual|tangent|both] [natural]` (the third: time only
//! that order, e.g. under `valgrind --tool=callgrind`; the fourth: the DOF map's numbering).
//! Prints the minimum and median wall time over the repeats and the mean CPU time of the process
//! per assembly (user + system from /proc/self/stat; with `RAYON_NUM_THREADS=1` the work itself,
//! less sensitive than wall time to other processes on a shared machine).

use rand::{rngs::StdRng, Rng, SeedableRng};
use std::time::Instant;
use stimshell::model::ShellModel;
use stimshell::shell::Order;
use stimshell::study;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: assembly_bench STUDY.json [REPEATS]");
    let repeats: usize = args.get(2).map_or(20, |r| r.parse().expect("repeats"));
    let only = args.get(3).map(String::as_str);
    let text = std::fs::read_to_string(path).expect("read study");
    let loaded = study::parse(&text, path).unwrap_or_else(|e| panic!("{e}"));
    // `natural` as the 4th argument: the equations in the DOF map's numbering (a model numbers
    // them by nested dissection from dofs::NESTED_DISSECTION_MIN equations on).
    let order = match args.get(4).map(String::as_str) {
        Some("natural") => stimshell::shell::dofs::EquationOrder::Natural,
        _ => stimshell::shell::dofs::EquationOrder::Auto,
    };
    let m = ShellModel::with_order(&loaded.study, 1.0, None, order).expect("model");
    let n = m.n_equations();
    let size = m.mesh.points.iter().map(|q| q.x.norm()).fold(0.0f64, f64::max);
    let mut rng = StdRng::seed_from_u64(1);
    let q: Vec<f64> = (0..n).map(|_| rng.random_range(-1e-3..1e-3) * size).collect();
    println!("{path}: {} elements, {n} equations, {} threads", m.mesh.elements.len(), rayon::current_num_threads());
    for (name, order) in [("residual", Order::Residual), ("tangent", Order::Tangent)] {
        if only.is_some_and(|o| o != name && o != "both") {
            continue;
        }
        let cpu0 = cpu_seconds();
        let mut times: Vec<f64> = (0..repeats)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(m.assemble(&q, order).expect("assemble"));
                t.elapsed().as_secs_f64()
            })
            .collect();
        let cpu = (cpu_seconds() - cpu0) / repeats as f64;
        times.sort_by(f64::total_cmp);
        println!(
            "  {name:9}: wall min {:8.3} ms, median {:8.3} ms; cpu mean {:8.3} ms",
            1e3 * times[0],
            1e3 * times[repeats / 2],
            1e3 * cpu
        );
    }
}

/// User + system CPU time of this process, s (clock ticks of 10 ms).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat");
    let fields: Vec<&str> = stat.rsplit(')').next().expect("stat").split_whitespace().collect();
    let ticks: f64 = fields[11].parse::<f64>().expect("utime") + fields[12].parse::<f64>().expect("stime");
    ticks / 100.0
}
