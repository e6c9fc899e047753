//! The censored bootstrap's p-values under its null: a power law censored
//! independently of the values. Slow (60 data sets × 100 replicates, with
//! and without the xmin scan): `#[ignore]`d, run by `.ci/run`.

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
