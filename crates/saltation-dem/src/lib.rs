//! Soft-sphere discrete element method (DEM) for aeolian saltation.
//!
//! Particle state as structs of arrays in `f64`, linear spring–dashpot and
//! Hertz–Mindlin contact laws with a Cundall–Strack tangential spring, a
//! parry3d BVH broad phase with a Verlet skin, periodic x and z boundaries,
//! walls in y, sleeping, bed preparation and bit-identical checkpoints.
//! Body forces (gravity, and in the facade wind drag and turbulence) come
//! through one batch-level `Forcing` trait.
