//! Maxwell points: where two stable states of the path(s) have equal total energy (the globally
//! stable state switches there).

use crate::results::{EventRecord, StepRecord};

/// Energy of a stable stretch (p, energy, step) at p by the quadratic through its three steps
/// nearest p (None with fewer than three steps).
fn quadratic(run: &[(f64, f64, usize)], p: f64) -> Option<f64> {
    if run.len() < 3 {
        return None;
    }
    let k = run.partition_point(|x| x.0 < p).clamp(1, run.len() - 2);
    let pts = [run[k - 1], run[k], run[k + 1]];
    let lagrange = |a: usize| {
        let others = (0..3).filter(|b| *b != a);
        others.fold(pts[a].1, |acc, b| acc * (p - pts[b].0) / (pts[a].0 - pts[b].0))
    };
    Some((0..3).map(lagrange).sum())
}

/// Root of f in [a, b] by a few secant steps from the ends (f smooth, one sign change).
fn secant_root(f: impl Fn(f64) -> Option<f64>, a: f64, b: f64) -> Option<f64> {
    let (mut x0, mut x1) = (a, b);
    let (mut f0, mut f1) = (f(x0)?, f(x1)?);
    for _ in 0..20 {
        if f1 == f0 {
            break;
        }
        let x2 = x1 - f1 * (x1 - x0) / (f1 - f0);
        (x0, f0, x1) = (x1, f1, x2);
        f1 = f(x1)?;
        if (x1 - x0).abs() <= 1e-14 * x1.abs().max(1e-300) {
            break;
        }
    }
    Some(x1)
}

/// Outputs of a stable stretch (p, energy, step index) interpolated linearly at parameter p.
fn outputs_at(steps: &[StepRecord], run: &[(f64, f64, usize)], p: f64) -> std::collections::BTreeMap<String, f64> {
    let Some(k) = run.windows(2).position(|w| w[0].0 <= p && p <= w[1].0) else { return Default::default() };
    let (a, b) = (&steps[run[k].2], &steps[run[k + 1].2]);
    let t = if run[k + 1].0 > run[k].0 { (p - run[k].0) / (run[k + 1].0 - run[k].0) } else { 0.0 };
    a.values.iter().filter_map(|(name, va)| Some((name.clone(), va + t * (b.values.get(name)? - va)))).collect()
}

/// Maxwell points: where two stable stretches of the path(s) overlap in p and their total
/// energies cross (bistability: the globally stable state switches there). Each crossing is
/// bracketed by resolved differences of the energies interpolated quadratically through each
/// stretch's three nearest steps and located by a secant on them; `parameter_error` is the
/// larger of the change from the linear estimate and the interpolation uncertainty over the
/// slope of the difference.
pub fn maxwell_points(steps: &[StepRecord]) -> Vec<EventRecord> {
    // Stable stretches: runs of consecutive stable steps of one branch, ordered in p.
    let mut runs: Vec<Vec<(f64, f64, usize)>> = Vec::new();
    let mut current: Vec<(f64, f64, usize)> = Vec::new();
    let mut last_branch = usize::MAX;
    for (i, r) in steps.iter().enumerate() {
        let ok = r.stable == Some(true) && r.energy.is_some() && r.branch == last_branch;
        if !ok && current.len() >= 2 {
            runs.push(std::mem::take(&mut current));
        } else if !ok {
            current.clear();
        }
        last_branch = r.branch;
        if r.stable == Some(true) {
            if let Some(e) = r.energy {
                current.push((r.parameter, e, i));
            }
        }
    }
    if current.len() >= 2 {
        runs.push(current);
    }
    for run in &mut runs {
        run.sort_by(|a, b| a.0.total_cmp(&b.0));
        run.dedup_by(|a, b| a.0 == b.0);
    }
    let mut events = Vec::new();
    for i in 0..runs.len() {
        for j in i + 1..runs.len() {
            events.extend(crossings(steps, &runs[i], &runs[j]));
        }
    }
    events
}

/// Energy of a stable stretch at p by linear interpolation between its steps.
fn linear(run: &[(f64, f64, usize)], p: f64) -> Option<f64> {
    let k = run.windows(2).position(|w| w[0].0 <= p && p <= w[1].0)?;
    let (a, b) = (run[k], run[k + 1]);
    Some(a.1 + (b.1 - a.1) * (p - a.0) / (b.0 - a.0))
}

/// The energy of a stretch at p (quadratic through its nearest steps, linear with two) and the
/// uncertainty of that interpolation: the change from the linear one, which bounds the
/// quadratic's own error for smooth energies, plus 1e-12 of the energy (its round-off); with
/// only two steps, 1e-6 of the energy.
fn energy_at(run: &[(f64, f64, usize)], p: f64) -> Option<(f64, f64)> {
    let l = linear(run, p)?;
    Some(match quadratic(run, p) {
        Some(q) => (q, (q - l).abs() + 1e-12 * q.abs()),
        None => (l, 1e-6 * l.abs()),
    })
}

/// The Maxwell points between two stable stretches: sign changes of their energy difference
/// that are resolved — the difference exceeds its interpolation uncertainty on both sides. Two
/// stretches whose energies agree within the uncertainty all along their overlap (mirror-image
/// branches, or one branch found twice) have no Maxwell point between them: equal energies
/// throughout are no switch of the global minimum.
fn crossings(steps: &[StepRecord], a: &[(f64, f64, usize)], b: &[(f64, f64, usize)]) -> Vec<EventRecord> {
    let (lo, hi) = (a[0].0.max(b[0].0), a.last().unwrap().0.min(b.last().unwrap().0));
    if !(lo < hi) {
        return Vec::new();
    }
    let mut grid: Vec<f64> = a.iter().chain(b).map(|x| x.0).filter(|p| *p >= lo && *p <= hi).collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let diff = |p: f64| -> Option<(f64, f64)> {
        let ((ea, ua), (eb, ub)) = (energy_at(a, p)?, energy_at(b, p)?);
        Some((ea - eb, ua + ub))
    };
    // Grid points where the difference is resolved, with its sign.
    let resolved: Vec<(f64, f64)> =
        grid.iter().filter_map(|&p| diff(p).filter(|(d, u)| d.abs() > *u).map(|(d, _)| (p, d))).collect();
    let mut events = Vec::new();
    for w in resolved.windows(2) {
        let ((p0, d0), (p1, d1)) = (w[0], w[1]);
        if d0 * d1 >= 0.0 {
            continue;
        }
        let p_linear = p0 - d0 * (p1 - p0) / (d1 - d0);
        let refined = secant_root(|p| diff(p).map(|x| x.0), p0, p1).filter(|q| q.is_finite() && *q >= p0 && *q <= p1);
        let p = refined.unwrap_or(p_linear);
        // The interpolation uncertainty at the crossing moves it by u / |slope| at most.
        let slope = ((d1 - d0) / (p1 - p0)).abs();
        let spread = diff(p).map_or(0.0, |(_, u)| u / slope);
        let step = a.iter().min_by(|x, y| (x.0 - p).abs().total_cmp(&(y.0 - p).abs())).unwrap().2;
        // The outputs on the first stretch at p, so that the point can be drawn on a diagram.
        let mut values = outputs_at(steps, a, p);
        values.insert("energy".to_string(), energy_at(a, p).map_or(f64::NAN, |x| x.0));
        events.push(EventRecord {
            kind: "maxwell".into(),
            parameter: p,
            values,
            step,
            branch: steps[step].branch,
            parameter_error: Some((p - p_linear).abs().max(spread)),
            notes: vec![format!(
                "energies of the stable stretches of branches {} and {} cross; located on their quadratic interpolants",
                steps[step].branch, steps[b[0].2].branch
            )],
            ..Default::default()
        });
    }
    events
}
