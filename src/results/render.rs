//! Shaded orthographic pictures of triangulated surfaces: projection along a view direction,
//! a z-buffer, Lambert shading from a light fixed to the viewer, both sides lit (in two hues,
//! so the +a₃ side is told from the −a₃ side), 2×2 supersampling against jagged edges.
//! Knows nothing of shells: it draws points and triangles.

use crate::shell::V3;

/// A viewing direction: the viewer sits at azimuth A (about +z, from +x) and elevation E
/// (above the x–y plane), degrees, looking at the origin; +z is up on the screen unless E = ±90°.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Azimuth, degrees.
    pub azimuth_deg: f64,
    /// Elevation, degrees.
    pub elevation_deg: f64,
}

impl View {
    /// `iso` (A = −60°, E = 30°), `top` (looking down −z, x right, y up), `front` (looking
    /// along +y, x right, z up), `side` (looking along −x, y right, z up).
    pub fn named(name: &str) -> Option<Self> {
        let (a, e) = match name {
            "iso" => (-60.0, 30.0),
            "top" => (-90.0, 90.0),
            "front" => (-90.0, 0.0),
            "side" => (0.0, 0.0),
            _ => return None,
        };
        Some(View { azimuth_deg: a, elevation_deg: e })
    }

    /// Unit vectors: screen right, screen up, and towards the viewer.
    pub fn axes(&self) -> [V3; 3] {
        let (a, e) = (self.azimuth_deg.to_radians(), self.elevation_deg.to_radians());
        let toward = V3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
        let right = V3::new(-a.sin(), a.cos(), 0.0);
        [right, toward.cross(&right), toward]
    }
}

/// The two triangles of every cell of a `size` grid of points (u fastest), ordered so that their
/// normal (p₁ − p₀) × (p₂ − p₀) points along x,u × x,v: the surface's +a₃.
pub fn grid_triangles(size: [usize; 2]) -> Vec<[usize; 3]> {
    let [nx, ny] = size;
    let id = |i: usize, j: usize| i + nx * j;
    let mut t = Vec::with_capacity(2 * (nx.saturating_sub(1)) * (ny.saturating_sub(1)));
    for j in 0..ny.saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    t
}

/// World → panel pixels: one scale and centre for all panels of a picture, so that shapes
/// compare directly.
#[derive(Clone, Copy, Debug)]
pub struct Projection {
    axes: [V3; 3],
    /// Pixels per metre.
    pub scale: f64,
    centre: [f64; 2],
    panel: [usize; 2],
}

impl Projection {
    /// Fits all point sets into a `panel` (pixels) leaving `margin` pixels on every side.
    pub fn fit(view: &View, sets: &[&[V3]], panel: [usize; 2], margin: f64) -> Self {
        let axes = view.axes();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for x in sets.iter().flat_map(|s| s.iter()) {
            for (k, ax) in axes[..2].iter().enumerate() {
                let c = x.dot(ax);
                lo[k] = lo[k].min(c);
                hi[k] = hi[k].max(c);
            }
        }
        let span = [hi[0] - lo[0], hi[1] - lo[1]];
        let size = span[0].max(span[1]).max(f64::MIN_POSITIVE);
        // A span much smaller than the other (a flat plate seen edge-on) must not blow up.
        let fit = |k: usize| (panel[k] as f64 - 2.0 * margin).max(1.0) / span[k].max(1e-6 * size);
        let scale = fit(0).min(fit(1));
        Projection { axes, scale, centre: [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])], panel }
    }

    /// Panel pixel coordinates (x right, y down) and depth (larger is nearer the viewer).
    pub fn project(&self, x: &V3) -> [f64; 3] {
        let [r, u, t] = self.axes;
        [
            0.5 * self.panel[0] as f64 + (x.dot(&r) - self.centre[0]) * self.scale,
            0.5 * self.panel[1] as f64 - (x.dot(&u) - self.centre[1]) * self.scale,
            x.dot(&t),
        ]
    }
}

/// An RGB picture, 8 bits per channel, rows from the top.
#[derive(Clone, Debug)]
pub struct Canvas {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `3 (x + width y) + c`.
    pub rgb: Vec<u8>,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        Canvas { width, height, rgb: background.iter().copied().cycle().take(3 * width * height).collect() }
    }
}

/// Base colours of the two sides of a surface.
#[derive(Clone, Copy, Debug)]
pub struct Colours {
    /// The +a₃ side.
    pub front: [f64; 3],
    /// The −a₃ side.
    pub back: [f64; 3],
}

/// Supersampling factor per direction.
const SS: usize = 2;
/// Ambient share of the light, so faces edge-on to the light stay visible.
const AMBIENT: f64 = 0.4;

/// Draws `points`/`triangles` into the panel of `canvas` at `origin` (pixels) of the
/// projection's panel size, over what is there.
pub fn draw(
    canvas: &mut Canvas,
    origin: [usize; 2],
    proj: &Projection,
    points: &[V3],
    triangles: &[[usize; 3]],
    colours: &Colours,
) {
    let [pw, ph] = [proj.panel[0] * SS, proj.panel[1] * SS];
    let mut colour: Vec<Option<[f64; 3]>> = vec![None; pw * ph];
    let mut depth = vec![f64::NEG_INFINITY; pw * ph];
    let screen: Vec<[f64; 3]> = points
        .iter()
        .map(|x| {
            let [a, b, d] = proj.project(x);
            [a * SS as f64, b * SS as f64, d]
        })
        .collect();
    let light = light(&proj.axes);
    for t in triangles {
        let Some(c) = shade(points, t, &proj.axes[2], &light, colours) else { continue };
        fill(&screen, t, [pw, ph], &mut depth, &mut colour, c);
    }
    resolve(canvas, origin, proj.panel, &colour);
}

/// Light from the viewer's upper left, fixed to the view.
fn light(axes: &[V3; 3]) -> V3 {
    (-0.35 * axes[0] + 0.5 * axes[1] + 0.8 * axes[2]).normalize()
}

/// Lambert colour of a triangle (`None` when degenerate): side by the normal's sense to the
/// viewer, intensity by |n·l| so both sides are lit.
fn shade(points: &[V3], t: &[usize; 3], toward: &V3, light: &V3, colours: &Colours) -> Option<[f64; 3]> {
    let n = (points[t[1]] - points[t[0]]).cross(&(points[t[2]] - points[t[0]]));
    let len = n.norm();
    if !(len > 0.0) || !len.is_finite() {
        return None;
    }
    let n = n / len;
    let base = if n.dot(toward) >= 0.0 { colours.front } else { colours.back };
    let i = AMBIENT + (1.0 - AMBIENT) * n.dot(light).abs();
    Some(base.map(|c| c * i))
}

/// Fills a triangle's pixels (centres inside, either orientation) that are nearer than the
/// z-buffer.
fn fill(
    screen: &[[f64; 3]],
    t: &[usize; 3],
    size: [usize; 2],
    depth: &mut [f64],
    colour: &mut [Option<[f64; 3]>],
    c: [f64; 3],
) {
    let [p0, p1, p2] = t.map(|i| screen[i]);
    let area = edge(&p0, &p1, &p2);
    if area.abs() < 1e-12 {
        return;
    }
    let lo = |k: usize| p0[k].min(p1[k]).min(p2[k]).floor().max(0.0) as usize;
    let hi = |k: usize, n: usize| (p0[k].max(p1[k]).max(p2[k]).ceil().max(0.0) as usize).min(n);
    for y in lo(1)..hi(1, size[1]) {
        for x in lo(0)..hi(0, size[0]) {
            let p = [x as f64 + 0.5, y as f64 + 0.5, 0.0];
            let w = [edge(&p1, &p2, &p) / area, edge(&p2, &p0, &p) / area, edge(&p0, &p1, &p) / area];
            if w.iter().any(|v| *v < 0.0) {
                continue;
            }
            let d = w[0] * p0[2] + w[1] * p1[2] + w[2] * p2[2];
            let k = x + size[0] * y;
            if d > depth[k] {
                depth[k] = d;
                colour[k] = Some(c);
            }
        }
    }
}

/// Twice the signed area of (a, b, p) in the screen plane.
fn edge(a: &[f64; 3], b: &[f64; 3], p: &[f64; 3]) -> f64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Averages the supersampled panel into the canvas; uncovered samples keep the canvas colour.
fn resolve(canvas: &mut Canvas, origin: [usize; 2], panel: [usize; 2], colour: &[Option<[f64; 3]>]) {
    let pw = panel[0] * SS;
    for y in 0..panel[1].min(canvas.height.saturating_sub(origin[1])) {
        for x in 0..panel[0].min(canvas.width.saturating_sub(origin[0])) {
            let at = 3 * (origin[0] + x + canvas.width * (origin[1] + y));
            let mut sum = [0.0; 3];
            for sy in 0..SS {
                for sx in 0..SS {
                    let c = colour[SS * x + sx + pw * (SS * y + sy)]
                        .unwrap_or([0, 1, 2].map(|k| canvas.rgb[at + k] as f64));
                    (0..3).for_each(|k| sum[k] += c[k]);
                }
            }
            for k in 0..3 {
                canvas.rgb[at + k] = (sum[k] / (SS * SS) as f64).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}
