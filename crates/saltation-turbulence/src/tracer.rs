//! One tracer: state, stationary initialisation and the exact split step.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::TurbulenceError;
use crate::ou::OuStep;
use crate::params::TracerModel;

/// Generator of the per-tracer random streams ([`tracer_rng`]).
pub type TracerRng = rand_pcg::Pcg64Mcg;

/// State of one tracer: velocity u (m/s) and acceleration a (m/s²) per
/// component, and χ = ln(ε/⟨ε⟩) shared by the three components.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TracerState {
    /// Velocity perturbation per component (m/s).
    pub u: [f64; 3],
    /// Acceleration per component (m/s²).
    pub a: [f64; 3],
    /// Log of the normalised local dissipation.
    pub chi: f64,
}

/// SplitMix64 step (Steele, Lea & Flood 2014), used to derive stream states.
#[inline]
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The reproducible random stream of tracer `id` under the global `seed`: a
/// PCG-64 (MCG, 128-bit state) whose state is derived from (seed, id) with
/// SplitMix64. Batches use it for tracer `i` with `id = i`, so any run can be
/// replayed tracer by tracer, whatever the number of threads.
///
/// ```
/// use rand::Rng;
/// use saltation_turbulence::tracer_rng;
/// let mut a = tracer_rng(42, 7);
/// let mut b = tracer_rng(42, 7);
/// assert_eq!(a.next_u64(), b.next_u64());
/// assert_ne!(tracer_rng(42, 8).next_u64(), tracer_rng(42, 7).next_u64());
/// ```
pub fn tracer_rng(seed: u64, id: u64) -> TracerRng {
    let k = splitmix64(seed);
    let hi = splitmix64(k ^ splitmix64(id ^ 0xd1b5_4a32_d192_ed03));
    let lo = splitmix64(hi ^ k.rotate_left(32));
    TracerRng::new((u128::from(hi) << 64) | u128::from(lo))
}

#[inline]
pub(crate) fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    StandardNormal.sample(rng)
}

/// The constants of one step of length h shared by every tracer.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepPlan {
    pub(crate) h: f64,
    pub(crate) chi: OuStep,
}

impl TracerModel {
    /// Validates h and precomputes the χ step.
    pub(crate) fn plan(&self, h: f64) -> Result<StepPlan, TurbulenceError> {
        if !(h.is_finite() && h >= 0.0) {
            return Err(TurbulenceError::InvalidStep(h));
        }
        Ok(StepPlan {
            h,
            chi: OuStep::new_unchecked(
                self.chi_mean(),
                self.sigma_chi2().sqrt(),
                self.chi_time(),
                h,
            ),
        })
    }

    /// Draws a tracer from the exact stationary state: χ ~ N(−σ²/2, σ²),
    /// u_i ~ N(0, σ_i²), a_i ~ N(0, σ_a²(χ)), independently. No spin-up is needed.
    ///
    /// ```
    /// use saltation_turbulence::{Closure, ModelInputs, tracer_rng};
    /// let model = ModelInputs::new(0.04, 1.5e-5, Closure::ReLambda(970.0)).build().unwrap();
    /// let s = model.stationary_state(&mut tracer_rng(1, 0));
    /// assert!(s.u.iter().chain(&s.a).all(|x| x.is_finite()));
    /// ```
    pub fn stationary_state<R: Rng + ?Sized>(&self, rng: &mut R) -> TracerState {
        let chi = self.chi_mean() + self.sigma_chi2().sqrt() * normal(rng);
        let mut s = TracerState {
            chi,
            ..TracerState::default()
        };
        for c in 0..3 {
            s.u[c] = self.component_sigma_u2(c).sqrt() * normal(rng);
            s.a[c] = self.conditional_acceleration_variance(c, chi).sqrt() * normal(rng);
        }
        s
    }

    /// Advances one tracer by an exact step of any length `h ≥ 0` (s), drawing
    /// from the caller's generator: (u, a) with χ frozen (closed-form Φ and
    /// exact noise), then χ by its exact OU step, then a ← a e^{(3/4)Δχ}.
    ///
    /// ```
    /// use saltation_turbulence::{Closure, ModelInputs};
    /// use rand::SeedableRng;
    /// let model = ModelInputs::new(0.04, 1.5e-5, Closure::ReLambda(970.0)).build().unwrap();
    /// let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    /// let mut s = model.stationary_state(&mut rng);
    /// for h in [1e-9, 1e-3, 1.0, 1e3] {
    ///     model.step(&mut s, h, &mut rng).unwrap();
    /// }
    /// assert!(s.u.iter().chain(&s.a).all(|x| x.is_finite()));
    /// assert!(model.step(&mut s, -1.0, &mut rng).is_err());
    /// ```
    pub fn step<R: Rng + ?Sized>(
        &self,
        state: &mut TracerState,
        h: f64,
        rng: &mut R,
    ) -> Result<(), TurbulenceError> {
        let plan = self.plan(h)?;
        advance(self, &plan, &mut state.u, &mut state.a, &mut state.chi, rng);
        Ok(())
    }
}

/// The split step of turbulence_sde.md §5 (random draws in the fixed order
/// z1, z2 per component x, y, z, then ξ for χ).
#[inline]
pub(crate) fn advance<R: Rng + ?Sized>(
    model: &TracerModel,
    plan: &StepPlan,
    u: &mut [f64; 3],
    a: &mut [f64; 3],
    chi: &mut f64,
    rng: &mut R,
) {
    let w = (-0.5 * *chi).exp();
    let v = 1.0 / w;
    if model.isotropic {
        let tr = model.sawford_scaled(0, w, v).transition_unchecked(plan.h);
        for c in 0..3 {
            let z1 = normal(rng);
            let z2 = normal(rng);
            (u[c], a[c]) = tr.apply(u[c], a[c], z1, z2);
        }
    } else {
        for c in 0..3 {
            let tr = model.sawford_scaled(c, w, v).transition_unchecked(plan.h);
            let z1 = normal(rng);
            let z2 = normal(rng);
            (u[c], a[c]) = tr.apply(u[c], a[c], z1, z2);
        }
    }
    let chi_new = plan.chi.apply(*chi, normal(rng));
    if model.rescaling {
        let f = (0.75 * (chi_new - *chi)).exp();
        for ac in a.iter_mut() {
            *ac *= f;
        }
    }
    *chi = chi_new;
}
