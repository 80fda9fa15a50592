//! Plain charts for reports: line charts (linear or logarithmic axes) of one or more series,
//! histograms with counts on a logarithmic axis (latency distributions have long tails that a
//! linear count axis hides), and labelled bar charts (shares of a whole).
//!
//! What an engineer must be able to trust in a picture is handled here once for every
//! report: the legend sits beside the plot, never on the data; series that coincide are drawn
//! once and named together ("FL = FR"), so a reader does not hunt for a hidden trace; dense
//! histories are reduced to each pixel column's first, lowest, highest and last value and drawn
//! as unbroken lines (plotters' thick strokes break up on steep segments); tick labels are
//! short numbers ("18000", "1e-5"), so none runs off the image; vertical markers (a deadline)
//! carry their label.

use super::{PlotError, write_png};
use plotters::coord::Shift;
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
    /// A line under the title: what is plotted and how it was estimated ("" for none).
    pub note: &'a str,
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

/// Picture size of every chart (pixels).
pub const SIZE: (u32, u32) = (960, 600);
/// Width of the legend column right of the plot (pixels).
const LEGEND_PX: u32 = 170;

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
        let (a, b) = (lo - pad, hi + pad);
        return Some(if log { (a.max(b * 1e-3), b) } else { (a, b) });
    }
    if log {
        Some((lo / 1.5, hi * 1.5))
    } else {
        let pad = 0.05 * (hi - lo);
        Some((lo - pad, hi + pad))
    }
}

/// A short tick label: plain digits from 0.001 to 10⁶ without trailing zeros ("18000", "0.5"),
/// else a short exponent form ("1e-5", "2.5e-7"), with floating-point noise rounded away
/// (9.999999999e-6 is "1e-5").
pub fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v.is_nan() { "NaN".into() } else { "0".into() };
    }
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        // Six significant digits at most, so 0.1 + noise is "0.1".
        let decimals = (5 - a.log10().floor() as i32).clamp(0, 8) as usize;
        let s = trim(format!("{v:.decimals$}"));
        if s == "-0" { "0".into() } else { s }
    } else {
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{}", trim(m.to_string()), e)
    }
}

/// Series drawn as one trace: they coincide in the picture.
#[derive(Clone, Debug, PartialEq)]
pub struct Coinciding {
    /// "FL = FR" when identical, "FL ≈ FR" when apart by less than [`COINCIDE_FRACTION`].
    pub label: String,
    /// Index of the group's first series (the one drawn).
    pub first: usize,
    /// Largest difference between the group's series (y units; 0 when identical).
    pub max_diff: f64,
}

/// Series closer than this fraction of the chart's largest |y| are one trace in the picture
/// (0.1 %: below a pixel on a 600-pixel chart).
pub const COINCIDE_FRACTION: f64 = 1e-3;

/// Groups series that coincide (same x, y within [`COINCIDE_FRACTION`] of the largest |y|),
/// keeping the order of first appearance: each group is drawn once and named together.
pub fn coinciding_groups(series: &[Series]) -> Vec<Coinciding> {
    let scale = series
        .iter()
        .flat_map(|s| s.y.iter())
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    // Largest difference of two series, or None when they are not one trace.
    let diff = |a: &Series, b: &Series| -> Option<f64> {
        if a.y.len() != b.y.len() || a.x != b.x {
            return None;
        }
        let mut d = 0.0f64;
        for (p, q) in a.y.iter().zip(b.y) {
            if p.is_nan() != q.is_nan() {
                return None;
            }
            if !p.is_nan() {
                d = d.max((p - q).abs());
            }
        }
        (d <= COINCIDE_FRACTION * scale).then_some(d)
    };
    let mut groups: Vec<(Vec<&str>, usize, f64)> = Vec::new();
    for (i, s) in series.iter().enumerate() {
        let hit = groups
            .iter_mut()
            .find_map(|g| diff(&series[g.1], s).map(|d| (g, d)));
        match hit {
            Some((g, d)) => {
                g.0.push(s.name);
                g.2 = g.2.max(d);
            }
            None => groups.push((vec![s.name], i, 0.0)),
        }
    }
    groups
        .into_iter()
        .map(|(names, first, max_diff)| Coinciding {
            label: names.join(if max_diff == 0.0 { " = " } else { " ≈ " }),
            first,
            max_diff,
        })
        .collect()
}

/// Pixel polyline reduced to each pixel column's first, lowest, highest and last point, in
/// drawing order: the shape a 1-pixel line can show, at a few points per column.
pub fn decimate_columns(px: &[(i32, i32)]) -> Vec<(i32, i32)> {
    let mut out: Vec<(i32, i32)> = Vec::with_capacity(px.len().min(4 * 2048));
    let mut i = 0;
    while i < px.len() {
        let col = px[i].0;
        let mut j = i;
        let (mut lo, mut hi) = (i, i);
        while j + 1 < px.len() && px[j + 1].0 == col {
            j += 1;
            if px[j].1 < px[lo].1 {
                lo = j;
            }
            if px[j].1 > px[hi].1 {
                hi = j;
            }
        }
        let (a, b) = if lo < hi { (lo, hi) } else { (hi, lo) };
        for k in [i, a, b, j] {
            if out.last() != Some(&px[k]) {
                out.push(px[k]);
            }
        }
        i = j + 1;
    }
    out
}

/// Draws a pixel polyline 2 px wide as three 1-px lines (unbroken at any slope).
fn stroke(
    root: &DrawingArea<BitMapBackend, Shift>,
    px: Vec<(i32, i32)>,
    color: RGBColor,
    what: &str,
) -> Result<(), PlotError> {
    for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
        let p: Vec<(i32, i32)> = px.iter().map(|&(x, y)| (x + dx, y + dy)).collect();
        root.draw(&PathElement::new(p, color.stroke_width(1)))
            .map_err(|e| PlotError::new(what, e))?;
    }
    Ok(())
}

/// A chart's drawing area on the bitmap.
type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;

/// Title (and note) above, legend column to the right: returns the plot area and the legend
/// area (`None` when there is nothing to name).
fn frame<'b>(
    root: &DrawingArea<BitMapBackend<'b>, Shift>,
    title: &str,
    note: &str,
    legend: bool,
    what: &str,
) -> Result<(Area<'b>, Option<Area<'b>>), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
    let head_px = if note.is_empty() { 40 } else { 62 };
    let (head, body) = root.split_vertically(head_px);
    let (w, _) = head.dim_in_pixel();
    let title_style = ("sans-serif", 22).into_font().color(&BLACK);
    let tw = head
        .estimate_text_size(title, &title_style)
        .map_err(|e| err(&e))?
        .0 as i32;
    head.draw(&Text::new(
        title.to_string(),
        (((w as i32 - tw) / 2).max(4), 8),
        title_style,
    ))
    .map_err(|e| err(&e))?;
    if !note.is_empty() {
        let style = ("sans-serif", 14).into_font().color(&RGBColor(60, 60, 60));
        let nw = head
            .estimate_text_size(note, &style)
            .map_err(|e| err(&e))?
            .0 as i32;
        head.draw(&Text::new(
            note.to_string(),
            (((w as i32 - nw) / 2).max(4), 38),
            style,
        ))
        .map_err(|e| err(&e))?;
    }
    if legend {
        let (w, _) = body.dim_in_pixel();
        let (plot, leg) = body.split_horizontally(w - LEGEND_PX);
        Ok((plot, Some(leg)))
    } else {
        Ok((body, None))
    }
}

/// Legend entries (colour, label) stacked from the top of the legend column.
fn draw_legend(
    area: &DrawingArea<BitMapBackend, Shift>,
    entries: &[(RGBColor, String)],
    what: &str,
) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
    let mut y = 24;
    for (c, label) in entries {
        for dy in [0, 1] {
            area.draw(&PathElement::new(
                vec![(6, y + dy), (32, y + dy)],
                c.stroke_width(1),
            ))
            .map_err(|e| err(&e))?;
        }
        // Long names wrap at " = " / " ≈ " so they stay inside the column.
        let mut line_y = y - 8;
        let sep = if label.contains(" ≈ ") {
            " ≈ "
        } else {
            " = "
        };
        for (k, part) in label.split(sep).enumerate() {
            let text = if k == 0 {
                part.to_string()
            } else {
                format!("{}{part}", &sep[1..])
            };
            area.draw(&Text::new(
                text,
                (38, line_y),
                ("sans-serif", 14).into_font().color(&BLACK),
            ))
            .map_err(|e| err(&e))?;
            line_y += 17;
        }
        y = line_y + 14;
    }
    Ok(())
}

/// Draws `chart` as a [`SIZE`] PNG at `path`.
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
    if chart.series.iter().any(|s| s.x.len() != s.y.len()) {
        return Err(PlotError::new(what, "a series has more x than y values"));
    }
    let groups = coinciding_groups(&chart.series);
    let legend = chart.series.len() > 1;
    write_png(path, SIZE, what, |root| {
        let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
        let (plot, leg) = frame(root, chart.title, chart.note, legend, what)?;
        let mut b = ChartBuilder::on(&plot);
        b.margin(12)
            .margin_right(24)
            .x_label_area_size(48)
            .y_label_area_size(80);
        macro_rules! draw_with {
            ($cc:expr) => {{
                let mut cc = $cc.map_err(|e| err(&e))?;
                cc.configure_mesh()
                    .x_desc(chart.x_label)
                    .y_desc(chart.y_label)
                    .label_style(("sans-serif", 14))
                    .x_label_formatter(&|v| tick_label(*v))
                    .y_label_formatter(&|v| tick_label(*v))
                    .draw()
                    .map_err(|e| err(&e))?;
                let mut entries = Vec::with_capacity(groups.len());
                for (g, group) in groups.iter().enumerate() {
                    let s = &chart.series[group.first];
                    let color = PALETTE[g % PALETTE.len()];
                    let px: Vec<(i32, i32)> =
                        s.x.iter()
                            .zip(s.y)
                            .filter(|(x, y)| {
                                x.is_finite()
                                    && y.is_finite()
                                    && (!chart.log_x || **x > 0.0)
                                    && (!chart.log_y || **y > 0.0)
                            })
                            .map(|(x, y)| cc.backend_coord(&(*x, *y)))
                            .collect();
                    stroke(root, decimate_columns(&px), color, what)?;
                    entries.push((color, group.label.clone()));
                }
                if let Some(leg) = &leg {
                    draw_legend(leg, &entries, what)?;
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
    /// A line under the title ("" for none).
    pub note: &'a str,
    pub x_label: &'a str,
    pub edges: &'a [f64],
    pub counts: &'a [u64],
    /// A logarithmic x axis (edges must then be positive; see [`log_bins`]).
    pub log_x: bool,
    /// Vertical lines at these x values, labelled (a deadline, a period).
    pub markers: &'a [(f64, &'a str)],
}

/// Regroups a histogram of equal bins of `bin_w` (the first starting at 0) into bins equally
/// spaced on a log axis, `per_decade` per decade but never narrower than `bin_w` (so no log
/// bin falls between two fine ones and shows a false gap). Each fine bin goes whole into the
/// log bin holding its centre, so every count is kept. The first edge is `bin_w / 2`; trailing
/// empty bins are dropped. Returns (edges, counts).
pub fn log_bins(bin_w: f64, counts: &[u64], per_decade: usize) -> (Vec<f64>, Vec<u64>) {
    let last = counts.iter().rposition(|c| *c > 0).map_or(0, |i| i + 1);
    // The centre of the last non-empty fine bin must fall inside the last log bin.
    let last_centre = (last.max(1) as f64 - 0.5) * bin_w;
    let ratio = 10f64.powf(1.0 / per_decade.max(1) as f64);
    let mut edges = vec![0.5 * bin_w];
    while edges[edges.len() - 1] <= last_centre {
        let e = edges[edges.len() - 1];
        edges.push((e * ratio).max(e + bin_w));
    }
    let mut out = vec![0u64; edges.len() - 1];
    let mut k = 0;
    for (i, c) in counts[..last].iter().enumerate() {
        let centre = (i as f64 + 0.5) * bin_w;
        while k + 1 < out.len() && centre >= edges[k + 1] {
            k += 1;
        }
        out[k] += c;
    }
    (edges, out)
}

/// Draws `h` as a [`SIZE`] PNG at `path`, counts on a log axis.
pub fn histogram(path: &Path, h: &Histogram) -> Result<(), PlotError> {
    let what = h.title;
    if h.edges.len() != h.counts.len() + 1 || h.counts.is_empty() {
        return Err(PlotError::new(what, "edges must be one longer than counts"));
    }
    if h.edges.iter().any(|e| !e.is_finite()) || h.edges.windows(2).any(|e| e[1] <= e[0]) {
        return Err(PlotError::new(what, "bin edges must increase"));
    }
    if h.log_x && h.edges[0] <= 0.0 {
        return Err(PlotError::new(what, "a log axis needs positive bin edges"));
    }
    // The axis spans the bins that hold counts (and the markers), not empty leading bins.
    let first = h.counts.iter().position(|c| *c > 0).unwrap_or(0);
    let last = h
        .counts
        .iter()
        .rposition(|c| *c > 0)
        .unwrap_or(h.counts.len() - 1);
    let mut x0 = h.edges[first];
    let mut x1 = h.edges[last + 1];
    for (m, _) in h.markers.iter().filter(|(m, _)| m.is_finite()) {
        if !h.log_x || *m > 0.0 {
            x0 = x0.min(*m);
            x1 = x1.max(*m);
        }
    }
    let (x0, x1) = if h.log_x {
        (x0 / 1.3, x1 * 1.3)
    } else {
        (x0, x1 + 0.02 * (x1 - x0))
    };
    let c_max = h.counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    write_png(path, SIZE, what, |root| {
        let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
        let (plot, _) = frame(root, h.title, h.note, false, what)?;
        let mut b = ChartBuilder::on(&plot);
        b.margin(12)
            .margin_right(24)
            .x_label_area_size(48)
            .y_label_area_size(80);
        macro_rules! draw_with {
            ($cc:expr) => {{
                let mut cc = $cc.map_err(|e| err(&e))?;
                cc.configure_mesh()
                    .x_desc(h.x_label)
                    .y_desc("count")
                    .label_style(("sans-serif", 14))
                    .x_label_formatter(&|v| tick_label(*v))
                    .y_label_formatter(&|v| tick_label(*v))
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
                for (m, label) in h.markers {
                    if !m.is_finite() || (h.log_x && *m <= 0.0) {
                        continue;
                    }
                    let top = cc.backend_coord(&(*m, c_max * 2.0));
                    let bottom = cc.backend_coord(&(*m, 0.5));
                    stroke(root, vec![top, bottom], PALETTE[1], what)?;
                    let style = ("sans-serif", 15).into_font().color(&PALETTE[1]);
                    let tw = root
                        .estimate_text_size(label, &style)
                        .map_err(|e| err(&e))?
                        .0 as i32;
                    let (w, _) = root.dim_in_pixel();
                    // Right of the line, or left of it when that would leave the picture.
                    let x = if top.0 + 6 + tw < w as i32 - 4 {
                        top.0 + 6
                    } else {
                        top.0 - 6 - tw
                    };
                    root.draw(&Text::new(label.to_string(), (x, top.1 + 4), style))
                        .map_err(|e| err(&e))?;
                }
                Ok(())
            }};
        }
        if h.log_x {
            draw_with!(b.build_cartesian_2d((x0..x1).log_scale(), (0.5..c_max * 2.0).log_scale()))
        } else {
            draw_with!(b.build_cartesian_2d(x0..x1, (0.5..c_max * 2.0).log_scale()))
        }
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
            note: "a note under the title",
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
                note: "",
                x_label: "µs",
                edges: &[0.0, 1.0, 2.0, 3.0],
                counts: &[5, 0, 1],
                log_x: false,
                markers: &[(2.5, "deadline")],
            },
        )
        .unwrap();
        assert_eq!(png_size(&h), (960, 600));
        let (e, c) = log_bins(1.0, &[0, 3, 0, 9, 1, 0, 0], 20);
        histogram(
            &h,
            &Histogram {
                title: "lat",
                note: "log",
                x_label: "µs",
                edges: &e,
                counts: &c,
                log_x: true,
                markers: &[(1000.0, "1 ms deadline")],
            },
        )
        .unwrap();
        assert_eq!(png_size(&h), (960, 600));
        // A log axis refuses a bin edge at 0.
        let zero = Histogram {
            title: "lat",
            note: "",
            x_label: "µs",
            edges: &[0.0, 1.0],
            counts: &[1],
            log_x: true,
            markers: &[],
        };
        assert!(histogram(&dir.join("zero.png"), &zero).is_err());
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

    #[test]
    fn tick_labels_are_short_and_round_away_noise() {
        assert_eq!(tick_label(18000.0), "18000");
        assert_eq!(tick_label(9.999999999e-6), "1e-5");
        assert_eq!(tick_label(0.5), "0.5");
        assert_eq!(tick_label(0.1 + 1e-17), "0.1");
        assert_eq!(tick_label(2.5e-7), "2.5e-7");
        assert_eq!(tick_label(-3.0), "-3");
        assert_eq!(tick_label(1234567.0), "1.235e6");
        assert_eq!(tick_label(0.001), "0.001");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(-1e-20), "-1e-20");
        // Six significant digits at most.
        assert_eq!(tick_label(123.4567891), "123.457");
    }

    #[test]
    fn coinciding_series_are_named_together_and_drawn_once() {
        let x = [0.0, 1.0, 2.0];
        let a = [1.0, 2.0, 3.0];
        let b = [1.0, 2.0, 3.0];
        let near = [1.0, 2.0, 3.002]; // 0.07 % of the scale (3.1): one trace, "≈"
        let c = [1.0, 2.0, 3.1];
        let s = |name, y| Series { name, x: &x, y };
        let g = coinciding_groups(&[s("FL", &a), s("RL", &c), s("FR", &b), s("RR", &c)]);
        let labels: Vec<(&str, usize)> = g.iter().map(|c| (c.label.as_str(), c.first)).collect();
        assert_eq!(labels, vec![("FL = FR", 0), ("RL = RR", 1)]);
        assert!(g.iter().all(|c| c.max_diff == 0.0));
        let g = coinciding_groups(&[s("FL", &a), s("FR", &near), s("RR", &c)]);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].label, "FL ≈ FR");
        assert!((g[0].max_diff - 0.002).abs() < 1e-12);
        // 0.3 % apart: two traces.
        let d = [1.0, 2.0, 3.01];
        assert_eq!(coinciding_groups(&[s("a", &a), s("b", &d)]).len(), 2);
    }

    #[test]
    fn column_decimation_keeps_each_columns_extremes_in_order() {
        // Column 0: 5, 1, 9, 4 → first 5, min 1, max 9, last 4; column 1: one point.
        let px = [(0, 5), (0, 1), (0, 9), (0, 4), (1, 7)];
        assert_eq!(
            decimate_columns(&px),
            vec![(0, 5), (0, 1), (0, 9), (0, 4), (1, 7)]
        );
        // Max before min keeps that order; repeated points collapse.
        let px = [(3, 2), (3, 8), (3, 0), (3, 0), (4, 1), (4, 1)];
        assert_eq!(decimate_columns(&px), vec![(3, 2), (3, 8), (3, 0), (4, 1)]);
        // 10k points over 100 columns: at most 4 per column.
        let px: Vec<(i32, i32)> = (0..10_000).map(|i| (i / 100, (i * 37) % 101)).collect();
        assert!(decimate_columns(&px).len() <= 400);
    }

    #[test]
    fn log_bins_keep_every_count_and_are_never_narrower_than_the_fine_bins() {
        // 1 µs bins to 20 ms, mass around 60 µs and a tail at 12 ms.
        let mut fine = vec![0u64; 20_000];
        fine[0] = 2;
        for i in 50..70 {
            fine[i] = 100;
        }
        fine[12_000] = 3;
        let (e, c) = log_bins(1.0, &fine, 20);
        assert_eq!(c.iter().sum::<u64>(), fine.iter().sum::<u64>());
        assert_eq!(e.len(), c.len() + 1);
        assert_eq!(e[0], 0.5);
        assert!(e.windows(2).all(|w| w[1] - w[0] >= 1.0 - 1e-12));
        // Above the fine resolution: 20 bins per decade (1000 µs to 10 ms).
        let n = e.iter().filter(|x| **x >= 1000.0 && **x < 10_000.0).count();
        assert!((19..=21).contains(&n), "{n}");
        // The last bin holds the 12 ms tail; nothing beyond.
        assert_eq!(*c.last().unwrap(), 3);
        assert!(e[e.len() - 1] > 12_000.5 && e[e.len() - 2] <= 12_000.5);
    }
}
