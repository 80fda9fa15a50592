//! Why a run stopped: a latched supervisor fault put into words for the operator — its
//! kind, the channel with its actuator and CANopen node, the cycle, what the detail code
//! means (EMCY codes by name, see [`crate::emcy`]) and, where there is one, the remedy.
//! `vpg rig run` prints it as one line on stderr and puts it in its JSON (`stop_reason`).
//! Outside the loop (after the run), so it may allocate.

use crate::emcy;
use crate::rig::RigConfig;
use rt_core::io::{Fault, FaultKind};

/// A drive that reported Fault in its statusword before (or without) an EMCY: the master
/// reports `drive_emcy` with this bit set over the statusword, to tell it from an EMCY code
/// (EMCY codes are 16 bits).
pub const STATUSWORD_FAULT: u32 = 1 << 16;

/// A fault explained.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultReason {
    pub kind: &'static str,
    pub channel: Option<u8>,
    /// The actuator of the channel (rig TOML name) and its node.
    pub actuator: Option<String>,
    pub node: Option<u8>,
    pub cycle: u64,
    pub detail: u32,
    /// The EMCY code, for `drive_emcy` faults raised by an EMCY.
    pub emcy_code: Option<u16>,
    pub meaning: String,
    pub remedy: Option<String>,
}

impl FaultReason {
    /// `safe stop: drive_emcy at cycle 51, node 2 (actuator FR): EMCY 0x8250 RPDO timeout;
    /// remedy: …` — one line.
    pub fn line(&self) -> String {
        let mut s = format!("safe stop: {} at cycle {}", self.kind, self.cycle);
        match (&self.actuator, self.node, self.channel) {
            (Some(a), Some(n), _) => s.push_str(&format!(", node {n} (actuator {a})")),
            (_, _, Some(c)) => s.push_str(&format!(", channel {c}")),
            _ => {}
        }
        s.push_str(": ");
        s.push_str(&self.meaning);
        if let Some(r) = &self.remedy {
            s.push_str("; remedy: ");
            s.push_str(r);
        }
        s
    }
}

/// The first fault of a run: the earliest by cycle (the first listed among equals, as the
/// loop latched them).
pub fn first_fault(faults: &[Fault]) -> Option<&Fault> {
    faults.iter().min_by_key(|f| f.cycle)
}

/// Explains `f` of a run on `rig`; `stepped`: the controller ran `--clock stepped` over a
/// real bus (some remedies differ).
pub fn explain(rig: &RigConfig, f: &Fault, stepped: bool) -> FaultReason {
    let act = f.channel.and_then(|c| rig.actuators.get(c as usize));
    let node = act.map(|a| a.node);
    let who = match (act, f.channel) {
        (Some(a), _) => format!("node {} ({})", a.node, a.name),
        (None, Some(c)) => format!("channel {c}"),
        (None, None) => "the rig".to_string(),
    };
    let clock_hint = if stepped {
        " A stepped controller needs drives started with `vpg rig actuators --clock stepped`."
    } else {
        ""
    };
    let s = &rig.supervisor;
    let mut emcy_code = None;
    let (meaning, remedy): (String, Option<String>) = match f.kind {
        FaultKind::DriveEmcy if f.detail & STATUSWORD_FAULT != 0 => (
            format!(
                "{who} reported Fault in its statusword ({:#06x}) without an EMCY",
                f.detail & 0xFFFF
            ),
            Some("read the drive's error code (0x603F / 0x1003) and reset the fault".into()),
        ),
        FaultKind::DriveEmcy => {
            let code = (f.detail & 0xFFFF) as u16;
            emcy_code = Some(code);
            let m = emcy::describe(code);
            (
                format!("{who} sent {m} (class {})", m.class),
                m.remedy.map(str::to_string),
            )
        }
        FaultKind::StaleFeedback => (
            format!(
                "no fresh feedback from {who} for {} cycles (limit {})",
                f.detail, s.stale_feedback_cycles
            ),
            Some(format!(
                "check that the drive is on the bus and operational and that SYNC reaches it.{clock_hint}"
            )),
        ),
        FaultKind::HeartbeatTimeout => (
            format!(
                "no heartbeat from {who} for more than {} cycles",
                f.detail
            ),
            Some(format!(
                "check the drive's power and bus connection and its heartbeat producer (0x1017).{clock_hint}"
            )),
        ),
        FaultKind::E2eErrors => (
            format!(
                "{} damaged or out-of-sequence feedback frames from {who} within {} cycles",
                f.detail, s.e2e_window_cycles
            ),
            Some("check the bus (termination, cabling, bit rate) and that master and drive use the same PDO mapping and E2E settings".into()),
        ),
        FaultKind::BusOff => (
            format!("bus {} went bus-off", f.detail),
            Some("check termination, cabling and that every node uses the same bit rate".into()),
        ),
        FaultKind::LimitViolation => (
            format!(
                "{who} measured {} N, beyond its force limit {} N",
                f.detail,
                act.map(|a| a.max_force_n).unwrap_or(f64::NAN)
            ),
            Some("lower the drive's amplitude or check the specimen and the load cell".into()),
        ),
        FaultKind::OverrunBurst => (
            format!(
                "{} cycles overran their deadline within {} cycles",
                f.detail, s.overrun_window_cycles
            ),
            Some("run on an otherwise idle CPU with SCHED_FIFO permitted, or use `--clock stepped` for offline runs".into()),
        ),
        FaultKind::PlantDiverged => (
            format!("the plant's demand for {who} is not finite"),
            Some("check the model and the road (a step the model cannot follow, a bad file)".into()),
        ),
        FaultKind::TrackingError => (
            format!(
                "the measured response of {who} left the model's prediction (rms {})",
                f.detail
            ),
            Some("check the actuator's tuning and the specimen against the model, or the response tolerances of the rig TOML".into()),
        ),
        FaultKind::OperatorEStop => ("operator emergency stop".into(), None),
        FaultKind::Other => (
            match (f.channel, f.detail) {
                (Some(_), n) if n > 0 => format!("{who} booted again during the run (lost its state)"),
                _ => "the run could not start or did not finish its ramp-down in time".into(),
            },
            None,
        ),
    };
    FaultReason {
        kind: f.kind.as_str(),
        channel: f.channel,
        actuator: act.map(|a| a.name.clone()),
        node,
        cycle: f.cycle,
        detail: f.detail,
        emcy_code,
        meaning,
        remedy,
    }
}

/// The EMCY a `drive_emcy` fault carries, decoded by name (CiA 301 / CiA 402: 0x8611
/// following error, 0x8250 RPDO timeout, 0x5xxx hardware, 0x3xxx voltage ...), so that each
/// drive fault of a run report is named, not only its raw code. `None` for other kinds, for
/// a drive that reported Fault in its statusword without an EMCY, and for code 0 (no error).
pub fn emcy_of(f: &Fault) -> Option<emcy::EmcyMeaning> {
    if f.kind != FaultKind::DriveEmcy || f.detail & STATUSWORD_FAULT != 0 {
        return None;
    }
    let code = (f.detail & 0xFFFF) as u16;
    (code != 0).then(|| emcy::describe(code))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::RigMode;

    #[test]
    fn drive_faults_are_named_by_their_emcy() {
        let f = |kind, detail| Fault {
            kind,
            channel: Some(0),
            cycle: 7,
            detail,
        };
        let name = |x: Fault| emcy_of(&x).map(|m| (m.name, m.class, m.exact));
        assert_eq!(
            name(f(FaultKind::DriveEmcy, 0x8611)),
            Some((emcy::describe(0x8611).name, "control (CiA 402)", true))
        );
        assert_ne!(
            emcy::describe(0x8611).name,
            emcy::describe(0x8250).name,
            "distinct names"
        );
        // A code without an entry of its own gets its class (0x5xxx device hardware).
        assert_eq!(
            name(f(FaultKind::DriveEmcy, 0x5123)).map(|n| (n.1, n.2)),
            Some(("device hardware", false))
        );
        assert!(emcy_of(&f(FaultKind::DriveEmcy, STATUSWORD_FAULT | 0x08)).is_none());
        assert!(emcy_of(&f(FaultKind::HeartbeatTimeout, 0x8611)).is_none());
    }

    #[test]
    fn an_rpdo_timeout_says_node_cycle_name_and_remedy() {
        let rig = RigConfig::default_for(RigMode::Road);
        let f = Fault {
            kind: FaultKind::DriveEmcy,
            channel: Some(1),
            cycle: 51,
            detail: 0x8250,
        };
        let r = explain(&rig, &f, true);
        let line = r.line();
        let a = &rig.actuators[1];
        assert!(
            line.starts_with(&format!(
                "safe stop: drive_emcy at cycle 51, node {} (actuator {})",
                a.node, a.name
            )),
            "{line}"
        );
        assert!(line.contains("EMCY 0x8250 RPDO timeout"), "{line}");
        assert!(line.contains("--clock stepped"), "{line}");
        assert_eq!(r.emcy_code, Some(0x8250));
        assert!(!line.contains('\n'));
        assert_eq!(r.node, Some(a.node));
    }

    #[test]
    fn statusword_faults_and_other_kinds_are_told_apart() {
        let rig = RigConfig::default_for(RigMode::Road);
        let f = Fault {
            kind: FaultKind::DriveEmcy,
            channel: Some(0),
            cycle: 7,
            detail: STATUSWORD_FAULT | 0x0008,
        };
        let r = explain(&rig, &f, false);
        assert_eq!(r.emcy_code, None);
        assert!(r.meaning.contains("statusword (0x0008)"), "{}", r.meaning);
        let f = Fault {
            kind: FaultKind::StaleFeedback,
            channel: Some(2),
            cycle: 12,
            detail: 6,
        };
        let r = explain(&rig, &f, true);
        assert!(r.meaning.contains("for 6 cycles"), "{}", r.meaning);
        assert!(r.remedy.unwrap().contains("--clock stepped"));
        let faults = [
            Fault {
                kind: FaultKind::StaleFeedback,
                channel: Some(2),
                cycle: 12,
                detail: 6,
            },
            Fault {
                kind: FaultKind::DriveEmcy,
                channel: Some(0),
                cycle: 9,
                detail: 0x8611,
            },
        ];
        assert_eq!(first_fault(&faults).unwrap().cycle, 9);
    }
}
