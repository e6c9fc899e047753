//! Plot data (no drawing): log-binned density, CCDF points, fitted lines.

use crate::{Fit, FitError, Law};

/// A log-binned density estimate: for each non-empty bin, the geometric
/// centre and `count / (n × width)`; its log-log slope estimates `-α`.
/// `bins_per_decade` must be at least 1; values must be positive and finite.
///
/// ```
/// use saltation_powerlaw::plot::log_binned_density;
/// let d = log_binned_density(&[1.0, 2.0, 3.0, 10.0, 30.0], 2).unwrap();
/// assert!(d.iter().all(|&(x, p)| x > 0.0 && p > 0.0));
/// ```
pub fn log_binned_density(
    sample: &[f64],
    bins_per_decade: usize,
) -> Result<Vec<(f64, f64)>, FitError> {
    crate::fit::validate_sample(sample, Law::Continuous)?;
    if bins_per_decade == 0 {
        return Err(FitError::InvalidOption(
            "bins_per_decade must be at least 1".to_owned(),
        ));
    }
    let lo = sample.iter().copied().fold(f64::INFINITY, f64::min).log10();
    let hi = sample.iter().copied().fold(0.0, f64::max).log10();
    let k = bins_per_decade as f64;
    let first = (lo * k).floor();
    let nbins = (((hi * k).floor() - first) as usize) + 1;
    let mut counts = vec![0usize; nbins];
    for &x in sample {
        let b = ((x.log10() * k).floor() - first) as usize;
        counts[b.min(nbins - 1)] += 1;
    }
    let n = sample.len() as f64;
    Ok(counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(i, &c)| {
            let a = 10f64.powf((first + i as f64) / k);
            let b = 10f64.powf((first + i as f64 + 1.0) / k);
            ((a * b).sqrt(), c as f64 / (n * (b - a)))
        })
        .collect())
}

/// The empirical CCDF at each distinct value: `(x, #(values >= x) / n)`,
/// ascending in x (CSN's convention, so the first point is `(min, 1)`).
///
/// ```
/// use saltation_powerlaw::plot::ccdf_points;
/// assert_eq!(ccdf_points(&[3.0, 1.0, 1.0, 2.0]), vec![(1.0, 1.0), (2.0, 0.5), (3.0, 0.25)]);
/// ```
pub fn ccdf_points(sample: &[f64]) -> Vec<(f64, f64)> {
    let mut s: Vec<f64> = sample.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_unstable_by(f64::total_cmp);
    let n = s.len() as f64;
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        out.push((s[i], (s.len() - i) as f64 / n));
        let mut j = i + 1;
        while j < s.len() && crate::fit::same(s[j], s[i]) {
            j += 1;
        }
        i = j;
    }
    out
}

/// The fitted CCDF `(ntail / n) P(X >= x)` at `points` log-spaced values
/// from xmin to `x_end` (the top of the data, say), to overlay on
/// [`ccdf_points`] of the whole sample.
pub fn fitted_ccdf_line(fit: &Fit, x_end: f64, points: usize) -> Vec<(f64, f64)> {
    let x0 = fit.dist.xmin;
    let x1 = fit.dist.xmax.map_or(x_end, |m| m.min(x_end)).max(x0);
    let scale = fit.ntail as f64 / fit.n as f64;
    let k = points.max(2);
    (0..k)
        .map(|i| {
            let x = x0 * (x1 / x0).powf(i as f64 / (k - 1) as f64);
            (x, scale * fit.dist.sf(x))
        })
        .collect()
}

/// The fitted density `(ntail / n) p(x)` at `points` log-spaced values from
/// xmin to `x_end`, to overlay on [`log_binned_density`].
pub fn fitted_density_line(fit: &Fit, x_end: f64, points: usize) -> Vec<(f64, f64)> {
    let scale = fit.ntail as f64 / fit.n as f64;
    fitted_ccdf_line(fit, x_end, points)
        .into_iter()
        .map(|(x, _)| (x, scale * fit.dist.ln_pdf(x).exp()))
        .collect()
}
