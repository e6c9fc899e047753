//! Analytic checks, synthetic samples and the hard cases of the fitter.

use rand::RngExt;
use saltation_powerlaw::{
    Alternative, BootstrapOptions, Bounds, CompareOptions, FitError, FitOptions, KsConvention, Law,
    PowerLaw, bootstrap_p, compare, compare_with, fit, plot, stream,
};

fn draw(law: &PowerLaw, n: usize, seed: u64) -> Vec<f64> {
    let mut rng = stream(seed, 0);
    (0..n).map(|_| law.sample(&mut rng)).collect()
}

fn loglik(law: &PowerLaw, xs: &[f64]) -> f64 {
    xs.iter()
        .filter(|&&x| x >= law.xmin)
        .map(|&x| law.ln_pdf(x))
        .sum()
}

#[test]
fn continuous_alpha_is_the_closed_form_hill_estimator() {
    let xs = [1.0, 1.3, 2.0, 2.2, 3.5, 5.0, 8.0, 13.0, 40.0, 100.0, 0.5];
    let f = fit(&xs, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    let tail: Vec<f64> = xs.iter().copied().filter(|&x| x >= 1.0).collect();
    let want = 1.0 + tail.len() as f64 / tail.iter().map(|x| x.ln()).sum::<f64>();
    assert!((f.dist.alpha - want).abs() < 1e-14);
    assert_eq!(f.ntail, 10);
    assert_eq!(f.n, 11);
    assert!((f.sigma - (want - 1.0) / 10f64.sqrt()).abs() < 1e-14);
    assert!((f.loglik - loglik(&f.dist, &xs)).abs() < 1e-10);
}

#[test]
fn continuous_ks_distance_matches_hand_computation_for_both_conventions() {
    let xs = [1.0, 2.0, 4.0, 8.0];
    let opts = FitOptions::continuous().with_xmin(1.0).with_min_tail(2);
    let two = fit(&xs, &opts).unwrap();
    let cla = fit(&xs, &opts.clone().with_ks(KsConvention::Clauset)).unwrap();
    let a = two.dist.alpha;
    let cdf = |x: f64| 1.0 - x.powf(1.0 - a);
    let (mut d2, mut dc) = (0.0_f64, 0.0_f64);
    for (j, &x) in xs.iter().enumerate() {
        let f = cdf(x);
        d2 = d2
            .max((f - j as f64 / 4.0).abs())
            .max(((j + 1) as f64 / 4.0 - f).abs());
        dc = dc.max((f - j as f64 / 4.0).abs());
    }
    assert!((two.ks - d2).abs() < 1e-15);
    assert!((cla.ks - dc).abs() < 1e-15);
    assert!(two.ks >= cla.ks);
}

#[test]
fn discrete_alpha_maximises_the_exact_likelihood() {
    let xs = [
        1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 3.0, 1.0, 5.0, 1.0, 2.0, 12.0, 1.0, 4.0, 1.0,
    ];
    let f = fit(&xs, &FitOptions::discrete().with_xmin(1.0)).unwrap();
    let at = |a: f64| loglik(&PowerLaw { alpha: a, ..f.dist }, &xs);
    let l0 = at(f.dist.alpha);
    assert!((l0 - f.loglik).abs() < 1e-9);
    for d in [1e-4, -1e-4, 1e-2, -1e-2] {
        assert!(at(f.dist.alpha + d) < l0, "not a maximum at {d}");
    }
    // P(X = 1) = 1 / ζ(α); at α = 2 that is 6/π².
    let law = PowerLaw::new(Law::Discrete, 2.0, 1.0, None).unwrap();
    let want = (6.0 / std::f64::consts::PI.powi(2)).ln();
    assert!((law.ln_pdf(1.0) - want).abs() < 1e-14);
}

#[test]
fn continuous_fit_recovers_alpha_and_xmin_of_a_synthetic_sample() {
    // Body: uniform on [0.1, 5); tail: power law alpha = 2.5 from xmin = 5.
    let law = PowerLaw::new(Law::Continuous, 2.5, 5.0, None).unwrap();
    let mut xs = draw(&law, 3000, 1);
    let mut rng = stream(1, 99);
    xs.extend((0..1000).map(|_| 0.1 + 4.9 * rng.random::<f64>()));
    let f = fit(&xs, &FitOptions::continuous()).unwrap();
    assert!(
        (f.dist.alpha - 2.5).abs() < 3.0 * f.sigma + 0.02,
        "alpha {}",
        f.dist.alpha
    );
    assert!(
        (f.dist.xmin / 5.0 - 1.0).abs() < 0.1,
        "xmin {}",
        f.dist.xmin
    );
}

#[test]
fn discrete_fit_recovers_alpha_from_exact_discrete_draws() {
    let law = PowerLaw::new(Law::Discrete, 2.3, 1.0, None).unwrap();
    let xs = draw(&law, 5000, 2);
    assert!(xs.iter().all(|x| x.fract() == 0.0 && *x >= 1.0));
    // Exact generator: the share of ones is 1/ζ(2.3) ≈ 0.7254.
    let ones = xs.iter().filter(|&&x| x < 1.5).count() as f64 / 5000.0;
    assert!(
        (ones - law.ln_pdf(1.0).exp()).abs() < 0.02,
        "share of ones {ones}"
    );
    let f = fit(&xs, &FitOptions::discrete().with_xmin(1.0)).unwrap();
    assert!(
        (f.dist.alpha - 2.3).abs() < 3.0 * f.sigma,
        "alpha {} sigma {}",
        f.dist.alpha,
        f.sigma
    );
}

#[test]
fn truncated_fits_recover_an_exponent_below_one() {
    for (law, seed) in [(Law::Continuous, 3), (Law::Discrete, 4)] {
        let truth = PowerLaw::new(law, 0.7, 1.0, Some(1000.0)).unwrap();
        let xs = draw(&truth, 4000, seed);
        assert!(xs.iter().all(|&x| (1.0..=1000.0).contains(&x)));
        let f = fit(
            &xs,
            &FitOptions {
                law,
                ..FitOptions::continuous()
            }
            .with_xmin(1.0)
            .with_xmax(1000.0),
        )
        .unwrap();
        assert!(
            (f.dist.alpha - 0.7).abs() < 4.0 * f.sigma,
            "{law:?}: alpha {} sigma {}",
            f.dist.alpha,
            f.sigma
        );
        assert!(f.sigma.is_finite() && f.sigma > 0.0);
        assert!((f.loglik - loglik(&f.dist, &xs)).abs() < 1e-6 * f.loglik.abs());
    }
}

#[test]
fn bad_input_gives_typed_errors() {
    let c = FitOptions::continuous();
    let d = FitOptions::discrete();
    assert_eq!(fit(&[], &c), Err(FitError::EmptySample));
    assert!(matches!(
        fit(&[1.0, f64::NAN], &c),
        Err(FitError::NonFinite { index: 1, .. })
    ));
    assert!(matches!(
        fit(&[1.0, f64::INFINITY], &c),
        Err(FitError::NonFinite { .. })
    ));
    assert!(matches!(
        fit(&[1.0, 0.0], &c),
        Err(FitError::NonPositive { index: 1, .. })
    ));
    assert!(matches!(
        fit(&[1.0, -3.0], &c),
        Err(FitError::NonPositive { .. })
    ));
    assert!(matches!(
        fit(&[1.0, 2.5], &d),
        Err(FitError::NotInteger { index: 1, .. })
    ));
    assert!(matches!(
        fit(&[1.0, 0.0], &d),
        Err(FitError::NonPositive { .. })
    ));
    assert!(matches!(
        fit(&[3.0; 50], &c),
        Err(FitError::AllEqual { n: 50, .. })
    ));
    assert!(matches!(
        fit(&[3.0; 50], &d),
        Err(FitError::AllEqual { .. })
    ));
    assert!(matches!(
        fit(&[1.0, 2.0, 3.0], &c),
        Err(FitError::TailTooSmall {
            ntail: 3,
            min_tail: 10
        })
    ));
    assert!(matches!(
        fit(&[7.0], &c),
        Err(FitError::TailTooSmall { .. }) | Err(FitError::AllEqual { .. })
    ));
    assert!(matches!(
        fit(&[1.0, 2.0], &c.clone().with_xmin(5.0).with_xmax(2.0)),
        Err(FitError::XmaxNotAboveXmin { .. })
    ));
    assert!(matches!(
        fit(&[1.0, 2.0], &c.clone().with_xmin(2.0).with_xmax(2.0)),
        Err(FitError::XmaxNotAboveXmin { .. })
    ));
    assert!(matches!(
        fit(&[1.0, 2.0], &c.clone().with_min_tail(1)),
        Err(FitError::InvalidOption(_))
    ));
    assert!(matches!(
        fit(&[1.0, 2.0], &d.clone().with_xmin(1.5)),
        Err(FitError::InvalidOption(_))
    ));
    assert!(matches!(
        fit(&[1.0, 2.0], &c.clone().with_xmin(-1.0)),
        Err(FitError::InvalidOption(_))
    ));
    assert!(PowerLaw::new(Law::Continuous, 0.5, 1.0, None).is_err());
    assert!(PowerLaw::new(Law::Continuous, 0.5, 1.0, Some(10.0)).is_ok());
}

#[test]
fn degenerate_samples_give_errors_or_finite_results() {
    // n = 1, tiny tails, two distinct values: errors or finite numbers, never NaN.
    for xs in [vec![2.0], vec![1.0, 2.0], vec![1.0, 1.0, 1.0, 2.0]] {
        for opts in [
            FitOptions::continuous().with_min_tail(2),
            FitOptions::discrete().with_min_tail(2),
        ] {
            match fit(&xs, &opts) {
                Ok(f) => assert!(
                    f.dist.alpha.is_finite()
                        && f.ks.is_finite()
                        && f.loglik.is_finite()
                        && f.sigma.is_finite()
                ),
                Err(e) => assert!(!e.to_string().is_empty()),
            }
        }
    }
    // Huge and tiny magnitudes stay finite (everything is done in log space).
    let law = PowerLaw::new(Law::Continuous, 2.5, 1e300, None).unwrap();
    let xs: Vec<f64> = draw(&law, 500, 5)
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
    let f = fit(&xs, &FitOptions::continuous()).unwrap();
    assert!(f.dist.alpha.is_finite() && f.loglik.is_finite() && f.dist.xmin >= 1e300);
    let tiny: Vec<f64> = (1..=100)
        .map(|i| 1e-300 * (1.0 - i as f64 / 101.0).powf(-1.0 / 1.5))
        .collect();
    let f = fit(&tiny, &FitOptions::continuous()).unwrap();
    assert!(f.dist.alpha.is_finite() && f.loglik.is_finite());
    // Discrete values near 2^53 with a large xmin: the Hurwitz zeta in log space does not underflow.
    let law = PowerLaw::new(Law::Discrete, 2.5, 1e12, None).unwrap();
    let big = draw(&law, 200, 6);
    assert!(big.iter().all(|x| x.fract() == 0.0 && *x >= 1e12));
    let f = fit(&big, &FitOptions::discrete().with_xmin(1e12)).unwrap();
    assert!(
        (f.dist.alpha - 2.5).abs() < 4.0 * f.sigma,
        "alpha {}",
        f.dist.alpha
    );
    // Nearly equal huge integers: the exponent is genuinely enormous, a typed error.
    let close: Vec<f64> = (0..20).map(|i| 4e15 + (i * i) as f64).collect();
    assert!(matches!(
        fit(&close, &FitOptions::discrete().with_xmin(4e15)),
        Err(FitError::NoEstimate(_))
    ));
    assert!(f.dist.alpha.is_finite() && f.loglik.is_finite() && f.sigma.is_finite());
}

#[test]
fn bootstrap_is_bit_identical_for_any_thread_count() {
    let law = PowerLaw::new(Law::Continuous, 2.2, 1.0, None).unwrap();
    let xs = draw(&law, 300, 6);
    let opts = FitOptions::continuous();
    let f = fit(&xs, &opts).unwrap();
    let b = BootstrapOptions { reps: 40, seed: 11 };
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| bootstrap_p(&xs, &f, &opts, &b).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    assert_eq!(one.fitted + one.failed, 40);
    let other = bootstrap_p(&xs, &f, &opts, &BootstrapOptions { seed: 12, ..b }).unwrap();
    assert!(other.p >= 0.0 && other.p <= 1.0);
}

#[test]
fn bootstrap_rejects_an_exponential_sample_and_keeps_a_power_law() {
    let mut rng = stream(7, 0);
    let expo: Vec<f64> = (0..1000)
        .map(|_| 1.0 - (1.0 - rng.random::<f64>()).ln())
        .collect();
    let opts = FitOptions::continuous().with_xmin(1.0);
    let f = fit(&expo, &opts).unwrap();
    let b = bootstrap_p(&expo, &f, &opts, &BootstrapOptions { reps: 100, seed: 1 }).unwrap();
    assert!(b.p < 0.05, "p = {}", b.p);
    let law = PowerLaw::new(Law::Continuous, 2.5, 1.0, None).unwrap();
    let pl = draw(&law, 1000, 8);
    let f = fit(&pl, &opts).unwrap();
    let b = bootstrap_p(&pl, &f, &opts, &BootstrapOptions { reps: 100, seed: 1 }).unwrap();
    assert!(b.p > 0.05, "p = {}", b.p);
}

#[test]
fn likelihood_ratios_favour_the_true_law() {
    let law = PowerLaw::new(Law::Continuous, 2.5, 1.0, None).unwrap();
    let pl = draw(&law, 2000, 9);
    let f = fit(&pl, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    let e = compare(&pl, &f, Alternative::Exponential).unwrap();
    assert!(e.r > 3.0 && e.p < 0.01, "exponential R {} p {}", e.r, e.p);
    let t = compare(&pl, &f, Alternative::TruncatedPowerLaw).unwrap();
    assert!(t.r <= 1e-9, "nested ratio must be <= 0: {}", t.r);
    assert!(t.p > 0.01);
    for alt in Alternative::ALL {
        let c = compare(&pl, &f, alt).unwrap();
        assert!(
            c.r.is_finite() && (0.0..=1.0).contains(&c.p) && c.loglik.is_finite(),
            "{alt:?}"
        );
    }
    // Exponential data: the exponential and the stretched exponential win.
    let mut rng = stream(10, 0);
    let ex: Vec<f64> = (0..2000)
        .map(|_| 1.0 - 0.5 * (1.0 - rng.random::<f64>()).ln())
        .collect();
    let f = fit(&ex, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    let e = compare(&ex, &f, Alternative::Exponential).unwrap();
    assert!(e.r < -3.0, "R {}", e.r);
    let lambda = e.params[0].1;
    assert!((lambda - 2.0).abs() < 0.2, "lambda {lambda}");
    let s = compare(&ex, &f, Alternative::StretchedExponential).unwrap();
    assert!(s.loglik >= e.loglik - 1e-6, "Weibull nests the exponential");
    // Lognormal data with a small sigma: the lognormal wins.
    let ln: Vec<f64> = (0..2000)
        .map(|_| {
            let (u, v): (f64, f64) = (rng.random(), rng.random());
            let z = (-2.0 * (1.0 - u).ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos();
            (1.0 + 0.3 * z).exp()
        })
        .filter(|&x| x >= 2.0)
        .collect();
    let f = fit(&ln, &FitOptions::continuous().with_xmin(2.0)).unwrap();
    let l = compare(&ln, &f, Alternative::Lognormal).unwrap();
    assert!(l.r < -3.0, "R {}", l.r);
    assert!(
        (l.params[0].1 - 1.0).abs() < 0.2 && (l.params[1].1 - 0.3).abs() < 0.1,
        "{:?}",
        l.params
    );
}

#[test]
fn plot_helpers_return_consistent_data() {
    let law = PowerLaw::new(Law::Continuous, 2.0, 1.0, None).unwrap();
    let xs = draw(&law, 5000, 12);
    let f = fit(&xs, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    let dens = plot::log_binned_density(&xs, 5).unwrap();
    // Density integrates to one.
    let mass: f64 = dens
        .iter()
        .map(|&(c, p)| {
            let w = c * (10f64.powf(0.1) - 10f64.powf(-0.1));
            p * w
        })
        .sum();
    assert!((mass - 1.0).abs() < 1e-9, "mass {mass}");
    // The first bins follow x^-2 within noise: slope of the first decade.
    let slope = (dens[5].1 / dens[0].1).ln() / (dens[5].0 / dens[0].0).ln();
    assert!((slope + 2.0).abs() < 0.2, "slope {slope}");
    let cc = plot::ccdf_points(&xs);
    assert!(
        (cc[0].1 - 1.0).abs() < 1e-15 && cc.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 > w[1].1)
    );
    let line = plot::fitted_ccdf_line(&f, 100.0, 10);
    assert_eq!(line.len(), 10);
    assert!(
        (line[0].1 - 1.0).abs() < 1e-15
            && (line[9].1 - 0.01f64.powf(f.dist.alpha - 1.0) * 1.0).abs() < 1e-3
    );
    let dl = plot::fitted_density_line(&f, 100.0, 10);
    assert!((dl[0].1 - (f.dist.alpha - 1.0)).abs() < 1e-12);
}

#[test]
fn parallel_xmin_scan_is_bit_identical_to_the_sequential_one() {
    // Large enough for the parallel candidate scan.
    let law = PowerLaw::new(Law::Continuous, 2.5, 1.0, None).unwrap();
    let xs = draw(&law, 6000, 13);
    for opts in [
        FitOptions::continuous(),
        FitOptions::continuous().with_ks(KsConvention::Clauset),
    ] {
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| fit(&xs, &opts).unwrap())
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(4));
    }
}

#[test]
fn bounded_ks_scan_equals_the_plain_distance() {
    // The block-bounded scan must return exactly the plain maximum: compare
    // with a direct computation at the chosen xmin.
    let law = PowerLaw::new(Law::Continuous, 2.1, 1.0, None).unwrap();
    let xs = draw(&law, 3000, 14);
    let f = fit(&xs, &FitOptions::continuous()).unwrap();
    let mut tail: Vec<f64> = xs.iter().copied().filter(|&x| x >= f.dist.xmin).collect();
    tail.sort_by(f64::total_cmp);
    let m = tail.len() as f64;
    let ln_xmin = f.dist.xmin.ln();
    let d = tail
        .iter()
        .enumerate()
        .map(|(j, &x)| {
            let c = 1.0 - (-(f.dist.alpha - 1.0) * (x.ln() - ln_xmin)).exp();
            (c - j as f64 / m).max((j as f64 + 1.0) / m - c)
        })
        .fold(0.0, f64::max);
    assert_eq!(d.to_bits(), f.ks.to_bits());
}

#[test]
fn draws_from_each_fitted_alternative_refit_to_its_parameters() {
    // Fit each alternative to a power-law sample, draw from the fit, refit
    // the alternative to the draws: the parameters come back.
    let law = PowerLaw::new(Law::Continuous, 2.5, 1.0, None).unwrap();
    let pl = draw(&law, 3000, 15);
    let f = fit(&pl, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    // Also a genuinely exponential and lognormal-like sample, so that no fit sits in a corner.
    let mut rng = stream(16, 0);
    let ex: Vec<f64> = (0..3000)
        .map(|_| 1.0 - 0.7 * (1.0 - rng.random::<f64>()).ln())
        .collect();
    let fe = fit(&ex, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    for (xs, fx, alt) in [
        (&ex, &fe, Alternative::Exponential),
        (&ex, &fe, Alternative::StretchedExponential),
        (&ex, &fe, Alternative::Lognormal),
        (&pl, &f, Alternative::TruncatedPowerLaw),
    ] {
        let c = compare(xs, fx, alt).unwrap();
        let mut r = stream(17, alt as u64);
        let synth: Vec<f64> = (0..20_000).map(|_| c.sample(&mut r)).collect();
        assert!(synth.iter().all(|&x| x >= 1.0 && x.is_finite()), "{alt:?}");
        let fs = fit(&synth, &FitOptions::continuous().with_xmin(1.0)).unwrap();
        let c2 = compare(&synth, &fs, alt).unwrap();
        for ((k, v1), (_, v2)) in c.params.iter().zip(&c2.params) {
            let tol = if *k == "lambda" && alt == Alternative::TruncatedPowerLaw {
                0.5
            } else {
                0.1
            };
            assert!(
                (v1 - v2).abs() <= tol * v1.abs().max(0.5),
                "{alt:?} {k}: {v1} vs {v2}"
            );
        }
    }
}

#[test]
fn discrete_alternatives_are_normalised_and_favour_the_true_law() {
    let law = PowerLaw::new(Law::Discrete, 2.3, 1.0, None).unwrap();
    let pl = draw(&law, 3000, 18);
    let f = fit(&pl, &FitOptions::discrete().with_xmin(1.0)).unwrap();
    let e = compare(&pl, &f, Alternative::Exponential).unwrap();
    assert!(e.r > 3.0, "R {}", e.r);
    let t = compare(&pl, &f, Alternative::TruncatedPowerLaw).unwrap();
    assert!(t.r <= 1e-9 && t.p > 0.01, "nested {} {}", t.r, t.p);
    for alt in Alternative::ALL {
        let c = compare(&pl, &f, alt).unwrap();
        assert!(c.r.is_finite() && c.loglik.is_finite(), "{alt:?}");
    }
    // Geometric data: the exponential (geometric) wins and recovers λ.
    let mut rng = stream(19, 0);
    let q: f64 = 0.6; // P(K = k) = (1 - q) q^(k-1)
    let geo: Vec<f64> = (0..3000)
        .map(|_| 1.0 + ((1.0 - rng.random::<f64>()).ln() / q.ln()).floor())
        .collect();
    let f = fit(&geo, &FitOptions::discrete().with_xmin(1.0)).unwrap();
    let e = compare(&geo, &f, Alternative::Exponential).unwrap();
    assert!(e.r < -3.0, "R {}", e.r);
    assert!(
        (e.params[0].1 - (-q.ln())).abs() < 0.05,
        "lambda {}",
        e.params[0].1
    );
    // Draws from the fitted geometric have its mean 1 / (1 - q).
    let mut r = stream(20, 0);
    let mean = (0..20_000).map(|_| e.sample(&mut r)).sum::<f64>() / 20_000.0;
    assert!((mean - 1.0 / (1.0 - q)).abs() < 0.05, "mean {mean}");
}

#[test]
fn power_law_samples_drive_weibull_and_lognormal_into_flagged_bounds() {
    // On a pure power law the free MLE of the lognormal and of the stretched
    // exponential runs into the corner that mimics a power law (mu -> -inf,
    // beta -> 0, lambda -> inf); the default bounds stop it there and say so.
    let law = PowerLaw::new(Law::Continuous, 2.5, 1.0, None).unwrap();
    let pl = draw(&law, 3000, 21);
    let f = fit(&pl, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    let max = pl.iter().copied().fold(0.0, f64::max);
    let free = compare_with(
        &pl,
        &f,
        Alternative::Lognormal,
        &CompareOptions::unbounded(),
    )
    .unwrap();
    let (mu, sigma) = (free.params[0].1, free.params[1].1);
    assert!(
        !free.at_bound && -mu / sigma > 8.0,
        "free lognormal {mu} {sigma}"
    );
    let ln = compare(&pl, &f, Alternative::Lognormal).unwrap();
    let (mu, sigma) = (ln.params[0].1, ln.params[1].1);
    assert!(ln.at_bound, "{:?}", ln.params);
    assert!(
        (mu - (0.0 - 8.0 * sigma)).abs() < 1e-6 * mu.abs(),
        "mu {mu} sigma {sigma}"
    );
    assert_eq!(ln.bounds[0].0, "mu");
    assert!(ln.loglik <= free.loglik + 1e-9 && ln.r.is_finite());
    let free = compare_with(
        &pl,
        &f,
        Alternative::StretchedExponential,
        &CompareOptions::unbounded(),
    )
    .unwrap();
    assert!(free.params[1].1 < 0.05, "free beta {}", free.params[1].1);
    let se = compare(&pl, &f, Alternative::StretchedExponential).unwrap();
    let (lambda, beta) = (se.params[0].1, se.params[1].1);
    assert!(se.at_bound, "{:?}", se.params);
    let (l_hi, b_lo) = (se.bounds[0].2, se.bounds[1].1);
    assert!((l_hi - 1e6 * 3000.0 / (max - 1.0)).abs() < 1e-9 * l_hi);
    assert!(lambda <= l_hi * (1.0 + 1e-12) && beta >= b_lo);
    assert!(se.loglik <= free.loglik + 1e-9);
    // The nested cutoff sits at lambda = 0, the power law itself.
    let t = compare(&pl, &f, Alternative::TruncatedPowerLaw).unwrap();
    if t.params[1].1 <= 0.0 {
        assert!(t.at_bound);
    }
}

#[test]
fn bounded_fits_recover_weibull_lognormal_exponential_and_cutoff_parameters() {
    let mut rng = stream(22, 0);
    let e = |rng: &mut rand_pcg::Pcg64Mcg| -(1.0 - rng.random::<f64>()).ln();
    let opts = FitOptions::continuous().with_xmin(1.0);
    // Weibull truncated at 1: x = ((λ·1)^β + E)^(1/β) / λ with λ = 0.5, β = 0.6.
    let (lambda, beta) = (0.5_f64, 0.6_f64);
    let we: Vec<f64> = (0..4000)
        .map(|_| (lambda.powf(beta) + e(&mut rng)).powf(1.0 / beta) / lambda)
        .collect();
    let c = compare(
        &we,
        &fit(&we, &opts).unwrap(),
        Alternative::StretchedExponential,
    )
    .unwrap();
    assert!(!c.at_bound && c.r < -3.0, "{:?} R {}", c.params, c.r);
    assert!(
        (c.params[0].1 - lambda).abs() < 0.1 * lambda,
        "{:?}",
        c.params
    );
    assert!((c.params[1].1 - beta).abs() < 0.05, "{:?}", c.params);
    // Lognormal mu = 0.5, sigma = 0.8 truncated at 1.
    let ln: Vec<f64> = (0..8000)
        .map(|_| {
            let (u, v): (f64, f64) = (rng.random(), rng.random());
            let z = (-2.0 * (1.0 - u).ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos();
            (0.5 + 0.8 * z).exp()
        })
        .filter(|&x| x >= 1.0)
        .collect();
    let c = compare(&ln, &fit(&ln, &opts).unwrap(), Alternative::Lognormal).unwrap();
    assert!(!c.at_bound && c.r < -3.0, "{:?} R {}", c.params, c.r);
    assert!(
        (c.params[0].1 - 0.5).abs() < 0.1 && (c.params[1].1 - 0.8).abs() < 0.05,
        "{:?}",
        c.params
    );
    // Exponential with rate 1.5 above 1.
    let ex: Vec<f64> = (0..3000).map(|_| 1.0 + e(&mut rng) / 1.5).collect();
    let c = compare(&ex, &fit(&ex, &opts).unwrap(), Alternative::Exponential).unwrap();
    assert!(
        !c.at_bound && (c.params[0].1 - 1.5).abs() < 0.1,
        "{:?}",
        c.params
    );
    // Power law alpha = 1.5 with cutoff lambda = 0.02, by rejection.
    let (alpha, cut) = (1.5_f64, 0.02_f64);
    let mut tp = Vec::new();
    while tp.len() < 4000 {
        let x = (e(&mut rng) / (alpha - 1.0)).exp();
        if rng.random::<f64>() <= (-cut * (x - 1.0)).exp() {
            tp.push(x);
        }
    }
    let c = compare(
        &tp,
        &fit(&tp, &opts).unwrap(),
        Alternative::TruncatedPowerLaw,
    )
    .unwrap();
    assert!(
        !c.at_bound && c.r < -10.0 && c.p < 1e-6,
        "{:?} R {}",
        c.params,
        c.r
    );
    assert!((c.params[0].1 - alpha).abs() < 0.05, "{:?}", c.params);
    assert!((c.params[1].1 - cut).abs() < 0.25 * cut, "{:?}", c.params);
}

#[test]
fn user_bounds_confine_the_fit_and_bad_bounds_are_typed_errors() {
    let mut rng = stream(23, 0);
    let ex: Vec<f64> = (0..2000)
        .map(|_| 1.0 - 0.5 * (1.0 - rng.random::<f64>()).ln())
        .collect();
    let f = fit(&ex, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    let tail: Vec<f64> = ex.iter().copied().filter(|&x| x >= 1.0).collect();
    let mut b = Bounds::for_tail(&tail, 1.0, f.dist.alpha).unwrap();
    // The free rate is about 2: an upper bound of 1 binds (concave likelihood: clamped).
    b.exponential_lambda = (0.1, 1.0);
    let o = CompareOptions {
        bounds: Some(b),
        ..CompareOptions::default()
    };
    let c = compare_with(&ex, &f, Alternative::Exponential, &o).unwrap();
    assert!(c.at_bound && (c.params[0].1 - 1.0).abs() < 1e-15);
    assert_eq!(c.bounds, vec![("lambda", 0.1, 1.0)]);
    // beta forced >= 2 on exponential data: the Weibull ends on beta = 2.
    b.weibull_beta = (2.0, 20.0);
    let o = CompareOptions {
        bounds: Some(b),
        ..CompareOptions::default()
    };
    let c = compare_with(&ex, &f, Alternative::StretchedExponential, &o).unwrap();
    assert!(
        c.at_bound && (c.params[1].1 - 2.0).abs() < 1e-9,
        "{:?}",
        c.params
    );
    for bad in [(2.0, 1.0), (f64::NAN, 1.0), (-1.0, 1.0)] {
        let mut b2 = b;
        b2.lognormal_sigma = bad;
        let o = CompareOptions {
            bounds: Some(b2),
            ..CompareOptions::default()
        };
        assert!(matches!(
            compare_with(&ex, &f, Alternative::Lognormal, &o),
            Err(FitError::InvalidOption(_))
        ));
    }
    b.lognormal_z = 0.0;
    let o = CompareOptions {
        bounds: Some(b),
        ..CompareOptions::default()
    };
    assert!(matches!(
        compare_with(&ex, &f, Alternative::Lognormal, &o),
        Err(FitError::InvalidOption(_))
    ));
}

#[test]
fn bounded_comparisons_keep_the_signs_of_the_likelihood_ratios() {
    // The existing decisions do not move: exponential rejected on a power law,
    // power law rejected on exponential and lognormal data, with and without bounds.
    let law = PowerLaw::new(Law::Continuous, 2.5, 1.0, None).unwrap();
    let pl = draw(&law, 2000, 9);
    let f = fit(&pl, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    for o in [CompareOptions::default(), CompareOptions::unbounded()] {
        let e = compare_with(&pl, &f, Alternative::Exponential, &o).unwrap();
        assert!(e.r > 3.0);
        let t = compare_with(&pl, &f, Alternative::TruncatedPowerLaw, &o).unwrap();
        assert!(t.r <= 1e-9);
    }
    let mut rng = stream(10, 0);
    let ex: Vec<f64> = (0..2000)
        .map(|_| 1.0 - 0.5 * (1.0 - rng.random::<f64>()).ln())
        .collect();
    let f = fit(&ex, &FitOptions::continuous().with_xmin(1.0)).unwrap();
    for alt in [
        Alternative::Exponential,
        Alternative::StretchedExponential,
        Alternative::Lognormal,
    ] {
        let b = compare(&ex, &f, alt).unwrap();
        let u = compare_with(&ex, &f, alt, &CompareOptions::unbounded()).unwrap();
        assert!(b.r < -3.0 && u.r < -3.0, "{alt:?}: {} {}", b.r, u.r);
        assert!(!b.at_bound, "{alt:?} {:?}", b.params);
    }
}
