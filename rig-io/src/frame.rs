//! The CAN frame as the rig sees it: an 11-bit identifier and up to 8 (classic) or 64 (FD)
//! data bytes, held inline so frames can be copied through lock-free queues without touching
//! the heap. Buses translate to and from their own representation at the edge.

use core::fmt;

/// Largest payload of a classic CAN frame.
pub const CLASSIC_MAX_LEN: usize = 8;
/// Largest payload of a CAN FD frame.
pub const FD_MAX_LEN: usize = 64;

/// A data frame with a standard (11-bit) identifier.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    id: u16,
    len: u8,
    fd: bool,
    brs: bool,
    data: [u8; FD_MAX_LEN],
}

/// Why a frame could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("CAN identifier {0:#x} does not fit in 11 bits")]
    IdOutOfRange(u32),
    #[error("{len} data bytes do not fit a {kind} frame (allowed: {allowed})")]
    BadLength {
        len: usize,
        kind: &'static str,
        allowed: &'static str,
    },
}

impl Frame {
    /// A classic CAN frame (0..=8 bytes).
    pub fn classic(id: u16, data: &[u8]) -> Result<Self, FrameError> {
        if id > 0x7FF {
            return Err(FrameError::IdOutOfRange(id as u32));
        }
        if data.len() > CLASSIC_MAX_LEN {
            return Err(FrameError::BadLength {
                len: data.len(),
                kind: "classic",
                allowed: "0..=8",
            });
        }
        let mut f = Frame {
            id,
            len: data.len() as u8,
            fd: false,
            brs: false,
            data: [0; FD_MAX_LEN],
        };
        f.data[..data.len()].copy_from_slice(data);
        Ok(f)
    }

    /// A CAN FD frame; `brs` switches to the data bit rate for the data phase.
    pub fn fd(id: u16, data: &[u8], brs: bool) -> Result<Self, FrameError> {
        if id > 0x7FF {
            return Err(FrameError::IdOutOfRange(id as u32));
        }
        if !is_valid_fd_len(data.len()) {
            return Err(FrameError::BadLength {
                len: data.len(),
                kind: "CAN FD",
                allowed: "0..=8, 12, 16, 20, 24, 32, 48, 64",
            });
        }
        let mut f = Frame {
            id,
            len: data.len() as u8,
            fd: true,
            brs,
            data: [0; FD_MAX_LEN],
        };
        f.data[..data.len()].copy_from_slice(data);
        Ok(f)
    }

    /// A frame of the given kind (classic or FD with bit-rate switch).
    pub fn new(id: u16, data: &[u8], fd: bool) -> Result<Self, FrameError> {
        if fd {
            Self::fd(id, data, true)
        } else {
            Self::classic(id, data)
        }
    }

    pub fn id(&self) -> u16 {
        self.id
    }
    pub fn is_fd(&self) -> bool {
        self.fd
    }
    pub fn is_brs(&self) -> bool {
        self.brs
    }
    pub fn data(&self) -> &[u8] {
        &self.data[..self.len as usize]
    }
    /// Mutable payload, for fault injection and in-place encoding.
    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data[..self.len as usize]
    }
    pub fn len(&self) -> usize {
        self.len as usize
    }
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// CAN FD allows only these payload lengths (DLC 0..=15).
pub fn is_valid_fd_len(len: usize) -> bool {
    matches!(len, 0..=8 | 12 | 16 | 20 | 24 | 32 | 48 | 64)
}

impl fmt::Debug for Frame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:03X}{}", self.id, if self.fd { "##" } else { "#" })?;
        for b in self.data() {
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_are_checked() {
        assert!(Frame::classic(0x181, &[0; 8]).is_ok());
        assert!(matches!(
            Frame::classic(0x181, &[0; 9]),
            Err(FrameError::BadLength { len: 9, .. })
        ));
        assert!(Frame::fd(0x181, &[0; 12], true).is_ok());
        assert!(Frame::fd(0x181, &[0; 10], true).is_err());
        assert!(matches!(
            Frame::classic(0x800, &[]),
            Err(FrameError::IdOutOfRange(0x800))
        ));
        let f = Frame::classic(0x7FF, &[1, 2, 3]).unwrap();
        assert_eq!(f.data(), &[1, 2, 3]);
        assert_eq!(format!("{f:?}"), "7FF#010203");
    }
}
