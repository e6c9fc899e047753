//! Streaming = batch on random series with random chunkings, and batch =
//! an independent naive reference on uniform series.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_bursts::{
    Activity, Attribution, Burst, Clock, Comparison, Config, Detection, Detector, GapConvention,
    Merge, MissingPolicy, Rational, Segment, detect,
};

fn random_series(rng: &mut Pcg64, n: usize, nan: bool) -> Vec<f64> {
    let mut x = Vec::with_capacity(n);
    let mut level = 0.0;
    for _ in 0..n {
        if rng.random_bool(0.05) {
            level = if level > 0.0 {
                0.0
            } else {
                rng.random_range(1.0..100.0)
            };
        }
        let v = if nan && rng.random_bool(0.02) {
            f64::NAN
        } else {
            (level + rng.random_range(-3.0..3.0_f64)).round()
        };
        x.push(v);
    }
    x
}

fn random_config(rng: &mut Pcg64, timestamps: bool) -> Config {
    let cmp = |rng: &mut Pcg64| {
        if rng.random_bool(0.5) {
            Comparison::Greater
        } else {
            Comparison::GreaterOrEqual
        }
    };
    let activity = match rng.random_range(0..3) {
        0 => Activity::Level {
            threshold: rng.random_range(0..20) as f64,
            comparison: cmp(rng),
        },
        1 => {
            let low = rng.random_range(0..10) as f64;
            Activity::Hysteresis {
                high: low + rng.random_range(0..30) as f64,
                low,
                enter: cmp(rng),
                stay: cmp(rng),
            }
        }
        _ => Activity::Increment {
            threshold: rng.random_range(0..30) as f64,
            comparison: cmp(rng),
            attribution: [
                Attribution::HighSide,
                Attribution::Later,
                Attribution::Earlier,
                Attribution::Both,
            ][rng.random_range(0..4)],
        },
    };
    let mut c = Config::new(Rational::new(1, 30).unwrap(), activity);
    if timestamps {
        c.time_base = Rational::new(1, 1000).unwrap();
        c.clock = Clock::Timestamps {
            nominal_period: 33,
            max_interval: if rng.random_bool(0.5) { Some(80) } else { None },
        };
    } else if rng.random_bool(0.3) {
        c.clock = Clock::Uniform {
            step: rng.random_range(1..5),
        };
    }
    c.merge = Merge {
        gap: Rational::new(rng.random_range(0..20), 10).unwrap(),
        convention: if rng.random_bool(0.5) {
            GapConvention::QuietDuration
        } else {
            GapConvention::OnsetDifference
        },
        comparison: cmp(rng),
    };
    c.missing = if rng.random_bool(0.5) {
        MissingPolicy::SplitSegment
    } else {
        MissingPolicy::TreatAsInactive
    };
    if rng.random_bool(0.3) {
        c.min_duration = Some(Rational::new(rng.random_range(0..5), 30).unwrap());
    }
    if rng.random_bool(0.3) {
        c.lockout = Some(Rational::new(rng.random_range(0..60), 30).unwrap());
    }
    c.keep_profile = rng.random_bool(0.5);
    c
}

fn random_times(rng: &mut Pcg64, n: usize) -> Vec<i64> {
    let mut t = Vec::with_capacity(n);
    let mut now = rng.random_range(-1000..1000);
    for _ in 0..n {
        t.push(now);
        now += if rng.random_bool(0.03) {
            rng.random_range(34..200)
        } else {
            rng.random_range(30..36)
        };
    }
    t
}

#[test]
fn streaming_with_random_chunks_equals_batch_on_random_series() {
    let mut rng = Pcg64::seed_from_u64(0x5a17);
    for case in 0..1000 {
        let timestamps = case % 3 == 2;
        let cfg = random_config(&mut rng, timestamps);
        let n_seg = rng.random_range(1..4);
        let xs: Vec<Vec<f64>> = (0..n_seg)
            .map(|_| {
                let n = rng.random_range(1..600);
                random_series(&mut rng, n, true)
            })
            .collect();
        let ts: Vec<Vec<i64>> = xs.iter().map(|x| random_times(&mut rng, x.len())).collect();
        let segs: Vec<Segment> = xs
            .iter()
            .zip(&ts)
            .enumerate()
            .map(|(i, (x, t))| {
                if timestamps {
                    Segment::timestamps(t, x)
                } else {
                    Segment::uniform(10_000 * i as i64, x)
                }
            })
            .collect();
        let batch = detect(&cfg, &segs).unwrap();

        let mut det = Detector::new(cfg.clone()).unwrap();
        let mut out = Detection::default();
        for (i, x) in xs.iter().enumerate() {
            if !timestamps {
                det.set_time(10_000 * i as i64).unwrap();
            }
            let mut k = 0;
            while k < x.len() {
                let len = match rng.random_range(0..4) {
                    0 => 1,
                    1 => rng.random_range(1..5),
                    _ => rng.random_range(1..200),
                }
                .min(x.len() - k);
                if timestamps {
                    det.push_slice_at(&ts[i][k..k + len], &x[k..k + len], &mut out)
                        .unwrap();
                } else if len == 1 {
                    det.push(x[k], &mut out).unwrap();
                } else {
                    det.push_slice(&x[k..k + len], &mut out).unwrap();
                }
                k += len;
            }
            det.end_segment(&mut out);
        }
        assert_eq!(out, batch, "case {case}: {cfg:?}");
    }
}

/// Naive reference for a uniform grid (step 1, t0 = 0), missing values
/// treated as inactive, no filters: mark samples, group by gap, censor by the documented rule.
fn reference(cfg: &Config, x: &[f64]) -> Vec<(u64, u64, bool, bool, f64)> {
    let n = x.len();
    let mut active = vec![false; n];
    match cfg.activity {
        Activity::Level {
            threshold,
            comparison,
        } => {
            for k in 0..n {
                active[k] = comparison.holds(x[k], threshold);
            }
        }
        Activity::Hysteresis {
            high,
            low,
            enter,
            stay,
        } => {
            let mut on = false;
            for k in 0..n {
                on = x[k].is_finite()
                    && if on {
                        stay.holds(x[k], low)
                    } else {
                        enter.holds(x[k], high)
                    };
                active[k] = on;
            }
        }
        Activity::Increment {
            threshold,
            comparison,
            attribution,
        } => {
            for k in 1..n {
                if !(x[k].is_finite() && x[k - 1].is_finite()) {
                    continue;
                }
                let d = x[k] - x[k - 1];
                if comparison.holds(d.abs(), threshold) {
                    let (later, earlier) = match attribution {
                        Attribution::HighSide => (d >= 0.0, d < 0.0),
                        Attribution::Later => (true, false),
                        Attribution::Earlier => (false, true),
                        Attribution::Both => (true, true),
                    };
                    active[k] |= later;
                    active[k - 1] |= earlier;
                }
            }
        }
    }
    // Separation in samples (tick = dt = 1/30 s): quiet q samples, or onset
    // difference q + 1, compared exactly as a rational against the gap.
    let gap = cfg.merge.gap;
    let separates = |ticks: i64| {
        // ticks/30 s versus gap = num/den s  ⇔  ticks·den versus 30·num
        let l = ticks as i128 * gap.den() as i128;
        let r = 30 * gap.num() as i128;
        match cfg.merge.comparison {
            Comparison::Greater => l > r,
            Comparison::GreaterOrEqual => l >= r,
        }
    };
    let onset = cfg.merge.convention == GapConvention::OnsetDifference;
    let mut groups: Vec<(usize, usize)> = Vec::new();
    for k in (0..n).filter(|&k| active[k]) {
        match groups.last_mut() {
            Some((_, last)) if !separates((k - *last - 1 + onset as usize) as i64) => *last = k,
            _ => groups.push((k, k)),
        }
    }
    groups
        .into_iter()
        .map(|(a, b)| {
            let left = a == 0 || !separates((a + onset as usize) as i64);
            let right = b == n - 1 || !separates((n - 1 - b + onset as usize) as i64);
            let size: f64 = x[a..=b].iter().filter(|v| v.is_finite()).sum::<f64>() / 30.0;
            (a as u64, b as u64, left, right, size)
        })
        .collect()
}

#[test]
fn batch_equals_a_naive_reference_on_random_uniform_series() {
    let mut rng = Pcg64::seed_from_u64(7);
    for case in 0..3000 {
        let mut cfg = random_config(&mut rng, false);
        cfg.clock = Clock::Uniform { step: 1 };
        cfg.min_duration = None;
        cfg.lockout = None;
        cfg.missing = MissingPolicy::TreatAsInactive;
        let n = rng.random_range(1..500);
        let x = random_series(&mut rng, n, case % 2 == 1);
        let got: Vec<_> = detect(&cfg, &[Segment::uniform(0, &x)])
            .unwrap()
            .bursts
            .iter()
            .map(|b: &Burst| {
                (
                    b.first_sample,
                    b.last_sample,
                    b.left_censored,
                    b.right_censored,
                    b.size,
                )
            })
            .collect();
        let want = reference(&cfg, &x);
        assert_eq!(got.len(), want.len(), "case {case}: {cfg:?}");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(
                (g.0, g.1, g.2, g.3),
                (w.0, w.1, w.2, w.3),
                "case {case}: {cfg:?}"
            );
            assert!(
                (g.4 - w.4).abs() <= 1e-9 * w.4.abs().max(1.0),
                "case {case}"
            );
        }
    }
}

/// Feeds `x` in chunks cut at `cuts` (sorted sample indices).
fn chunked(cfg: &Config, x: &[f64], cuts: &[usize]) -> Detection {
    let mut det = Detector::new(cfg.clone()).unwrap();
    let mut out = Detection::default();
    let mut from = 0;
    for &c in cuts.iter().chain(std::iter::once(&x.len())) {
        det.push_slice(&x[from..c], &mut out).unwrap();
        from = c;
    }
    det.finish(&mut out);
    out
}

#[test]
fn million_sample_series_gives_identical_bursts_whatever_the_chunk_boundaries() {
    // 2·10⁶ samples, bursts of 5 samples every ~40 with quiet gaps of 3..=8
    // samples around a merge gap of 5 samples (QuietDuration, strict).
    let mut rng = Pcg64::seed_from_u64(39);
    let mut x = Vec::with_capacity(2_000_000);
    let mut starts = Vec::new();
    let mut gap_edges = Vec::new();
    while x.len() < 2_000_000 - 100 {
        x.extend((0..rng.random_range(20..40)).map(|_| rng.random_range(0.0..1.0)));
        starts.push(x.len());
        x.extend([10.0; 5]);
        let q = rng.random_range(3..=8);
        x.extend(std::iter::repeat_n(0.0, q));
        gap_edges.push(x.len()); // first sample after the bridged/closing gap
        x.extend([10.0; 5]);
    }
    let mut cfg = Config::new(Rational::new(1, 1000).unwrap(), Activity::level(5.0));
    cfg.merge = Merge::quiet_longer_than(Rational::new(5, 1000).unwrap());
    let whole = chunked(&cfg, &x, &[]);
    assert!(whole.bursts.len() > 50_000, "{}", whole.bursts.len());
    // Cuts inside bursts, inside bridged gaps, and exactly where the quiet
    // run reaches the merge gap.
    let inside: Vec<usize> = starts.iter().step_by(7).map(|s| s + 2).collect();
    let in_gap: Vec<usize> = starts.iter().step_by(5).map(|s| s + 6).collect();
    let at_gap: Vec<usize> = starts.iter().step_by(3).map(|s| s + 5 + 5).collect();
    for cuts in [inside, in_gap, at_gap, gap_edges] {
        assert_eq!(chunked(&cfg, &x, &cuts), whole);
    }
}
