//! Shared helpers for the cross-crate integration tests in `tests/tests/`.
#![forbid(unsafe_code)]

/// The SocketCAN interface given by `scripts/with-vcan` (or the user), if any.
///
/// Tests that need CAN call this and, on `None`, print why they are skipped and return:
/// skipped loudly, never silently passed.
pub fn can_iface(test: &str) -> Option<String> {
    match std::env::var("VPG_CAN_IFACE") {
        Ok(s) if !s.is_empty() => Some(s),
        _ => {
            // Straight to stderr, past the test harness's output capture, so the skip is
            // visible in every run.
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "SKIPPED {test}: VPG_CAN_IFACE is not set (run it through scripts/with-vcan, \
                 or set VPG_CAN_IFACE to a CAN interface that is up)"
            );
            None
        }
    }
}

/// Path of the `vpg` binary built beside this test executable (`target/<profile>/vpg`).
///
/// Integration tests here live in another package than the binary, so Cargo's
/// `CARGO_BIN_EXE_vpg` is not available; `scripts/test` builds the binary first.
pub fn vpg_bin() -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test-exe> -> target/<profile>/vpg
    let profile_dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/<profile> directory");
    let bin = profile_dir.join("vpg");
    assert!(
        bin.exists(),
        "{} not found: build it first with `cargo build -p vpg` (scripts/test does)",
        bin.display()
    );
    bin
}
