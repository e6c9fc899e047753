//! The mean wind over a sand bed and the grains' feedback on it.
//!
//! Shields number ↔ shear velocity, the unladen log law, drag laws on a
//! sphere (Cheng 1997 by default), terminal settling speed, and the
//! Prandtl mixing-length profile re-solved from the grain-borne shear stress
//! on a vertical grid. Does not depend on the DEM crate.
