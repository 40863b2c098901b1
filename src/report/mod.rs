//! Pictures and reports people can read: charts with tick values, axis titles, units, legends
//! and a title (`chart.rs`), camera frames annotated with what the controller sees
//! (`frames.rs`, in the colours [`CURRENT`], [`TAUGHT`] and [`CORNER`]), an animated GIF of
//! the camera view (`animation.rs`) and one self-contained `report.html` per run (`run.rs`,
//! written by `report::output::write_run_with` with [`ReportOptions`]) and per study (`html.rs`).
//! [`svg_texts`] and [`broken_links`] check what was written: the text a chart shows, the links
//! of a report that lead nowhere.
//!
//! Text is drawn by plotters' `ab_glyph` renderer with DejaVu Sans embedded in the binary (the
//! `dejavu` crate), so nothing depends on the fonts of the machine. Every chart is written as
//! PNG and as SVG beside it.

pub(crate) mod animation;
pub(crate) mod chart;
pub(crate) mod frames;
pub(crate) mod html;
pub mod output;
pub(crate) mod run;
pub(crate) mod thesis;

pub use chart::svg_texts;
pub use frames::{CORNER, CURRENT, TAUGHT};
pub use html::broken_links;
pub use run::ReportOptions;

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
