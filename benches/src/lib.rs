//! Criterion benches of the saltation workspace, one file per crate
//! (`benches/<crate>.rs`). Run one with
//! `cargo bench -p saltation-benches --bench <name>`.
