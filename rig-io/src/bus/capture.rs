//! A bus that records every frame it sends and receives in candump log format, for
//! `vpg rig actuators --capture` (outside any real-time loop: it locks and allocates).

use super::{Bus, BusError, BusEvent};
use crate::frame::Frame;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The captured lines of every bus of a rig, in the order they happened.
pub type CaptureLog = Arc<Mutex<Vec<String>>>;

/// Any bus, recording into a shared [`CaptureLog`] under the interface name `iface`.
pub struct Capturing {
    inner: Box<dyn Bus>,
    iface: String,
    t0: Instant,
    lines: CaptureLog,
}

impl Capturing {
    pub fn new(inner: Box<dyn Bus>, iface: &str, lines: CaptureLog) -> Self {
        Self {
            inner,
            iface: iface.to_string(),
            t0: Instant::now(),
            lines,
        }
    }
    fn record(&self, f: &Frame) {
        let t = self.t0.elapsed().as_secs_f64();
        if let Ok(mut l) = self.lines.lock() {
            l.push(crate::candump::format_line(t, &self.iface, f));
        }
    }
}

impl Bus for Capturing {
    fn send(&mut self, f: &Frame) -> Result<(), BusError> {
        self.record(f);
        self.inner.send(f)
    }
    fn recv(&mut self) -> Result<Option<BusEvent>, BusError> {
        let ev = self.inner.recv()?;
        if let Some(BusEvent::Frame(f)) = &ev {
            self.record(f);
        }
        Ok(ev)
    }
    fn wait(&mut self, t: Duration) -> Result<Option<BusEvent>, BusError> {
        let ev = self.inner.wait(t)?;
        if let Some(BusEvent::Frame(f)) = &ev {
            self.record(f);
        }
        Ok(ev)
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
}
