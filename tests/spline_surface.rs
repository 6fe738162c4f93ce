//! NurbsSurface: derivatives vs central finite differences; knot insertion and degree elevation
//! leave the surface unchanged.

use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use stimshell::geometry;
use stimshell::geometry::spline::{NurbsSurface, SplineError};

fn random_knots(rng: &mut StdRng, p: usize, a: f64, b: f64, n_int: usize) -> Vec<f64> {
    let mut interior: Vec<f64> = (0..n_int).map(|_| rng.random_range(a + 0.05..b - 0.05)).collect();
    interior.sort_by(f64::total_cmp);
    let mut k = vec![a; p + 1];
    for u in interior {
        k.extend(std::iter::repeat_n(u, rng.random_range(1..=p)));
    }
    k.extend(std::iter::repeat_n(b, p + 1));
    k
}

/// A random rational surface on a non-unit domain with random multiplicities and weights.
fn random_surface(rng: &mut StdRng, degree: [usize; 2]) -> NurbsSurface {
    let ku = random_knots(rng, degree[0], 0.5, 2.5, 4);
    let kv = random_knots(rng, degree[1], -1.0, 0.0, 3);
    let n = (ku.len() - degree[0] - 1) * (kv.len() - degree[1] - 1);
    let points = (0..n)
        .map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)])
        .collect();
    let weights = (0..n).map(|_| rng.random_range(0.5..2.0)).collect();
    NurbsSurface::new(degree, [ku, kv], points, weights).unwrap()
}

fn size(s: &NurbsSurface) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in &s.points {
        lo = lo.inf(&Vector3::from(*p));
        hi = hi.sup(&Vector3::from(*p));
    }
    (hi - lo).norm()
}

fn test_surfaces(rng: &mut StdRng) -> Vec<(&'static str, NurbsSurface)> {
    vec![
        ("random [3,2]", random_surface(rng, [3, 2])),
        ("random [2,4]", random_surface(rng, [2, 4])),
        ("cylindrical panel", geometry::cylindrical_panel(2.0, 3.0, 4.0).unwrap().surface),
        ("spherical cap", geometry::spherical_cap(1.5, 2.5).unwrap().surface),
        ("barrel", geometry::barrel_lobe(1.0, 2.0, 0.4, std::f64::consts::TAU).unwrap().surface),
    ]
}

fn random_point(rng: &mut StdRng, s: &NurbsSurface) -> (f64, f64) {
    let ((a0, b0), (a1, b1)) = (s.domain(0), s.domain(1));
    (rng.random_range(a0..b0), rng.random_range(a1..b1))
}

fn element_of(s: &NurbsSurface, dir: usize, u: f64) -> usize {
    let bps = s.breakpoints(dir);
    bps[1..bps.len() - 1].iter().filter(|&&b| b <= u).count()
}

/// Richardson-extrapolated central differences D = (4 D(h/2) − D(h))/3 with h = 2e-4 on
/// domains of length ~1: truncation ~h⁴/30·|x⁽⁵⁾| (~1e-16 relative for these nets, larger on the
/// short random elements) and rounding ~1e-16·|x|/h ~ 1e-12, amplified by the large derivatives of
/// short random elements (measured worst 7e-10), so 1e-8 leaves a margin of >10.
/// The span is forced so that u ± h stays on the same polynomial piece near element boundaries.
#[test]
fn derivatives_match_central_differences() {
    let mut rng = StdRng::seed_from_u64(11);
    let h = 2e-4;
    let mut worst = [0.0f64; 2];
    for (name, s) in test_surfaces(&mut rng) {
        let scale = size(&s);
        for _ in 0..200 {
            let (u, v) = random_point(&mut rng, &s);
            let span = [element_of(&s, 0, u), element_of(&s, 1, v)];
            let d = |du: f64, dv: f64| s.eval_derivs_in_span(span, u + du, v + dv);
            // Extrapolated central difference of f along (du, dv) unit direction.
            let rich = |f: &dyn Fn(f64) -> Vector3<f64>| {
                let cd = |k: f64| (f(k) - f(-k)) / (2.0 * k);
                (cd(0.5 * h) * 4.0 - cd(h)) / 3.0
            };
            let c = d(0.0, 0.0);
            let pairs = [
                (1, c.xu, rich(&|k| d(k, 0.0).x)),
                (1, c.xv, rich(&|k| d(0.0, k).x)),
                (2, c.xuu, rich(&|k| d(k, 0.0).xu)),
                (2, c.xuv, rich(&|k| d(0.0, k).xu)),
                (2, c.xuv, rich(&|k| d(k, 0.0).xv)),
                (2, c.xvv, rich(&|k| d(0.0, k).xv)),
            ];
            for (order, an, fd) in pairs {
                let e = (an - fd).norm() / an.norm().max(scale);
                assert!(e < 1e-8, "{name}: order {order} derivative error {e:e} at ({u}, {v})");
                worst[order - 1] = worst[order - 1].max(e);
            }
            let plain = s.eval_derivs(u, v);
            assert!((plain.x - c.x).norm() < 1e-14 * scale && (s.eval(u, v) - c.x).norm() < 1e-14 * scale);
            assert!((plain.xuv - c.xuv).norm() <= 1e-12 * c.xuv.norm().max(scale));
        }
    }
    println!("surface derivatives vs Richardson central FD (h=2e-4): first {:.2e}, second {:.2e}", worst[0], worst[1]);
}

/// Max difference between two surfaces with the same domain at 200 random points, relative to
/// size: positions, and (separately) first and second derivatives relative to their magnitude,
/// evaluated on both sides of the point's element via forced spans of the refined surface `b`.
fn max_difference(rng: &mut StdRng, a: &NurbsSurface, b: &NurbsSurface) -> (f64, f64) {
    let scale = size(a);
    let (mut worst, mut worst_d) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let (u, v) = random_point(rng, a);
        worst = worst.max((a.eval(u, v) - b.eval(u, v)).norm() / scale);
        let (da, db) = (a.eval_derivs(u, v), b.eval_derivs_in_span([element_of(b, 0, u), element_of(b, 1, v)], u, v));
        for (x, y) in [(da.xu, db.xu), (da.xv, db.xv), (da.xuu, db.xuu), (da.xuv, db.xuv), (da.xvv, db.xvv)] {
            worst_d = worst_d.max((x - y).norm() / x.norm().max(scale));
        }
    }
    (worst, worst_d)
}

/// Position tolerance 1e-12 (brief); derivatives carry the 1/h^k of short random elements, and
/// the derivative tolerance 1e-10 is set from the measured worst case ~3e-14 with margin.
fn check_unchanged(what: &str, (pos, der): (f64, f64), worst: &mut [f64; 2]) {
    assert!(pos < 1e-12 && der < 1e-10, "{what}: position {pos:e}, derivatives {der:e}");
    worst[0] = worst[0].max(pos);
    worst[1] = worst[1].max(der);
}

fn multiplicity(knots: &[f64], u: f64) -> usize {
    knots.iter().filter(|&&t| t == u).count()
}

#[test]
fn knot_insertion_leaves_surface_unchanged() {
    let mut rng = StdRng::seed_from_u64(12);
    let mut worst = [0.0f64; 2];
    for (name, s) in test_surfaces(&mut rng) {
        for dir in 0..2 {
            let (a, b) = s.domain(dir);
            let p = s.degree[dir];
            // A new knot inserted p times (C^0), and an existing breakpoint filled up to p.
            let u_new = a + 0.37 * (b - a);
            let r = s.insert_knot(dir, u_new, p).unwrap();
            assert_eq!(multiplicity(&r.knots[dir], u_new), p);
            assert_eq!(r.n[dir], s.n[dir] + p);
            assert_eq!(r.n[1 - dir], s.n[1 - dir]);
            assert_eq!(r.knots[1 - dir], s.knots[1 - dir]);
            check_unchanged(&format!("{name} dir {dir} new knot"), max_difference(&mut rng, &s, &r), &mut worst);
            let bps = s.breakpoints(dir);
            if bps.len() > 2 {
                let u_old = bps[1];
                let m = multiplicity(&s.knots[dir], u_old);
                let r = s.insert_knot(dir, u_old, p - m).unwrap();
                assert_eq!(multiplicity(&r.knots[dir], u_old), p);
                check_unchanged(&format!("{name} dir {dir} old knot"), max_difference(&mut rng, &s, &r), &mut worst);
                let err = s.insert_knot(dir, u_old, p - m + 1).unwrap_err();
                assert!(matches!(err, SplineError::Multiplicity { .. }), "{err}");
            }
        }
    }
    println!("knot insertion: max relative change: position {:.2e}, derivatives {:.2e}", worst[0], worst[1]);
}

#[test]
fn degree_elevation_leaves_surface_unchanged() {
    let mut rng = StdRng::seed_from_u64(13);
    let mut worst = [0.0f64; 2];
    for (name, s) in test_surfaces(&mut rng) {
        for dir in 0..2 {
            for t in 1..=2 {
                let r = s.elevate_degree(dir, t).unwrap();
                let p = s.degree[dir];
                assert_eq!(r.degree[dir], p + t);
                assert_eq!(r.degree[1 - dir], s.degree[1 - dir]);
                let bps = s.breakpoints(dir);
                assert_eq!(r.breakpoints(dir), bps);
                for &u in &bps[1..bps.len() - 1] {
                    assert_eq!(multiplicity(&r.knots[dir], u), multiplicity(&s.knots[dir], u) + t, "{name}");
                }
                assert_eq!(multiplicity(&r.knots[dir], bps[0]), p + t + 1);
                assert_eq!(r.n[dir], s.n[dir] + t * (bps.len() - 1));
                assert!(r.weights.iter().all(|&w| w > 0.0));
                check_unchanged(&format!("{name} dir {dir} t {t}"), max_difference(&mut rng, &s, &r), &mut worst);
            }
        }
    }
    println!("degree elevation: max relative change: position {:.2e}, derivatives {:.2e}", worst[0], worst[1]);
}

/// Refine both ways in sequence on the exact sphere: it must stay on the sphere.
#[test]
fn refined_sphere_stays_exact() {
    let mut rng = StdRng::seed_from_u64(14);
    let s = geometry::spherical_zone(2.0, 0.3, 2.9).unwrap().surface;
    let r = s.elevate_degree(0, 1).unwrap().elevate_degree(1, 2).unwrap();
    let r = r.insert_knot(0, 0.3, 1).unwrap().insert_knot(1, 0.61, 2).unwrap();
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let (u, v) = random_point(&mut rng, &r);
        worst = worst.max((r.eval(u, v).norm() - 2.0).abs() / 2.0);
    }
    println!("refined sphere: max |(|x| - R)/R| = {worst:.2e}");
    assert!(worst < 1e-12);
}

#[test]
fn bad_refinement_and_construction_input() {
    let s = geometry::cylindrical_panel(1.0, 1.0, 1.0).unwrap().surface;
    assert_eq!(s.insert_knot(2, 0.5, 1).unwrap_err(), SplineError::Direction(2));
    assert!(matches!(s.insert_knot(0, 1.0, 1).unwrap_err(), SplineError::KnotOutsideDomain { .. }));
    assert!(matches!(s.insert_knot(0, f64::NAN, 1).unwrap_err(), SplineError::KnotOutsideDomain { .. }));
    assert_eq!(s.elevate_degree(5, 1).unwrap_err(), SplineError::Direction(5));
    assert_eq!(s.insert_knot(0, 0.5, 0).unwrap(), s);
    let k = vec![0.0, 0.0, 1.0, 1.0];
    let pts = vec![[0.0; 3]; 4];
    let e = NurbsSurface::new([1, 1], [k.clone(), k.clone()], pts.clone(), vec![1.0, 1.0, -1.0, 1.0]).unwrap_err();
    assert_eq!(e, SplineError::Weight { index: 2, value: -1.0 });
    let e = NurbsSurface::new([1, 1], [k.clone(), k.clone()], pts[..3].to_vec(), vec![1.0; 3]).unwrap_err();
    assert!(e.to_string().contains("expected 4"), "{e}");
    let e = NurbsSurface::new([2, 1], [k.clone(), k.clone()], pts.clone(), vec![1.0; 4]).unwrap_err();
    assert!(matches!(e, SplineError::Knots(_)), "{e}");
}

#[test]
fn normalized_maps_domain_and_keeps_geometry() {
    let mut rng = StdRng::seed_from_u64(15);
    let s = random_surface(&mut rng, [2, 3]);
    let t = s.normalized();
    assert_eq!((t.domain(0), t.domain(1)), ((0.0, 1.0), (0.0, 1.0)));
    for _ in 0..50 {
        let (u, v) = (rng.random::<f64>(), rng.random::<f64>());
        let (x, y) = (t.eval(u, v), s.eval(0.5 + 2.0 * u, -1.0 + v));
        assert!((x - y).norm() < 1e-13);
    }
}
