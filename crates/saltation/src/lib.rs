//! Aeolian saltation near the threshold of motion.
//!
//! The facade that wires the workspace crates — `saltation-dem` (contacts),
//! `saltation-wind` (profile and feedback), `saltation-turbulence` (tracers),
//! `saltation-bursts` (burst detection) and `saltation-powerlaw` (fitting) —
//! into a saltation simulator of the numerical study of Carneiro, Rasmussen &
//! Herrmann, "Bursts in discontinuous Aeolian saltation" (Sci. Rep. 5, 11109,
//! 2015). It ships the `saltation` command-line tool and the examples.
//!
//! * [`SceneConfig`]: every parameter, with the paper's setup as the preset;
//! * [`Schedule`]: θ/θc and the feed rate as steps and ramps in time;
//! * [`observe`]: observers on plain slices (flux, airborne count, profiles,
//!   hops, the virtual camera);
//! * [`output`]: CSV, metadata JSON, VTK snapshots and SVG plots;
//! * [`forcing`]: gravity, fluid drag with tracer velocities, lift, feed;
//! * [`sim::Simulation`]: the coupled step (decisions.md D8, in one place);
//! * [`bed`]: settled beds, cached per scene and seed;
//! * [`run`]: the run driver (progress, Ctrl-C, bursts, outputs);
//! * [`saturation`]: block-averaged means with their standard error and the
//!   blocking scan that checks the blocks' length, the saturated flux of a
//!   scene, and a scene with stiffer contacts (N8).

pub use saltation_bursts as bursts;
pub use saltation_dem as dem;
pub use saltation_powerlaw as powerlaw;
pub use saltation_turbulence as turbulence;
pub use saltation_wind as wind;

pub mod bed;
pub mod cli;
pub mod fitting;
pub mod forcing;
pub mod observe;
pub mod output;
pub mod run;
pub mod saturation;
pub mod scene;
pub mod schedule;
pub mod sim;
pub mod threshold;

pub use run::{
    ResumeChanges, RunOptions, RunReport, RunSummary, resume_run, resume_run_with, run_scene,
};
pub use scene::{ConfigError, SceneConfig, TurbulenceMode};
pub use schedule::{Schedule, ScheduleError};
pub use sim::{SimError, Simulation};
