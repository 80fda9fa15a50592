//! The container both vpg file formats share: model files ([`crate::model`]) and run logs
//! ([`crate::log`]).
//!
//! A file starts with an 8-byte magic and its format version (u32 LE); then come
//! checksummed frames, each `payload length · CRC-32 of the payload (u32 LE) · payload`.
//! A model file is one frame with a u64 length that ends the file; a log is a sequence of
//! frames with u32 lengths, the last of which may be torn by a crash. The codec only checks
//! the container (magic, version range, lengths, checksums); what a payload means, and what
//! a reader tells the user to do about a refused file, is the format's own business, so
//! each format maps these errors into its own (`ModelError`, `LogError`).

use alloc::vec::Vec;

/// Bytes of magic and version before the first frame.
pub(crate) const PREAMBLE_LEN: usize = 8 + 4;

/// How wide a frame's length field is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum LenWidth {
    U32,
    U64,
}

impl LenWidth {
    const fn bytes(self) -> usize {
        match self {
            LenWidth::U32 => 4,
            LenWidth::U64 => 8,
        }
    }
}

/// One file format's container: its magic, the versions this build reads, the width of its
/// frame lengths and the largest frame it accepts.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Container {
    pub magic: [u8; 8],
    /// The version written, and the newest read.
    pub version: u32,
    pub oldest_read_version: u32,
    pub len_width: LenWidth,
    /// Longer frames are refused as corruption before their payload is looked at.
    pub max_frame_bytes: u64,
}

/// Why a file's preamble is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum PreambleError {
    #[error("{len} bytes is shorter than the {need}-byte header")]
    TooShort { len: usize, need: usize },
    #[error("bad magic at offset 0")]
    BadMagic,
    #[error("format version {found} at offset 8, this build reads versions {oldest}..={newest}")]
    Version {
        found: u32,
        oldest: u32,
        newest: u32,
    },
}

/// Why the frame at an offset is refused. The messages are what a log reader reports for
/// a torn tail, so they say how much of the frame is there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub(crate) enum FrameError {
    #[error("frame header cut short ({have} of {need} bytes)")]
    HeaderCut { have: usize, need: usize },
    #[error("frame length {declared} is implausible")]
    Implausible { declared: u64 },
    #[error("frame payload cut short ({have} of {declared} bytes)")]
    PayloadCut { have: usize, declared: u64 },
    /// The frame was to end the file, which is longer or shorter.
    #[error("frame of {declared} payload bytes, {have} bytes follow its header")]
    Length { have: usize, declared: u64 },
    #[error("frame checksum mismatch (stored {stored:#010x}, computed {computed:#010x})")]
    Checksum { stored: u32, computed: u32 },
}

impl Container {
    /// Bytes of a frame's length and checksum fields.
    pub(crate) const fn frame_header_len(&self) -> usize {
        self.len_width.bytes() + 4
    }

    /// Magic and (current) version, the first bytes of every file of this format.
    pub(crate) fn preamble(&self) -> [u8; PREAMBLE_LEN] {
        let mut h = [0u8; PREAMBLE_LEN];
        h[..8].copy_from_slice(&self.magic);
        h[8..].copy_from_slice(&self.version.to_le_bytes());
        h
    }

    /// Checks magic and version and returns the version. `min_len` is the shortest file
    /// that can be valid (a model file needs its one frame header; a log only the preamble).
    /// A foreign file is told apart from a short one whenever its magic can be read.
    pub(crate) fn read_preamble(&self, bytes: &[u8], min_len: usize) -> Result<u32, PreambleError> {
        if bytes.len() >= 8 && bytes[..8] != self.magic {
            return Err(PreambleError::BadMagic);
        }
        let need = min_len.max(PREAMBLE_LEN);
        if bytes.len() < need {
            return Err(PreambleError::TooShort {
                len: bytes.len(),
                need,
            });
        }
        let found = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if !(self.oldest_read_version..=self.version).contains(&found) {
            return Err(PreambleError::Version {
                found,
                oldest: self.oldest_read_version,
                newest: self.version,
            });
        }
        Ok(found)
    }

    /// Appends one frame holding `payload`.
    pub(crate) fn push_frame(&self, payload: &[u8], out: &mut Vec<u8>) {
        match self.len_width {
            LenWidth::U32 => out.extend_from_slice(&(payload.len() as u32).to_le_bytes()),
            LenWidth::U64 => out.extend_from_slice(&(payload.len() as u64).to_le_bytes()),
        }
        out.extend_from_slice(&crate::crc32::crc32(payload).to_le_bytes());
        out.extend_from_slice(payload);
    }

    /// The checksum-verified payload of the frame at `off` and the offset after it.
    pub(crate) fn frame_at<'a>(
        &self,
        bytes: &'a [u8],
        off: usize,
    ) -> Result<(&'a [u8], usize), FrameError> {
        let rest = bytes.get(off..).unwrap_or_default();
        let (declared, stored) = self.frame_header(rest)?;
        let need = self.frame_header_len();
        let have = rest.len() - need;
        // Compared as u64: a declared length beyond `usize` is simply longer than the file.
        if (have as u64) < declared {
            return Err(FrameError::PayloadCut { have, declared });
        }
        let payload = checked(&rest[need..need + declared as usize], stored)?;
        Ok((payload, off + need + payload.len()))
    }

    /// The checksum-verified payload of a frame at `off` that must end the file exactly
    /// (a model file's one frame: a short or padded file is refused before its checksum).
    pub(crate) fn last_frame<'a>(
        &self,
        bytes: &'a [u8],
        off: usize,
    ) -> Result<&'a [u8], FrameError> {
        let rest = bytes.get(off..).unwrap_or_default();
        let (declared, stored) = self.frame_header(rest)?;
        let have = rest.len() - self.frame_header_len();
        if have as u64 != declared {
            return Err(FrameError::Length { have, declared });
        }
        checked(&rest[self.frame_header_len()..], stored)
    }

    /// A frame's declared payload length and stored checksum.
    fn frame_header(&self, rest: &[u8]) -> Result<(u64, u32), FrameError> {
        let w = self.len_width.bytes();
        let need = self.frame_header_len();
        if rest.len() < need {
            return Err(FrameError::HeaderCut {
                have: rest.len(),
                need,
            });
        }
        let declared = match self.len_width {
            LenWidth::U32 => u64::from(u32::from_le_bytes([rest[0], rest[1], rest[2], rest[3]])),
            LenWidth::U64 => u64::from_le_bytes([
                rest[0], rest[1], rest[2], rest[3], rest[4], rest[5], rest[6], rest[7],
            ]),
        };
        let stored = u32::from_le_bytes([rest[w], rest[w + 1], rest[w + 2], rest[w + 3]]);
        if declared > self.max_frame_bytes {
            return Err(FrameError::Implausible { declared });
        }
        Ok((declared, stored))
    }
}

/// `payload` if its CRC-32 is `stored`.
fn checked(payload: &[u8], stored: u32) -> Result<&[u8], FrameError> {
    let computed = crate::crc32::crc32(payload);
    if computed != stored {
        return Err(FrameError::Checksum { stored, computed });
    }
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;

    const C32: Container = Container {
        magic: *b"TESTFMT\0",
        version: 3,
        oldest_read_version: 2,
        len_width: LenWidth::U32,
        max_frame_bytes: 1000,
    };

    #[test]
    fn frames_round_trip_and_say_what_is_wrong() {
        let mut f = C32.preamble().to_vec();
        C32.push_frame(b"hello", &mut f);
        C32.push_frame(b"", &mut f);
        assert_eq!(C32.read_preamble(&f, 0), Ok(3));
        let (p, next) = C32.frame_at(&f, PREAMBLE_LEN).unwrap();
        assert_eq!((p, next), (&b"hello"[..], PREAMBLE_LEN + 8 + 5));
        let (p, end) = C32.frame_at(&f, next).unwrap();
        assert_eq!((p, end), (&b""[..], f.len()));
        assert_eq!(
            C32.frame_at(&f, end),
            Err(FrameError::HeaderCut { have: 0, need: 8 })
        );
        assert_eq!(
            C32.frame_at(&f[..PREAMBLE_LEN + 10], PREAMBLE_LEN),
            Err(FrameError::PayloadCut {
                have: 2,
                declared: 5
            })
        );
        let mut bad = f.clone();
        bad[PREAMBLE_LEN + 8] ^= 1;
        assert!(matches!(
            C32.frame_at(&bad, PREAMBLE_LEN),
            Err(FrameError::Checksum { .. })
        ));
        let mut long = C32.preamble().to_vec();
        long.extend_from_slice(&1001u32.to_le_bytes());
        long.extend_from_slice(&[0; 4]);
        assert_eq!(
            C32.frame_at(&long, PREAMBLE_LEN),
            Err(FrameError::Implausible { declared: 1001 })
        );
    }

    #[test]
    fn preambles_are_checked_magic_first() {
        let c64 = Container {
            len_width: LenWidth::U64,
            ..C32
        };
        let mut f = c64.preamble().to_vec();
        c64.push_frame(&[7; 3], &mut f);
        assert_eq!(f.len(), PREAMBLE_LEN + 12 + 3);
        assert_eq!(c64.read_preamble(&f, 24), Ok(3));
        assert_eq!(c64.last_frame(&f, PREAMBLE_LEN), Ok(&[7u8; 3][..]));
        let mut padded = f.clone();
        padded.push(0);
        assert_eq!(
            c64.last_frame(&padded, PREAMBLE_LEN),
            Err(FrameError::Length {
                have: 4,
                declared: 3
            })
        );
        assert_eq!(
            c64.read_preamble(&f[..10], 24),
            Err(PreambleError::TooShort { len: 10, need: 24 })
        );
        assert_eq!(
            c64.read_preamble(b"NOTAFILE", 24),
            Err(PreambleError::BadMagic)
        );
        for (v, ok) in [(1, false), (2, true), (3, true), (4, false)] {
            let mut g = f.clone();
            g[8..12].copy_from_slice(&u32::to_le_bytes(v));
            assert_eq!(c64.read_preamble(&g, 24).is_ok(), ok, "version {v}");
        }
    }
}
