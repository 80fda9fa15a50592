//! The rig configuration (`RIG.toml`): buses, actuator nodes with their limits, supervisor
//! thresholds, and the rig mode. Parsed and validated once at start-up; everything after
//! that borrows it. The documented defaults are the files in `rigs/` of the repository,
//! embedded here: a road-mode 4-poster on CAN FD, and damper-in-the-loop on classic CAN.

use crate::pdo::{
    Direction, ForceObject, MappedObject, MappingError, MappingKind, PdoCodec, Scaling,
};
use serde::Deserialize;
use std::path::Path;

/// The embedded default rig (road mode 4-poster).
pub const DEFAULT_ROAD_RIG: &str = include_str!("../../rigs/road-4poster.toml");
/// The embedded damper-in-the-loop rig (hil mode).
pub const DEFAULT_HIL_RIG: &str = include_str!("../../rigs/hil-damper.toml");
/// The 4-poster with the whole vehicle as its specimen (drive playback and iteration).
pub const VEHICLE_RIG: &str = include_str!("../../rigs/vehicle-4poster.toml");
/// A 4-poster of off-the-shelf CiA 402 drives: standard CSP mapping, two classic buses.
pub const CSP_4POSTER_RIG: &str = include_str!("../../rigs/csp-4poster.toml");

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RigMode {
    /// 4-poster: wheel pans follow the road under each tire.
    Road,
    /// Component in the loop: the actuator imposes a model displacement on a specimen and
    /// its measured force goes back into the model.
    Hil,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpecimenKind {
    /// A vehicle corner (quarter car) standing on the wheel pan.
    Corner,
    /// A physical damper between the actuator and a fixed crosshead.
    Damper,
    /// The whole modal car standing on the wheel pans (the model file given to the run or
    /// to `vpg rig actuators --model`): the rt-core plant with its tires on pans. Its
    /// drives also send the corner's sensors (spindle acceleration, damper stroke) in
    /// TPDO2 ([`crate::drive::SENSOR_TPDO`]).
    Vehicle,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigSection {
    pub name: String,
    pub mode: RigMode,
    #[serde(default = "default_cycle_hz")]
    pub cycle_hz: f64,
    /// hil mode: the model element the specimen replaces.
    #[serde(default)]
    pub element: Option<String>,
}

fn default_cycle_hz() -> f64 {
    1000.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    pub name: String,
    /// CAN FD (with bit-rate switch) instead of classic CAN.
    #[serde(default)]
    pub fd: bool,
    pub bitrate_bps: f64,
    /// CAN FD data-phase bit rate; ignored for classic buses.
    #[serde(default)]
    pub data_bitrate_bps: Option<f64>,
    #[serde(default = "default_max_load")]
    pub max_load_percent: f64,
    /// SYNC counter overflow written to every node's 0x1019: 0 (the CiA 301 default) sends
    /// SYNC with DLC 0; 2..=240 adds a counter byte running 1..=value.
    #[serde(default)]
    pub sync_counter_overflow: u8,
}

fn default_max_load() -> f64 {
    70.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorConfig {
    pub stale_feedback_cycles: u32,
    pub e2e_error_limit: u32,
    pub e2e_window_cycles: u32,
    pub heartbeat_timeout_cycles: u32,
    pub overrun_limit: u32,
    pub overrun_window_cycles: u32,
    pub ramp_timeout_cycles: u32,
    pub neutral_tolerance_m: f64,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        Self {
            stale_feedback_cycles: 5,
            e2e_error_limit: 5,
            e2e_window_cycles: 100,
            heartbeat_timeout_cycles: 350,
            overrun_limit: 5,
            overrun_window_cycles: 100,
            ramp_timeout_cycles: 3000,
            neutral_tolerance_m: 0.0005,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    pub name: String,
    /// CANopen node ID, 1..=126 (127 is the controller's own heartbeat).
    pub node: u8,
    pub bus: String,
    /// The model channel the actuator plays (road: FL FR RL RR; hil: the element name).
    pub channel: String,
    #[serde(default)]
    pub neutral_m: f64,
    /// Allowed travel either side of neutral.
    pub stroke_m: f64,
    pub max_velocity_mps: f64,
    pub max_acceleration_mps2: f64,
    pub max_force_n: f64,
    pub specimen: SpecimenKind,
    /// Closed position-loop bandwidth of the virtual servo-hydraulic actuator.
    #[serde(default = "default_bandwidth")]
    pub bandwidth_hz: f64,
    /// PDO mapping: `standard` (CiA 402 CSP, the default for off-the-shelf drives) or
    /// `e2e` (our CRC + counter objects 0x2000/0x2001 in front; drives that support them).
    #[serde(default)]
    pub pdo_mapping: MappingKind,
    /// Position scaling: drive increments per metre of actuator travel (0x607A/0x6064).
    #[serde(default = "default_increments_per_m")]
    pub increments_per_m: f64,
    /// The TPDO object that carries force feedback, with its scaling (none: no force).
    #[serde(default)]
    pub force: Option<ForceConfig>,
    /// Expected 0x1000 device type (exact); without it the profile (low 16 bits) must be
    /// 402.
    #[serde(default)]
    pub device_type: Option<u32>,
    /// Expected 0x1018 identity; the entries given must match.
    #[serde(default)]
    pub identity: IdentityConfig,
    /// Heartbeat producer period of the node (0x1017).
    #[serde(default = "default_heartbeat_ms")]
    pub heartbeat_ms: u16,
    /// Following-error window (0x6065), in metres of travel.
    #[serde(default = "default_following_error")]
    pub following_error_window_m: f64,
}

fn default_bandwidth() -> f64 {
    50.0
}
fn default_increments_per_m() -> f64 {
    1e6
}
fn default_heartbeat_ms() -> u16 {
    100
}
fn default_following_error() -> f64 {
    0.02
}

/// `force = { object = "0x2011:00", bits = 16, signed = true, n_per_unit = 1.0 }`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceConfig {
    /// `"INDEX:SUB"` in hex, e.g. `"0x6077:00"` (torque actual) or `"0x2011:00"` (our drives' load cell).
    pub object: String,
    #[serde(default = "default_force_bits")]
    pub bits: u8,
    #[serde(default = "default_true")]
    pub signed: bool,
    /// Newtons per unit of the object (for 0x6077: rated torque 0x6076 / 1000 × N per N·m).
    pub n_per_unit: f64,
}

fn default_force_bits() -> u8 {
    32
}
fn default_true() -> bool {
    true
}

/// Expected 0x1018 identity entries (any subset).
#[derive(Debug, Clone, Copy, Default, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct IdentityConfig {
    pub vendor_id: Option<u32>,
    pub product_code: Option<u32>,
    pub revision: Option<u32>,
    pub serial: Option<u32>,
}

impl IdentityConfig {
    /// (0x1018 sub-index, name, expected value) of each configured entry.
    pub fn entries(&self) -> impl Iterator<Item = (u8, &'static str, u32)> {
        [
            (1, "vendor_id", self.vendor_id),
            (2, "product_code", self.product_code),
            (3, "revision", self.revision),
            (4, "serial", self.serial),
        ]
        .into_iter()
        .filter_map(|(s, n, v)| v.map(|v| (s, n, v)))
    }
}

/// Parses `"0x2011:00"` (hex index, hex sub-index).
pub fn parse_object(s: &str) -> Option<(u16, u8)> {
    let (i, sub) = s.split_once(':')?;
    let i = i
        .strip_prefix("0x")
        .or_else(|| i.strip_prefix("0X"))
        .unwrap_or(i);
    let sub = sub.strip_prefix("0x").unwrap_or(sub);
    Some((
        u16::from_str_radix(i, 16).ok()?,
        u8::from_str_radix(sub, 16).ok()?,
    ))
}

impl ActuatorConfig {
    /// The force object of this node, as the codec needs it.
    pub fn force_object(&self) -> Option<ForceObject> {
        let f = self.force.as_ref()?;
        let (index, sub) = parse_object(&f.object)?;
        Some(ForceObject {
            object: MappedObject::new(index, sub, f.bits),
            signed: f.signed,
            n_per_unit: f.n_per_unit,
        })
    }
    /// The codec of this node's setpoint PDO (RPDO1, COB-ID 0x200 + node).
    pub fn rpdo_codec(&self, fd: bool) -> Result<PdoCodec, MappingError> {
        PdoCodec::builtin(
            self.pdo_mapping,
            crate::canopen::COB_RPDO1 + self.node as u16,
            Direction::Rpdo,
            fd,
            None,
        )
    }
    /// The codec of this node's feedback PDO (TPDO1, COB-ID 0x180 + node).
    pub fn tpdo_codec(&self, fd: bool) -> Result<PdoCodec, MappingError> {
        PdoCodec::builtin(
            self.pdo_mapping,
            crate::canopen::COB_TPDO1 + self.node as u16,
            Direction::Tpdo,
            fd,
            self.force_object().as_ref(),
        )
    }
    /// Position scaling with this node's travel.
    pub fn scaling(&self) -> Scaling {
        Scaling::new(self.increments_per_m, self.neutral_m, self.stroke_m)
    }
}

/// What the controller does when a channel's measured response leaves the model's
/// prediction by more than the tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ResponseAction {
    /// Log a warning event with its cycle; the run goes on.
    Warn,
    /// Latch a `tracking_error` fault: the supervisor's safe stop.
    Fault,
}

/// `[response]`: the comparison of each rig point's measured feedback with the response the
/// model predicts (see `rig_io::response`). Default: 100-cycle window, 1 mm, 2500 N, warn.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResponseConfig {
    /// Time constant (cycles) of the moving RMS of the error that the tolerances apply to.
    pub window_cycles: u32,
    /// Moving-RMS position error (m) beyond which the action is taken.
    pub position_tolerance_m: f64,
    /// Moving-RMS force error (N, dynamic load) beyond which the action is taken; road mode.
    pub force_tolerance_n: f64,
    pub action: ResponseAction,
}

impl Default for ResponseConfig {
    fn default() -> Self {
        Self {
            window_cycles: 100,
            position_tolerance_m: 0.001,
            force_tolerance_n: 2500.0,
            action: ResponseAction::Warn,
        }
    }
}

/// A whole rig.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    pub rig: RigSection,
    #[serde(rename = "bus")]
    pub buses: Vec<BusConfig>,
    #[serde(default)]
    pub supervisor: SupervisorConfig,
    #[serde(default)]
    pub response: ResponseConfig,
    #[serde(rename = "actuator")]
    pub actuators: Vec<ActuatorConfig>,
}

/// A rig file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: {field}: {what}")]
    Invalid {
        file: String,
        field: String,
        what: String,
    },
}

impl RigConfig {
    /// Parses and validates rig TOML; `file` names the source in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, RigError> {
        let cfg: RigConfig = toml::from_str(text).map_err(|e| RigError::Parse {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        cfg.validate(file)?;
        Ok(cfg)
    }

    /// Reads a rig file, or the embedded default road rig when `path` is `None`.
    pub fn load(path: Option<&Path>) -> Result<Self, RigError> {
        match path {
            None => Self::from_toml(DEFAULT_ROAD_RIG, "<default rig>"),
            Some(p) => {
                let file = p.display().to_string();
                let text = std::fs::read_to_string(p).map_err(|source| RigError::Read {
                    file: file.clone(),
                    source,
                })?;
                Self::from_toml(&text, &file)
            }
        }
    }

    /// Reads a rig file, or the embedded vehicle 4-poster ([`VEHICLE_RIG`]) when `path` is
    /// `None`: the rig drive playback and iteration default to.
    pub fn load_vehicle(path: Option<&Path>) -> Result<Self, RigError> {
        match path {
            Some(p) => Self::load(Some(p)),
            None => Self::from_toml(VEHICLE_RIG, "<vehicle rig>"),
        }
    }

    /// The default rig for a mode.
    pub fn default_for(mode: RigMode) -> Self {
        let (text, name) = match mode {
            RigMode::Road => (DEFAULT_ROAD_RIG, "<default road rig>"),
            RigMode::Hil => (DEFAULT_HIL_RIG, "<default hil rig>"),
        };
        Self::from_toml(text, name).expect("embedded rig files are valid")
    }

    /// Cycle time in seconds.
    pub fn dt_s(&self) -> f64 {
        1.0 / self.rig.cycle_hz
    }

    /// Shortest and longest heartbeat producer period (0x1017) of the rig's nodes, in
    /// seconds (the default 100 ms for a rig without actuators).
    pub fn heartbeat_period_s(&self) -> (f64, f64) {
        let ms = self.actuators.iter().map(|a| a.heartbeat_ms);
        let lo = ms.clone().min().unwrap_or_else(default_heartbeat_ms);
        let hi = ms.max().unwrap_or_else(default_heartbeat_ms);
        (lo as f64 * 1e-3, hi as f64 * 1e-3)
    }

    pub fn bus_index(&self, name: &str) -> Option<usize> {
        self.buses.iter().position(|b| b.name == name)
    }

    fn validate(&self, file: &str) -> Result<(), RigError> {
        let bad = |field: String, what: &str| RigError::Invalid {
            file: file.to_string(),
            field,
            what: what.to_string(),
        };
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(self.rig.cycle_hz) || self.rig.cycle_hz > 20_000.0 {
            return Err(bad(
                "rig.cycle_hz".into(),
                "expected a rate in (0, 20000] Hz",
            ));
        }
        if self.buses.is_empty() {
            return Err(bad("bus".into(), "at least one [[bus]] is needed"));
        }
        for (i, b) in self.buses.iter().enumerate() {
            let f = |k: &str| format!("bus[{i}] ({}).{k}", b.name);
            if self.buses[..i].iter().any(|o| o.name == b.name) {
                return Err(bad(f("name"), "duplicate bus name"));
            }
            if !pos(b.bitrate_bps) || b.bitrate_bps > 1_000_000.0 {
                return Err(bad(
                    f("bitrate_bps"),
                    "expected a nominal bit rate in (0, 1000000] bit/s",
                ));
            }
            if b.fd {
                match b.data_bitrate_bps {
                    Some(d) if pos(d) && d >= b.bitrate_bps && d <= 12_000_000.0 => {}
                    _ => {
                        return Err(bad(
                            f("data_bitrate_bps"),
                            "CAN FD needs a data bit rate between the nominal rate and 12 Mbit/s",
                        ));
                    }
                }
            }
            if !pos(b.max_load_percent) || b.max_load_percent > 100.0 {
                return Err(bad(f("max_load_percent"), "expected (0, 100]"));
            }
            if b.sync_counter_overflow == 1 || b.sync_counter_overflow > 240 {
                return Err(bad(
                    f("sync_counter_overflow"),
                    "expected 0 (SYNC without counter) or 2..=240 (CiA 301 0x1019)",
                ));
            }
        }
        if self.actuators.is_empty() {
            return Err(bad(
                "actuator".into(),
                "at least one [[actuator]] is needed",
            ));
        }
        for (i, a) in self.actuators.iter().enumerate() {
            let f = |k: &str| format!("actuator[{i}] ({}).{k}", a.name);
            if !(1..crate::canopen::MASTER_NODE).contains(&a.node) {
                return Err(bad(
                    f("node"),
                    "expected a CANopen node ID in 1..=126 (127 is the controller's heartbeat)",
                ));
            }
            if self.actuators[..i].iter().any(|o| o.node == a.node) {
                return Err(bad(f("node"), "duplicate node ID"));
            }
            if self.actuators[..i].iter().any(|o| o.channel == a.channel) {
                return Err(bad(f("channel"), "duplicate channel"));
            }
            if self.bus_index(&a.bus).is_none() {
                return Err(bad(f("bus"), "no [[bus]] of that name"));
            }
            if !a.neutral_m.is_finite() || a.neutral_m.abs() > 0.3 {
                return Err(bad(f("neutral_m"), "expected a finite offset within 0.3 m"));
            }
            if !pos(a.stroke_m) || a.neutral_m.abs() + a.stroke_m > 0.32 {
                return Err(bad(
                    f("stroke_m"),
                    "expected a positive stroke with |neutral| + stroke <= 0.32 m",
                ));
            }
            // Positions travel as i32 increments (0x607A/0x6064): the travel must fit, and
            // one increment must resolve it (at least 1 per mm).
            if !pos(a.increments_per_m)
                || a.increments_per_m < 1e3
                || (a.neutral_m.abs() + a.stroke_m) * a.increments_per_m > i32::MAX as f64
            {
                return Err(bad(
                    f("increments_per_m"),
                    "expected at least 1000 increments per metre, with the travel within i32 increments",
                ));
            }
            if !(pos(a.following_error_window_m) && a.following_error_window_m <= 2.0 * a.stroke_m)
            {
                return Err(bad(
                    f("following_error_window_m"),
                    "expected a positive distance up to twice the stroke",
                ));
            }
            if a.heartbeat_ms == 0 {
                return Err(bad(f("heartbeat_ms"), "expected a period of at least 1 ms"));
            }
            if let Some(fc) = &a.force {
                if parse_object(&fc.object).is_none() {
                    return Err(bad(
                        f("force.object"),
                        "expected \"INDEX:SUB\" in hex, e.g. \"0x2011:00\"",
                    ));
                }
                if !matches!(fc.bits, 8 | 16 | 32) {
                    return Err(bad(f("force.bits"), "expected 8, 16 or 32"));
                }
                if !pos(fc.n_per_unit) {
                    return Err(bad(f("force.n_per_unit"), "expected a positive scale"));
                }
                let full = if fc.signed {
                    (1u64 << (fc.bits - 1)) as f64 - 1.0
                } else {
                    ((1u64 << fc.bits) - 1) as f64
                };
                if a.max_force_n > full * fc.n_per_unit {
                    return Err(bad(
                        f("max_force_n"),
                        "exceeds the range of the force object with its scaling",
                    ));
                }
            }
            let fd = self.bus_index(&a.bus).is_some_and(|b| self.buses[b].fd);
            for r in [a.rpdo_codec(fd), a.tpdo_codec(fd)] {
                if let Err(e) = r {
                    return Err(bad(f("pdo_mapping"), &e.to_string()));
                }
            }
            if !pos(a.max_velocity_mps) {
                return Err(bad(f("max_velocity_mps"), "expected a positive number"));
            }
            if !pos(a.max_acceleration_mps2) {
                return Err(bad(
                    f("max_acceleration_mps2"),
                    "expected a positive number",
                ));
            }
            if !pos(a.max_force_n) {
                return Err(bad(f("max_force_n"), "expected a positive force"));
            }
            if !pos(a.bandwidth_hz) || a.bandwidth_hz > 0.2 * self.rig.cycle_hz {
                return Err(bad(
                    f("bandwidth_hz"),
                    "expected a positive bandwidth below a fifth of the cycle rate",
                ));
            }
        }
        let s = &self.supervisor;
        for (k, v) in [
            ("stale_feedback_cycles", s.stale_feedback_cycles),
            ("e2e_error_limit", s.e2e_error_limit),
            ("e2e_window_cycles", s.e2e_window_cycles),
            ("heartbeat_timeout_cycles", s.heartbeat_timeout_cycles),
            ("overrun_limit", s.overrun_limit),
            ("overrun_window_cycles", s.overrun_window_cycles),
            ("ramp_timeout_cycles", s.ramp_timeout_cycles),
        ] {
            if v == 0 {
                return Err(bad(format!("supervisor.{k}"), "expected at least 1"));
            }
        }
        if !pos(s.neutral_tolerance_m) {
            return Err(bad(
                "supervisor.neutral_tolerance_m".into(),
                "expected a positive distance",
            ));
        }
        let r = &self.response;
        if r.window_cycles == 0 || r.window_cycles > 1_000_000 {
            return Err(bad(
                "response.window_cycles".into(),
                "expected 1..=1000000 cycles",
            ));
        }
        if !pos(r.position_tolerance_m) {
            return Err(bad(
                "response.position_tolerance_m".into(),
                "expected a positive distance",
            ));
        }
        if !pos(r.force_tolerance_n) {
            return Err(bad(
                "response.force_tolerance_n".into(),
                "expected a positive force",
            ));
        }
        for (i, a) in self.actuators.iter().enumerate() {
            if self.rig.mode == RigMode::Hil
                && a.specimen == SpecimenKind::Damper
                && a.force.is_none()
            {
                return Err(bad(
                    format!("actuator[{i}] ({}).force", a.name),
                    "a damper in the loop needs its measured force: map a force object",
                ));
            }
            if a.specimen == SpecimenKind::Vehicle
                && self
                    .buses
                    .iter()
                    .find(|b| b.name == a.bus)
                    .is_some_and(|b| !b.fd)
            {
                return Err(bad(
                    format!("actuator[{i}] ({}).specimen", a.name),
                    "a vehicle's sensors come in one CAN FD frame of the rig's DAQ module: put its actuators on an FD bus (fd = true)",
                ));
            }
            if self.rig.mode == RigMode::Hil && a.specimen == SpecimenKind::Vehicle {
                return Err(bad(
                    format!("actuator[{i}] ({}).specimen", a.name),
                    "a vehicle stands on the pans of a road rig: use mode = \"road\"",
                ));
            }
        }
        if self.rig.mode == RigMode::Hil && self.rig.element.is_none() {
            return Err(bad(
                "rig.element".into(),
                "hil mode needs the model element the specimen replaces",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_rigs_are_valid() {
        let r = RigConfig::default_for(RigMode::Road);
        assert_eq!(r.actuators.len(), 4);
        assert!(r.buses[0].fd);
        let h = RigConfig::default_for(RigMode::Hil);
        assert_eq!(h.rig.element.as_deref(), Some("damper_FL"));
        assert_eq!(h.actuators[0].specimen, SpecimenKind::Damper);
    }

    #[test]
    fn errors_name_the_field() {
        let bad = DEFAULT_ROAD_RIG.replacen("node = 2", "node = 1", 1);
        let e = RigConfig::from_toml(&bad, "r.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.toml") && e.contains("actuator[1] (FR).node"),
            "{e}"
        );
        let bad = DEFAULT_ROAD_RIG.replacen("stroke_m = 0.125", "stroke_m = nan", 1);
        let e = RigConfig::from_toml(&bad, "r.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("actuator[0] (FL).stroke_m"), "{e}");
        let bad = DEFAULT_ROAD_RIG.replacen("bus = \"can0\"", "bus = \"can9\"", 1);
        let e = RigConfig::from_toml(&bad, "r.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("bus"), "{e}");
        let bad = DEFAULT_ROAD_RIG.replacen("cycle_hz", "cycle_khz", 1);
        let e = RigConfig::from_toml(&bad, "r.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.toml") && e.contains("cycle_khz") && e.contains("line"),
            "{e}"
        );
    }
}
