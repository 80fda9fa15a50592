//! A DBC file for the rig: every frame the rig sends, with its signals, so that standard CAN
//! tools (candump + cantools, CANalyzer, SavvyCAN) decode a capture of a run. Generated from
//! the same constants the encoder uses ([`crate::canopen`]), so the two cannot drift apart.
//!
//! CAN FD PDOs are marked with the Vector attribute `VFrameFormat` = `StandardCAN_FD`.

use crate::canopen::{
    COB_EMCY, COB_HEARTBEAT, COB_NMT, COB_RPDO1, COB_SYNC, COB_TPDO1, FEEDBACK_FORCE_LSB_N,
    FEEDBACK_POS_LSB_M, SETPOINT_LSB_M,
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
    let _ = writeln!(s, "BO_ {COB_SYNC} SYNC: 1 {CONTROLLER}");
    sg(
        &mut s,
        "SYNC_Counter",
        0,
        8,
        false,
        1.0,
        1.0,
        240.0,
        "",
        &all,
    );
    s.push('\n');

    for (a, n) in rig.actuators.iter().zip(&nodes) {
        let node = a.node as u16;
        let _ = writeln!(s, "BO_ {} RPDO1_{n}: 8 {CONTROLLER}", COB_RPDO1 + node);
        sg(
            &mut s,
            &format!("{n}_SetpointCRC"),
            0,
            8,
            false,
            1.0,
            0.0,
            255.0,
            "",
            n,
        );
        sg(
            &mut s,
            &format!("{n}_SetpointCounter"),
            8,
            4,
            false,
            1.0,
            0.0,
            14.0,
            "",
            n,
        );
        sg(
            &mut s,
            &format!("{n}_Controlword"),
            16,
            16,
            false,
            1.0,
            0.0,
            65535.0,
            "",
            n,
        );
        sg(
            &mut s,
            &format!("{n}_PositionSetpoint"),
            32,
            32,
            true,
            SETPOINT_LSB_M,
            a.neutral_m - a.stroke_m,
            a.neutral_m + a.stroke_m,
            "m",
            n,
        );
        s.push('\n');
        let _ = writeln!(s, "BO_ {} TPDO1_{n}: 8 {n}", COB_TPDO1 + node);
        sg(
            &mut s,
            &format!("{n}_FeedbackCRC"),
            0,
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
            &format!("{n}_FeedbackCounter"),
            8,
            4,
            false,
            1.0,
            0.0,
            14.0,
            "",
            CONTROLLER,
        );
        sg(
            &mut s,
            &format!("{n}_Statusword"),
            16,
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
            &format!("{n}_Position"),
            32,
            16,
            true,
            FEEDBACK_POS_LSB_M,
            -0.32768,
            0.32767,
            "m",
            CONTROLLER,
        );
        sg(
            &mut s,
            &format!("{n}_Force"),
            48,
            16,
            true,
            FEEDBACK_FORCE_LSB_N,
            -32768.0,
            32767.0,
            "N",
            CONTROLLER,
        );
        s.push('\n');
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

    s.push_str("CM_ \"Generated by vpg rig dbc. PDO byte 0 is an E2E CRC-8/SAE-J1850 over the data ID (the COB-ID, little endian) and bytes 1..7; the low nibble of byte 1 is the alive counter 0..14.\";\n");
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
