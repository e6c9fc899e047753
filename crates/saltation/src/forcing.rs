//! The scene's forcings, all through the DEM crate's batch
//! [`Forcing`] trait (decisions.md D7): gravity (the
//! DEM crate's [`Gravity`]), the fluid force of the wind profile plus each
//! grain's tracer velocity ([`FluidForce`], with optional lift), and grain
//! feeding ([`Feed`]). [`SceneForcing`] composes them, plus any forcing a
//! user adds, into the one forcing the engine applies per step.
//!
//! A user forcing is any `Forcing`:
//!
//! ```
//! use glam::DVec3;
//! use saltation::dem::{Forcing, ForcingContext, ParticleView};
//!
//! /// A spanwise push on every awake grain (e.g. a cross wind).
//! struct CrossWind(f64);
//! impl Forcing for CrossWind {
//!     fn apply(&mut self, ctx: &ForcingContext<'_>, p: &ParticleView<'_>, force: &mut [DVec3]) {
//!         for &i in ctx.awake {
//!             force[i as usize].z += self.0 * p.mass[i as usize];
//!         }
//!     }
//! }
//! let _boxed: Box<dyn Forcing> = Box::new(CrossWind(0.1));
//! ```

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_dem::{Forcing, ForcingContext, Gravity, ParticleView, Status};
use saltation_wind::{DragModel, GrainStressBins, Lift, WindProfile};

use crate::scene::TurbulenceMode;

/// The fluid force on every grain whose centre is above the bed height h0
/// (saltation_physics.md §5, D6): drag from u_r = u(y) ex + u_s − v with the
/// Cheng law (and the optional lift), where u_s is the grain's tracer velocity
/// in [`TurbulenceMode::RelativeVelocity`] mode, or drag with u_s = 0 plus
/// the direct force m a_s in [`TurbulenceMode::DirectForce`] mode.
///
/// Awake grains are visited every step through the engine's awake list.
/// Asleep grains above h0 (the exposed bed surface) are visited only on the
/// steps flagged by [`FluidForce::set_check_asleep`] (the tracer clock, as
/// D6 allows), from a list the simulation refreshes then; a force above the
/// engine's wake threshold wakes them. With [`FluidForce::wake_change`] set,
/// an asleep grain is handed its force only when it differs from the force
/// it felt at its last awake step by more than that acceleration: it fell
/// asleep under that load, so its neighbours hold it against it (D6: "woken
/// when its fluid force would move it").
///
/// The streamwise force of every grain above h0 is accumulated over the whole
/// feedback window into [`FluidForce::window`]; the simulation records it
/// once per window as Nw steps (`WindProfile::record_steps`). One visit of an
/// asleep grain counts for [`FluidForce::asleep_steps`] steps, the steps
/// until the next visit or the window's end (the simulation sets it: once,
/// to the tracer period, when the period divides the window, else before
/// each visit), so a grain loads the window the same whether it is awake or
/// asleep, and every window holds Nw steps of the asleep grains' load
/// whatever the period of the visits. A window that starts between two
/// visits gets one of its own ([`FluidForce::visit_asleep_for_load`]),
/// which loads the window and hands no forces.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FluidForce {
    /// The mean wind profile.
    pub wind: WindProfile,
    /// Drag law (Cheng 1997 by default).
    pub drag: DragModel,
    /// Lift (off by default).
    pub lift: Lift,
    /// How the tracer acts.
    pub mode: TurbulenceMode,
    /// Tracer velocity u_s per particle (m/s).
    pub tracer_velocity: Vec<DVec3>,
    /// Tracer acceleration a_s per particle (m/s²), used in direct-force mode.
    pub tracer_acceleration: Vec<DVec3>,
    /// The feedback window: Σ Fx over the window's steps, binned by grain height.
    pub window: GrainStressBins,
    /// How many DEM steps the next visit of the asleep grains stands for in
    /// the window: the steps until the next visit or the window's end (the
    /// simulation sets it once to the tracer period when the period divides
    /// the window, else before each visit). Default 1.
    pub asleep_steps: u32,
    /// When set (m/s²): an asleep grain is handed its fluid force only when
    /// the force differs from the one it felt at its last awake step by more
    /// than this acceleration times its mass (see the type's docs). `None`:
    /// the engine's wake threshold on the force alone decides.
    pub wake_change: Option<f64>,
    held: Vec<DVec3>,
    exposed_asleep: Vec<u32>,
    check_asleep: bool,
    /// The next application visits the asleep grains for their load only
    /// (set and used within one step, so never in a checkpoint).
    #[serde(skip)]
    load_only: bool,
    visited_asleep: bool,
    overflow: bool,
}

impl FluidForce {
    /// A fluid forcing on `wind` for `particles` grains.
    pub fn new(wind: WindProfile, particles: usize, mode: TurbulenceMode, lift: Lift) -> Self {
        let window = wind.new_stress_bins();
        FluidForce {
            wind,
            drag: DragModel::Cheng,
            lift,
            mode,
            tracer_velocity: vec![DVec3::ZERO; particles],
            tracer_acceleration: vec![DVec3::ZERO; particles],
            window,
            asleep_steps: 1,
            wake_change: None,
            held: vec![DVec3::ZERO; particles],
            exposed_asleep: Vec::new(),
            check_asleep: true,
            load_only: false,
            visited_asleep: false,
            overflow: false,
        }
    }

    /// The length of the per-grain arrays that are not public (a
    /// checkpoint's consistency check).
    pub(crate) fn per_grain_len(&self) -> usize {
        self.held.len()
    }

    /// Whether the next application also visits the asleep grains above h0.
    pub fn set_check_asleep(&mut self, on: bool) {
        self.check_asleep = on;
    }

    /// Whether the next application visits the asleep grains above h0
    /// ([`set_check_asleep`](Self::set_check_asleep)).
    pub fn checks_asleep(&self) -> bool {
        self.check_asleep
    }

    /// The next application, if it does not check them anyway, visits the
    /// asleep grains above h0 only to load the window, for
    /// [`asleep_steps`](Self::asleep_steps) steps: it hands them no force,
    /// so it wakes none. For a window that starts between two checks.
    pub fn visit_asleep_for_load(&mut self) {
        self.load_only = true;
    }

    /// Refreshes the list of asleep grains whose centre is above h0.
    pub fn refresh_exposed(&mut self, position: &[DVec3], status: &[Status]) {
        let h0 = self.wind.bed_height();
        self.exposed_asleep.clear();
        for (i, (p, s)) in position.iter().zip(status).enumerate() {
            if *s == Status::Asleep && p.y > h0 {
                self.exposed_asleep.push(i as u32);
            }
        }
    }

    /// Updates the list of asleep grains above h0 after only the grains in
    /// `changed` (strictly increasing) may have moved or changed status, h0
    /// being the same as at the last refresh: the same list as
    /// [`refresh_exposed`](Self::refresh_exposed) in O(list + changed).
    pub fn update_exposed(&mut self, position: &[DVec3], status: &[Status], changed: &[u32]) {
        let h0 = self.wind.bed_height();
        let keep = |i: u32| {
            let i = i as usize;
            i < status.len() && status[i] == Status::Asleep && position[i].y > h0
        };
        let old = std::mem::take(&mut self.exposed_asleep);
        merge_filtered(&old, changed, keep, &mut self.exposed_asleep);
    }

    /// The asleep grains above h0 (ascending) at the last refresh.
    pub fn exposed(&self) -> &[u32] {
        &self.exposed_asleep
    }

    /// Whether a force too large for the feedback accumulator was dropped
    /// from the window since the last call (and clears the flag).
    pub fn take_overflow(&mut self) -> bool {
        std::mem::take(&mut self.overflow)
    }

    #[inline]
    fn one(&mut self, i: usize, p: &ParticleView<'_>, force: &mut [DVec3]) {
        let x = p.position[i];
        let awake = p.status[i].is_awake();
        if x.y <= self.wind.bed_height() {
            if awake && let Some(h) = self.held.get_mut(i) {
                *h = DVec3::ZERO;
            }
            return;
        }
        let v = p.velocity[i];
        let us = match self.mode {
            TurbulenceMode::RelativeVelocity => self.tracer_velocity[i],
            TurbulenceMode::DirectForce | TurbulenceMode::Off => DVec3::ZERO,
        };
        let f = self.wind.fluid_force(
            &self.drag,
            self.lift,
            x.y,
            2.0 * p.radius[i],
            v.to_array(),
            us.to_array(),
        );
        let mut f = DVec3::from_array(f);
        if self.mode == TurbulenceMode::DirectForce {
            f += p.mass[i] * self.tracer_acceleration[i];
        }
        let mut fx = f.x;
        if awake {
            if let Some(h) = self.held.get_mut(i) {
                *h = f;
            }
            force[i] += f;
        } else {
            fx *= f64::from(self.asleep_steps);
            let held = self.held.get(i).copied().unwrap_or(DVec3::ZERO);
            let moves = !self.load_only
                && self.wake_change.is_none_or(|a| {
                    let lim = a * p.mass[i];
                    (f - held).length_squared() > lim * lim
                });
            if moves {
                force[i] += f;
            }
        }
        if self.window.add(x.y, fx).is_err() {
            self.overflow = true;
        }
    }
}

impl Forcing for FluidForce {
    fn apply(&mut self, ctx: &ForcingContext<'_>, p: &ParticleView<'_>, force: &mut [DVec3]) {
        let h0 = self.wind.bed_height();
        for &i in ctx.awake {
            let i = i as usize;
            if p.position[i].y <= h0 {
                // What `one` does for an awake grain at or below h0, without the call.
                if let Some(h) = self.held.get_mut(i) {
                    *h = DVec3::ZERO;
                }
                continue;
            }
            self.one(i, p, force);
        }
        self.visited_asleep = self.check_asleep;
        self.load_only &= !self.check_asleep;
        if self.check_asleep || self.load_only {
            let list = std::mem::take(&mut self.exposed_asleep);
            for &i in &list {
                if p.status[i as usize] == Status::Asleep {
                    self.one(i as usize, p, force);
                }
            }
            self.exposed_asleep = list;
        }
        self.load_only = false;
    }

    /// The exposed asleep grains on the steps that visit them, none otherwise.
    fn non_awake_touched(&self) -> Option<&[u32]> {
        Some(if self.visited_asleep {
            &self.exposed_asleep
        } else {
            &[]
        })
    }
}

/// `out` = the elements of the union of the strictly increasing `a` and `b`
/// (each once, ascending) for which `keep` holds.
pub(crate) fn merge_filtered(a: &[u32], b: &[u32], keep: impl Fn(u32) -> bool, out: &mut Vec<u32>) {
    out.clear();
    let (mut i, mut j) = (0, 0);
    loop {
        let x = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) if x == y => {
                i += 1;
                j += 1;
                x
            }
            (Some(&x), Some(&y)) if x < y => {
                i += 1;
                x
            }
            (Some(&x), None) => {
                i += 1;
                x
            }
            (_, Some(&y)) => {
                j += 1;
                y
            }
            (None, None) => break,
        };
        if keep(x) {
            out.push(x);
        }
    }
}

/// Grain feeding (the tunnel's upwind supply, for the hysteresis runs): at a
/// rate of `rate` kg m⁻¹ s⁻¹ (mass per unit span and time), surface grains
/// are launched straight up with the speed that takes their centre to
/// `height` above h0; the wind then carries them. In a periodic box this
/// re-injects bed grains instead of adding new ones, so the grain count stays
/// fixed (documented in docs/architecture.md).
///
/// Each launch is one step's force m Δv / dt on the top grain nearest a
/// random point of the footprint (seeded, reproducible).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Feed {
    /// Feed rate (kg m⁻¹ s⁻¹); change it between steps to follow a schedule.
    pub rate: f64,
    /// Launch apex above h0 (m).
    pub height: f64,
    /// Current bed height h0 (m), set by the simulation.
    pub bed_height: f64,
    /// Gravity (m/s², positive).
    pub gravity: f64,
    /// Mean grain mass (kg).
    pub grain_mass: f64,
    /// Mean grain diameter (m): the search radius for the launched grain.
    pub diameter: f64,
    pending: f64,
    launched: u64,
    /// The last call's launches (`non_awake_touched`): kept in checkpoints,
    /// as a reader may ask for them between steps.
    launched_now: Vec<u32>,
    rng: Pcg64,
}

impl Feed {
    /// A feeder with no rate yet.
    pub fn new(height: f64, gravity: f64, grain_mass: f64, diameter: f64, seed: u64) -> Self {
        Feed {
            rate: 0.0,
            height,
            bed_height: 0.0,
            gravity,
            grain_mass,
            diameter,
            pending: 0.0,
            launched: 0,
            launched_now: Vec::new(),
            rng: Pcg64::seed_from_u64(seed ^ 0xFEED_F00D_u64),
        }
    }

    /// Grains launched so far.
    pub fn launched(&self) -> u64 {
        self.launched
    }

    fn launch_one(&mut self, ctx: &ForcingContext<'_>, p: &ParticleView<'_>, force: &mut [DVec3]) {
        let b = ctx.sim_box;
        let target = DVec3::new(
            self.rng.random::<f64>() * b.lx(),
            0.0,
            self.rng.random::<f64>() * b.lz(),
        );
        // The grain with the highest top within one mean diameter (horizontal,
        // periodic) of the target point, not already flying.
        let reach = self.diameter;
        let mut best: Option<(usize, f64)> = None;
        for i in 0..p.position.len() {
            if p.status[i] == Status::Fixed {
                continue;
            }
            let x = p.position[i];
            if x.y > self.bed_height + 2.0 * p.radius[i] + reach {
                continue; // airborne already
            }
            let mut d = b.minimum_image(x - target);
            d.y = 0.0;
            if d.length_squared() > reach * reach {
                continue;
            }
            let top = x.y + p.radius[i];
            if best.is_none_or(|(_, t)| top > t) {
                best = Some((i, top));
            }
        }
        if let Some((i, _)) = best {
            let rise = (self.bed_height + self.height - p.position[i].y).max(0.0);
            let vy = (2.0 * self.gravity * rise).sqrt();
            let dv = DVec3::new(0.0, vy, 0.0) - p.velocity[i];
            force[i] += p.mass[i] * dv / ctx.dt;
            self.launched += 1;
            self.launched_now.push(i as u32);
        }
    }
}

impl Forcing for Feed {
    fn apply(&mut self, ctx: &ForcingContext<'_>, p: &ParticleView<'_>, force: &mut [DVec3]) {
        self.launched_now.clear();
        if self.rate <= 0.0 || ctx.step == 0 {
            return;
        }
        // grains per second = rate × Lz / m
        self.pending += self.rate * ctx.sim_box.lz() / self.grain_mass * ctx.dt;
        while self.pending >= 1.0 {
            self.pending -= 1.0;
            self.launch_one(ctx, p, force);
        }
    }

    /// The grains launched by the last call.
    fn non_awake_touched(&self) -> Option<&[u32]> {
        Some(&self.launched_now)
    }
}

/// The composed forcing of a scene, applied once per step in this order:
/// gravity, fluid force (drag with tracer velocities, optional lift), feed,
/// then the user's forcings in the order they were added.
pub struct SceneForcing {
    /// Gravity.
    pub gravity: Gravity,
    /// The fluid force and the wind it reads.
    pub fluid: FluidForce,
    /// Grain feeding.
    pub feed: Feed,
    /// User forcings.
    pub user: Vec<Box<dyn Forcing>>,
    touched: Vec<u32>,
    touched_known: bool,
}

impl SceneForcing {
    /// The composition of these forcings, with no user forcing yet.
    pub fn new(gravity: Gravity, fluid: FluidForce, feed: Feed) -> Self {
        SceneForcing {
            gravity,
            fluid,
            feed,
            user: Vec::new(),
            touched: Vec::new(),
            touched_known: false,
        }
    }
}

impl std::fmt::Debug for SceneForcing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneForcing")
            .field("gravity", &self.gravity)
            .field("fluid", &self.fluid)
            .field("feed", &self.feed)
            .field("user", &self.user.len())
            .finish()
    }
}

impl Forcing for SceneForcing {
    fn apply(&mut self, ctx: &ForcingContext<'_>, p: &ParticleView<'_>, force: &mut [DVec3]) {
        self.gravity.apply(ctx, p, force);
        self.fluid.apply(ctx, p, force);
        self.feed.apply(ctx, p, force);
        for f in &mut self.user {
            f.apply(ctx, p, force);
        }
        // What the parts wrote outside the awake set, so that the engine's
        // wake check visits only those (not every asleep grain each step).
        self.touched.clear();
        self.touched_known = true;
        let parts: [&dyn Forcing; 3] = [&self.gravity, &self.fluid, &self.feed];
        for f in parts
            .into_iter()
            .chain(self.user.iter().map(|f| &**f as &dyn Forcing))
        {
            match f.non_awake_touched() {
                Some(list) => self.touched.extend_from_slice(list),
                None if f.touches_non_awake() => self.touched_known = false,
                None => {}
            }
        }
    }

    fn non_awake_touched(&self) -> Option<&[u32]> {
        self.touched_known.then_some(&self.touched[..])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use saltation_dem::SimBox;
    use saltation_wind::WindConfig;

    const D: f64 = 200e-6;

    fn wind(h0: f64) -> WindProfile {
        let cfg = WindConfig::new(0.18, D, 100.0 * D, 10.0 * D * 5.0 * D).unwrap();
        let mut w = WindProfile::new(cfg).unwrap();
        w.set_bed_height(h0).unwrap();
        w
    }

    struct Grains {
        position: Vec<DVec3>,
        velocity: Vec<DVec3>,
        omega: Vec<DVec3>,
        radius: Vec<f64>,
        mass: Vec<f64>,
        status: Vec<Status>,
    }

    impl Grains {
        fn new(heights: &[f64], status: Vec<Status>) -> Self {
            let n = heights.len();
            Grains {
                position: heights.iter().map(|&y| DVec3::new(1e-3, y, 5e-4)).collect(),
                velocity: vec![DVec3::ZERO; n],
                omega: vec![DVec3::ZERO; n],
                radius: vec![0.5 * D; n],
                mass: vec![1.1e-8; n],
                status,
            }
        }
        fn view(&self) -> ParticleView<'_> {
            ParticleView {
                position: &self.position,
                velocity: &self.velocity,
                angular_velocity: &self.omega,
                radius: &self.radius,
                mass: &self.mass,
                status: &self.status,
            }
        }
    }

    fn apply(f: &mut FluidForce, g: &Grains, awake: &[u32]) -> Vec<DVec3> {
        let b = SimBox::new(10.0 * D, 100.0 * D, 5.0 * D).unwrap();
        let ctx = ForcingContext {
            time: 0.0,
            dt: 1e-6,
            step: 1,
            sim_box: &b,
            awake,
        };
        let mut force = vec![DVec3::ZERO; g.position.len()];
        f.apply(&ctx, &g.view(), &mut force);
        force
    }

    #[test]
    fn only_grains_above_h0_feel_the_wind_and_load_the_window() {
        let h0 = 5.0 * D;
        let g = Grains::new(&[3.0 * D, 20.0 * D], vec![Status::Awake; 2]);
        let mut f = FluidForce::new(wind(h0), 2, TurbulenceMode::Off, Lift::Off);
        let force = apply(&mut f, &g, &[0, 1]);
        assert_eq!(force[0], DVec3::ZERO);
        assert!(force[1].x > 0.0);
        // the window holds Fx at the grain's height
        let k = f.wind.grid().cell_of(20.0 * D).unwrap();
        assert_relative_eq!(f.window.cell_force(k), force[1].x, max_relative = 1e-9);
    }

    #[test]
    fn relative_velocity_mode_adds_the_tracer_velocity_to_the_wind() {
        let g = Grains::new(&[20.0 * D], vec![Status::Awake]);
        let mut f = FluidForce::new(
            wind(5.0 * D),
            1,
            TurbulenceMode::RelativeVelocity,
            Lift::Off,
        );
        let u = f.wind.speed_at(20.0 * D);
        // a tracer velocity cancelling the mean wind leaves no relative velocity
        f.tracer_velocity[0] = DVec3::new(-u, 0.0, 0.0);
        assert!(apply(&mut f, &g, &[0])[0].length() < 1e-18);
        // an upward tracer velocity gives an upward drag
        f.tracer_velocity[0] = DVec3::new(0.0, 0.5, 0.0);
        assert!(apply(&mut f, &g, &[0])[0].y > 0.0);
    }

    #[test]
    fn direct_force_mode_adds_m_a_and_drag_sees_the_mean_wind_only() {
        let g = Grains::new(&[20.0 * D], vec![Status::Awake]);
        let mut plain = FluidForce::new(wind(5.0 * D), 1, TurbulenceMode::Off, Lift::Off);
        let base = apply(&mut plain, &g, &[0])[0];
        let mut f = FluidForce::new(wind(5.0 * D), 1, TurbulenceMode::DirectForce, Lift::Off);
        f.tracer_velocity[0] = DVec3::new(5.0, 5.0, 5.0);
        f.tracer_acceleration[0] = DVec3::new(0.0, 2.0, 0.0);
        let got = apply(&mut f, &g, &[0])[0];
        assert_relative_eq!(got.x, base.x, max_relative = 1e-12);
        assert_relative_eq!(got.y, base.y + 1.1e-8 * 2.0, max_relative = 1e-9);
    }

    #[test]
    fn an_asleep_grain_is_handed_its_force_only_when_the_load_changed() {
        let mut g = Grains::new(&[20.0 * D], vec![Status::Awake]);
        let mut f = FluidForce::new(
            wind(5.0 * D),
            1,
            TurbulenceMode::RelativeVelocity,
            Lift::Off,
        );
        f.wake_change = Some(0.981);
        f.asleep_steps = 10;
        let awake_force = apply(&mut f, &g, &[0])[0];
        assert!(
            awake_force.length() > 0.981 * g.mass[0],
            "test needs a force above 0.1 g"
        );
        let k = f.wind.grid().cell_of(20.0 * D).unwrap();
        let w_awake = f.window.cell_force(k);
        // Asleep under the same load: held by the bed, no force handed over,
        // but the window still counts it, for `asleep_steps` steps.
        g.status[0] = Status::Asleep;
        f.refresh_exposed(&g.position, &g.status);
        f.set_check_asleep(true);
        assert_eq!(apply(&mut f, &g, &[])[0], DVec3::ZERO);
        assert_relative_eq!(
            f.window.cell_force(k) - w_awake,
            10.0 * awake_force.x,
            max_relative = 1e-9
        );
        // A gust: the load changes by more than 0.1 g, the force is handed over.
        f.tracer_velocity[0] = DVec3::new(3.0, 0.0, 0.0);
        let gust = apply(&mut f, &g, &[])[0];
        assert!(gust.x > awake_force.x);
        // Without the rule the unchanged load is handed over as well.
        f.tracer_velocity[0] = DVec3::ZERO;
        f.wake_change = None;
        assert_relative_eq!(
            apply(&mut f, &g, &[])[0].x,
            awake_force.x,
            max_relative = 1e-12
        );
    }

    #[test]
    fn asleep_grains_above_h0_are_visited_only_when_asked() {
        let g = Grains::new(&[20.0 * D], vec![Status::Asleep]);
        let mut f = FluidForce::new(wind(5.0 * D), 1, TurbulenceMode::Off, Lift::Off);
        f.refresh_exposed(&g.position, &g.status);
        f.set_check_asleep(false);
        assert_eq!(apply(&mut f, &g, &[])[0], DVec3::ZERO);
        f.set_check_asleep(true);
        assert!(apply(&mut f, &g, &[])[0].x > 0.0);
    }

    #[test]
    fn a_visit_for_load_loads_the_window_for_its_steps_and_hands_no_force() {
        let g = Grains::new(&[20.0 * D], vec![Status::Asleep]);
        let mut f = FluidForce::new(wind(5.0 * D), 1, TurbulenceMode::Off, Lift::Off);
        f.refresh_exposed(&g.position, &g.status);
        f.set_check_asleep(true);
        f.asleep_steps = 1;
        let felt = apply(&mut f, &g, &[])[0];
        let one = f.window.clone();
        f.window.clear();
        f.set_check_asleep(false);
        f.asleep_steps = 3;
        f.visit_asleep_for_load();
        assert_eq!(apply(&mut f, &g, &[])[0], DVec3::ZERO, "a force was handed");
        assert!(felt.x > 0.0);
        let (a, b) = (one.force_above(-1.0), f.window.force_above(-1.0));
        assert!(
            (b - 3.0 * a).abs() <= 1e-12 * b.abs(),
            "{b} against 3 × {a}"
        );
        // The flag is spent: the next application visits nobody asleep.
        f.window.clear();
        let _ = apply(&mut f, &g, &[]);
        assert_eq!(f.window.force_above(-1.0).to_bits(), 0.0_f64.to_bits());
    }
}
