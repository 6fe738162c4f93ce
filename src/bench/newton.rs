//! One Newton iteration of the Scordelis–Lo roof at u = 0, phase by phase: one tangent
//! assembly (residual and tangent together, as every Newton iteration does), one symbolic
//! analysis, one numeric factorization, one solve; and the factorization's options on the same
//! matrix: AMD against nested dissection, one thread against rayon's pool, and whether threads
//! change the solution's bits.

use super::measure::{self, timed};
use crate::linalg::{FillOrdering, LdltOptions, LdltSolver, Parallelism, AUTO_THREADS};
use crate::model::ShellModel;
use crate::shell::dofs::{self, EquationOrder};
use crate::shell::Order;
use crate::study;
use serde::{Deserialize, Serialize};

/// Phases shorter than this are repeated (up to [`REPEATS`] times) and the fastest is kept.
const SHORT_S: f64 = 0.3;
/// Repetitions of a short phase.
const REPEATS: usize = 3;

/// Measurements of one Newton iteration.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct NewtonRow {
    /// Case name (`newton/p3/64x64`).
    pub case: String,
    /// Degree.
    pub degree: usize,
    /// Elements per direction.
    pub elements: [usize; 2],
    /// Unknowns.
    pub equations: usize,
    /// Stored tangent entries (lower triangle).
    pub tangent_nnz: usize,
    /// Building the model (mesh, Gauss points, pattern), s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub setup_s: f64,
    /// Tangent assembly (with the residual): wall and CPU, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub assembly_s: f64,
    /// CPU time of the assembly (every thread), s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub assembly_cpu_s: f64,
    /// The default solver ([`LdltOptions::default`]): AMD and [`Parallelism::Auto`].
    pub default: Factorization,
    /// AMD, one thread.
    pub amd_seq: Factorization,
    /// AMD, split [`AUTO_THREADS`] ways on rayon's pool.
    pub amd_par: Factorization,
    /// Nested dissection on the control net, one thread (None on a closed patch).
    pub nd_seq: Option<Factorization>,
    /// Whether the one-thread and rayon solutions (AMD) are bitwise equal.
    pub par_bitwise_equal: bool,
    /// CRC-32 of the one-thread solution's bytes (compare runs with other thread counts).
    pub seq_crc32: String,
    /// CRC-32 of the threaded solution's bytes.
    pub par_crc32: String,
    /// Largest |difference| between the one-thread and rayon solutions over max |x|.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub par_max_relative_difference: f64,
    /// Peak resident memory of the process, MB.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub peak_mb: f64,
    /// rayon threads.
    pub threads: usize,
}

/// One factorization: symbolic, numeric, solve and the factor's size.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Factorization {
    /// Symbolic analysis (ordering, elimination tree, supernodes), s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub symbolic_s: f64,
    /// Numeric factorization, wall s (fastest of up to 3 when short).
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub numeric_s: f64,
    /// Its CPU time, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub numeric_cpu_s: f64,
    /// One solve, s.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub solve_s: f64,
    /// Non-zeros of L.
    pub factor_nnz: usize,
    /// Whether the numeric factorization used threads.
    pub parallel: bool,
    /// ‖K x − r‖ / ‖r‖ of the solution.
    #[serde(deserialize_with = "super::measure::nan_if_null")]
    pub relative_residual: f64,
}

/// The study of the scaling series: the Scordelis–Lo roof at degree `p` on `n × n` elements.
pub fn scordelis_study(p: usize, n: usize) -> Result<study::LoadedStudy, String> {
    let mut json: serde_json::Value =
        serde_json::from_str(super::cases::SCORDELIS).map_err(|e| format!("scordelis_lo.json: {e}"))?;
    json["discretization"] = serde_json::json!({"degree": p, "elements": [n, n]});
    study::parse(&json.to_string(), "scordelis_lo").map_err(|e| e.to_string())
}

/// The fastest of up to [`REPEATS`] runs of `f` when it is short: (result, wall, CPU).
fn fastest<T>(mut f: impl FnMut() -> T) -> (T, f64, f64) {
    let (mut out, mut wall, mut cpu) = timed(&mut f);
    for _ in 1..REPEATS {
        if wall >= SHORT_S {
            break;
        }
        let (o, w, c) = timed(&mut f);
        if w < wall {
            (out, wall, cpu) = (o, w, c);
        }
    }
    (out, wall, cpu)
}

/// CRC-32 of the bytes of `x`, hexadecimal.
fn crc(x: &[f64]) -> String {
    let mut h = crc32fast::Hasher::new();
    for v in x {
        h.update(&v.to_le_bytes());
    }
    format!("{:08x}", h.finalize())
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Factorizes and solves `k x = r` with `opts`; returns the measurements and x.
fn factorize(
    model: &ShellModel,
    k: &crate::linalg::SymmetricMatrix,
    r: &[f64],
    opts: LdltOptions,
) -> Result<(Factorization, Vec<f64>), String> {
    let (solver, symbolic_s, _) = timed(|| LdltSolver::with_options(&model.pattern, opts));
    let mut solver = solver.map_err(|e| e.to_string())?;
    let (res, numeric_s, numeric_cpu_s) = fastest(|| solver.factorize(&model.pattern, k));
    res.map_err(|e| e.to_string())?;
    let (x, solve_s, _) = fastest(|| {
        let mut x = r.to_vec();
        solver.solve_in_place(&mut x);
        x
    });
    let mut kx = vec![0.0; x.len()];
    model.pattern.mul_vec(k, &x, &mut kx);
    let diff: Vec<f64> = kx.iter().zip(r).map(|(a, b)| a - b).collect();
    let f = Factorization {
        symbolic_s,
        numeric_s,
        numeric_cpu_s,
        solve_s,
        factor_nnz: solver.factor_nnz(),
        parallel: solver.is_parallel(),
        relative_residual: norm(&diff) / norm(r).max(f64::MIN_POSITIVE),
    };
    Ok((f, x))
}

/// Measures one Newton iteration of the Scordelis–Lo roof, degree `p`, `n × n` elements.
pub fn run(case: &str, p: usize, n: usize) -> Result<NewtonRow, String> {
    let loaded = scordelis_study(p, n)?;
    // The equations in the DOF map's own numbering, so that AMD and the nested dissection are
    // compared on the same matrix (a run numbers them by nested dissection from
    // dofs::NESTED_DISSECTION_MIN equations on).
    let (model, setup_s, _) = timed(|| ShellModel::with_order(&loaded.study, 1.0, None, EquationOrder::Natural));
    let model = model.map_err(|e| e.to_string())?;
    let u = vec![0.0; model.n_equations()];
    let (a, assembly_s, assembly_cpu_s) = fastest(|| model.assemble(&u, Order::Tangent));
    let a = a.map_err(|e| e.to_string())?;
    let k = a.tangent.expect("tangent requested");
    // The Newton update solves K Δu = −R.
    let r: Vec<f64> = a.residual.iter().map(|v| -v).collect();
    let (default, _) = factorize(&model, &k, &r, LdltOptions::default())?;
    let seq = LdltOptions { parallel: Parallelism::Seq, ..Default::default() };
    let (amd_seq, x_seq) = factorize(&model, &k, &r, seq)?;
    let par = LdltOptions { parallel: Parallelism::Rayon(AUTO_THREADS), ..Default::default() };
    let (amd_par, x_par) = factorize(&model, &k, &r, par)?;
    let scale = x_seq.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
    let par_max_relative_difference = x_seq.iter().zip(&x_par).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / scale;
    let par_bitwise_equal = x_seq.iter().zip(&x_par).all(|(a, b)| a.to_bits() == b.to_bits());
    let nd_seq = match dofs::nested_dissection(&model.mesh, &model.config.dofs) {
        Some(perm) => {
            let opts =
                LdltOptions { ordering: FillOrdering::Custom(perm), parallel: Parallelism::Seq, ..Default::default() };
            Some(factorize(&model, &k, &r, opts)?.0)
        }
        None => None,
    };
    Ok(NewtonRow {
        case: case.into(),
        degree: p,
        elements: [n, n],
        equations: model.n_equations(),
        tangent_nnz: model.pattern.nnz(),
        setup_s,
        assembly_s,
        assembly_cpu_s,
        default,
        amd_seq,
        amd_par,
        nd_seq,
        par_bitwise_equal,
        seq_crc32: crc(&x_seq),
        par_crc32: crc(&x_par),
        par_max_relative_difference,
        peak_mb: measure::peak_rss_mb().unwrap_or(f64::NAN),
        threads: rayon::current_num_threads(),
    })
}
