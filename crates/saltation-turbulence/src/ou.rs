//! Exact Ornstein–Uhlenbeck step, used for χ = ln(ε/⟨ε⟩).

use crate::error::{TurbulenceError, non_negative, positive};

/// Exact one-step transition of `dx = −(x − m) dt/τ + sqrt(2 s²/τ) dW` over a
/// step h: `x ← m + (x − m) ρ + σ_h ξ` with ρ = e^{−h/τ} and
/// σ_h = s sqrt(1 − e^{−2h/τ}) (computed with `expm1`, so exact for any h).
///
/// ```
/// use saltation_turbulence::OuStep;
/// let step = OuStep::new(0.0, 1.0, 2.0, 1e-9).unwrap();
/// assert!(OuStep::new(0.0, 1.0, 0.0, 1e-9).is_err());
/// assert!((step.decay() - (-0.5e-9_f64).exp()).abs() < 1e-18);
/// assert!(step.noise_sd() > 0.0);
/// assert_eq!(step.apply(3.0, 0.0), 3.0 * step.decay());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OuStep {
    mean: f64,
    decay: f64,
    noise_sd: f64,
}

impl OuStep {
    /// Step of length `h ≥ 0` for mean `mean` (finite), stationary standard
    /// deviation `sd ≥ 0` and correlation time `tau > 0`.
    pub fn new(mean: f64, sd: f64, tau: f64, h: f64) -> Result<Self, TurbulenceError> {
        if !mean.is_finite() {
            return Err(TurbulenceError::NotPositive {
                name: "OU mean (finite)",
                value: mean,
            });
        }
        non_negative("OU standard deviation", sd)?;
        positive("OU correlation time", tau)?;
        if !(h.is_finite() && h >= 0.0) {
            return Err(TurbulenceError::InvalidStep(h));
        }
        Ok(Self::new_unchecked(mean, sd, tau, h))
    }

    /// [`OuStep::new`] without the checks.
    pub(crate) fn new_unchecked(mean: f64, sd: f64, tau: f64, h: f64) -> Self {
        let x = h / tau;
        OuStep {
            mean,
            decay: (-x).exp(),
            noise_sd: sd * (-(-2.0 * x).exp_m1()).sqrt(),
        }
    }

    /// ρ = e^{−h/τ}.
    pub fn decay(&self) -> f64 {
        self.decay
    }

    /// Standard deviation of the noise added in one step.
    pub fn noise_sd(&self) -> f64 {
        self.noise_sd
    }

    /// New value from the old one and a standard normal `xi`.
    #[inline]
    pub fn apply(&self, x: f64, xi: f64) -> f64 {
        self.mean + (x - self.mean) * self.decay + self.noise_sd * xi
    }
}
