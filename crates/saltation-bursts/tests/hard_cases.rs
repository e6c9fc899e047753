//! The hard cases of `shared/docs/bursts.md` §6 that apply to the detector.

use saltation_bursts::{
    Activity, Baseline, BurstError, Clock, Comparison, Config, Detection, Detector, GapConvention,
    Merge, MissingPolicy, Rational, Segment, detect, detect_series,
};

fn r(n: u64, d: u64) -> Rational {
    Rational::new(n, d).unwrap()
}

fn paper(dt: Rational) -> Config {
    Config::carneiro2015(dt)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

fn windows(d: &Detection) -> Vec<(u64, u64)> {
    d.bursts
        .iter()
        .map(|b| (b.first_sample, b.last_sample))
        .collect()
}

// 6.1 Degenerate inputs

#[test]
fn empty_series_is_a_typed_error_in_batch_and_nothing_in_streaming() {
    let cfg = Config::new(r(1, 1), Activity::level(0.0));
    assert_eq!(detect_series(&cfg, &[]), Err(BurstError::EmptySeries));
    let mut det = Detector::new(cfg).unwrap();
    let mut out = Detection::default();
    det.finish(&mut out);
    assert!(out.bursts.is_empty() && out.segments.is_empty());
}

#[test]
fn one_sample_gives_no_increment_event_and_a_censored_level_event() {
    let d = detect_series(&paper(r(1, 30)), &[500.0]).unwrap();
    assert!(d.bursts.is_empty());
    let d = detect_series(&Config::new(r(1, 1), Activity::level(1.0)), &[5.0]).unwrap();
    assert_eq!(d.bursts.len(), 1);
    assert!(d.bursts[0].left_censored && d.bursts[0].right_censored);
}

#[test]
fn constant_series_gives_no_event_below_level_and_in_increment_mode() {
    let x = vec![7.0; 100];
    assert!(
        detect_series(&paper(r(1, 30)), &x)
            .unwrap()
            .bursts
            .is_empty()
    );
    let d = detect_series(&Config::new(r(1, 1), Activity::level(7.0)), &x).unwrap();
    assert!(d.bursts.is_empty());
    let h = detect_series(&Config::new(r(1, 1), Activity::hysteresis(8.0, 1.0)), &x).unwrap();
    assert!(h.bursts.is_empty());
}

#[test]
fn all_active_series_is_one_doubly_censored_burst_without_wait_and_out_of_stats() {
    let x = vec![7.0; 100];
    let d = detect_series(&Config::new(r(1, 1), Activity::level(1.0)), &x).unwrap();
    assert_eq!(d.bursts.len(), 1);
    let b = &d.bursts[0];
    assert!(b.left_censored && b.right_censored && b.wait.is_none());
    assert_eq!(b.n_samples, 100);
    assert!(d.sizes().is_empty() && d.quiet_times().is_empty());
}

#[test]
fn all_nan_series_follows_the_missing_policy() {
    let x = vec![f64::NAN; 10];
    let mut cfg = Config::new(r(1, 1), Activity::level(1.0));
    assert!(matches!(
        detect_series(&cfg, &x),
        Err(BurstError::MissingValue { index: 0, .. })
    ));
    cfg.missing = MissingPolicy::SplitSegment;
    let d = detect_series(&cfg, &x).unwrap();
    assert!(d.bursts.is_empty() && d.segments.is_empty());
    cfg.missing = MissingPolicy::TreatAsInactive;
    let d = detect_series(&cfg, &x).unwrap();
    assert!(d.bursts.is_empty());
    assert_eq!(d.segments.len(), 1);
    assert_eq!(d.segments[0].n_missing, 10);
}

#[test]
fn non_monotone_and_duplicate_timestamps_and_bad_parameters_are_errors() {
    let cfg = Config::with_timestamps(r(1, 1000), 10, Activity::level(0.0));
    let v = [1.0, 2.0, 3.0];
    for t in [[0, 10, 5], [0, 10, 10]] {
        assert!(matches!(
            detect(&cfg, &[Segment::timestamps(&t, &v)]),
            Err(BurstError::NonMonotone { index: 2, .. })
        ));
    }
    assert!(matches!(
        detect(&cfg, &[Segment::timestamps(&[0, 1], &v)]),
        Err(BurstError::LengthMismatch { .. })
    ));
    let mut bad = Config::new(Rational::ZERO, Activity::level(0.0));
    assert!(matches!(
        bad.validate(),
        Err(BurstError::NonPositive { .. })
    ));
    bad.time_base = r(1, 1);
    bad.clock = Clock::Uniform { step: 0 };
    assert!(matches!(
        bad.validate(),
        Err(BurstError::NonPositive { .. })
    ));
    assert!("-1/30".parse::<Rational>().is_err());
    assert!(Rational::from_decimal_f64(-0.5).is_err());
    for a in [
        Activity::level(f64::NAN),
        Activity::hysteresis(1.0, 2.0),
        Activity::increment(-1.0),
        Activity::hysteresis(f64::INFINITY, 0.0),
    ] {
        assert!(Detector::new(Config::new(r(1, 1), a)).is_err(), "{a:?}");
    }
    let mut c = Config::new(r(1, 1), Activity::increment(3.0));
    c.baseline = Baseline::Threshold;
    assert!(c.validate().is_err());
}

#[test]
fn a_rejected_sample_leaves_the_detector_unchanged() {
    let cfg = Config::with_timestamps(r(1, 1), 1, Activity::level(0.5));
    let mut det = Detector::new(cfg.clone()).unwrap();
    let mut out = Detection::default();
    det.push_at(0, 1.0, &mut out).unwrap();
    det.push_at(1, 1.0, &mut out).unwrap();
    assert!(det.push_at(1, 0.0, &mut out).is_err());
    assert!(det.push_at(2, f64::NAN, &mut out).is_err());
    det.push_at(2, 0.0, &mut out).unwrap();
    det.finish(&mut out);
    let want = detect(&cfg, &[Segment::timestamps(&[0, 1, 2], &[1.0, 1.0, 0.0])]).unwrap();
    assert_eq!(out, want);
}

// 6.2 Increment detector (paper)

#[test]
fn lone_spike_marks_only_the_spike_frame() {
    let d = detect_series(&paper(r(1, 30)), &[0.0, 0.0, 500.0, 0.0, 0.0]).unwrap();
    assert_eq!(windows(&d), vec![(2, 2)]);
    let b = &d.bursts[0];
    assert!(close(b.duration_seconds(), 1.0 / 30.0));
    assert!(close(b.size, 500.0 / 30.0));
    // Only 2 quiet frames on each side, less than the 3 s gap: an unseen
    // burst could merge with it, so it is censored on both sides; with 91
    // quiet frames on each side it is a clean event.
    assert!(b.right_censored && b.left_censored);
    let mut x = vec![0.0; 92];
    x.push(500.0);
    x.extend([0.0; 91]);
    let d = detect_series(&paper(r(1, 30)), &x).unwrap();
    assert!(!d.bursts[0].censored());
}

#[test]
fn step_plateau_step_is_one_bridged_event() {
    let d = detect_series(&paper(r(1, 30)), &[0.0, 500.0, 510.0, 505.0, 0.0]).unwrap();
    assert_eq!(windows(&d), vec![(1, 3)]);
    // The unmarked plateau frame 510 is inside the window and is the peak.
    assert!(close(d.bursts[0].peak, 510.0));
    assert!(close(d.bursts[0].sum, 1515.0));
}

#[test]
fn ramp_of_30_per_frame_gives_nothing_and_31_gives_one_event() {
    let ramp = |s: f64| (0..=100).map(|k| k as f64 * s).collect::<Vec<_>>();
    assert!(
        detect_series(&paper(r(1, 30)), &ramp(30.0))
            .unwrap()
            .bursts
            .is_empty()
    );
    let d = detect_series(&paper(r(1, 30)), &ramp(31.0)).unwrap();
    assert_eq!(d.bursts.len(), 1);
    assert_eq!(
        (d.bursts[0].first_sample, d.bursts[0].last_sample),
        (1, 100)
    );
}

#[test]
fn slow_decay_ends_at_the_frame_holding_100() {
    let x = [0.0, 500.0, 400.0, 300.0, 200.0, 100.0, 50.0, 20.0, 0.0, 0.0];
    let d = detect_series(&paper(r(1, 30)), &x).unwrap();
    assert_eq!(windows(&d), vec![(1, 5)]);
}

#[test]
fn baseline_noise_of_31_is_one_event_and_of_30_is_none() {
    let noise = |a: f64| {
        (0..200)
            .map(|k| if k % 2 == 0 { 100.0 } else { 100.0 + a })
            .collect::<Vec<_>>()
    };
    let d = detect_series(&paper(r(1, 30)), &noise(31.0)).unwrap();
    assert_eq!(d.bursts.len(), 1);
    assert!(
        detect_series(&paper(r(1, 30)), &noise(30.0))
            .unwrap()
            .bursts
            .is_empty()
    );
}

/// A burst on frames 10..=20 then a single noise jump after `quiet` inactive frames.
fn burst_then_jump(quiet: usize) -> Vec<f64> {
    let mut x = vec![0.0; 10];
    x.extend(std::iter::repeat_n(500.0, 11));
    x.extend(std::iter::repeat_n(0.0, quiet));
    x.push(31.0);
    x.extend(std::iter::repeat_n(31.0, 200));
    x
}

#[test]
fn noise_jump_within_3s_merges_and_one_frame_later_separates() {
    // After the burst's last frame (20, marked by the fall), `quiet` zero
    // frames, then a rise of 31 marks one frame.
    for (quiet, n) in [(87, 1), (90, 1), (91, 2)] {
        let d = detect_series(&paper(r(1, 30)), &burst_then_jump(quiet)).unwrap();
        assert_eq!(d.bursts.len(), n, "quiet frames {quiet}");
    }
}

// 6.3 Merge-gap arithmetic

fn two_bursts(quiet: usize) -> Vec<f64> {
    let mut x = vec![0.0; 5];
    x.extend([1.0; 3]);
    x.extend(std::iter::repeat_n(0.0, quiet));
    x.extend([1.0; 3]);
    x.extend([0.0; 5]);
    x
}

fn level_gap(dt: Rational, gap: Rational) -> Config {
    let mut c = Config::new(dt, Activity::level(0.5));
    c.merge = Merge::quiet_longer_than(gap);
    c
}

#[test]
fn exactly_3s_of_quiet_merges_at_30fps_and_one_more_frame_separates() {
    let c = level_gap(r(1, 30), Rational::integer(3));
    assert_eq!(detect_series(&c, &two_bursts(90)).unwrap().bursts.len(), 1);
    let d = detect_series(&c, &two_bursts(91)).unwrap();
    assert_eq!(d.bursts.len(), 2);
    // Summing 1/30 ninety times is below 3; ticks are exact.
    let summed: f64 = (0..90).map(|_| 1.0 / 30.0).sum();
    assert!(summed < 3.0);
    assert!(close(
        d.bursts[1].quiet_before_seconds().unwrap(),
        91.0 / 30.0
    ));
}

#[test]
fn at_29_97_fps_89_quiet_frames_merge_and_90_separate() {
    let c = level_gap(r(1001, 30000), Rational::integer(3));
    assert_eq!(detect_series(&c, &two_bursts(89)).unwrap().bursts.len(), 1);
    assert_eq!(detect_series(&c, &two_bursts(90)).unwrap().bursts.len(), 2);
    // Same on a fine time base: 1 tick = 1/30000 s, 1001 ticks per frame.
    let mut fine = level_gap(r(1, 30000), Rational::integer(3));
    fine.clock = Clock::Uniform { step: 1001 };
    assert_eq!(
        detect_series(&fine, &two_bursts(89)).unwrap().bursts.len(),
        1
    );
    assert_eq!(
        detect_series(&fine, &two_bursts(90)).unwrap().bursts.len(),
        2
    );
}

#[test]
fn onset_difference_convention_switches_one_frame_earlier() {
    let mut c = level_gap(r(1, 30), Rational::integer(3));
    c.merge.convention = GapConvention::OnsetDifference;
    assert_eq!(detect_series(&c, &two_bursts(89)).unwrap().bursts.len(), 1);
    assert_eq!(detect_series(&c, &two_bursts(90)).unwrap().bursts.len(), 2);
}

#[test]
fn non_strict_gap_comparison_separates_at_exactly_the_gap() {
    let mut c = level_gap(r(1, 30), Rational::integer(3));
    c.merge.comparison = Comparison::GreaterOrEqual;
    assert_eq!(detect_series(&c, &two_bursts(89)).unwrap().bursts.len(), 1);
    assert_eq!(detect_series(&c, &two_bursts(90)).unwrap().bursts.len(), 2);
}

#[test]
fn gap_of_0_29_s_at_100_hz_is_29_samples_not_28() {
    let c = level_gap(r(1, 100), Rational::from_decimal_f64(0.29).unwrap());
    assert_eq!(detect_series(&c, &two_bursts(29)).unwrap().bursts.len(), 1);
    assert_eq!(detect_series(&c, &two_bursts(30)).unwrap().bursts.len(), 2);
}

// 6.4 Boundaries, segments, gaps

#[test]
fn edge_bursts_are_censored_and_one_sample_from_the_end_is_not() {
    let c = Config::new(r(1, 1), Activity::level(0.5));
    let d = detect_series(&c, &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]).unwrap();
    let flags: Vec<_> = d
        .bursts
        .iter()
        .map(|b| (b.left_censored, b.right_censored))
        .collect();
    assert_eq!(flags, vec![(true, false), (false, false), (false, true)]);
    let d = detect_series(&c, &[0.0, 1.0, 0.0]).unwrap();
    assert!(!d.bursts[0].censored());
    assert_eq!(d.sizes(), vec![1.0]);
}

#[test]
fn burst_not_confirmed_closed_within_the_gap_of_the_end_is_censored() {
    let c = level_gap(r(1, 1), Rational::integer(3));
    let mut x = vec![0.0; 5];
    x.extend([1.0, 1.0, 0.0, 0.0, 0.0]);
    let d = detect_series(&c, &x).unwrap();
    assert!(d.bursts[0].right_censored && !d.bursts[0].left_censored);
    x.push(0.0);
    let d = detect_series(&c, &x).unwrap();
    assert!(!d.bursts[0].censored());
}

#[test]
fn segments_cut_a_spanning_burst_into_two_censored_ones_without_a_wait() {
    let c = Config::new(r(1, 1), Activity::level(0.5));
    let a = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0];
    let b = [1.0, 1.0, 0.0, 0.0];
    let d = detect(&c, &[Segment::uniform(0, &a), Segment::uniform(6, &b)]).unwrap();
    assert_eq!(d.bursts.len(), 3);
    assert!(d.bursts[1].right_censored && d.bursts[2].left_censored);
    assert!(d.bursts[2].wait.is_none());
    assert_eq!(d.bursts[1].wait.unwrap().quiet, 1);
    assert_eq!(d.segments.len(), 2);
    assert_eq!(d.quiet_times(), vec![1.0]);
}

#[test]
fn nan_inside_a_burst_splits_or_is_bridged_by_policy() {
    let x = [0.0, 1.0, 1.0, f64::NAN, 1.0, 1.0, 0.0];
    let mut c = level_gap(r(1, 1), Rational::integer(2));
    c.missing = MissingPolicy::SplitSegment;
    let d = detect_series(&c, &x).unwrap();
    assert_eq!(d.bursts.len(), 2);
    assert!(d.bursts[0].right_censored && d.bursts[1].left_censored);
    assert_eq!(d.segments.len(), 2);
    assert_eq!(d.bursts[1].start, 4); // time keeps running across the split
    c.missing = MissingPolicy::TreatAsInactive;
    let d = detect_series(&c, &x).unwrap();
    assert_eq!(d.bursts.len(), 1);
    let b = &d.bursts[0];
    assert_eq!((b.n_samples, b.n_missing), (5, 1));
    assert!(close(b.size, 4.0) && close(b.mean, 1.0));
    // With no gap, the missing sample separates.
    c.merge = Merge::NONE;
    assert_eq!(detect_series(&c, &x).unwrap().bursts.len(), 2);
}

#[test]
fn nan_never_compares_silently_in_increment_mode() {
    let x = [0.0, 0.0, f64::NAN, 500.0, 500.0, 0.0];
    let mut c = paper(r(1, 30));
    c.missing = MissingPolicy::TreatAsInactive;
    let d = detect_series(&c, &x).unwrap();
    // NaN→500 is not evaluated; 500→0 marks frame 4 only.
    assert_eq!(windows(&d), vec![(4, 4)]);
    assert!(d.bursts.iter().all(|b| b.size.is_finite()));
}

#[test]
fn dropped_frame_hole_is_not_an_increment_and_splits_under_split_policy() {
    // 10 ms frames, a hole of two periods between t=30 and t=50.
    let t = [0, 10, 20, 30, 50, 60, 70];
    let x = [0.0, 500.0, 500.0, 500.0, 900.0, 900.0, 0.0];
    let mut c = Config::with_timestamps(r(1, 1000), 10, Activity::increment(30.0));
    c.clock = Clock::Timestamps {
        nominal_period: 10,
        max_interval: Some(15),
    };
    c.merge = Merge::quiet_longer_than(r(1, 10));
    c.missing = MissingPolicy::TreatAsInactive;
    let d = detect(&c, &[Segment::timestamps(&t, &x)]).unwrap();
    // 0→500 marks frame 1; 500→900 across the hole is not evaluated;
    // 900→0 marks frame 5. Quiet 10 ms bridges them (frame 3 ends at 40).
    assert_eq!(windows(&d), vec![(1, 5)]);
    assert_eq!(d.bursts[0].end, 70);
    c.missing = MissingPolicy::SplitSegment;
    let d = detect(&c, &[Segment::timestamps(&t, &x)]).unwrap();
    assert_eq!(d.segments.len(), 2);
    assert_eq!(d.bursts.len(), 2);
    assert!(d.bursts[0].right_censored && d.bursts[1].left_censored);
    c.missing = MissingPolicy::Error;
    assert!(matches!(
        detect(&c, &[Segment::timestamps(&t, &x)]),
        Err(BurstError::Hole { interval: 20, .. })
    ));
}

#[test]
fn duplicated_frame_inside_a_burst_does_not_split_it() {
    let x = [0.0, 500.0, 500.0, 0.0];
    assert_eq!(
        windows(&detect_series(&paper(r(1, 30)), &x).unwrap()),
        vec![(1, 2)]
    );
}

#[test]
fn uneven_sampling_rectangle_sizes_use_the_next_timestamp_and_the_nominal_last_period() {
    // t = [0, 0.1, 0.3, 0.35] s; all active.
    let c = Config::with_timestamps(r(1, 100), 10, Activity::level(0.0));
    let d = detect(
        &c,
        &[Segment::timestamps(&[0, 10, 30, 35], &[1.0, 2.0, 3.0, 4.0])],
    )
    .unwrap();
    let b = &d.bursts[0];
    assert!(close(b.size, 0.1 + 2.0 * 0.2 + 3.0 * 0.05 + 4.0 * 0.1));
    assert_eq!((b.start, b.end), (0, 45));
}

// 6.5 Level / hysteresis / filters

#[test]
fn value_equal_to_threshold_is_inactive_strict_and_active_non_strict() {
    let x = [0.0, 2.0, 0.0];
    let c = Config::new(r(1, 1), Activity::level(2.0));
    assert!(detect_series(&c, &x).unwrap().bursts.is_empty());
    let c = Config::new(
        r(1, 1),
        Activity::Level {
            threshold: 2.0,
            comparison: Comparison::GreaterOrEqual,
        },
    );
    assert_eq!(detect_series(&c, &x).unwrap().bursts.len(), 1);
}

#[test]
fn hysteresis_keeps_one_event_where_a_plain_level_flickers() {
    let mut x = vec![0.0, 5.0];
    for k in 0..20 {
        x.push(if k % 2 == 0 { 2.0 } else { 4.5 });
    }
    x.push(0.0);
    let h = detect_series(&Config::new(r(1, 1), Activity::hysteresis(4.0, 1.0)), &x).unwrap();
    assert_eq!(h.bursts.len(), 1);
    let l = detect_series(&Config::new(r(1, 1), Activity::level(4.0)), &x).unwrap();
    assert_eq!(l.bursts.len(), 11);
}

#[test]
fn min_duration_drops_a_one_sample_event_and_its_time_becomes_quiet() {
    let x = [0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0];
    let mut c = level_gap(r(1, 1), Rational::integer(1));
    c.min_duration = Some(Rational::integer(2));
    let d = detect_series(&c, &x).unwrap();
    assert_eq!(windows(&d), vec![(1, 3), (9, 10)]);
    // The neighbours stay separate: they were each more than the gap away
    // from the dropped burst, so farther apart than the gap.
    assert_eq!(d.bursts[1].wait.unwrap().quiet, 5);
    c.min_duration = None;
    c.min_size = Some(2.5);
    let d = detect_series(&c, &x).unwrap();
    assert_eq!(windows(&d), vec![(1, 3)]);
}

#[test]
fn size_baselines_subtract_a_constant_or_the_threshold() {
    let x = [0.0, 3.0, 5.0, 0.0];
    let mut c = Config::new(r(1, 2), Activity::level(2.0));
    let s = |c: &Config| detect_series(c, &x).unwrap().bursts[0].size;
    assert!(close(s(&c), 4.0));
    c.baseline = Baseline::Constant(1.0);
    assert!(close(s(&c), 3.0));
    c.baseline = Baseline::Threshold;
    assert!(close(s(&c), 2.0));
}

#[test]
fn waiting_times_quiet_inter_onset_and_peak_to_peak() {
    let x = [0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 2.0, 5.0, 1.0, 0.0];
    let c = Config::new(r(1, 10), Activity::level(0.5));
    let d = detect_series(&c, &x).unwrap();
    let w = d.bursts[1].wait.unwrap();
    assert_eq!((w.quiet, w.inter_onset, w.peak_to_peak), (3, 5, 5));
    assert!(!w.censored);
    assert_eq!(d.inter_onset_times(), vec![0.5]);
    assert_eq!(d.peak_to_peak_times(), vec![0.5]);
    let b = &d.bursts[1];
    assert!(close(b.mean, 8.0 / 3.0) && close(b.peak, 5.0) && b.peak_time == 7);
    assert_eq!(d.segments[0].leading_quiet, Some(1));
    assert_eq!(d.segments[0].trailing_quiet, Some(1));
}

#[test]
fn profile_covers_the_window_with_bridged_samples() {
    let mut c = level_gap(r(1, 1), Rational::integer(2));
    c.keep_profile = true;
    let d = detect_series(&c, &[0.0, 1.0, 0.2, 2.0, 0.0, 0.0, 0.0, 3.0, 0.0]).unwrap();
    assert_eq!(d.bursts[0].profile.as_deref(), Some(&[1.0, 0.2, 2.0][..]));
    assert_eq!(d.bursts[1].profile.as_deref(), Some(&[3.0][..]));
}

// 6.8 Determinism

#[test]
fn same_input_gives_identical_output() {
    let x: Vec<f64> = (0..5000).map(|k| ((k * 7919) % 113) as f64).collect();
    let c = paper(r(1, 30));
    assert_eq!(
        detect_series(&c, &x).unwrap(),
        detect_series(&c, &x).unwrap()
    );
}

#[test]
fn infinite_samples_are_missing_values_too() {
    for v in [f64::NEG_INFINITY, f64::INFINITY] {
        let mut x = vec![0.0; 100];
        x[70] = v;
        let c = Config::new(r(1, 1), Activity::level(0.5));
        assert!(matches!(
            detect_series(&c, &x),
            Err(BurstError::MissingValue { index: 70, .. })
        ));
    }
}

#[test]
fn mean_crossing_rule_keeps_samples_at_the_mean_inactive_and_flickers_on_white_noise() {
    let x = [1.0, 3.0, 2.0, 2.0, 3.0, 1.0, 2.0];
    let a = Activity::level_at_mean(&x).unwrap();
    assert_eq!(a, Activity::level(2.0));
    let d = detect_series(&Config::new(r(1, 1), a), &x).unwrap();
    assert_eq!(windows(&d), vec![(1, 1), (4, 4)]);
    // White noise: about a quarter of the samples start a one-sample event.
    let mut s = 1u64;
    let noise: Vec<f64> = (0..10_000)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect();
    let d = detect_series(
        &Config::new(r(1, 1), Activity::level_at_mean(&noise).unwrap()),
        &noise,
    )
    .unwrap();
    let singles = d.bursts.iter().filter(|b| b.n_samples == 1).count();
    assert!(
        d.bursts.len() > 2000 && singles > 1000,
        "{} {singles}",
        d.bursts.len()
    );
    assert_eq!(
        Activity::level_at_mean(&[f64::NAN]),
        Err(BurstError::EmptySeries)
    );
}

#[test]
fn lockout_ignores_and_counts_crossings_shortly_after_a_burst_end() {
    // Burst 1..=2, closes after 1 quiet sample (gap 0); crossings at 5 and
    // 7 fall within a lockout of 6 s after its end (3): ignored; 9 is not.
    let x = [0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0];
    let mut c = Config::new(r(1, 1), Activity::level(0.5));
    c.lockout = Some(Rational::integer(6));
    let d = detect_series(&c, &x).unwrap();
    assert_eq!(windows(&d), vec![(1, 2), (9, 9)]);
    assert_eq!(d.segments[0].n_locked_out, 2);
    assert_eq!(d.segments[0].n_active, 3);
    // A lockout no longer than the merge gap changes nothing.
    c.merge = Merge::quiet_longer_than(Rational::integer(6));
    let d = detect_series(&c, &x).unwrap();
    assert_eq!(windows(&d), vec![(1, 9)]);
    assert_eq!(d.segments[0].n_locked_out, 0);
}

#[test]
fn inter_onset_convention_with_zero_gap_makes_every_active_sample_a_burst() {
    let mut c = Config::new(r(1, 1), Activity::level(0.5));
    c.merge.convention = GapConvention::OnsetDifference;
    let d = detect_series(&c, &[0.0, 1.0, 1.0, 1.0, 0.0]).unwrap();
    assert_eq!(windows(&d), vec![(1, 1), (2, 2), (3, 3)]);
    // A gap of one period merges consecutive samples again.
    c.merge.gap = Rational::integer(1);
    let d = detect_series(&c, &[0.0, 1.0, 1.0, 1.0, 0.0]).unwrap();
    assert_eq!(windows(&d), vec![(1, 3)]);
}
