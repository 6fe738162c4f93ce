//! Finite-difference verification of the point kernel: energy → residual → tangent at random
//! states, with and without stimulus terms and density ratio (THEORY §4, last paragraph).
//!
//! Tolerance: central differences with step h have truncation error O(h²·|f'''|) and round-off
//! O(ε|f|/h); with h = 1e-5 (relative to the state scale 1) both are ~1e-9 relative, so a
//! relative agreement of 1e-6 (THEORY's figure) has three digits of margin.

use nalgebra::Vector3;
use rand::{rngs::StdRng, Rng, SeedableRng};
use stimshell::shell::*;

struct Case {
    reference: SurfaceFrame,
    basis: Vec<Vec<f64>>, // [N1, N2, N11, N22, N12]
    section: Section,
    natural: Natural,
    u: Vec<f64>,
}

fn rv(rng: &mut StdRng, s: f64) -> V3 {
    Vector3::new(rng.random_range(-s..s), rng.random_range(-s..s), rng.random_range(-s..s))
}

/// A laminate-like section: [`case`]'s with a random symmetric membrane–bending coupling B.
fn coupled_case(seed: u64, with_stimulus: bool) -> Case {
    let mut c = case(seed, with_stimulus);
    let mut rng = StdRng::seed_from_u64(seed ^ 0xb0b);
    let m = nalgebra::Matrix3::from_fn(|_, _| rng.random_range(-0.1..0.1));
    c.section = Section::with(c.section.membrane, c.section.bending, m + m.transpose(), c.section.surface().copied());
    assert!(c.section.is_coupled());
    c
}

/// Random Helfrich moduli (κ_G of both signs, c₀ of both signs), J-scale of the case's moduli.
fn helfrich(rng: &mut StdRng) -> surface::Helfrich {
    surface::Helfrich {
        bending: rng.random_range(0.2..0.6),
        gaussian: rng.random_range(-1.0..1.0),
        spontaneous: rng.random_range(-1.0..1.0),
    }
}

/// A surface material's section: [`case`]'s membrane with Helfrich bending; every other seed
/// keeps the Koiter D too (the kernel adds both).
fn surface_case(seed: u64, with_stimulus: bool) -> Case {
    let mut c = case(seed, with_stimulus);
    let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
    c.section = Section::with(c.section.membrane, c.section.bending, c.section.coupling(), Some(helfrich(&mut rng)));
    if seed.is_multiple_of(2) {
        c.section.bending = nalgebra::Matrix3::zeros();
    }
    c
}

fn case(seed: u64, with_stimulus: bool) -> Case {
    let mut rng = StdRng::seed_from_u64(seed);
    let a1 = Vector3::new(1.3, 0.1, 0.2) + rv(&mut rng, 0.2);
    let a2 = Vector3::new(-0.2, 0.9, 0.1) + rv(&mut rng, 0.2);
    let reference = SurfaceFrame { a: [a1, a2], da: [rv(&mut rng, 0.8), rv(&mut rng, 0.8), rv(&mut rng, 0.8)] };
    let n = 6;
    let basis = (0..5).map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
    let forms = Forms::new(reference).unwrap();
    let section = Section::layered(&forms, (0.7, 1.1), (0.5, 0.9), 0.3);
    let natural = if with_stimulus {
        let abar = forms.metric + rv(&mut rng, 0.1);
        let bbar = forms.curvature + rv(&mut rng, 0.5);
        Natural::from_forms(&forms, abar, bbar, 1.3)
    } else {
        Natural::none()
    };
    let u = (0..3 * n).map(|_| rng.random_range(-0.15..0.15)).collect();
    Case { reference, basis, section, natural, u }
}

fn eval(c: &Case, u: &[f64], order: Order) -> (f64, Vec<f64>, Vec<f64>) {
    let b = BasisDerivs { d: [&c.basis[0], &c.basis[1]], dd: [&c.basis[2], &c.basis[3], &c.basis[4]] };
    let rf = Forms::new(c.reference).unwrap();
    let cur = Forms::new(current_frame(&c.reference, &b, u)).unwrap();
    let nd = u.len();
    let (mut e, mut r, mut k) = (Energy::default(), vec![0.0; nd], vec![0.0; nd * nd]);
    add_point(&rf, &cur, &c.section, &c.natural, &b, 0.7, order, &mut e, &mut r, &mut k);
    (e.total(), r, k)
}

fn check(c: &Case) -> (f64, f64, f64) {
    let h = 1e-5;
    let (_, r, k) = eval(c, &c.u, Order::Tangent);
    let nd = c.u.len();
    let (mut err_r, mut err_k, mut asym) = (0.0f64, 0.0f64, 0.0f64);
    let rmax = r.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let kmax = k.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for s in 0..nd {
        let (mut up, mut um) = (c.u.clone(), c.u.clone());
        up[s] += h;
        um[s] -= h;
        let (ep, rp, _) = eval(c, &up, Order::Residual);
        let (em, rm, _) = eval(c, &um, Order::Residual);
        err_r = err_r.max(((ep - em) / (2.0 * h) - r[s]).abs() / rmax);
        for q in 0..nd {
            let fd = (rp[q] - rm[q]) / (2.0 * h);
            err_k = err_k.max((fd - k[q * nd + s]).abs() / kmax);
            asym = asym.max((k[q * nd + s] - k[s * nd + q]).abs() / kmax);
        }
    }
    (err_r, err_k, asym)
}

#[test]
fn bare_shell_energy_residual_tangent_agree_with_finite_differences() {
    for seed in 0..20 {
        let (er, ek, asym) = check(&case(seed, false));
        assert!(er < 1e-7 && ek < 1e-7, "seed {seed}: residual err {er:e}, tangent err {ek:e}");
        assert!(asym < 1e-13, "tangent not symmetric: {asym:e}");
    }
}

#[test]
fn stimulus_and_density_ratio_terms_agree_with_finite_differences() {
    for seed in 100..120 {
        let (er, ek, _) = check(&case(seed, true));
        assert!(er < 1e-7 && ek < 1e-7, "seed {seed}: residual err {er:e}, tangent err {ek:e}");
    }
}

/// The general (coupled, B ≠ 0) path of the kernel, bare and with stimulus, at the same
/// central differences as the uncoupled path (h = 1e-5; measured worst 1.2e-9, bound 1e-8).
#[test]
fn coupled_section_energy_residual_tangent_agree_with_finite_differences() {
    let worst = worst_fd((300..320).map(|seed| (seed, coupled_case(seed, seed % 2 == 0))), 1e-8);
    eprintln!("coupled kernel: worst relative error {worst:.1e}");
}

/// The worst residual and tangent error of `cases` (by seed) against central differences,
/// each asserted below `bound`, with an exactly symmetric tangent.
fn worst_fd(cases: impl Iterator<Item = (u64, Case)>, bound: f64) -> f64 {
    let mut worst = 0.0f64;
    for (seed, c) in cases {
        let (er, ek, asym) = check(&c);
        worst = worst.max(er).max(ek);
        assert!(er < bound && ek < bound, "seed {seed}: residual err {er:e}, tangent err {ek:e}");
        assert!(asym < 1e-13, "tangent not symmetric: {asym:e}");
    }
    worst
}

/// The Helfrich part of a surface material (energy a non-quadratic function of the current
/// forms), with and without Koiter bending and stimulus, at the same central differences
/// (h = 1e-5; measured worst 1.6e-9 over these seeds, bound 5e-9).
#[test]
fn surface_material_energy_residual_tangent_agree_with_finite_differences() {
    let worst = worst_fd((400..420).map(|seed| (seed, surface_case(seed, seed % 3 == 0))), 5e-9);
    eprintln!("surface kernel: worst relative error {worst:.1e}");
}

/// The Helfrich energy the kernel adds is `J [(κ/2)(2H − 2c₀)² + κ_G K]` per reference area
/// (J = da/dA), with H and K from the current forms' own formulas (`Forms::mean_curvature`,
/// `gaussian_curvature`): round-off agreement at random states.
#[test]
fn surface_material_energy_is_the_helfrich_density() {
    for seed in 500..510 {
        let mut c = surface_case(seed, false);
        c.section.bending = nalgebra::Matrix3::zeros();
        c.section.membrane = nalgebra::Matrix3::zeros();
        let h = *c.section.surface().unwrap();
        let b = BasisDerivs { d: [&c.basis[0], &c.basis[1]], dd: [&c.basis[2], &c.basis[3], &c.basis[4]] };
        let rf = Forms::new(c.reference).unwrap();
        let cur = Forms::new(current_frame(&c.reference, &b, &c.u)).unwrap();
        let j = cur.jacobian / rf.jacobian;
        let hm = cur.mean_curvature();
        let expected = 0.7
            * j
            * (0.5 * h.bending * (2.0 * hm - 2.0 * h.spontaneous).powi(2) + h.gaussian * cur.gaussian_curvature());
        let (e, _, _) = eval(&c, &c.u, Order::Energy);
        assert!((e - expected).abs() <= 1e-13 * expected.abs().max(1.0), "seed {seed}: {e} vs {expected}");
    }
}

/// With `B = 0` written explicitly the general path is not taken; the coupled energy reduces to
/// the uncoupled one plus `(ε−ε̄)·B(κ−κ̄)`, split equally between the stretching and bending parts.
#[test]
fn coupling_energy_is_the_mixed_product() {
    let c = coupled_case(41, true);
    let b = BasisDerivs { d: [&c.basis[0], &c.basis[1]], dd: [&c.basis[2], &c.basis[3], &c.basis[4]] };
    let rf = Forms::new(c.reference).unwrap();
    let cur = Forms::new(current_frame(&c.reference, &b, &c.u)).unwrap();
    let nd = c.u.len();
    let energy = |s: &Section| {
        let (mut e, mut r, mut k) = (Energy::default(), vec![0.0; nd], vec![0.0; nd * nd]);
        add_point(&rf, &cur, s, &c.natural, &b, 0.7, Order::Energy, &mut e, &mut r, &mut k);
        e
    };
    let bare =
        Section::with(c.section.membrane, c.section.bending, nalgebra::Matrix3::zeros(), c.section.surface().copied());
    let (eps, kap) = strains(&rf, &cur);
    let (de, dk) = (eps - c.natural.strain, kap - c.natural.bending);
    let mixed = 0.7 * c.natural.density_ratio * de.dot(&(c.section.coupling() * dk));
    let (with, without) = (energy(&c.section), energy(&bare));
    assert!((with.total() - without.total() - mixed).abs() <= 1e-14 * with.total().abs().max(mixed.abs()));
    assert!((with.stretching - without.stretching - 0.5 * mixed).abs() <= 1e-14 * with.total().abs());
}

#[test]
fn natural_state_is_stress_free() {
    // When the current forms equal the natural forms, residual and energy vanish.
    let c = case(7, false);
    let rf = Forms::new(c.reference).unwrap();
    let b = BasisDerivs { d: [&c.basis[0], &c.basis[1]], dd: [&c.basis[2], &c.basis[3], &c.basis[4]] };
    let cur = Forms::new(current_frame(&c.reference, &b, &c.u)).unwrap();
    let nat = Natural::from_forms(&rf, cur.metric, cur.curvature, 2.0);
    let nd = c.u.len();
    let (mut e, mut r, mut k) = (Energy::default(), vec![0.0; nd], vec![0.0; nd * nd]);
    add_point(&rf, &cur, &c.section, &nat, &b, 1.0, Order::Residual, &mut e, &mut r, &mut k);
    assert!(e.total().abs() < 1e-28, "energy {}", e.total());
    assert!(r.iter().all(|x| x.abs() < 1e-14), "residual {:?}", r);
}

/// The point's parameter rate `∂R/∂p` for random rates of every point datum (membrane and
/// bending section, natural strain and curvature, density ratio) against the central difference
/// of the residual along the data line `data(p) = data + p·rate`, at random states. R is a
/// polynomial of degree 2 in p on that line (ρ_r times the resultants; degree 4 with a surface
/// material's c₀), so the difference is exact up to round-off, O(ε/h) relative with h = 1e-5,
/// plus O(h²) with c₀: measured ≤ 2.4e-10 over the 20 seeds; bound 1e-9 (4×). The in-pass form must give the same rate and leave residual and tangent
/// unchanged.
#[test]
fn point_rate_agrees_with_residual_difference_along_the_data() {
    let mut worst = 0.0f64;
    for seed in 200..220 {
        // Seeds with a coupled section and a coupling rate, and with a surface material and
        // rates of its moduli.
        let c = match seed % 3 {
            0 => case(seed, true),
            1 => coupled_case(seed, true),
            _ => surface_case(seed, true),
        };
        let mut rng = StdRng::seed_from_u64(seed);
        let sym = |rng: &mut StdRng| {
            let m = nalgebra::Matrix3::from_fn(|_, _| rng.random_range(-0.3..0.3));
            m + m.transpose()
        };
        let coupling = if c.section.is_coupled() { sym(&mut rng) * 0.3 } else { nalgebra::Matrix3::zeros() };
        let surface = if c.section.surface().is_some() { helfrich(&mut rng) } else { surface::Helfrich::zero() };
        let sr = SectionRate { membrane: sym(&mut rng), bending: sym(&mut rng), coupling, surface };
        let nr = NaturalRate { strain: rv(&mut rng, 0.1), bending: rv(&mut rng, 0.4), density_ratio: 0.7 };
        let at = |p: f64| {
            let section = Section::with(
                c.section.membrane + sr.membrane * p,
                c.section.bending + sr.bending * p,
                c.section.coupling() + sr.coupling * p,
                c.section.surface().map(|h| surface::Helfrich {
                    bending: h.bending + sr.surface.bending * p,
                    gaussian: h.gaussian + sr.surface.gaussian * p,
                    spontaneous: h.spontaneous + sr.surface.spontaneous * p,
                }),
            );
            let natural = Natural {
                strain: c.natural.strain + nr.strain * p,
                bending: c.natural.bending + nr.bending * p,
                density_ratio: c.natural.density_ratio + nr.density_ratio * p,
            };
            (section, natural)
        };
        let b = BasisDerivs { d: [&c.basis[0], &c.basis[1]], dd: [&c.basis[2], &c.basis[3], &c.basis[4]] };
        let rf = Forms::new(c.reference).unwrap();
        let cur = Forms::new(current_frame(&c.reference, &b, &c.u)).unwrap();
        let nd = c.u.len();
        let residual = |p: f64| {
            let (s, n) = at(p);
            let (mut e, mut r, mut k) = (Energy::default(), vec![0.0; nd], vec![0.0; nd * nd]);
            add_point(&rf, &cur, &s, &n, &b, 0.7, Order::Residual, &mut e, &mut r, &mut k);
            r
        };
        let mut rate = vec![0.0; nd];
        add_point_rate(&rf, &cur, &c.section, &c.natural, &sr, &nr, &b, 0.7, &mut rate);
        let h = 1e-5;
        let (rp, rm) = (residual(h), residual(-h));
        let scale = rate.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let err = (0..nd).map(|i| (rate[i] - (rp[i] - rm[i]) / (2.0 * h)).abs()).fold(0.0, f64::max) / scale;
        worst = worst.max(err);
        assert!(err < 1e-9, "seed {seed}: rate error {err:e}");
        // In the same pass: same rate, same residual and tangent as without it.
        let (mut e1, mut r1, mut k1) = (Energy::default(), vec![0.0; nd], vec![0.0; nd * nd]);
        let (mut e2, mut r2, mut k2) = (Energy::default(), vec![0.0; nd], vec![0.0; nd * nd]);
        let mut rate2 = vec![0.0; nd];
        add_point(&rf, &cur, &c.section, &c.natural, &b, 0.7, Order::Tangent, &mut e1, &mut r1, &mut k1);
        let req = RateRequest { section: &sr, natural: &nr, out: &mut rate2 };
        add_point_with_rate(
            &rf,
            &cur,
            &c.section,
            &c.natural,
            &b,
            0.7,
            Order::Tangent,
            &mut e2,
            &mut r2,
            &mut k2,
            Some(req),
        );
        assert!(e1 == e2 && r1 == r2 && k1 == k2 && rate == rate2, "seed {seed}: the in-pass rate differs or disturbs");
    }
    eprintln!("point rate: worst relative error {worst:.1e}");
}

/// The element-level contraction ([`TangentBatch`], one matrix product over the element's points)
/// against the per-point contraction of each point's Hessian, summed: the same sums in another
/// order, so they agree to round-off. Measured: 2.5e-16 relative to max |K| (n = 6, 9, 16, 25;
/// the column blocks of 4 and their remainders); asserted at 2.5e-15. Also exactly symmetric.
#[test]
fn element_batch_equals_the_sum_of_point_contractions() {
    for (n, seed) in [(6, 11), (9, 12), (16, 13), (25, 14)] {
        let mut rng = StdRng::seed_from_u64(seed);
        let (nd, mut batch) = (3 * n, TangentBatch::default());
        let (mut k_points, mut k_batch) = (vec![0.0; nd * nd], vec![0.0; nd * nd]);
        batch.start(n);
        for _ in 0..4 {
            let mut c = case(rng.random(), true);
            c.basis = (0..5).map(|_| (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
            let b = BasisDerivs { d: [&c.basis[0], &c.basis[1]], dd: [&c.basis[2], &c.basis[3], &c.basis[4]] };
            let u: Vec<f64> = (0..nd).map(|_| rng.random_range(-0.15..0.15)).collect();
            let rf = Forms::new(c.reference).unwrap();
            let cur = Forms::new(current_frame(&c.reference, &b, &u)).unwrap();
            let (mut e, mut r) = (Energy::default(), vec![0.0; nd]);
            let pt = PointData {
                reference: &rf,
                current: &cur,
                section: &c.section,
                natural: &c.natural,
                basis: b,
                weight: 0.7,
            };
            let h =
                add_point_terms(&pt, Order::Tangent, &mut e, &mut r, None).expect("a tangent order gives the Hessian");
            h.add_tangent(&b, &mut k_points);
            batch.push(&h, &b);
        }
        batch.add_to(&mut k_batch);
        let kmax = k_points.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = k_points.iter().zip(&k_batch).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / kmax;
        println!("n = {n}: batch vs points {diff:.1e}");
        assert!(diff < 2.5e-15, "n = {n}: {diff:e}");
        for r in 0..nd {
            for s in 0..nd {
                assert!(k_batch[r * nd + s] == k_batch[s * nd + r], "n = {n}: K[{r}][{s}] not symmetric");
            }
        }
    }
}
