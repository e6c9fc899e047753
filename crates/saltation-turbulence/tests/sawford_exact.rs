//! Exactness of the (u, a) propagator and noise covariance (turbulence_sde.md §6.2, items 1–2).

use saltation_turbulence::{POLY_MAX_STEP_RATIO, SERIES_MAX_STEP_RATIO, Sawford};

const BIG_T: f64 = 41.0;
const SMALL_T: f64 = 0.25;
const SIGMA_U2: f64 = 1.3;

fn model() -> Sawford {
    Sawford::new(BIG_T, SMALL_T, SIGMA_U2).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        a.abs()
    } else {
        ((a - b) / b).abs()
    }
}

/// Rows of tests/fixtures/sawford_reference.csv (40-digit mpmath values).
fn reference() -> Vec<[f64; 8]> {
    include_str!("fixtures/sawford_reference.csv")
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            v.try_into().unwrap()
        })
        .collect()
}

fn mat_mul(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j]))
}

#[test]
fn propagator_matches_40_digit_matrix_exponential() {
    let m = model();
    for row in reference() {
        let h = row[0] * SMALL_T;
        let p = m.propagator(h).unwrap();
        let got = [p[0][0], p[0][1], p[1][0], p[1][1]];
        for (k, (&g, &r)) in got.iter().zip(&row[1..5]).enumerate() {
            // Relative to the largest entry of its row of Φ scaled by the time units,
            // so that the zero crossing of Φ22 is judged in absolute terms.
            let scale = r.abs().max(if k == 3 { 1e-2 } else { 0.0 });
            assert!(
                (g - r).abs() <= 1e-14 * scale.max(r.abs()),
                "h/t = {}, entry {k}: {g} vs {r}",
                row[0]
            );
        }
    }
}

#[test]
fn propagator_is_identity_at_zero_and_a_semigroup() {
    let m = model();
    assert_eq!(m.propagator(0.0).unwrap(), [[1.0, 0.0], [0.0, 1.0]]);
    for (h1, h2) in [
        (1e-9, 3e-7),
        (0.01, 0.2),
        (0.3, 2.0),
        (5.0, 40.0),
        (100.0, 7.0),
    ] {
        let lhs = mat_mul(m.propagator(h1).unwrap(), m.propagator(h2).unwrap());
        let rhs = m.propagator(h1 + h2).unwrap();
        for i in 0..2 {
            for j in 0..2 {
                let scale = rhs[i][0]
                    .abs()
                    .max(rhs[i][1].abs() * if i == 0 { 1.0 } else { SMALL_T });
                assert!(
                    (lhs[i][j] - rhs[i][j]).abs() <= 1e-14 * scale.max(1e-300) + 1e-300,
                    "({h1}, {h2}) [{i}][{j}]: {} vs {}",
                    lhs[i][j],
                    rhs[i][j]
                );
            }
        }
    }
}

#[test]
fn propagator_decays_to_zero_without_nan_for_huge_steps() {
    let m = model();
    for h in [1e6 * BIG_T, 1e300, f64::MAX] {
        let p = m.propagator(h).unwrap();
        assert!(
            p.iter()
                .flatten()
                .all(|x| x.is_finite() && x.abs() < 1e-300),
            "{p:?}"
        );
        let q = m.noise_covariance(h).unwrap();
        assert!(rel(q[0], m.sigma_u2()) < 1e-15 && rel(q[2], m.sigma_a2()) < 1e-15);
        assert!(q[1].abs() < 1e-300);
    }
}

#[test]
fn noise_covariance_matches_40_digit_quadrature_in_every_branch() {
    let m = model();
    for row in reference() {
        let h = row[0] * SMALL_T;
        let q = m.noise_covariance(h).unwrap();
        for (k, (&g, &r)) in q.iter().zip(&row[5..8]).enumerate() {
            assert!(
                rel(g, r) < 1e-13,
                "h/t = {}, Q entry {k}: {g} vs {r}",
                row[0]
            );
        }
    }
}

#[test]
fn noise_covariance_is_positive_semidefinite() {
    let m = model();
    let mut h = 1e-12 * SMALL_T;
    while h < 1e5 * BIG_T {
        let [q11, q12, q22] = m.noise_covariance(h).unwrap();
        assert!(q11 > 0.0 && q22 > 0.0, "h = {h}");
        let det = q11 * q22 - q12 * q12;
        assert!(det >= -1e-14 * q11 * q22, "h = {h}: det {det}");
        // The Cholesky factor reproduces Q.
        let l = m.transition(h).unwrap().chol;
        assert!(rel(l[0] * l[0], q11) < 1e-13);
        assert!(rel(l[0] * l[1], q12) < 1e-13);
        assert!((l[1] * l[1] + l[2] * l[2] - q22).abs() < 1e-13 * q22);
        h *= 1.7;
    }
}

#[test]
fn the_three_covariance_branches_agree_at_their_boundaries() {
    let m = model();
    // At h = t the quadrature and Σ − ΦΣΦᵀ branches meet, at t/4 the series and the
    // quadrature, at t/256 the polynomial and the series.
    for x in [1.0, SERIES_MAX_STEP_RATIO, POLY_MAX_STEP_RATIO] {
        let lo = m.noise_covariance(x * SMALL_T * (1.0 - 1e-15)).unwrap();
        let hi = m.noise_covariance(x * SMALL_T * (1.0 + 1e-15)).unwrap();
        for k in 0..3 {
            assert!(
                rel(lo[k], hi[k]) < 1e-12,
                "h/t = {x}, entry {k}: {} vs {}",
                lo[k],
                hi[k]
            );
        }
    }
}

#[test]
fn noise_covariance_has_the_small_step_asymptotics() {
    let m = model();
    let b2 = m.noise_intensity();
    let h = 1e-9 * SMALL_T;
    let [q11, q12, q22] = m.noise_covariance(h).unwrap();
    assert!(rel(q11, b2 * h.powi(3) / 3.0) < 1e-6);
    assert!(rel(q12, b2 * h * h / 2.0) < 1e-6);
    assert!(rel(q22, b2 * h) < 1e-6);
}

#[test]
fn one_step_preserves_the_stationary_covariance_exactly() {
    let m = model();
    let (su, sa) = (m.sigma_u2(), m.sigma_a2());
    for x in [1e-8, 1e-3, 0.1, 0.5, 1.0, 3.0, 1e3] {
        let h = x * SMALL_T;
        let [[p11, p12], [p21, p22]] = m.propagator(h).unwrap();
        let [q11, q12, q22] = m.noise_covariance(h).unwrap();
        let s11 = p11 * p11 * su + p12 * p12 * sa + q11;
        let s12 = p11 * p21 * su + p12 * p22 * sa + q12;
        let s22 = p21 * p21 * su + p22 * p22 * sa + q22;
        assert!(rel(s11, su) < 1e-12, "h/t = {x}: {s11} vs {su}");
        assert!(rel(s22, sa) < 1e-12, "h/t = {x}: {s22} vs {sa}");
        assert!(s12.abs() < 1e-12 * (su * sa).sqrt(), "h/t = {x}: {s12}");
    }
}

#[test]
fn autocorrelations_have_the_analytic_forms_and_zero_crossing() {
    let m = model();
    let (tt, t) = (BIG_T, SMALL_T);
    for s in [0.0, 0.1, 1.0, 10.0, 100.0] {
        let ru = (tt * (-s / tt).exp() - t * (-s / t).exp()) / (tt - t);
        let ra = (tt * (-s / t).exp() - t * (-s / tt).exp()) / (tt - t);
        assert!((m.velocity_autocorrelation(s).unwrap() - ru).abs() < 1e-14);
        assert!((m.acceleration_autocorrelation(s).unwrap() - ra).abs() < 1e-14);
    }
    let s0 = m.acceleration_zero_crossing();
    assert!(rel(s0, tt * t / (tt - t) * (tt / t).ln()) < 1e-14);
    assert!(m.acceleration_autocorrelation(s0).unwrap().abs() < 1e-14);
}

#[test]
fn from_difference_product_solves_for_the_time_scales_without_cancellation() {
    // S = T − t, P = T t with P/S² = 1e-20: the naive quadratic root loses every digit of t.
    let (s, p) = (1.0, 1e-20);
    let m = Sawford::from_difference_product(s, p, 1.0).unwrap();
    assert!(rel(m.small_t(), 1e-20) < 1e-15);
    assert!(rel(m.big_t() - m.small_t(), s) < 1e-15);
    assert!(Sawford::from_difference_product(-1.0, p, 1.0).is_err());
    assert!(Sawford::new(1.0, 2.0, 1.0).is_err());
    assert!(Sawford::new(f64::NAN, 0.1, 1.0).is_err());
}

#[test]
fn invalid_steps_and_lags_are_typed_errors() {
    let m = model();
    for h in [-1e-3, f64::NAN, f64::INFINITY] {
        assert!(m.propagator(h).is_err());
        assert!(m.noise_covariance(h).is_err());
        assert!(m.transition(h).is_err());
    }
    assert!(m.velocity_autocorrelation(f64::NAN).is_err());
    // Autocorrelations are even in the lag.
    let r = m.acceleration_autocorrelation(-0.3).unwrap();
    assert!((r - m.acceleration_autocorrelation(0.3).unwrap()).abs() < 1e-300);
}
