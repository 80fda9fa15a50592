//! Buses: where frames go. The rig runtime and the virtual actuators talk to a [`Bus`] and
//! do not care whether it is a kernel SocketCAN interface, the in-process [`loopback`], or
//! either of them behind the fault-injecting [`inject::Inject`] wrapper.
//!
//! Every call is non-blocking except [`Bus::wait`], which the actuator process uses to sleep
//! until the controller's next frame.

pub mod capture;
pub mod inject;
pub mod loopback;
pub mod socketcan;

use crate::frame::Frame;
use std::time::Duration;

/// Linux error-frame class bits (`linux/can/error.h`), also used for injected error frames.
pub mod err_class {
    pub const TX_TIMEOUT: u32 = 0x001;
    pub const LOST_ARBITRATION: u32 = 0x002;
    pub const CONTROLLER: u32 = 0x004;
    pub const PROTOCOL: u32 = 0x008;
    pub const TRANSCEIVER: u32 = 0x010;
    pub const NO_ACK: u32 = 0x020;
    pub const BUS_OFF: u32 = 0x040;
    pub const BUS_ERROR: u32 = 0x080;
    pub const RESTARTED: u32 = 0x100;
    pub const COUNTERS: u32 = 0x200;
    /// Controller status bits in data byte 1.
    pub const CTRL_RX_WARNING: u8 = 0x04;
    pub const CTRL_TX_WARNING: u8 = 0x08;
    pub const CTRL_RX_PASSIVE: u8 = 0x10;
    pub const CTRL_TX_PASSIVE: u8 = 0x20;
    pub const CTRL_ACTIVE: u8 = 0x40;
    pub const CTRL_RX_OVERFLOW: u8 = 0x01;
    pub const CTRL_TX_OVERFLOW: u8 = 0x02;
}

/// A decoded error frame: what the CAN controller reports about the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ErrorFrame {
    /// Error class bits of the frame's identifier.
    pub class: u32,
    /// The eight data bytes (controller status, protocol location, counters).
    pub data: [u8; 8],
}

impl ErrorFrame {
    pub fn bus_off(&self) -> bool {
        self.class & err_class::BUS_OFF != 0
    }
    pub fn error_passive(&self) -> bool {
        self.class & err_class::CONTROLLER != 0
            && self.data[1] & (err_class::CTRL_RX_PASSIVE | err_class::CTRL_TX_PASSIVE) != 0
    }
    pub fn error_warning(&self) -> bool {
        self.class & err_class::CONTROLLER != 0
            && self.data[1] & (err_class::CTRL_RX_WARNING | err_class::CTRL_TX_WARNING) != 0
    }
    pub fn controller_overflow(&self) -> bool {
        self.class & err_class::CONTROLLER != 0
            && self.data[1] & (err_class::CTRL_RX_OVERFLOW | err_class::CTRL_TX_OVERFLOW) != 0
    }
    pub fn restarted(&self) -> bool {
        self.class & err_class::RESTARTED != 0
    }
    /// Transmit and receive error counters, when the frame carries them.
    pub fn counters(&self) -> Option<(u8, u8)> {
        (self.class & err_class::COUNTERS != 0).then_some((self.data[6], self.data[7]))
    }
    /// A short human-readable description.
    pub fn describe(&self) -> &'static str {
        if self.bus_off() {
            "bus-off"
        } else if self.error_passive() {
            "error passive"
        } else if self.error_warning() {
            "error warning"
        } else if self.controller_overflow() {
            "controller buffer overflow"
        } else if self.class & err_class::NO_ACK != 0 {
            "no acknowledge"
        } else if self.class & err_class::PROTOCOL != 0 {
            "protocol violation"
        } else if self.restarted() {
            "controller restarted"
        } else {
            "bus error"
        }
    }
}

/// What a bus delivers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BusEvent {
    Frame(Frame),
    Error(ErrorFrame),
}

/// Bus failures (distinct from error frames, which are events on a working bus).
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("bus spec {spec:?}: expected `loopback` or `socketcan:IFACE`")]
    BadSpec { spec: String },
    #[error("cannot open CAN interface {iface}: {source}")]
    Open {
        iface: String,
        source: std::io::Error,
    },
    #[error("CAN interface {iface}: {op} failed: {source}")]
    Io {
        iface: String,
        op: &'static str,
        source: std::io::Error,
    },
    #[error("CAN interface {iface}: transmit queue full, frame {id:#05x} not sent")]
    TxFull { iface: String, id: u16 },
    #[error("CAN interface {iface}: frame {id:#05x} is CAN FD but the bus is classic")]
    FdOnClassic { iface: String, id: u16 },
}

/// A CAN bus endpoint.
pub trait Bus: Send {
    /// Queues one frame for transmission without blocking.
    fn send(&mut self, frame: &Frame) -> Result<(), BusError>;
    /// The next received frame or error frame, if one is waiting.
    fn recv(&mut self) -> Result<Option<BusEvent>, BusError>;
    /// Blocks up to `timeout` for the next event.
    fn wait(&mut self, timeout: Duration) -> Result<Option<BusEvent>, BusError>;
    /// A name for logs and errors.
    fn name(&self) -> &str;
}

impl<B: Bus + ?Sized> Bus for Box<B> {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        (**self).send(frame)
    }
    fn recv(&mut self) -> Result<Option<BusEvent>, BusError> {
        (**self).recv()
    }
    fn wait(&mut self, timeout: Duration) -> Result<Option<BusEvent>, BusError> {
        (**self).wait(timeout)
    }
    fn name(&self) -> &str {
        (**self).name()
    }
}

/// Where a bus spec on the command line points.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BusSpec {
    Loopback,
    SocketCan(String),
}

impl std::str::FromStr for BusSpec {
    type Err = BusError;
    fn from_str(s: &str) -> Result<Self, BusError> {
        if s == "loopback" {
            return Ok(BusSpec::Loopback);
        }
        match s.strip_prefix("socketcan:") {
            // One name per bus, each within IFNAMSIZ (16 bytes with its NUL).
            Some(ifaces) if ifaces.split(',').all(|i| !i.is_empty() && i.len() < 16) => {
                Ok(BusSpec::SocketCan(ifaces.to_string()))
            }
            _ => Err(BusError::BadSpec {
                spec: s.to_string(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::BusSpec;

    #[test]
    fn bus_specs_check_each_interface_name() {
        let ok = |s: &str| s.parse::<BusSpec>().ok();
        assert_eq!(ok("loopback"), Some(BusSpec::Loopback));
        assert_eq!(
            ok("socketcan:vcan0,vcan1,vcan2"),
            Some(BusSpec::SocketCan("vcan0,vcan1,vcan2".into()))
        );
        // 15 bytes is the longest name the kernel takes.
        let longest = "a".repeat(15);
        assert!(ok(&format!("socketcan:{longest},{longest}")).is_some());
        for bad in [
            "socketcan:",
            "socketcan:vcan0,",
            "socketcan:,vcan0",
            "socketcan:vcan0,,vcan1",
            "socketcan:vcan0,abcdefghijklmnop",
            "can0",
        ] {
            assert_eq!(ok(bad), None, "{bad}");
        }
    }
}
