//! Crackling-noise extras: mean size against duration ⟨S⟩(T) with its
//! scaling exponent 1/(σνz), and average burst shapes per duration class
//! for shape collapse (Sethna, Dahmen & Myers 2001; Friedman et al. 2012).
//!
//! Censored bursts are always left out.
//!
//! ```
//! use saltation_bursts::crackling::{fit_size_duration, mean_size_by_duration};
//! use saltation_bursts::{detect_series, Activity, Config, Rational};
//! // Bursts of duration T (samples) and constant height T: S = T².
//! let mut x = vec![0.0];
//! for t in [2usize, 3, 5, 8, 13] {
//!     x.extend(std::iter::repeat_n(t as f64, t));
//!     x.push(0.0);
//! }
//! let d = detect_series(&Config::new(Rational::integer(1), Activity::level(0.5)), &x).unwrap();
//! let fit = fit_size_duration(&mean_size_by_duration(&d.bursts), 1).unwrap();
//! assert!((fit.exponent - 2.0).abs() < 1e-12);
//! ```

use std::collections::BTreeMap;

use crate::{Burst, BurstError};

/// Mean size of the bursts of one duration.
#[derive(Debug, Clone, PartialEq)]
pub struct SizeDurationPoint {
    /// Duration, ticks.
    pub duration: i64,
    /// Duration, seconds.
    pub duration_seconds: f64,
    /// Bursts with this duration.
    pub count: usize,
    /// Their mean size.
    pub mean_size: f64,
}

/// ⟨S⟩(T): uncensored bursts grouped by exact duration (ticks), in
/// increasing duration.
pub fn mean_size_by_duration(bursts: &[Burst]) -> Vec<SizeDurationPoint> {
    let mut groups: BTreeMap<i64, (usize, f64, f64)> = BTreeMap::new();
    for b in bursts.iter().filter(|b| !b.censored()) {
        let g = groups
            .entry(b.duration_ticks())
            .or_insert((0, 0.0, b.duration_seconds()));
        g.0 += 1;
        g.1 += b.size;
    }
    groups
        .into_iter()
        .map(|(duration, (count, sum, seconds))| SizeDurationPoint {
            duration,
            duration_seconds: seconds,
            count,
            mean_size: sum / count as f64,
        })
        .collect()
}

/// A power-law fit `⟨S⟩ = A·T^exponent` (T in seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalingFit {
    /// The exponent (1/(σνz) in crackling-noise notation; 2 in mean field).
    pub exponent: f64,
    /// Its standard error from the weighted residuals (0 with two points).
    pub stderr: f64,
    /// ln A.
    pub log_prefactor: f64,
    /// Duration classes used.
    pub n_points: usize,
    /// Bursts in those classes.
    pub n_bursts: usize,
}

/// Least-squares fit of ln⟨S⟩ against ln T, each duration class weighted
/// by its number of bursts (as NCC's `sizegivdurwls`). Classes with fewer
/// than `min_count` bursts or a non-positive mean size are left out; fewer
/// than two classes left is an error.
pub fn fit_size_duration(
    points: &[SizeDurationPoint],
    min_count: usize,
) -> Result<ScalingFit, BurstError> {
    let used: Vec<(f64, f64, f64)> = points
        .iter()
        .filter(|p| p.count >= min_count.max(1) && p.mean_size > 0.0 && p.duration_seconds > 0.0)
        .map(|p| (p.duration_seconds.ln(), p.mean_size.ln(), p.count as f64))
        .collect();
    let n = used.len();
    if n < 2 {
        return Err(BurstError::OutOfRange {
            what: "size-duration fit",
            why: format!("needs at least 2 duration classes with positive mean size, got {n}"),
        });
    }
    let w: f64 = used.iter().map(|u| u.2).sum();
    let mx = used.iter().map(|u| u.2 * u.0).sum::<f64>() / w;
    let my = used.iter().map(|u| u.2 * u.1).sum::<f64>() / w;
    let sxx: f64 = used.iter().map(|u| u.2 * (u.0 - mx).powi(2)).sum();
    let sxy: f64 = used.iter().map(|u| u.2 * (u.0 - mx) * (u.1 - my)).sum();
    if sxx <= 0.0 {
        return Err(BurstError::OutOfRange {
            what: "size-duration fit",
            why: "all durations are equal".to_owned(),
        });
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let stderr = if n > 2 {
        let rss: f64 = used
            .iter()
            .map(|u| u.2 * (u.1 - intercept - slope * u.0).powi(2))
            .sum();
        // Weights normalised to mean 1, n − 2 degrees of freedom.
        let norm = n as f64 / w;
        (rss * norm / (n as f64 - 2.0) / (sxx * norm)).sqrt()
    } else {
        0.0
    };
    Ok(ScalingFit {
        exponent: slope,
        stderr,
        log_prefactor: intercept,
        n_points: n,
        n_bursts: used.iter().map(|u| u.2 as usize).sum(),
    })
}

/// The mean profile of the uncensored bursts with one number of samples.
#[derive(Debug, Clone, PartialEq)]
pub struct AverageShape {
    /// Samples per burst in this class.
    pub n_samples: u64,
    /// Duration, seconds (of the first burst of the class; equal for all on
    /// a uniform grid).
    pub duration_seconds: f64,
    /// Bursts averaged.
    pub count: usize,
    /// Mean value at each sample of the window.
    pub mean: Vec<f64>,
}

impl AverageShape {
    /// The mean profile on `points` equally spaced values of t/T in (0, 1)
    /// (at (j + ½)/points), linearly interpolated between sample centres
    /// (k + ½)/n and held constant beyond the first and last.
    /// An empty profile gives an empty vector.
    pub fn resample(&self, points: usize) -> Vec<f64> {
        let n = self.mean.len();
        if n == 0 {
            return Vec::new();
        }
        (0..points)
            .map(|j| {
                let u = (j as f64 + 0.5) / points as f64;
                let pos = (u * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
                let k = (pos.floor() as usize).min(n.saturating_sub(2));
                if n == 1 {
                    return self.mean[0];
                }
                let f = pos - k as f64;
                self.mean[k] * (1.0 - f) + self.mean[k + 1] * f
            })
            .collect()
    }
}

/// Average shapes of the uncensored bursts per number of samples, classes
/// with at least `min_count` bursts, in increasing length. Every burst must
/// carry its profile (`Config::keep_profile`).
pub fn average_shapes(bursts: &[Burst], min_count: usize) -> Result<Vec<AverageShape>, BurstError> {
    let mut groups: BTreeMap<u64, (usize, Vec<f64>, f64)> = BTreeMap::new();
    for b in bursts.iter().filter(|b| !b.censored()) {
        let Some(p) = b.profile.as_deref() else {
            return Err(BurstError::OutOfRange {
                what: "average shapes",
                why: "bursts carry no profile: set Config::keep_profile".to_owned(),
            });
        };
        let g = groups
            .entry(b.n_samples)
            .or_insert_with(|| (0, vec![0.0; p.len()], b.duration_seconds()));
        g.0 += 1;
        for (acc, v) in g.1.iter_mut().zip(p) {
            *acc += v;
        }
    }
    Ok(groups
        .into_iter()
        .filter(|(_, g)| g.0 >= min_count.max(1))
        .map(|(n_samples, (count, sum, duration_seconds))| AverageShape {
            n_samples,
            duration_seconds,
            count,
            mean: sum.into_iter().map(|s| s / count as f64).collect(),
        })
        .collect())
}

/// Collapse error of the shapes rescaled as V(t|T)/T^(γ−1) on `points`
/// values of t/T: Σ_j variance across shapes / Σ_j (mean across shapes)²,
/// 0 for a perfect collapse. Needs at least two shapes and `points >= 2`.
pub fn collapse_error(
    shapes: &[AverageShape],
    gamma: f64,
    points: usize,
) -> Result<f64, BurstError> {
    if shapes.len() < 2 || points < 2 || shapes.iter().any(|s| s.mean.is_empty()) {
        return Err(BurstError::OutOfRange {
            what: "shape collapse",
            why: "needs at least two non-empty shapes and two points".to_owned(),
        });
    }
    if !gamma.is_finite() {
        return Err(BurstError::NonFinite {
            what: "collapse exponent",
            value: gamma,
        });
    }
    let scaled: Vec<Vec<f64>> = shapes
        .iter()
        .map(|s| {
            let f = s.duration_seconds.powf(gamma - 1.0);
            s.resample(points).into_iter().map(|v| v / f).collect()
        })
        .collect();
    let m = scaled.len() as f64;
    let (mut var, mut mean2) = (0.0, 0.0);
    for j in 0..points {
        let mean = scaled.iter().map(|s| s[j]).sum::<f64>() / m;
        var += scaled.iter().map(|s| (s[j] - mean).powi(2)).sum::<f64>() / m;
        mean2 += mean * mean;
    }
    Ok(var / mean2)
}

/// The γ in `[lo, hi]` (scanned on `steps + 1` equally spaced values) with
/// the smallest [`collapse_error`], and that error.
pub fn fit_shape_collapse(
    shapes: &[AverageShape],
    lo: f64,
    hi: f64,
    steps: usize,
    points: usize,
) -> Result<(f64, f64), BurstError> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi && steps >= 1) {
        return Err(BurstError::OutOfRange {
            what: "collapse scan",
            why: format!("needs finite lo < hi and steps >= 1, got [{lo}, {hi}], {steps}"),
        });
    }
    let mut best = (lo, f64::INFINITY);
    for i in 0..=steps {
        let g = lo + (hi - lo) * i as f64 / steps as f64;
        let e = collapse_error(shapes, g, points)?;
        if e < best.1 {
            best = (g, e);
        }
    }
    Ok(best)
}
