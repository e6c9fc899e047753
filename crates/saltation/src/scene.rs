//! The scene: every physical and numerical parameter of a saltation run, with
//! the paper's numerical setup as the default preset.
//!
//! Coordinates: x streamwise (wind), y vertical (gravity along −y), z spanwise.
//! SI units, except the box, which is given in mean grain diameters D.
//!
//! # The paper's box (decision D1)
//! The paper gives the box as "(700 × 50 × 7.5) D³" without an axis order and
//! calls A = (50 × 7.5) D² "the area of the bottom of the channel". The only
//! reading in which A is the bottom area is **height Ly = 700 D, streamwise
//! Lx = 50 D, spanwise Lz = 7.5 D** (periodic in x and z); read as (x, y, z) the
//! box would be 50 D tall — too low for centimetre hops above a 12 D bed — and
//! A would overstate the flux 14×. [`SceneConfig::paper`] uses that reading.
//!
//! ```
//! use saltation::SceneConfig;
//!
//! let scene = SceneConfig::paper();
//! assert_eq!(scene.box_d, [50.0, 700.0, 7.5]);
//! // u* at θ/θc = 1.02 with θc = 0.0072 and D = 200 µm
//! assert!((scene.shear_velocity(1.02) - 0.1803).abs() < 1e-3);
//! // the paper's ⟨ε⟩ is per volume (kg m⁻¹ s⁻³); the tracers get it per mass
//! assert!((scene.dissipation_per_mass() - scene.dissipation / 1.174).abs() < 1e-15);
//! scene.validate().unwrap();
//! ```

use saltation_dem::{DemError, LinearSpringDashpot, SleepConfig};
use serde::{Deserialize, Serialize};

use crate::schedule::Schedule;

/// How the tracer velocity acts on a grain (saltation_physics.md §7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurbulenceMode {
    /// The seed's u = u(y) + u_s: the tracer velocity enters the relative
    /// velocity of drag (and lift). The default.
    RelativeVelocity,
    /// The tracer acceleration is added as a direct force m a_s (the seed also
    /// speaks of "stochastic turbulent forces"); drag sees the mean wind only.
    DirectForce,
    /// No turbulence: the deterministic case.
    Off,
}

/// Which rule gives the bed height h0 (saltation_physics.md §6.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BedHeightRule {
    /// Height where the horizontally averaged solid fraction first drops below
    /// `bed_fraction_drop` × the bulk bed value. The default.
    SolidFraction,
}

/// Sleeping on displacement ([`SceneConfig::still_sleep`]): checked every
/// `every` steps, an awake grain whose centre has stayed
/// within `displacement_d` D of its anchor for `steps` steps (the anchor is
/// re-set whenever the grain strays further, or was not awake at the
/// previous check) and whose speed and |ω| r are
/// below `max_speed` is put to sleep (velocities zeroed, as the engine does).
/// A grain that creeps faster than `displacement_d · D / (steps · dt)` never
/// qualifies, while one that only vibrates in its cage does, whatever its
/// instantaneous speed below `max_speed`. It acts alongside the engine's own
/// speed rule and needs `sleep` on; the engine's wake rules are unchanged.
///
/// ```
/// use saltation::scene::{SceneConfig, StillSleep};
///
/// let mut scene = SceneConfig::paper();
/// scene.still_sleep = Some(StillSleep::default());
/// assert!(scene.validate().is_ok());
/// let parsed: SceneConfig = serde_json::from_str(r#"{"still_sleep": {"steps": 300}}"#).unwrap();
/// assert_eq!(parsed.still_sleep.unwrap().steps, 300);
/// assert_eq!(parsed.still_sleep.unwrap().every, StillSleep::default().every);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StillSleep {
    /// Largest displacement of a grain that stays put, in D (default 1e-4).
    pub displacement_d: f64,
    /// Steps it must stay within that displacement (default 1000, the
    /// engine's quiet-step count, so that only grains whose mean speed over
    /// those steps is below 1e-4 D / 1 ms = 2e-5 m/s qualify: the rule adds
    /// the vibrating grains to the engine's rule, not the creeping ones;
    /// counted from the check at which the anchor was set).
    pub steps: u64,
    /// Largest speed (and |ω| r) at which it may fall asleep, m/s (default 1e-2).
    pub max_speed: f64,
    /// Steps between checks (default 250). Each check that puts grains to
    /// sleep changes statuses from outside the engine, which then rebuilds
    /// its pair list in full (≈ 1 ms for the paper bed), so checks are sparse.
    pub every: u64,
    /// A check puts grains to sleep only when at least this many qualify
    /// (default 16: fewer would not pay for the engine's full rebuild; the
    /// engine's own rule puts the rest to sleep).
    pub min_grains: usize,
}

impl Default for StillSleep {
    fn default() -> Self {
        StillSleep {
            displacement_d: 1e-4,
            steps: 1000,
            max_speed: 1e-2,
            every: 250,
            min_grains: 16,
        }
    }
}

/// A second sleep speed for the interior of the bed ([`SceneConfig::deep_sleep`]):
/// a grain whose centre lies more than `depth_d` D below h0 falls asleep
/// with `speed` in place of [`SceneConfig::sleep_speed`] (the other
/// thresholds as configured). Behind an impact the whole packing rings at
/// 1e-4–1e-3 m/s for 10–15 ms, while the grains that creep are at the
/// surface; the height follows h0 at every wind update. Needs `sleep` on.
/// Measured (docs/performance.md, `## saltation`): 0.48× the awake
/// grain-steps behind an impact and ≈ 0.5× in 0.2 s and 0.5 s transport
/// runs, no flux change resolved; the paper scene's default. The deep
/// grains also need fewer quiet steps, `steps` (default 100 of the rule's
/// 1 000): another 0.66× behind an impact and 0.65× in kicked transport,
/// no flux change resolved (docs/performance.md, `### Fewer quiet steps for
/// the deep grains`).
///
/// ```
/// use saltation::scene::{DeepSleep, SceneConfig};
///
/// let mut scene = SceneConfig::paper();
/// scene.deep_sleep = Some(DeepSleep::default());
/// assert!(scene.validate().is_ok());
/// let parsed: SceneConfig = serde_json::from_str(r#"{"deep_sleep": {"depth_d": 3.0}}"#).unwrap();
/// assert_eq!(parsed.deep_sleep.unwrap().speed, DeepSleep::default().speed);
/// // without `steps` (older files): the rule's quiet steps for the deep grains
/// assert_eq!(parsed.deep_sleep.unwrap().steps, None);
/// assert_eq!(SceneConfig::paper().deep_sleep.unwrap().steps, Some(100));
/// let json = serde_json::to_string(&SceneConfig::paper()).unwrap();
/// let back: SceneConfig = serde_json::from_str(&json).unwrap();
/// assert_eq!(back.deep_sleep, SceneConfig::paper().deep_sleep);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeepSleep {
    /// Sleep speed of the deep grains, m/s (default 1e-3, the wake speed:
    /// a deep grain falls asleep once it could not wake a sleeping neighbour).
    pub speed: f64,
    /// Depth below h0, in D, from which a grain counts as deep (default 2).
    pub depth_d: f64,
    /// Quiet steps a deep grain needs before it sleeps (`Some(100)` in
    /// [`DeepSleep::default`], hence in the paper scene; `None`: the scene's
    /// `sleep_steps`, the rule before 2026-12-22;
    /// `Simulation::set_deep_sleep_steps` of the DEM crate). In JSON a
    /// `deep_sleep` object without `steps` means `None`, so that the scene
    /// files and run metadata written before the field existed run as they
    /// did; `None` is left out when written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u32>,
}

impl Default for DeepSleep {
    fn default() -> Self {
        DeepSleep {
            speed: 1e-3,
            depth_d: 2.0,
            steps: Some(100),
        }
    }
}

impl DeepSleep {
    fn validate(&self) -> Result<(), ConfigError> {
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(ConfigError::new(
                "deep_sleep.speed",
                self.speed,
                "must be finite and > 0",
            ));
        }
        if !(self.depth_d.is_finite() && self.depth_d >= 0.0) {
            return Err(ConfigError::new(
                "deep_sleep.depth_d",
                self.depth_d,
                "must be finite and >= 0",
            ));
        }
        if self.steps == Some(0) {
            return Err(ConfigError::new(
                "deep_sleep.steps",
                0.0,
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

impl StillSleep {
    fn validate(&self) -> Result<(), ConfigError> {
        for (field, v) in [
            ("still_sleep.displacement_d", self.displacement_d),
            ("still_sleep.max_speed", self.max_speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::new(field, v, "must be finite and > 0"));
            }
        }
        if self.steps == 0 {
            return Err(ConfigError::new("still_sleep.steps", 0.0, "must be >= 1"));
        }
        if self.every == 0 {
            return Err(ConfigError::new("still_sleep.every", 0.0, "must be >= 1"));
        }
        Ok(())
    }
}

/// Bed conditioning ([`SceneConfig::bed_conditioning`]): before t = 0 the
/// settled bed is blown by the **mean wind alone** (no tracers, no feed) at
/// θ/θc = `shields_ratio` until its surface is quiet again, so that the
/// grains the pour left perched — which the mean wind of the run sets
/// rolling in its first tens of milliseconds — roll into pockets that hold
/// them, as a tunnel bed has been blown before a run. The surface is quiet
/// once no grain whose centre lies above h0 − 1 D has moved by more than
/// `quiet_distance_d` D over `quiet_time` (creep inside the packing does not
/// count), and at least `min_time` has passed; an error
/// ([`crate::bed::BedError`]) if not within `max_time`. It is repeated from
/// its own end, the wind started afresh as a run starts it, until a cycle
/// moves no surface grain by more than `still_distance_d` D. The conditioned bed
/// (its engine state) replaces the settled one and is cached with it: the
/// cache key holds these parameters and the wind's (docs/validation.md,
/// `### P1 in the paper box`).
///
/// ```
/// use saltation::scene::{BedConditioning, SceneConfig};
///
/// let mut scene = SceneConfig::paper();
/// scene.bed_conditioning = Some(BedConditioning::default());
/// assert!(scene.validate().is_ok());
/// let parsed: SceneConfig =
///     serde_json::from_str(r#"{"bed_conditioning": {"shields_ratio": 0.95}}"#).unwrap();
/// assert_eq!(parsed.bed_conditioning.unwrap().shields_ratio, 0.95);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BedConditioning {
    /// θ/θc of the conditioning wind (default 1.02, the paper scene's: the
    /// mean wind alone moves a few grains of a fresh bed there and then none,
    /// and sustains no transport; docs/validation.md).
    pub shields_ratio: f64,
    /// Shortest conditioning (s, default 0.05).
    pub min_time: f64,
    /// The surface is quiet once no grain above h0 − 1 D has moved by more
    /// than `quiet_distance_d` over this long (s, default 0.02)...
    pub quiet_time: f64,
    /// ...in D (default 0.01: a mean speed of 1e-4 m/s over 20 ms, the
    /// settling speed of §8; a rolling grain covers 0.2 D in 10 ms).
    pub quiet_distance_d: f64,
    /// Give up a cycle after this long (s, default 1).
    pub max_time: f64,
    /// The conditioning is repeated, the wind started afresh each time,
    /// until one cycle moves no surface grain by more than this, in D
    /// (default 0.1: rolling into another pocket moves a grain ≳ 0.5 D)...
    pub still_distance_d: f64,
    /// ...in at most this many cycles (default 5; an error after that).
    pub max_cycles: u32,
}

impl Default for BedConditioning {
    fn default() -> Self {
        BedConditioning {
            shields_ratio: 1.02,
            min_time: 0.05,
            quiet_time: 0.02,
            quiet_distance_d: 0.01,
            max_time: 1.0,
            still_distance_d: 0.1,
            max_cycles: 5,
        }
    }
}

impl BedConditioning {
    fn validate(&self) -> Result<(), ConfigError> {
        for (field, v) in [
            ("bed_conditioning.shields_ratio", self.shields_ratio),
            ("bed_conditioning.min_time", self.min_time),
            ("bed_conditioning.quiet_time", self.quiet_time),
            ("bed_conditioning.quiet_distance_d", self.quiet_distance_d),
            ("bed_conditioning.max_time", self.max_time),
            ("bed_conditioning.still_distance_d", self.still_distance_d),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::new(field, v, "must be finite and > 0"));
            }
        }
        if self.max_cycles == 0 {
            return Err(ConfigError::new(
                "bed_conditioning.max_cycles",
                0.0,
                "must be >= 1",
            ));
        }
        if self.max_time < self.min_time.max(self.quiet_time) {
            return Err(ConfigError::new(
                "bed_conditioning.max_time",
                self.max_time,
                "must be at least min_time and quiet_time",
            ));
        }
        Ok(())
    }
}

/// Rolling resistance of the grain contacts ([`SceneConfig::rolling_resistance`];
/// off in the paper scene, saltation_physics.md §3 has none): the DEM crate's
/// `RollingResistance`, the elastic–plastic spring–dashpot of Ai, Chen,
/// Rotter & Ooi (2011, model C), with its rolling stiffness from the scene's
/// tangential stiffness (`k_r = k_t R_eff²`, `k_t = stiffness_ratio ×
/// stiffness`). A rolling grain on a plane at full mobilisation decelerates
/// at (5/7) μr g; the torque also damps the rocking and spinning of grains
/// in their pockets, and takes energy from low-speed rebounds. In JSON
/// `"rolling_resistance": {"friction": 0.1}` (the damping ratio defaults to
/// Ai et al.'s 0.3). It applies to the bed's conditioning and to the run,
/// not to the settling in still air (the DEM's pour-and-settle has none), so
/// a conditioned bed with it has a cache key of its own and the settled bed
/// it starts from is shared. Pairs take the scalar contact kernel when it
/// is on (no SIMD).
///
/// ```
/// use saltation::scene::{Rolling, SceneConfig};
///
/// let scene: SceneConfig =
///     serde_json::from_str(r#"{"rolling_resistance": {"friction": 0.2}}"#).unwrap();
/// assert_eq!(scene.rolling_resistance, Some(Rolling { friction: 0.2, damping_ratio: 0.3 }));
/// assert!(SceneConfig::paper().rolling_resistance.is_none());
/// let bad: SceneConfig =
///     serde_json::from_str(r#"{"rolling_resistance": {"friction": -1}}"#).unwrap();
/// assert!(bad.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rolling {
    /// Rolling friction coefficient μr ≥ 0 (default 0.1): the spring's cap is
    /// μr R_eff F_n.
    pub friction: f64,
    /// Damping ratio η_r ≥ 0 of the rolling dashpot below the cap (default
    /// 0.3, Ai et al.).
    pub damping_ratio: f64,
}

impl Default for Rolling {
    fn default() -> Self {
        Rolling {
            friction: 0.1,
            damping_ratio: 0.3,
        }
    }
}

/// Every parameter of a run. [`SceneConfig::paper`] (= `Default`) is the
/// paper's numerical setup with the defaults of `saltation_physics.md`; each
/// field is recorded in the run's metadata JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    // --- geometry -------------------------------------------------------
    /// Box extents `[Lx, Ly, Lz]` (streamwise, height, spanwise) in mean
    /// diameters D. Paper: `[50, 700, 7.5]` (see the module docs, D1).
    pub box_d: [f64; 3],
    /// Number of grain layers of the settled bed (paper: 12).
    pub bed_layers: f64,
    /// Extra global viscous damping rate (1/s) while the bed settles
    /// (saltation_physics.md §8; switched off for the last 0.1 s). Default 50
    /// (τ = 20 ms), the preparation of the T_L0 calibration beds: the bed
    /// surface, hence the entrainment onset, depends on it (docs/validation.md).
    pub bed_damping: f64,
    /// Give up settling the bed after this much simulated time (s; default 4).
    pub bed_max_time: f64,
    /// Blow the settled bed with the mean wind before t = 0 until it is
    /// quiet ([`BedConditioning`]). **On by default** (the default
    /// [`BedConditioning`]): a tunnel floor has been blown by its mean wind
    /// before any measurement, and a bed settled in still air starts a run
    /// with the perched grains that this wind alone sets rolling in its
    /// first tens of milliseconds, a start-up transient that entrained seeds
    /// of the paper box at ⟨ε⟩ ≤ 0.01 (docs/validation.md, `### P1 in the
    /// paper box` and `### Calibration of T_L0`). `None` (JSON
    /// `"bed_conditioning": null`): the run starts from the bed as it settled
    /// in still air.
    pub bed_conditioning: Option<BedConditioning>,

    // --- grains ---------------------------------------------------------
    /// Mean grain diameter D (m). Paper: 200 µm.
    pub diameter: f64,
    /// Standard deviation of the Gaussian diameter distribution, relative to D
    /// (paper: 0.15); diameters outside ±3σ are redrawn.
    pub diameter_sigma: f64,
    /// Grain density ρs (kg/m³). Paper: 2650.
    pub grain_density: f64,

    // --- contacts (D5) --------------------------------------------------
    /// Normal spring stiffness kn (N/m), grain–grain and grain–wall. Default 500.
    pub stiffness: f64,
    /// Tangential / normal stiffness ratio kt/kn (default 2/7).
    pub stiffness_ratio: f64,
    /// Normal restitution coefficient e (default 0.9).
    pub restitution: f64,
    /// Coulomb friction coefficient μ (default 0.5).
    pub friction: f64,
    /// Tangential dashpot γt / γn (saltation_physics.md §3: "optional small
    /// tangential dashpot"; LAMMPS `gran/hooke/history` uses 1/2 when none is
    /// given). Default 0, the spec's model: then the grains' rotational and
    /// tangential oscillations in their cages are never damped
    /// (docs/performance.md). Part of the bed preparation (and its cache key
    /// when non-zero).
    pub tangential_damping_ratio: f64,
    /// Rolling resistance of the contacts (see [`Rolling`]); `None` (the
    /// default, the spec's model) has none.
    pub rolling_resistance: Option<Rolling>,
    /// DEM time step (s). Default 1e-6.
    pub dt: f64,
    /// Gravitational acceleration (m/s²).
    pub gravity: f64,
    /// Sleeping of grains at rest, with the thresholds below (the DEM crate's
    /// defaults). Default on.
    pub sleep: bool,
    /// Sleeping: a grain slower than this (m/s, default 1e-4)...
    pub sleep_speed: f64,
    /// ...with a net acceleration below this (m/s², default 100)...
    pub sleep_acceleration: f64,
    /// ...for this many consecutive steps (default 1000) falls asleep.
    pub sleep_steps: u32,
    /// An asleep grain touched by an awake one faster than this (m/s,
    /// default 1e-3) wakes.
    pub wake_speed: f64,
    /// An asleep grain given a forcing acceleration above this (m/s², default
    /// 0.981 = 0.1 g) wakes; with `wake_on_load_change` the wind compares the
    /// change of its load with it.
    pub wake_acceleration: f64,
    /// With sleeping on: an asleep grain above h0 is woken by the wind only
    /// when its fluid force differs from the one it fell asleep under by more
    /// than the wake acceleration (0.1 g), since its neighbours held it
    /// against that load (decisions.md D6: woken when its fluid force would
    /// move it). Off: any fluid force above 0.1 g wakes it, so surface grains
    /// pinned by their neighbours are woken again on every tracer step and
    /// stay awake. Default on (docs/performance.md, `## saltation`).
    pub wake_on_load_change: bool,
    /// With sleeping on: a grain whose centre is quiet but which spins free
    /// of torque (|T| r / I below this, m/s²; 1.0 is the measured setting)
    /// also falls asleep (`saltation_dem::SleepConfig::free_spin`). Default
    /// `None` (off).
    /// The contact model has no rolling or twisting resistance, so such a
    /// spin is never damped and moves nothing; on the settled paper bed it
    /// keeps ≈ 20–30 grains of the bottom layer awake for ever
    /// (docs/performance.md). Applies to the run, not to the bed preparation.
    pub sleep_free_spin: Option<f64>,
    /// Verlet skin of the DEM pair list, in D (default 0.3). A pure speed
    /// knob: the pair list is rebuilt when a grain has moved half the skin,
    /// and a larger skin means fewer rebuilds but more pairs per grain. The
    /// trajectories do not depend on it (bit for bit, measured for 0.1–2 D).
    /// The DEM's own default, 0.1 D, rebuilds every few steps under
    /// transport; 0.3 D halves the cost there (docs/performance.md).
    pub skin_d: f64,
    /// Speed knob, off by default: a second way for a grain to fall asleep,
    /// on its displacement instead of its instantaneous speed (see
    /// [`StillSleep`]). Behind an impact the elastic waves of the packing
    /// keep bed grains that have stopped going anywhere above the 1e-4 m/s
    /// sleep speed for many milliseconds; this rule puts them to sleep once
    /// their centre has stayed put. Measured in docs/performance.md.
    pub still_sleep: Option<StillSleep>,
    /// A higher sleep speed for the grains deeper than a few D below h0 (see
    /// [`DeepSleep`]; `Simulation::set_deep_sleep` of the DEM crate). On by
    /// default (`Some(DeepSleep::default())`); `None` (JSON `null`) gives the
    /// plain rule everywhere. Measured in docs/performance.md.
    pub deep_sleep: Option<DeepSleep>,
    /// Speed knob, off by default (`None`): a frozen floor `frozen_depth_d`
    /// D below h0 (placed at the start and at every wind update, like
    /// [`deep_sleep`](Self::deep_sleep)'s level; `Simulation::set_frozen_below`
    /// of the DEM crate). A grain asleep with its centre below it is never
    /// woken (a fixed rough floor for the grains above, whose contacts with
    /// it still push them); awake grains there fall asleep by the sleeping
    /// rule (the deep one below `deep_sleep`'s level) and then stay frozen.
    /// It replaced the older `fixed_depth_d` (every grain F D below the
    /// *initial* h0 fixed at the start, awake or not), which was the same
    /// model behind an impact on a resting bed and is no longer accepted
    /// (see [`SceneConfig::from_json`]). Needs `sleep` on (an error
    /// otherwise). Measured on the
    /// 12-layer paper bed (docs/performance.md, `## saltation`, `### Frozen
    /// floor`; docs/speed-vs-error.md): at 3–6 D it changes the splash of an
    /// impact beyond its chaos (up to 2× the ejecta at 3 D), at 8 D and
    /// deeper it saves ≤ 14 % of the awake grain-steps behind an impact and
    /// no saving was resolved in transport; hence off.
    ///
    /// ```
    /// use saltation::SceneConfig;
    ///
    /// let parsed: SceneConfig = serde_json::from_str(r#"{"frozen_depth_d": 6.0}"#).unwrap();
    /// assert_eq!(parsed.frozen_depth_d, Some(6.0));
    /// assert_eq!(SceneConfig::paper().frozen_depth_d, None);
    /// let bad = SceneConfig { frozen_depth_d: Some(f64::NAN), ..SceneConfig::paper() };
    /// assert_eq!(bad.validate().unwrap_err().field, "frozen_depth_d");
    /// let awake = SceneConfig { frozen_depth_d: Some(8.0), sleep: false, ..SceneConfig::paper() };
    /// assert_eq!(awake.validate().unwrap_err().field, "frozen_depth_d");
    /// ```
    pub frozen_depth_d: Option<f64>,

    // --- air and wind (§5, §6) ------------------------------------------
    /// Air density ρa (kg/m³). Paper: 1.174.
    pub air_density: f64,
    /// Air dynamic viscosity μa (Pa s). Default 1.87e-5.
    pub air_viscosity: f64,
    /// von Kármán constant κ (paper: 0.4).
    pub von_karman: f64,
    /// Roughness length y0 relative to D (paper: 1/30).
    pub roughness_d: f64,
    /// Threshold Shields number θc (D4: the tunnel value 0.0072).
    pub shields_threshold: f64,
    /// θ/θc, possibly following a schedule (paper: 1.02).
    pub shields_ratio: Schedule,
    /// Profile cell height Δy relative to D (default 0.5).
    pub wind_cell_d: f64,
    /// Grain-borne stress is accumulated over this many DEM steps before the
    /// profile is re-solved (default 100).
    pub wind_window_steps: u64,
    /// Under-relaxation factor of the profile update (default 0.1).
    pub wind_relaxation: f64,
    /// Rule for the bed height h0.
    pub bed_height_rule: BedHeightRule,
    /// h0 is where the solid fraction first drops below this fraction of the
    /// bulk bed value (default 0.5).
    pub bed_fraction_drop: f64,
    /// Pressure-difference lift (Kok & Renno 2009), off by default.
    pub lift: bool,
    /// Lift coefficient relative to the drag coefficient (default 0.85).
    pub lift_ratio: f64,

    // --- turbulence (§7, D2, D3) ------------------------------------------
    /// Mean dissipation ⟨ε⟩ **per unit volume** in the paper's unit
    /// kg m⁻¹ s⁻³ (= W/m³; D3). Divide by ρa for m²/s³.
    pub dissipation: f64,
    /// Reference Lagrangian time T_L0 (s): σu² = C0 (⟨ε⟩/ρa) T_L0 / 2. The
    /// single calibration knob of the paper scene (D2). Default 1.0 s, chosen
    /// on the conditioned beds of the default [`SceneConfig::bed_conditioning`]
    /// (docs/validation.md, `### Calibration of T_L0 (decision D2)`: paper box,
    /// θ/θc = 1.02, seeds 1–8, 0.2 s runs: no grain airborne at ⟨ε⟩ = 0.005
    /// and 0.01, the onset between 0.02 and 0.04, every seed entrained at
    /// 0.06; 1.5 s, the default on beds settled in still air, entrains
    /// conditioned beds at 0.01). The spec's starting value 0.1 s entrains
    /// nothing even at ⟨ε⟩ = 0.06.
    pub lagrangian_time: f64,
    /// Lagrangian structure-function constant C0 (default 6).
    pub c0: f64,
    /// Kolmogorov acceleration constant a0 (default 6).
    pub a0: f64,
    /// Variance of χ = ln(ε/⟨ε⟩) (default 1.0).
    pub chi_variance: f64,
    /// Correlation time of χ (s); `None` (the default) means T_L0.
    pub chi_time: Option<f64>,
    /// Vertical / streamwise velocity-fluctuation ratio (default 1: isotropic).
    pub vertical_sigma_ratio: f64,
    /// How the tracer velocity acts on the grains.
    pub turbulence_mode: TurbulenceMode,
    /// Tracers advance every this many DEM steps (default 10).
    pub tracer_every: u64,

    // --- feeding ------------------------------------------------------------
    /// Feed rate (kg m⁻¹ s⁻¹: mass per unit width and time, like q), possibly
    /// scheduled. Default 0 (no feeding).
    pub feed_rate: Schedule,
    /// Height above h0 (in D) at which fed grains are injected (default 10).
    pub feed_height_d: f64,

    // --- observation ------------------------------------------------------------
    /// Sampling interval of the time series (s). Default 1 ms.
    pub sample_interval: f64,
    /// Grains whose centre is this many D above h0 count as airborne (default 2).
    pub airborne_height_d: f64,
    /// Frame period of the virtual camera (s). Default 1/30 s.
    pub camera_frame: f64,
    /// Bottom and top of the camera window, in D above h0 (default 2 and 700).
    pub camera_window_d: [f64; 2],
    /// A camera frame is active when its crossings exceed this (default 0:
    /// any crossing).
    pub camera_threshold: f64,
    /// Bursts closer than this quiet time (s) merge (the seed's 3 s rule scaled
    /// to simulated durations; default 0.25 s).
    pub burst_quiescence: f64,
    /// Initial transient excluded from means (s). Default 0.
    pub transient: f64,
    /// Interval of VTK snapshots (s); 0 = none. Default 0.
    pub snapshot_interval: f64,
    /// Splash statistics (saltation_physics.md §9): a lift-off counts as an
    /// ejectum of an impact at most this long after it (s). Default 10 ms.
    pub splash_window: f64,
    /// ... and within this periodic horizontal distance of the impact point,
    /// in D. Default 5.
    pub splash_radius_d: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig::paper()
    }
}

impl SceneConfig {
    /// The paper's numerical setup (Carneiro, Rasmussen & Herrmann 2015) with
    /// the defaults of saltation_physics.md and decisions.md.
    pub fn paper() -> Self {
        let dem_sleep = SleepConfig::default();
        SceneConfig {
            box_d: [50.0, 700.0, 7.5],
            bed_layers: 12.0,
            bed_damping: 50.0,
            bed_max_time: 4.0,
            bed_conditioning: Some(BedConditioning::default()),
            diameter: 200e-6,
            diameter_sigma: 0.15,
            grain_density: 2650.0,
            stiffness: 500.0,
            stiffness_ratio: 2.0 / 7.0,
            restitution: 0.9,
            friction: 0.5,
            tangential_damping_ratio: 0.0,
            rolling_resistance: None,
            dt: 1e-6,
            gravity: 9.81,
            sleep: true,
            sleep_speed: dem_sleep.speed,
            sleep_acceleration: dem_sleep.acceleration,
            sleep_steps: dem_sleep.steps,
            wake_speed: dem_sleep.wake_speed,
            wake_acceleration: dem_sleep.wake_acceleration,
            wake_on_load_change: true,
            sleep_free_spin: None,
            skin_d: 0.3,
            still_sleep: None,
            deep_sleep: Some(DeepSleep::default()),
            frozen_depth_d: None,
            air_density: 1.174,
            air_viscosity: 1.87e-5,
            von_karman: 0.4,
            roughness_d: 1.0 / 30.0,
            shields_threshold: 0.0072,
            shields_ratio: Schedule::constant(1.02),
            wind_cell_d: 0.5,
            wind_window_steps: 100,
            wind_relaxation: 0.1,
            bed_height_rule: BedHeightRule::SolidFraction,
            bed_fraction_drop: 0.5,
            lift: false,
            lift_ratio: 0.85,
            dissipation: 0.02,
            lagrangian_time: 1.0,
            c0: 6.0,
            a0: 6.0,
            chi_variance: 1.0,
            chi_time: None,
            vertical_sigma_ratio: 1.0,
            turbulence_mode: TurbulenceMode::RelativeVelocity,
            tracer_every: 10,
            feed_rate: Schedule::constant(0.0),
            feed_height_d: 10.0,
            sample_interval: 1e-3,
            airborne_height_d: 2.0,
            camera_frame: 1.0 / 30.0,
            camera_window_d: [2.0, 700.0],
            camera_threshold: 0.0,
            burst_quiescence: 0.25,
            transient: 0.0,
            snapshot_interval: 0.0,
            splash_window: 0.01,
            splash_radius_d: 5.0,
        }
    }

    /// A smaller scene for quick runs and tests: the paper's physics in a box
    /// of `lx_d × 150 D × lz_d` with `layers` bed layers.
    pub fn small(lx_d: f64, lz_d: f64, layers: f64) -> Self {
        SceneConfig {
            box_d: [lx_d, 150.0, lz_d],
            bed_layers: layers,
            camera_window_d: [2.0, 150.0],
            ..SceneConfig::paper()
        }
    }

    /// Box extents in metres `[Lx, Ly, Lz]`.
    pub fn box_size(&self) -> [f64; 3] {
        self.box_d.map(|l| l * self.diameter)
    }

    /// Footprint A = Lx Lz (m²), the area that normalises the flux.
    pub fn footprint(&self) -> f64 {
        let [lx, _, lz] = self.box_size();
        lx * lz
    }

    /// Roughness length y0 (m).
    pub fn roughness(&self) -> f64 {
        self.roughness_d * self.diameter
    }

    /// Shear velocity u* (m/s) at the given θ/θc:
    /// u* = √(θ (ρs/ρa − 1) g D).
    pub fn shear_velocity(&self, shields_ratio: f64) -> f64 {
        let s = self.grain_density / self.air_density;
        (shields_ratio * self.shields_threshold * (s - 1.0) * self.gravity * self.diameter).sqrt()
    }

    /// Flux scale ρs √((s−1) g D³) (kg m⁻¹ s⁻¹) that makes Q* = q / scale.
    pub fn flux_scale(&self) -> f64 {
        let s = self.grain_density / self.air_density;
        self.grain_density * ((s - 1.0) * self.gravity * self.diameter.powi(3)).sqrt()
    }

    /// Mass of a grain of the mean diameter (kg).
    pub fn mean_grain_mass(&self) -> f64 {
        self.grain_density * std::f64::consts::PI / 6.0 * self.diameter.powi(3)
    }

    /// ⟨ε⟩ per unit mass (m²/s³) = `dissipation` / ρa (D3).
    pub fn dissipation_per_mass(&self) -> f64 {
        self.dissipation / self.air_density
    }

    /// Tracer velocity standard deviation σu = √(C0 (⟨ε⟩/ρa) T_L0 / 2) (m/s).
    pub fn tracer_sigma(&self) -> f64 {
        (self.c0 * self.dissipation_per_mass() * self.lagrangian_time / 2.0).sqrt()
    }

    /// Expected number of grains of the bed: layers × Lx Lz / D² × φ / ((π/6)
    /// (1 + 3σ²)) with φ = 0.6 (saltation_physics.md §1).
    pub fn expected_grain_count(&self) -> f64 {
        let [lx, _, lz] = self.box_d;
        let s2 = self.diameter_sigma * self.diameter_sigma;
        self.bed_layers * lx * lz * 0.6 / (std::f64::consts::PI / 6.0 * (1.0 + 3.0 * s2))
    }

    /// Correlation time of χ (s): `chi_time`, or T_L0 when unset.
    pub fn chi_time(&self) -> f64 {
        self.chi_time.unwrap_or(self.lagrangian_time)
    }

    /// The tracer model of this scene: ⟨ε⟩ per volume (D3) with ρa and ν,
    /// the T_L0 closure (D2), C0, a0, σ_χ², T_χ and the vertical σ ratio.
    /// The one place that maps the scene onto `saltation-turbulence`.
    ///
    /// ```
    /// let model = saltation::SceneConfig::paper().tracer_model().unwrap();
    /// assert!(model.sigma_u2() > 0.0);
    /// ```
    pub fn tracer_model(
        &self,
    ) -> Result<saltation_turbulence::TracerModel, saltation_turbulence::TurbulenceError> {
        use saltation_turbulence::{A0Law, ChiTime, Closure, ModelInputs, SigmaChi2Law};
        let mut inputs = ModelInputs::from_volumetric_dissipation(
            self.dissipation,
            self.air_density,
            self.air_viscosity / self.air_density,
            Closure::LagrangianTime(self.lagrangian_time),
        )?;
        inputs.c0 = self.c0;
        inputs.a0 = A0Law::Fixed(self.a0);
        inputs.sigma_chi2 = SigmaChi2Law::Fixed(self.chi_variance);
        inputs.chi_time = ChiTime::Seconds(self.chi_time());
        inputs.anisotropy = [1.0, self.vertical_sigma_ratio, 1.0];
        inputs.build()
    }

    /// The DEM sleeping settings of the scene (`None` with sleeping off).
    pub fn sleep_config(&self) -> Option<SleepConfig> {
        self.sleep.then_some(SleepConfig {
            speed: self.sleep_speed,
            acceleration: self.sleep_acceleration,
            steps: self.sleep_steps,
            wake_speed: self.wake_speed,
            wake_acceleration: self.wake_acceleration,
            free_spin: self.sleep_free_spin,
        })
    }

    /// Fields of older versions that a scene JSON may still carry: accepted
    /// as `null` (what the metadata of older runs records, so that it still
    /// parses), an error that names the replacement otherwise.
    const RETIRED: [(&'static str, &'static str); 1] = [(
        "fixed_depth_d",
        "was removed on 2026-12-22: use `frozen_depth_d`, the frozen floor that many D \
         below h0 (it follows h0 and freezes grains at rest; behind an impact on a \
         resting bed it is the same model)",
    )];

    /// A scene from a JSON object: the fields it gives, the paper's defaults
    /// for the others ([`SceneConfig::paper`]). An unknown field is an error
    /// (a misspelt key is never silently ignored), and so is a retired field
    /// with a value (its message names the field that replaced it); a
    /// retired field set to `null`, as the metadata of older runs records
    /// it, is skipped. The scene is not validated
    /// ([`SceneConfig::validate`]).
    ///
    /// ```
    /// use saltation::SceneConfig;
    ///
    /// let s = SceneConfig::from_json(r#"{"dissipation": 0.03}"#).unwrap();
    /// assert_eq!(s, SceneConfig { dissipation: 0.03, ..SceneConfig::paper() });
    /// let typo = SceneConfig::from_json(r#"{"disipation": 0.03}"#).unwrap_err();
    /// assert!(typo.to_string().contains("unknown field `disipation`"));
    /// let old = SceneConfig::from_json(r#"{"fixed_depth_d": 4.0}"#).unwrap_err();
    /// assert!(old.to_string().contains("frozen_depth_d"));
    /// assert!(SceneConfig::from_json(r#"{"fixed_depth_d": null}"#).is_ok());
    /// ```
    pub fn from_json(json: &str) -> Result<SceneConfig, serde_json::Error> {
        SceneConfig::paper().patched(json)
    }

    /// The JSON text that a `--config` argument gives: the argument itself
    /// when it is an object written inline (it starts with `{`, after
    /// spaces), otherwise the contents of the file it names.
    ///
    /// ```
    /// use saltation::SceneConfig;
    /// use std::path::Path;
    ///
    /// let inline = SceneConfig::json_of_arg(Path::new(r#" {"dissipation": 0.03}"#)).unwrap();
    /// assert_eq!(SceneConfig::from_json(&inline).unwrap().dissipation, 0.03);
    /// assert!(SceneConfig::json_of_arg(Path::new("no-such-scene.json")).is_err());
    /// ```
    pub fn json_of_arg(arg: &std::path::Path) -> std::io::Result<String> {
        match arg.to_str() {
            Some(text) if text.trim_start().starts_with('{') => Ok(text.to_owned()),
            _ => std::fs::read_to_string(arg),
        }
    }

    /// This scene with the fields of a JSON object replaced (the others kept,
    /// unlike [`SceneConfig::from_json`], which starts from the defaults).
    /// Unknown and retired fields are errors as there.
    ///
    /// ```
    /// use saltation::SceneConfig;
    /// let mut s = SceneConfig::paper();
    /// s.dissipation = 0.03;
    /// let t = s.patched(r#"{"sleep_speed": 2e-4}"#).unwrap();
    /// assert_eq!((t.dissipation, t.sleep_speed), (0.03, 2e-4));
    /// assert!(s.patched("[1, 2]").is_err());
    /// assert!(s.patched(r#"{"sleep_sped": 2e-4}"#).is_err());
    /// ```
    pub fn patched(&self, json: &str) -> Result<SceneConfig, serde_json::Error> {
        use serde::de::Error as _;
        let mut base = serde_json::to_value(self)?;
        let patch: serde_json::Value = serde_json::from_str(json)?;
        let (Some(b), Some(p)) = (base.as_object_mut(), patch.as_object()) else {
            return Err(serde_json::Error::custom(
                "a scene patch must be a JSON object",
            ));
        };
        for (key, val) in p {
            if let Some((_, why)) = Self::RETIRED.iter().find(|(k, _)| k == key) {
                if val.is_null() {
                    continue;
                }
                return Err(serde_json::Error::custom(format!("`{key}` {why}")));
            }
            b.insert(key.clone(), val.clone());
        }
        serde_json::from_value(base)
    }

    /// The scene's contact law (bed preparation and runs).
    pub fn contact_law(&self) -> Result<LinearSpringDashpot, DemError> {
        LinearSpringDashpot::new(self.stiffness, self.restitution, self.friction)?
            .with_tangential_stiffness(self.stiffness_ratio * self.stiffness)?
            .with_tangential_damping_ratio(self.tangential_damping_ratio)
    }

    /// The DEM's rolling resistance of [`SceneConfig::rolling_resistance`]
    /// (`None` when off).
    pub fn rolling_law(&self) -> Result<Option<saltation_dem::RollingResistance>, DemError> {
        self.rolling_resistance
            .map(|r| {
                saltation_dem::RollingResistance::new(
                    self.stiffness_ratio * self.stiffness,
                    r.friction,
                    r.damping_ratio,
                )
            })
            .transpose()
    }

    /// Number of DEM steps in `seconds`, rounded to the nearest step (at least 1).
    pub fn steps_in(&self, seconds: f64) -> u64 {
        ((seconds / self.dt).round() as u64).max(1)
    }

    /// Checks every parameter; the error names the field and says why.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("box_d[0]", self.box_d[0]),
            ("box_d[1]", self.box_d[1]),
            ("box_d[2]", self.box_d[2]),
            ("bed_layers", self.bed_layers),
            ("bed_damping", self.bed_damping),
            ("bed_max_time", self.bed_max_time),
            ("diameter", self.diameter),
            ("grain_density", self.grain_density),
            ("stiffness", self.stiffness),
            ("stiffness_ratio", self.stiffness_ratio),
            ("dt", self.dt),
            ("gravity", self.gravity),
            ("skin_d", self.skin_d),
            ("sleep_speed", self.sleep_speed),
            ("sleep_acceleration", self.sleep_acceleration),
            ("sleep_steps", f64::from(self.sleep_steps)),
            ("wake_speed", self.wake_speed),
            ("wake_acceleration", self.wake_acceleration),
            ("air_density", self.air_density),
            ("air_viscosity", self.air_viscosity),
            ("von_karman", self.von_karman),
            ("roughness_d", self.roughness_d),
            ("shields_threshold", self.shields_threshold),
            ("wind_cell_d", self.wind_cell_d),
            ("lagrangian_time", self.lagrangian_time),
            ("c0", self.c0),
            ("a0", self.a0),
            ("chi_time", self.chi_time()),
            ("vertical_sigma_ratio", self.vertical_sigma_ratio),
            ("feed_height_d", self.feed_height_d),
            ("sample_interval", self.sample_interval),
            ("camera_frame", self.camera_frame),
            ("burst_quiescence", self.burst_quiescence),
            ("splash_window", self.splash_window),
            ("splash_radius_d", self.splash_radius_d),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::new(field, v, "must be finite and > 0"));
            }
        }
        let non_negative = [
            ("diameter_sigma", self.diameter_sigma),
            ("friction", self.friction),
            ("dissipation", self.dissipation),
            ("chi_variance", self.chi_variance),
            ("lift_ratio", self.lift_ratio),
            ("airborne_height_d", self.airborne_height_d),
            ("camera_threshold", self.camera_threshold),
            ("transient", self.transient),
            ("snapshot_interval", self.snapshot_interval),
            ("tangential_damping_ratio", self.tangential_damping_ratio),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::new(field, v, "must be finite and >= 0"));
            }
        }
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(ConfigError::new(
                "restitution",
                self.restitution,
                "must be in (0, 1]",
            ));
        }
        if !(self.wind_relaxation > 0.0 && self.wind_relaxation <= 1.0) {
            return Err(ConfigError::new(
                "wind_relaxation",
                self.wind_relaxation,
                "must be in (0, 1]",
            ));
        }
        if !(self.bed_fraction_drop > 0.0 && self.bed_fraction_drop < 1.0) {
            return Err(ConfigError::new(
                "bed_fraction_drop",
                self.bed_fraction_drop,
                "must be in (0, 1)",
            ));
        }
        if self.diameter_sigma >= 1.0 / 3.0 {
            return Err(ConfigError::new(
                "diameter_sigma",
                self.diameter_sigma,
                "must stay below 1/3 (diameters are truncated at ±3σ and must stay positive)",
            ));
        }
        if self.wind_window_steps == 0 {
            return Err(ConfigError::new("wind_window_steps", 0.0, "must be >= 1"));
        }
        if self.tracer_every == 0 {
            return Err(ConfigError::new("tracer_every", 0.0, "must be >= 1"));
        }
        if let Some(d) = self.frozen_depth_d
            && !(d.is_finite() && d >= 0.0)
        {
            return Err(ConfigError::new(
                "frozen_depth_d",
                d,
                "must be finite and >= 0",
            ));
        }
        if let Some(d) = self.frozen_depth_d
            && !self.sleep
        {
            return Err(ConfigError::new(
                "frozen_depth_d",
                d,
                "needs sleep on (the floor freezes grains asleep)",
            ));
        }
        if let Some(r) = &self.still_sleep {
            r.validate()?;
        }
        if let Some(t) = self.sleep_free_spin
            && !(t.is_finite() && t > 0.0)
        {
            return Err(ConfigError::new(
                "sleep_free_spin",
                t,
                "must be finite and > 0",
            ));
        }
        if let Some(c) = &self.bed_conditioning {
            c.validate()?;
        }
        if let Some(r) = &self.rolling_resistance {
            for (field, v) in [
                ("rolling_resistance.friction", r.friction),
                ("rolling_resistance.damping_ratio", r.damping_ratio),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(ConfigError::new(field, v, "must be finite and >= 0"));
                }
            }
        }
        if let Some(r) = &self.deep_sleep {
            r.validate()?;
        }
        let [lo, hi] = self.camera_window_d;
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(ConfigError::new(
                "camera_window_d",
                lo,
                "needs finite bottom < top",
            ));
        }
        if self.bed_layers + 2.0 >= self.box_d[1] {
            return Err(ConfigError::new(
                "box_d[1]",
                self.box_d[1],
                "the box must be taller than the bed",
            ));
        }
        let (rlo, _) = self.shields_ratio.range();
        if rlo < 0.0 {
            return Err(ConfigError::new(
                "shields_ratio",
                rlo,
                "θ/θc must be >= 0 at all times",
            ));
        }
        let (flo, _) = self.feed_rate.range();
        if flo < 0.0 {
            return Err(ConfigError::new(
                "feed_rate",
                flo,
                "the feed rate must be >= 0 at all times",
            ));
        }
        Ok(())
    }
}

/// A parameter of the scene is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("scene parameter `{field}` = {value}: {reason}")]
pub struct ConfigError {
    /// The field of [`SceneConfig`].
    pub field: &'static str,
    /// The value given.
    pub value: f64,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl ConfigError {
    fn new(field: &'static str, value: f64, reason: &'static str) -> Self {
        ConfigError {
            field,
            value,
            reason,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_preset_has_the_papers_numbers() {
        let s = SceneConfig::paper();
        assert_relative_eq!(
            s.footprint(),
            50.0 * 7.5 * 200e-6 * 200e-6,
            max_relative = 1e-12
        );
        assert_relative_eq!(s.roughness(), 200e-6 / 30.0, max_relative = 1e-12);
        // saltation_physics.md §2: u* = 2.104 √θ, flux scale 1.115 kg/(m s)
        assert_relative_eq!(
            s.shear_velocity(1.0),
            2.104 * 0.0072_f64.sqrt(),
            max_relative = 1e-3
        );
        assert_relative_eq!(s.flux_scale(), 1.115, max_relative = 1e-3);
        assert_relative_eq!(s.mean_grain_mass(), 1.110e-8, max_relative = 1e-3);
        // ≈ 4.8e3 grains
        assert!((4500.0..5100.0).contains(&s.expected_grain_count()));
        s.validate().unwrap();
    }

    #[test]
    fn the_calibrated_defaults_are_conditioned_beds_and_t_l0_of_one_second() {
        // docs/validation.md, `### Calibration of T_L0 (decision D2)`
        let s = SceneConfig::paper();
        assert_eq!(s.bed_conditioning, Some(BedConditioning::default()));
        assert_eq!(s.lagrangian_time.to_bits(), 1.0f64.to_bits());
        // the derived scenes inherit both; JSON `null` switches the conditioning off
        assert_eq!(
            SceneConfig::small(10.0, 5.0, 3.0).bed_conditioning,
            s.bed_conditioning
        );
        let off: SceneConfig = serde_json::from_str(r#"{"bed_conditioning": null}"#).unwrap();
        assert_eq!(off.bed_conditioning, None);
        let kept: SceneConfig = serde_json::from_str("{}").unwrap();
        assert_eq!(kept.bed_conditioning, s.bed_conditioning);
    }

    #[test]
    fn tracer_sigma_spans_the_specs_range() {
        // §7: σu ≈ 0.05–0.12 m/s over ⟨ε⟩ = 0.01–0.06 at T_L0 = 0.1 s
        let mut s = SceneConfig::paper();
        s.lagrangian_time = 0.1;
        s.dissipation = 0.01;
        assert!((0.04..0.06).contains(&s.tracer_sigma()));
        s.dissipation = 0.06;
        assert!((0.10..0.13).contains(&s.tracer_sigma()));
    }

    #[test]
    fn invalid_parameters_name_their_field() {
        let mut s = SceneConfig::paper();
        s.dissipation = f64::NAN;
        assert_eq!(s.validate().unwrap_err().field, "dissipation");
        let mut s = SceneConfig::paper();
        s.restitution = 1.5;
        assert_eq!(s.validate().unwrap_err().field, "restitution");
        let mut s = SceneConfig::paper();
        s.shields_ratio = Schedule::constant(-1.0);
        assert_eq!(s.validate().unwrap_err().field, "shields_ratio");
        let mut s = SceneConfig::paper();
        s.dt = -1.0;
        assert_eq!(s.validate().unwrap_err().field, "dt");
        let mut s = SceneConfig::paper();
        s.wake_speed = f64::NAN;
        assert_eq!(s.validate().unwrap_err().field, "wake_speed");
    }

    #[test]
    fn sleeping_thresholds_default_to_the_dem_crate_and_form_the_engines_sleep_config() {
        let mut s = SceneConfig::paper();
        assert_eq!(s.sleep_config(), Some(SleepConfig::default()));
        s.sleep_speed = 3e-4;
        s.sleep_steps = 200;
        let c = s.sleep_config().unwrap();
        assert_eq!((c.speed.to_bits(), c.steps), (3e-4f64.to_bits(), 200));
        s.sleep = false;
        assert_eq!(s.sleep_config(), None);
        // A partial JSON configuration keeps the other defaults.
        let partial: SceneConfig = serde_json::from_str(r#"{"wake_speed": 0.002}"#).unwrap();
        assert_eq!(partial.sleep_steps, SleepConfig::default().steps);
        assert_eq!(partial.wake_speed.to_bits(), 0.002f64.to_bits());
    }

    #[test]
    fn config_round_trips_through_json() {
        let s = SceneConfig::paper();
        let text = serde_json::to_string(&s).unwrap();
        let back: SceneConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(s, back);
    }
}
