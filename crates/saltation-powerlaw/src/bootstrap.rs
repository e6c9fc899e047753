//! Random generation from fitted laws and the semi-parametric bootstrap.

use rand::{Rng, RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::fit::validate_sample;
use crate::special::expm1_over_x;
use crate::{Fit, FitError, FitOptions, Fitter, Law, PowerLaw};

/// SplitMix64 finaliser: decorrelates consecutive seeds.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The random stream of item `index` under `seed`: independent of the
/// order in which items are processed and of the thread count.
pub fn stream(seed: u64, index: u64) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(splitmix64(seed ^ splitmix64(index.wrapping_add(0x5EED))))
}

/// A uniform draw in (0, 1].
fn open_unit<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    1.0 - rng.random::<f64>()
}

impl PowerLaw {
    /// A checked power law: α > 1 unless `xmax` is given, `0 < xmin < xmax`,
    /// integer ends for the discrete law.
    pub fn new(law: Law, alpha: f64, xmin: f64, xmax: Option<f64>) -> Result<Self, FitError> {
        if !alpha.is_finite() || (xmax.is_none() && alpha <= 1.0) {
            return Err(FitError::InvalidOption(format!(
                "alpha = {alpha} must be finite and > 1 (or any finite value with xmax)"
            )));
        }
        let opts = FitOptions {
            law,
            xmin: Some(xmin),
            xmax,
            ..FitOptions::continuous()
        };
        opts.validate()?;
        Ok(Self {
            law,
            alpha,
            xmin,
            xmax,
        })
    }

    /// One draw from the law (exact for the discrete law: inversion of the
    /// survival function by bisection on the integers, with the Hurwitz
    /// zeta in log space). Discrete draws beyond 2^53, where integers are
    /// no longer representable, return the continuous approximation.
    ///
    /// ```
    /// use saltation_powerlaw::{Law, PowerLaw, stream};
    /// let law = PowerLaw::new(Law::Discrete, 2.5, 1.0, None).unwrap();
    /// let mut rng = stream(42, 0);
    /// let x = law.sample(&mut rng);
    /// assert!(x >= 1.0 && x.fract() == 0.0);
    /// ```
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let u = open_unit(rng);
        match self.law {
            Law::Continuous => self.continuous_quantile(u),
            Law::Discrete => self.discrete_quantile(u),
        }
    }

    /// The continuous `x` with survival `u`.
    fn continuous_quantile(&self, u: f64) -> f64 {
        let beta = self.alpha - 1.0;
        match self.xmax {
            None => self.xmin * (-u.ln() / beta).exp(),
            Some(xmax) => {
                // t = -ln(1 - v (1 - e^{-βT})) / β with v = 1 - u.
                let big_t = (xmax / self.xmin).ln();
                let v = 1.0 - u;
                let x = beta * big_t;
                let em = -x * expm1_over_x(-x); // expm1(-x) = -(1 - e^{-x})
                let t = if x.abs() < 1e-12 {
                    v * big_t
                } else {
                    -(v * em).ln_1p() / beta
                };
                (self.xmin * t.exp()).clamp(self.xmin, xmax)
            }
        }
    }

    /// The integer `k` with `S(k+1) < u <= S(k)`, `S(k) = P(X >= k)`.
    fn discrete_quantile(&self, u: f64) -> f64 {
        const LIMIT: f64 = 9_007_199_254_740_992.0; // 2^53
        let ln_u = u.ln();
        let ln_z0 = self.ln_z_from(self.xmin);
        let top = self.xmax.unwrap_or(f64::INFINITY);
        let ln_s = |k: f64| {
            if k > top {
                f64::NEG_INFINITY
            } else {
                self.ln_z_from(k) - ln_z0
            }
        };
        let mut guess = if self.xmax.is_none() {
            ((self.xmin - 0.5) * (-ln_u / (self.alpha - 1.0)).exp() + 0.5).floor()
        } else {
            self.xmin
        };
        if guess.is_nan() || guess >= LIMIT {
            return guess.min(f64::MAX);
        }
        guess = guess.clamp(self.xmin, top.min(LIMIT));
        let mut lo = guess;
        while lo > self.xmin && ln_s(lo) < ln_u {
            lo = (self.xmin + ((lo - self.xmin) * 0.5).floor()).max(self.xmin);
        }
        let mut step = 1.0;
        let mut hi = lo + step;
        while ln_s(hi) >= ln_u {
            lo = hi;
            step *= 2.0;
            hi = lo + step;
            if hi > LIMIT {
                return hi;
            }
        }
        while hi - lo > 1.0 {
            let mid = (0.5 * (lo + hi)).floor();
            if ln_s(mid) >= ln_u {
                lo = mid
            } else {
                hi = mid
            }
        }
        lo
    }
}

/// Settings of the bootstrap goodness-of-fit test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BootstrapOptions {
    /// Number of synthetic data sets (CSN: 2500 for p to ±0.01).
    pub reps: usize,
    /// Seed; replicate `i` uses the stream `stream(seed, i)`.
    pub seed: u64,
}

/// The result of the bootstrap goodness-of-fit test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bootstrap {
    /// The fraction of successful replicates whose KS distance is at least
    /// the observed one. Small p (CSN: below 0.1) rules the power law out.
    pub p: f64,
    /// Replicates whose distance was at least the observed one.
    pub exceed: usize,
    /// Replicates that could be refitted (the denominator of `p`).
    pub fitted: usize,
    /// Replicates whose refit failed (e.g. too few distinct values); they
    /// are left out of `p`.
    pub failed: usize,
}

/// The semi-parametric bootstrap p-value of CSN §4.1: each synthetic data
/// set has the size of the sample (values above `xmax` left out); each value
/// is, with probability `ntail / n`, drawn from the fitted law, otherwise
/// resampled uniformly from the values below xmin; it is then refitted with
/// the same `options`, including the xmin scan unless xmin was fixed.
///
/// Parallel (rayon) and bit-identical for any thread count.
///
/// ```
/// use saltation_powerlaw::{bootstrap_p, fit, BootstrapOptions, FitOptions};
/// let sample: Vec<f64> = (0..300).map(|i| (1.0 - (i as f64 + 0.5) / 300.0).powf(-1.0 / 1.5)).collect();
/// let opts = FitOptions::continuous();
/// let f = fit(&sample, &opts).unwrap();
/// let b = bootstrap_p(&sample, &f, &opts, &BootstrapOptions { reps: 20, seed: 7 }).unwrap();
/// assert!(b.p >= 0.0 && b.p <= 1.0);
/// ```
pub fn bootstrap_p(
    sample: &[f64],
    fit: &Fit,
    options: &FitOptions,
    boot: &BootstrapOptions,
) -> Result<Bootstrap, FitError> {
    if boot.reps == 0 {
        return Err(FitError::InvalidOption(
            "bootstrap reps must be at least 1".to_owned(),
        ));
    }
    validate_sample(sample, options.law)?;
    let dist = fit.dist;
    let mut body: Vec<f64> = sample.iter().copied().filter(|&x| x < dist.xmin).collect();
    body.sort_unstable_by(f64::total_cmp);
    let n = sample
        .iter()
        .filter(|&&x| dist.xmax.is_none_or(|m| x <= m))
        .count();
    let p_tail = fit.ntail as f64 / n as f64;
    let observed = fit.ks;
    let results: Vec<Option<bool>> = (0..boot.reps)
        .into_par_iter()
        .map_init(
            || (Fitter::new(), Vec::with_capacity(n)),
            |(fitter, buf), rep| {
                let mut rng = stream(boot.seed, rep as u64);
                buf.clear();
                for _ in 0..n {
                    let u: f64 = rng.random();
                    if body.is_empty() || u < p_tail {
                        buf.push(dist.sample(&mut rng));
                    } else {
                        buf.push(body[rng.random_range(0..body.len())]);
                    }
                }
                fitter.fit(buf, options).ok().map(|f| f.ks >= observed)
            },
        )
        .collect();
    Bootstrap::tally(&results)
}

impl Bootstrap {
    /// The p-value of the replicates' outcomes: `Some(true)` for a distance
    /// at least the observed one, `None` for a refit that failed.
    pub(crate) fn tally(results: &[Option<bool>]) -> Result<Bootstrap, FitError> {
        let exceed = results.iter().filter(|r| **r == Some(true)).count();
        let failed = results.iter().filter(|r| r.is_none()).count();
        let fitted = results.len() - failed;
        if fitted == 0 {
            return Err(FitError::NoEstimate(
                "no bootstrap replicate could be refitted".to_owned(),
            ));
        }
        Ok(Bootstrap {
            p: exceed as f64 / fitted as f64,
            exceed,
            fitted,
            failed,
        })
    }
}
