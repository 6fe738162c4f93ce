//! Semantic checks of a parsed study; each error names the field path and the reason.

use super::expr::OutputExpr;
use super::json::child;
use super::*;
use std::collections::BTreeSet;

type Errors = Vec<FieldError>;

/// All semantic problems of a study (empty when it is valid). `json` is the document it came
/// from (needed to check the parameter's JSON pointer). Includes the checks of the values the
/// parameter and the critical curve put at their paths (`binding::check_values`).
pub fn validate(s: &Study, json: &serde_json::Value) -> Vec<FieldError> {
    let mut e = validate_fields(s, json);
    super::binding::check_values(s, json, &mut e);
    e
}

/// The checks of every field of the study as it is (without substituting parameter values).
pub(crate) fn validate_fields(s: &Study, json: &serde_json::Value) -> Vec<FieldError> {
    let mut e = Vec::new();
    if s.name.trim().is_empty() {
        e.push(FieldError::new("/name", "must be a non-empty string (used in result files)"));
    }
    check_constants(s, &mut e);
    check_geometry(&s.geometry, &mut e);
    check_discretization(&s.discretization, closed_directions(&s.geometry), &mut e);
    check_material(&s.material, &mut e);
    check_stimulus(s, &mut e);
    check_imperfection(s, &mut e);
    for (name, p) in &s.points {
        for (k, c) in p.uv.iter().enumerate() {
            if !(0.0..=1.0).contains(c) {
                e.push(FieldError::new(
                    format!("{}/uv/{k}", child("/points", name)),
                    format!("must be in [0, 1] (patch parameter), got {c}"),
                ));
            }
        }
    }
    let closed = closed_directions(&s.geometry);
    for (i, sup) in s.supports.iter().enumerate() {
        check_support(s, sup, closed, &format!("/supports/{i}"), &mut e);
    }
    for (i, l) in s.loads.iter().enumerate() {
        check_load(s, l, closed, &format!("/loads/{i}"), &mut e);
    }
    check_parameter(&s.parameter, json, &mut e);
    check_solver(&s.solver, &mut e);
    check_continuation(&s.continuation, &mut e);
    if let Some(c) = &s.critical_curve {
        check_critical_curve(s, c, json, &mut e);
    }
    integer("/stability/eigenvalues", s.stability.eigenvalues, &mut e);
    integer("/stability/linear_buckling", s.stability.linear_buckling, &mut e);
    check_outputs(s, &mut e);
    if let Some(plot) = &s.plot {
        check_plot(s, plot, &mut e);
    }
    e
}

/// Accepted ranges of the study's integer fields (`*` stands for one index) and why, where
/// the reason is not obvious; `usize::MAX` means no upper bound.
const INTEGERS: [(&str, usize, usize, &str); 14] = [
    ("/discretization/degree", 2, 5, " (Kirchhoff–Love needs C¹ fields)"),
    ("/discretization/elements/*", 1, 4096, ""),
    ("/discretization/quadrature", 1, 10, " Gauss points"),
    ("/geometry/degree/*", 1, 10, ""),
    ("/parameter/steps", 1, 100_000, ""),
    ("/solver/max_iterations", 1, usize::MAX, ""),
    ("/solver/max_step_cuts", 0, 40, ""),
    ("/stability/eigenvalues", 0, 50, ""),
    ("/stability/linear_buckling", 0, 50, ""),
    ("/continuation/max_steps", 1, usize::MAX, ""),
    ("/continuation/target_iterations", 1, usize::MAX, ""),
    ("/continuation/branch_depth", 0, usize::MAX, ""),
    ("/continuation/max_branches", 1, usize::MAX, " (without a limit, leave it out)"),
    ("/continuation/branch_at/first", 1, usize::MAX, ""),
];

/// The entry of [`INTEGERS`] for a concrete path.
fn integer_entry(path: &str) -> Option<(usize, usize, &'static str)> {
    let generic: Vec<&str> = path
        .split('/')
        .map(|seg| if !seg.is_empty() && seg.bytes().all(|b| b.is_ascii_digit()) { "*" } else { seg })
        .collect();
    let generic = generic.join("/");
    INTEGERS.iter().find(|(p, ..)| *p == generic).map(|&(_, lo, hi, why)| (lo, hi, why))
}

/// "2 to 5" or "1 or more": the accepted range of the integer at `path`, if it is one.
pub(crate) fn integer_range(path: &str) -> Option<String> {
    integer_entry(path).map(
        |(lo, hi, why)| {
            if hi == usize::MAX {
                format!("{lo} or more{why}")
            } else {
                format!("{lo} to {hi}{why}")
            }
        },
    )
}

/// Checks an integer field against [`INTEGERS`].
fn integer(path: &str, v: usize, e: &mut Errors) -> bool {
    let Some((lo, hi, _)) = integer_entry(path) else { return true };
    let ok = (lo..=hi).contains(&v);
    if !ok {
        let range = integer_range(path).unwrap_or_default();
        e.push(FieldError::new(path, format!("must be {range}, got {v}")));
    }
    ok
}

/// Constant names: identifiers that shadow nothing in expressions.
fn check_constants(s: &Study, e: &mut Errors) {
    for name in s.constants.keys() {
        let reserved = crate::study::expr::BUILTIN_CONSTANTS.contains(&name.as_str())
            || crate::study::expr::POINT_VARS.contains(&name.as_str());
        let ident = name.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_alphanumeric() || c == '_');
        if reserved || !ident {
            e.push(FieldError::new(child("/constants", name), format!(
                "`{name}` cannot name a constant: it must be an identifier (a letter or `_`, then letters, digits, `_`) other than the built-in constants ({}) and the position variables ({})",
                crate::study::expr::BUILTIN_CONSTANTS.join(", "), crate::study::expr::POINT_VARS.join(", "))));
        }
    }
}

/// The critical curve: finite values and a steppable path other than the parameter's.
fn check_critical_curve(s: &Study, c: &CriticalCurveSpec, json: &serde_json::Value, e: &mut Errors) {
    if c.values.is_empty() {
        e.push(FieldError::new("/critical_curve/values", "must be a non-empty list of finite numbers"));
    }
    if c.path == s.parameter.path {
        e.push(FieldError::new(
            "/critical_curve/path",
            format!("must differ from the stepped parameter's path `{}`", s.parameter.path),
        ));
    } else if FIXED_SECTIONS.iter().any(|f| section_of(&c.path) == *f)
        || !json.pointer(&c.path).is_some_and(|v| v.is_number())
    {
        e.push(FieldError::new(
            "/critical_curve/path",
            format!(
                "`{}` must be a JSON pointer to a number in the study outside {} (e.g. /material/thickness)",
                c.path,
                FIXED_SECTIONS.join(", ")
            ),
        ));
    }
}

/// Reference curves: a known output, an expression of `p` that compiles, a finite range.
fn check_plot(s: &Study, plot: &PlotSpec, e: &mut Errors) {
    let alias = s.parameter.path.strip_prefix("/constants/");
    for (i, r) in plot.references.iter().enumerate() {
        let base = format!("/plot/references/{i}");
        if r.label.trim().is_empty() {
            e.push(FieldError::new(format!("{base}/label"), "must not be empty"));
        }
        if !s.outputs.iter().any(|o| o.name == r.y) {
            let names: Vec<&str> = s.outputs.iter().map(|o| o.name.as_str()).collect();
            e.push(FieldError::new(
                format!("{base}/y"),
                format!("`{}` is not an output of the study (outputs: {})", r.y, names.join(", ")),
            ));
        }
        if let Err(msg) = crate::study::expr::ParameterExpr::compile(&r.expression, alias, &s.constants) {
            e.push(FieldError::new(format!("{base}/expression"), msg));
        }
        if let Some([a, b]) = r.range {
            if !(a.is_finite() && b.is_finite() && a < b) {
                e.push(FieldError::new(
                    format!("{base}/range"),
                    format!("must be [from, to] with finite from < to, got [{a}, {b}]"),
                ));
            }
        }
    }
}

/// Which parameter directions of the geometry are closed (periodic).
pub fn closed_directions(g: &GeometrySpec) -> [bool; 2] {
    let full = |deg: f64| (deg - 360.0).abs() < 1e-12;
    match g {
        GeometrySpec::Rectangle { .. } | GeometrySpec::CylindricalPanel { .. } => [false, false],
        GeometrySpec::Cylinder { .. } => [false, true],
        GeometrySpec::Annulus { angle_deg, slit, .. } => [false, full(*angle_deg) && !slit],
        GeometrySpec::SphericalPatch { .. } => [false, false],
        GeometrySpec::SphericalCap { .. }
        | GeometrySpec::Hemisphere { .. }
        | GeometrySpec::SphericalZone { .. }
        | GeometrySpec::Capsule { .. } => [false, true],
        GeometrySpec::BarrelLobe { angle_deg, .. } => [false, full(*angle_deg)],
        GeometrySpec::ControlNet { closed, .. } => *closed,
    }
}

fn positive(v: f64, path: &str, e: &mut Errors) -> bool {
    let ok = v > 0.0 && v.is_finite();
    if !ok {
        e.push(FieldError::new(path, format!("must be a positive finite number, got {v}")));
    }
    ok
}

fn finite(v: f64, path: &str, e: &mut Errors) {
    if !v.is_finite() {
        e.push(FieldError::new(path, format!("must be a finite number, got {v}")));
    }
}

fn angle(v: f64, max: f64, path: &str, e: &mut Errors) {
    if !(v > 0.0 && v <= max) {
        e.push(FieldError::new(path, format!("must be in (0, {max}] degrees, got {v}")));
    }
}

/// A direction vector `[x, y, z]`: finite, non-zero, with a finite length.
fn direction_vector(v: &[f64; 3], path: &str, e: &mut Errors) {
    let length2: f64 = v.iter().map(|x| x * x).sum();
    if !(length2 > 0.0 && length2.is_finite()) {
        e.push(FieldError::new(
            path,
            format!("must be a non-zero vector [x, y, z] of finite length, got [{}, {}, {}]", v[0], v[1], v[2]),
        ));
    }
}

fn check_geometry(g: &GeometrySpec, e: &mut Errors) {
    let p = |f: &str| format!("/geometry/{f}");
    match g {
        GeometrySpec::Rectangle { lx, ly } => {
            positive(*lx, &p("lx"), e);
            positive(*ly, &p("ly"), e);
        }
        GeometrySpec::CylindricalPanel { radius, length, angle_deg, from_deg } => {
            positive(*radius, &p("radius"), e);
            positive(*length, &p("length"), e);
            if let Some(f) = from_deg {
                finite(*f, &p("from_deg"), e);
            }
            if !(*angle_deg > 0.0 && *angle_deg < 360.0) {
                e.push(FieldError::new(
                    p("angle_deg"),
                    format!("must be in (0, 360) degrees (use `cylinder` for a closed tube), got {angle_deg}"),
                ));
            }
        }
        GeometrySpec::Cylinder { radius, length } => {
            positive(*radius, &p("radius"), e);
            positive(*length, &p("length"), e);
        }
        GeometrySpec::Annulus { inner, outer, angle_deg, slit } => {
            positive(*outer, &p("outer"), e);
            if !(*inner >= 0.0 && inner < outer) {
                e.push(FieldError::new(p("inner"), format!("must be in [0, outer) = [0, {outer}), got {inner}")));
            }
            angle(*angle_deg, 360.0, &p("angle_deg"), e);
            if *slit && (*angle_deg - 360.0).abs() >= 1e-12 {
                e.push(FieldError::new(
                    p("slit"),
                    format!("only at angle_deg = 360 (a sector of {angle_deg}° is open already)"),
                ));
            }
        }
        GeometrySpec::SphericalPatch { radius, polar_deg, azimuth_deg } => {
            positive(*radius, &p("radius"), e);
            if !(polar_deg[0] >= 0.0 && polar_deg[0] < polar_deg[1] && polar_deg[1] <= 180.0) {
                e.push(FieldError::new(
                    p("polar_deg"),
                    format!("need 0 <= polar_deg[0] < polar_deg[1] <= 180 degrees, got {polar_deg:?}"),
                ));
            }
            let span = azimuth_deg[1] - azimuth_deg[0];
            if !(azimuth_deg.iter().all(|a| a.is_finite()) && span > 0.0 && span <= 360.0) {
                e.push(FieldError::new(
                    p("azimuth_deg"),
                    format!(
                        "need azimuth_deg[0] < azimuth_deg[1] <= azimuth_deg[0] + 360 degrees, got {azimuth_deg:?}"
                    ),
                ));
            }
        }
        GeometrySpec::SphericalCap { radius, polar_angle_deg } => {
            positive(*radius, &p("radius"), e);
            angle(*polar_angle_deg, 180.0, &p("polar_angle_deg"), e);
        }
        GeometrySpec::Hemisphere { radius } => {
            positive(*radius, &p("radius"), e);
        }
        GeometrySpec::SphericalZone { radius, polar_min_deg, polar_max_deg } => {
            positive(*radius, &p("radius"), e);
            if !(*polar_min_deg > 0.0 && polar_min_deg < polar_max_deg && *polar_max_deg < 180.0) {
                e.push(FieldError::new(
                    p("polar_min_deg"),
                    format!(
                        "need 0 < polar_min_deg < polar_max_deg < 180 degrees, got {polar_min_deg}, {polar_max_deg}"
                    ),
                ));
            }
        }
        GeometrySpec::Capsule { radius, length } => {
            positive(*radius, &p("radius"), e);
            positive(*length, &p("length"), e);
        }
        GeometrySpec::BarrelLobe { radius, length, bulge, angle_deg } => {
            positive(*radius, &p("radius"), e);
            positive(*length, &p("length"), e);
            finite(*bulge, &p("bulge"), e);
            angle(*angle_deg, 360.0, &p("angle_deg"), e);
        }
        GeometrySpec::ControlNet { degree, knots, points, weights, closed } => {
            check_control_net(*degree, knots, points, weights.as_deref(), *closed, e)
        }
    }
}

/// A NURBS control net: degrees, clamped knot vectors, as many points and weights as functions,
/// positive weights, closed seams.
fn check_control_net(
    degree: [usize; 2],
    knots: &[Vec<f64>; 2],
    points: &[[f64; 3]],
    weights: Option<&[f64]>,
    closed: [bool; 2],
    e: &mut Errors,
) {
    let mut n = [0; 2];
    for d in 0..2 {
        if !integer(&format!("/geometry/degree/{d}"), degree[d], e) {
            return;
        }
        if let Err(err) = crate::geometry::spline::BsplineBasis::open(degree[d], knots[d].clone()) {
            e.push(FieldError::new(format!("/geometry/knots/{d}"), format!(
                "{err}; a knot vector of degree p must be non-decreasing with its first and last knots repeated exactly p + 1 times and interior knots at most p times")));
            return;
        }
        n[d] = knots[d].len() - degree[d] - 1;
    }
    let count = n[0] * n[1];
    let sizes = format!("n_u·n_v = {}·{} = {count} (n = knots − degree − 1 per direction)", n[0], n[1]);
    if points.len() != count {
        e.push(FieldError::new("/geometry/points", format!("must hold {sizes} control points, got {}", points.len())));
        return;
    }
    if let Some(w) = weights {
        if w.len() != count {
            e.push(FieldError::new("/geometry/weights", format!("must hold {sizes} weights, got {}", w.len())));
            return;
        }
        let before = e.len();
        for (i, wi) in w.iter().enumerate() {
            positive(*wi, &format!("/geometry/weights/{i}"), e);
        }
        if e.len() > before {
            return;
        }
    }
    let spec = GeometrySpec::ControlNet {
        degree,
        knots: knots.clone(),
        points: points.to_vec(),
        weights: weights.map(<[f64]>::to_vec),
        closed,
    };
    if let Err(err) = crate::model::build_patch(&spec) {
        e.push(seam_error(err, n));
    }
}

/// The control point a geometry error is about (an open seam names its mismatching row entry).
fn seam_error(err: FieldError, n: [usize; 2]) -> FieldError {
    let text = err.message;
    // "direction D is declared closed but its seam is open: ... differ at index L ..."
    let dir = text.strip_prefix("direction ").and_then(|r| r.chars().next()).and_then(|c| c.to_digit(10));
    let index = text.split("differ at index ").nth(1).and_then(|r| r.split_whitespace().next()?.parse::<usize>().ok());
    match (dir, index) {
        (Some(0), Some(l)) => FieldError::new(format!("/geometry/points/{}", n[0] - 1 + n[0] * l), text),
        (Some(1), Some(l)) => FieldError::new(format!("/geometry/points/{}", l + n[0] * (n[1] - 1)), text),
        _ => FieldError::new("/geometry", text),
    }
}

fn check_discretization(d: &DiscretizationSpec, closed: [bool; 2], e: &mut Errors) {
    let degree_ok = integer("/discretization/degree", d.degree, e);
    for (k, n) in d.elements.iter().enumerate() {
        let path = format!("/discretization/elements/{k}");
        if integer(&path, *n, e) && degree_ok && closed[k] && *n < d.degree + 1 {
            e.push(FieldError::new(
                path,
                format!(
                    "direction {k} is closed: its periodic field needs at least degree + 1 = {} elements, got {n}",
                    d.degree + 1
                ),
            ));
        }
    }
    if let Some(q) = d.quadrature {
        integer("/discretization/quadrature", q, e);
    }
}

fn check_material(m: &MaterialSpec, e: &mut Errors) {
    if let Some(surface) = &m.surface {
        return check_surface(m, surface, e);
    }
    if let Some(plies) = &m.plies {
        return check_plies(m, plies, e);
    }
    match m.poisson {
        Some(nu) if nu > -1.0 && nu <= 0.5 => {}
        Some(nu) => e.push(FieldError::new("/material/poisson", format!("must be in (-1, 0.5], got {nu}"))),
        None => e.push(FieldError::new("/material/poisson", "missing: Poisson's ratio in (-1, 0.5] (or give `plies`)")),
    }
    if m.direction.is_some() {
        e.push(FieldError::new(
            "/material/direction",
            "only with `plies` (the direction their angles are measured from)",
        ));
    }
    match (&m.layers, m.young, m.thickness) {
        (None, Some(y), Some(t)) => {
            positive(y, "/material/young", e);
            positive(t, "/material/thickness", e);
        }
        (Some(layers), None, None) => {
            if layers.is_empty() {
                e.push(FieldError::new("/material/layers", "must list at least one layer {\"thickness\", \"young\"}"));
            }
            for (i, l) in layers.iter().enumerate() {
                positive(l.thickness, &format!("/material/layers/{i}/thickness"), e);
                positive(l.young, &format!("/material/layers/{i}/young"), e);
                finite(l.expansion[0], &format!("/material/layers/{i}/expansion/0"), e);
                finite(l.expansion[1], &format!("/material/layers/{i}/expansion/1"), e);
            }
        }
        _ => e.push(FieldError::new(
            "/material",
            "give either `young` and `thickness` (homogeneous section), `layers` (multilayer) or `plies` (laminate), one of them",
        )),
    }
}

/// An error `why` at each of the material's `fields` that is given (the fields of the other
/// section kinds, beside plies or a surface material).
fn exclusive(m: &MaterialSpec, fields: &[&str], why: &str, e: &mut Errors) {
    let given = |name: &str| match name {
        "poisson" => m.poisson.is_some(),
        "young" => m.young.is_some(),
        "thickness" => m.thickness.is_some(),
        "layers" => m.layers.is_some(),
        "plies" => m.plies.is_some(),
        "direction" => m.direction.is_some(),
        other => unreachable!("no material field `{other}`"),
    };
    for name in fields.iter().filter(|n| given(n)) {
        e.push(FieldError::new(format!("/material/{name}"), why));
    }
}

/// A surface material: nothing of the other section kinds beside it, κ > 0, κ_G finite, at most
/// one of c₀ and c_S, and one pair of stretching moduli that is positive definite.
fn check_surface(m: &MaterialSpec, f: &crate::study::SurfaceSpec, e: &mut Errors) {
    let why = "not with `surface`: a surface material gives two-dimensional moduli (bending, gaussian, area and shear or young and poisson)";
    exclusive(m, &["poisson", "young", "thickness", "layers", "plies", "direction"], why, e);
    let path = |f: &str| format!("/material/surface/{f}");
    positive(f.bending, &path("bending"), e);
    finite(f.gaussian, &path("gaussian"), e);
    match (f.spontaneous_curvature, f.sphere_curvature) {
        (Some(_), Some(_)) => e.push(FieldError::new(
            path("sphere_curvature"),
            "give either `spontaneous_curvature` (c₀) or `sphere_curvature` (c_S, converted to c₀ = c_S(1 + κ_G/2κ)), not both",
        )),
        (Some(c), None) => finite(c, &path("spontaneous_curvature"), e),
        (None, Some(c)) => finite(c, &path("sphere_curvature"), e),
        (None, None) => {}
    }
    match (f.area, f.shear, f.young, f.poisson) {
        (Some(a), Some(s), None, None) => {
            positive(a, &path("area"), e);
            positive(s, &path("shear"), e);
        }
        (None, None, Some(y), Some(nu)) => {
            positive(y, &path("young"), e);
            if !(nu > -1.0 && nu < 1.0) {
                e.push(FieldError::new(path("poisson"), format!("must be in (-1, 1) (two-dimensional), got {nu}")));
            }
        }
        _ => e.push(FieldError::new(
            path("area"),
            "give the stretching moduli as `area` and `shear` (N/m) or as `young` (N/m) and `poisson`, one pair",
        )),
    }
}

/// A laminate: nothing of the other section kinds beside it, every ply's moduli positive and
/// its Poisson's ratio admissible (ν₁₂ν₂₁ < 1, i.e. ν₁₂² < E₁/E₂), angles and expansions finite.
fn check_plies(m: &MaterialSpec, plies: &[crate::study::PlySpec], e: &mut Errors) {
    let why = "not with `plies`: each ply gives its own thickness, moduli and Poisson's ratio";
    exclusive(m, &["poisson", "young", "thickness", "layers"], why, e);
    if plies.is_empty() {
        e.push(FieldError::new("/material/plies", "must list at least one ply"));
    }
    if let Some(d) = &m.direction {
        // The material's fields know no study constants (the section is built from the material alone).
        check_direction(d, &Default::default(), "/material/direction", e);
    }
    for (i, p) in plies.iter().enumerate() {
        let path = |f: &str| format!("/material/plies/{i}/{f}");
        for (f, v) in
            [("thickness", p.thickness), ("young_1", p.young_1), ("young_2", p.young_2), ("shear_12", p.shear_12)]
        {
            positive(v, &path(f), e);
        }
        let limit = (p.young_1 / p.young_2).sqrt();
        if !(p.poisson_12.abs() < limit) {
            e.push(FieldError::new(
                path("poisson_12"),
                format!("must satisfy |ν₁₂| < √(E₁/E₂) = {limit} (ν₁₂ν₂₁ < 1), got {}", p.poisson_12),
            ));
        }
        finite(p.angle_deg, &path("angle_deg"), e);
        finite(p.expansion[0], &path("expansion/0"), e);
        finite(p.expansion[1], &path("expansion/1"), e);
        finite(p.curvature[0], &path("curvature/0"), e);
        finite(p.curvature[1], &path("curvature/1"), e);
    }
}

/// A scalar field compiles; one that does not depend on position must evaluate to a finite
/// number (`1/0`, `sqrt(-1)` in constants only).
fn check_field(f: &FieldSpec, s: &Study, path: &str, e: &mut Errors) -> Option<crate::study::expr::Field> {
    match crate::study::expr::Field::compile(f, &s.constants) {
        Err(msg) => {
            e.push(FieldError::new(path, msg));
            None
        }
        Ok(field) => {
            if let Err(msg) = constant_value(&field) {
                e.push(FieldError::new(path, msg));
                return None;
            }
            Some(field)
        }
    }
}

/// The value of a position-independent field, or why it has none.
fn constant_value(field: &crate::study::expr::Field) -> Result<Option<f64>, String> {
    if !field.is_constant() {
        return Ok(None);
    }
    let text = match field {
        crate::study::expr::Field::Constant(_) => None,
        crate::study::expr::Field::Expr { text, .. } => Some(text.as_str()),
    };
    match field.eval(&crate::study::expr::PointVars::new([0.0; 3], [0.0; 2])) {
        Ok(v) => Ok(Some(v)),
        Err(_) => Err(match text {
            Some(t) => format!("expression \"{t}\" is not a finite number with the study's constants: it must evaluate to a finite number"),
            None => "must be a finite number".into(),
        }),
    }
}

/// A direction; an angle's field compiles with `constants` and is finite where it is constant.
fn check_direction(d: &DirectionSpec, constants: &std::collections::BTreeMap<String, f64>, path: &str, e: &mut Errors) {
    match d {
        DirectionSpec::Parameter(p) if p == "u" || p == "v" => {}
        DirectionSpec::Parameter(p) => e.push(FieldError::new(
            path,
            format!("must be \"u\", \"v\", a vector [x, y, z] or {{\"from\", \"angle_deg\"}}, got \"{p}\""),
        )),
        DirectionSpec::Vector(v) => direction_vector(v, path, e),
        DirectionSpec::Angle { angle_deg, .. } => {
            let path = format!("{path}/angle_deg");
            match crate::study::expr::Field::compile(angle_deg, constants) {
                Err(msg) => e.push(FieldError::new(path, msg)),
                Ok(f) => {
                    if let Err(msg) = constant_value(&f) {
                        e.push(FieldError::new(path, msg));
                    }
                }
            }
        }
    }
}

fn check_density(d: &DensitySpec, s: &Study, path: &str, e: &mut Errors) {
    match d {
        DensitySpec::Named(n) if n == "one" || n == "growth" => {}
        DensitySpec::Named(n) => {
            let mut inner = Vec::new();
            check_field(&FieldSpec::Expr(n.clone()), s, path, &mut inner);
            for err in inner {
                e.push(FieldError::new(
                    path,
                    format!("must be \"one\", \"growth\", a number or an expression: {}", err.message),
                ));
            }
        }
        DensitySpec::Field(f) => {
            check_field(f, s, path, e);
        }
    }
}

/// An imperfection's amplitude is finite and its shape compiles (a mode file is read, and its
/// size checked against the discretization, when the mesh is built: admission).
fn check_imperfection(s: &Study, e: &mut Errors) {
    match &s.imperfection {
        None => {}
        Some(crate::study::ImperfectionSpec::Mode { file, amplitude }) => {
            finite(*amplitude, "/imperfection/amplitude", e);
            if file.is_empty() {
                e.push(FieldError::new("/imperfection/file", "must name a mode file (modes/event_K.json of a run)"));
            }
        }
        Some(crate::study::ImperfectionSpec::Normal { shape, amplitude }) => {
            finite(*amplitude, "/imperfection/amplitude", e);
            check_field(shape, s, "/imperfection/shape", e);
        }
    }
}

fn check_stimulus(s: &Study, e: &mut Errors) {
    let p = |f: &str| format!("/stimulus/{f}");
    match &s.stimulus {
        None => {}
        Some(StimulusSpec::Isotropic { stretch, curvature, density_ratio }) => {
            check_field(stretch, s, &p("stretch"), e);
            check_field(curvature, s, &p("curvature"), e);
            check_density(density_ratio, s, &p("density_ratio"), e);
        }
        Some(StimulusSpec::Orthotropic { direction, stretch, curvature, density_ratio }) => {
            check_direction(direction, &s.constants, &p("direction"), e);
            for k in 0..2 {
                check_field(&stretch[k], s, &p(&format!("stretch/{k}")), e);
                check_field(&curvature[k], s, &p(&format!("curvature/{k}")), e);
            }
            check_density(density_ratio, s, &p("density_ratio"), e);
        }
        Some(StimulusSpec::Layers { direction, amount }) => {
            match (direction, s.material.plies.is_some()) {
                (Some(d), false) => check_direction(d, &s.constants, &p("direction"), e),
                (None, false) => e.push(FieldError::new(
                    p("direction"),
                    "missing: the direction d₁ of the layers' expansions (\"u\", \"v\" or a vector)",
                )),
                (Some(_), true) => e.push(FieldError::new(
                    p("direction"),
                    "not with `material.plies`: each ply's expansion is along its own fibre (material.direction + angle_deg)",
                )),
                (None, true) => {}
            }
            if let Some(f) = check_field(amount, s, &p("amount"), e) {
                if !f.is_constant() {
                    e.push(FieldError::new(
                        p("amount"),
                        "must be a number or an expression of the study's constants only (a `layers` stimulus is uniform)",
                    ));
                }
            }
            if s.material.layers.is_none() && s.material.plies.is_none() {
                e.push(FieldError::new(
                    "/stimulus/type",
                    "a `layers` stimulus needs `material.layers` or `material.plies` with expansions",
                ));
            }
        }
        Some(StimulusSpec::Fibres { families, density_ratio }) => {
            if families.is_empty() {
                e.push(FieldError::new(p("families"), "must list at least one family {\"direction\", \"stretch\"}"));
            }
            for (k, f) in families.iter().enumerate() {
                check_direction(&f.direction, &s.constants, &p(&format!("families/{k}/direction")), e);
                check_field(&f.stretch, s, &p(&format!("families/{k}/stretch")), e);
            }
            check_density(density_ratio, s, &p("density_ratio"), e);
        }
        Some(StimulusSpec::Tensor { direction, metric, curvature, density_ratio }) => {
            if let Some(d) = direction {
                check_direction(d, &s.constants, &p("direction"), e);
            }
            for k in 0..3 {
                check_field(&metric[k], s, &p(&format!("metric/{k}")), e);
                check_field(&curvature[k], s, &p(&format!("curvature/{k}")), e);
            }
            check_density(density_ratio, s, &p("density_ratio"), e);
        }
        Some(StimulusSpec::Dielectric { voltage, permittivity }) => {
            finite(*voltage, &p("voltage"), e);
            positive(*permittivity, &p("permittivity"), e);
            if s.material.layers.is_some() || s.material.plies.is_some() || s.material.surface.is_some() {
                e.push(FieldError::new(
                    "/stimulus/type",
                    "a `dielectric` stimulus needs a homogeneous material (young, thickness), not layers, plies or a surface material",
                ));
            }
        }
    }
    if s.material.surface.is_some() {
        check_no_natural_curvature(s, e);
    }
}

/// A surface material bends toward its spontaneous curvature: a stimulus's natural curvature
/// would have no stiffness to act on (its Koiter bending D is zero), so it must be zero.
fn check_no_natural_curvature(s: &Study, e: &mut Errors) {
    let fields: Vec<(String, &FieldSpec)> = match &s.stimulus {
        Some(StimulusSpec::Isotropic { curvature, .. }) => vec![("curvature".into(), curvature)],
        Some(StimulusSpec::Orthotropic { curvature, .. }) => {
            curvature.iter().enumerate().map(|(k, c)| (format!("curvature/{k}"), c)).collect()
        }
        Some(StimulusSpec::Tensor { curvature, .. }) => {
            curvature.iter().enumerate().map(|(k, c)| (format!("curvature/{k}"), c)).collect()
        }
        _ => Vec::new(),
    };
    for (name, f) in fields {
        if *f != FieldSpec::Number(0.0) {
            e.push(FieldError::new(
                format!("/stimulus/{name}"),
                "must be 0 with `material.surface`: a surface material bends toward its `spontaneous_curvature` (Helfrich), which takes the natural curvature",
            ));
        }
    }
}

/// Edge names of a patch with the given closed directions.
pub fn edge_exists(at: &str, closed: [bool; 2]) -> Option<bool> {
    match at {
        "u0" | "u1" => Some(!closed[0]),
        "v0" | "v1" => Some(!closed[1]),
        _ => None,
    }
}

/// Checks that `at` names an existing edge or point; returns Some(true) for an edge.
fn check_at(s: &Study, at: &str, closed: [bool; 2], path: &str, e: &mut Errors) -> Option<bool> {
    match edge_exists(at, closed) {
        Some(true) => Some(true),
        Some(false) => {
            e.push(FieldError::new(
                path,
                format!(
                    "edge `{at}` does not exist: that direction of the geometry is closed (open edges: {})",
                    open_edges(closed)
                ),
            ));
            None
        }
        None if s.points.contains_key(at) => Some(false),
        None => {
            e.push(FieldError::new(
                path,
                format!("`{at}` is neither an edge ({}) nor a point in `points`", open_edges(closed)),
            ));
            None
        }
    }
}

/// The edges a patch with these closed directions has, for messages.
fn open_edges(closed: [bool; 2]) -> String {
    let edges: Vec<&str> =
        ["u0", "u1", "v0", "v1"].into_iter().filter(|e| edge_exists(e, closed) == Some(true)).collect();
    if edges.is_empty() {
        "none".into()
    } else {
        edges.join(", ")
    }
}

fn check_support(s: &Study, sup: &SupportSpec, closed: [bool; 2], base: &str, e: &mut Errors) {
    let path = format!("{base}/at");
    let Some(is_edge) = check_at(s, sup.at(), closed, &path, e) else { return };
    let components = |c: &[Component], e: &mut Errors| {
        if c.is_empty() {
            e.push(FieldError::new(format!("{base}/components"), "must list at least one of \"x\", \"y\", \"z\""));
        }
    };
    if let SupportSpec::Spring { stiffness, components: c, .. } = sup {
        if is_edge {
            e.push(FieldError::new(path, "must be a named point (in `points`): a spring acts at a point, not an edge"));
        }
        positive(*stiffness, &format!("{base}/stiffness"), e);
        components(c, e);
        return;
    }
    if !is_edge {
        check_point_support(s, sup, closed, base, e);
    }
    if let SupportSpec::Fixed { components: c, .. } = sup {
        components(c, e);
    }
    if let SupportSpec::Displacement { value, .. } = sup {
        finite(*value, &format!("{base}/value"), e);
    }
}

/// A support at a named point: fixed anywhere (at a corner a control point interpolates; elsewhere
/// the held combination of the DOFs there eliminates one of them), a prescribed displacement at
/// a corner only, and free.
fn check_point_support(s: &Study, sup: &SupportSpec, closed: [bool; 2], base: &str, e: &mut Errors) {
    match sup {
        SupportSpec::Fixed { .. } | SupportSpec::Free { .. } => {}
        SupportSpec::Displacement { .. } => {
            let uv = s.points[sup.at()].uv;
            if !crate::geometry::is_corner(uv, closed) {
                e.push(FieldError::new(format!("{base}/at"), format!(
                    "a prescribed displacement at a point needs a control point there: only patch corners (u, v in {{0, 1}} on open directions) qualify, `{}` is at {:?} (`fixed` holds zero anywhere)",
                    sup.at(), uv)));
            }
        }
        _ => e.push(FieldError::new(
            format!("{base}/at"),
            format!(
                "must be an edge ({}): clamped, pinned and symmetry supports act on edges, not points (`fixed` holds a point)",
                open_edges(closed)
            ),
        )),
    }
}

fn check_load(s: &Study, l: &LoadSpec, closed: [bool; 2], base: &str, e: &mut Errors) {
    let finite3 = |v: &[f64; 3], f: &str, e: &mut Errors| {
        for (k, x) in v.iter().enumerate() {
            finite(*x, &format!("{base}/{f}/{k}"), e);
        }
    };
    let at = format!("{base}/at");
    let edge_only = |found: Option<bool>, what: &str, e: &mut Errors| {
        if found == Some(false) {
            e.push(FieldError::new(&at, format!("must be an edge ({}) for {what}", open_edges(closed))));
        }
    };
    match l {
        LoadSpec::PointForce { at: name, force } => {
            if check_at(s, name, closed, &at, e) == Some(true) {
                e.push(FieldError::new(&at, "must be a named point (in `points`) for a point force, not an edge"));
            }
            finite3(force, "force", e);
        }
        LoadSpec::SurfaceLoad { traction } => finite3(traction, "traction", e),
        LoadSpec::Pressure { value, closed_by } => {
            finite(*value, &format!("{base}/value"), e);
            if let Some(crate::study::ClosureSpec::Point(x0)) = closed_by {
                x0.iter().enumerate().for_each(|(k, x)| finite(*x, &format!("{base}/closed_by/{k}"), e));
            }
        }
        LoadSpec::EdgeForce { at: name, force } => {
            edge_only(check_at(s, name, closed, &at, e), "an edge force", e);
            finite3(force, "force", e);
        }
        LoadSpec::EdgeMoment { at: name, moment, axis } => {
            edge_only(check_at(s, name, closed, &at, e), "an edge moment", e);
            finite(*moment, &format!("{base}/moment"), e);
            direction_vector(axis, &format!("{base}/axis"), e);
        }
        LoadSpec::Volume { ratio, origin } => {
            finite(*ratio, &format!("{base}/ratio"), e);
            if let Some(x0) = origin {
                finite3(x0, "origin", e);
            }
            let (volumes, pressures) = s.loads.iter().fold((0, 0), |(v, p), l| match l {
                LoadSpec::Volume { .. } => (v + 1, p),
                LoadSpec::Pressure { .. } => (v, p + 1),
                _ => (v, p),
            });
            if volumes > 1 || pressures > 0 {
                e.push(FieldError::new(
                    format!("{base}/type"),
                    "one volume control and no pressure load beside it: the pressure is the volume's Lagrange multiplier (the `pressure` output)",
                ));
            }
        }
    }
}

/// Study sections whose numbers cannot be the stepped parameter (they fix the discretization).
const FIXED_SECTIONS: [&str; 6] = ["/geometry", "/discretization", "/points", "/parameter", "/solver", "/outputs"];

/// The first segment of a pointer (`/material/young` → `/material`).
fn section_of(pointer: &str) -> &str {
    match pointer.get(1..).and_then(|r| r.find('/')) {
        Some(i) => &pointer[..i + 1],
        None => pointer,
    }
}

fn check_parameter(p: &ParameterSpec, json: &serde_json::Value, e: &mut Errors) {
    if p.name.trim().is_empty() {
        e.push(FieldError::new("/parameter/name", "must be a non-empty string (shown in results and plots)"));
    }
    finite(p.start, "/parameter/start", e);
    finite(p.end, "/parameter/end", e);
    for (i, t) in p.targets.iter().enumerate() {
        finite(*t, &format!("/parameter/targets/{i}"), e);
    }
    let (lo, hi) = (p.min.unwrap_or(p.start.min(p.end)), p.max.unwrap_or(p.start.max(p.end)));
    if !(lo <= p.start.min(p.end) && hi >= p.start.max(p.end)) {
        let at = if lo > p.start.min(p.end) { "/parameter/min" } else { "/parameter/max" };
        e.push(FieldError::new(
            at,
            format!("[min, max] = [{lo}, {hi}] must contain start and end ({}, {})", p.start, p.end),
        ));
    }
    if p.start == p.end {
        e.push(FieldError::new("/parameter/end", format!("must differ from start ({})", p.start)));
    }
    integer("/parameter/steps", p.steps, e);
    if p.path == "load_factor" {
        return;
    }
    let steppable = format!(
        "\"load_factor\" or a JSON pointer to a number in the study outside {} (e.g. /material/thickness, /constants/k, /loads/0/value)",
        FIXED_SECTIONS.join(", ")
    );
    if FIXED_SECTIONS.contains(&section_of(&p.path)) {
        e.push(FieldError::new(
            "/parameter/path",
            format!("`{}` fixes the discretization and cannot be stepped; must be {steppable}", p.path),
        ));
    } else if p.path.starts_with("/supports/") && !p.path.ends_with("/value") {
        e.push(FieldError::new(
            "/parameter/path",
            format!("`{}`: only a support's `value` (/supports/N/value) can be stepped", p.path),
        ));
    } else {
        match json.pointer(&p.path) {
            Some(v) if v.is_number() => {}
            Some(_) => e.push(FieldError::new(
                "/parameter/path",
                format!("`{}` is not a number in the study; must be {steppable}", p.path),
            )),
            None => e.push(FieldError::new(
                "/parameter/path",
                format!("`{}` does not exist in the study; must be {steppable}", p.path),
            )),
        }
    }
}

fn check_solver(s: &SolverSpec, e: &mut Errors) {
    if !(s.tolerance > 0.0 && s.tolerance <= 1e-2) {
        e.push(FieldError::new("/solver/tolerance", format!("must be in (0, 1e-2], got {}", s.tolerance)));
    }
    integer("/solver/max_iterations", s.max_iterations, e);
    integer("/solver/max_step_cuts", s.max_step_cuts, e);
}

fn check_continuation(c: &ContinuationSpec, e: &mut Errors) {
    for (name, v) in [
        ("ds", c.ds),
        ("ds_min", c.ds_min),
        ("ds_max", c.ds_max),
        ("max_arclength", c.max_arclength),
        ("scale", c.scale),
    ] {
        if let Some(v) = v {
            positive(v, &format!("/continuation/{name}"), e);
        }
    }
    if let (Some(a), Some(b)) = (c.ds_min, c.ds_max) {
        if a > b {
            e.push(FieldError::new("/continuation/ds_min", format!("must not exceed ds_max = {b}, got {a}")));
        }
    }
    for (name, v) in [("max_steps", c.max_steps), ("target_iterations", c.target_iterations)] {
        if let Some(v) = v {
            integer(&format!("/continuation/{name}"), v, e);
        }
    }
    check_branching(c, e);
    if let Some(kinds) = &c.locate {
        let unique: BTreeSet<_> = kinds.iter().collect();
        if unique.len() < kinds.len() {
            e.push(FieldError::new(
                "/continuation/locate",
                "must name each kind (\"fold\", \"bifurcation\") at most once",
            ));
        }
        let switching = c.branch_depth.unwrap_or(0) >= 1;
        if switching && !kinds.contains(&CriticalKind::Bifurcation) {
            e.push(FieldError::new(
                "/continuation/locate",
                "must include \"bifurcation\" while /continuation/branch_depth ≥ 1 (branches leave from located bifurcations)",
            ));
        }
    }
}

/// The branch selection: only with branch switching on, and meaningful values.
fn check_branching(c: &ContinuationSpec, e: &mut Errors) {
    let switching = c.branch_depth.unwrap_or(0) >= 1;
    for (field, given) in [("branch_at", c.branch_at.is_some()), ("max_branches", c.max_branches.is_some())] {
        if given && !switching {
            e.push(FieldError::new(
                format!("/continuation/{field}"),
                "has no effect without branch switching: set /continuation/branch_depth to 1 or more",
            ));
        }
    }
    if let Some(m) = c.max_branches {
        integer("/continuation/max_branches", m, e);
    }
    let Some(sel) = &c.branch_at else { return };
    if let Some(k) = sel.first {
        integer("/continuation/branch_at/first", k, e);
    }
    if let Some(list) = &sel.bifurcations {
        let unique: BTreeSet<_> = list.iter().collect();
        if list.is_empty() || unique.len() < list.len() {
            e.push(FieldError::new(
                "/continuation/branch_at/bifurcations",
                "must be a non-empty list of distinct indices (0 = a branch's first located bifurcation)",
            ));
        }
    }
    if let Some([lo, hi]) = sel.parameter_range {
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            e.push(FieldError::new(
                "/continuation/branch_at/parameter_range",
                format!("must be [min, max] with finite min ≤ max (the parameter's units), got [{lo}, {hi}]"),
            ));
        }
    }
}

fn check_outputs(s: &Study, e: &mut Errors) {
    let mut names = BTreeSet::new();
    for (i, o) in s.outputs.iter().enumerate() {
        let base = format!("/outputs/{i}");
        if o.name.trim().is_empty() || !names.insert(o.name.clone()) {
            e.push(FieldError::new(
                format!("{base}/name"),
                format!("must be a non-empty name used by no other output, got \"{}\"", o.name),
            ));
        }
        let known: Vec<&str> = s.points.keys().map(String::as_str).collect();
        let mut point = |at: &str, f: &str| {
            if !s.points.contains_key(at) {
                e.push(FieldError::new(
                    format!("{base}/{f}"),
                    format!("unknown point `{at}` (define it in `points`; defined: {})", list_or_none(&known)),
                ));
            }
        };
        match &o.kind {
            OutputKind::Displacement { at, component, direction } => {
                point(at, "at");
                component_or_direction(component.is_some(), direction.as_ref(), &base, e);
            }
            OutputKind::Position { at, .. } => point(at, "at"),
            OutputKind::Distance { between } => {
                point(&between[0], "between/0");
                point(&between[1], "between/1");
            }
            OutputKind::SectionRotation { between, axis } => {
                point(&between[0], "between/0");
                point(&between[1], "between/1");
                direction_vector(axis, &format!("{base}/axis"), e);
            }
            OutputKind::Reaction { at, component, direction } => {
                if edge_exists(at, [false; 2]).is_none() {
                    point(at, "at");
                }
                reaction_place(s, at, &base, e);
                component_or_direction(component.is_some(), direction.as_ref(), &base, e);
            }
            OutputKind::ReactionMoment { at, about, axis } => {
                if edge_exists(at, [false; 2]).is_none() {
                    point(at, "at");
                }
                reaction_place(s, at, &base, e);
                about.iter().enumerate().for_each(|(k, x)| finite(*x, &format!("{base}/about/{k}"), e));
                direction_vector(axis, &format!("{base}/axis"), e);
            }
            OutputKind::Expression { value } => {
                let outputs = s.measured_outputs();
                if let Err(msg) = OutputExpr::compile(value, &outputs, s.parameter_alias(), &s.constants) {
                    e.push(FieldError::new(format!("{base}/value"), msg));
                }
            }
            _ => {}
        }
    }
}

/// Exactly one of a `component` and a (non-zero) `direction`.
fn component_or_direction(component: bool, direction: Option<&[f64; 3]>, base: &str, e: &mut Errors) {
    if component == direction.is_some() {
        e.push(FieldError::new(
            base,
            "give exactly one of `component` (\"x\", \"y\", \"z\") and `direction` ([x, y, z])",
        ));
    }
    if let Some(d) = direction {
        direction_vector(d, &format!("{base}/direction"), e);
    }
}

/// A reaction's place: an edge the patch has, or a named point at a patch corner (an unknown
/// point is reported by the caller).
fn reaction_place(s: &Study, at: &str, base: &str, e: &mut Errors) {
    let closed = crate::model::build_patch(&s.geometry).map(|p| p.closed).unwrap_or([false; 2]);
    let problem = match (edge_exists(at, closed), s.points.get(at)) {
        (Some(false), _) => Some(format!("the patch is closed there: `{at}` is not an edge")),
        (None, Some(p)) if !crate::geometry::is_corner(p.uv, closed) && !fixed_at(s, at) => Some(format!(
            "a reaction at a point needs a patch corner (u, v in {{0, 1}} on open directions) or a `fixed` support at the point, `{at}` is at {:?}",
            p.uv
        )),
        _ => None,
    };
    if let Some(m) = problem {
        e.push(FieldError::new(format!("{base}/at"), m));
    }
}

/// Whether a `fixed` support holds the named point `at`.
fn fixed_at(s: &Study, at: &str) -> bool {
    s.supports.iter().any(|sup| matches!(sup, SupportSpec::Fixed { at: a, .. } if a == at))
}

fn list_or_none(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}
