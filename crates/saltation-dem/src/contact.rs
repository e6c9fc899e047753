//! Contact laws.

use glam::DVec3;

use crate::DemError;
use crate::lanes::{ContactLanes, F, ForceLanes, LANES};
use crate::particles::positive;

/// Kinematics of one contact, as seen from particle `i` (normal from `j` to `i`,
/// or from the wall into the particle).
#[derive(Debug, Clone, Copy)]
pub struct ContactKinematics {
    /// Overlap `r_i + r_j − |x_i − x_j|` (> 0).
    pub overlap: f64,
    /// Unit normal from `j` to `i`.
    pub normal: DVec3,
    /// Normal relative speed `(v_i,c − v_j,c) · n` (negative while approaching).
    pub normal_speed: f64,
    /// Tangential relative velocity of the contact points.
    pub tangential_velocity: DVec3,
    /// Time step.
    pub dt: f64,
}

/// A contact law: normal and tangential force of one contact, updating the
/// contact's tangential history (accumulated tangential spring displacement).
///
/// The engine is generic over the law, so the call is inlined in the pair loop.
pub trait ContactLaw: Send + Sync + Clone + std::fmt::Debug {
    /// Per-pair constants, computed once per pair-list build (e.g. the damping
    /// coefficient from the pair's effective mass).
    type PairConstants: Copy + Default + Send + Sync + std::fmt::Debug;

    /// Constants of a pair with effective mass `m_i m_j / (m_i + m_j)` and effective
    /// radius `r_i r_j / (r_i + r_j)` (for a wall: `m_i` and `r_i`).
    fn pair_constants(&self, effective_mass: f64, effective_radius: f64) -> Self::PairConstants;

    /// Returns `(F_n, F_t)`: the scalar normal force (≥ 0, along the normal
    /// towards `i`) and the tangential force vector on `i`, and updates
    /// `history` (which is zero for a fresh contact).
    fn force(
        &self,
        c: &ContactKinematics,
        k: &Self::PairConstants,
        history: &mut DVec3,
    ) -> (f64, DVec3);

    /// [`force`](Self::force) for a batch of [`LANES`] contacts (the engine's
    /// dense pair loop). Lanes with `c.active[l] == false` must leave
    /// `history[l]` alone; their outputs are ignored. Each active lane must give
    /// exactly (bit for bit) what `force` gives for it, so that results do not
    /// depend on how pairs are batched. The default calls `force` lane by lane;
    /// [`LinearSpringDashpot`] overrides it with SIMD arithmetic.
    #[inline(always)]
    fn force_lanes(
        &self,
        c: &ContactLanes,
        k: &[Self::PairConstants; LANES],
        history: &mut [DVec3; LANES],
    ) -> ForceLanes {
        let mut out = ForceLanes::default();
        for l in 0..LANES {
            if c.active[l] {
                let (f, t) = self.force(&c.lane(l), &k[l], &mut history[l]);
                out.normal[l] = f;
                out.tangential[0][l] = t.x;
                out.tangential[1][l] = t.y;
                out.tangential[2][l] = t.z;
            }
        }
        out
    }

    /// Duration of a binary normal collision of two bodies of effective mass
    /// `effective_mass` and effective radius `effective_radius` at impact speed
    /// `impact_speed` (the linear law ignores the speed and radius).
    fn contact_time(&self, effective_mass: f64, effective_radius: f64, impact_speed: f64) -> f64;

    /// Elastic energy of the normal spring at overlap `overlap`.
    fn normal_energy(&self, overlap: f64, effective_radius: f64) -> f64;
}

/// Linear spring–dashpot in the normal direction with the damping set per pair
/// from a target restitution coefficient, and a Cundall–Strack tangential
/// spring with a Coulomb cap (saltation_physics.md §3).
///
/// `γn = −2 ln(e) √(m_eff k_n) / √(π² + ln² e)`, normal force
/// `F_n = max(0, k_n δ − γn v_n)`. Tangential: the history `ξ` is projected onto
/// the current tangent plane, incremented by `v_t dt`;
/// `F_t = −k_t ξ − γt v_t`, capped at `μ F_n`, in which case `ξ` is reset to
/// the capped spring (`ξ = −(F_t + γt v_t)/k_t`, computed as a product with `1/k_t`).
///
/// ```
/// use saltation_dem::{ContactLaw, LinearSpringDashpot};
/// let law = LinearSpringDashpot::new(500.0, 0.9, 0.5)?;
/// let m = 1.11e-8;
/// let tc = law.contact_time(0.5 * m, 5e-5, 1.0);
/// assert!((tc - 1.05e-5).abs() < 0.02e-5);
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearSpringDashpot {
    kn: f64,
    kt: f64,
    /// 1 / kt.
    inv_kt: f64,
    restitution: f64,
    friction: f64,
    /// γt / γn.
    tangential_damping_ratio: f64,
    gamma_coef: f64,
}

impl LinearSpringDashpot {
    /// Normal stiffness `kn` (N/m), restitution `e ∈ (0, 1]`, Coulomb friction `μ ≥ 0`;
    /// `kt = 2/7 kn` and no tangential dashpot.
    pub fn new(kn: f64, restitution: f64, friction: f64) -> Result<Self, DemError> {
        positive("kn", kn)?;
        if !(restitution > 0.0 && restitution <= 1.0) {
            return Err(DemError::InvalidParameter {
                name: "restitution",
                value: restitution,
                reason: "must lie in (0, 1]",
            });
        }
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(DemError::InvalidParameter {
                name: "friction",
                value: friction,
                reason: "must be finite and non-negative",
            });
        }
        let ln_e = restitution.ln();
        let gamma_coef =
            -2.0 * ln_e * kn.sqrt() / (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt();
        Ok(Self {
            kn,
            kt: 2.0 / 7.0 * kn,
            inv_kt: 1.0 / (2.0 / 7.0 * kn),
            restitution,
            friction,
            tangential_damping_ratio: 0.0,
            gamma_coef,
        })
    }

    /// Sets the tangential stiffness (default `2/7 kn`).
    pub fn with_tangential_stiffness(mut self, kt: f64) -> Result<Self, DemError> {
        positive("kt", kt)?;
        self.kt = kt;
        self.inv_kt = 1.0 / kt;
        Ok(self)
    }

    /// Sets a tangential dashpot `γt = ratio · γn` (default 0).
    pub fn with_tangential_damping_ratio(mut self, ratio: f64) -> Result<Self, DemError> {
        if !(ratio.is_finite() && ratio >= 0.0) {
            return Err(DemError::InvalidParameter {
                name: "tangential_damping_ratio",
                value: ratio,
                reason: "must be finite and non-negative",
            });
        }
        self.tangential_damping_ratio = ratio;
        Ok(self)
    }

    /// Normal stiffness.
    pub fn kn(&self) -> f64 {
        self.kn
    }
    /// Tangential stiffness.
    pub fn kt(&self) -> f64 {
        self.kt
    }
    /// Target restitution coefficient.
    pub fn restitution(&self) -> f64 {
        self.restitution
    }
    /// Coulomb friction coefficient.
    pub fn friction(&self) -> f64 {
        self.friction
    }
    /// Normal damping coefficient for effective mass `meff`.
    pub fn normal_damping(&self, meff: f64) -> f64 {
        self.gamma_coef * meff.sqrt()
    }
}

impl ContactLaw for LinearSpringDashpot {
    /// The normal damping coefficient γn of the pair.
    type PairConstants = f64;

    fn pair_constants(&self, effective_mass: f64, _effective_radius: f64) -> f64 {
        self.normal_damping(effective_mass)
    }

    #[inline(always)]
    fn force(&self, c: &ContactKinematics, gn: &f64, history: &mut DVec3) -> (f64, DVec3) {
        let gn = *gn;
        let fn_mag = (self.kn * c.overlap - gn * c.normal_speed).max(0.0);
        // Project the history onto the current tangent plane (as LAMMPS'
        // gran/hooke/history does; the length is not restored).
        let n = c.normal;
        let mut xi = *history;
        xi -= n * n.dot(xi);
        xi += c.tangential_velocity * c.dt;
        let gt = self.tangential_damping_ratio * gn;
        let mut ft = -self.kt * xi;
        if self.tangential_damping_ratio > 0.0 {
            ft -= gt * c.tangential_velocity;
        }
        let cap = self.friction * fn_mag;
        let ft2 = ft.length_squared();
        if ft2 > cap * cap {
            if ft2 > 0.0 {
                ft *= cap / ft2.sqrt();
            }
            xi = -(ft + gt * c.tangential_velocity) * self.inv_kt;
        }
        *history = xi;
        (fn_mag, ft)
    }

    /// The same arithmetic as [`force`](ContactLaw::force), [`LANES`] lanes at a time.
    #[inline(always)]
    fn force_lanes(
        &self,
        c: &ContactLanes,
        k: &[f64; LANES],
        history: &mut [DVec3; LANES],
    ) -> ForceLanes {
        use crate::lanes::V3;
        let gn = F::new(*k);
        let fn_mag = (F::splat(self.kn) * F::new(c.overlap) - gn * F::new(c.normal_speed))
            .max(F::splat(0.0));
        let n = V3::new(c.normal);
        let vt = V3::new(c.tangential_velocity);
        let mut xi = V3::from_dvec3s(history);
        xi = xi.sub(n.scale(n.dot(xi)));
        xi = xi.add(vt.scale(F::splat(c.dt)));
        let gt = F::splat(self.tangential_damping_ratio) * gn;
        let mut ft = xi.scale(F::splat(-self.kt));
        if self.tangential_damping_ratio > 0.0 {
            ft = ft.sub(vt.scale(gt));
        }
        let cap = F::splat(self.friction) * fn_mag;
        let ft2 = ft.dot(ft);
        let slide = ft2.simd_gt(cap * cap);
        let active_bits = c
            .active
            .iter()
            .enumerate()
            .fold(0, |b, (l, a)| b | (u32::from(*a) << l));
        // A quarter of the contacts of a settled bed slide, in more than half the
        // batches: computing the capped values always is cheaper than the
        // unpredictable branch. Sliding lanes have ft2 > cap² ≥ 0, so the
        // scalar `ft2 > 0` test holds there; the other lanes' values (possibly
        // 0/0) are not selected.
        let fs = ft.scale(cap / ft2.sqrt());
        let xs = fs.add(vt.scale(gt)).neg().scale(F::splat(self.inv_kt));
        ft = V3::select(slide, fs, ft);
        xi = V3::select(slide, xs, xi);
        if active_bits == (1 << LANES) - 1 {
            *history = std::array::from_fn(|l| xi.lane(l));
        } else {
            for (l, h) in history.iter_mut().enumerate() {
                if c.active[l] {
                    *h = xi.lane(l);
                }
            }
        }
        ForceLanes {
            normal: fn_mag.to_array(),
            tangential: ft.to_arrays(),
        }
    }

    fn contact_time(&self, effective_mass: f64, _effective_radius: f64, _impact_speed: f64) -> f64 {
        let gn = self.normal_damping(effective_mass);
        let w2 = self.kn / effective_mass - (gn / (2.0 * effective_mass)).powi(2);
        std::f64::consts::PI / w2.sqrt()
    }

    fn normal_energy(&self, overlap: f64, _effective_radius: f64) -> f64 {
        0.5 * self.kn * overlap * overlap
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_restitution_is_a_typed_error() {
        assert!(LinearSpringDashpot::new(1.0, 0.0, 0.5).is_err());
        assert!(LinearSpringDashpot::new(1.0, 1.5, 0.5).is_err());
        assert!(LinearSpringDashpot::new(-1.0, 0.9, 0.5).is_err());
        assert!(LinearSpringDashpot::new(1.0, 0.9, f64::NAN).is_err());
    }

    #[test]
    fn tangential_force_never_exceeds_coulomb_cap() {
        let law = LinearSpringDashpot::new(1e4, 0.9, 0.5).unwrap();
        let mut h = DVec3::ZERO;
        let c = ContactKinematics {
            overlap: 1e-6,
            normal: DVec3::Y,
            normal_speed: 0.0,
            tangential_velocity: DVec3::new(10.0, 0.0, 0.0),
            dt: 1e-6,
        };
        let gn = law.pair_constants(1e-8, 1e-4);
        for _ in 0..100 {
            let (fnm, ft) = law.force(&c, &gn, &mut h);
            assert!(ft.length() <= 0.5 * fnm * (1.0 + 1e-12));
        }
        // After sliding the spring holds exactly the capped force.
        assert!((law.kt() * h.length() - 0.5 * 1e4 * 1e-6).abs() < 1e-12);
    }
}

/// Per-pair constants of [`HertzMindlin`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HertzPair {
    /// `√R*` (m^½).
    sqrt_r: f64,
    /// `√m*` (kg^½).
    sqrt_m: f64,
}

/// Hertz normal force with Mindlin (no-slip) tangential stiffness and the
/// Tsuji-type damping that gives a velocity-independent restitution (the
/// LIGGGHTS/LAMMPS `hertz/history` form), with a Coulomb cap.
///
/// `F_n = (4/3) E* √R* δ^{3/2} − γ_n v_n` (clipped at 0), `S_n = 2 E* √(R* δ)`,
/// `S_t = 8 G* √(R* δ)`, `γ_{n,t} = −2 √(5/6) β √(S_{n,t} m*)`,
/// `β = ln e / √(ln² e + π²)`. The tangential history is handled as in
/// [`LinearSpringDashpot`] with the current `S_t` as stiffness. Identical
/// grains: `E* = E / (2 (1 − ν²))`, `G* = E / (4 (2 − ν)(1 + ν))`; walls use
/// the same values (`R* = r`, `m* = m`).
///
/// ```
/// use saltation_dem::{ContactLaw, HertzMindlin};
/// let law = HertzMindlin::new(1e8, 0.25, 0.9, 0.5)?;
/// let tc = law.contact_time(5.5e-9, 5e-5, 1.0);
/// assert!(tc > 1e-7 && tc < 1e-5);
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzMindlin {
    e_star: f64,
    g_star: f64,
    restitution: f64,
    friction: f64,
    beta: f64,
}

impl HertzMindlin {
    /// Young's modulus `E` (Pa), Poisson ratio `ν ∈ (−1, 0.5)`, restitution `e ∈ (0, 1]`, friction `μ ≥ 0`.
    pub fn new(
        youngs_modulus: f64,
        poisson: f64,
        restitution: f64,
        friction: f64,
    ) -> Result<Self, DemError> {
        positive("youngs_modulus", youngs_modulus)?;
        if !(poisson > -1.0 && poisson < 0.5) {
            return Err(DemError::InvalidParameter {
                name: "poisson",
                value: poisson,
                reason: "must lie in (-1, 0.5)",
            });
        }
        // Reuse the linear law's checks of e and μ.
        LinearSpringDashpot::new(1.0, restitution, friction)?;
        let ln_e = restitution.ln();
        Ok(Self {
            e_star: youngs_modulus / (2.0 * (1.0 - poisson * poisson)),
            g_star: youngs_modulus / (4.0 * (2.0 - poisson) * (1.0 + poisson)),
            restitution,
            friction,
            beta: ln_e / (ln_e * ln_e + std::f64::consts::PI.powi(2)).sqrt(),
        })
    }
    /// Effective Young's modulus `E*` of a grain pair.
    pub fn effective_modulus(&self) -> f64 {
        self.e_star
    }
    /// Target restitution coefficient.
    pub fn restitution(&self) -> f64 {
        self.restitution
    }
}

impl ContactLaw for HertzMindlin {
    type PairConstants = HertzPair;

    fn pair_constants(&self, effective_mass: f64, effective_radius: f64) -> HertzPair {
        HertzPair {
            sqrt_r: effective_radius.sqrt(),
            sqrt_m: effective_mass.sqrt(),
        }
    }

    #[inline(always)]
    fn force(&self, c: &ContactKinematics, k: &HertzPair, history: &mut DVec3) -> (f64, DVec3) {
        let sd = c.overlap.sqrt();
        let a = k.sqrt_r * sd; // √(R* δ)
        let sn = 2.0 * self.e_star * a;
        let st = 8.0 * self.g_star * a;
        let damp = -2.0 * (5.0f64 / 6.0).sqrt() * self.beta * k.sqrt_m;
        let gn = damp * sn.sqrt();
        let gt = damp * st.sqrt();
        let fn_mag = (2.0 / 3.0 * sn * c.overlap - gn * c.normal_speed).max(0.0);
        let n = c.normal;
        let mut xi = *history;
        xi -= n * n.dot(xi);
        xi += c.tangential_velocity * c.dt;
        let mut ft = -st * xi - gt * c.tangential_velocity;
        let cap = self.friction * fn_mag;
        let ft2 = ft.length_squared();
        if ft2 > cap * cap {
            if ft2 > 0.0 {
                ft *= cap / ft2.sqrt();
            }
            xi = -(ft + gt * c.tangential_velocity) / st;
        }
        *history = xi;
        (fn_mag, ft)
    }

    /// Elastic Hertz estimate `2.868 (m*² / (R* E*² v))^{1/5}` at impact speed `v`
    /// (`E*` in `F = (4/3) E* √R* δ^{3/2}`).
    fn contact_time(&self, effective_mass: f64, effective_radius: f64, impact_speed: f64) -> f64 {
        2.868
            * (effective_mass * effective_mass
                / (effective_radius * self.e_star * self.e_star * impact_speed))
                .powf(0.2)
    }

    fn normal_energy(&self, overlap: f64, effective_radius: f64) -> f64 {
        8.0 / 15.0 * self.e_star * effective_radius.sqrt() * overlap.powf(2.5)
    }
}
