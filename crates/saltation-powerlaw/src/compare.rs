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
    /// Whether the optimum sits on a bound of [`Comparison::bounds`]
    /// (for the power law with cutoff this includes λ = 0, the power law
    /// itself). A stretched exponential or lognormal on a bound is a
    /// degenerate fit, usually one imitating a power law: do not read its
    /// parameters as physical, and read `r` with that in mind.
    pub at_bound: bool,
    /// The interval each parameter was confined to, by name, in the order
    /// of `params` (for the lognormal, μ's interval at the fitted σ).
    pub bounds: Vec<(&'static str, f64, f64)>,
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

/// Per-value log survival `ln P(X > y | X ≥ xmin)` of a continuous
/// alternative at `y ≥ xmin`: the likelihood of a value censored at `y`.
fn ln_sf_alt(alt: Alternative, p: [f64; 2], xmin: f64, y: f64) -> f64 {
    match alt {
        Alternative::Exponential => -p[0] * (y - xmin),
        Alternative::StretchedExponential => {
            let (lambda, beta) = (p[0], p[1]);
            (beta * (lambda * xmin).ln()).exp() - (beta * (lambda * y).ln()).exp()
        }
        Alternative::Lognormal => {
            let (mu, sigma) = (p[0], p[1]);
            ln_norm_sf((y.ln() - mu) / sigma) - ln_norm_sf((xmin.ln() - mu) / sigma)
        }
        Alternative::TruncatedPowerLaw => {
            ln_cutoff_tail(p[0], p[1], xmin, y) - ln_cutoff_integral(p[0], p[1] * xmin)
        }
    }
}

/// `ln ∫_y^∞ exp(−α ln(x/xmin) − λ(x − xmin)) dx/xmin` for `y ≥ xmin`, the
/// unnormalised tail of the power law with cutoff: with `x = y e^w` it is
/// `(1−α) ln(y/xmin) − λ(y − xmin) + ln_cutoff_integral(α, λy)`.
fn ln_cutoff_tail(alpha: f64, lambda: f64, xmin: f64, y: f64) -> f64 {
    (1.0 - alpha) * (y / xmin).ln() - lambda * (y - xmin) + ln_cutoff_integral(alpha, lambda * y)
}

/// `ln S(y)` of every `y` in `ys` (ascending, each `>= xmin`), in order,
/// handed to `each(k, ln_s)`: [`ln_sf_alt`] for all of them at once. For
/// the power law with cutoff, whose survival function is an integral, it
/// integrates from the largest value down, adding the piece between
/// consecutive values (Gauss–Legendre in `u = ln(x / xmin)`, pieces at most
/// 0.25 long in u and 0.5 in λx): two quadratures per call instead of one
/// per value. A piece over which λx grows by more than 40 is taken by the
/// per-value formula instead (the lower value's survival then owes nothing
/// to the upper's). The other laws use their closed forms.
fn ln_sf_sorted(
    alt: Alternative,
    p: [f64; 2],
    xmin: f64,
    ys: &[f64],
    mut each: impl FnMut(usize, f64),
) {
    let Alternative::TruncatedPowerLaw = alt else {
        for (k, &y) in ys.iter().enumerate() {
            each(k, ln_sf_alt(alt, p, xmin, y));
        }
        return;
    };
    let Some(&top) = ys.last() else {
        return;
    };
    let (alpha, lambda) = (p[0], p[1]);
    let c = lambda * xmin;
    let g = |u: f64| (1.0 - alpha) * u - c * u.exp_m1();
    let ln_total = ln_cutoff_integral(alpha, c);
    // ln ∫_u^∞ e^g, from the top.
    let direct = |y: f64| ln_cutoff_tail(alpha, lambda, xmin, y);
    let mut ln_s = direct(top);
    each(ys.len() - 1, ln_s - ln_total);
    for k in (0..ys.len() - 1).rev() {
        let (y0, y1) = (ys[k], ys[k + 1]);
        if y1 > y0 {
            if lambda * (y1 - y0) > 40.0 {
                ln_s = direct(y0);
            } else {
                let (u0, u1) = ((y0 / xmin).ln(), (y1 / xmin).ln());
                let pieces = ((u1 - u0) / 0.25)
                    .max(lambda * (y1 - y0) / 0.5)
                    .ceil()
                    .max(1.0);
                let w = (u1 - u0) / pieces;
                // log-sum-exp of the nodes, shifted by the larger end's exponent
                let shift = g(u0).max(g(u1));
                let mut sum = 0.0;
                for j in 0..pieces as usize {
                    let mid = u0 + (j as f64 + 0.5) * w;
                    for (x, wt) in GL16_X.iter().zip(GL16_W.iter()) {
                        let h = 0.5 * w * x;
                        sum += wt
                            * 0.5
                            * w
                            * ((g(mid - h) - shift).exp() + (g(mid + h) - shift).exp());
                    }
                }
                let piece = shift + sum.ln();
                // ln(e^ln_s + e^piece)
                let (hi, lo) = if ln_s > piece {
                    (ln_s, piece)
                } else {
                    (piece, ln_s)
                };
                ln_s = hi + (lo - hi).exp().ln_1p();
            }
        }
        each(k, ln_s - ln_total);
    }
}

/// Parameter bounds for the alternatives (closed intervals `(lo, hi)`; an
/// end may be infinite).
///
/// The defaults ([`Bounds::for_tail`]) follow the scale of the tail
/// `x_min <= x <= x_max` (n values, `R = x_max - x_min`, `ℓ0 = ln x_min`,
/// `ℓ1 = ln x_max`, log-range `L = ℓ1 - ℓ0`, `s` the sd of `ln x`):
///
/// * exponential and stretched-exponential rate λ in `[1e-3 / x_max, 1e6 n / R]`:
///   the scale `1/λ` lies between a millionth of the mean spacing `R / n` of
///   the tail values and a thousand times the largest one. The exponential
///   MLE always lies in `[1/R, n/R]`, so this bound never binds for it; for
///   the stretched exponential it stops the corner `β → 0`,
///   `λ = ((α-1)/β)^{1/β} / x_min → ∞` that mimics a power law;
/// * stretched-exponential β in `[0.05, 20]`: published stretched
///   exponentials have β around 0.1–1, and at β = 0.05 the stretched
///   variable `(λx)^β` changes by under 5% per decade, a power law in disguise;
/// * lognormal σ in `[s / 100, 100 L]` and μ in `[ℓ0 - zσ, ℓ1 + zσ]` with
///   `z = 8` ([`Bounds::lognormal_z`]), intersected with
///   [`Bounds::lognormal_mu`] (default unbounded): the median lies at most
///   8σ below xmin, since a tail that starts further out holds a fraction
///   below `1e-15` of the distribution. This is what rules out fits such as
///   μ = −1588, σ = 41 (powerlaw#93), whose xmin sits 39σ above the median;
/// * power law with cutoff: α within ±10 of the power-law exponent and
///   λ in `[0, 1e6 n / R]` (λ = 0 is the power law itself, the nested boundary).
///
/// [`Comparison::at_bound`] says when a fit ends on one of these limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Exponential rate λ.
    pub exponential_lambda: (f64, f64),
    /// Stretched-exponential (Weibull) rate λ.
    pub weibull_lambda: (f64, f64),
    /// Stretched-exponential (Weibull) exponent β.
    pub weibull_beta: (f64, f64),
    /// Lognormal μ (absolute limits, intersected with the `lognormal_z` range).
    pub lognormal_mu: (f64, f64),
    /// Lognormal: μ lies in `[ln x_min - zσ, ln x_max + zσ]` with this `z`
    /// (`f64::INFINITY` turns the limit off).
    pub lognormal_z: f64,
    /// Lognormal σ.
    pub lognormal_sigma: (f64, f64),
    /// Power law with cutoff: α.
    pub cutoff_alpha: (f64, f64),
    /// Power law with cutoff: λ (the lower end must be `>= 0`).
    pub cutoff_lambda: (f64, f64),
}

impl Bounds {
    /// The default bounds for a tail (values `>= xmin`, at least two distinct)
    /// fitted by a power law of exponent `pl_alpha` (see [`Bounds`]).
    ///
    /// ```
    /// use saltation_powerlaw::Bounds;
    /// let b = Bounds::for_tail(&[1.0, 2.0, 4.0, 8.0], 1.0, 2.0).unwrap();
    /// assert_eq!(b.weibull_beta, (0.05, 20.0));
    /// assert!(b.lognormal_sigma.1 > 100.0 * 2.0);
    /// ```
    pub fn for_tail(tail: &[f64], xmin: f64, pl_alpha: f64) -> Result<Bounds, FitError> {
        let n = tail.len() as f64;
        let max = tail.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let range = max - xmin;
        let ll = max.ln() - xmin.ln();
        let lm = tail.iter().map(|x| x.ln()).sum::<f64>() / n;
        let s = (tail.iter().map(|x| (x.ln() - lm).powi(2)).sum::<f64>() / n).sqrt();
        if !(range > 0.0 && ll > 0.0 && s > 0.0 && range.is_finite() && pl_alpha.is_finite()) {
            return Err(FitError::NoEstimate(
                "alternatives need a tail with at least two distinct finite values".to_owned(),
            ));
        }
        let rate = (1e-3 / max, 1e6 * n / range);
        Ok(Bounds {
            exponential_lambda: rate,
            weibull_lambda: rate,
            weibull_beta: (0.05, 20.0),
            lognormal_mu: (f64::NEG_INFINITY, f64::INFINITY),
            lognormal_z: 8.0,
            lognormal_sigma: (s / 100.0, 100.0 * ll),
            cutoff_alpha: (pl_alpha - 10.0, pl_alpha + 10.0),
            cutoff_lambda: (0.0, rate.1),
        })
    }

    /// No limits beyond positivity (λ, β, σ > 0; cutoff λ >= 0): the plain
    /// MLE, which may end in a corner that mimics a power law.
    pub fn unbounded() -> Bounds {
        let pos = (0.0, f64::INFINITY);
        Bounds {
            exponential_lambda: pos,
            weibull_lambda: pos,
            weibull_beta: pos,
            lognormal_mu: (f64::NEG_INFINITY, f64::INFINITY),
            lognormal_z: f64::INFINITY,
            lognormal_sigma: pos,
            cutoff_alpha: (f64::NEG_INFINITY, f64::INFINITY),
            cutoff_lambda: pos,
        }
    }

    fn validate(&self) -> Result<(), FitError> {
        let all = [
            ("exponential_lambda", self.exponential_lambda, true),
            ("weibull_lambda", self.weibull_lambda, true),
            ("weibull_beta", self.weibull_beta, true),
            ("lognormal_mu", self.lognormal_mu, false),
            ("lognormal_sigma", self.lognormal_sigma, true),
            ("cutoff_alpha", self.cutoff_alpha, false),
            ("cutoff_lambda", self.cutoff_lambda, true),
        ];
        for (name, (lo, hi), positive) in all {
            if lo.is_nan()
                || hi.is_nan()
                || lo > hi
                || (positive && lo < 0.0)
                || hi <= 0.0 && positive
            {
                return Err(FitError::InvalidOption(format!(
                    "bounds {name} = ({lo}, {hi}) are not a valid interval"
                )));
            }
        }
        if self.lognormal_z.is_nan() || self.lognormal_z <= 0.0 {
            return Err(FitError::InvalidOption(format!(
                "bounds lognormal_z = {} must be > 0",
                self.lognormal_z
            )));
        }
        Ok(())
    }
}

/// Options of [`compare_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareOptions {
    /// Parameter bounds; `None` (the default) takes [`Bounds::for_tail`].
    pub bounds: Option<Bounds>,
    /// Points per axis of the coarse grid scanned for a starting value
    /// (default 9; 0 or 1 skips the scan).
    pub grid: usize,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            bounds: None,
            grid: 9,
        }
    }
}

impl CompareOptions {
    /// The plain MLE, bounded by positivity only ([`Bounds::unbounded`]).
    pub fn unbounded() -> Self {
        CompareOptions {
            bounds: Some(Bounds::unbounded()),
            ..CompareOptions::default()
        }
    }
}

/// Nelder–Mead on the box `[lo, hi]`: the objective is evaluated at the
/// projection of each trial point plus the squared distance to it, and the
/// result is the projection of the best point.
fn nelder_mead_box(
    f: &dyn Fn([f64; 2]) -> f64,
    start: [f64; 2],
    step: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
) -> ([f64; 2], f64) {
    let clamp = |q: [f64; 2]| [q[0].clamp(lo[0], hi[0]), q[1].clamp(lo[1], hi[1])];
    let g = |q: [f64; 2]| {
        let c = clamp(q);
        f(c) + (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2)
    };
    let (q, _) = nelder_mead(&g, clamp(start), step);
    let c = clamp(q);
    (c, f(c))
}

/// Box-bounded fit from several starts plus the best point of a coarse grid.
fn fit_box(
    f: &dyn Fn([f64; 2]) -> f64,
    starts: &[[f64; 2]],
    step: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
    grid: usize,
) -> ([f64; 2], f64) {
    let val = |q: [f64; 2]| {
        let v = f(q);
        if v.is_nan() { f64::INFINITY } else { v }
    };
    let clamp = |q: [f64; 2]| [q[0].clamp(lo[0], hi[0]), q[1].clamp(lo[1], hi[1])];
    let mut starts: Vec<[f64; 2]> = starts.iter().map(|&q| clamp(q)).collect();
    if grid >= 2 {
        // The grid spans the box, or four steps either side of the first start
        // along an axis without a finite end.
        let axis = |k: usize| {
            let a = if lo[k].is_finite() {
                lo[k]
            } else {
                starts[0][k] - 4.0 * step[k]
            };
            let b = if hi[k].is_finite() {
                hi[k]
            } else {
                starts[0][k] + 4.0 * step[k]
            };
            (a.max(lo[k]), b.min(hi[k]))
        };
        let (a0, a1) = (axis(0), axis(1));
        let mut best = ([0.0; 2], f64::INFINITY);
        for i in 0..grid {
            for j in 0..grid {
                let t = |k: usize, (a, b): (f64, f64)| a + (b - a) * k as f64 / (grid - 1) as f64;
                let q = [t(i, a0), t(j, a1)];
                let v = val(q);
                if v < best.1 {
                    best = (q, v);
                }
            }
        }
        if best.1.is_finite() {
            starts.push(best.0);
        }
    }
    let mut best = (starts[0], f64::INFINITY);
    for &s0 in &starts {
        let (q, v) = nelder_mead_box(&val, s0, step, lo, hi);
        if v < best.1 {
            best = (q, v);
        }
    }
    best
}

/// Whether `q` sits on an end of `[lo, hi]` (relative tolerance 1e-6).
fn on_bound(q: f64, lo: f64, hi: f64) -> bool {
    let near = |b: f64| b.is_finite() && (q - b).abs() <= 1e-6 * (1.0 + b.abs());
    near(lo) || near(hi)
}

/// The ends of μ for a given σ: `[ln xmin - zσ, ln xmax + zσ] ∩ lognormal_mu`.
fn mu_range(b: &Bounds, l0: f64, l1: f64, sigma: f64) -> (f64, f64) {
    (
        (l0 - b.lognormal_z * sigma).max(b.lognormal_mu.0),
        (l1 + b.lognormal_z * sigma).min(b.lognormal_mu.1),
    )
}

/// Fits `alt` by maximum likelihood to `tail` (values `>= xmin` seen
/// whole) and `cut` (values `>= xmin` right-censored, entering through the
/// survival function; continuous only) within `bounds` and returns its
/// parameters, log-likelihood, and whether the optimum sits on a bound.
fn fit_alternative(
    alt: Alternative,
    (tail, cut): (&[f64], &[f64]),
    xmin: f64,
    pl_alpha: f64,
    discrete: bool,
    b: &Bounds,
    grid: usize,
) -> ([f64; 2], f64, bool) {
    let n = tail.len() as f64;
    let mean = tail.iter().sum::<f64>() / n;
    let ll = |p: [f64; 2]| {
        let c = ln_norm_alt(alt, p, xmin, discrete);
        let seen = tail
            .iter()
            .map(|&x| ln_pdf_alt(alt, p, xmin, c, x))
            .sum::<f64>();
        if cut.is_empty() {
            seen
        } else {
            let mut censored = 0.0;
            ln_sf_sorted(alt, p, xmin, cut, |_, l| censored += l);
            seen + censored
        }
    };
    let ln2 = |(lo, hi): (f64, f64)| (lo.ln(), hi.ln());
    match alt {
        Alternative::Exponential => {
            // The log-likelihood is concave in λ: the bounded MLE is the
            // clamped closed form. Discrete: the geometric law,
            // e^{-λ} = m / (1 + m) with m the mean excess.
            let free = if discrete {
                (1.0 / (mean - xmin)).ln_1p()
            } else if cut.is_empty() {
                1.0 / (mean - xmin)
            } else {
                // Censored: the events over the whole exposure.
                let exposure: f64 = tail.iter().chain(cut).map(|&x| x - xmin).sum();
                n / exposure
            };
            let (lo, hi) = b.exponential_lambda;
            let lambda = free.clamp(lo.max(f64::MIN_POSITIVE), hi);
            ([lambda, 0.0], ll([lambda, 0.0]), on_bound(lambda, lo, hi))
        }
        Alternative::StretchedExponential => {
            // Coordinates (ln λ, ln β).
            let neg = |q: [f64; 2]| -ll([q[0].exp(), q[1].exp()]);
            let (l_lo, l_hi) = ln2(b.weibull_lambda);
            let (b_lo, b_hi) = ln2(b.weibull_beta);
            let l0 = (1.0 / (mean - xmin)).ln();
            let starts: Vec<[f64; 2]> = [1.0_f64, 0.5, 0.2]
                .iter()
                .map(|&b0| [l0 / b0.max(0.5), b0.ln()])
                .collect();
            let (q, v) = fit_box(&neg, &starts, [0.5, 0.3], [l_lo, b_lo], [l_hi, b_hi], grid);
            let edge = on_bound(q[0], l_lo, l_hi) || on_bound(q[1], b_lo, b_hi);
            ([q[0].exp(), q[1].exp()], -v, edge)
        }
        Alternative::Lognormal => {
            let top = tail.iter().chain(cut).copied().fold(xmin, f64::max);
            let (l0, l1) = (xmin.ln(), top.ln());
            let m = tail.iter().map(|x| x.ln()).sum::<f64>() / n;
            let sd = (tail.iter().map(|x| (x.ln() - m).powi(2)).sum::<f64>() / n)
                .max(1e-24)
                .sqrt();
            let (s_lo, s_hi) = ln2(b.lognormal_sigma);
            let (mu_lo, mu_hi) = mu_range(b, l0, l1, 1.0);
            if mu_lo.is_finite() && mu_hi.is_finite() {
                // Coordinates (t, ln σ), μ = lo(σ) + t (hi(σ) - lo(σ)), t in [0, 1].
                let to_mu = |t: f64, sigma: f64| {
                    let (a, c) = mu_range(b, l0, l1, sigma);
                    a + t * (c - a)
                };
                let neg = |q: [f64; 2]| {
                    let sigma = q[1].exp();
                    let (a, c) = mu_range(b, l0, l1, sigma);
                    if a > c {
                        return f64::INFINITY;
                    }
                    -ll([to_mu(q[0], sigma), sigma])
                };
                let starts: Vec<[f64; 2]> = [m, l0]
                    .iter()
                    .map(|&mu0| {
                        let (a, c) = mu_range(b, l0, l1, sd);
                        let t = if c > a { (mu0 - a) / (c - a) } else { 0.5 };
                        [t, sd.ln()]
                    })
                    .collect();
                let (q, v) = fit_box(&neg, &starts, [0.05, 0.3], [0.0, s_lo], [1.0, s_hi], grid);
                let edge = on_bound(q[0], 0.0, 1.0) || on_bound(q[1], s_lo, s_hi);
                let sigma = q[1].exp();
                ([to_mu(q[0], sigma), sigma], -v, edge)
            } else {
                // Coordinates (μ, ln σ) on a fixed box.
                let neg = |q: [f64; 2]| -ll([q[0], q[1].exp()]);
                let starts = [[m, sd.ln()], [l0, sd.ln()]];
                let (q, v) = fit_box(
                    &neg,
                    &starts,
                    [0.5, 0.3],
                    [mu_lo, s_lo],
                    [mu_hi, s_hi],
                    grid,
                );
                let edge = on_bound(q[0], mu_lo, mu_hi) || on_bound(q[1], s_lo, s_hi);
                ([q[0], q[1].exp()], -v, edge)
            }
        }
        Alternative::TruncatedPowerLaw => {
            // Coordinates (α, ln λ); λ = 0 (the power law) is handled by the caller.
            let neg = |q: [f64; 2]| -ll([q[0], q[1].exp()]);
            let (a_lo, a_hi) = b.cutoff_alpha;
            let (l_lo, l_hi) = ln2(b.cutoff_lambda);
            let starts: Vec<[f64; 2]> = [1e-3_f64, 0.1, 1.0]
                .iter()
                .map(|&c0| [pl_alpha, (c0 / (mean.max(xmin))).ln()])
                .collect();
            let (q, v) = fit_box(&neg, &starts, [0.1, 1.0], [a_lo, l_lo], [a_hi, l_hi], grid);
            let edge = on_bound(q[0], a_lo, a_hi) || on_bound(q[1], l_lo, l_hi);
            ([q[0], q[1].exp()], -v, edge)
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
    compare_with(sample, fit, alt, &CompareOptions::default())
}

/// [`compare`] with explicit options: parameter bounds and the starting grid.
///
/// Every two-parameter alternative is fitted by a box-bounded Nelder–Mead
/// (deterministic) from moment and log-moment starts plus the best point of
/// a coarse grid over the box; [`Comparison::at_bound`] flags an optimum on
/// a bound.
///
/// ```
/// use saltation_powerlaw::{compare_with, fit, Alternative, CompareOptions, FitOptions};
/// // A pure power law: the lognormal can only imitate it in the corner
/// // mu -> -inf, sigma -> inf, which the default bounds cut off and flag.
/// let sample: Vec<f64> = (0..2000).map(|i| (1.0 - (i as f64 + 0.5) / 2000.0).powf(-1.0 / 1.5)).collect();
/// let f = fit(&sample, &FitOptions::continuous().with_xmin(1.0)).unwrap();
/// let c = compare_with(&sample, &f, Alternative::Lognormal, &CompareOptions::default()).unwrap();
/// assert!(c.at_bound);
/// assert!(c.params[0].1 > -100.0);
/// ```
pub fn compare_with(
    sample: &[f64],
    fit: &Fit,
    alt: Alternative,
    opts: &CompareOptions,
) -> Result<Comparison, FitError> {
    if fit.dist.xmax.is_some() {
        return Err(FitError::InvalidOption(
            "alternatives are implemented for fits without xmax only".to_owned(),
        ));
    }
    let discrete = fit.dist.law == Law::Discrete;
    crate::fit::validate_sample(sample, fit.dist.law)?;
    let xmin = fit.dist.xmin;
    let tail: Vec<f64> = sample.iter().copied().filter(|&x| x >= xmin).collect();
    let pl = PowerLawSide {
        alpha: fit.dist.alpha,
        seen: tail.iter().map(|&x| fit.dist.ln_pdf(x)).collect(),
        cut: Vec::new(),
    };
    compare_tail(&tail, &[], xmin, &pl, discrete, alt, opts)
}

/// The power law's side of a comparison: its exponent and its log
/// likelihood per tail value, seen whole and censored.
pub(crate) struct PowerLawSide {
    /// The exponent α.
    pub(crate) alpha: f64,
    /// `ln p(x)` of each value seen whole, in the tail's order.
    pub(crate) seen: Vec<f64>,
    /// `ln S(y)` of each censored value, in its order.
    pub(crate) cut: Vec<f64>,
}

/// The comparison on a tail: `tail` the values seen whole (≥ xmin), `cut`
/// the censored ones (≥ xmin, ascending; empty for [`compare_with`]), `pl`
/// the power law's likelihoods of them, in their orders. Vuong's statistic takes each value's log
/// likelihood ratio, a censored value's being that of the two survival
/// functions at it.
pub(crate) fn compare_tail(
    tail: &[f64],
    cut: &[f64],
    xmin: f64,
    pl: &PowerLawSide,
    discrete: bool,
    alt: Alternative,
    opts: &CompareOptions,
) -> Result<Comparison, FitError> {
    if tail.len() < 2 {
        return Err(FitError::TailTooSmall {
            ntail: tail.len(),
            min_tail: 2,
        });
    }
    debug_assert!(
        cut.windows(2).all(|w| w[0] <= w[1]),
        "censored values ascending"
    );
    let bounds = match opts.bounds {
        Some(b) => b,
        None if cut.is_empty() => Bounds::for_tail(tail, xmin, pl.alpha)?,
        None => Bounds::for_tail(&[tail, cut].concat(), xmin, pl.alpha)?,
    };
    bounds.validate()?;
    let (mut params, mut loglik, mut at_bound) = fit_alternative(
        alt,
        (tail, cut),
        xmin,
        pl.alpha,
        discrete,
        &bounds,
        opts.grid,
    );
    let mut at_power_law = false;
    let pl_ll: f64 = pl.seen.iter().sum::<f64>() + pl.cut.iter().sum::<f64>();
    let (a_lo, a_hi) = bounds.cutoff_alpha;
    if alt.nests_power_law()
        && bounds.cutoff_lambda.0 <= 0.0
        && (a_lo..=a_hi).contains(&pl.alpha)
        && (loglik.is_nan() || loglik < pl_ll)
    {
        // The supremum over λ > 0 is the power law itself (λ → 0), the
        // lower bound of λ.
        params = [pl.alpha, 0.0];
        loglik = pl_ll;
        at_power_law = true;
        at_bound = true;
    }
    if !loglik.is_finite() || params.iter().any(|p| !p.is_finite()) {
        return Err(FitError::NoEstimate(format!(
            "{} fit did not converge",
            alt.name()
        )));
    }
    let n = (tail.len() + cut.len()) as f64;
    let diffs: Vec<f64> = if at_power_law {
        vec![0.0; tail.len() + cut.len()]
    } else {
        let c = ln_norm_alt(alt, params, xmin, discrete);
        let seen = tail
            .iter()
            .zip(&pl.seen)
            .map(|(&x, &l)| l - ln_pdf_alt(alt, params, xmin, c, x));
        let mut censored = vec![0.0; cut.len()];
        ln_sf_sorted(alt, params, xmin, cut, |k, l| censored[k] = pl.cut[k] - l);
        seen.chain(censored).collect()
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
    let (lims, theta) = (
        match alt {
            Alternative::Exponential => [bounds.exponential_lambda, (0.0, 0.0)],
            Alternative::StretchedExponential => [bounds.weibull_lambda, bounds.weibull_beta],
            Alternative::Lognormal => {
                let l1 = tail.iter().chain(cut).copied().fold(xmin, f64::max).ln();
                [
                    mu_range(&bounds, xmin.ln(), l1, params[1]),
                    bounds.lognormal_sigma,
                ]
            }
            Alternative::TruncatedPowerLaw => [bounds.cutoff_alpha, bounds.cutoff_lambda],
        },
        params,
    );
    let bounds = names
        .iter()
        .zip(lims)
        .filter(|(k, _)| !k.is_empty())
        .map(|(k, (lo, hi))| (*k, lo, hi))
        .collect();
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
        at_bound,
        bounds,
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
    fn the_survival_functions_are_the_integrals_of_the_densities() {
        // S(y) = ∫_y^∞ p(x) dx, by Gauss–Legendre in u = ln(x / y) over
        // [0, 80] in 800 panels.
        let xmin = 2.0;
        let cases = [
            (Alternative::Exponential, [0.3, 0.0]),
            (Alternative::StretchedExponential, [0.2, 0.6]),
            (Alternative::Lognormal, [1.5, 0.9]),
            (Alternative::TruncatedPowerLaw, [1.7, 0.05]),
            (Alternative::TruncatedPowerLaw, [-0.5, 0.4]),
        ];
        for (alt, p) in cases {
            let c = ln_norm_alt(alt, p, xmin, false);
            for y in [xmin, 2.5, 7.0, 30.0] {
                let (panels, top) = (800, 80.0);
                let w = top / panels as f64;
                let mut integral = 0.0;
                for k in 0..panels {
                    let mid = (k as f64 + 0.5) * w;
                    for (x, wt) in GL16_X.iter().zip(GL16_W.iter()) {
                        for u in [mid - 0.5 * w * x, mid + 0.5 * w * x] {
                            let xx = y * u.exp();
                            integral += wt * 0.5 * w * xx * ln_pdf_alt(alt, p, xmin, c, xx).exp();
                        }
                    }
                }
                let sf = ln_sf_alt(alt, p, xmin, y).exp();
                assert!(
                    (sf - integral).abs() <= 1e-9 * integral.max(1e-300),
                    "{alt:?} {p:?} at {y}: S = {sf:e}, integral {integral:e}"
                );
            }
        }
    }

    #[test]
    fn the_sorted_survival_of_the_cutoff_law_matches_its_per_value_formula() {
        // Values spread over four decades with ties, and parameters from
        // a rising density (α < 0) to a cutoff that bites inside the range.
        let xmin = 1.5;
        let mut ys: Vec<f64> = (0..300).map(|i| xmin * 1.03_f64.powi(i)).collect();
        ys.extend([xmin, 7.0, 7.0, 4000.0]);
        ys.sort_by(f64::total_cmp);
        for p in [
            [1.8, 1e-4],
            [2.5, 0.01],
            [0.6, 0.3],
            [-0.5, 0.05],
            [1.2, 30.0],
        ] {
            let mut got = vec![f64::NAN; ys.len()];
            ln_sf_sorted(Alternative::TruncatedPowerLaw, p, xmin, &ys, |k, l| {
                got[k] = l
            });
            for (k, &y) in ys.iter().enumerate() {
                let want = ln_sf_alt(Alternative::TruncatedPowerLaw, p, xmin, y);
                let tol = 1e-10 * (1.0 + want.abs());
                assert!(
                    (got[k] - want).abs() <= tol,
                    "{p:?} at {y}: {} against {want}",
                    got[k]
                );
            }
        }
    }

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
