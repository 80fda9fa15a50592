//! CANopen (CiA 301) messages of the rig: NMT, SYNC, EMCY, heartbeat, and the two process
//! data objects, setpoint (RPDO1, controller → drive) and feedback (TPDO1, drive →
//! controller), each carrying an E2E counter and CRC (see [`crate::e2e`]).
//!
//! Encoding and decoding are allocation-free and work on one [`Frame`]; decoding checks the
//! identifier, the length and the CRC (stateless); the counter sequence is stateful and is
//! checked by [`PdoReceiver`].
//!
//! Wire layouts (little endian, as CANopen):
//! - NMT `0x000`, 2 bytes: command, node (0 = all).
//! - SYNC `0x080`, 1 byte: SYNC counter 1..=240 (CiA 301 counter mode).
//! - EMCY `0x080+n`, 8 bytes: error code u16, error register u8, 5 manufacturer bytes.
//! - heartbeat `0x700+n`, 1 byte: NMT state.
//! - setpoint RPDO1 `0x200+n`, 8 bytes: CRC, counter, controlword u16, position i32 in µm.
//! - feedback TPDO1 `0x180+n`, 8 bytes: CRC, counter, statusword u16, position i16 in 10 µm,
//!   force i16 in N (saturating: ±327 mm, ±32.7 kN; bit 11 "internal limit" tells saturation).

use crate::e2e::{self, E2eReceiver, E2eStatus};
use crate::frame::{Frame, FrameError};

pub const COB_NMT: u16 = 0x000;
pub const COB_SYNC: u16 = 0x080;
pub const COB_EMCY: u16 = 0x080;
pub const COB_TPDO1: u16 = 0x180;
pub const COB_RPDO1: u16 = 0x200;
pub const COB_HEARTBEAT: u16 = 0x700;

/// Setpoint position resolution on the wire.
pub const SETPOINT_LSB_M: f64 = 1e-6;
/// Feedback position resolution on the wire.
pub const FEEDBACK_POS_LSB_M: f64 = 1e-5;
/// Feedback force resolution on the wire.
pub const FEEDBACK_FORCE_LSB_N: f64 = 1.0;
/// Payload length of every PDO of the rig.
pub const PDO_LEN: usize = 8;
/// SYNC counter overflow value (CiA 301 allows 2..=240).
pub const SYNC_COUNTER_MAX: u8 = 240;

/// NMT commands (CiA 301).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmtCommand {
    Start,
    Stop,
    EnterPreOperational,
    ResetNode,
    ResetCommunication,
}

impl NmtCommand {
    pub fn code(self) -> u8 {
        match self {
            NmtCommand::Start => 0x01,
            NmtCommand::Stop => 0x02,
            NmtCommand::EnterPreOperational => 0x80,
            NmtCommand::ResetNode => 0x81,
            NmtCommand::ResetCommunication => 0x82,
        }
    }
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0x01 => NmtCommand::Start,
            0x02 => NmtCommand::Stop,
            0x80 => NmtCommand::EnterPreOperational,
            0x81 => NmtCommand::ResetNode,
            0x82 => NmtCommand::ResetCommunication,
            _ => return None,
        })
    }
}

/// NMT states as a heartbeat reports them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmtState {
    BootUp,
    Stopped,
    Operational,
    PreOperational,
}

impl NmtState {
    pub fn code(self) -> u8 {
        match self {
            NmtState::BootUp => 0x00,
            NmtState::Stopped => 0x04,
            NmtState::Operational => 0x05,
            NmtState::PreOperational => 0x7F,
        }
    }
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0x00 => NmtState::BootUp,
            0x04 => NmtState::Stopped,
            0x05 => NmtState::Operational,
            0x7F => NmtState::PreOperational,
            _ => return None,
        })
    }
}

/// A setpoint for one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub controlword: u16,
    pub position_m: f64,
}

/// Feedback from one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feedback {
    pub statusword: u16,
    pub position_m: f64,
    pub force_n: f64,
}

/// One decoded rig message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    Nmt {
        command: NmtCommand,
        node: u8,
    },
    Sync {
        counter: u8,
    },
    Emcy {
        node: u8,
        code: u16,
        register: u8,
        info: [u8; 5],
    },
    Heartbeat {
        node: u8,
        state: NmtState,
    },
    /// `counter` is the E2E alive counter as received (sequence not yet checked).
    Setpoint {
        node: u8,
        counter: u8,
        setpoint: Setpoint,
    },
    Feedback {
        node: u8,
        counter: u8,
        feedback: Feedback,
    },
}

/// Why a frame is not a valid rig message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("CAN ID {id:#05x}: not a message of this rig")]
    UnknownId { id: u16 },
    #[error("CAN ID {id:#05x}: wrong length {got} (expected {expected})")]
    WrongDlc { id: u16, expected: u8, got: u8 },
    #[error("CAN ID {id:#05x}: bad E2E CRC {got:#04x} (expected {expected:#04x})")]
    BadCrc { id: u16, expected: u8, got: u8 },
    #[error("CAN ID {id:#05x}: E2E counter jumped to {got} (expected {expected})")]
    CounterJump { id: u16, expected: u8, got: u8 },
    #[error("CAN ID {id:#05x}: repeated E2E counter {counter} (stale data)")]
    Repeated { id: u16, counter: u8 },
    #[error("CAN ID {id:#05x}: invalid field value {value:#x} in byte {byte}")]
    BadValue { id: u16, byte: u8, value: u8 },
}

fn check_len(f: &Frame, expected: usize) -> Result<(), DecodeError> {
    if f.len() != expected {
        return Err(DecodeError::WrongDlc {
            id: f.id(),
            expected: expected as u8,
            got: f.len() as u8,
        });
    }
    Ok(())
}

fn valid_node(node: u8) -> bool {
    (1..=127).contains(&node)
}

fn sat_i16(x: f64) -> (i16, bool) {
    let r = x.round();
    if r.is_nan() {
        (0, true)
    } else if r > i16::MAX as f64 {
        (i16::MAX, true)
    } else if r < i16::MIN as f64 {
        (i16::MIN, true)
    } else {
        (r as i16, false)
    }
}

fn sat_i32(x: f64) -> i32 {
    let r = x.round();
    if r.is_nan() {
        0
    } else {
        r.clamp(i32::MIN as f64, i32::MAX as f64) as i32
    }
}

/// CiA 402 statusword bit 11: internal limit active.
pub const SW_INTERNAL_LIMIT: u16 = 1 << 11;

impl Message {
    /// Encodes a non-PDO message, or a PDO with an explicit counter (see [`PdoSender`]).
    /// `fd` selects CAN FD frames (with bit-rate switch) for the PDOs; NMT, SYNC, EMCY and
    /// heartbeat are always classic so that any CANopen tool can read them.
    pub fn encode(&self, fd: bool) -> Result<Frame, FrameError> {
        match *self {
            Message::Nmt { command, node } => Frame::classic(COB_NMT, &[command.code(), node]),
            Message::Sync { counter } => Frame::classic(COB_SYNC, &[counter]),
            Message::Emcy {
                node,
                code,
                register,
                info,
            } => {
                let mut d = [0u8; 8];
                d[..2].copy_from_slice(&code.to_le_bytes());
                d[2] = register;
                d[3..].copy_from_slice(&info);
                Frame::classic(COB_EMCY + node as u16, &d)
            }
            Message::Heartbeat { node, state } => {
                Frame::classic(COB_HEARTBEAT + node as u16, &[state.code()])
            }
            Message::Setpoint {
                node,
                counter,
                setpoint,
            } => {
                let id = COB_RPDO1 + node as u16;
                let mut d = [0u8; PDO_LEN];
                d[2..4].copy_from_slice(&setpoint.controlword.to_le_bytes());
                let pos = sat_i32(setpoint.position_m / SETPOINT_LSB_M);
                d[4..8].copy_from_slice(&pos.to_le_bytes());
                e2e::protect(id, counter % e2e::COUNTER_MODULO, &mut d);
                Frame::new(id, &d, fd)
            }
            Message::Feedback {
                node,
                counter,
                feedback,
            } => {
                let id = COB_TPDO1 + node as u16;
                let mut d = [0u8; PDO_LEN];
                let (pos, s1) = sat_i16(feedback.position_m / FEEDBACK_POS_LSB_M);
                let (force, s2) = sat_i16(feedback.force_n / FEEDBACK_FORCE_LSB_N);
                let mut sw = feedback.statusword;
                if s1 || s2 {
                    sw |= SW_INTERNAL_LIMIT;
                }
                d[2..4].copy_from_slice(&sw.to_le_bytes());
                d[4..6].copy_from_slice(&pos.to_le_bytes());
                d[6..8].copy_from_slice(&force.to_le_bytes());
                e2e::protect(id, counter % e2e::COUNTER_MODULO, &mut d);
                Frame::new(id, &d, fd)
            }
        }
    }

    /// Decodes a frame: identifier, length, field values and (for PDOs) the E2E CRC.
    pub fn decode(f: &Frame) -> Result<Message, DecodeError> {
        let id = f.id();
        let d = f.data();
        let unknown = DecodeError::UnknownId { id };
        match id {
            COB_NMT => {
                check_len(f, 2)?;
                let command = NmtCommand::from_code(d[0]).ok_or(DecodeError::BadValue {
                    id,
                    byte: 0,
                    value: d[0],
                })?;
                if d[1] > 127 {
                    return Err(DecodeError::BadValue {
                        id,
                        byte: 1,
                        value: d[1],
                    });
                }
                Ok(Message::Nmt {
                    command,
                    node: d[1],
                })
            }
            COB_SYNC => {
                check_len(f, 1)?;
                Ok(Message::Sync { counter: d[0] })
            }
            _ => {
                let node = (id & 0x7F) as u8;
                if !valid_node(node) {
                    return Err(unknown);
                }
                match id & !0x7F {
                    COB_EMCY => {
                        check_len(f, 8)?;
                        let mut info = [0u8; 5];
                        info.copy_from_slice(&d[3..8]);
                        Ok(Message::Emcy {
                            node,
                            code: u16::from_le_bytes([d[0], d[1]]),
                            register: d[2],
                            info,
                        })
                    }
                    COB_HEARTBEAT => {
                        check_len(f, 1)?;
                        let state = NmtState::from_code(d[0]).ok_or(DecodeError::BadValue {
                            id,
                            byte: 0,
                            value: d[0],
                        })?;
                        Ok(Message::Heartbeat { node, state })
                    }
                    COB_RPDO1 | COB_TPDO1 => {
                        check_len(f, PDO_LEN)?;
                        let expected = e2e::e2e_crc(id, d);
                        if expected != d[0] {
                            return Err(DecodeError::BadCrc {
                                id,
                                expected,
                                got: d[0],
                            });
                        }
                        let counter = d[1] & 0x0F;
                        if id & !0x7F == COB_RPDO1 {
                            Ok(Message::Setpoint {
                                node,
                                counter,
                                setpoint: Setpoint {
                                    controlword: u16::from_le_bytes([d[2], d[3]]),
                                    position_m: i32::from_le_bytes([d[4], d[5], d[6], d[7]]) as f64
                                        * SETPOINT_LSB_M,
                                },
                            })
                        } else {
                            Ok(Message::Feedback {
                                node,
                                counter,
                                feedback: Feedback {
                                    statusword: u16::from_le_bytes([d[2], d[3]]),
                                    position_m: i16::from_le_bytes([d[4], d[5]]) as f64
                                        * FEEDBACK_POS_LSB_M,
                                    force_n: i16::from_le_bytes([d[6], d[7]]) as f64
                                        * FEEDBACK_FORCE_LSB_N,
                                },
                            })
                        }
                    }
                    _ => Err(unknown),
                }
            }
        }
    }
}

/// Sends one node's PDO with a running E2E counter.
#[derive(Debug, Clone, Copy, Default)]
pub struct PdoSender {
    counter: u8,
}

impl PdoSender {
    pub fn new() -> Self {
        Self::default()
    }
    /// The counter the next frame carries.
    pub fn next_counter(&mut self) -> u8 {
        let c = self.counter;
        self.counter = (self.counter + 1) % e2e::COUNTER_MODULO;
        c
    }
}

/// Receives one node's PDO and checks its counter sequence.
#[derive(Debug, Clone, Copy)]
pub struct PdoReceiver {
    e2e: E2eReceiver,
}

impl PdoReceiver {
    /// `max_delta`: largest counter step accepted (1: every lost frame is an error).
    pub fn new(max_delta: u8) -> Self {
        Self {
            e2e: E2eReceiver::new(max_delta),
        }
    }
    /// Full E2E check of a PDO frame (CRC and counter).
    pub fn check(&mut self, f: &Frame) -> Result<E2eStatus, DecodeError> {
        match self.e2e.check(f.id(), f.data()) {
            s @ (E2eStatus::Ok | E2eStatus::OkSomeLost) => Ok(s),
            E2eStatus::Repeated => Err(DecodeError::Repeated {
                id: f.id(),
                counter: f.data()[1] & 0x0F,
            }),
            E2eStatus::WrongSequence { expected, got } => Err(DecodeError::CounterJump {
                id: f.id(),
                expected,
                got,
            }),
            E2eStatus::BadCrc { expected, got } => Err(DecodeError::BadCrc {
                id: f.id(),
                expected,
                got,
            }),
            E2eStatus::TooShort => Err(DecodeError::WrongDlc {
                id: f.id(),
                expected: PDO_LEN as u8,
                got: f.len() as u8,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_every_message() {
        let msgs = [
            Message::Nmt {
                command: NmtCommand::Start,
                node: 0,
            },
            Message::Nmt {
                command: NmtCommand::Stop,
                node: 3,
            },
            Message::Sync { counter: 17 },
            Message::Emcy {
                node: 2,
                code: 0x8611,
                register: 0x81,
                info: [1, 2, 3, 4, 5],
            },
            Message::Heartbeat {
                node: 127,
                state: NmtState::PreOperational,
            },
            Message::Setpoint {
                node: 4,
                counter: 9,
                setpoint: Setpoint {
                    controlword: 0x0F,
                    position_m: -0.012345,
                },
            },
            Message::Feedback {
                node: 1,
                counter: 14,
                feedback: Feedback {
                    statusword: 0x0627,
                    position_m: 0.0315,
                    force_n: -4012.0,
                },
            },
        ];
        for fd in [false, true] {
            for m in msgs {
                let f = m.encode(fd).unwrap();
                assert_eq!(Message::decode(&f).unwrap(), m, "{f:?}");
            }
        }
    }

    #[test]
    fn ids_and_layouts_follow_cia301() {
        let f = Message::Heartbeat {
            node: 5,
            state: NmtState::Operational,
        }
        .encode(false)
        .unwrap();
        assert_eq!((f.id(), f.data()), (0x705, &[0x05u8][..]));
        let f = Message::Nmt {
            command: NmtCommand::ResetNode,
            node: 0,
        }
        .encode(false)
        .unwrap();
        assert_eq!((f.id(), f.data()), (0x000, &[0x81u8, 0][..]));
        let f = Message::Setpoint {
            node: 1,
            counter: 2,
            setpoint: Setpoint {
                controlword: 0x000F,
                position_m: 0.001,
            },
        }
        .encode(false)
        .unwrap();
        assert_eq!(f.id(), 0x201);
        // 1 mm = 1000 µm = 0x3E8 little endian.
        assert_eq!(&f.data()[1..], &[2, 0x0F, 0, 0xE8, 0x03, 0, 0]);
        assert_eq!(
            f.data()[0],
            e2e::crc8_sae_j1850(&[&[0x01, 0x02], &f.data()[1..]])
        );
    }

    #[test]
    fn feedback_saturates_and_flags_limit() {
        let f = Message::Feedback {
            node: 1,
            counter: 0,
            feedback: Feedback {
                statusword: 0x27,
                position_m: 1.0,
                force_n: -1e6,
            },
        }
        .encode(false)
        .unwrap();
        let Message::Feedback { feedback, .. } = Message::decode(&f).unwrap() else {
            panic!()
        };
        assert_eq!(feedback.statusword, 0x27 | SW_INTERNAL_LIMIT);
        assert!((feedback.position_m - 0.32767).abs() < 1e-12);
        assert_eq!(feedback.force_n, -32768.0);
    }

    #[test]
    fn bad_frames_give_typed_errors() {
        assert_eq!(
            Message::decode(&Frame::classic(0x181, &[0; 7]).unwrap()),
            Err(DecodeError::WrongDlc {
                id: 0x181,
                expected: 8,
                got: 7
            })
        );
        assert_eq!(
            Message::decode(&Frame::classic(0x601, &[0; 8]).unwrap()),
            Err(DecodeError::UnknownId { id: 0x601 })
        );
        assert_eq!(
            Message::decode(&Frame::classic(0x180, &[0; 8]).unwrap()),
            Err(DecodeError::UnknownId { id: 0x180 })
        );
        let mut f = Message::Sync { counter: 1 }.encode(false).unwrap();
        assert!(Message::decode(&f).is_ok());
        f = Frame::classic(0x000, &[0x05, 1]).unwrap();
        assert!(matches!(
            Message::decode(&f),
            Err(DecodeError::BadValue { byte: 0, .. })
        ));
        let mut f = Message::Setpoint {
            node: 1,
            counter: 0,
            setpoint: Setpoint {
                controlword: 6,
                position_m: 0.0,
            },
        }
        .encode(false)
        .unwrap();
        f.data_mut()[6] ^= 1;
        assert!(matches!(
            Message::decode(&f),
            Err(DecodeError::BadCrc { id: 0x201, .. })
        ));
    }

    #[test]
    fn pdo_receiver_reports_jumps_and_repeats() {
        let mut tx = PdoSender::new();
        let mut rx = PdoReceiver::new(1);
        let mk = |c| {
            Message::Feedback {
                node: 2,
                counter: c,
                feedback: Feedback {
                    statusword: 0x27,
                    position_m: 0.0,
                    force_n: 0.0,
                },
            }
            .encode(false)
            .unwrap()
        };
        let f0 = mk(tx.next_counter());
        let f1 = mk(tx.next_counter());
        let _lost = mk(tx.next_counter());
        let f3 = mk(tx.next_counter());
        assert_eq!(rx.check(&f0), Ok(E2eStatus::Ok));
        assert_eq!(rx.check(&f1), Ok(E2eStatus::Ok));
        assert_eq!(
            rx.check(&f1),
            Err(DecodeError::Repeated {
                id: 0x182,
                counter: 1
            })
        );
        assert_eq!(
            rx.check(&f3),
            Err(DecodeError::CounterJump {
                id: 0x182,
                expected: 2,
                got: 3
            })
        );
    }
}
