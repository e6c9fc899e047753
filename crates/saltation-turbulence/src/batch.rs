//! A batch of N tracers stored as structs of arrays, stepped with rayon.

use rand::Rng;

use crate::error::TurbulenceError;
use crate::params::TracerModel;
use crate::tracer::{StepPlan, TracerRng, TracerState, advance, tracer_rng};

/// Tracers per sequential work unit of the parallel loops.
const GRAIN: usize = 1024;

/// N tracers of one [`TracerModel`], stored as structs of arrays, each with its
/// own random stream [`tracer_rng`]`(seed, i)`.
///
/// Tracer `i` consumes only its own stream, so [`TracerBatch::step`] and
/// [`TracerBatch::step_indices`] are bit-identical for any rayon thread count.
///
/// ```
/// use saltation_turbulence::{Closure, ModelInputs, TracerBatch};
/// let model = ModelInputs::new(0.04, 1.5e-5, Closure::ReLambda(970.0)).build().unwrap();
/// let mut batch = TracerBatch::new(model, 1000, 42);
/// batch.step(1e-5).unwrap();                 // every tracer
/// batch.step_indices(1e-5, &[3, 10, 999]).unwrap(); // only the grains above the bed
/// let ux: &[f64] = batch.velocity(0);
/// assert_eq!(ux.len(), 1000);
/// ```
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TracerBatch {
    model: TracerModel,
    seed: u64,
    u: [Vec<f64>; 3],
    a: [Vec<f64>; 3],
    chi: Vec<f64>,
    rng: Vec<TracerRng>,
}

/// Mutable views of a contiguous range of tracers.
struct Lanes<'a> {
    u: [&'a mut [f64]; 3],
    a: [&'a mut [f64]; 3],
    chi: &'a mut [f64],
    rng: &'a mut [TracerRng],
}

impl<'a> Lanes<'a> {
    fn len(&self) -> usize {
        self.chi.len()
    }

    fn split_at(self, mid: usize) -> (Lanes<'a>, Lanes<'a>) {
        let [u0, u1, u2] = self.u;
        let [a0, a1, a2] = self.a;
        let (u0l, u0r) = u0.split_at_mut(mid);
        let (u1l, u1r) = u1.split_at_mut(mid);
        let (u2l, u2r) = u2.split_at_mut(mid);
        let (a0l, a0r) = a0.split_at_mut(mid);
        let (a1l, a1r) = a1.split_at_mut(mid);
        let (a2l, a2r) = a2.split_at_mut(mid);
        let (cl, cr) = self.chi.split_at_mut(mid);
        let (rl, rr) = self.rng.split_at_mut(mid);
        (
            Lanes {
                u: [u0l, u1l, u2l],
                a: [a0l, a1l, a2l],
                chi: cl,
                rng: rl,
            },
            Lanes {
                u: [u0r, u1r, u2r],
                a: [a0r, a1r, a2r],
                chi: cr,
                rng: rr,
            },
        )
    }

    #[inline]
    fn advance_one(&mut self, j: usize, model: &TracerModel, plan: &StepPlan) {
        let mut u = [self.u[0][j], self.u[1][j], self.u[2][j]];
        let mut a = [self.a[0][j], self.a[1][j], self.a[2][j]];
        let mut chi = self.chi[j];
        advance(model, plan, &mut u, &mut a, &mut chi, &mut self.rng[j]);
        for c in 0..3 {
            self.u[c][j] = u[c];
            self.a[c][j] = a[c];
        }
        self.chi[j] = chi;
    }
}

fn run_all(mut lanes: Lanes<'_>, model: &TracerModel, plan: &StepPlan) {
    let n = lanes.len();
    if n <= GRAIN {
        for j in 0..n {
            lanes.advance_one(j, model, plan);
        }
    } else {
        let (l, r) = lanes.split_at(n / 2);
        rayon::join(|| run_all(l, model, plan), || run_all(r, model, plan));
    }
}

/// `indices` are strictly increasing and all in `offset..offset + lanes.len()`.
fn run_indices(
    mut lanes: Lanes<'_>,
    offset: usize,
    indices: &[usize],
    model: &TracerModel,
    plan: &StepPlan,
) {
    if indices.len() <= GRAIN {
        for &i in indices {
            lanes.advance_one(i - offset, model, plan);
        }
    } else {
        let mid = indices.len() / 2;
        let split = indices[mid];
        let (l, r) = lanes.split_at(split - offset);
        let (il, ir) = indices.split_at(mid);
        rayon::join(
            || run_indices(l, offset, il, model, plan),
            || run_indices(r, split, ir, model, plan),
        );
    }
}

impl TracerBatch {
    /// `n` tracers drawn from the stationary state, tracer `i` from
    /// [`tracer_rng`]`(seed, i)`.
    pub fn new(model: TracerModel, n: usize, seed: u64) -> Self {
        let mut batch = TracerBatch {
            model,
            seed,
            u: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            a: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            chi: vec![0.0; n],
            rng: (0..n as u64).map(|i| tracer_rng(seed, i)).collect(),
        };
        for i in 0..n {
            let s = model.stationary_state(&mut batch.rng[i]);
            batch.set_unchecked(i, &s);
        }
        batch
    }

    /// `n` tracers drawn from the stationary state with the caller's generator
    /// (tracer by tracer, in index order). Their own streams are still
    /// [`tracer_rng`]`(seed, i)`, used by [`TracerBatch::step`].
    pub fn with_rng<R: Rng + ?Sized>(model: TracerModel, n: usize, seed: u64, rng: &mut R) -> Self {
        let mut batch = Self::new(model, 0, seed);
        batch.u = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        batch.a = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        batch.chi = vec![0.0; n];
        batch.rng = (0..n as u64).map(|i| tracer_rng(seed, i)).collect();
        for i in 0..n {
            let s = model.stationary_state(rng);
            batch.set_unchecked(i, &s);
        }
        batch
    }

    fn set_unchecked(&mut self, i: usize, s: &TracerState) {
        for c in 0..3 {
            self.u[c][i] = s.u[c];
            self.a[c][i] = s.a[c];
        }
        self.chi[i] = s.chi;
    }

    fn lanes(&mut self) -> Lanes<'_> {
        let [u0, u1, u2] = &mut self.u;
        let [a0, a1, a2] = &mut self.a;
        Lanes {
            u: [u0, u1, u2],
            a: [a0, a1, a2],
            chi: &mut self.chi,
            rng: &mut self.rng,
        }
    }

    /// Replaces the model and redraws every tracer from the new model's
    /// stationary state, each with its own stream (in index order): a
    /// branch to other turbulence (another ⟨ε⟩ or T_L), whose old states
    /// are not stationary under the new model. Deterministic: the same
    /// streams give the same states for any thread count.
    ///
    /// ```
    /// use saltation_turbulence::{Closure, ModelInputs, TracerBatch};
    /// let calm = ModelInputs::new(0.01, 1.5e-5, Closure::ReLambda(970.0)).build().unwrap();
    /// let gusty = ModelInputs::new(0.05, 1.5e-5, Closure::ReLambda(970.0)).build().unwrap();
    /// let mut batch = TracerBatch::new(calm, 100, 7);
    /// batch.step(1e-3).unwrap();
    /// batch.set_model(gusty);
    /// assert_eq!(batch.model().mean_dissipation(), 0.05);
    /// batch.step(1e-3).unwrap();
    /// ```
    pub fn set_model(&mut self, model: TracerModel) {
        self.model = model;
        for i in 0..self.len() {
            let s = self.model.stationary_state(&mut self.rng[i]);
            self.set_unchecked(i, &s);
        }
    }

    /// The model.
    pub fn model(&self) -> &TracerModel {
        &self.model
    }

    /// The global seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Number of tracers.
    pub fn len(&self) -> usize {
        self.chi.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.chi.is_empty()
    }

    /// Velocity component `c` (0 = x, 1 = y, 2 = z; taken modulo 3) of every tracer (m/s).
    pub fn velocity(&self, c: usize) -> &[f64] {
        &self.u[c % 3]
    }

    /// Acceleration component `c` (taken modulo 3) of every tracer (m/s²).
    pub fn acceleration(&self, c: usize) -> &[f64] {
        &self.a[c % 3]
    }

    /// χ of every tracer.
    pub fn chi(&self) -> &[f64] {
        &self.chi
    }

    /// The state of tracer `i`, if it exists.
    pub fn state(&self, i: usize) -> Option<TracerState> {
        (i < self.len()).then(|| TracerState {
            u: [self.u[0][i], self.u[1][i], self.u[2][i]],
            a: [self.a[0][i], self.a[1][i], self.a[2][i]],
            chi: self.chi[i],
        })
    }

    /// Overwrites the state of tracer `i`.
    pub fn set_state(&mut self, i: usize, state: &TracerState) -> Result<(), TurbulenceError> {
        if i >= self.len() {
            return Err(TurbulenceError::IndexOutOfRange {
                index: i,
                len: self.len(),
            });
        }
        self.set_unchecked(i, state);
        Ok(())
    }

    /// Redraws tracer `i` from the stationary state with its own stream
    /// (e.g. when a grain leaves the bed after a long rest).
    pub fn restart(&mut self, i: usize) -> Result<(), TurbulenceError> {
        if i >= self.len() {
            return Err(TurbulenceError::IndexOutOfRange {
                index: i,
                len: self.len(),
            });
        }
        let s = self.model.stationary_state(&mut self.rng[i]);
        self.set_unchecked(i, &s);
        Ok(())
    }

    /// Grows or shrinks the batch to `n` tracers (e.g. when grains are fed in).
    /// Existing tracers keep their state and stream; a new tracer `i` starts in
    /// the stationary state drawn from [`tracer_rng`]`(seed, i)`, exactly as
    /// if the batch had been created with `n` tracers and `i` never stepped.
    pub fn resize(&mut self, n: usize) {
        let old = self.len();
        if n <= old {
            for c in 0..3 {
                self.u[c].truncate(n);
                self.a[c].truncate(n);
            }
            self.chi.truncate(n);
            self.rng.truncate(n);
            return;
        }
        for c in 0..3 {
            self.u[c].resize(n, 0.0);
            self.a[c].resize(n, 0.0);
        }
        self.chi.resize(n, 0.0);
        self.rng
            .extend((old as u64..n as u64).map(|i| tracer_rng(self.seed, i)));
        for i in old..n {
            let s = self.model.stationary_state(&mut self.rng[i]);
            self.set_unchecked(i, &s);
        }
    }

    /// Advances every tracer by an exact step `h ≥ 0` (s), in parallel.
    pub fn step(&mut self, h: f64) -> Result<(), TurbulenceError> {
        let plan = self.model.plan(h)?;
        let model = self.model;
        run_all(self.lanes(), &model, &plan);
        Ok(())
    }

    /// Advances only the tracers in `indices` (strictly increasing, e.g. the
    /// grains above the bed), in parallel. The others keep their state and
    /// their stream position.
    pub fn step_indices(&mut self, h: f64, indices: &[usize]) -> Result<(), TurbulenceError> {
        let plan = self.model.plan(h)?;
        self.check_indices(indices)?;
        let model = self.model;
        run_indices(self.lanes(), 0, indices, &model, &plan);
        Ok(())
    }

    /// Advances every tracer by `h`, sequentially in index order, drawing
    /// from the caller's generator instead of the per-tracer streams.
    pub fn step_with_rng<R: Rng + ?Sized>(
        &mut self,
        h: f64,
        rng: &mut R,
    ) -> Result<(), TurbulenceError> {
        let plan = self.model.plan(h)?;
        let model = self.model;
        for i in 0..self.len() {
            let mut s = TracerState {
                u: [self.u[0][i], self.u[1][i], self.u[2][i]],
                a: [self.a[0][i], self.a[1][i], self.a[2][i]],
                chi: self.chi[i],
            };
            advance(&model, &plan, &mut s.u, &mut s.a, &mut s.chi, rng);
            self.set_unchecked(i, &s);
        }
        Ok(())
    }

    pub(crate) fn check_indices(&self, indices: &[usize]) -> Result<(), TurbulenceError> {
        for w in indices.windows(2) {
            if w[1] <= w[0] {
                return Err(TurbulenceError::IndicesNotIncreasing {
                    previous: w[0],
                    next: w[1],
                });
            }
        }
        if let Some(&last) = indices.last()
            && last >= self.len()
        {
            return Err(TurbulenceError::IndexOutOfRange {
                index: last,
                len: self.len(),
            });
        }
        Ok(())
    }

    /// Mutable access for the sub-cycler (copying states).
    pub(crate) fn arrays(&self) -> (&[Vec<f64>; 3], &[Vec<f64>; 3]) {
        (&self.u, &self.a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Closure, ModelInputs};

    /// Pooled ⟨u²⟩/σ_u² after `t_l` Lagrangian times of steps h = τ_η.
    fn velocity_variance_ratio(rescaling: bool, n: usize, t_l: f64) -> f64 {
        let mut model = ModelInputs::new(0.05 / 1.174, 1.5e-5, Closure::ReLambda(970.0))
            .build()
            .unwrap();
        model.rescaling = rescaling;
        let mut b = TracerBatch::new(model, n, 77);
        let h = model.kolmogorov_time();
        let steps = (t_l * model.lagrangian_time() / h) as usize;
        for _ in 0..steps {
            b.step(h).unwrap();
        }
        let s: f64 = (0..3)
            .map(|c| b.velocity(c).iter().map(|u| u * u).sum::<f64>())
            .sum();
        s / (3.0 * n as f64 * model.sigma_u2())
    }

    /// Item 7 of turbulence_sde.md §6.2, in variant A: without the well-mixed
    /// rescaling a ← a e^{(3/4)Δχ} the velocity variance drifts above σ_u²
    /// (the spec measured +1.3 %); with it, it stays at 1. Same seed for both,
    /// so the comparison is paired; N = 3·1e5 samples after 4 T_L*.
    #[test]
    #[ignore = "statistical, ~15 s in release"]
    fn dropping_the_well_mixed_rescaling_inflates_the_velocity_variance() {
        let with = velocity_variance_ratio(true, 100_000, 4.0);
        let without = velocity_variance_ratio(false, 100_000, 4.0);
        eprintln!("var u ratio: with rescaling {with}, without {without}");
        assert!((with - 1.0).abs() < 0.005, "with rescaling: {with}");
        assert!(
            without - with > 0.005,
            "without rescaling: {without}, with: {with}"
        );
    }
}
