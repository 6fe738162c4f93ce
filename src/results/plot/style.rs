//! Colours and sizes shared by every figure, so that a branch has the same colour everywhere.
//!
//! Sizes are pixels of a 1200 × 800 canvas; at 3.5 in column width 36 px text prints at about
//! 7.5 pt. (plotters writes SVG `font-size` as the size / 1.24, so 36 px becomes 29.)

use plotters::style::RGBColor;

/// Okabe–Ito colour-blind-safe palette (yellow dropped: too light on white).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
];

/// Colour of branch `id` (or of the `id`-th series of a figure without branches).
pub fn colour(id: usize) -> RGBColor {
    PALETTE[id % PALETTE.len()]
}

/// Events and the zero line.
pub const INK: RGBColor = RGBColor(0, 0, 0);
/// Analytic reference curves.
pub const REFERENCE: RGBColor = RGBColor(128, 128, 128);

/// Canvas size, px.
pub const SIZE: (u32, u32) = (1200, 800);
/// Axis label text, px.
pub const LABEL_PX: u32 = 40;
/// Tick label text, px.
pub const TICK_PX: u32 = 36;
/// Legend and event label text, px.
pub const LEGEND_PX: u32 = 36;
/// Stroke of computed curves, px.
pub const LINE_PX: u32 = 4;
/// Stroke of reference curves and the zero line, px.
pub const THIN_PX: u32 = 2;
/// Dash and gap lengths of unstable stretches, px.
pub const DASH_PX: (u32, u32) = (16, 10);
/// Half-size of event markers, px.
pub const MARKER_PX: i32 = 11;
