//! The kernel CAN stack as our buses will use it: two raw sockets on `$VPG_CAN_IFACE`
//! exchanging classic and FD frames both ways, kernel ID filters, and non-blocking reads.
//!
//! Needs a real SocketCAN interface (run through `scripts/with-vcan`); without
//! `VPG_CAN_IFACE` each test prints that it is skipped and why.

use std::io::ErrorKind;
use std::time::{Duration, Instant};

use socketcan::{
    CanAnyFrame, CanDataFrame, CanFdFrame, CanFdSocket, CanFilter, CanFrame, CanSocket,
    EmbeddedFrame, ExtendedId, Frame, Id, Socket, SocketOptions, StandardId,
};

/// The kernel's "extended frame" flag (CAN_EFF_FLAG): set in a filter's id and mask so that
/// it matches 29-bit IDs only.
const EFF: u32 = 0x8000_0000;

/// Frames that reached a socket between `open` and `set_filters` (other tests of this file
/// share the bus) are read away, so each test sees only its own traffic afterwards.
fn drain<S: Socket>(sock: &S) {
    sock.set_nonblocking(true).unwrap();
    while sock.read_frame().is_ok() {}
    sock.set_nonblocking(false).unwrap();
}

fn std_id(raw: u16) -> Id {
    Id::Standard(StandardId::new(raw).expect("11-bit id"))
}

/// Reads one frame with a generous deadline (the guest is emulated and jittery); the
/// deadline only bounds a failing test, it asserts nothing about timing.
fn read_classic(sock: &CanSocket) -> CanFrame {
    sock.read_frame_timeout(Duration::from_secs(10))
        .expect("a classic frame within 10 s")
}

fn read_any(sock: &CanFdSocket) -> CanAnyFrame {
    sock.read_frame_timeout(Duration::from_secs(10))
        .expect("a frame within 10 s")
}

#[test]
fn classic_frames_both_ways() {
    let Some(iface) = tests::can_iface("classic_frames_both_ways") else {
        return;
    };
    let a = CanSocket::open(&iface).expect("open socket a");
    let b = CanSocket::open(&iface).expect("open socket b");
    // The tests of this file run in parallel on one interface: each listens to its own IDs.
    let mine = [
        CanFilter::new(0x111, 0x7FF),
        CanFilter::new(0x1234_5678 | EFF, 0x1FFF_FFFF | EFF),
    ];
    a.set_filters(&mine).unwrap();
    b.set_filters(&mine).unwrap();
    drain(&a);
    drain(&b);

    let f = CanDataFrame::new(std_id(0x111), &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    a.write_frame(&f).unwrap();
    let got = read_classic(&b);
    assert_eq!(got.id(), std_id(0x111));
    assert_eq!(got.data(), &[1, 2, 3, 4, 5, 6, 7, 8]);

    let eid = Id::Extended(ExtendedId::new(0x1234_5678).unwrap());
    let g = CanDataFrame::new(eid, &[0xAA, 0x55]).unwrap();
    b.write_frame(&g).unwrap();
    let got = read_classic(&a);
    assert_eq!(got.id(), eid);
    assert!(got.is_extended());
    assert_eq!(got.data(), &[0xAA, 0x55]);
}

#[test]
fn fd_frames_both_ways_and_classic_on_fd_socket() {
    let Some(iface) = tests::can_iface("fd_frames_both_ways_and_classic_on_fd_socket") else {
        return;
    };
    let a = CanFdSocket::open(&iface).expect("open FD socket a (interface mtu must be 72)");
    let b = CanFdSocket::open(&iface).expect("open FD socket b");
    a.set_filters(&[CanFilter::new(0x200, 0x7F0)]).unwrap();
    b.set_filters(&[CanFilter::new(0x200, 0x7F0)]).unwrap();
    drain(&a);
    drain(&b);

    let payload: Vec<u8> = (0..64u8).collect();
    let f = CanFdFrame::new(std_id(0x201), &payload).unwrap();
    a.write_frame(&f).unwrap();
    match read_any(&b) {
        CanAnyFrame::Fd(fd) => {
            assert_eq!(fd.id(), std_id(0x201));
            assert_eq!(fd.data(), payload.as_slice());
        }
        other => panic!("expected an FD frame, got {other:?}"),
    }

    // FD lengths above 8 bytes round up to the next valid DLC (12, 16, 20, 24, 32, 48, 64).
    let g = CanFdFrame::new(std_id(0x202), &[9u8; 10]).unwrap();
    b.write_frame(&g).unwrap();
    match read_any(&a) {
        CanAnyFrame::Fd(fd) => {
            assert_eq!(fd.data().len(), 12);
            assert_eq!(&fd.data()[..10], &[9u8; 10]);
        }
        other => panic!("expected an FD frame, got {other:?}"),
    }

    // A classic frame sent on an FD socket arrives as a classic frame.
    let c = CanDataFrame::new(std_id(0x203), &[7]).unwrap();
    a.write_frame(&c).unwrap();
    match read_any(&b) {
        CanAnyFrame::Normal(n) => assert_eq!((n.id(), n.data()), (std_id(0x203), &[7u8][..])),
        other => panic!("expected a classic frame, got {other:?}"),
    }
}

#[test]
fn kernel_id_filters() {
    let Some(iface) = tests::can_iface("kernel_id_filters") else {
        return;
    };
    let tx = CanSocket::open(&iface).unwrap();
    let rx = CanSocket::open(&iface).unwrap();
    // Accept only TPDO1 of nodes 0x00..0x7F (0x180..0x1FF): id & 0x780 == 0x180.
    rx.set_filters(&[CanFilter::new(0x180, 0x780)]).unwrap();
    drain(&rx);
    rx.set_nonblocking(true).unwrap();

    for id in [0x080u16, 0x201, 0x181, 0x701, 0x1FF, 0x280] {
        tx.write_frame(&CanDataFrame::new(std_id(id), &[id as u8]).unwrap())
            .unwrap();
    }
    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while got.len() < 2 && Instant::now() < deadline {
        match rx.read_frame() {
            Ok(f) => got.push(f.raw_id()),
            Err(e) if e.kind() == ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(1))
            }
            Err(e) => panic!("read: {e}"),
        }
    }
    // Everything was sent before the first read: once the two wanted frames are in, nothing
    // else may be queued behind them.
    std::thread::sleep(Duration::from_millis(50));
    while let Ok(f) = rx.read_frame() {
        got.push(f.raw_id());
    }
    assert_eq!(got, vec![0x181, 0x1FF], "only the filtered IDs, in order");
}

#[test]
fn nonblocking_read_returns_would_block() {
    let Some(iface) = tests::can_iface("nonblocking_read_returns_would_block") else {
        return;
    };
    let rx = CanSocket::open(&iface).unwrap();
    rx.set_filters(&[CanFilter::new(0x7EF, 0x7FF)]).unwrap();
    drain(&rx);
    rx.set_nonblocking(true).unwrap();
    assert!(rx.nonblocking().unwrap());
    let t0 = Instant::now();
    match rx.read_frame() {
        Err(e) => assert_eq!(e.kind(), ErrorKind::WouldBlock, "unexpected error {e}"),
        Ok(f) => panic!("nothing was sent on 0x7EF, got {f:?}"),
    }
    // Returning at once is the point of a non-blocking read; bound it loosely (emulated guest).
    assert!(t0.elapsed() < Duration::from_secs(2));

    let tx = CanSocket::open(&iface).unwrap();
    tx.write_frame(&CanDataFrame::new(std_id(0x7EF), &[1, 2]).unwrap())
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        match rx.read_frame() {
            Ok(f) => {
                assert_eq!(f.data(), &[1, 2]);
                break;
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(1))
            }
            Err(e) => panic!("frame never arrived: {e}"),
        }
    }
}
