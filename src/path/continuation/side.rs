//! Critical points of the side stability classes ([`Problem::side_classes`]) along an accepted
//! step: where a class's unstable count changes, each crossing eigenvalue is located as the zero
//! of its eigenvalue along the path (Illinois on the path length, each iterate corrected from
//! the step's start), and reported as a bifurcation of that class. It is not followed: its mode
//! lives in the class's unknowns, not the path's.

use super::*;

/// The unstable counts of every side class at (u, p).
pub(super) fn counts<P: Problem>(
    pr: &mut P,
    u: &[f64],
    p: f64,
    classes: usize,
) -> Result<Vec<usize>, ContinuationError> {
    (0..classes).map(|c| pr.side_count(u, p, c).map_err(lift)).collect()
}

/// The located crossings of the side classes between the accepted states `a` and `b`, with
/// the counts `before` and `after`, in path order.
pub(super) fn events<P: Problem>(
    pr: &mut P,
    (a, b): (&State, &State),
    (before, after): (&[usize], &[usize]),
    set: &Settings,
    range: f64,
) -> Result<Vec<Point>, ContinuationError> {
    let mut found = Vec::new();
    for (class, (&na, &nb)) in before.iter().zip(after).enumerate() {
        for index in na.min(nb)..na.max(nb) {
            let t0 = work(pr);
            let mut pt = crossing(pr, (a, b), class, index, set, range)?;
            if let Some(c) = pt.critical.as_mut() {
                // Eigenvalue `index` crossing moves the count between index and index + 1 (a step
                // may hold several crossings of one class).
                c.negative = if nb > na { (index, index + 1) } else { (index + 1, index) };
                c.multiplicity = 1;
            }
            cost(&mut pt, pr, t0);
            found.push(pt);
        }
    }
    found.sort_by(|x, y| x.state.s.total_cmp(&y.state.s));
    Ok(found)
}

/// The zero of side eigenvalue `index` of `class` on the path between `a` and `b`.
fn crossing<P: Problem>(
    pr: &mut P,
    (a, b): (&State, &State),
    class: usize,
    index: usize,
    set: &Settings,
    range: f64,
) -> Result<Point, ContinuationError> {
    let sigma_b = b.s - a.s;
    let f_a = pr.side_eigen(&a.u, a.p, class, index).map_err(lift)?.0;
    let f_b = pr.side_eigen(&b.u, b.p, class, index).map_err(lift)?.0;
    let mut eval = |pr: &mut P, sigma: f64| -> Result<(f64, Point), ProblemError> {
        let scale = load_at(pr, a.p + sigma * a.tp)?;
        let c = correct(pr, a, sigma, set, scale)?;
        let t = tangent(pr, &c.u, c.p, Weight::Fixed(a.w), Some((&a.tu, a.tp)), set.direction)?;
        let (value, mode) = pr.side_eigen(&c.u, c.p, class, index)?;
        let mut pt = segment_point(a, sigma, c, (t.tu, t.tp), Some(t.inertia), Kind::Bifurcation);
        pt.critical = Some(Critical {
            multiplicity: 1,
            eigenvalue: value,
            alignment: f64::NAN,
            mode,
            negative: (0, 0),
            located_by: Location::TestFunction,
            parameter_error: f64::NAN,
            notes: Vec::new(),
            factorizations: 0,
            residuals: 0,
            further_modes: Vec::new(),
            class: Some(class),
        });
        Ok((value, pt))
    };
    let tol = set.fold_tolerance * a.p.abs().max(range * 1e-3);
    let located = illinois(pr, (0.0, f_a), (sigma_b, f_b), tol, &mut eval).map_err(lift)?;
    let (mut pt, moved) = located.ok_or_else(|| {
        ContinuationError::Fatal(format!(
            "could not locate the crossing of side class {class} between p = {} and p = {}",
            a.p, b.p
        ))
    })?;
    if let Some(c) = pt.critical.as_mut() {
        c.parameter_error = moved;
    }
    Ok(pt)
}
