//! Power-law fits of burst statistics for the plots (through
//! `saltation-powerlaw`, Clauset, Shalizi & Newman 2009).

use saltation_powerlaw::{FitOptions, fit};

use crate::output::CcdfFit;

/// The continuous CSN fit (xmin by the KS scan) of the positive values of
/// `sample`; `None` when fewer than 10 values or the fit fails.
///
/// ```
/// use saltation::fitting::fit_power_law;
///
/// // A Pareto sample with α = 2: x = 1/u on a regular grid of u.
/// let sample: Vec<f64> = (1..=500).map(|i| 501.0 / i as f64).collect();
/// let f = fit_power_law(&sample).unwrap();
/// assert!((f.alpha - 2.0).abs() < 0.3);
/// assert!(fit_power_law(&[1.0, 2.0]).is_none());
/// ```
pub fn fit_power_law(sample: &[f64]) -> Option<CcdfFit> {
    let xs: Vec<f64> = sample
        .iter()
        .copied()
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    if xs.len() < 10 {
        return None;
    }
    let f = fit(&xs, &FitOptions::continuous()).ok()?;
    Some(CcdfFit {
        xmin: f.dist.xmin,
        alpha: f.dist.alpha,
    })
}
