//! Kernel SocketCAN buses (`socketcan:IFACE`): a non-blocking raw socket, classic
//! (`CanSocket`) or FD (`CanFdSocket`), with kernel ID filters so the process only wakes for
//! its own frames, and error frames enabled and decoded (bus-off, error passive, controller
//! problems). The socketcan crate owns the system calls; this module has no `unsafe`.

use super::{Bus, BusError, BusEvent, ErrorFrame};
use crate::frame::Frame;
use socketcan::{
    CanAnyFrame, CanFdFrame, CanFdSocket, CanFilter, CanFrame, CanSocket, EmbeddedFrame,
    Frame as _, Socket, SocketOptions, StandardId,
};
use std::io::ErrorKind;
use std::time::Duration;

enum Sock {
    Classic(CanSocket),
    Fd(CanFdSocket),
}

/// One SocketCAN interface.
pub struct SocketCanBus {
    sock: Sock,
    iface: String,
}

impl SocketCanBus {
    /// Opens `iface`. `fd` selects an FD socket (reads and writes both kinds of frames).
    /// `filters` are `(id, mask)` pairs for standard IDs; empty accepts all.
    pub fn open(iface: &str, fd: bool, filters: &[(u16, u16)]) -> Result<Self, BusError> {
        let open_err = |source| BusError::Open {
            iface: iface.to_string(),
            source,
        };
        let io_err = |op, source| BusError::Io {
            iface: iface.to_string(),
            op,
            source,
        };
        let sock = if fd {
            Sock::Fd(CanFdSocket::open(iface).map_err(open_err)?)
        } else {
            Sock::Classic(CanSocket::open(iface).map_err(open_err)?)
        };
        let kfilters: Vec<CanFilter> = filters
            .iter()
            .map(|&(id, mask)| CanFilter::new(id as u32, mask as u32 | libc::CAN_EFF_FLAG))
            .collect();
        macro_rules! setup {
            ($s:expr) => {{
                $s.set_nonblocking(true)
                    .map_err(|e| io_err("set non-blocking", e))?;
                if !kfilters.is_empty() {
                    $s.set_filters(&kfilters)
                        .map_err(|e| io_err("set filters", e))?;
                }
                $s.set_error_filter_accept_all()
                    .map_err(|e| io_err("enable error frames", e))?;
            }};
        }
        match &sock {
            Sock::Classic(s) => setup!(s),
            Sock::Fd(s) => setup!(s),
        }
        Ok(Self {
            sock,
            iface: iface.to_string(),
        })
    }

    fn convert(&self, any: CanAnyFrame) -> Option<BusEvent> {
        match any {
            CanAnyFrame::Normal(f) => {
                if f.is_extended() {
                    return None;
                }
                Frame::classic(f.raw_id() as u16, f.data())
                    .ok()
                    .map(BusEvent::Frame)
            }
            CanAnyFrame::Fd(f) => {
                if f.is_extended() {
                    return None;
                }
                Frame::fd(f.raw_id() as u16, f.data(), f.is_brs())
                    .ok()
                    .map(BusEvent::Frame)
            }
            CanAnyFrame::Error(e) => {
                let mut data = [0u8; 8];
                let d = e.data();
                data[..d.len().min(8)].copy_from_slice(&d[..d.len().min(8)]);
                Some(BusEvent::Error(ErrorFrame {
                    class: e.error_bits(),
                    data,
                }))
            }
            CanAnyFrame::Remote(_) => None,
        }
    }

    fn read_any(&self, timeout: Option<Duration>) -> std::io::Result<CanAnyFrame> {
        match (&self.sock, timeout) {
            (Sock::Classic(s), None) => s.read_frame().map(CanAnyFrame::from),
            (Sock::Classic(s), Some(t)) => s.read_frame_timeout(t).map(CanAnyFrame::from),
            (Sock::Fd(s), None) => s.read_frame(),
            (Sock::Fd(s), Some(t)) => s.read_frame_timeout(t),
        }
    }

    fn read_event(&mut self, timeout: Option<Duration>) -> Result<Option<BusEvent>, BusError> {
        // Skip frames that are not ours (extended IDs, remote frames) without returning.
        for _ in 0..64 {
            match self.read_any(timeout) {
                Ok(any) => {
                    if let Some(ev) = self.convert(any) {
                        return Ok(Some(ev));
                    }
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    return Ok(None);
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => return Ok(None),
                Err(source) => {
                    return Err(BusError::Io {
                        iface: self.iface.clone(),
                        op: "read",
                        source,
                    });
                }
            }
        }
        Ok(None)
    }
}

impl Bus for SocketCanBus {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        let id = StandardId::new(frame.id()).expect("Frame ids are 11-bit");
        let result = match &self.sock {
            Sock::Classic(s) => {
                if frame.is_fd() {
                    return Err(BusError::FdOnClassic {
                        iface: self.iface.clone(),
                        id: frame.id(),
                    });
                }
                let f = CanFrame::new(id, frame.data()).expect("classic length checked");
                s.write_frame(&f)
            }
            Sock::Fd(s) => {
                if frame.is_fd() {
                    let mut f = CanFdFrame::new(id, frame.data()).expect("FD length checked");
                    f.set_brs(frame.is_brs());
                    s.write_frame(&f)
                } else {
                    let f = CanFrame::new(id, frame.data()).expect("classic length checked");
                    s.write_frame(&f)
                }
            }
        };
        match result {
            Ok(()) => Ok(()),
            Err(e)
                if matches!(e.kind(), ErrorKind::WouldBlock)
                    || e.raw_os_error() == Some(libc::ENOBUFS) =>
            {
                Err(BusError::TxFull {
                    iface: self.iface.clone(),
                    id: frame.id(),
                })
            }
            Err(source) => Err(BusError::Io {
                iface: self.iface.clone(),
                op: "write",
                source,
            }),
        }
    }

    fn recv(&mut self) -> Result<Option<BusEvent>, BusError> {
        self.read_event(None)
    }

    fn wait(&mut self, timeout: Duration) -> Result<Option<BusEvent>, BusError> {
        self.read_event(Some(timeout))
    }

    fn name(&self) -> &str {
        &self.iface
    }
}
