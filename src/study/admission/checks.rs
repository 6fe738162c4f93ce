//! Checks of a study on its mesh, before the model is assembled: folded control nets, stimulus
//! fields that are not finite (or not positive stretches) at a Gauss point, and supports that
//! contradict each other.

use crate::geometry::mesh::{Edge, Mesh};
use crate::shell::dofs::DofMap;
use crate::shell::stimulus;
use crate::shell::V3;
use crate::study::expr::Field;
use crate::study::{Component, DensitySpec, FieldError, FieldSpec, StimulusSpec, Study, SupportSpec};

/// "(0.125, 0.5)".
fn uv_text(uv: [f64; 2]) -> String {
    format!("({:.6}, {:.6})", uv[0], uv[1])
}

/// Unit reference normal at `uv` (zero where A₁ × A₂ vanishes relative to |A₁||A₂|).
fn normal_at(mesh: &Mesh, uv: [f64; 2]) -> V3 {
    let f = mesh.reference_frame(uv);
    let n = f.a[0].cross(&f.a[1]);
    if n.norm() > 1e-10 * f.a[0].norm() * f.a[1].norm() {
        n.normalize()
    } else {
        V3::zeros()
    }
}

/// Parameter box `[[u0, u1], [v0, v1]]` of element `cell`.
fn element_box(mesh: &Mesh, cell: [usize; 2]) -> [[f64; 2]; 2] {
    [0, 1].map(|d| {
        let b = mesh.bases[d].breakpoints();
        [b[cell[d]], b[cell[d] + 1]]
    })
}

/// The element's reference normal: at its centre, or where it is largest among its Gauss
/// points when the centre is degenerate (a fold line through the centre).
fn centre_normal(mesh: &Mesh, e: usize) -> V3 {
    let el = &mesh.elements[e];
    let b = element_box(mesh, el.cell);
    let n = normal_at(mesh, [0.5 * (b[0][0] + b[0][1]), 0.5 * (b[1][0] + b[1][1])]);
    if n != V3::zeros() {
        return n;
    }
    let best =
        mesh.points[el.points.clone()].iter().max_by(|p, q| p.reference.jacobian.total_cmp(&q.reference.jacobian));
    best.map_or(n, |p| p.reference.normal)
}

/// Corners of an element, 10⁻⁶ of its size inside (a pole corner has no normal of its own).
fn inner_corners(mesh: &Mesh, cell: [usize; 2]) -> [([usize; 2], [f64; 2]); 4] {
    let b = element_box(mesh, cell);
    let c = [0.5 * (b[0][0] + b[0][1]), 0.5 * (b[1][0] + b[1][1])];
    [[0, 0], [1, 0], [0, 1], [1, 1]].map(|s| {
        let corner = [b[0][s[0]], b[1][s[1]]];
        (s, [corner[0] + 1e-6 * (c[0] - corner[0]), corner[1] + 1e-6 * (c[1] - corner[1])])
    })
}

/// Elements sharing the corner `side` (0 lower, 1 upper per direction) of `cell`.
fn corner_neighbours(mesh: &Mesh, cell: [usize; 2], side: [usize; 2]) -> Vec<usize> {
    let n = [mesh.bases[0].n_elements(), mesh.bases[1].n_elements()];
    let step = |d: usize, k: usize| -> Option<usize> {
        let (i, up) = (cell[d], side[d] == 1);
        let closed = mesh.patch.closed[d];
        match (k, up) {
            (0, _) => Some(i),
            (_, true) if i + 1 < n[d] => Some(i + 1),
            (_, true) => closed.then_some(0),
            (_, false) if i > 0 => Some(i - 1),
            (_, false) => closed.then_some(n[d] - 1),
        }
    };
    let mut out = Vec::new();
    for a in 0..2 {
        for b in 0..2 {
            if let (Some(i), Some(j)) = (step(0, a), step(1, b)) {
                out.push(mesh.element_index([i, j]));
            }
        }
    }
    out
}

/// A folded or self-overlapping control net: the reference normal A₁×A₂ must keep a positive
/// dot product with its element's centre normal at every Gauss point and element corner, and
/// at each corner with the centre normals of the elements sharing it.
pub fn fold(mesh: &Mesh) -> Option<FieldError> {
    let centres: Vec<V3> = (0..mesh.elements.len()).map(|e| centre_normal(mesh, e)).collect();
    let folded = |uv: [f64; 2]| {
        Some(FieldError::new(
            "/geometry",
            format!(
                "folded (normal flips) at (u, v) = {}: the reference normal A₁×A₂ vanishes or reverses there (a folded or self-overlapping control net)",
                uv_text(uv)
            ),
        ))
    };
    for (e, el) in mesh.elements.iter().enumerate() {
        let nc = centres[e];
        if let Some(p) = mesh.points[el.points.clone()].iter().find(|p| p.reference.normal.dot(&nc) <= 0.0) {
            return folded(p.uv);
        }
        for (side, uv) in inner_corners(mesh, el.cell) {
            let n = normal_at(mesh, uv);
            if corner_neighbours(mesh, el.cell, side).iter().any(|&k| n.dot(&centres[k]) <= 0.0) {
                return folded(uv);
            }
        }
    }
    None
}

/// The stimulus' scalar fields with their paths, and whether each is a natural stretch (which
/// must be positive).
fn stimulus_fields(s: &StimulusSpec) -> Vec<(String, FieldSpec, bool)> {
    let p = |f: &str| format!("/stimulus/{f}");
    let density = |d: &DensitySpec| match d {
        DensitySpec::Named(n) if n == "one" || n == "growth" => None,
        DensitySpec::Named(n) => Some((p("density_ratio"), FieldSpec::Expr(n.clone()), false)),
        DensitySpec::Field(f) => Some((p("density_ratio"), f.clone(), false)),
    };
    match s {
        StimulusSpec::Isotropic { stretch, curvature, density_ratio } => {
            let mut v = vec![(p("stretch"), stretch.clone(), true), (p("curvature"), curvature.clone(), false)];
            v.extend(density(density_ratio));
            v
        }
        StimulusSpec::Orthotropic { stretch, curvature, density_ratio, .. } => {
            let mut v = Vec::new();
            for k in 0..2 {
                v.push((p(&format!("stretch/{k}")), stretch[k].clone(), true));
                v.push((p(&format!("curvature/{k}")), curvature[k].clone(), false));
            }
            v.extend(density(density_ratio));
            v
        }
        StimulusSpec::Layers { amount, .. } => vec![(p("amount"), amount.clone(), false)],
        StimulusSpec::Fibres { families, density_ratio } => {
            let mut v: Vec<_> = families
                .iter()
                .enumerate()
                .map(|(k, f)| (p(&format!("families/{k}/stretch")), f.stretch.clone(), true))
                .collect();
            v.extend(density(density_ratio));
            v
        }
        StimulusSpec::Tensor { metric, curvature, density_ratio, .. } => {
            let mut v = Vec::new();
            for k in 0..3 {
                v.push((p(&format!("metric/{k}")), metric[k].clone(), false));
                v.push((p(&format!("curvature/{k}")), curvature[k].clone(), false));
            }
            v.extend(density(density_ratio));
            v
        }
        StimulusSpec::Dielectric { .. } => Vec::new(),
    }
}

/// A reaction moment needs the geometry in the displacement's spline space (its control points
/// then carry a rigid rotation exactly).
pub fn reaction_moments(mesh: &Mesh, study: &Study) -> Vec<FieldError> {
    let wanted = study.outputs.iter().position(|o| matches!(o.kind, crate::study::OutputKind::ReactionMoment { .. }));
    match wanted {
        Some(k) if mesh.isoparametric_net().is_none() => vec![FieldError::new(
            format!("/outputs/{k}"),
            "a reaction moment needs a geometry that the displacement's spline space holds exactly (rectangle, cylindrical panel, annulus sector, spherical patch away from the pole, ...): this one's field is not isoparametric or has a pole",
        )],
        _ => Vec::new(),
    }
}

/// A laminate's section at every Gauss point: its material direction has a tangential part
/// there and its stiffness `[A B; B D]` is positive definite (plies of admissible moduli give
/// that; a check of what the kernel will receive). Other sections are positive by validation.
pub fn sections(mesh: &Mesh, study: &Study, label: &str) -> Vec<FieldError> {
    let model = crate::study::compile::section_model(&study.material);
    if model.is_isotropic() {
        return Vec::new();
    }
    for qp in &mesh.points {
        let (path, problem) = match model.section(&qp.reference, &crate::model::at_point(qp)) {
            Err(m) => ("/material/direction", m),
            Ok(s) if crate::shell::laminate::stiffness_6(&s).cholesky().is_none() => {
                ("/material/plies", "the laminate's stiffness [A B; B D] is not positive definite".to_string())
            }
            Ok(_) => continue,
        };
        return vec![FieldError::new(path, format!("{problem} at (u, v) = {}{label}", uv_text(qp.uv)))];
    }
    Vec::new()
}

/// Every stimulus field finite at every Gauss point (stretches positive), and the natural
/// strains computable there; `label` says at which parameter value (empty for the start).
pub fn stimulus(mesh: &Mesh, study: &Study, label: &str) -> Vec<FieldError> {
    let Some(spec) = &study.stimulus else { return Vec::new() };
    let mut errors = Vec::new();
    for (path, spec, stretch) in stimulus_fields(spec) {
        let field = match Field::compile(&spec, &study.constants) {
            Ok(f) => f,
            Err(m) => {
                errors.push(FieldError::new(path, format!("{m}{label}")));
                continue;
            }
        };
        for qp in &mesh.points {
            let at = crate::model::at_point(qp);
            let problem = match field.eval(&at) {
                Err(m) => Some(format!("not finite at (u, v) = {}: {m}", uv_text(qp.uv))),
                Ok(v) if stretch && v <= 0.0 => {
                    Some(format!("must be positive (a natural stretch), got {v} at (u, v) = {}", uv_text(qp.uv)))
                }
                Ok(_) => None,
            };
            if let Some(m) = problem {
                errors.push(FieldError::new(path, format!("{m}{label}")));
                break;
            }
        }
    }
    if errors.is_empty() {
        errors.extend(uniform_stretch(spec, study, label));
    }
    if errors.is_empty() {
        errors.extend(naturals(mesh, study, label));
    }
    errors
}

/// The natural stretch of a dielectric or layers stimulus (uniform) must be a positive number.
fn uniform_stretch(spec: &StimulusSpec, study: &Study, label: &str) -> Option<FieldError> {
    let model = crate::study::compile::section_model(&study.material);
    // A laminate's natural strains are checked point by point (`naturals`).
    let section = model.layers()?;
    let (path, lam) = match spec {
        StimulusSpec::Dielectric { voltage, permittivity } => {
            ("/stimulus/voltage", vec![stimulus::dielectric_stretch(section, *voltage, *permittivity)])
        }
        StimulusSpec::Layers { amount: FieldSpec::Number(a), .. } => {
            ("/stimulus/amount", stimulus::equivalent_monolayer(section, *a).0.to_vec())
        }
        _ => return None,
    };
    lam.iter().find(|l| !(**l > 0.0 && l.is_finite())).map(|l| {
        FieldError::new(path, format!("gives the natural stretch {l}, which must be a positive finite number{label}"))
    })
}

/// The natural strains at every Gauss point (what the model builds), finite.
fn naturals(mesh: &Mesh, study: &Study, label: &str) -> Option<FieldError> {
    let section = crate::study::compile::section_model(&study.material);
    let stim = match crate::study::compile::stimulus(study, &section) {
        Ok(s) => s,
        Err(m) => return Some(FieldError::new("/stimulus", format!("{m}{label}"))),
    };
    for qp in &mesh.points {
        let at = crate::model::at_point(qp);
        let problem = match stim.natural(&qp.reference, &at) {
            Err(m) => Some(m),
            Ok(n)
                if !(n.strain.iter().chain(n.bending.iter()).all(|x| x.is_finite()) && n.density_ratio.is_finite()) =>
            {
                Some("the natural strains are not finite (the stimulus overflows)".to_string())
            }
            Ok(_) => None,
        };
        if let Some(m) = problem {
            let path = if m.contains("direction") { "/stimulus/direction" } else { "/stimulus" };
            return Some(FieldError::new(path, format!("{m} at (u, v) = {}{label}", uv_text(qp.uv))));
        }
    }
    None
}

/// The DOFs (`3 I + i`) a displacement support prescribes.
fn displacement_dofs(mesh: &Mesh, study: &Study, at: &str, c: Component) -> Vec<usize> {
    let functions = match Edge::parse(at) {
        Some(edge) => mesh.edge_row(edge, 0),
        None => vec![mesh.corner_function(study.points[at].uv)],
    };
    functions.iter().map(|f| 3 * f + c.index()).collect()
}

/// The study with only the supports `keep` selects.
fn with_supports(study: &Study, keep: impl Fn(usize, &SupportSpec) -> bool) -> Study {
    let mut s = study.clone();
    s.supports = study.supports.iter().enumerate().filter(|(k, sp)| keep(*k, sp)).map(|(_, sp)| sp.clone()).collect();
    s
}

/// Supports that contradict each other: two `displacement` supports prescribing different
/// values to one DOF, a non-zero (or stepped) `displacement` on a DOF another support holds at
/// zero, or on a DOF tied (symmetry, degenerate edge) to one it does not prescribe alike.
pub fn support_conflicts(mesh: &Mesh, study: &Study, stepped: Option<usize>) -> Vec<FieldError> {
    let prescribed: Vec<(usize, f64, Vec<usize>)> = study
        .supports
        .iter()
        .enumerate()
        .filter_map(|(k, s)| match s {
            SupportSpec::Displacement { at, component, value } => {
                Some((k, *value, displacement_dofs(mesh, study, at, *component)))
            }
            _ => None,
        })
        .collect();
    if prescribed.is_empty() {
        return Vec::new();
    }
    let mut errors = Vec::new();
    let mut by_dof: std::collections::HashMap<usize, (usize, f64)> = std::collections::HashMap::new();
    for (k, value, dofs) in &prescribed {
        for d in dofs {
            match by_dof.get(d) {
                Some(&(j, v)) if j != *k && (v != *value || stepped == Some(j) || stepped == Some(*k)) => {
                    errors.push(FieldError::new(
                        format!("/supports/{k}"),
                        format!("prescribes a DOF that /supports/{j} prescribes too, with another value ({v} against {value}); give each DOF one prescribed value"),
                    ));
                    break;
                }
                Some(_) => {}
                None => {
                    by_dof.insert(*d, (*k, *value));
                }
            }
        }
    }
    let others = with_supports(study, |_, s| !matches!(s, SupportSpec::Displacement { .. }));
    let Ok(map) = crate::study::compile::dof_map(mesh, &others, None) else { return errors };
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); map.n_equations];
    for (d, eq) in map.equation.iter().enumerate() {
        if let Some(e) = eq {
            members[*e].push(d);
        }
    }
    for (k, value, dofs) in &prescribed {
        let moving = *value != 0.0 || stepped == Some(*k);
        if !moving {
            continue;
        }
        if let Some(e) = conflict_with_others(mesh, study, (&map, &members), &by_dof, (*k, *value), dofs) {
            errors.push(e);
        }
    }
    errors
}

/// The first conflict of a moving displacement support `k` with the other supports.
fn conflict_with_others(
    mesh: &Mesh,
    study: &Study,
    (map, members): (&DofMap, &[Vec<usize>]),
    by_dof: &std::collections::HashMap<usize, (usize, f64)>,
    (k, value): (usize, f64),
    dofs: &[usize],
) -> Option<FieldError> {
    for &d in dofs {
        match map.equation[d] {
            None => {
                let holder = (0..study.supports.len()).find(|&j| {
                    j != k
                        && !matches!(study.supports[j], SupportSpec::Displacement { .. })
                        && crate::study::compile::dof_map(mesh, &with_supports(study, |i, _| i == j), None)
                            .is_ok_and(|m| m.equation[d].is_none())
                });
                let by = holder.map_or("another support".to_string(), |j| format!("/supports/{j}"));
                return Some(FieldError::new(
                    format!("/supports/{k}"),
                    format!("prescribes a DOF that {by} already holds at 0; remove one of them (or prescribe 0)"),
                ));
            }
            Some(e) => {
                if let Some(&other) =
                    members[e].iter().find(|&&d2| d2 != d && by_dof.get(&d2).is_none_or(|&(_, v)| v != value))
                {
                    return Some(FieldError::new(
                        format!("/supports/{k}"),
                        format!(
                            "prescribes DOF {d} (control point {}, component {}) which a symmetry support or a degenerate edge ties to DOF {other}, which it does not prescribe alike: the tie would be broken",
                            d / 3,
                            ["x", "y", "z"][d % 3]
                        ),
                    ));
                }
            }
        }
    }
    None
}
