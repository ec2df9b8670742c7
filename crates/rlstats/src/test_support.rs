//! Fixtures shared by the unit tests.

/// ER+MNR and ER iterations on T-MAP 1, v1 (docs/studies/earlier.md), the statistics notes' example.
pub(crate) const ER_MNR: [f64; 5] = [340.0, 500.0, 230.0, 260.0, 330.0];
/// See [`ER_MNR`].
pub(crate) const ER: [f64; 5] = [600.0, 380.0, 300.0, 910.0, 730.0];

/// Fails unless `actual` is within `tolerance` of `expected`.
pub(crate) fn assert_close(actual: f64, expected: f64, tolerance: f64) {
    assert!((actual - expected).abs() < tolerance, "{actual} vs {expected}");
}
