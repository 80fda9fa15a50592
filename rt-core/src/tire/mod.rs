//! Tire models of three fidelities, as the seed compares them (Chapter 3, Section 5.2).

/// Most lines across the tread width used to average a 3D road.
pub const MAX_TREAD_LINES: usize = 9;

pub mod flex {
    //! Flexible-ring tire.

    /// Most belt segments of a flexible ring.
    pub const MAX_SEGMENTS: usize = 128;
}
