//! Statistical oracles of turbulence_sde.md §6.2 (items 3–6, 9) with the
//! spec's tolerances. The slow ones are `#[ignore]`d; CI runs them in release
//! (`cargo test --release -- --ignored`). Every test uses fixed seeds; the
//! sample sizes are chosen so that each tolerance is at least 3 standard
//! errors of its estimator (the estimate is given next to each test).

use saltation_turbulence::stats::la_porta_pdf;
use saltation_turbulence::{
    A0Law, Closure, ModelInputs, SigmaChi2Law, SubcycledBatch, TracerBatch, TracerModel,
    TracerState,
};

const NU: f64 = 1.5e-5;

/// Raw power sums of a sample (deterministic order).
#[derive(Default, Clone, Copy)]
struct Pool {
    n: f64,
    s: [f64; 4],
}

impl Pool {
    fn add(&mut self, xs: &[f64], scale: f64) {
        let mut s = [0.0; 4];
        for &x in xs {
            let y = x / scale;
            let y2 = y * y;
            s[0] += y;
            s[1] += y2;
            s[2] += y2 * y;
            s[3] += y2 * y2;
        }
        self.n += xs.len() as f64;
        for (t, v) in self.s.iter_mut().zip(s) {
            *t += v;
        }
    }
    fn mean(&self) -> f64 {
        self.s[0] / self.n
    }
    fn var(&self) -> f64 {
        self.s[1] / self.n - self.mean() * self.mean()
    }
    fn flatness(&self) -> f64 {
        let m = self.mean();
        let (e2, e3, e4) = (self.s[1] / self.n, self.s[2] / self.n, self.s[3] / self.n);
        let m4 = e4 - 4.0 * m * e3 + 6.0 * m * m * e2 - 3.0 * m.powi(4);
        m4 / (self.var() * self.var())
    }
}

fn mean_product(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / x.len() as f64
}

/// Pure Sawford (σ_χ² = 0) with a0 = 6, at the given Re_λ.
fn sawford_model(re: f64) -> TracerModel {
    let mut i = ModelInputs::new(0.04, NU, Closure::ReLambda(re));
    i.a0 = A0Law::Fixed(6.0);
    i.sigma_chi2 = SigmaChi2Law::Fixed(0.0);
    i.build().unwrap()
}

/// Variant A at Re_λ = 970 (σ_χ² = 1.30), ⟨ε⟩ = 0.05/1.174 m²/s³.
fn full_model() -> TracerModel {
    ModelInputs::new(0.05 / 1.174, NU, Closure::ReLambda(970.0))
        .build()
        .unwrap()
}

// ---------------------------------------------------------------------------
// Item 3: frozen χ (pure Sawford).

/// Many small steps from rest compose to the one-step exact covariance Q(Kh),
/// and from the stationary state var(u), var(a) and R_u(s) are those of the
/// model, for h/t from 1e-3 to 100. N = 3·3e4 samples: 2 % is ≥ 4 standard errors.
#[test]
#[ignore = "statistical, ~10 s in release"]
fn frozen_chi_statistics_hold_for_steps_from_1e_minus_3_to_100_t() {
    let m = sawford_model(970.0);
    let saw = m.sawford_at(0, 0.0);
    let t = saw.small_t();
    let n = 30_000;
    for (x, k) in [
        (1e-3, 1000usize),
        (0.1, 100),
        (1.0, 50),
        (10.0, 20),
        (100.0, 10),
    ] {
        let h = x * t;
        // From rest: covariance after K steps is Q(K h).
        let mut b = TracerBatch::new(m, n, 17);
        for i in 0..n {
            b.set_state(i, &TracerState::default()).unwrap();
        }
        for _ in 0..k {
            b.step(h).unwrap();
        }
        let q = saw.noise_covariance(k as f64 * h).unwrap();
        for c in 0..3 {
            let (u, a) = (b.velocity(c), b.acceleration(c));
            let vu = mean_product(u, u) / q[0];
            let va = mean_product(a, a) / q[2];
            let rho = mean_product(u, a) / (q[0] * q[2]).sqrt() - q[1] / (q[0] * q[2]).sqrt();
            assert!(
                (vu - 1.0).abs() < 0.02,
                "h/t = {x}, c {c}: var u / Q11 = {vu}"
            );
            assert!(
                (va - 1.0).abs() < 0.02,
                "h/t = {x}, c {c}: var a / Q22 = {va}"
            );
            assert!(rho.abs() < 0.02, "h/t = {x}, c {c}: corr(u, a) error {rho}");
        }
        // From the stationary state: R_u at every lag, and the variances.
        let mut b = TracerBatch::new(m, n, 18);
        let u0: Vec<Vec<f64>> = (0..3).map(|c| b.velocity(c).to_vec()).collect();
        for j in 1..=k {
            b.step(h).unwrap();
            if j % (k / 10).max(1) == 0 {
                let r: f64 = (0..3)
                    .map(|c| mean_product(&u0[c], b.velocity(c)))
                    .sum::<f64>()
                    / (3.0 * saw.sigma_u2());
                let exact = saw.velocity_autocorrelation(j as f64 * h).unwrap();
                assert!(
                    (r - exact).abs() < 0.02,
                    "h/t = {x}, lag {j}: R_u {r} vs {exact}"
                );
            }
        }
        let (mut pu, mut pa) = (Pool::default(), Pool::default());
        for c in 0..3 {
            pu.add(b.velocity(c), saw.sigma_u2().sqrt());
            pa.add(b.acceleration(c), saw.sigma_a2().sqrt());
        }
        assert!(
            (pu.var() - 1.0).abs() < 0.02,
            "h/t = {x}: var u ratio {}",
            pu.var()
        );
        assert!(
            (pa.var() - 1.0).abs() < 0.02,
            "h/t = {x}: var a ratio {}",
            pa.var()
        );
    }
}

/// The acceleration autocorrelation crosses zero at s₀ = (T t/(T − t)) ln(T/t)
/// (±5 %) for h ≤ 0.2 t. Re_λ = 100 so that R_a is not too flat at s₀:
/// ±5 % of s₀ is a change of R_a of 0.008, 8 standard errors at N = 3·3e5.
#[test]
#[ignore = "statistical, ~5 s in release"]
fn acceleration_autocorrelation_crosses_zero_at_s0() {
    let m = sawford_model(100.0);
    let saw = m.sawford_at(0, 0.0);
    let t = saw.small_t();
    let s0 = saw.acceleration_zero_crossing();
    let n = 300_000;
    for x in [0.1, 0.2] {
        let h = x * t;
        let mut b = TracerBatch::new(m, n, 23);
        let a0: Vec<Vec<f64>> = (0..3).map(|c| b.acceleration(c).to_vec()).collect();
        let norm: f64 = (0..3).map(|c| mean_product(&a0[c], &a0[c])).sum();
        let mut prev = (0.0, 1.0);
        let mut crossing = None;
        for j in 1..=((2.0 * s0 / h) as usize) {
            b.step(h).unwrap();
            let r: f64 = (0..3)
                .map(|c| mean_product(&a0[c], b.acceleration(c)))
                .sum::<f64>()
                / norm;
            let s = j as f64 * h;
            if r <= 0.0 {
                crossing = Some(prev.0 + (s - prev.0) * prev.1 / (prev.1 - r));
                break;
            }
            prev = (s, r);
        }
        let got = crossing.expect("R_a must cross zero");
        assert!(
            (got / s0 - 1.0).abs() < 0.05,
            "h/t = {x}: crossing {got} vs s0 {s0}"
        );
    }
}

// ---------------------------------------------------------------------------
// Item 4: χ process.

/// Mean −σ²/2 ± 0.01, variance σ² ± 2 %, ⟨e^χ⟩ = 1 ± 1 %, and the exact lag-h
/// correlation e^{−h/T_χ} with the exact innovation variance σ²(1 − e^{−2h/T_χ}),
/// for h from 1e-6 T_χ to 10 T_χ. N = 5e5: ⟨e^χ⟩ has a standard error of 0.23 %.
#[test]
fn chi_is_the_exact_log_normal_ou_process() {
    let m = full_model();
    let (mu, s2, tc) = (m.chi_mean(), m.sigma_chi2(), m.chi_time());
    let n = 500_000;
    let mut b = TracerBatch::new(m, n, 31);
    for x in [1e-6, 1e-3, 0.1, 1.0, 10.0] {
        let h = x * tc;
        let before = b.chi().to_vec();
        b.step(h).unwrap();
        let after = b.chi();
        let nf = n as f64;
        let mean = after.iter().sum::<f64>() / nf;
        let var = after.iter().map(|c| (c - mean) * (c - mean)).sum::<f64>() / nf;
        let expm = after.iter().map(|c| c.exp()).sum::<f64>() / nf;
        assert!(
            (mean - mu).abs() < 0.01,
            "h = {x} T_chi: mean {mean} vs {mu}"
        );
        assert!(
            (var / s2 - 1.0).abs() < 0.02,
            "h = {x} T_chi: var {var} vs {s2}"
        );
        assert!((expm - 1.0).abs() < 0.01, "h = {x} T_chi: <e^chi> = {expm}");
        let rho = (-x).exp();
        let corr = before
            .iter()
            .zip(after)
            .map(|(a, b)| (a - mu) * (b - mu))
            .sum::<f64>()
            / (nf * s2);
        assert!(
            (corr - rho).abs() < 0.01,
            "h = {x} T_chi: corr {corr} vs {rho}"
        );
        let innov = before
            .iter()
            .zip(after)
            .map(|(a, b)| {
                let d = (b - mu) - rho * (a - mu);
                d * d
            })
            .sum::<f64>()
            / nf;
        let expect = s2 * -(-2.0 * x).exp_m1();
        assert!(
            (innov / expect - 1.0).abs() < 0.02,
            "h = {x} T_chi: innovation {innov} vs {expect}"
        );
    }
}

// ---------------------------------------------------------------------------
// Items 5 and 6: full model, and large steps.

/// ⟨u²⟩/σ_u² = 1 ± 2 %, flat(u) = 3 ± 0.1, ⟨a²⟩ = a0c e^{3σ²/8} ν^{−1/2}⟨ε⟩^{3/2} ± 3 %
/// at Re_λ = 970, for h = 1e-9, 0.01, 10 and 1000 τ_η alike, with no NaN.
/// N = 3·1e5 per case; the ⟨a²⟩ estimator (flatness 55) has a standard error below 1 %.
#[test]
fn full_model_moments_are_stationary_for_steps_from_1e_minus_9_to_1000_tau_eta() {
    let m = full_model();
    let tau = m.kolmogorov_time();
    let su = m.sigma_u2().sqrt();
    let sa = m.acceleration_variance().sqrt();
    for (x, steps) in [(1e-9, 10), (0.01, 10), (10.0, 10), (1000.0, 10)] {
        let mut b = TracerBatch::new(m, 100_000, 41);
        let (mut pu, mut pa) = (Pool::default(), Pool::default());
        for _ in 0..steps {
            b.step(x * tau).unwrap();
        }
        for c in 0..3 {
            assert!(
                b.velocity(c)
                    .iter()
                    .chain(b.acceleration(c))
                    .all(|v| v.is_finite())
            );
            pu.add(b.velocity(c), su);
            pa.add(b.acceleration(c), sa);
        }
        assert!(
            (pu.var() - 1.0).abs() < 0.02,
            "h = {x} tau: var u {}",
            pu.var()
        );
        assert!(
            (pu.flatness() - 3.0).abs() < 0.1,
            "h = {x} tau: flat u {}",
            pu.flatness()
        );
        assert!(
            (pa.var() - 1.0).abs() < 0.03,
            "h = {x} tau: var a {}",
            pa.var()
        );
    }
}

/// flat(a) = 3e^{9σ²/4} ± 15 % and the unit-variance PDF of a within a factor
/// 1.6 of the La Porta et al. fit for |a|/a_rms ≤ 30, at Re_λ = 970.
/// 2e8 tracer steps of h = 0.2 T_χ (the a⁴ samples decorrelate within ~0.1 T_χ);
/// the relative standard error of ⟨a⁴⟩ is then about 5 %, so 15 % is 3 of them.
#[test]
#[ignore = "statistical, ~30 s in release on 2 cores"]
fn acceleration_flatness_and_pdf_match_superstatistics_and_la_porta() {
    let m = full_model();
    let sa = m.acceleration_variance().sqrt();
    let (n, steps) = (200_000, 1000);
    let mut b = TracerBatch::new(m, n, 53);
    // |x| histogram, bins of width 0.5 up to 40.
    const W: f64 = 0.5;
    let mut hist = vec![0u64; 80];
    let mut pool = Pool::default();
    for _ in 0..steps {
        b.step(0.2 * m.chi_time()).unwrap();
        for c in 0..3 {
            let a = b.acceleration(c);
            pool.add(a, sa);
            for &v in a {
                let k = ((v / sa).abs() / W) as usize;
                if k < hist.len() {
                    hist[k] += 1;
                }
            }
        }
    }
    let f = pool.flatness();
    let pred = m.acceleration_flatness();
    assert!(
        (f / pred - 1.0).abs() < 0.15,
        "flatness {f} vs predicted {pred}"
    );
    let total = pool.n;
    let mut range = (f64::INFINITY, 0.0f64);
    for (k, &count) in hist.iter().enumerate().take((30.0 / W) as usize) {
        let (lo, hi) = (k as f64 * W, (k + 1) as f64 * W);
        // Both signs pooled: density of |x| is 2 P(x). Simpson over the bin.
        let fit =
            2.0 * (la_porta_pdf(lo) + 4.0 * la_porta_pdf(0.5 * (lo + hi)) + la_porta_pdf(hi)) / 6.0;
        let got = count as f64 / (total * W);
        let ratio = got / fit;
        range = (range.0.min(ratio), range.1.max(ratio));
        assert!(
            (1.0 / 1.6..=1.6).contains(&ratio),
            "bin [{lo}, {hi}): simulated {got:e} vs La Porta {fit:e} (ratio {ratio})"
        );
    }
    eprintln!(
        "flatness(a) {f:.2} (predicted {pred:.2}); PDF / La Porta in [{:.3}, {:.3}] for |x| <= 30",
        range.0, range.1
    );
}

/// Euler–Maruyama at h = 2.5 t blows up (spectral radius > 1): the regression
/// guard documenting why the library integrates exactly. At h = 0.1 t it stays bounded.
#[test]
fn euler_maruyama_blows_up_at_2_5_t_where_the_exact_step_does_not() {
    let m = sawford_model(970.0);
    let saw = m.sawford_at(0, 0.0);
    let (p, q) = (1.0 / saw.big_t(), 1.0 / saw.small_t());
    let b = saw.noise_intensity().sqrt();
    let em = |x: f64| {
        let h = x * saw.small_t();
        let (mut u, mut a) = (saw.sigma_u2().sqrt(), saw.sigma_a2().sqrt());
        let mut z = 0.7_f64;
        let mut peak: f64 = 0.0;
        for _ in 0..400 {
            z = (z * 3.7 + 0.1).fract() - 0.5; // deterministic bounded forcing
            let (un, an) = (
                u + a * h,
                a - ((p + q) * a + p * q * u) * h + b * h.sqrt() * z,
            );
            u = un;
            a = an;
            peak = peak.max(a.abs() / saw.sigma_a2().sqrt());
        }
        peak
    };
    assert!(em(2.5) > 1e10, "EM at 2.5 t: {}", em(2.5));
    assert!(em(0.1) < 10.0, "EM at 0.1 t: {}", em(0.1));
    let mut batch = TracerBatch::new(m, 1000, 3);
    for _ in 0..400 {
        batch.step(2.5 * saw.small_t()).unwrap();
    }
    let peak = batch
        .acceleration(0)
        .iter()
        .fold(0.0f64, |s, a| s.max(a.abs()))
        / saw.sigma_a2().sqrt();
    assert!(peak < 10.0, "exact step at 2.5 t: peak {peak}");
}

// ---------------------------------------------------------------------------
// Item 9: sub-cycling.

/// With Hermite interpolation between tracer steps of 0.05 τ_η, the variance of
/// u_s sampled at 20 DEM steps per tracer step is within 0.5 % of the variance
/// at the tracer steps (same ensemble, so the comparison is precise), and within
/// 1 % of σ_u²; the interpolant hits the tracer states at both ends.
#[test]
fn subcycled_velocity_keeps_the_variance_between_tracer_steps() {
    let m = full_model();
    let n = 200_000;
    let h_tr = 0.05 * m.kolmogorov_time();
    let dt = h_tr / 20.0;
    let mut sc = SubcycledBatch::new(TracerBatch::new(m, n, 61), h_tr, 0.0).unwrap();
    let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let su2 = m.sigma_u2();
    let (mut dem, mut ends) = (Pool::default(), Pool::default());
    for j in 1..=60 {
        let time = j as f64 * dt;
        sc.advance_to(time, None).unwrap();
        let [x, y, z] = &mut out;
        sc.velocities_at(time, [x, y, z]).unwrap();
        for o in &out {
            dem.add(o, su2.sqrt());
        }
        if j % 20 == 0 {
            // At the end of an interval the interpolant is the tracer state itself.
            for (c, o) in out.iter().enumerate() {
                assert_eq!(
                    o.as_slice(),
                    sc.batch().velocity(c),
                    "interval end, component {c}"
                );
                ends.add(o, su2.sqrt());
            }
        }
    }
    let ratio = dem.var() / ends.var();
    assert!(
        (ratio - 1.0).abs() < 0.005,
        "var at DEM steps / var at tracer steps = {ratio}"
    );
    assert!(
        (dem.var() - 1.0).abs() < 0.01,
        "var at DEM steps / sigma_u^2 = {}",
        dem.var()
    );
}
