//! The generated DBC, parsed by the independent can-dbc crate, decodes the frames our
//! encoder produces to the values that went in.

use can_dbc::{ByteOrder, Dbc, MessageId, ValueType};
use rig_io::canopen::{Message, NmtCommand, NmtState};
use rig_io::rig::{CSP_4POSTER_RIG, RigConfig, RigMode};

fn raw_signal(data: &[u8], start: u64, size: u64, signed: bool) -> f64 {
    let mut word = [0u8; 16];
    word[..data.len().min(16)].copy_from_slice(&data[..data.len().min(16)]);
    let v = u128::from_le_bytes(word);
    let mask = if size == 64 {
        u64::MAX
    } else {
        (1u64 << size) - 1
    };
    let raw = (v >> start) as u64 & mask;
    if signed && raw >> (size - 1) & 1 == 1 {
        (raw as i64 - (1i64 << size)) as f64
    } else {
        raw as f64
    }
}

fn decode(dbc: &Dbc, f: &rig_io::Frame, signal: &str) -> f64 {
    let m = dbc
        .messages
        .iter()
        .find(|m| m.id == MessageId::Standard(f.id()))
        .unwrap_or_else(|| panic!("no DBC message for {:#x}", f.id()));
    assert_eq!(m.size as usize, f.len(), "{}", m.name);
    let s = m
        .signals
        .iter()
        .find(|s| s.name == signal)
        .unwrap_or_else(|| panic!("no signal {signal} in {}", m.name));
    assert_eq!(s.byte_order, ByteOrder::LittleEndian);
    raw_signal(
        f.data(),
        s.start_bit,
        s.size,
        s.value_type == ValueType::Signed,
    ) * s.factor
        + s.offset
}

#[test]
fn dbc_decodes_every_rig_frame() {
    let rigs = [
        RigConfig::default_for(RigMode::Road),
        RigConfig::default_for(RigMode::Hil),
        RigConfig::from_toml(CSP_4POSTER_RIG, "csp").unwrap(),
    ];
    for rig in rigs {
        let text = rig_io::dbc::rig_dbc(&rig);
        let dbc = Dbc::try_from(text.as_str()).unwrap_or_else(|e| panic!("{e:?}\n{text}"));
        // NMT, the controller's heartbeat, SYNC, then 6 messages per actuator (RPDO1, TPDO1,
        // SDO request and response, heartbeat, EMCY).
        assert_eq!(dbc.messages.len(), 3 + 6 * rig.actuators.len());
        let ctl_hb = Message::Heartbeat {
            node: rig_io::canopen::MASTER_NODE,
            state: NmtState::Operational,
        }
        .encode(false)
        .unwrap();
        assert_eq!(ctl_hb.id(), 0x77F);
        assert_eq!(decode(&dbc, &ctl_hb, "Controller_NMTState"), 5.0);
        for a in &rig.actuators {
            let fd = rig.buses[rig.bus_index(&a.bus).unwrap()].fd;
            let n = &a.name;
            let (rc, tc) = (a.rpdo_codec(fd).unwrap(), a.tpdo_codec(fd).unwrap());
            let k = a.scaling();
            let sp = rc.encode_rpdo(7, 0x0F, k.target_inc(-0.043217)).unwrap();
            assert!((decode(&dbc, &sp, &format!("{n}_PositionSetpoint")) + 0.043217).abs() < 1e-9);
            assert_eq!(decode(&dbc, &sp, &format!("{n}_Controlword")), 15.0);
            if rc.is_e2e() {
                assert_eq!(decode(&dbc, &sp, &format!("{n}_SetpointCounter")), 7.0);
                assert_eq!(
                    decode(&dbc, &sp, &format!("{n}_SetpointCRC")),
                    sp.data()[0] as f64
                );
            }
            let (fb, _) = tc
                .encode_tpdo(3, 0x0237, k.feedback_inc(0.01234), -3517.0)
                .unwrap();
            assert!((decode(&dbc, &fb, &format!("{n}_Position")) - 0.01234).abs() < 1e-9);
            if let Some((_, unit)) = tc.force_scaling() {
                let f = decode(&dbc, &fb, &format!("{n}_Force"));
                assert!((f + 3517.0).abs() <= 0.5 * unit + 1e-9, "{f}");
            }
            assert_eq!(decode(&dbc, &fb, &format!("{n}_Statusword")), 0x0237 as f64);
            let hb = Message::Heartbeat {
                node: a.node,
                state: NmtState::Operational,
            }
            .encode(fd)
            .unwrap();
            assert_eq!(decode(&dbc, &hb, &format!("{n}_NMTState")), 5.0);
            let em = Message::Emcy {
                node: a.node,
                code: 0x8611,
                register: 0x20,
                info: [1, 0, 0, 0, 0],
            }
            .encode(fd)
            .unwrap();
            assert_eq!(decode(&dbc, &em, &format!("{n}_ErrorCode")), 0x8611 as f64);
            assert_eq!(decode(&dbc, &em, &format!("{n}_ErrorInfo")), 1.0);
        }
        let nmt = Message::Nmt {
            command: NmtCommand::Stop,
            node: 2,
        }
        .encode(false)
        .unwrap();
        assert_eq!(decode(&dbc, &nmt, "NMT_Command"), 2.0);
        assert_eq!(decode(&dbc, &nmt, "NMT_Node"), 2.0);
        let overflow = rig.buses[0].sync_counter_overflow;
        let sync = Message::Sync { counter: overflow }.encode(false).unwrap();
        if overflow > 0 {
            assert_eq!(decode(&dbc, &sync, "SYNC_Counter"), overflow as f64);
        } else {
            let m = dbc
                .messages
                .iter()
                .find(|m| m.id == MessageId::Standard(0x80))
                .unwrap();
            assert_eq!(
                (m.size, m.signals.len()),
                (0, 0),
                "SYNC without counter: DLC 0"
            );
        }
    }
}
