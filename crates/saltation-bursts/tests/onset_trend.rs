//! The onset fractions behind the trend test: which quiet time each onset is
//! measured on, at the edges of a record and across segments.

use saltation_bursts::trend::LaplaceTrend;
use saltation_bursts::{
    Activity, Config, Detection, Merge, MissingPolicy, Rational, detect_series,
};

fn cfg() -> Config {
    Config::new(Rational::integer(1), Activity::level(0.5))
}

/// Detects `x` with `c` and checks its onset fractions against `want`.
fn assert_fractions(c: &Config, x: &[f64], want: &[f64]) -> Detection {
    let d = detect_series(c, x).unwrap();
    let got = d.onset_fractions();
    assert!(
        got.len() == want.len() && got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12),
        "{got:?}, want {want:?}"
    );
    d
}

#[test]
fn the_quiet_before_the_first_burst_is_not_on_the_clock() {
    // 5 s quiet, a burst, 1 s, a burst, 3 s quiet: one onset at 1 of 4 s.
    let x = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    assert_fractions(&cfg(), &x, &[0.25]);
}

#[test]
fn busy_time_is_taken_off_the_clock() {
    // burst, 2 s, a 4 s burst, 2 s, burst, 4 s: onsets at 2 and 4 of 8 s
    // of quiet (on the wall clock they would be at 3/13 and 9/13).
    let x = [
        1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
    ];
    assert_fractions(&cfg(), &x, &[0.25, 0.5]);
}

#[test]
fn a_record_that_ends_inside_a_burst_stops_its_clock_at_that_onset() {
    // burst, 1 s, burst, 3 s, a burst still active at the end: the clock
    // stopped at 4 s; the last onset is left out, the other is at 1/4.
    let x = [1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0];
    assert_fractions(&cfg(), &x, &[0.25]);
}

#[test]
fn merged_gaps_are_busy_time_not_quiet_time() {
    let mut c = cfg();
    c.merge = Merge::quiet_longer_than(Rational::integer(1));
    // burst, 2 s, [active, 1 s gap (merged), active], 2 s: one onset at 2/4
    let x = [1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0];
    let d = assert_fractions(&c, &x, &[0.5]);
    assert_eq!(d.bursts.len(), 2);
}

#[test]
fn each_segment_has_its_own_clock_and_a_lone_burst_adds_nothing() {
    let mut c = cfg();
    c.missing = MissingPolicy::SplitSegment;
    // segment 0: burst, 1 s, burst, 1 s -> 0.5; segment 1: one burst only,
    // nothing; segment 2: burst, 3 s, burst, 1 s, a burst active at the end:
    // the clock stops at 4 s, the onset at 3 s gives 0.75.
    let nan = f64::NAN;
    let x = [
        1.0, 0.0, 1.0, 0.0, nan, 0.0, 1.0, 0.0, nan, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0,
    ];
    let d = assert_fractions(&c, &x, &[0.5, 0.75]);
    assert_eq!(d.segments.len(), 3);
}

#[test]
fn a_record_without_a_second_burst_has_nothing_to_test() {
    let d = detect_series(&cfg(), &[0.0, 1.0, 0.0, 0.0]).unwrap();
    assert!(d.onset_fractions().is_empty());
    assert!(LaplaceTrend::of(&d.onset_fractions()).is_err());
}

#[test]
fn the_quiet_times_are_the_waits_of_the_onset_clock_even_across_a_dropped_burst() {
    // The Lewis–Robinson form takes its waits from `quiet_times`: they must
    // be the steps of the clock the fractions are on. A 3 s burst, 1 s, a
    // 1 s burst dropped by min_duration (quiet), 2 s, a 3 s burst, 2 s: the
    // one onset is at 4 of 6 quiet seconds, and its wait is 4 s.
    let mut c = cfg();
    c.min_duration = Some(Rational::integer(2));
    let x = [1.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0];
    let d = assert_fractions(&c, &x, &[4.0 / 6.0]);
    assert_eq!(d.quiet_times(), vec![4.0]);
    let t = LaplaceTrend::of(&d.onset_fractions()).unwrap();
    assert!(t.lewis_robinson(&d.quiet_times()).is_err()); // one wait: no CV
}
