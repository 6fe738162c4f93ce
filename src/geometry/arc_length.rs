//! Arc-length parameters of closed directions.
//!
//! A closed direction of the exact NURBS map (a circle of rational quadratic arcs) runs at a
//! speed that is only C¹ across the arcs' joints, which a smooth periodic field cannot follow:
//! cos θ(v) is then carried to O(h²) only. The patch therefore parameterizes each closed
//! direction by the normalized arc length of its middle isoline (u = ½ for v, v = ½ for u):
//! for a surface of revolution v is the azimuth over 2π on every parallel, and cos 2πv is
//! carried to O(h^{p+1}). The surface is the same; only its parameter changes.

use crate::geometry::quadrature::gauss_legendre;
use crate::geometry::spline::{NurbsSurface, SurfaceDerivs};
use nalgebra::Vector3;

/// Sub-intervals per geometry span of the length table.
const SUB: usize = 16;
/// Gauss points per sub-interval (the speed is smooth in a span: exact to round-off).
const GAUSS: usize = 8;

/// The arc-length parameter of closed direction `dir`.
#[derive(Clone, Debug)]
pub struct ArcLength {
    dir: usize,
    /// Other parameter of the middle isoline.
    at: f64,
    /// NURBS parameters of the table's nodes, increasing from 0 to 1.
    nodes: Vec<f64>,
    /// Length of the isoline from 0 to each node, m.
    cumulative: Vec<f64>,
    /// dt/ds and d²t/ds² at each node (the quintic Hermite start of the inversion).
    slopes: Vec<[f64; 2]>,
}

impl ArcLength {
    /// The table of `surface`'s direction `dir`.
    pub fn new(surface: &NurbsSurface, dir: usize) -> Self {
        let mut a = ArcLength { dir, at: 0.5, nodes: vec![0.0], cumulative: vec![0.0], slopes: Vec::new() };
        for span in surface.breakpoints(dir).windows(2) {
            for k in 0..SUB {
                let (t0, t1) = (lerp(span, k as f64 / SUB as f64), lerp(span, (k + 1) as f64 / SUB as f64));
                let piece = a.length(surface, t0, t1);
                a.nodes.push(t1);
                a.cumulative.push(a.cumulative.last().unwrap() + piece);
            }
        }
        a.slopes = a.nodes.iter().map(|t| a.derivatives(surface, *t)).collect();
        a
    }

    /// dt/ds and d²t/ds² at NURBS parameter `t`.
    fn derivatives(&self, surface: &NurbsSurface, t: f64) -> [f64; 2] {
        let (g, dg) = self.speed(surface, t);
        let l = self.total();
        [l / g, -l * l * dg / (g * g * g)]
    }

    /// Total length of the middle isoline, m.
    pub fn total(&self) -> f64 {
        *self.cumulative.last().expect("nodes")
    }

    /// The arc-length parameter of NURBS parameter `t`.
    pub fn forward(&self, surface: &NurbsSurface, t: f64) -> f64 {
        let k = self.node_below(t);
        (self.cumulative[k] + self.length(surface, self.nodes[k], t)) / self.total()
    }

    /// The NURBS parameter t of arc-length parameter `s` and its first two derivatives
    /// dt/ds, d²t/ds².
    pub fn inverse(&self, surface: &NurbsSurface, s: f64) -> [f64; 3] {
        let target = s.clamp(0.0, 1.0) * self.total();
        let k = match self.cumulative.partition_point(|c| *c <= target) {
            0 => 0,
            i => (i - 1).min(self.nodes.len() - 2),
        };
        let (a, b) = (self.nodes[k], self.nodes[k + 1]);
        // The quintic Hermite interpolation of t(s) between the nodes starts Newton within about
        // 1e-12 of the root, so one or two iterations reach round-off.
        let mut t = self.hermite(k, target / self.total()).clamp(a, b);
        for _ in 0..8 {
            let f = self.cumulative[k] + self.length(surface, a, t) - target;
            let step = f / self.speed(surface, t).0;
            t = (t - step).clamp(a, b);
            if step.abs() <= 4.0 * f64::EPSILON * t.abs().max(b - a) {
                break;
            }
        }
        let [j1, j2] = self.derivatives(surface, t);
        [t, j1, j2]
    }

    /// The quintic Hermite interpolation of t(s) on the table interval `k`.
    fn hermite(&self, k: usize, s: f64) -> f64 {
        let l = self.total();
        let (s0, s1) = (self.cumulative[k] / l, self.cumulative[k + 1] / l);
        let h = s1 - s0;
        let x = (s - s0) / h;
        let (p0, p1) = (self.nodes[k], self.nodes[k + 1]);
        let ([d0, e0], [d1, e1]) = (self.slopes[k], self.slopes[k + 1]);
        let (x2, x3) = (x * x, x * x * x);
        let (x4, x5) = (x3 * x, x3 * x2);
        let h00 = 1.0 - 10.0 * x3 + 15.0 * x4 - 6.0 * x5;
        let h10 = x - 6.0 * x3 + 8.0 * x4 - 3.0 * x5;
        let h20 = 0.5 * (x2 - 3.0 * x3 + 3.0 * x4 - x5);
        let h01 = 10.0 * x3 - 15.0 * x4 + 6.0 * x5;
        let h11 = -4.0 * x3 + 7.0 * x4 - 3.0 * x5;
        let h21 = 0.5 * (x3 - 2.0 * x4 + x5);
        h00 * p0 + h10 * h * d0 + h20 * h * h * e0 + h01 * p1 + h11 * h * d1 + h21 * h * h * e1
    }

    /// Speed |∂X/∂t| of the middle isoline at `t` and its derivative.
    fn speed(&self, surface: &NurbsSurface, t: f64) -> (f64, f64) {
        let d = self.derivs(surface, t);
        let (x1, x2) = if self.dir == 1 { (d.xv, d.xvv) } else { (d.xu, d.xuu) };
        let g = x1.norm();
        (g, x1.dot(&x2) / g)
    }

    fn derivs(&self, surface: &NurbsSurface, t: f64) -> SurfaceDerivs {
        if self.dir == 1 {
            surface.eval_derivs(self.at, t)
        } else {
            surface.eval_derivs(t, self.at)
        }
    }

    /// Length of the middle isoline from `a` to `b` (within one span), m.
    fn length(&self, surface: &NurbsSurface, a: f64, b: f64) -> f64 {
        if b <= a {
            return 0.0;
        }
        gauss_legendre(GAUSS, a, b).iter().map(|(t, w)| w * self.speed(surface, *t).0).sum()
    }

    /// The table node at or below `t`.
    fn node_below(&self, t: f64) -> usize {
        self.nodes.partition_point(|n| *n <= t).saturating_sub(1).min(self.nodes.len() - 2)
    }
}

fn lerp(span: &[f64], f: f64) -> f64 {
    span[0] + (span[1] - span[0]) * f
}

/// Surface derivatives in the parameter s of direction `dir` from those in t, given
/// [t, dt/ds, d²t/ds²].
pub fn chain(mut d: SurfaceDerivs, dir: usize, [_, j1, j2]: [f64; 3]) -> SurfaceDerivs {
    let scale = |x: Vector3<f64>, f: f64| x * f;
    if dir == 1 {
        d.xvv = scale(d.xvv, j1 * j1) + scale(d.xv, j2);
        d.xv = scale(d.xv, j1);
        d.xuv = scale(d.xuv, j1);
    } else {
        d.xuu = scale(d.xuu, j1 * j1) + scale(d.xu, j2);
        d.xu = scale(d.xu, j1);
        d.xuv = scale(d.xuv, j1);
    }
    d
}
