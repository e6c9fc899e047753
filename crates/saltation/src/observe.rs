//! Observers: measurements taken on their own sampling interval, on plain
//! slices of the particle state (argmin-style monitors).
//!
//! The simulator hands every observer a [`Snapshot`] — positions, velocities,
//! radii, masses, the bed height h0 and (optionally) the wind profile — every
//! `every` DEM steps. Observers never touch the engine, so a user adds one by
//! implementing [`Observer`] and registering it with
//! [`Simulation::add_observer`](crate::Simulation::add_observer).
//!
//! Built in: [`TransportSeries`] (flux q, airborne count, h0 as time series),
//! [`HeightProfiles`] (time-averaged concentration, velocity, mass-flux
//! density, τg, τa, u), [`HopObserver`] (lift-off → impact statistics),
//! [`SplashObserver`] (ejecta per impact, from the hop observer's crossings),
//! [`BedHeightComparison`] (the two h0 rules side by side) and
//! [`VirtualCamera`] (a vertical laser sheet counting grains crossing it per
//! frame: the activity series the burst detector reads as it reads video).
//!
//! ```
//! use glam::DVec3;
//! use saltation::observe::{airborne_count, flux, Observer, Snapshot, TransportSeries};
//!
//! let position = [DVec3::new(0.0, 1e-3, 0.0), DVec3::new(0.0, 5e-3, 0.0)];
//! let velocity = [DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0)];
//! let radius = [1e-4, 1e-4];
//! let mass = [1e-8, 1e-8];
//! let snap = Snapshot {
//!     time: 0.0,
//!     position: &position,
//!     velocity: &velocity,
//!     radius: &radius,
//!     mass: &mass,
//!     box_size: [0.01, 0.14, 0.0015],
//!     bed_height: 2e-3,
//!     diameter: 2e-4,
//!     shields_ratio: 1.02,
//!     wind: None,
//!     lineage_bed_height: None,
//! };
//! // q = Σ m vx / (Lx Lz)
//! assert!((flux(&mass, &velocity, 0.01 * 0.0015) - 2e-8 / 1.5e-5).abs() < 1e-15);
//! assert_eq!(airborne_count(&position, 2e-3 + 2.0 * 2e-4), 1);
//! let mut series = TransportSeries::new(2.0);
//! series.observe(&snap);
//! assert_eq!(series.airborne, vec![1]);
//! ```

use glam::DVec3;

/// The wind profile as the observers see it: values on a uniform grid of
/// cells of height `cell` starting at `bottom`.
#[derive(Debug, Clone, Copy)]
pub struct WindView<'a> {
    /// Height of the bottom of the first cell (m).
    pub bottom: f64,
    /// Cell height (m).
    pub cell: f64,
    /// Mean wind speed u (m/s) at the cell faces `bottom + k cell`.
    pub speed: &'a [f64],
    /// Grain-borne shear stress τg (Pa) at the cell faces.
    pub grain_stress: &'a [f64],
    /// Air-borne shear stress τa (Pa) of the current profile per cell (the
    /// mixing-length stress ρa (κ (y − h0) du/dy)², constant in a cell);
    /// empty when unknown (then τa = τ − τg is reported).
    pub air_stress: &'a [f64],
    /// Total imposed shear stress τ = ρa u*² (Pa).
    pub total_stress: f64,
}

impl WindView<'_> {
    fn sample(values: &[f64], bottom: f64, cell: f64, y: f64) -> f64 {
        if values.is_empty() {
            return 0.0;
        }
        let s = ((y - bottom) / cell).max(0.0);
        let i = s.floor() as usize;
        if i + 1 >= values.len() {
            return values[values.len() - 1];
        }
        let f = s - i as f64;
        values[i] * (1.0 - f) + values[i + 1] * f
    }

    /// Wind speed at height `y` (linear between faces, held beyond the grid).
    pub fn speed_at(&self, y: f64) -> f64 {
        Self::sample(self.speed, self.bottom, self.cell, y)
    }

    /// Grain-borne stress at height `y`.
    pub fn grain_stress_at(&self, y: f64) -> f64 {
        Self::sample(self.grain_stress, self.bottom, self.cell, y)
    }

    /// Air-borne stress of the profile at height `y` (the cell's value);
    /// τ − τg when the view carries no air stress.
    pub fn air_stress_at(&self, y: f64) -> f64 {
        if self.air_stress.is_empty() {
            return self.total_stress - self.grain_stress_at(y);
        }
        let k = ((y - self.bottom) / self.cell).max(0.0).floor() as usize;
        self.air_stress[k.min(self.air_stress.len() - 1)]
    }
}

/// What an observer sees at one sampling instant: plain slices, indexed by
/// particle. Particle indices are stable during a run (new grains, e.g. fed
/// ones, are appended).
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a> {
    /// Simulated time (s).
    pub time: f64,
    /// Particle centres (m); x and z wrapped into the periodic box.
    pub position: &'a [DVec3],
    /// Particle velocities (m/s).
    pub velocity: &'a [DVec3],
    /// Particle radii (m).
    pub radius: &'a [f64],
    /// Particle masses (kg).
    pub mass: &'a [f64],
    /// Box extents `[Lx, Ly, Lz]` (m).
    pub box_size: [f64; 3],
    /// Bed height h0 (m).
    pub bed_height: f64,
    /// Mean grain diameter D (m).
    pub diameter: f64,
    /// θ/θc at this instant.
    pub shields_ratio: f64,
    /// The wind profile, when there is one.
    pub wind: Option<WindView<'a>>,
    /// h0 by the lineage's wind-speed rule at the last profile update (m),
    /// beside the solid-fraction `bed_height` (saltation_physics.md §6.3);
    /// `None` before the first update of a run.
    pub lineage_bed_height: Option<f64>,
}

impl Snapshot<'_> {
    /// Footprint A = Lx Lz (m²).
    pub fn footprint(&self) -> f64 {
        self.box_size[0] * self.box_size[2]
    }
}

/// A measurement taken on its own interval.
pub trait Observer: Send {
    /// Called every sampling interval with the current state.
    fn observe(&mut self, snapshot: &Snapshot<'_>);
}

/// Streamwise mass flux per unit width q = Σ m vx / A (kg m⁻¹ s⁻¹), summed in
/// particle order (reproducible).
pub fn flux(mass: &[f64], velocity: &[DVec3], footprint: f64) -> f64 {
    mass.iter().zip(velocity).map(|(m, v)| m * v.x).sum::<f64>() / footprint
}

/// Number of particles whose centre is above `height`.
pub fn airborne_count(position: &[DVec3], height: f64) -> usize {
    position.iter().filter(|p| p.y > height).count()
}

/// Time series of the transport: flux q, airborne count (centre above
/// h0 + `airborne_height_d` D), bed height h0 and θ/θc, one row per sample.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct TransportSeries {
    /// Airborne threshold above h0, in D.
    pub airborne_height_d: f64,
    /// Sample times (s).
    pub time: Vec<f64>,
    /// Flux q (kg m⁻¹ s⁻¹).
    pub flux: Vec<f64>,
    /// Airborne grains.
    pub airborne: Vec<usize>,
    /// Bed height h0 (m).
    pub bed_height: Vec<f64>,
    /// θ/θc.
    pub shields_ratio: Vec<f64>,
    /// h0 by the lineage's wind-speed rule at the last profile update (m);
    /// `None` before the first update.
    pub lineage_bed_height: Vec<Option<f64>>,
}

impl TransportSeries {
    /// An empty series; grains above h0 + `airborne_height_d` D are airborne.
    pub fn new(airborne_height_d: f64) -> Self {
        TransportSeries {
            airborne_height_d,
            ..Default::default()
        }
    }

    /// Mean flux over the samples at or after `from` (s); `None` if none.
    pub fn mean_flux(&self, from: f64) -> Option<f64> {
        mean_after(&self.time, from, self.flux.iter().copied())
    }

    /// Mean airborne count over the samples at or after `from` (s).
    pub fn mean_airborne(&self, from: f64) -> Option<f64> {
        mean_after(&self.time, from, self.airborne.iter().map(|&a| a as f64))
    }
}

fn mean_after(time: &[f64], from: f64, values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = time
        .iter()
        .zip(values)
        .filter(|(t, _)| **t >= from)
        .fold((0.0, 0usize), |(s, n), (_, v)| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

impl Observer for TransportSeries {
    fn observe(&mut self, s: &Snapshot<'_>) {
        self.time.push(s.time);
        self.flux.push(flux(s.mass, s.velocity, s.footprint()));
        self.airborne.push(airborne_count(
            s.position,
            s.bed_height + self.airborne_height_d * s.diameter,
        ));
        self.bed_height.push(s.bed_height);
        self.shields_ratio.push(s.shields_ratio);
        self.lineage_bed_height.push(s.lineage_bed_height);
    }
}

/// Time-averaged vertical profiles on a uniform grid of cells of height
/// `cell` from y = 0: solid volume fraction (grain volumes binned by centre),
/// mass-weighted mean vx, mass-flux density, and — when the snapshot carries
/// the wind — u, τg and τa at the cell centres.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct HeightProfiles {
    cell: f64,
    samples: u64,
    volume: Vec<f64>,
    mass: Vec<f64>,
    momentum: Vec<f64>,
    speed: Vec<f64>,
    grain_stress: Vec<f64>,
    air_stress: Vec<f64>,
    wind_samples: u64,
    footprint: f64,
}

/// One row of [`HeightProfiles::rows`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileRow {
    /// Cell centre height (m).
    pub y: f64,
    /// Mean solid volume fraction.
    pub concentration: f64,
    /// Mass-weighted mean streamwise velocity (m/s); 0 in empty cells.
    pub velocity: f64,
    /// Mass-flux density Σ m vx / (A Δy) (kg m⁻² s⁻¹).
    pub mass_flux: f64,
    /// Mean wind speed u (m/s).
    pub wind_speed: f64,
    /// Mean grain-borne stress τg (Pa).
    pub grain_stress: f64,
    /// Mean air-borne stress τa of the wind profile (Pa).
    pub air_stress: f64,
}

impl HeightProfiles {
    /// Profiles on `cells` cells of height `cell` (m) from y = 0.
    pub fn new(cell: f64, cells: usize) -> Self {
        HeightProfiles {
            cell,
            samples: 0,
            volume: vec![0.0; cells],
            mass: vec![0.0; cells],
            momentum: vec![0.0; cells],
            speed: vec![0.0; cells],
            grain_stress: vec![0.0; cells],
            air_stress: vec![0.0; cells],
            wind_samples: 0,
            footprint: 1.0,
        }
    }

    /// Number of samples averaged so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The time-averaged profiles, bottom to top.
    pub fn rows(&self) -> Vec<ProfileRow> {
        let n = self.samples.max(1) as f64;
        let nw = self.wind_samples.max(1) as f64;
        let cell_volume = self.footprint * self.cell;
        (0..self.volume.len())
            .map(|k| ProfileRow {
                y: (k as f64 + 0.5) * self.cell,
                concentration: self.volume[k] / n / cell_volume,
                velocity: if self.mass[k] > 0.0 {
                    self.momentum[k] / self.mass[k]
                } else {
                    0.0
                },
                mass_flux: self.momentum[k] / n / cell_volume,
                wind_speed: self.speed[k] / nw,
                grain_stress: self.grain_stress[k] / nw,
                air_stress: self.air_stress[k] / nw,
            })
            .collect()
    }
}

impl Observer for HeightProfiles {
    fn observe(&mut self, s: &Snapshot<'_>) {
        self.samples += 1;
        self.footprint = s.footprint();
        let cells = self.volume.len();
        for i in 0..s.position.len() {
            let k = (s.position[i].y / self.cell).floor();
            if k < 0.0 || k >= cells as f64 {
                continue;
            }
            let k = k as usize;
            let r = s.radius[i];
            self.volume[k] += 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            self.mass[k] += s.mass[i];
            self.momentum[k] += s.mass[i] * s.velocity[i].x;
        }
        if let Some(w) = s.wind {
            self.wind_samples += 1;
            for k in 0..cells {
                let y = (k as f64 + 0.5) * self.cell;
                let tg = w.grain_stress_at(y);
                self.speed[k] += if y > w.bottom { w.speed_at(y) } else { 0.0 };
                self.grain_stress[k] += tg;
                self.air_stress[k] += w.air_stress_at(y);
            }
        }
    }
}

/// One hop: from an upward crossing of h0 + D to the next downward crossing.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hop {
    /// Particle index.
    pub particle: usize,
    /// Time of lift-off (s).
    pub lift_off_time: f64,
    /// Hop duration (s).
    pub duration: f64,
    /// Streamwise hop length, unwrapped across the periodic box (m).
    pub length: f64,
    /// Maximum height of the centre above h0 (m).
    pub max_height: f64,
    /// Speed at lift-off (m/s).
    pub lift_off_speed: f64,
    /// Lift-off angle above the horizontal (degrees).
    pub lift_off_angle: f64,
    /// Speed at impact (m/s).
    pub impact_speed: f64,
    /// Impact angle below the horizontal (degrees).
    pub impact_angle: f64,
}

#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct HopState {
    seen: bool,
    flying: bool,
    last_x: f64,
    last_y: f64,
    travelled: f64,
    start: f64,
    max_y: f64,
    lift_speed: f64,
    lift_angle: f64,
}

/// Hop statistics (saltation_physics.md §9): lift-off = upward crossing of
/// h0 + D, impact = the next downward crossing. Streamwise lengths are
/// unwrapped with the minimal image between samples, so the sampling interval
/// must keep |vx| Δt below Lx/2 (10 DEM steps is ample).
///
/// A lift-off is a grain above the level h0 + D that moves up, and either
/// crossed the *current* level by its own motion (it was at or below it at
/// the previous sample) or moves at its rest speed or faster (a grain
/// resting or rolling on top of the surface above the level, launched;
/// [`HopObserver::DEFAULT_REST_SPEED`], the scene's `wake_speed` in a run).
/// A grain at rest that finds itself above the level because h0 moved down
/// under it does not lift off (until 2026-12-24 it did, whenever its µm/s
/// jitter pointed up: hops of 1e-10 m at 1e-6 m/s in 30-min records). An
/// impact is any fall below the current level, h0 rising past a grain at
/// rest included: a grain in flight always lands.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct HopObserver {
    rest_speed: f64,
    state: Vec<HopState>,
    seen_upto: usize,
    flying: Vec<u32>,
    /// Scratch of `observe_moved` (refilled by `merge_filtered` before each
    /// use; not in checkpoints).
    #[serde(skip)]
    visit: Vec<u32>,
    /// The last call's results ([`HopObserver::crossings`]): kept in
    /// checkpoints, as a reader may ask for them between steps.
    crossings: Vec<Crossing>,
    /// Completed hops, in the order they ended.
    pub hops: Vec<Hop>,
}

impl Default for HopObserver {
    fn default() -> Self {
        Self::new()
    }
}

impl HopObserver {
    /// Speed (m/s) below which a grain above the hop level that did not
    /// cross it is at rest, not lifting off, unless set otherwise: the
    /// scene's default wake speed, 1 mm/s. The pseudo-lift-offs it rejects
    /// moved at 1e-7 to 2e-5 m/s; the launches from above the level it
    /// keeps, at 1 mm/s to 0.15 m/s (docs/validation.md, P11).
    pub const DEFAULT_REST_SPEED: f64 = 1e-3;

    /// An observer with no hops yet.
    pub fn new() -> Self {
        Self::with_rest_speed(Self::DEFAULT_REST_SPEED)
    }

    /// The same with another rest speed (m/s): a run uses its scene's
    /// `wake_speed`, the speed below which the engine itself calls a grain
    /// at rest.
    pub fn with_rest_speed(rest_speed: f64) -> Self {
        HopObserver {
            rest_speed,
            state: Vec::new(),
            seen_upto: 0,
            flying: Vec::new(),
            visit: Vec::new(),
            crossings: Vec::new(),
            hops: Vec::new(),
        }
    }

    /// The same as [`observe`](Observer::observe) when `moved` (strictly
    /// increasing) holds every particle whose position or velocity may have
    /// changed since the previous call (e.g. those awake at some step since
    /// then): the others are at rest, so only they and the grains in flight
    /// (whose landing level h0 + D may have moved) are visited. The first
    /// call, or one with more particles than before, visits all.
    pub fn observe_moved(&mut self, s: &Snapshot<'_>, moved: &[u32]) {
        let n = s.position.len();
        if self.seen_upto < n {
            self.observe(s);
            return;
        }
        self.crossings.clear();
        let mut visit = std::mem::take(&mut self.visit);
        crate::forcing::merge_filtered(&self.flying, moved, |i| (i as usize) < n, &mut visit);
        for &i in &visit {
            self.visit_one(s, i as usize);
        }
        let state = &self.state;
        self.flying.clear();
        self.flying
            .extend(visit.iter().copied().filter(|&i| state[i as usize].flying));
        self.visit = visit;
    }

    /// The lift-offs and impacts found by the last call to
    /// [`observe`](Observer::observe) or [`observe_moved`](Self::observe_moved),
    /// in particle order: what [`SplashObserver`] reads.
    pub fn crossings(&self) -> &[Crossing] {
        &self.crossings
    }

    #[inline]
    fn visit_one(&mut self, s: &Snapshot<'_>, i: usize) {
        let level = s.bed_height + s.diameter;
        let lx = s.box_size[0];
        let st = &mut self.state[i];
        let p = s.position[i];
        let v = s.velocity[i];
        if !st.seen {
            *st = HopState {
                seen: true,
                last_x: p.x,
                last_y: p.y,
                ..HopState::default()
            };
            return;
        }
        let dx = minimal_image(p.x - st.last_x, lx);
        st.last_x = p.x;
        let was_below = st.last_y <= level;
        st.last_y = p.y;
        let above = p.y > level;
        if st.flying {
            st.travelled += dx;
            st.max_y = st.max_y.max(p.y);
            if !above {
                st.flying = false;
                self.crossings.push(Crossing {
                    particle: i,
                    kind: CrossingKind::Impact,
                    time: s.time,
                    position: p,
                    velocity: v,
                });
                self.hops.push(Hop {
                    particle: i,
                    lift_off_time: st.start,
                    duration: s.time - st.start,
                    length: st.travelled,
                    max_height: st.max_y - s.bed_height,
                    lift_off_speed: st.lift_speed,
                    lift_off_angle: st.lift_angle,
                    impact_speed: v.length(),
                    impact_angle: angle_deg(v),
                });
            }
        } else if above && v.y > 0.0 && (was_below || v.length() >= self.rest_speed) {
            st.flying = true;
            st.travelled = 0.0;
            st.start = s.time;
            st.max_y = p.y;
            st.lift_speed = v.length();
            st.lift_angle = angle_deg(v);
            self.crossings.push(Crossing {
                particle: i,
                kind: CrossingKind::LiftOff,
                time: s.time,
                position: p,
                velocity: v,
            });
        }
    }
}

fn angle_deg(v: DVec3) -> f64 {
    let h = (v.x * v.x + v.z * v.z).sqrt();
    v.y.abs().atan2(h).to_degrees()
}

fn minimal_image(d: f64, l: f64) -> f64 {
    d - l * (d / l).round()
}

impl Observer for HopObserver {
    fn observe(&mut self, s: &Snapshot<'_>) {
        let n = s.position.len();
        if self.state.len() < n {
            self.state.resize(n, HopState::default());
        }
        self.flying.clear();
        self.crossings.clear();
        for i in 0..n {
            self.visit_one(s, i);
            if self.state[i].flying {
                self.flying.push(i as u32);
            }
        }
        self.seen_upto = self.seen_upto.max(n);
    }
}

/// What a grain did when it crossed the hop level h0 + D.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CrossingKind {
    /// The start of a hop: a grain above the current level moving up that
    /// crossed it by its own motion or, above it already, moves at least at
    /// the rest speed (see [`HopObserver`]).
    LiftOff,
    /// The next downward crossing of a grain in flight: the end of its hop.
    Impact,
}

/// One crossing of the hop level h0 + D, as the [`HopObserver`] saw it at a
/// sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Crossing {
    /// Particle index.
    pub particle: usize,
    /// Lift-off or impact.
    pub kind: CrossingKind,
    /// Time of the sample that saw it (s).
    pub time: f64,
    /// Centre at that sample (m).
    pub position: DVec3,
    /// Velocity at that sample (m/s).
    pub velocity: DVec3,
}

/// The two parameters of the splash statistics (saltation_physics.md §9).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SplashConfig {
    /// A lift-off counts for an impact when it comes later by at most this
    /// time (s; default 10 ms).
    pub window: f64,
    /// ... and lies within this periodic horizontal (x, z) distance of the
    /// impact point, in mean diameters D (default 5).
    pub radius_d: f64,
}

impl Default for SplashConfig {
    fn default() -> Self {
        SplashConfig {
            window: 0.01,
            radius_d: 5.0,
        }
    }
}

/// One impact with its splash.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Impact {
    /// The impacting particle.
    pub particle: usize,
    /// Time of the impact (s): the sample at which the grain was first seen
    /// below h0 + D.
    pub time: f64,
    /// Streamwise position of the impact point (m).
    pub x: f64,
    /// Spanwise position of the impact point (m).
    pub z: f64,
    /// Impact speed (m/s).
    pub speed: f64,
    /// Impact angle below the horizontal (degrees).
    pub angle: f64,
    /// Number of ejecta: other grains lifting off within the window and the
    /// radius, each counted for one impact only.
    pub ejecta: u32,
    /// Mean lift-off speed of the ejecta (m/s); `None` without ejecta.
    pub ejecta_mean_speed: Option<f64>,
    /// Lift-off speed of the impactor itself when it took off again within
    /// the window (the rebound, anywhere); `None` if it did not.
    pub rebound_speed: Option<f64>,
    /// Whether the whole window was observed (false for impacts in the last
    /// `window` of a run).
    pub complete: bool,
}

#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct OpenImpact {
    impact: Impact,
    ejecta_speed_sum: f64,
}

/// Splash statistics (saltation_physics.md §9): an impact is the end of a
/// hop (a downward crossing of h0 + D, from the [`HopObserver`]'s
/// crossings); its ejecta are the **other** grains that lift off (upward
/// crossing of h0 + D) at most [`SplashConfig::window`] later and within
/// [`SplashConfig::radius_d`] D of the impact point, in periodic horizontal
/// distance. The impactor's own next lift-off in the window is its rebound,
/// never an ejectum, and a grain whose own impact is still in its window
/// cannot be ejected by another.
///
/// **One impact per ejectum**: a lift-off near several open impacts is
/// counted for the most recent of them (the splash follows the impact
/// within a few contact times); equal times go to the nearest, then to the
/// first impact recorded.
///
/// ```
/// use glam::DVec3;
/// use saltation::observe::{Crossing, CrossingKind, Snapshot, SplashConfig, SplashObserver};
///
/// let (p, v, r, m) = ([DVec3::ZERO; 0], [DVec3::ZERO; 0], [0.0; 0], [0.0; 0]);
/// let at = |time| Snapshot {
///     time, position: &p, velocity: &v, radius: &r, mass: &m,
///     box_size: [0.01, 0.1, 0.002], bed_height: 2e-3, diameter: 2e-4,
///     shields_ratio: 1.0, wind: None, lineage_bed_height: None,
/// };
/// let cross = |particle, kind, time, x: f64, vy: f64| Crossing {
///     particle, kind, time,
///     position: DVec3::new(x, 2.2e-3, 1e-3),
///     velocity: DVec3::new(1.0, vy, 0.0),
/// };
/// let mut splash = SplashObserver::new(SplashConfig::default());
/// splash.observe_crossings(&at(0.0), &[cross(0, CrossingKind::Impact, 0.0, 5e-3, -1.0)]);
/// // a bed grain 2 D downwind lifts off 1 ms later: one ejectum
/// splash.observe_crossings(&at(0.001), &[cross(7, CrossingKind::LiftOff, 0.001, 5.4e-3, 0.5)]);
/// splash.finish();
/// assert_eq!(splash.impacts[0].ejecta, 1);
/// ```
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SplashObserver {
    config: SplashConfig,
    open: std::collections::VecDeque<OpenImpact>,
    /// Sequence number of `open[0]`.
    first_open: u64,
    recorded: u64,
    /// Per particle: 1 + the sequence number of its last impact (0 = none).
    last_impact: Vec<u64>,
    /// Impacts whose window has closed, in the order they happened.
    pub impacts: Vec<Impact>,
}

impl SplashObserver {
    /// An observer with no impacts yet.
    pub fn new(config: SplashConfig) -> Self {
        SplashObserver {
            config,
            open: std::collections::VecDeque::new(),
            first_open: 0,
            recorded: 0,
            last_impact: Vec::new(),
            impacts: Vec::new(),
        }
    }

    /// The parameters.
    pub fn config(&self) -> SplashConfig {
        self.config
    }

    /// Reads the crossings of one sample (all at `s.time`, e.g.
    /// [`HopObserver::crossings`] after the hop observer saw `s`): closes
    /// the impacts whose window has passed, counts the lift-offs as rebounds
    /// or ejecta, then opens the new impacts. Only the crossings are
    /// visited.
    pub fn observe_crossings(&mut self, s: &Snapshot<'_>, crossings: &[Crossing]) {
        self.close_before(s.time - self.config.window, true);
        let radius = self.config.radius_d * s.diameter;
        let (lx, lz) = (s.box_size[0], s.box_size[2]);
        for c in crossings.iter().filter(|c| c.kind == CrossingKind::LiftOff) {
            let speed = c.velocity.length();
            if let Some(k) = self.open_impact_of(c.particle) {
                let own = &mut self.open[k].impact;
                own.rebound_speed = Some(speed);
                self.last_impact[c.particle] = 0;
                continue;
            }
            // the most recent earlier impact in range; ties: nearest, then first
            let mut best: Option<(usize, f64, f64)> = None;
            for (k, o) in self.open.iter().enumerate() {
                let imp = &o.impact;
                if imp.particle == c.particle || imp.time >= c.time {
                    continue;
                }
                let dx = minimal_image(c.position.x - imp.x, lx);
                let dz = minimal_image(c.position.z - imp.z, lz);
                let d = (dx * dx + dz * dz).sqrt();
                if d > radius {
                    continue;
                }
                let better = match best {
                    None => true,
                    Some((_, t, dist)) => {
                        imp.time > t || (imp.time.to_bits() == t.to_bits() && d < dist)
                    }
                };
                if better {
                    best = Some((k, imp.time, d));
                }
            }
            if let Some((k, _, _)) = best {
                let o = &mut self.open[k];
                o.impact.ejecta += 1;
                o.ejecta_speed_sum += speed;
            }
        }
        for c in crossings.iter().filter(|c| c.kind == CrossingKind::Impact) {
            if self.last_impact.len() <= c.particle {
                self.last_impact.resize(c.particle + 1, 0);
            }
            self.open.push_back(OpenImpact {
                impact: Impact {
                    particle: c.particle,
                    time: c.time,
                    x: c.position.x,
                    z: c.position.z,
                    speed: c.velocity.length(),
                    angle: angle_deg(c.velocity),
                    ejecta: 0,
                    ejecta_mean_speed: None,
                    rebound_speed: None,
                    complete: false,
                },
                ejecta_speed_sum: 0.0,
            });
            self.recorded += 1;
            self.last_impact[c.particle] = self.recorded;
        }
    }

    /// Index in `open` of the impact of `particle` still in its window.
    fn open_impact_of(&self, particle: usize) -> Option<usize> {
        let id = *self.last_impact.get(particle)?;
        (id > self.first_open).then(|| (id - 1 - self.first_open) as usize)
    }

    /// Moves the open impacts that happened before `t` to [`Self::impacts`].
    fn close_before(&mut self, t: f64, complete: bool) {
        while let Some(o) = self.open.front() {
            if complete && o.impact.time >= t {
                break;
            }
            let Some(o) = self.open.pop_front() else {
                break;
            };
            self.first_open += 1;
            let mut imp = o.impact;
            imp.complete = complete;
            imp.ejecta_mean_speed =
                (imp.ejecta > 0).then(|| o.ejecta_speed_sum / f64::from(imp.ejecta));
            self.impacts.push(imp);
        }
    }

    /// Ends the run: the impacts still in their window are recorded with
    /// what was seen so far, marked incomplete.
    pub fn finish(&mut self) {
        self.close_before(f64::INFINITY, false);
    }

    /// Means over the recorded impacts (see [`SplashSummary`]).
    pub fn summary(&self) -> SplashSummary {
        let done: Vec<&Impact> = self.impacts.iter().filter(|i| i.complete).collect();
        let mean = |v: &mut dyn Iterator<Item = f64>| {
            let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
            (n > 0).then(|| s / n as f64)
        };
        let ejecta: u64 = done.iter().map(|i| u64::from(i.ejecta)).sum();
        // (impact speed, rebound speed) of the impacts with a rebound. The
        // ratio is taken of the mean speeds: a mean of per-impact ratios is
        // unbounded, and one grain seen crossing h0 + D at micrometres per
        // second made it 16 over a 30-minute record (seed 9, μr = 0.5).
        let rebounds: Vec<(f64, f64)> = done
            .iter()
            .filter_map(|i| i.rebound_speed.map(|r| (i.speed, r)))
            .collect();
        let (sum_in, sum_out) = rebounds
            .iter()
            .fold((0.0, 0.0), |(a, b), &(i, r)| (a + i, b + r));
        let mut ratios: Vec<f64> = rebounds.iter().map(|&(i, r)| r / i).collect();
        ratios.sort_by(f64::total_cmp);
        let median = (!ratios.is_empty()).then(|| {
            let n = ratios.len();
            if n % 2 == 1 {
                ratios[n / 2]
            } else {
                0.5 * (ratios[n / 2 - 1] + ratios[n / 2])
            }
        });
        SplashSummary {
            impacts: self.impacts.len() + self.open.len(),
            complete_impacts: done.len(),
            ejecta,
            ejecta_per_impact: (!done.is_empty()).then(|| ejecta as f64 / done.len() as f64),
            impact_speed_mean: mean(&mut done.iter().map(|i| i.speed)),
            impact_angle_mean: mean(&mut done.iter().map(|i| i.angle)),
            ejecta_speed_mean: (ejecta > 0).then(|| {
                done.iter()
                    .filter_map(|i| i.ejecta_mean_speed.map(|m| m * f64::from(i.ejecta)))
                    .sum::<f64>()
                    / ejecta as f64
            }),
            rebound_fraction: (!done.is_empty()).then(|| rebounds.len() as f64 / done.len() as f64),
            rebound_ratio_mean: (sum_in > 0.0).then(|| sum_out / sum_in),
            rebound_ratio_median: median,
        }
    }
}

/// The splash statistics of a run, over the impacts whose window was
/// observed whole (`None` where there is nothing to average).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SplashSummary {
    /// Impacts recorded (incomplete ones included).
    pub impacts: usize,
    /// Impacts with their whole window observed.
    pub complete_impacts: usize,
    /// Ejecta of the complete impacts.
    pub ejecta: u64,
    /// Mean number of ejecta per complete impact.
    pub ejecta_per_impact: Option<f64>,
    /// Mean impact speed (m/s).
    pub impact_speed_mean: Option<f64>,
    /// Mean impact angle below the horizontal (degrees).
    pub impact_angle_mean: Option<f64>,
    /// Mean lift-off speed of the ejecta (m/s).
    pub ejecta_speed_mean: Option<f64>,
    /// Fraction of the impacts whose impactor took off again within the window.
    pub rebound_fraction: Option<f64>,
    /// Mean rebound speed over mean impact speed, over the impacts with a
    /// rebound (a ratio of means, weighted by impact speed like the
    /// restitution of the saltation hops; until 2026-12-24 it was the mean of
    /// the per-impact ratios, which a landing at a micrometre per second can
    /// make arbitrarily large).
    pub rebound_ratio_mean: Option<f64>,
    /// Median of the per-impact ratios rebound speed / impact speed over the
    /// impacts with a rebound.
    pub rebound_ratio_median: Option<f64>,
}

/// The two bed heights of saltation_physics.md §6.3, compared at each
/// profile update: the solid-fraction rule (the default, the h0 the run
/// uses) and the lineage's wind-speed rule (lowest level where the wind
/// integrated over one cell with the window's air stress exceeds 0.1 u*).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BedHeightComparison {
    /// Profile updates compared.
    pub updates: u64,
    sum_difference: f64,
    sum_abs_difference: f64,
    within_half_d: u64,
    last_lineage: Option<f64>,
}

impl BedHeightComparison {
    /// Records one update: the solid-fraction h0 and the lineage h0 (m), in
    /// units of the mean diameter `diameter` for the "within 0.5 D" count.
    pub fn record(&mut self, solid_fraction: f64, lineage: f64, diameter: f64) {
        let d = lineage - solid_fraction;
        self.updates += 1;
        self.sum_difference += d;
        self.sum_abs_difference += d.abs();
        if d.abs() <= 0.5 * diameter {
            self.within_half_d += 1;
        }
        self.last_lineage = Some(lineage);
    }

    /// The lineage h0 of the last update (m).
    pub fn last_lineage(&self) -> Option<f64> {
        self.last_lineage
    }

    /// Mean of lineage − solid-fraction h0 over the updates (m).
    pub fn mean_difference(&self) -> Option<f64> {
        (self.updates > 0).then(|| self.sum_difference / self.updates as f64)
    }

    /// Mean |lineage − solid-fraction h0| over the updates (m).
    pub fn mean_abs_difference(&self) -> Option<f64> {
        (self.updates > 0).then(|| self.sum_abs_difference / self.updates as f64)
    }

    /// Fraction of the updates where the two agree within 0.5 D.
    pub fn fraction_within_half_d(&self) -> Option<f64> {
        (self.updates > 0).then(|| self.within_half_d as f64 / self.updates as f64)
    }
}

/// A vertical laser sheet at x = `x` spanning heights h0 + `window_d[0]` D to
/// h0 + `window_d[1]` D across the whole span. Each sample, grains whose
/// centre went through the sheet (either way, periodic images included) inside
/// the window are counted; counts are binned into frames of `frame` seconds.
/// The per-frame counts are the activity series the burst detector reads.
///
/// Crossings are found with the minimal image between samples, so the
/// sampling interval must keep |vx| Δt below Lx/2.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct VirtualCamera {
    x: f64,
    window_d: [f64; 2],
    frame: f64,
    last_x: Vec<f64>,
    seen: Vec<bool>,
    seen_upto: usize,
    frame_index: u64,
    current: u64,
    /// Frame start times (s).
    pub frame_time: Vec<f64>,
    /// Crossings per frame.
    pub counts: Vec<u64>,
}

impl VirtualCamera {
    /// A camera with its sheet at x = `x` (m), window in D above h0, frame
    /// period `frame` (s).
    pub fn new(x: f64, window_d: [f64; 2], frame: f64) -> Self {
        VirtualCamera {
            x,
            window_d,
            frame,
            last_x: Vec::new(),
            seen: Vec::new(),
            seen_upto: 0,
            frame_index: 0,
            current: 0,
            frame_time: Vec::new(),
            counts: Vec::new(),
        }
    }

    /// Frame period (s).
    pub fn frame(&self) -> f64 {
        self.frame
    }

    /// Closes the frame in progress (call at the end of a run); a partial
    /// frame is dropped.
    pub fn finish(&mut self) {
        self.current = 0;
    }

    /// The same as [`observe`](Observer::observe) when `moved` (strictly
    /// increasing) holds every particle whose position may have changed
    /// since the previous call: a grain at rest cannot cross the sheet, so
    /// only these are visited. The first call, or one with more particles
    /// than before, visits all.
    pub fn observe_moved(&mut self, s: &Snapshot<'_>, moved: &[u32]) {
        let n = s.position.len();
        if self.seen_upto < n {
            self.observe(s);
            return;
        }
        self.advance_frames(s.time);
        for &i in moved {
            if (i as usize) < n {
                self.visit_one(s, i as usize);
            }
        }
    }

    #[inline]
    fn visit_one(&mut self, s: &Snapshot<'_>, i: usize) {
        let lx = s.box_size[0];
        let lo = s.bed_height + self.window_d[0] * s.diameter;
        let hi = s.bed_height + self.window_d[1] * s.diameter;
        let p = s.position[i];
        let prev = self.last_x[i];
        self.last_x[i] = p.x;
        if !self.seen[i] {
            self.seen[i] = true;
            return;
        }
        if p.y <= lo || p.y > hi {
            return;
        }
        let dx = minimal_image(p.x - prev, lx);
        let s0 = (prev - self.x).rem_euclid(lx);
        let crossed = if dx > 0.0 {
            s0 + dx >= lx
        } else {
            s0 + dx < 0.0
        };
        if crossed {
            self.current += 1;
        }
    }

    fn advance_frames(&mut self, t: f64) {
        // Frames [k f, (k+1) f); close every frame that ended before t.
        while (self.frame_index as f64 + 1.0) * self.frame <= t {
            self.frame_time.push(self.frame_index as f64 * self.frame);
            self.counts.push(self.current);
            self.current = 0;
            self.frame_index += 1;
        }
    }
}

impl Observer for VirtualCamera {
    fn observe(&mut self, s: &Snapshot<'_>) {
        self.advance_frames(s.time);
        let n = s.position.len();
        if self.last_x.len() < n {
            self.last_x.resize(n, 0.0);
            self.seen.resize(n, false);
        }
        for i in 0..n {
            self.visit_one(s, i);
        }
        self.seen_upto = self.seen_upto.max(n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn snap<'a>(
        t: f64,
        p: &'a [DVec3],
        v: &'a [DVec3],
        r: &'a [f64],
        m: &'a [f64],
    ) -> Snapshot<'a> {
        Snapshot {
            time: t,
            position: p,
            velocity: v,
            radius: r,
            mass: m,
            box_size: [1.0, 10.0, 1.0],
            bed_height: 1.0,
            diameter: 0.1,
            shields_ratio: 1.0,
            wind: None,
            lineage_bed_height: None,
        }
    }

    #[test]
    fn flux_is_mass_times_velocity_over_footprint() {
        let m = [1.0, 2.0];
        let v = [DVec3::new(1.0, 5.0, 0.0), DVec3::new(-0.5, 0.0, 3.0)];
        assert_relative_eq!(flux(&m, &v, 4.0), 0.0);
        let v = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)];
        assert_relative_eq!(flux(&m, &v, 2.0), 2.5);
    }

    #[test]
    fn transport_series_means_skip_the_transient() {
        let mut s = TransportSeries::new(2.0);
        let r = [0.05];
        let m = [1.0];
        for (t, vx, y) in [(0.0, 10.0, 5.0), (1.0, 1.0, 0.5), (2.0, 3.0, 5.0)] {
            let p = [DVec3::new(0.0, y, 0.0)];
            let v = [DVec3::new(vx, 0.0, 0.0)];
            s.observe(&snap(t, &p, &v, &r, &m));
        }
        assert_relative_eq!(s.mean_flux(0.5).unwrap(), 2.0);
        assert_relative_eq!(s.mean_airborne(0.5).unwrap(), 0.5);
        assert!(s.mean_flux(5.0).is_none());
    }

    #[test]
    fn hop_observer_measures_length_across_the_periodic_boundary() {
        let mut h = HopObserver::new();
        let r = [0.05];
        let m = [1.0];
        // Rise at x = 0.8, fly 1.5 box lengths downwind, land.
        let path = [
            (0.0, 0.8, 1.0, 1.0),
            (0.1, 0.9, 1.5, 1.0),
            (0.2, 0.2, 2.5, 0.0),
            (0.3, 0.6, 2.0, -1.0),
            (0.4, 0.0, 1.6, -1.0),
            (0.5, 0.3, 1.05, -1.0),
        ];
        for (t, x, y, vy) in path {
            let p = [DVec3::new(x, y, 0.0)];
            let v = [DVec3::new(3.0, vy, 0.0)];
            h.observe(&snap(t, &p, &v, &r, &m));
        }
        assert_eq!(h.hops.len(), 1);
        let hop = h.hops[0];
        assert_relative_eq!(hop.length, 1.4, epsilon = 1e-12);
        assert_relative_eq!(hop.duration, 0.4, epsilon = 1e-12);
        assert_relative_eq!(hop.max_height, 1.5, epsilon = 1e-12);
        assert_relative_eq!(
            hop.impact_angle,
            (1.0_f64 / 3.0).atan().to_degrees(),
            epsilon = 1e-9
        );
    }

    #[test]
    fn a_grain_at_rest_does_not_lift_off_when_the_bed_height_drops_under_it() {
        // Seed 9's 30-min record (μr = 0.5) held hops of 1e-10 m at 1e-6 m/s:
        // grains resting a hair below h0 + D, found above it when h0 moved
        // down, "lifted off" whenever their jitter pointed up. Here grain 0
        // rests at y = 1.099 with a jitter of +1e-6 m/s while h0 drops from
        // 1.0 to 0.998 and back; grain 1 rises through the level by itself.
        let mut h = HopObserver::new();
        let r = [0.05; 2];
        let m = [1.0; 2];
        for k in 0..8 {
            let p = [
                DVec3::new(0.2, 1.099, 0.0),
                DVec3::new(0.6, if (2..5).contains(&k) { 1.3 } else { 1.0 }, 0.0),
            ];
            let v = [DVec3::new(0.0, 1e-6, 0.0), DVec3::new(0.5, 1.0, 0.0)];
            let mut sn = snap(k as f64 * 0.01, &p, &v, &r, &m);
            sn.bed_height = if (3..6).contains(&k) { 0.998 } else { 1.0 };
            h.observe(&sn);
            assert!(
                h.crossings().iter().all(|c| c.particle == 1),
                "sample {k}: {:?}",
                h.crossings()
            );
        }
        assert_eq!(h.hops.len(), 1, "{:?}", h.hops);
        assert_eq!(h.hops[0].particle, 1);
        assert_relative_eq!(h.hops[0].lift_off_time, 0.02);
        assert_relative_eq!(h.hops[0].duration, 0.03, epsilon = 1e-12);
    }

    #[test]
    fn a_grain_on_top_of_the_surface_above_the_level_lifts_off_when_launched() {
        // Seen first at rest above the level (y = 1.15 > h0 + D = 1.1): its
        // jitter is no lift-off, a launch at 0.1 m/s (≥ the rest speed) is, and
        // the hop ends when it falls below the level.
        let mut h = HopObserver::new();
        let (r, m) = ([0.05], [1.0]);
        for k in 0..8 {
            let (y, vy) = match k {
                0..3 => (1.15, 1e-6),
                3 => (1.16, 0.1),
                4 => (1.3, 0.05),
                _ => (1.05, -0.2),
            };
            let p = [DVec3::new(0.5, y, 0.5)];
            let v = [DVec3::new(0.0, vy, 0.0)];
            h.observe(&snap(k as f64 * 0.01, &p, &v, &r, &m));
        }
        assert_eq!(h.hops.len(), 1, "{:?}", h.hops);
        assert_relative_eq!(h.hops[0].lift_off_time, 0.03);
        assert_relative_eq!(h.hops[0].lift_off_speed, 0.1);
    }

    #[test]
    fn observing_only_the_moved_grains_gives_the_hops_splashes_and_counts_of_a_full_pass() {
        // 40 grains; each sample only some move (hopping across the sheet and
        // the lift-off level), the others rest; h0 moves now and then, which
        // lands grains in flight without their moving.
        let n = 40;
        let r = vec![0.05; n];
        let m = vec![1.0; n];
        let mut p: Vec<DVec3> = (0..n)
            .map(|i| DVec3::new(i as f64 / n as f64, 0.9, 0.0))
            .collect();
        let mut v = vec![DVec3::ZERO; n];
        let (mut full_h, mut part_h) = (HopObserver::new(), HopObserver::new());
        let mut full_c = VirtualCamera::new(0.5, [0.0, 50.0], 0.5);
        let mut part_c = full_c.clone();
        let mut full_s = SplashObserver::new(SplashConfig {
            window: 0.1,
            radius_d: 3.0,
        });
        let mut part_s = full_s.clone();
        let mut moved = Vec::new();
        for k in 0..400u64 {
            moved.clear();
            for i in 0..n {
                // grain i moves during samples where (k / 7 + i) % 5 == 0
                if (k / 7 + i as u64).is_multiple_of(5) {
                    let phase = (k % 7) as f64;
                    v[i] = DVec3::new(0.3, 1.5 - 0.5 * phase, 0.0);
                    p[i].x = (p[i].x + 0.03).rem_euclid(1.0);
                    p[i].y = 0.9 + 0.4 * phase * (6.0 - phase) / 9.0;
                    moved.push(i as u32);
                } else {
                    v[i] = DVec3::ZERO;
                }
            }
            let mut sn = snap(k as f64 * 0.01, &p, &v, &r, &m);
            sn.bed_height = 1.0 + 0.1 * ((k / 50) % 3) as f64 - 0.2;
            full_h.observe(&sn);
            full_c.observe(&sn);
            part_h.observe_moved(&sn, &moved);
            part_c.observe_moved(&sn, &moved);
            full_s.observe_crossings(&sn, full_h.crossings());
            part_s.observe_crossings(&sn, part_h.crossings());
            // the samples after a move: the grain rests (not in `moved`) but
            // its velocity was zeroed, which the full pass sees too
        }
        assert!(full_h.hops.len() > 20, "{} hops", full_h.hops.len());
        assert_eq!(full_h.hops, part_h.hops);
        assert!(full_c.counts.iter().sum::<u64>() > 5);
        assert_eq!(full_c.counts, part_c.counts);
        full_s.finish();
        part_s.finish();
        assert_eq!(full_s.impacts.len(), full_h.hops.len());
        assert!(full_s.impacts.iter().map(|i| i.ejecta).sum::<u32>() > 0);
        assert_eq!(full_s.impacts, part_s.impacts);
    }

    /// Drives a HopObserver + SplashObserver over a scripted sequence of
    /// states: `path(k)` gives the (position, velocity) of every grain at
    /// sample k (times k·dt), in the test box (Lx = Lz = 1, h0 = 1, D = 0.1,
    /// so the hop level is y = 1.1 and 5 D = 0.5).
    fn splash_run(
        n: usize,
        samples: usize,
        dt: f64,
        config: SplashConfig,
        path: impl Fn(usize, usize) -> (DVec3, DVec3),
    ) -> SplashObserver {
        let r = vec![0.05; n];
        let m = vec![1.0; n];
        let mut hops = HopObserver::new();
        let mut splash = SplashObserver::new(config);
        for k in 0..samples {
            let (p, v): (Vec<DVec3>, Vec<DVec3>) = (0..n).map(|i| path(i, k)).unzip();
            let sn = snap(k as f64 * dt, &p, &v, &r, &m);
            hops.observe(&sn);
            splash.observe_crossings(&sn, hops.crossings());
        }
        splash.finish();
        splash
    }

    /// A grain at rest at (x, 1.0, z) until sample `k0`, then above the hop
    /// level moving up at `speed` (one lift-off at k0).
    fn lifts_at(x: f64, z: f64, k0: usize, k: usize, speed: f64) -> (DVec3, DVec3) {
        if k < k0 {
            (DVec3::new(x, 1.0, z), DVec3::ZERO)
        } else {
            (DVec3::new(x, 1.2, z), DVec3::new(0.0, speed, 0.0))
        }
    }

    /// A grain at rest at (x, 1.0, z) at sample 0, rising above the hop level
    /// at sample 1, falling at y = 1.5 until sample `k0`, then landed at
    /// (x, 1.0, z) with velocity (2, -1, 0) at k0 (one impact at k0), resting
    /// after.
    fn lands_at(x: f64, z: f64, k0: usize, k: usize) -> (DVec3, DVec3) {
        let at = |y| DVec3::new(x, y, z);
        match k {
            0 => (at(1.0), DVec3::ZERO),
            1 => (at(1.5), DVec3::new(2.0, 1.0, 0.0)),
            k if k < k0 => (at(1.5), DVec3::new(2.0, -1.0, 0.0)),
            k if k == k0 => (at(1.0), DVec3::new(2.0, -1.0, 0.0)),
            _ => (at(1.0), DVec3::ZERO),
        }
    }

    #[test]
    fn splash_counts_the_ejecta_in_time_and_periodic_range_of_an_impact() {
        // dt = 1 ms, window 10 ms, radius 5 D = 0.5. Grain 0 lifts off at
        // k = 1 and lands at x = 0.95, z = 0.5 at k = 5.
        // Ejecta candidates (lift-off sample, x, z):
        //  1: k = 8,  x = 0.15 (periodic distance 0.2)       -> ejectum
        //  2: k = 14, x = 0.95, z = 0.1 (z distance 0.4)      -> ejectum
        //  3: k = 16, x = 0.95 (11 ms after: out of window)   -> not
        //  4: k = 9,  x = 0.35 (0.35 - 0.95 = -0.6: image distance 0.4) -> ejectum
        //  5: k = 9,  x = 0.50 (distance 0.45 + z 0.3 -> 0.54) -> not
        //  6: k = 5,  same sample as the impact                -> not
        let path = |i: usize, k: usize| match i {
            0 => lands_at(0.95, 0.5, 5, k),
            1 => lifts_at(0.15, 0.5, 8, k, 0.3),
            2 => lifts_at(0.95, 0.1, 14, k, 0.5),
            3 => lifts_at(0.95, 0.5, 16, k, 0.7),
            4 => lifts_at(0.35, 0.5, 9, k, 0.4),
            5 => lifts_at(0.50, 0.8, 9, k, 0.9),
            _ => lifts_at(0.95, 0.5, 5, k, 0.9),
        };
        let s = splash_run(7, 30, 1e-3, SplashConfig::default(), path);
        assert_eq!(s.impacts.len(), 1);
        let imp = s.impacts[0];
        assert_eq!(imp.particle, 0);
        assert!(imp.complete);
        assert_relative_eq!(imp.time, 5e-3);
        assert_relative_eq!(imp.x, 0.95);
        assert_relative_eq!(imp.speed, 5.0_f64.sqrt());
        assert_relative_eq!(imp.angle, 0.5_f64.atan().to_degrees(), epsilon = 1e-12);
        assert_eq!(imp.ejecta, 3);
        assert_relative_eq!(imp.ejecta_mean_speed.unwrap(), (0.3 + 0.5 + 0.4) / 3.0);
        assert_eq!(imp.rebound_speed, None);
        let sum = s.summary();
        assert_eq!((sum.impacts, sum.complete_impacts, sum.ejecta), (1, 1, 3));
        assert_relative_eq!(sum.ejecta_per_impact.unwrap(), 3.0);
        // a narrower window and radius drop the late and far ones
        let narrow = SplashConfig {
            window: 0.0035,
            radius_d: 2.5,
        };
        let s = splash_run(7, 30, 1e-3, narrow, path);
        assert_eq!(s.impacts[0].ejecta, 1, "only grain 1 (3 ms, 0.2 away)");
    }

    #[test]
    fn an_ejectum_near_two_impacts_counts_once_for_the_most_recent() {
        // Impacts of grains 0 (k = 3, x = 0.5) and 1 (k = 6, x = 0.7); grain 2
        // lifts off at k = 8, x = 0.6: within range of both, counted for the
        // later impact (grain 1) only. Grain 3 lifts off at k = 4, x = 0.3:
        // only impact 0 is earlier and in range. Grain 0 lifts off again at
        // k = 9: its rebound, not an ejectum of impact 1.
        let path = |i: usize, k: usize| match i {
            0 if k <= 3 => lands_at(0.5, 0.5, 3, k),
            0 => lifts_at(0.5, 0.5, 9, k, 1.2),
            1 => lands_at(0.7, 0.5, 6, k),
            2 => lifts_at(0.6, 0.5, 8, k, 0.2),
            _ => lifts_at(0.3, 0.5, 4, k, 0.3),
        };
        let s = splash_run(4, 40, 1e-3, SplashConfig::default(), path);
        assert_eq!(s.impacts.len(), 2);
        let (a, b) = (s.impacts[0], s.impacts[1]);
        assert_eq!((a.particle, b.particle), (0, 1));
        assert_eq!((a.ejecta, b.ejecta), (1, 1));
        assert_relative_eq!(a.ejecta_mean_speed.unwrap(), 0.3);
        assert_relative_eq!(b.ejecta_mean_speed.unwrap(), 0.2);
        assert_relative_eq!(a.rebound_speed.unwrap(), 1.2);
        assert_eq!(b.rebound_speed, None);
        let sum = s.summary();
        assert_eq!(sum.ejecta, 2, "each ejectum once");
        assert_relative_eq!(sum.rebound_fraction.unwrap(), 0.5);
        assert_relative_eq!(sum.rebound_ratio_mean.unwrap(), 1.2 / 5.0_f64.sqrt());
        assert_relative_eq!(sum.rebound_ratio_median.unwrap(), 1.2 / 5.0_f64.sqrt());
    }

    /// Regression: a 30-minute record's summary gave a rebound ratio of 16.3
    /// (median 0.53) because one impact at 1.4 µm/s rebounded at 3.4 cm/s.
    #[test]
    fn a_landing_at_a_micrometre_per_second_does_not_dominate_the_rebound_ratio() {
        let impact = |speed: f64, rebound: f64| Impact {
            particle: 0,
            time: 0.0,
            x: 0.0,
            z: 0.0,
            speed,
            angle: 10.0,
            ejecta: 0,
            ejecta_mean_speed: None,
            rebound_speed: Some(rebound),
            complete: true,
        };
        let mut s = SplashObserver::new(SplashConfig::default());
        s.impacts = vec![impact(1.0, 0.6), impact(0.5, 0.3), impact(1.4e-6, 0.034)];
        let sum = s.summary();
        assert_relative_eq!(
            sum.rebound_ratio_mean.unwrap(),
            (0.6 + 0.3 + 0.034) / (1.5 + 1.4e-6)
        );
        assert!(sum.rebound_ratio_mean.unwrap() < 0.7);
        assert_relative_eq!(sum.rebound_ratio_median.unwrap(), 0.6);
    }

    #[test]
    fn impacts_still_in_their_window_at_the_end_are_marked_incomplete() {
        let path = |i: usize, k: usize| match i {
            0 => lands_at(0.5, 0.5, 5, k),
            _ => lifts_at(0.5, 0.6, 7, k, 0.5),
        };
        let s = splash_run(2, 9, 1e-3, SplashConfig::default(), path);
        assert_eq!(s.impacts.len(), 1);
        assert!(!s.impacts[0].complete);
        assert_eq!(s.impacts[0].ejecta, 1);
        let sum = s.summary();
        assert_eq!((sum.impacts, sum.complete_impacts), (1, 0));
        assert_eq!(sum.ejecta_per_impact, None);
    }

    #[test]
    fn camera_counts_each_crossing_inside_the_window_once() {
        let mut c = VirtualCamera::new(0.5, [0.0, 50.0], 1.0);
        let r = [0.05, 0.05];
        let m = [1.0, 1.0];
        let v = [DVec3::ZERO; 2];
        // grain 0 flies and crosses x = 0.5 twice per second (three samples per
        // crossing); grain 1 sits in the bed at x = 0.5 and never counts.
        let mut t = 0.0;
        let mut x: f64 = 0.0;
        while t < 3.0 - 1e-9 {
            let p = [
                DVec3::new(x.rem_euclid(1.0), 2.0, 0.0),
                DVec3::new(0.5, 0.5, 0.0),
            ];
            c.observe(&snap(t, &p, &v, &r, &m));
            t += 0.1;
            x += 0.2;
        }
        let p = [
            DVec3::new(x.rem_euclid(1.0), 2.0, 0.0),
            DVec3::new(0.5, 0.5, 0.0),
        ];
        c.observe(&snap(3.0 + 1e-9, &p, &v, &r, &m));
        assert_eq!(c.counts, vec![2, 2, 2]);
        assert_eq!(c.frame_time.len(), 3);
    }
}
