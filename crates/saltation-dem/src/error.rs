//! Typed errors of the DEM engine.

/// Everything that can go wrong when building or running a [`crate::Simulation`].
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A parameter is out of its valid range (non-finite, non-positive, ...).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// The value that was given.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// The time step does not resolve the contact time (tc/dt below the hard limit).
    #[error(
        "time step {dt:e} s too large: contact time {contact_time:e} s gives tc/dt = {ratio:.3} < {min_ratio}"
    )]
    TimeStepTooLarge {
        /// The requested time step.
        dt: f64,
        /// Reference contact time of the contact law.
        contact_time: f64,
        /// tc / dt.
        ratio: f64,
        /// The hard lower limit of tc / dt.
        min_ratio: f64,
    },
    /// A periodic box side is shorter than twice the interaction range, so the
    /// minimum-image convention would be ambiguous.
    #[error(
        "periodic box side `{axis}` = {length:e} m is shorter than twice the interaction range {range:e} m"
    )]
    BoxTooSmall {
        /// Axis name (`x` or `z`).
        axis: &'static str,
        /// Box length along that axis.
        length: f64,
        /// Largest pair interaction range (2 r_max + skin).
        range: f64,
    },
    /// A restart asked for a box whose periodic footprint differs from the
    /// engine's (the pair list and every periodic image depend on it).
    #[error(
        "restart box footprint {new_lx:e} × {new_lz:e} m differs from the engine's {lx:e} × {lz:e} m"
    )]
    FootprintChanged {
        /// The engine's streamwise length.
        lx: f64,
        /// The engine's spanwise length.
        lz: f64,
        /// The requested streamwise length.
        new_lx: f64,
        /// The requested spanwise length.
        new_lz: f64,
    },
    /// Particle arrays of different lengths, or an empty particle set where one is needed.
    #[error("inconsistent particle data: {0}")]
    InconsistentParticles(String),
    /// An I/O error while reading or writing a file.
    #[error("i/o error: {0}")]
    Io(#[from] std::io::Error),
    /// A checkpoint or bed file is malformed.
    #[error("bad file format: {0}")]
    BadFormat(String),
    /// A long preparation ([`crate::prepare_bed_or_stop`]) was stopped by its
    /// flag before it finished.
    #[error("interrupted after {time:.3} s of simulated time")]
    Interrupted {
        /// Simulated time reached when the flag was seen (s).
        time: f64,
    },
    /// A rayon thread pool could not be built.
    #[error("thread pool: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
}
