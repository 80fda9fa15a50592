//! Reports: PNG pictures and tables for engineers.
//!
//! Plots are drawn with `plotters` on its bitmap backend. Text needs a font; we register
//! DejaVu Sans from the `dejavu` crate once per process, so no system font library
//! (fontconfig/freetype) is needed on a fresh machine. One file per kind of picture.

pub mod psd;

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

pub mod chart;
pub mod damage;
pub mod demo;
pub mod drive_iteration;
pub mod vtu;

/// Draws a PNG of `size` pixels with `draw` and puts it at `path` atomically: drawn to a
/// temporary name in the same folder, then renamed, so a failed or killed plot never leaves a
/// file at `path` that looks complete.
pub fn write_png<F>(
    path: &std::path::Path,
    size: (u32, u32),
    what: &str,
    draw: F,
) -> Result<(), PlotError>
where
    F: FnOnce(
        &plotters::drawing::DrawingArea<plotters::prelude::BitMapBackend, plotters::coord::Shift>,
    ) -> Result<(), PlotError>,
{
    use plotters::prelude::*;
    ensure_font();
    crate::atomic::write_via_suffixed(path, ".png", |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| PlotError::new(what, e))?;
        draw(&root)?;
        root.present().map_err(|e| PlotError::new(what, e))
    })
}

impl From<std::io::Error> for PlotError {
    fn from(e: std::io::Error) -> Self {
        PlotError::new("the picture file", e)
    }
}
