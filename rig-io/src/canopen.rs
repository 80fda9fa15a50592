//! CANopen (CiA 301) messages of the rig: NMT, SYNC, EMCY and heartbeat. The process data
//! objects (setpoint RPDO1, feedback TPDO1) depend on each node's mapping and are encoded and
//! decoded by [`crate::pdo`]; [`Message::decode`] only says that a frame is a PDO.
//!
//! Encoding and decoding are allocation-free and work on one [`Frame`].
//!
//! Wire layouts (little endian, as CANopen):
//! - NMT `0x000`, 2 bytes: command, node (0 = all).
//! - SYNC `0x080`: 0 bytes, or 1 byte with the SYNC counter 1..=overflow when the nodes'
//!   0x1019 (SYNC counter overflow) is 2..=240 (CiA 301).
//! - EMCY `0x080+n`, 8 bytes: error code u16, error register u8, 5 manufacturer bytes.
//! - heartbeat `0x700+n`, 1 byte: NMT state.
//! - RPDO1 `0x200+n`, TPDO1 `0x180+n`: as mapped (see [`crate::pdo`]).

use crate::frame::{Frame, FrameError};

pub const COB_NMT: u16 = 0x000;
pub const COB_SYNC: u16 = 0x080;
pub const COB_EMCY: u16 = 0x080;
pub const COB_TPDO1: u16 = 0x180;
pub const COB_RPDO1: u16 = 0x200;
pub const COB_HEARTBEAT: u16 = 0x700;
/// SDO server → client (response) COB-ID base ([`crate::sdo`]).
pub const COB_SDO_TX: u16 = 0x580;
/// SDO client → server (request) COB-ID base.
pub const COB_SDO_RX: u16 = 0x600;

/// Node ID of the controller's own heartbeat producer (`0x700 + 0x7F`): the drives'
/// heartbeat consumer watches it (a rig's drives use 1..=126).
pub const MASTER_NODE: u8 = 0x7F;

/// Largest SYNC counter overflow value (0x1019; CiA 301 allows 2..=240, 0 = no counter).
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

/// One decoded rig message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    Nmt {
        command: NmtCommand,
        node: u8,
    },
    /// `counter` 0: a SYNC without counter (DLC 0).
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
    /// A PDO of the predefined connection set (TPDO1..4, RPDO1..4 of node `node`): its
    /// payload depends on the node's mapping ([`crate::pdo::PdoCodec`]).
    Pdo {
        cob_id: u16,
        node: u8,
    },
    /// An SDO request (0x600 + node, client to server) or response (0x580 + node), always 8
    /// bytes: its protocol is [`crate::sdo`]'s (the boot-up configuration, standard tools).
    Sdo {
        cob_id: u16,
        node: u8,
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

/// CiA 402 statusword bit 11: internal limit active.
pub const SW_INTERNAL_LIMIT: u16 = 1 << 11;

impl Message {
    /// Encodes a message. NMT, SYNC, EMCY and heartbeat are always classic frames, so that
    /// any CANopen tool reads them; a [`Message::Pdo`] has no payload of its own and is
    /// encoded by its node's [`crate::pdo::PdoCodec`] instead (here: an empty frame, `fd`
    /// selecting its kind).
    pub fn encode(&self, fd: bool) -> Result<Frame, FrameError> {
        match *self {
            Message::Nmt { command, node } => Frame::classic(COB_NMT, &[command.code(), node]),
            Message::Sync { counter: 0 } => Frame::classic(COB_SYNC, &[]),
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
            Message::Pdo { cob_id, .. } => Frame::new(cob_id, &[], fd),
            // As a PDO: the payload is the SDO protocol's ([`crate::sdo`]); 8 zero bytes.
            Message::Sdo { cob_id, .. } => Frame::classic(cob_id, &[0; 8]),
        }
    }

    /// Decodes a frame: identifier, length and field values (a PDO: identifier only).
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
            COB_SYNC => match d {
                [] => Ok(Message::Sync { counter: 0 }),
                [c] => Ok(Message::Sync { counter: *c }),
                _ => Err(DecodeError::WrongDlc {
                    id,
                    expected: 1,
                    got: f.len() as u8,
                }),
            },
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
                    COB_TPDO1 | COB_RPDO1 | 0x280 | 0x300 | 0x380 | 0x400 | 0x480 | 0x500 => {
                        Ok(Message::Pdo { cob_id: id, node })
                    }
                    COB_SDO_TX | COB_SDO_RX => {
                        check_len(f, 8)?;
                        Ok(Message::Sdo { cob_id: id, node })
                    }
                    _ => Err(unknown),
                }
            }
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
                command: NmtCommand::ResetCommunication,
                node: 17,
            },
            Message::Sync { counter: 240 },
            Message::Sync { counter: 0 },
            Message::Emcy {
                node: 3,
                code: 0x8611,
                register: 0x01,
                info: [1, 2, 3, 4, 5],
            },
            Message::Heartbeat {
                node: 127,
                state: NmtState::PreOperational,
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
        // SYNC without counter is DLC 0 (0x1019 = 0, the CiA 301 default), with one byte.
        let f = Message::Sync { counter: 0 }.encode(false).unwrap();
        assert_eq!((f.id(), f.len()), (0x080, 0));
        let f = Message::Sync { counter: 7 }.encode(false).unwrap();
        assert_eq!(f.data(), &[7]);
        // PDOs of the predefined connection set are recognised, not decoded.
        for (id, node) in [(0x181, 1), (0x203, 3), (0x47F, 127), (0x50A, 10)] {
            let f = Frame::classic(id, &[0; 6]).unwrap();
            assert_eq!(Message::decode(&f), Ok(Message::Pdo { cob_id: id, node }));
        }
    }

    #[test]
    fn bad_frames_give_typed_errors() {
        assert_eq!(
            Message::decode(&Frame::classic(0x701, &[0; 2]).unwrap()),
            Err(DecodeError::WrongDlc {
                id: 0x701,
                expected: 1,
                got: 2
            })
        );
        assert_eq!(
            Message::decode(&Frame::classic(0x080, &[1, 2]).unwrap()),
            Err(DecodeError::WrongDlc {
                id: 0x080,
                expected: 1,
                got: 2
            })
        );
        // SDO: always 8 bytes (CiA 301), any other length is a wrong DLC.
        assert_eq!(
            Message::decode(&Frame::classic(0x601, &[0; 8]).unwrap()),
            Ok(Message::Sdo {
                cob_id: 0x601,
                node: 1
            })
        );
        assert!(matches!(
            Message::decode(&Frame::classic(0x581, &[0; 4]).unwrap()),
            Err(DecodeError::WrongDlc { id: 0x581, .. })
        ));
        assert_eq!(
            Message::decode(&Frame::classic(0x680, &[0; 8]).unwrap()),
            Err(DecodeError::UnknownId { id: 0x680 })
        );
        assert_eq!(
            Message::decode(&Frame::classic(0x180, &[0; 8]).unwrap()),
            Err(DecodeError::UnknownId { id: 0x180 })
        );
        let f = Frame::classic(0x000, &[0x05, 1]).unwrap();
        assert!(matches!(
            Message::decode(&f),
            Err(DecodeError::BadValue { byte: 0, .. })
        ));
    }
}
