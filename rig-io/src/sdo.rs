//! SDO, the service data object of CiA 301: confirmed reads (upload) and writes (download)
//! of object-dictionary entries, expedited (up to 4 bytes in the initiate frame) or
//! segmented (7 bytes per segment, toggle bit alternating), with abort codes for every
//! failure. Block transfer is not supported (answered with abort 0x05040001).
//!
//! Wire format (client → server on `0x600 + node`, server → client on `0x580 + node`, always
//! 8 data bytes): byte 0 the command specifier, bytes 1–2 the index (LE), byte 3 the
//! sub-index, bytes 4–7 data, size or abort code.
//!
//! - [`SdoServer`]: the node side, over an [`ObjectDictionary`]. One frame in, at most one
//!   frame out; no allocation after construction for objects up to its buffer size.
//! - [`ClientTransfer`]: the client side as a state machine (no I/O, no clock), and
//!   [`SdoClient`]: a blocking client over a [`Bus`] with a timeout, for configure time or a
//!   non-real-time thread only (it waits on the bus), never the 1 kHz loop.

use crate::bus::{Bus, BusError, BusEvent};
use crate::frame::Frame;
use crate::od::{EntryId, ObjectDictionary};
use std::fmt;
use std::time::{Duration, Instant};

// The SDO COB-ID bases are CANopen's, with the other COB-IDs; the abort codes are what the
// object dictionary's access checks answer, so they live below both.
pub use crate::canopen::{COB_SDO_RX, COB_SDO_TX};
pub use crate::sdo_abort::SdoAbort;
/// Largest value a segmented transfer carries (the server refuses longer downloads with
/// 0x05040005 "out of memory" rather than grow its buffer without bound).
pub const MAX_TRANSFER_BYTES: usize = 4096;

/// An abort frame's 8 bytes.
pub fn abort_frame_data(index: u16, sub: u8, code: SdoAbort) -> [u8; 8] {
    let mut d = [0u8; 8];
    d[0] = 0x80;
    d[1..3].copy_from_slice(&index.to_le_bytes());
    d[3] = sub;
    d[4..8].copy_from_slice(&code.0.to_le_bytes());
    d
}

fn mux(d: &[u8]) -> (u16, u8) {
    (u16::from_le_bytes([d[1], d[2]]), d[3])
}

fn frame_with(id: u16, d: [u8; 8]) -> Frame {
    Frame::classic(id, &d).expect("8 bytes, 11-bit id")
}

// ---------------------------------------------------------------------------------------
// Server

/// A device's own check of an SDO download (entry, new bytes) before it is stored.
pub type WriteCheck<'a> = dyn FnMut(&ObjectDictionary, EntryId, &[u8]) -> Result<(), SdoAbort> + 'a;

#[derive(Debug, Clone)]
enum ServerState {
    Idle,
    Download {
        id: EntryId,
        index: u16,
        sub: u8,
        toggle: bool,
        size: Option<usize>,
    },
    Upload {
        index: u16,
        sub: u8,
        toggle: bool,
        offset: usize,
    },
}

/// What a request did to the dictionary, for the device to act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdoEvent {
    /// A download completed: the entry holds a new value.
    Written(EntryId),
}

/// The SDO server of one node.
#[derive(Debug, Clone)]
pub struct SdoServer {
    node: u8,
    state: ServerState,
    buf: Vec<u8>,
    /// Requests answered with an abort.
    pub aborts: u64,
}

impl SdoServer {
    /// A server for `node` whose buffer fits the largest value of `od` (no allocation in
    /// transfers up to that size).
    pub fn new(node: u8, od: &ObjectDictionary) -> Self {
        Self {
            node,
            state: ServerState::Idle,
            buf: Vec::with_capacity(od.largest_value_bytes().max(64)),
            aborts: 0,
        }
    }
    pub fn node(&self) -> u8 {
        self.node
    }
    /// The COB-ID of requests to this server.
    pub fn request_id(&self) -> u16 {
        COB_SDO_RX + self.node as u16
    }
    pub fn response_id(&self) -> u16 {
        COB_SDO_TX + self.node as u16
    }

    /// Handles one frame. Frames on other identifiers are ignored (`(None, None)`); a request
    /// is answered with a response or an abort frame on `0x580 + node`.
    pub fn on_frame(
        &mut self,
        od: &mut ObjectDictionary,
        f: &Frame,
    ) -> (Option<Frame>, Option<SdoEvent>) {
        self.on_frame_checked(od, f, &mut |_, _, _| Ok(()))
    }

    /// [`Self::on_frame`] with the device's own check of a download before it is stored
    /// (after the dictionary's checks of access, length and limits): e.g. values a range
    /// cannot express, answered with the abort code it returns.
    pub fn on_frame_checked(
        &mut self,
        od: &mut ObjectDictionary,
        f: &Frame,
        check: &mut WriteCheck<'_>,
    ) -> (Option<Frame>, Option<SdoEvent>) {
        if f.id() != self.request_id() {
            return (None, None);
        }
        let d = f.data();
        if d.len() != 8 {
            // CiA 301 SDOs are always 8 bytes; a short frame cannot even name its object.
            let (index, sub) = if d.len() >= 4 { mux(d) } else { (0, 0) };
            self.state = ServerState::Idle;
            return (Some(self.abort(index, sub, SdoAbort::BAD_COMMAND)), None);
        }
        let mut data = [0u8; 8];
        data.copy_from_slice(d);
        match self.handle(od, &data, check) {
            Ok((reply, ev)) => (reply.map(|r| frame_with(self.response_id(), r)), ev),
            Err((index, sub, code)) => {
                self.state = ServerState::Idle;
                (Some(self.abort(index, sub, code)), None)
            }
        }
    }

    fn abort(&mut self, index: u16, sub: u8, code: SdoAbort) -> Frame {
        self.aborts += 1;
        frame_with(self.response_id(), abort_frame_data(index, sub, code))
    }

    #[allow(clippy::type_complexity)]
    fn handle(
        &mut self,
        od: &mut ObjectDictionary,
        d: &[u8; 8],
        check: &mut WriteCheck<'_>,
    ) -> Result<(Option<[u8; 8]>, Option<SdoEvent>), (u16, u8, SdoAbort)> {
        let (index, sub) = mux(d);
        let cs = d[0] >> 5;
        match cs {
            // Abort from the client: drop the transfer, no answer.
            4 => {
                self.state = ServerState::Idle;
                Ok((None, None))
            }
            // Initiate download.
            1 => {
                let id = od.sdo_lookup(index, sub).map_err(|c| (index, sub, c))?;
                let expedited = d[0] & 0x02 != 0;
                let sized = d[0] & 0x01 != 0;
                if expedited {
                    let n = if sized {
                        4 - ((d[0] >> 2) & 0x03) as usize
                    } else {
                        // Size not indicated: the object's own size (at most 4 bytes).
                        od.entry(id).data_type.size_bytes().unwrap_or(4).min(4)
                    };
                    write_checked(od, id, &d[4..4 + n], check).map_err(|c| (index, sub, c))?;
                    self.state = ServerState::Idle;
                    let mut r = [0u8; 8];
                    r[0] = 0x60;
                    r[1..4].copy_from_slice(&d[1..4]);
                    Ok((Some(r), Some(SdoEvent::Written(id))))
                } else {
                    let e = od.entry(id);
                    if !e.access.writable() {
                        return Err((index, sub, SdoAbort::READ_ONLY));
                    }
                    let size = if sized {
                        let n = u32::from_le_bytes([d[4], d[5], d[6], d[7]]) as usize;
                        if n > MAX_TRANSFER_BYTES {
                            return Err((index, sub, SdoAbort::OUT_OF_MEMORY));
                        }
                        if e.data_type.size_bytes().is_some_and(|want| want != n) {
                            return Err((index, sub, SdoAbort::LENGTH_MISMATCH));
                        }
                        Some(n)
                    } else {
                        None
                    };
                    self.buf.clear();
                    self.state = ServerState::Download {
                        id,
                        index,
                        sub,
                        toggle: false,
                        size,
                    };
                    let mut r = [0u8; 8];
                    r[0] = 0x60;
                    r[1..4].copy_from_slice(&d[1..4]);
                    Ok((Some(r), None))
                }
            }
            // Download segment.
            0 => {
                let ServerState::Download {
                    id,
                    index,
                    sub,
                    toggle,
                    size,
                } = self.state
                else {
                    return Err((0, 0, SdoAbort::BAD_COMMAND));
                };
                let t = d[0] & 0x10 != 0;
                if t != toggle {
                    return Err((index, sub, SdoAbort::TOGGLE_NOT_ALTERNATED));
                }
                let unused = ((d[0] >> 1) & 0x07) as usize;
                let last = d[0] & 0x01 != 0;
                let seg = &d[1..8 - unused];
                if self.buf.len() + seg.len() > size.unwrap_or(MAX_TRANSFER_BYTES) {
                    return Err((index, sub, SdoAbort::LENGTH_MISMATCH));
                }
                self.buf.extend_from_slice(seg);
                let mut r = [0u8; 8];
                r[0] = 0x20 | if t { 0x10 } else { 0 };
                if last {
                    if size.is_some_and(|n| n != self.buf.len()) {
                        return Err((index, sub, SdoAbort::LENGTH_MISMATCH));
                    }
                    let data = std::mem::take(&mut self.buf);
                    let res = write_checked(od, id, &data, check);
                    self.buf = data;
                    res.map_err(|c| (index, sub, c))?;
                    self.state = ServerState::Idle;
                    Ok((Some(r), Some(SdoEvent::Written(id))))
                } else {
                    self.state = ServerState::Download {
                        id,
                        index,
                        sub,
                        toggle: !toggle,
                        size,
                    };
                    Ok((Some(r), None))
                }
            }
            // Initiate upload.
            2 => {
                let id = od.sdo_lookup(index, sub).map_err(|c| (index, sub, c))?;
                let bytes = od.sdo_read(id).map_err(|c| (index, sub, c))?;
                let mut r = [0u8; 8];
                r[1..4].copy_from_slice(&d[1..4]);
                if bytes.len() <= 4 && !bytes.is_empty() {
                    r[0] = 0x43 | (((4 - bytes.len()) as u8) << 2);
                    r[4..4 + bytes.len()].copy_from_slice(bytes);
                    self.state = ServerState::Idle;
                } else {
                    if bytes.len() > MAX_TRANSFER_BYTES {
                        return Err((index, sub, SdoAbort::OUT_OF_MEMORY));
                    }
                    r[0] = 0x41;
                    r[4..8].copy_from_slice(&(bytes.len() as u32).to_le_bytes());
                    self.buf.clear();
                    self.buf.extend_from_slice(bytes);
                    self.state = ServerState::Upload {
                        index,
                        sub,
                        toggle: false,
                        offset: 0,
                    };
                }
                Ok((Some(r), None))
            }
            // Upload segment.
            3 => {
                let ServerState::Upload {
                    index,
                    sub,
                    toggle,
                    offset,
                } = self.state
                else {
                    return Err((0, 0, SdoAbort::BAD_COMMAND));
                };
                let t = d[0] & 0x10 != 0;
                if t != toggle {
                    return Err((index, sub, SdoAbort::TOGGLE_NOT_ALTERNATED));
                }
                let rest = &self.buf[offset..];
                let n = rest.len().min(7);
                let last = n == rest.len();
                let mut r = [0u8; 8];
                r[0] = (if t { 0x10 } else { 0 })
                    | (((7 - n) as u8) << 1)
                    | if last { 0x01 } else { 0 };
                r[1..1 + n].copy_from_slice(&rest[..n]);
                self.state = if last {
                    ServerState::Idle
                } else {
                    ServerState::Upload {
                        index,
                        sub,
                        toggle: !toggle,
                        offset: offset + n,
                    }
                };
                Ok((Some(r), None))
            }
            // Block transfers (5, 6) and 7 are not supported.
            _ => Err((index, sub, SdoAbort::BAD_COMMAND)),
        }
    }
}

/// An SDO write with the generic CiA 301 checks of PDO mapping entries on top of the
/// entry's own (access, length, limits): a mapping entry must name an existing, mappable
/// object of that bit length, and the mapped objects must fit a CAN FD frame (512 bits; a
/// device on a classic bus checks its 64 in its own `check`).
fn write_checked(
    od: &mut ObjectDictionary,
    id: EntryId,
    data: &[u8],
    check: &mut WriteCheck<'_>,
) -> Result<(), SdoAbort> {
    od.sdo_check(id, data)?;
    let (index, sub) = (od.entry(id).index, od.entry(id).sub);
    let is_mapping = (0x1600..=0x17FF).contains(&index) || (0x1A00..=0x1BFF).contains(&index);
    if is_mapping {
        if sub >= 1 && data.len() == 4 {
            let m = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
            if m != 0 {
                check_mapping_entry(od, index < 0x1A00, m)?;
            }
        } else if sub == 0 && data.len() == 1 {
            let n = data[0];
            let mut bits = 0u32;
            for s in 1..=n {
                let e = od
                    .get(index, s)
                    .ok_or(SdoAbort::VALUE_OUT_OF_RANGE)?
                    .value();
                let crate::od::Value::Int(m) = e else {
                    return Err(SdoAbort::GENERAL);
                };
                let m = m as u32;
                check_mapping_entry(od, index < 0x1A00, m)?;
                bits += m & 0xFF;
            }
            if bits > 8 * crate::frame::FD_MAX_LEN as u32 {
                return Err(SdoAbort::PDO_TOO_LONG);
            }
        }
    }
    check(od, id, data)?;
    od.sdo_write(id, data)
}

fn check_mapping_entry(od: &ObjectDictionary, rpdo: bool, m: u32) -> Result<(), SdoAbort> {
    let (mi, ms, bits) = ((m >> 16) as u16, (m >> 8) as u8, m as u8);
    let e = od.get(mi, ms).ok_or(SdoAbort::CANNOT_MAP)?;
    let dir_ok = if rpdo {
        e.access.writable()
    } else {
        e.access.readable()
    };
    if !e.pdo_mappable || !dir_ok || e.bit_len() != Some(bits) {
        return Err(SdoAbort::CANNOT_MAP);
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Client

/// Why a client transfer failed.
#[derive(Debug, thiserror::Error)]
pub enum SdoError {
    #[error("SDO node {node} object {index:#06x} sub {sub}: server {abort}")]
    Abort {
        node: u8,
        index: u16,
        sub: u8,
        abort: SdoAbort,
    },
    #[error(
        "SDO node {node} object {index:#06x} sub {sub}: no answer within {timeout:?} (abort 0x05040000 sent)"
    )]
    Timeout {
        node: u8,
        index: u16,
        sub: u8,
        timeout: Duration,
    },
    #[error("SDO node {node} object {index:#06x} sub {sub}: protocol error: {what}")]
    Protocol {
        node: u8,
        index: u16,
        sub: u8,
        what: String,
    },
    #[error(
        "SDO node {node} object {index:#06x} sub {sub}: expected {expected} byte(s), got {got}"
    )]
    WrongLength {
        node: u8,
        index: u16,
        sub: u8,
        expected: usize,
        got: usize,
    },
    #[error("SDO node {node}: {source}")]
    Bus { node: u8, source: BusError },
}

impl SdoError {
    /// The abort code of a server abort, or 0x05040000 for a timeout.
    pub fn abort_code(&self) -> Option<SdoAbort> {
        match self {
            SdoError::Abort { abort, .. } => Some(*abort),
            SdoError::Timeout { .. } => Some(SdoAbort::TIMEOUT),
            _ => None,
        }
    }
}

/// What the client does next.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Step {
    /// Send this request and wait for the next response.
    Send(Frame),
    /// The transfer is complete (uploaded bytes; empty for a download).
    Done(Vec<u8>),
}

#[derive(Debug, Clone)]
enum ClientState {
    UploadInit,
    UploadSeg { toggle: bool, size: Option<usize> },
    DownloadInit { segmented: bool },
    DownloadSeg { toggle: bool, last: bool },
    Finished,
}

/// One client transfer as a state machine: [`ClientTransfer::upload`] /
/// [`ClientTransfer::download`] give the first request, [`ClientTransfer::on_response`] each
/// next one. No I/O, no clock: [`SdoClient`] drives it over a bus with a timeout.
#[derive(Debug, Clone)]
pub struct ClientTransfer {
    pub node: u8,
    pub index: u16,
    pub sub: u8,
    data: Vec<u8>,
    offset: usize,
    state: ClientState,
}

impl ClientTransfer {
    fn req(&self, d: [u8; 8]) -> Frame {
        frame_with(COB_SDO_RX + self.node as u16, d)
    }
    fn initiate(&self, cmd: u8, tail: [u8; 4]) -> Frame {
        let mut d = [0u8; 8];
        d[0] = cmd;
        d[1..3].copy_from_slice(&self.index.to_le_bytes());
        d[3] = self.sub;
        d[4..8].copy_from_slice(&tail);
        self.req(d)
    }

    /// An upload (read) of (index, sub) from `node`; returns the transfer and its first request.
    pub fn upload(node: u8, index: u16, sub: u8) -> (Self, Frame) {
        let t = Self {
            node,
            index,
            sub,
            data: Vec::new(),
            offset: 0,
            state: ClientState::UploadInit,
        };
        let f = t.initiate(0x40, [0; 4]);
        (t, f)
    }

    /// A download (write) of `data` to (index, sub) of `node`: expedited up to 4 bytes,
    /// segmented beyond.
    pub fn download(node: u8, index: u16, sub: u8, data: &[u8]) -> (Self, Frame) {
        let segmented = data.len() > 4 || data.is_empty();
        let t = Self {
            node,
            index,
            sub,
            data: data.to_vec(),
            offset: 0,
            state: ClientState::DownloadInit { segmented },
        };
        let f = if segmented {
            t.initiate(0x21, (data.len() as u32).to_le_bytes())
        } else {
            let mut tail = [0u8; 4];
            tail[..data.len()].copy_from_slice(data);
            t.initiate(0x23 | (((4 - data.len()) as u8) << 2), tail)
        };
        (t, f)
    }

    /// The COB-ID the server answers on.
    pub fn response_id(&self) -> u16 {
        COB_SDO_TX + self.node as u16
    }

    /// The abort request this client sends when it gives up (e.g. on timeout).
    pub fn abort_request(&self, code: SdoAbort) -> Frame {
        self.req(abort_frame_data(self.index, self.sub, code))
    }

    fn protocol(&self, what: impl Into<String>) -> SdoError {
        SdoError::Protocol {
            node: self.node,
            index: self.index,
            sub: self.sub,
            what: what.into(),
        }
    }

    fn next_download_segment(&mut self, toggle: bool) -> Frame {
        let rest = &self.data[self.offset..];
        let n = rest.len().min(7);
        let last = n == rest.len();
        let mut d = [0u8; 8];
        d[0] = (if toggle { 0x10 } else { 0 }) | (((7 - n) as u8) << 1) | u8::from(last);
        d[1..1 + n].copy_from_slice(&rest[..n]);
        self.offset += n;
        self.state = ClientState::DownloadSeg { toggle, last };
        self.req(d)
    }

    /// Handles a response frame. Frames on other identifiers give `Ok(None)` (not ours).
    /// A server abort, or a response that does not fit the transfer, is an error (the
    /// caller should then send [`Self::abort_request`] for the latter).
    pub fn on_response(&mut self, f: &Frame) -> Result<Option<Step>, SdoError> {
        if f.id() != self.response_id() {
            return Ok(None);
        }
        let d = f.data();
        if d.len() != 8 {
            return Err(self.protocol(format!("response of {} bytes (expected 8)", d.len())));
        }
        if d[0] == 0x80 {
            return Err(SdoError::Abort {
                node: self.node,
                index: self.index,
                sub: self.sub,
                abort: SdoAbort(u32::from_le_bytes([d[4], d[5], d[6], d[7]])),
            });
        }
        let scs = d[0] >> 5;
        let check_mux = |t: &Self| {
            let (i, s) = mux(d);
            if (i, s) != (t.index, t.sub) {
                return Err(t.protocol(format!("response names {i:#06x} sub {s}")));
            }
            Ok(())
        };
        match self.state.clone() {
            ClientState::UploadInit => {
                if scs != 2 {
                    return Err(self.protocol(format!("command {:#04x} to an upload", d[0])));
                }
                check_mux(self)?;
                let expedited = d[0] & 0x02 != 0;
                let sized = d[0] & 0x01 != 0;
                if expedited {
                    let n = if sized {
                        4 - ((d[0] >> 2) & 0x03) as usize
                    } else {
                        4
                    };
                    self.state = ClientState::Finished;
                    Ok(Some(Step::Done(d[4..4 + n].to_vec())))
                } else {
                    let size = sized.then(|| u32::from_le_bytes([d[4], d[5], d[6], d[7]]) as usize);
                    if size.is_some_and(|n| n > MAX_TRANSFER_BYTES) {
                        return Err(self.protocol(format!(
                            "announced size {} beyond {MAX_TRANSFER_BYTES}",
                            size.unwrap_or(0)
                        )));
                    }
                    self.data.clear();
                    self.data.reserve(size.unwrap_or(0));
                    self.state = ClientState::UploadSeg {
                        toggle: false,
                        size,
                    };
                    Ok(Some(Step::Send(self.req([0x60, 0, 0, 0, 0, 0, 0, 0]))))
                }
            }
            ClientState::UploadSeg { toggle, size } => {
                if scs != 0 {
                    return Err(self.protocol(format!("command {:#04x} to a segment", d[0])));
                }
                if (d[0] & 0x10 != 0) != toggle {
                    return Err(self.protocol("toggle bit not alternated"));
                }
                let unused = ((d[0] >> 1) & 0x07) as usize;
                self.data.extend_from_slice(&d[1..8 - unused]);
                if self.data.len() > size.unwrap_or(MAX_TRANSFER_BYTES) {
                    return Err(self.protocol("more data than announced"));
                }
                if d[0] & 0x01 != 0 {
                    if size.is_some_and(|n| n != self.data.len()) {
                        return Err(self.protocol(format!(
                            "{} bytes received, {} announced",
                            self.data.len(),
                            size.unwrap_or(0)
                        )));
                    }
                    self.state = ClientState::Finished;
                    Ok(Some(Step::Done(std::mem::take(&mut self.data))))
                } else {
                    self.state = ClientState::UploadSeg {
                        toggle: !toggle,
                        size,
                    };
                    let cmd = 0x60 | if toggle { 0 } else { 0x10 };
                    Ok(Some(Step::Send(self.req([cmd, 0, 0, 0, 0, 0, 0, 0]))))
                }
            }
            ClientState::DownloadInit { segmented } => {
                if scs != 3 {
                    return Err(self.protocol(format!("command {:#04x} to a download", d[0])));
                }
                check_mux(self)?;
                if segmented {
                    Ok(Some(Step::Send(self.next_download_segment(false))))
                } else {
                    self.state = ClientState::Finished;
                    Ok(Some(Step::Done(Vec::new())))
                }
            }
            ClientState::DownloadSeg { toggle, last } => {
                if scs != 1 {
                    return Err(self.protocol(format!("command {:#04x} to a segment", d[0])));
                }
                if (d[0] & 0x10 != 0) != toggle {
                    return Err(self.protocol("toggle bit not alternated"));
                }
                if last {
                    self.state = ClientState::Finished;
                    Ok(Some(Step::Done(Vec::new())))
                } else {
                    Ok(Some(Step::Send(self.next_download_segment(!toggle))))
                }
            }
            ClientState::Finished => Err(self.protocol("response after the transfer ended")),
        }
    }
}

/// A blocking SDO client over a bus: one transfer at a time, each response awaited up to
/// `timeout` (a timeout sends abort 0x05040000 and fails). For configure time or a non-RT
/// thread: it blocks in [`Bus::wait`]. Frames that are not its responses are kept (up to
/// 4096) for the caller in [`SdoClient::take_other_frames`].
pub struct SdoClient<'a> {
    bus: &'a mut dyn Bus,
    timeout: Duration,
    now: Box<dyn FnMut() -> Duration + 'a>,
    other: Vec<Frame>,
}

impl fmt::Debug for SdoClient<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SdoClient")
            .field("bus", &self.bus.name())
            .field("timeout", &self.timeout)
            .finish()
    }
}

macro_rules! typed {
    ($up:ident, $down:ident, $t:ty, $n:expr) => {
        /// Typed upload: the object must answer with exactly the type's size.
        pub fn $up(&mut self, node: u8, index: u16, sub: u8) -> Result<$t, SdoError> {
            let b = self.upload(node, index, sub)?;
            let a: [u8; $n] = b.as_slice().try_into().map_err(|_| SdoError::WrongLength {
                node,
                index,
                sub,
                expected: $n,
                got: b.len(),
            })?;
            Ok(<$t>::from_le_bytes(a))
        }
        /// Typed download (little endian, expedited).
        pub fn $down(&mut self, node: u8, index: u16, sub: u8, v: $t) -> Result<(), SdoError> {
            self.download(node, index, sub, &v.to_le_bytes())
        }
    };
}

impl<'a> SdoClient<'a> {
    /// A client on `bus` timing out after `timeout` per response, on the wall clock.
    pub fn new(bus: &'a mut dyn Bus, timeout: Duration) -> Self {
        let t0 = Instant::now();
        Self::with_clock(bus, timeout, move || t0.elapsed())
    }

    /// A client with time passed in: `now` returns the time since any fixed origin.
    pub fn with_clock(
        bus: &'a mut dyn Bus,
        timeout: Duration,
        now: impl FnMut() -> Duration + 'a,
    ) -> Self {
        Self {
            bus,
            timeout,
            now: Box::new(now),
            other: Vec::new(),
        }
    }

    pub fn timeout(&self) -> Duration {
        self.timeout
    }
    pub fn set_timeout(&mut self, t: Duration) {
        self.timeout = t;
    }

    /// Frames received during transfers that were not SDO responses to them.
    pub fn take_other_frames(&mut self) -> Vec<Frame> {
        std::mem::take(&mut self.other)
    }

    fn run(&mut self, mut t: ClientTransfer, first: Frame) -> Result<Vec<u8>, SdoError> {
        let node = t.node;
        let bus_err = |source| SdoError::Bus { node, source };
        self.bus.send(&first).map_err(bus_err)?;
        let mut deadline = (self.now)() + self.timeout;
        loop {
            let now = (self.now)();
            if now >= deadline {
                let _ = self.bus.send(&t.abort_request(SdoAbort::TIMEOUT));
                return Err(SdoError::Timeout {
                    node,
                    index: t.index,
                    sub: t.sub,
                    timeout: self.timeout,
                });
            }
            let Some(ev) = self.bus.wait(deadline - now).map_err(bus_err)? else {
                continue;
            };
            let BusEvent::Frame(f) = ev else { continue };
            match t.on_response(&f) {
                Ok(None) => {
                    if self.other.len() < 4096 {
                        self.other.push(f);
                    }
                }
                Ok(Some(Step::Send(next))) => {
                    self.bus.send(&next).map_err(bus_err)?;
                    deadline = (self.now)() + self.timeout;
                }
                Ok(Some(Step::Done(data))) => return Ok(data),
                Err(e) => {
                    if matches!(e, SdoError::Protocol { .. }) {
                        let _ = self.bus.send(&t.abort_request(SdoAbort::GENERAL));
                    }
                    return Err(e);
                }
            }
        }
    }

    /// Reads (index, sub) of `node`.
    pub fn upload(&mut self, node: u8, index: u16, sub: u8) -> Result<Vec<u8>, SdoError> {
        let (t, f) = ClientTransfer::upload(node, index, sub);
        self.run(t, f)
    }

    /// Writes `data` to (index, sub) of `node`.
    pub fn download(&mut self, node: u8, index: u16, sub: u8, data: &[u8]) -> Result<(), SdoError> {
        let (t, f) = ClientTransfer::download(node, index, sub, data);
        self.run(t, f).map(|_| ())
    }

    typed!(upload_u8, download_u8, u8, 1);
    typed!(upload_u16, download_u16, u16, 2);
    typed!(upload_u32, download_u32, u32, 4);
    typed!(upload_i8, download_i8, i8, 1);
    typed!(upload_i16, download_i16, i16, 2);
    typed!(upload_i32, download_i32, i32, 4);

    /// Reads a VISIBLE_STRING (trailing NULs dropped, bytes outside ASCII kept as U+FFFD).
    pub fn upload_string(&mut self, node: u8, index: u16, sub: u8) -> Result<String, SdoError> {
        let b = self.upload(node, index, sub)?;
        let end = b.iter().rposition(|&c| c != 0).map_or(0, |k| k + 1);
        Ok(String::from_utf8_lossy(&b[..end]).into_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::od::{Access, DataType, Entry, ObjectKind, Value};

    fn od() -> ObjectDictionary {
        let mut od = ObjectDictionary::new();
        let e = |i, s, t, a, v| Entry::new(i, s, "x", t, a, v).unwrap();
        od.add_var(e(
            0x1000,
            0,
            DataType::Unsigned32,
            Access::Ro,
            Value::Int(0x20192),
        ))
        .unwrap();
        od.add_var(e(
            0x1008,
            0,
            DataType::VisibleString,
            Access::Const,
            Value::Bytes(b"vpg virtual servo-hydraulic actuator".to_vec()),
        ))
        .unwrap();
        od.add_var(e(
            0x2001,
            0,
            DataType::OctetString,
            Access::Rw,
            Value::Bytes(vec![]),
        ))
        .unwrap();
        od.add_var(e(0x6040, 0, DataType::Unsigned16, Access::Rww, Value::Int(0)).mappable())
            .unwrap();
        od.add_var(
            e(
                0x6041,
                0,
                DataType::Unsigned16,
                Access::Ro,
                Value::Int(0x40),
            )
            .mappable(),
        )
        .unwrap();
        od.add_var(e(0x6060, 0, DataType::Integer8, Access::Rw, Value::Int(8)).limits(8, 8))
            .unwrap();
        od.add_record(
            0x1600,
            "RPDO1 mapping",
            ObjectKind::Record,
            vec![e(
                0x1600,
                1,
                DataType::Unsigned32,
                Access::Rw,
                Value::Int(0x6040_0010),
            )],
        )
        .unwrap();
        od
    }

    /// Runs one client transfer against a server, frame by frame, and returns the result
    /// and the number of request frames.
    fn exchange(
        od: &mut ObjectDictionary,
        srv: &mut SdoServer,
        (mut t, mut req): (ClientTransfer, Frame),
    ) -> (Result<Vec<u8>, SdoError>, usize, Vec<SdoEvent>) {
        let mut n = 0;
        let mut events = Vec::new();
        loop {
            n += 1;
            let (reply, ev) = srv.on_frame(od, &req);
            events.extend(ev);
            let reply = reply.expect("server answers every request");
            assert_eq!(reply.id(), 0x581);
            assert_eq!(reply.len(), 8);
            match t.on_response(&reply) {
                Ok(Some(Step::Send(f))) => req = f,
                Ok(Some(Step::Done(d))) => return (Ok(d), n, events),
                Ok(None) => panic!("response on the wrong id"),
                Err(e) => return (Err(e), n, events),
            }
        }
    }

    #[test]
    fn expedited_and_segmented_both_ways() {
        let mut od = od();
        let mut srv = SdoServer::new(1, &od);
        let (r, n, _) = exchange(&mut od, &mut srv, ClientTransfer::upload(1, 0x1000, 0));
        assert_eq!((r.unwrap(), n), (vec![0x92, 0x01, 0x02, 0x00], 1));
        // 36 bytes: initiate + ceil(36 / 7) = 6 segments.
        let (r, n, _) = exchange(&mut od, &mut srv, ClientTransfer::upload(1, 0x1008, 0));
        assert_eq!(r.unwrap(), b"vpg virtual servo-hydraulic actuator");
        assert_eq!(n, 7);
        // Segmented download of 15 bytes: initiate + 3 segments; read back.
        let payload: Vec<u8> = (1..=15).collect();
        let (r, n, ev) = exchange(
            &mut od,
            &mut srv,
            ClientTransfer::download(1, 0x2001, 0, &payload),
        );
        r.unwrap();
        assert_eq!(n, 4);
        assert_eq!(ev, [SdoEvent::Written(od.id(0x2001, 0).unwrap())]);
        let (r, _, _) = exchange(&mut od, &mut srv, ClientTransfer::upload(1, 0x2001, 0));
        assert_eq!(r.unwrap(), payload);
        // Expedited download of a u16.
        let (r, n, _) = exchange(
            &mut od,
            &mut srv,
            ClientTransfer::download(1, 0x6040, 0, &0x0006u16.to_le_bytes()),
        );
        r.unwrap();
        assert_eq!(n, 1);
        assert_eq!(od.get(0x6040, 0).unwrap().value(), Value::Int(6));
    }

    #[test]
    fn wire_bytes_follow_cia301() {
        let mut od = od();
        let mut srv = SdoServer::new(1, &od);
        let req = Frame::classic(0x601, &[0x40, 0x00, 0x10, 0, 0, 0, 0, 0]).unwrap();
        let (r, _) = srv.on_frame(&mut od, &req);
        assert_eq!(
            r.unwrap().data(),
            &[0x43, 0x00, 0x10, 0, 0x92, 0x01, 0x02, 0x00]
        );
        let req = Frame::classic(0x601, &[0x2B, 0x40, 0x60, 0, 0x07, 0, 0, 0]).unwrap();
        let (r, _) = srv.on_frame(&mut od, &req);
        assert_eq!(r.unwrap().data(), &[0x60, 0x40, 0x60, 0, 0, 0, 0, 0]);
        let req = Frame::classic(0x601, &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0]).unwrap();
        let (r, _) = srv.on_frame(&mut od, &req);
        assert_eq!(r.unwrap().data(), &[0x41, 0x08, 0x10, 0, 36, 0, 0, 0]);
        let req = Frame::classic(0x601, &[0x60, 0, 0, 0, 0, 0, 0, 0]).unwrap();
        let (r, _) = srv.on_frame(&mut od, &req);
        assert_eq!(r.unwrap().data(), b"\x00vpg vir");
        // Other nodes' requests are not ours.
        let req = Frame::classic(0x602, &[0x40, 0x00, 0x10, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(srv.on_frame(&mut od, &req), (None, None));
    }

    fn abort_of(od: &mut ObjectDictionary, srv: &mut SdoServer, d: [u8; 8]) -> SdoAbort {
        let (r, _) = srv.on_frame(od, &Frame::classic(0x601, &d).unwrap());
        let r = r.unwrap();
        assert_eq!(r.data()[0], 0x80, "{r:?}");
        SdoAbort(u32::from_le_bytes(r.data()[4..8].try_into().unwrap()))
    }

    #[test]
    fn abort_codes() {
        let mut od = od();
        let mut srv = SdoServer::new(1, &od);
        let s = &mut srv;
        let o = &mut od;
        assert_eq!(
            abort_of(o, s, [0x40, 0x00, 0x30, 0, 0, 0, 0, 0]),
            SdoAbort::OBJECT_DOES_NOT_EXIST
        );
        assert_eq!(
            abort_of(o, s, [0x40, 0x00, 0x10, 1, 0, 0, 0, 0]),
            SdoAbort::SUB_INDEX_DOES_NOT_EXIST
        );
        assert_eq!(
            abort_of(o, s, [0x23, 0x00, 0x10, 0, 1, 2, 3, 4]),
            SdoAbort::READ_ONLY
        );
        assert_eq!(
            abort_of(o, s, [0x2F, 0x40, 0x60, 0, 1, 0, 0, 0]),
            SdoAbort::LENGTH_MISMATCH
        );
        assert_eq!(
            abort_of(o, s, [0x23, 0x40, 0x60, 0, 1, 0, 0, 0]),
            SdoAbort::LENGTH_MISMATCH
        );
        // A segmented download announcing more than the buffer bound.
        assert_eq!(
            abort_of(o, s, [0x21, 0x01, 0x20, 0, 0, 0, 1, 0]),
            SdoAbort::OUT_OF_MEMORY
        );
        assert_eq!(
            abort_of(o, s, [0x2F, 0x60, 0x60, 0, 1, 0, 0, 0]),
            SdoAbort::VALUE_OUT_OF_RANGE
        );
        assert_eq!(
            abort_of(o, s, [0xE0, 0x00, 0x10, 0, 0, 0, 0, 0]),
            SdoAbort::BAD_COMMAND
        );
        assert_eq!(
            abort_of(o, s, [0xC0, 0x00, 0x10, 0, 0, 0, 0, 0]),
            SdoAbort::BAD_COMMAND
        );
        // A segment without a transfer.
        assert_eq!(
            abort_of(o, s, [0x60, 0, 0, 0, 0, 0, 0, 0]),
            SdoAbort::BAD_COMMAND
        );
        // Mapping a non-mappable object (0x1000) or the statusword into an RPDO.
        assert_eq!(
            abort_of(o, s, [0x23, 0x00, 0x16, 1, 0x20, 0, 0x00, 0x10]),
            SdoAbort::CANNOT_MAP
        );
        assert_eq!(
            abort_of(o, s, [0x23, 0x00, 0x16, 1, 0x10, 0, 0x41, 0x60]),
            SdoAbort::CANNOT_MAP
        );
        // A toggle error in a segmented upload.
        let (r, _) = s.on_frame(
            o,
            &Frame::classic(0x601, &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0]).unwrap(),
        );
        assert_eq!(r.unwrap().data()[0], 0x41);
        assert_eq!(
            abort_of(o, s, [0x70, 0, 0, 0, 0, 0, 0, 0]),
            SdoAbort::TOGGLE_NOT_ALTERNATED
        );
        // A short frame.
        let (r, _) = s.on_frame(o, &Frame::classic(0x601, &[0x40]).unwrap());
        assert_eq!(r.unwrap().data()[0], 0x80);
        // The client reports a server's abort with the code.
        let (res, _, _) = exchange(o, s, ClientTransfer::download(1, 0x1000, 0, &[0; 4]));
        assert_eq!(res.unwrap_err().abort_code(), Some(SdoAbort::READ_ONLY));
    }

    #[test]
    fn blocking_client_over_loopback_and_timeout() {
        use crate::bus::loopback::Loopback;
        let mut lb = Loopback::new(2, 64);
        let mut client_bus = lb.endpoint().unwrap();
        let mut server_bus = lb.endpoint().unwrap();
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let stop2 = stop.clone();
        let server = std::thread::spawn(move || {
            let mut od = od();
            let mut srv = SdoServer::new(1, &od);
            while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
                if let Ok(Some(BusEvent::Frame(f))) = server_bus.wait(Duration::from_millis(5))
                    && let (Some(r), _) = srv.on_frame(&mut od, &f)
                {
                    server_bus.send(&r).unwrap();
                }
            }
        });
        let mut c = SdoClient::new(&mut client_bus, Duration::from_secs(2));
        assert_eq!(c.upload_u32(1, 0x1000, 0).unwrap(), 0x20192);
        assert_eq!(
            c.upload_string(1, 0x1008, 0).unwrap(),
            "vpg virtual servo-hydraulic actuator"
        );
        c.download_u16(1, 0x6040, 0, 0x0F).unwrap();
        assert_eq!(c.upload_u16(1, 0x6040, 0).unwrap(), 0x0F);
        assert!(matches!(
            c.upload_u8(1, 0x1000, 0),
            Err(SdoError::WrongLength {
                expected: 1,
                got: 4,
                ..
            })
        ));
        drop(c);
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        server.join().unwrap();
        // Nobody answers node 1 any more: a timeout on the passed-in clock, abort sent.
        let mut clock_ms = 0u64;
        let mut c = SdoClient::with_clock(&mut client_bus, Duration::from_millis(50), move || {
            clock_ms += 20;
            Duration::from_millis(clock_ms)
        });
        let e = c.upload(1, 0x1000, 0).unwrap_err();
        assert!(
            matches!(
                e,
                SdoError::Timeout {
                    node: 1,
                    index: 0x1000,
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(e.abort_code(), Some(SdoAbort::TIMEOUT));
    }
}
