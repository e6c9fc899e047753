//! Particle state as structs of arrays.

use glam::DVec3;

use crate::DemError;

/// Dynamic status of one particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum Status {
    /// Integrated every step.
    #[default]
    Awake = 0,
    /// At rest: not integrated, velocity zero, contacts with other non-awake
    /// particles are not evaluated. Woken by a moving awake neighbour in contact
    /// or by a forcing above the wake threshold.
    Asleep = 1,
    /// Never moves (e.g. the lowest layers of a bed). Awake particles feel it.
    Fixed = 2,
}

impl Status {
    /// `true` for [`Status::Awake`].
    #[inline(always)]
    pub fn is_awake(self) -> bool {
        matches!(self, Status::Awake)
    }
    pub(crate) fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Status::Awake),
            1 => Some(Status::Asleep),
            2 => Some(Status::Fixed),
            _ => None,
        }
    }
}

/// Spheres as structs of arrays (SI units, `f64`).
///
/// `mass` and `inertia` (`2/5 m r²`, solid spheres) are derived from the
/// radius and density on insertion. `force` and `torque` hold the total force
/// and torque of the last force evaluation.
///
/// ```
/// use glam::DVec3;
/// use saltation_dem::Particles;
/// let mut p = Particles::new();
/// p.push(DVec3::new(0.0, 1e-4, 0.0), 1e-4, 2650.0)?;
/// assert_eq!(p.len(), 1);
/// assert!((p.mass()[0] - 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-12).abs() < 1e-20);
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    pub(crate) position: Vec<DVec3>,
    pub(crate) velocity: Vec<DVec3>,
    pub(crate) angular_velocity: Vec<DVec3>,
    pub(crate) radius: Vec<f64>,
    pub(crate) mass: Vec<f64>,
    pub(crate) inertia: Vec<f64>,
    pub(crate) force: Vec<DVec3>,
    pub(crate) torque: Vec<DVec3>,
    pub(crate) status: Vec<Status>,
}

impl Particles {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Spheres of one density at rest from positions and radii.
    pub fn from_spheres(
        positions: &[DVec3],
        radii: &[f64],
        density: f64,
    ) -> Result<Self, DemError> {
        if positions.len() != radii.len() {
            return Err(DemError::InconsistentParticles(format!(
                "{} positions but {} radii",
                positions.len(),
                radii.len()
            )));
        }
        let mut p = Self::with_capacity(positions.len());
        for (x, r) in positions.iter().zip(radii) {
            p.push(*x, *r, density)?;
        }
        Ok(p)
    }

    /// An empty set with room for `n` particles.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            position: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
            angular_velocity: Vec::with_capacity(n),
            radius: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            inertia: Vec::with_capacity(n),
            force: Vec::with_capacity(n),
            torque: Vec::with_capacity(n),
            status: Vec::with_capacity(n),
        }
    }

    /// Adds a sphere at rest; returns its index.
    pub fn push(&mut self, position: DVec3, radius: f64, density: f64) -> Result<usize, DemError> {
        if !position.is_finite() {
            return Err(DemError::InvalidParameter {
                name: "position",
                value: f64::NAN,
                reason: "positions must be finite",
            });
        }
        positive("radius", radius)?;
        positive("density", density)?;
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius * radius * radius;
        self.position.push(position);
        self.velocity.push(DVec3::ZERO);
        self.angular_velocity.push(DVec3::ZERO);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(0.4 * mass * radius * radius);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.status.push(Status::Awake);
        Ok(self.position.len() - 1)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }
    /// `true` when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Centre positions (x and z wrapped into the box once inside a simulation).
    pub fn position(&self) -> &[DVec3] {
        &self.position
    }
    /// Velocities.
    pub fn velocity(&self) -> &[DVec3] {
        &self.velocity
    }
    /// Angular velocities.
    pub fn angular_velocity(&self) -> &[DVec3] {
        &self.angular_velocity
    }
    /// Radii.
    pub fn radius(&self) -> &[f64] {
        &self.radius
    }
    /// Masses.
    pub fn mass(&self) -> &[f64] {
        &self.mass
    }
    /// Moments of inertia (scalar, spheres).
    pub fn inertia(&self) -> &[f64] {
        &self.inertia
    }
    /// Total force of the last evaluation.
    pub fn force(&self) -> &[DVec3] {
        &self.force
    }
    /// Total torque of the last evaluation.
    pub fn torque(&self) -> &[DVec3] {
        &self.torque
    }
    /// Statuses.
    pub fn status(&self) -> &[Status] {
        &self.status
    }

    /// Mutable positions.
    pub fn position_mut(&mut self) -> &mut [DVec3] {
        &mut self.position
    }
    /// Mutable velocities.
    pub fn velocity_mut(&mut self) -> &mut [DVec3] {
        &mut self.velocity
    }
    /// Mutable angular velocities.
    pub fn angular_velocity_mut(&mut self) -> &mut [DVec3] {
        &mut self.angular_velocity
    }
    /// Mutable statuses.
    pub fn status_mut(&mut self) -> &mut [Status] {
        &mut self.status
    }

    /// Translational plus rotational kinetic energy of all particles.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * self.velocity[i].length_squared()
                + 0.5 * self.inertia[i] * self.angular_velocity[i].length_squared();
        }
        e
    }

    /// Largest speed over all particles.
    pub fn max_speed(&self) -> f64 {
        self.velocity.iter().map(|v| v.length()).fold(0.0, f64::max)
    }
}

pub(crate) fn positive(name: &'static str, v: f64) -> Result<(), DemError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(DemError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite and positive",
        })
    }
}
