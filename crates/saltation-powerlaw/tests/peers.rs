//! Agreement with the peers on fixed fixtures (generated once by
//! `tests/fixtures/make_fixtures.py`; these tests need neither peer).

use saltation_powerlaw::{
    Alternative, Bounds, CompareOptions, FitOptions, KsConvention, compare, compare_with, fit,
};

fn sample(name: &str) -> Vec<f64> {
    let text = match name {
        "cont_small" => include_str!("fixtures/cont_small.txt"),
        "cont_body" => include_str!("fixtures/cont_body.txt"),
        "cont_ties" => include_str!("fixtures/cont_ties.txt"),
        "cont_large" => include_str!("fixtures/cont_large.txt"),
        "disc_small" => include_str!("fixtures/disc_small.txt"),
        "disc_large" => include_str!("fixtures/disc_large.txt"),
        _ => panic!("no fixture {name}"),
    };
    text.split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

struct Peer {
    name: String,
    tool: String,
    law: String,
    xmin: f64,
    alpha: f64,
    d: f64,
    loglik: f64,
    ntail: usize,
}

fn peers() -> Vec<Peer> {
    include_str!("fixtures/peers.txt")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            Peer {
                name: f[0].to_owned(),
                tool: f[1].to_owned(),
                law: f[2].to_owned(),
                xmin: f[3].parse().unwrap(),
                alpha: f[4].parse().unwrap(),
                d: f[5].parse().unwrap(),
                loglik: f[6].parse().unwrap(),
                ntail: f[7].parse().unwrap(),
            }
        })
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Asserts that `ours` agrees with the peer's `theirs` to relative `tol`.
fn assert_close(fixture: &str, what: &str, ours: f64, theirs: f64, tol: f64) {
    assert!(
        rel(ours, theirs) < tol,
        "{fixture}: {what} {ours} vs {theirs} (tolerance {tol})"
    );
}

fn opts(law: &str) -> FitOptions {
    let o = if law == "d" {
        FitOptions::discrete()
    } else {
        FitOptions::continuous()
    };
    // plfit scans every distinct value but the largest ones; min_tail 2 offers the same candidates.
    o.with_min_tail(2).with_ks(KsConvention::Clauset)
}

#[test]
fn exhaustive_scan_matches_c_plfit_to_1e9_continuous_and_1e6_discrete() {
    for p in peers().iter().filter(|p| p.tool == "plfit") {
        let xs = sample(&p.name);
        let f = fit(&xs, &opts(&p.law)).unwrap();
        let tol = if p.law == "d" { 1e-6 } else { 1e-9 };
        assert_eq!(
            f.dist.xmin.to_bits(),
            p.xmin.to_bits(),
            "{}: xmin {} vs {}",
            p.name,
            f.dist.xmin,
            p.xmin
        );
        assert_eq!(f.ntail, p.ntail, "{}", p.name);
        assert_close(&p.name, "alpha", f.dist.alpha, p.alpha, tol);
        assert_close(&p.name, "D", f.ks, p.d, tol);
        assert_close(&p.name, "log-likelihood", f.loglik, p.loglik, tol);
    }
}

#[test]
fn fits_match_python_powerlaw_where_it_uses_the_same_ks_convention() {
    // powerlaw 2.0 compares at the bottom of each ECDF step: on samples
    // without ties that is the Clauset convention, on tied data it is not.
    // Its discrete exponent comes from a numerical optimiser (agrees to ~4e-6).
    for p in peers()
        .iter()
        .filter(|p| p.tool == "powerlaw" && p.name != "cont_ties")
    {
        let xs = sample(&p.name);
        let f = fit(&xs, &opts(&p.law)).unwrap();
        let tol = if p.law == "d" { 1e-5 } else { 1e-9 };
        assert_eq!(f.dist.xmin.to_bits(), p.xmin.to_bits(), "{}", p.name);
        assert_eq!(f.ntail, p.ntail, "{}", p.name);
        assert_close(&p.name, "alpha", f.dist.alpha, p.alpha, tol);
        if p.law == "c" {
            // On discrete data (all ties) powerlaw's bottom-of-step D differs.
            assert_close(&p.name, "D", f.ks, p.d, tol);
        }
        assert_close(&p.name, "log-likelihood", f.loglik, p.loglik, tol);
    }
}

#[test]
fn two_sided_distance_on_tied_data_keeps_the_c_plfit_xmin() {
    // On the rounded sample, the bottom-of-step convention (powerlaw 2.0)
    // moves xmin; the two-sided supremum keeps the answer of Clauset's convention.
    let xs = sample("cont_ties");
    let all = peers();
    let c = all
        .iter()
        .find(|p| p.name == "cont_ties" && p.tool == "plfit")
        .unwrap();
    let py = all
        .iter()
        .find(|p| p.name == "cont_ties" && p.tool == "powerlaw")
        .unwrap();
    let f = fit(&xs, &FitOptions::continuous().with_min_tail(2)).unwrap();
    assert_eq!(
        f.dist.xmin.to_bits(),
        c.xmin.to_bits(),
        "two-sided xmin {}",
        f.dist.xmin
    );
    assert!(
        (py.xmin - c.xmin).abs() > 0.0,
        "the fixture shows the convention matters"
    );
}

#[test]
fn likelihood_ratios_match_python_powerlaw() {
    let all = peers();
    for line in include_str!("fixtures/compare.txt")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
    {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (name, alt) = (f[0], f[1]);
        let (r_py, raw_py): (f64, f64) = (f[2].parse().unwrap(), f[4].parse().unwrap());
        let xs = sample(name);
        let c = all
            .iter()
            .find(|p| p.name == name && p.tool == "plfit")
            .unwrap();
        let fitted = fit(&xs, &FitOptions::continuous().with_xmin(c.xmin)).unwrap();
        let alt_kind = Alternative::ALL
            .into_iter()
            .find(|a| a.name() == alt)
            .unwrap();
        let ours = compare(&xs, &fitted, alt_kind).unwrap();
        match alt_kind {
            Alternative::Exponential => {
                let case = format!("{name} {alt}");
                assert_close(&case, "LR", ours.loglik_ratio, raw_py, 1e-6);
                assert_close(&case, "R", ours.r, r_py, 1e-3);
            }
            Alternative::TruncatedPowerLaw => {
                // Nested: R is the raw ratio (CSN Table 5); powerlaw reports a normalised one.
                assert!(
                    (ours.r - raw_py).abs() < 1e-5 + 1e-5 * raw_py.abs(),
                    "{name} {alt}: LR {} vs {raw_py}",
                    ours.r
                );
            }
            Alternative::StretchedExponential | Alternative::Lognormal => {
                // powerlaw stops early on these; our unbounded MLE reaches a
                // likelihood at least as high (often in the corner that mimics a power law).
                let free =
                    compare_with(&xs, &fitted, alt_kind, &CompareOptions::unbounded()).unwrap();
                assert!(
                    free.loglik_ratio <= raw_py + 1e-6,
                    "{name} {alt}: LR {} vs {raw_py}",
                    free.loglik_ratio
                );
                // The default bounds can only lower the likelihood, and a free
                // optimum outside them leaves the bounded fit on a bound.
                assert!(
                    ours.loglik_ratio >= free.loglik_ratio - 1e-9,
                    "{name} {alt}"
                );
                let tail: Vec<f64> = xs.iter().copied().filter(|&x| x >= c.xmin).collect();
                let b = Bounds::for_tail(&tail, c.xmin, fitted.dist.alpha).unwrap();
                let (p0, p1) = (free.params[0].1, free.params[1].1);
                let outside = if alt_kind == Alternative::Lognormal {
                    let l1 = tail.iter().copied().fold(c.xmin, f64::max).ln();
                    p0 < c.xmin.ln() - b.lognormal_z * p1
                        || p0 > l1 + b.lognormal_z * p1
                        || !(b.lognormal_sigma.0..=b.lognormal_sigma.1).contains(&p1)
                } else {
                    !(b.weibull_lambda.0..=b.weibull_lambda.1).contains(&p0)
                        || !(b.weibull_beta.0..=b.weibull_beta.1).contains(&p1)
                };
                assert!(!outside || ours.at_bound, "{name} {alt}: {:?}", ours.params);
                if !outside {
                    // An interior optimum: both fits find the same point.
                    for ((_, u), (_, v)) in free.params.iter().zip(&ours.params) {
                        assert!((u - v).abs() <= 1e-5 * u.abs(), "{name} {alt}: {u} vs {v}");
                    }
                    assert!(!ours.at_bound, "{name} {alt}");
                }
                if name != "cont_small" {
                    assert!(outside, "{name} {alt}: the free fit is in the corner");
                }
            }
        }
    }
}

#[test]
#[ignore = "statistical: 3 × 2500 bootstrap replicates (a few seconds in release)"]
fn bootstrap_p_matches_c_plfit_within_monte_carlo_error() {
    use saltation_powerlaw::{BootstrapOptions, bootstrap_p};
    for line in include_str!("fixtures/bootstrap.txt")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
    {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (name, law, reps, p_c): (&str, &str, usize, f64) =
            (f[0], f[2], f[3].parse().unwrap(), f[4].parse().unwrap());
        let xs = sample(name);
        let o = opts(law);
        let fitted = fit(&xs, &o).unwrap();
        let b = bootstrap_p(&xs, &fitted, &o, &BootstrapOptions { reps, seed: 2009 }).unwrap();
        // Two independent estimates: the difference has sd sqrt(2 p (1-p) / reps).
        let sd = (2.0 * p_c * (1.0 - p_c) / reps as f64).sqrt();
        assert!(
            (b.p - p_c).abs() < 4.0 * sd,
            "{name}: p {} vs plfit {p_c} (sd {sd})",
            b.p
        );
    }
}
