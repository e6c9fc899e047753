//! Waiting times of onsets in finite records, and the Monte Carlo null of
//! memoryless (Poisson) onsets for the censored comparison with the
//! exponential.
//!
//! A burst detector run over records of finite length counts as waits the
//! intervals between consecutive onsets: the interval from a record's start
//! to its first onset is no wait (the record started at an arbitrary time),
//! and the silence after its last onset is a wait still running at the
//! record's end, right-censored. [`record_waits`] produces those waits for
//! onsets whose intervals come from any generator, so that a test can be
//! calibrated on records like the observed ones.
//!
//! With censored waits, Vuong's nominal p-value of the comparison of the
//! power law with the exponential ([`compare_censored`]) is not calibrated on
//! small samples: the xmin scan keeps the longest waits, where the two laws
//! are hard to tell apart, and the test is conservative there (on the
//! records of the project's validation, by a factor 20–60).
//! [`exponential_null`] gives the Monte Carlo p-value instead: the share of
//! simulated sets of records, with Poisson onsets at the observed rates
//! through the observed quiet times, whose censored waits favour the power
//! law over the exponential at least as strongly as the observed ones,
//! fitted ([`fit_censored_scan`]) and compared exactly as they were.
//!
//! ```
//! use saltation_powerlaw::memoryless::{OnsetRecord, exponential_null, NullOptions};
//! // two records: 12 onsets in 3 000 s of quiet time, 9 in 2 000 s; an
//! // observed R of 1.9 in favour of the power law
//! let records = [OnsetRecord::new(3000.0, 12), OnsetRecord::new(2000.0, 9)];
//! let opts = NullOptions { replicates: 200, ..NullOptions::default() };
//! let null = exponential_null(&records, 1.9, &opts).unwrap();
//! assert!(null.p > 0.0 && null.p <= 1.0 && null.fitted <= 200);
//! ```

use rand::{Rng, RngExt};
use rayon::prelude::*;

use crate::censored::{compare_censored, fit_censored_scan};
use crate::{Alternative, CompareOptions, FitError, FitOptions, stream};

/// The waits of one record of `length` (its quiet time) whose onsets are
/// spaced by `draw`, appended as a burst detector counts them: each interval
/// between two onsets to `completed`, the silence after the last onset to
/// `censored`; the interval before the first onset is no wait, and a record
/// without an onset adds nothing. The first interval is drawn by `draw` too
/// (for Poisson onsets the start is as good as an onset).
///
/// `draw` must give times ≥ 0 (a negative or non-finite one is an error,
/// the waits drawn so far stay appended) and must not give 0 for ever; a
/// record of length 0 adds nothing and draws nothing.
///
/// ```
/// use rand::{RngExt, SeedableRng};
/// use saltation_powerlaw::memoryless::record_waits;
/// let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
/// let (mut seen, mut cut) = (Vec::new(), Vec::new());
/// // Poisson onsets of mean wait 100 s in a record of 2 000 s
/// let exp = |r: &mut rand_pcg::Pcg64| -100.0 * (1.0 - r.random::<f64>()).ln();
/// record_waits(2000.0, &mut rng, exp, &mut seen, &mut cut).unwrap();
/// assert_eq!(cut.len(), 1);
/// assert!(seen.iter().sum::<f64>() + cut[0] <= 2000.0);
/// ```
pub fn record_waits<R: Rng + ?Sized>(
    length: f64,
    rng: &mut R,
    mut draw: impl FnMut(&mut R) -> f64,
    completed: &mut Vec<f64>,
    censored: &mut Vec<f64>,
) -> Result<(), FitError> {
    if !(length.is_finite() && length >= 0.0) {
        return Err(FitError::InvalidOption(format!(
            "the record's length {length} must be finite and >= 0"
        )));
    }
    if length == 0.0 {
        // No time for a wait (and draws of 0 would never pass its end).
        return Ok(());
    }
    let mut next = |k: usize| {
        let w = draw(rng);
        check_time(k, w).map(|()| w)
    };
    let mut t = next(0)?;
    if t > length {
        return Ok(());
    }
    for k in 1.. {
        let w = next(k)?;
        if t + w > length {
            censored.push(length - t);
            break;
        }
        completed.push(w);
        t += w;
    }
    Ok(())
}

/// A time at position `index`: finite and ≥ 0.
fn check_time(index: usize, value: f64) -> Result<(), FitError> {
    if !value.is_finite() {
        Err(FitError::NonFinite { index, value })
    } else if value < 0.0 {
        Err(FitError::Negative { index, value })
    } else {
        Ok(())
    }
}

/// One record's quiet time (its length less its bursts) and the bursts that
/// started inside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnsetRecord {
    /// Quiet time (any unit, the waits' own).
    pub quiet: f64,
    /// Onsets in it.
    pub onsets: usize,
}

impl OnsetRecord {
    /// A record of `quiet` time with `onsets` onsets.
    pub fn new(quiet: f64, onsets: usize) -> Self {
        OnsetRecord { quiet, onsets }
    }
}

/// The onset rate of the simulated records of [`exponential_null`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Rates {
    /// Each record its own: its onsets over its quiet time (a record
    /// without an onset has none). The null of beds or sensors that may
    /// differ in rate.
    #[default]
    PerRecord,
    /// One for all: the records' onsets over their quiet time.
    Pooled,
}

/// Options of [`exponential_null`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NullOptions {
    /// Simulated sets of records (default 1 000).
    pub replicates: usize,
    /// Seed of their random streams (default 1): replicate `i` draws from
    /// [`stream`]`(seed, i)`, so the result does not depend on the thread count.
    pub seed: u64,
    /// The onset rates (default [`Rates::PerRecord`]).
    pub rates: Rates,
    /// The smallest tail of completed waits of the xmin scan (default that
    /// of [`FitOptions::continuous`], 10); it must be the observed fit's.
    pub min_tail: usize,
    /// The comparison's options; they must be the observed comparison's.
    pub compare: CompareOptions,
}

impl Default for NullOptions {
    fn default() -> Self {
        NullOptions {
            replicates: 1000,
            seed: 1,
            rates: Rates::PerRecord,
            min_tail: FitOptions::continuous().min_tail,
            compare: CompareOptions::default(),
        }
    }
}

/// The result of [`exponential_null`].
#[derive(Debug, Clone, PartialEq)]
pub struct NullTest {
    /// The observed R it was tested against.
    pub r: f64,
    /// Sets of records simulated.
    pub replicates: usize,
    /// Of them, those that could be fitted and compared (fewer completed
    /// waits than `min_tail` cannot).
    pub fitted: usize,
    /// Of those, the ones with R at least the observed one.
    pub beyond: usize,
    /// The Monte Carlo p-value `(1 + beyond) / (1 + fitted)` (the observed
    /// set counted as one of them).
    pub p: f64,
    /// The mean wait of each record's simulated onsets (`None`: no onsets).
    pub mean_waits: Vec<Option<f64>>,
}

/// The Monte Carlo p-value of the censored comparison of the power law with
/// the exponential (Vuong's `R` of [`compare_censored`] with
/// [`Alternative::Exponential`], positive for the power law) under
/// memoryless onsets: `opts.replicates` sets of records of the observed
/// quiet times, each with Poisson onsets at its rate ([`Rates`]), their
/// waits counted as [`record_waits`] counts them, fitted by
/// [`fit_censored_scan`] and compared; `beyond` counts those with `R ≥ r`
/// (see the [module](self) documentation). In parallel, the same result for
/// any thread count.
///
/// Errors: no records, a quiet time not finite or negative, no onset in any
/// record (no rate), a non-finite `r`, zero replicates or a zero `min_tail`.
///
/// ```
/// use saltation_powerlaw::memoryless::{OnsetRecord, Rates, exponential_null, NullOptions};
/// let records = [OnsetRecord::new(1800.0, 6), OnsetRecord::new(1800.0, 12)];
/// let opts = NullOptions { replicates: 100, rates: Rates::Pooled, ..NullOptions::default() };
/// let null = exponential_null(&records, 2.5, &opts).unwrap();
/// assert_eq!(null.mean_waits, [Some(200.0), Some(200.0)]);
/// assert!(null.p < 0.2); // memoryless onsets rarely give R ≥ 2.5
/// ```
pub fn exponential_null(
    records: &[OnsetRecord],
    r: f64,
    opts: &NullOptions,
) -> Result<NullTest, FitError> {
    if records.is_empty() {
        return Err(FitError::EmptySample);
    }
    for (k, q) in records.iter().enumerate() {
        check_time(k, q.quiet)?;
    }
    if !r.is_finite() {
        return Err(FitError::InvalidOption(format!(
            "the observed R = {r} must be finite"
        )));
    }
    if opts.replicates == 0 || opts.min_tail == 0 {
        return Err(FitError::InvalidOption(
            "replicates and min_tail must be at least 1".to_owned(),
        ));
    }
    let (quiet, onsets) = records
        .iter()
        .fold((0.0, 0), |(t, n), q| (t + q.quiet, n + q.onsets));
    if onsets == 0 {
        return Err(FitError::InvalidOption(
            "no record has an onset: the onsets have no rate".to_owned(),
        ));
    }
    let mean_waits: Vec<Option<f64>> = match opts.rates {
        Rates::PerRecord => records
            .iter()
            .map(|q| (q.onsets > 0).then(|| q.quiet / q.onsets as f64))
            .collect(),
        Rates::Pooled => vec![Some(quiet / onsets as f64); records.len()],
    };
    let one = |i: usize| -> Result<(usize, usize), FitError> {
        let mut rng = stream(opts.seed, i as u64);
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        for (q, mean) in records.iter().zip(&mean_waits) {
            let Some(mean) = *mean else { continue };
            let exp = |g: &mut rand_pcg::Pcg64Mcg| -mean * (1.0 - g.random::<f64>()).ln();
            record_waits(q.quiet, &mut rng, exp, &mut seen, &mut cut)?;
        }
        let Ok(f) = fit_censored_scan(&seen, &cut, opts.min_tail) else {
            return Ok((0, 0));
        };
        Ok(
            match compare_censored(&seen, &cut, &f, Alternative::Exponential, &opts.compare) {
                Ok(c) => (1, usize::from(c.r >= r)),
                Err(_) => (0, 0),
            },
        )
    };
    let (fitted, beyond) = (0..opts.replicates)
        .into_par_iter()
        .map(one)
        .try_reduce(|| (0, 0), |a, b| Ok((a.0 + b.0, a.1 + b.1)))?;
    Ok(NullTest {
        r,
        replicates: opts.replicates,
        fitted,
        beyond,
        p: (1 + beyond) as f64 / (1 + fitted) as f64,
        mean_waits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn waits_are_counted_between_onsets_and_the_last_silence_is_censored() {
        // onsets at 3, 5, 9 in a record of 10: waits 2 and 4, censored 1
        let mut gaps = [3.0, 2.0, 4.0, 7.0].into_iter();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        record_waits(
            10.0,
            &mut rng,
            |_| gaps.next().unwrap(),
            &mut seen,
            &mut cut,
        )
        .unwrap();
        assert_eq!((seen, cut), (vec![2.0, 4.0], vec![1.0]));
        // no onset inside the record: nothing
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        record_waits(10.0, &mut rng, |_| 11.0, &mut seen, &mut cut).unwrap();
        assert!(seen.is_empty() && cut.is_empty());
    }

    #[test]
    fn a_record_without_quiet_time_adds_nothing_instead_of_drawing_zero_waits_for_ever() {
        // A record that is one burst from its start (`--from-rest`): one
        // onset, no quiet time, so a mean wait of 0 s. Its draws are all 0,
        // which never passed its end (the first version of the CLI's null
        // looped for ever on it).
        let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        record_waits(0.0, &mut rng, |_| 0.0, &mut seen, &mut cut).unwrap();
        assert!(seen.is_empty() && cut.is_empty());
        let records = [OnsetRecord::new(0.0, 1), OnsetRecord::new(900.0, 12)];
        let null = exponential_null(&records, 1.0, &NullOptions::default()).unwrap();
        assert_eq!(null.mean_waits[0], Some(0.0));
    }

    #[test]
    fn a_bad_draw_or_quiet_time_is_a_typed_error_not_a_hang() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
        let (mut seen, mut cut) = (Vec::new(), Vec::new());
        let nan = record_waits(10.0, &mut rng, |_| f64::NAN, &mut seen, &mut cut);
        assert!(matches!(nan, Err(FitError::NonFinite { index: 0, .. })));
        let neg = record_waits(10.0, &mut rng, |_| -1.0, &mut seen, &mut cut);
        assert!(matches!(neg, Err(FitError::Negative { .. })));
        let long = record_waits(f64::NAN, &mut rng, |_| 1.0, &mut seen, &mut cut);
        assert!(matches!(long, Err(FitError::InvalidOption(_))));
        let opts = NullOptions::default();
        let bad = [OnsetRecord::new(f64::INFINITY, 3)];
        assert!(matches!(
            exponential_null(&bad, 1.0, &opts),
            Err(FitError::NonFinite { index: 0, .. })
        ));
        let none = [OnsetRecord::new(100.0, 0)];
        assert!(matches!(
            exponential_null(&none, 1.0, &opts),
            Err(FitError::InvalidOption(_))
        ));
        let ok = [OnsetRecord::new(100.0, 3)];
        assert!(matches!(
            exponential_null(&ok, f64::NAN, &opts),
            Err(FitError::InvalidOption(_))
        ));
        let zero = NullOptions {
            replicates: 0,
            ..opts
        };
        assert!(exponential_null(&ok, 1.0, &zero).is_err());
        assert_eq!(
            exponential_null(&[], 1.0, &opts),
            Err(FitError::EmptySample)
        );
    }

    #[test]
    fn the_null_does_not_depend_on_the_thread_count() {
        let records = [OnsetRecord::new(1800.0, 8), OnsetRecord::new(2500.0, 11)];
        let opts = NullOptions {
            replicates: 64,
            ..NullOptions::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| exponential_null(&records, 0.5, &opts).unwrap())
        };
        let one = run(1);
        assert!(one.fitted > 0);
        assert_eq!(one, run(3));
    }

    #[test]
    fn pooled_rates_give_every_record_the_same_mean_wait_and_records_without_onsets_some() {
        let records = [OnsetRecord::new(1000.0, 10), OnsetRecord::new(1000.0, 0)];
        let per = exponential_null(&records, 0.0, &NullOptions::default()).unwrap();
        assert_eq!(per.mean_waits, [Some(100.0), None]);
        let pooled = NullOptions {
            rates: Rates::Pooled,
            ..NullOptions::default()
        };
        let pooled = exponential_null(&records, 0.0, &pooled).unwrap();
        assert_eq!(pooled.mean_waits, [Some(200.0), Some(200.0)]);
    }
}
