//! What must hold for every reader of outside data, whatever the bytes: one check function
//! per fuzz target.
//!
//! The cargo-fuzz targets in `fuzz/` (nightly, libFuzzer) and the stable regression test
//! `tests/tests/fuzz_regressions.rs` call the SAME functions here, so an input that once
//! crashed a reader stays a test in the ordinary `cargo test`. A check panics when a property
//! fails (that is how libFuzzer sees a crash); a typed error from the reader is a pass.
//!
//! Properties checked:
//! - no panic (integer overflow included: fuzz builds have debug assertions, and so do tests);
//! - an error's message names the problem (non-empty Display that is not just a variant name);
//! - no allocation proportional to a length the input *claims*: with [`CountingAlloc`] as the
//!   global allocator, the largest single allocation during the parse stays within a small
//!   multiple of the input's size ([`alloc_bound`]);
//! - where we also write the format, a successful parse written again and read back is the
//!   same value.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The fuzz targets: name (the folder under `fuzz/corpus/` and `fuzz/regressions/`) and check.
/// A check: panics when a property fails for the input.
pub type Check = fn(&[u8]);

pub const TARGETS: &[(&str, Check)] = &[
    ("crg", crg),
    ("rpc3", rpc3),
    ("can_frames", can_frames),
    ("op4", op4),
    ("mtx", mtx),
    ("model", model),
    ("runlog", runlog),
    ("vehicle_toml", vehicle_toml),
    ("rig_toml", rig_toml),
    ("candump", candump),
    ("pdo_mapping", pdo_mapping),
    ("eds", eds),
    ("sdo_server", sdo_server),
    ("nastran", nastran),
    ("abaqus", abaqus),
    ("gmsh", gmsh),
];

// ---------------------------------------------------------------------------------------
// Allocation probe

/// A global allocator that remembers, per thread, the largest single allocation since the
/// last [`reset_largest_alloc`]. Install it in a fuzz target or test binary with
/// `#[global_allocator] static A: CountingAlloc = CountingAlloc;`.
#[derive(Debug)]
pub struct CountingAlloc;

static INSTALLED: AtomicBool = AtomicBool::new(false);
/// Largest allocation among all threads (fuzz targets are single-threaded; the regression
/// test runs its checks on one thread so the figure is its own).
static LARGEST: AtomicUsize = AtomicUsize::new(0);

#[allow(unsafe_code)]
mod counting {
    //! The only unsafe code of this crate: forwarding the global allocator to `System`.
    use super::*;

    // SAFETY: every call forwards to `System` with the caller's arguments unchanged; the
    // bookkeeping touches only atomics (no allocation, no reentrancy).
    unsafe impl GlobalAlloc for CountingAlloc {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            note(layout.size());
            // SAFETY: same contract as ours.
            unsafe { System.alloc(layout) }
        }
        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            note(layout.size());
            // SAFETY: same contract as ours.
            unsafe { System.alloc_zeroed(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: same contract as ours.
            unsafe { System.dealloc(ptr, layout) }
        }
        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            note(new_size);
            // SAFETY: same contract as ours.
            unsafe { System.realloc(ptr, layout, new_size) }
        }
    }
}

fn note(size: usize) {
    INSTALLED.store(true, Ordering::Relaxed);
    LARGEST.fetch_max(size, Ordering::Relaxed);
}

/// True once [`CountingAlloc`] has served an allocation (it is the global allocator).
pub fn counting_alloc_installed() -> bool {
    INSTALLED.load(Ordering::Relaxed)
}

pub fn reset_largest_alloc() {
    LARGEST.store(0, Ordering::Relaxed);
}

pub fn largest_alloc() -> usize {
    LARGEST.load(Ordering::Relaxed)
}

/// Largest single allocation a reader may make for an input of `len` bytes: a value per
/// byte widened to f64 with `Vec` doubling (16×), text widened to `char`s, and a fixed 1 MiB
/// for buffers that do not depend on the input (postcard's cautious preallocation is at most
/// 1 MiB, too).
pub fn alloc_bound(len: usize) -> usize {
    64 * len + (1 << 20)
}

/// Runs `f` and panics when it allocated more at once than [`alloc_bound`] of `len`.
/// Serialized: the probe is process-wide, and test harnesses run tests on several threads.
pub fn within_alloc_bound<T>(what: &str, len: usize, f: impl FnOnce() -> T) -> T {
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    reset_largest_alloc();
    let out = f();
    let largest = largest_alloc();
    assert!(
        largest <= alloc_bound(len),
        "{what}: one allocation of {largest} bytes for an input of {len} bytes \
         (bound {}): a length field was trusted before it was checked against the input",
        alloc_bound(len)
    );
    out
}

/// An error message must say what went wrong: more than a bare word.
fn names_problem(what: &str, e: &dyn std::fmt::Display) {
    let msg = e.to_string();
    assert!(
        msg.len() >= 12 && msg.contains(' '),
        "{what}: error message {msg:?} does not describe the problem"
    );
}

fn same_f64(a: f64, b: f64, abs: f64, rel: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= abs + rel * a.abs().max(b.abs())
}

// ---------------------------------------------------------------------------------------
// Roads and drive files (profiles)

/// OpenCRG, every encoding: read; when the surface can be written, write it as KDBI (exact
/// for the f32 heights) and read it back: the same grid and heights.
pub fn crg(data: &[u8]) {
    use profiles::crg;
    let r = within_alloc_bound("crg", data.len(), || crg::read(data));
    let s = match r {
        Ok(s) => s,
        Err(e) => return names_problem("crg", &e),
    };
    assert_eq!(s.z_m.len(), s.nu * s.nv(), "crg: grid size");
    assert!(
        s.v_m.windows(2).all(|w| w[0] < w[1]),
        "crg: long sections not strictly ascending: {:?}",
        s.v_m
    );
    let Ok(bytes) = crg::write(&s, crg::Encoding::Kdbi, "fuzz round trip") else {
        return;
    };
    // The heights written include the reference line's elevation and banking, which may
    // put a sane file's heights beyond the sanity limit: the round trip checks the encoding.
    let t = crg::read_with(&bytes, crg::ReadOptions { sanity: false })
        .unwrap_or_else(|e| panic!("crg: own KDBI file refused: {e}"));
    assert_eq!(t.nu, s.nu, "crg: stations along u after a round trip");
    assert_eq!(t.nv(), s.nv(), "crg: long sections after a round trip");
    let span = s
        .v_m
        .iter()
        .chain([&s.u0_m, &s.u_end_m()])
        .fold(0.0f64, |a, v| a.max(v.abs()));
    // Positions: snapped to whole millimetres only within 1e-7 m; printed with 16 digits.
    let tol = 2e-7 + 1e-14 * span;
    assert!(
        same_f64(s.u0_m, t.u0_m, tol, 0.0) && same_f64(s.du_m, t.du_m, 1e-7, 1e-14),
        "crg: u grid {} + k·{} came back as {} + k·{}",
        s.u0_m,
        s.du_m,
        t.u0_m,
        t.du_m
    );
    for (a, b) in s.v_m.iter().zip(&t.v_m) {
        // Regular spacing is detected to 1 µm.
        assert!(
            same_f64(*a, *b, 2e-6 + tol, 0.0),
            "crg: long section at v = {a} came back at {b}"
        );
    }
    for (i, (a, b)) in s.z_m.iter().zip(&t.z_m).enumerate() {
        assert!(
            a == b || (a.is_nan() && b.is_nan()),
            "crg: height {i} = {a} came back as {b}"
        );
    }
}

/// RPC III: read; a successful read written as FLOATING_POINT reads back as the same
/// channels with every sample rounded to f32.
pub fn rpc3(data: &[u8]) {
    use profiles::rpc3;
    let r = within_alloc_bound("rpc3", data.len(), || rpc3::read(data));
    let th = match r {
        Ok(th) => th,
        Err(e) => return names_problem("rpc3", &e),
    };
    let n = th.data.len();
    assert!(
        th.names.len() == n && th.units.len() == n,
        "rpc3: names/units do not match the channels"
    );
    let Ok(bytes) = rpc3::write(&th, rpc3::DataType::FloatingPoint) else {
        return;
    };
    let back = rpc3::read(&bytes).unwrap_or_else(|e| panic!("rpc3: own file refused: {e}"));
    assert_eq!(back.dt_s, th.dt_s, "rpc3: DELTA_T after a round trip");
    assert_eq!(
        back.names, th.names,
        "rpc3: channel names after a round trip"
    );
    assert_eq!(back.units, th.units, "rpc3: units after a round trip");
    assert_eq!(
        back.time_type, th.time_type,
        "rpc3: TIME_TYPE after a round trip"
    );
    assert_eq!(back.data.len(), n, "rpc3: channels after a round trip");
    for (c, (a, b)) in th.data.iter().zip(&back.data).enumerate() {
        assert_eq!(
            a.len(),
            b.len(),
            "rpc3: channel {c} samples after a round trip"
        );
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                *y == (*x as f32) as f64,
                "rpc3: channel {c} sample {i} = {x} came back as {y}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Matrices (offline::matrix_io)

/// Nastran OP4, ASCII and binary (sniffed from the content): parse; every real matrix is a
/// valid CSC matrix; written as ASCII OP4 (exact, 17 digits) and read back, the same values.
pub fn op4(data: &[u8]) {
    use offline::matrix_io::op4;
    let r = within_alloc_bound("op4", data.len(), || op4::parse(data, "fuzz.op4"));
    let mats = match r {
        Ok(m) => m,
        Err(e) => return names_problem("op4", &e),
    };
    for m in &mats {
        let Some(c) = &m.data else { continue };
        csc_valid("op4", c);
        assert_eq!(
            (c.nrows, c.ncols),
            (m.nrows, m.ncols),
            "op4: {} dimensions",
            m.name
        );
        for layout in [op4::Op4Layout::Dense, op4::Op4Layout::Bigmat] {
            let mut out = Vec::new();
            let name = if m.name.is_empty() || m.name.len() > 8 || m.name.contains(' ') {
                "M"
            } else {
                &m.name
            };
            if op4::write_ascii(&mut out, &[(name, c)], layout).is_err() {
                continue;
            }
            let back = op4::parse(&out, "roundtrip.op4")
                .unwrap_or_else(|e| panic!("op4: own {layout:?} file refused: {e}"));
            let b = back[0].data.as_ref().expect("real matrix written");
            assert_eq!(b, c, "op4: matrix {name} after a {layout:?} round trip");
        }
    }
}

/// Matrix Market: parse; a valid CSC matrix that writes (general) and reads back the same.
pub fn mtx(data: &[u8]) {
    use offline::matrix_io::mtx;
    let r = within_alloc_bound("mtx", data.len(), || mtx::parse(data, "fuzz.mtx"));
    let m = match r {
        Ok(m) => m,
        Err(e) => return names_problem("mtx", &e),
    };
    csc_valid("mtx", &m);
    let mut out = Vec::new();
    mtx::write(&mut out, &m, false).expect("writing to memory");
    let back =
        mtx::parse(&out, "roundtrip.mtx").unwrap_or_else(|e| panic!("mtx: own file refused: {e}"));
    assert_eq!(back, m, "mtx: matrix after a round trip");
}

fn csc_valid(what: &str, m: &offline::matrix_io::CscMatrix) {
    assert_eq!(m.col_ptr.len(), m.ncols + 1, "{what}: col_ptr length");
    assert_eq!(m.col_ptr[0], 0, "{what}: col_ptr[0]");
    assert!(
        m.col_ptr.windows(2).all(|w| w[0] <= w[1]),
        "{what}: col_ptr not ascending"
    );
    assert_eq!(m.col_ptr[m.ncols], m.values.len(), "{what}: col_ptr end");
    assert_eq!(m.row_idx.len(), m.values.len(), "{what}: row_idx length");
    for j in 0..m.ncols {
        let rows = &m.row_idx[m.col_ptr[j]..m.col_ptr[j + 1]];
        assert!(
            rows.windows(2).all(|w| w[0] < w[1]) && rows.iter().all(|&r| r < m.nrows),
            "{what}: column {j} rows {rows:?} not ascending within {}",
            m.nrows
        );
    }
    assert!(
        m.values.iter().all(|v| v.is_finite() && *v != 0.0),
        "{what}: stored values"
    );
}

// ---------------------------------------------------------------------------------------
// Model file and run log (rt-core)

/// The model file (`.vpgm`): decode as is; and, so that the fuzzer gets past the checksum,
/// decode again with the header's length and CRC-32 fixed up for the bytes after it. A model
/// that decodes encodes to a file that decodes to the same model.
pub fn model(data: &[u8]) {
    use rt_core::model::Model;
    let check = |bytes: &[u8]| {
        let r = within_alloc_bound("model", bytes.len(), || Model::decode(bytes));
        match r {
            Err(e) => names_problem("model", &e),
            Ok(m) => {
                let again = m
                    .encode()
                    .unwrap_or_else(|e| panic!("model: decoded model refused: {e}"));
                let back = Model::decode(&again)
                    .unwrap_or_else(|e| panic!("model: own file refused: {e}"));
                assert_eq!(back, m, "model: after a round trip");
            }
        }
    };
    check(data);
    const HEADER_LEN: usize = 24;
    if data.len() >= HEADER_LEN {
        let mut fixed = data.to_vec();
        fixed[..8].copy_from_slice(&rt_core::model::MAGIC);
        let payload_len = (data.len() - HEADER_LEN) as u64;
        fixed[12..20].copy_from_slice(&payload_len.to_le_bytes());
        let crc = rt_core::crc32::crc32(&data[HEADER_LEN..]);
        fixed[20..24].copy_from_slice(&crc.to_le_bytes());
        check(&fixed);
    }
}

/// The run log (`.vpglog`): parse as is, and with every frame's CRC-32 fixed up (so that the
/// fuzzer reaches the record decoder); the views `vpg log info/export` and `vpg stress` use
/// (summary, rows, modal rows) never panic nor allocate per claimed count; a parsed log
/// re-encoded parses to the same header and records.
pub fn runlog(data: &[u8]) {
    use rt_core::log;
    let check = |bytes: &[u8]| {
        let r = within_alloc_bound("runlog", bytes.len(), || {
            log::parse(bytes).map(|p| {
                let s = p.summary();
                let rows = p.rows();
                let modal = p.modal_rows();
                (p, s, rows.len(), modal.len())
            })
        });
        let (p, s, n_rows, n_modal) = match r {
            Err(e) => return names_problem("runlog", &e),
            Ok(x) => x,
        };
        assert!(
            p.header.dt_s.is_finite() && p.header.dt_s > 0.0 && p.header.speed_mps.is_finite(),
            "runlog: header with dt_s {} speed_mps {} accepted",
            p.header.dt_s,
            p.header.speed_mps
        );
        let modal = p.modal_rows();
        assert_eq!(
            modal.len(),
            n_modal,
            "runlog: modal rows differ between calls"
        );
        assert!(
            modal
                .iter()
                .all(|(_, q)| q.len() == p.header.modes as usize),
            "runlog: a modal row without {} values",
            p.header.modes
        );
        if let Some((off, why)) = &p.torn_at {
            assert!(
                *off >= 12 && *off <= bytes.len(),
                "runlog: torn at {off} of {}",
                bytes.len()
            );
            assert!(
                why.len() >= 12,
                "runlog: torn-tail reason {why:?} says nothing"
            );
        }
        assert!(
            s.records as usize >= n_rows,
            "runlog: {} rows of {} records",
            n_rows,
            s.records
        );
        let mut again = log::file_header().to_vec();
        log::encode_frame(&log::Record::Header(p.header.clone()), &mut again);
        for r in &p.records {
            log::encode_frame(r, &mut again);
        }
        let back = log::parse(&again).unwrap_or_else(|e| panic!("runlog: own log refused: {e}"));
        assert_eq!(back.torn_at, None, "runlog: own log torn");
        assert_eq!(back.header, p.header, "runlog: header after a round trip");
        // Records compare bit for bit: a log is a recording, and a NaN a channel carried
        // (a failed sensor, a diverged model) is data that must come back as it was, which
        // `PartialEq` on f64 cannot say (NaN != NaN). Re-encoding is bitwise.
        let mut twice = log::file_header().to_vec();
        log::encode_frame(&log::Record::Header(back.header.clone()), &mut twice);
        for r in &back.records {
            log::encode_frame(r, &mut twice);
        }
        assert!(
            twice == again && back.records.len() == p.records.len(),
            "runlog: records after a round trip: {:?} became {:?}",
            p.records,
            back.records
        );
    };
    check(data);
    // Walk the frames, re-computing each CRC; stop where a length does not fit.
    let mut fixed = data.to_vec();
    let mut off = 12;
    while off + 8 <= fixed.len() {
        let len = u32::from_le_bytes(fixed[off..off + 4].try_into().expect("4 bytes")) as usize;
        if len > fixed.len() - off - 8 {
            break;
        }
        let crc = rt_core::crc32::crc32(&fixed[off + 8..off + 8 + len]);
        fixed[off + 4..off + 8].copy_from_slice(&crc.to_le_bytes());
        off += 8 + len;
    }
    if fixed != data {
        check(&fixed);
    }
}

// ---------------------------------------------------------------------------------------
// Configuration files and CAN logs

/// Vehicle config TOML: parse and validate; an error names the file.
pub fn vehicle_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let r = within_alloc_bound("vehicle_toml", data.len(), || {
        offline::vehicle::config::VehicleConfig::from_toml(text, "fuzz.toml")
    });
    if let Err(e) = r {
        names_problem("vehicle_toml", &e);
        assert!(
            e.to_string().contains("fuzz.toml"),
            "vehicle_toml: {e} does not name the file"
        );
    }
}

/// Rig config TOML: parse and validate; an error names the file.
pub fn rig_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let r = within_alloc_bound("rig_toml", data.len(), || {
        rig_io::rig::RigConfig::from_toml(text, "fuzz.toml")
    });
    if let Err(e) = r {
        names_problem("rig_toml", &e);
        assert!(
            e.to_string().contains("fuzz.toml"),
            "rig_toml: {e} does not name the file"
        );
    }
}

/// candump logs (the vcan tests read `candump -L` captures): parse; an error names the
/// line; every parsed frame is one the frame type accepts.
pub fn candump(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let r = within_alloc_bound("candump", data.len(), || rig_io::candump::parse(text));
    match r {
        Err(e) => {
            names_problem("candump", &e);
            assert!(e.to_string().contains("line"), "candump: {e} names no line");
        }
        Ok(lines) => {
            let again: String = lines
                .iter()
                .map(|l| rig_io::candump::format_line(l.time_s, &l.iface, &l.frame) + "\n")
                .collect();
            let back = rig_io::candump::parse(&again)
                .unwrap_or_else(|e| panic!("candump: own lines refused: {e}"));
            assert_eq!(back.len(), lines.len(), "candump: lines after a round trip");
            for (a, b) in lines.iter().zip(&back) {
                assert!(
                    a.frame == b.frame && a.iface == b.iface,
                    "candump: {a:?} came back as {b:?}"
                );
            }
            for l in &lines {
                assert!(
                    l.frame.id() <= 0x7FF,
                    "candump: identifier {:#x}",
                    l.frame.id()
                );
                assert!(
                    rig_io::frame::is_valid_fd_len(l.frame.len()),
                    "candump: length {}",
                    l.frame.len()
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Received CAN frames (rig-io)

/// One received frame of the fuzz input, in the kernel's `struct canfd_frame` layout (72
/// bytes: `can_id` u32 LE with the EFF/RTR/ERR flags, `len`, `flags` (BRS 0x01, FDF 0x04),
/// two reserved bytes, 64 data bytes), the bytes a SocketCAN socket hands us. The reserved
/// bytes steer the harness: `res0` bit 0 sends the frame to the virtual actuators instead of
/// the controller, bit 1 re-computes the E2E CRC of a PDO (so that the fuzzer reaches the
/// state machines behind the CRC), `res1 & 3` is the number of rig cycles run afterwards.
pub const CAN_RECORD_LEN: usize = 72;

const CAN_EFF_FLAG: u32 = 0x8000_0000;
const CAN_RTR_FLAG: u32 = 0x4000_0000;
const CAN_ERR_FLAG: u32 = 0x2000_0000;
const CANFD_BRS: u8 = 0x01;
const CANFD_FDF: u8 = 0x04;

/// A fuzz record as the bus layer would deliver it (`None`: the socket layer drops it, as
/// `rig_io::bus::socketcan` does for extended, remote and malformed frames).
fn bus_event(rec: &[u8]) -> Option<rig_io::bus::BusEvent> {
    use rig_io::bus::{BusEvent, ErrorFrame};
    let id = u32::from_le_bytes([rec[0], rec[1], rec[2], rec[3]]);
    let len = rec[4] as usize;
    let flags = rec[5];
    let data = &rec[8..];
    if id & CAN_ERR_FLAG != 0 {
        let mut d = [0u8; 8];
        d.copy_from_slice(&data[..8]);
        return Some(BusEvent::Error(ErrorFrame {
            class: id & 0x1FFF_FFFF,
            data: d,
        }));
    }
    if id & (CAN_EFF_FLAG | CAN_RTR_FLAG) != 0 {
        return None;
    }
    let id = (id & 0x7FF) as u16;
    let payload = &data[..len.min(64)];
    let f = if flags & CANFD_FDF != 0 {
        rig_io::Frame::fd(id, payload, flags & CANFD_BRS != 0)
    } else {
        rig_io::Frame::classic(id, payload)
    };
    f.ok().map(BusEvent::Frame)
}

/// The codec of the configured PDO with this COB-ID, if any (RPDO or TPDO).
fn configured_codec(cfg: &rig_io::rig::RigConfig, id: u16) -> Option<rig_io::pdo::PdoCodec> {
    cfg.actuators.iter().find_map(|a| {
        let fd = cfg.buses[cfg.bus_index(&a.bus)?].fd;
        [a.rpdo_codec(fd).ok()?, a.tpdo_codec(fd).ok()?]
            .into_iter()
            .find(|c| c.cob_id == id)
    })
}

/// A mapping-driven decode: a typed error that names the frame, or values that encode to a
/// frame decoding to the same values. Decoding is stateless and leaves the alive counter to
/// the E2E check, so a PDO can decode with counter 15, which no sender produces (0..=14) and
/// encoding cannot write: the property is then that the E2E check refuses it, so the
/// receiver counts a bad frame rather than acting on it.
fn pdo_decode_roundtrip(codec: &rig_io::pdo::PdoCodec, f: &rig_io::Frame) {
    use rig_io::pdo::Direction;
    let named = |e: rig_io::canopen::DecodeError| {
        let msg = e.to_string();
        assert!(
            msg.contains("CAN ID"),
            "pdo: decode error {msg:?} does not name the frame"
        );
    };
    let counter = match codec.dir {
        Direction::Rpdo => codec.decode_rpdo(f).map(|v| v.counter),
        Direction::Tpdo => codec.decode_tpdo(f).map(|v| v.counter),
    };
    let counter = match counter {
        Err(e) => return named(e),
        Ok(c) => c,
    };
    if let Some(c) = counter
        && c >= rig_io::e2e::COUNTER_MODULO
    {
        let r = rig_io::pdo::PdoRx::new(1).check(codec, f);
        assert!(
            matches!(r, Err(rig_io::canopen::DecodeError::CounterJump { .. })),
            "pdo: PDO with counter {c} passed the E2E check: {r:?}"
        );
        return;
    }
    let c = counter.unwrap_or(0);
    match codec.dir {
        Direction::Rpdo => {
            let v = codec.decode_rpdo(f).expect("decoded above");
            let g = codec
                .encode_rpdo(c, v.controlword, v.target_inc)
                .unwrap_or_else(|e| panic!("pdo: decoded {v:?} does not encode: {e}"));
            let back = codec
                .decode_rpdo(&g)
                .unwrap_or_else(|e| panic!("pdo: re-encoded {v:?} does not decode: {e}"));
            assert_eq!(back, v, "pdo: decode(encode(v)) != v for frame {f:?}");
        }
        Direction::Tpdo => {
            let v = codec.decode_tpdo(f).expect("decoded above");
            let (g, _) = codec
                .encode_tpdo(c, v.statusword, v.position_inc, v.force_n.unwrap_or(0.0))
                .unwrap_or_else(|e| panic!("pdo: decoded {v:?} does not encode: {e}"));
            let back = codec
                .decode_tpdo(&g)
                .unwrap_or_else(|e| panic!("pdo: re-encoded {v:?} does not decode: {e}"));
            assert_eq!(back, v, "pdo: decode(encode(v)) != v for frame {f:?}");
        }
    }
}

/// Decoding one frame: a configured PDO by its mapping ([`pdo_decode_roundtrip`]); any other
/// frame a typed error that names the frame, or a message that encodes to a frame decoding to
/// the same message.
fn can_decode_roundtrip(cfg: &rig_io::rig::RigConfig, f: &rig_io::Frame) {
    use rig_io::canopen::Message;
    if let Some(codec) = configured_codec(cfg, f.id()) {
        return pdo_decode_roundtrip(&codec, f);
    }
    match Message::decode(f) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("CAN ID"),
                "can: decode error {msg:?} does not name the frame"
            );
        }
        // Another node's PDO, or an SDO: payloads of their own protocols.
        Ok(Message::Pdo { .. } | Message::Sdo { .. }) => {}
        Ok(m) => {
            let g = m
                .encode(f.is_fd())
                .unwrap_or_else(|e| panic!("can: decoded {m:?} does not encode: {e}"));
            let back = Message::decode(&g)
                .unwrap_or_else(|e| panic!("can: re-encoded {m:?} does not decode: {e}"));
            assert_eq!(back, m, "can: decode(encode(m)) != m for frame {f:?}");
        }
    }
}

type Queue = std::sync::Arc<std::sync::Mutex<std::collections::VecDeque<rig_io::bus::BusEvent>>>;

/// One side of an in-memory wire between the controller and the virtual drives: every frame
/// either side sends must be a valid rig message (checked here, before it leaves).
struct Wire {
    rx: Queue,
    tx: Queue,
    name: &'static str,
    cfg: &'static rig_io::rig::RigConfig,
}

impl rig_io::bus::Bus for Wire {
    fn send(&mut self, frame: &rig_io::Frame) -> Result<(), rig_io::bus::BusError> {
        let ok = match configured_codec(self.cfg, frame.id()) {
            Some(c) if c.dir == rig_io::pdo::Direction::Rpdo => c.decode_rpdo(frame).map(|_| ()),
            Some(c) => c.decode_tpdo(frame).map(|_| ()),
            None => rig_io::canopen::Message::decode(frame).map(|_| ()),
        };
        if let Err(e) = ok {
            panic!(
                "can: {} sent a frame that does not decode ({e}): {frame:?}",
                self.name
            );
        }
        self.tx
            .lock()
            .expect("queue")
            .push_back(rig_io::bus::BusEvent::Frame(*frame));
        Ok(())
    }
    fn recv(&mut self) -> Result<Option<rig_io::bus::BusEvent>, rig_io::bus::BusError> {
        Ok(self.rx.lock().expect("queue").pop_front())
    }
    fn wait(
        &mut self,
        _timeout: std::time::Duration,
    ) -> Result<Option<rig_io::bus::BusEvent>, rig_io::bus::BusError> {
        self.recv()
    }
    fn name(&self) -> &str {
        self.name
    }
}

/// Received CAN frames: every frame the controller decodes (TPDO feedback, heartbeat, EMCY,
/// error frames) and every frame the virtual actuator decodes (NMT, SYNC, RPDO setpoints with
/// E2E, controlword), fed into a running controller and rig (default road rig, brought up to
/// Operation enabled first). Holds: no panic; every decodable frame round-trips; every frame
/// either side sends decodes; feedback stays finite; faults name a configured channel.
pub fn can_frames(data: &[u8]) {
    use rig_io::bus::BusEvent;
    use rig_io::rig::{RigConfig, RigMode};
    use rig_io::virtual_rig::VirtualRig;
    use rt_core::io::{Feedback, RigBus, Setpoints};
    static RIG: std::sync::OnceLock<RigConfig> = std::sync::OnceLock::new();
    let cfg = RIG.get_or_init(|| RigConfig::default_for(RigMode::Road));
    let to_master: Queue = Default::default();
    let to_rig: Queue = Default::default();
    let n_bus = cfg.buses.len();
    assert_eq!(n_bus, 1, "the default road rig has one bus");
    let mut master = rig_io::master::CanRig::new(
        cfg,
        vec![Box::new(Wire {
            rx: to_master.clone(),
            tx: to_rig.clone(),
            name: "controller",
            cfg,
        })],
    );
    let mut rig = VirtualRig::new(
        cfg,
        vec![Box::new(Wire {
            rx: to_rig.clone(),
            tx: to_master.clone(),
            name: "virtual drive",
            cfg,
        })],
    );
    rig.boot();
    let n = cfg.actuators.len();
    let sp = Setpoints::new(n);
    let mut fb = Feedback::new(n);
    let mut cycle = 0u64;
    let mut run = |master: &mut rig_io::master::CanRig, rig: &mut VirtualRig, cycles: u32| {
        for _ in 0..cycles {
            master.read(cycle, &mut fb);
            for (i, c) in fb.channels().iter().enumerate() {
                assert!(
                    c.position_m.is_finite() && c.velocity_mps.is_finite() && c.force_n.is_finite(),
                    "can: channel {i} feedback not finite: {c:?}"
                );
            }
            while let Some(f) = master.poll_fault() {
                assert!(
                    f.channel.is_none_or(|c| (c as usize) < n),
                    "can: fault {f:?} names no configured channel"
                );
            }
            master.write(cycle, &sp);
            let _ = rig.pump();
            cycle += 1;
        }
    };
    // Up to Operation enabled (NMT start, CiA 402 walk), as in a run.
    run(&mut master, &mut rig, 8);
    for rec in data.chunks_exact(CAN_RECORD_LEN) {
        let Some(mut ev) = bus_event(rec) else {
            continue;
        };
        if let BusEvent::Frame(f) = &mut ev {
            if rec[6] & 2 != 0
                && let Some(c) = configured_codec(cfg, f.id())
                && c.is_e2e()
                && f.len() == c.frame_len()
            {
                let id = f.id();
                let counter = (f.data()[1] & 0x0F) % rig_io::e2e::COUNTER_MODULO;
                rig_io::e2e::protect(id, counter, f.data_mut());
            }
            can_decode_roundtrip(cfg, f);
        }
        let q = if rec[6] & 1 != 0 { &to_rig } else { &to_master };
        q.lock().expect("queue").push_back(ev);
        run(&mut master, &mut rig, (rec[7] & 3) as u32);
    }
    run(&mut master, &mut rig, 1);
}

/// The mapping-driven PDO codec (`rig_io::pdo`): a mapping read from the input (as a master
/// reads it back from a drive's 0x1600/0x1A00), then frames decoded by it.
///
/// Layout: byte 0 flags (bit 0 TPDO, bit 1 CAN FD, bit 2 a force object follows the entries,
/// bit 3 it is signed), byte 1 the entry count (mod 10: up to one more than allowed), then the
/// entries as u32 LE (`index << 16 | sub << 8 | bits`), the force entry when flagged, then
/// frames: a length byte (mod 65) and that many payload bytes each.
///
/// Holds: no panic; a refused mapping has a message naming the PDO; an accepted one has
/// offsets that add up to its mapped bits, a frame length valid for its kind that holds them;
/// every frame decodes to a typed error naming the frame or to values that encode to a frame
/// decoding to the same values; a frame the codec encodes is never refused by it.
pub fn pdo_mapping(data: &[u8]) {
    use rig_io::pdo::{Direction, ForceObject, MappedObject, PdoCodec};
    if data.len() < 2 {
        return;
    }
    let flags = data[0];
    let dir = if flags & 1 != 0 {
        Direction::Tpdo
    } else {
        Direction::Rpdo
    };
    let fd = flags & 2 != 0;
    let n = (data[1] % 10) as usize;
    let mut at = 2;
    let mut word = || {
        let w = data
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        at += 4;
        w
    };
    let mut objects = Vec::new();
    for _ in 0..n {
        match word() {
            Some(w) => objects.push(MappedObject::from_entry(w)),
            None => return,
        }
    }
    let force = if flags & 4 != 0 {
        match word() {
            Some(w) => Some(ForceObject {
                object: MappedObject::from_entry(w),
                signed: flags & 8 != 0,
                n_per_unit: 0.5,
            }),
            None => return,
        }
    } else {
        None
    };
    let cob = if dir == Direction::Tpdo { 0x181 } else { 0x201 };
    let codec = match PdoCodec::new(cob, dir, fd, &objects, force.as_ref()) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("RPDO") || msg.starts_with("TPDO"),
                "pdo: mapping error {msg:?} does not name the PDO"
            );
            return;
        }
        Ok(c) => c,
    };
    let sum: u32 = codec.offsets().map(|(o, _)| o.bits as u32).sum();
    assert_eq!(sum, codec.mapped_bits(), "pdo: offsets do not add up");
    let len = codec.frame_len();
    assert!(
        8 * len as u32 >= codec.mapped_bits()
            && if fd {
                rig_io::frame::is_valid_fd_len(len)
            } else {
                len <= 8
            },
        "pdo: frame length {len} for {} mapped bits (fd {fd})",
        codec.mapped_bits()
    );
    // Whatever it encodes, it decodes (the sender's side of the wire).
    let enc = match dir {
        Direction::Rpdo => codec.encode_rpdo(3, 0x0F, -123_456).map(|f| (f, false)),
        Direction::Tpdo => codec.encode_tpdo(3, 0x27, 99, -1e12),
    };
    let (f, _) = enc.unwrap_or_else(|e| panic!("pdo: accepted mapping does not encode: {e}"));
    pdo_decode_roundtrip(&codec, &f);
    let mut rest = &data[at.min(data.len())..];
    while let Some((&l, tail)) = rest.split_first() {
        let l = (l % 65) as usize;
        let Some(payload) = tail.get(..l) else {
            return;
        };
        rest = &tail[l..];
        let frame = if fd {
            rig_io::Frame::fd(cob, payload, true)
        } else {
            rig_io::Frame::classic(cob, payload)
        };
        if let Ok(frame) = frame {
            pdo_decode_roundtrip(&codec, &frame);
        }
    }
}
/// EDS/DCF files (CiA 306): parse (with and without a node id for `$NODEID`); an error
/// names its line and section; what parses is written again (as EDS and as DCF) and read
/// back to the same dictionary, unless the writer refuses a value INI cannot hold, with an
/// error that says so.
pub fn eds(data: &[u8]) {
    for node in [None, Some(5u8)] {
        let r = within_alloc_bound("eds", data.len(), || rig_io::eds::parse_bytes(data, node));
        match r {
            Err(e) => {
                names_problem("eds", &e);
                assert!(e.to_string().starts_with("line "), "eds: {e} names no line");
            }
            Ok(eds) => {
                let text = match rig_io::eds::write_dcf(&eds, node.unwrap_or(1)) {
                    Ok(t) => t,
                    Err(e) => {
                        names_problem("eds write", &e);
                        continue;
                    }
                };
                let back = rig_io::eds::parse(&text, None)
                    .unwrap_or_else(|e| panic!("eds: own DCF refused: {e}\n{text}"));
                assert_eq!(
                    back.od, eds.od,
                    "eds: dictionary changed in a DCF round trip"
                );
                assert_eq!(back.device, eds.device, "eds: device info changed");
                let text = rig_io::eds::write_eds(&eds).expect("wrote the DCF");
                let back = rig_io::eds::parse(&text, None)
                    .unwrap_or_else(|e| panic!("eds: own EDS refused: {e}\n{text}"));
                for (a, b) in eds.od.entries().zip(back.od.entries()) {
                    assert_eq!(
                        (a.index, a.sub, a.default_bytes()),
                        (b.index, b.sub, b.default_bytes()),
                        "eds: default changed in an EDS round trip"
                    );
                }
            }
        }
    }
}

/// SDO requests into a running virtual drive (node 1): the input is cut into 8-byte
/// requests (a first byte >= 0xF0 instead makes a short frame of its low nibble's length,
/// 0xEF an NMT start, 0xEE a SYNC and a tick). Every request is answered by exactly one
/// 8-byte frame on 0x581 (a response or an abort with a CiA 301 code), except a client
/// abort; no panic; the drive's state stays a CiA 402 state and its process objects
/// finite.
pub fn sdo_server(data: &[u8]) {
    use rig_io::canopen::{Message, NmtCommand};
    use rig_io::rig::{RigConfig, RigMode};
    static RIG: std::sync::OnceLock<RigConfig> = std::sync::OnceLock::new();
    let cfg = RIG.get_or_init(|| RigConfig::default_for(RigMode::Road));
    // The drive on its own bus's frame format: the default rig's E2E + force TPDO (80 bits)
    // needs CAN FD.
    let a = &cfg.actuators[0];
    let fd = cfg.buses[cfg.bus_index(&a.bus).expect("validated rig")].fd;
    let mut d = rig_io::drive::VirtualDrive::for_actuator(a, cfg.dt_s(), fd);
    d.boot(&mut |_| {});
    let known: &[u32] = &[
        0x0503_0000,
        0x0504_0001,
        0x0504_0005,
        0x0601_0001,
        0x0601_0002,
        0x0602_0000,
        0x0604_0041,
        0x0604_0042,
        0x0607_0010,
        0x0609_0011,
        0x0609_0030,
        0x0800_0000,
    ];
    let mut rest = data;
    while !rest.is_empty() {
        let (frame, used) = match rest[0] {
            b @ 0xF0.. => {
                let n = ((b & 0x0F) as usize).min(8).min(rest.len() - 1);
                (
                    rig_io::Frame::classic(0x601, &rest[1..1 + n]).unwrap(),
                    1 + n,
                )
            }
            0xEF => {
                let m = Message::Nmt {
                    command: NmtCommand::Start,
                    node: 0,
                };
                (m.encode(false).unwrap(), 1)
            }
            0xEE => {
                d.tick(&mut |_| {});
                (Message::Sync { counter: 1 }.encode(false).unwrap(), 1)
            }
            _ => {
                let n = rest.len().min(8);
                let mut b = [0u8; 8];
                b[..n].copy_from_slice(&rest[..n]);
                (rig_io::Frame::classic(0x601, &b).unwrap(), n)
            }
        };
        rest = &rest[used..];
        let mut replies = Vec::new();
        d.on_frame(&frame, &mut |f| {
            if f.id() == 0x581 {
                replies.push(f)
            }
        });
        if frame.id() != 0x601 {
            continue;
        }
        let client_abort = frame.len() == 8 && frame.data()[0] >> 5 == 4;
        if client_abort {
            assert!(
                replies.is_empty(),
                "sdo: a client abort was answered: {replies:?}"
            );
            continue;
        }
        assert_eq!(replies.len(), 1, "sdo: request {frame:?} got {replies:?}");
        let r = replies[0];
        assert_eq!(r.len(), 8, "sdo: reply {r:?} is not 8 bytes");
        if r.data()[0] == 0x80 {
            let code = u32::from_le_bytes(r.data()[4..8].try_into().unwrap());
            assert!(
                known.contains(&code),
                "sdo: abort code {code:#010x} for {frame:?}"
            );
            assert_ne!(
                rig_io::sdo::SdoAbort(code).name(),
                "unknown abort code",
                "sdo: {code:#x}"
            );
        }
        assert!(
            d.position_m().is_finite() && d.force_n().is_finite(),
            "sdo: drive state not finite after {frame:?}"
        );
        let sw = d.drive_state().statusword();
        assert_eq!(
            rig_io::cia402::DriveState::from_statusword(sw),
            Some(d.drive_state())
        );
    }
}

/// Nastran bulk data and Abaqus input: parse (includes refused), then the checked
/// conversion to the FE mesh. Errors name the file and, where there is one, the line; a
/// mesh that converts and holds only solids of one material is written again in the same
/// format and reads back with the same nodes and element counts.
fn mesh_file(what: &str, data: &[u8], label: &str, nastran: bool) {
    use offline::mesh_io::{self, MeshIoError};
    let parse = |bytes: &[u8], label: &str| {
        if nastran {
            mesh_io::nastran::parse(bytes, label, &mesh_io::no_includes)
        } else {
            mesh_io::abaqus::parse(bytes, label, &mesh_io::no_includes)
        }
    };
    let named = |e: &MeshIoError| {
        names_problem(what, e);
        let msg = e.to_string();
        assert!(
            msg.contains(label),
            "{what}: error {msg:?} does not name the file"
        );
        if let MeshIoError::Card { line, .. } = e {
            assert!(*line >= 1, "{what}: line 0 in {msg:?}");
        }
    };
    let r = within_alloc_bound(what, data.len(), || {
        parse(data, label).and_then(|m| m.to_fe().map(|f| (m, f)))
    });
    let (_, fe) = match r {
        Ok(x) => x,
        Err(e) => return named(&e),
    };
    let m = &fe.mesh;
    let Some(mat) = m
        .solids
        .first()
        .map(|s| s.material)
        .or(m.hexes.first().map(|h| h.material))
    else {
        return;
    };
    let one_material =
        m.solids.iter().all(|s| s.material == mat) && m.hexes.iter().all(|h| h.material == mat);
    if !(one_material
        && m.shells.is_empty()
        && m.beams.is_empty()
        && m.spiders.is_empty()
        && m.point_masses.is_empty()
        && m.rbe3_masses.is_empty())
    {
        return;
    }
    let text = if nastran {
        mesh_io::nastran::write_solids(m, &mat, &[])
    } else {
        mesh_io::abaqus::write_solids(m, &mat, &[])
    };
    let back = parse(text.as_bytes(), "roundtrip")
        .and_then(|b| b.to_fe())
        .unwrap_or_else(|e| panic!("{what}: own file refused: {e}\n{text}"));
    assert_eq!(
        back.mesh.nodes_m, m.nodes_m,
        "{what}: nodes changed in a round trip"
    );
    assert_eq!(
        back.element_counts, fe.element_counts,
        "{what}: elements changed in a round trip"
    );
}

pub fn nastran(data: &[u8]) {
    mesh_file("nastran", data, "fuzz.bdf", true);
}

pub fn abaqus(data: &[u8]) {
    mesh_file("abaqus", data, "fuzz.inp", false);
}

/// Gmsh .msh 4.1: parse (2 mm shells for a surface mesh), then the checked conversion.
/// Errors name the file (and the line where there is one); a mesh that converts and holds
/// only solids or only shells is written again and reads back with the same nodes and
/// element counts.
pub fn gmsh(data: &[u8]) {
    use offline::mesh_io::{MeshIoError, gmsh};
    let what = "gmsh";
    let label = "fuzz.msh";
    let opts = gmsh::GmshOptions {
        shell_thickness_m: Some(0.002),
        ..Default::default()
    };
    let r = within_alloc_bound(what, data.len(), || {
        gmsh::parse(data, label, &opts).and_then(|m| m.to_fe())
    });
    let fe = match r {
        Ok(x) => x,
        Err(e) => {
            names_problem(what, &e);
            let msg = e.to_string();
            assert!(
                msg.contains(label),
                "{what}: error {msg:?} does not name the file"
            );
            if let MeshIoError::Card { line, .. } = e {
                assert!(line >= 1, "{what}: line 0 in {msg:?}");
            }
            return;
        }
    };
    let m = &fe.mesh;
    let solids = !m.solids.is_empty() || !m.hexes.is_empty();
    let shells = !m.shells.is_empty();
    // Mixed (or empty) meshes are not written back: the writer holds one dimension.
    if solids == shells {
        return;
    }
    let text = gmsh::write(m, &[]);
    let back = gmsh::parse(text.as_bytes(), "roundtrip", &opts)
        .and_then(|b| b.to_fe())
        .unwrap_or_else(|e| panic!("{what}: own file refused: {e}\n{text}"));
    assert_eq!(
        back.mesh.nodes_m, m.nodes_m,
        "{what}: nodes changed in a round trip"
    );
    assert_eq!(
        back.element_counts, fe.element_counts,
        "{what}: elements changed in a round trip"
    );
}
