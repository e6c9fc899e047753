//! Turbulent tracers: a second-order Lagrangian stochastic model (Sawford
//! 1991) with a log-normally fluctuating dissipation rate (Pope & Chen 1990),
//! combined as in Reynolds (2003) — Gaussian velocities, strongly non-Gaussian
//! accelerations. The model is variant A of `docs/turbulence_sde.md` §3.3
//! with the well-mixed rescaling, run per component with one χ = ln(ε/⟨ε⟩)
//! shared by the three components of a tracer.
//!
//! Integrated exactly for any time step (closed-form propagator, exact noise
//! covariance, exact OU step for χ), started in the exact stationary state,
//! with per-tracer reproducible random streams so that a batch stepped with
//! rayon is bit-identical for any thread count. No Euler–Maruyama anywhere.
//!
//! * [`ModelInputs`] → [`TracerModel`]: ⟨ε⟩ (m²/s³, or W/m³ with
//!   [`ModelInputs::from_volumetric_dissipation`]), ν, one [`Closure`]
//!   (Re_λ, σ_u or T_L), C0, [`A0Law`] (unconditional a0, converted to a0c),
//!   [`SigmaChi2Law`], [`ChiTime`]; invalid inputs give [`TurbulenceError`].
//! * [`TracerBatch`]: N tracers as structs of arrays; [`TracerBatch::step`],
//!   [`TracerBatch::step_indices`] (only the listed tracers),
//!   [`TracerBatch::step_with_rng`] (the caller's generator); plain-slice
//!   accessors [`TracerBatch::velocity`], [`TracerBatch::acceleration`], [`TracerBatch::chi`].
//! * [`SubcycledBatch`]: tracers on their own clock with cubic-Hermite
//!   interpolation of u_s at DEM times.
//! * [`TracerModel::step`] / [`TracerModel::stationary_state`]: one tracer with any `R: rand::Rng + ?Sized`.
//! * [`Sawford`], [`OuStep`]: the exact building blocks (Φ, Q, Cholesky; χ's OU step).
//! * [`stats`]: moments, the La Porta fit, the superstatistical PDF.
//!
//! ```
//! use saltation_turbulence::{Closure, ModelInputs, TracerBatch, PAPER_AIR_DENSITY};
//! // ⟨ε⟩ = 0.05 kg/(m s³) per unit volume as in the seed paper, Re_λ = 970.
//! let model = ModelInputs::from_volumetric_dissipation(
//!     0.05, PAPER_AIR_DENSITY, 1.5e-5, Closure::ReLambda(970.0))?.build()?;
//! let mut batch = TracerBatch::new(model, 4800, 2015);
//! for _ in 0..10 {
//!     batch.step(1e-5)?; // any h works: 1e-9 s or 1e3 s alike
//! }
//! let u_x: &[f64] = batch.velocity(0);
//! assert!(u_x.iter().all(|u| u.is_finite()));
//! # Ok::<(), saltation_turbulence::TurbulenceError>(())
//! ```

mod batch;
mod error;
mod ou;
mod params;
mod sawford;
pub mod stats;
mod subcycle;
mod tracer;

pub use batch::TracerBatch;
pub use error::TurbulenceError;
pub use ou::OuStep;
pub use params::{
    A0Law, AIR_VISCOSITY, ChiTime, Closure, DEFAULT_C0, DEFAULT_MU, DEFAULT_SIGMA_CHI2_OFFSET,
    ModelInputs, PAPER_AIR_DENSITY, SigmaChi2Law, TracerModel,
};
pub use sawford::{POLY_MAX_STEP_RATIO, SERIES_MAX_STEP_RATIO, Sawford, Transition};
pub use subcycle::SubcycledBatch;
pub use tracer::{TracerRng, TracerState, tracer_rng};
