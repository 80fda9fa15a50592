//! The run log: what the loop hands to the logger, and the crash-safe file format.
//!
//! ## From the loop
//! The RT thread pushes fixed-size [`LogMsg`]s into a bounded lock-free queue
//! (`crossbeam::queue::ArrayQueue`, allocated at start-up). A push never blocks: when the
//! queue is full the message is dropped and counted ([`LogSink::dropped`]); the logger
//! writes the count into the log, so a loss is never silent.
//!
//! ## The file
//! `"VPGLOG\0\0"` · format version (u32 LE), then frames until the end:
//! `payload length (u32 LE) · CRC-32 of the payload (u32 LE) · payload (postcard `Record`)`.
//! The first frame is the [`LogHeader`], the last of a complete log the
//! [`Record::Footer`]. A run killed mid-write leaves a torn last frame (short or failing
//! its CRC): the reader reports where it starts and everything before it stays readable.
//!
//! ## What a crash loses
//! The logger hands the header to the operating system before the loop starts, and then
//! everything it has at least every [`FLUSH_INTERVAL_MS`] (a `write(2)`; what the kernel
//! holds survives the death of the process, only a power cut needs the `fsync` done at the
//! end). A run killed by SIGKILL or a crash therefore loses at most the records of its last
//! [`FLUSH_INTERVAL_MS`] of wall time, plus the time the logger thread waited for a CPU: at
//! the realtime clock's 1 kHz, 20 cycles on an idle machine. `tests/tests/crash_log.rs`
//! kills runs at random moments and checks it.

use alloc::string::String;
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

use crate::container::{Container, LenWidth, PREAMBLE_LEN, PreambleError};
use crate::io::{Fault, FaultKind};
use crate::model::Model;
use crate::supervisor::{Event as SupervisorEvent, EventKind};

pub const MAGIC: [u8; 8] = *b"VPGLOG\0\0";
/// Version 2: the header carries the model's identity (file checksum, format version, per
/// component name, mode count and data checksum). Version 3: clock anchors
/// ([`Record::Clock`]) in realtime runs. Version 4: the header says how many cycles the run
/// was set to ([`LogHeader::planned_cycles`]), so a reader of a torn log can say how many
/// it lost. Version 5: [`LogHeader::residual`], the layout of a run whose plant integrates
/// only the modes below its cutoff (dynamic coordinates, then the row forces). Version 3
/// and 4 logs are still read (their plan is unknown, 0; every mode logged).
pub const FORMAT_VERSION: u32 = 5;
/// The oldest format version this build reads.
pub const OLDEST_READ_VERSION: u32 = 3;
/// Channel values per message.
pub const CHANNEL_CHUNK: usize = 32;
/// Modal coordinates per message.
pub const MODAL_CHUNK: usize = 64;
/// The logger hands what it has to the operating system at least this often (ms).
pub const FLUSH_INTERVAL_MS: u64 = 20;
/// Frames larger than this are refused by the reader as corruption.
const MAX_FRAME: u32 = 64 << 20;
/// Frames of u32 length until the end of the file.
const CONTAINER: Container = Container {
    magic: MAGIC,
    version: FORMAT_VERSION,
    oldest_read_version: OLDEST_READ_VERSION,
    len_width: LenWidth::U32,
    max_frame_bytes: MAX_FRAME as u64,
};

/// A fixed-size message from the loop to the logger.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LogMsg {
    /// Channel values `offset..offset+n` of a cycle (see [`LogHeader::channels`]).
    Channels {
        cycle: u64,
        offset: u16,
        n: u8,
        vals: [f64; CHANNEL_CHUNK],
    },
    /// System modal coordinates `offset..offset+n` of a cycle.
    Modal {
        cycle: u64,
        offset: u32,
        n: u8,
        vals: [f32; MODAL_CHUNK],
    },
    /// An event (fault, supervisor action) with its cycle.
    Event {
        cycle: u64,
        code: u16,
        channel: i16,
        detail: u32,
    },
    /// A clock anchor of a realtime run (see [`Record::Clock`]).
    Clock {
        cycle: u64,
        monotonic_ns: u64,
        unix_ns: u64,
    },
}

/// A flexible component of the model the log was written with.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ComponentIdentity {
    pub name: String,
    /// Its number of orthogonalized modes (rows of `η = map · q`).
    pub modes: u32,
    /// [`Component::data_crc32`](crate::model::Component::data_crc32).
    pub data_crc32: u32,
}

impl ComponentIdentity {
    /// The identities of every component of `model`, in model order.
    pub fn of_model(model: &Model) -> Vec<Self> {
        model
            .components
            .iter()
            .map(|c| Self {
                name: c.name.clone(),
                modes: c.modes as u32,
                data_crc32: c.data_crc32(),
            })
            .collect()
    }
}

/// Why a model is not the one a log was written with.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ModelMismatch {
    #[error(
        "the log was written with model {log_name:?} of checksum {log_crc32:#010x}, the model given is {model_name:?} of checksum {model_crc32:#010x}"
    )]
    Checksum {
        log_name: String,
        log_crc32: u32,
        model_name: String,
        model_crc32: u32,
    },
    #[error(
        "the log was written with a model file of format version {log}, the model given has version {model}"
    )]
    FormatVersion { log: u32, model: u32 },
    #[error("the log knows no component {name:?} (its components: {known})")]
    UnknownComponent { name: String, known: String },
    #[error(
        "component {name:?}: the log says {log_modes} modes and data checksum {log_crc32:#010x}, the model has {model_modes} modes and {model_crc32:#010x}"
    )]
    Component {
        name: String,
        log_modes: u32,
        log_crc32: u32,
        model_modes: u32,
        model_crc32: u32,
    },
    #[error("the log holds {log} system modal coordinates per cycle, the model has {model} modes")]
    Modes { log: u32, model: u32 },
    #[error(
        "the log's residual layout ({dynamic} integrated modes, {rows} rows, {values} values per cycle) does not fit the model's {model} modes and attachments"
    )]
    Residual {
        dynamic: u32,
        rows: u32,
        values: u32,
        model: u32,
    },
}

/// Codes of [`Record::Event`]s: below 0x100 a fault ([`fault_code`], in [`FaultKind`] order);
/// from 0x100 what the safety supervisor did. Codes are part of the file format: never
/// renumber, only add.
pub mod event_code {
    pub const LIMIT_ENGAGED: u16 = 0x100;
    pub const LIMIT_RELEASED: u16 = 0x101;
    pub const RAMP_STARTED: u16 = 0x102;
    pub const NEUTRAL_REACHED: u16 = 0x103;
    pub const RAMP_TIMEOUT: u16 = 0x104;
    pub const FINISHED: u16 = 0x105;
    /// Events the supervisor could not queue (detail: how many), written once at the end.
    pub const EVENTS_LOST: u16 = 0x1FF;
}

/// Every fault kind, indexed by its code.
const FAULT_KINDS: [FaultKind; 11] = [
    FaultKind::OperatorEStop,
    FaultKind::OverrunBurst,
    FaultKind::StaleFeedback,
    FaultKind::E2eErrors,
    FaultKind::HeartbeatTimeout,
    FaultKind::DriveEmcy,
    FaultKind::BusOff,
    FaultKind::LimitViolation,
    FaultKind::PlantDiverged,
    FaultKind::Other,
    FaultKind::TrackingError,
];

/// The event code of a fault kind: its explicit [`FaultKind`] value (which is also its
/// index in declaration order, so [`event_name`] can index [`FAULT_KINDS`]).
pub fn fault_code(k: FaultKind) -> u16 {
    k as u16
}

/// The name of an event code, as `vpg log info` prints it (`stale_feedback`,
/// `ramp_started`, …; `unknown` for a code this build does not know).
pub fn event_name(code: u16) -> &'static str {
    use event_code::*;
    match code {
        c if (c as usize) < FAULT_KINDS.len() => FAULT_KINDS[c as usize].as_str(),
        LIMIT_ENGAGED => "limit_engaged",
        LIMIT_RELEASED => "limit_released",
        RAMP_STARTED => "ramp_started",
        NEUTRAL_REACHED => "neutral_reached",
        RAMP_TIMEOUT => "ramp_timeout",
        FINISHED => "finished",
        EVENTS_LOST => "events_lost",
        _ => "unknown",
    }
}

/// One event of a run: a fault or a supervisor action, with its cycle. The same four
/// fields travel as [`LogMsg::Event`], are stored as [`Record::Event`] and are listed in
/// the run report.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LogEvent {
    pub cycle: u64,
    pub code: u16,
    /// Actuator channel, −1 for none.
    pub channel: i16,
    /// Kind-specific detail (EMCY code, error count, cycles stale, …).
    pub detail: u32,
}

impl LogEvent {
    pub fn from_fault(f: &Fault) -> Self {
        Self {
            cycle: f.cycle,
            code: fault_code(f.kind),
            channel: f.channel.map(|c| c as i16).unwrap_or(-1),
            detail: f.detail,
        }
    }
    pub fn from_supervisor(e: &SupervisorEvent) -> Self {
        use event_code::*;
        if let EventKind::Fault(f) = e.kind {
            return Self::from_fault(&f);
        }
        let code = match e.kind {
            EventKind::LimitEngaged => LIMIT_ENGAGED,
            EventKind::LimitReleased => LIMIT_RELEASED,
            EventKind::RampStarted => RAMP_STARTED,
            EventKind::NeutralReached => NEUTRAL_REACHED,
            EventKind::RampTimeout => RAMP_TIMEOUT,
            EventKind::Finished | EventKind::Fault(_) => FINISHED,
        };
        Self {
            cycle: e.cycle,
            code,
            channel: e.channel.map(|c| c as i16).unwrap_or(-1),
            detail: 0,
        }
    }
    pub fn name(&self) -> &'static str {
        event_name(self.code)
    }
    /// A fault (as opposed to a supervisor action).
    pub fn is_fault(&self) -> bool {
        (self.code as usize) < FAULT_KINDS.len()
    }
    pub fn msg(&self) -> LogMsg {
        LogMsg::Event {
            cycle: self.cycle,
            code: self.code,
            channel: self.channel,
            detail: self.detail,
        }
    }
}

/// What the log is about: written first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogHeader {
    pub model: String,
    /// The model checksum ([`crate::model::file_crc32`]: the CRC-32 the model file stores for
    /// its payload); 0 for a model that never was a file (tests, benchmarks).
    pub model_crc32: u32,
    /// Format version of that model file ([`crate::model::FORMAT_VERSION`] when written).
    pub model_format_version: u32,
    pub tire: String,
    pub clock: String,
    pub seed: u64,
    pub dt_s: f64,
    pub speed_mps: f64,
    /// Names of the per-cycle channels, with units in the names (`FL.fz_n`).
    pub channels: Vec<String>,
    /// Number of system modal coordinates logged per cycle (0: not logged).
    pub modes: u32,
    /// Components of the model (`η = map · q` offline).
    pub components: Vec<ComponentIdentity>,
    /// Cycles the run was set to (its duration, without the ramp-down after it); 0 when
    /// unknown (a version 3 log, or a writer without a plan).
    pub planned_cycles: u64,
    /// `None`: every system mode is logged, `modes` values per cycle. `Some`: the plant
    /// integrated only some modes; each cycle then logs their coordinates and the forces its
    /// rows held ([`crate::plant::Plant::row_forces`]), `modes = dynamic + rows` values.
    pub residual: Option<ResidualLayout>,
}

/// What a cycle's modal values are when the plant represents the high modes by residual
/// flexibility: `q` of the modes `dynamic` (model indices, ascending), then one force (N)
/// per row, each row the mode shape of an (attachment index, direction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualLayout {
    pub dynamic_below_hz: f64,
    pub dynamic: Vec<u32>,
    pub rows: Vec<(u32, crate::model::Direction)>,
}

impl ResidualLayout {
    /// The layout a plant logs, `None` when it integrates every mode.
    pub fn of_plant(plant: &crate::plant::Plant) -> Option<Self> {
        plant.has_residual().then(|| Self {
            dynamic_below_hz: plant.dynamic_below_hz(),
            dynamic: plant.dynamic_modes().iter().map(|&j| j as u32).collect(),
            rows: plant
                .row_keys()
                .iter()
                .map(|&(a, d)| (a as u32, d))
                .collect(),
        })
    }
    /// Modal values per cycle.
    pub fn values(&self) -> usize {
        self.dynamic.len() + self.rows.len()
    }
}

/// The version 4 header: [`LogHeader`] without `residual`. Postcard is not
/// self-describing, so an old layout is decoded by its own type; a nested struct is encoded
/// as its fields in order, so the version 3 fields are spelled out once, in [`LogHeaderV3`].
#[derive(Deserialize)]
struct LogHeaderV4 {
    v3: LogHeaderV3,
    planned_cycles: u64,
}

#[derive(Deserialize)]
enum RecordV4 {
    Header(LogHeaderV4),
}

impl From<LogHeaderV4> for LogHeader {
    fn from(h: LogHeaderV4) -> Self {
        let LogHeaderV4 { v3, planned_cycles } = h;
        LogHeader {
            model: v3.model,
            model_crc32: v3.model_crc32,
            model_format_version: v3.model_format_version,
            tire: v3.tire,
            clock: v3.clock,
            seed: v3.seed,
            dt_s: v3.dt_s,
            speed_mps: v3.speed_mps,
            channels: v3.channels,
            modes: v3.modes,
            components: v3.components,
            planned_cycles,
            residual: None,
        }
    }
}

/// The version 3 header: [`LogHeader`] without `planned_cycles` (and `residual`).
#[derive(Deserialize)]
struct LogHeaderV3 {
    model: String,
    model_crc32: u32,
    model_format_version: u32,
    tire: String,
    clock: String,
    seed: u64,
    dt_s: f64,
    speed_mps: f64,
    channels: Vec<String>,
    modes: u32,
    components: Vec<ComponentIdentity>,
}

/// The first variant of a version 3 [`Record`], the only one whose layout changed.
#[derive(Deserialize)]
enum RecordV3 {
    Header(LogHeaderV3),
}

impl From<LogHeaderV3> for LogHeader {
    /// Via version 4, with the plan unknown (0).
    fn from(v3: LogHeaderV3) -> Self {
        LogHeaderV4 {
            v3,
            planned_cycles: 0,
        }
        .into()
    }
}

/// What a log header says of the run itself; the rest comes from the model and the loop
/// ([`LogHeader::for_run`]).
#[derive(Clone, Copy, Debug)]
pub struct RunIdentity<'a> {
    /// The tire model's name ([`crate::tire::TireKind::as_str`]).
    pub tire: &'a str,
    /// The clock's name (`realtime`, `stepped`).
    pub clock: &'a str,
    pub seed: u64,
    pub speed_mps: f64,
    /// Cycles the run is set to (0: unknown).
    pub planned_cycles: u64,
}

impl LogHeader {
    /// The header of a logged run at the loop's step [`crate::plant::DT_S`], the one place
    /// that fills one: `model` with the checksum of its file (0 for a model that never was a
    /// file) names the run, its format version and its components (`None`: a run without a
    /// model, unnamed, without components); `channels` and `modes` are what each cycle logs.
    pub fn for_run(
        model: Option<(&Model, u32)>,
        id: RunIdentity<'_>,
        channels: Vec<String>,
        modes: u32,
        residual: Option<ResidualLayout>,
    ) -> Self {
        LogHeader {
            model: model.map_or_else(String::new, |(m, _)| m.name.clone()),
            model_crc32: model.map_or(0, |(_, crc)| crc),
            model_format_version: crate::model::FORMAT_VERSION,
            tire: id.tire.into(),
            clock: id.clock.into(),
            seed: id.seed,
            dt_s: crate::plant::DT_S,
            speed_mps: id.speed_mps,
            channels,
            modes,
            components: model.map_or_else(Vec::new, |(m, _)| ComponentIdentity::of_model(m)),
            planned_cycles: id.planned_cycles,
            residual,
        }
    }

    /// Checks that `model`, loaded from a file whose checksum is `model_file_crc32`
    /// ([`crate::model::file_crc32`]), is the model this log was written with: the same file
    /// checksum and format version and, if `component` is given, that component with the same
    /// mode count and data. A log written with `--no-modes` (0 modal coordinates) passes the
    /// identity check; whoever needs the coordinates checks [`LogHeader::modes`] too.
    pub fn check_model(
        &self,
        model: &Model,
        model_file_crc32: u32,
        component: Option<&str>,
    ) -> Result<(), ModelMismatch> {
        if self.model_crc32 != model_file_crc32 {
            return Err(ModelMismatch::Checksum {
                log_name: self.model.clone(),
                log_crc32: self.model_crc32,
                model_name: model.name.clone(),
                model_crc32: model_file_crc32,
            });
        }
        if self.model_format_version != crate::model::FORMAT_VERSION {
            return Err(ModelMismatch::FormatVersion {
                log: self.model_format_version,
                model: crate::model::FORMAT_VERSION,
            });
        }
        match &self.residual {
            None if self.modes != 0 && self.modes as usize != model.n_modes() => {
                return Err(ModelMismatch::Modes {
                    log: self.modes,
                    model: model.n_modes() as u32,
                });
            }
            None => {}
            Some(r) => {
                let n = model.n_modes() as u32;
                let ascending = r.dynamic.windows(2).all(|w| w[0] < w[1]);
                let bad_row = r.rows.iter().find(|&&(a, d)| {
                    model
                        .attachments
                        .get(a as usize)
                        .and_then(|att| att.row(d, model.n_modes()))
                        .is_none()
                });
                if r.dynamic.last().is_some_and(|&j| j >= n)
                    || !ascending
                    || self.modes as usize != r.dynamic.len() + r.rows.len()
                    || bad_row.is_some()
                {
                    return Err(ModelMismatch::Residual {
                        dynamic: r.dynamic.len() as u32,
                        rows: r.rows.len() as u32,
                        values: self.modes,
                        model: n,
                    });
                }
            }
        }
        if let Some(name) = component {
            let Some(l) = self.components.iter().find(|c| c.name == name) else {
                let known: Vec<&str> = self.components.iter().map(|c| c.name.as_str()).collect();
                return Err(ModelMismatch::UnknownComponent {
                    name: name.into(),
                    known: if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    },
                });
            };
            // A component the model lacks is the caller's error to word; compare if present.
            if let Some(c) = model.components.iter().find(|c| c.name == name) {
                let crc = c.data_crc32();
                if l.modes as usize != c.modes || l.data_crc32 != crc {
                    return Err(ModelMismatch::Component {
                        name: name.into(),
                        log_modes: l.modes,
                        log_crc32: l.data_crc32,
                        model_modes: c.modes as u32,
                        model_crc32: crc,
                    });
                }
            }
        }
        Ok(())
    }
}

/// One frame's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Record {
    Header(LogHeader),
    Channels {
        cycle: u64,
        offset: u16,
        vals: Vec<f64>,
    },
    Modal {
        cycle: u64,
        offset: u32,
        vals: Vec<f32>,
    },
    Event {
        cycle: u64,
        code: u16,
        channel: i16,
        detail: u32,
    },
    /// Messages the loop could not queue so far (cumulative).
    Dropped {
        total: u64,
    },
    Footer {
        cycles: u64,
        dropped: u64,
        overruns: u64,
        state: String,
    },
    /// Realtime runs only: the deadline of `cycle` on the monotonic clock (CLOCK_MONOTONIC,
    /// ns) and in UTC (ns since 1970), written before the first cycle and whenever the loop
    /// resynchronizes after falling far behind. Cycle `k` ran at `monotonic_ns + (k − cycle)
    /// · 1 ms` until the next anchor: a log lines up with other recordings of the rig.
    Clock {
        cycle: u64,
        monotonic_ns: u64,
        unix_ns: u64,
    },
}

impl Record {
    pub fn from_msg(m: &LogMsg) -> Self {
        match *m {
            LogMsg::Channels {
                cycle,
                offset,
                n,
                vals,
            } => Record::Channels {
                cycle,
                offset,
                vals: vals[..n as usize].to_vec(),
            },
            LogMsg::Modal {
                cycle,
                offset,
                n,
                vals,
            } => Record::Modal {
                cycle,
                offset,
                vals: vals[..n as usize].to_vec(),
            },
            LogMsg::Event {
                cycle,
                code,
                channel,
                detail,
            } => Record::Event {
                cycle,
                code,
                channel,
                detail,
            },
            LogMsg::Clock {
                cycle,
                monotonic_ns,
                unix_ns,
            } => Record::Clock {
                cycle,
                monotonic_ns,
                unix_ns,
            },
        }
    }
}

/// File header bytes.
pub fn file_header() -> [u8; PREAMBLE_LEN] {
    CONTAINER.preamble()
}

/// Appends one frame for `rec` to `out`.
pub fn encode_frame(rec: &Record, out: &mut Vec<u8>) {
    // Serializing our own plain types into a Vec cannot fail.
    let payload = postcard::to_allocvec(rec).unwrap_or_default();
    CONTAINER.push_frame(&payload, out);
}

/// Why a log cannot be read at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LogError {
    #[error("log: not a vpg log (bad magic at offset 0)")]
    BadMagic,
    #[error(
        "log: format version {found} at offset 8, this build reads version {expected}{}",
        if *found < *expected { " (an older vpg wrote it: record the run again)" } else { " (a newer vpg wrote it)" }
    )]
    Version { found: u32, expected: u32 },
    #[error("log: no header frame at offset 12 ({0})")]
    NoHeader(String),
    /// The header frame decodes but holds a value no run can have.
    #[error("log: header frame at offset 12: {field} is {value}, expected {expected}")]
    BadHeader {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
}

/// A log read back: every intact frame, and where (if anywhere) it stopped being intact.
#[derive(Clone, Debug, PartialEq)]
pub struct ParsedLog {
    pub header: LogHeader,
    pub records: Vec<Record>,
    /// Byte offset of a torn or corrupt frame, and why; `None` when every byte was read.
    pub torn_at: Option<(usize, String)>,
    /// Length of the log in bytes (the torn tail is `len_bytes - torn_at.0` bytes).
    pub len_bytes: usize,
}

/// Parses a log, keeping every frame before the first bad one.
pub fn parse(bytes: &[u8]) -> Result<ParsedLog, LogError> {
    let version = CONTAINER
        .read_preamble(bytes, PREAMBLE_LEN)
        .map_err(|e| match e {
            // A file too short for magic and version is not a log either.
            PreambleError::TooShort { .. } | PreambleError::BadMagic => LogError::BadMagic,
            PreambleError::Version { found, newest, .. } => LogError::Version {
                found,
                expected: newest,
            },
        })?;
    let mut off = PREAMBLE_LEN;
    let mut records = Vec::new();
    let mut torn_at = None;
    while off < bytes.len() {
        let frame = if off == PREAMBLE_LEN && version == 3 {
            frame_at_with(bytes, off, decode_v3_header)
        } else if off == PREAMBLE_LEN && version == 4 {
            frame_at_with(bytes, off, decode_v4_header)
        } else {
            frame_at_with(bytes, off, decode_record)
        };
        match frame {
            Ok((rec, next)) => {
                records.push(rec);
                off = next;
            }
            Err(why) => {
                torn_at = Some((off, why));
                break;
            }
        }
    }
    let header = match records.first() {
        Some(Record::Header(h)) => h.clone(),
        _ => {
            let why = torn_at
                .as_ref()
                .map(|t| t.1.clone())
                .unwrap_or_else(|| "first frame is not a header".into());
            return Err(LogError::NoHeader(why));
        }
    };
    records.remove(0);
    // The cycle period scales every time axis a reader derives (stress histories, exports);
    // a log whose header cannot say it is malformed, not a log of a strange run.
    if !(header.dt_s.is_finite() && header.dt_s > 0.0) {
        return Err(LogError::BadHeader {
            field: "dt_s",
            value: alloc::format!("{}", header.dt_s),
            expected: "a finite cycle period > 0 s",
        });
    }
    if !header.speed_mps.is_finite() {
        return Err(LogError::BadHeader {
            field: "speed_mps",
            value: alloc::format!("{}", header.speed_mps),
            expected: "a finite speed in m/s",
        });
    }
    Ok(ParsedLog {
        header,
        records,
        torn_at,
        len_bytes: bytes.len(),
    })
}

fn decode_record(payload: &[u8]) -> postcard::Result<Record> {
    postcard::from_bytes(payload)
}

fn decode_v4_header(payload: &[u8]) -> postcard::Result<Record> {
    postcard::from_bytes::<RecordV4>(payload).map(|RecordV4::Header(h)| Record::Header(h.into()))
}

fn decode_v3_header(payload: &[u8]) -> postcard::Result<Record> {
    postcard::from_bytes::<RecordV3>(payload).map(|RecordV3::Header(h)| Record::Header(h.into()))
}

/// The frame at `off`, its payload decoded by `decode`, and the offset of the next frame.
fn frame_at_with(
    bytes: &[u8],
    off: usize,
    decode: fn(&[u8]) -> postcard::Result<Record>,
) -> Result<(Record, usize), String> {
    let (payload, next) = CONTAINER
        .frame_at(bytes, off)
        .map_err(|e| alloc::format!("{e}"))?;
    let rec = decode(payload).map_err(|e| alloc::format!("frame does not decode: {e}"))?;
    Ok((rec, next))
}

/// The system modal coordinates of a log ([`ParsedLog::modal_rows`]): one row of
/// [`ModalRows::n_modes`] values per completely logged cycle, stored flat.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModalRows {
    n_modes: usize,
    cycles: Vec<u64>,
    q: Vec<f32>,
}

impl ModalRows {
    /// Modal coordinates per row (the header's mode count).
    pub fn n_modes(&self) -> usize {
        self.n_modes
    }
    /// Number of complete cycles.
    pub fn len(&self) -> usize {
        self.cycles.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cycles.is_empty()
    }
    /// Row `i`: its cycle and coordinates.
    pub fn get(&self, i: usize) -> Option<(u64, &[f32])> {
        let c = *self.cycles.get(i)?;
        Some((c, &self.q[i * self.n_modes..(i + 1) * self.n_modes]))
    }
    /// Every row in log order: `(cycle, q)`.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = (u64, &[f32])> + '_ {
        self.cycles
            .iter()
            .zip(self.q.chunks_exact(self.n_modes.max(1)))
            .map(|(&c, q)| (c, q))
    }
}

/// Per-cycle view of a parsed log.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Cycles with a complete channel record.
    pub records: u64,
    pub complete: bool,
    pub dropped: u64,
    pub events: u64,
    pub footer: Option<(u64, u64, u64, String)>,
}

/// How much of its run a log holds ([`ParsedLog::completeness`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Completeness {
    /// The footer was written and every frame is intact.
    pub complete: bool,
    /// Cycles the run was set to (the header's plan), if known.
    pub cycles_planned: Option<u64>,
    /// Cycles the run ran (the footer's count, ramp-down included), if it got that far.
    pub cycles_run: Option<u64>,
    /// Cycles whose channels were read completely.
    pub cycles_read: u64,
    /// Cycles known to be missing: of the footer's count when there is one, else of the
    /// plan (a killed run: at least that many, the ramp-down it never ran uncounted);
    /// `None` when neither is known (a torn version 3 log).
    pub cycles_lost: Option<u64>,
}

impl ParsedLog {
    /// Whether the log is complete and how many cycles it lost, as far as is knowable.
    pub fn completeness(&self) -> Completeness {
        let s = self.summary();
        let cycles_planned = (self.header.planned_cycles > 0).then_some(self.header.planned_cycles);
        let cycles_run = s.footer.as_ref().map(|f| f.0);
        let cycles_lost = cycles_run
            .or(cycles_planned)
            .map(|n| n.saturating_sub(s.records));
        Completeness {
            complete: s.complete,
            cycles_planned,
            cycles_run,
            cycles_read: s.records,
            cycles_lost,
        }
    }

    pub fn summary(&self) -> Summary {
        let nch = self.header.channels.len();
        let mut records = 0u64;
        let mut dropped = 0u64;
        let mut events = 0;
        let mut footer = None;
        complete_cycles(&self.records, nch, channel_chunk, |_, _| records += 1);
        for r in &self.records {
            match r {
                Record::Dropped { total } => dropped = dropped.max(*total),
                Record::Event { .. } => events += 1,
                Record::Footer {
                    cycles,
                    dropped: d,
                    overruns,
                    state,
                } => {
                    dropped = dropped.max(*d);
                    footer = Some((*cycles, *d, *overruns, state.clone()));
                }
                _ => {}
            }
        }
        Summary {
            records,
            complete: footer.is_some() && self.torn_at.is_none(),
            dropped,
            events,
            footer,
        }
    }

    /// The clock anchors of a realtime run, `(cycle, monotonic_ns, unix_ns)` in log order
    /// (none for a stepped run).
    pub fn clock_anchors(&self) -> Vec<(u64, u64, u64)> {
        self.records
            .iter()
            .filter_map(|r| match *r {
                Record::Clock {
                    cycle,
                    monotonic_ns,
                    unix_ns,
                } => Some((cycle, monotonic_ns, unix_ns)),
                _ => None,
            })
            .collect()
    }

    /// Every event record, in log order.
    pub fn events(&self) -> Vec<LogEvent> {
        self.records
            .iter()
            .filter_map(|r| match *r {
                Record::Event {
                    cycle,
                    code,
                    channel,
                    detail,
                } => Some(LogEvent {
                    cycle,
                    code,
                    channel,
                    detail,
                }),
                _ => None,
            })
            .collect()
    }

    /// System modal coordinates of every cycle logged completely, in log order; cycles with
    /// a dropped chunk are left out. Component coordinates follow as `η = map · q`.
    ///
    /// The header's mode count is a claim: storage grows only by cycles whose chunks in the
    /// file add up to it (so a header announcing 10^9 modes costs nothing until 10^9 values
    /// are there), and every row lives in one flat buffer rather than a `Vec` per cycle.
    pub fn modal_rows(&self) -> ModalRows {
        let n = self.header.modes as usize;
        let mut out = ModalRows {
            n_modes: n,
            cycles: Vec::new(),
            q: Vec::new(),
        };
        if n == 0 {
            return out;
        }
        complete_cycles(&self.records, n, modal_chunk, |cycle, range| {
            // n values of this cycle are in the file: now it is safe to make room.
            let base = out.q.len();
            out.q.resize(base + n, f32::NAN);
            fill(&self.records[range], n, modal_chunk, &mut out.q[base..]);
            out.cycles.push(cycle);
        });
        out
    }

    /// The coordinates of every system mode of `model` per completely logged cycle: as
    /// logged for a log of every mode; for a residual layout the integrated coordinates as
    /// logged and, for every other mode, its quasi-static coordinate `q_r = φ_rᵀF / ω_r²`
    /// from the row forces `F` of the cycle (the static response the plant added at its
    /// rows, so stress recovery sees the high modes too). The caller has checked the model
    /// ([`LogHeader::check_model`]).
    pub fn system_modal_rows(&self, model: &Model) -> ModalRows {
        let raw = self.modal_rows();
        let Some(r) = &self.header.residual else {
            return raw;
        };
        let n = model.n_modes();
        let nd = r.dynamic.len();
        let mut is_dyn = alloc::vec![false; n];
        for &j in &r.dynamic {
            if let Some(x) = is_dyn.get_mut(j as usize) {
                *x = true;
            }
        }
        // Per high mode its shape at the rows divided by ω², as (mode, row, φ/ω²).
        let mut terms: Vec<(usize, usize, f64)> = Vec::new();
        for (k, &(a, d)) in r.rows.iter().enumerate() {
            let Some(row) = model
                .attachments
                .get(a as usize)
                .and_then(|att| att.row(d, n))
            else {
                continue;
            };
            for j in (0..n).filter(|&j| !is_dyn[j]) {
                let w = 2.0 * core::f64::consts::PI * model.modes[j].frequency_hz;
                if row[j] != 0.0 && w > 0.0 {
                    terms.push((j, k, row[j] / (w * w)));
                }
            }
        }
        let mut out = ModalRows {
            n_modes: n,
            cycles: Vec::with_capacity(raw.len()),
            q: Vec::with_capacity(raw.len() * n),
        };
        let mut qf = alloc::vec![0.0f64; n];
        for (cycle, v) in raw.iter() {
            qf.fill(0.0);
            for (&j, &x) in r.dynamic.iter().zip(&v[..nd.min(v.len())]) {
                qf[j as usize] = x as f64;
            }
            let f = &v[nd.min(v.len())..];
            for &(j, k, c) in &terms {
                if let Some(&fk) = f.get(k) {
                    qf[j] += c * fk as f64;
                }
            }
            out.q.extend(qf.iter().map(|&x| x as f32));
            out.cycles.push(cycle);
        }
        out
    }

    /// Complete cycles as rows: `(cycle, channel values)`; cycles with a dropped chunk
    /// are left out. A row is made only for a cycle whose chunks hold every channel.
    pub fn rows(&self) -> Vec<(u64, Vec<f64>)> {
        let nch = self.header.channels.len();
        let mut out: Vec<(u64, Vec<f64>)> = Vec::new();
        complete_cycles(&self.records, nch, channel_chunk, |cycle, range| {
            let mut v = alloc::vec![f64::NAN; nch];
            fill(&self.records[range], nch, channel_chunk, &mut v);
            out.push((cycle, v));
        });
        out
    }
}

/// A chunk of one cycle's values: `(cycle, offset, values)`.
type Chunk<'a, T> = Option<(u64, usize, &'a [T])>;

fn channel_chunk(r: &Record) -> Chunk<'_, f64> {
    match r {
        Record::Channels {
            cycle,
            offset,
            vals,
        } => Some((*cycle, *offset as usize, vals)),
        _ => None,
    }
}

fn modal_chunk(r: &Record) -> Chunk<'_, f32> {
    match r {
        Record::Modal {
            cycle,
            offset,
            vals,
        } => Some((*cycle, *offset as usize, vals)),
        _ => None,
    }
}

fn chunk_fits(offset: usize, len: usize, n: usize) -> bool {
    offset.checked_add(len).is_some_and(|e| e <= n)
}

/// The one rule for "this cycle was logged completely", shared by [`ParsedLog::summary`],
/// [`ParsedLog::rows`] and [`ParsedLog::modal_rows`]: the chunks of a cycle are consecutive
/// chunk records with its number (records of other kinds may sit between them); chunks that
/// do not fit in `0..n` are ignored, and the cycle is complete when the rest add up to
/// exactly `n` values. Calls `each(cycle, range of its records)` per complete cycle, without
/// allocating.
fn complete_cycles<'a, T: 'a>(
    records: &'a [Record],
    n: usize,
    chunk: fn(&'a Record) -> Chunk<'a, T>,
    mut each: impl FnMut(u64, core::ops::Range<usize>),
) {
    // (cycle, first record, one past its last record, values that fit)
    let mut cur: Option<(u64, usize, usize, usize)> = None;
    for (i, r) in records.iter().enumerate() {
        let Some((cycle, o, v)) = chunk(r) else {
            continue;
        };
        let got = if chunk_fits(o, v.len(), n) {
            v.len()
        } else {
            0
        };
        match &mut cur {
            Some((c, _, end, have)) if *c == cycle => {
                *end = i + 1;
                *have += got;
            }
            _ => {
                if let Some((c, start, end, have)) = cur.take()
                    && have == n
                {
                    each(c, start..end);
                }
                cur = Some((cycle, i, i + 1, got));
            }
        }
    }
    if let Some((c, start, end, have)) = cur
        && have == n
    {
        each(c, start..end);
    }
}

/// Copies the fitting chunks of `records` (one complete cycle) into `row` (`n` values).
fn fill<'a, T: Copy + 'a>(
    records: &'a [Record],
    n: usize,
    chunk: fn(&'a Record) -> Chunk<'a, T>,
    row: &mut [T],
) {
    for (_, o, v) in records.iter().filter_map(chunk) {
        if chunk_fits(o, v.len(), n) {
            row[o..o + v.len()].copy_from_slice(v);
        }
    }
}

#[cfg(feature = "std")]
pub use sink::*;

#[cfg(feature = "std")]
mod sink {
    use super::*;
    use crossbeam::queue::ArrayQueue;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

    /// The loop's end of the log queue.
    #[derive(Debug, Clone)]
    pub struct LogSink {
        q: Arc<ArrayQueue<LogMsg>>,
        dropped: Arc<AtomicU64>,
    }

    impl LogSink {
        /// Never blocks; a full queue drops and counts.
        #[inline]
        pub fn push(&self, m: LogMsg) {
            if self.q.push(m).is_err() {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
        pub fn dropped(&self) -> u64 {
            self.dropped.load(Ordering::Relaxed)
        }
        /// Channel values of a cycle, chunked.
        #[inline]
        pub fn channels(&self, cycle: u64, vals: &[f64]) {
            for (k, chunk) in vals.chunks(CHANNEL_CHUNK).enumerate() {
                let mut a = [0.0; CHANNEL_CHUNK];
                a[..chunk.len()].copy_from_slice(chunk);
                self.push(LogMsg::Channels {
                    cycle,
                    offset: (k * CHANNEL_CHUNK) as u16,
                    n: chunk.len() as u8,
                    vals: a,
                });
            }
        }
        /// The modal values of a cycle in the residual layout ([`ResidualLayout`]): the
        /// integrated coordinates `q`, then the row forces `f`, chunked as one vector.
        #[inline]
        pub fn modal_with_forces(&self, cycle: u64, q: &[f64], f: &[f64]) {
            let total = q.len() + f.len();
            let mut src = q.iter().chain(f);
            let mut offset = 0;
            while offset < total {
                let n = MODAL_CHUNK.min(total - offset);
                let mut a = [0.0f32; MODAL_CHUNK];
                for d in a[..n].iter_mut() {
                    *d = src.next().copied().unwrap_or(0.0) as f32;
                }
                self.push(LogMsg::Modal {
                    cycle,
                    offset: offset as u32,
                    n: n as u8,
                    vals: a,
                });
                offset += n;
            }
        }
        /// Modal coordinates of a cycle, chunked, as f32.
        #[inline]
        pub fn modal(&self, cycle: u64, q: &[f64]) {
            for (k, chunk) in q.chunks(MODAL_CHUNK).enumerate() {
                let mut a = [0.0f32; MODAL_CHUNK];
                for (d, s) in a.iter_mut().zip(chunk) {
                    *d = *s as f32;
                }
                self.push(LogMsg::Modal {
                    cycle,
                    offset: (k * MODAL_CHUNK) as u32,
                    n: chunk.len() as u8,
                    vals: a,
                });
            }
        }
    }

    /// The logger thread's handle: drains the queue into a writer, frame by frame.
    pub struct Logger<W> {
        dropped: Arc<AtomicU64>,
        done: Arc<AtomicBool>,
        thread: std::thread::JoinHandle<std::io::Result<(W, u64)>>,
    }

    /// What the logger reports at the end.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct LogStats {
        pub bytes: u64,
        pub dropped: u64,
    }

    impl<W: std::io::Write + Send + 'static> Logger<W> {
        /// Starts the logger thread `vpg-log` writing to `w` (header first). `capacity`
        /// messages of queue are allocated here.
        pub fn start(
            mut w: W,
            header: LogHeader,
            capacity: usize,
        ) -> std::io::Result<(Self, LogSink)> {
            let q = Arc::new(ArrayQueue::new(capacity.max(16)));
            let dropped = Arc::new(AtomicU64::new(0));
            let done = Arc::new(AtomicBool::new(false));
            let mut buf = Vec::with_capacity(1 << 16);
            buf.extend_from_slice(&file_header());
            encode_frame(&Record::Header(header), &mut buf);
            w.write_all(&buf)?;
            // The header reaches the file before the first cycle: a run killed at once
            // still leaves a log that says what it was.
            w.flush()?;
            let (q2, d2, done2) = (q.clone(), dropped.clone(), done.clone());
            let thread = std::thread::Builder::new()
                .name("vpg-log".into())
                .spawn(move || {
                    let mut bytes = buf.len() as u64;
                    let mut last_dropped = 0;
                    let mut since_flush = std::time::Instant::now();
                    loop {
                        let finishing = done2.load(Ordering::Acquire);
                        buf.clear();
                        while let Some(m) = q2.pop() {
                            encode_frame(&Record::from_msg(&m), &mut buf);
                            if buf.len() > 1 << 20 {
                                break;
                            }
                        }
                        let d = d2.load(Ordering::Relaxed);
                        if d != last_dropped {
                            encode_frame(&Record::Dropped { total: d }, &mut buf);
                            last_dropped = d;
                        }
                        if !buf.is_empty() {
                            w.write_all(&buf)?;
                            bytes += buf.len() as u64;
                        }
                        if since_flush.elapsed().as_millis() >= FLUSH_INTERVAL_MS as u128 {
                            w.flush()?;
                            since_flush = std::time::Instant::now();
                        }
                        if finishing && q2.is_empty() {
                            break;
                        }
                        if buf.is_empty() {
                            std::thread::sleep(std::time::Duration::from_millis(1));
                        }
                    }
                    w.flush()?;
                    Ok((w, bytes))
                })?;
            Ok((
                Self {
                    dropped: dropped.clone(),
                    done,
                    thread,
                },
                LogSink { q, dropped },
            ))
        }

        /// Drains what is left, appends the final drop count and the footer, flushes, and
        /// returns the writer (for the caller to sync and rename) with the totals.
        pub fn finish(
            self,
            cycles: u64,
            overruns: u64,
            state: &str,
        ) -> std::io::Result<(W, LogStats)> {
            self.done.store(true, Ordering::Release);
            let (mut w, mut bytes) = self
                .thread
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("logger thread panicked")))?;
            let dropped = self.dropped.load(Ordering::Relaxed);
            let mut buf = Vec::new();
            encode_frame(&Record::Dropped { total: dropped }, &mut buf);
            encode_frame(
                &Record::Footer {
                    cycles,
                    dropped,
                    overruns,
                    state: state.into(),
                },
                &mut buf,
            );
            w.write_all(&buf)?;
            w.flush()?;
            bytes += buf.len() as u64;
            Ok((w, LogStats { bytes, dropped }))
        }
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use alloc::vec;

    fn header() -> LogHeader {
        LogHeader {
            model: "m".into(),
            model_crc32: 0,
            model_format_version: crate::model::FORMAT_VERSION,
            tire: "point".into(),
            clock: "stepped".into(),
            seed: 1,
            dt_s: 1e-3,
            speed_mps: 13.9,
            channels: vec!["a".into(), "b".into()],
            modes: 3,
            components: vec![],
            planned_cycles: 0,
            residual: None,
        }
    }

    fn write_log(cycles: u64) -> Vec<u8> {
        let (logger, sink) = Logger::start(Vec::new(), header(), 1024).unwrap();
        for c in 0..cycles {
            sink.channels(c, &[c as f64, -(c as f64)]);
            sink.modal(c, &[0.1, 0.2, 0.3]);
        }
        let (bytes, stats) = logger.finish(cycles, 0, "completed").unwrap();
        assert_eq!(stats.dropped, 0);
        bytes
    }

    #[test]
    fn a_header_without_a_cycle_period_is_refused() {
        for (dt_s, speed_mps, field) in [
            (f64::NAN, 1.0, "dt_s"),
            (0.0, 1.0, "dt_s"),
            (-1e-3, 1.0, "dt_s"),
            (1e-3, f64::INFINITY, "speed_mps"),
        ] {
            let mut b = file_header().to_vec();
            let h = LogHeader {
                dt_s,
                speed_mps,
                ..header()
            };
            encode_frame(&Record::Header(h), &mut b);
            match parse(&b) {
                Err(e @ LogError::BadHeader { field: f, .. }) => {
                    assert_eq!(f, field);
                    assert!(e.to_string().contains(field), "{e}");
                }
                other => panic!("dt_s {dt_s}, speed {speed_mps}: {other:?}"),
            }
        }
        let mut b = file_header().to_vec();
        encode_frame(&Record::Header(header()), &mut b);
        assert!(parse(&b).is_ok());
    }

    #[test]
    fn round_trip_and_torn_tail() {
        let bytes = write_log(100);
        let p = parse(&bytes).unwrap();
        assert_eq!(p.header, header());
        let s = p.summary();
        assert_eq!((s.records, s.complete, s.dropped), (100, true, 0));
        let rows = p.rows();
        assert_eq!(rows[42], (42, vec![42.0, -42.0]));
        let q = p.modal_rows();
        assert_eq!(q.len(), 100);
        assert_eq!(q.get(7), Some((7, &[0.1f32, 0.2, 0.3][..])));
        // Cut the file in the middle of a frame: torn tail detected, the rest readable.
        let hdr_end =
            12 + 8 + u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
        assert!(matches!(
            parse(&bytes[..hdr_end - 1]),
            Err(LogError::NoHeader(_))
        ));
        for cut in [bytes.len() - 3, bytes.len() / 2, hdr_end + 5] {
            let p = parse(&bytes[..cut]).unwrap();
            let (off, why) = p.torn_at.clone().expect("torn tail detected");
            assert!(off < cut && !why.is_empty());
            let s = p.summary();
            assert!(!s.complete);
            assert!(s.records <= 100);
            let rows = p.rows();
            assert!(
                rows.iter()
                    .enumerate()
                    .all(|(i, r)| r.0 == i as u64 && r.1[0] == i as f64)
            );
        }
        // A flipped bit in the middle: reported as a checksum mismatch at that frame.
        let mut bad = bytes.clone();
        let mid = bytes.len() / 2;
        bad[mid] ^= 1;
        let p = parse(&bad).unwrap();
        assert!(p.torn_at.is_some());
        assert_eq!(parse(b"not a log at all").unwrap_err(), LogError::BadMagic);
    }

    /// Event codes are stored in logs (and fault codes shown in reports): pinned here so a
    /// reordered enum or a renumbered constant fails a test instead of misreading old logs.
    #[test]
    fn fault_and_event_codes_are_pinned() {
        use event_code::*;
        let faults = [
            (FaultKind::OperatorEStop, 0, "operator_estop"),
            (FaultKind::OverrunBurst, 1, "overrun_burst"),
            (FaultKind::StaleFeedback, 2, "stale_feedback"),
            (FaultKind::E2eErrors, 3, "e2e_errors"),
            (FaultKind::HeartbeatTimeout, 4, "heartbeat_timeout"),
            (FaultKind::DriveEmcy, 5, "drive_emcy"),
            (FaultKind::BusOff, 6, "bus_off"),
            (FaultKind::LimitViolation, 7, "limit_violation"),
            (FaultKind::PlantDiverged, 8, "plant_diverged"),
            (FaultKind::Other, 9, "other"),
            (FaultKind::TrackingError, 10, "tracking_error"),
        ];
        assert_eq!(faults.len(), FAULT_KINDS.len());
        for (i, (k, code, name)) in faults.into_iter().enumerate() {
            assert_eq!(fault_code(k), code);
            assert_eq!(FAULT_KINDS[i], k);
            assert_eq!(event_name(code), name);
        }
        let supervisor = [
            (LIMIT_ENGAGED, 0x100, "limit_engaged"),
            (LIMIT_RELEASED, 0x101, "limit_released"),
            (RAMP_STARTED, 0x102, "ramp_started"),
            (NEUTRAL_REACHED, 0x103, "neutral_reached"),
            (RAMP_TIMEOUT, 0x104, "ramp_timeout"),
            (FINISHED, 0x105, "finished"),
            (EVENTS_LOST, 0x1FF, "events_lost"),
        ];
        for (c, code, name) in supervisor {
            assert_eq!((c, event_name(c)), (code, name));
        }
        assert_eq!(event_name(11), "unknown");
        let ev = |kind| SupervisorEvent {
            cycle: 7,
            channel: Some(2),
            kind,
        };
        for (kind, code) in [
            (EventKind::LimitEngaged, LIMIT_ENGAGED),
            (EventKind::LimitReleased, LIMIT_RELEASED),
            (EventKind::RampStarted, RAMP_STARTED),
            (EventKind::NeutralReached, NEUTRAL_REACHED),
            (EventKind::RampTimeout, RAMP_TIMEOUT),
            (EventKind::Finished, FINISHED),
        ] {
            assert_eq!(LogEvent::from_supervisor(&ev(kind)).code, code);
        }
        let f = Fault {
            kind: FaultKind::BusOff,
            channel: None,
            cycle: 7,
            detail: 1,
        };
        assert_eq!(LogEvent::from_supervisor(&ev(EventKind::Fault(f))).code, 6);
    }

    /// Versions 3 and 4 are still read. Their header is today's without the trailing
    /// fields, and postcard writes `residual: None` and `planned_cycles: 0` as one zero byte
    /// each, so an old header frame is today's frame with its last bytes cut.
    #[test]
    fn version_3_and_4_logs_are_read() {
        let h = LogHeader {
            planned_cycles: 0,
            residual: None,
            ..header()
        };
        let mut payload = postcard::to_allocvec(&Record::Header(h.clone())).unwrap();
        let tail = {
            let mut b = Vec::new();
            encode_frame(&Record::Dropped { total: 3 }, &mut b);
            b
        };
        for version in [4u32, 3] {
            assert_eq!(
                payload.pop(),
                Some(0),
                "version {version}: the dropped field"
            );
            let mut b = MAGIC.to_vec();
            b.extend_from_slice(&version.to_le_bytes());
            b.extend_from_slice(&(payload.len() as u32).to_le_bytes());
            b.extend_from_slice(&crate::crc32::crc32(&payload).to_le_bytes());
            b.extend_from_slice(&payload);
            b.extend_from_slice(&tail);
            let p = parse(&b).unwrap();
            assert_eq!(p.header, h, "version {version}");
            assert_eq!(p.records, vec![Record::Dropped { total: 3 }]);
            assert_eq!(p.torn_at, None);
        }
        // What is newer than this build, or older than the oldest it reads, is refused.
        for v in [OLDEST_READ_VERSION - 1, FORMAT_VERSION + 1] {
            let mut b = file_header().to_vec();
            b[8..12].copy_from_slice(&v.to_le_bytes());
            assert!(matches!(parse(&b), Err(LogError::Version { found, .. }) if found == v));
        }
        assert_eq!(parse(&MAGIC[..]).unwrap_err(), LogError::BadMagic);
    }

    #[test]
    fn the_header_ties_a_log_to_its_model_file() {
        use crate::model::{FORMAT_VERSION as MODEL_VERSION, TireParams, file_crc32};
        let model = crate::synth::full_car(
            &crate::synth::CarParams::default(),
            &TireParams::default(),
            24,
            true,
            1,
        );
        assert!(!model.components.is_empty());
        let bytes = model.encode().unwrap();
        let crc = file_crc32(&bytes).unwrap();
        // The stored checksum is the CRC-32 of the payload after the 24-byte header.
        assert_eq!(crc, crate::crc32::crc32(&bytes[24..]));
        assert_eq!(file_crc32(&bytes[..23]), None);
        let mut h = header();
        h.model = model.name.clone();
        h.model_crc32 = crc;
        h.modes = model.n_modes() as u32;
        h.components = ComponentIdentity::of_model(&model);
        let name = model.components[0].name.clone();
        assert_eq!(h.check_model(&model, crc, Some(&name)), Ok(()));
        // The identity survives the file round trip.
        let (logger, _sink) = Logger::start(Vec::new(), h.clone(), 16).unwrap();
        let (log, _) = logger.finish(0, 0, "completed").unwrap();
        assert_eq!(parse(&log).unwrap().header, h);
        // Another model file (one changed mode frequency): refused by checksum, naming both.
        let mut other = model.clone();
        other.modes[3].frequency_hz *= 1.01;
        let other_crc = file_crc32(&other.encode().unwrap()).unwrap();
        assert_ne!(other_crc, crc);
        let e = h.check_model(&other, other_crc, None).unwrap_err();
        assert!(
            matches!(e, ModelMismatch::Checksum { log_crc32, model_crc32, .. }
            if log_crc32 == crc && model_crc32 == other_crc)
        );
        assert!(alloc::format!("{e}").contains(&alloc::format!("{crc:#010x}")));
        // A component whose stress data differ, with the file checksum matching (a log
        // header edited by hand or a forged file): caught by the component checksum.
        let mut changed = model.clone();
        changed.components[0].map[0] += 1e-6;
        assert_ne!(
            changed.components[0].data_crc32(),
            model.components[0].data_crc32()
        );
        assert!(matches!(
            h.check_model(&changed, crc, Some(&name)),
            Err(ModelMismatch::Component { .. })
        ));
        assert!(matches!(
            h.check_model(&model, crc, Some("no_such_part")),
            Err(ModelMismatch::UnknownComponent { .. })
        ));
        let mut old = h.clone();
        old.model_format_version = MODEL_VERSION + 1;
        assert!(matches!(
            old.check_model(&model, crc, None),
            Err(ModelMismatch::FormatVersion { .. })
        ));
        // A log of the previous format version is refused with a clear error.
        let mut v1 = log.clone();
        v1[8..12].copy_from_slice(&1u32.to_le_bytes());
        let e = parse(&v1).unwrap_err();
        assert_eq!(
            e,
            LogError::Version {
                found: 1,
                expected: FORMAT_VERSION
            }
        );
        assert!(alloc::format!("{e}").contains("older vpg"), "{e}");
    }

    #[test]
    fn a_full_queue_drops_and_counts_without_blocking() {
        // A writer that stalls (after the header) until released: the 16-message queue
        // fills and every further push is dropped, quickly.
        use std::sync::atomic::{AtomicBool, Ordering};
        struct Gate(Vec<u8>, std::sync::Arc<AtomicBool>, usize);
        impl std::io::Write for Gate {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                self.2 += 1;
                while self.2 > 1 && !self.1.load(Ordering::Acquire) {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
                self.0.extend_from_slice(b);
                Ok(b.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let release = std::sync::Arc::new(AtomicBool::new(false));
        let (logger, sink) =
            Logger::start(Gate(Vec::new(), release.clone(), 0), header(), 16).unwrap();
        let t0 = std::time::Instant::now();
        for c in 0..10_000 {
            sink.channels(c, &[1.0, 2.0]);
            if c == 100 {
                // Give the logger time to pop what is there and block in its write.
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        }
        assert!(t0.elapsed().as_millis() < 500, "pushing blocked");
        release.store(true, Ordering::Release);
        let dropped_now = sink.dropped();
        assert!(dropped_now > 9800, "{dropped_now}");
        let (w, stats) = logger.finish(10_000, 0, "completed").unwrap();
        let p = parse(&w.0).unwrap();
        let s = p.summary();
        assert_eq!(s.dropped, stats.dropped);
        assert_eq!(s.records + s.dropped, 10_000);
    }
}
