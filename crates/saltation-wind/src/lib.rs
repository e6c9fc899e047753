//! The mean wind over a sand bed and the grains' feedback on it.
//!
//! Shields number ↔ shear velocity ([`ShieldsScale`], θc = [`THRESHOLD_SHIELDS`]), the unladen
//! log law, drag laws on a sphere ([`DragLaw`]: [`Cheng`] 1997 by default,
//! [`SchillerNaumann`], [`Dallavalle`]; [`DragModel`] picks one at run time), the terminal
//! settling speed ([`settling_speed`]), and the Prandtl mixing-length profile re-solved from
//! the grain-borne shear stress on a vertical grid ([`WindProfile`]).
//! Specification: `saltation_physics.md` §5–6. Does not depend on the DEM crate: it talks
//! through plain numbers, `[f64; 3]` vectors and caller-owned binning buffers.
//!
//! # One DEM step
//!
//! For each grain above h0 ([`WindProfile::feels_wind`]), in parallel if you like (all
//! lookups take `&self`): [`WindProfile::fluid_force`] → apply it → [`GrainStressBins::add`]
//! its x component at the grain height. Then [`WindProfile::record_step`] with the bins
//! (per-thread bins can be merged in any order: the sums are exact fixed point, so the result
//! is bit-identical for any thread count). When `record_step` says the window is full, fill a
//! [`SolidBins`] with every grain (for the default bed rule) and call [`WindProfile::update`].
//!
//! ```
//! use saltation_wind::{Cheng, Lift, WindConfig, WindProfile};
//! let d = 200e-6;
//! let mut wind = WindProfile::new(WindConfig::new(0.2, d, 700.0 * d, 50.0 * d * 7.5 * d)?)?;
//! let (ys, vs) = (vec![13.0 * d, 20.0 * d, 5.0 * d], vec![[0.5, 0.1, 0.0]; 3]);
//! let mut forces = vec![[0.0; 3]; ys.len()];
//! let (mut bins, mut solid) = (wind.new_stress_bins(), wind.new_solid_bins());
//! for _step in 0..200 {
//!     bins.clear();
//!     for i in 0..ys.len() {
//!         if wind.feels_wind(ys[i]) {
//!             forces[i] = wind.fluid_force(&Cheng, Lift::Off, ys[i], d, vs[i], [0.0; 3]);
//!             bins.add(ys[i], forces[i][0])?;
//!         }
//!     }
//!     if wind.record_step(&bins)? {
//!         solid.clear();
//!         for &y in &ys {
//!             solid.add_sphere(y, d / 2.0)?;
//!         }
//!         let report = wind.update(Some(&solid))?;
//!         assert!(report.bed_height >= 0.0);
//!     }
//! }
//! # Ok::<(), saltation_wind::WindError>(())
//! ```
//!
//! # Feedback knobs: window length Nw and relaxation α
//!
//! The grain-borne stress is averaged over Nw DEM steps, the profile re-solved from it, and
//! the nodes relaxed, u ← α u_fresh + (1 − α) u; the memory is ≈ Nw·dt/α. Measured stress-
//! balance errors (relative to τ, worst height, synthetic layer carrying ≈ τ/2 with a 10 ms
//! load modulation; full table and method in `docs/speed-vs-error.md`, regenerate with
//! `cargo run --release -p saltation-wind --example feedback_knobs`):
//!
//! | Nw | α | memory | mean ⟨τa⟩+⟨τg⟩−τ | rms tracking | wind cost / step (40 grains) |
//! |---:|---:|---:|---:|---:|---:|
//! | 1 | 0.1 | 0.01 ms | 0.17 % | 0.33 % | 42 µs |
//! | 10 | 0.1 | 0.1 ms | 0.02 % | 1.0 % | 6.1 µs |
//! | **100** | **0.1** | **1 ms** | **0.28 %** | **7.0 %** | **2.4 µs** |
//! | 100 | 0.3 | 0.33 ms | 0.03 % | 2.6 % | 2.4 µs |
//! | 100 | 1 | 0.1 ms | 11 % | 83 % | 2.4 µs |
//! | 1000 | 0.1 | 10 ms | 3.4 % | 23 % | 2.1 µs |
//!
//! Defaults Nw = 100, α = 0.1 (saltation_physics.md §6.4): inside the 2 % of N4 at a fraction
//! of the cost of re-solving every step; α = 1 is unstable (the grain drag's negative
//! feedback makes the undamped iteration ring); memories ≳ 10 ms lag bursts.
//!
//! Coordinates: x streamwise, y vertical (up), z spanwise; SI units.

mod drag;
mod error;
mod grid;
mod profile;
mod shields;

pub use drag::{
    Air, Cheng, Dallavalle, DragLaw, DragModel, SchillerNaumann, drag_force, settling_speed,
};
pub use error::WindError;
pub use grid::{GrainStressBins, Grid, MAX_GRAIN_FORCE, MAX_GRAIN_VOLUME, SolidBins};
pub use profile::{BedRule, KAPPA, Lift, UpdateReport, WindConfig, WindProfile};
pub use shields::{GRAVITY, ShieldsScale, THRESHOLD_SHIELDS};
