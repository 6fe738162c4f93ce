//! The conditions at the two ends of a meridian, per displacement family, as substitutions of
//! the first two coefficients of each field (a value is the end coefficient, a slope is
//! proportional to the difference of the first two), and the removal of rigid motions from a
//! shell that no end holds.

use super::fourier::{Family, Field};

/// What holds an end of the meridian.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// Nothing.
    Free,
    /// The edge circle does not move (simple support).
    Pinned,
    /// The edge circle does not move or turn: displacement and the normal component of the
    /// meridian slope zero (the meridional stretch stays free).
    Clamped,
    /// A pole (r = 0): only the conditions that make the displacement smooth there.
    Pole,
    /// A symmetry plane normal to the axis: axial displacement held, the meridian slope of the
    /// radial and circumferential displacements zero (the end expands and turns freely about
    /// the axis, and does not tilt).
    Symmetry,
}

/// Coefficient substitutions `c := Σ f·c'` of one family, resolved so that every right side
/// names free coefficients only.
#[derive(Clone, Debug)]
pub struct Substitutions {
    subs: Vec<Option<Vec<(usize, f64)>>>,
}

impl Substitutions {
    /// No substitution on `n` coefficients.
    pub fn new(n: usize) -> Self {
        Substitutions { subs: vec![None; n] }
    }

    /// Whether coefficient c is free.
    pub fn is_free(&self, c: usize) -> bool {
        self.subs[c].is_none()
    }

    /// `c := Σ f·c'` (an empty sum sets c to zero); the right side is expressed through the
    /// substitutions made so far, and every earlier substitution that used c is updated.
    pub fn set(&mut self, c: usize, rhs: &[(usize, f64)]) {
        if !self.is_free(c) {
            return;
        }
        let mut expanded = Vec::new();
        for &(k, f) in rhs {
            match &self.subs[k] {
                None => expanded.push((k, f)),
                Some(e) => expanded.extend(e.iter().map(|&(j, g)| (j, f * g))),
            }
        }
        expanded.retain(|&(k, _)| k != c);
        for s in self.subs.iter_mut().flatten() {
            if let Some(pos) = s.iter().position(|&(k, _)| k == c) {
                let (_, f) = s.remove(pos);
                s.extend(expanded.iter().map(|&(j, g)| (j, f * g)));
            }
        }
        self.subs[c] = Some(expanded);
    }

    /// The homogeneous constraint `Σ a_k c_k = 0`: expressed in the free coefficients, and the
    /// one with the largest factor substituted by the others. False when it is already met.
    pub fn constrain(&mut self, terms: &[(usize, f64)]) -> bool {
        let mut free: Vec<(usize, f64)> = Vec::new();
        for &(k, a) in terms {
            let expanded = match &self.subs[k] {
                None => vec![(k, a)],
                Some(e) => e.iter().map(|&(j, g)| (j, a * g)).collect(),
            };
            for (j, f) in expanded {
                match free.iter_mut().find(|t| t.0 == j) {
                    Some(t) => t.1 += f,
                    None => free.push((j, f)),
                }
            }
        }
        let scale = free.iter().fold(0.0f64, |m, t| m.max(t.1.abs()));
        free.retain(|t| t.1.abs() > 1e-14 * scale);
        let Some(&(pivot, a)) = free.iter().max_by(|x, y| x.1.abs().total_cmp(&y.1.abs())) else {
            return false;
        };
        let rhs: Vec<(usize, f64)> = free.iter().filter(|t| t.0 != pivot).map(|&(j, f)| (j, -f / a)).collect();
        self.set(pivot, &rhs);
        true
    }

    /// Whether the coefficients `z` satisfy every substitution (to 1e-9 of their size).
    pub fn admits(&self, z: &[f64]) -> bool {
        let size = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        self.subs.iter().enumerate().all(|(c, s)| match s {
            None => true,
            Some(e) => (z[c] - e.iter().map(|&(k, f)| f * z[k]).sum::<f64>()).abs() <= 1e-9 * size,
        })
    }

    /// Equation numbers of the free coefficients (in coefficient order) and each
    /// coefficient's expansion `[(equation, factor)]`.
    pub fn equations(&self) -> (usize, Vec<Vec<(usize, f64)>>) {
        let mut eq = vec![usize::MAX; self.subs.len()];
        let mut n = 0;
        for (c, s) in self.subs.iter().enumerate() {
            if s.is_none() {
                eq[c] = n;
                n += 1;
            }
        }
        let expansion = self
            .subs
            .iter()
            .enumerate()
            .map(|(c, s)| match s {
                None => vec![(eq[c], 1.0)],
                Some(e) => {
                    let mut terms: Vec<(usize, f64)> = Vec::new();
                    for &(k, f) in e {
                        match terms.iter_mut().find(|t| t.0 == eq[k]) {
                            Some(t) => t.1 += f,
                            None => terms.push((eq[k], f)),
                        }
                    }
                    terms.retain(|t| t.1 != 0.0);
                    terms
                }
            })
            .collect();
        (n, expansion)
    }
}

/// The coefficient index of function i, field f for a family with `nf` fields.
pub fn coefficient(nf: usize, i: usize, f: usize) -> usize {
    nf * i + f
}

/// Applies the condition `end` at one end of the meridian: `ends = (end function, next
/// function)` (0, 1 at the start; m−1, m−2 at the end) and `normal` the reference meridian
/// normal (r, z) there (for the clamp).
pub fn apply(subs: &mut Substitutions, family: Family, end: End, ends: (usize, usize), normal: [f64; 2]) {
    let fields = family.fields();
    let nf = fields.len();
    let idx = |field: Field| fields.iter().position(|f| *f == field);
    let (i0, i1) = ends;
    let value = |f: usize| coefficient(nf, i0, f);
    let next = |f: usize| coefficient(nf, i1, f);
    match end {
        End::Free => {}
        End::Pinned => (0..nf).for_each(|f| subs.set(value(f), &[])),
        End::Clamped => {
            (0..nf).for_each(|f| subs.set(value(f), &[]));
            // With the end values zero, the end slope is along the next coefficients: its
            // normal component n_r q_r + n_z q_z vanishes.
            if let (Some(r), Some(z)) = (idx(Field::Radial), idx(Field::Axial)) {
                if normal[1].abs() >= normal[0].abs() {
                    subs.set(next(z), &[(next(r), -normal[0] / normal[1])]);
                } else {
                    subs.set(next(r), &[(next(z), -normal[1] / normal[0])]);
                }
            }
        }
        End::Pole => pole(subs, family, &idx, value, next),
        End::Symmetry => {
            if let Some(z) = idx(Field::Axial) {
                subs.set(value(z), &[]);
            }
            for f in [Field::Radial, Field::Circumferential].into_iter().filter_map(&idx) {
                subs.set(next(f), &[(value(f), 1.0)]);
            }
        }
    }
}

/// The smoothness of `v_r cos nθ e_r + v_θ sin nθ e_θ + v_z cos nθ e_z` at r = 0 to first
/// order (finite bending energy): in Cartesian components the amplitudes of cos((n ± 1)θ) and
/// cos nθ must vanish like r^|n±1| and r^n.
fn pole(
    subs: &mut Substitutions,
    family: Family,
    idx: &dyn Fn(Field) -> Option<usize>,
    value: impl Fn(usize) -> usize,
    next: impl Fn(usize) -> usize,
) {
    let (r, t, z) = (idx(Field::Radial), idx(Field::Circumferential), idx(Field::Axial));
    let slope_zero = |subs: &mut Substitutions, f: usize| subs.set(next(f), &[(value(f), 1.0)]);
    match family {
        Family::Axisymmetric => {
            let (r, z) = (r.expect("radial field"), z.expect("axial field"));
            subs.set(value(r), &[]);
            slope_zero(subs, z);
        }
        Family::Twist => subs.set(value(t.expect("circumferential field")), &[]),
        Family::Wave(n) => {
            let (r, t, z) = (r.expect("radial"), t.expect("circumferential"), z.expect("axial"));
            match n {
                1 => {
                    subs.set(value(z), &[]);
                    subs.set(value(t), &[(value(r), -1.0)]);
                    slope_zero(subs, r);
                    slope_zero(subs, t);
                }
                2 => {
                    [r, t, z].iter().for_each(|&f| subs.set(value(f), &[]));
                    subs.set(next(z), &[]);
                    subs.set(next(t), &[(next(r), -1.0)]);
                }
                _ => [r, t, z].iter().for_each(|&f| {
                    subs.set(value(f), &[]);
                    subs.set(next(f), &[]);
                }),
            }
        }
    }
}

/// The rigid motions of a family in its coefficients, from the control points `(r_i, z_i)`:
/// the axial translation (n = 0), the rotation about the axis (twist), a lateral translation
/// and the rotation about a lateral axis (n = 1).
pub fn rigid_motions(family: Family, control: &[[f64; 2]]) -> Vec<Vec<f64>> {
    let m = control.len();
    let per = |f: &dyn Fn(usize) -> Vec<f64>| (0..m).flat_map(f).collect::<Vec<f64>>();
    match family {
        Family::Axisymmetric => vec![per(&|_| vec![0.0, 1.0])],
        Family::Twist => vec![per(&|i| vec![control[i][0]])],
        Family::Wave(1) => {
            vec![per(&|_| vec![1.0, -1.0, 0.0]), per(&|i| vec![control[i][1], -control[i][1], -control[i][0]])]
        }
        Family::Wave(_) => Vec::new(),
    }
}

/// Sets one free coefficient per rigid motion the end conditions leave free (those they admit)
/// to zero, chosen so that the motions are not in the remaining space: the quadratic form on
/// that space has the inertia of the whole less the rigid motions' zero eigenvalues (any
/// complement of a null space carries the same form).
pub fn remove_rigid(subs: &mut Substitutions, motions: &[Vec<f64>]) {
    let admitted: Vec<&Vec<f64>> = motions.iter().filter(|z| subs.admits(z)).collect();
    let mut chosen: Vec<(usize, Vec<f64>)> = Vec::new();
    for z in admitted {
        let mut z = z.clone();
        for (c, zc) in &chosen {
            let f = z[*c] / zc[*c];
            z.iter_mut().zip(zc).for_each(|(a, b)| *a -= f * b);
        }
        let best = (0..z.len())
            .filter(|&c| subs.is_free(c))
            .max_by(|&a, &b| z[a].abs().total_cmp(&z[b].abs()))
            .filter(|&c| z[c].abs() > 1e-9 * z.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        if let Some(c) = best {
            subs.set(c, &[]);
            chosen.push((c, z));
        }
    }
}
