//! What a drive playback on the vehicle rig puts in and takes out: a drive's channels mapped
//! onto the rig's actuators, the response channels the rig measures (corner × quantity,
//! then the body accelerometers of the car on its pans), and the played part of a playback
//! log cut back out as response records. The playback run itself is [`crate::run::play`];
//! reading drive files is `profiles::drive::read_file`, drive iteration is
//! `offline::drive_iteration`.

use rt_core::log::ParsedLog;
use rt_core::model::Model;

use crate::rig::{RigConfig, SpecimenKind};

/// The quantities a vehicle rig measures per corner, as logged by the player and written
/// to response files (log suffixes; the unit is the suffix's,
/// [`rt_core::log_export::unit_of`]).
pub const RESPONSE_QUANTITIES: [&str; 4] = [
    "spindle_az_mps2",
    "force_n",
    "position_m",
    "damper_stroke_m",
];

/// A drive mapped onto a rig's actuators.
#[derive(Clone, Debug, PartialEq)]
pub struct MappedDrive {
    /// Per actuator, in the rig's order: positions (m) at the rig's rate.
    pub channels: Vec<Vec<f64>>,
    /// How the file's channels were mapped ("by name" or "by order").
    pub mapping: &'static str,
    /// The file's `TIME_TYPE` (DRIVE for a drive file).
    pub time_type: String,
}

/// Why a drive cannot be played on the rig as it is (the caller names the file).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveMapError {
    #[error(
        "sampled at {file_hz:.3} Hz; the rig runs at {rig_hz:.3} Hz: resample the drive to the rig's rate"
    )]
    Rate { file_hz: f64, rig_hz: f64 },
    #[error(
        "{} channel(s) ({}) for the rig's {} actuator(s) ({}): name them after the actuators or give one per actuator",
        names.len(), names.join(", "), actuators.len(), actuators.join(", ")
    )]
    Channels {
        names: Vec<String>,
        actuators: Vec<String>,
    },
    #[error("channel {index} ({name}), sample {sample}: {value} is not a position")]
    NotFinite {
        index: usize,
        name: String,
        sample: usize,
        value: f64,
    },
    #[error("no samples")]
    Empty,
}

/// Maps a drive's channels (`names`, sampled at `dt_s`) onto `rig`'s actuators: by name
/// (`FL`, or `FL.<anything>` as a response export names them) when every actuator finds
/// its channel, else in order when there are as many channels as actuators.
pub fn map_drive(
    names: &[String],
    dt_s: f64,
    data: &[Vec<f64>],
    time_type: &str,
    rig: &RigConfig,
) -> Result<MappedDrive, DriveMapError> {
    let want_dt = rig.dt_s();
    if (dt_s - want_dt).abs() > 1e-6 * want_dt {
        return Err(DriveMapError::Rate {
            file_hz: 1.0 / dt_s,
            rig_hz: 1.0 / want_dt,
        });
    }
    let acts: Vec<&str> = rig.actuators.iter().map(|a| a.channel.as_str()).collect();
    let by_name: Option<Vec<usize>> = acts
        .iter()
        .map(|a| {
            names
                .iter()
                .position(|n| n == a || n.split_once('.').is_some_and(|(head, _)| head == *a))
        })
        .collect();
    let (idx, mapping) = match by_name {
        Some(i) => (i, "by name"),
        None if names.len() == acts.len() => ((0..acts.len()).collect(), "by order"),
        None => {
            return Err(DriveMapError::Channels {
                names: names.to_vec(),
                actuators: acts.iter().map(|a| a.to_string()).collect(),
            });
        }
    };
    let channels: Vec<Vec<f64>> = idx.iter().map(|&i| data[i].clone()).collect();
    for (c, ch) in channels.iter().enumerate() {
        if let Some(k) = ch.iter().position(|v| !v.is_finite()) {
            return Err(DriveMapError::NotFinite {
                index: idx[c],
                name: names[idx[c]].clone(),
                sample: k,
                value: ch[k],
            });
        }
    }
    if channels.first().is_none_or(|c| c.is_empty()) {
        return Err(DriveMapError::Empty);
    }
    Ok(MappedDrive {
        channels,
        mapping,
        time_type: time_type.to_string(),
    })
}

/// The response channel names of a rig (corner × quantity, then the body accelerometers
/// of the vehicle on its pans) and their units.
pub fn response_names(rig: &RigConfig, model: &Model) -> (Vec<String>, Vec<String>) {
    let mut names: Vec<String> = rig
        .actuators
        .iter()
        .flat_map(|a| RESPONSE_QUANTITIES.map(|q| format!("{}.{q}", a.channel)))
        .collect();
    if rig
        .actuators
        .iter()
        .any(|a| a.specimen == SpecimenKind::Vehicle)
    {
        names.extend(model.accelerometer_channels());
    }
    let units = names
        .iter()
        .map(|n| rt_core::log_export::unit_of(n).to_string())
        .collect();
    (names, units)
}

/// Why the played samples cannot be cut from a log.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlayedLogError {
    #[error("the log is not a playback log (no play_sample)")]
    NotPlayback,
    #[error("the rig measures no channel {0}")]
    NoChannel(String),
    #[error("cycles {from}..{to} of the played drive are missing from the log")]
    Gap { from: u64, to: u64 },
}

/// The played part of a playback log (`play_sample` ≥ 0: ramps excluded), per named
/// channel. A gap in the played cycles is an error: a response with a hole is no response.
pub fn played_channels(log: &ParsedLog, names: &[String]) -> Result<Vec<Vec<f64>>, PlayedLogError> {
    let ch = &log.header.channels;
    let idx_of = |n: &str| ch.iter().position(|c| c == n);
    let sample = idx_of("play_sample").ok_or(PlayedLogError::NotPlayback)?;
    let idx: Vec<usize> = names
        .iter()
        .map(|n| idx_of(n).ok_or_else(|| PlayedLogError::NoChannel(n.clone())))
        .collect::<Result<_, _>>()?;
    let mut out = vec![Vec::new(); names.len()];
    let mut last: Option<u64> = None;
    for (cycle, row) in log.rows() {
        if row[sample] < 0.0 {
            continue;
        }
        if let Some(l) = last
            && cycle != l + 1
        {
            return Err(PlayedLogError::Gap {
                from: l + 1,
                to: cycle - 1,
            });
        }
        last = Some(cycle);
        for (o, &i) in out.iter_mut().zip(&idx) {
            o.push(row[i]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig() -> RigConfig {
        RigConfig::load_vehicle(None).unwrap()
    }

    #[test]
    fn drives_map_by_name_then_by_order() {
        let rig = rig();
        let dt = rig.dt_s();
        let data: Vec<Vec<f64>> = (0..4).map(|c| vec![c as f64 * 1e-3; 3]).collect();
        // Named out of order, with response-export suffixes: mapped by name.
        let names: Vec<String> = ["RR.x", "RL.x", "FR.x", "FL.x"].map(String::from).to_vec();
        let m = map_drive(&names, dt, &data, "DRIVE", &rig).unwrap();
        assert_eq!(m.mapping, "by name");
        assert_eq!(m.channels[0], data[3], "FL is the file's fourth channel");
        assert_eq!(m.channels[3], data[0]);
        // Unknown names, one per actuator: in order.
        let names: Vec<String> = ["a", "b", "c", "d"].map(String::from).to_vec();
        let m = map_drive(&names, dt, &data, "DRIVE", &rig).unwrap();
        assert_eq!((m.mapping, &m.channels[0]), ("by order", &data[0]));
        // Three unknown channels for four actuators: refused, naming both sides.
        let e = map_drive(&names[..3], dt, &data[..3], "DRIVE", &rig).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("3 channel(s) (a, b, c) for the rig's 4"),
            "{e}"
        );
        // The wrong rate, and a value that is no position.
        let e = map_drive(&names, 2.0 * dt, &data, "DRIVE", &rig).unwrap_err();
        assert!(matches!(e, DriveMapError::Rate { .. }), "{e}");
        let mut bad = data.clone();
        bad[2][1] = f64::NAN;
        let e = map_drive(&names, dt, &bad, "DRIVE", &rig).unwrap_err();
        assert_eq!(
            e.to_string(),
            "channel 2 (c), sample 1: NaN is not a position"
        );
    }
}
