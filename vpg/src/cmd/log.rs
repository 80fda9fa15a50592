//! `vpg log`: reading run logs. `info` says what a log holds and whether it is complete
//! (a run killed mid-write leaves a torn tail, reported with its offset); `export` writes
//! the per-cycle channels of every complete cycle as CSV.

use std::io::Write;
use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use serde_json::json;

use crate::cli::{CliError, GlobalArgs, print_json, read_input, write_atomic_with};

#[derive(Subcommand)]
pub enum LogCommand {
    /// Summarize a run log: records, channels, components, completeness, losses.
    Info(InfoArgs),
    /// Export the channels of every complete cycle.
    Export(ExportArgs),
}

#[derive(Args)]
pub struct InfoArgs {
    /// The log (`vpg rig run --log`).
    pub log: PathBuf,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Format {
    /// Comma-separated, one row per cycle, a header of channel names (SI units in names).
    Csv,
}

#[derive(Args)]
pub struct ExportArgs {
    /// The log (`vpg rig run --log`).
    pub log: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
    /// Output file.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: PathBuf,
    /// Also export the system modal coordinates (columns q0, q1, …).
    #[arg(long)]
    pub modes: bool,
}

pub fn run(cmd: LogCommand, g: &GlobalArgs) -> Result<(), CliError> {
    match cmd {
        LogCommand::Info(a) => info(a, g),
        LogCommand::Export(a) => export(a, g),
    }
}

fn load(path: &std::path::Path) -> Result<rt_core::log::ParsedLog, CliError> {
    let bytes = read_input(path)?;
    rt_core::log::parse(&bytes).map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

fn info(a: InfoArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let p = load(&a.log)?;
    let s = p.summary();
    let comps: Vec<serde_json::Value> = p
        .header
        .components
        .iter()
        .map(|(n, m)| json!({"name": n, "modes": m}))
        .collect();
    let torn = p
        .torn_at
        .as_ref()
        .map(|(off, why)| json!({"offset": off, "reason": why}));
    if g.json {
        print_json(&json!({
            "records": s.records,
            "channels": p.header.channels,
            "components": comps,
            "complete": s.complete,
            "dropped": s.dropped,
            "modes": p.header.modes,
            "events": s.events,
            "torn_tail": torn,
            "model": p.header.model,
            "tire": p.header.tire,
            "clock": p.header.clock,
            "seed": p.header.seed,
            "dt_s": p.header.dt_s,
            "speed_mps": p.header.speed_mps,
            "state": s.footer.as_ref().map(|f| f.3.clone()),
        }));
    } else {
        println!(
            "{}: {} records of {} channels, {} modal coordinates per cycle",
            a.log.display(),
            s.records,
            p.header.channels.len(),
            p.header.modes
        );
        println!(
            "  model {:?}, tire {}, clock {}, seed {}",
            p.header.model, p.header.tire, p.header.clock, p.header.seed
        );
        println!(
            "  complete: {}, dropped messages: {}, events: {}",
            s.complete, s.dropped, s.events
        );
        if let Some((off, why)) = &p.torn_at {
            println!("  torn tail at byte {off}: {why} (everything before it is intact)");
        }
        for (n, m) in &p.header.components {
            println!("  component {n}: {m} modes");
        }
    }
    Ok(())
}

fn export(a: ExportArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let p = load(&a.log)?;
    let rows = p.rows();
    let modal = if a.modes { p.modal_rows() } else { Vec::new() };
    if a.modes && p.header.modes == 0 {
        return Err(CliError::Input(format!(
            "{}: the log holds no modal coordinates (run without --no-modes)",
            a.log.display()
        )));
    }
    let Format::Csv = a.format;
    let n_modes = p.header.modes as usize;
    let mut written = 0usize;
    write_atomic_with(&a.output, |w| {
        let mut head = p.header.channels.join(",");
        if a.modes {
            for j in 0..n_modes {
                head.push_str(&format!(",q{j}"));
            }
        }
        writeln!(w, "cycle,{head}")?;
        let mut mi = 0;
        for (cycle, vals) in &rows {
            let q = if a.modes {
                while mi < modal.len() && modal[mi].0 < *cycle {
                    mi += 1;
                }
                match modal.get(mi) {
                    Some((c, q)) if c == cycle => Some(q),
                    // A cycle whose modal chunks were lost is left out of a modal export.
                    _ => continue,
                }
            } else {
                None
            };
            write!(w, "{cycle}")?;
            for v in vals {
                write!(w, ",{v}")?;
            }
            if let Some(q) = q {
                for v in q {
                    write!(w, ",{v}")?;
                }
            }
            writeln!(w)?;
            written += 1;
        }
        Ok(())
    })?;
    if g.json {
        print_json(
            &json!({"output": a.output.display().to_string(), "rows": written, "format": "csv", "complete": p.summary().complete}),
        );
    } else {
        println!("{}: {written} rows written", a.output.display());
    }
    Ok(())
}
