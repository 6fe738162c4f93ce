//! The font every figure uses, bundled so that text renders on a machine without system fonts
//! (plotters' `ab_glyph` backend draws only fonts registered at run time).

use plotters::style::{register_font, FontStyle};
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`): permissive, with Greek
/// glyphs for parameter names.
const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Family name to pass to plotters' text styles. The SVG backend writes it verbatim as
/// `font-family`, so an SVG names the font its text was laid out with, and falls back to any
/// sans-serif where DejaVu Sans is not installed.
pub const FAMILY: &str = "DejaVu Sans, sans-serif";

/// Registers the bundled font as [`FAMILY`] and as plain `sans-serif` (plotters' default
/// family); idempotent; call before any text is drawn.
pub fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for name in [FAMILY, "sans-serif"] {
            // The font is a compile-time constant that parses; failure would be a build defect.
            if register_font(name, FontStyle::Normal, DEJAVU_SANS).is_err() {
                panic!("bundled DejaVu Sans failed to parse");
            }
        }
    });
}
