//! The mean wind over a sand bed and the grains' feedback on it.
//!
//! Shields number ↔ shear velocity ([`ShieldsScale`]), the unladen log law, drag laws on a
//! sphere ([`DragLaw`]: [`Cheng`] 1997 by default, [`SchillerNaumann`], [`Dallavalle`]),
//! the terminal settling speed ([`settling_speed`]), and the Prandtl mixing-length profile
//! re-solved from the grain-borne shear stress on a vertical grid ([`WindProfile`]).
//! Specification: `saltation_physics.md` §5–6. Does not depend on the DEM crate: it talks
//! through plain numbers, `[f64; 3]` vectors and caller-owned binning buffers.
//!
//! Per DEM step a caller does, for each grain above h0 (in parallel if it likes, `&self`):
//! [`WindProfile::fluid_force`] → apply it → [`GrainStressBins::add`] its x component at the
//! grain height; then [`WindProfile::record_step`] with the merged bins; and when that says the
//! window is full, fills a [`SolidBins`] and calls [`WindProfile::update`].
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
