//! ⟨S⟩(T) and shape collapse on synthetic bursts with known exponents.

use saltation_bursts::crackling::{
    average_shapes, collapse_error, fit_shape_collapse, fit_size_duration, mean_size_by_duration,
};
use saltation_bursts::{Activity, Config, Rational, detect_series};

/// Bursts with V(t|T) = T^(γ−1)·4u(1−u), u at sample centres, `reps` of each T.
fn synthetic(gamma: f64, durations: &[usize], reps: usize) -> Vec<f64> {
    let mut x = vec![0.0; 3];
    for &t in durations {
        for _ in 0..reps {
            for k in 0..t {
                let u = (k as f64 + 0.5) / t as f64;
                x.push((t as f64).powf(gamma - 1.0) * 4.0 * u * (1.0 - u));
            }
            x.extend([0.0; 3]);
        }
    }
    x
}

fn cfg() -> Config {
    let mut c = Config::new(Rational::integer(1), Activity::level(0.0));
    c.keep_profile = true;
    c
}

#[test]
fn size_duration_exponent_recovers_gamma_of_parabolic_bursts() {
    let durations = [10, 14, 20, 28, 40, 56, 80, 113, 160];
    for gamma in [1.5, 2.0, 2.5] {
        let d = detect_series(&cfg(), &synthetic(gamma, &durations, 2)).unwrap();
        let pts = mean_size_by_duration(&d.bursts);
        assert_eq!(pts.len(), durations.len());
        assert!(pts.iter().all(|p| p.count == 2));
        let fit = fit_size_duration(&pts, 2).unwrap();
        assert!((fit.exponent - gamma).abs() < 0.01, "{gamma}: {fit:?}");
        assert_eq!(
            (fit.n_points, fit.n_bursts),
            (durations.len(), 2 * durations.len())
        );
    }
}

#[test]
fn shape_collapse_is_near_zero_at_the_true_gamma_and_larger_elsewhere() {
    let d = detect_series(&cfg(), &synthetic(2.0, &[20, 40, 80, 160], 3)).unwrap();
    let shapes = average_shapes(&d.bursts, 3).unwrap();
    assert_eq!(shapes.len(), 4);
    let at = collapse_error(&shapes, 2.0, 50).unwrap();
    assert!(at < 1e-3, "{at}");
    for off in [1.7, 2.3] {
        assert!(collapse_error(&shapes, off, 50).unwrap() > 30.0 * at);
    }
    let (g, _) = fit_shape_collapse(&shapes, 1.0, 3.0, 200, 50).unwrap();
    assert!((g - 2.0).abs() <= 0.02, "{g}");
}

#[test]
fn crackling_helpers_reject_missing_profiles_and_degenerate_input() {
    let mut c = cfg();
    c.keep_profile = false;
    let d = detect_series(&c, &synthetic(2.0, &[10, 20], 1)).unwrap();
    assert!(average_shapes(&d.bursts, 1).is_err());
    let one = mean_size_by_duration(&d.bursts[..1]);
    assert!(fit_size_duration(&one, 1).is_err());
    let d = detect_series(&cfg(), &synthetic(2.0, &[10], 2)).unwrap();
    let shapes = average_shapes(&d.bursts, 1).unwrap();
    assert!(collapse_error(&shapes, 2.0, 10).is_err());
}
