//! Shared helpers for the cross-crate integration and validation tests of the
//! saltation workspace. The tests themselves are the `[[test]]` targets of
//! this package (`tests/*.rs`).
