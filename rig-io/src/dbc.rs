//! A DBC file for the rig: every frame the rig sends, with its signals, so that standard CAN
//! tools (candump + cantools, CANalyzer, SavvyCAN) decode a capture of a run. Generated from
//! the same constants and PDO mappings the encoder uses ([`crate::canopen`],
//! [`crate::pdo`]: every mapped object a signal at its bit offset), so the two cannot drift
//! apart.
//!
//! CAN FD PDOs are marked with the Vector attribute `VFrameFormat` = `StandardCAN_FD`.

use crate::canopen::{
    COB_EMCY, COB_HEARTBEAT, COB_NMT, COB_RPDO1, COB_SYNC, COB_TPDO1, MASTER_NODE,
};
use crate::pdo::{
    OBJ_CONTROLWORD, OBJ_E2E_RPDO_COUNTER, OBJ_E2E_RPDO_CRC, OBJ_E2E_TPDO_COUNTER,
    OBJ_E2E_TPDO_CRC, OBJ_POSITION_ACTUAL, OBJ_STATUSWORD, OBJ_TARGET_POSITION, PdoCodec,
};
use crate::rig::RigConfig;
use std::fmt::Write;

/// DBC node name of the controller.
pub const CONTROLLER: &str = "VPG_Controller";

fn ident(s: &str) -> String {
    let mut out: String = s
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !out.starts_with(|c: char| c.is_ascii_alphabetic()) {
        out.insert(0, 'N');
    }
    out
}

type Sg<'a> = dyn Fn(&mut String, &str, u32, u32, bool, f64, f64, f64, &str, &str) + 'a;

/// One signal per mapped object of a PDO, named by what it means to the rig.
fn pdo_signals(
    s: &mut String,
    codec: &PdoCodec,
    n: &str,
    scale: f64,
    (lo, hi): (f64, f64),
    rx: &str,
    sg: &Sg<'_>,
) {
    let rpdo = codec.dir == crate::pdo::Direction::Rpdo;
    for (o, at) in codec.offsets() {
        let bits = o.bits as u32;
        let umax = ((1u64 << bits) - 1) as f64;
        match (o.index, o.sub) {
            (OBJ_E2E_RPDO_CRC | OBJ_E2E_TPDO_CRC, 0) => {
                let name = if rpdo { "SetpointCRC" } else { "FeedbackCRC" };
                sg(
                    s,
                    &format!("{n}_{name}"),
                    at,
                    8,
                    false,
                    1.0,
                    0.0,
                    255.0,
                    "",
                    rx,
                );
            }
            (OBJ_E2E_RPDO_COUNTER | OBJ_E2E_TPDO_COUNTER, 0) => {
                let name = if rpdo {
                    "SetpointCounter"
                } else {
                    "FeedbackCounter"
                };
                sg(
                    s,
                    &format!("{n}_{name}"),
                    at,
                    4,
                    false,
                    1.0,
                    0.0,
                    14.0,
                    "",
                    rx,
                );
            }
            (OBJ_CONTROLWORD, 0) => sg(
                s,
                &format!("{n}_Controlword"),
                at,
                16,
                false,
                1.0,
                0.0,
                umax,
                "",
                rx,
            ),
            (OBJ_STATUSWORD, 0) => sg(
                s,
                &format!("{n}_Statusword"),
                at,
                16,
                false,
                1.0,
                0.0,
                umax,
                "",
                rx,
            ),
            (OBJ_TARGET_POSITION, 0) => sg(
                s,
                &format!("{n}_PositionSetpoint"),
                at,
                32,
                true,
                scale,
                lo,
                hi,
                "m",
                rx,
            ),
            (OBJ_POSITION_ACTUAL, 0) => sg(
                s,
                &format!("{n}_Position"),
                at,
                32,
                true,
                scale,
                i32::MIN as f64 * scale,
                i32::MAX as f64 * scale,
                "m",
                rx,
            ),
            _ => match codec.force_scaling() {
                Some((signed, k)) if codec.force_offset() == Some(at) && !rpdo => {
                    let (mn, mx) = if signed {
                        (
                            -((1u64 << (bits - 1)) as f64),
                            ((1u64 << (bits - 1)) - 1) as f64,
                        )
                    } else {
                        (0.0, umax)
                    };
                    sg(
                        s,
                        &format!("{n}_Force"),
                        at,
                        bits,
                        signed,
                        k,
                        mn * k,
                        mx * k,
                        "N",
                        rx,
                    )
                }
                _ => sg(
                    s,
                    &format!("{n}_Obj{:04X}sub{:02X}", o.index, o.sub),
                    at,
                    bits,
                    false,
                    1.0,
                    0.0,
                    umax,
                    "",
                    rx,
                ),
            },
        }
    }
}

/// Writes the DBC text for a rig.
pub fn rig_dbc(rig: &RigConfig) -> String {
    let mut s = String::new();
    let nodes: Vec<String> = rig.actuators.iter().map(|a| ident(&a.name)).collect();
    let all = nodes.join(",");
    let _ = writeln!(s, "VERSION \"vpg rig {}\"", ident(&rig.rig.name));
    s.push_str("\nNS_ :\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tCM_\n\nBS_:\n\n");
    let _ = writeln!(s, "BU_: {CONTROLLER} {}", nodes.join(" "));
    s.push('\n');

    let sg = |s: &mut String,
              name: &str,
              start: u32,
              size: u32,
              signed: bool,
              factor: f64,
              min: f64,
              max: f64,
              unit: &str,
              rx: &str| {
        let _ = writeln!(
            s,
            " SG_ {name} : {start}|{size}@1{} ({factor:e},0) [{min}|{max}] \"{unit}\" {rx}",
            if signed { '-' } else { '+' }
        );
    };

    let _ = writeln!(s, "BO_ {COB_NMT} NMT: 2 {CONTROLLER}");
    sg(
        &mut s,
        "NMT_Command",
        0,
        8,
        false,
        1.0,
        0.0,
        255.0,
        "",
        &all,
    );
    sg(&mut s, "NMT_Node", 8, 8, false, 1.0, 0.0, 127.0, "", &all);
    s.push('\n');
    let _ = writeln!(
        s,
        "BO_ {} Heartbeat_{CONTROLLER}: 1 {CONTROLLER}",
        COB_HEARTBEAT + MASTER_NODE as u16
    );
    sg(
        &mut s,
        "Controller_NMTState",
        0,
        8,
        false,
        1.0,
        0.0,
        127.0,
        "",
        &all,
    );
    s.push('\n');
    // SYNC carries a counter where a bus's 0x1019 asks for one (DLC 0 otherwise).
    let sync_max = rig
        .buses
        .iter()
        .map(|b| b.sync_counter_overflow)
        .max()
        .unwrap_or(0);
    if sync_max == 0 {
        let _ = writeln!(s, "BO_ {COB_SYNC} SYNC: 0 {CONTROLLER}");
    } else {
        let _ = writeln!(s, "BO_ {COB_SYNC} SYNC: 1 {CONTROLLER}");
        sg(
            &mut s,
            "SYNC_Counter",
            0,
            8,
            false,
            1.0,
            1.0,
            sync_max as f64,
            "",
            &all,
        );
    }
    s.push('\n');

    for (a, n) in rig.actuators.iter().zip(&nodes) {
        let node = a.node as u16;
        let fd = rig.buses[rig.bus_index(&a.bus).expect("validated")].fd;
        let scale = 1.0 / a.increments_per_m;
        let (lo, hi) = (a.neutral_m - a.stroke_m, a.neutral_m + a.stroke_m);
        for (codec, rx, tx, is_rpdo) in [
            (a.rpdo_codec(fd), n.as_str(), CONTROLLER, true),
            (a.tpdo_codec(fd), CONTROLLER, n.as_str(), false),
        ] {
            let Ok(codec) = codec else { continue };
            let (kind, id) = if is_rpdo {
                ("RPDO1", COB_RPDO1 + node)
            } else {
                ("TPDO1", COB_TPDO1 + node)
            };
            let _ = writeln!(s, "BO_ {id} {kind}_{n}: {} {tx}", codec.frame_len());
            pdo_signals(&mut s, &codec, n, scale, (lo, hi), rx, &sg);
            s.push('\n');
        }
        // SDO (the controller's boot-up configuration, any tool's reads): command byte,
        // multiplexer (index, sub-index) and the expedited data; segments reuse the bytes.
        for (id, name, tx, rx) in [
            (
                crate::sdo::COB_SDO_RX + node,
                "SDOrx",
                CONTROLLER,
                n.as_str(),
            ),
            (
                crate::sdo::COB_SDO_TX + node,
                "SDOtx",
                n.as_str(),
                CONTROLLER,
            ),
        ] {
            let _ = writeln!(s, "BO_ {id} {name}_{n}: 8 {tx}");
            for (sig, start, size, max) in [
                ("Command", 0, 8, 255.0),
                ("Index", 8, 16, 65535.0),
                ("SubIndex", 24, 8, 255.0),
                ("Data", 32, 32, 4294967295.0),
            ] {
                sg(
                    &mut s,
                    &format!("{n}_{name}_{sig}"),
                    start,
                    size,
                    false,
                    1.0,
                    0.0,
                    max,
                    "",
                    rx,
                );
            }
            s.push('\n');
        }
        let _ = writeln!(s, "BO_ {} Heartbeat_{n}: 1 {n}", COB_HEARTBEAT + node);
        sg(
            &mut s,
            &format!("{n}_NMTState"),
            0,
            8,
            false,
            1.0,
            0.0,
            127.0,
            "",
            CONTROLLER,
        );
        s.push('\n');
        let _ = writeln!(s, "BO_ {} EMCY_{n}: 8 {n}", COB_EMCY + node);
        sg(
            &mut s,
            &format!("{n}_ErrorCode"),
            0,
            16,
            false,
            1.0,
            0.0,
            65535.0,
            "",
            CONTROLLER,
        );
        sg(
            &mut s,
            &format!("{n}_ErrorRegister"),
            16,
            8,
            false,
            1.0,
            0.0,
            255.0,
            "",
            CONTROLLER,
        );
        sg(
            &mut s,
            &format!("{n}_ErrorInfo"),
            24,
            40,
            false,
            1.0,
            0.0,
            1099511627775.0,
            "",
            CONTROLLER,
        );
        s.push('\n');
    }

    s.push_str("CM_ \"Generated by vpg rig dbc from the rig's PDO mappings. With the E2E mapping, PDO byte 0 is a CRC-8/SAE-J1850 over the data ID (the COB-ID, little endian) and the bytes after it; the low nibble of byte 1 is the alive counter 0..14. Positions in metres (the drive's increments scaled), forces in newtons.\";\n");
    s.push_str("BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"J1939PG\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"StandardCAN_FD\",\"ExtendedCAN_FD\";\n");
    s.push_str("BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN\";\n");
    for (a, n) in rig.actuators.iter().zip(&nodes) {
        let bus = &rig.buses[rig.bus_index(&a.bus).expect("validated")];
        if bus.fd {
            for id in [COB_RPDO1, COB_TPDO1] {
                let _ = writeln!(s, "BA_ \"VFrameFormat\" BO_ {} 14;", id + a.node as u16);
            }
        }
        let _ = writeln!(
            s,
            "VAL_ {} {n}_NMTState 0 \"BootUp\" 4 \"Stopped\" 5 \"Operational\" 127 \"PreOperational\" ;",
            COB_HEARTBEAT + a.node as u16
        );
    }
    let _ = writeln!(
        s,
        "VAL_ {COB_NMT} NMT_Command 1 \"Start\" 2 \"Stop\" 128 \"EnterPreOperational\" 129 \"ResetNode\" 130 \"ResetCommunication\" ;"
    );
    s
}
