//! Plain charts for reports: line charts (linear or logarithmic axes) of one or more series,
//! histograms with counts on a logarithmic axis (latency distributions have long tails
//! that a linear count axis hides), and labelled bar charts (shares of a whole).

use super::{PlotError, write_png};
use plotters::prelude::*;
use std::path::Path;

/// One line of a chart.
#[derive(Clone, Debug)]
pub struct Series<'a> {
    pub name: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
}

/// A line chart.
#[derive(Clone, Debug)]
pub struct LineChart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series<'a>>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    if hi <= lo {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return Some((lo - pad, hi + pad).max_pos(log));
    }
    if log {
        Some((lo / 1.5, hi * 1.5))
    } else {
        let pad = 0.05 * (hi - lo);
        Some((lo - pad, hi + pad))
    }
}

trait MaxPos {
    fn max_pos(self, log: bool) -> Self;
}
impl MaxPos for (f64, f64) {
    fn max_pos(self, log: bool) -> Self {
        if log {
            (self.0.max(self.1 * 1e-3), self.1)
        } else {
            self
        }
    }
}

/// Draws `chart` as a 960 × 600 PNG at `path`.
pub fn line_chart(path: &Path, chart: &LineChart) -> Result<(), PlotError> {
    let what = chart.title;
    let finite = |v: &&f64| v.is_finite();
    let xs = chart
        .series
        .iter()
        .flat_map(|s| s.x.iter().filter(finite).copied());
    let ys = chart
        .series
        .iter()
        .flat_map(|s| s.y.iter().filter(finite).copied());
    let (x0, x1) = range(xs, chart.log_x).ok_or_else(|| PlotError::new(what, "no data to draw"))?;
    let (y0, y1) = range(ys, chart.log_y).ok_or_else(|| PlotError::new(what, "no data to draw"))?;
    write_png(path, (960, 600), what, |root| {
        let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
        let mut b = ChartBuilder::on(root);
        b.caption(chart.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(80);
        macro_rules! draw_with {
            ($cc:expr) => {{
                let mut cc = $cc.map_err(|e| err(&e))?;
                cc.configure_mesh()
                    .x_desc(chart.x_label)
                    .y_desc(chart.y_label)
                    .label_style(("sans-serif", 14))
                    .draw()
                    .map_err(|e| err(&e))?;
                for (i, s) in chart.series.iter().enumerate() {
                    let color = PALETTE[i % PALETTE.len()];
                    let pts = s.x.iter().zip(s.y).filter(|(x, y)| {
                        x.is_finite()
                            && y.is_finite()
                            && (!chart.log_x || **x > 0.0)
                            && (!chart.log_y || **y > 0.0)
                    });
                    cc.draw_series(LineSeries::new(
                        pts.map(|(x, y)| (*x, *y)),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| err(&e))?
                    .label(s.name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
                if chart.series.len() > 1 {
                    cc.configure_series_labels()
                        .background_style(WHITE.mix(0.8))
                        .border_style(BLACK)
                        .label_font(("sans-serif", 14))
                        .draw()
                        .map_err(|e| err(&e))?;
                }
                Ok(())
            }};
        }
        match (chart.log_x, chart.log_y) {
            (false, false) => draw_with!(b.build_cartesian_2d(x0..x1, y0..y1)),
            (true, false) => draw_with!(b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)),
            (false, true) => draw_with!(b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())),
            (true, true) => {
                draw_with!(b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale()))
            }
        }
    })
}

/// A histogram: bin edges (`edges.len() == counts.len() + 1`) and counts.
#[derive(Clone, Debug)]
pub struct Histogram<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub edges: &'a [f64],
    pub counts: &'a [u64],
}

/// Draws `h` as a 960 × 600 PNG at `path`, counts on a log axis.
pub fn histogram(path: &Path, h: &Histogram) -> Result<(), PlotError> {
    let what = h.title;
    if h.edges.len() != h.counts.len() + 1 || h.counts.is_empty() {
        return Err(PlotError::new(what, "edges must be one longer than counts"));
    }
    let x0 = h.edges[0];
    let x1 = h.edges[h.edges.len() - 1];
    if x1.is_nan() || x0.is_nan() || x1 <= x0 {
        return Err(PlotError::new(what, "bin edges must increase"));
    }
    let c_max = h.counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    write_png(path, (960, 600), what, |root| {
        let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
        let mut cc = ChartBuilder::on(root)
            .caption(h.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (0.5..c_max * 2.0).log_scale())
            .map_err(|e| err(&e))?;
        cc.configure_mesh()
            .x_desc(h.x_label)
            .y_desc("count")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        let bars = h
            .counts
            .iter()
            .enumerate()
            .filter(|(_, c)| **c > 0)
            .map(|(i, c)| {
                Rectangle::new(
                    [(h.edges[i], 0.5), (h.edges[i + 1], *c as f64)],
                    PALETTE[0].filled(),
                )
            });
        cc.draw_series(bars).map_err(|e| err(&e))?;
        Ok(())
    })
}

/// A bar chart: one labelled bar per value (e.g. each event's share of the damage).
#[derive(Clone, Debug)]
pub struct Bars<'a> {
    pub title: &'a str,
    pub y_label: &'a str,
    pub labels: &'a [String],
    pub values: &'a [f64],
}

/// Draws `b` as a 960 × 600 PNG at `path`, bars on a linear axis from 0.
pub fn bar_chart(path: &Path, b: &Bars) -> Result<(), PlotError> {
    let what = b.title;
    if b.labels.len() != b.values.len() || b.values.is_empty() {
        return Err(PlotError::new(
            what,
            "one label per value, at least one value",
        ));
    }
    if b.values.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(PlotError::new(what, "bar values must be finite and >= 0"));
    }
    let top = b.values.iter().copied().fold(0.0, f64::max).max(1e-300) * 1.1;
    let n = b.values.len();
    write_png(path, (960, 600), what, |root| {
        let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
        let mut cc = ChartBuilder::on(root)
            .caption(b.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d((0..n).into_segmented(), 0.0..top)
            .map_err(|e| err(&e))?;
        cc.configure_mesh()
            .disable_x_mesh()
            .y_desc(b.y_label)
            .x_label_formatter(&|x| match x {
                SegmentValue::CenterOf(i) => b.labels.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        cc.draw_series(b.values.iter().enumerate().map(|(i, v)| {
            Rectangle::new(
                [
                    (SegmentValue::Exact(i), 0.0),
                    (SegmentValue::Exact(i + 1), *v),
                ],
                PALETTE[0].filled(),
            )
        }))
        .map_err(|e| err(&e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "a PNG signature");
        let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(b[20..24].try_into().unwrap());
        (w, h)
    }

    #[test]
    fn line_and_histogram_write_pngs_atomically() {
        let dir = std::env::temp_dir().join(format!("vpg-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let x: Vec<f64> = (1..200).map(|i| i as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| 1.0 / v).collect();
        let p = dir.join("line.png");
        let chart = LineChart {
            title: "test",
            x_label: "f (Hz)",
            y_label: "PSD",
            log_x: true,
            log_y: true,
            series: vec![
                Series {
                    name: "a",
                    x: &x,
                    y: &y,
                },
                Series {
                    name: "b",
                    x: &x,
                    y: &x,
                },
            ],
        };
        line_chart(&p, &chart).unwrap();
        assert_eq!(png_size(&p), (960, 600));
        let h = dir.join("hist.png");
        histogram(
            &h,
            &Histogram {
                title: "lat",
                x_label: "µs",
                edges: &[0.0, 1.0, 2.0, 3.0],
                counts: &[5, 0, 1],
            },
        )
        .unwrap();
        assert_eq!(png_size(&h), (960, 600));
        // Nothing to draw is an error, and leaves no file behind.
        let bad = dir.join("bad.png");
        let empty = LineChart {
            series: vec![],
            ..chart
        };
        assert!(line_chart(&bad, &empty).is_err());
        assert!(!bad.exists());
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
