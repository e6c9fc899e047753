//! The censored bootstrap's p-values, and the censored nested test's, under
//! their null: a power law censored independently of the values. Slow (60
//! data sets × 100 replicates, with and without the xmin scan; 100 fits of
//! the power law with cutoff with censored values, ≈ 20 s): `#[ignore]`d,
//! run by `.ci/run`. And the level and power of Vuong's test against the
//! exponential on records of onsets censored at their ends, the case of
//! docs/validation.md's four records, and its level against the lognormal
//! and the stretched exponential on censored power laws (fast).

use rand::{RngExt, SeedableRng};
use saltation_powerlaw::BootstrapOptions;
use saltation_powerlaw::censored::{bootstrap_censored_p, fit_censored, fit_censored_scan};
use saltation_powerlaw::memoryless::record_waits;

/// 300 values: 30 % uniform on (0, 1), the rest a power law of α = 1.8
/// above 1; half of them watched for a span uniform in (1, 101), censored
/// there if longer.
fn null_data(seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1000 + seed);
    let (mut seen, mut cut) = (Vec::new(), Vec::new());
    for _ in 0..300 {
        let x = if rng.random::<f64>() < 0.3 {
            rng.random::<f64>()
        } else {
            (1.0 - rng.random::<f64>()).powf(-1.0 / 0.8)
        };
        let c = if rng.random::<f64>() < 0.5 {
            1.0 + 100.0 * rng.random::<f64>()
        } else {
            f64::INFINITY
        };
        if x > c {
            cut.push(c);
        } else {
            seen.push(x);
        }
    }
    (seen, cut)
}

#[test]
#[ignore = "slow: 12 000 refits with the xmin scan"]
fn censored_bootstrap_p_values_are_close_to_uniform_under_the_null() {
    // Measured (this seed set): fixed xmin P(p < 0.1) = 0.017, P(p < 0.5)
    // = 0.50; with the scan 0.05 and 0.43. With 60 data sets a fraction
    // has a standard error of ≈ 0.04 at 0.1 and 0.065 at 0.5.
    for scan in [false, true] {
        let p: Vec<f64> = (0..60)
            .map(|seed| {
                let (seen, cut) = null_data(seed);
                let f = if scan {
                    fit_censored_scan(&seen, &cut, 20).unwrap()
                } else {
                    fit_censored(&seen, &cut, 1.0).unwrap()
                };
                let boot = BootstrapOptions { reps: 100, seed };
                bootstrap_censored_p(&seen, &cut, &f, scan.then_some(20), &boot)
                    .unwrap()
                    .p
            })
            .collect();
        let below = |t: f64| p.iter().filter(|&&x| x < t).count() as f64 / p.len() as f64;
        assert!(below(0.1) < 0.2, "scan {scan}: P(p < 0.1) = {}", below(0.1));
        assert!(
            (below(0.5) - 0.5).abs() < 0.2,
            "scan {scan}: P(p < 0.5) = {}",
            below(0.5)
        );
    }
}

#[test]
#[ignore = "slow: 200 fits of the power law with cutoff, half of them censored"]
fn the_censored_nested_test_keeps_its_level_and_dropping_the_censored_values_fakes_a_cutoff() {
    // The power law with cutoff nests the power law at λ = 0, on the
    // boundary: 2 LR is a 50:50 mixture of 0 and χ²(1) under the null, so
    // the χ²(1) p-value is conservative, P(p < 0.1) ≈ 0.05. The null data's
    // tails above xmin = 1 with their censored values keep that level.
    // Their values seen whole alone are no power law: the long values are
    // the ones cut, and the test finds the cutoff that this makes.
    // Measured (these 100 seeds): P(p < 0.1) = 0.06 and P(p < 0.05) =
    // 0.01 with the censored values; 0.20 and 0.10 without them (standard
    // errors ≈ 0.02–0.04).
    use saltation_powerlaw::censored::compare_censored;
    use saltation_powerlaw::{Alternative, CompareOptions};
    let opts = CompareOptions::default();
    let mut p = [Vec::new(), Vec::new()];
    for seed in 0..100 {
        let (seen, cut) = null_data(seed);
        for (k, cut) in [&cut[..], &[]].into_iter().enumerate() {
            let f = fit_censored(&seen, cut, 1.0).unwrap();
            let c =
                compare_censored(&seen, cut, &f, Alternative::TruncatedPowerLaw, &opts).unwrap();
            p[k].push(c.p);
        }
    }
    let below = |k: usize, t: f64| p[k].iter().filter(|&&x| x < t).count() as f64 / 100.0;
    assert!(
        below(0, 0.1) <= 0.1,
        "with censoring: P(p < 0.1) = {}",
        below(0, 0.1)
    );
    assert!(
        below(1, 0.1) >= 0.12 && below(1, 0.1) > below(0, 0.1),
        "dropped censored values: P(p < 0.1) = {} (with them {})",
        below(1, 0.1),
        below(0, 0.1)
    );
}

/// The quiet time (s) of each of the four μr-0.5 records of
/// docs/validation.md (seeds 7 and 8 for 30 min, 9 and 10 for 3 113 and
/// 3 512 s), their length less their bursts.
const RECORD_LENGTHS: [f64; 4] = [1777.1, 1770.9, 3061.7, 3485.3];

/// Onsets in records of [`RECORD_LENGTHS`] of quiet time, the intervals
/// between them drawn by `draw`, counted as `saltation bursts --from-rest`
/// counts them ([`record_waits`]: the waits between onsets, the silence after
/// each record's last onset censored).
fn records(seed: u64, mut draw: impl FnMut(&mut rand_pcg::Pcg64) -> f64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5000 + seed);
    let (mut seen, mut cut) = (Vec::new(), Vec::new());
    for length in RECORD_LENGTHS {
        record_waits(length, &mut rng, &mut draw, &mut seen, &mut cut).unwrap();
    }
    (seen, cut)
}

#[test]
fn vuong_against_the_exponential_keeps_its_level_on_censored_poisson_records() {
    // The question docs/validation.md asks of the four records: their
    // censored waits favour a power law over the exponential at p = 0.050
    // (R = 1.96, xmin chosen by the censored scan). Is that what memoryless
    // onsets give by chance, the scan picking the most power-law-like tail?
    // Poisson onsets in records of the same quiet times, of mean wait 276 s
    // (the records' 37 onsets in 10 095 s of quiet) and half and twice
    // that, fitted and compared as the CLI does (`saltation fit --censored
    // --compare`). Measured (2 000 data sets each, these seeds; 69, 32.5
    // and 14.4 completed waits on average, the records had 33; 249 of the
    // last had fewer than 10 and no fit): the power law favoured at
    // p < 0.05 in 0, 0.0010 and 0.0017 of them, R ≥ 1.96 in the same ones;
    // the exponential favoured at p < 0.05 in only 0.054, 0.041 and 0.035
    // (the scan keeps the ≥ 10 longest waits that look most like a power
    // law, where the two laws are hard to tell apart).
    use saltation_powerlaw::censored::compare_censored;
    use saltation_powerlaw::{Alternative, CompareOptions};
    let opts = CompareOptions::default();
    let trials = 2000;
    for mean in [138.0, 276.0, 552.0] {
        let (mut favour_pl, mut beyond, mut favour_exp, mut n_seen) = (0, 0, 0, 0);
        // Data sets with fewer than 10 completed waits have no tail to fit.
        let mut fitted = 0;
        for seed in 0..trials {
            let (seen, cut) = records(seed, |rng| -mean * (1.0 - rng.random::<f64>()).ln());
            n_seen += seen.len();
            let Ok(f) = fit_censored_scan(&seen, &cut, 10) else {
                continue;
            };
            fitted += 1;
            let c = compare_censored(&seen, &cut, &f, Alternative::Exponential, &opts).unwrap();
            beyond += usize::from(c.r >= 1.96);
            if c.p < 0.05 {
                if c.r > 0.0 {
                    favour_pl += 1;
                } else {
                    favour_exp += 1;
                }
            }
        }
        let rate = |k: usize| k as f64 / fitted as f64;
        eprintln!(
            "Poisson records, mean wait {mean} s: {:.1} completed waits each, {fitted} fitted; \
             p < 0.05 for the power law {}, R >= 1.96 {}, p < 0.05 for the exponential {}",
            n_seen as f64 / trials as f64,
            rate(favour_pl),
            rate(beyond),
            rate(favour_exp)
        );
        // Two-sided at 5 %: at most 2.5 % in one direction when calibrated.
        assert!(
            rate(favour_pl) <= 0.025 && rate(beyond) <= 0.025,
            "mean {mean} s: memoryless onsets favour a power law at p < 0.05 in {}",
            rate(favour_pl)
        );
    }
}

#[test]
fn vuong_tells_censored_power_law_records_from_exponential_ones() {
    // The power of the same test: waits from a power law of α = 1.65 above
    // 51 s (the records' censored fit) with 30 % of them shorter (uniform
    // below 51 s), in records of the same quiet times. Measured (2 000 data
    // sets, 29.5 completed and 3.8 censored waits on average; 67 with fewer
    // than 10 completed and no fit): the power law favoured at p < 0.05 in
    // 0.48 of them.
    use saltation_powerlaw::censored::compare_censored;
    use saltation_powerlaw::{Alternative, CompareOptions};
    let opts = CompareOptions::default();
    let trials = 2000;
    let (mut favour_pl, mut n_seen, mut n_cut, mut fitted) = (0, 0, 0, 0);
    for seed in 0..trials {
        let (seen, cut) = records(seed, |rng| {
            if rng.random::<f64>() < 0.3 {
                51.0 * rng.random::<f64>()
            } else {
                51.0 * (1.0 - rng.random::<f64>()).powf(-1.0 / 0.65)
            }
        });
        n_seen += seen.len();
        n_cut += cut.len();
        let Ok(f) = fit_censored_scan(&seen, &cut, 10) else {
            continue;
        };
        fitted += 1;
        let c = compare_censored(&seen, &cut, &f, Alternative::Exponential, &opts).unwrap();
        if c.p < 0.05 && c.r > 0.0 {
            favour_pl += 1;
        }
    }
    let power = favour_pl as f64 / fitted as f64;
    eprintln!(
        "power-law records: {:.1} completed waits, {:.1} censored each; {fitted} fitted; the power law favoured at p < 0.05 in {power}",
        n_seen as f64 / trials as f64,
        n_cut as f64 / trials as f64
    );
    assert!(power > 0.4, "power {power}");
}

#[test]
fn vuong_against_heavy_tailed_alternatives_keeps_its_level_on_censored_power_laws() {
    // Under the null (a power law censored independently of the values,
    // [`null_data`], xmin = 1), how often does Vuong's test favour a
    // lognormal or a stretched exponential at p < 0.1? Calibrated it would
    // be at most 0.05 (two-sided 0.1, one direction). Measured (these 200
    // seeds, ≈ 2 s): neither alternative favoured once; the power law
    // favoured over the lognormal in 0.015 and over the stretched
    // exponential in 0.13 (both can imitate a power law, so the test is
    // conservative: "indistinguishable" is its usual answer on a power law).
    use saltation_powerlaw::censored::compare_censored;
    use saltation_powerlaw::{Alternative, CompareOptions};
    let opts = CompareOptions::default();
    for alt in [Alternative::Lognormal, Alternative::StretchedExponential] {
        let (mut favour_alt, mut favour_pl) = (0, 0);
        let trials = 200;
        for seed in 0..trials {
            let (seen, cut) = null_data(seed);
            let f = fit_censored(&seen, &cut, 1.0).unwrap();
            let c = compare_censored(&seen, &cut, &f, alt, &opts).unwrap();
            if c.p < 0.1 {
                if c.r < 0.0 {
                    favour_alt += 1;
                } else {
                    favour_pl += 1;
                }
            }
        }
        let rate = |k: usize| k as f64 / trials as f64;
        eprintln!(
            "{alt:?}: favoured at p < 0.1 in {}, the power law in {}",
            rate(favour_alt),
            rate(favour_pl)
        );
        assert!(rate(favour_alt) <= 0.05, "{alt:?}: {}", rate(favour_alt));
    }
}
