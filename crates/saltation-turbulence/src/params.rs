//! Physical inputs and the derived, validated model (turbulence_sde.md §2–§4).

use crate::error::{TurbulenceError, derived, non_negative, positive};
use crate::sawford::{Sawford, ScaledConstants};

/// Kinematic viscosity of air used as the default (m²/s), turbulence_sde.md §4.
pub const AIR_VISCOSITY: f64 = 1.5e-5;
/// Air density of the seed paper (kg/m³).
pub const PAPER_AIR_DENSITY: f64 = 1.174;
/// Default Lagrangian structure-function constant C0.
pub const DEFAULT_C0: f64 = 6.0;
/// Default intermittency exponent μ of the σ_χ² law.
pub const DEFAULT_MU: f64 = 0.25;
/// Default offset A of the σ_χ² law (calibrated to flatness 55 at Re_λ = 970).
pub const DEFAULT_SIGMA_CHI2_OFFSET: f64 = 0.19;

/// How far (in standard deviations of χ) the derived scales are checked to
/// stay representable at construction.
const CHI_RANGE_SDS: f64 = 40.0;

/// The second input next to ⟨ε⟩ that fixes the velocity variance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Closure {
    /// Taylor Reynolds number Re_λ: σ_u² = Re_λ (ν⟨ε⟩/15)^{1/2}.
    ReLambda(f64),
    /// Velocity standard deviation σ_u of one component (m/s).
    SigmaU(f64),
    /// Lagrangian time T_L* = 2σ_u²/(C0⟨ε⟩) (s): σ_u² = C0⟨ε⟩T_L/2.
    LagrangianTime(f64),
}

/// The unconditional acceleration constant a0, ⟨a_i²⟩ = a0 ⟨ε⟩^{3/2} ν^{−1/2}
/// (turbulence_sde.md §4). The model converts it to the conditional a0c.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum A0Law {
    /// A fixed value.
    Fixed(f64),
    /// K41-type fit of Sawford et al. (2003): 5/(1 + 110/Re_λ) (4.49 at Re_λ = 970).
    K41Fit,
    /// RK62-type fit of Sawford et al. (2003): 1.9 Re_λ^0.135/(1 + 85 Re_λ^−1.135).
    Rk62Fit,
}

/// Variance σ_χ² of χ = ln(ε/⟨ε⟩).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SigmaChi2Law {
    /// Refined-similarity law σ_χ² = offset + μ ln(T_L*/τ_η)
    /// (defaults offset = 0.19, μ = 0.25: σ_χ² = 1.30 at Re_λ = 970).
    Refined {
        /// Offset A.
        offset: f64,
        /// Intermittency exponent μ.
        mu: f64,
    },
    /// A fixed value; 0 gives the pure Sawford model (χ ≡ 0).
    Fixed(f64),
}

/// Correlation time T_χ of χ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ChiTime {
    /// A multiple of the (reference) Lagrangian time T_L* (default 1).
    LagrangianTimes(f64),
    /// Seconds.
    Seconds(f64),
}

/// Physical inputs of the tracer model. Build the validated [`TracerModel`]
/// with [`ModelInputs::build`].
///
/// ```
/// use saltation_turbulence::{Closure, ModelInputs, PAPER_AIR_DENSITY};
/// // The paper's ⟨ε⟩ = 0.05 kg/(m s³) read as dissipation per unit volume.
/// let inputs = ModelInputs::from_volumetric_dissipation(
///     0.05, PAPER_AIR_DENSITY, 1.5e-5, Closure::ReLambda(970.0)).unwrap();
/// let model = inputs.build().unwrap();
/// assert!((model.sigma_chi2() - 1.296).abs() < 1e-3);
/// assert!(model.kolmogorov_time() > 0.015 && model.kolmogorov_time() < 0.02);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelInputs {
    /// Mean dissipation per unit mass ⟨ε⟩ (m²/s³).
    pub mean_dissipation: f64,
    /// Kinematic viscosity ν (m²/s).
    pub viscosity: f64,
    /// Second input fixing σ_u.
    pub closure: Closure,
    /// Per-component factors on σ_u (default `[1, 1, 1]`, isotropic).
    /// Each component uses T_L*_i = 2σ_i²/(C0⟨ε⟩); T_χ and σ_χ² use the reference σ_u.
    pub anisotropy: [f64; 3],
    /// Lagrangian structure-function constant C0 (default 6).
    pub c0: f64,
    /// Unconditional acceleration constant a0 (default [`A0Law::K41Fit`]).
    pub a0: A0Law,
    /// σ_χ² law (default refined similarity, A = 0.19, μ = 0.25).
    pub sigma_chi2: SigmaChi2Law,
    /// T_χ (default 1 T_L*).
    pub chi_time: ChiTime,
}

impl ModelInputs {
    /// Inputs with ⟨ε⟩ per unit mass (m²/s³), ν (m²/s), the closure, and
    /// the default constants of turbulence_sde.md §4.
    pub fn new(mean_dissipation: f64, viscosity: f64, closure: Closure) -> Self {
        ModelInputs {
            mean_dissipation,
            viscosity,
            closure,
            anisotropy: [1.0; 3],
            c0: DEFAULT_C0,
            a0: A0Law::K41Fit,
            sigma_chi2: SigmaChi2Law::Refined {
                offset: DEFAULT_SIGMA_CHI2_OFFSET,
                mu: DEFAULT_MU,
            },
            chi_time: ChiTime::LagrangianTimes(1.0),
        }
    }

    /// Inputs from the dissipation per unit volume (W/m³ = kg/(m s³), the
    /// unit the seed paper quotes) and the air density ρ_a (kg/m³):
    /// ⟨ε⟩ = value/ρ_a. Reading the paper's numbers as m²/s³ instead gives an
    /// ⟨ε⟩ larger by ρ_a (17 % for air).
    pub fn from_volumetric_dissipation(
        dissipation_per_volume: f64,
        air_density: f64,
        viscosity: f64,
        closure: Closure,
    ) -> Result<Self, TurbulenceError> {
        let e = positive("dissipation per unit volume", dissipation_per_volume)?;
        let rho = positive("air density", air_density)?;
        Ok(Self::new(e / rho, viscosity, closure))
    }

    /// Validates the inputs and derives every scale of the model.
    pub fn build(&self) -> Result<TracerModel, TurbulenceError> {
        let eps = positive("mean dissipation", self.mean_dissipation)?;
        let nu = positive("viscosity", self.viscosity)?;
        let c0 = positive("C0", self.c0)?;
        for f in self.anisotropy {
            positive("anisotropy factor", f)?;
        }
        let sqrt_nu_eps = derived("(nu eps)^(1/2)", nu.sqrt() * eps.sqrt())?;
        let tau_eta = derived("tau_eta", (nu / eps).sqrt())?;
        let sigma_u2 = match self.closure {
            Closure::ReLambda(re) => {
                positive("Re_lambda", re)?;
                re * sqrt_nu_eps / 15f64.sqrt()
            }
            Closure::SigmaU(s) => {
                positive("sigma_u", s)?;
                s * s
            }
            Closure::LagrangianTime(tl) => {
                positive("T_L", tl)?;
                0.5 * c0 * eps * tl
            }
        };
        let sigma_u2 = derived("sigma_u^2", sigma_u2)?;
        let re_lambda = derived("Re_lambda", sigma_u2 * 15f64.sqrt() / sqrt_nu_eps)?;
        let t_l = derived("T_L", 2.0 * sigma_u2 / (c0 * eps))?;
        // T_L*/τ_η = 2σ_u²/(C0 (νε)^{1/2}), without forming the ratio of two derived numbers.
        let tl_over_tau = derived("T_L/tau_eta", 2.0 * sigma_u2 / (c0 * sqrt_nu_eps))?;
        let a0 = match self.a0 {
            A0Law::Fixed(a) => positive("a0", a)?,
            A0Law::K41Fit => 5.0 / (1.0 + 110.0 / re_lambda),
            A0Law::Rk62Fit => 1.9 * re_lambda.powf(0.135) / (1.0 + 85.0 * re_lambda.powf(-1.135)),
        };
        let a0 = derived("a0", a0)?;
        let sigma_chi2 = match self.sigma_chi2 {
            SigmaChi2Law::Fixed(s) => non_negative("sigma_chi^2", s)?,
            SigmaChi2Law::Refined { offset, mu } => {
                let offset = if offset.is_finite() {
                    offset
                } else {
                    return Err(TurbulenceError::NotPositive {
                        name: "sigma_chi^2 offset (finite)",
                        value: offset,
                    });
                };
                let mu = non_negative("mu", mu)?;
                let s = offset + mu * tl_over_tau.ln();
                if s < 0.0 {
                    return Err(TurbulenceError::SigmaChi2Negative {
                        value: s,
                        ratio: tl_over_tau,
                    });
                }
                s
            }
        };
        let t_chi = match self.chi_time {
            ChiTime::LagrangianTimes(m) => derived("T_chi", positive("T_chi/T_L", m)? * t_l)?,
            ChiTime::Seconds(s) => positive("T_chi", s)?,
        };
        // Conditional acceleration constant: ⟨a²⟩ = a0c ⟨e^{3χ/2}⟩ ν^{-1/2}⟨ε⟩^{3/2}.
        let a0c = derived("a0c", a0 * (-0.375 * sigma_chi2).exp())?;
        let mut components = [ScaledConstants::new(1.0, 1.0, 1.0); 3];
        for (c, f) in components.iter_mut().zip(self.anisotropy) {
            let sigma2 = derived("sigma_i^2", sigma_u2 * f * f)?;
            // S = T − t = 2σ²/(C0 ε),  P = T t = σ² ν^{1/2}/(a0c ε^{3/2}) = σ² τ_η/(a0c ε).
            let s0 = derived("T - t", 2.0 * sigma2 / (c0 * eps))?;
            let p0 = derived("T t", sigma2 * tau_eta / (a0c * eps))?;
            let k = ScaledConstants::new(sigma2, s0, p0);
            for (name, v) in [
                ("1/(2 T t)", k.inv_2p0),
                ("1/(T t)", k.inv_p0),
                ("(T - t)/(T t)", k.s0_over_p0),
                ("T t/(T - t)", k.p0_over_s0),
                ("(T - t)^2", k.s0_sq),
            ] {
                derived(name, v)?;
            }
            *c = k;
        }
        let model = TracerModel {
            mean_dissipation: eps,
            viscosity: nu,
            c0,
            a0,
            a0c,
            sigma_u2,
            re_lambda,
            t_l,
            tau_eta,
            sigma_chi2,
            t_chi,
            components,
            isotropic: self.anisotropy[0].to_bits() == self.anisotropy[1].to_bits()
                && self.anisotropy[1].to_bits() == self.anisotropy[2].to_bits(),
            rescaling: true,
        };
        // The coefficients must stay representable over the whole range χ visits.
        let sd = sigma_chi2.sqrt();
        for chi in [
            model.chi_mean() - CHI_RANGE_SDS * sd,
            model.chi_mean() + CHI_RANGE_SDS * sd,
        ] {
            for c in 0..3 {
                let m = model.sawford_at(c, chi);
                derived("1/T at extreme chi", 1.0 / m.big_t())?;
                derived("1/t at extreme chi", 1.0 / m.small_t())?;
                derived("sigma_a^2 at extreme chi", m.sigma_a2())?;
                derived("noise intensity at extreme chi", m.noise_intensity())?;
            }
        }
        Ok(model)
    }
}

/// The validated tracer model: variant A of turbulence_sde.md §3.3 (Sawford's
/// coefficients evaluated with the local ε = ⟨ε⟩e^χ, with the well-mixed
/// rescaling of a), one χ shared by the three components.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TracerModel {
    mean_dissipation: f64,
    viscosity: f64,
    c0: f64,
    a0: f64,
    a0c: f64,
    sigma_u2: f64,
    re_lambda: f64,
    t_l: f64,
    tau_eta: f64,
    sigma_chi2: f64,
    t_chi: f64,
    pub(crate) components: [ScaledConstants; 3],
    pub(crate) isotropic: bool,
    /// Well-mixed rescaling of a (always on outside the crate's own tests).
    pub(crate) rescaling: bool,
}

impl TracerModel {
    /// ⟨ε⟩ (m²/s³).
    pub fn mean_dissipation(&self) -> f64 {
        self.mean_dissipation
    }
    /// ν (m²/s).
    pub fn viscosity(&self) -> f64 {
        self.viscosity
    }
    /// C0.
    pub fn c0(&self) -> f64 {
        self.c0
    }
    /// Unconditional acceleration constant a0.
    pub fn a0(&self) -> f64 {
        self.a0
    }
    /// Conditional acceleration constant a0c = a0 e^{−3σ_χ²/8} used in the SDE.
    pub fn a0_conditional(&self) -> f64 {
        self.a0c
    }
    /// Reference velocity variance σ_u² of one component (m²/s²).
    pub fn sigma_u2(&self) -> f64 {
        self.sigma_u2
    }
    /// Velocity variance of component `c` (0, 1, 2) (m²/s²); `c` is taken modulo 3.
    pub fn component_sigma_u2(&self, c: usize) -> f64 {
        self.components[c % 3].sigma2
    }
    /// Taylor Reynolds number Re_λ = σ_u² √15/(ν⟨ε⟩)^{1/2}.
    pub fn re_lambda(&self) -> f64 {
        self.re_lambda
    }
    /// K41 Lagrangian time T_L* = 2σ_u²/(C0⟨ε⟩) (s).
    pub fn lagrangian_time(&self) -> f64 {
        self.t_l
    }
    /// Kolmogorov time τ_η = (ν/⟨ε⟩)^{1/2} (s).
    pub fn kolmogorov_time(&self) -> f64 {
        self.tau_eta
    }
    /// σ_χ².
    pub fn sigma_chi2(&self) -> f64 {
        self.sigma_chi2
    }
    /// ⟨χ⟩ = −σ_χ²/2, so that ⟨e^χ⟩ = 1.
    pub fn chi_mean(&self) -> f64 {
        -0.5 * self.sigma_chi2
    }
    /// T_χ (s).
    pub fn chi_time(&self) -> f64 {
        self.t_chi
    }
    /// Unconditional acceleration variance of one component,
    /// ⟨a_i²⟩ = a0c e^{3σ_χ²/8} ν^{−1/2}⟨ε⟩^{3/2} = a0 ν^{−1/2}⟨ε⟩^{3/2} (m²/s⁴),
    /// the same for every component (T t scales with σ_i²).
    pub fn acceleration_variance(&self) -> f64 {
        self.a0c * (0.375 * self.sigma_chi2).exp() * self.mean_dissipation / self.tau_eta
    }
    /// Predicted acceleration flatness 3 e^{9σ_χ²/4} (superstatistics, T_χ ≫ t).
    pub fn acceleration_flatness(&self) -> f64 {
        3.0 * (2.25 * self.sigma_chi2).exp()
    }
    /// Sawford coefficients of component `c` at a frozen χ:
    /// T − t = 2σ²/(C0⟨ε⟩e^χ), T t = σ²ν^{1/2}/(a0c⟨ε⟩^{3/2}e^{3χ/2}).
    pub fn sawford_at(&self, c: usize, chi: f64) -> Sawford {
        let w = (-0.5 * chi).exp();
        self.sawford_scaled(c % 3, w, 1.0 / w)
    }
    /// Conditional acceleration variance σ_a²(χ) of component `c`.
    pub fn conditional_acceleration_variance(&self, c: usize, chi: f64) -> f64 {
        let sc = &self.components[c % 3];
        sc.sigma2 / (sc.p0 * (-1.5 * chi).exp())
    }
    /// Coefficients with w = e^{−χ/2} and v = 1/w already computed.
    #[inline]
    pub(crate) fn sawford_scaled(&self, c: usize, w: f64, v: f64) -> Sawford {
        Sawford::from_scaled(&self.components[c], w, v)
    }
}
