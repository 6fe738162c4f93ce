//! Exact NURBS constructors of the shell reference surfaces.
//!
//! Every patch has the parameter domain \[0,1\]^2. Circular arcs are rational quadratics split
//! into equal spans of at most 90° joined by double knots (C^0 in the knot vector, but the
//! parameterization is C^1 there and the surface smooth); the displacement field uses its own
//! C^{p-1} basis whose element boundaries contain these breakpoints ([`Patch::breakpoints`]).
//! Lengths are in the caller's unit, angles in radians.

pub mod arc_length;
pub mod curve;
pub mod imperfection;
pub mod mesh;
pub mod pole;
pub mod quadrature;
pub mod spline;

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::geometry::arc_length::ArcLength;
use crate::geometry::curve::PlaneCurve;
use crate::geometry::spline::{NurbsSurface, SplineError, SurfaceDerivs};
use crate::shell::V3;

/// A reference surface patch: exact NURBS geometry on \[0,1\]^2 plus which directions are
/// closed (seam at 0 == 1). A closed direction's parameter is the arc length of its middle
/// isoline ([`arc_length`]; the azimuth over 2π on a surface of revolution), not the NURBS
/// parameter: evaluate through [`Patch::eval`] and [`Patch::eval_derivs`].
#[derive(Clone, Debug)]
pub struct Patch {
    /// The exact geometry, NURBS parameter domain \[0,1\]^2.
    pub surface: NurbsSurface,
    /// `closed[d]`: the surface is periodic in direction d, x(..0..) == x(..1..).
    pub closed: [bool; 2],
    /// The arc-length parameter of each closed direction.
    arc: [Option<ArcLength>; 2],
}

impl Patch {
    /// The patch of `surface` with the directions `closed` closed.
    pub fn new(surface: NurbsSurface, closed: [bool; 2]) -> Self {
        let arc = [0, 1].map(|d| closed[d].then(|| ArcLength::new(&surface, d)));
        Patch { surface, closed, arc }
    }

    /// Geometry breakpoints per direction in the patch's parameters (the field mesh must
    /// contain them).
    pub fn breakpoints(&self, dir: usize) -> Vec<f64> {
        let b = self.surface.breakpoints(dir);
        match &self.arc[dir] {
            Some(a) => {
                // Equal arcs keep their joints where the NURBS has them (to round-off).
                let snap = |t: f64, s: f64| if (s - t).abs() <= 1e-13 { t } else { s };
                let mut s: Vec<f64> = b.iter().map(|t| snap(*t, a.forward(&self.surface, *t))).collect();
                (s[0], *s.last_mut().expect("breakpoints")) = (0.0, 1.0);
                s
            }
            None => b,
        }
    }

    /// The NURBS parameter t of patch parameter `s` in direction `dir`, with dt/ds and d²t/ds².
    pub fn parameter_map(&self, dir: usize, s: f64) -> [f64; 3] {
        match &self.arc[dir] {
            Some(a) => a.inverse(&self.surface, s),
            None => [s, 1.0, 0.0],
        }
    }

    fn nurbs_parameters(&self, uv: [f64; 2]) -> [[f64; 3]; 2] {
        [0, 1].map(|d| self.parameter_map(d, uv[d]))
    }

    /// Position at patch parameters (u, v), m.
    pub fn eval(&self, u: f64, v: f64) -> V3 {
        let [tu, tv] = self.nurbs_parameters([u, v]);
        self.surface.eval(tu[0], tv[0])
    }

    /// Position and first and second derivatives in the patch parameters at (u, v).
    pub fn eval_derivs(&self, u: f64, v: f64) -> SurfaceDerivs {
        self.eval_derivs_mapped(self.nurbs_parameters([u, v]))
    }

    /// [`Patch::eval_derivs`] at the parameter maps `[tu, tv]` ([`Patch::parameter_map`]).
    pub fn eval_derivs_mapped(&self, [tu, tv]: [[f64; 3]; 2]) -> SurfaceDerivs {
        let mut d = self.surface.eval_derivs(tu[0], tv[0]);
        if self.arc[0].is_some() {
            d = arc_length::chain(d, 0, tu);
        }
        if self.arc[1].is_some() {
            d = arc_length::chain(d, 1, tv);
        }
        d
    }
}

/// Errors of the geometry constructors; each names the bad argument and why.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// A scalar argument is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    InvalidArgument {
        /// Argument name as in the constructor's signature.
        name: &'static str,
        /// The requirement it violates, e.g. "finite and > 0".
        requirement: &'static str,
        /// The value given.
        value: f64,
    },
    /// A direction declared closed whose first and last control-point rows do not coincide.
    #[error(
        "direction {dir} is declared closed but its seam is open: control-point rows {first_row} and \
         {last_row} (index along direction {dir}) differ at index {index} along the other direction: \
         {first:?} vs {last:?} (distance {distance:e})"
    )]
    OpenSeam {
        /// The closed direction (0 = u, 1 = v).
        dir: usize,
        /// Index of the first row (always 0).
        first_row: usize,
        /// Index of the last row (n - 1).
        last_row: usize,
        /// Position along the other direction of the first mismatching point.
        index: usize,
        /// The point in the first row.
        first: [f64; 3],
        /// The point in the last row.
        last: [f64; 3],
        /// Their distance.
        distance: f64,
    },
    /// The control net itself is invalid.
    #[error("invalid control net: {0}")]
    Spline(#[from] SplineError),
}

/// Check `value` is finite and satisfies `ok`, else name it.
fn check(name: &'static str, value: f64, requirement: &'static str, ok: bool) -> Result<(), GeometryError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(GeometryError::InvalidArgument { name, requirement, value })
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), GeometryError> {
    check(name, value, "finite and > 0", value > 0.0)
}

/// Tensor product, u along `a`, v along `b`: P_ij = f(a_i, b_j), w_ij = w_i w_j. Exact for maps
/// of the form used here (one factor scaling the other: surfaces of revolution, products).
fn tensor(a: &PlaneCurve, b: &PlaneCurve, f: impl Fn([f64; 2], [f64; 2]) -> [f64; 3]) -> NurbsSurface {
    let mut points = Vec::with_capacity(a.pts.len() * b.pts.len());
    let mut weights = Vec::with_capacity(points.capacity());
    for (pb, wb) in b.pts.iter().zip(&b.weights) {
        for (pa, wa) in a.pts.iter().zip(&a.weights) {
            points.push(f(*pa, *pb));
            weights.push(wa * wb);
        }
    }
    NurbsSurface::new([a.degree, b.degree], [a.knots.clone(), b.knots.clone()], points, weights)
        .expect("geometry constructors build valid nets")
}

/// Whether parameters `uv` are a corner of a patch closed in the directions `closed` (each 0
/// or 1 on an open direction): where a control point interpolates.
pub fn is_corner(uv: [f64; 2], closed: [bool; 2]) -> bool {
    (0..2).all(|k| !closed[k] && (uv[k] == 0.0 || uv[k] == 1.0))
}

/// Flat rectangle (x, y, 0): u → x ∈ [0, lx], v → y ∈ [0, ly]; bilinear; normal A_u × A_v = +z.
pub fn rectangle(lx: f64, ly: f64) -> Result<Patch, GeometryError> {
    positive("lx", lx)?;
    positive("ly", ly)?;
    let s = tensor(&PlaneCurve::line([0.0, 0.0], [lx, 0.0]), &PlaneCurve::line([0.0, 0.0], [ly, 0.0]), |a, b| {
        [a[0], b[0], 0.0]
    });
    Ok(Patch::new(s, [false, false]))
}

/// Open circular cylindrical panel about the x axis: u → x ∈ [0, length] (linear),
/// v → θ ∈ [−angle/2, angle/2] (total opening angle in rad, 0 < angle < 2π),
/// (y, z) = (R sin θ, R cos θ), crown on +z. Normal A_u × A_v = (0, sin θ, cos θ): outward
/// (away from the axis), so B_θθ = −1/R in arc length and H = −1/(2R), K = 0.
pub fn cylindrical_panel(radius: f64, length: f64, angle: f64) -> Result<Patch, GeometryError> {
    cylindrical_panel_from(radius, length, -0.5 * angle, angle)
}

/// [`cylindrical_panel`] over θ ∈ [from, from + angle] (rad): a panel that need not be centred
/// on its crown (θ = 0 on +z).
pub fn cylindrical_panel_from(radius: f64, length: f64, from: f64, angle: f64) -> Result<Patch, GeometryError> {
    positive("radius", radius)?;
    positive("length", length)?;
    check("angle", angle, "in (0, 2π) (use cylinder() for a closed tube)", angle > 0.0 && angle < TAU)?;
    check("from", from, "finite", from.is_finite())?;
    Ok(Patch::new(revolve_line_x(radius, length, from, from + angle), [false, false]))
}

/// Straight generator at radius r revolved about x from θ0 to θ1, (y, z) = (r sin θ, r cos θ).
fn revolve_line_x(r: f64, length: f64, t0: f64, t1: f64) -> NurbsSurface {
    let gen = PlaneCurve::line([0.0, r], [length, r]);
    tensor(&gen, &PlaneCurve::unit_arc(t0, t1), |m, c| [m[0], m[1] * c[1], m[1] * c[0]])
}

/// Closed circular cylinder about the x axis: u → x ∈ [0, length], v → θ ∈ [−π, π] (closed
/// in v; seam on the −z generator), (y, z) = (R sin θ, R cos θ) as in [`cylindrical_panel`];
/// four 90° spans. Normal outward: H = −1/(2R), K = 0.
pub fn cylinder(radius: f64, length: f64) -> Result<Patch, GeometryError> {
    positive("radius", radius)?;
    positive("length", length)?;
    Ok(Patch::new(revolve_line_x(radius, length, -PI, PI), [false, true]))
}

/// Flat annulus sector in the plane z = 0: u → r ∈ [inner, outer] (linear), v → θ ∈ [0, angle],
/// point (r cos θ, r sin θ, 0). `inner` may be 0 (disc sector; the row u = 0 collapses to the
/// centre, where the parameterization is degenerate). Closed in v iff angle == TAU exactly.
/// Normal A_u × A_v = +z. `slit`: at 2π the patch stays open in v, its edges v0 and v1 the two
/// lips of a cut along θ = 0 (a C-ring or a slit disc).
pub fn annulus(inner: f64, outer: f64, angle: f64, slit: bool) -> Result<Patch, GeometryError> {
    check("inner", inner, "finite and >= 0", inner >= 0.0)?;
    check("outer", outer, "finite and > inner", outer > inner)?;
    check("angle", angle, "in (0, 2π]", angle > 0.0 && angle <= TAU)?;
    let radial = PlaneCurve::line([inner, 0.0], [outer, 0.0]);
    let s = tensor(&radial, &PlaneCurve::unit_arc(0.0, angle), |m, c| [m[0] * c[0], m[0] * c[1], 0.0]);
    Ok(Patch::new(s, [false, angle == TAU && !slit]))
}

/// A patch of the sphere of radius R about the origin: u → polar angle φ ∈ [φ0, φ1] from +z
/// (φ0 = 0: a degenerate row at the pole, a cap sector), v → azimuth λ ∈ [λ0, λ1] (at most 2π;
/// open, so 2π is a cap slit along λ0); point R (sin φ cos λ, sin φ sin λ, cos φ). Normal
/// outward, as in [`spherical_cap`].
pub fn spherical_patch(radius: f64, polar: [f64; 2], azimuth: [f64; 2]) -> Result<Patch, GeometryError> {
    positive("radius", radius)?;
    check("polar_min", polar[0], "in [0, π)", polar[0] >= 0.0 && polar[0] < PI)?;
    check("polar_max", polar[1], "in (polar_min, π]", polar[1] > polar[0] && polar[1] <= PI)?;
    let span = azimuth[1] - azimuth[0];
    check("azimuth", span, "azimuth_max − azimuth_min in (0, 2π]", span > 0.0 && span <= TAU + 1e-12)?;
    let meridian = PlaneCurve::unit_arc(polar[0], polar[1]).affine(|q| [radius * q[1], radius * q[0]]);
    let s = tensor(&meridian, &PlaneCurve::unit_arc(azimuth[0], azimuth[1]), |m, c| [m[0] * c[0], m[0] * c[1], m[1]]);
    Ok(Patch::new(s, [false, false]))
}

/// Sphere of radius R about the origin between polar angles φ0 < φ1 (from +z):
/// u → φ ∈ [φ0, φ1], v → azimuth λ ∈ [0, 2π] (closed, seam in the half plane y = 0, x > 0),
/// point R (sin φ cos λ, sin φ sin λ, cos φ).
fn sphere_band(radius: f64, p0: f64, p1: f64) -> NurbsSurface {
    let meridian = PlaneCurve::unit_arc(p0, p1).affine(|q| [radius * q[1], radius * q[0]]);
    tensor(&meridian, &PlaneCurve::unit_arc(0.0, TAU), |m, c| [m[0] * c[0], m[0] * c[1], m[1]])
}

/// Spherical cap about +z: u → polar angle φ ∈ [0, polar_angle] from the pole (degenerate pole
/// row at u = 0), v → azimuth λ ∈ [0, 2π] closed (seam at y = 0, x > 0); point
/// R (sin φ cos λ, sin φ sin λ, cos φ). 0 < polar_angle <= π. Normal A_u × A_v outward
/// (radial), so B = −A/R: H = −1/R, K = 1/R².
pub fn spherical_cap(radius: f64, polar_angle: f64) -> Result<Patch, GeometryError> {
    positive("radius", radius)?;
    check("polar_angle", polar_angle, "in (0, π]", polar_angle > 0.0 && polar_angle <= PI)?;
    Ok(Patch::new(sphere_band(radius, 0.0, polar_angle), [false, true]))
}

/// Upper hemisphere (z >= 0): [`spherical_cap`] with polar angle π/2 (one span in u, four in v).
pub fn hemisphere(radius: f64) -> Result<Patch, GeometryError> {
    spherical_cap(radius, FRAC_PI_2)
}

/// Spherical zone without pole: u → φ ∈ [polar_min, polar_max] with 0 < polar_min < polar_max
/// < π, v → azimuth closed; coordinates and outward normal as in [`spherical_cap`].
pub fn spherical_zone(radius: f64, polar_min: f64, polar_max: f64) -> Result<Patch, GeometryError> {
    positive("radius", radius)?;
    check(
        "polar_min",
        polar_min,
        "in (0, π) (use spherical_cap for a zone with pole)",
        polar_min > 0.0 && polar_min < PI,
    )?;
    check("polar_max", polar_max, "in (polar_min, π)", polar_max > polar_min && polar_max < PI)?;
    Ok(Patch::new(sphere_band(radius, polar_min, polar_max), [false, true]))
}

/// The meridian of a closed capsule in the (ρ, z) half plane: from the pole (0, h + R) over the
/// cap to (R, h), down the cylinder to (R, −h) and over the lower cap to the pole (0, −h − R),
/// h = length/2; three spans joined C⁰ in the parameter (their parametric speeds differ), the
/// curve itself smooth.
pub fn capsule_meridian(radius: f64, length: f64) -> PlaneCurve {
    let h = 0.5 * length;
    let top = PlaneCurve::unit_arc(0.0, FRAC_PI_2).affine(|q| [radius * q[1], h + radius * q[0]]);
    let side = PlaneCurve::line([radius, h], [radius, -h]);
    let bottom = PlaneCurve::unit_arc(FRAC_PI_2, PI).affine(|q| [radius * q[1], -h + radius * q[0]]);
    PlaneCurve::join(&[top, side, bottom]).expect("arcs and a line of matching ends join")
}

/// Closed capsule about z: [`capsule_meridian`] revolved, u along the meridian (degenerate pole
/// rows at u = 0 and u = 1), v → azimuth closed, point (ρ cos λ, ρ sin λ, z). Normal A_u × A_v
/// outward.
pub fn capsule(radius: f64, length: f64) -> Result<Patch, GeometryError> {
    positive("radius", radius)?;
    positive("length", length)?;
    let s = tensor(&capsule_meridian(radius, length), &PlaneCurve::unit_arc(0.0, TAU), |m, c| {
        [m[0] * c[0], m[0] * c[1], m[1]]
    });
    Ok(Patch::new(s, [false, true]))
}

/// Doubly curved lobe (barrel or, for bulge < 0, waisted hourglass) about the x axis.
///
/// The meridian in the (x, ρ) half plane is the circular arc through (0, R), (length/2,
/// R + bulge), (length, R); it has radius r_m = (length²/4 + bulge²) / (2|bulge|) and centre
/// (length/2, R + bulge − sign(bulge) r_m); bulge = 0 gives a straight generator (cylinder).
/// u → the meridian from x = 0 to x = length (rational quadratic, equal-angle spans of <= 90°),
/// v → θ ∈ [−angle/2, angle/2] with (y, z) = (ρ sin θ, ρ cos θ), closed (θ ∈ [−π, π]) iff
/// angle == TAU. Requires R > 0, R + bulge > 0, 0 < angle <= 2π. Normal A_u × A_v outward
/// (away from the axis, as for [`cylindrical_panel`]); Gaussian curvature has the sign of bulge.
pub fn barrel_lobe(radius: f64, length: f64, bulge: f64, angle: f64) -> Result<Patch, GeometryError> {
    positive("radius", radius)?;
    positive("length", length)?;
    check("bulge", bulge, "finite with radius + bulge > 0", radius + bulge > 0.0)?;
    check("angle", angle, "in (0, 2π]", angle > 0.0 && angle <= TAU)?;
    let closed = angle == TAU;
    let (t0, t1) = if closed { (-PI, PI) } else { (-0.5 * angle, 0.5 * angle) };
    let meridian = barrel_meridian(radius, length, bulge);
    let s = tensor(&meridian, &PlaneCurve::unit_arc(t0, t1), |m, c| [m[0], m[1] * c[1], m[1] * c[0]]);
    Ok(Patch::new(s, [false, closed]))
}

/// Meridian (x, ρ) of [`barrel_lobe`]: the arc c + r_m (sin ψ, ±cos ψ), ψ ∈ [−α, α].
fn barrel_meridian(radius: f64, length: f64, bulge: f64) -> PlaneCurve {
    if bulge == 0.0 {
        return PlaneCurve::line([0.0, radius], [length, radius]);
    }
    let half = 0.5 * length;
    let rm = (half * half + bulge * bulge) / (2.0 * bulge.abs());
    let sg = bulge.signum();
    let (cx, cr) = (half, radius + bulge - sg * rm);
    // Half opening angle: sin α = half / r_m, cos α = (r_m − |bulge|) / r_m (α > 90° if |bulge| > half).
    let alpha = half.atan2(rm - bulge.abs());
    PlaneCurve::unit_arc(-alpha, alpha).affine(|q| [cx + rm * q[1], cr + sg * rm * q[0]])
}

/// Patch from a user control net (weights default to 1); the domain is normalized to \[0,1\]^2.
/// For each closed direction the first and last control-point rows must coincide (relative
/// tolerance 1e-10 of the net's size), otherwise the error names the rows and the point.
pub fn from_control_net(
    degree: [usize; 2],
    knots: [Vec<f64>; 2],
    points: Vec<[f64; 3]>,
    weights: Option<Vec<f64>>,
    closed: [bool; 2],
) -> Result<Patch, GeometryError> {
    let weights = weights.unwrap_or_else(|| vec![1.0; points.len()]);
    let surface = NurbsSurface::new(degree, knots, points, weights)?.normalized();
    for dir in 0..2 {
        if closed[dir] {
            check_seam(&surface, dir)?;
        }
    }
    Ok(Patch::new(surface, closed))
}

/// First and last rows along `dir` must coincide for the seam to close.
fn check_seam(s: &NurbsSurface, dir: usize) -> Result<(), GeometryError> {
    let size = net_size(&s.points).max(f64::MIN_POSITIVE);
    let (nd, no) = (s.n[dir], s.n[1 - dir]);
    let at = |k: usize, l: usize| if dir == 0 { s.points[k + s.n[0] * l] } else { s.points[l + s.n[0] * k] };
    for l in 0..no {
        let (first, last) = (at(0, l), at(nd - 1, l));
        let distance = (0..3).map(|c| (first[c] - last[c]).powi(2)).sum::<f64>().sqrt();
        if !(distance <= 1e-10 * size) {
            // (negated so a NaN distance is reported too)
            return Err(GeometryError::OpenSeam {
                dir,
                first_row: 0,
                last_row: nd - 1,
                index: l,
                first,
                last,
                distance,
            });
        }
    }
    Ok(())
}

/// Diagonal of the control net's bounding box.
fn net_size(points: &[[f64; 3]]) -> f64 {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    (0..3).map(|c| (hi[c] - lo[c]).powi(2)).sum::<f64>().sqrt()
}
