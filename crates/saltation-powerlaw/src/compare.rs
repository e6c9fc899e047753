//! Alternative distributions on the tail and likelihood-ratio tests (CSN §5).

use rand::{Rng, RngExt};

use crate::special::{
    GL16_W, GL16_X, chi2_1_sf, ln_cutoff_integral, ln_norm_sf, two_sided_normal_p,
};
use crate::{Fit, FitError, Law};

/// An alternative to the power law, fitted by MLE to the same tail `x >= xmin`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Alternative {
    /// `p(x) = λ e^{-λ(x - xmin)}`; parameter `lambda`.
    Exponential,
    /// Weibull truncated at xmin: `p(x) ∝ x^{β-1} e^{-(λx)^β}`; parameters `lambda`, `beta`.
    StretchedExponential,
    /// Lognormal truncated at xmin: `p(x) ∝ exp(-(ln x - μ)²/2σ²)/x`; parameters `mu`, `sigma`.
    Lognormal,
    /// Power law with exponential cutoff: `p(x) ∝ x^{-α} e^{-λx}`; parameters `alpha`, `lambda`.
    /// It nests the power law (λ = 0).
    TruncatedPowerLaw,
}

impl Alternative {
    /// All four, in the order of CSN Table 5.
    pub const ALL: [Alternative; 4] = [
        Alternative::Lognormal,
        Alternative::Exponential,
        Alternative::StretchedExponential,
        Alternative::TruncatedPowerLaw,
    ];

    /// A snake_case name (`exponential`, `stretched_exponential`, `lognormal`, `truncated_power_law`).
    pub fn name(self) -> &'static str {
        match self {
            Alternative::Exponential => "exponential",
            Alternative::StretchedExponential => "stretched_exponential",
            Alternative::Lognormal => "lognormal",
            Alternative::TruncatedPowerLaw => "truncated_power_law",
        }
    }

    /// Whether the power law is a special case of this alternative.
    pub fn nests_power_law(self) -> bool {
        matches!(self, Alternative::TruncatedPowerLaw)
    }
}

/// The likelihood-ratio test of the power law against one alternative.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The alternative.
    pub alternative: Alternative,
    /// Its fitted parameters, by name.
    pub params: Vec<(&'static str, f64)>,
    /// Its log-likelihood on the tail.
    pub loglik: f64,
    /// The raw log-likelihood ratio `Σ ln p_pl - ln p_alt` (positive favours the power law).
    pub loglik_ratio: f64,
    /// As in CSN Tables 4–5: Vuong's normalised ratio `LR / (σ √n)` for the
    /// non-nested alternatives, the raw ratio for the nested cutoff.
    pub r: f64,
    /// Two-sided Vuong p (non-nested), or the chi-square (1 dof) p of the
    /// nested test. Small p means the sign of `r` is significant.
    pub p: f64,
    /// The lower end of the tail the alternative was fitted to.
    pub xmin: f64,
    /// The parameters in a fixed order (see [`Alternative`]).
    theta: [f64; 2],
    /// Whether the alternative lives on the integers `>= xmin`.
    discrete: bool,
}

impl Comparison {
    /// One draw from the fitted alternative on `x >= xmin` (by inversion
    /// for the exponential and the stretched exponential, by rejection for
    /// the truncated lognormal and the power law with cutoff).
    ///
    /// ```
    /// use saltation_powerlaw::{compare, fit, stream, Alternative, FitOptions};
    /// let sample: Vec<f64> = (0..500).map(|i| (1.0 - (i as f64 + 0.5) / 500.0).powf(-1.0 / 1.5)).collect();
    /// let f = fit(&sample, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    /// let c = compare(&sample, &f, Alternative::Lognormal).unwrap();
    /// let x = c.sample(&mut stream(1, 0));
    /// assert!(x >= 1.0);
    /// ```
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        if self.discrete {
            // Exact inversion by summing the mass function upwards.
            let c = ln_norm_alt(self.alternative, self.theta, self.xmin, true);
            let u = rng.random::<f64>();
            let mut acc = 0.0;
            let mut k = self.xmin;
            for _ in 0..100_000_000u64 {
                acc += (c + ln_pdf_alt(self.alternative, self.theta, self.xmin, 0.0, k)).exp();
                if acc > u {
                    break;
                }
                k += 1.0;
            }
            return k;
        }
        let xmin = self.xmin;
        let [a, b] = self.theta;
        let open = |rng: &mut R| 1.0 - rng.random::<f64>();
        match self.alternative {
            Alternative::Exponential => xmin - open(rng).ln() / a,
            Alternative::StretchedExponential => {
                let (lambda, beta) = (a, b);
                ((lambda * xmin).powf(beta) - open(rng).ln()).powf(1.0 / beta) / lambda
            }
            Alternative::Lognormal => {
                let (mu, sigma) = (a, b);
                let z0 = (xmin.ln() - mu) / sigma;
                let z = if z0 < 0.5 {
                    loop {
                        let (u, v) = (open(rng), rng.random::<f64>());
                        let z = (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos();
                        if z >= z0 {
                            break z;
                        }
                    }
                } else {
                    // Robert (1995): exponential proposal above z0.
                    let rate = 0.5 * (z0 + (z0 * z0 + 4.0).sqrt());
                    loop {
                        let z = z0 - open(rng).ln() / rate;
                        if rng.random::<f64>() <= (-0.5 * (z - rate).powi(2)).exp() {
                            break z;
                        }
                    }
                };
                (mu + sigma * z).exp().max(xmin)
            }
            Alternative::TruncatedPowerLaw => {
                let (alpha, lambda) = (a, b);
                if lambda <= 0.0 {
                    // The boundary fit: a pure power law.
                    return xmin * (-open(rng).ln() / (alpha - 1.0)).exp();
                }
                if alpha > 1.0 && lambda * xmin < 1.0 {
                    // Power-law proposal, accept with e^{-λ(x - xmin)}.
                    loop {
                        let x = xmin * (-open(rng).ln() / (alpha - 1.0)).exp();
                        if rng.random::<f64>() <= (-lambda * (x - xmin)).exp() {
                            break x;
                        }
                    }
                } else if alpha >= 0.0 {
                    // Exponential proposal, accept with (x / xmin)^-α.
                    loop {
                        let x = xmin - open(rng).ln() / lambda;
                        if rng.random::<f64>() <= (-alpha * (x / xmin).ln()).exp() {
                            break x;
                        }
                    }
                } else {
                    // Rising density: exponential proposal at half the rate.
                    let k = -alpha;
                    let ln_ratio = |x: f64| k * (x / xmin).ln() - 0.5 * lambda * (x - xmin);
                    let ln_max = ln_ratio((2.0 * k / lambda).max(xmin));
                    loop {
                        let x = xmin - 2.0 * open(rng).ln() / lambda;
                        if rng.random::<f64>().ln() <= ln_ratio(x) - ln_max {
                            break x;
                        }
                    }
                }
            }
        }
    }
}

/// A deterministic Nelder–Mead minimiser in two dimensions.
fn nelder_mead(f: &dyn Fn([f64; 2]) -> f64, start: [f64; 2], step: [f64; 2]) -> ([f64; 2], f64) {
    let mut s = [
        start,
        [start[0] + step[0], start[1]],
        [start[0], start[1] + step[1]],
    ];
    let mut v = [f(s[0]), f(s[1]), f(s[2])];
    let val = |x: f64| if x.is_nan() { f64::INFINITY } else { x };
    for e in &mut v {
        *e = val(*e);
    }
    for _ in 0..4000 {
        // Sort ascending.
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        s = [s[idx[0]], s[idx[1]], s[idx[2]]];
        v = [v[idx[0]], v[idx[1]], v[idx[2]]];
        if (v[2] - v[0]).abs() <= 1e-13 * (1.0 + v[0].abs())
            && (s[2][0] - s[0][0]).abs() + (s[2][1] - s[0][1]).abs() < 1e-11
        {
            break;
        }
        let c = [(s[0][0] + s[1][0]) / 2.0, (s[0][1] + s[1][1]) / 2.0];
        let at = |t: f64| [c[0] + t * (s[2][0] - c[0]), c[1] + t * (s[2][1] - c[1])];
        let xr = at(-1.0);
        let fr = val(f(xr));
        if fr < v[0] {
            let xe = at(-2.0);
            let fe = val(f(xe));
            if fe < fr {
                (s[2], v[2]) = (xe, fe)
            } else {
                (s[2], v[2]) = (xr, fr)
            }
        } else if fr < v[1] {
            (s[2], v[2]) = (xr, fr);
        } else {
            let xc = if fr < v[2] { at(-0.5) } else { at(0.5) };
            let fc = val(f(xc));
            if fc < v[2].min(fr) {
                (s[2], v[2]) = (xc, fc);
            } else {
                for k in 1..3 {
                    s[k] = [(s[0][0] + s[k][0]) / 2.0, (s[0][1] + s[k][1]) / 2.0];
                    v[k] = val(f(s[k]));
                }
            }
        }
    }
    let best = (0..3).min_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
    (s[best], v[best])
}

/// The part of the log density that does not depend on x.
fn ln_norm_alt(alt: Alternative, p: [f64; 2], xmin: f64, discrete: bool) -> f64 {
    if discrete {
        return -ln_sum_shape(|k| ln_pdf_alt(alt, p, xmin, 0.0, k), xmin);
    }
    match alt {
        Alternative::Exponential => p[0].ln(),
        Alternative::StretchedExponential => {
            let (lambda, beta) = (p[0], p[1]);
            beta.ln() + beta * lambda.ln() + (beta * (lambda * xmin).ln()).exp()
        }
        Alternative::Lognormal => {
            let (mu, sigma) = (p[0], p[1]);
            -sigma.ln()
                - 0.5 * (2.0 * std::f64::consts::PI).ln()
                - ln_norm_sf((xmin.ln() - mu) / sigma)
        }
        Alternative::TruncatedPowerLaw => -xmin.ln() - ln_cutoff_integral(p[0], p[1] * xmin),
    }
}

/// `ln Σ_{k >= xmin} e^{h(k)}` over the integers, for a shape `h` that
/// eventually decreases: direct log-sum-exp over up to 4096 terms (stopping
/// once the terms fall 40 below the largest one past the peak), then the
/// Euler–Maclaurin tail `∫_A^∞ e^h + e^{h(A)}/2 - (e^h)'(A)/12`.
pub(crate) fn ln_sum_shape(h: impl Fn(f64) -> f64, xmin: f64) -> f64 {
    let mut m = f64::NEG_INFINITY;
    let mut s = 0.0;
    let mut prev = f64::NEG_INFINITY;
    let mut k = xmin;
    for _ in 0..4096 {
        let v = h(k);
        if v.is_nan() {
            return f64::NAN;
        }
        if v > m {
            s = s * (m - v).exp() + 1.0;
            m = v;
        } else {
            s += (v - m).exp();
        }
        if v < prev && v < m - 40.0 {
            return m + s.ln();
        }
        prev = v;
        k += 1.0;
    }
    // Tail from A = k: substitute x = A e^u.
    let a = k;
    let g = |u: f64| a.ln() + u + h(a * u.exp());
    let g0 = g(0.0);
    let mut u_end = 1.0;
    while g(u_end) > g0 - 45.0 && u_end < 1e3 {
        u_end *= 2.0;
    }
    let panels = 400usize;
    let w = u_end / panels as f64;
    let mut integral = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * w;
        for (x, wt) in GL16_X.iter().zip(GL16_W.iter()) {
            integral += wt
                * 0.5
                * w
                * ((g(mid - 0.5 * w * x) - m).exp() + (g(mid + 0.5 * w * x) - m).exp());
        }
    }
    let ha = h(a);
    let dh = (h(a + 1e-3) - h(a - 1e-3)) / 2e-3;
    let tail = integral + (ha - m).exp() * (0.5 - dh / 12.0);
    m + (s + tail).ln()
}

/// Per-point log density of an alternative, given `c = ln_norm_alt(..)`.
fn ln_pdf_alt(alt: Alternative, p: [f64; 2], xmin: f64, c: f64, x: f64) -> f64 {
    c + match alt {
        Alternative::Exponential => -p[0] * (x - xmin),
        Alternative::StretchedExponential => {
            let (lambda, beta) = (p[0], p[1]);
            (beta - 1.0) * x.ln() - (beta * (lambda * x).ln()).exp()
        }
        Alternative::Lognormal => {
            let z = (x.ln() - p[0]) / p[1];
            -x.ln() - 0.5 * z * z
        }
        Alternative::TruncatedPowerLaw => -p[0] * (x / xmin).ln() - p[1] * (x - xmin),
    }
}

/// Fits `alt` by maximum likelihood to `tail` (values `>= xmin`) and returns
/// its parameters and log-likelihood.
fn fit_alternative(
    alt: Alternative,
    tail: &[f64],
    xmin: f64,
    pl_alpha: f64,
    discrete: bool,
) -> ([f64; 2], f64) {
    let n = tail.len() as f64;
    let mean = tail.iter().sum::<f64>() / n;
    let ll = |p: [f64; 2]| {
        let c = ln_norm_alt(alt, p, xmin, discrete);
        tail.iter()
            .map(|&x| ln_pdf_alt(alt, p, xmin, c, x))
            .sum::<f64>()
    };
    match alt {
        Alternative::Exponential => {
            // Discrete: the geometric law, e^{-λ} = m / (1 + m) with m the mean excess.
            let lambda = if discrete {
                (1.0 / (mean - xmin)).ln_1p()
            } else {
                1.0 / (mean - xmin)
            };
            ([lambda, 0.0], ll([lambda, 0.0]))
        }
        Alternative::StretchedExponential => {
            let neg = |q: [f64; 2]| -ll([q[0].exp(), q[1].exp()]);
            let l0 = (1.0 / (mean - xmin)).ln();
            let mut best = ([0.0, 0.0], f64::INFINITY);
            for &b0 in &[1.0_f64, 0.5, 0.2] {
                let (q, v) = nelder_mead(&neg, [l0 / b0.max(0.5), b0.ln()], [0.5, 0.3]);
                if v < best.1 {
                    best = (q, v);
                }
            }
            ([best.0[0].exp(), best.0[1].exp()], -best.1)
        }
        Alternative::Lognormal => {
            let m = tail.iter().map(|x| x.ln()).sum::<f64>() / n;
            let var = tail.iter().map(|x| (x.ln() - m).powi(2)).sum::<f64>() / n;
            let neg = |q: [f64; 2]| -ll([q[0], q[1].exp()]);
            let mut best = ([0.0, 0.0], f64::INFINITY);
            for &mu0 in &[m, xmin.ln()] {
                let (q, v) = nelder_mead(&neg, [mu0, 0.5 * var.max(1e-12).ln()], [0.5, 0.3]);
                if v < best.1 {
                    best = (q, v);
                }
            }
            ([best.0[0], best.0[1].exp()], -best.1)
        }
        Alternative::TruncatedPowerLaw => {
            let neg = |q: [f64; 2]| -ll([q[0], q[1].exp()]);
            let mut best = ([pl_alpha, f64::NEG_INFINITY], f64::INFINITY);
            for &c0 in &[1e-3_f64, 0.1, 1.0] {
                let l0 = (c0 / (mean.max(xmin))).ln();
                let (q, v) = nelder_mead(&neg, [pl_alpha, l0], [0.1, 1.0]);
                if v < best.1 {
                    best = (q, v);
                }
            }
            ([best.0[0], best.0[1].exp()], -best.1)
        }
    }
}

/// Fits `alt` to the tail of `fit` and tests the power law against it.
///
/// For a discrete fit, each alternative is the distribution on the integers
/// `k >= xmin` with mass proportional to its continuous density at `k`
/// (the exponential is then the geometric law), normalised by summation.
/// Fits with `xmax` give [`FitError::InvalidOption`].
///
/// ```
/// use saltation_powerlaw::{compare, fit, Alternative, FitOptions};
/// let sample: Vec<f64> = (0..500).map(|i| (1.0 - (i as f64 + 0.5) / 500.0).powf(-1.0 / 1.5)).collect();
/// let f = fit(&sample, &FitOptions::continuous().with_xmin(1.0)).unwrap();
/// let c = compare(&sample, &f, Alternative::Exponential).unwrap();
/// assert!(c.r > 0.0); // a power law is far better than an exponential here
/// ```
pub fn compare(sample: &[f64], fit: &Fit, alt: Alternative) -> Result<Comparison, FitError> {
    if fit.dist.xmax.is_some() {
        return Err(FitError::InvalidOption(
            "alternatives are implemented for fits without xmax only".to_owned(),
        ));
    }
    let discrete = fit.dist.law == Law::Discrete;
    crate::fit::validate_sample(sample, fit.dist.law)?;
    let xmin = fit.dist.xmin;
    let tail: Vec<f64> = sample.iter().copied().filter(|&x| x >= xmin).collect();
    if tail.len() < 2 {
        return Err(FitError::TailTooSmall {
            ntail: tail.len(),
            min_tail: 2,
        });
    }
    let (mut params, mut loglik) = fit_alternative(alt, &tail, xmin, fit.dist.alpha, discrete);
    let mut at_power_law = false;
    let pl: Vec<f64> = tail.iter().map(|&x| fit.dist.ln_pdf(x)).collect();
    let pl_ll: f64 = pl.iter().sum();
    if alt.nests_power_law() && (loglik.is_nan() || loglik < pl_ll) {
        // The supremum over λ > 0 is the power law itself (λ → 0).
        params = [fit.dist.alpha, 0.0];
        loglik = pl_ll;
        at_power_law = true;
    }
    if !loglik.is_finite() || params.iter().any(|p| !p.is_finite()) {
        return Err(FitError::NoEstimate(format!(
            "{} fit did not converge",
            alt.name()
        )));
    }
    let n = tail.len() as f64;
    let diffs: Vec<f64> = if at_power_law {
        vec![0.0; tail.len()]
    } else {
        let c = ln_norm_alt(alt, params, xmin, discrete);
        tail.iter()
            .zip(&pl)
            .map(|(&x, &l)| l - ln_pdf_alt(alt, params, xmin, c, x))
            .collect()
    };
    let lr: f64 = diffs.iter().sum();
    let (r, p) = if alt.nests_power_law() {
        (lr, chi2_1_sf(2.0 * lr.abs()))
    } else {
        let mean = lr / n;
        let var = diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n;
        let r = if var > 0.0 {
            lr / (n * var).sqrt()
        } else {
            0.0
        };
        (r, two_sided_normal_p(r))
    };
    let names: [&'static str; 2] = match alt {
        Alternative::Exponential => ["lambda", ""],
        Alternative::StretchedExponential => ["lambda", "beta"],
        Alternative::Lognormal => ["mu", "sigma"],
        Alternative::TruncatedPowerLaw => ["alpha", "lambda"],
    };
    let theta = params;
    let params = names
        .iter()
        .zip(params)
        .filter(|(k, _)| !k.is_empty())
        .map(|(k, v)| (*k, v))
        .collect();
    Ok(Comparison {
        xmin,
        theta,
        discrete,
        alternative: alt,
        params,
        loglik,
        loglik_ratio: lr,
        r,
        p,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summed_normaliser_matches_closed_forms() {
        // Geometric: Σ_{k>=3} e^{-λ(k-3)} = 1 / (1 - e^{-λ}), in both the direct and the tail regimes.
        for &lambda in &[2.0_f64, 0.1, 1e-3] {
            let got = ln_sum_shape(|k| -lambda * (k - 3.0), 3.0);
            let want = -(-(-lambda).exp_m1()).ln();
            assert!(
                (got - want).abs() < 1e-9,
                "lambda {lambda}: {got} vs {want}"
            );
        }
        // Zeta: Σ_{k>=1} k^-2 = π²/6 (needs the Euler–Maclaurin tail).
        let got = ln_sum_shape(|k| -2.0 * k.ln(), 1.0);
        assert!((got - (std::f64::consts::PI.powi(2) / 6.0).ln()).abs() < 1e-9);
    }
}
