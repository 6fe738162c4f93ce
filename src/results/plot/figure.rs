//! What a figure shows, independent of plotters: curves, markers, axes. Built by `kinds`,
//! drawn by `chart`.

use plotters::style::RGBColor;

/// How a curve is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    /// Stable stretch (or any curve without stability): solid.
    Solid,
    /// Unstable stretch: dashed.
    Dashed,
    /// Analytic reference: thin grey.
    Reference,
    /// Measured points joined by a line, with a dot at each point (bench, critical curves).
    Points,
}

/// One polyline in data coordinates.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Points (x, y); consecutive points are joined.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub colour: RGBColor,
    /// Stroke.
    pub stroke: Stroke,
    /// Legend entry (shown once per distinct text).
    pub legend: Option<String>,
}

/// Marker shapes, one per event kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    /// Fold (limit point): filled circle.
    Circle,
    /// Bifurcation: filled square.
    Square,
    /// Maxwell point: filled diamond.
    Diamond,
    /// Target value: hollow circle.
    Ring,
    /// Anything else: filled triangle.
    Triangle,
}

impl Shape {
    /// The marker of an event or step kind.
    pub fn of_kind(kind: &str) -> Shape {
        match kind {
            "fold" => Shape::Circle,
            "bifurcation" => Shape::Square,
            "maxwell" => Shape::Diamond,
            "target" => Shape::Ring,
            _ => Shape::Triangle,
        }
    }
}

/// A marker at a data point.
#[derive(Clone, Debug)]
pub struct Marker {
    /// Position (x, y).
    pub at: (f64, f64),
    /// Shape.
    pub shape: Shape,
    /// Colour.
    pub colour: RGBColor,
    /// Text written next to it (e.g. `B2`: event 2, a bifurcation).
    pub text: Option<String>,
    /// Legend entry (shown once per distinct text).
    pub legend: Option<String>,
}

/// A whole figure.
#[derive(Clone, Debug, Default)]
pub struct Figure {
    /// x axis label with unit.
    pub xlabel: String,
    /// y axis label with unit.
    pub ylabel: String,
    /// Both axes logarithmic (data must be positive; other points are dropped).
    pub log: bool,
    /// Horizontal lines y = c (the zero line of eigenvalue traces).
    pub hlines: Vec<f64>,
    /// Curves, drawn in order.
    pub curves: Vec<Curve>,
    /// Markers, drawn over the curves.
    pub markers: Vec<Marker>,
}

impl Figure {
    /// Every plotted data point (curves and markers).
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.curves.iter().flat_map(|c| c.points.iter().copied()).chain(self.markers.iter().map(|m| m.at))
    }

    /// True when nothing would be drawn.
    pub fn is_empty(&self) -> bool {
        self.points().next().is_none()
    }
}
