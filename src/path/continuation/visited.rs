//! The states a run has computed ([`Visited`]): its paths' accepted segments, to recognize a
//! path that comes back onto them, and its simple bifurcations, which other branches cross.

use super::{wdot, State};
use crate::path::problem::{dot, norm};

/// The accepted segments of a run's paths, each as a fingerprint of its two ends — the
/// unknowns projected on `K` fixed pseudo-random directions (scaled by the path weight w) and
/// p — so that a path coming back onto computed states is recognized in O(K) per segment
/// whatever the number of unknowns (random projections keep distances to within tens of per
/// cent, enough to tell "on the old curve" from "a step away").
pub struct Visited {
    n: usize,
    rows: Vec<f64>,
    segments: Vec<Segment>,
    branch: usize,
    index: usize,
    crossings: Vec<Crossing>,
}

/// A simple bifurcation located on one of the run's paths: a point other paths cross.
#[derive(Clone, Debug)]
pub struct Crossing {
    /// The located state (u, p).
    pub u: Vec<f64>,
    /// Its parameter.
    pub p: f64,
    /// Its error estimate in p.
    pub parameter_error: f64,
    /// The branch it was located on.
    pub branch: usize,
}

/// Directions of the fingerprint.
const K: usize = 16;

struct Segment {
    branch: usize,
    index: usize,
    a: [f64; K + 1],
    b: [f64; K + 1],
    /// Path length at its end.
    s: f64,
    /// Unstable count at its end.
    negative: Option<usize>,
}

impl Visited {
    /// An empty record for `n` unknowns, the current branch `branch`.
    pub fn new(n: usize, branch: usize) -> Self {
        // ±1/√K entries from a fixed integer hash (splitmix64), the same in every run.
        let rows = (0..K * n)
            .map(|i| {
                let mut z = (i as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                if (z ^ (z >> 31)) & 1 == 0 {
                    0.25
                } else {
                    -0.25
                }
            })
            .collect();
        Visited { n, rows, segments: Vec::new(), branch, index: 0, crossings: Vec::new() }
    }

    /// Records a simple bifurcation located on branch `branch` at `state` (error estimate
    /// `parameter_error` in p).
    pub fn add_crossing(&mut self, branch: usize, state: &State, parameter_error: f64) {
        self.crossings.push(Crossing { u: state.u.clone(), p: state.p, parameter_error, branch });
    }

    /// The bifurcation of another branch within `radius` (the path norm of weight `w`) of
    /// `state`, the nearest if several.
    pub fn crossing_near(&self, state: &State, radius: f64) -> Option<&Crossing> {
        let distance = |c: &Crossing| {
            let du: Vec<f64> = state.u.iter().zip(&c.u).map(|(a, b)| a - b).collect();
            wdot(state.w, &du, state.p - c.p, &du, state.p - c.p).sqrt()
        };
        self.crossings
            .iter()
            .filter(|c| c.branch != self.branch)
            .map(|c| (distance(c), c))
            .filter(|(d, _)| *d <= radius)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, c)| c)
    }

    /// The branch it records on.
    pub fn branch(&self) -> usize {
        self.branch
    }

    /// Records on branch `branch` from now on (a new branch starts its segments' count at 0; the
    /// current one — a restart continuing it — keeps its count).
    pub fn set_branch(&mut self, branch: usize) {
        if branch != self.branch {
            self.branch = branch;
            self.index = 0;
        }
    }

    fn fingerprint(&self, s: &State) -> [f64; K + 1] {
        let mut f = [0.0; K + 1];
        for (k, fk) in f.iter_mut().take(K).enumerate() {
            *fk = s.w * dot(&self.rows[k * self.n..(k + 1) * self.n], &s.u);
        }
        f[K] = s.p;
        f
    }

    /// Records the accepted segment from `a` to `b` (unstable count `negative` at `b`) of the
    /// current branch.
    pub fn add(&mut self, a: &State, b: &State, negative: Option<usize>) {
        let (fa, fb) = (self.fingerprint(a), self.fingerprint(b));
        let seg = Segment { branch: self.branch, index: self.index, a: fa, b: fb, s: b.s, negative };
        self.segments.push(seg);
        self.index += 1;
    }

    /// Why the segment from `a` to `b` (count `negative` at `b`) comes back onto a computed segment
    /// (its end within a tenth of a step of it, running along it, with the same unstable count),
    /// if it does. On its own branch the path must have gone
    /// away first — ten times further along the path than it is now from the old segment, and at
    /// least four steps — so that the two legs of a sharp turn (a fold), which run side by side
    /// near it, are not taken for a return.
    pub fn revisits(&self, a: &State, b: &State, negative: Option<usize>) -> Option<String> {
        let (fa, fb) = (self.fingerprint(a), self.fingerprint(b));
        let dir: Vec<f64> = (0..=K).map(|i| fb[i] - fa[i]).collect();
        let len = norm(&dir);
        for s in &self.segments {
            // The same state has the same stability: a different unstable count is another branch.
            if (s.branch == self.branch && s.index + 2 >= self.index) || s.negative != negative {
                continue;
            }
            let along = b.s - s.s;
            let sd: Vec<f64> = (0..=K).map(|i| s.b[i] - s.a[i]).collect();
            let sl = norm(&sd);
            if !(len > 0.0 && sl > 0.0) {
                continue;
            }
            let cos = dot(&dir, &sd) / (len * sl);
            let t = ((0..=K).map(|i| (fb[i] - s.a[i]) * sd[i]).sum::<f64>() / (sl * sl)).clamp(0.0, 1.0);
            let off: Vec<f64> = (0..=K).map(|i| fb[i] - s.a[i] - t * sd[i]).collect();
            let d = norm(&off);
            let gone_away = s.branch != self.branch || along >= (10.0 * d).max(4.0 * len);
            if d <= 0.1 * len.max(sl) && cos.abs() >= 0.9 && gone_away {
                let what =
                    if s.branch == self.branch { "a closed loop: it returned to its own" } else { "it retraces the" };
                let dirn = if cos > 0.0 { "in the same direction" } else { "backwards" };
                return Some(format!(
                    "{what} states of branch {} between p = {} and p = {} ({dirn})",
                    s.branch, s.a[K], s.b[K]
                ));
            }
        }
        None
    }
}
