//! Pictures and reports people can read: charts with tick values, axis titles, units, legends
//! and a title ([`chart`]), camera frames annotated with what the controller sees
//! ([`frames`]), an animated GIF of the camera view ([`animation`]) and one self-contained
//! `report.html` per run ([`run`]) and per study ([`html`]).
//!
//! Text is drawn by plotters' `ab_glyph` renderer with DejaVu Sans embedded in the binary (the
//! `dejavu` crate), so nothing depends on the fonts of the machine. Every chart is written as
//! PNG and as SVG beside it.

pub mod animation;
pub mod chart;
pub mod frames;
pub mod html;
pub mod run;
pub mod thesis;

use plotters::style::{FontStyle, register_font};
use std::sync::Once;

/// Registers DejaVu Sans (regular and bold) as plotters' `sans-serif` family, once per process.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded fonts are valid TrueType files; a failure here would be a broken build
        // of the `dejavu` crate, and the charts would then fail with a font error.
        let _ = register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}
