//! Special functions, all in log space where they could under- or overflow.

/// Bernoulli numbers B_2, B_4, ..., B_14 divided by (2j)!.
const BERN_OVER_FACT: [f64; 7] = [
    1.0 / 12.0,                   // B2/2!  = (1/6)/2
    -1.0 / 720.0,                 // B4/4!  = (-1/30)/24
    1.0 / 30_240.0,               // B6/6!  = (1/42)/720
    -1.0 / 1_209_600.0,           // B8/8!  = (-1/30)/40320
    1.0 / 47_900_160.0,           // B10/10! = (5/66)/3628800
    -691.0 / 1_307_674_368_000.0, // B12/12! = (-691/2730)/479001600
    1.0 / 74_724_249_600.0,       // B14/14! = (7/6)/87178291200
];

/// `expm1(x) / x`, equal to 1 at 0.
pub(crate) fn expm1_over_x(x: f64) -> f64 {
    if x.abs() < 1e-5 {
        1.0 + x * (0.5 + x / 6.0)
    } else {
        x.exp_m1() / x
    }
}

/// Natural log of `sum_{k=a}^{b} k^(-s)` for an integer `a >= 1` and
/// `b = None` (infinity, requires `s > 1`) or `Some(b)` with `b >= a`.
///
/// Euler–Maclaurin summation with explicit head terms, every term scaled
/// by `a^s`, so that the result never under- or overflows (this is the
/// log Hurwitz zeta `ln ζ(s, a)` when `b` is `None`). Relative accuracy is
/// about 1e-14. The number of head terms and of correction terms is fixed
/// for a given `s`, so the result is smooth in `s` (finite differences in
/// `s` are meaningful).
pub(crate) fn ln_power_sum(s: f64, a: f64, b: Option<f64>) -> f64 {
    let head_n = (10.0_f64.max(s.abs().ceil() + 2.0)).min(64.0);
    let ln_a = a.ln();
    // Direct sum when the range is short.
    if let Some(b) = b {
        let count = b - a + 1.0;
        if count <= head_n + 1.0 {
            let mut sum = 0.0;
            let mut k = 0.0;
            while k < count {
                sum += (-s * (k / a).ln_1p()).exp();
                k += 1.0;
            }
            return -s * ln_a + sum.ln();
        }
    }
    let mut head = 0.0;
    let mut k = 0.0;
    while k < head_n {
        head += (-s * (k / a).ln_1p()).exp();
        k += 1.0;
    }
    let big_a = a + head_n;
    // Scale of f(A) relative to f(a) = a^-s.
    let scale_a = (-s * (head_n / a).ln_1p()).exp();
    // Tail at A in units of f(A): the integral, f(A)/2 and the
    // Bernoulli corrections -B_{2j}/(2j)! f^{(2j-1)}(A).
    let mut corr_a = 0.0;
    let mut poch = s; // s (s+1) ... (s+2j-2)
    let inv_a = 1.0 / big_a;
    let mut pow_a = inv_a; // A^{-(2j-1)}
    for (j, c) in BERN_OVER_FACT.iter().enumerate() {
        corr_a += c * poch * pow_a;
        let m = (2 * j + 1) as f64; // next: multiply by (s+2j-1)(s+2j)
        poch *= (s + m) * (s + m + 1.0);
        pow_a *= inv_a * inv_a;
    }
    let bracket = match b {
        None => {
            let integral = big_a / (s - 1.0);
            head + scale_a * (integral + 0.5 + corr_a)
        }
        Some(b) => {
            let l = (b / big_a).ln();
            let integral = big_a * l * expm1_over_x((1.0 - s) * l);
            let r = (-s * l).exp(); // f(B)/f(A)
            let mut corr_b = 0.0;
            let mut poch = s;
            let inv_b = 1.0 / b;
            let mut pow_b = inv_b;
            for (j, c) in BERN_OVER_FACT.iter().enumerate() {
                corr_b += c * poch * pow_b;
                let m = (2 * j + 1) as f64;
                poch *= (s + m) * (s + m + 1.0);
                pow_b *= inv_b * inv_b;
            }
            head + scale_a * (integral + 0.5 + corr_a + r * (0.5 - corr_b))
        }
    };
    -s * ln_a + bracket.ln()
}

/// Complementary error function, relative accuracy ~1e-15.
pub(crate) fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 2.0 {
        1.0 - erf_series(x)
    } else {
        ln_erfc_cf(x).exp()
    }
}

/// `ln erfc(x)`, accurate far into the tail.
pub(crate) fn ln_erfc(x: f64) -> f64 {
    if x < 2.0 { erfc(x).ln() } else { ln_erfc_cf(x) }
}

fn erf_series(x: f64) -> f64 {
    // erf x = 2/sqrt(pi) * exp(-x^2) * sum_{n>=0} 2^n x^(2n+1) / (1*3*...*(2n+1))
    let x2 = x * x;
    let mut term = x;
    let mut sum = x;
    let mut n = 0.0;
    while term.abs() > 1e-17 * sum.abs() {
        n += 1.0;
        term *= 2.0 * x2 / (2.0 * n + 1.0);
        sum += term;
    }
    std::f64::consts::FRAC_2_SQRT_PI * (-x2).exp() * sum
}

/// ln erfc(x) for x >= 2 by the Lentz continued fraction
/// erfc x = exp(-x^2)/sqrt(pi) * 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + ...)))).
fn ln_erfc_cf(x: f64) -> f64 {
    let tiny = 1e-300;
    let mut f = x;
    let mut c = x;
    let mut d = 0.0;
    let mut k = 1.0;
    for _ in 0..500 {
        let a = k * 0.5;
        d = x + a * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = x + a / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let delta = c * d;
        f *= delta;
        k += 1.0;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    -x * x - 0.5 * std::f64::consts::PI.ln() - f.ln()
}

/// Standard normal survival function `ln P(Z > z)`.
pub(crate) fn ln_norm_sf(z: f64) -> f64 {
    ln_erfc(z / std::f64::consts::SQRT_2) - std::f64::consts::LN_2
}

/// Two-sided normal p-value `P(|Z| > |r|)`.
pub(crate) fn two_sided_normal_p(r: f64) -> f64 {
    erfc(r.abs() / std::f64::consts::SQRT_2)
}

/// Chi-square (1 degree of freedom) survival function at `x >= 0`.
pub(crate) fn chi2_1_sf(x: f64) -> f64 {
    erfc((x.max(0.0) * 0.5).sqrt())
}

/// 16-point Gauss–Legendre nodes and weights on [-1, 1] (positive half).
pub(crate) const GL16_X: [f64; 8] = [
    0.095_012_509_837_637_44,
    0.281_603_550_779_258_9,
    0.458_016_777_657_227_4,
    0.617_876_244_402_643_8,
    0.755_404_408_355_003,
    0.865_631_202_387_831_8,
    0.944_575_023_073_232_6,
    0.989_400_934_991_649_9,
];
pub(crate) const GL16_W: [f64; 8] = [
    0.189_450_610_455_068_5,
    0.182_603_415_044_923_6,
    0.169_156_519_395_002_5,
    0.149_595_988_816_576_7,
    0.124_628_971_255_533_9,
    0.095_158_511_682_492_78,
    0.062_253_523_938_647_89,
    0.027_152_459_411_754_09,
];

/// `ln ∫_0^∞ exp((1-α) u - c (e^u - 1)) du` for `c > 0`: the normaliser of
/// the power law with exponential cutoff after the substitution
/// `x = xmin e^u` (times `xmin^(1-α) e^(-λ xmin)`).
pub(crate) fn ln_cutoff_integral(alpha: f64, c: f64) -> f64 {
    let g = |u: f64| (1.0 - alpha) * u - c * u.exp_m1();
    // Peak of the exponent.
    let u_star = if alpha < 1.0 {
        ((1.0 - alpha) / c).ln().max(0.0)
    } else {
        0.0
    };
    let g_max = g(u_star);
    // Upper end: where the exponent is 45 below its peak.
    let mut u_end = u_star + 1.0;
    while g(u_end) > g_max - 45.0 {
        u_end += (u_end - u_star).max(1.0);
    }
    // Lower end: 0, or (for α < 1) the peak minus the width where it decays.
    let mut total = 0.0;
    let panels = 200usize;
    for (lo, hi) in [(0.0, u_star), (u_star, u_end)] {
        if hi <= lo {
            continue;
        }
        let w = (hi - lo) / panels as f64;
        for p in 0..panels {
            let mid = lo + (p as f64 + 0.5) * w;
            let half = 0.5 * w;
            for (x, wt) in GL16_X.iter().zip(GL16_W.iter()) {
                total += wt
                    * half
                    * ((g(mid - half * x) - g_max).exp() + (g(mid + half * x) - g_max).exp());
            }
        }
    }
    g_max + total.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_power_sum_matches_riemann_zeta_values() {
        // ζ(2) = π²/6, ζ(4) = π⁴/90, ζ(3) = 1.2020569031595942.
        let pi = std::f64::consts::PI;
        assert!((ln_power_sum(2.0, 1.0, None) - (pi * pi / 6.0).ln()).abs() < 1e-14);
        assert!((ln_power_sum(4.0, 1.0, None) - (pi.powi(4) / 90.0).ln()).abs() < 1e-14);
        assert!((ln_power_sum(3.0, 1.0, None) - 1.202_056_903_159_594_2_f64.ln()).abs() < 1e-14);
        // Hurwitz: ζ(2, 3) = π²/6 - 1 - 1/4.
        assert!((ln_power_sum(2.0, 3.0, None) - (pi * pi / 6.0 - 1.25).ln()).abs() < 1e-14);
    }

    #[test]
    fn ln_power_sum_finite_range_matches_direct_sum() {
        for &s in &[-1.5, 0.0, 0.5, 1.0, 1.0 + 1e-9, 2.5, 7.0] {
            for &(a, b) in &[(1.0, 100.0), (5.0, 1000.0), (17.0, 40.0), (3.0, 5.0)] {
                let mut direct = 0.0_f64;
                let mut k: f64 = a;
                while k <= b {
                    direct += k.powf(-s);
                    k += 1.0;
                }
                let got = ln_power_sum(s, a, Some(b));
                assert!(
                    (got - direct.ln()).abs() < 1e-12,
                    "s={s} a={a} b={b}: {got} vs {}",
                    direct.ln()
                );
            }
        }
    }

    #[test]
    fn ln_power_sum_does_not_underflow_at_huge_xmin() {
        // ζ(3, 1e200) ~ a^{-2}/2: ln = -2 ln a - ln 2.
        let a = 1e200_f64;
        let got = ln_power_sum(3.0, a, None);
        let want = -2.0 * a.ln() - std::f64::consts::LN_2;
        assert!(got.is_finite());
        assert!((got - want).abs() < 1e-10 * want.abs());
    }

    #[test]
    fn erfc_matches_reference_values() {
        // erfc(0.5), erfc(1), erfc(3), erfc(10) from standard tables.
        assert!((erfc(0.5) - 0.479_500_122_186_953_5).abs() < 1e-15);
        assert!((erfc(1.0) - 0.157_299_207_050_285_13).abs() < 1e-15);
        assert!((erfc(3.0) / 2.209_049_699_858_544e-5 - 1.0).abs() < 1e-13);
        assert!((erfc(10.0) / 2.088_487_583_762_545e-45 - 1.0).abs() < 1e-13);
        assert!((erfc(-1.0) - 1.842_700_792_949_715).abs() < 1e-15);
        assert!(ln_erfc(40.0).is_finite());
    }

    #[test]
    fn cutoff_integral_matches_closed_forms() {
        // α = 0: ∫ exp(u - c(e^u - 1)) du = ∫_1^∞ e^{-c(v-1)} dv = 1/c.
        for &c in &[1e-6, 0.01, 1.0, 50.0] {
            assert!(
                (ln_cutoff_integral(0.0, c) - (1.0 / c).ln()).abs() < 1e-10,
                "c={c}"
            );
        }
        // α = 1: ∫_1^∞ e^{-c(v-1)}/v dv = e^c E1(c); E1(1) = 0.21938393439552029.
        let want = (1.0_f64.exp() * 0.219_383_934_395_520_3).ln();
        assert!((ln_cutoff_integral(1.0, 1.0) - want).abs() < 1e-10);
        // α = 2, c -> 0: ∫_1^∞ v^-2 dv = 1.
        assert!(ln_cutoff_integral(2.0, 1e-12).abs() < 1e-8);
    }
}
