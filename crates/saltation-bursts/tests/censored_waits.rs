//! The censored waits of a record: the silences after each segment's last
//! burst, which a survival estimate takes beside the completed waits
//! (`saltation-powerlaw`'s Kaplan–Meier; the facade's CLI tests check the pair).

use saltation_bursts::{Activity, Config, Merge, MissingPolicy, Rational, detect_series};

fn cfg() -> Config {
    let mut c = Config::new(Rational::integer(1), Activity::level(0.5));
    c.missing = MissingPolicy::SplitSegment;
    c
}

#[test]
fn each_segment_gives_the_silence_after_its_last_burst_and_none_after_a_burst_cut_off() {
    let nan = f64::NAN;
    // segment 0: burst, 1 s, burst, 3 s of quiet to its end -> censored 3;
    // segment 1: quiet only -> nothing; segment 2: burst, 2 s, a burst
    // still active at the end -> nothing (no wait began).
    let x = [
        1.0, 0.0, 1.0, 0.0, 0.0, 0.0, nan, 0.0, 0.0, nan, 1.0, 0.0, 0.0, 1.0,
    ];
    let d = detect_series(&cfg(), &x).unwrap();
    assert_eq!(d.segments.len(), 3);
    assert_eq!(d.quiet_times(), vec![1.0, 2.0]);
    assert_eq!(d.censored_quiet_times(), vec![3.0]);
}

#[test]
fn a_last_burst_right_censored_by_the_merge_gap_gives_no_censored_wait() {
    // With a 2 s merge gap, quiet of 2 s or less at the end could still
    // belong to the last burst: it is right-censored, and its short tail is
    // not a wait.
    let mut c = cfg();
    c.merge = Merge::quiet_longer_than(Rational::integer(2));
    let x = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    let d = detect_series(&c, &x).unwrap();
    assert!(d.bursts.last().unwrap().right_censored);
    assert!(d.censored_quiet_times().is_empty());
}
