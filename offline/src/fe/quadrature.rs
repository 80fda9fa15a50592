//! Integration rules on the reference tetrahedron (volume 1/6) and prism (volume 1), as
//! (natural coordinates, weight) pairs; the weights sum to the reference volume.
//! `tests::quadrature_rules_are_exact` checks each on monomials up to its degree.

/// A point of a rule: natural coordinates and weight.
pub type Point = ([f64; 3], f64);

/// 1-point rule, degree 1 (the centroid).
pub const TET_1: [Point; 1] = [([0.25, 0.25, 0.25], 1.0 / 6.0)];

/// Degree 2, 4 points at volume coordinates (a, a, a, 1 − 3a), a = (5 − √5)/20.
pub const TET_4: [Point; 4] = {
    const A: f64 = 0.138_196_601_125_010_5;
    const B: f64 = 1.0 - 3.0 * A;
    const W: f64 = 1.0 / 24.0;
    [
        ([A, A, A], W),
        ([B, A, A], W),
        ([A, B, A], W),
        ([A, A, B], W),
    ]
};

/// Degree 5, 14 points, all weights positive (Walkington 2000; Keast's 15-point rule has
/// a point on the centroid and is no better): two orbits (a, a, a, 1 − 3a) and one
/// (b, b, ½ − b, ½ − b).
pub const TET_14: [Point; 14] = {
    const A1: f64 = 0.092_735_250_310_891_23;
    const W1: f64 = 0.012_248_840_519_393_66;
    const A2: f64 = 0.310_885_919_263_300_6;
    const W2: f64 = 0.018_781_320_953_002_64;
    const B: f64 = 0.454_496_295_874_350_4;
    const C: f64 = 0.5 - B;
    const W3: f64 = 0.007_091_003_462_846_911;
    const D1: f64 = 1.0 - 3.0 * A1;
    const D2: f64 = 1.0 - 3.0 * A2;
    // (ξ, η, ζ) = (L2, L3, L4); L1 is the remainder.
    [
        ([A1, A1, A1], W1),
        ([D1, A1, A1], W1),
        ([A1, D1, A1], W1),
        ([A1, A1, D1], W1),
        ([A2, A2, A2], W2),
        ([D2, A2, A2], W2),
        ([A2, D2, A2], W2),
        ([A2, A2, D2], W2),
        // (L1, L2, L3, L4) = the 6 ways to put B on two of the four coordinates.
        ([B, C, C], W3), // L1 = B, L2 = B
        ([C, B, C], W3), // L1 = B, L3 = B
        ([C, C, B], W3), // L1 = B, L4 = B
        ([B, B, C], W3), // L2, L3 = B (L1 = C)
        ([B, C, B], W3), // L2, L4 = B
        ([C, B, B], W3), // L3, L4 = B
    ]
};

/// Prism: 3-point triangle rule (degree 2, edge midpoints of the inner triangle) × 2-point
/// Gauss–Legendre in ζ (degree 3).
pub const WEDGE_6: [Point; 6] = {
    const G: f64 = 0.577_350_269_189_625_8;
    const S: f64 = 1.0 / 6.0;
    const T: f64 = 2.0 / 3.0;
    [
        ([S, S, -G], S),
        ([T, S, -G], S),
        ([S, T, -G], S),
        ([S, S, G], S),
        ([T, S, G], S),
        ([S, T, G], S),
    ]
};
