//! The in-process bus: every frame one endpoint sends reaches every other endpoint, in order,
//! as on a CAN wire (a sender does not receive its own frame, like a SocketCAN socket with
//! default options). Lets every test, and `vpg rig run --bus loopback`, run without a kernel
//! CAN interface.
//!
//! The queues are lock-free and preallocated, so sending from the real-time loop neither
//! locks nor allocates. A full receive queue drops the frame and counts it (a CAN controller
//! overruns in the same way), and the receiver gets one controller-overflow error frame.

use super::{Bus, BusError, BusEvent, ErrorFrame, err_class};
use crate::frame::Frame;
use crossbeam::queue::ArrayQueue;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

struct Port {
    queue: ArrayQueue<BusEvent>,
    overflowed: AtomicBool,
    dropped: AtomicU64,
}

/// A loopback bus with a fixed number of endpoints.
pub struct Loopback {
    ports: Arc<Vec<Port>>,
    taken: usize,
}

impl Loopback {
    /// A bus for `endpoints` participants, each with a receive queue of `depth` events.
    pub fn new(endpoints: usize, depth: usize) -> Self {
        let ports = (0..endpoints)
            .map(|_| Port {
                queue: ArrayQueue::new(depth.max(1)),
                overflowed: AtomicBool::new(false),
                dropped: AtomicU64::new(0),
            })
            .collect();
        Self {
            ports: Arc::new(ports),
            taken: 0,
        }
    }

    /// The next endpoint, or `None` when all are handed out.
    pub fn endpoint(&mut self) -> Option<LoopbackEndpoint> {
        if self.taken >= self.ports.len() {
            return None;
        }
        let e = LoopbackEndpoint {
            ports: self.ports.clone(),
            me: self.taken,
            name: format!("loopback[{}]", self.taken),
        };
        self.taken += 1;
        Some(e)
    }
}

/// One participant of a [`Loopback`] bus.
pub struct LoopbackEndpoint {
    ports: Arc<Vec<Port>>,
    me: usize,
    name: String,
}

impl LoopbackEndpoint {
    /// Frames lost at this endpoint because its queue was full.
    pub fn dropped(&self) -> u64 {
        self.ports[self.me].dropped.load(Ordering::Relaxed)
    }

    /// Puts an event into every other endpoint's queue (used for injected error frames too).
    pub fn broadcast(&self, ev: BusEvent) {
        for (i, p) in self.ports.iter().enumerate() {
            if i != self.me && p.queue.push(ev).is_err() {
                p.dropped.fetch_add(1, Ordering::Relaxed);
                p.overflowed.store(true, Ordering::Relaxed);
            }
        }
    }
}

impl Bus for LoopbackEndpoint {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.broadcast(BusEvent::Frame(*frame));
        Ok(())
    }

    fn recv(&mut self) -> Result<Option<BusEvent>, BusError> {
        let p = &self.ports[self.me];
        if p.overflowed.swap(false, Ordering::Relaxed) {
            let mut data = [0u8; 8];
            data[1] = err_class::CTRL_RX_OVERFLOW;
            return Ok(Some(BusEvent::Error(ErrorFrame {
                class: err_class::CONTROLLER,
                data,
            })));
        }
        Ok(p.queue.pop())
    }

    fn wait(&mut self, timeout: Duration) -> Result<Option<BusEvent>, BusError> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(ev) = self.recv()? {
                return Ok(Some(ev));
            }
            if Instant::now() >= end {
                return Ok(None);
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    }

    fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_reach_others_in_order_not_self() {
        let mut lb = Loopback::new(3, 4);
        let mut a = lb.endpoint().unwrap();
        let mut b = lb.endpoint().unwrap();
        let mut c = lb.endpoint().unwrap();
        assert!(lb.endpoint().is_none());
        for i in 0..3u8 {
            a.send(&Frame::classic(0x100 + i as u16, &[i]).unwrap())
                .unwrap();
        }
        assert_eq!(a.recv().unwrap(), None);
        for rx in [&mut b, &mut c] {
            for i in 0..3u8 {
                let Some(BusEvent::Frame(f)) = rx.recv().unwrap() else {
                    panic!("frame {i} missing")
                };
                assert_eq!((f.id(), f.data()), (0x100 + i as u16, &[i][..]));
            }
            assert_eq!(rx.recv().unwrap(), None);
        }
    }

    #[test]
    fn overflow_is_counted_and_reported() {
        let mut lb = Loopback::new(2, 2);
        let mut a = lb.endpoint().unwrap();
        let mut b = lb.endpoint().unwrap();
        for i in 0..5u8 {
            a.send(&Frame::classic(0x100, &[i]).unwrap()).unwrap();
        }
        assert_eq!(b.dropped(), 3);
        let Some(BusEvent::Error(e)) = b.recv().unwrap() else {
            panic!("overflow error frame expected")
        };
        assert!(e.controller_overflow());
        assert!(matches!(b.recv().unwrap(), Some(BusEvent::Frame(_))));
        assert!(matches!(b.recv().unwrap(), Some(BusEvent::Frame(_))));
        assert_eq!(b.wait(Duration::from_millis(1)).unwrap(), None);
    }
}
