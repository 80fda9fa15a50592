//! `vpg demo`: the main job end to end on embedded defaults, with no CAN and no user files.
//!
//! It drives the product the way a user would, through its own commands (each step is this
//! executable run as a child process with `--json`), so the demo exercises exactly the
//! commands, files and exit codes of the contract: roads are generated and classified, the
//! default car is built, the rig runs the car over each road on the loopback bus, the left
//! LCA's stress and damage are recovered from the logged modal coordinates, and a report
//! folder with an HTML index ties the pictures and figures together.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{Value, json};

use crate::cli::{CliError, GlobalArgs, print_json, write_atomic};

/// The demo's car: the embedded default car, whose front LCAs are flexible (Craig-Bampton
/// reduced), so the run logs the LCA modal coordinates that stress recovery needs.
const DEMO_CAR_TOML: &str = offline::vehicle::DEFAULT_TOML;

#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Report folder (created; existing files in it are replaced).
    #[arg(short = 'o', long = "out", default_value = "demo-out")]
    pub out: PathBuf,
    /// Seed of the stochastic road.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Vehicle speed on every road.
    #[arg(long = "speed-kmh", default_value_t = 50.0)]
    pub speed_kmh: f64,
    /// Loop clock: `auto` takes the real-time clock where the machine permits real-time
    /// scheduling (root), else the stepped virtual clock; the report says which.
    #[arg(long, value_enum, default_value = "auto")]
    pub clock: DemoClock,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq)]
pub enum DemoClock {
    Auto,
    Realtime,
    Stepped,
}

/// One road of the demo: how it is generated and how long the car drives on it.
struct RoadCase {
    key: &'static str,
    title: &'static str,
    generate: &'static [&'static str],
    length_m: f64,
}

const ROADS: [RoadCase; 3] = [
    RoadCase {
        key: "rough_c",
        title: "Class C hybrid rough road",
        generate: &["hybrid", "--class", "C"],
        length_m: 150.0,
    },
    RoadCase {
        key: "pothole",
        title: "Pothole",
        generate: &["pothole"],
        length_m: 60.0,
    },
    RoadCase {
        key: "curb",
        title: "Curb 90 mm",
        generate: &["curb"],
        length_m: 60.0,
    },
];

/// Progress on stderr: a bar on a terminal, plain lines otherwise; nothing with `--quiet`.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    quiet: bool,
}

impl Progress {
    fn new(total: u64, quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            if let Ok(style) =
                indicatif::ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {pos}/{len} {msg}")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b
        });
        Progress { bar, quiet }
    }
    fn step(&self, msg: &str) {
        match &self.bar {
            Some(b) => {
                b.set_message(msg.to_string());
                b.inc(1);
            }
            None if !self.quiet => eprintln!("vpg demo: {msg}"),
            None => {}
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Runs `vpg ARGS --json --quiet` and returns its JSON object. A failed step is an error that
/// names the step and carries the command's own message.
pub(crate) fn vpg(args: &[&str], allow_failed_run: bool) -> Result<(Value, i32), CliError> {
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Failed(format!("cannot find the vpg executable: {e}")))?;
    let out = Command::new(&exe)
        .args(args)
        .args(["--json", "--quiet"])
        .output()
        .map_err(|e| CliError::Failed(format!("cannot run `vpg {}`: {e}", args.join(" "))))?;
    let code = out.status.code().unwrap_or(-1);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let ok = code == 0 || (allow_failed_run && code == 1);
    if !ok {
        return Err(CliError::Failed(format!(
            "step `vpg {}` failed (exit {code}): {}",
            args.join(" "),
            stderr.trim()
        )));
    }
    let v: Value = serde_json::from_slice(&out.stdout).map_err(|e| {
        CliError::Failed(format!(
            "step `vpg {}` printed no JSON object: {e}",
            args.join(" ")
        ))
    })?;
    Ok((v, code))
}

pub(crate) fn path_str(p: &Path) -> String {
    p.display().to_string()
}

/// Whether this process may use real-time scheduling (what the realtime clock needs to keep
/// its deadlines); probed by asking for it in a throw-away thread.
fn realtime_permitted() -> bool {
    std::thread::spawn(|| rt_core::rtos::set_fifo(1).is_ok())
        .join()
        .unwrap_or(false)
}

pub fn run(a: DemoArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if !(a.speed_kmh.is_finite() && a.speed_kmh >= 5.0 && a.speed_kmh <= 200.0) {
        return Err(CliError::Usage(format!(
            "--speed-kmh {}: expected 5..200",
            a.speed_kmh
        )));
    }
    let t0 = std::time::Instant::now();
    let out = &a.out;
    for sub in ["roads", "logs", "pictures", "stress"] {
        std::fs::create_dir_all(out.join(sub)).map_err(|e| {
            CliError::Input(format!("{}: cannot create: {e}", out.join(sub).display()))
        })?;
    }
    let clock = match a.clock {
        DemoClock::Realtime => "realtime",
        DemoClock::Stepped => "stepped",
        DemoClock::Auto if realtime_permitted() => "realtime",
        DemoClock::Auto => "stepped",
    };
    let clock_note = match (a.clock, clock) {
        (DemoClock::Auto, "realtime") => "realtime (real-time scheduling is permitted here)",
        (DemoClock::Auto, _) => {
            "stepped (real-time scheduling is not permitted here: run as root for the realtime clock)"
        }
        (_, "realtime") => "realtime (as asked)",
        _ => "stepped (as asked)",
    };
    let speed_mps = a.speed_kmh / 3.6;
    let seed = a.seed.to_string();
    let speed = format!("{}", a.speed_kmh);
    let steps = 2 + 3 * ROADS.len() as u64 + 1 + 1;
    let progress = Progress::new(steps, g.quiet);

    // 1. Roads, and the rough road's spectrum against the ISO classes.
    let mut roads = Vec::new();
    for r in &ROADS {
        progress.step(&format!("road: {}", r.title));
        let csv = out.join("roads").join(format!("{}.csv", r.key));
        let crg = out.join("roads").join(format!("{}.crg", r.key));
        let length = format!("{}", r.length_m);
        for file in [&csv, &crg] {
            let mut args: Vec<&str> = vec!["road", "generate"];
            args.extend_from_slice(r.generate);
            let f = path_str(file);
            args.extend_from_slice(&["--length", &length, "--seed", &seed, "-o", &f]);
            vpg(&args, false)?;
        }
        roads.push((r, csv, crg));
    }
    let psd_png = out.join("pictures").join("psd_rough_c.png");
    let (psd, _) = vpg(
        &[
            "road",
            "psd",
            &path_str(&roads[0].1),
            // Averaged over 25 m segments, so the picture is not a one-segment periodogram.
            "--segment-m",
            "25",
            "--plot",
            &path_str(&psd_png),
        ],
        false,
    )?;

    // 2. The default car.
    progress.step("model: building the default car with flexible LCAs");
    let model = out.join("car.vpgm");
    let config = out.join("car.toml");
    write_atomic(&config, DEMO_CAR_TOML.as_bytes())?;
    // The meshes it names, next to it, so that the folder rebuilds on its own.
    for (name, text) in offline::components::mesh_part::EMBEDDED_MESHES {
        let path = out.join(name);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| CliError::Failed(format!("{}: cannot create: {e}", dir.display())))?;
        }
        write_atomic(&path, text.as_bytes())?;
    }
    vpg(
        &[
            "model",
            "build",
            &path_str(&config),
            "-o",
            &path_str(&model),
        ],
        false,
    )?;
    let (info, _) = vpg(&["model", "info", &path_str(&model)], false)?;
    // The component whose stress is recovered: the left front lower control arm.
    let lca: Option<String> = info["components"].as_array().and_then(|cs| {
        let names: Vec<&str> = cs.iter().filter_map(|c| c["name"].as_str()).collect();
        let is_lca = |n: &str| n.to_ascii_lowercase().contains("lca");
        let left = |n: &str| {
            let l = n.to_ascii_lowercase();
            l.contains("fl") || l.contains("left")
        };
        names
            .iter()
            .find(|n| is_lca(n) && left(n))
            .or_else(|| names.iter().find(|n| is_lca(n)))
            .map(|s| s.to_string())
    });

    // 3. Rig runs, 4. stress and damage of the left LCA, per road.
    let mut runs = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    let mut any_safe_stop = false;
    for &(r, ref csv, _) in &roads {
        progress.step(&format!("rig run ({clock} clock): {}", r.title));
        let log = out.join("logs").join(format!("{}.vpglog", r.key));
        // Leave a car length of road after the end of the run.
        let duration_s = ((r.length_m - 10.0) / speed_mps).max(1.0);
        let dur = format!("{duration_s:.3}");
        let rig_run = |clock: &str| {
            vpg(
                &[
                    "rig",
                    "run",
                    "--model",
                    &path_str(&model),
                    "--road",
                    &path_str(csv),
                    "--speed-kmh",
                    &speed,
                    "--duration",
                    &dur,
                    "--log",
                    &path_str(&log),
                    "--bus",
                    "loopback",
                    "--clock",
                    clock,
                    "--seed",
                    &seed,
                ],
                true,
            )
        };
        let (mut run, mut code) = rig_run(clock)?;
        // A shared machine that cannot keep the 1 ms deadlines trips the overrun watchdog, as
        // it must on a rig. In auto mode the demo then runs that road on the stepped clock and
        // says so, rather than reporting a rig fault that is the machine's.
        let only_overruns = run["faults"]
            .as_array()
            .is_some_and(|f| !f.is_empty() && f.iter().all(|x| x["kind"] == "overrun_burst"));
        if code == 1 && only_overruns && a.clock == DemoClock::Auto && clock == "realtime" {
            let note = format!(
                "{}: the realtime run overran ({} overruns, latency p99.9 {} µs) and tripped the \
                 overrun watchdog; rerun on the stepped clock",
                r.title, run["overruns"], run["latency_us"]["p999"]
            );
            notes.push(note);
            (run, code) = rig_run("stepped")?;
        }
        any_safe_stop |= code == 1;

        progress.step(&format!("stress and damage of the left LCA: {}", r.title));
        let sdir = out.join("stress").join(r.key);
        let stress = if let (0, Some(lca)) = (code, &lca) {
            Some(
                vpg(
                    &[
                        "stress",
                        "--model",
                        &path_str(&model),
                        "--log",
                        &path_str(&log),
                        "--component",
                        lca,
                        "-o",
                        &path_str(&sdir),
                    ],
                    false,
                )?
                .0,
            )
        } else {
            None
        };

        progress.step(&format!("tire force pictures: {}", r.title));
        let pics = tire_pictures(out, r.key, r.title, &log)?;
        runs.push((r, run, stress, pics, log));
    }

    // 5. The loop's timing.
    progress.step("latency picture");
    let run_json: Vec<(&str, &Value)> = runs.iter().map(|r| (r.0.title, &r.1)).collect();
    let timing_hists = timing_histograms(&out.join("pictures"), &run_json)?;

    progress.step("report");
    let index = out.join("index.html");
    let html = report_html(&ReportData {
        clock_note,
        speed_kmh: a.speed_kmh,
        seed: a.seed,
        psd: &psd,
        info: &info,
        lca: lca.as_deref(),
        notes: &notes,
        runs: &runs,
        timing_hists: &timing_hists,
        elapsed_s: t0.elapsed().as_secs_f64(),
    });
    write_atomic(&index, html.as_bytes())?;
    progress.finish();

    let summary = json!({
        "report": path_str(&index),
        "clock": clock,
        "notes": notes,
        "iso_class": psd["iso_class"],
        "component": lca,
        "runs": runs.iter().map(|(r, run, stress, _, log)| json!({
            "road": r.key,
            "state": run["state"],
            "cycles": run["cycles"],
            "overruns": run["overruns"],
            "log": path_str(log),
            "max_damage": stress.as_ref().map(|s| s["max_damage"].clone()),
            "max_von_mises_pa": stress.as_ref().map(|s| s["max_von_mises_pa"].clone()),
        })).collect::<Vec<_>>(),
        "elapsed_s": t0.elapsed().as_secs_f64(),
    });
    if g.json {
        print_json(&summary);
    } else {
        println!("vpg demo: report written to {}", index.display());
        println!("  clock: {clock_note}");
        for n in &notes {
            println!("  note: {n}");
        }
        println!(
            "  rough road: ISO class {} (w = {:.2})",
            psd["iso_class"].as_str().unwrap_or("?"),
            psd["waviness_w"].as_f64().unwrap_or(f64::NAN)
        );
        for (r, run, stress, _, _) in &runs {
            println!(
                "  {:<28} {} cycles, state {}, LCA max damage {}",
                r.title,
                run["cycles"],
                run["state"].as_str().unwrap_or("?"),
                stress
                    .as_ref()
                    .and_then(|s| s["max_damage"].as_f64())
                    .map(|d| format!("{d:.3e}"))
                    .unwrap_or_else(|| "-".into())
            );
        }
        println!("  done in {:.1} s", t0.elapsed().as_secs_f64());
    }
    if lca.is_none() {
        return Err(CliError::Failed(format!(
            "the model has no flexible LCA component: no stress or damage recovered (report at {})",
            index.display()
        )));
    }
    if any_safe_stop {
        return Err(CliError::Failed(
            "a rig run ended in a safe stop; see the report for its faults".into(),
        ));
    }
    Ok(())
}

/// The loop period of every demo run (the embedded rig runs at 1 kHz): the step's deadline.
const PERIOD_US: f64 = 1000.0;

/// Pictures of one run's vertical tire forces: time histories and their spectra.
struct TirePictures {
    time_png: String,
    spectrum_png: String,
    /// What the pictures show (the force plotted, coinciding wheels, the estimator).
    caption: String,
}

/// What the demo's tire model is and what its F_z pictures show.
const FZ_NOTE: &str =
    "rigid-ring tire; Fz = road on tire at the contact patch (>= 0, 0 when airborne)";

fn tire_pictures(out: &Path, key: &str, title: &str, log: &Path) -> Result<TirePictures, CliError> {
    // The contact-patch force: what a tire model is judged by, and never below zero. The rim
    // force (`<wheel>.fz_n`, also logged) carries the ring's belt inertia and dips below zero
    // while the belt is off the road, which reads as a wrong sign in a picture of "the" Fz.
    let (dt, t, wheels) = tire_forces(log, "contact_fz_n")?;
    let time_png = out.join("pictures").join(format!("fz_{key}.png"));
    let chart_err = |e: offline::report::PlotError| CliError::Failed(e.to_string());
    let ttl = format!("{title}: vertical tire forces");
    let series: Vec<_> = wheels
        .iter()
        .map(|(n, y)| offline::report::chart::Series { name: n, x: &t, y })
        .collect();
    let coinciding: Vec<String> = offline::report::chart::coinciding_groups(&series)
        .into_iter()
        .filter(|g| g.label.contains(" = ") || g.label.contains(" ≈ "))
        .map(|g| {
            if g.max_diff > 0.0 {
                format!("{} (apart by {:.2} N at most)", g.label, g.max_diff)
            } else {
                g.label
            }
        })
        .collect();
    offline::report::chart::line_chart(
        &time_png,
        &offline::report::chart::LineChart {
            title: &ttl,
            note: FZ_NOTE,
            x_label: "t (s)",
            y_label: "Fz (N)",
            log_x: false,
            log_y: false,
            series,
        },
    )
    .map_err(chart_err)?;

    // Spectra of the front wheels.
    let mut spectra = Vec::new();
    let mut estimator = String::new();
    for (n, y) in wheels.iter().take(2) {
        let (p, note) = force_spectrum(n, y, dt)?;
        estimator = note;
        spectra.push((n.clone(), p));
    }
    let spectrum_png = out.join("pictures").join(format!("fz_spectrum_{key}.png"));
    let ttl = format!("{title}: spectra of contact-patch Fz");
    let series = spectra
        .iter()
        .map(|(n, p)| offline::report::chart::Series {
            name: n,
            x: &p.freq_hz,
            y: &p.psd,
        })
        .collect();
    offline::report::chart::line_chart(
        &spectrum_png,
        &offline::report::chart::LineChart {
            title: &ttl,
            note: &estimator,
            x_label: "f (Hz)",
            y_label: "PSD of Fz (N²/Hz)",
            log_x: true,
            log_y: true,
            series,
        },
    )
    .map_err(chart_err)?;
    let mut caption = format!(
        "Vertical force of the road on each tire at its contact patch (the demo runs the \
         rigid-ring tire). The force on the rim, logged as <wheel>.fz_n, also carries the \
         belt's inertia and goes below zero while a belt is off the road. Spectra: {estimator}."
    );
    if !coinciding.is_empty() {
        caption.push_str(&format!(
            " Traces that coincide in the picture are drawn once: {} (the road is one track, \
             the same under both wheels of an axle; the car is symmetric up to its meshes).",
            coinciding.join(", ")
        ));
    }
    Ok(TirePictures {
        time_png: format!("pictures/fz_{key}.png"),
        spectrum_png: format!("pictures/fz_spectrum_{key}.png"),
        caption,
    })
}

/// Vertical tire forces of a run: (dt_s, t_s, [(wheel, Fz in N)]).
pub(crate) type TireForces = (f64, Vec<f64>, Vec<(String, Vec<f64>)>);

/// The vertical tire force histories of a run log.
/// `quantity` is the per-wheel channel suffix: `fz_n` (on the rim) or `contact_fz_n` (road →
/// tire at the contact patch); `u_m` gives the wheels' road positions the same way.
pub(crate) fn tire_forces(log: &Path, quantity: &str) -> Result<TireForces, CliError> {
    let bytes = crate::cli::read_input(log)?;
    let parsed = rt_core::log::parse(&bytes)
        .map_err(|e| CliError::Failed(format!("{}: {e}", log.display())))?;
    // A torn or lossy log is said on stderr (the study's runs are its own, normally whole).
    crate::cmd::log::completeness(log, &parsed);
    let names = &parsed.header.channels;
    let rows = parsed.rows();
    let t_col = names
        .iter()
        .position(|n| n == "t_s")
        .ok_or_else(|| CliError::Failed(format!("{}: no t_s channel", log.display())))?;
    let t: Vec<f64> = rows.iter().map(|(_, v)| v[t_col]).collect();
    let wheels: Vec<(String, Vec<f64>)> = names
        .iter()
        .enumerate()
        .filter_map(|(i, n)| {
            n.strip_suffix(quantity)
                .and_then(|w| w.strip_suffix('.'))
                .filter(|w| !w.contains('.'))
                .map(|w| (i, w))
        })
        .map(|(i, w)| (w.to_string(), rows.iter().map(|(_, v)| v[i]).collect()))
        .collect();
    if wheels.is_empty() || t.len() < 64 {
        return Err(CliError::Failed(format!(
            "{}: no per-wheel `{quantity}` history (a log from before that channel?)",
            log.display()
        )));
    }
    Ok((parsed.header.dt_s, t, wheels))
}

/// One-sided PSD of a force history (N²/Hz) by Welch's method (`offline::signal`, the
/// same estimator as the road PSDs, over time): Hann-windowed segments of about an eighth
/// of the history (a power of two, 256 to 4096 samples), 50 % overlap, so even a 4 s event
/// averages over a dozen segments. Returns the spectrum and a caption naming the estimator.
pub(crate) fn force_spectrum(
    name: &str,
    y: &[f64],
    dt_s: f64,
) -> Result<(offline::signal::Spectrum, String), CliError> {
    let p = offline::signal::welch_psd_auto(y, dt_s)
        .map_err(|e| CliError::Failed(format!("spectrum of {name}: {e}")))?;
    let note = p.describe();
    Ok((p, note))
}

/// Bins of a `{bin_us, counts, overflow}` histogram from `vpg rig run --json`, merged over
/// runs: `None` if no run carries one (an older vpg) or every count is zero.
fn merged_hist(
    runs: &[(&str, &Value)],
    key: &str,
    clock: Option<&str>,
) -> Option<(f64, Vec<u64>, u64)> {
    let mut bin_us = None;
    let mut counts: Vec<u64> = Vec::new();
    let mut overflow = 0u64;
    for (_, run) in runs {
        if clock.is_some_and(|c| run["clock"].as_str() != Some(c)) {
            continue;
        }
        let h = &run[key];
        let (Some(b), Some(cs)) = (h["bin_us"].as_f64(), h["counts"].as_array()) else {
            continue;
        };
        if bin_us.is_some_and(|x: f64| x != b) {
            continue; // histograms of different bin widths cannot be summed bin by bin
        }
        bin_us = Some(b);
        if counts.len() < cs.len() {
            counts.resize(cs.len(), 0);
        }
        for (c, v) in counts.iter_mut().zip(cs) {
            *c += v.as_u64().unwrap_or(0);
        }
        overflow += h["overflow"].as_u64().unwrap_or(0);
    }
    let total: u64 = counts.iter().sum::<u64>() + overflow;
    (total > 0).then_some((bin_us?, counts, overflow))
}

/// The loop's latency histograms: wake-up latency over the realtime runs (the stepped clock
/// never waits, so it has none) and step time over every run. Returns the pictures written,
/// with a caption each.
fn timing_histograms(
    dir: &Path,
    runs: &[(&str, &Value)],
) -> Result<Vec<(String, String)>, CliError> {
    let mut pics = Vec::new();
    for (key, clock, file, what) in [
        (
            "latency_hist_us",
            Some("realtime"),
            "loop_latency_hist.png",
            "wake-up latency, realtime runs",
        ),
        (
            "step_hist_us",
            None,
            "loop_step_hist.png",
            "step time (read, update, write), all runs",
        ),
    ] {
        let Some((bin_us, counts, overflow)) = merged_hist(runs, key, clock) else {
            continue;
        };
        // Bins equally spaced on a log axis: the body (tens of µs) and a tail of
        // milliseconds are both readable, and the period is drawn as the deadline.
        let (edges, grouped) = offline::report::chart::log_bins(bin_us, &counts, 20);
        let total: u64 = grouped.iter().sum::<u64>() + overflow;
        let title = format!("1 kHz loop: {what}");
        let mut note = format!("{total} cycles; bins 20 per decade, counts on a log axis");
        if overflow > 0 {
            note.push_str(&format!(
                "; {overflow} beyond the last bin ({} ms)",
                offline::report::chart::tick_label(counts.len() as f64 * bin_us / 1000.0)
            ));
        }
        let path = dir.join(file);
        offline::report::chart::histogram(
            &path,
            &offline::report::chart::Histogram {
                title: &title,
                note: &note,
                x_label: "µs (log)",
                edges: &edges,
                counts: &grouped,
                log_x: true,
                markers: &[(PERIOD_US, "1 ms: the cycle's deadline")],
            },
        )
        .map_err(|e| CliError::Failed(e.to_string()))?;
        let title = format!("{title} ({note})");
        pics.push((format!("pictures/{file}"), title));
    }
    Ok(pics)
}

struct ReportData<'a> {
    clock_note: &'a str,
    speed_kmh: f64,
    seed: u64,
    psd: &'a Value,
    info: &'a Value,
    lca: Option<&'a str>,
    notes: &'a [String],
    runs: &'a [(&'a RoadCase, Value, Option<Value>, TirePictures, PathBuf)],
    /// Latency histogram pictures (path relative to the report, caption).
    timing_hists: &'a [(String, String)],
    elapsed_s: f64,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn num(v: &Value, digits: usize) -> String {
    match v.as_f64() {
        Some(x) if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) => format!("{x:.digits$e}"),
        Some(x) => format!("{x:.digits$}"),
        None => v.as_str().map(esc).unwrap_or_else(|| "-".into()),
    }
}

fn report_html(d: &ReportData) -> String {
    let mut h = String::new();
    h.push_str(
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>vpg demo report</title>\
         <style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}\
         table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 10px;text-align:right}\
         th{background:#eee}td:first-child,th:first-child{text-align:left}img{max-width:100%;border:1px solid #ddd;margin:6px 0}\
         .pair{display:grid;grid-template-columns:1fr 1fr;gap:8px}</style></head><body>",
    );
    h.push_str("<h1>vpg demo: virtual proving ground, end to end</h1>");
    h.push_str(&format!(
        "<p>Default C-segment car at {:.0} km/h, road seed {}, loop clock: {}. Generated in {:.1} s.</p>",
        d.speed_kmh,
        d.seed,
        esc(d.clock_note),
        d.elapsed_s
    ));
    for n in d.notes {
        h.push_str(&format!("<p><b>Note:</b> {}</p>", esc(n)));
    }
    h.push_str("<h2>1. Roads</h2><p>Class C hybrid rough road (Gaussian + Laplace moving average, seed thesis \
                section 4.6.1.1), pothole and 90 mm curb (section 4.7), written as OpenCRG and CSV tracks in \
                <code>roads/</code>.</p>");
    h.push_str(&format!(
        "<table><tr><th>rough road fit over the ISO band</th><th>value</th></tr>\
         <tr><td>ISO 8608 class</td><td>{}</td></tr><tr><td>waviness w</td><td>{}</td></tr>\
         <tr><td>Gd(n0 = 0.1 cycles/m) (m³)</td><td>{}</td></tr><tr><td>Gd(Ω0 = 1 rad/m) (m³)</td><td>{}</td></tr></table>",
        num(&d.psd["iso_class"], 0),
        num(&d.psd["waviness_w"], 3),
        num(&d.psd["gd_n0_m3"], 3),
        num(&d.psd["gd_omega0_m3"], 3)
    ));
    h.push_str(
        "<img src=\"pictures/psd_rough_c.png\" alt=\"PSD of the rough road over the ISO classes\">",
    );

    h.push_str("<h2>2. The modal car</h2><p>The default C-segment sedan (MacPherson front, twist-beam \
                rear) with its front LCAs flexible: FE solids reduced by Craig-Bampton and orthogonalized \
                (seed chapter 2); config in <code>car.toml</code>, model in <code>car.vpgm</code>.</p>");
    h.push_str(&format!(
        "<p>{} system modes. Components:</p><table><tr><th>component</th><th>modes</th><th>DOF</th><th>first frequencies (Hz)</th></tr>",
        num(&d.info["modes"], 0)
    ));
    if let Some(cs) = d.info["components"].as_array() {
        for c in cs {
            let f: Vec<String> = c["frequencies_hz"]
                .as_array()
                .map(|a| a.iter().take(6).map(|v| num(v, 1)).collect())
                .unwrap_or_default();
            h.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(c["name"].as_str().unwrap_or("?")),
                num(&c["modes"], 0),
                num(&c["dof"], 0),
                f.join(", ")
            ));
        }
    }
    h.push_str("</table>");

    h.push_str("<h2>3. Rig runs (loopback bus)</h2><table><tr><th>road</th><th>clock</th><th>state</th><th>cycles</th>\
                <th>overruns</th><th>step p50 / p99 / p99.9 / max (µs)</th><th>wake-up latency p99.9 (µs)</th><th>faults</th><th>log</th></tr>");
    for (r, run, _, _, log) in d.runs {
        let faults = run["faults"].as_array().map(|f| f.len()).unwrap_or(0);
        let logname = log
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let step: Vec<String> = ["p50", "p99", "p999", "max"]
            .iter()
            .map(|k| num(&run["step_us"][*k], 1))
            .collect();
        // The stepped clock never waits for a deadline: it has no wake-up latency to show.
        let latency = if run["clock"].as_str() == Some("stepped") {
            "none: stepped clock".to_string()
        } else {
            num(&run["latency_us"]["p999"], 1)
        };
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>logs/{}</td></tr>",
            esc(r.title),
            num(&run["clock"], 0),
            num(&run["state"], 0),
            num(&run["cycles"], 0),
            num(&run["overruns"], 0),
            step.join(" / "),
            esc(&latency),
            faults,
            esc(&logname)
        ));
    }
    h.push_str("</table>");
    for (src, caption) in d.timing_hists {
        h.push_str(&format!(
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            esc(src),
            esc(caption),
            esc(caption)
        ));
    }
    if !d.timing_hists.iter().any(|(s, _)| s.contains("latency")) {
        h.push_str(
            "<p>No wake-up latency histogram: every run used the stepped clock, which never \
             waits for a deadline.</p>",
        );
    }
    for (r, _, _, pics, _) in d.runs {
        h.push_str(&format!(
            "<h3>{}: tire forces</h3><div class=\"pair\"><img src=\"{}\" alt=\"Fz\"><img src=\"{}\" alt=\"Fz spectrum\"></div><p>{}</p>",
            esc(r.title),
            pics.time_png,
            pics.spectrum_png,
            esc(&pics.caption)
        ));
    }

    let Some(lca) = d.lca else {
        h.push_str(
            "<h2>4. Stress and damage</h2><p>This model has no flexible LCA component, so there \
             are no modal coordinates to recover its stress from.</p></body></html>\n",
        );
        return h;
    };
    h.push_str(&format!("<h2>4. Stress and damage: {}</h2>", esc(lca)));
    h.push_str("<table><tr><th>road</th><th>nodes</th><th>max von Mises (MPa)</th><th>max damage</th><th>hot spot (node, x y z m)</th></tr>");
    for (r, _, stress, _, _) in d.runs {
        if let Some(s) = stress {
            let hs = &s["hot_spots"][0];
            let vm = s["max_von_mises_pa"]
                .as_f64()
                .map(|p| json!(p / 1e6))
                .unwrap_or(Value::Null);
            h.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} ({}, {}, {})</td></tr>",
                esc(r.title),
                num(&s["nodes"], 0),
                num(&vm, 1),
                num(&s["max_damage"], 3),
                num(&hs["node"], 0),
                num(&hs["x_m"], 3),
                num(&hs["y_m"], 3),
                num(&hs["z_m"], 3)
            ));
        }
    }
    h.push_str("</table>");
    for (r, _, stress, _, _) in d.runs {
        if stress.is_some() {
            h.push_str(&format!(
                "<h3>{}</h3><img src=\"stress/{}/damage.png\" alt=\"damage\"><p>ParaView: <code>stress/{}/stress.vtu</code></p>",
                esc(r.title),
                r.key,
                r.key
            ));
        }
    }
    h.push_str("</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histograms_merge_over_runs_of_the_asked_clock_only() {
        let a = json!({"clock": "realtime", "latency_hist_us": {"bin_us": 1, "counts": [0, 2, 3], "overflow": 1}});
        let b = json!({"clock": "stepped", "latency_hist_us": {"bin_us": 1, "counts": [9], "overflow": 0}});
        let c = json!({"clock": "realtime", "latency_hist_us": {"bin_us": 1, "counts": [1, 0, 0, 4], "overflow": 0}});
        let runs = [("a", &a), ("b", &b), ("c", &c)];
        let (bin, counts, overflow) =
            merged_hist(&runs, "latency_hist_us", Some("realtime")).unwrap();
        assert_eq!(bin, 1.0);
        assert_eq!(counts, vec![1, 2, 3, 4]);
        assert_eq!(overflow, 1);
        let (_, all, _) = merged_hist(&runs, "latency_hist_us", None).unwrap();
        assert_eq!(all, vec![10, 2, 3, 4]);
        // No run of that clock, or no histogram at all: nothing to draw.
        assert!(merged_hist(&runs[1..2], "latency_hist_us", Some("realtime")).is_none());
        assert!(merged_hist(&runs, "step_hist_us", None).is_none());
    }
}
