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
            eprintln!(
                "SKIPPED {test}: VPG_CAN_IFACE is not set (run it through scripts/with-vcan, \
                 or set VPG_CAN_IFACE to a CAN interface that is up)"
            );
            None
        }
    }
}
