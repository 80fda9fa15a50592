//! The drive iteration's report pictures and HTML page (`vpg rig iterate --report DIR`):
//! RMS error and relative pseudo-damage per iteration, the multiple coherence of the
//! identified FRF in the iteration band, and per response channel two seconds of target and
//! response and their PSDs.

use std::path::{Path, PathBuf};

use crate::drive_iteration as di;
use crate::report::PlotError;
use crate::report::chart::{LineChart, Series, line_chart};

/// A picture or the page that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum IterationReportError {
    #[error("{file}: {source}")]
    Plot {
        file: String,
        #[source]
        source: PlotError,
    },
    #[error(transparent)]
    Spectrum(#[from] crate::signal::SignalError),
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// The report's pictures and its HTML page: error and damage ratio per iteration, the
/// coherence, target vs response in time and in PSD.
pub fn write(
    dir: &Path,
    rep: &di::IterationReport,
    target: &[Vec<f64>],
    band: (f64, f64),
) -> Result<(), IterationReportError> {
    let its: Vec<f64> = rep.iterations.iter().map(|i| i.iteration as f64).collect();
    let err: Vec<Vec<f64>> = (0..rep.response_names.len())
        .map(|c| {
            rep.iterations
                .iter()
                .map(|i| 100.0 * i.rms_error[c])
                .collect()
        })
        .collect();
    let dam: Vec<Vec<f64>> = (0..rep.response_names.len())
        .map(|c| rep.iterations.iter().map(|i| i.damage_ratio[c]).collect())
        .collect();
    let series = |v: &'_ [Vec<f64>], x: &'_ [f64]| -> Vec<(String, Vec<f64>, Vec<f64>)> {
        rep.response_names
            .iter()
            .zip(v)
            .map(|(n, y)| (n.clone(), x.to_vec(), y.clone()))
            .collect()
    };
    let draw = |file: &str,
                title: &str,
                note: &str,
                xl: &str,
                yl: &str,
                log_x: bool,
                log_y: bool,
                s: &[(String, Vec<f64>, Vec<f64>)]| {
        line_chart(
            &dir.join(file),
            &LineChart {
                title,
                note,
                x_label: xl,
                y_label: yl,
                log_x,
                log_y,
                series: s.iter().map(|(n, x, y)| Series { name: n, x, y }).collect(),
            },
        )
        .map_err(|source| IterationReportError::Plot {
            file: file.to_string(),
            source,
        })
    };
    draw(
        "rms_error.png",
        "RMS error per iteration",
        "RMS(target − response) / RMS(target), in the iteration band; iteration 0 is the initial drive when given",
        "iteration",
        "RMS error (%)",
        false,
        false,
        &series(&err, &its),
    )?;
    draw(
        "damage_ratio.png",
        "Relative pseudo-damage per iteration",
        "D(response)/D(target), D = Σ n·S^b over rainflow cycles",
        "iteration",
        "damage ratio (-)",
        false,
        false,
        &series(&dam, &its),
    )?;
    let s = rep.frf.summary();
    let coh: Vec<(String, Vec<f64>, Vec<f64>)> = rep
        .response_names
        .iter()
        .zip(&s.coherence)
        .map(|(n, c)| {
            let (x, y): (Vec<f64>, Vec<f64>) = s
                .freq_hz
                .iter()
                .zip(c)
                .filter(|(f, _)| **f >= band.0 && **f <= band.1)
                .map(|(f, v)| (*f, *v))
                .unzip();
            (n.clone(), x, y)
        })
        .collect();
    draw(
        "coherence.png",
        "Multiple coherence of the identified FRF",
        "γ² = G_yx G_xx⁻¹ G_xy / G_yy per response, H1 estimator, Welch averaging",
        "frequency (Hz)",
        "coherence (-)",
        true,
        false,
        &coh,
    )?;
    let dt = rep.frf.dt_s;
    let mut html = String::from(
        "<!doctype html><meta charset=\"utf-8\"><title>vpg rig iterate</title><h1>Drive iteration</h1>\n<p><img src=\"rms_error.png\"> <img src=\"damage_ratio.png\"> <img src=\"coherence.png\"></p>\n",
    );
    for (c, name) in rep.response_names.iter().enumerate() {
        let y = &rep.response[c];
        let t = &target[c];
        // Two seconds from the middle of the record.
        let k0 = (t.len() / 2).saturating_sub(1000);
        let k1 = (k0 + 2000).min(t.len());
        let x: Vec<f64> = (k0..k1).map(|k| k as f64 * dt).collect();
        let file = format!("time_{}.png", name.replace('.', "_"));
        draw(
            &file,
            &format!("{name}: target and response"),
            "two seconds of the last iteration, band-limited",
            "time (s)",
            name,
            false,
            false,
            &[
                ("target".into(), x.clone(), t[k0..k1].to_vec()),
                ("response".into(), x, y[k0..k1].to_vec()),
            ],
        )?;
        let pt = crate::signal::welch_psd_auto(t, dt).map_err(IterationReportError::Spectrum)?;
        let py = crate::signal::welch_psd_auto(y, dt).map_err(IterationReportError::Spectrum)?;
        let keep = |s: &crate::signal::Spectrum| -> (Vec<f64>, Vec<f64>) {
            s.freq_hz
                .iter()
                .zip(&s.psd)
                .filter(|(f, p)| **f >= band.0 && **f <= band.1 && **p > 0.0)
                .map(|(f, p)| (*f, *p))
                .unzip()
        };
        let (ft, vt) = keep(&pt);
        let (fy, vy) = keep(&py);
        let pfile = format!("psd_{}.png", name.replace('.', "_"));
        draw(
            &pfile,
            &format!("{name}: PSD of target and response"),
            "Welch, Hann, 50 % overlap; the iteration band",
            "frequency (Hz)",
            "PSD (unit²/Hz)",
            true,
            true,
            &[("target".into(), ft, vt), ("response".into(), fy, vy)],
        )?;
        html.push_str(&format!(
            "<h2>{name}</h2><p><img src=\"{file}\"> <img src=\"{pfile}\"></p>\n"
        ));
    }
    let page = dir.join("report.html");
    crate::atomic::write_via(&page, |tmp| std::fs::write(tmp, html.as_bytes())).map_err(|source| {
        IterationReportError::Write {
            path: page.clone(),
            source,
        }
    })
}
