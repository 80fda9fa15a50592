//! The clocks that pace the executive: what "now" is and how the loop waits for its next
//! deadline. The executive's schedule (deadlines, wake-up latency, overruns, resync, the
//! clock anchors in the log) is computed from a [`Clock`] only, the same code for every
//! clock, so what the realtime loop does when it falls behind is what a [`VirtualClock`]
//! with scripted latency makes it do in a deterministic test.
//!
//! - [`MonotonicClock`]: CLOCK_MONOTONIC and `clock_nanosleep(TIMER_ABSTIME)`; the loop
//!   thread asks for real-time scheduling when it runs on this one.
//! - [`SteppedClock`]: virtual time that jumps to each deadline without waiting; the work
//!   of a cycle takes no virtual time, so no cycle is ever late and the same inputs give the
//!   same log bytes on any machine.
//! - [`VirtualClock`]: the stepped clock with a script of wake-up delays per cycle (a
//!   preempted thread, a page fault, a stall), for testing overrun handling.
//!
//! What a cycle's stages cost on the CPU is not the clock's business: the executive times
//! them with the machine's monotonic clock on every clock (a stepped run still costs CPU).
//!
//! The loop calls a clock through `&mut dyn Clock`, as it calls its bus, controller and
//! supervisor: one compiled loop for every clock; the indirect call costs about a
//! nanosecond next to the 20–50 ns of a clock read.

use alloc::vec::Vec;

use crate::rtos;

/// Which of the standard clocks paces a run (what the log header and the reports name).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockKind {
    Realtime,
    Stepped,
}

impl ClockKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            ClockKind::Realtime => "realtime",
            ClockKind::Stepped => "stepped",
        }
    }
    /// The clock itself ([`MonotonicClock`] or [`SteppedClock`]).
    pub fn clock(&self) -> alloc::boxed::Box<dyn Clock> {
        match self {
            ClockKind::Realtime => alloc::boxed::Box::new(MonotonicClock),
            ClockKind::Stepped => alloc::boxed::Box::new(SteppedClock::default()),
        }
    }
}

/// The time base of the loop. Times are nanoseconds on the clock's own axis (for the
/// monotonic clock, CLOCK_MONOTONIC). Called on the RT thread: no allocation, no lock.
pub trait Clock: Send {
    /// The current time (ns).
    fn now_ns(&mut self) -> u64;
    /// Returns at `deadline_ns` or later (at once if it has passed).
    fn sleep_until_ns(&mut self, deadline_ns: u64);
    /// The UTC time (ns since the Unix epoch) of the clock time `t_ns`, if the clock's time
    /// corresponds to the wall clock. The log's clock anchors are written only then (a
    /// stepped run has none).
    fn unix_ns_at(&mut self, _t_ns: u64) -> Option<u64> {
        None
    }
    /// True when the clock's time is the machine's, so the loop's latency depends on the
    /// thread's scheduling: the executive then asks for SCHED_FIFO, locked memory, a pinned
    /// CPU and a prefaulted stack before the first cycle.
    fn is_machine_time(&self) -> bool {
        false
    }
}

/// CLOCK_MONOTONIC, sleeping with absolute deadlines (no drift from the time spent
/// computing).
#[derive(Clone, Copy, Debug, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&mut self) -> u64 {
        rtos::monotonic_ns()
    }
    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        rtos::sleep_until_ns(deadline_ns);
    }
    fn unix_ns_at(&mut self, t_ns: u64) -> Option<u64> {
        let now_ns = rtos::monotonic_ns();
        let unix_now_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        Some((unix_now_ns + t_ns).saturating_sub(now_ns))
    }
    fn is_machine_time(&self) -> bool {
        true
    }
}

/// Virtual time from 0 that advances only by sleeping: each `sleep_until_ns` jumps to its
/// deadline.
#[derive(Clone, Copy, Debug, Default)]
pub struct SteppedClock {
    now_ns: u64,
}

impl Clock for SteppedClock {
    fn now_ns(&mut self) -> u64 {
        self.now_ns
    }
    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        self.now_ns = self.now_ns.max(deadline_ns);
    }
}

/// Virtual time as [`SteppedClock`], with latency injected: the `k`-th wait (cycle `k` of
/// the executive, which waits once per cycle) returns `delay_ns(k)` after its deadline, or
/// after the current time if that is later, as a thread that wakes late does (a deadline
/// already passed returns at once, then the thread runs late by the delay). The work of a
/// cycle takes no virtual time, so a delay longer than a period makes that cycle overrun.
#[derive(Clone, Debug, Default)]
pub struct VirtualClock {
    now_ns: u64,
    waits: u64,
    /// Delay of each wait by its index; later waits have none.
    delays_ns: Vec<u64>,
    /// UTC of virtual time 0, when the clock is to have anchors in the log.
    unix_epoch_ns: Option<u64>,
}

impl VirtualClock {
    /// No delays yet: behaves as [`SteppedClock`].
    pub fn new() -> Self {
        Self::default()
    }
    /// Cycle `cycle` wakes `delay_ns` late (replaces an earlier delay of that cycle).
    pub fn late(mut self, cycle: u64, delay_ns: u64) -> Self {
        let k = cycle as usize;
        if self.delays_ns.len() <= k {
            self.delays_ns.resize(k + 1, 0);
        }
        self.delays_ns[k] = delay_ns;
        self
    }
    /// Virtual time 0 is `unix_ns` in UTC: the run logs clock anchors as a realtime run.
    pub fn with_wall_time(mut self, unix_ns: u64) -> Self {
        self.unix_epoch_ns = Some(unix_ns);
        self
    }
    /// Waits so far (cycles started).
    pub fn waits(&self) -> u64 {
        self.waits
    }
}

impl Clock for VirtualClock {
    fn now_ns(&mut self) -> u64 {
        self.now_ns
    }
    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        let delay = self
            .delays_ns
            .get(self.waits as usize)
            .copied()
            .unwrap_or(0);
        self.now_ns = self.now_ns.max(deadline_ns) + delay;
        self.waits += 1;
    }
    fn unix_ns_at(&mut self, t_ns: u64) -> Option<u64> {
        self.unix_epoch_ns.map(|e| e + t_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stepped_clock_jumps_to_each_deadline_and_never_goes_back() {
        let mut c = SteppedClock::default();
        assert_eq!(c.now_ns(), 0);
        c.sleep_until_ns(1_000_000);
        assert_eq!(c.now_ns(), 1_000_000);
        c.sleep_until_ns(500);
        assert_eq!(c.now_ns(), 1_000_000);
        assert_eq!(c.unix_ns_at(5), None);
        assert!(!c.is_machine_time());
    }

    #[test]
    fn virtual_clock_wakes_late_by_its_script_counted_from_a_passed_deadline() {
        let mut c = VirtualClock::new().late(1, 1500).late(2, 100);
        c.sleep_until_ns(1000);
        assert_eq!(c.now_ns(), 1000);
        // Wait 1: 1500 ns late after its deadline 2000.
        c.sleep_until_ns(2000);
        assert_eq!(c.now_ns(), 3500);
        // Wait 2: its deadline 3000 has passed: 100 ns after now.
        c.sleep_until_ns(3000);
        assert_eq!(c.now_ns(), 3600);
        c.sleep_until_ns(4000);
        assert_eq!((c.now_ns(), c.waits()), (4000, 4));
        assert_eq!(c.unix_ns_at(7), None);
        let mut w = VirtualClock::new().with_wall_time(1_000_000);
        assert_eq!(w.unix_ns_at(7), Some(1_000_007));
    }

    #[test]
    fn monotonic_clock_sleeps_until_its_deadline() {
        let mut c = MonotonicClock;
        let t = c.now_ns();
        c.sleep_until_ns(t + 200_000);
        assert!(c.now_ns() >= t + 200_000);
        // The anchor maps monotonic time onto UTC: two readings agree within a second.
        let a = c.unix_ns_at(t).unwrap();
        let b = c.unix_ns_at(t + 1_000_000_000).unwrap();
        assert!((b - a).abs_diff(1_000_000_000) < 50_000_000, "{a} {b}");
        assert!(c.is_machine_time());
    }
}
