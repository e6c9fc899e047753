//! Drag laws on a sphere, the drag force and the terminal settling speed.

use crate::error::{WindError, positive};

/// Air properties.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Air {
    /// Density ρa (kg/m³). Default 1.174 (the seed).
    pub density: f64,
    /// Dynamic viscosity μa (Pa·s). Default 1.87e-5 (the lineage code).
    pub viscosity: f64,
}

impl Default for Air {
    fn default() -> Self {
        Self {
            density: 1.174,
            viscosity: 1.87e-5,
        }
    }
}

impl Air {
    /// Checks that both properties are positive and finite.
    pub fn validate(&self) -> Result<(), WindError> {
        positive("air density", self.density)?;
        positive("air viscosity", self.viscosity)?;
        Ok(())
    }
}

/// A drag law Cd(Re) for a sphere.
///
/// Implementors give **Cd·Re**, which is finite at Re = 0 (the law's Stokes coefficient), so
/// the drag force `(π/8) μ d (Cd·Re) u_r` never divides by zero. Called once per grain per
/// step: keep it branch-light and allocation-free. Use it through a generic parameter (as
/// [`drag_force`] does) rather than `dyn`, so it inlines into the caller's loop.
///
/// ```
/// use saltation_wind::{Cheng, DragLaw};
/// assert!((Cheng.cd_re(0.0) - 32.0).abs() < 1e-12); // Stokes limit of natural sand
/// assert!((Cheng.cd(1e12) - 1.0).abs() < 1e-3);      // constant Cd at large Re
/// ```
pub trait DragLaw: Send + Sync {
    /// Cd·Re at particle Reynolds number `re` ≥ 0.
    fn cd_re(&self, re: f64) -> f64;

    /// Cd at `re` > 0 (infinite at 0).
    fn cd(&self, re: f64) -> f64 {
        self.cd_re(re) / re
    }
}

/// Cheng (1997), natural sand: Cd = ((32/Re)^(2/3) + 1)^(3/2). The default law.
///
/// Stokes limit Cd → 32/Re, Newton limit Cd → 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Cheng;

impl DragLaw for Cheng {
    #[inline]
    fn cd_re(&self, re: f64) -> f64 {
        // Re · ((32/Re)^(2/3) + 1)^(3/2) = (32^(2/3) + Re^(2/3))^(3/2)
        const C: f64 = 10.079_368_399_158_986; // 32^(2/3)
        let c = re.cbrt();
        let s = C + c * c;
        s * s.sqrt()
    }
}

/// Schiller & Naumann (1933): Cd = 24/Re (1 + 0.15 Re^0.687) below Re = 1000, 0.44 above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SchillerNaumann;

impl DragLaw for SchillerNaumann {
    #[inline]
    fn cd_re(&self, re: f64) -> f64 {
        if re < 1000.0 {
            24.0 * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44 * re
        }
    }
}

/// The Dallavalle form Cd = (a + b/√Re)², i.e. Cd·Re = (a√Re + b)².
///
/// [`Dallavalle::ORIGINAL`] is Dallavalle's (1948) a = 0.63, b = 4.8; [`Dallavalle::NATURAL_SAND`]
/// is the form used for natural sand after Jiménez & Madsen (2003) and in Durán-type DEM codes,
/// Cd = (√Cd∞ + √(24/Re))² with Cd∞ = 0.5 (a = √0.5, b = √24). Stokes limit b²/Re, Newton
/// limit a².
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Dallavalle {
    /// √Cd∞.
    pub a: f64,
    /// √(Stokes coefficient).
    pub b: f64,
}

impl Dallavalle {
    /// Dallavalle (1948): a = 0.63, b = 4.8.
    pub const ORIGINAL: Self = Self { a: 0.63, b: 4.8 };
    /// Cd = (√0.5 + √(24/Re))².
    pub const NATURAL_SAND: Self = Self {
        a: std::f64::consts::FRAC_1_SQRT_2,
        b: 4.898_979_485_566_356,
    };
}

impl Default for Dallavalle {
    fn default() -> Self {
        Self::NATURAL_SAND
    }
}

impl DragLaw for Dallavalle {
    #[inline]
    fn cd_re(&self, re: f64) -> f64 {
        let s = self.a * re.sqrt() + self.b;
        s * s
    }
}

/// Run-time choice among the built-in laws (a `match`, no virtual call).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DragModel {
    /// [`Cheng`] (default).
    #[default]
    Cheng,
    /// [`SchillerNaumann`].
    SchillerNaumann,
    /// [`Dallavalle`] with its two coefficients.
    Dallavalle(Dallavalle),
}

impl DragLaw for DragModel {
    #[inline]
    fn cd_re(&self, re: f64) -> f64 {
        match self {
            DragModel::Cheng => Cheng.cd_re(re),
            DragModel::SchillerNaumann => SchillerNaumann.cd_re(re),
            DragModel::Dallavalle(d) => d.cd_re(re),
        }
    }
}

/// Drag force (N) on a sphere of diameter `diameter` whose velocity relative to the air is
/// `-relative`, i.e. `relative` = u_air − v_grain:
/// F = (π/8) ρa d² Cd(Re) |u_r| u_r, Re = ρa |u_r| d / μa.
///
/// Inputs are not checked here (hot path); non-finite inputs give non-finite output.
///
/// ```
/// use saltation_wind::{drag_force, Air, Cheng};
/// let f = drag_force(&Cheng, &Air::default(), 200e-6, [1.0, 0.0, 0.0]);
/// assert!(f[0] > 0.0 && f[1] == 0.0);
/// ```
#[inline]
pub fn drag_force<L: DragLaw + ?Sized>(
    law: &L,
    air: &Air,
    diameter: f64,
    relative: [f64; 3],
) -> [f64; 3] {
    let speed =
        (relative[0] * relative[0] + relative[1] * relative[1] + relative[2] * relative[2]).sqrt();
    let re = air.density * speed * diameter / air.viscosity;
    let k = std::f64::consts::FRAC_PI_8 * air.viscosity * diameter * law.cd_re(re);
    [k * relative[0], k * relative[1], k * relative[2]]
}

/// Terminal settling speed (m/s, positive) of a sphere in still air: the speed at which drag
/// balances the submerged weight (ρs − ρa) g π d³/6.
///
/// Solved for Re from (Cd·Re)·Re = (4/3) ρa (ρs − ρa) g d³ / μa² by bracketing and bisection
/// to full double precision.
///
/// ```
/// use saltation_wind::{settling_speed, Air, Cheng};
/// let w = settling_speed(&Cheng, &Air::default(), 200e-6, 2650.0, 9.81)?;
/// assert!((w - 1.155).abs() < 0.005 * 1.155); // saltation_physics.md N2
/// # Ok::<(), saltation_wind::WindError>(())
/// ```
pub fn settling_speed<L: DragLaw + ?Sized>(
    law: &L,
    air: &Air,
    diameter: f64,
    grain_density: f64,
    gravity: f64,
) -> Result<f64, WindError> {
    air.validate()?;
    positive("grain diameter", diameter)?;
    positive("grain density", grain_density)?;
    positive("gravity", gravity)?;
    if grain_density <= air.density {
        return Err(WindError::GrainNotDenser {
            grain: grain_density,
            air: air.density,
        });
    }
    let target =
        4.0 / 3.0 * air.density * (grain_density - air.density) * gravity * diameter.powi(3)
            / (air.viscosity * air.viscosity);
    let f = |re: f64| law.cd_re(re) * re - target;
    let mut lo = 0.0_f64;
    let mut hi = 1.0_f64;
    let mut tries = 0;
    while f(hi) < 0.0 {
        lo = hi;
        hi *= 4.0;
        tries += 1;
        if tries > 600 || !hi.is_finite() {
            return Err(WindError::NoSettlingSpeed);
        }
    }
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let v = f(mid);
        if !v.is_finite() {
            return Err(WindError::NoSettlingSpeed);
        }
        if v < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let re = 0.5 * (lo + hi);
    Ok(re * air.viscosity / (air.density * diameter))
}
