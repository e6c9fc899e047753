//! The continuous power law fitted to a tail in which some values are
//! right-censored: known only to exceed what was seen.
//!
//! Waiting times of finite records are the usual case: each record ends in
//! a wait that was still running, and dropping those waits (the longest,
//! often) makes a fitted tail too steep. With `d` values seen whole,
//! `x_i ≥ xmin`, and censored values `c_k ≥ xmin`, the likelihood of
//! `p(x) = (α − 1)/xmin · (x/xmin)^−α` is
//! `Π p(x_i) · Π S(c_k)` with `S(c) = (c/xmin)^(1−α)`, and its maximum has a
//! closed form (the censored analogue of CSN eq. 3.1):
//!
//! `α̂ = 1 + d / (Σ ln(x_i/xmin) + Σ ln(c_k/xmin))`,
//!
//! with standard error `(α̂ − 1)/√d` from the Fisher information: a
//! censored value adds to the exposure, not to the count. A censored value
//! below `xmin` says nothing about the tail and is left out (it may or may
//! not have reached it).
//!
//! The distance of the fit to the data is the Kolmogorov–Smirnov distance
//! between its `S(x | x ≥ xmin)` and the Kaplan–Meier estimate
//! ([`Survival`]) of the tail's values, completed and censored, taken on
//! both sides of every step and at the longest censored value.
//! [`fit_censored`] takes `xmin` from the caller; [`fit_censored_scan`]
//! chooses it as CSN do (§3.3), the xmin of the smallest distance among the
//! completed values that leave at least `min_tail` of them above.
//! [`bootstrap_censored_p`] is CSN's semi-parametric bootstrap (§4.1) with
//! the censoring drawn too: each synthetic value comes from the fitted law
//! (with the tail's share of the data) or the values seen whole below xmin,
//! and is censored at a time drawn from the censoring distribution that the
//! data show, the Kaplan–Meier estimate with the roles swapped (censored
//! values as the events; the "reverse" Kaplan–Meier), whose mass beyond the
//! largest censoring time means "not censored".
//! [`compare_censored`] tests the censored fit against the alternatives of
//! [`compare_with`](crate::compare_with), each fitted with the censored
//! values through its survival function.
//!
//! ```
//! use saltation_powerlaw::censored::fit_censored;
//! // values seen whole, and two censored at 40 and 90
//! let seen = [1.0, 1.3, 1.8, 2.5, 4.0, 7.0, 12.0, 30.0];
//! let with = fit_censored(&seen, &[40.0, 90.0], 1.0).unwrap();
//! let without = fit_censored(&seen, &[], 1.0).unwrap();
//! assert_eq!((with.completed, with.censored), (8, 2));
//! assert!(with.alpha < without.alpha); // the censored tail is heavier
//! ```

use rand::RngExt;
use rayon::prelude::*;

use crate::compare::{PowerLawSide, compare_tail};
use crate::fit::validate_sample;
use crate::survival::Survival;
use crate::{
    Alternative, Bootstrap, BootstrapOptions, CompareOptions, Comparison, FitError, Law, PowerLaw,
    stream,
};

/// A continuous power law fitted above a given `xmin` to values seen whole
/// and right-censored ones ([`fit_censored`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CensoredFit {
    /// The lower end of the tail, as given.
    pub xmin: f64,
    /// The density exponent α of `p(x) ∝ x^−α`.
    pub alpha: f64,
    /// Its standard error, `(α − 1)/√completed`.
    pub sigma: f64,
    /// Values seen whole in the tail (≥ xmin).
    pub completed: usize,
    /// Censored values in the tail (≥ xmin).
    pub censored: usize,
    /// The log-likelihood at α.
    pub loglik: f64,
    /// The Kolmogorov–Smirnov distance between the fitted `S(x | x ≥
    /// xmin)` and the Kaplan–Meier estimate of the tail.
    pub ks: f64,
}

/// The maximum-likelihood power law above `xmin` of `completed` values and
/// right-censored `censored` ones (see the [module](self) documentation).
/// A value that is not finite or not positive, an `xmin` that is not, no
/// value seen whole at or above `xmin`, or a tail with no spread above it
/// (every value equal to `xmin`) is an error.
///
/// ```
/// use saltation_powerlaw::censored::fit_censored;
/// use saltation_powerlaw::FitError;
/// assert!(matches!(fit_censored(&[2.0, f64::NAN], &[], 1.0), Err(FitError::NonFinite { .. })));
/// assert!(matches!(fit_censored(&[0.5], &[9.0], 1.0), Err(FitError::TailTooSmall { .. })));
/// ```
pub fn fit_censored(
    completed: &[f64],
    censored: &[f64],
    xmin: f64,
) -> Result<CensoredFit, FitError> {
    validate(completed, censored)?;
    fit_checked(completed, censored, xmin)
}

/// The continuous law's checks of the values, with indices counting the
/// completed values first.
fn validate(completed: &[f64], censored: &[f64]) -> Result<(), FitError> {
    validate_sample(&[completed, censored].concat(), Law::Continuous)
}

/// [`fit_censored`] on values already checked by [`validate`].
fn fit_checked(completed: &[f64], censored: &[f64], xmin: f64) -> Result<CensoredFit, FitError> {
    if !(xmin.is_finite() && xmin > 0.0) {
        return Err(FitError::InvalidOption(format!(
            "xmin = {xmin} must be finite and positive"
        )));
    }
    let above = |v: &[f64]| -> Vec<f64> { v.iter().copied().filter(|&x| x >= xmin).collect() };
    let km = Survival::kaplan_meier(&above(completed), &above(censored))?;
    fit_on_steps(completed, censored, xmin, &km, 0)
}

/// The fit above `xmin`, whose Kaplan–Meier steps are those of `km` from
/// index `from` on: `km` is either the tail's own curve (`from` = 0) or the
/// curve of all the values with `xmin = km.time[from]`. The two give the
/// same steps (a value below xmin is never at risk at a step above it), so
/// the scan builds one curve for all its candidates.
fn fit_on_steps(
    completed: &[f64],
    censored: &[f64],
    xmin: f64,
    km: &Survival,
    from: usize,
) -> Result<CensoredFit, FitError> {
    let tail = |v: &[f64]| -> (usize, f64) {
        v.iter()
            .filter(|&&x| x >= xmin)
            .fold((0, 0.0), |(n, s), &x| (n + 1, s + (x / xmin).ln()))
    };
    let (d, seen_logs) = tail(completed);
    let (c, censored_logs) = tail(censored);
    if d == 0 {
        return Err(FitError::TailTooSmall {
            ntail: 0,
            min_tail: 1,
        });
    }
    let exposure = seen_logs + censored_logs;
    if exposure <= 0.0 {
        return Err(FitError::AllEqual {
            n: d + c,
            value: xmin,
        });
    }
    let alpha = 1.0 + d as f64 / exposure;
    let loglik =
        d as f64 * ((alpha - 1.0) / xmin).ln() - alpha * seen_logs + (1.0 - alpha) * censored_logs;
    Ok(CensoredFit {
        xmin,
        alpha,
        sigma: (alpha - 1.0) / (d as f64).sqrt(),
        completed: d,
        censored: c,
        loglik,
        ks: ks_to_steps(km, from, xmin, alpha),
    })
}

/// [`fit_censored`] with `xmin` chosen by the smallest Kolmogorov–Smirnov
/// distance to the Kaplan–Meier estimate, among the distinct completed
/// values that leave at least `min_tail` completed values at or above them
/// (see the [module](self) documentation). Fewer completed values than
/// `min_tail` (or `min_tail` = 0) is an error.
///
/// ```
/// use saltation_powerlaw::censored::fit_censored_scan;
/// // a power law of α = 2.5 above 1 (its quantiles) under a uniform body
/// // below, and two censored values in the tail
/// let mut seen: Vec<f64> = (0..400)
///     .map(|i| (1.0 - (i as f64 + 0.5) / 400.0).powf(-1.0 / 1.5))
///     .collect();
/// seen.extend((1..100).map(|i| i as f64 / 100.0));
/// let f = fit_censored_scan(&seen, &[30.0, 60.0], 10).unwrap();
/// assert!((f.xmin - 1.0).abs() < 0.2 && (f.alpha - 2.5).abs() < 0.2, "{f:?}");
/// ```
pub fn fit_censored_scan(
    completed: &[f64],
    censored: &[f64],
    min_tail: usize,
) -> Result<CensoredFit, FitError> {
    if min_tail == 0 {
        return Err(FitError::InvalidOption(
            "min_tail must be at least 1".to_owned(),
        ));
    }
    // Checked once here, not at every candidate.
    validate(completed, censored)?;
    let mut candidates = completed.to_vec();
    candidates.sort_by(f64::total_cmp);
    if candidates.len() < min_tail {
        return Err(FitError::TailTooSmall {
            ntail: candidates.len(),
            min_tail,
        });
    }
    // The values seen whole at or above candidates[k] are those from k on.
    candidates.truncate(candidates.len() - min_tail + 1);
    candidates.dedup();
    // One curve of all the values: its steps are the distinct completed
    // values, the candidates first among them.
    let km = Survival::kaplan_meier(completed, censored)?;
    let mut best: Option<CensoredFit> = None;
    for (from, &xmin) in candidates.iter().enumerate() {
        debug_assert_eq!(km.time[from].to_bits(), xmin.to_bits());
        let f = match fit_on_steps(completed, censored, xmin, &km, from) {
            Ok(f) => f,
            Err(FitError::AllEqual { .. }) => continue,
            Err(e) => return Err(e),
        };
        if best.is_none_or(|b| f.ks < b.ks) {
            best = Some(f);
        }
    }
    best.ok_or(FitError::AllEqual {
        n: completed.len(),
        value: candidates[0],
    })
}

/// The bootstrap goodness-of-fit p-value of a censored fit (see the
/// [module](self) documentation): `reps` synthetic data sets of the size of
/// the data, each refitted above the same xmin (`scan_min_tail` `None`) or
/// with the xmin scan of [`fit_censored_scan`] (`Some(min_tail)`, as the
/// fit was made); p is the fraction whose distance to their Kaplan–Meier
/// curve is at least the fit's. Replicate i uses `stream(seed, i)`:
/// parallel and bit-identical for any thread count.
///
/// ```
/// use saltation_powerlaw::censored::{bootstrap_censored_p, fit_censored};
/// use saltation_powerlaw::BootstrapOptions;
/// let seen: Vec<f64> = (0..300).map(|i| (1.0 - (i as f64 + 0.5) / 300.0).powf(-1.0 / 1.5)).collect();
/// let f = fit_censored(&seen, &[20.0, 50.0], 1.0).unwrap();
/// let b = bootstrap_censored_p(&seen, &[20.0, 50.0], &f, None, &BootstrapOptions { reps: 20, seed: 3 }).unwrap();
/// assert!(b.fitted > 0 && b.p >= 0.0 && b.p <= 1.0);
/// ```
pub fn bootstrap_censored_p(
    completed: &[f64],
    censored: &[f64],
    fit: &CensoredFit,
    scan_min_tail: Option<usize>,
    boot: &BootstrapOptions,
) -> Result<Bootstrap, FitError> {
    if boot.reps == 0 {
        return Err(FitError::InvalidOption(
            "bootstrap reps must be at least 1".to_owned(),
        ));
    }
    let law = PowerLaw::new(Law::Continuous, fit.alpha, fit.xmin, None)?;
    let n = completed.len() + censored.len();
    let p_tail = (fit.completed + fit.censored) as f64 / n as f64;
    let mut body: Vec<f64> = completed
        .iter()
        .copied()
        .filter(|&x| x < fit.xmin)
        .collect();
    body.sort_unstable_by(f64::total_cmp);
    // The censoring distribution: the reverse Kaplan–Meier steps, as the
    // censoring times and their probabilities (the rest: not censored).
    let reverse = Survival::kaplan_meier(censored, completed)?;
    let mut level = 1.0;
    let cuts: Vec<(f64, f64)> = reverse
        .time
        .iter()
        .zip(&reverse.survival)
        .map(|(&t, &v)| {
            let mass = level - v;
            level = v;
            (t, mass)
        })
        .collect();
    let results: Vec<Option<bool>> = (0..boot.reps)
        .into_par_iter()
        .map_init(
            || (Vec::with_capacity(n), Vec::with_capacity(n)),
            |(seen, cut), rep| {
                let mut rng = stream(boot.seed, rep as u64);
                seen.clear();
                cut.clear();
                for _ in 0..n {
                    let x = if body.is_empty() || rng.random::<f64>() < p_tail {
                        law.sample(&mut rng)
                    } else {
                        body[rng.random_range(0..body.len())]
                    };
                    let mut u: f64 = rng.random();
                    let c = cuts
                        .iter()
                        .find(|&&(_, m)| {
                            u -= m;
                            u < 0.0
                        })
                        .map_or(f64::INFINITY, |&(t, _)| t);
                    if x <= c {
                        seen.push(x);
                    } else {
                        cut.push(c);
                    }
                }
                let refit = match scan_min_tail {
                    Some(m) => fit_censored_scan(seen, cut, m),
                    None => fit_censored(seen, cut, fit.xmin),
                };
                refit.ok().map(|f| f.ks >= fit.ks)
            },
        )
        .collect();
    Bootstrap::tally(&results)
}

/// The likelihood-ratio test of a censored power-law fit against an
/// alternative (CSN §5 with censoring): the alternative is fitted by
/// maximum likelihood to the same tail, each censored value `y` entering
/// through its survival function `S(y | x ≥ xmin)` as in the power law's
/// fit, and Vuong's statistic is taken over the per-value log-likelihood
/// ratios of all the tail's values, seen whole (densities) and censored
/// (survival functions); `n` counts both. For the power law with cutoff,
/// which nests the power law, `r` is the raw ratio and `p` the chi-square
/// (1 dof) p-value, as in [`compare_with`](crate::compare_with). Options and
/// bounds are those of the uncensored test (the bounds follow the tail's
/// values of both kinds). Fewer than two values seen whole in the tail is
/// an error.
///
/// The test assumes, as the fit does, that where a value was censored
/// says nothing about the value (a record stopped by the clock).
///
/// ```
/// use saltation_powerlaw::censored::{compare_censored, fit_censored};
/// use saltation_powerlaw::{Alternative, CompareOptions};
/// // exponential waits of mean 10 above 1, the longest three censored
/// let waits: Vec<f64> = (0..300).map(|i| 1.0 - 10.0 * (1.0 - (i as f64 + 0.5) / 300.0).ln()).collect();
/// let (seen, cut) = waits.split_at(297);
/// let f = fit_censored(seen, cut, 1.0).unwrap();
/// let c = compare_censored(seen, cut, &f, Alternative::Exponential, &CompareOptions::default()).unwrap();
/// assert!(c.r < 0.0 && c.p < 0.01); // the exponential wins, significantly
/// ```
pub fn compare_censored(
    completed: &[f64],
    censored: &[f64],
    fit: &CensoredFit,
    alt: Alternative,
    opts: &CompareOptions,
) -> Result<Comparison, FitError> {
    validate(completed, censored)?;
    let xmin = fit.xmin;
    let above = |v: &[f64]| -> Vec<f64> { v.iter().copied().filter(|&x| x >= xmin).collect() };
    let (tail, mut cut) = (above(completed), above(censored));
    cut.sort_by(f64::total_cmp);
    let ln_c = ((fit.alpha - 1.0) / xmin).ln();
    let pl = PowerLawSide {
        alpha: fit.alpha,
        seen: tail
            .iter()
            .map(|&x| ln_c - fit.alpha * (x / xmin).ln())
            .collect(),
        cut: cut
            .iter()
            .map(|&y| (1.0 - fit.alpha) * (y / xmin).ln())
            .collect(),
    };
    compare_tail(&tail, &cut, xmin, &pl, false, alt, opts)
}

/// The Kolmogorov–Smirnov distance between `(x/xmin)^(1−α)` and the
/// Kaplan–Meier estimate of the values at or above `xmin`, whose steps are
/// `km`'s from `from` on (see [`fit_on_steps`]): S restarts at 1 there and
/// takes the same products as the tail's own curve, bit for bit.
fn ks_to_steps(km: &Survival, from: usize, xmin: f64, alpha: f64) -> f64 {
    let model = |x: f64| (x / xmin).powf(1.0 - alpha);
    let mut d = 0.0_f64;
    let (mut before, mut value) = (1.0, 1.0_f64);
    for j in from..km.time.len() {
        value *= 1.0 - km.events[j] as f64 / km.at_risk[j] as f64;
        let m = model(km.time[j]);
        d = d.max((before - m).abs()).max((value - m).abs());
        before = value;
    }
    // The longest censored value of the tail (none if it is below xmin).
    if km.longest_censored >= xmin && km.longest_censored > km.time.last().copied().unwrap_or(xmin)
    {
        d = d.max((before - model(km.longest_censored)).abs());
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn without_censoring_it_is_the_fixed_xmin_fit() {
        let sample: Vec<f64> = (0..500)
            .map(|i| (1.0 - (i as f64 + 0.5) / 500.0).powf(-1.0 / 1.5))
            .collect();
        let plain = crate::fit(&sample, &crate::FitOptions::continuous().with_xmin(1.0)).unwrap();
        let c = fit_censored(&sample, &[], 1.0).unwrap();
        assert!((c.alpha - plain.dist.alpha).abs() < 1e-12);
        assert!((c.sigma - plain.sigma).abs() < 1e-12);
        assert!((c.loglik - plain.loglik).abs() < 1e-9 * plain.loglik.abs());
        // With nothing censored the Kaplan–Meier curve is the empirical
        // CCDF, and the distance is the plain fit's two-sided KS distance.
        assert!(
            (c.ks - plain.ks).abs() < 1e-12,
            "{} against {}",
            c.ks,
            plain.ks
        );
    }

    #[test]
    fn the_exponent_is_recovered_under_censoring_and_dropping_the_censored_steepens_it() {
        // Power-law waits (α = 1.7, xmin = 1), each watched for a random
        // span: those longer than their span are censored at it.
        let (seen, cut) = censored_sample(4, 20_000, 1.7, false);
        let with = fit_censored(&seen, &cut, 1.0).unwrap();
        let without = fit_censored(&seen, &[], 1.0).unwrap();
        assert!(with.censored > 1000, "{with:?}");
        assert!((with.alpha - 1.7).abs() < 3.0 * with.sigma, "{with:?}");
        assert!(without.alpha > 1.7 + 10.0 * without.sigma, "{without:?}");
    }

    #[test]
    fn the_scan_finds_the_tail_and_its_distance_is_small_when_the_law_holds() {
        // Power-law waits (α = 1.7) above 5 under a uniform body below it,
        // censored by random spans as above.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(8);
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        for _ in 0..4000 {
            let x = if rng.random::<f64>() < 0.5 {
                5.0 * rng.random::<f64>()
            } else {
                5.0 * (1.0 - rng.random::<f64>()).powf(-1.0 / 0.7)
            };
            let span = 5.0 + 500.0 * rng.random::<f64>();
            if x > span {
                cut.push(span);
            } else {
                seen.push(x);
            }
        }
        let f = fit_censored_scan(&seen, &cut, 50).unwrap();
        assert!((f.xmin - 5.0).abs() < 1.5, "{f:?}");
        assert!((f.alpha - 1.7).abs() < 3.0 * f.sigma, "{f:?}");
        assert!(f.ks < 0.03, "{f:?}");
        // The same data fitted from the bottom of the body: far worse.
        let low = fit_censored(&seen, &cut, 0.5).unwrap();
        assert!(low.ks > 3.0 * f.ks, "{low:?}");
    }

    /// `n` power-law values (α, xmin = 1), or with `log` their transform
    /// 1 + 20 ln x (exponential, not a power law), each censored at a span
    /// uniform in (1, 101) when longer.
    fn censored_sample(seed: u64, n: usize, alpha: f64, log: bool) -> (Vec<f64>, Vec<f64>) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        for _ in 0..n {
            let mut x = (1.0 - rng.random::<f64>()).powf(-1.0 / (alpha - 1.0));
            if log {
                x = 1.0 + 20.0 * x.ln();
            }
            let span = 1.0 + 100.0 * rng.random::<f64>();
            if x > span {
                cut.push(span);
            } else {
                seen.push(x);
            }
        }
        (seen, cut)
    }

    #[test]
    fn without_censored_values_the_comparisons_are_the_uncensored_ones() {
        let (seen, _) = censored_sample(21, 800, 2.3, false);
        let xmin = 1.5;
        let cf = fit_censored(&seen, &[], xmin).unwrap();
        let plain = crate::fit(&seen, &crate::FitOptions::continuous().with_xmin(xmin)).unwrap();
        approx::assert_relative_eq!(cf.alpha, plain.dist.alpha, max_relative = 1e-12);
        for alt in Alternative::ALL {
            let c = compare_censored(&seen, &[], &cf, alt, &CompareOptions::default()).unwrap();
            let u = crate::compare(&seen, &plain, alt).unwrap();
            assert_eq!(c.at_bound, u.at_bound, "{alt:?}");
            for (a, b) in [(c.r, u.r), (c.p, u.p), (c.loglik, u.loglik)] {
                approx::assert_relative_eq!(a, b, max_relative = 1e-6, epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn censored_exponential_waits_are_told_from_a_power_law_and_their_rate_is_recovered() {
        // Exponential waits of rate 0.05 above 1, censored at uniform
        // times in [1, 101]: a quarter of them are cut.
        let (seen, cut) = censored_sample(5, 3000, 2.0, true);
        assert!(cut.len() > 500, "{} censored", cut.len());
        let opts = CompareOptions::default();
        let f = fit_censored(&seen, &cut, 1.0).unwrap();
        let c = compare_censored(&seen, &cut, &f, Alternative::Exponential, &opts).unwrap();
        assert!(c.r < -3.0 && c.p < 1e-3, "{c:?}");
        approx::assert_relative_eq!(c.params[0].1, 0.05, max_relative = 0.06);
        // Their rate from the values seen whole alone is biased high: the
        // long waits are the ones cut.
        let drop = fit_censored(&seen, &[], 1.0).unwrap();
        let d = compare_censored(&seen, &[], &drop, Alternative::Exponential, &opts).unwrap();
        assert!(d.params[0].1 > 1.3 * 0.05, "{d:?}");
        // Power-law waits under the same censoring: the power law wins.
        let (seen, cut) = censored_sample(6, 3000, 2.0, false);
        let f = fit_censored(&seen, &cut, 1.0).unwrap();
        let c = compare_censored(&seen, &cut, &f, Alternative::Exponential, &opts).unwrap();
        assert!(c.r > 3.0 && c.p < 1e-3, "{c:?}");
    }

    #[test]
    fn a_censored_lognormal_is_recovered_and_preferred() {
        // ln x ~ N(1, 0.8²) above xmin = e^-0.6 (2σ below the median),
        // censored at uniform times in [xmin, 30].
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let (mu, sigma, xmin) = (1.0, 0.8, (-0.6_f64).exp());
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        while seen.len() + cut.len() < 4000 {
            let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random());
            let z = (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos();
            let x = (mu + sigma * z).exp();
            if x < xmin {
                continue;
            }
            let span = xmin + (30.0 - xmin) * rng.random::<f64>();
            if x > span {
                cut.push(span)
            } else {
                seen.push(x)
            }
        }
        let f = fit_censored(&seen, &cut, xmin).unwrap();
        let opts = CompareOptions::default();
        let c = compare_censored(&seen, &cut, &f, Alternative::Lognormal, &opts).unwrap();
        assert!(!c.at_bound && c.r < -3.0, "{c:?}");
        approx::assert_relative_eq!(c.params[0].1, mu, epsilon = 0.08);
        approx::assert_relative_eq!(c.params[1].1, sigma, epsilon = 0.06);
    }

    #[test]
    fn the_censored_bootstrap_keeps_a_power_law_and_rejects_what_is_not() {
        let boot = BootstrapOptions { reps: 100, seed: 1 };
        let (seen, cut) = censored_sample(5, 600, 1.8, false);
        let f = fit_censored(&seen, &cut, 1.0).unwrap();
        let b = bootstrap_censored_p(&seen, &cut, &f, None, &boot).unwrap();
        assert!(b.p > 0.1 && b.failed == 0, "{b:?} {f:?}");
        // The logarithm of a power law above 1 is exponential: not a power law.
        let (seen, cut) = censored_sample(5, 600, 1.8, true);
        let f = fit_censored(&seen, &cut, 1.0).unwrap();
        let b = bootstrap_censored_p(&seen, &cut, &f, None, &boot).unwrap();
        assert!(b.p < 0.05, "{b:?} {f:?}");
    }

    #[test]
    fn the_censored_bootstrap_does_not_depend_on_the_thread_count() {
        let (seen, cut) = censored_sample(6, 300, 2.0, false);
        let f = fit_censored_scan(&seen, &cut, 20).unwrap();
        let boot = BootstrapOptions { reps: 16, seed: 9 };
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| bootstrap_censored_p(&seen, &cut, &f, Some(20), &boot).unwrap())
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn the_scan_on_one_curve_gives_the_bits_of_a_fit_at_each_candidate() {
        // Ties among the completed values, censored values tied with them,
        // one below every candidate and the longest beyond every completed.
        let (mut seen, mut cut) = censored_sample(11, 300, 2.2, false);
        seen.extend([seen[3], seen[3], seen[40]]);
        cut.extend([seen[3], seen[0] * 0.5, 1e6]);
        let min_tail = 5;
        let scan = fit_censored_scan(&seen, &cut, min_tail).unwrap();
        let mut xs = seen.clone();
        xs.sort_by(f64::total_cmp);
        xs.truncate(xs.len() - min_tail + 1);
        xs.dedup();
        let brute = xs
            .iter()
            .map(|&x| fit_censored(&seen, &cut, x).unwrap())
            .reduce(|b, f| if f.ks < b.ks { f } else { b })
            .unwrap();
        assert_eq!(scan, brute);
        for &x in xs.iter().step_by(37) {
            let one = fit_censored(&seen, &cut, x).unwrap();
            let km = Survival::kaplan_meier(&seen, &cut).unwrap();
            let from = km.time.partition_point(|&t| t < x);
            let on_steps = fit_on_steps(&seen, &cut, x, &km, from).unwrap();
            assert_eq!(one.ks.to_bits(), on_steps.ks.to_bits(), "xmin {x}");
        }
    }

    #[test]
    fn censored_values_below_xmin_are_left_out() {
        let seen = [2.0, 3.0, 5.0, 8.0];
        let a = fit_censored(&seen, &[1.5], 2.0).unwrap();
        let b = fit_censored(&seen, &[], 2.0).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn a_tail_with_no_spread_is_an_error_not_an_infinite_exponent() {
        assert!(matches!(
            fit_censored(&[1.0, 1.0], &[1.0], 1.0),
            Err(FitError::AllEqual { .. })
        ));
        assert!(matches!(
            fit_censored(&[1.0], &[], 0.0),
            Err(FitError::InvalidOption(_))
        ));
    }
}
