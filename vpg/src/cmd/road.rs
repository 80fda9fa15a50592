//! `vpg road`: make virtual copies of proving-ground roads (`generate`), check them against
//! ISO 8608 (`psd`), and turn them into 4-poster rig drive files (`drive`).

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand, ValueEnum};
use profiles::crg::Encoding;
use profiles::moving_average::KernelShape;
use profiles::spectrum::{ISO_BAND_CYCLES_PER_M, IsoClass};
use profiles::{Grid, Model, Surface, psd};
use serde_json::json;

use crate::cli::{CliError, GlobalArgs, print_json, refuse_output_over_input, write_atomic};

#[derive(Subcommand)]
pub enum RoadCommand {
    /// Generate a road surface (stochastic, Belgian block or obstacle) as OpenCRG or CSV.
    ///
    /// Stochastic models follow chapter 4 of the seed thesis with its parameters as defaults
    /// (Table 4.1 for the hybrid model, Table 4.4 for the Belgian road). The variance of a
    /// generated profile equals the integral of its target spectrum over the band.
    Generate(GenerateArgs),
    /// Displacement PSD of a road's long section, ISO 8608 fit of waviness and level, class.
    Psd(PsdArgs),
    /// Tune a campaign event's hybrid road until a component's damage matches a target
    /// damage index, seeds averaged: `--search p` (irregularity, the default), `class`
    /// (roughness as a continuous class level, A = 0 ... H = 7) or `p,class` (both, to the
    /// damage and the stress sd a gauge at --node measured: one damage alone is met by a
    /// whole curve of p and roughness). 1-D: bounded secant march from the start, then
    /// regula falsi in the first bracket; 2-D: Newton with a Broyden-updated Jacobian.
    Calibrate(crate::cmd::campaign::CalibrateArgs),
    /// Four-poster drive file (FL FR RL RR wheel-pan displacement, m) from a road.
    ///
    /// The left wheels run at v = +track/2, the right at -track/2; the rear channels are the
    /// front delayed by wheelbase/speed. The road is anti-aliased and resampled to the rig
    /// rate, centred, optionally high-passed, and tapered in and out. Every channel is
    /// checked against its actuator's limits (the --rig TOML's, or the default rig's): a
    /// drive that breaks one is refused (exit 1, nothing written) with the worst sample of
    /// each, unless --allow-violations writes it with the violations in its header.
    Drive(DriveArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RpcData {
    /// IEEE float32 samples.
    Float,
    /// int16 samples with a per-channel scale (full scale 32752).
    Int16,
}

#[derive(Args)]
pub struct DriveArgs {
    /// Road file (.crg or .csv; a CSV track drives both sides alike).
    pub file: PathBuf,
    /// Vehicle speed (km/h).
    #[arg(long)]
    pub speed_kmh: f64,
    /// Wheelbase (m): the rear channels lag the front by wheelbase/speed.
    #[arg(long)]
    pub wheelbase: f64,
    /// Track width (m): wheels at v = ±track/2.
    #[arg(long)]
    pub track: f64,
    /// Rig sample rate (Hz).
    #[arg(long)]
    pub rate: f64,
    /// Output: .rsp/.rpc (RPC III, TIME_TYPE DRIVE) or .csv (t_s,FL,FR,RL,RR).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Cosine taper in and out (s).
    #[arg(long, default_value_t = 1.0)]
    pub taper_s: f64,
    /// High-pass corner (Hz) to remove long waves that exceed the stroke.
    #[arg(long)]
    pub highpass_hz: Option<f64>,
    /// When the stroke is exceeded, raise the high-pass corner until it is not.
    #[arg(long)]
    pub fit_stroke: bool,
    /// Tire free radius (m): filter the road through the tandem elliptical cam envelope.
    #[arg(long)]
    pub envelope_radius: Option<f64>,
    /// Contact patch half-length (m) for the envelope's cam spacing.
    #[arg(long, default_value_t = 0.08)]
    pub contact_half_length: f64,
    /// Rig TOML whose actuators' limits (stroke_m, max_velocity_mps, max_acceleration_mps2
    /// of the actuator playing each channel) the drive must keep. Default: the embedded
    /// default rig (rigs/road-4poster.toml: ±0.125 m, 1.2 m/s, 80 m/s²), the same limits
    /// `vpg rig run` uses.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// Actuator stroke (m, total: the drive must stay within ±stroke/2), overriding the
    /// rig's for every channel.
    #[arg(long)]
    pub stroke: Option<f64>,
    /// Actuator velocity limit (m/s), overriding the rig's for every channel.
    #[arg(long)]
    pub max_velocity: Option<f64>,
    /// Actuator acceleration limit (m/s²), overriding the rig's for every channel.
    #[arg(long)]
    pub max_acceleration: Option<f64>,
    /// Sample type of an RPC III file.
    #[arg(long, value_enum, default_value = "float")]
    pub rpc_data: RpcData,
    /// Write a drive that breaks a rig limit anyway, with the violations (worst sample of
    /// each) in the file's header: RPC III header records DRIVE_LIMIT_VIOLATION_n, CSV
    /// `#` comment lines.
    #[arg(long)]
    pub allow_violations: bool,
    /// Refusing a drive beyond the rig's limits is the default now; kept for old scripts.
    #[arg(long, hide = true, conflicts_with = "allow_violations")]
    pub strict: bool,
    /// Read the road as stored even when its values are beyond any road (|z| > 10 m).
    #[arg(long)]
    pub no_sanity: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RoadModel {
    /// Gaussian road with the ISO 8608 one-slope spectrum (eq. 4.4, w = 2).
    Iso,
    /// Gaussian moving average with the asymmetric Matérn kernel (two-slope BSI or Matérn).
    Gaussian,
    /// Laplace moving average (eqs. 4.17-4.20); --laplace-block > dx: non-homogeneous Laplace.
    Lma,
    /// Hybrid Gaussian + LMA road (eqs. 4.21-4.22, Table 4.1).
    Hybrid,
    /// Hybrid multi-variate road: long sections with a lateral coherence (section 4.6.1.2).
    #[value(name = "hybrid-3d")]
    Hybrid3d,
    /// Belgian block road (section 4.6.2, Table 4.4).
    Belgian,
    /// Series of potholes (660 mm × 70 mm, three).
    Pothole,
    /// Curb: a 90 mm step.
    Curb,
    /// Trapezoid bump.
    Bump,
    /// Rectangular cleat.
    Cleat,
    /// Sinusoidal washboard, in phase or out of phase across the road.
    Washboard,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SpectrumKind {
    /// BSI two-slope, eq. 4.6 (C·Ω^-w1 below 2π·0.2 rad/m, C·Ω^-w2 above).
    Bsi,
    /// MIRA two-slope, eq. 4.5 (reference 2π·0.2 rad/m; level from --roughness-m3).
    Mira,
    /// Modified Matérn, eq. 4.9.
    Matern,
    /// ISO 8608 one-slope, eq. 4.2 (waviness from --waviness).
    Iso,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CrgFormat {
    Krbi,
    Kdbi,
    Lrfi,
    Ldfi,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Phase {
    /// Both sides of the road in phase.
    In,
    /// The left half shifted by --phase-shift-rad (default π/2).
    Out,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CoherenceKind {
    /// Kamash & Robson isotropic surface: ρ = 2(Ωb/2)^(w/2) K_(w/2)(Ωb)/Γ(w/2).
    Isotropic,
    /// The thesis's layers (Table 4.3): constant coherence C_m/C.
    Layered,
}

#[derive(Args)]
pub struct GenerateArgs {
    /// Road model.
    #[arg(value_enum)]
    pub model: RoadModel,
    /// Output file: .crg (OpenCRG) or .csv (centre long section, columns u_m,z_m).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// OpenCRG data encoding for .crg output.
    #[arg(long, value_enum, default_value = "krbi")]
    pub crg_format: CrgFormat,
    /// ISO 8608 road class A..H (roughness C of Table 4.2 at Ω0 = 1 rad/m).
    #[arg(long, default_value = "C")]
    pub class: String,
    /// Roughness C = Gd(Ω0 = 1 rad/m) in m³, overriding --class.
    #[arg(long)]
    pub roughness_m3: Option<f64>,
    /// Road length (m). Default: 500 (stochastic), 200 (hybrid-3d), 50 (belgian), 30 (obstacles).
    #[arg(long)]
    pub length: Option<f64>,
    /// Road width (m).
    #[arg(long, default_value_t = 3.0)]
    pub width: f64,
    /// Sampling step along the road (m); Table 4.1: 0.01.
    #[arg(long, default_value_t = 0.01)]
    pub dx: f64,
    /// Spacing of long sections across the road (m). Default: 0.1 (belgian: dx).
    #[arg(long)]
    pub dv: Option<f64>,
    /// Seed of the random generator (same inputs and seed: same bytes).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Spectrum of the gaussian, lma and hybrid models.
    #[arg(long, value_enum, default_value = "bsi")]
    pub spectrum: SpectrumKind,
    /// Waviness w1 (long waves). Default: 2.6 (Table 4.1), hybrid-3d 2.9, belgian 1.5.
    #[arg(long)]
    pub w1: Option<f64>,
    /// Waviness w2 (short waves). Default: 2.1 (Table 4.1), hybrid-3d 2.3, belgian 3.
    #[arg(long)]
    pub w2: Option<f64>,
    /// Waviness of the one-slope spectrum (iso model, --spectrum iso).
    #[arg(long, default_value_t = 2.0)]
    pub waviness: f64,
    /// Corner c of the Matérn spectrum (eq. 4.9).
    #[arg(long, default_value_t = 0.1)]
    pub matern_c: f64,
    /// Kernel symmetry q in [0.5, 1]: 0.5 symmetric, 1 one-sided (Table 4.1: 0.7).
    #[arg(long, default_value_t = 0.7)]
    pub q: f64,
    /// Driving direction L_r of the kernel: 1 or -1 (Table 4.1: -1).
    #[arg(long, default_value_t = -1.0, allow_negative_numbers = true)]
    pub lr: f64,
    /// Corner c~ of the kernel's phase factor (Table 4.1: 10).
    #[arg(long, default_value_t = 10.0)]
    pub c_tilde: f64,
    /// Excess kurtosis k_e of the Laplace part (Table 4.1: 3.1).
    #[arg(long, default_value_t = 3.1)]
    pub kurtosis: f64,
    /// Irregularity parameter p in [0, 1] (Table 4.1: 0.6; belgian 0.8): 1 Gaussian, 0 LMA.
    #[arg(long)]
    pub p: Option<f64>,
    /// Block length L0 of the non-homogeneous Laplace model (m); default dx (the LMA).
    #[arg(long)]
    pub laplace_block: Option<f64>,
    /// Lateral coherence of the hybrid-3d road.
    #[arg(long, value_enum, default_value = "isotropic")]
    pub coherence: CoherenceKind,
    /// Obstacle height (m): curb 0.09, bump 0.075, cleat 0.02.
    #[arg(long)]
    pub height: Option<f64>,
    /// Pothole depth (m), default 0.07; Belgian joint depth, default 0.04.
    #[arg(long)]
    pub depth: Option<f64>,
    /// Obstacle length along the road (m): pothole 0.66, bump top 0.5, cleat 0.05, curb to end.
    #[arg(long)]
    pub obstacle_length: Option<f64>,
    /// Start of the (first) obstacle along the road (m).
    #[arg(long, default_value_t = 10.0)]
    pub position: f64,
    /// Number of potholes in the series.
    #[arg(long, default_value_t = 3)]
    pub count: usize,
    /// Distance between pothole starts (m).
    #[arg(long, default_value_t = 5.0)]
    pub spacing: f64,
    /// Length of each ramp of the bump (m).
    #[arg(long, default_value_t = 0.3)]
    pub ramp_length: f64,
    /// Washboard amplitude (m).
    #[arg(long, default_value_t = 0.02)]
    pub amplitude: f64,
    /// Washboard wavelength (m).
    #[arg(long, default_value_t = 1.0)]
    pub wavelength: f64,
    /// Washboard phase across the road.
    #[arg(long, value_enum, default_value = "in")]
    pub phase: Phase,
    /// Phase shift of the left half of an out-of-phase washboard (rad).
    #[arg(long, default_value_t = std::f64::consts::FRAC_PI_2)]
    pub phase_shift_rad: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PsdMethod {
    /// Welch: Hann-windowed, 50 % overlapping segments of --segment-m.
    Welch,
    /// Eq. 4.1: the raw periodogram of the whole section.
    Periodogram,
}

#[derive(Args)]
pub struct PsdArgs {
    /// Road file (.crg or .csv).
    pub file: PathBuf,
    /// Lateral position of the long section to analyse (m, + left); nearest section.
    #[arg(long = "v", default_value_t = 0.0, allow_negative_numbers = true)]
    pub v: f64,
    /// Draw the PSD over the ISO class bands as a PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// PSD estimate reported in psd_m3 (the ISO fit always uses the periodogram).
    #[arg(long, value_enum, default_value = "welch")]
    pub method: PsdMethod,
    /// Welch segment length (m); clipped to the section length.
    #[arg(long, default_value_t = 200.0)]
    pub segment_m: f64,
    /// Read the road as stored even when its values are beyond any road (|z| > 10 m).
    #[arg(long)]
    pub no_sanity: bool,
}

pub fn run(cmd: RoadCommand, g: &GlobalArgs) -> Result<(), CliError> {
    match cmd {
        RoadCommand::Generate(a) => generate(a, g),
        RoadCommand::Psd(a) => psd_cmd(a, g),
        RoadCommand::Calibrate(a) => crate::cmd::campaign::calibrate(a, g),
        RoadCommand::Drive(a) => drive_cmd(a, g),
    }
}

fn usage(msg: impl Into<String>) -> CliError {
    CliError::Usage(msg.into())
}

fn model_of(a: &GenerateArgs) -> Result<(Model, Grid), CliError> {
    use profiles::preset::{LateralCoherence, Preset, PresetParams, SpectrumShape};
    let class = IsoClass::parse(&a.class)
        .ok_or_else(|| usage(format!("--class: expected A..H, got {:?}", a.class)))?;
    let shape = KernelShape {
        q: a.q,
        l_r: a.lr,
        c_tilde: a.c_tilde,
        omega0_rad_per_m: 1.0,
    };
    shape.validate().map_err(|e| usage(e.to_string()))?;
    let preset = match a.model {
        RoadModel::Iso => Preset::Iso,
        RoadModel::Gaussian => Preset::Gaussian,
        RoadModel::Lma => Preset::Lma,
        RoadModel::Hybrid => Preset::Hybrid,
        RoadModel::Hybrid3d => Preset::Hybrid3d,
        RoadModel::Belgian => Preset::Belgian,
        RoadModel::Pothole => Preset::Pothole,
        RoadModel::Curb => Preset::Curb,
        RoadModel::Bump => Preset::Bump,
        RoadModel::Cleat => Preset::Cleat,
        RoadModel::Washboard => Preset::Washboard,
    };
    let params = PresetParams {
        class,
        roughness_m3: a.roughness_m3,
        length_m: a.length,
        width_m: a.width,
        dx_m: a.dx,
        dv_m: a.dv,
        spectrum: match a.spectrum {
            SpectrumKind::Bsi => SpectrumShape::Bsi,
            SpectrumKind::Mira => SpectrumShape::Mira,
            SpectrumKind::Matern => SpectrumShape::Matern,
            SpectrumKind::Iso => SpectrumShape::Iso,
        },
        w1: a.w1,
        w2: a.w2,
        waviness: a.waviness,
        matern_c: a.matern_c,
        shape,
        excess_kurtosis: a.kurtosis,
        p: a.p,
        laplace_block_m: a.laplace_block,
        coherence: match a.coherence {
            CoherenceKind::Isotropic => LateralCoherence::Isotropic,
            CoherenceKind::Layered => LateralCoherence::Layered,
        },
        height_m: a.height,
        depth_m: a.depth,
        obstacle_length_m: a.obstacle_length,
        position_m: a.position,
        count: a.count,
        spacing_m: a.spacing,
        ramp_length_m: a.ramp_length,
        amplitude_m: a.amplitude,
        wavelength_m: a.wavelength,
        out_of_phase: a.phase == Phase::Out,
        phase_shift_rad: a.phase_shift_rad,
    };
    Ok(profiles::preset::model(preset, &params))
}

fn encoding(f: CrgFormat) -> Encoding {
    match f {
        CrgFormat::Krbi => Encoding::Krbi,
        CrgFormat::Kdbi => Encoding::Kdbi,
        CrgFormat::Lrfi => Encoding::Lrfi,
        CrgFormat::Ldfi => Encoding::Ldfi,
    }
}

fn generate(a: GenerateArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let fmt = profiles::road_file::format_of(&a.output).ok_or_else(|| {
        usage(format!(
            "{}: output must end in .crg or .csv",
            a.output.display()
        ))
    })?;
    let (model, grid) = model_of(&a)?;
    let surface = profiles::generate(&model, &grid, a.seed).map_err(|e| usage(e.to_string()))?;
    let model_name = a
        .model
        .to_possible_value()
        .map(|v| v.get_name().to_string());
    let comment = format!(
        "vpg road generate {} seed {}\nlength {} m, width {} m, dx {} m",
        model_name.as_deref().unwrap_or("?"),
        a.seed,
        grid.length_m,
        grid.width_m,
        grid.dx_m
    );
    let bytes =
        profiles::road_file::encode_road(&surface, &a.output, encoding(a.crg_format), &comment)
            .map_err(|e| usage(e.to_string()))?;
    write_atomic(&a.output, &bytes)?;
    let centre = surface.long_section(surface.nearest_section(0.0));
    let rms = psd::variance(&centre).sqrt();
    let (zmin, zmax) = surface
        .z_m
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(*z), hi.max(*z))
        });
    if g.json {
        print_json(&json!({
            "file": a.output.display().to_string(),
            "model": model_name,
            "format": if fmt == profiles::road_file::RoadFormat::Crg { encoding(a.crg_format).name() } else { "CSV" },
            "seed": a.seed,
            "nu": surface.nu,
            "nv": surface.nv(),
            "du_m": surface.du_m,
            "length_m": surface.u_end_m() - surface.u0_m,
            "v_min_m": surface.v_m[0],
            "v_max_m": surface.v_m[surface.nv() - 1],
            "rms_m": rms,
            "z_min_m": zmin,
            "z_max_m": zmax,
        }));
    } else if !g.quiet {
        println!(
            "wrote {}: {} road, {} × {} nodes, {:.2} m long, v {:+.2}..{:+.2} m, centre rms {:.2} mm, z {:.1}..{:.1} mm",
            a.output.display(),
            model_name.as_deref().unwrap_or("?"),
            surface.nu,
            surface.nv(),
            surface.u_end_m() - surface.u0_m,
            surface.v_m[0],
            surface.v_m[surface.nv() - 1],
            rms * 1e3,
            zmin * 1e3,
            zmax * 1e3
        );
    }
    Ok(())
}

/// How the road-reading commands read a road: with the sanity check unless `--no-sanity`.
pub fn read_options(no_sanity: bool) -> profiles::crg::ReadOptions {
    profiles::crg::ReadOptions { sanity: !no_sanity }
}

/// Reads a road and returns the long section nearest `v` (missing values filled).
pub fn section(
    path: &Path,
    v: f64,
    opts: profiles::crg::ReadOptions,
) -> Result<(Surface, usize, Vec<f64>), CliError> {
    let mut s = profiles::road_file::read_road_with(path, opts)
        .map_err(|e| CliError::Input(e.to_string()))?;
    s.fill_missing();
    let iv = s.nearest_section(v);
    let z = s.long_section(iv);
    Ok((s, iv, z))
}

fn psd_cmd(a: PsdArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if let Some(plot) = &a.plot {
        refuse_output_over_input(&[("road", &a.file)], &[("--plot", plot)])?;
    }
    if !(a.segment_m.is_finite() && a.segment_m > 0.0) {
        return Err(usage(format!(
            "--segment-m must be > 0, got {}",
            a.segment_m
        )));
    }
    let (s, iv, z) = section(&a.file, a.v, read_options(a.no_sanity))?;
    let dx = s.du_m;
    let estimator = match a.method {
        PsdMethod::Periodogram => psd::Estimator::Periodogram,
        PsdMethod::Welch => psd::Estimator::Welch {
            segment_m: a.segment_m,
        },
    };
    let an = psd::analyse(&z, dx, estimator)
        .map_err(|e| CliError::Input(format!("{}: {e}", a.file.display())))?;
    let (est, fit, flat, stochastic) = (&an.estimate, &an.fit, an.flat_share, an.stochastic);
    let class = an.iso_class().map(|c| c.letter().to_string());
    let not_random = an.not_random_note();
    if let Some(p) = &a.plot {
        let file = a
            .file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let title = match &class {
            Some(c) => format!(
                "{file} (v = {:+.2} m): ISO class {c}, w = {:.2}",
                s.v_m[iv], fit.waviness_w
            ),
            None => format!(
                "{file} (v = {:+.2} m): not a random road, no ISO class",
                s.v_m[iv]
            ),
        };
        offline::report::psd::plot_psd(
            p,
            &offline::report::psd::PsdPlot {
                title: &title,
                n_cycles_per_m: &est.n_cycles_per_m,
                psd_m3: &est.gd_m3,
                fit: Some((
                    fit.gd_n0_m3,
                    fit.waviness_w,
                    ISO_BAND_CYCLES_PER_M.0,
                    ISO_BAND_CYCLES_PER_M.1,
                )),
                estimator: &an.estimator,
            },
        )
        .map_err(|e| CliError::Failed(format!("{}: {e}", p.display())))?;
    }
    let (kurt, rms) = (an.kurtosis, an.rms_m);
    if g.json {
        print_json(&json!({
            "file": a.file.display().to_string(),
            "v_m": s.v_m[iv],
            "dx_m": dx,
            "samples": z.len(),
            "method": match a.method { PsdMethod::Welch => "welch", PsdMethod::Periodogram => "periodogram" },
            "n_cycles_per_m": est.n_cycles_per_m,
            "psd_m3": est.gd_m3,
            "waviness_w": fit.waviness_w,
            "gd_n0_m3": fit.gd_n0_m3,
            "gd_omega0_m3": fit.gd_omega0_m3,
            "iso_class": class,
            "stochastic": stochastic,
            "flat_share": flat,
            "note": (!stochastic).then_some(&not_random),
            "fit_bands": fit.bands,
            "rms_m": rms,
            "kurtosis": kurt,
            "excess_kurtosis": kurt - 3.0,
            "plot": a.plot.as_ref().map(|p| p.display().to_string()),
        }));
    } else if !g.quiet {
        println!(
            "{} at v = {:+.3} m ({} samples, dx {} m)",
            a.file.display(),
            s.v_m[iv],
            z.len(),
            dx
        );
        println!(
            "  ISO 8608 fit over 0.011-2.83 cycles/m ({} third-octave bands): w = {:.3}, Gd(n0 = 0.1) = {:.4e} m³, Gd(Ω0 = 1) = {:.4e} m³ -> {}",
            fit.bands,
            fit.waviness_w,
            fit.gd_n0_m3,
            fit.gd_omega0_m3,
            class
                .as_ref()
                .map_or_else(|| "no class".to_string(), |c| format!("class {c}"))
        );
        if !stochastic {
            println!("  {not_random}");
        }
        println!(
            "  rms {:.3} mm, kurtosis {:.3} (excess {:+.3})",
            rms * 1e3,
            kurt,
            kurt - 3.0
        );
        if let Some(p) = &a.plot {
            println!("  plot: {}", p.display());
        }
    }
    Ok(())
}

/// The limits of the actuators playing FL FR RL RR on `rig` (the embedded default rig when
/// `None`): the one set of limits the rig itself enforces.
pub fn rig_channel_limits(rig: Option<&Path>) -> Result<[profiles::drive::RigLimits; 4], CliError> {
    use profiles::drive::{CHANNELS, RigLimits};
    let cfg = rig_io::rig::RigConfig::load(rig).map_err(|e| CliError::Input(e.to_string()))?;
    let name = rig.map_or("<default rig>".to_string(), |p| p.display().to_string());
    let mut out = [RigLimits {
        travel_m: 0.0,
        velocity_mps: 0.0,
        acceleration_mps2: 0.0,
    }; 4];
    for (o, c) in out.iter_mut().zip(CHANNELS) {
        let a = cfg
            .actuators
            .iter()
            .find(|a| a.channel == c)
            .ok_or_else(|| {
                CliError::Input(format!(
                    "{name}: no actuator plays channel {c} (a drive file needs FL, FR, RL and RR)"
                ))
            })?;
        *o = RigLimits {
            travel_m: a.stroke_m,
            velocity_mps: a.max_velocity_mps,
            acceleration_mps2: a.max_acceleration_mps2,
        };
    }
    Ok(out)
}

fn drive_cmd(a: DriveArgs, g: &GlobalArgs) -> Result<(), CliError> {
    // `road drive` now reads a rig file too (`files`): neither input may be the output.
    let mut inputs: Vec<crate::cli::NamedPath> = vec![("road", &a.file)];
    inputs.extend(a.rig.as_deref().map(|p| ("--rig", p)));
    refuse_output_over_input(&inputs, &[("-o", &a.output)])?;
    use profiles::drive::{self, CHANNELS, DriveParams, Envelope};
    use profiles::rpc3;
    let ext = a
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    if !matches!(ext.as_str(), "rsp" | "rpc" | "csv") {
        return Err(usage(format!(
            "{}: output must end in .rsp, .rpc or .csv",
            a.output.display()
        )));
    }
    let mut limits = rig_channel_limits(a.rig.as_deref())?;
    for l in &mut limits {
        if let Some(s) = a.stroke {
            l.travel_m = 0.5 * s;
        }
        if let Some(v) = a.max_velocity {
            l.velocity_mps = v;
        }
        if let Some(x) = a.max_acceleration {
            l.acceleration_mps2 = x;
        }
    }
    let surface = profiles::road_file::load_road_with(&a.file, read_options(a.no_sanity))
        .map_err(|e| CliError::Input(e.to_string()))?;
    let p = DriveParams {
        speed_mps: a.speed_kmh / 3.6,
        wheelbase_m: a.wheelbase,
        track_m: a.track,
        rate_hz: a.rate,
        taper_s: a.taper_s,
        highpass_hz: a.highpass_hz,
        fit_stroke: a.fit_stroke,
        envelope: a.envelope_radius.map(|r| Envelope {
            radius_m: r,
            contact_half_length_m: a.contact_half_length,
        }),
        limits,
    };
    let d = drive::drive(&surface, &p).map_err(|e| usage(e.to_string()))?;
    let samples = d.samples();
    let write = d.violations.is_empty() || a.allow_violations;
    let report = |written: bool| {
        let peaks: serde_json::Map<String, serde_json::Value> = CHANNELS
            .iter()
            .zip(&d.peaks)
            .map(|(c, p)| {
                (
                    c.to_string(),
                    json!({
                        "displacement_m": p.displacement_m,
                        "velocity_mps": p.velocity_mps,
                        "acceleration_mps2": p.acceleration_mps2,
                    }),
                )
            })
            .collect();
        let limits: serde_json::Map<String, serde_json::Value> = CHANNELS
            .iter()
            .zip(&p.limits)
            .map(|(c, l)| (c.to_string(), json!(l)))
            .collect();
        json!({
            "file": a.output.display().to_string(),
            "written": written,
            "channels": CHANNELS,
            "samples": samples,
            "dt_s": d.dt_s,
            "duration_s": (samples - 1) as f64 * d.dt_s,
            "peaks": peaks,
            "violations": d.violations,
            "highpass_hz": d.highpass_hz,
            "limits": limits,
            "rig": a.rig.as_ref().map_or("<default rig>".to_string(), |r| r.display().to_string()),
        })
    };
    if !write {
        if g.json {
            print_json(&report(false));
        }
        let list: Vec<String> = d.violations.iter().map(|v| format!("  {v}")).collect();
        return Err(CliError::Failed(format!(
            "{}: the drive breaks the rig's limits ({} violation(s), worst sample of each):\n{}\nno drive file written (--allow-violations writes it, flagged in its header)",
            a.file.display(),
            d.violations.len(),
            list.join("\n")
        )));
    }
    let bytes = if ext == "csv" {
        d.to_csv().into_bytes()
    } else {
        let dtype = match a.rpc_data {
            RpcData::Float => rpc3::DataType::FloatingPoint,
            RpcData::Int16 => rpc3::DataType::ShortInteger,
        };
        d.to_rpc3(dtype).map_err(|e| usage(e.to_string()))?
    };
    write_atomic(&a.output, &bytes)?;
    if g.json {
        print_json(&report(true));
    } else {
        if !g.quiet {
            println!(
                "wrote {}: 4 channels (FL FR RL RR), {samples} samples at {} Hz ({:.2} s)",
                a.output.display(),
                a.rate,
                (samples - 1) as f64 * d.dt_s
            );
            if let Some(fc) = d.highpass_hz {
                println!("  high-pass at {fc:.3} Hz");
            }
            for (c, p) in CHANNELS.iter().zip(&d.peaks) {
                println!(
                    "  {c}: peak {:.2} mm, {:.3} m/s, {:.1} m/s²",
                    p.displacement_m * 1e3,
                    p.velocity_mps,
                    p.acceleration_mps2
                );
            }
        }
    }
    for v in &d.violations {
        eprintln!("vpg: warning: rig limit broken, written with --allow-violations: {v}");
    }
    Ok(())
}
