//! Maximum-likelihood power-law fits and the xmin scan.

use crate::FitError;
use crate::special::{expm1_over_x, ln_power_sum};

/// Which power law: on the positive reals or on the integers `>= 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Law {
    /// Density `p(x) ∝ x^-α` for `x >= xmin > 0` (real values).
    Continuous,
    /// Mass `P(X = k) = k^-α / ζ(α, xmin)` for integers `k >= xmin >= 1`.
    Discrete,
}

/// How the Kolmogorov–Smirnov distance is measured on the tail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum KsConvention {
    /// The supremum of `|F_model - F_empirical|` over both ends of every
    /// step of the empirical CDF (the textbook distance). On tied data this
    /// is the only convention that does not depend on how ties are ordered.
    /// For the discrete law both CDFs are compared just below and at each
    /// distinct value `u`: `|P(X<u) - #(x<u)/n|` and `|P(X<=u) - #(x<=u)/n|`.
    #[default]
    TwoSided,
    /// The convention of Clauset's reference code and of the C library
    /// plfit: continuous `max_i |F(x_i) - i/n|` over the sorted tail,
    /// `i = 0..n-1`; discrete `max_u |P(X<u) - #(x<u)/n|` over distinct
    /// values. Use it to reproduce those tools' distances exactly.
    Clauset,
}

/// What to fit and how to choose xmin.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Continuous or discrete law.
    pub law: Law,
    /// A fixed lower cutoff; `None` (the default) selects it by minimising
    /// the KS distance over every distinct value of the sample.
    pub xmin: Option<f64>,
    /// An upper cutoff: the law is doubly truncated to `[xmin, xmax]` and
    /// correctly normalised; values above `xmax` are left out of the tail.
    pub xmax: Option<f64>,
    /// The fewest tail values a candidate xmin may leave (default 10).
    pub min_tail: usize,
    /// The KS convention (default [`KsConvention::TwoSided`]).
    pub ks: KsConvention,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self::continuous()
    }
}

impl FitOptions {
    /// Continuous law, xmin by exhaustive scan, no xmax, tails of 10 or more.
    pub fn continuous() -> Self {
        Self {
            law: Law::Continuous,
            xmin: None,
            xmax: None,
            min_tail: 10,
            ks: KsConvention::TwoSided,
        }
    }
    /// Exact discrete law, otherwise as [`FitOptions::continuous`].
    pub fn discrete() -> Self {
        Self {
            law: Law::Discrete,
            ..Self::continuous()
        }
    }
    /// Fixes xmin instead of scanning for it.
    pub fn with_xmin(mut self, xmin: f64) -> Self {
        self.xmin = Some(xmin);
        self
    }
    /// Truncates the law at `xmax`.
    pub fn with_xmax(mut self, xmax: f64) -> Self {
        self.xmax = Some(xmax);
        self
    }
    /// Sets the minimum tail size of a candidate xmin.
    pub fn with_min_tail(mut self, min_tail: usize) -> Self {
        self.min_tail = min_tail;
        self
    }
    /// Sets the KS convention.
    pub fn with_ks(mut self, ks: KsConvention) -> Self {
        self.ks = ks;
        self
    }

    pub(crate) fn validate(&self) -> Result<(), FitError> {
        if self.min_tail < 2 {
            return Err(FitError::InvalidOption(format!(
                "min_tail = {} must be at least 2",
                self.min_tail
            )));
        }
        let lo = match self.law {
            Law::Continuous => 0.0,
            Law::Discrete => 1.0,
        };
        for (name, v) in [("xmin", self.xmin), ("xmax", self.xmax)] {
            if let Some(v) = v
                && (!v.is_finite()
                    || v <= 0.0
                    || (self.law == Law::Discrete && (v < lo || v.fract() != 0.0)))
            {
                return Err(FitError::InvalidOption(match self.law {
                    Law::Continuous => format!("{name} = {v} must be finite and > 0"),
                    Law::Discrete => {
                        format!("{name} = {v} must be an integer >= 1 for the discrete law")
                    }
                }));
            }
        }
        if let (Some(xmin), Some(xmax)) = (self.xmin, self.xmax)
            && xmax <= xmin
        {
            return Err(FitError::XmaxNotAboveXmin { xmin, xmax });
        }
        Ok(())
    }
}

/// A fitted (or given) power law: the law, its density exponent and its support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLaw {
    /// Continuous or discrete.
    pub law: Law,
    /// The density exponent α of `p(x) ∝ x^-α` (the CCDF falls as `x^(1-α)`).
    pub alpha: f64,
    /// The lower end of the support.
    pub xmin: f64,
    /// The upper end of the support, if truncated.
    pub xmax: Option<f64>,
}

/// The result of a fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// The fitted law.
    pub dist: PowerLaw,
    /// The sample size.
    pub n: usize,
    /// The number of values in the tail `[xmin, xmax]`.
    pub ntail: usize,
    /// The standard error of α: `(α-1)/√ntail` for the continuous law
    /// (CSN eq. 3.2), the inverse square root of the Fisher information
    /// otherwise (CSN eq. 3.6 for the discrete law).
    pub sigma: f64,
    /// The KS distance between the tail and the fitted law.
    pub ks: f64,
    /// The log-likelihood of the tail under the fitted law.
    pub loglik: f64,
}

/// Reusable scratch for fits: keep one per thread and call
/// [`Fitter::fit`] as often as needed without reallocating.
///
/// ```
/// use saltation_powerlaw::{FitOptions, Fitter};
/// let sample: Vec<f64> = (1..=200).map(|i| 1.0 / (i as f64 / 201.0)).collect();
/// let mut fitter = Fitter::new();
/// let fit = fitter.fit(&sample, &FitOptions::continuous()).unwrap();
/// assert!(fit.dist.alpha > 1.5 && fit.dist.alpha < 2.5);
/// ```
#[derive(Debug, Clone, Default)]
pub struct Fitter {
    sorted: Vec<f64>,
    logs: Vec<f64>,
    suffix: Vec<f64>,
    cands: Vec<usize>,
}

/// Fits a power law to `sample` (see [`Fitter`] to reuse buffers).
///
/// ```
/// use saltation_powerlaw::{fit, FitOptions};
/// let sample = [1.0, 1.5, 2.0, 3.0, 4.5, 7.0, 10.0, 20.0, 50.0, 120.0, 400.0];
/// let f = fit(&sample, &FitOptions::continuous().with_xmin(1.0)).unwrap();
/// assert_eq!(f.ntail, 11);
/// assert!(f.dist.alpha > 1.0);
/// ```
pub fn fit(sample: &[f64], options: &FitOptions) -> Result<Fit, FitError> {
    Fitter::new().fit(sample, options)
}

/// Checks a sample for the given law: non-empty, finite, in the support.
pub(crate) fn validate_sample(sample: &[f64], law: Law) -> Result<(), FitError> {
    if sample.is_empty() {
        return Err(FitError::EmptySample);
    }
    for (index, &value) in sample.iter().enumerate() {
        if !value.is_finite() {
            return Err(FitError::NonFinite { index, value });
        }
        match law {
            Law::Continuous => {
                if value <= 0.0 {
                    return Err(FitError::NonPositive {
                        index,
                        value,
                        law: "continuous",
                        bound: "> 0",
                    });
                }
            }
            Law::Discrete => {
                if value.fract() != 0.0 {
                    return Err(FitError::NotInteger { index, value });
                }
                if value < 1.0 {
                    return Err(FitError::NonPositive {
                        index,
                        value,
                        law: "discrete",
                        bound: ">= 1",
                    });
                }
            }
        }
    }
    Ok(())
}

/// Solves `E[t] = r T` for the truncated exponential on `[0, T]`, with
/// `x = β T`: `1/x - 1/expm1(x) = r`. Returns `x`.
fn solve_truncated_exponential(r: f64) -> Option<f64> {
    let g = |x: f64| {
        if x.abs() < 1e-4 {
            0.5 - x / 12.0 + x * x * x / 720.0
        } else {
            1.0 / x - 1.0 / x.exp_m1()
        }
    };
    if !(r > 0.0 && r < 1.0) {
        return None;
    }
    let (mut lo, mut hi) = (-1.0_f64, 1.0_f64);
    while g(lo) < r {
        lo *= 2.0;
        if lo < -1e300 {
            return None;
        }
    }
    while g(hi) > r {
        hi *= 2.0;
        if hi > 1e300 {
            return None;
        }
    }
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) > r { lo = mid } else { hi = mid }
    }
    Some(0.5 * (lo + hi))
}

/// Variance of `t / T` for the truncated exponential with `x = β T`.
fn truncated_exponential_var(x: f64) -> f64 {
    if x.abs() < 1e-3 {
        1.0 / 12.0 - x * x / 240.0
    } else {
        let s = (0.5 * x).sinh();
        1.0 / (x * x) - 1.0 / (4.0 * s * s)
    }
}

impl PowerLaw {
    /// Natural log of the normalising sum of the discrete law from `from` on:
    /// `ln Σ_{k=from}^{xmax or ∞} k^-α`.
    pub(crate) fn ln_z_from(&self, from: f64) -> f64 {
        ln_power_sum(self.alpha, from, self.xmax)
    }

    /// The log density (continuous) or log mass (discrete) at `x`;
    /// `-∞` outside the support.
    pub fn ln_pdf(&self, x: f64) -> f64 {
        if x < self.xmin || self.xmax.is_some_and(|m| x > m) {
            return f64::NEG_INFINITY;
        }
        match self.law {
            Law::Continuous => {
                let beta = self.alpha - 1.0;
                let t = (x / self.xmin).ln();
                match self.xmax {
                    None => beta.ln() - self.xmin.ln() - self.alpha * t,
                    Some(xmax) => {
                        let big_t = (xmax / self.xmin).ln();
                        -(big_t * expm1_over_x(-beta * big_t)).ln() - beta * t - x.ln()
                    }
                }
            }
            Law::Discrete => -self.alpha * x.ln() - self.ln_z_from(self.xmin),
        }
    }

    /// The survival function `P(X >= x)` (the CCDF including `x`, as CSN plot it).
    pub fn sf(&self, x: f64) -> f64 {
        if x <= self.xmin {
            return 1.0;
        }
        if self.xmax.is_some_and(|m| x > m) {
            return 0.0;
        }
        match self.law {
            Law::Continuous => {
                let beta = self.alpha - 1.0;
                let t = (x / self.xmin).ln();
                match self.xmax {
                    None => (-beta * t).exp(),
                    Some(xmax) => {
                        let big_t = (xmax / self.xmin).ln();
                        // (e^{-βt} - e^{-βT}) / (1 - e^{-βT})
                        1.0 - (t * expm1_over_x(-beta * t)) / (big_t * expm1_over_x(-beta * big_t))
                    }
                }
            }
            Law::Discrete => {
                let k = x.ceil();
                if self.xmax.is_some_and(|m| k > m) {
                    return 0.0;
                }
                (self.ln_z_from(k) - self.ln_z_from(self.xmin)).exp()
            }
        }
    }

    /// The CDF `P(X <= x)`.
    pub fn cdf(&self, x: f64) -> f64 {
        match self.law {
            Law::Continuous => 1.0 - self.sf(x),
            Law::Discrete => 1.0 - self.sf(x.floor() + 1.0),
        }
    }
}

/// Neumaier-compensated suffix sums: `out[i] = Σ_{j>=i} v[j]`, `out[len] = 0`.
fn suffix_sums(v: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.resize(v.len() + 1, 0.0);
    let (mut s, mut c) = (0.0_f64, 0.0_f64);
    for i in (0..v.len()).rev() {
        let x = v[i];
        let t = s + x;
        if s.abs() >= x.abs() {
            c += (s - t) + x
        } else {
            c += (x - t) + s
        }
        s = t;
        out[i] = s + c;
    }
}

/// Outcome of one candidate xmin.
struct Candidate {
    alpha: f64,
    ks: f64,
}

impl Fitter {
    /// A fitter with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Fits a power law to `sample` with the given options.
    ///
    /// Errors: [`FitError::EmptySample`], [`FitError::NonFinite`],
    /// [`FitError::NonPositive`], [`FitError::NotInteger`],
    /// [`FitError::AllEqual`], [`FitError::TailTooSmall`],
    /// [`FitError::XmaxNotAboveXmin`], [`FitError::InvalidOption`],
    /// [`FitError::NoEstimate`].
    pub fn fit(&mut self, sample: &[f64], options: &FitOptions) -> Result<Fit, FitError> {
        options.validate()?;
        validate_sample(sample, options.law)?;
        self.sorted.clear();
        self.sorted.extend_from_slice(sample);
        self.sorted.sort_unstable_by(f64::total_cmp);
        self.fit_sorted(options)
    }

    /// Fits a sample that is already validated and sorted into `self.sorted`.
    fn fit_sorted(&mut self, options: &FitOptions) -> Result<Fit, FitError> {
        let n = self.sorted.len();
        let end = match options.xmax {
            Some(xmax) => self.sorted.partition_point(|&x| x <= xmax),
            None => n,
        };
        if let Some(xmax) = options.xmax
            && self.sorted[0] >= xmax
            && options.xmin.is_none()
        {
            return Err(FitError::XmaxNotAboveXmin {
                xmin: self.sorted[0],
                xmax,
            });
        }
        let sorted = &self.sorted[..end];
        self.logs.clear();
        self.logs.extend(sorted.iter().map(|x| x.ln()));
        suffix_sums(&self.logs, &mut self.suffix);
        let min_tail = options.min_tail;

        let (start, cand) = if let Some(xmin) = options.xmin {
            let start = sorted.partition_point(|&x| x < xmin);
            let m = end - start;
            if m < min_tail {
                return Err(FitError::TailTooSmall { ntail: m, min_tail });
            }
            if sorted[end - 1] <= xmin && options.xmax.is_none() {
                return Err(FitError::AllEqual { n: m, value: xmin });
            }
            let alpha = self.alpha_for(start, end, xmin, options)?;
            let ks = self
                .ks_for(start, end, xmin, alpha, options, f64::INFINITY, &mut 0)
                .unwrap_or(f64::INFINITY);
            (start, Candidate { alpha, ks })
        } else {
            if end == 0 {
                return Err(FitError::TailTooSmall { ntail: 0, min_tail });
            }
            if same(sorted[0], sorted[end - 1]) {
                return Err(FitError::AllEqual {
                    n: end,
                    value: sorted[0],
                });
            }
            if end < min_tail {
                return Err(FitError::TailTooSmall {
                    ntail: end,
                    min_tail,
                });
            }
            // Candidate xmins: the first index of every distinct value that
            // leaves at least min_tail values, some of them above it.
            let mut cands = std::mem::take(&mut self.cands);
            cands.clear();
            let mut i = 0;
            while i < end && end - i >= min_tail && sorted[end - 1] > sorted[i] {
                cands.push(i);
                let mut j = i + 1;
                while j < end && same(sorted[j], sorted[i]) {
                    j += 1;
                }
                i = j;
            }
            let best = self.scan_candidates(&cands, end, options);
            self.cands = cands;
            best.ok_or_else(|| {
                FitError::NoEstimate("no candidate xmin gave a finite exponent".to_owned())
            })?
        };
        let xmin = options.xmin.unwrap_or(self.sorted[start]);
        let dist = PowerLaw {
            law: options.law,
            alpha: cand.alpha,
            xmin,
            xmax: options.xmax,
        };
        let m = end - start;
        let (loglik, sigma) = self.loglik_sigma(start, end, &dist);
        if !(cand.alpha.is_finite() && cand.ks.is_finite() && loglik.is_finite()) {
            return Err(FitError::NoEstimate(format!(
                "alpha = {}, ks = {}, loglik = {loglik}",
                cand.alpha, cand.ks
            )));
        }
        Ok(Fit {
            dist,
            n,
            ntail: m,
            sigma,
            ks: cand.ks,
            loglik,
        })
    }

    /// The candidate with the smallest KS distance (the first on ties).
    ///
    /// A pre-pass over a few evenly spaced candidates gives a bound that lets
    /// the full pass reject most candidates early; the full pass runs in
    /// parallel for large samples. Both are exact: a candidate is only
    /// rejected once its distance is known to exceed one actually reached,
    /// so the result does not depend on the thread count.
    fn scan_candidates(
        &self,
        cands: &[usize],
        end: usize,
        options: &FitOptions,
    ) -> Option<(usize, Candidate)> {
        let sorted = &self.sorted;
        let eval = |i: usize, bound: f64, hint: &mut usize| -> Option<Candidate> {
            let alpha = self.alpha_for(i, end, sorted[i], options).ok()?;
            let ks = self.ks_for(i, end, sorted[i], alpha, options, bound, hint)?;
            Some(Candidate { alpha, ks })
        };
        let mut bound = f64::INFINITY;
        let probes = 64.min(cands.len());
        for p in 0..probes {
            let i = cands[p * cands.len() / probes];
            if let Some(c) = eval(i, bound, &mut 0) {
                bound = bound.min(c.ks);
            }
        }
        let work: usize = cands.iter().map(|&i| end - i).sum();
        let pick = |acc: Option<(usize, Candidate)>, (i, c): (usize, Candidate)| match acc {
            Some((bi, bc)) if bc.ks < c.ks || (same(bc.ks, c.ks) && bi < i) => Some((bi, bc)),
            _ => Some((i, c)),
        };
        if work < 2_000_000 || rayon::current_num_threads() < 2 {
            let mut best: Option<(usize, Candidate)> = None;
            let mut hint = 0;
            for &i in cands {
                let b = best.as_ref().map_or(bound, |b| b.1.ks.min(bound));
                if let Some(c) = eval(i, b, &mut hint)
                    && best.as_ref().is_none_or(|b| c.ks < b.1.ks)
                {
                    best = Some((i, c));
                }
            }
            return best;
        }
        use rayon::prelude::*;
        use std::sync::atomic::{AtomicU64, Ordering};
        // Non-negative floats order like their bit patterns.
        let shared = AtomicU64::new(bound.to_bits());
        cands
            .par_chunks(64.max(cands.len() / (4 * rayon::current_num_threads())))
            .map(|chunk| {
                let mut local: Option<(usize, Candidate)> = None;
                let mut hint = 0;
                for &i in chunk {
                    let b = f64::from_bits(shared.load(Ordering::Relaxed));
                    if let Some(c) = eval(i, b, &mut hint) {
                        shared.fetch_min(c.ks.to_bits(), Ordering::Relaxed);
                        local = pick(local, (i, c));
                    }
                }
                local
            })
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .fold(None, pick)
    }

    /// The MLE of α for the tail `sorted[start..end]` above `xmin`.
    fn alpha_for(
        &self,
        start: usize,
        end: usize,
        xmin: f64,
        options: &FitOptions,
    ) -> Result<f64, FitError> {
        let m = (end - start) as f64;
        let sum_ln = self.suffix[start] - self.suffix[end];
        let ln_xmin = xmin.ln();
        match options.law {
            Law::Continuous => {
                let sum_t = sum_ln - m * ln_xmin;
                match options.xmax {
                    None => {
                        if sum_t > 0.0 {
                            Ok(1.0 + m / sum_t)
                        } else {
                            Err(FitError::AllEqual {
                                n: end - start,
                                value: xmin,
                            })
                        }
                    }
                    Some(xmax) => {
                        let big_t = xmax.ln() - ln_xmin;
                        let r = (sum_t / m) / big_t;
                        let x = solve_truncated_exponential(r).ok_or_else(|| {
                            FitError::NoEstimate(format!(
                                "truncated MLE: mean log-ratio {r} of the range"
                            ))
                        })?;
                        Ok(1.0 + x / big_t)
                    }
                }
            }
            Law::Discrete => {
                let mean_ln = sum_ln / m;
                if mean_ln <= ln_xmin && options.xmax.is_none() {
                    return Err(FitError::AllEqual {
                        n: end - start,
                        value: xmin,
                    });
                }
                solve_discrete_alpha(mean_ln, xmin, options.xmax)
            }
        }
    }

    /// The KS distance for the tail `sorted[start..end]`; `None` as soon as
    /// it exceeds `bound`.
    #[allow(clippy::too_many_arguments)]
    fn ks_for(
        &self,
        start: usize,
        end: usize,
        xmin: f64,
        alpha: f64,
        options: &FitOptions,
        bound: f64,
        hint: &mut usize,
    ) -> Option<f64> {
        let m = end - start;
        let inv_m = 1.0 / m as f64;
        let beta = alpha - 1.0;
        let ln_xmin = xmin.ln();
        let logs = &self.logs[start..end];
        let mut d = 0.0_f64;
        match options.law {
            Law::Continuous => {
                // F(t) = (1 - e^{-βt}) / (1 - e^{-βT}).
                let scale = match options.xmax {
                    None => 1.0,
                    Some(xmax) => {
                        let big_t = xmax.ln() - ln_xmin;
                        if beta.abs() * big_t < 1e-9 {
                            1.0 / big_t
                        } else {
                            1.0 / (-(-beta * big_t).exp_m1())
                        }
                    }
                };
                let linear = options.xmax.is_some()
                    && beta.abs() * (options.xmax.unwrap_or(1.0).ln() - ln_xmin) < 1e-9;
                let mut rel = hint.saturating_sub(start).min(m - 1);
                let out = ks_continuous(
                    logs,
                    ln_xmin,
                    beta,
                    scale,
                    linear,
                    options.ks == KsConvention::TwoSided,
                    bound,
                    &mut rel,
                );
                *hint = start + rel;
                return out;
            }
            Law::Discrete => {
                let dist = PowerLaw {
                    law: Law::Discrete,
                    alpha,
                    xmin,
                    xmax: options.xmax,
                };
                let ln_z = dist.ln_z_from(xmin);
                let sorted = &self.sorted[start..end];
                let mut j = 0usize;
                while j < m {
                    let u = sorted[j];
                    let mut k = j + 1;
                    while k < m && same(sorted[k], u) {
                        k += 1;
                    }
                    // P(X >= u) and P(X >= u + 1).
                    let sf_u = if j == 0 {
                        1.0
                    } else {
                        (dist.ln_z_from(u) - ln_z).exp()
                    };
                    let below = 1.0 - sf_u; // P(X < u)
                    let d_lo = (below - j as f64 * inv_m).abs();
                    let dk = match options.ks {
                        KsConvention::Clauset => d_lo,
                        KsConvention::TwoSided => {
                            let at = below + (-alpha * logs[j] - ln_z).exp(); // P(X <= u)
                            d_lo.max((at - k as f64 * inv_m).abs())
                        }
                    };
                    d = d.max(dk);
                    if d > bound {
                        return None;
                    }
                    j = k;
                }
            }
        }
        Some(d)
    }

    /// Log-likelihood and standard error of α for the tail.
    fn loglik_sigma(&self, start: usize, end: usize, dist: &PowerLaw) -> (f64, f64) {
        let m = (end - start) as f64;
        let sum_ln = self.suffix[start] - self.suffix[end];
        let ln_xmin = dist.xmin.ln();
        let alpha = dist.alpha;
        match dist.law {
            Law::Continuous => {
                let beta = alpha - 1.0;
                let sum_t = sum_ln - m * ln_xmin;
                match dist.xmax {
                    None => (m * (beta.ln() - ln_xmin) - alpha * sum_t, beta / m.sqrt()),
                    Some(xmax) => {
                        let big_t = xmax.ln() - ln_xmin;
                        let ll =
                            -m * (big_t * expm1_over_x(-beta * big_t)).ln() - beta * sum_t - sum_ln;
                        let var = truncated_exponential_var(beta * big_t) * big_t * big_t;
                        (ll, 1.0 / (m * var).sqrt())
                    }
                }
            }
            Law::Discrete => {
                let ll = -alpha * sum_ln - m * dist.ln_z_from(dist.xmin);
                let h = 1e-3_f64.min(0.25 * (alpha - 1.0).abs().max(1e-6));
                let h = if dist.xmax.is_some() { 1e-3 } else { h };
                let f = |a: f64| ln_power_sum(a, dist.xmin, dist.xmax);
                let d2 = (f(alpha + h) - 2.0 * f(alpha) + f(alpha - h)) / (h * h);
                (ll, 1.0 / (m * d2).sqrt())
            }
        }
    }
}

/// The discrete MLE: the root of `d/dα [-α mean_ln - ln Z(α)] = 0`.
fn solve_discrete_alpha(mean_ln: f64, xmin: f64, xmax: Option<f64>) -> Result<f64, FitError> {
    let lnz = |a: f64| ln_power_sum(a, xmin, xmax);
    let score = |a: f64| {
        let h = if xmax.is_some() {
            1e-5
        } else {
            1e-5_f64.min(0.25 * (a - 1.0))
        };
        -mean_ln - (lnz(a + h) - lnz(a - h)) / (2.0 * h)
    };
    let (mut lo, mut hi) = match xmax {
        None => (1.0 + 1e-7, 2.0),
        Some(_) => (-2.0, 2.0),
    };
    if score(lo) < 0.0 {
        return Err(FitError::NoEstimate(format!(
            "discrete exponent below {lo}"
        )));
    }
    while score(hi) > 0.0 {
        hi *= 2.0;
        if hi > 1e3 {
            return Err(FitError::NoEstimate(
                "discrete exponent above 1000".to_owned(),
            ));
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi || hi - lo < 1e-14 * mid.abs().max(1.0) {
            break;
        }
        if score(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    Ok(0.5 * (lo + hi))
}

/// Block size of the bounded KS scan.
const KS_BLOCK: usize = 32;

/// The continuous KS distance of the tail with log values `logs`, or `None`
/// as soon as it is known to exceed `bound`.
///
/// Exact, but fast: the CDF is first evaluated at every `KS_BLOCK`-th point.
/// Because both CDFs are monotone, the two ends of a block bound the
/// distance at every point inside it; a block is scanned point by point
/// only if that bound exceeds the largest distance found so far.
#[allow(clippy::too_many_arguments)]
fn ks_continuous(
    logs: &[f64],
    ln_xmin: f64,
    beta: f64,
    scale: f64,
    linear: bool,
    two_sided: bool,
    bound: f64,
    hint: &mut usize,
) -> Option<f64> {
    let m = logs.len();
    let inv_m = 1.0 / m as f64;
    let cdf = |j: usize| {
        let t = logs[j] - ln_xmin;
        if linear {
            t * scale
        } else {
            (1.0 - (-beta * t).exp()) * scale
        }
    };
    let point = |j: usize, f: f64| {
        let lo = j as f64 * inv_m;
        if two_sided {
            (f - lo).max(lo + inv_m - f)
        } else {
            (f - lo).abs()
        }
    };
    // Scans [from, to) and raises (theta, argmax); false once theta > bound.
    let scan = |from: usize, to: usize, theta: &mut f64, arg: &mut usize| {
        for j in from..to {
            let d = point(j, cdf(j));
            if d > *theta {
                *theta = d;
                *arg = j;
            }
        }
        *theta <= bound
    };
    let mut theta = 0.0_f64;
    let mut arg = 0usize;
    // Neighbouring candidates peak at nearly the same place: look there first.
    let h = (*hint).min(m - 1);
    if !scan(h, h + 1, &mut theta, &mut arg)
        || !scan(h.saturating_sub(8), (h + 8).min(m), &mut theta, &mut arg)
    {
        *hint = arg;
        return None;
    }
    if m <= 4 * KS_BLOCK {
        let mut ok = true;
        let mut from = 0;
        while ok && from < m {
            let to = (from + 16).min(m);
            ok = scan(from, to, &mut theta, &mut arg);
            from = to;
        }
        *hint = arg;
        return if ok { Some(theta) } else { None };
    }
    // Block ends: 0, B, 2B, ..., and m - 1 (a lower bound, for early rejection).
    let nb = (m - 1).div_ceil(KS_BLOCK);
    let end_of = |k: usize| (k * KS_BLOCK).min(m - 1);
    for k in 0..=nb {
        let j = end_of(k);
        let d = point(j, cdf(j));
        if d > theta {
            theta = d;
            arg = j;
        }
    }
    if theta > bound {
        *hint = arg;
        return None;
    }
    let mut f_prev = cdf(0);
    for k in 1..=nb {
        let (ja, jb) = (end_of(k - 1), end_of(k));
        let f_next = cdf(jb);
        if jb > ja + 1 {
            let ub = (f_next - ja as f64 * inv_m).max(jb as f64 * inv_m - f_prev) + 1e-15;
            if ub > theta && !scan(ja + 1, jb, &mut theta, &mut arg) {
                *hint = arg;
                return None;
            }
        }
        f_prev = f_next;
    }
    *hint = arg;
    Some(theta)
}

/// Exact equality of two floats (ties in a sorted sample).
#[inline]
pub(crate) fn same(a: f64, b: f64) -> bool {
    a.total_cmp(&b).is_eq()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_exponential_solver_inverts_the_mean() {
        for &x in &[-30.0_f64, -2.0, -1e-6, 0.0, 1e-6, 0.5, 5.0, 40.0] {
            let g = if x.abs() < 1e-300 {
                0.5
            } else {
                1.0 / x - 1.0 / f64::exp_m1(x)
            };
            let got = solve_truncated_exponential(g).unwrap();
            assert!((got - x).abs() < 1e-6 * (1.0 + x.abs()), "x={x} got={got}");
        }
    }
}
