//! One logged rig run, assembled: the plant with its tire and speed, the rig's channel roles
//! and safety supervisor, the log header and logger, the 1 kHz executive, the logger's end.
//! `vpg rig run` and the campaign jobs both run through here, so a campaign's run is the
//! very run the CLI makes for the same inputs (and its log the same bytes).
//!
//! Two steps, so that a caller can open the bus between them (a plant that cannot be built
//! is refused before any bus is touched): [`prepare`] builds what needs no bus, then
//! [`Prepared::run`] runs it on an open [`RigConnection`] into a log writer.

use rt_core::exec::{self, ClockKind, ExecConfig, RunReport};
use rt_core::io::{ChannelRole, MAX_CHANNELS, OperatorCommand, Supervisor};
use rt_core::log::{ComponentIdentity, LogHeader, LogStats, Logger};
use rt_core::model::Model;
use rt_core::plant::{DT_S, DrivenAxle, Plant, PlantConfig, SpeedProfile};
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
}

/// A run ready to start: plant, channels and supervisor built.
pub struct Prepared<'m> {
    pub plant: Plant,
    pub plant_config: PlantConfig,
    pub supervisor: SafetySupervisor,
    pub channels: heapless::Vec<ChannelRole, MAX_CHANNELS>,
    model: &'m Model,
    spec: RunSpec,
}

/// The outcome of a run: the executive's report, the supervisor (its clip counts), and the
/// finished log writer with its statistics.
pub struct Finished<W> {
    pub report: RunReport,
    pub stats: LogStats,
    pub writer: W,
}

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
    })
}

impl Prepared<'_> {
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
        let model = self.model;
        let spec = &self.spec;
        if let RigConnection::Loopback(l) = conn {
            // The in-process rig carries the modelled car (as `vpg rig actuators --model`).
            l.rig.carry_model(model, &self.channels);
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
        let header = LogHeader {
            model: model.name.clone(),
            model_crc32,
            model_format_version: rt_core::model::FORMAT_VERSION,
            tire: spec.tire.as_str().into(),
            clock: spec.clock.as_str().into(),
            seed: spec.seed,
            dt_s: DT_S,
            speed_mps: spec.header_speed_mps,
            channels: names.clone(),
            modes: if spec.log_modes {
                modal_values as u32
            } else {
                0
            },
            components: ComponentIdentity::of_model(model),
            planned_cycles: spec.cycles,
            residual,
        };
        let per_cycle = names.len().div_ceil(rt_core::log::CHANNEL_CHUNK)
            + if spec.log_modes {
                modal_values.div_ceil(rt_core::log::MODAL_CHUNK)
            } else {
                0
            };
        // Two seconds of messages of queue: the logger can stall that long without a loss.
        let (logger, sink) = Logger::start(w, header, (per_cycle * 2000).clamp(4096, 1 << 22))
            .map_err(RunError::Log)?;
        let ops = crossbeam::queue::ArrayQueue::<OperatorCommand>::new(16);
        let ecfg = ExecConfig {
            clock: spec.clock,
            cycles: spec.cycles,
            log_modes: spec.log_modes,
            ..Default::default()
        };
        let sup: &mut dyn Supervisor = &mut self.supervisor;
        let report = exec::run(
            &mut self.plant,
            road,
            conn,
            sup,
            &sink,
            &ops,
            names.len(),
            &ecfg,
        );
        // The supervisor has parked every actuator (or the run ended): stop the nodes.
        conn.stop_nodes();
        let (writer, stats) = logger
            .finish(report.cycles, report.overruns, report.state.as_str())
            .map_err(RunError::Log)?;
        Ok(Finished {
            report,
            stats,
            writer,
        })
    }
}
