//! End-to-end protection of process data, AUTOSAR E2E profile 1 style.
//!
//! A CAN controller's own CRC protects a frame on the wire, not its path through gateways,
//! driver buffers and software; a stuck sender repeating an old frame also passes it. So every
//! PDO carries its own CRC-8 (CRC-8/SAE-J1850: poly 0x1D, init 0xFF, xorout 0xFF; check value
//! 0x4B) over a 16-bit data ID (never sent: it ties a payload to its message, so a payload in
//! the wrong frame fails) and the payload, plus a 4-bit alive counter that detects lost,
//! repeated and stale frames.
//!
//! Layout, as in profile 1 with the counter in the low nibble: byte 0 is the CRC, the low
//! nibble of byte 1 the counter (0..=14; 15 is invalid in profile 1), the rest is payload.
//! The CRC covers data ID low byte, data ID high byte, then bytes 1.. of the frame.

/// Counter values run 0..=14 and wrap (profile 1 reserves 15).
pub const COUNTER_MODULO: u8 = 15;

const fn crc8_table() -> [u8; 256] {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u8;
        let mut b = 0;
        while b < 8 {
            c = if c & 0x80 != 0 {
                (c << 1) ^ 0x1D
            } else {
                c << 1
            };
            b += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}
static CRC8_TABLE: [u8; 256] = crc8_table();

/// CRC-8/SAE-J1850 of the concatenation of `parts`.
pub fn crc8_sae_j1850(parts: &[&[u8]]) -> u8 {
    let mut crc = 0xFFu8;
    for part in parts {
        for &b in *part {
            crc = CRC8_TABLE[(crc ^ b) as usize];
        }
    }
    crc ^ 0xFF
}

/// The E2E CRC of a protected payload `frame` (byte 0 is the CRC slot and is skipped).
pub fn e2e_crc(data_id: u16, frame: &[u8]) -> u8 {
    let id = data_id.to_le_bytes();
    crc8_sae_j1850(&[&id, frame.get(1..).unwrap_or(&[])])
}

/// Writes counter and CRC into a payload of at least two bytes. The high nibble of byte 1
/// is left as the caller set it.
pub fn protect(data_id: u16, counter: u8, frame: &mut [u8]) {
    debug_assert!(frame.len() >= 2 && counter < COUNTER_MODULO);
    frame[1] = (frame[1] & 0xF0) | (counter & 0x0F);
    frame[0] = e2e_crc(data_id, frame);
}

/// The sending side: one counter per protected message.
#[derive(Debug, Clone, Copy, Default)]
pub struct E2eSender {
    counter: u8,
}

impl E2eSender {
    pub fn new() -> Self {
        Self { counter: 0 }
    }
    /// Protects `frame` with the next counter value.
    pub fn protect(&mut self, data_id: u16, frame: &mut [u8]) {
        protect(data_id, self.counter, frame);
        self.counter = (self.counter + 1) % COUNTER_MODULO;
    }
}

/// What the receiver concluded about one frame (profile 1 check states).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum E2eStatus {
    /// CRC good, counter advanced by one (or first frame accepted).
    Ok,
    /// CRC good, counter advanced by 2..=max_delta: some frames were lost, data still usable.
    OkSomeLost,
    /// CRC good, counter unchanged: a repeated frame; the data is stale.
    Repeated,
    /// CRC good, counter jumped by more than max_delta (or is the invalid value 15).
    WrongSequence { expected: u8, got: u8 },
    /// CRC mismatch: the payload is corrupt or belongs to another message.
    BadCrc { expected: u8, got: u8 },
    /// Payload too short to hold CRC and counter.
    TooShort,
}

impl E2eStatus {
    /// Whether the payload may be used.
    pub fn is_usable(self) -> bool {
        matches!(self, E2eStatus::Ok | E2eStatus::OkSomeLost)
    }
}

/// The receiving side: remembers the last counter of one message.
#[derive(Debug, Clone, Copy)]
pub struct E2eReceiver {
    last: Option<u8>,
    max_delta: u8,
}

impl E2eReceiver {
    /// `max_delta`: the largest counter step still accepted (1 = no loss tolerated).
    pub fn new(max_delta: u8) -> Self {
        Self {
            last: None,
            max_delta: max_delta.clamp(1, COUNTER_MODULO - 1),
        }
    }

    /// Checks one received payload and updates the counter state. A wrong sequence
    /// resynchronises on the received counter, so one jump is reported once.
    pub fn check(&mut self, data_id: u16, frame: &[u8]) -> E2eStatus {
        if frame.len() < 2 {
            return E2eStatus::TooShort;
        }
        let crc = e2e_crc(data_id, frame);
        if crc != frame[0] {
            return E2eStatus::BadCrc {
                expected: crc,
                got: frame[0],
            };
        }
        let got = frame[1] & 0x0F;
        let status = match self.last {
            _ if got >= COUNTER_MODULO => E2eStatus::WrongSequence {
                expected: self.last.map_or(0, |l| (l + 1) % COUNTER_MODULO),
                got,
            },
            None => E2eStatus::Ok,
            Some(last) => {
                let delta = (got + COUNTER_MODULO - last) % COUNTER_MODULO;
                match delta {
                    0 => E2eStatus::Repeated,
                    1 => E2eStatus::Ok,
                    d if d <= self.max_delta => E2eStatus::OkSomeLost,
                    _ => E2eStatus::WrongSequence {
                        expected: (last + 1) % COUNTER_MODULO,
                        got,
                    },
                }
            }
        };
        if got < COUNTER_MODULO {
            self.last = Some(got);
        }
        status
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc8_sae_j1850_check_value() {
        assert_eq!(crc8_sae_j1850(&[b"123456789"]), 0x4B);
        // Split input gives the same CRC as the concatenation.
        assert_eq!(crc8_sae_j1850(&[b"1234", b"56789"]), 0x4B);
        // Empty message: init xor xorout.
        assert_eq!(crc8_sae_j1850(&[]), 0x00);
    }

    #[test]
    fn data_id_binds_payload_to_message() {
        let mut f = [0u8, 0, 1, 2, 3, 4, 5, 6];
        protect(0x201, 3, &mut f);
        assert_eq!(f[1], 3);
        let mut rx = E2eReceiver::new(1);
        assert_eq!(rx.check(0x201, &f), E2eStatus::Ok);
        let mut other = E2eReceiver::new(1);
        assert!(matches!(other.check(0x202, &f), E2eStatus::BadCrc { .. }));
    }

    #[test]
    fn counter_sequence_detection() {
        let mut tx = E2eSender::new();
        let mut rx = E2eReceiver::new(2);
        let mut frames = [[0u8; 8]; 40];
        for f in frames.iter_mut() {
            f[4] = 0xAB;
            tx.protect(0x181, f);
        }
        // 30 frames in order, across two wraps of the 0..=14 counter.
        for f in &frames[..30] {
            assert_eq!(rx.check(0x181, f), E2eStatus::Ok);
        }
        assert_eq!(frames[15][1] & 0x0F, 0, "counter wraps after 14");
        assert_eq!(rx.check(0x181, &frames[29]), E2eStatus::Repeated);
        // One lost frame is within max_delta = 2.
        assert_eq!(rx.check(0x181, &frames[31]), E2eStatus::OkSomeLost);
        // A jump of 4 is a wrong sequence, reported once, then resynchronised.
        assert_eq!(
            rx.check(0x181, &frames[35]),
            E2eStatus::WrongSequence {
                expected: (32 % 15) as u8,
                got: (35 % 15) as u8
            }
        );
        assert_eq!(rx.check(0x181, &frames[36]), E2eStatus::Ok);
        // Corrupt one payload bit.
        let mut bad = frames[37];
        bad[5] ^= 0x10;
        assert!(matches!(rx.check(0x181, &bad), E2eStatus::BadCrc { .. }));
        assert_eq!(rx.check(0x181, &[0u8]), E2eStatus::TooShort);
    }

    #[test]
    fn invalid_counter_value_is_wrong_sequence() {
        let mut f = [0u8; 8];
        f[1] = 0x0F;
        f[0] = e2e_crc(0x181, &f);
        let mut rx = E2eReceiver::new(1);
        assert!(matches!(
            rx.check(0x181, &f),
            E2eStatus::WrongSequence { got: 15, .. }
        ));
    }
}
