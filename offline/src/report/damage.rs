//! `damage.png`: the component's nodes coloured by fatigue damage on a logarithmic scale,
//! blue (harmless) to red (critical), hot spots numbered, in the look of the seed's
//! Fig. 5.14 (the LCA coloured by its FEMFAT result). The view is the plane of the
//! component's two largest extents, so a flat part such as an LCA is seen face on.

use super::{PlotError, write_png};
use plotters::prelude::*;
use std::path::Path;

/// Colour of `t` in [0, 1] on a blue–cyan–green–yellow–red scale.
pub fn heat_colour(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (0.0, (0, 0, 200)),
        (0.25, (0, 190, 230)),
        (0.5, (0, 200, 60)),
        (0.75, (240, 220, 0)),
        (1.0, (220, 0, 0)),
    ];
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
            return RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2));
        }
    }
    RGBColor(220, 0, 0)
}

/// Draws the damage picture. `hot_spots` are node indices, most damaged first.
pub fn draw_damage_png(
    path: &Path,
    title: &str,
    points: &[[f64; 3]],
    damage: &[f64],
    hot_spots: &[usize],
) -> Result<(), PlotError> {
    let what = "damage.png";
    if points.is_empty() || points.len() != damage.len() {
        return Err(PlotError::new(
            what,
            format!(
                "{} points with {} damage values",
                points.len(),
                damage.len()
            ),
        ));
    }
    // The two axes of largest extent, in their natural order.
    let mut ext = [0.0f64; 3];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    for a in 0..3 {
        ext[a] = hi[a] - lo[a];
    }
    let drop = (0..3)
        .min_by(|&a, &b| ext[a].total_cmp(&ext[b]))
        .unwrap_or(2);
    let (ax, ay) = match drop {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let names = ["x (m)", "y (m)", "z (m)"];
    // Log scale from the largest damage down 6 decades (or to the smallest positive).
    let dmax = damage.iter().copied().fold(0.0f64, f64::max);
    let dmin_pos = damage
        .iter()
        .copied()
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let (l_hi, l_lo) = if dmax > 0.0 {
        let hi = dmax.log10();
        (hi, dmin_pos.log10().max(hi - 6.0).min(hi - 1.0))
    } else {
        (0.0, -1.0)
    };
    let pad = |a: usize| 0.05 * ext[a].max(1e-6);
    let (x0, x1) = (lo[ax] - pad(ax), hi[ax] + pad(ax));
    let (y0, y1) = (lo[ay] - pad(ay), hi[ay] + pad(ay));
    // Draw low damage first so hot regions stay on top.
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| damage[a].total_cmp(&damage[b]));
    let radius = if points.len() > 20000 {
        2
    } else if points.len() > 2000 {
        3
    } else {
        4
    };
    write_png(path, (1100, 760), what, |root| {
        let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
        let (main, bar) = root.split_horizontally(960);
        let mut cc = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| err(&e))?;
        cc.configure_mesh()
            .x_desc(names[ax])
            .y_desc(names[ay])
            .disable_mesh()
            .draw()
            .map_err(|e| err(&e))?;
        cc.draw_series(order.iter().map(|&k| {
            let d = damage[k];
            let c = if d > 0.0 {
                heat_colour((d.log10() - l_lo) / (l_hi - l_lo))
            } else {
                RGBColor(190, 190, 190)
            };
            Circle::new((points[k][ax], points[k][ay]), radius, c.filled())
        }))
        .map_err(|e| err(&e))?;
        for (rank, &k) in hot_spots.iter().enumerate() {
            let p = (points[k][ax], points[k][ay]);
            cc.draw_series([Circle::new(p, radius + 5, BLACK.stroke_width(2))])
                .map_err(|e| err(&e))?;
            cc.draw_series([Text::new(
                format!("{}", rank + 1),
                p,
                ("sans-serif", 18).into_font().color(&BLACK),
            )])
            .map_err(|e| err(&e))?;
        }
        // Colour bar: log10 damage.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(50)
            .margin_bottom(52)
            .margin_right(8)
            .y_label_area_size(70)
            .caption("log10 D", ("sans-serif", 16))
            .build_cartesian_2d(0.0..1.0, l_lo..l_hi)
            .map_err(|e| err(&e))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(7)
            .draw()
            .map_err(|e| err(&e))?;
        let steps = 100;
        cb.draw_series((0..steps).map(|i| {
            let a = l_lo + (l_hi - l_lo) * i as f64 / steps as f64;
            let b = l_lo + (l_hi - l_lo) * (i + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                heat_colour((i as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(|e| err(&e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_scale_ends_and_png_is_written() {
        assert_eq!(heat_colour(0.0), RGBColor(0, 0, 200));
        assert_eq!(heat_colour(1.0), RGBColor(220, 0, 0));
        assert_eq!(heat_colour(2.0), RGBColor(220, 0, 0));
        let dir = std::env::temp_dir().join(format!("vpg-damage-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("damage.png");
        let pts: Vec<[f64; 3]> = (0..200)
            .map(|i| [i as f64 * 1e-3, (i % 20) as f64 * 2e-3, 0.0])
            .collect();
        let dmg: Vec<f64> = (0..200)
            .map(|i| {
                if i == 0 {
                    0.0
                } else {
                    1e-6 * (i as f64).powi(3)
                }
            })
            .collect();
        draw_damage_png(&p, "LCA damage", &pts, &dmg, &[199, 198]).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5000);
        assert!(draw_damage_png(&dir.join("x.png"), "t", &pts, &dmg[..10], &[]).is_err());
        assert!(!dir.join("x.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
