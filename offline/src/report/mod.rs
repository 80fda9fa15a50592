//! Reports: PNG pictures and tables for engineers.
//!
//! Plots are drawn with `plotters` on its bitmap backend. Text needs a font; we register
//! DejaVu Sans from the `dejavu` crate once per process, so no system font library
//! (fontconfig/freetype) is needed on a fresh machine. One file per kind of picture.

use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the embedded font as plotters' "sans-serif" family. Call before drawing text;
/// cheap after the first call.
pub fn ensure_font() {
    FONT.call_once(|| {
        use plotters::style::FontStyle;
        // The font is embedded and valid; a failure here would be a build defect, and
        // plotters then only draws no text (it does not panic), so the result is ignored.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// An error while drawing or encoding a picture.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {what}: {msg}")]
pub struct PlotError {
    pub what: String,
    pub msg: String,
}

impl PlotError {
    pub fn new(what: &str, e: impl std::fmt::Display) -> Self {
        PlotError {
            what: what.to_string(),
            msg: e.to_string(),
        }
    }
}
