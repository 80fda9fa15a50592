//! `vpg tires compare`: the seed thesis's section 5.2 experiment on any road. The same car
//! runs the same road with each tire model (`point`, `ring`, `flex`) in stepped mode; we
//! compare their vertical forces (Pearson r against `flex`, the high-fidelity reference, as
//! the seed compares Pac2002 and UA-Tire against FTire), their spectra and the force energy
//! above 80 Hz (where the seed finds the ring model's validity ends), and, when the model has
//! a flexible LCA, its fatigue damage under each tire model.
//!
//! Like `vpg demo`, the runs are this executable's own commands (`vpg rig run`, `vpg stress`)
//! in child processes, so the study uses exactly the code a user runs.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::cli::{CliError, GlobalArgs, print_json};
use crate::cmd::demo::{force_spectrum, path_str, tire_forces, vpg};

#[derive(clap::Subcommand, Debug)]
pub enum TiresCommand {
    /// Run the three tire models on one road and compare their vertical forces (seed 5.2).
    Compare(CompareArgs),
}

#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// Road file (.crg or .csv track).
    #[arg(long)]
    pub road: PathBuf,
    /// Vehicle speed.
    #[arg(long = "speed-kmh")]
    pub speed_kmh: f64,
    /// Model file; without it the embedded default car is built.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Run length (s); default: the road's length at this speed, less 10 m.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Wheel whose force is compared.
    #[arg(long, default_value = "FL")]
    pub wheel: String,
    /// Folder for the PNG pictures (force histories and spectra) and the run logs.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also recover this flexible component's damage under each tire model
    /// (default: the left LCA when the model has a flexible one).
    #[arg(long)]
    pub component: Option<String>,
    /// Skip the damage part (it is the slow part).
    #[arg(long)]
    pub no_damage: bool,
}

const TIRES: [&str; 3] = ["point", "ring", "flex"];

pub fn run(cmd: TiresCommand, g: &GlobalArgs) -> Result<(), CliError> {
    match cmd {
        TiresCommand::Compare(a) => compare(a, g),
    }
}

/// Pearson's correlation coefficient of two equally long series.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return f64::NAN;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (a[i] - ma, b[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    sab / (saa * sbb).sqrt()
}

fn compare(a: CompareArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if !(a.speed_kmh.is_finite() && a.speed_kmh > 0.0 && a.speed_kmh <= 300.0) {
        return Err(CliError::Usage(format!(
            "--speed-kmh {}: expected 0 < v <= 300",
            a.speed_kmh
        )));
    }
    let surface = profiles::load_road(&a.road).map_err(|e| CliError::Input(e.to_string()))?;
    let length_m = surface.du_m * (surface.nu.saturating_sub(1)) as f64;
    let speed_mps = a.speed_kmh / 3.6;
    let duration_s = match a.duration {
        Some(d) if d.is_finite() && d > 0.0 => d,
        Some(d) => {
            return Err(CliError::Usage(format!(
                "--duration {d}: expected a positive time"
            )));
        }
        None => (length_m - 10.0) / speed_mps,
    };
    if duration_s.is_nan() || duration_s < 0.5 || duration_s * speed_mps > length_m {
        return Err(CliError::Usage(format!(
            "{}: the road is {length_m:.1} m long, too short for {duration_s:.2} s at {} km/h",
            a.road.display(),
            a.speed_kmh
        )));
    }
    // Work folder: the plot folder when given (logs stay beside the pictures), else temporary.
    let tmp = std::env::temp_dir().join(format!("vpg-tires-{}", std::process::id()));
    let work = a.plot.clone().unwrap_or_else(|| tmp.clone());
    std::fs::create_dir_all(&work)
        .map_err(|e| CliError::Input(format!("{}: cannot create: {e}", work.display())))?;
    let result = study(&a, g, &work, duration_s);
    if a.plot.is_none() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

fn study(a: &CompareArgs, g: &GlobalArgs, work: &Path, duration_s: f64) -> Result<(), CliError> {
    let model = match &a.model {
        Some(m) => m.clone(),
        None => {
            let m = work.join("car.vpgm");
            vpg(&["model", "build", "--default", "-o", &path_str(&m)], false)?;
            m
        }
    };
    let component = match (&a.component, a.no_damage) {
        (_, true) => None,
        (Some(c), false) => Some(c.clone()),
        (None, false) => {
            let (info, _) = vpg(&["model", "info", &path_str(&model)], false)?;
            info["components"].as_array().and_then(|cs| {
                cs.iter()
                    .filter_map(|c| c["name"].as_str())
                    .find(|n| n.to_ascii_lowercase().contains("lca"))
                    .map(str::to_string)
            })
        }
    };
    let speed = format!("{}", a.speed_kmh);
    let dur = format!("{duration_s:.3}");
    let mut forces: Vec<(&str, Vec<f64>)> = Vec::new();
    let mut damage = serde_json::Map::new();
    let mut t_s = Vec::new();
    let mut dt_s = 1e-3;
    for tire in TIRES {
        let log = work.join(format!("{tire}.vpglog"));
        let (run, code) = vpg(
            &[
                "rig",
                "run",
                "--model",
                &path_str(&model),
                "--road",
                &path_str(&a.road),
                "--speed-kmh",
                &speed,
                "--duration",
                &dur,
                "--log",
                &path_str(&log),
                "--tire",
                tire,
                "--clock",
                "stepped",
            ],
            true,
        )?;
        if code != 0 {
            return Err(CliError::Failed(format!(
                "the {tire} tire run ended in state {}: {}",
                run["state"], run["faults"]
            )));
        }
        let (dt, t, wheels) = tire_forces(&log)?;
        let fz = wheels
            .into_iter()
            .find(|(n, _)| n == &a.wheel)
            .map(|(_, y)| y)
            .ok_or_else(|| {
                CliError::Usage(format!("--wheel {}: the model has no such wheel", a.wheel))
            })?;
        forces.push((tire, fz));
        t_s = t;
        dt_s = dt;
        if let Some(c) = &component {
            let sdir = work.join(format!("stress_{tire}"));
            let (s, _) = vpg(
                &[
                    "stress",
                    "--model",
                    &path_str(&model),
                    "--log",
                    &path_str(&log),
                    "--component",
                    c,
                    "-o",
                    &path_str(&sdir),
                ],
                false,
            )?;
            damage.insert(
                tire.into(),
                json!({"max_damage": s["max_damage"], "max_von_mises_pa": s["max_von_mises_pa"]}),
            );
        }
    }
    // Damage under each tire model relative to the flexible (reference) tire's: > 1 means
    // the cheaper tire model overestimates the component's damage on this road.
    if let Some(d_flex) = damage
        .get("flex")
        .and_then(|v| v["max_damage"].as_f64())
        .filter(|d| *d > 0.0)
    {
        for v in damage.values_mut() {
            let r = v["max_damage"].as_f64().map(|d| d / d_flex);
            v["damage_over_flex"] = json!(r);
        }
    }
    let flex = &forces[2].1;
    let pairs = vec![
        json!({"a": "ring", "b": "flex", "r": pearson(&forces[1].1, flex)}),
        json!({"a": "point", "b": "flex", "r": pearson(&forces[0].1, flex)}),
        json!({"a": "point", "b": "ring", "r": pearson(&forces[0].1, &forces[1].1)}),
    ];
    let mut spectra = serde_json::Map::new();
    let mut psds = Vec::new();
    for (tire, fz) in &forces {
        let p = force_spectrum(tire, fz, dt_s)?;
        // Force energy above 80 Hz: where the seed finds the rigid-ring model's validity ends.
        let above_80: f64 = p
            .n_cycles_per_m
            .iter()
            .zip(&p.gd_m3)
            .filter(|(f, _)| **f > 80.0)
            .map(|(_, g)| g * p.dn_cycles_per_m)
            .sum();
        spectra.insert(
            (*tire).into(),
            json!({"f_hz": p.n_cycles_per_m, "psd_n2_per_hz": p.gd_m3, "energy_above_80hz_n2": above_80}),
        );
        psds.push((*tire, p));
    }
    let mut pictures = Vec::new();
    if let Some(dir) = &a.plot {
        use offline::report::chart::{LineChart, Series, line_chart};
        let err = |e: offline::report::PlotError| CliError::Failed(e.to_string());
        let ttl = format!("{}: Fz of {} per tire model", a.road.display(), a.wheel);
        let png = dir.join("fz.png");
        let series = forces
            .iter()
            .map(|(n, y)| Series {
                name: n,
                x: &t_s,
                y,
            })
            .collect();
        line_chart(
            &png,
            &LineChart {
                title: &ttl,
                x_label: "t (s)",
                y_label: "Fz (N)",
                log_x: false,
                log_y: false,
                series,
            },
        )
        .map_err(err)?;
        pictures.push(path_str(&png));
        let ttl = format!("{}: spectra of Fz per tire model", a.road.display());
        let png = dir.join("fz_spectra.png");
        let series = psds
            .iter()
            .map(|(n, p)| Series {
                name: n,
                x: &p.n_cycles_per_m,
                y: &p.gd_m3,
            })
            .collect();
        line_chart(
            &png,
            &LineChart {
                title: &ttl,
                x_label: "f (Hz)",
                y_label: "PSD of Fz (N²/Hz)",
                log_x: true,
                log_y: true,
                series,
            },
        )
        .map_err(err)?;
        pictures.push(path_str(&png));
    }
    let out = json!({
        "road": path_str(&a.road),
        "speed_kmh": a.speed_kmh,
        "duration_s": duration_s,
        "wheel": a.wheel,
        "pearson_fz": pairs,
        "spectra": spectra,
        "damage": if damage.is_empty() { Value::Null } else { Value::Object(damage) },
        "component": component,
        "pictures": pictures,
        // The seed's Table (section 5.2), Pac2002 / UA-Tire against FTire, for comparison.
        "seed_reference": {"curb": {"ring_flex": 0.902, "point_flex": 0.863},
                           "pothole": {"ring_flex": 0.935, "point_flex": 0.916},
                           "rough_road": {"ring_flex": 0.58, "point_flex": 0.5}},
    });
    if g.json {
        print_json(&out);
    } else {
        println!(
            "tire study on {} at {} km/h ({duration_s:.2} s), wheel {}",
            a.road.display(),
            a.speed_kmh,
            a.wheel
        );
        for p in out["pearson_fz"].as_array().into_iter().flatten() {
            println!(
                "  r({}, {}) = {:.3}",
                p["a"].as_str().unwrap_or(""),
                p["b"].as_str().unwrap_or(""),
                p["r"].as_f64().unwrap_or(f64::NAN)
            );
        }
        println!(
            "  seed (Pac2002/UA vs FTire): curb 0.902/0.863, pothole 0.935/0.916, rough road 0.58/0.5"
        );
        for (tire, s) in &spectra {
            println!(
                "  {tire}: Fz energy above 80 Hz {:.4e} N²",
                s["energy_above_80hz_n2"].as_f64().unwrap_or(f64::NAN)
            );
        }
        if let Value::Object(d) = &out["damage"] {
            for (tire, v) in d {
                println!(
                    "  {tire}: {} max damage {:.3e} ({:.2} × flex)",
                    out["component"].as_str().unwrap_or(""),
                    v["max_damage"].as_f64().unwrap_or(f64::NAN),
                    v["damage_over_flex"].as_f64().unwrap_or(f64::NAN)
                );
            }
        }
        for p in &pictures {
            println!("  wrote {p}");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::pearson;

    #[test]
    fn pearson_of_known_series() {
        let a: Vec<f64> = (0..100).map(|i| (i as f64 * 0.1).sin()).collect();
        let b: Vec<f64> = a.iter().map(|v| 3.0 * v + 2.0).collect();
        let c: Vec<f64> = a.iter().map(|v| -v).collect();
        assert!((pearson(&a, &b) - 1.0).abs() < 1e-12);
        assert!((pearson(&a, &c) + 1.0).abs() < 1e-12);
        // sin and cos over whole periods are uncorrelated.
        let s: Vec<f64> = (0..1000)
            .map(|i| (i as f64 * std::f64::consts::TAU / 100.0).sin())
            .collect();
        let k: Vec<f64> = (0..1000)
            .map(|i| (i as f64 * std::f64::consts::TAU / 100.0).cos())
            .collect();
        assert!(pearson(&s, &k).abs() < 1e-9);
    }
}
