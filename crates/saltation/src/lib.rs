//! Aeolian saltation near the threshold of motion.
//!
//! The facade that wires the workspace crates — `saltation-dem` (contacts),
//! `saltation-wind` (profile and feedback), `saltation-turbulence` (tracers),
//! `saltation-bursts` (burst detection) and `saltation-powerlaw` (fitting) —
//! into a saltation simulator of the numerical study of Carneiro, Rasmussen &
//! Herrmann, "Bursts in discontinuous Aeolian saltation" (Sci. Rep. 5, 11109,
//! 2015). It ships the `saltation` command-line tool and the examples.

pub use saltation_bursts as bursts;
pub use saltation_dem as dem;
pub use saltation_powerlaw as powerlaw;
pub use saltation_turbulence as turbulence;
pub use saltation_wind as wind;

pub mod cli;
