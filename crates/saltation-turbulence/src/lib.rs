//! Turbulent tracers: a second-order Lagrangian stochastic model (Sawford
//! 1991) with a log-normally fluctuating dissipation rate (Pope & Chen 1990),
//! combined as in Reynolds (2003).
//!
//! Integrated with the exact propagator for any time step, stationary
//! initialisation, and per-tracer reproducible random streams so that a batch
//! stepped with rayon is bit-identical for any thread count.
