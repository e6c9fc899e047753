//! Shields number ↔ shear velocity.

use crate::error::{WindError, non_negative, positive};

/// The fluid threshold Shields number of the seed's wind tunnel, θc = 0.0072 (decisions.md D4).
pub const THRESHOLD_SHIELDS: f64 = 0.0072;

/// Standard gravity used by the presets (m/s²).
pub const GRAVITY: f64 = 9.81;

/// The scale that converts between the Shields number and the shear velocity,
/// θ = u*² / ((ρs/ρa − 1) g D).
///
/// ```
/// use saltation_wind::{ShieldsScale, THRESHOLD_SHIELDS};
/// let s = ShieldsScale::new(200e-6, 2650.0, 1.174, 9.81)?;
/// let u = s.shear_velocity(THRESHOLD_SHIELDS)?;
/// assert!((u - 0.1785).abs() < 1e-4); // decisions.md D4
/// assert!((s.shields_number(u)? - THRESHOLD_SHIELDS).abs() < 1e-15);
/// # Ok::<(), saltation_wind::WindError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShieldsScale {
    grain_diameter: f64,
    grain_density: f64,
    air_density: f64,
    gravity: f64,
    /// (ρs/ρa − 1) g D, m²/s².
    scale: f64,
}

impl ShieldsScale {
    /// Builds the scale from the grain diameter D (m), the grain density ρs and the air density
    /// ρa (kg/m³), and gravity g (m/s²). All must be positive; ρs must exceed ρa.
    pub fn new(
        grain_diameter: f64,
        grain_density: f64,
        air_density: f64,
        gravity: f64,
    ) -> Result<Self, WindError> {
        positive("grain diameter", grain_diameter)?;
        positive("grain density", grain_density)?;
        positive("air density", air_density)?;
        positive("gravity", gravity)?;
        if grain_density <= air_density {
            return Err(WindError::GrainNotDenser {
                grain: grain_density,
                air: air_density,
            });
        }
        Ok(Self {
            grain_diameter,
            grain_density,
            air_density,
            gravity,
            scale: (grain_density / air_density - 1.0) * gravity * grain_diameter,
        })
    }

    /// (ρs/ρa − 1) g D in m²/s²: u*² = θ times this.
    pub fn velocity_scale_squared(&self) -> f64 {
        self.scale
    }

    /// Grain diameter D (m).
    pub fn grain_diameter(&self) -> f64 {
        self.grain_diameter
    }

    /// Grain density ρs (kg/m³).
    pub fn grain_density(&self) -> f64 {
        self.grain_density
    }

    /// Air density ρa (kg/m³).
    pub fn air_density(&self) -> f64 {
        self.air_density
    }

    /// Gravity g (m/s²).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }

    /// θ for a shear velocity u* ≥ 0 (m/s).
    pub fn shields_number(&self, shear_velocity: f64) -> Result<f64, WindError> {
        let u = non_negative("shear velocity", shear_velocity)?;
        Ok(u * u / self.scale)
    }

    /// u* (m/s) for a Shields number θ ≥ 0. θ = 0 gives u* = 0, which is a valid conversion but
    /// not a valid wind: [`crate::WindProfile::new`] rejects u* ≤ 0.
    pub fn shear_velocity(&self, shields: f64) -> Result<f64, WindError> {
        let t = non_negative("Shields number", shields)?;
        Ok((t * self.scale).sqrt())
    }

    /// u* for θ = `ratio` · θc (`ratio` ≥ 0, θc > 0), e.g. the seed's θ/θc = 1.02.
    pub fn shear_velocity_at_ratio(&self, ratio: f64, threshold: f64) -> Result<f64, WindError> {
        let r = non_negative("threshold ratio", ratio)?;
        let c = positive("threshold Shields number", threshold)?;
        self.shear_velocity(r * c)
    }
}
