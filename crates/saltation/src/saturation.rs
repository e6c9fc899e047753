//! Time averages of a run with their statistical error: the mean of a
//! stationary series with its standard error from block averages (and the
//! blocking scan that shows whether the blocks are long enough), a scene
//! with stiffer contacts and every step-counted clock rescaled, and the
//! saturated flux of a scene measured that way. Criterion N8
//! (saltation_physics.md §3, §10) and the speed-against-error report use them.
//!
//! ```
//! use saltation::saturation::block_mean;
//! // Two blocks of two samples: block means 1 and 3.
//! let m = block_mean(&[0.0, 2.0, 2.0, 4.0], 2).unwrap();
//! assert_eq!(m.blocks, 2);
//! assert!((m.mean - 2.0).abs() < 1e-12);
//! assert!((m.standard_error - 1.0).abs() < 1e-12); // sd 1.414 / √2
//! ```

use std::time::Instant;

use crate::bed::Bed;
use crate::observe::HeightProfiles;
use crate::scene::SceneConfig;
use crate::sim::{SimError, Simulation};

/// Mean of a series and its standard error from non-overlapping blocks.
///
/// The series is cut into `blocks` consecutive blocks of `block_len`
/// samples (a remainder shorter than a block is dropped, so the mean and its
/// error use the same samples); the standard error is the sample standard
/// deviation of the block means over √blocks. It is the standard error of
/// the mean when blocks are longer than the correlation time of the series;
/// shorter blocks underestimate it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockMean {
    /// Mean of the samples in the blocks.
    pub mean: f64,
    /// Standard error of the mean from the scatter of the block means.
    pub standard_error: f64,
    /// Number of blocks.
    pub blocks: usize,
    /// Samples per block.
    pub block_len: usize,
}

impl BlockMean {
    /// Standard error over |mean| (∞ for a zero mean).
    pub fn relative_error(&self) -> f64 {
        self.standard_error / self.mean.abs()
    }

    /// The statistical uncertainty of [`BlockMean::standard_error`] itself,
    /// SE / √(2 (blocks − 1)): the scatter of a standard deviation estimated
    /// from `blocks` independent Gaussian block means. Twenty blocks give
    /// the error to about ±16 %, four to about ±41 %.
    ///
    /// ```
    /// let m = saltation::saturation::block_mean(&[0.0, 2.0, 2.0, 4.0, 1.0, 3.0], 2).unwrap();
    /// assert_eq!(m.blocks, 3);
    /// assert!((m.standard_error_uncertainty() - m.standard_error / 2.0).abs() < 1e-15);
    /// ```
    pub fn standard_error_uncertainty(&self) -> f64 {
        self.standard_error / (2.0 * (self.blocks as f64 - 1.0)).sqrt()
    }
}

/// [`BlockMean`] of `values` in blocks of `block_len` samples; `None` when
/// there are fewer than two full blocks, `block_len` is 0 or a value used is
/// not finite.
pub fn block_mean(values: &[f64], block_len: usize) -> Option<BlockMean> {
    if block_len == 0 {
        return None;
    }
    let blocks = values.len() / block_len;
    if blocks < 2 {
        return None;
    }
    let used = &values[..blocks * block_len];
    if used.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let means: Vec<f64> = used
        .chunks_exact(block_len)
        .map(|b| b.iter().sum::<f64>() / block_len as f64)
        .collect();
    let mean = means.iter().sum::<f64>() / blocks as f64;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (blocks - 1) as f64;
    Some(BlockMean {
        mean,
        standard_error: (var / blocks as f64).sqrt(),
        blocks,
        block_len,
    })
}

/// The blocking analysis of Flyvbjerg & Petersen (J. Chem. Phys. 91, 461,
/// 1989): [`block_mean`] of `values` for blocks of 1, 2, 4, 8, … samples,
/// as long as there are at least `min_blocks` of them (at least 2).
///
/// For a stationary series the standard error grows with the block length
/// until the blocks are longer than the correlation time and then stays on
/// a plateau, the standard error of the mean; a series whose fluctuations
/// cancel over long times (anti-correlated at long lags) shows a maximum and
/// then a decline, and there the short blocks overestimate the error of the
/// mean. Read the longest blocks with their own uncertainty,
/// [`BlockMean::standard_error_uncertainty`]: with few blocks it is large.
/// Each level drops its own remainder, so the means of the levels may
/// differ in the last samples. Empty when no level has `min_blocks` blocks
/// or a value is not finite.
///
/// ```
/// use saltation::saturation::blocking_scan;
/// // Alternating 1, 3: single samples scatter, pairs do not.
/// let v: Vec<f64> = (0..64).map(|i| if i % 2 == 0 { 1.0 } else { 3.0 }).collect();
/// let scan = blocking_scan(&v, 4);
/// assert_eq!(scan.iter().map(|m| m.block_len).collect::<Vec<_>>(), [1, 2, 4, 8, 16]);
/// assert!(scan[0].standard_error > 0.1 && scan[1].standard_error < 1e-12);
/// ```
pub fn blocking_scan(values: &[f64], min_blocks: usize) -> Vec<BlockMean> {
    let min_blocks = min_blocks.max(2);
    let mut scan = Vec::new();
    let mut len = 1usize;
    while values.len() / len >= min_blocks {
        match block_mean(values, len) {
            Some(m) => scan.push(m),
            None => return Vec::new(),
        }
        len *= 2;
    }
    scan
}

/// `scene` with the contact stiffness kn multiplied by `factor` and the time
/// step divided by √factor, so that tc/dt stays (tc ∝ 1/√kn); the clocks
/// counted in steps — the wind-feedback window and the tracer step — are
/// multiplied by √factor (rounded, at least one step) so that they keep their
/// length in seconds. Everything else is unchanged: kt/kn, e, μ and every
/// interval given in seconds. `factor` must be finite and > 0 (else the
/// scene's own validation rejects the result).
///
/// ```
/// let s = saltation::saturation::stiffer(&saltation::SceneConfig::paper(), 4.0);
/// assert!((s.stiffness - 2000.0).abs() < 1e-9);
/// assert!((s.dt - 5e-7).abs() < 1e-18);
/// assert_eq!((s.wind_window_steps, s.tracer_every), (200, 20));
/// ```
pub fn stiffer(scene: &SceneConfig, factor: f64) -> SceneConfig {
    let r = factor.sqrt();
    let clock = |steps: u64| ((steps as f64 * r).round() as u64).max(1);
    SceneConfig {
        stiffness: scene.stiffness * factor,
        dt: scene.dt / r,
        wind_window_steps: clock(scene.wind_window_steps),
        tracer_every: clock(scene.tracer_every),
        ..scene.clone()
    }
}

/// The box of criterion N8 (saturated flux against the contact stiffness):
/// the paper's physics in a 10 × 150 × 5 D box over 3 bed layers (about 160
/// grains) at θ/θc = 12, turbulence off (⟨ε⟩ = 0: the flux is carried by the
/// mean wind and the splash alone, and runs are deterministic), sleeping on.
/// Its bed is the one settled in still air (the paper scene's conditioning
/// off): the conditioning is a sub-threshold preparation for runs near θc,
/// and at 12 θc the first hops rebuild the surface within milliseconds.
/// Transport is started by feeding 0.02 kg m⁻¹ s⁻¹ for the first 50 ms (as
/// N4 does): in a footprint this small only 1–4 grain centres of a settled
/// bed lie above h0, the only grains the wind acts on (decisions.md D6), and
/// in some beds they lie within y0 of it, where the wind speed is zero, so
/// that the mean wind alone moves nothing at any θ/θc (seed 2's bed). The
/// validation test and the speed-against-error report both run this scene.
///
/// ```
/// let s = saltation::saturation::n8_scene();
/// assert!((s.shields_ratio.value(0.0) - 12.0).abs() < 1e-12);
/// assert_eq!(s.dissipation, 0.0);
/// assert!(s.bed_conditioning.is_none());
/// assert_eq!(s.box_d, [10.0, 150.0, 5.0]);
/// assert_eq!((s.feed_rate.value(0.0), s.feed_rate.value(0.06)), (0.02, 0.0));
/// ```
pub fn n8_scene() -> SceneConfig {
    let mut s = SceneConfig::small(10.0, 5.0, 3.0);
    s.shields_ratio = crate::Schedule::constant(12.0);
    s.dissipation = 0.0;
    s.bed_conditioning = None;
    s.feed_rate = crate::Schedule::constant(0.02)
        .step(0.05, 0.0)
        .expect("a step at 50 ms to a finite rate is a valid schedule");
    s
}

/// Why a saturated-flux measurement failed.
#[derive(Debug, thiserror::Error)]
pub enum SaturationError {
    /// The averaging window is not usable.
    #[error("averaging window: {0}")]
    Window(String),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// What [`saturated_flux`] measured.
#[derive(Debug)]
pub struct FluxRun {
    /// Block mean of the flux samples q (kg m⁻¹ s⁻¹) after the transient.
    pub flux: BlockMean,
    /// Mean airborne count after the transient.
    pub airborne: f64,
    /// Mean bed height h0 (m) over the samples after the transient.
    pub bed_height: f64,
    /// Height profiles (concentration, grain velocity, mass flux, u, τg,
    /// τa) averaged over the samples after the transient only, on the wind's
    /// cells; the run's own [`crate::sim::Observers::profiles`] include the
    /// transient.
    pub profiles: HeightProfiles,
    /// Wall time of the stepping loop (s).
    pub wall_s: f64,
    /// DEM steps taken.
    pub steps: u64,
    /// The finished simulation (observers finished): its series, camera and state.
    pub simulation: Simulation,
}

/// Runs `scene` from `bed` (tracers and feeder seeded with `seed`) for
/// `transient + duration` seconds and averages the flux samples of the
/// built-in transport series taken after the transient, in blocks of
/// `block` seconds (rounded to whole sampling intervals). At least two blocks
/// must fit in `duration`. The height profiles of [`FluxRun::profiles`] are
/// sampled at the flux samples' instants from the transient on (with the
/// remainder that does not fill a block).
pub fn saturated_flux(
    scene: &SceneConfig,
    bed: &Bed,
    seed: u64,
    transient: f64,
    duration: f64,
    block: f64,
) -> Result<FluxRun, SaturationError> {
    let finite_pos = |x: f64| x.is_finite() && x > 0.0;
    if !(transient.is_finite() && transient >= 0.0 && finite_pos(duration) && finite_pos(block)) {
        return Err(SaturationError::Window(format!(
            "need transient ≥ 0, duration > 0 and block > 0 s, got {transient}, {duration}, {block}"
        )));
    }
    let block_len = (block / scene.sample_interval).round().max(1.0) as usize;
    let mut sim = Simulation::new(scene.clone(), bed, seed)?;
    let steps = scene.steps_in(transient + duration);
    let (first_kept, every) = (
        scene.steps_in(transient),
        scene.steps_in(scene.sample_interval).max(1),
    );
    let cell = scene.wind_cell_d * scene.diameter;
    let mut profiles = HeightProfiles::new(cell, (scene.box_size()[1] / cell).ceil() as usize);
    let t0 = Instant::now();
    for k in 1..=steps {
        sim.step()?;
        if k >= first_kept && k % every == 0 {
            sim.observe_now(&mut profiles);
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    sim.finish_observers();
    let series = &sim.observers().series;
    // Samples strictly after the transient (the sample at t = transient is the first kept).
    let first = series
        .time
        .iter()
        .position(|&t| t >= transient - 0.5 * scene.sample_interval)
        .unwrap_or(series.time.len());
    let flux = block_mean(&series.flux[first..], block_len).ok_or_else(|| {
        SaturationError::Window(format!(
            "{} samples after the transient do not make two blocks of {block_len}",
            series.flux.len() - first
        ))
    })?;
    let kept = &series.airborne[first..first + flux.blocks * flux.block_len];
    let airborne = kept.iter().sum::<usize>() as f64 / kept.len() as f64;
    let heights = &series.bed_height[first..first + flux.blocks * flux.block_len];
    let bed_height = heights.iter().sum::<f64>() / heights.len() as f64;
    Ok(FluxRun {
        flux,
        airborne,
        bed_height,
        profiles,
        wall_s,
        steps,
        simulation: sim,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_mean_of_white_noise_has_the_standard_error_of_the_mean() {
        // Alternating ±1 in blocks of 2 averages to 0 in every block: zero error.
        let alt: Vec<f64> = (0..100)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let m = block_mean(&alt, 2).unwrap();
        assert_eq!(m.blocks, 50);
        assert!(m.mean.abs() < 1e-15 && m.standard_error < 1e-15);
        // A step series: the remainder is dropped, mean and error from the blocks.
        let m = block_mean(&[1.0, 1.0, 3.0, 3.0, 100.0], 2).unwrap();
        assert_eq!((m.blocks, m.block_len), (2, 2));
        assert!((m.mean - 2.0).abs() < 1e-15);
        assert!((m.standard_error - 1.0).abs() < 1e-15);
    }

    /// An AR(1) series x_k = φ x_{k−1} + ξ_k with unit noise has the
    /// long-time variance of its mean σ²/(1 − φ)² per sample, so the
    /// plateau of the scan must sit at √(1/((1 − φ)² n)) for n samples,
    /// while single samples (the naive error) give √(1/((1 − φ²) n)).
    #[test]
    fn blocking_scan_of_an_ar1_series_reaches_the_plateau_of_its_correlation_time() {
        use rand::{RngExt, SeedableRng};
        let phi = 0.9;
        let n = 1 << 18;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut x = 0.0;
        let v: Vec<f64> = (0..n)
            .map(|_| {
                // Uniform noise of unit variance: ±√3.
                x = phi * x + (rng.random::<f64>() - 0.5) * 12f64.sqrt();
                x
            })
            .collect();
        let scan = blocking_scan(&v, 32);
        let naive = (1.0 / ((1.0 - phi * phi) * n as f64)).sqrt();
        let plateau = (1.0 / ((1.0 - phi).powi(2) * n as f64)).sqrt();
        assert!((scan[0].standard_error / naive - 1.0).abs() < 0.02);
        // Blocks of 1 024 samples (≈ 100 correlation times), 256 blocks: ±4.4 %.
        let long = scan.iter().find(|m| m.block_len == 1024).unwrap();
        assert!(
            (long.standard_error / plateau - 1.0).abs()
                < 3.0 * long.standard_error_uncertainty() / plateau,
            "{} against {plateau}",
            long.standard_error
        );
        assert_eq!(scan.last().unwrap().blocks, 32);
    }

    #[test]
    fn blocking_scan_is_empty_for_short_or_non_finite_series() {
        assert!(blocking_scan(&[1.0, 2.0, 3.0], 4).is_empty());
        assert!(blocking_scan(&[1.0, f64::NAN, 3.0, 4.0], 2).is_empty());
        assert_eq!(blocking_scan(&[1.0, 2.0, 3.0, 4.0], 0).len(), 2);
    }

    #[test]
    fn the_profiles_of_a_saturated_run_skip_the_transient_and_hold_every_grain() {
        let mut scene = SceneConfig::small(6.0, 4.0, 2.0);
        scene.box_d[1] = 40.0;
        scene.camera_window_d = [2.0, 40.0];
        scene.bed_conditioning = None;
        let bed = crate::bed::prepare_bed(&scene, 3).unwrap();
        let run = saturated_flux(&scene, &bed, 3, 0.002, 0.004, 0.001).unwrap();
        // Samples every 1 ms at t = 2, 3, 4, 5, 6 ms: those of the flux blocks.
        assert_eq!(run.profiles.samples(), 5);
        assert_eq!(run.flux.blocks * run.flux.block_len, 5);
        // Every grain is in the grid: Σ c Δy = grain volume / footprint.
        let cell = scene.wind_cell_d * scene.diameter;
        let held: f64 = run
            .profiles
            .rows()
            .iter()
            .map(|r| r.concentration * cell)
            .sum();
        let volume: f64 = bed
            .radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        let expected = volume / scene.footprint();
        assert!(
            (held - expected).abs() < 1e-9 * expected,
            "{held} vs {expected}"
        );
        // h0 after the transient: inside the two-layer bed.
        assert!(run.bed_height > 0.5 * scene.diameter && run.bed_height < 3.0 * scene.diameter);
    }

    #[test]
    fn block_mean_refuses_too_few_blocks_and_non_finite_values() {
        assert!(block_mean(&[1.0, 2.0, 3.0], 2).is_none());
        assert!(block_mean(&[1.0, 2.0], 0).is_none());
        assert!(block_mean(&[1.0, f64::NAN, 3.0, 4.0], 2).is_none());
    }

    #[test]
    fn stiffer_keeps_tc_over_dt_and_the_clocks_in_seconds() {
        let s = SceneConfig::paper();
        let t = stiffer(&s, 2.0);
        assert!((t.stiffness - 1000.0).abs() < 1e-12);
        assert!((t.dt * 2f64.sqrt() - s.dt).abs() < 1e-20);
        assert_eq!((t.wind_window_steps, t.tracer_every), (141, 14));
        assert!(t.validate().is_ok());
    }
}
