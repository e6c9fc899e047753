//! Body forces acting on batches of particles (decisions.md D7).

use glam::DVec3;

use crate::{SimBox, Status};

/// What a forcing knows about the current step.
#[derive(Debug, Clone, Copy)]
pub struct ForcingContext<'a> {
    /// Simulated time at which the force is evaluated (the positions' time).
    pub time: f64,
    /// Time step.
    pub dt: f64,
    /// Index of the step being completed (1 for the first step; 0 when priming).
    pub step: u64,
    /// The box.
    pub sim_box: &'a SimBox,
    /// Indices of the awake particles (not asleep, not fixed), ascending.
    pub awake: &'a [u32],
}

/// Read-only view of the particle state handed to forcings.
#[derive(Debug, Clone, Copy)]
pub struct ParticleView<'a> {
    /// Centre positions.
    pub position: &'a [DVec3],
    /// Velocities (half-step velocities, as in velocity Verlet).
    pub velocity: &'a [DVec3],
    /// Angular velocities.
    pub angular_velocity: &'a [DVec3],
    /// Radii.
    pub radius: &'a [f64],
    /// Masses.
    pub mass: &'a [f64],
    /// Statuses.
    pub status: &'a [Status],
}

/// A body force, called once per step with the whole particle view.
///
/// Implementations *add* into `force` (indexed like the particles). They
/// should normally visit only `ctx.awake`; a force added to an asleep particle
/// wakes it when its acceleration exceeds the engine's wake threshold (and is
/// discarded otherwise); forces on fixed particles are discarded.
///
/// ```
/// use glam::DVec3;
/// use saltation_dem::{Forcing, ForcingContext, ParticleView};
/// /// A uniform streamwise push on every awake grain.
/// struct Push(f64);
/// impl Forcing for Push {
///     fn apply(&mut self, ctx: &ForcingContext<'_>, _p: &ParticleView<'_>, force: &mut [DVec3]) {
///         for &i in ctx.awake {
///             force[i as usize].x += self.0;
///         }
///     }
/// }
/// ```
pub trait Forcing: Send {
    /// Adds this forcing's contribution to `force`.
    fn apply(
        &mut self,
        ctx: &ForcingContext<'_>,
        particles: &ParticleView<'_>,
        force: &mut [DVec3],
    );

    /// Whether this forcing may add force to particles outside `ctx.awake`
    /// (default `true`). Returning `false` lets the engine skip its scan of the
    /// non-awake particles after the call, which matters when most are asleep.
    fn touches_non_awake(&self) -> bool {
        true
    }

    /// After [`apply`](Self::apply): the non-awake particles this call may
    /// have added force to, when the forcing keeps that list (any order,
    /// repeats allowed). `Some` lets the engine check only these for waking
    /// (and drop the force on the others), so a forcing that visits a few
    /// asleep grains costs nothing per asleep grain; `None` (the default)
    /// falls back to [`touches_non_awake`](Self::touches_non_awake) and a
    /// scan of all particles. A list that misses a particle written to is a
    /// bug of the forcing (that force would stay on a sleeper).
    fn non_awake_touched(&self) -> Option<&[u32]> {
        None
    }

    /// `Some(g)` when [`apply`](Self::apply) adds exactly `m_i * g` (the
    /// product `f64 * DVec3`) to the force of every awake particle `i` and
    /// nothing else, and a call has no other effect. The engine may then skip
    /// the call and add `m_i * g` itself inside a pass it makes anyway (the
    /// same product and sum, so the same bits). Default `None`.
    ///
    /// ```
    /// use glam::DVec3;
    /// use saltation_dem::{Forcing, Gravity};
    /// assert_eq!(Gravity::earth().uniform_acceleration(), Some(DVec3::new(0.0, -9.81, 0.0)));
    /// ```
    fn uniform_acceleration(&self) -> Option<DVec3> {
        None
    }
}

/// Uniform gravitational acceleration (`F = m g`) on awake particles.
///
/// ```
/// use saltation_dem::Gravity;
/// let g = Gravity::earth();
/// assert!((g.acceleration().y + 9.81).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity {
    g: DVec3,
}

impl Gravity {
    /// Gravity with acceleration vector `g`.
    pub fn new(g: DVec3) -> Self {
        Self { g }
    }
    /// `g = (0, −9.81, 0)` m/s².
    pub fn earth() -> Self {
        Self::new(DVec3::new(0.0, -9.81, 0.0))
    }
    /// The acceleration vector.
    pub fn acceleration(&self) -> DVec3 {
        self.g
    }
}

impl Forcing for Gravity {
    fn apply(
        &mut self,
        ctx: &ForcingContext<'_>,
        particles: &ParticleView<'_>,
        force: &mut [DVec3],
    ) {
        if ctx.awake.len() == force.len() {
            for (f, m) in force.iter_mut().zip(particles.mass) {
                *f += *m * self.g;
            }
        } else {
            for &i in ctx.awake {
                let i = i as usize;
                force[i] += particles.mass[i] * self.g;
            }
        }
    }

    fn touches_non_awake(&self) -> bool {
        false
    }

    fn uniform_acceleration(&self) -> Option<DVec3> {
        Some(self.g)
    }
}

/// Global viscous damping `F = −c m v` on awake particles (speeds up settling;
/// switch it off for the last part of a preparation run).
///
/// ```
/// use saltation_dem::ViscousDamping;
/// let d = ViscousDamping::new(200.0)?;
/// assert!((d.rate() - 200.0).abs() < 1e-12);
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViscousDamping {
    rate: f64,
}

impl ViscousDamping {
    /// Damping rate `c` (1/s, ≥ 0).
    pub fn new(rate: f64) -> Result<Self, crate::DemError> {
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(crate::DemError::InvalidParameter {
                name: "rate",
                value: rate,
                reason: "must be finite and non-negative",
            });
        }
        Ok(Self { rate })
    }
    /// The damping rate.
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

impl Forcing for ViscousDamping {
    fn apply(
        &mut self,
        ctx: &ForcingContext<'_>,
        particles: &ParticleView<'_>,
        force: &mut [DVec3],
    ) {
        for &i in ctx.awake {
            let i = i as usize;
            force[i] -= self.rate * particles.mass[i] * particles.velocity[i];
        }
    }

    fn touches_non_awake(&self) -> bool {
        false
    }
}
