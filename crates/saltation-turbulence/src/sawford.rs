//! Sawford (1991) second-order model for one velocity component at a frozen
//! dissipation rate, solved exactly for any time step.
//!
//! ```text
//! du = a dt
//! da = −(1/T + 1/t) a dt − u/(T t) dt + sqrt(2 σ_u² (1/T + 1/t)/(T t)) dW
//! ```
//!
//! The state x = (u, a) is advanced by `x ← Φ(h) x + L(h) z` with z two
//! independent standard normals, Φ = e^{A h} the closed-form propagator and
//! L the Cholesky factor of the exact noise covariance Q(h) (turbulence_sde.md §5).

use crate::error::{TurbulenceError, derived};

/// Below this h/t the noise covariance is summed from its Taylor series
/// (see [`Sawford::noise_covariance`]).
pub const SERIES_MAX_STEP_RATIO: f64 = 0.25;

/// Relative size at which a Taylor term of Q is negligible (below half an ulp).
const SERIES_TOL: f64 = 1e-16;

/// 1/(k + 1) for k = 1, 2, ... (the series terms), enough for h/t ≤ 1/4.
const INV_K_PLUS_1: [f64; 30] = {
    let mut t = [0.0; 30];
    let mut k = 0;
    while k < 30 {
        t[k] = 1.0 / (k as f64 + 2.0);
        k += 1;
    }
    t
};

/// 8-point Gauss–Legendre nodes on [−1, 1] (positive half) and weights.
const GL8_NODES: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL8_WEIGHTS: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_27,
    0.222_381_034_453_374_48,
    0.101_228_536_290_376_26,
];

/// Coefficients of the Sawford model for one component: the two time scales
/// T > t and the velocity variance σ_u².
///
/// ```
/// use saltation_turbulence::Sawford;
/// let m = Sawford::new(10.0, 0.5, 2.0).unwrap();
/// let phi = m.propagator(0.0);
/// assert_eq!(phi, [[1.0, 0.0], [0.0, 1.0]]);
/// // The stationary covariance is preserved exactly: Φ Σ Φᵀ + Q = Σ.
/// let h = 0.3;
/// let p = m.propagator(h);
/// let q = m.noise_covariance(h);
/// let s = [m.sigma_u2(), m.sigma_a2()];
/// let q11 = p[0][0] * p[0][0] * s[0] + p[0][1] * p[0][1] * s[1] + q[0];
/// assert!((q11 / s[0] - 1.0).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sawford {
    /// 1/T.
    p: f64,
    /// 1/t.
    q: f64,
    /// 1/t − 1/T = (T − t)/(T t), computed without cancellation.
    delta: f64,
    /// 1/δ = T t/(T − t).
    inv_delta: f64,
    sigma_u2: f64,
}

impl Sawford {
    /// From the two time scales `big_t` = T > `small_t` = t > 0 (seconds)
    /// and the velocity variance σ_u² (m²/s²).
    pub fn new(big_t: f64, small_t: f64, sigma_u2: f64) -> Result<Self, TurbulenceError> {
        let big_t = crate::error::positive("T", big_t)?;
        let small_t = crate::error::positive("t", small_t)?;
        crate::error::positive("sigma_u^2", sigma_u2)?;
        if small_t >= big_t {
            return Err(TurbulenceError::DerivedOutOfRange {
                name: "T - t (must be > 0)",
                value: big_t - small_t,
            });
        }
        Self::from_difference_product(big_t - small_t, big_t * small_t, sigma_u2)
    }

    /// From S = T − t > 0 and P = T t > 0 (the way the physics fixes them),
    /// solved without cancellation: t = 2P/(S + sqrt(S² + 4P)), T = t + S.
    pub fn from_difference_product(s: f64, p: f64, sigma_u2: f64) -> Result<Self, TurbulenceError> {
        crate::error::positive("T - t", s)?;
        crate::error::positive("T t", p)?;
        crate::error::positive("sigma_u^2", sigma_u2)?;
        let m = Self::from_difference_product_unchecked(s, p, sigma_u2);
        derived("1/T", m.p)?;
        derived("1/t", m.q)?;
        derived("1/t - 1/T", m.delta)?;
        derived("sigma_a^2", m.sigma_a2())?;
        Ok(m)
    }

    /// Same as [`Sawford::from_difference_product`] without the checks (hot loop).
    #[inline]
    pub(crate) fn from_difference_product_unchecked(s: f64, p: f64, sigma_u2: f64) -> Self {
        // 1/t = (S + sqrt(S² + 4P))/(2P) (the cancellation-free root), 1/T = (1/t)/(1 + S/t).
        let inv_p = 1.0 / p;
        let q = 0.5 * inv_p * (s + (s * s + 4.0 * p).sqrt());
        Sawford {
            p: q / (1.0 + q * s),
            q,
            delta: s * inv_p,
            inv_delta: p / s,
            sigma_u2,
        }
    }

    /// The hot-loop constructor for S = s0 w², P = p0 w³ (w = e^{−χ/2}, v = 1/w),
    /// with every constant of the component precomputed: one division.
    #[inline]
    pub(crate) fn from_scaled(k: &ScaledConstants, w: f64, v: f64) -> Self {
        // 1/t = v (s0 + sqrt(s0² + 4 p0 v))/(2 p0); 1/(T t) = v³/p0; δ = (s0/p0) v.
        let q = v * (k.s0 + (k.s0_sq + 4.0 * k.p0 * v).sqrt()) * k.inv_2p0;
        let pq = v * v * v * k.inv_p0;
        Sawford {
            p: pq / q,
            q,
            delta: k.s0_over_p0 * v,
            inv_delta: k.p0_over_s0 * w,
            sigma_u2: k.sigma2,
        }
    }

    /// The large time scale T (s).
    pub fn big_t(&self) -> f64 {
        1.0 / self.p
    }

    /// The small time scale t (s).
    pub fn small_t(&self) -> f64 {
        1.0 / self.q
    }

    /// Stationary velocity variance σ_u² (m²/s²).
    pub fn sigma_u2(&self) -> f64 {
        self.sigma_u2
    }

    /// Stationary acceleration variance σ_u²/(T t) (m²/s⁴).
    pub fn sigma_a2(&self) -> f64 {
        self.sigma_u2 * self.p * self.q
    }

    /// Diffusion coefficient b² = 2 σ_u² (1/T + 1/t)/(T t) of the acceleration.
    pub fn noise_intensity(&self) -> f64 {
        2.0 * self.sigma_u2 * (self.p + self.q) * self.p * self.q
    }

    /// g(h) = (1 − e^{−δh})/δ with δ = 1/t − 1/T, cancellation-free for all h ≥ 0.
    #[inline]
    fn g(&self, h: f64) -> f64 {
        -(-self.delta * h).exp_m1() * self.inv_delta
    }

    /// Closed-form propagator Φ(h) = e^{A h} (row-major), for any h ≥ 0.
    ///
    /// Written as Φ11 = e₁(1 + g/T), Φ12 = e₁ g, Φ21 = −e₁ g/(T t),
    /// Φ22 = e₁(1 − g/t) with e₁ = e^{−h/T} and g = (1 − e^{−(1/t − 1/T)h})/(1/t − 1/T),
    /// which equals the spec's (T e₁ − t e₂)/(T − t) form but has no
    /// cancellation even when T − t ≪ T. Φ22 switches to (e₂/t − e₁/T)/(1/t − 1/T)
    /// for h > t, where that form is the accurate one.
    #[inline]
    pub fn propagator(&self, h: f64) -> [[f64; 2]; 2] {
        let e1 = (-self.p * h).exp();
        if e1 == 0.0 {
            return [[0.0, 0.0], [0.0, 0.0]];
        }
        let g = self.g(h);
        let phi22 = if self.q * h <= 1.0 {
            e1 * (1.0 - self.q * g)
        } else {
            let e2 = (-self.q * h).exp();
            (self.q * e2 - self.p * e1) / self.delta
        };
        [
            [e1 * (1.0 + self.p * g), e1 * g],
            [-self.p * self.q * e1 * g, phi22],
        ]
    }

    /// Exact noise covariance Q(h) = ∫₀^h Φ(s) B Bᵀ Φ(s)ᵀ ds as `[Q11, Q12, Q22]`.
    ///
    /// Three branches, chosen by h/t:
    /// * h/t ≤ [`SERIES_MAX_STEP_RATIO`]: the Taylor series of Q in h, summed
    ///   until the terms are below 1e-17 of the sum (an optimisation of ours for
    ///   the DEM-sized steps; it agrees with the quadrature to round-off, see the
    ///   tests);
    /// * h/t ≤ 1: 8-point Gauss–Legendre on the cancellation-free integrand;
    /// * h/t > 1: Σ − Φ Σ Φᵀ with Σ = diag(σ_u², σ_a²).
    ///
    /// `Σ − Φ Σ Φᵀ` is never used for small h, where it loses all digits.
    pub fn noise_covariance(&self, h: f64) -> [f64; 3] {
        self.noise_covariance_with(h, &self.propagator(h))
    }

    /// [`Sawford::noise_covariance`] reusing an already computed Φ(h).
    #[inline]
    fn noise_covariance_with(&self, h: f64, phi: &[[f64; 2]; 2]) -> [f64; 3] {
        let x = self.q * h;
        if h <= 0.0 {
            [0.0; 3]
        } else if x <= SERIES_MAX_STEP_RATIO {
            self.q_series(h)
        } else if x <= 1.0 {
            self.q_quadrature(h)
        } else {
            self.q_lyapunov(phi)
        }
    }

    /// Taylor series of Q: Q' = A Q + Q Aᵀ + B Bᵀ, Q(0) = 0.
    ///
    /// Q11 starts at h³ and converges slowest (its k-th term is about
    /// (h/t)^{k−3} of the sum), so the loop stops on Q11's term alone.
    #[inline]
    fn q_series(&self, h: f64) -> [f64; 3] {
        let pq = self.p * self.q;
        let tr = self.p + self.q;
        // Terms M_k = Q_k h^k in units of b².
        let (mut m11, mut m12, mut m22) = (0.0_f64, 0.0_f64, h);
        let (mut s11, mut s12, mut s22) = (0.0_f64, 0.0_f64, h);
        for (k, &inv) in INV_K_PLUS_1.iter().enumerate() {
            let f = h * inv;
            let n11 = f * (2.0 * m12);
            let n12 = f * (m22 - pq * m11 - tr * m12);
            let n22 = f * (-2.0 * (pq * m12 + tr * m22));
            m11 = n11;
            m12 = n12;
            m22 = n22;
            s11 += m11;
            s12 += m12;
            s22 += m22;
            if k >= 1 && m11.abs() <= SERIES_TOL * s11 {
                break;
            }
        }
        let b2 = self.noise_intensity();
        [b2 * s11, b2 * s12, b2 * s22]
    }

    /// 8-point Gauss–Legendre quadrature of Φ_i2(s) Φ_j2(s) on [0, h].
    fn q_quadrature(&self, h: f64) -> [f64; 3] {
        let half = 0.5 * h;
        let (mut s11, mut s12, mut s22) = (0.0, 0.0, 0.0);
        for (&xk, &wk) in GL8_NODES.iter().zip(GL8_WEIGHTS.iter()) {
            for s in [half * (1.0 - xk), half * (1.0 + xk)] {
                let e1 = (-self.p * s).exp();
                let g = self.g(s);
                let f12 = e1 * g;
                let f22 = e1 * (1.0 - self.q * g);
                s11 += wk * f12 * f12;
                s12 += wk * f12 * f22;
                s22 += wk * f22 * f22;
            }
        }
        let c = self.noise_intensity() * half;
        [c * s11, c * s12, c * s22]
    }

    /// Q = Σ − Φ Σ Φᵀ (only for h > t).
    fn q_lyapunov(&self, phi: &[[f64; 2]; 2]) -> [f64; 3] {
        let su = self.sigma_u2;
        let sa = self.sigma_a2();
        let [[p11, p12], [p21, p22]] = *phi;
        [
            su * (1.0 - p11) * (1.0 + p11) - sa * p12 * p12,
            -su * p11 * p21 - sa * p12 * p22,
            sa * (1.0 - p22) * (1.0 + p22) - su * p21 * p21,
        ]
    }

    /// Φ(h) and the lower Cholesky factor of Q(h), ready for stepping.
    #[inline]
    pub fn transition(&self, h: f64) -> Transition {
        let phi = self.propagator(h);
        let [q11, q12, q22] = self.noise_covariance_with(h, &phi);
        let l11 = q11.max(0.0).sqrt();
        let l21 = if l11 > 0.0 { q12 / l11 } else { 0.0 };
        let l22 = (q22 - l21 * l21).max(0.0).sqrt();
        Transition {
            phi,
            chol: [l11, l21, l22],
        }
    }

    /// Analytic velocity autocorrelation R_u(s) = (T e^{−s/T} − t e^{−s/t})/(T − t).
    pub fn velocity_autocorrelation(&self, lag: f64) -> f64 {
        self.propagator(lag.abs())[0][0]
    }

    /// Analytic acceleration autocorrelation R_a(s) = (T e^{−s/t} − t e^{−s/T})/(T − t).
    pub fn acceleration_autocorrelation(&self, lag: f64) -> f64 {
        self.propagator(lag.abs())[1][1]
    }

    /// First zero crossing of R_a: s₀ = (T t/(T − t)) ln(T/t).
    pub fn acceleration_zero_crossing(&self) -> f64 {
        // T/t = q/p = 1 + δ/p.
        (self.delta / self.p).ln_1p() / self.delta
    }
}

/// Constants of one component for [`Sawford::from_scaled`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ScaledConstants {
    pub(crate) sigma2: f64,
    pub(crate) s0: f64,
    pub(crate) p0: f64,
    pub(crate) s0_sq: f64,
    pub(crate) inv_2p0: f64,
    pub(crate) inv_p0: f64,
    pub(crate) s0_over_p0: f64,
    pub(crate) p0_over_s0: f64,
}

impl ScaledConstants {
    pub(crate) fn new(sigma2: f64, s0: f64, p0: f64) -> Self {
        ScaledConstants {
            sigma2,
            s0,
            p0,
            s0_sq: s0 * s0,
            inv_2p0: 0.5 / p0,
            inv_p0: 1.0 / p0,
            s0_over_p0: s0 / p0,
            p0_over_s0: p0 / s0,
        }
    }
}

/// One exact step of the (u, a) pair: `x ← Φ x + L z`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// Propagator Φ(h), row-major.
    pub phi: [[f64; 2]; 2],
    /// Lower Cholesky factor of Q(h): `[L11, L21, L22]`.
    pub chol: [f64; 3],
}

impl Transition {
    /// Applies the step to `(u, a)` with standard normals `z1`, `z2`.
    #[inline]
    pub fn apply(&self, u: f64, a: f64, z1: f64, z2: f64) -> (f64, f64) {
        let [[p11, p12], [p21, p22]] = self.phi;
        let [l11, l21, l22] = self.chol;
        (
            p11 * u + p12 * a + l11 * z1,
            p21 * u + p22 * a + l21 * z1 + l22 * z2,
        )
    }
}
