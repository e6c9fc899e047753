//! Small statistics helpers for validating tracer ensembles, and the
//! reference acceleration PDFs.

/// Running central moments up to order 4 (Welford/Terriberry update), for
/// sample sets too large to store. Merge partial results in a fixed order to
/// keep reductions reproducible.
///
/// ```
/// use saltation_turbulence::stats::Moments;
/// let mut m = Moments::default();
/// for x in [-1.0, 1.0, -1.0, 1.0] { m.push(x); }
/// assert!((m.variance() - 1.0).abs() < 1e-15);
/// assert!((m.flatness() - 1.0).abs() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    n: f64,
    mean: f64,
    m2: f64,
    m3: f64,
    m4: f64,
}

impl Moments {
    /// Adds one sample.
    pub fn push(&mut self, x: f64) {
        let n1 = self.n;
        self.n += 1.0;
        let n = self.n;
        let delta = x - self.mean;
        let dn = delta / n;
        let dn2 = dn * dn;
        let t1 = delta * dn * n1;
        self.mean += dn;
        self.m4 += t1 * dn2 * (n * n - 3.0 * n + 3.0) + 6.0 * dn2 * self.m2 - 4.0 * dn * self.m3;
        self.m3 += t1 * dn * (n - 2.0) - 3.0 * dn * self.m2;
        self.m2 += t1;
    }

    /// Combines two sets (Chan et al.).
    pub fn merge(&mut self, o: &Moments) {
        if o.n == 0.0 {
            return;
        }
        if self.n == 0.0 {
            *self = *o;
            return;
        }
        let (na, nb) = (self.n, o.n);
        let n = na + nb;
        let d = o.mean - self.mean;
        let d2 = d * d;
        let m2 = self.m2 + o.m2 + d2 * na * nb / n;
        let m3 = self.m3
            + o.m3
            + d * d2 * na * nb * (na - nb) / (n * n)
            + 3.0 * d * (na * o.m2 - nb * self.m2) / n;
        let m4 = self.m4
            + o.m4
            + d2 * d2 * na * nb * (na * na - na * nb + nb * nb) / (n * n * n)
            + 6.0 * d2 * (na * na * o.m2 + nb * nb * self.m2) / (n * n)
            + 4.0 * d * (na * o.m3 - nb * self.m3) / n;
        *self = Moments {
            n,
            mean: self.mean + d * nb / n,
            m2,
            m3,
            m4,
        };
    }

    /// Number of samples.
    pub fn count(&self) -> f64 {
        self.n
    }

    /// Sample mean.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Population variance (divides by n).
    pub fn variance(&self) -> f64 {
        self.m2 / self.n
    }

    /// Flatness (kurtosis) m4 n / m2².
    pub fn flatness(&self) -> f64 {
        self.m4 * self.n / (self.m2 * self.m2)
    }

    /// Skewness.
    pub fn skewness(&self) -> f64 {
        self.n.sqrt() * self.m3 / self.m2.powf(1.5)
    }
}

/// The La Porta et al. (2001) fit of the unit-variance acceleration PDF at
/// Re_λ = 970: C exp(−x²/((1 + |xβ/σ|^γ) σ²)), β = 0.539, γ = 1.588,
/// σ = 0.508, C = 0.786.
///
/// ```
/// let p10 = saltation_turbulence::stats::la_porta_pdf(10.0);
/// assert!((p10 / 1.1e-4 - 1.0).abs() < 0.1);
/// ```
pub fn la_porta_pdf(x: f64) -> f64 {
    const BETA: f64 = 0.539;
    const GAMMA: f64 = 1.588;
    const SIGMA: f64 = 0.508;
    const C: f64 = 0.786;
    C * (-x * x / ((1.0 + (x * BETA / SIGMA).abs().powf(GAMMA)) * SIGMA * SIGMA)).exp()
}

/// The superstatistical prediction of the model for the unit-variance PDF of
/// one acceleration component: ∫ N(x; 0, s²(χ)) N(χ; −σ²/2, σ²) dχ with
/// s²(χ) ∝ e^{3χ/2} normalised to unit variance (turbulence_sde.md §3.3).
/// Evaluated with a 400-point midpoint rule over χ ∈ mean ± 10σ.
///
/// ```
/// use saltation_turbulence::stats::superstatistical_pdf;
/// // Gaussian limit.
/// let g = (-0.5f64).exp() / (2.0 * std::f64::consts::PI).sqrt();
/// assert!((superstatistical_pdf(1.0, 0.0) - g).abs() < 1e-12);
/// ```
pub fn superstatistical_pdf(x: f64, sigma_chi2: f64) -> f64 {
    let inv_sqrt_2pi = 1.0 / (2.0 * std::f64::consts::PI).sqrt();
    if sigma_chi2 <= 0.0 {
        return inv_sqrt_2pi * (-0.5 * x * x).exp();
    }
    let sd = sigma_chi2.sqrt();
    // ⟨e^{3χ/2}⟩ = e^{3σ²/8} with ⟨χ⟩ = −σ²/2: variance of a at χ is e^{3χ/2 − 3σ²/8}.
    let n = 400;
    let (lo, hi) = (-10.0, 10.0);
    let dz = (hi - lo) / n as f64;
    let mut sum = 0.0;
    for k in 0..n {
        let z = lo + (k as f64 + 0.5) * dz;
        let chi = -0.5 * sigma_chi2 + sd * z;
        let var = (1.5 * chi - 0.375 * sigma_chi2).exp();
        let pz = inv_sqrt_2pi * (-0.5 * z * z).exp();
        sum += pz * inv_sqrt_2pi / var.sqrt() * (-0.5 * x * x / var).exp();
    }
    sum * dz
}
