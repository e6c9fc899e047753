//! Exact time: rational seconds and integer ticks.

use std::fmt;
use std::str::FromStr;

use crate::BurstError;

/// A non-negative rational number `num / den`, always reduced; used for
/// seconds (time bases, gaps, minimum durations) so that "more than 3 s" is
/// decided exactly.
///
/// ```
/// use saltation_bursts::Rational;
/// let dt = Rational::new(1001, 30000).unwrap(); // 29.97 fps
/// assert_eq!(dt, "1001/30000".parse().unwrap());
/// // A decimal f64 is read as the decimal it prints as: 0.29 is 29/100.
/// assert_eq!(Rational::from_decimal_f64(0.29).unwrap(), Rational::new(29, 100).unwrap());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rational {
    num: u64,
    den: u64,
}

fn gcd(mut a: u128, mut b: u128) -> u128 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl Rational {
    /// Zero.
    pub const ZERO: Rational = Rational { num: 0, den: 1 };

    /// `num / den`, reduced. Errors if `den == 0`.
    pub fn new(num: u64, den: u64) -> Result<Rational, BurstError> {
        Self::from_u128(u128::from(num), u128::from(den), "rational")
    }

    /// An integer number.
    pub fn integer(n: u64) -> Rational {
        Rational { num: n, den: 1 }
    }

    fn from_u128(num: u128, den: u128, text: &str) -> Result<Rational, BurstError> {
        if den == 0 {
            return Err(BurstError::BadNumber {
                text: text.to_owned(),
                why: "zero denominator",
            });
        }
        let g = gcd(num, den).max(1);
        let (n, d) = (num / g, den / g);
        match (u64::try_from(n), u64::try_from(d)) {
            (Ok(num), Ok(den)) => Ok(Rational { num, den }),
            _ => Err(BurstError::BadNumber {
                text: text.to_owned(),
                why: "does not fit a 64-bit rational",
            }),
        }
    }

    /// The decimal that `x` prints as (Rust's shortest round-trip form), as
    /// an exact rational: `0.29` gives 29/100, not the binary value
    /// 0.28999999999999998. Errors for negative or non-finite `x`.
    pub fn from_decimal_f64(x: f64) -> Result<Rational, BurstError> {
        if !x.is_finite() || x < 0.0 {
            return Err(BurstError::BadNumber {
                text: x.to_string(),
                why: "must be finite and non-negative",
            });
        }
        format!("{x}").parse()
    }

    /// Numerator.
    pub fn num(self) -> u64 {
        self.num
    }

    /// Denominator.
    pub fn den(self) -> u64 {
        self.den
    }

    /// Whether this is zero.
    pub fn is_zero(self) -> bool {
        self.num == 0
    }

    /// The nearest `f64`.
    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    /// `ticks × self` in seconds (this rational being seconds per tick),
    /// computed as one rounding of the exact product.
    pub fn seconds(self, ticks: i64) -> f64 {
        let p = i128::from(ticks) * i128::from(self.num);
        p as f64 / self.den as f64
    }

    /// `self / tick` (both in seconds) as an exact ratio `(num, den)` of
    /// 128-bit integers.
    fn ratio_to(self, tick: Rational) -> (u128, u128) {
        (
            u128::from(self.num) * u128::from(tick.den),
            u128::from(self.den) * u128::from(tick.num),
        )
    }

    /// `floor(self / tick)`, saturating at `i64::MAX`.
    pub(crate) fn floor_ticks(self, tick: Rational) -> i64 {
        let (n, d) = self.ratio_to(tick);
        i64::try_from(n / d).unwrap_or(i64::MAX)
    }

    /// `ceil(self / tick)`, saturating at `i64::MAX`.
    pub(crate) fn ceil_ticks(self, tick: Rational) -> i64 {
        let (n, d) = self.ratio_to(tick);
        i64::try_from(n.div_ceil(d)).unwrap_or(i64::MAX)
    }
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{}/{}", self.num, self.den)
        }
    }
}

impl FromStr for Rational {
    type Err = BurstError;

    /// Parses `a/b` (integers) or a plain decimal such as `3`, `0.29` or
    /// `0.0333`; no sign, no exponent.
    fn from_str(s: &str) -> Result<Rational, BurstError> {
        let t = s.trim();
        let bad = |why| BurstError::BadNumber {
            text: s.to_owned(),
            why,
        };
        let digits = |p: &str| -> Result<u128, BurstError> {
            if p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()) {
                return Err(bad("expected digits"));
            }
            p.parse::<u128>().map_err(|_| bad("too many digits"))
        };
        if let Some((a, b)) = t.split_once('/') {
            return Self::from_u128(digits(a.trim())?, digits(b.trim())?, s);
        }
        let (int, frac) = t.split_once('.').unwrap_or((t, ""));
        let int = if int.is_empty() && !frac.is_empty() {
            0
        } else {
            digits(int)?
        };
        if frac.len() > 30 {
            return Err(bad("too many decimals"));
        }
        let den = 10u128.pow(frac.len() as u32);
        let f = if frac.is_empty() { 0 } else { digits(frac)? };
        let num = int
            .checked_mul(den)
            .and_then(|v| v.checked_add(f))
            .ok_or_else(|| bad("too large"))?;
        Self::from_u128(num, den, s)
    }
}
