//! Does the burst rate change over a record? Laplace's trend test of the
//! burst onsets on the quiet-time clock.
//!
//! Burst statistics pooled over a record assume the record is stationary. A
//! bed that settles, a wind that drifts, a sensor that ages: all make the
//! rate of onsets change over the record, and then waiting times pooled
//! over it mix two regimes and depend on the record length. This module
//! tests for that.
//!
//! **The clock.** Bursts can only start while the record is quiet, so the
//! test runs on the quiet time accumulated after each segment's first burst
//! (busy time removed). If onsets come at a constant rate on that clock (a
//! Poisson process), then given their number n the fractions
//! `u_k` = (quiet time up to onset k) / (the segment's whole quiet time after
//! its first burst) are independent and uniform on [0, 1]
//! ([`Detection::onset_fractions`](crate::Detection::onset_fractions)). A
//! segment that ends inside a burst stopped its quiet clock at that burst's
//! onset: the onset is left out and the others are measured against it
//! (a record truncated at an event).
//!
//! **The test** ([`LaplaceTrend::of`]). The sum of the fractions has mean
//! n/2 and variance n/12, and `Z = (Σ u − n/2) / √(n/12)` is close to
//! standard normal from n ≈ 5 (Laplace's test; Cox & Lewis 1966, §3.3).
//! Z < 0: the onsets come early, the rate falls over the record; Z > 0: it
//! rises. The two-sided p-value is exact (the Irwin–Hall distribution of
//! the sum) for n ≤ 20 and normal above. Segments and records are pooled by
//! pooling their fractions. The test is for a monotone trend; it is blind to
//! a rate that rises and falls back within a record.
//!
//! **Its null is a Poisson process.** Onsets that cluster (bursts of
//! bursts, heavy-tailed waits, the usual case near a threshold) leave long
//! silences at any point of a record, and a record that happens to end in
//! one gives a large negative Z without any trend: the sum of the fractions
//! then spreads more than n/12 and the p-value is too small. A rejection
//! means "not a constant-rate Poisson process", a trend being one way. A
//! longer record, or the same test on separate parts of one, tells them
//! apart (in docs/validation.md a 30-min record's Z = −2.9 became +0.06
//! over 52 min).
//!
//! **The Lewis–Robinson form** ([`LaplaceTrend::lewis_robinson`]) widens
//! the null to any renewal process: independent waits of any one
//! distribution, clustered or regular. Under it the variance of the sum of
//! the fractions is about n·CV²/12, CV the coefficient of variation of the
//! waits, so `Z_LR = Z / CV` (Lewis & Robinson 1974; Kvaløy & Lindqvist
//! 1998). CV is estimated from the waits between onsets on the same clock,
//! which are [`Detection::quiet_times`](crate::Detection::quiet_times). For
//! Poisson onsets CV ≈ 1 and the two agree; for clustered ones (CV > 1)
//! the Lewis–Robinson Z is the smaller. Its p-value is only asymptotic,
//! and it converges slowly when waits are heavy-tailed: for
//! hyperexponential waits of CV 2, a nominal 5 % test rejects a record
//! without trend about 6 % of the time at n ≈ 100 onsets but 13–18 % at
//! n = 10–20, where Laplace's rejects 20–30 % (this module's tests measure
//! 6 % against 32 % at n ≈ 100 and 17 % against 26 % at n ≈ 15). Records pooled with different rates inflate the
//! pooled CV, which makes the test conservative: test such records apart.
//! The CV sees only completed waits: a record that ends in its longest
//! silence keeps that silence out of the CV, and then the Lewis–Robinson
//! form rejects much as Laplace's does (docs/validation.md: a 30-min
//! record's 4 waits gave CV 0.83 and p = 5e-4 before its 25-min silence
//! ended; over 52 min CV = 1.94 and p = 0.98).
//!
//! References: D. R. Cox & P. A. W. Lewis, *The Statistical Analysis of
//! Series of Events* (1966), §3.3; P. A. W. Lewis & D. W. Robinson,
//! "Testing for a monotone trend in a modulated renewal process", in
//! *Reliability and Biometry* (SIAM, 1974), 163–182; J. T. Kvaløy &
//! B. H. Lindqvist, "TTT-based tests for trend in repairable systems
//! data", *Reliab. Eng. Syst. Saf.* 60 (1998) 13–28.
//!
//! ```
//! use saltation_bursts::trend::LaplaceTrend;
//! use saltation_bursts::{detect_series, Activity, Config, Rational};
//! // Bursts (value 1) every 3 samples for the first 30, then one at 80:
//! // the onsets come early in the record's quiet time.
//! let mut x = vec![0.0; 100];
//! for k in (0..30).step_by(3).chain([80]) {
//!     x[k] = 1.0;
//! }
//! let dt = Rational::integer(1);
//! let d = detect_series(&Config::new(dt, Activity::level(0.5)), &x).unwrap();
//! let u = d.onset_fractions();
//! assert_eq!(u.len(), 10); // the onsets after the first burst
//! let t = LaplaceTrend::of(&u).unwrap();
//! assert!(t.z < -2.0 && t.p_value < 0.05);
//! // The waits between onsets (nine of 2 s, then 52 s) spread, CV ≈ 2.3:
//! // as a renewal process without trend these onsets are not unusual.
//! let lr = t.lewis_robinson(&d.quiet_times()).unwrap();
//! assert_eq!(lr.waits, 10);
//! assert!(lr.cv > 2.2 && lr.z > -2.0 && lr.p_value > 0.1);
//! ```

use crate::BurstError;

/// Laplace's trend test of a set of onset fractions (see the
/// [module](self) documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaplaceTrend {
    /// Onsets tested (fractions).
    pub onsets: usize,
    /// Of them, those in the first half of their record's quiet time (u < ½).
    pub early: usize,
    /// Σ u.
    pub fraction_sum: f64,
    /// (Σ u − n/2) / √(n/12): negative when the rate falls.
    pub z: f64,
    /// Two-sided p-value of |Σ u − n/2| under a constant rate: exact
    /// (Irwin–Hall) for n ≤ [`LaplaceTrend::EXACT_UP_TO`], normal above.
    pub p_value: f64,
}

impl LaplaceTrend {
    /// Largest n for which the p-value is the exact Irwin–Hall tail (its
    /// alternating sum loses about 10 of 16 digits at n = 20).
    pub const EXACT_UP_TO: usize = 20;

    /// The test of `fractions`, each in [0, 1]. An empty slice or a value
    /// outside [0, 1] (NaN included) is [`BurstError::OutOfRange`].
    ///
    /// ```
    /// use saltation_bursts::trend::LaplaceTrend;
    /// let t = LaplaceTrend::of(&[0.5]).unwrap();
    /// assert_eq!((t.onsets, t.early, t.z), (1, 0, 0.0));
    /// assert!((t.p_value - 1.0).abs() < 1e-12);
    /// assert!(LaplaceTrend::of(&[]).is_err());
    /// assert!(LaplaceTrend::of(&[1.5]).is_err());
    /// ```
    pub fn of(fractions: &[f64]) -> Result<LaplaceTrend, BurstError> {
        if fractions.is_empty() {
            return Err(BurstError::OutOfRange {
                what: "onset fractions",
                why: "no onset to test".to_owned(),
            });
        }
        if let Some(u) = fractions.iter().find(|u| !(0.0..=1.0).contains(*u)) {
            return Err(BurstError::OutOfRange {
                what: "onset fractions",
                why: format!("{u} is not in [0, 1]"),
            });
        }
        let n = fractions.len();
        let sum: f64 = fractions.iter().sum();
        let half = n as f64 / 2.0;
        let z = (sum - half) / (n as f64 / 12.0).sqrt();
        let p_value = if n <= Self::EXACT_UP_TO {
            // P(|S − n/2| ≥ |s − n/2|) = 2 P(S ≤ n/2 − |s − n/2|), by symmetry.
            (2.0 * irwin_hall_cdf(n, half - (sum - half).abs())).min(1.0)
        } else {
            erfc(z.abs() / std::f64::consts::SQRT_2)
        };
        Ok(LaplaceTrend {
            onsets: n,
            early: fractions.iter().filter(|&&u| u < 0.5).count(),
            fraction_sum: sum,
            z,
            p_value,
        })
    }
}

/// The Lewis–Robinson form of the trend test: Laplace's Z divided by the
/// coefficient of variation of the waits between onsets (see the
/// [module](self) documentation), from [`LaplaceTrend::lewis_robinson`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LewisRobinson {
    /// Waits the coefficient of variation was estimated from.
    pub waits: usize,
    /// Their coefficient of variation: sample standard deviation (n − 1)
    /// over mean. 1 for Poisson onsets, above 1 when they cluster.
    pub cv: f64,
    /// Laplace's Z over `cv`.
    pub z: f64,
    /// Two-sided normal p-value of `z` (asymptotic; liberal for few onsets
    /// with heavy-tailed waits, see the module documentation).
    pub p_value: f64,
}

impl LaplaceTrend {
    /// The Lewis–Robinson form of this test, whose null is any renewal
    /// process: `waits` are the times between consecutive onsets on the
    /// clock of the fractions, in any unit (for a [`Detection`](crate::Detection)
    /// they are its [`quiet_times`](crate::Detection::quiet_times)). Fewer
    /// than two waits, a wait that is negative or not finite, or waits that
    /// do not vary (a zero coefficient of variation) are
    /// [`BurstError::OutOfRange`].
    ///
    /// ```
    /// use saltation_bursts::trend::LaplaceTrend;
    /// let t = LaplaceTrend::of(&[0.1, 0.2, 0.3]).unwrap();
    /// // waits 1 and 3: mean 2, standard deviation √2
    /// let lr = t.lewis_robinson(&[1.0, 3.0]).unwrap();
    /// assert!((lr.cv - 2.0_f64.sqrt() / 2.0).abs() < 1e-12);
    /// assert!((lr.z - t.z / lr.cv).abs() < 1e-12);
    /// assert!(t.lewis_robinson(&[2.0]).is_err()); // one wait
    /// assert!(t.lewis_robinson(&[2.0, 2.0]).is_err()); // CV = 0
    /// assert!(t.lewis_robinson(&[2.0, -1.0]).is_err());
    /// ```
    pub fn lewis_robinson(&self, waits: &[f64]) -> Result<LewisRobinson, BurstError> {
        let bad = |why: String| BurstError::OutOfRange {
            what: "waits between onsets",
            why,
        };
        if waits.len() < 2 {
            return Err(bad(format!(
                "{} wait(s): two are needed for a coefficient of variation",
                waits.len()
            )));
        }
        if let Some(w) = waits.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(bad(format!("{w} is not a finite non-negative time")));
        }
        let n = waits.len() as f64;
        let mean = waits.iter().sum::<f64>() / n;
        let var = waits.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let cv = var.sqrt() / mean;
        if !(cv.is_finite() && cv > 0.0) {
            return Err(bad(
                "the waits do not vary: their coefficient of variation is zero".to_owned(),
            ));
        }
        let z = self.z / cv;
        Ok(LewisRobinson {
            waits: waits.len(),
            cv,
            z,
            p_value: erfc(z.abs() / std::f64::consts::SQRT_2),
        })
    }
}

/// P(U_1 + … + U_n ≤ x) for n independent uniforms on [0, 1]:
/// (1/n!) Σ_{k ≤ x} (−1)^k C(n, k) (x − k)^n.
fn irwin_hall_cdf(n: usize, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= n as f64 {
        return 1.0;
    }
    let mut total = 0.0;
    let mut binom = 1.0; // C(n, k)
    let mut k = 0usize;
    while (k as f64) < x && k <= n {
        let term = binom * (x - k as f64).powi(n as i32);
        total += if k.is_multiple_of(2) { term } else { -term };
        binom = binom * (n - k) as f64 / (k + 1) as f64;
        k += 1;
    }
    let factorial: f64 = (1..=n).map(|i| i as f64).product();
    (total / factorial).clamp(0.0, 1.0)
}

/// The complementary error function (Numerical Recipes' Chebyshev fit,
/// fractional error below 1.2e-7: ample for a p-value).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn irwin_hall_cdf_matches_its_closed_forms() {
        // n = 1: x; n = 2: x²/2 below 1; n = 3 at its centre: 1/2.
        assert_relative_eq!(irwin_hall_cdf(1, 0.3), 0.3, epsilon = 1e-15);
        assert_relative_eq!(irwin_hall_cdf(2, 0.6), 0.18, epsilon = 1e-15);
        assert_relative_eq!(irwin_hall_cdf(2, 1.5), 1.0 - 0.125, epsilon = 1e-15);
        assert_relative_eq!(irwin_hall_cdf(3, 1.5), 0.5, epsilon = 1e-14);
        // n = 20 at its centre, where the alternating sum cancels most.
        assert_relative_eq!(irwin_hall_cdf(20, 10.0), 0.5, epsilon = 1e-8);
    }

    #[test]
    fn the_exact_and_normal_p_values_match_references_computed_apart() {
        // References: the Irwin–Hall tail in exact rational arithmetic
        // (Python fractions) and math.erfc, at n = 20, Σu = 10 − z √(20/12).
        // The normal tail is 0.6–6 % off the exact one there: why n ≤ 20 is
        // exact.
        for (z, exact, normal) in [
            (0.5, 0.619_512_540_881_694_4, 0.617_075_077_451_973_8),
            (2.0, 0.044_942_792_405_299_07, 0.045_500_263_896_358_44),
            (2.5, 0.011_681_591_071_993_36, 0.012_419_330_651_552_278),
        ] {
            let s = 10.0 - z * (20.0_f64 / 12.0).sqrt();
            assert_relative_eq!(2.0 * irwin_hall_cdf(20, s), exact, max_relative = 1e-8);
            assert_relative_eq!(
                erfc(z / std::f64::consts::SQRT_2),
                normal,
                max_relative = 2e-7
            );
        }
    }

    #[test]
    fn uniform_fractions_give_p_values_that_are_uniform() {
        // Under the null the test rejects at 5 % about 5 % of the time, on
        // both the exact (n = 8) and the normal (n = 40) branch.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for n in [8usize, 40] {
            let trials = 4000;
            let rejected = (0..trials)
                .filter(|_| {
                    let u: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
                    LaplaceTrend::of(&u).unwrap().p_value < 0.05
                })
                .count();
            let rate = rejected as f64 / trials as f64;
            // binomial standard error at 5 %: 0.34 %; allow 4 of them
            assert!((rate - 0.05).abs() < 0.014, "n = {n}: rate {rate}");
        }
    }

    #[test]
    fn a_falling_rate_is_detected_and_its_sign_is_negative() {
        // Onsets thinned as exp(-3 u): far more early than late.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut u = Vec::new();
        while u.len() < 30 {
            let x: f64 = rng.random();
            if rng.random::<f64>() < (-3.0 * x).exp() {
                u.push(x);
            }
        }
        let t = LaplaceTrend::of(&u).unwrap();
        assert!(t.z < -3.0, "{t:?}");
        assert!(t.p_value < 0.01, "{t:?}");
        assert!(t.early > 20, "{t:?}");
        let rising: Vec<f64> = u.iter().map(|x| 1.0 - x).collect();
        assert_relative_eq!(LaplaceTrend::of(&rising).unwrap().z, -t.z, epsilon = 1e-12);
    }

    /// Onset fractions and waits of one record of an ordinary renewal
    /// process (an onset at 0, waits drawn by `wait`) watched for `horizon`.
    fn renewal_record(
        rng: &mut rand_pcg::Pcg64,
        horizon: f64,
        mut wait: impl FnMut(&mut rand_pcg::Pcg64) -> f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let (mut t, mut u, mut w) = (0.0, Vec::new(), Vec::new());
        loop {
            let x = wait(rng);
            t += x;
            if t > horizon {
                return (u, w);
            }
            u.push(t / horizon);
            w.push(x);
        }
    }

    /// Rejection rates at 5 % of Laplace's test and of its Lewis–Robinson
    /// form over `trials` records without trend.
    fn rejection_rates(
        seed: u64,
        trials: usize,
        horizon: f64,
        mut wait: impl FnMut(&mut rand_pcg::Pcg64) -> f64,
    ) -> (f64, f64) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let (mut laplace, mut lr, mut tested) = (0, 0, 0);
        while tested < trials {
            let (u, w) = renewal_record(&mut rng, horizon, &mut wait);
            let Ok(t) = LaplaceTrend::of(&u) else {
                continue;
            };
            let Ok(l) = t.lewis_robinson(&w) else {
                continue;
            };
            tested += 1;
            laplace += usize::from(t.p_value < 0.05);
            lr += usize::from(l.p_value < 0.05);
        }
        (laplace as f64 / trials as f64, lr as f64 / trials as f64)
    }

    /// A hyperexponential wait of mean 1 and CV 2 (balanced means: rate 2p
    /// with probability p, 2(1 − p) otherwise).
    fn hyperexponential(rng: &mut rand_pcg::Pcg64) -> f64 {
        let c2: f64 = 4.0;
        let p = 0.5 * (1.0 + ((c2 - 1.0) / (c2 + 1.0)).sqrt());
        let rate = if rng.random::<f64>() < p {
            2.0 * p
        } else {
            2.0 * (1.0 - p)
        };
        -(1.0 - rng.random::<f64>()).ln() / rate
    }

    #[test]
    fn clustered_onsets_without_trend_fool_laplace_but_not_lewis_robinson() {
        // Hyperexponential waits of CV 2, ≈ 100 onsets a record.
        let (laplace, lr) = rejection_rates(11, 2000, 100.0, hyperexponential);
        // measured 0.32 and 0.06 (binomial standard error ≈ 0.5 %)
        assert!(laplace > 0.22, "Laplace rejects {laplace}");
        assert!(lr < 0.085, "Lewis–Robinson rejects {lr}");
    }

    #[test]
    fn with_few_clustered_onsets_lewis_robinson_is_liberal_but_less_than_laplace() {
        // The same waits, ≈ 15 onsets a record: the asymptotic p-value of
        // the Lewis–Robinson form rejects too often (the module docs say
        // so), though far less than Laplace's.
        let (laplace, lr) = rejection_rates(12, 2000, 15.0, hyperexponential);
        // measured 0.17 and 0.26
        assert!(lr > 0.08 && lr < 0.25, "Lewis–Robinson rejects {lr}");
        assert!(
            laplace > lr + 0.05,
            "Laplace rejects {laplace}, Lewis–Robinson {lr}"
        );
    }

    #[test]
    fn for_poisson_onsets_lewis_robinson_keeps_its_level() {
        let exp = |rng: &mut rand_pcg::Pcg64| -(1.0 - rng.random::<f64>()).ln();
        let (laplace, lr) = rejection_rates(5, 4000, 40.0, exp);
        assert!((laplace - 0.05).abs() < 0.014, "Laplace rejects {laplace}");
        assert!((lr - 0.05).abs() < 0.014, "Lewis–Robinson rejects {lr}");
    }

    #[test]
    fn a_falling_rate_of_clustered_onsets_is_still_found_by_lewis_robinson() {
        // Hyperexponential waits (CV 2) whose rate falls fivefold across the
        // record: waits stretched by exp(ln 5 · t / horizon).
        let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
        let horizon = 400.0;
        let mut found = 0;
        for _ in 0..200 {
            let (mut t, mut u, mut w) = (0.0, Vec::new(), Vec::new());
            loop {
                let x = hyperexponential(&mut rng) * (5.0_f64.ln() * t / horizon).exp();
                t += x;
                if t > horizon {
                    break;
                }
                u.push(t / horizon);
                w.push(x);
            }
            let l = LaplaceTrend::of(&u).unwrap().lewis_robinson(&w).unwrap();
            found += usize::from(l.p_value < 0.05 && l.z < 0.0);
        }
        assert!(found > 150, "found in {found} of 200"); // measured 182
    }

    #[test]
    fn a_nan_fraction_is_an_error_not_a_p_value() {
        assert!(matches!(
            LaplaceTrend::of(&[0.2, f64::NAN]),
            Err(BurstError::OutOfRange { .. })
        ));
    }

    #[test]
    fn a_nan_or_infinite_wait_is_an_error_not_a_p_value() {
        let t = LaplaceTrend::of(&[0.2, 0.6]).unwrap();
        for bad in [f64::NAN, f64::INFINITY] {
            assert!(matches!(
                t.lewis_robinson(&[1.0, bad]),
                Err(BurstError::OutOfRange { .. })
            ));
        }
        assert!(t.lewis_robinson(&[0.0, 0.0]).is_err());
    }
}
