//! Geometry constructors: implicit equations, curvatures from eval_derivs, closed seams,
//! argument validation.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Matrix2, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use stimshell::geometry::spline::SurfaceDerivs;
use stimshell::geometry::{self, GeometryError, Patch};

/// An analytic check of one patch: implicit-equation residual (relative) and (H, K) at a point,
/// both for the patch's own normal A_u × A_v.
struct Case {
    name: &'static str,
    patch: Patch,
    /// Length scale (radius) for relative errors.
    scale: f64,
    residual: Box<dyn Fn(Vector3<f64>) -> f64>,
    curvature: Box<dyn Fn(Vector3<f64>) -> (f64, f64)>,
    /// Smallest u sampled (keeps away from a degenerate pole/centre row at u = 0).
    u_min: f64,
}

fn rho(x: &Vector3<f64>) -> f64 {
    (x.y * x.y + x.z * x.z).sqrt()
}

fn cases() -> Vec<Case> {
    let (r_cyl, len) = (1.7, 3.0);
    let cyl_res = move |x: Vector3<f64>| ((x.y * x.y + x.z * x.z - r_cyl * r_cyl) / (r_cyl * r_cyl)).abs();
    let cyl_curv = move |_| (-0.5 / r_cyl, 0.0);
    let r_sph = 2.3;
    let sph_res = move |x: Vector3<f64>| (x.norm() - r_sph).abs() / r_sph;
    let sph_curv = move |_| (-1.0 / r_sph, 1.0 / (r_sph * r_sph));
    let flat_res = |x: Vector3<f64>| x.z.abs();
    let flat_curv = |_| (0.0, 0.0);
    let mut out = vec![
        Case {
            name: "rectangle",
            patch: geometry::rectangle(2.0, 0.5).unwrap(),
            scale: 2.0,
            residual: Box::new(flat_res),
            curvature: Box::new(flat_curv),
            u_min: 0.0,
        },
        Case {
            name: "panel 100°",
            patch: geometry::cylindrical_panel(r_cyl, len, 100f64.to_radians()).unwrap(),
            scale: r_cyl,
            residual: Box::new(cyl_res),
            curvature: Box::new(cyl_curv),
            u_min: 0.0,
        },
        Case {
            name: "panel 350°",
            patch: geometry::cylindrical_panel(r_cyl, len, 350f64.to_radians()).unwrap(),
            scale: r_cyl,
            residual: Box::new(cyl_res),
            curvature: Box::new(cyl_curv),
            u_min: 0.0,
        },
        Case {
            name: "cylinder",
            patch: geometry::cylinder(r_cyl, len).unwrap(),
            scale: r_cyl,
            residual: Box::new(cyl_res),
            curvature: Box::new(cyl_curv),
            u_min: 0.0,
        },
        Case {
            name: "annulus 270°",
            patch: geometry::annulus(0.4, 1.3, 1.5 * PI, false).unwrap(),
            scale: 1.3,
            residual: Box::new(flat_res),
            curvature: Box::new(flat_curv),
            u_min: 0.0,
        },
        Case {
            name: "disc",
            patch: geometry::annulus(0.0, 1.3, TAU, false).unwrap(),
            scale: 1.3,
            residual: Box::new(flat_res),
            curvature: Box::new(flat_curv),
            u_min: 1e-3,
        },
        Case {
            name: "hemisphere",
            patch: geometry::hemisphere(r_sph).unwrap(),
            scale: r_sph,
            residual: Box::new(sph_res),
            curvature: Box::new(sph_curv),
            u_min: 1e-3,
        },
        Case {
            name: "cap 150°",
            patch: geometry::spherical_cap(r_sph, 150f64.to_radians()).unwrap(),
            scale: r_sph,
            residual: Box::new(sph_res),
            curvature: Box::new(sph_curv),
            u_min: 1e-3,
        },
        Case {
            name: "panel off crown",
            patch: geometry::cylindrical_panel_from(r_cyl, len, 0.3, 2.0).unwrap(),
            scale: r_cyl,
            residual: Box::new(cyl_res),
            curvature: Box::new(cyl_curv),
            u_min: 0.0,
        },
        Case {
            name: "slit annulus",
            patch: geometry::annulus(0.4, 1.3, TAU, true).unwrap(),
            scale: 1.3,
            residual: Box::new(flat_res),
            curvature: Box::new(flat_curv),
            u_min: 0.0,
        },
        Case {
            name: "sphere patch",
            patch: geometry::spherical_patch(r_sph, [0.4, 2.1], [-0.7, 1.9]).unwrap(),
            scale: r_sph,
            residual: Box::new(sph_res),
            curvature: Box::new(sph_curv),
            u_min: 0.0,
        },
        Case {
            name: "cap sector",
            patch: geometry::spherical_patch(r_sph, [0.0, 1.2], [0.0, 2.5]).unwrap(),
            scale: r_sph,
            residual: Box::new(sph_res),
            curvature: Box::new(sph_curv),
            u_min: 1e-3,
        },
        Case {
            name: "zone",
            patch: geometry::spherical_zone(r_sph, 0.2, 3.0).unwrap(),
            scale: r_sph,
            residual: Box::new(sph_res),
            curvature: Box::new(sph_curv),
            u_min: 0.0,
        },
    ];
    for (name, bulge, angle) in
        [("barrel", 0.35, TAU), ("hourglass", -0.3, 2.0), ("fat barrel", 1.4, 4.0), ("straight lobe", 0.0, 1.0)]
    {
        out.push(barrel_case(name, 1.0, 2.0, bulge, angle));
    }
    out
}

/// Barrel lobe: meridian circle centre (L/2, c_ρ), radius r_m; outward normal n = sg (p − c)/r_m
/// in the (x, ρ) plane. Principal curvatures (meridians and parallels are curvature lines):
/// k1 = −sg/r_m, k2 = −(n·e_ρ)/ρ (Meusnier for the parallel circle).
fn barrel_case(name: &'static str, r: f64, l: f64, b: f64, angle: f64) -> Case {
    let patch = geometry::barrel_lobe(r, l, b, angle).unwrap();
    if b == 0.0 {
        let res = move |x: Vector3<f64>| (rho(&x) - r).abs() / r;
        return Case {
            name,
            patch,
            scale: r,
            residual: Box::new(res),
            curvature: Box::new(move |_| (-0.5 / r, 0.0)),
            u_min: 0.0,
        };
    }
    let rm = (l * l / 4.0 + b * b) / (2.0 * b.abs());
    let sg = b.signum();
    let cr = r + b - sg * rm;
    let res = move |x: Vector3<f64>| (((x.x - l / 2.0).powi(2) + (rho(&x) - cr).powi(2)).sqrt() - rm).abs() / rm;
    let curv = move |x: Vector3<f64>| {
        let n_rho = sg * (rho(&x) - cr) / rm;
        let (k1, k2) = (-sg / rm, -n_rho / rho(&x));
        (0.5 * (k1 + k2), k1 * k2)
    };
    Case { name, patch, scale: r, residual: Box::new(res), curvature: Box::new(curv), u_min: 0.0 }
}

/// Mean and Gaussian curvature from the fundamental forms: H = ½ A^{αβ} B_αβ, K = det B / det A,
/// B_αβ = x_,αβ · n with n = x_u × x_v / |x_u × x_v|.
fn curvatures(d: &SurfaceDerivs) -> (f64, f64) {
    let n = d.xu.cross(&d.xv).normalize();
    let a = Matrix2::new(d.xu.dot(&d.xu), d.xu.dot(&d.xv), d.xu.dot(&d.xv), d.xv.dot(&d.xv));
    let b = Matrix2::new(d.xuu.dot(&n), d.xuv.dot(&n), d.xuv.dot(&n), d.xvv.dot(&n));
    let h = 0.5 * (a.try_inverse().unwrap() * b).trace();
    (h, b.determinant() / a.determinant())
}

/// Sample points: random, near (±1e-9) and on every breakpoint (each side via forced spans).
fn sample(case: &Case, rng: &mut StdRng) -> Vec<SurfaceDerivs> {
    let s = &case.patch.surface;
    let mut out: Vec<SurfaceDerivs> =
        (0..300).map(|_| s.eval_derivs(rng.random_range(case.u_min.max(1e-12)..1.0), rng.random::<f64>())).collect();
    for dir in 0..2 {
        let bps = s.breakpoints(dir);
        for (k, &bp) in bps.iter().enumerate() {
            for _ in 0..5 {
                let other = rng.random_range(0.01..1.0f64).max(case.u_min);
                let uv = |t: f64| if dir == 0 { (t.max(case.u_min), other) } else { (other, t) };
                for t in [bp - 1e-9, bp + 1e-9] {
                    if (0.0..=1.0).contains(&t) {
                        let (u, v) = uv(t);
                        out.push(s.eval_derivs(u, v));
                    }
                }
                let (u, v) = uv(bp);
                if dir == 0 && u == 0.0 && case.u_min > 0.0 {
                    continue;
                }
                let e_other = s.breakpoints(1 - dir).iter().filter(|&&x| x <= other).count() - 1;
                for e in [k.saturating_sub(1), k.min(bps.len() - 2)] {
                    let span = if dir == 0 { [e, e_other] } else { [e_other, e] };
                    out.push(s.eval_derivs_in_span(span, u, v));
                }
            }
        }
    }
    out
}

#[test]
fn implicit_equations_and_curvatures() {
    let mut rng = StdRng::seed_from_u64(21);
    let mut report = String::new();
    for case in cases() {
        let (mut res, mut eh, mut ek) = (0.0f64, 0.0f64, 0.0f64);
        for d in sample(&case, &mut rng) {
            res = res.max((case.residual)(d.x));
            let (h, k) = curvatures(&d);
            let (h_ref, k_ref) = (case.curvature)(d.x);
            eh = eh.max((h - h_ref).abs() * case.scale);
            ek = ek.max((k - k_ref).abs() * case.scale * case.scale);
        }
        report += &format!("{:14} implicit {res:.1e}  H {eh:.1e}  K {ek:.1e}\n", case.name);
        assert!(res < 1e-12, "{}: implicit residual {res:e}", case.name);
        assert!(eh < 1e-9 && ek < 1e-9, "{}: curvature errors H {eh:e} K {ek:e}", case.name);
    }
    println!("relative errors (curvature × R, × R²):\n{report}");
}

/// Parameter ranges: each coordinate map is the documented one (points at known parameters).
#[test]
fn documented_parameterizations() {
    let s = geometry::cylindrical_panel(2.0, 3.0, 1.0).unwrap().surface;
    let (a, b) = (s.eval(0.0, 0.0), s.eval(1.0, 1.0));
    assert!((a - Vector3::new(0.0, -2.0 * 0.5f64.sin(), 2.0 * 0.5f64.cos())).norm() < 1e-14);
    assert!((b - Vector3::new(3.0, 2.0 * 0.5f64.sin(), 2.0 * 0.5f64.cos())).norm() < 1e-14);
    assert!((s.eval(0.5, 0.5) - Vector3::new(1.5, 0.0, 2.0)).norm() < 1e-14, "crown on +z");
    let d = s.eval_derivs(0.3, 0.5);
    assert!(d.xu.cross(&d.xv).normalize().z > 1.0 - 1e-14, "outward normal at the crown");
    let c = geometry::spherical_cap(1.0, 1.0).unwrap().surface;
    assert!((c.eval(0.0, 0.3) - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-15, "pole at u = 0");
    assert!((c.eval(1.0, 0.0) - Vector3::new(1f64.sin(), 0.0, 1f64.cos())).norm() < 1e-15);
    let d = c.eval_derivs(0.5, 0.2);
    assert!(d.xu.cross(&d.xv).normalize().dot(&d.x) > 1.0 - 1e-13, "outward sphere normal");
    let ann = geometry::annulus(0.5, 1.0, FRAC_PI_2, false).unwrap();
    assert!(!ann.closed[1]);
    assert!((ann.surface.eval(1.0, 1.0) - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-15);
    let d = ann.surface.eval_derivs(0.5, 0.5);
    assert!(d.xu.cross(&d.xv).normalize().z > 1.0 - 1e-15);
    let bl = geometry::barrel_lobe(1.0, 2.0, 0.5, 1.0).unwrap().surface;
    assert!((bl.eval(0.5, 0.5) - Vector3::new(1.0, 0.0, 1.5)).norm() < 1e-14, "midspan radius R + bulge");
    assert!((bl.eval(1.0, 0.5) - Vector3::new(2.0, 0.0, 1.0)).norm() < 1e-14);
    for p in [
        geometry::cylinder(1.0, 1.0).unwrap(),
        geometry::hemisphere(1.0).unwrap(),
        geometry::annulus(0.0, 1.0, TAU, false).unwrap(),
    ] {
        assert_eq!(p.closed, [false, true]);
        assert_eq!(p.breakpoints(1), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!((p.surface.domain(0), p.surface.domain(1)), ((0.0, 1.0), (0.0, 1.0)));
    }
    assert_eq!(geometry::spherical_cap(1.0, 2.0).unwrap().breakpoints(0), vec![0.0, 0.5, 1.0]);
    // A panel from θ0 over an angle: its edges at θ0 and θ0 + angle ((y, z) = R(sin θ, cos θ)).
    let s = geometry::cylindrical_panel_from(2.0, 3.0, 0.3, 1.0).unwrap().surface;
    assert!((s.eval(0.0, 0.0) - Vector3::new(0.0, 2.0 * 0.3f64.sin(), 2.0 * 0.3f64.cos())).norm() < 1e-14);
    assert!((s.eval(1.0, 1.0) - Vector3::new(3.0, 2.0 * 1.3f64.sin(), 2.0 * 1.3f64.cos())).norm() < 1e-14);
    // A slit annulus: open in v, its two lips at the same points.
    let slit = geometry::annulus(0.5, 1.0, TAU, true).unwrap();
    assert_eq!(slit.closed, [false, false]);
    for u in [0.0, 0.37, 1.0] {
        assert!((slit.surface.eval(u, 0.0) - slit.surface.eval(u, 1.0)).norm() < 1e-15);
    }
    // A sphere patch by its angles: corners at R (sin φ cos λ, sin φ sin λ, cos φ), outward normal.
    let sp = geometry::spherical_patch(2.0, [0.4, 2.1], [-0.7, 1.9]).unwrap();
    assert_eq!(sp.closed, [false, false]);
    let at = |phi: f64, lam: f64| 2.0 * Vector3::new(phi.sin() * lam.cos(), phi.sin() * lam.sin(), phi.cos());
    assert!((sp.surface.eval(0.0, 0.0) - at(0.4, -0.7)).norm() < 1e-14);
    assert!((sp.surface.eval(1.0, 1.0) - at(2.1, 1.9)).norm() < 1e-14);
    let d = sp.surface.eval_derivs(0.5, 0.5);
    assert!(d.xu.cross(&d.xv).normalize().dot(&d.x.normalize()) > 1.0 - 1e-13, "outward sphere normal");
}

/// Closed directions: x(u,0) == x(u,1) and x_v matches across the seam; x_v is also continuous
/// across the interior double knots of the arcs (equal-angle spans make the arc C^1).
#[test]
fn closed_seams_and_arc_joints() {
    let mut rng = StdRng::seed_from_u64(22);
    let (mut pos, mut der) = (0.0f64, 0.0f64);
    for case in cases() {
        let s = &case.patch.surface;
        let last = s.breakpoints(1).len() - 2;
        for _ in 0..100 {
            let u = rng.random_range(case.u_min.max(1e-3)..1.0);
            let eu = s.breakpoints(0).iter().filter(|&&x| x <= u).count() - 1;
            if case.patch.closed[1] {
                let (a, b) = (s.eval_derivs_in_span([eu, 0], u, 0.0), s.eval_derivs_in_span([eu, last], u, 1.0));
                pos = pos.max((a.x - b.x).norm() / case.scale);
                der = der.max((a.xv - b.xv).norm() / a.xv.norm());
                der = der.max((a.xu - b.xu).norm() / a.xu.norm());
            }
            for (k, &bp) in s.breakpoints(1).iter().enumerate().skip(1).take(last) {
                let (a, b) = (s.eval_derivs_in_span([eu, k - 1], u, bp), s.eval_derivs_in_span([eu, k], u, bp));
                der = der.max((a.xv - b.xv).norm() / a.xv.norm());
            }
        }
    }
    println!("seams: max position mismatch {pos:.1e} (relative to R), first-derivative mismatch {der:.1e} (relative)");
    assert!(pos < 1e-14 && der < 1e-12);
}

#[test]
fn from_control_net_checks_seam_and_normalizes() {
    let cyl = geometry::cylinder(1.0, 2.0).unwrap().surface;
    // Same net on a stretched domain: accepted as closed, domain mapped back to [0,1].
    let knots = [cyl.knots[0].iter().map(|t| 3.0 * t - 1.0).collect(), cyl.knots[1].iter().map(|t| 5.0 * t).collect()];
    let p = geometry::from_control_net(cyl.degree, knots, cyl.points.clone(), Some(cyl.weights.clone()), [false, true])
        .unwrap();
    assert_eq!(p.surface, cyl);
    let mut pts = cyl.points.clone();
    let last = cyl.n[0] * (cyl.n[1] - 1) + 1; // row j = n_v - 1, i = 1
    pts[last][1] += 1e-3;
    let err = geometry::from_control_net(cyl.degree, cyl.knots.clone(), pts, Some(cyl.weights.clone()), [false, true])
        .unwrap_err();
    let msg = err.to_string();
    println!("{msg}");
    assert!(matches!(err, GeometryError::OpenSeam { dir: 1, first_row: 0, last_row: 8, index: 1, .. }), "{msg}");
    assert!(msg.contains("rows 0 and 8") && msg.contains("index 1"), "{msg}");
    // Not closed in u: the two ends of the axis differ.
    let err =
        geometry::from_control_net(cyl.degree, cyl.knots.clone(), cyl.points.clone(), None, [true, false]).unwrap_err();
    assert!(matches!(err, GeometryError::OpenSeam { dir: 0, index: 0, .. }), "{err}");
    let err =
        geometry::from_control_net([2, 2], cyl.knots.clone(), cyl.points.clone(), None, [false, false]).unwrap_err();
    assert!(matches!(err, GeometryError::Spline(_)), "{err}");
}

#[test]
fn bad_arguments_are_named() {
    let msg = |r: Result<Patch, GeometryError>| r.unwrap_err().to_string();
    assert_eq!(msg(geometry::cylindrical_panel(-1.0, 1.0, 1.0)), "radius must be finite and > 0, got -1");
    assert!(msg(geometry::cylindrical_panel(1.0, 1.0, TAU)).starts_with("angle must be in (0, 2π)"));
    assert!(msg(geometry::rectangle(1.0, f64::NAN)).starts_with("ly must be"));
    assert!(msg(geometry::cylinder(1.0, 0.0)).starts_with("length must be"));
    assert!(msg(geometry::annulus(1.0, 0.5, 1.0, false)).starts_with("outer must be finite and > inner"));
    assert!(msg(geometry::annulus(-0.1, 0.5, 1.0, false)).starts_with("inner must be"));
    assert!(msg(geometry::annulus(0.1, 0.5, 7.0, false)).starts_with("angle must be in (0, 2π]"));
    assert!(msg(geometry::spherical_cap(1.0, 4.0)).starts_with("polar_angle must be in (0, π]"));
    assert!(msg(geometry::hemisphere(0.0)).starts_with("radius must be"));
    assert!(msg(geometry::spherical_zone(1.0, 0.0, 1.0)).starts_with("polar_min must be"));
    assert!(msg(geometry::spherical_zone(1.0, 1.0, 0.5)).starts_with("polar_max must be"));
    assert!(msg(geometry::barrel_lobe(1.0, 1.0, -1.0, 1.0)).starts_with("bulge must be finite with radius + bulge > 0"));
}

/// A closed direction's patch parameter is the arc length of its middle isoline: on a surface
/// of revolution v is the azimuth over 2π on every parallel (the NURBS parameter is not: its
/// rational arcs run at a speed that is only C¹ across their joints). Reference: the azimuth
/// atan2(y, x) of the evaluated point, and central differences of `Patch::eval` for the
/// chain-ruled derivatives.
#[test]
fn closed_directions_are_parameterized_by_the_azimuth() {
    let azimuth = |x: Vector3<f64>, axis: usize| match axis {
        0 => x.z.atan2(x.y),
        _ => x.y.atan2(x.x),
    };
    let cases = [
        ("cylinder", geometry::cylinder(1.3, 2.0).unwrap(), 0),
        ("closed sphere", geometry::spherical_cap(0.7, PI).unwrap(), 2),
        ("disc", geometry::annulus(0.0, 1.0, TAU, false).unwrap(), 2),
        ("capsule", geometry::capsule(1.0, 3.0).unwrap(), 2),
    ];
    let (mut angle, mut first, mut second) = (0.0f64, 0.0f64, 0.0f64);
    for (name, p, axis) in &cases {
        let v0 = p.eval(0.5, 0.0);
        for k in 0..40 {
            let (u, v) = (0.05 + 0.9 * (k % 7) as f64 / 6.0, (k as f64 + 0.3) / 40.0);
            let a = azimuth(p.eval(u, v), *axis) - azimuth(v0, *axis);
            // Either sense of rotation (the cylinder's v turns clockwise about x).
            let off = |sense: f64| ((a - sense * TAU * v + PI).rem_euclid(TAU) - PI).abs();
            let err = off(1.0).min(off(-1.0));
            angle = angle.max(err);
            let h = 1e-5;
            let d = p.eval_derivs(u, v);
            let (xp, xm) = (p.eval(u, v + h), p.eval(u, v - h));
            let (dp, dm) = (p.eval_derivs(u, v + h), p.eval_derivs(u, v - h));
            let scale = d.xv.norm();
            first = first.max(((xp - xm) / (2.0 * h) - d.xv).norm() / scale);
            second = second.max(((dp.xv - dm.xv) / (2.0 * h) - d.xvv).norm() / scale);
            second = second.max(((dp.xu - dm.xu) / (2.0 * h) - d.xuv).norm() / d.xu.norm().max(scale));
            assert!(err < 1e-12, "{name}: v = {v} at azimuth {a} (error {err:e})");
        }
    }
    eprintln!("azimuth error {angle:.1e}, derivative errors {first:.1e}, {second:.1e}");
    assert!(first < 1e-8 && second < 1e-8, "derivatives: {first:e}, {second:e}");
}
