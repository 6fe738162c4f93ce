//! What the process has used, read from Linux's `/proc` with `std` alone (no `libc`): CPU time
//! (user + system, `/proc/self/stat`, in clock ticks of 1/100 s) and the peak resident set
//! (`VmHWM` of `/proc/self/status`), and a description of the machine.

use serde::{Deserialize, Serialize};

/// Clock ticks per second of `/proc/*/stat` (`USER_HZ`): 100 on every Linux architecture the
/// kernel's user ABI supports (`sysconf(_SC_CLK_TCK)` would need `libc` to ask).
const USER_HZ: f64 = 100.0;

/// CPU time of this process so far (user + system, every thread), s; resolution 10 ms.
/// `None` off Linux.
pub fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which may contain spaces) in parentheses: state is the
    // 3rd field of the line, utime the 14th and stime the 15th.
    let rest = &stat[stat.rfind(')')? + 1..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / USER_HZ)
}

/// A `kB` field of `/proc/self/status`, in MB (10⁶ bytes).
fn status_mb(field: &str) -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kb: f64 = line[field.len()..].trim().trim_end_matches("kB").trim().parse().ok()?;
    Some(kb * 1024.0 / 1e6)
}

/// Peak resident memory of this process (`VmHWM`), MB.
pub fn peak_rss_mb() -> Option<f64> {
    status_mb("VmHWM:")
}

/// Wall and CPU time of a closure.
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (c0, t0) = (cpu_seconds(), std::time::Instant::now());
    let out = f();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (c0, cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    (out, wall, cpu)
}

/// The machine a benchmark ran on.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Machine {
    /// Logical CPUs this process may use (`nproc`).
    pub nproc: usize,
    /// `model name` of /proc/cpuinfo.
    pub cpu: String,
    /// `MemTotal` of /proc/meminfo, GB (10⁹ bytes).
    pub memory_gb: f64,
    /// rayon's thread count (RAYON_NUM_THREADS or nproc).
    pub rayon_threads: usize,
    /// /proc/version's first three words (kernel).
    pub kernel: String,
    /// `stimshell` version.
    pub version: String,
}

/// Describes this machine.
pub fn machine() -> Machine {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map_or("unknown".into(), |(_, v)| v.trim().to_string());
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let memory_gb = meminfo
        .lines()
        .find(|l| l.starts_with("MemTotal:"))
        .and_then(|l| l["MemTotal:".len()..].trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb * 1024.0 / 1e9);
    let kernel = std::fs::read_to_string("/proc/version")
        .map(|v| v.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default();
    Machine {
        nproc: std::thread::available_parallelism().map_or(1, |n| n.get()),
        cpu,
        memory_gb,
        rayon_threads: rayon::current_num_threads(),
        kernel,
        version: env!("CARGO_PKG_VERSION").into(),
    }
}

/// NaN: the default of a measured number missing from an older `bench.json`.
pub fn nan() -> f64 {
    f64::NAN
}

/// Reads a number written by `serde_json`, which writes NaN and infinities as `null`, back
/// as NaN.
pub fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
