//! The shell kernel's reference twin: the original pair-loop evaluation of a point's energy,
//! residual and tangent, written directly from THEORY §4 (per-DOF strain derivatives, every
//! DOF pair's material and geometric terms). The library's kernel contracts the energy's frame
//! Hessian instead; the tests compare the two (`shell_kernel_reference.rs`), and
//! `examples/kernel_bench.rs` times them. Kept here, out of the library: it is a reference,
//! not a code path.

use stimshell::shell::{strains, BasisDerivs, Energy, Forms, Natural, Order, Section, Voigt, V3};

/// First derivatives of the current strains for one DOF.
#[derive(Clone, Copy, Debug, Default)]
struct DofDeriv {
    /// Component i and function derivatives (N,1, N,2) of the DOF.
    comp: usize,
    n1: f64,
    n2: f64,
    /// `[N,11, N,22, N,12]`.
    nn: [f64; 3],
    /// `ε,r` (strain Voigt).
    eps: Voigt,
    /// `κ,r` (strain Voigt).
    kap: Voigt,
    /// `ã₃,r`.
    nt: V3,
    /// `|ã₃|,r`.
    jac: f64,
    /// `a₃,r`.
    n: V3,
}

fn unit(i: usize) -> V3 {
    let mut e = V3::zeros();
    e[i] = 1.0;
    e
}

/// First derivatives of the current strains for component `i` of a function with derivatives
/// `(n1, n2)` and `nn = [N,11, N,22, N,12]`.
fn dof_deriv(cur: &Forms, n1: f64, n2: f64, nn: [f64; 3], i: usize) -> DofDeriv {
    let [a1, a2] = cur.frame.a;
    let (a3, jac) = (cur.normal, cur.jacobian);
    let e = unit(i);
    let eps = Voigt::new(n1 * a1[i], n2 * a2[i], n1 * a2[i] + n2 * a1[i]);
    let nt = n1 * e.cross(&a2) + n2 * a1.cross(&e);
    let jr = a3.dot(&nt);
    let n = (nt - a3 * jr) / jac;
    let kc = |c: usize| -(nn[c] * a3[i] + cur.frame.da[c].dot(&n));
    let kap = Voigt::new(kc(0), kc(1), 2.0 * kc(2));
    DofDeriv { comp: i, n1, n2, nn, eps, kap, nt, jac: jr, n }
}

/// `v·(e_i × e_j)` for unit vectors: the Levi-Civita contraction.
fn cross_dot(v: &V3, i: usize, j: usize) -> f64 {
    if i == j {
        return 0.0;
    }
    let k = 3 - i - j;
    let sign = if (i + 1) % 3 == j { 1.0 } else { -1.0 };
    sign * v[k]
}

/// The moment weights `w = (m¹¹, m²², 2m¹²)` and `M = Σ_k w_k x,k`.
fn moment_vector(cur: &Forms, m_res: &Voigt) -> ([f64; 3], V3) {
    let w = [m_res[0], m_res[1], 2.0 * m_res[2]];
    (w, cur.frame.da[0] * w[0] + cur.frame.da[1] * w[1] + cur.frame.da[2] * w[2])
}

/// Per-DOF first derivatives of the current strains.
fn dof_derivs(cur: &Forms, basis: &BasisDerivs) -> Vec<DofDeriv> {
    let mut out = Vec::with_capacity(3 * basis.len());
    for k in 0..basis.len() {
        let (n1, n2) = (basis.d[0][k], basis.d[1][k]);
        let nn = [basis.dd[0][k], basis.dd[1][k], basis.dd[2][k]];
        for i in 0..3 {
            out.push(dof_deriv(cur, n1, n2, nn, i));
        }
    }
    out
}

/// Per-point constants of the geometric (stress) part of the tangent.
struct StressTerms<'a> {
    /// `M = Σ_k w_k m_k x,k` with `x,k` the second derivatives and w = (1, 1, 2).
    m_vec: V3,
    /// `M·a₃`.
    m_a3: f64,
    /// Per function: `Σ_k w_k m_k N_I,k`.
    m_n: &'a [f64],
    /// Per DOF: `M·ã₃,r`.
    m_nt: &'a [f64],
}

/// `Σ_k w_k N_I,k` for one DOF's function.
fn moment_n(d: &DofDeriv, w: &[f64; 3]) -> f64 {
    d.nn[0] * w[0] + d.nn[1] * w[1] + d.nn[2] * w[2]
}

/// Adds `w K_rs` for all DOF pairs of `dd` (material + geometric part) to the row-major
/// `tangent`, evaluating the upper triangle and mirroring it so the result is exactly symmetric.
#[allow(clippy::too_many_arguments)]
fn add_pair_tangent(
    cur: &Forms,
    st: &StressTerms,
    dd: &[DofDeriv],
    cm: &[Voigt],
    cb: &[Voigt],
    n_res: &Voigt,
    w: f64,
    tangent: &mut [f64],
) {
    let ndof = dd.len();
    for r in 0..ndof {
        for s in r..ndof {
            let mat = dd[r].eps.dot(&cm[s]) + dd[r].kap.dot(&cb[s]);
            let k = w * (mat + stress_part(cur, st, r, s, &dd[r], &dd[s], n_res));
            tangent[r * ndof + s] += k;
            if s != r {
                tangent[s * ndof + r] += k;
            }
        }
    }
}

/// `m:κ,rs + n:ε,rs` for one DOF pair: the geometric (stress) part of the tangent, with
/// `κ_αβ,rs = −(N_I,αβ a₃,s[i] + N_J,αβ a₃,r[j] + x,αβ·a₃,rs)` contracted with m through the
/// precomputed vector M (THEORY §4's a₃,rs formula dotted with M).
fn stress_part(cur: &Forms, st: &StressTerms, r: usize, s: usize, dr: &DofDeriv, ds: &DofDeriv, n_res: &Voigt) -> f64 {
    let (a3, jac) = (&cur.normal, cur.jacobian);
    let mut sum = 0.0;
    if dr.comp == ds.comp {
        sum += n_res[0] * dr.n1 * ds.n1 + n_res[1] * dr.n2 * ds.n2 + n_res[2] * (dr.n1 * ds.n2 + ds.n1 * dr.n2);
    }
    // ã₃,rs = (N_I,1 N_J,2 − N_J,1 N_I,2)(e_i × e_j)
    let c = dr.n1 * ds.n2 - ds.n1 * dr.n2;
    let jac_rs = ds.n.dot(&dr.nt) + c * cross_dot(a3, dr.comp, ds.comp);
    let m_nt_rs = c * cross_dot(&st.m_vec, dr.comp, ds.comp);
    let m_n_rs = m_nt_rs / jac - (st.m_nt[r] * ds.jac + st.m_nt[s] * dr.jac) / (jac * jac) - jac_rs * st.m_a3 / jac
        + 2.0 * dr.jac * ds.jac * st.m_a3 / (jac * jac);
    sum - (st.m_n[r / 3] * ds.n[dr.comp] + st.m_n[s / 3] * dr.n[ds.comp] + m_n_rs)
}

/// The original pair-loop kernel: the material and geometric parts of `K_rs` for every DOF
/// pair directly, with the contract of `stimshell::shell::add_point` (energy, residual and
/// tangent of one point, accumulated).
#[allow(clippy::too_many_arguments)]
pub fn add_point_reference(
    reference: &Forms,
    current: &Forms,
    section: &Section,
    natural: &Natural,
    basis: &BasisDerivs,
    weight: f64,
    order: Order,
    energy: &mut Energy,
    residual: &mut [f64],
    tangent: &mut [f64],
) {
    let (eps, kap) = strains(reference, current);
    let w = weight * natural.density_ratio;
    let (de, dk) = (eps - natural.strain, kap - natural.bending);
    let (n_res, m_res) = (section.membrane * de, section.bending * dk);
    energy.stretching += 0.5 * w * de.dot(&n_res);
    energy.bending += 0.5 * w * dk.dot(&m_res);
    if order == Order::Energy {
        return;
    }
    let dd = dof_derivs(current, basis);
    for (r, d) in dd.iter().enumerate() {
        residual[r] += w * (n_res.dot(&d.eps) + m_res.dot(&d.kap));
    }
    if order == Order::Residual {
        return;
    }
    let cm: Vec<Voigt> = dd.iter().map(|d| section.membrane * d.eps).collect();
    let cb: Vec<Voigt> = dd.iter().map(|d| section.bending * d.kap).collect();
    let (wm, m_vec) = moment_vector(current, &m_res);
    let m_n: Vec<f64> = dd.chunks(3).map(|c| moment_n(&c[0], &wm)).collect();
    let m_nt: Vec<f64> = dd.iter().map(|d| m_vec.dot(&d.nt)).collect();
    let st = StressTerms { m_vec, m_a3: m_vec.dot(&current.normal), m_n: &m_n, m_nt: &m_nt };
    add_pair_tangent(current, &st, &dd, &cm, &cb, &n_res, w, tangent);
}
