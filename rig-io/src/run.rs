//! One logged rig run, assembled: the plant with its tire and speed, the rig's channel roles
//! and safety supervisor, the log header and logger, the 1 kHz executive, the logger's end.
//! `vpg rig run` and the campaign jobs both run through here, so a campaign's run is the
//! very run the CLI makes for the same inputs (and its log the same bytes).
//!
//! Two steps, so that a caller can open the bus between them (a plant that cannot be built
//! is refused before any bus is touched): [`prepare`] builds what needs no bus, then
//! [`Prepared::run`] runs it on an open [`RigConnection`] into a log writer.

use rt_core::exec::{self, ClockKind, ExecConfig, LoopHooks};
use rt_core::io::{ChannelRole, MAX_CHANNELS, Supervisor};
use rt_core::log::{LogHeader, RunIdentity};
use rt_core::model::Model;
use rt_core::plant::{DrivenAxle, Plant, PlantConfig, SpeedProfile};
use rt_core::road::RoadGrid;
use rt_core::supervisor::SafetySupervisor;
use rt_core::tire::TireKind;

use crate::rig::RigConfig;
use crate::runtime::{RigConnection, RuntimeError};

/// What a run is: everything but the model, the road, the rig and the bus.
#[derive(Clone, Debug)]
pub struct RunSpec {
    pub tire: TireKind,
    pub speed: SpeedProfile,
    /// The speed recorded in the log header (the constant speed, or the profile's nominal).
    pub header_speed_mps: f64,
    pub start_u_m: f64,
    /// Plant sub-steps per 1 ms cycle.
    pub substeps: usize,
    pub driven: DrivenAxle,
    pub clock: ClockKind,
    /// Cycles of the run proper (duration × 1000).
    pub cycles: u64,
    /// Seed recorded with the run.
    pub seed: u64,
    /// Log the system modal coordinates (what stress recovery needs).
    pub log_modes: bool,
    /// Residual-flexibility cutoff (Hz) instead of the model's; `None`: the model's.
    pub dynamic_below_hz: Option<f64>,
}

/// A drive file played to the rig ([`play`]).
#[derive(Clone, Debug)]
pub struct PlaySpec {
    /// Per actuator, in the rig's actuator order: positions (m) at the rig's rate.
    pub drive: Vec<Vec<f64>>,
    pub repeats: u32,
    /// Ramp-in and ramp-out time (s).
    pub ramp_s: f64,
    pub clock: ClockKind,
    /// The tires of the vehicle on the pans (loopback; the actuator process has its own).
    pub tire: TireKind,
    pub seed: u64,
}

/// Where a drive breaks a rig limit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "drive channel {channel} ({actuator}), sample {sample} (t = {t_s:.3} s): {quantity} {value:.4} beyond the rig's limit {limit:.4}"
)]
pub struct DriveLimitError {
    pub channel: usize,
    pub actuator: String,
    pub sample: usize,
    pub t_s: f64,
    pub quantity: &'static str,
    pub value: f64,
    pub limit: f64,
}

/// Checks a drive (per actuator, at the rig's rate) against the rig's limits: travel about
/// neutral, velocity and acceleration by differences at the rig's period, as the
/// supervisor measures its setpoints. The first violation is returned.
pub fn check_drive_limits(rig: &RigConfig, drive: &[Vec<f64>]) -> Result<(), DriveLimitError> {
    let dt = rig.dt_s();
    for (c, (x, a)) in drive.iter().zip(&rig.actuators).enumerate() {
        let err = |k: usize, quantity, value: f64, limit| DriveLimitError {
            channel: c,
            actuator: a.name.clone(),
            sample: k,
            t_s: k as f64 * dt,
            quantity,
            value,
            limit,
        };
        for k in 0..x.len() {
            let d = x[k] - a.neutral_m;
            if d.is_nan() || d.abs() > a.stroke_m * (1.0 + 1e-9) {
                return Err(err(k, "position offset (m)", d, a.stroke_m));
            }
            if k >= 1 {
                let v = (x[k] - x[k - 1]) / dt;
                if v.abs() > a.max_velocity_mps * (1.0 + 1e-9) {
                    return Err(err(k, "velocity (m/s)", v, a.max_velocity_mps));
                }
            }
            if k >= 2 {
                let acc = (x[k] - 2.0 * x[k - 1] + x[k - 2]) / (dt * dt);
                if acc.abs() > a.max_acceleration_mps2 * (1.0 + 1e-9) {
                    return Err(err(k, "acceleration (m/s²)", acc, a.max_acceleration_mps2));
                }
            }
        }
    }
    Ok(())
}

/// Why a run could not be assembled or its log not written.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The rig cannot play this model (channels, supervisor limits).
    #[error(transparent)]
    Rig(#[from] RuntimeError),
    /// The plant refused the model (with the plant's message).
    #[error("{0}")]
    Plant(String),
    /// The log could not be started or finished.
    #[error("{0}")]
    Log(#[source] std::io::Error),
    /// The drive cannot be played (shape, values).
    #[error("drive: {0}")]
    Drive(#[from] rt_core::playback::PlaybackError),
    /// The drive breaks a rig limit.
    #[error(transparent)]
    DriveLimit(#[from] DriveLimitError),
}

/// A run ready to start: plant, channels and supervisor built.
pub struct Prepared<'m> {
    pub plant: Plant,
    pub plant_config: PlantConfig,
    pub supervisor: SafetySupervisor,
    pub channels: heapless::Vec<ChannelRole, MAX_CHANNELS>,
    model: &'m Model,
    spec: RunSpec,
    loop_hooks: Option<LoopHooks>,
}

/// The outcome of a run: the executive's report and the finished log writer with its
/// statistics.
pub type Finished<W> = exec::LoggedRun<W>;

/// Builds the plant of `model` on `road` for `rig`'s channels, and the rig's supervisor.
pub fn prepare<'m>(
    model: &'m Model,
    road: &RoadGrid,
    rig: &RigConfig,
    spec: &RunSpec,
) -> Result<Prepared<'m>, RunError> {
    // Channels: road rigs drive the wheel pans named like the wheels, hil rigs the named
    // damper with its measured force in the loop.
    let wheels: Vec<&str> = model.wheels.iter().map(|w| w.name.as_str()).collect();
    let dampers: Vec<&str> = model.dampers.iter().map(|d| d.name.as_str()).collect();
    let channels = crate::runtime::channel_roles(rig, &wheels, &dampers)?;
    let plant_config = PlantConfig {
        tire: spec.tire,
        speed: spec.speed.clone(),
        start_u_m: spec.start_u_m,
        lateral_offset_m: 0.0,
        channels: channels.clone(),
        substeps: spec.substeps,
        driven: spec.driven,
        dynamic_below_hz: spec.dynamic_below_hz,
        on_pans: false,
    };
    let plant =
        Plant::new(model, &plant_config, road).map_err(|e| RunError::Plant(e.to_string()))?;
    let supervisor = crate::runtime::supervisor_for(rig)?;
    Ok(Prepared {
        plant,
        plant_config,
        supervisor,
        channels,
        model,
        spec: spec.clone(),
        loop_hooks: None,
    })
}

impl Prepared<'_> {
    /// Functions the RT thread calls right before its first and after its last cycle
    /// ([`ExecConfig::loop_hooks`]: the allocation counters of the tests and the soak).
    pub fn set_loop_hooks(&mut self, hooks: LoopHooks) {
        self.loop_hooks = Some(hooks);
    }

    /// Runs the loop on `conn` (the loopback rig is given the modelled car to carry),
    /// logging every cycle into `w`. `model_crc32` names the model file in the log header.
    /// The connection's nodes are stopped at the end.
    pub fn run<W: std::io::Write + Send + 'static>(
        &mut self,
        road: &RoadGrid,
        conn: &mut RigConnection,
        model_crc32: u32,
        w: W,
    ) -> Result<Finished<W>, RunError> {
        let (header, ecfg) = self.begin(conn, model_crc32)?;
        let plant = &mut self.plant;
        run_logged(plant, road, conn, &mut self.supervisor, header, &ecfg, w)
    }

    /// [`Prepared::run`] with the rig's supervisor seen through `watch`: a wrapper that
    /// leaves every verdict to the rig's supervisor and only looks on (the soak's tap on
    /// each cycle's timing, the allocation test's negative control).
    pub fn run_watched<W: std::io::Write + Send + 'static>(
        &mut self,
        road: &RoadGrid,
        conn: &mut RigConnection,
        model_crc32: u32,
        w: W,
        watch: impl for<'s> FnOnce(&'s mut SafetySupervisor) -> Box<dyn Supervisor + 's>,
    ) -> Result<Finished<W>, RunError> {
        let (header, ecfg) = self.begin(conn, model_crc32)?;
        let mut supervisor = watch(&mut self.supervisor);
        run_logged(
            &mut self.plant,
            road,
            conn,
            &mut *supervisor,
            header,
            &ecfg,
            w,
        )
    }

    /// Gives the loopback rig the car to carry; the run's log header and loop configuration.
    fn begin(
        &mut self,
        conn: &mut RigConnection,
        model_crc32: u32,
    ) -> Result<(LogHeader, ExecConfig), RunError> {
        let model = self.model;
        let spec = &self.spec;
        if let RigConnection::Loopback(l) = conn {
            // The in-process rig carries the modelled car (as `vpg rig actuators --model`):
            // the whole car on the pans for vehicle specimens, a corner of it otherwise.
            l.rig
                .carry(model, &self.channels, spec.tire)
                .map_err(|e| RunError::Plant(e.to_string()))?;
        }
        let names = exec::channel_names(model, self.channels.len());
        // With modes above the cutoff, the modal record is the integrated coordinates and
        // the forces at the plant's rows (from which `vpg stress` adds the static part).
        let residual =
            rt_core::log::ResidualLayout::of_plant(&self.plant).filter(|_| spec.log_modes);
        let modal_values = match &residual {
            Some(r) => r.values(),
            None => model.n_modes(),
        };
        let header = LogHeader::for_run(
            Some((model, model_crc32)),
            RunIdentity {
                tire: spec.tire.as_str(),
                clock: spec.clock.as_str(),
                seed: spec.seed,
                speed_mps: spec.header_speed_mps,
                planned_cycles: spec.cycles,
            },
            names,
            if spec.log_modes {
                modal_values as u32
            } else {
                0
            },
            residual,
        );
        let ecfg = ExecConfig {
            clock: spec.clock,
            cycles: spec.cycles,
            log_modes: spec.log_modes,
            loop_hooks: self.loop_hooks,
            ..Default::default()
        };
        Ok((header, ecfg))
    }
}

/// The executive on `conn` with `controller`, logging into `w` under `header`
/// ([`exec::run_logged`]), the connection's nodes stopped once the loop has ended (the
/// supervisor has parked every actuator, or the run ended) and before the log's end is
/// written. Every run of this module ends here.
fn run_logged<W: std::io::Write + Send + 'static>(
    controller: &mut dyn exec::Controller,
    road: &RoadGrid,
    conn: &mut RigConnection,
    supervisor: &mut dyn Supervisor,
    header: LogHeader,
    ecfg: &ExecConfig,
    w: W,
) -> Result<Finished<W>, RunError> {
    let parts = exec::Loop {
        clock: &mut *ecfg.clock.clock(),
        controller,
        road,
        bus: conn,
        supervisor,
    };
    exec::run_logged(parts, header, ecfg, w, |conn| conn.stop_nodes()).map_err(RunError::Log)
}

/// Whether `spec` can be played on `rig`: a drive of one channel per actuator that the
/// player accepts (shape, values, repeats, ramp: [`RunError::Drive`]) and that keeps every
/// actuator's limits ([`RunError::DriveLimit`]). [`play`] checks it first; a caller checks
/// it too to refuse a bad drive before it opens a bus.
pub fn check_play(
    rig: &RigConfig,
    spec: &PlaySpec,
) -> Result<rt_core::playback::DrivePlayer, RunError> {
    use rt_core::playback::{DrivePlayer, PlaybackError};
    if spec.drive.len() != rig.actuators.len() {
        return Err(RunError::Drive(PlaybackError::Channels {
            got: spec.drive.len(),
            rig: rig.actuators.len(),
        }));
    }
    let neutral: Vec<f64> = rig.actuators.iter().map(|a| a.neutral_m).collect();
    let player = DrivePlayer::new(&spec.drive, &neutral, spec.repeats, spec.ramp_s)?;
    check_drive_limits(rig, &spec.drive)?;
    Ok(player)
}

/// Plays `spec.drive` to the rig on `conn` (ramp in, the drive `repeats` times, ramp out to
/// neutral) under the rig's supervisor, logging every cycle into `w`. `specimen`: the
/// vehicle standing on the pans of an in-process rig whose actuators carry a vehicle (for
/// SocketCAN the actuator process carries its own); it also names the log. A drive that
/// breaks a rig limit is refused before any setpoint is sent. The nodes are stopped at the
/// end.
pub fn play<W: std::io::Write + Send + 'static>(
    rig: &RigConfig,
    specimen: Option<(&Model, u32)>,
    spec: &PlaySpec,
    conn: &mut RigConnection,
    w: W,
) -> Result<(Finished<W>, rt_core::playback::DrivePlayer), RunError> {
    use rt_core::playback::DrivePlayer;
    let player = check_play(rig, spec)?;
    let mut supervisor = crate::runtime::supervisor_for(rig)?;
    if let (RigConnection::Loopback(l), Some((model, _))) = (&mut *conn, specimen)
        && l.rig.carries_vehicle_specimen()
    {
        l.rig
            .carry_vehicle(model, spec.tire)
            .map_err(|e| RunError::Plant(e.to_string()))?;
    }
    let corners: Vec<String> = rig.actuators.iter().map(|a| a.channel.clone()).collect();
    // The vehicle's body accelerometers, measured by the rig's DAQ after the corners.
    let body: Vec<String> = match specimen {
        Some((m, _))
            if rig
                .actuators
                .iter()
                .any(|a| a.specimen == crate::rig::SpecimenKind::Vehicle) =>
        {
            m.accelerometer_channels()
        }
        _ => Vec::new(),
    };
    // Their bytes in the DAQ frame count against the bus budget.
    crate::budget::check_budget_with_body(rig, body.len())
        .map_err(|e| RunError::Rig(RuntimeError::Budget(e)))?;
    conn.master_mut().set_body_sensors(body.len());
    let mut player = player.with_body_sensors(body.len());
    let names = DrivePlayer::channel_names_with_body(&corners, &body);
    let mut header = LogHeader::for_run(
        specimen,
        RunIdentity {
            tire: spec.tire.as_str(),
            clock: spec.clock.as_str(),
            seed: spec.seed,
            speed_mps: 0.0,
            planned_cycles: player.total_cycles(),
        },
        names,
        0,
        None,
    );
    if specimen.is_none() {
        header.model = "drive playback".into();
    }
    let ecfg = ExecConfig {
        clock: spec.clock,
        cycles: player.total_cycles(),
        log_modes: false,
        ..Default::default()
    };
    // The player ignores the road; the executive's signature wants one.
    let flat = [0.0f32; 2];
    let road = RoadGrid::track(0.0, 1.0, &flat).map_err(|e| RunError::Plant(e.to_string()))?;
    let finished = run_logged(&mut player, &road, conn, &mut supervisor, header, &ecfg, w)?;
    Ok((finished, player))
}

/// What [`off_road`] reads of a run's arguments.
pub struct OffRoad<'a> {
    pub road: &'a std::path::Path,
    pub start_m: f64,
    pub speed_kmh: f64,
    pub speed_profile: Option<&'a std::path::Path>,
}

/// Why the run would leave the road, with the numbers, or `None` when it stays on it: the
/// vehicle reference starts on the road (`--start-m` within its u range) and every wheel
/// centre is still on it when the run proper ends (start + the distance the speed covers
/// in the duration, plus the wheel's position ahead of the reference). Beyond its ends the
/// road is held flat at its edge heights, which would dilute damage and statistics.
pub fn off_road(
    a: &OffRoad,
    model: &Model,
    road: &RoadGrid,
    speed: &SpeedProfile,
    duration_s: f64,
) -> Option<String> {
    let (u0, u1) = (road.u0_m, road.u_end_m());
    let distance_m = speed.distance_m(duration_s);
    let ahead_m = model.wheels.iter().map(|w| w.x_m).fold(0.0, f64::max);
    let reach_m = a.start_m + distance_m + ahead_m;
    let road_s = format!(
        "--road {}: the road covers u = {u0:.3} .. {u1:.3} m ({:.3} m)",
        a.road.display(),
        u1 - u0
    );
    if !(u0..=u1).contains(&a.start_m) {
        return Some(format!(
            "{road_s}, and the run starts off it at --start-m {:.3} m",
            a.start_m
        ));
    }
    if reach_m > u1 {
        let speed_s = match &a.speed_profile {
            Some(p) => format!("the speed profile {}", p.display()),
            None => format!("{} km/h", a.speed_kmh),
        };
        let fits = match &a.speed_profile {
            None if a.speed_kmh > 0.0 => format!(
                "; at most {:.3} s fit",
                (u1 - a.start_m - ahead_m).max(0.0) / (a.speed_kmh / 3.6)
            ),
            _ => String::new(),
        };
        return Some(format!(
            "{road_s}; the run starts at --start-m {:.3} m and covers {distance_m:.3} m ({duration_s} s at {speed_s}{fits}), so the front wheels, {ahead_m:.3} m ahead of the reference, reach u = {reach_m:.3} m, {:.3} m beyond the road's end",
            a.start_m,
            reach_m - u1
        ));
    }
    None
}

/// A speed profile file that cannot be read or makes no profile; the message names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SpeedProfileError(pub String);

/// Reads a `t_s,v_mps` CSV (optional header, `#` comments) into a speed profile.
pub fn read_speed_profile(path: &std::path::Path) -> Result<SpeedProfile, SpeedProfileError> {
    let name = path.display();
    let bytes =
        std::fs::read(path).map_err(|e| SpeedProfileError(format!("{name}: cannot read: {e}")))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| SpeedProfileError(format!("{name}: not UTF-8 text")))?;
    let mut pts = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if pts.is_empty() && line.starts_with(|c: char| c.is_ascii_alphabetic()) {
            continue;
        }
        let mut it = line.split(',').map(str::trim);
        let mut num = |col: &str| -> Result<f64, SpeedProfileError> {
            let s = it.next().unwrap_or("");
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    SpeedProfileError(format!(
                        "{name}: line {}: {col} = {s:?}: a finite number expected",
                        i + 1
                    ))
                })
        };
        let t = num("t_s")?;
        let v = num("v_mps")?;
        if !(0.0..=120.0).contains(&v) {
            return Err(SpeedProfileError(format!(
                "{name}: line {}: v_mps = {v}: 0..120 m/s expected",
                i + 1
            )));
        }
        pts.push((t, v));
    }
    SpeedProfile::from_points(&pts).ok_or_else(|| {
        SpeedProfileError(format!(
            "{name}: 1..=64 points with strictly ascending t_s expected, got {}",
            pts.len()
        ))
    })
}
