//! 1-D B-spline bases: knot-span search (Piegl & Tiller A2.1) and basis functions with
//! derivatives (A2.3), open (clamped) and periodic.

use super::SplineError;

/// Knot span `s` (t_s <= u < t_{s+1}, non-empty) of a degree-`p` knot vector, restricted to the
/// domain [t_p, t_{n}] with n = len - p - 1. `u` is clamped to the domain; u == b (and NaN,
/// harmlessly) map to the last non-empty span.
pub(crate) fn find_span(knots: &[f64], p: usize, u: f64) -> usize {
    let n = knots.len() - p - 1;
    // Negated so that NaN takes this (harmless) branch too.
    if !(u < knots[n]) {
        let mut s = n - 1;
        while s > p && knots[s] == knots[s + 1] {
            s -= 1;
        }
        return s;
    }
    if u <= knots[p] {
        return last_index_at_or_below(knots, p, n, knots[p]);
    }
    last_index_at_or_below(knots, p, n, u)
}

/// Largest s in [lo, hi) with knots[s] <= u, assuming knots[lo] <= u < knots[hi] (bisection).
fn last_index_at_or_below(knots: &[f64], lo: usize, hi: usize, u: f64) -> usize {
    let (mut lo, mut hi) = (lo, hi);
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if u < knots[mid] {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// Knot-span indices of the non-empty spans of the domain, in order (one per element).
pub(crate) fn element_spans(knots: &[f64], p: usize) -> Vec<usize> {
    let n = knots.len() - p - 1;
    (p..n).filter(|&s| knots[s] < knots[s + 1]).collect()
}

/// Distinct knot values of the domain [t_p, t_n] (element boundaries).
pub(crate) fn domain_breakpoints(knots: &[f64], p: usize) -> Vec<f64> {
    let n = knots.len() - p - 1;
    let mut out: Vec<f64> = element_spans(knots, p).iter().map(|&s| knots[s]).collect();
    out.push(knots[n]);
    out
}

/// Non-zero basis functions N_{s-p..=s} of degree `p` and their derivatives 0..=nd at `u` in
/// span `s` (Piegl & Tiller A2.3). Result `ders[k][j]` is the k-th derivative of N_{s-p+j};
/// rows k > p are zero. `u` may lie slightly outside the span: the span's polynomial piece is
/// evaluated, which is what one-sided evaluation on an element boundary needs.
pub(crate) fn ders_basis_funs(s: usize, u: f64, p: usize, nd: usize, knots: &[f64]) -> Vec<Vec<f64>> {
    let ndu = basis_table(s, u, p, knots);
    let mut ders = vec![vec![0.0; p + 1]; nd + 1];
    for j in 0..=p {
        ders[0][j] = ndu[j][p];
    }
    for r in 0..=p {
        derivative_column(&ndu, p, r, nd.min(p), &mut ders);
    }
    // Multiply by p!/(p-k)! to turn the difference table into derivatives.
    let mut fac = p as f64;
    for k in 1..=nd.min(p) {
        for d in ders[k].iter_mut() {
            *d *= fac;
        }
        fac *= (p - k) as f64;
    }
    ders
}

/// Triangular table of A2.3: upper part the basis values of degrees 0..=p, lower part the knot
/// differences (all > 0 because span s is non-empty).
fn basis_table(s: usize, u: f64, p: usize, knots: &[f64]) -> Vec<Vec<f64>> {
    let mut ndu = vec![vec![0.0; p + 1]; p + 1];
    let mut left = vec![0.0; p + 1];
    let mut right = vec![0.0; p + 1];
    ndu[0][0] = 1.0;
    for j in 1..=p {
        left[j] = u - knots[s + 1 - j];
        right[j] = knots[s + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    ndu
}

/// Derivatives 1..=nd (unscaled) of function r of the span, written into ders[k][r].
fn derivative_column(ndu: &[Vec<f64>], p: usize, r: usize, nd: usize, ders: &mut [Vec<f64>]) {
    let (p_i, r_i) = (p as isize, r as isize);
    let mut a = [vec![0.0; p + 1], vec![0.0; p + 1]];
    let (mut s1, mut s2) = (0usize, 1usize);
    a[0][0] = 1.0;
    for k in 1..=nd {
        let k_i = k as isize;
        let (rk, pk) = (r_i - k_i, (p_i - k_i) as usize);
        let mut d = 0.0;
        if rk >= 0 {
            a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
            d = a[s2][0] * ndu[rk as usize][pk];
        }
        let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
        let j2 = if r_i - 1 <= pk as isize { k - 1 } else { p - r };
        for j in j1..=j2 {
            let c = (rk + j as isize) as usize;
            a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][c];
            d += a[s2][j] * ndu[c][pk];
        }
        if r <= pk {
            a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
            d += a[s2][k] * ndu[r][pk];
        }
        ders[k][r] = d;
        std::mem::swap(&mut s1, &mut s2);
    }
}

/// Check a clamped knot vector of degree p: finite, nondecreasing, end multiplicity exactly
/// p+1, interior multiplicity <= max(p, 1) (so the basis is at least C^0 for p >= 1), a < b.
pub(crate) fn validate_open_knots(p: usize, knots: &[f64]) -> Result<(), SplineError> {
    let bad = |m: String| Err(SplineError::Knots(m));
    if knots.len() < 2 * p + 2 {
        return bad(format!("degree {p} needs at least {} knots, got {}", 2 * p + 2, knots.len()));
    }
    if let Some(i) = knots.iter().position(|t| !t.is_finite()) {
        return bad(format!("knot {i} is not finite ({})", knots[i]));
    }
    if let Some(i) = (1..knots.len()).find(|&i| knots[i] < knots[i - 1]) {
        return bad(format!(
            "knots must be nondecreasing, but knot {i} = {} < knot {} = {}",
            knots[i],
            i - 1,
            knots[i - 1]
        ));
    }
    let (m, a, b) = (knots.len(), knots[0], knots[knots.len() - 1]);
    // Negated comparisons here and below reject NaN as well.
    if !(a < b) {
        return bad(format!("domain is empty: first knot {a}, last knot {b}"));
    }
    if knots[p] != a || knots[p + 1] == a {
        return bad(format!("first knot {a} must have multiplicity exactly {} (clamped)", p + 1));
    }
    if knots[m - 1 - p] != b || knots[m - 2 - p] == b {
        return bad(format!("last knot {b} must have multiplicity exactly {} (clamped)", p + 1));
    }
    let max_mult = p.max(1);
    for bp in domain_breakpoints(knots, p).iter().skip(1) {
        let mult = knots.iter().filter(|&&t| t == *bp).count();
        if *bp < b && mult > max_mult {
            return bad(format!("interior knot {bp} has multiplicity {mult} > {max_mult}"));
        }
    }
    Ok(())
}

/// Check breakpoints: at least two, finite, strictly increasing.
fn validate_breakpoints(bps: &[f64]) -> Result<(), SplineError> {
    let bad = |m: String| Err(SplineError::Breakpoints(m));
    if bps.len() < 2 {
        return bad(format!("need at least 2 breakpoints, got {}", bps.len()));
    }
    if let Some(i) = bps.iter().position(|t| !t.is_finite()) {
        return bad(format!("breakpoint {i} is not finite ({})", bps[i]));
    }
    if let Some(i) = (1..bps.len()).find(|&i| bps[i] <= bps[i - 1]) {
        return bad(format!(
            "breakpoints must be strictly increasing, but {} at {i} <= {} at {}",
            bps[i],
            bps[i - 1],
            i - 1
        ));
    }
    Ok(())
}

/// Uniform breakpoints a..=b with n elements (last set to b exactly).
fn uniform_breakpoints(n_elements: usize, domain: (f64, f64)) -> Result<Vec<f64>, SplineError> {
    let (a, b) = domain;
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(SplineError::Domain(a, b));
    }
    if n_elements == 0 {
        return Err(SplineError::Breakpoints("need at least 1 element, got 0".into()));
    }
    let h = (b - a) / n_elements as f64;
    let mut bps: Vec<f64> = (0..n_elements).map(|i| a + h * i as f64).collect();
    bps.push(b);
    Ok(bps)
}

/// 1-D B-spline basis (non-rational), open (clamped) or periodic.
///
/// A periodic basis is stored as an unclamped knot vector extended by p periodic knots on each
/// side of [a, b]; its functions i and i + n_elements are identified, so function indices wrap.
#[derive(Clone, Debug, PartialEq)]
pub struct BsplineBasis {
    degree: usize,
    knots: Vec<f64>,
    periodic: bool,
    /// Knot-span index of each element (cached; derived from `knots`).
    spans: Vec<usize>,
}

/// Values of the non-zero basis functions at a point.
#[derive(Clone, Debug)]
pub struct BasisValues {
    /// Global function indices (wrapped modulo n_functions for periodic bases), length p+1.
    pub indices: Vec<usize>,
    /// `ders[k][j]` = k-th derivative of function `indices[j]` (per parameter unit^k).
    pub ders: Vec<Vec<f64>>,
}

impl BsplineBasis {
    /// Clamped, uniform, single interior knots: C^{p-1}. domain = (a, b).
    pub fn open_uniform(degree: usize, n_elements: usize, domain: (f64, f64)) -> Result<Self, SplineError> {
        Self::open_from_breakpoints(degree, &uniform_breakpoints(n_elements, domain)?)
    }

    /// Clamped with single interior knots at the given strictly increasing breakpoints (first = a, last = b).
    pub fn open_from_breakpoints(degree: usize, breakpoints: &[f64]) -> Result<Self, SplineError> {
        validate_breakpoints(breakpoints)?;
        let (a, b) = (breakpoints[0], breakpoints[breakpoints.len() - 1]);
        let mut knots = vec![a; degree + 1];
        knots.extend_from_slice(&breakpoints[1..breakpoints.len() - 1]);
        knots.extend(std::iter::repeat_n(b, degree + 1));
        Self::open(degree, knots)
    }

    /// General clamped knot vector (end multiplicity p+1, nondecreasing, interior multiplicity
    /// <= p; for p = 0 interior multiplicity 1).
    pub fn open(degree: usize, knots: Vec<f64>) -> Result<Self, SplineError> {
        validate_open_knots(degree, &knots)?;
        let spans = element_spans(&knots, degree);
        Ok(Self { degree, knots, periodic: false, spans })
    }

    /// Periodic: C^{p-1} everywhere including the seam between b and a; n_functions ==
    /// n_elements, which must be >= p+1 so that the p+1 functions of an element are distinct.
    /// Breakpoints strictly increasing, first = a, last = b, period b - a.
    pub fn periodic_from_breakpoints(degree: usize, breakpoints: &[f64]) -> Result<Self, SplineError> {
        validate_breakpoints(breakpoints)?;
        let m = breakpoints.len() - 1;
        if m < degree + 1 {
            return Err(SplineError::TooFewElements { degree, min: degree + 1, got: m });
        }
        let period = breakpoints[m] - breakpoints[0];
        let (p, mi) = (degree as isize, m as isize);
        // Extended knots t_k, k = -p..=m+p, repeat the element lengths periodically.
        let knots = (-p..=mi + p)
            .map(|k| breakpoints[k.rem_euclid(mi) as usize] + period * k.div_euclid(mi) as f64)
            .collect::<Vec<f64>>();
        let spans = element_spans(&knots, degree);
        Ok(Self { degree, knots, periodic: true, spans })
    }

    /// Periodic with uniform breakpoints on `domain`; see [`Self::periodic_from_breakpoints`].
    pub fn periodic_uniform(degree: usize, n_elements: usize, domain: (f64, f64)) -> Result<Self, SplineError> {
        Self::periodic_from_breakpoints(degree, &uniform_breakpoints(n_elements, domain)?)
    }

    /// Polynomial degree p.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Whether the basis is periodic (seam between b and a).
    pub fn is_periodic(&self) -> bool {
        self.periodic
    }

    /// Full knot vector; for a periodic basis the extended (unclamped) one, p knots beyond each end.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// Number of (wrapped, for periodic) basis functions.
    pub fn n_functions(&self) -> usize {
        let n_ext = self.knots.len() - self.degree - 1;
        if self.periodic {
            n_ext - self.degree
        } else {
            n_ext
        }
    }

    /// Distinct element boundaries in the domain, a..=b.
    pub fn breakpoints(&self) -> Vec<f64> {
        domain_breakpoints(&self.knots, self.degree)
    }

    /// Greville abscissae (knot averages (t_{i+1} + … + t_{i+p}) / p), one per function, for
    /// collocation or interpolating boundary data; periodic ones are wrapped into [a, b).
    /// Degree 0 gives element midpoints.
    pub fn greville(&self) -> Vec<f64> {
        let (p, (a, b)) = (self.degree, self.domain());
        (0..self.n_functions())
            .map(|i| {
                let g = if p == 0 {
                    0.5 * (self.knots[i] + self.knots[i + 1])
                } else {
                    self.knots[i + 1..=i + p].iter().sum::<f64>() / p as f64
                };
                if self.periodic && g < a {
                    g + (b - a)
                } else {
                    g
                }
            })
            .collect()
    }

    /// Number of non-empty knot spans in the domain.
    pub fn n_elements(&self) -> usize {
        self.spans.len()
    }

    /// Parameter domain (a, b).
    pub fn domain(&self) -> (f64, f64) {
        let n = self.knots.len() - self.degree - 1;
        (self.knots[self.degree], self.knots[n])
    }

    /// Map u into the domain: wrap for periodic bases (b stays b), clamp for open ones.
    fn to_domain(&self, u: f64) -> f64 {
        let (a, b) = self.domain();
        if self.periodic && (u < a || u > b) {
            a + (u - a).rem_euclid(b - a)
        } else {
            u.clamp(a, b)
        }
    }

    /// Element index containing u (u == b belongs to the last element). Out-of-domain u is
    /// clamped (open) or wrapped by the period (periodic).
    pub fn element_of(&self, u: f64) -> usize {
        let s = find_span(&self.knots, self.degree, self.to_domain(u));
        match self.spans.binary_search(&s) {
            Ok(e) => e,
            Err(e) => e.min(self.spans.len() - 1),
        }
    }

    /// The p+1 basis functions non-zero on the element containing u, with derivatives 0..=n_deriv.
    pub fn eval(&self, u: f64, n_deriv: usize) -> BasisValues {
        let u = self.to_domain(u);
        self.eval_in_element(self.element_of(u), u, n_deriv)
    }

    /// Same but forcing the element (needed for u on an element boundary when integrating
    /// element-wise). An element index past the end is clamped to the last element; u is used
    /// as given (the element's polynomial piece is evaluated).
    pub fn eval_in_element(&self, element: usize, u: f64, n_deriv: usize) -> BasisValues {
        let s = self.spans[element.min(self.spans.len() - 1)];
        let p = self.degree;
        let nf = self.n_functions();
        let indices = (0..=p).map(|j| if self.periodic { (s - p + j) % nf } else { s - p + j }).collect();
        BasisValues { indices, ders: ders_basis_funs(s, u, p, n_deriv, &self.knots) }
    }
}
