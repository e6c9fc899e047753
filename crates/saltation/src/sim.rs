//! The saltation simulator: the DEM engine, the wind with its grain feedback,
//! one turbulent tracer per grain, and the observers, advanced by one step
//! function that reads in the order of decisions.md D8 ([`Simulation::step`]).
//!
//! ```no_run
//! use saltation::bed::settled_bed;
//! use saltation::{SceneConfig, Simulation};
//!
//! let scene = SceneConfig::small(20.0, 6.0, 4.0);
//! let (bed, _) = settled_bed(&scene, 1, &std::env::temp_dir().join("saltation-beds")).unwrap();
//! let mut sim = Simulation::new(scene, &bed, 1).unwrap();
//! for _ in 0..1000 {
//!     sim.step().unwrap();
//! }
//! assert!(sim.time() > 0.0);
//! ```

use std::path::Path;

use glam::DVec3;
use saltation_dem::{
    DemError, Forcing, Gravity, LinearSpringDashpot, Particles, SimBox, SimConfig,
    Simulation as Dem, Status,
};
use saltation_turbulence::{TracerBatch, TurbulenceError};
use saltation_wind::{Air, BedRule, Lift, SolidBins, WindConfig, WindError, WindProfile};

use crate::bed::Bed;
use crate::forcing::{Feed, FluidForce, SceneForcing};
use crate::observe::{
    BedHeightComparison, HeightProfiles, HopObserver, Observer, Snapshot, SplashObserver,
    TransportSeries, VirtualCamera, WindView,
};
use crate::output::{self, OutputError};
use crate::scene::{ConfigError, SceneConfig, StillSleep, TurbulenceMode};

mod checkpoint;
pub use checkpoint::{Continuation, STATE_VERSION};

/// Why the simulation failed.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The DEM engine rejected the setup.
    #[error("DEM: {0}")]
    Dem(#[from] DemError),
    /// The bed's engine state does not fit the scene.
    #[error(transparent)]
    Bed(#[from] crate::bed::BedError),
    /// The wind profile rejected an input.
    #[error("wind: {0}")]
    Wind(#[from] WindError),
    /// The tracer model rejected an input.
    #[error("turbulence: {0}")]
    Turbulence(#[from] TurbulenceError),
    /// A simulation checkpoint could not be written or read
    /// ([`Simulation::save_state`], [`Simulation::load_state`]).
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A grain left the box or a state became non-finite.
    #[error("non-finite particle state at t = {time} s (particle {particle})")]
    NonFinite {
        /// Simulated time.
        time: f64,
        /// The first bad particle.
        particle: usize,
    },
}

/// The built-in observers of a run, sampled on their own intervals.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Observers {
    /// Flux, airborne count, h0, θ/θc every `sample_interval`.
    pub series: TransportSeries,
    /// Time-averaged height profiles every `sample_interval`.
    pub profiles: HeightProfiles,
    /// Hops, every `tracer_every` steps (fine enough to unwrap x).
    pub hops: HopObserver,
    /// The virtual camera, every `tracer_every` steps.
    pub camera: VirtualCamera,
    /// Splash statistics from the hop observer's crossings, every
    /// `tracer_every` steps.
    pub splash: SplashObserver,
    /// The solid-fraction and lineage h0 at every profile update.
    pub bed_rules: BedHeightComparison,
}

/// The saltation simulator of one scene (see the module docs).
pub struct Simulation {
    scene: SceneConfig,
    /// The seed of the tracer streams and the feeder.
    seed: u64,
    dem: Dem<LinearSpringDashpot>,
    forcing: SceneForcing,
    tracers: Option<TracerBatch>,
    tracer_subset: Vec<usize>,
    tracer_list: Vec<u32>,
    /// h0 at the last full recount of the tracer subset and the exposed grains.
    subset_h0: Option<f64>,
    solid: SolidBins,
    /// Solid bins of the grains that were not awake at the last window end,
    /// at the heights in `static_y` (NaN: not in these bins).
    solid_static: SolidBins,
    static_y: Vec<f64>,
    /// Grains awake at some step end since the last fine sample / window.
    moved_fine: Activity,
    moved_window: Activity,
    awake_now: Vec<u32>,
    scratch: Vec<u32>,
    observers: Observers,
    extra: Vec<(Box<dyn Observer>, u64)>,
    sample_every: u64,
    fine_every: u64,
    window_steps: u64,
    /// Whether the tracer period does not divide the window, so that a
    /// visit of the asleep grains can stand for fewer steps than the period
    /// and a window can start between two visits (`weigh_asleep_visit`).
    visits_split_windows: bool,
    particle_steps: u64,
    shields_ratio: f64,
    feed_rate: f64,
    air_stress: Vec<f64>,
    still: Option<StillState>,
    /// Text the checkpoint carries with the state ([`Simulation::run_notes`]).
    run_notes: String,
}

/// The displacement sleeping rule's per-grain state ([`StillSleep`]).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct StillState {
    rule: StillSleep,
    /// (displacement_d · D)².
    tol2: f64,
    /// Where each grain was when its still period began, and the step.
    anchor: Vec<DVec3>,
    since: Vec<u64>,
    /// The last check at which the grain was awake (`u64::MAX`: never).
    seen: Vec<u64>,
    /// Scratch of `sleep_still` (cleared before each use; not in checkpoints).
    #[serde(skip)]
    put: Vec<u32>,
    slept: u64,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("time", &self.dem.time())
            .field("steps", &self.dem.step_count())
            .field("grains", &self.dem.particles().len())
            .field("bed_height", &self.bed_height())
            .field("extra_observers", &self.extra.len())
            .finish_non_exhaustive()
    }
}

impl Simulation {
    /// A simulation of `scene` starting from the settled `bed`; `seed` seeds
    /// the tracer streams and the feeder.
    pub fn new(scene: SceneConfig, bed: &Bed, seed: u64) -> Result<Self, SimError> {
        scene.validate()?;
        let [lx, ly, lz] = scene.box_size();
        let particles = Particles::from_spheres(&bed.position, &bed.radius, scene.grain_density)?;
        let n = particles.len();
        let law = scene.contact_law()?;
        let config = SimConfig {
            dt: Some(scene.dt),
            sleep: scene.sleep_config(),
            skin: Some(scene.skin_d * scene.diameter),
            ..SimConfig::default()
        };
        let mut dem = match &bed.state {
            // the settled engine itself, springs and all (crate::bed)
            Some(state) => crate::bed::restore_engine(&scene, state, n, law, config)?,
            None => Dem::new(particles, SimBox::new(lx, ly, lz)?, law, config)?,
        };
        if let Some(status) = &bed.status {
            dem.particles_mut().status_mut().copy_from_slice(status);
        }
        // The scene's rolling resistance; a bed state conditioned with the
        // same one keeps its rolling springs.
        let rolling = scene.rolling_law()?;
        if dem.rolling_resistance() != rolling.as_ref() {
            dem.set_rolling_resistance(rolling);
        }

        // The wind over the bed: h0 from the solid fraction of the packing.
        let t0 = 0.0;
        let shields_ratio = scene.shields_ratio.value(t0);
        let mut wind_cfg = WindConfig::new(
            scene.shear_velocity(shields_ratio).max(f64::MIN_POSITIVE),
            scene.diameter,
            ly,
            scene.footprint(),
        )?;
        wind_cfg.air = Air {
            density: scene.air_density,
            viscosity: scene.air_viscosity,
        };
        wind_cfg.kappa = scene.von_karman;
        wind_cfg.roughness = scene.roughness();
        wind_cfg.grid = saltation_wind::Grid::new(
            0.0,
            scene.wind_cell_d * scene.diameter,
            (ly / (scene.wind_cell_d * scene.diameter)).ceil() as usize,
        )?;
        wind_cfg.window_steps = u32::try_from(scene.wind_window_steps).unwrap_or(u32::MAX);
        wind_cfg.relaxation = scene.wind_relaxation;
        wind_cfg.bed = BedRule::SolidFraction {
            fraction: scene.bed_fraction_drop,
            bulk_window: 2.0 * scene.diameter,
        };
        let mut wind = WindProfile::new(wind_cfg)?;
        let mut solid = wind.new_solid_bins();
        fill_solid(
            &mut solid,
            dem.particles().position(),
            dem.particles().radius(),
        )?;
        // One empty window to let the bed rule place h0, then the unladen log law over it.
        wind.record_step(&wind.new_stress_bins())?;
        let report = wind.update(Some(&solid))?;
        wind.set_bed_height(report.bed_height)?;
        wind.reset_to_log_law();
        // The grains at rest go into the static bins once; each window then
        // adds only the awake ones (exact: the bins are integer sums).
        let mut solid_static = wind.new_solid_bins();
        let mut static_y = vec![f64::NAN; n];
        {
            let p = dem.particles();
            for (i, ((x, r), st)) in p
                .position()
                .iter()
                .zip(p.radius())
                .zip(p.status())
                .enumerate()
            {
                if !st.is_awake() {
                    solid_static.add_sphere(x.y, *r)?;
                    static_y[i] = x.y;
                }
            }
        }

        let lift = if scene.lift {
            Lift::PressureDifference {
                ratio: scene.lift_ratio,
            }
        } else {
            Lift::Off
        };
        let mode = if scene.dissipation > 0.0 {
            scene.turbulence_mode
        } else {
            TurbulenceMode::Off
        };
        let mut fluid = FluidForce::new(wind, n, mode, lift);
        // The forces of the start (`prime`) visit the asleep grains too, for
        // one tracer period (the first window holds that visit and one
        // step of the awake grains' load more than its steps).
        fluid.asleep_steps = u32::try_from(scene.tracer_every).unwrap_or(u32::MAX);
        fluid.wake_change =
            (scene.sleep && scene.wake_on_load_change).then_some(scene.wake_acceleration);
        let tracers = if mode == TurbulenceMode::Off {
            None
        } else {
            let batch = TracerBatch::new(scene.tracer_model()?, n, seed);
            copy_tracers(&batch, &mut fluid, None);
            Some(batch)
        };
        let mut feed = Feed::new(
            scene.feed_height_d * scene.diameter,
            scene.gravity,
            scene.mean_grain_mass(),
            scene.diameter,
            seed,
        );
        feed.bed_height = fluid.wind.bed_height();
        feed.rate = scene.feed_rate.value(t0);
        let forcing = SceneForcing::new(
            Gravity::new(DVec3::new(0.0, -scene.gravity, 0.0)),
            fluid,
            feed,
        );
        let cell = scene.wind_cell_d * scene.diameter;
        let observers = Observers {
            series: TransportSeries::new(scene.airborne_height_d),
            profiles: HeightProfiles::new(cell, (ly / cell).ceil() as usize),
            hops: HopObserver::with_rest_speed(scene.wake_speed),
            camera: VirtualCamera::new(0.5 * lx, scene.camera_window_d, scene.camera_frame),
            splash: SplashObserver::new(crate::observe::SplashConfig {
                window: scene.splash_window,
                radius_d: scene.splash_radius_d,
            }),
            bed_rules: BedHeightComparison::default(),
        };
        let mut sim = Simulation {
            sample_every: scene.steps_in(scene.sample_interval),
            fine_every: scene.tracer_every,
            window_steps: scene.wind_window_steps,
            visits_split_windows: Self::visits_split_windows(&scene),
            scene,
            seed,
            dem,
            forcing,
            tracers,
            tracer_subset: Vec::new(),
            tracer_list: Vec::new(),
            subset_h0: None,
            solid,
            solid_static,
            static_y,
            moved_fine: Activity::new(n),
            moved_window: Activity::new(n),
            awake_now: Vec::new(),
            scratch: Vec::new(),
            observers,
            extra: Vec::new(),
            particle_steps: 0,
            shields_ratio,
            feed_rate: 0.0,
            air_stress: Vec::new(),
            still: None,
            run_notes: String::new(),
        };
        sim.place_deep_sleep()?;
        if let Some(rule) = sim.scene.still_sleep.filter(|_| sim.scene.sleep) {
            let tol = rule.displacement_d * sim.scene.diameter;
            sim.still = Some(StillState {
                rule,
                tol2: tol * tol,
                anchor: vec![DVec3::ZERO; n],
                since: vec![0; n],
                seen: vec![u64::MAX; n],
                put: Vec::new(),
                slept: 0,
            });
        }
        sim.air_stress = vec![0.0; sim.forcing.fluid.wind.grid().cells() + 1];
        sim.refresh_tracer_subset();
        {
            let mut f: [&mut dyn Forcing; 1] = [&mut sim.forcing];
            sim.dem.prime(&mut f);
        }
        sim.record_activity();
        sim.observe_all(true);
        Ok(sim)
    }

    /// One DEM step with everything it drives, in the order of decisions.md
    /// D8. Allocation-free (outside the observers' growing series).
    pub fn step(&mut self) -> Result<(), SimError> {
        let step = self.dem.step_count() + 1; // the step being taken
        // Controls (θ/θc, feed rate) follow their schedules.
        self.apply_schedules()?;

        // 1. Drift: first half-kick and positions (periodic x and z wrapped).
        self.dem.drift();
        // 2. Broad phase, only when some grain moved more than half the skin.
        self.dem.update_broad_phase();
        // 3. Contact forces and torques (pairs and walls).
        self.dem.compute_contacts();
        // 4. Forcings: gravity, fluid drag with the tracer velocities (and
        //    lift), feed, user forcings — one batch call. The asleep grains
        //    above h0 are visited on the tracer clock (D6), each visit
        //    loading the window for the steps it stands for.
        self.weigh_asleep_visit(step);
        self.dem.apply_forcing(&mut self.forcing);
        self.forcing.fluid.set_check_asleep(false);
        // 5. Second half-kick (and the engine's sleeping bookkeeping).
        self.dem.kick();
        // The grains that can have moved since the last fine sample / window.
        self.record_activity();
        self.particle_steps += self.awake_now.len() as u64;
        // The displacement sleeping rule (off by default), on its clock: the
        // grains it puts to sleep are in the activity sets already, so the
        // solid bins and the tracer lists below pick up their new status.
        if let Some(every) = self.still.as_ref().map(|s| s.rule.every)
            && step.is_multiple_of(every)
            && self.sleep_still(step)
        {
            self.awake_now.clear();
            self.awake_now.extend_from_slice(self.dem.awake());
        }

        // 6. Observers on their own intervals.
        self.observe_all(step.is_multiple_of(self.sample_every));
        if step.is_multiple_of(self.fine_every) {
            self.observe_fine();
        }
        // 7. Wind feedback: re-solve the profile (and h0) every window.
        if step.is_multiple_of(self.window_steps) {
            self.update_wind()?;
            self.moved_window.restart(&self.awake_now);
        }
        // 8. Tracers on their own clock, for the grains above h0.
        if step.is_multiple_of(self.scene.tracer_every) {
            self.advance_tracers()?;
        }
        if step.is_multiple_of(self.fine_every) {
            self.moved_fine.restart(&self.awake_now);
        }
        Ok(())
    }

    /// Whether the tracer period of `scene` does not divide its feedback
    /// window (`Simulation::visits_split_windows`, set by both constructors).
    fn visits_split_windows(scene: &SceneConfig) -> bool {
        !scene.wind_window_steps.is_multiple_of(scene.tracer_every)
    }

    /// The steps that a visit of the asleep grains above h0 on this step
    /// stands for in the feedback window: until the next visit on the
    /// tracer clock (the step after each tracer step) or the window's end,
    /// whichever comes first. A window that starts between two visits gets
    /// a visit of its own that only loads it (with the list of the exposed
    /// grains refreshed: h0 has just moved), so every window holds Nw steps
    /// of their load for any tracer period. With the period dividing Nw
    /// (the defaults: 10 and 100) every visit stands for one period, and a
    /// window never starts between two.
    fn weigh_asleep_visit(&mut self, step: u64) {
        if !self.visits_split_windows {
            // Every visit stands for one period, as set at the start.
            return;
        }
        let (every, window) = (self.scene.tracer_every, self.window_steps);
        let checks = self.forcing.fluid.checks_asleep();
        let starts = (step - 1).is_multiple_of(window);
        if !(checks || starts) {
            return;
        }
        let next = step + every - (step - 1) % every;
        let end = step.div_ceil(window) * window;
        let steps = next.min(end + 1) - step;
        let fluid = &mut self.forcing.fluid;
        fluid.asleep_steps = u32::try_from(steps).unwrap_or(u32::MAX);
        if !checks {
            let p = self.dem.particles();
            fluid.refresh_exposed(p.position(), p.status());
            fluid.visit_asleep_for_load();
        }
    }

    /// Puts to sleep the awake grains that stayed put ([`StillSleep`]);
    /// whether it did.
    fn sleep_still(&mut self, step: u64) -> bool {
        let Some(st) = &mut self.still else {
            return false;
        };
        let prev = step.checked_sub(st.rule.every);
        st.put.clear();
        {
            let p = self.dem.particles();
            let b = self.dem.sim_box();
            let vmax2 = st.rule.max_speed * st.rule.max_speed;
            for &i in &self.awake_now {
                let i = i as usize;
                let x = p.position()[i];
                let fresh = Some(st.seen[i]) != prev;
                st.seen[i] = step;
                if fresh || b.minimum_image(x - st.anchor[i]).length_squared() > st.tol2 {
                    st.anchor[i] = x;
                    st.since[i] = step;
                    continue;
                }
                let r = p.radius()[i];
                if step - st.since[i] >= st.rule.steps
                    && p.velocity()[i].length_squared() < vmax2
                    && p.angular_velocity()[i].length_squared() * r * r < vmax2
                {
                    st.put.push(i as u32);
                }
            }
        }
        if st.put.is_empty() || st.put.len() < st.rule.min_grains {
            return false;
        }
        // Indices come from the awake list, so none is out of range.
        let slept = self.dem.put_to_sleep(&st.put).unwrap_or(0);
        debug_assert_eq!(slept, st.put.len());
        st.slept += st.put.len() as u64;
        true
    }

    fn apply_schedules(&mut self) -> Result<(), SimError> {
        let t = self.dem.time();
        let r = self.scene.shields_ratio.value(t);
        if (r - self.shields_ratio).abs() > 0.0 {
            self.shields_ratio = r;
            let u = self.scene.shear_velocity(r).max(f64::MIN_POSITIVE);
            self.forcing.fluid.wind.set_shear_velocity(u)?;
        }
        let q = self.scene.feed_rate.value(t);
        if (q - self.feed_rate).abs() > 0.0 {
            self.feed_rate = q;
            self.forcing.feed.rate = q;
        }
        Ok(())
    }

    fn update_wind(&mut self) -> Result<(), SimError> {
        let fluid = &mut self.forcing.fluid;
        let steps = u32::try_from(self.window_steps).unwrap_or(u32::MAX);
        fluid.wind.record_steps(&fluid.window, steps)?;
        fluid.window.clear();
        // Static bins: the grains that moved or switched status since the
        // last window leave them (at their old height) and, if not awake
        // now, come back at their new height; then the awake grains on top.
        let p = self.dem.particles();
        let (pos, rad, st) = (p.position(), p.radius(), p.status());
        for &i in self.moved_window.list() {
            let i = i as usize;
            let y_old = self.static_y[i];
            if !y_old.is_nan() {
                self.solid_static.remove_sphere(y_old, rad[i])?;
                self.static_y[i] = f64::NAN;
            }
            if !st[i].is_awake() {
                self.solid_static.add_sphere(pos[i].y, rad[i])?;
                self.static_y[i] = pos[i].y;
            }
        }
        self.solid.clear();
        self.solid.merge(&self.solid_static)?;
        for &i in &self.awake_now {
            let i = i as usize;
            self.solid.add_sphere(pos[i].y, rad[i])?;
        }
        let report = fluid.wind.update(Some(&self.solid))?;
        self.observers.bed_rules.record(
            report
                .solid_fraction_bed_height
                .unwrap_or(report.bed_height),
            report.wind_speed_bed_height,
            self.scene.diameter,
        );
        self.forcing.feed.bed_height = fluid.wind.bed_height();
        self.place_deep_sleep()?;
        Ok(())
    }

    /// [`SceneConfig::deep_sleep`]: the engine's deep-sleeping height at
    /// `depth_d` D below the current h0; and [`SceneConfig::frozen_depth_d`]:
    /// the engine's frozen floor that many D below it.
    fn place_deep_sleep(&mut self) -> Result<(), SimError> {
        let h0 = self.forcing.fluid.wind.bed_height();
        if let Some(deep) = self.scene.deep_sleep.filter(|_| self.scene.sleep) {
            let below = h0 - deep.depth_d * self.scene.diameter;
            self.dem.set_deep_sleep(Some((below, deep.speed)))?;
            self.dem.set_deep_sleep_steps(deep.steps)?;
        }
        // (`validate` refuses a frozen floor without sleeping.)
        if let Some(depth) = self.scene.frozen_depth_d {
            self.dem
                .set_frozen_below(Some(h0 - depth * self.scene.diameter))?;
        }
        Ok(())
    }

    /// The grains above h0 (not fixed) whose tracers advance, and the asleep
    /// ones among them that the fluid force visits on this step: recounted
    /// when h0 changed, otherwise updated for the grains that moved.
    fn refresh_tracer_subset(&mut self) {
        let p = self.dem.particles();
        let h0 = self.forcing.fluid.wind.bed_height();
        let (pos, st) = (p.position(), p.status());
        if self.subset_h0.is_some_and(|h| h.to_bits() == h0.to_bits()) {
            let moved = self.moved_fine.list();
            let keep = |i: u32| st[i as usize] != Status::Fixed && pos[i as usize].y > h0;
            crate::forcing::merge_filtered(&self.tracer_list, moved, keep, &mut self.scratch);
            std::mem::swap(&mut self.tracer_list, &mut self.scratch);
            self.forcing.fluid.update_exposed(pos, st, moved);
        } else {
            self.tracer_list.clear();
            for (i, (x, s)) in pos.iter().zip(st).enumerate() {
                if *s != Status::Fixed && x.y > h0 {
                    self.tracer_list.push(i as u32);
                }
            }
            self.forcing.fluid.refresh_exposed(pos, st);
            self.subset_h0 = Some(h0);
        }
        self.tracer_subset.clear();
        self.tracer_subset
            .extend(self.tracer_list.iter().map(|&i| i as usize));
        self.forcing.fluid.set_check_asleep(true);
    }

    /// Adds the grains awake now to the activity sets (they move next step,
    /// or were woken this step with a new velocity).
    fn record_activity(&mut self) {
        let awake = self.dem.awake();
        // Both sets hold `awake_now` (each add and restart puts it in, and
        // `sleep_still` only shrinks it): the same awake list adds nothing.
        if awake == self.awake_now.as_slice() {
            return;
        }
        self.awake_now.clear();
        self.awake_now.extend_from_slice(awake);
        self.moved_fine.add(&self.awake_now);
        self.moved_window.add(&self.awake_now);
    }

    fn advance_tracers(&mut self) -> Result<(), SimError> {
        self.refresh_tracer_subset();
        if let Some(batch) = &mut self.tracers {
            let h = self.scene.tracer_every as f64 * self.scene.dt;
            batch.step_indices(h, &self.tracer_subset)?;
            copy_tracers(batch, &mut self.forcing.fluid, Some(&self.tracer_subset));
        }
        Ok(())
    }

    fn observe_all(&mut self, coarse: bool) {
        let step = self.dem.step_count();
        if coarse {
            self.refresh_air_stress();
        }
        // τa is refreshed on the coarse interval; user observers between
        // samples see the last refreshed values.
        let mut snap = snapshot(
            &self.dem,
            &self.forcing.fluid.wind,
            &self.scene,
            self.shields_ratio,
            Some(&self.air_stress),
        );
        snap.lineage_bed_height = self.observers.bed_rules.last_lineage();
        if coarse {
            self.observers.series.observe(&snap);
            self.observers.profiles.observe(&snap);
        }
        for (obs, every) in &mut self.extra {
            if step.is_multiple_of(*every) {
                obs.observe(&snap);
            }
        }
    }

    /// τa per wind cell, from the current profile.
    fn refresh_air_stress(&mut self) {
        let wind = &self.forcing.fluid.wind;
        for (k, a) in self.air_stress.iter_mut().enumerate() {
            *a = wind.air_stress(k);
        }
    }

    fn observe_fine(&mut self) {
        let snap = snapshot(
            &self.dem,
            &self.forcing.fluid.wind,
            &self.scene,
            self.shields_ratio,
            None,
        );
        let moved = self.moved_fine.list();
        self.observers.hops.observe_moved(&snap, moved);
        let crossings = self.observers.hops.crossings();
        self.observers.splash.observe_crossings(&snap, crossings);
        self.observers.camera.observe_moved(&snap, moved);
    }

    /// Hands `observer` the current state (with the wind profile) once, now.
    /// Useful to observe a stretch of a run chosen by the caller.
    pub fn observe_now(&mut self, observer: &mut dyn Observer) {
        self.refresh_air_stress();
        let mut snap = snapshot(
            &self.dem,
            &self.forcing.fluid.wind,
            &self.scene,
            self.shields_ratio,
            Some(&self.air_stress),
        );
        snap.lineage_bed_height = self.observers.bed_rules.last_lineage();
        observer.observe(&snap);
    }

    /// Registers a user observer, called every `every_steps` DEM steps (≥ 1).
    pub fn add_observer(&mut self, observer: Box<dyn Observer>, every_steps: u64) {
        self.extra.push((observer, every_steps.max(1)));
    }

    /// Adds a user forcing, applied after gravity, the fluid force and the feed.
    pub fn add_forcing(&mut self, forcing: Box<dyn Forcing>) {
        self.forcing.user.push(forcing);
    }

    /// Closes the observers' partial intervals (the camera's last frame).
    pub fn finish_observers(&mut self) {
        self.observers.camera.finish();
        self.observers.splash.finish();
    }

    /// The built-in observers.
    pub fn observers(&self) -> &Observers {
        &self.observers
    }

    /// The scene.
    pub fn scene(&self) -> &SceneConfig {
        &self.scene
    }

    /// Replaces the θ/θc schedule from the next step on (e.g. to branch a
    /// run loaded with [`Simulation::load_state`]: hold θ/θc, then drop it,
    /// as in the paper's Fig. 5). The schedule's times are the run's
    /// simulated times, so a schedule for a branch at t starts its knots at
    /// t or before. An invalid schedule is a [`SimError::Config`] and
    /// changes nothing.
    ///
    /// ```no_run
    /// use saltation::{Schedule, Simulation};
    /// let mut sim = Simulation::load_state_path(std::path::Path::new("run1/checkpoint.bin")).unwrap();
    /// sim.set_shields_schedule(Schedule::constant(0.94)).unwrap();
    /// ```
    pub fn set_shields_schedule(&mut self, schedule: crate::Schedule) -> Result<(), SimError> {
        self.edit_scene(|s| s.shields_ratio = schedule)
    }

    /// Replaces the feed-rate schedule from the next step on, as
    /// [`Simulation::set_shields_schedule`] does for θ/θc.
    pub fn set_feed_schedule(&mut self, schedule: crate::Schedule) -> Result<(), SimError> {
        self.edit_scene(|s| s.feed_rate = schedule)
    }

    /// Replaces the turbulence from the next step on: the mean dissipation
    /// ⟨ε⟩ (kg m⁻¹ s⁻³, as [`SceneConfig::dissipation`]) and the calibration
    /// knob T_L0 (s, [`SceneConfig::lagrangian_time`]). Every grain's
    /// tracer is redrawn from the new model's stationary state with its own
    /// stream (`TracerBatch::set_model`): a branch of a run loaded with
    /// [`Simulation::load_state`] to other turbulence, e.g. several ⟨ε⟩
    /// from one bed (paired runs). The run must have tracers (⟨ε⟩ > 0 at
    /// its start) and keep them (⟨ε⟩ > 0); an invalid value is a
    /// [`SimError::Config`] (or a turbulence error) and changes nothing.
    ///
    /// ```no_run
    /// use saltation::Simulation;
    /// let mut sim = Simulation::load_state_path(std::path::Path::new("run1/checkpoint.bin")).unwrap();
    /// sim.set_turbulence(0.04, sim.scene().lagrangian_time).unwrap();
    /// ```
    pub fn set_turbulence(
        &mut self,
        dissipation: f64,
        lagrangian_time: f64,
    ) -> Result<(), SimError> {
        let mut scene = self.scene.clone();
        scene.dissipation = dissipation;
        scene.lagrangian_time = lagrangian_time;
        scene.validate()?;
        if self.tracers.is_none() || dissipation <= 0.0 {
            return Err(SimError::Config(ConfigError {
                field: "dissipation",
                value: dissipation,
                reason: "a turbulence branch needs tracers before and after it: ⟨ε⟩ > 0 at the \
                         run's start and in the branch",
            }));
        }
        let model = scene.tracer_model()?;
        if let Some(batch) = &mut self.tracers {
            batch.set_model(model);
            copy_tracers(batch, &mut self.forcing.fluid, None);
        }
        self.scene = scene;
        Ok(())
    }

    /// Applies `edit` to the scene if the result is valid; else nothing
    /// changes. For the run controls that the step reads from the scene
    /// (the schedules), not for what the setup built from it.
    fn edit_scene(&mut self, edit: impl FnOnce(&mut SceneConfig)) -> Result<(), SimError> {
        let mut scene = self.scene.clone();
        edit(&mut scene);
        scene.validate()?;
        self.scene = scene;
        Ok(())
    }

    /// The seed of the tracer streams and the feeder (and, in a run, of the bed).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Text that a checkpoint ([`Simulation::save_state`]) carries with the
    /// state and that the simulation itself never reads: the run driver
    /// ([`crate::run`]) keeps the run's legs there, as JSON; empty for a new
    /// simulation.
    pub fn run_notes(&self) -> &str {
        &self.run_notes
    }

    /// Replaces [`Simulation::run_notes`].
    ///
    /// ```no_run
    /// use saltation::Simulation;
    /// let mut sim = Simulation::load_state_path(std::path::Path::new("run1/checkpoint.bin")).unwrap();
    /// sim.set_run_notes(r#"{"operator": "tunnel run 7"}"#.to_owned());
    /// let mut saved = Vec::new();
    /// sim.save_state(&mut saved).unwrap();
    /// let back = saltation::Simulation::load_state(saved.as_slice()).unwrap();
    /// assert_eq!(back.run_notes(), sim.run_notes());
    /// ```
    pub fn set_run_notes(&mut self, notes: String) {
        self.run_notes = notes;
    }

    /// The DEM engine (state, pair list, statuses).
    pub fn dem(&self) -> &Dem<LinearSpringDashpot> {
        &self.dem
    }

    /// The wind profile.
    pub fn wind(&self) -> &WindProfile {
        &self.forcing.fluid.wind
    }

    /// The composed forcing (gravity, fluid, feed, user).
    pub fn forcing(&self) -> &SceneForcing {
        &self.forcing
    }

    /// The tracers, when turbulence is on.
    pub fn tracers(&self) -> Option<&TracerBatch> {
        self.tracers.as_ref()
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.dem.time()
    }

    /// DEM steps taken.
    pub fn steps(&self) -> u64 {
        self.dem.step_count()
    }

    /// Current bed height h0 (m).
    pub fn bed_height(&self) -> f64 {
        self.forcing.fluid.wind.bed_height()
    }

    /// Number of grains.
    pub fn grain_count(&self) -> usize {
        self.dem.particles().len()
    }

    /// Number of awake grains now.
    pub fn awake_count(&self) -> usize {
        self.dem
            .particles()
            .status()
            .iter()
            .filter(|s| s.is_awake())
            .count()
    }

    /// Σ over steps of the awake grains integrated.
    pub fn particle_steps(&self) -> u64 {
        self.particle_steps
    }

    /// Grains put to sleep by the displacement rule
    /// ([`SceneConfig::still_sleep`]) so far (0 when it is off).
    pub fn still_slept(&self) -> u64 {
        self.still.as_ref().map_or(0, |s| s.slept)
    }

    /// θ/θc now.
    pub fn shields_ratio(&self) -> f64 {
        self.shields_ratio
    }

    /// Current flux q (kg m⁻¹ s⁻¹).
    pub fn flux(&self) -> f64 {
        let p = self.dem.particles();
        crate::observe::flux(p.mass(), p.velocity(), self.scene.footprint())
    }

    /// Checks that every particle state is finite.
    pub fn check_finite(&self) -> Result<(), SimError> {
        let p = self.dem.particles();
        match p
            .position()
            .iter()
            .zip(p.velocity())
            .position(|(x, v)| !(x.is_finite() && v.is_finite()))
        {
            Some(i) => Err(SimError::NonFinite {
                time: self.time(),
                particle: i,
            }),
            None => Ok(()),
        }
    }

    /// Writes the particles as a VTK file (see [`output::write_vtk`]).
    pub fn write_vtk(&self, path: &Path) -> Result<(), OutputError> {
        let p = self.dem.particles();
        let status: Vec<u8> = p.status().iter().map(|s| *s as u8).collect();
        output::write_vtk(
            path,
            self.time(),
            p.position(),
            p.velocity(),
            p.radius(),
            &status,
        )
    }
}

/// A set of particle indices collected over several steps, each once; read
/// back in ascending order.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Activity {
    mark: Vec<u64>,
    epoch: u64,
    list: Vec<u32>,
    sorted: bool,
}

impl Activity {
    fn new(n: usize) -> Self {
        Activity {
            mark: vec![0; n],
            epoch: 1,
            list: Vec::new(),
            sorted: true,
        }
    }

    fn add(&mut self, indices: &[u32]) {
        for &i in indices {
            let m = &mut self.mark[i as usize];
            if *m != self.epoch {
                *m = self.epoch;
                self.list.push(i);
                self.sorted = false;
            }
        }
    }

    /// Empties the set, then adds `indices`.
    fn restart(&mut self, indices: &[u32]) {
        self.epoch += 1;
        self.list.clear();
        self.sorted = true;
        self.add(indices);
    }

    /// The set, ascending.
    fn list(&mut self) -> &[u32] {
        if !self.sorted {
            self.list.sort_unstable();
            self.sorted = true;
        }
        &self.list
    }
}

fn fill_solid(solid: &mut SolidBins, position: &[DVec3], radius: &[f64]) -> Result<(), WindError> {
    solid.clear();
    for (p, r) in position.iter().zip(radius) {
        solid.add_sphere(p.y, *r)?;
    }
    Ok(())
}

fn copy_tracers(batch: &TracerBatch, fluid: &mut FluidForce, subset: Option<&[usize]>) {
    let (ux, uy, uz) = (batch.velocity(0), batch.velocity(1), batch.velocity(2));
    let (ax, ay, az) = (
        batch.acceleration(0),
        batch.acceleration(1),
        batch.acceleration(2),
    );
    let mut put = |i: usize| {
        fluid.tracer_velocity[i] = DVec3::new(ux[i], uy[i], uz[i]);
        fluid.tracer_acceleration[i] = DVec3::new(ax[i], ay[i], az[i]);
    };
    match subset {
        Some(s) => s.iter().for_each(|&i| put(i)),
        None => (0..ux.len()).for_each(put),
    }
}

/// The state the observers see, borrowed from the engine and the wind; with
/// `air_stress` (τa per cell, filled by the caller) it carries the profile too.
fn snapshot<'a>(
    dem: &'a Dem<LinearSpringDashpot>,
    wind: &'a WindProfile,
    scene: &SceneConfig,
    shields_ratio: f64,
    air_stress: Option<&'a [f64]>,
) -> Snapshot<'a> {
    let p = dem.particles();
    let grid = wind.grid();
    Snapshot {
        time: dem.time(),
        position: p.position(),
        velocity: p.velocity(),
        radius: p.radius(),
        mass: p.mass(),
        box_size: scene.box_size(),
        bed_height: wind.bed_height(),
        diameter: scene.diameter,
        shields_ratio,
        lineage_bed_height: None,
        wind: air_stress.map(|air_stress| WindView {
            bottom: grid.bottom(),
            cell: grid.dy(),
            speed: wind.node_speeds(),
            grain_stress: wind.grain_stress(),
            air_stress,
            total_stress: wind.shear_stress(),
        }),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::bed::settled_bed;
    use crate::schedule::Schedule;

    /// A displacement sleeping rule loose enough that the tiny bed's
    /// grains qualify within 10 ms.
    fn loose_still_sleep() -> StillSleep {
        StillSleep {
            displacement_d: 1e-3,
            steps: 200,
            max_speed: 1e-2,
            every: 100,
            min_grains: 1,
        }
    }

    /// The tests' bed cache, under the workspace's target folder.
    pub(crate) fn test_beds() -> std::path::PathBuf {
        std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../target"))
            .join("saltation-test-beds")
    }

    pub(crate) fn windy_tiny_scene() -> SceneConfig {
        // A tiny bed under a strong wind: grains move, fall asleep and wake.
        let mut scene = SceneConfig::small(10.0, 5.0, 3.0);
        scene.box_d[1] = 60.0;
        scene.camera_window_d = [2.0, 60.0];
        scene.shields_ratio = Schedule::constant(3.0);
        scene.dissipation = 0.05;
        scene
    }

    #[test]
    fn incremental_solid_bins_and_tracer_lists_equal_a_full_recount() {
        check_incremental_sets(windy_tiny_scene());
    }

    #[test]
    fn still_sleep_puts_grains_to_sleep_and_keeps_the_incremental_sets_exact() {
        let mut scene = windy_tiny_scene();
        scene.still_sleep = Some(loose_still_sleep());
        let sim = check_incremental_sets(scene);
        assert!(sim.still_slept() > 0, "the rule put nobody to sleep");
    }

    #[test]
    fn the_scenes_rolling_resistance_reaches_the_engine_and_its_conditioned_bed_keeps_the_springs()
    {
        use crate::bed::cache_path;
        use crate::scene::Rolling;
        let scene = windy_tiny_scene();
        assert!(scene.bed_conditioning.is_some() && scene.rolling_resistance.is_none());
        let mut rolling = scene.clone();
        rolling.rolling_resistance = Some(Rolling {
            friction: 0.2,
            ..Rolling::default()
        });
        let cache = test_beds();
        assert_ne!(
            cache_path(&scene, 3, &cache).unwrap(),
            cache_path(&rolling, 3, &cache).unwrap(),
            "a bed conditioned with rolling resistance has a key of its own"
        );
        let (plain_bed, _) = settled_bed(&scene, 3, &cache).unwrap();
        let plain = Simulation::new(scene.clone(), &plain_bed, 3).unwrap();
        assert!(plain.dem.rolling_resistance().is_none());
        let (bed, _) = settled_bed(&rolling, 3, &cache).unwrap();
        let sim = Simulation::new(rolling.clone(), &bed, 3).unwrap();
        let law = sim.dem.rolling_resistance().copied().unwrap();
        approx::assert_relative_eq!(law.friction(), 0.2);
        approx::assert_relative_eq!(law.damping_ratio(), 0.3);
        approx::assert_relative_eq!(law.stiffness(), scene.stiffness_ratio * scene.stiffness);
        // The conditioning ran with it: the run starts with the springs it
        // loaded. The same bed with another μr: the law is replaced and the
        // springs start at zero, so after the start's force evaluation they
        // hold one step's increment of a bed at rest.
        let load = |sim: &Simulation| {
            let h = sim.dem.rolling_histories();
            h.iter().map(|h| h.length()).sum::<f64>()
        };
        rolling.rolling_resistance = Some(Rolling::default());
        let other = Simulation::new(rolling, &bed, 3).unwrap();
        approx::assert_relative_eq!(other.dem.rolling_resistance().unwrap().friction(), 0.1);
        let (kept, reset) = (load(&sim), load(&other));
        assert!(
            kept > 100.0 * reset,
            "springs kept {kept:e}, reset {reset:e}"
        );
    }

    #[test]
    fn deep_sleep_is_on_by_default_follows_h0_and_is_absent_when_off() {
        use crate::scene::DeepSleep;
        let mut scene = windy_tiny_scene();
        assert_eq!(scene.deep_sleep, Some(DeepSleep::default()));
        scene.deep_sleep = None;
        let cache = test_beds();
        let (bed, _) = settled_bed(&scene, 3, &cache).unwrap();
        let plain = Simulation::new(scene.clone(), &bed, 3).unwrap();
        assert_eq!(plain.dem.deep_sleep(), None);
        scene.deep_sleep = Some(DeepSleep::default());
        let mut sim = Simulation::new(scene.clone(), &bed, 3).unwrap();
        for _ in 0..3 * sim.window_steps {
            sim.step().unwrap();
            let (below, speed) = sim.dem.deep_sleep().unwrap();
            let h0 = sim.bed_height();
            assert_eq!(below.to_bits(), (h0 - 2.0 * scene.diameter).to_bits());
            assert_eq!(speed.to_bits(), DeepSleep::default().speed.to_bits());
        }
        scene.sleep = false;
        let off = Simulation::new(scene.clone(), &bed, 3).unwrap();
        assert_eq!(off.dem.deep_sleep(), None);
        for (bad, field) in [
            (
                DeepSleep {
                    speed: 0.0,
                    ..DeepSleep::default()
                },
                "deep_sleep.speed",
            ),
            (
                DeepSleep {
                    depth_d: f64::NAN,
                    ..DeepSleep::default()
                },
                "deep_sleep.depth_d",
            ),
            (
                DeepSleep {
                    steps: Some(0),
                    ..DeepSleep::default()
                },
                "deep_sleep.steps",
            ),
        ] {
            scene.deep_sleep = Some(bad);
            assert_eq!(scene.validate().unwrap_err().field, field);
        }
    }

    #[test]
    fn frozen_floor_is_off_by_default_follows_h0_when_on_and_needs_sleeping() {
        let mut scene = windy_tiny_scene();
        assert_eq!(scene.frozen_depth_d, None);
        let cache = test_beds();
        let (bed, _) = settled_bed(&scene, 3, &cache).unwrap();
        let plain = Simulation::new(scene.clone(), &bed, 3).unwrap();
        assert_eq!(plain.dem.frozen_below(), None);
        scene.frozen_depth_d = Some(4.0);
        let mut sim = Simulation::new(scene.clone(), &bed, 3).unwrap();
        for _ in 0..3 * sim.window_steps {
            sim.step().unwrap();
            let below = sim.dem.frozen_below().unwrap();
            let h0 = sim.bed_height();
            assert_eq!(below.to_bits(), (h0 - 4.0 * scene.diameter).to_bits());
        }
        // Without sleeping the floor would freeze nothing: an error, not a no-op.
        scene.sleep = false;
        assert_eq!(scene.validate().unwrap_err().field, "frozen_depth_d");
        assert!(Simulation::new(scene.clone(), &bed, 3).is_err());
        scene.sleep = true;
        for bad in [f64::NAN, -1.0, f64::INFINITY] {
            scene.frozen_depth_d = Some(bad);
            assert_eq!(scene.validate().unwrap_err().field, "frozen_depth_d");
        }
    }

    #[test]
    fn still_sleep_rejects_bad_thresholds() {
        let mut scene = SceneConfig::paper();
        for (rule, field) in [
            (
                StillSleep {
                    displacement_d: f64::NAN,
                    ..StillSleep::default()
                },
                "still_sleep.displacement_d",
            ),
            (
                StillSleep {
                    max_speed: 0.0,
                    ..StillSleep::default()
                },
                "still_sleep.max_speed",
            ),
            (
                StillSleep {
                    steps: 0,
                    ..StillSleep::default()
                },
                "still_sleep.steps",
            ),
            (
                StillSleep {
                    every: 0,
                    ..StillSleep::default()
                },
                "still_sleep.every",
            ),
        ] {
            scene.still_sleep = Some(rule);
            assert_eq!(scene.validate().unwrap_err().field, field);
        }
    }

    fn state_bytes(sim: &Simulation) -> Vec<u8> {
        let mut b = Vec::new();
        sim.save_state(&mut b).unwrap();
        b
    }

    #[test]
    fn a_loaded_state_continues_bit_identically_with_feed_still_sleep_and_tracers() {
        check_continuation(fed_scene());
    }

    #[test]
    fn a_loaded_state_continues_bit_identically_with_rolling_resistance() {
        let mut scene = fed_scene();
        scene.rolling_resistance = Some(crate::scene::Rolling {
            friction: 0.5,
            ..crate::scene::Rolling::default()
        });
        check_continuation(scene);
    }

    /// The windy tiny scene with a feed and the displacement rule: the
    /// feeder's stream and pending mass, and the rule's per-grain clocks,
    /// are part of the state too. Low launches, a low camera window and
    /// short frames: hops end, and cross the camera, within 28 ms.
    fn fed_scene() -> SceneConfig {
        let mut scene = windy_tiny_scene();
        scene.feed_rate = Schedule::constant(0.05);
        scene.feed_height_d = 2.5;
        scene.camera_window_d = [1.0, 60.0];
        scene.camera_frame = 0.002;
        scene.still_sleep = Some(loose_still_sleep());
        scene
    }

    /// Runs `scene` 28 037 steps straight and, beside it, 3 037 steps, a
    /// save and a load, and 25 000 steps: both end with the same bytes of
    /// state (engine, wind, tracers, feeder, observers' records).
    fn check_continuation(scene: SceneConfig) {
        let cache = test_beds();
        let (bed, _) = settled_bed(&scene, 3, &cache).unwrap();
        let mut straight = Simulation::new(scene, &bed, 3).unwrap();
        // Saved between windows and tracer steps (step 3 037), where the
        // incremental sets and the feedback window are half filled.
        for _ in 0..3_037 {
            straight.step().unwrap();
        }
        straight.set_run_notes("{\"legs\": \"ü\"}".to_owned());
        let saved = state_bytes(&straight);
        let mut resumed = Simulation::load_state(saved.as_slice()).unwrap();
        assert_eq!(resumed.run_notes(), straight.run_notes());
        assert_eq!(
            state_bytes(&resumed),
            saved,
            "a loaded state saves the same bytes"
        );
        assert_eq!((resumed.steps(), resumed.seed()), (3_037, 3));
        let (_, check) = Simulation::load_state_checked(saved.as_slice()).unwrap();
        assert_eq!(
            check,
            Continuation::Same {
                steps: straight.probe_steps()
            }
        );
        for _ in 0..25_000 {
            straight.step().unwrap();
            resumed.step().unwrap();
        }
        let (a, b) = (straight.observers(), resumed.observers());
        assert!(
            !a.hops.hops.is_empty()
                && a.camera.counts.iter().sum::<u64>() > 0
                && straight.forcing().feed.launched() > 0
                && straight.still_slept() > 0,
            "no hop, crossing, launch or still grain: the test exercised too little"
        );
        assert_eq!(a.camera.counts, b.camera.counts);
        assert_eq!(state_bytes(&resumed), state_bytes(&straight));
    }

    #[test]
    fn bad_states_are_typed_errors() {
        let scene = windy_tiny_scene();
        let cache = test_beds();
        let (bed, _) = settled_bed(&scene, 3, &cache).unwrap();
        let sim = Simulation::new(scene, &bed, 3).unwrap();
        let saved = state_bytes(&sim);
        let message = |bytes: &[u8]| match Simulation::load_state(bytes) {
            Err(SimError::Checkpoint(m)) => m,
            Err(e) => panic!("not a checkpoint error: {e}"),
            Ok(_) => panic!("a bad state loaded"),
        };
        assert!(message(b"SALT").contains("too short"));
        assert!(message(b"SALTDEM\0\x02\0\0\0rest").contains("bad magic"));
        let mut v9 = saved.clone();
        v9[8] = 9;
        assert!(message(&v9).contains("unsupported checkpoint version 9"));
        for cut in [13, saved.len() / 2, saved.len() - 1] {
            let m = message(&saved[..cut]);
            assert!(m.contains("truncated"), "cut at {cut}: {m}");
        }
        let mut longer = saved.clone();
        longer.push(0);
        assert!(message(&longer).contains("truncated or extended"));
        // One byte changed anywhere in the state: the hash says so.
        for at in [20, saved.len() / 3, saved.len() - 17] {
            let mut flipped = saved.clone();
            flipped[at] ^= 0x10;
            let m = message(&flipped);
            assert!(m.contains("corrupt checkpoint"), "byte {at}: {m}");
        }
    }

    #[test]
    fn a_turbulence_branch_redraws_the_tracers_from_the_new_model_and_refuses_bad_values() {
        let scene = windy_tiny_scene();
        let (bed, _) = settled_bed(&scene, 3, &test_beds()).unwrap();
        let mut sim = Simulation::new(scene.clone(), &bed, 3).unwrap();
        for _ in 0..200 {
            sim.step().unwrap();
        }
        let before = state_bytes(&sim);
        for (eps, tl) in [
            (f64::NAN, 1.0),
            (0.0, 1.0),
            (0.05, -1.0),
            (0.05, f64::INFINITY),
        ] {
            let e = sim.set_turbulence(eps, tl).unwrap_err();
            assert!(matches!(e, SimError::Config(_)), "({eps}, {tl}): {e}");
        }
        assert_eq!(
            state_bytes(&sim),
            before,
            "a refused branch changed the state"
        );
        sim.set_turbulence(0.2, 0.5).unwrap();
        assert_eq!(
            (sim.scene().dissipation, sim.scene().lagrangian_time),
            (0.2, 0.5)
        );
        let batch = sim.tracers().unwrap();
        let mut expected = scene.clone();
        expected.dissipation = 0.2;
        expected.lagrangian_time = 0.5;
        let model = expected.tracer_model().unwrap();
        assert_eq!(
            batch.model().sigma_u2().to_bits(),
            model.sigma_u2().to_bits()
        );
        // The fluid force reads the new tracers at once.
        let fluid = &sim.forcing().fluid;
        for i in 0..sim.grain_count() {
            assert_eq!(
                fluid.tracer_velocity[i].x.to_bits(),
                batch.velocity(0)[i].to_bits()
            );
        }
        sim.step().unwrap();
        // No tracers to branch: a run without turbulence.
        let mut still_air = scene;
        still_air.dissipation = 0.0;
        let mut calm = Simulation::new(still_air, &bed, 3).unwrap();
        assert!(matches!(
            calm.set_turbulence(0.05, 1.0),
            Err(SimError::Config(_))
        ));
    }

    /// A checkpoint of format `version` with `record` (record and probe for
    /// format 2) and a trailer that fits it.
    pub(crate) fn with_trailer(version: u32, record: &[u8]) -> Vec<u8> {
        let hash = record.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        });
        let mut file = b"SALTSIM\0".to_vec();
        file.extend(version.to_le_bytes());
        file.extend(record);
        file.extend((record.len() as u64).to_le_bytes());
        file.extend(hash.to_le_bytes());
        file
    }

    #[test]
    fn a_probe_this_build_does_not_reproduce_reads_as_other_arithmetic() {
        let scene = windy_tiny_scene();
        let (bed, _) = settled_bed(&scene, 3, &test_beds()).unwrap();
        let mut sim = Simulation::new(scene, &bed, 3).unwrap();
        for _ in 0..500 {
            sim.step().unwrap();
        }
        let saved = state_bytes(&sim);
        let steps = sim.probe_steps();
        let (_, check) = Simulation::load_state_checked(saved.as_slice()).unwrap();
        assert_eq!(check, Continuation::Same { steps });
        // The record and probe between the 12-byte head and the trailer.
        let inner = &saved[12..saved.len() - 16];
        let (record, probe) = inner.split_at(inner.len() - 16);
        assert_eq!(probe[..8], steps.to_le_bytes());
        // The hash another build would have reached.
        let mut other = inner.to_vec();
        other[inner.len() - 1] ^= 1;
        let (loaded, check) =
            Simulation::load_state_checked(with_trailer(2, &other).as_slice()).unwrap();
        assert_eq!(check, Continuation::Differs { steps });
        assert_eq!(loaded.steps(), 500);
        // No probe (a writer that could not step the state, or one that
        // left it out), and format 1.
        let mut none = record.to_vec();
        none.extend([0u8; 16]);
        let mut unprobed = Vec::new();
        sim.save_state_unprobed(&mut unprobed).unwrap();
        assert_eq!(unprobed, with_trailer(2, &none));
        // Format 1 had no run notes (the last byte here: an empty string).
        assert_eq!(record.last(), Some(&0));
        let v1 = &record[..record.len() - 1];
        for file in [with_trailer(2, &none), with_trailer(1, v1)] {
            let (loaded, check) = Simulation::load_state_checked(file.as_slice()).unwrap();
            assert_eq!(check, Continuation::Unknown);
            assert_eq!(state_bytes(&loaded), saved, "the same state");
        }
    }

    #[test]
    fn the_asleep_grains_load_every_feedback_window_the_same_for_any_tracer_period() {
        // A quiet tiny bed in the mean wind alone (no tracers): its exposed
        // grains sleep, so the fluid force of each is the same at every
        // visit of a window, and only the count of steps a visit stands for
        // can differ between tracer periods. Regression: each visit stood for
        // one period, so with a period of 30 steps the windows of 100 held
        // 90 or 120 steps of that load, and with 300 two windows in three
        // held none: the near-bed wind blew as over a bare bed between
        // visits, and quiet μr-0.5 paper beds entrained far more often
        // (docs/speed-vs-error.md, `### Tracer sub-cycling in the coupled
        // simulator`). No wake by the wind (`wake_acceleration` 100 g), so
        // that the statuses, and so the grains visited, are the same at
        // every period.
        let mut scene = SceneConfig::small(10.0, 5.0, 3.0);
        scene.dissipation = 0.0;
        scene.shields_ratio = Schedule::constant(0.5);
        scene.wake_acceleration = 1e3;
        let cache = test_beds();
        let (bed, _) = settled_bed(&scene, 3, &cache).unwrap();
        let run = |every: u64| {
            let mut scene = scene.clone();
            scene.tracer_every = every;
            let mut sim = Simulation::new(scene, &bed, 3).unwrap();
            let mut exposed = 0;
            for _ in 0..30_000 {
                sim.step().unwrap();
                exposed = exposed.max(sim.forcing.fluid.exposed().len());
            }
            assert!(
                exposed > 0,
                "no asleep grain above h0: the test shows nothing"
            );
            (sim.wind().grain_stress().to_vec(), sim.awake_count())
        };
        let (reference, awake) = run(10);
        let top = reference.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        assert!(top > 0.0, "no grain-borne stress");
        for every in [30, 300, 7] {
            let (stress, awake_then) = run(every);
            assert_eq!(awake_then, awake, "period {every}: another bed state");
            let worst = stress
                .iter()
                .zip(&reference)
                .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                worst <= 1e-9 * top,
                "period {every}: grain stress differs by {worst} of {top}"
            );
        }
    }

    fn check_incremental_sets(scene: SceneConfig) -> Simulation {
        let cache = test_beds();
        let (bed, _) = settled_bed(&scene, 3, &cache).unwrap();
        let mut sim = Simulation::new(scene, &bed, 3).unwrap();
        let (mut windows, mut tracer_steps) = (0, 0);
        let mut moved_total = 0;
        for _ in 0..10_000 {
            sim.step().unwrap();
            let step = sim.steps();
            let p = sim.dem.particles();
            if step.is_multiple_of(sim.window_steps) {
                let mut full = sim.forcing.fluid.wind.new_solid_bins();
                fill_solid(&mut full, p.position(), p.radius()).unwrap();
                assert!(full == sim.solid, "solid bins differ at step {step}");
                windows += 1;
            }
            if step.is_multiple_of(sim.scene.tracer_every) {
                let h0 = sim.bed_height();
                let expected: Vec<u32> = (0..p.len())
                    .filter(|&i| p.status()[i] != Status::Fixed && p.position()[i].y > h0)
                    .map(|i| i as u32)
                    .collect();
                assert_eq!(sim.tracer_list, expected, "tracer subset at step {step}");
                let exposed: Vec<u32> = (0..p.len())
                    .filter(|&i| p.status()[i] == Status::Asleep && p.position()[i].y > h0)
                    .map(|i| i as u32)
                    .collect();
                assert_eq!(sim.forcing.fluid.exposed(), &exposed[..]);
                moved_total += sim.moved_fine.list().len();
                tracer_steps += 1;
            }
        }
        assert_eq!((windows, tracer_steps), (100, 1000));
        assert!(moved_total > 0, "nothing moved: the test exercised nothing");
        assert!(
            sim.awake_count() < sim.grain_count(),
            "nobody asleep: the incremental paths were not exercised"
        );
        sim
    }
}
