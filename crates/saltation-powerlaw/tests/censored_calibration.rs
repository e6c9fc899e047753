//! The censored bootstrap's p-values, and the censored nested test's, under
//! their null: a power law censored independently of the values. Slow (60
//! data sets × 100 replicates, with and without the xmin scan; 100 fits of
//! the power law with cutoff with censored values, ≈ 20 s): `#[ignore]`d,
//! run by `.ci/run`.

use rand::{RngExt, SeedableRng};
use saltation_powerlaw::BootstrapOptions;
use saltation_powerlaw::censored::{bootstrap_censored_p, fit_censored, fit_censored_scan};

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
