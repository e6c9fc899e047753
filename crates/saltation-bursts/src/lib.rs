//! Burst (avalanche) detection for any time series, after the video
//! detector of Carneiro, Rasmussen & Herrmann (2015).
//!
//! Activity definitions (level, hysteresis, increment), merging of active
//! stretches across short quiet gaps, burst sizes, durations and waiting
//! times on exact integer ticks, segments, censoring, a streaming detector,
//! and a video front end. Depends on no other crate of this workspace.
