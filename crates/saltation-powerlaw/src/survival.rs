//! The distribution of values some of which are right-censored (known only
//! to exceed what was seen): the Kaplan–Meier survival estimate. The usual
//! case is waiting times cut off by the end of a record.
//!
//! A record ends in a quiet stretch after its last burst. That stretch is a
//! wait whose end was not seen: the next burst came, if at all, after the
//! record stopped. Leaving it out (the usual CCDF of the completed waits)
//! drops the longest waits of every record that ends in a long silence, and
//! the CCDF comes out too short-tailed; counting it as a completed wait
//! understates it, and the tail is too short again. The Kaplan–Meier estimate
//! (Kaplan & Meier 1958) uses it for what it is, a wait known to exceed
//! its observed length: at each completed wait t_j,
//! `S(t_j) = S(t_{j−1}) · (1 − d_j / n_j)`, with d_j waits ending at t_j
//! and n_j waits still running just before it (completed or censored, of
//! length ≥ t_j). With no censored wait it is the empirical CCDF
//! P(W > t). Its variance is Greenwood's. It assumes that where a record
//! ends says nothing about when its next burst would have come
//! (non-informative censoring), true of a record stopped by the clock.
//!
//! For burst records (the `saltation-bursts` crate) the completed waits are
//! a detection's `quiet_times` and the censored ones its
//! `censored_quiet_times`. The estimate stops at the longest completed
//! wait: beyond it the data say only that S is at most its last value.
//! [`fit_censored`](crate::censored::fit_censored) fits a power law to the
//! same data and measures its distance to this curve.
//!
//! Reference: E. L. Kaplan & P. Meier, "Nonparametric estimation from
//! incomplete observations", *J. Am. Stat. Assoc.* 53 (1958) 457–481.
//!
//! ```
//! use saltation_powerlaw::survival::Survival;
//! // waits of 1, 2 and 4 s seen to their end, and a silence of 3 s at the
//! // end of the record
//! let s = Survival::kaplan_meier(&[1.0, 2.0, 4.0], &[3.0]).unwrap();
//! assert_eq!(s.time, vec![1.0, 2.0, 4.0]);
//! // 1 − 1/4, then × (1 − 1/3); the 3-s silence is at risk until 3 s,
//! // so at 4 s one wait of one at risk ends: S = 0
//! let want = [0.75, 0.5, 0.0];
//! assert!(s.survival.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12));
//! assert_eq!(s.median(), Some(2.0));
//! ```

use crate::FitError;

/// A Kaplan–Meier survival curve of waiting times (see the
/// [module](self) documentation): one step per distinct completed wait.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Survival {
    /// The distinct completed waits, increasing.
    pub time: Vec<f64>,
    /// S just after each: the estimated probability that a wait lasts
    /// longer than `time[j]`.
    pub survival: Vec<f64>,
    /// Greenwood's standard error of `survival[j]` (0 where S = 0).
    pub std_error: Vec<f64>,
    /// Waits still running just before `time[j]` (completed or censored).
    pub at_risk: Vec<usize>,
    /// Completed waits of length `time[j]`.
    pub events: Vec<usize>,
    /// Censored waits in all.
    pub censored: usize,
    /// The longest censored wait (0 without one): how far the data say
    /// that S stays at its last value at least.
    pub longest_censored: f64,
}

impl Survival {
    /// The estimate from `completed` waits, seen to their end, and
    /// `censored` ones, known only to last at least as long. No wait at all
    /// is [`FitError::EmptySample`]; a wait that is not finite
    /// [`FitError::NonFinite`], a negative one [`FitError::Negative`]
    /// (indices count the completed waits first). Censored waits alone give
    /// an empty curve (S = 1 as far as the data go).
    ///
    /// ```
    /// use saltation_powerlaw::survival::Survival;
    /// // no censoring: the empirical P(W > t)
    /// let s = Survival::kaplan_meier(&[3.0, 1.0, 1.0, 2.0], &[]).unwrap();
    /// assert_eq!((s.time.clone(), s.events.clone()), (vec![1.0, 2.0, 3.0], vec![2, 1, 1]));
    /// assert!((s.survival[0] - 0.5).abs() < 1e-12 && (s.survival[1] - 0.25).abs() < 1e-12);
    /// assert!(Survival::kaplan_meier(&[], &[]).is_err());
    /// assert!(Survival::kaplan_meier(&[1.0, f64::NAN], &[]).is_err());
    /// ```
    pub fn kaplan_meier(completed: &[f64], censored: &[f64]) -> Result<Survival, FitError> {
        if completed.is_empty() && censored.is_empty() {
            return Err(FitError::EmptySample);
        }
        for (index, &value) in completed.iter().chain(censored).enumerate() {
            if !value.is_finite() {
                return Err(FitError::NonFinite { index, value });
            }
            if value < 0.0 {
                return Err(FitError::Negative { index, value });
            }
        }
        // `+ 0.0` makes a −0 wait +0, so that ties are equal bits.
        let mut done: Vec<f64> = completed.iter().map(|w| w + 0.0).collect();
        done.sort_by(f64::total_cmp);
        let mut cut: Vec<f64> = censored.iter().map(|w| w + 0.0).collect();
        cut.sort_by(f64::total_cmp);
        let mut s = Survival {
            censored: cut.len(),
            longest_censored: cut.last().copied().unwrap_or(0.0),
            ..Survival::default()
        };
        let (mut value, mut greenwood) = (1.0_f64, 0.0_f64);
        // Waits of length ≥ t are at risk at t: a censored wait equal to a
        // completed one is still at risk when it ends (the usual convention).
        let (mut i, mut c) = (0, 0);
        while i < done.len() {
            let t = done[i];
            while c < cut.len() && cut[c] < t {
                c += 1;
            }
            let at_risk = (done.len() - i) + (cut.len() - c);
            let d = done[i..]
                .iter()
                .take_while(|x| x.total_cmp(&t).is_eq())
                .count();
            value *= 1.0 - d as f64 / at_risk as f64;
            if at_risk > d {
                greenwood += d as f64 / (at_risk as f64 * (at_risk - d) as f64);
            }
            s.time.push(t);
            s.survival.push(value);
            s.std_error.push(value * greenwood.sqrt());
            s.at_risk.push(at_risk);
            s.events.push(d);
            i += d;
        }
        Ok(s)
    }

    /// S(t): the estimated probability that a wait lasts longer than `t`,
    /// a step function, right-continuous. Beyond the longest completed wait
    /// it keeps its last value (which then only bounds S from above).
    ///
    /// ```
    /// use saltation_powerlaw::survival::Survival;
    /// let s = Survival::kaplan_meier(&[1.0, 2.0], &[]).unwrap();
    /// assert_eq!((s.at(0.5), s.at(1.0), s.at(1.5), s.at(9.0)), (1.0, 0.5, 0.5, 0.0));
    /// ```
    pub fn at(&self, t: f64) -> f64 {
        match self.time.partition_point(|&x| x <= t) {
            0 => 1.0,
            k => self.survival[k - 1],
        }
    }

    /// Completed waits in all (the sum of `events`).
    pub fn completed(&self) -> usize {
        self.events.iter().sum()
    }

    /// The median wait: the first completed wait at which S falls to ½ or
    /// below; `None` when it never does (too much censoring to tell).
    pub fn median(&self) -> Option<f64> {
        self.survival
            .iter()
            .position(|&v| v <= 0.5)
            .map(|k| self.time[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn close(got: f64, want: f64) {
        assert!(
            (got - want).abs() <= 1e-12 * want.abs(),
            "{got} against {want}"
        );
    }

    #[test]
    fn the_textbook_example_is_reproduced() {
        // Kaplan & Meier's own illustration (their §2): deaths at 0.8, 3.1,
        // 5.4, 9.2 and losses at 1.0, 2.7, 7.0, 12.1; the estimate after each
        // death is 7/8, 7/8 · 4/5, · 3/4, · 1/2 (at risk 8, 5, 4, 2).
        let s = Survival::kaplan_meier(&[0.8, 3.1, 5.4, 9.2], &[1.0, 2.7, 7.0, 12.1]).unwrap();
        assert_eq!(s.at_risk, vec![8, 5, 4, 2]);
        let want = [0.875, 0.7, 0.525, 0.2625];
        for (got, want) in s.survival.iter().zip(want) {
            close(*got, want);
        }
        // Greenwood at the first step: S √(d / (n (n − d))) = 7/8 √(1/56).
        close(s.std_error[0], 0.875 * (1.0_f64 / 56.0).sqrt());
        assert_eq!(s.median(), Some(9.2));
        assert_eq!((s.completed(), s.censored), (4, 4));
    }

    #[test]
    fn censored_waits_alone_leave_the_curve_at_one() {
        let s = Survival::kaplan_meier(&[], &[5.0, 7.0]).unwrap();
        assert!(s.time.is_empty());
        assert_eq!((s.at(100.0), s.median()), (1.0, None));
    }

    #[test]
    fn a_censored_wait_tied_with_a_completed_one_is_still_at_risk() {
        let s = Survival::kaplan_meier(&[2.0, 2.0, 4.0], &[2.0]).unwrap();
        assert_eq!((s.at_risk[0], s.events[0]), (4, 2));
        close(s.survival[0], 0.5);
    }

    #[test]
    fn dropping_the_censored_silences_biases_the_tail_and_kaplan_meier_does_not() {
        // Exponential waits (mean 1) watched in windows of 3: each window
        // ends in a censored silence. The true P(W > 2) is e⁻² = 0.135.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let (mut done, mut cut) = (Vec::new(), Vec::new());
        for _ in 0..4000 {
            let mut t = 0.0;
            loop {
                let w = -(1.0 - rng.random::<f64>()).ln();
                if t + w > 3.0 {
                    cut.push(3.0 - t);
                    break;
                }
                done.push(w);
                t += w;
            }
        }
        let truth = (-2.0_f64).exp();
        let km = Survival::kaplan_meier(&done, &cut).unwrap().at(2.0);
        let naive = Survival::kaplan_meier(&done, &[]).unwrap().at(2.0);
        // ≈ 12 000 waits: the estimate's standard error is ≈ 0.003.
        assert!(
            (km - truth).abs() < 0.012,
            "Kaplan–Meier {km}, truth {truth}"
        );
        assert!(
            naive < truth - 0.03,
            "the completed waits alone give {naive}"
        );
    }
}
