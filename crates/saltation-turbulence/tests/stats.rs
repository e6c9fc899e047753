//! The statistics helpers and the reference PDFs.

use saltation_turbulence::stats::{Moments, la_porta_pdf, superstatistical_pdf};

/// ∫ x^k f(x) dx for an even f over [−200, 200] (the La Porta tail is a
/// stretched exponential: ±60 misses 3 % of its fourth moment), midpoint rule.
/// Returns the moments of order 0, 2 and 4.
fn moments(f: impl Fn(f64) -> f64) -> [f64; 3] {
    let n = 100_000;
    let dx = 200.0 / n as f64;
    let mut m = [0.0; 3];
    for i in 0..n {
        let x = (i as f64 + 0.5) * dx;
        let fx = 2.0 * f(x) * dx;
        m[0] += fx;
        m[1] += x * x * fx;
        m[2] += x.powi(4) * fx;
    }
    m
}

#[test]
fn merged_moments_equal_moments_of_the_whole_sample() {
    let xs: Vec<f64> = (0..1000)
        .map(|i| ((i * 37 % 101) as f64 - 40.0).powi(3) * 1e-3)
        .collect();
    let mut all = Moments::default();
    xs.iter().for_each(|&x| all.push(x));
    let (mut a, mut b) = (Moments::default(), Moments::default());
    xs[..300].iter().for_each(|&x| a.push(x));
    xs[300..].iter().for_each(|&x| b.push(x));
    a.merge(&b);
    for (p, q) in [
        (a.mean(), all.mean()),
        (a.variance(), all.variance()),
        (a.skewness(), all.skewness()),
        (a.flatness(), all.flatness()),
    ] {
        assert!((p - q).abs() <= 1e-10 * q.abs().max(1.0), "{p} vs {q}");
    }
    assert!((a.count() - 1000.0).abs() < 0.5);
}

#[test]
fn la_porta_fit_has_the_moments_the_spec_quotes() {
    // turbulence_sde.md §6.1: the fit has unit variance (1.008) and flatness 55.8.
    let [norm, m2, m4] = moments(la_porta_pdf);
    let var = m2 / norm;
    let flat = m4 / norm / (var * var);
    assert!((norm - 1.0).abs() < 0.01, "normalisation {norm}");
    assert!((var - 1.008).abs() < 0.005, "variance {var}");
    assert!((flat / 55.8 - 1.0).abs() < 0.02, "flatness {flat}");
}

#[test]
fn superstatistical_pdf_is_normalised_with_flatness_3_exp_9_sigma2_over_4() {
    let s2 = 1.3;
    let f = |x| superstatistical_pdf(x, s2);
    let [norm, var, m4] = moments(f);
    let flat = m4 / (var * var);
    assert!((norm - 1.0).abs() < 1e-6, "normalisation {norm}");
    assert!((var - 1.0).abs() < 1e-4, "variance {var}");
    let pred = 3.0 * (2.25f64 * s2).exp();
    assert!(
        (flat / pred - 1.0).abs() < 0.01,
        "flatness {flat} vs {pred}"
    );
    // Within a factor 1.6 of the La Porta fit for |x| ≤ 30 (turbulence_sde.md §3.3).
    for i in 0..=300 {
        let x = i as f64 * 0.1;
        let r = f(x) / la_porta_pdf(x);
        assert!((1.0 / 1.6..=1.6).contains(&r), "x = {x}: ratio {r}");
    }
}
