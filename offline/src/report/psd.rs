//! The road PSD picture: a displacement PSD over the ISO 8608 class bands (the look of the
//! seed's Figs. 4.15–4.19), so an engineer sees at a glance which class a road falls in and
//! where its spectrum leaves the one-slope model.
//!
//! Axes are log-log, `n` in cycles/m and `Gd(n)` in m³ (one-sided, cyclic form). The class
//! boundaries are the ISO lines `Gd(n) = Gd_b·(n/n0)^−2` with `Gd_b` the geometric means
//! between class means (A/B at 32e-6 m³, n0 = 0.1 cycles/m); each band is labelled with its
//! class letter. The PNG is written to a temporary name and renamed, so a failed plot never
//! leaves a file that looks complete.

use super::{PlotError, ensure_font};
use plotters::prelude::*;
use std::path::Path;

/// What to draw.
#[derive(Clone, Debug)]
pub struct PsdPlot<'a> {
    pub title: &'a str,
    /// Frequencies (cycles/m) and PSD (m³) of the estimate.
    pub n_cycles_per_m: &'a [f64],
    pub psd_m3: &'a [f64],
    /// Fitted line `Gd(n0)·(n/n0)^−w` over `[n_lo, n_hi]`, if any: (gd_n0_m3, w, n_lo, n_hi).
    pub fit: Option<(f64, f64, f64, f64)>,
    /// How the estimate was made (estimator, window, segments), printed under the title.
    pub estimator: &'a str,
}

/// Bins this far below the estimate's peak are below the road's band (a generated road has
/// no content above its highest wavenumber; what the FFT leaves there is rounding noise,
/// 1e-20 m³ and less) and are not drawn.
const FLOOR_BELOW_PEAK: f64 = 1e-9;

const N0: f64 = 0.1;

/// Draws the plot as a PNG at `path` (960 × 640).
pub fn plot_psd(path: &Path, plot: &PsdPlot) -> Result<(), PlotError> {
    crate::atomic::write_via_suffixed(path, ".png", |tmp| draw(tmp, plot))
}

fn draw(path: &Path, plot: &PsdPlot) -> Result<(), PlotError> {
    let what = "PSD plot";
    let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
    ensure_font();
    let pts: Vec<(f64, f64)> = plot
        .n_cycles_per_m
        .iter()
        .zip(plot.psd_m3)
        .filter(|(n, g)| **n > 0.0 && **g > 0.0 && n.is_finite() && g.is_finite())
        .map(|(n, g)| (*n, *g))
        .collect();
    if pts.is_empty() {
        return Err(PlotError::new(what, "no positive PSD values to draw"));
    }
    let peak = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    // The band ends at the last bin above the floor; nothing beyond it is drawn.
    let last = pts
        .iter()
        .rposition(|p| p.1 >= peak * FLOOR_BELOW_PEAK)
        .unwrap_or(0);
    let pts: Vec<(f64, f64)> = pts[..=last]
        .iter()
        .copied()
        .filter(|p| p.1 >= peak * FLOOR_BELOW_PEAK)
        .collect();
    let x_lo = 0.01f64.min(pts[0].0);
    let x_hi = pts.iter().map(|p| p.0).fold(0.0, f64::max).max(3.0);
    let y_max = pts.iter().map(|p| p.1).fold(0.0, f64::max);
    let y_min = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    // Show at least the ISO band lines over the data range.
    let y_lo = y_min.max(y_max * 1e-12).min(1e-9);
    let y_hi = (y_max * 10.0).max(1e-2);
    let root = BitMapBackend::new(path, (960, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(plot.title, ("sans-serif", 22))
        .margin(12)
        // Room on the right for the class letters, clear of the data.
        .margin_right(40)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d((x_lo..x_hi).log_scale(), (y_lo..y_hi).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("spatial frequency n (cycles/m)")
        .y_desc("displacement PSD Gd(n) (m³)")
        .x_label_formatter(&|x| format!("{x:.3}"))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))?;
    // Class boundaries (w = 2) and labels in the middle of each band at n = n0.
    let grey = RGBColor(150, 150, 150);
    let line = |gd: f64| {
        let xs = [x_lo, x_hi];
        xs.map(|x| (x, gd * (x / N0).powi(-2)))
    };
    for i in 0..=8 {
        let gd_b = 8e-6 * 4f64.powi(i); // boundaries: 8e-6 (below A), 32e-6 (A/B), ...
        chart
            .draw_series(LineSeries::new(line(gd_b), grey.stroke_width(1)))
            .map_err(|e| err(&e))?;
    }
    // Each class letter in the right margin, at the height where its band's centre line
    // leaves the plot.
    let mut letters = Vec::new();
    for (i, letter) in "ABCDEFGH".chars().enumerate() {
        let gd = 16e-6 * 4f64.powi(i as i32);
        let y = gd * (x_hi / N0).powi(-2);
        if y > y_lo && y < y_hi {
            letters.push((letter, chart.backend_coord(&(x_hi, y))));
        }
    }
    chart
        .draw_series(LineSeries::new(pts.iter().copied(), BLUE.stroke_width(1)))
        .map_err(|e| err(&e))?
        .label("estimate")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    if let Some((gd_n0, w, lo, hi)) = plot.fit {
        let f = |n: f64| gd_n0 * (n / N0).powf(-w);
        chart
            .draw_series(LineSeries::new(
                [(lo, f(lo)), (hi, f(hi))],
                RED.stroke_width(2),
            ))
            .map_err(|e| err(&e))?
            .label(format!("fit: Gd(n0) = {gd_n0:.3e} m³, w = {w:.2}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))?;
    let font = ("sans-serif", 16).into_font().color(&grey);
    for (letter, (px, py)) in letters {
        root.draw(&Text::new(
            letter.to_string(),
            (px + 8, py - 8),
            font.clone(),
        ))
        .map_err(|e| err(&e))?;
    }
    root.draw(&Text::new(
        plot.estimator.to_string(),
        (100, 36),
        ("sans-serif", 14).into_font().color(&BLACK),
    ))
    .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_png_and_refuses_empty_data() {
        let dir = std::env::temp_dir().join(format!("vpg-psd-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("psd.png");
        let n: Vec<f64> = (1..500).map(|k| k as f64 * 0.01).collect();
        let g: Vec<f64> = n.iter().map(|n| 256e-6 * (n / 0.1).powi(-2)).collect();
        let p = PsdPlot {
            title: "class C",
            n_cycles_per_m: &n,
            psd_m3: &g,
            fit: Some((256e-6, 2.0, 0.011, 2.83)),
            estimator: "test",
        };
        plot_psd(&path, &p).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let empty = PsdPlot {
            psd_m3: &[],
            n_cycles_per_m: &[],
            ..p
        };
        assert!(plot_psd(&dir.join("empty.png"), &empty).is_err());
        assert!(!dir.join("empty.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
