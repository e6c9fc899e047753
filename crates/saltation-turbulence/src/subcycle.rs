//! Tracers on their own clock, with cubic-Hermite interpolation of u_s in between.

use crate::batch::TracerBatch;
use crate::error::{TurbulenceError, positive};

/// Relative slack (in tracer steps) accepted at the ends of the interval, for
/// DEM clocks that accumulate round-off.
const TIME_SLACK: f64 = 1e-9;

/// A [`TracerBatch`] advanced on its own clock with step `h_tr`, keeping the
/// states at both ends of the current interval [t_k, t_k + h_tr] so that the
/// velocity at any time inside is the cubic Hermite interpolant of u and
/// a = du/dt (exact derivative data at both ends).
///
/// ```
/// use saltation_turbulence::{Closure, ModelInputs, SubcycledBatch, TracerBatch};
/// let model = ModelInputs::new(0.04, 1.5e-5, Closure::ReLambda(970.0)).build().unwrap();
/// let h_tr = 0.05 * model.kolmogorov_time();
/// let mut tracers = SubcycledBatch::new(TracerBatch::new(model, 100, 7), h_tr, 0.0).unwrap();
/// let dt = 1e-6;                                  // DEM step
/// let mut us = [vec![0.0; 100], vec![0.0; 100], vec![0.0; 100]];
/// for n in 1..=2000 {
///     let t = n as f64 * dt;
///     tracers.advance_to(t, None).unwrap();       // steps the tracers only when needed
///     let [x, y, z] = &mut us;
///     tracers.velocities_at(t, [x, y, z]).unwrap();
///     let _u_grain_5 = tracers.velocity_at(5, t).unwrap();
/// }
/// assert!(us[0].iter().all(|u| u.is_finite()));
/// ```
#[derive(Clone, Debug)]
pub struct SubcycledBatch {
    batch: TracerBatch,
    prev_u: [Vec<f64>; 3],
    prev_a: [Vec<f64>; 3],
    /// Tracers not stepped in the current interval: their velocity is held.
    held: Vec<bool>,
    step: f64,
    origin: f64,
    /// Number of tracer steps taken; the interval is [origin + (k−1) h, origin + k h].
    steps: u64,
}

impl SubcycledBatch {
    /// Wraps a batch whose state is at time `start` (s) and takes the first
    /// tracer step, so that [start, start + tracer_step] is the current interval.
    pub fn new(batch: TracerBatch, tracer_step: f64, start: f64) -> Result<Self, TurbulenceError> {
        let step = positive("tracer step", tracer_step)?;
        if !start.is_finite() {
            return Err(TurbulenceError::InvalidStep(start));
        }
        let (u, a) = batch.arrays();
        let mut s = SubcycledBatch {
            prev_u: u.clone(),
            prev_a: a.clone(),
            held: vec![false; batch.len()],
            batch,
            step,
            origin: start,
            steps: 0,
        };
        s.batch.step(step)?;
        s.steps = 1;
        Ok(s)
    }

    /// The tracers at the end of the current interval.
    pub fn batch(&self) -> &TracerBatch {
        &self.batch
    }

    /// Grows or shrinks the batch to `n` tracers ([`TracerBatch::resize`]); a
    /// new tracer holds its initial velocity until it is next stepped.
    pub fn resize(&mut self, n: usize) {
        self.batch.resize(n);
        let (u, a) = self.batch.arrays();
        for c in 0..3 {
            let old = self.prev_u[c].len().min(n);
            self.prev_u[c].truncate(n);
            self.prev_a[c].truncate(n);
            self.prev_u[c].extend_from_slice(&u[c][old..]);
            self.prev_a[c].extend_from_slice(&a[c][old..]);
        }
        self.held.resize(n, true);
    }

    /// The tracer step h_tr (s).
    pub fn tracer_step(&self) -> f64 {
        self.step
    }

    /// The current interval [start, end] (s).
    pub fn interval(&self) -> (f64, f64) {
        let end = self.origin + self.steps as f64 * self.step;
        (self.origin + (self.steps - 1) as f64 * self.step, end)
    }

    /// Steps the tracers forward until `time` lies in the current interval;
    /// returns the number of tracer steps taken. With `active = Some(indices)`
    /// (strictly increasing) only those tracers are stepped, and the others
    /// hold their velocity (exactly) over the new interval. Times before the
    /// interval are left alone.
    pub fn advance_to(
        &mut self,
        time: f64,
        active: Option<&[usize]>,
    ) -> Result<usize, TurbulenceError> {
        if !time.is_finite() {
            return Err(TurbulenceError::InvalidStep(time));
        }
        if let Some(idx) = active {
            self.batch.check_indices(idx)?;
        }
        let mut taken = 0;
        while time > self.interval().1 + TIME_SLACK * self.step {
            let (u, a) = self.batch.arrays();
            for c in 0..3 {
                self.prev_u[c].copy_from_slice(&u[c]);
                self.prev_a[c].copy_from_slice(&a[c]);
            }
            match active {
                Some(idx) => {
                    self.batch.step_indices(self.step, idx)?;
                    self.held.fill(true);
                    for &i in idx {
                        self.held[i] = false;
                    }
                }
                None => {
                    self.batch.step(self.step)?;
                    self.held.fill(false);
                }
            }
            self.steps += 1;
            taken += 1;
        }
        Ok(taken)
    }

    fn weights(&self, time: f64) -> Result<[f64; 4], TurbulenceError> {
        let (start, end) = self.interval();
        let slack = TIME_SLACK * self.step;
        if !(time >= start - slack && time <= end + slack) {
            return Err(TurbulenceError::TimeOutsideInterval { time, start, end });
        }
        let th = ((time - start) / self.step).clamp(0.0, 1.0);
        let om = 1.0 - th;
        Ok([
            (1.0 + 2.0 * th) * om * om,
            th * om * om * self.step,
            th * th * (3.0 - 2.0 * th),
            -th * th * om * self.step,
        ])
    }

    /// Interpolated velocity of tracer `i` at `time` (inside the current interval).
    pub fn velocity_at(&self, i: usize, time: f64) -> Result<[f64; 3], TurbulenceError> {
        if i >= self.batch.len() {
            return Err(TurbulenceError::IndexOutOfRange {
                index: i,
                len: self.batch.len(),
            });
        }
        let w = self.weights(time)?;
        let (u, a) = self.batch.arrays();
        if self.held[i] {
            return Ok(std::array::from_fn(|c| u[c][i]));
        }
        Ok(std::array::from_fn(|c| {
            w[0] * self.prev_u[c][i] + w[1] * self.prev_a[c][i] + w[2] * u[c][i] + w[3] * a[c][i]
        }))
    }

    /// Interpolated velocities of every tracer at `time`, written into `out`
    /// (one slice per component, each of the batch length).
    pub fn velocities_at(&self, time: f64, out: [&mut [f64]; 3]) -> Result<(), TurbulenceError> {
        let w = self.weights(time)?;
        let (u, a) = self.batch.arrays();
        for (c, o) in out.into_iter().enumerate() {
            if o.len() != self.batch.len() {
                return Err(TurbulenceError::LengthMismatch {
                    expected: self.batch.len(),
                    got: o.len(),
                });
            }
            for (j, oj) in o.iter_mut().enumerate() {
                *oj = if self.held[j] {
                    u[c][j]
                } else {
                    w[0] * self.prev_u[c][j]
                        + w[1] * self.prev_a[c][j]
                        + w[2] * u[c][j]
                        + w[3] * a[c][j]
                };
            }
        }
        Ok(())
    }
}
