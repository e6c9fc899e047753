//! Rolling resistance: the elastic–plastic spring–dashpot model ("type C") of
//! Ai, Chen, Rotter & Ooi (2011), Powder Technol. 206, 269–282.

use glam::DVec3;

use crate::DemError;
use crate::contact::ContactLaw;
use crate::lanes::{CHUNK, Kin, LANES, PairForce, PairLanes, Periodic, pair_chunk_near};

/// Elastic–plastic spring–dashpot rolling resistance (Ai et al. 2011, model C).
///
/// Per contact with unit normal `n` (from `j` to `i`) the rolling part of the
/// relative angular velocity is `ω_r = ω_rel − (ω_rel · n) n`, `ω_rel = ω_i − ω_j`
/// (a wall has `ω_j = 0`). A rolling spring `M_k` (the contact's rolling
/// history, kept in the tangent plane like the tangential spring) is
/// incremented by `−k_r ω_r dt` and capped at `M_max = μ_r R_eff F_n`; while it is
/// below the cap a viscous torque `M_d = −C_r ω_r` is added, at the cap it is
/// switched off (the model's `f = 0`). The torque on `i` is `M_k + M_d`, on `j` its
/// opposite (no force). Constants: `R_eff = r_i r_j / (r_i + r_j)` (`r_i` for a
/// wall), `k_r = k_t R_eff²` with `k_t` the stiffness given here (Iwashita & Oda
/// 1998; Ai et al. use it too), `C_r = η_r · 2 √(I_r k_r)` with
/// `1/I_r = 1/(I_i + m_i r_i²) + 1/(I_j + m_j r_j²)` (one term for a wall).
///
/// A sphere rolling on a plane at full mobilisation decelerates at
/// `(5/7) μ_r g` and then comes to rest without the sign-flipping torque of a
/// constant-torque (type A) model. Off by default; switched on with
/// [`Simulation::set_rolling_resistance`](crate::Simulation::set_rolling_resistance).
///
/// ```
/// use saltation_dem::RollingResistance;
/// let rr = RollingResistance::new(2.0 / 7.0 * 1e4, 0.1, 0.3)?;
/// assert_eq!(rr.friction(), 0.1);
/// assert!(RollingResistance::new(1.0, -0.1, 0.3).is_err());
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingResistance {
    stiffness: f64,
    friction: f64,
    damping_ratio: f64,
}

/// Per-contact constants of [`RollingResistance`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct RollConst {
    /// Rolling stiffness k_r (N m).
    pub kr: f64,
    /// Rolling damping C_r (N m s).
    pub cr: f64,
    /// μ_r R_eff (m): the cap is this times F_n.
    pub arm: f64,
}

impl RollingResistance {
    /// Tangential stiffness `k_t` (N/m) that sets `k_r = k_t R_eff²`, rolling
    /// friction coefficient `μ_r ≥ 0` (dimensionless) and damping ratio `η_r ≥ 0`
    /// (Ai et al. use 0.3).
    pub fn new(stiffness: f64, friction: f64, damping_ratio: f64) -> Result<Self, DemError> {
        crate::particles::positive("rolling stiffness", stiffness)?;
        for (name, v) in [
            ("rolling friction", friction),
            ("rolling damping ratio", damping_ratio),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DemError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be finite and non-negative",
                });
            }
        }
        Ok(Self {
            stiffness,
            friction,
            damping_ratio,
        })
    }
    /// The tangential stiffness `k_t` of `k_r = k_t R_eff²` (N/m).
    pub fn stiffness(&self) -> f64 {
        self.stiffness
    }
    /// Rolling friction coefficient `μ_r`.
    pub fn friction(&self) -> f64 {
        self.friction
    }
    /// Damping ratio `η_r`.
    pub fn damping_ratio(&self) -> f64 {
        self.damping_ratio
    }

    /// Constants of a grain pair (`(mass, radius, inertia)` of each grain).
    pub(crate) fn pair_constants(&self, a: (f64, f64, f64), b: (f64, f64, f64)) -> RollConst {
        let r_eff = a.1 * b.1 / (a.1 + b.1);
        let ia = a.2 + a.0 * a.1 * a.1;
        let ib = b.2 + b.0 * b.1 * b.1;
        self.constants(r_eff, ia * ib / (ia + ib))
    }

    /// Constants of a grain on a wall.
    pub(crate) fn wall_constants(&self, m: f64, r: f64, inertia: f64) -> RollConst {
        self.constants(r, inertia + m * r * r)
    }

    fn constants(&self, r_eff: f64, i_r: f64) -> RollConst {
        let kr = self.stiffness * r_eff * r_eff;
        RollConst {
            kr,
            cr: self.damping_ratio * 2.0 * (i_r * kr).sqrt(),
            arm: self.friction * r_eff,
        }
    }

    /// Rolling torque on `i` of a contact with normal `n` and normal force
    /// `fn_mag`, updating the rolling spring `history`.
    #[inline]
    pub(crate) fn torque(
        k: &RollConst,
        n: DVec3,
        w_rel: DVec3,
        fn_mag: f64,
        dt: f64,
        history: &mut DVec3,
    ) -> DVec3 {
        let wr = w_rel - n * n.dot(w_rel);
        let mut m = *history;
        m -= n * n.dot(m);
        m -= wr * (k.kr * dt);
        let cap = k.arm * fn_mag;
        let m2 = m.length_squared();
        let total = if m2 > cap * cap {
            m *= cap / m2.sqrt();
            m
        } else {
            m - wr * k.cr
        };
        *history = m;
        total
    }
}

/// Forces and rolling torques of a chunk of up to [`CHUNK`] pairs: pair `l`
/// of `pairs` has its constants and springs at `slot[l]` of the other
/// slices. The touching pairs go through the SIMD kernel
/// ([`pair_chunk_near`]: each lane the scalar kernel's force, normal force
/// and normal, bit for bit) and get their rolling torque: `out(l, slot,
/// Some((force, torque)))`, in pair order. Pairs apart get zero springs, as
/// the scalar kernel gives them, and `out(l, slot, None)`; pairs with
/// `inactive(pair)` (no awake grain) are left alone.
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "hot inline kernel on plain slices"
)]
pub(crate) fn rolling_chunk<L: ContactLaw>(
    law: &L,
    kin: &[Kin],
    angular_velocity: &[DVec3],
    pairs: &[[u32; 2]],
    slot: &[u32],
    inactive: impl Fn(&[u32; 2]) -> bool,
    (consts, roll_consts): (&[L::PairConstants], &[RollConst]),
    (hist, roll_hist): (&mut [DVec3], &mut [DVec3]),
    pb: &Periodic,
    dt: f64,
    mut out: impl FnMut(usize, usize, Option<(PairForce, DVec3)>),
) {
    // The touching pairs, one bit per pair of the chunk.
    let mut touch = [0u64; CHUNK / 64];
    let sink = |ts: &[usize; LANES], lanes: &PairLanes, len: usize| {
        for (l, &t) in ts.iter().enumerate().take(len) {
            let (q, pr) = (slot[t] as usize, &pairs[t]);
            let (fnm, n) = (lanes.fnm.as_array()[l], lanes.n.lane(l));
            let w = angular_velocity[pr[0] as usize] - angular_velocity[pr[1] as usize];
            let roll = RollingResistance::torque(&roll_consts[q], n, w, fnm, dt, &mut roll_hist[q]);
            let force = PairForce {
                f: lanes.f.lane(l),
                c: lanes.c.lane(l),
            };
            out(t, q, Some((force, roll)));
            touch[t / 64] |= 1 << (t % 64);
        }
    };
    pair_chunk_near(law, kin, pairs, slot, &inactive, consts, hist, pb, dt, sink);
    for (t, (&q, pr)) in slot.iter().zip(pairs).enumerate() {
        if (touch[t / 64] >> (t % 64)) & 1 == 0 && !inactive(pr) {
            roll_hist[q as usize] = DVec3::ZERO;
            out(t, q as usize, None);
        }
    }
}
