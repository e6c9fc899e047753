//! The wind profile on the vertical grid, its lookup, and the grain-feedback re-solve.

use crate::drag::{Air, DragLaw, drag_force};
use crate::error::{WindError, finite, positive};
use crate::grid::{GrainStressBins, Grid, SolidBins, force_from_fixed};

/// Von Kármán constant κ = 0.4 (seed, lineage).
pub const KAPPA: f64 = 0.4;

/// How the bed height h0 is found at each profile update.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BedRule {
    /// Default (saltation_physics.md §6.3): h0 is the height where the horizontally averaged
    /// solid fraction first drops below `fraction` × the bulk value, scanning upward from the
    /// densest stretch of `bulk_window` metres (the bulk value is the mean fraction over that
    /// stretch; linear interpolation between cell centres). Needs a [`SolidBins`] at update
    /// time; without one (or with no solid at all) h0 is kept.
    SolidFraction {
        /// Fraction of the bulk solid fraction (default 0.5).
        fraction: f64,
        /// Height over which the bulk value is averaged (m; default 2 D).
        bulk_window: f64,
    },
    /// The lineage's wind-speed rule (saltation_physics.md §6.3, `Davidcparrar/Saltation`
    /// `Wind.h`): h0 is the lowest grid face from which the wind, integrated with the
    /// window's air stress, exceeds `fraction` × u* within one cell, i.e. the lowest face
    /// k with sign(τa) √(|τa|/ρa)/κ · ln(Δy/y0) > `fraction` · u* in cell k. It only sees
    /// the stress of grains that were given forces, and grains below h0 feel none (D6); so
    /// that the bed can re-expose itself, h0 moves **down by at most one cell per update**
    /// (our choice; upward moves are not limited). Resolution: one cell.
    WindSpeed {
        /// Fraction of u* (default 0.1).
        fraction: f64,
    },
    /// h0 stays where [`WindConfig::initial_bed_height`] or [`WindProfile::set_bed_height`]
    /// put it.
    Fixed,
}

/// Optional lift force.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Lift {
    /// No lift (default; the lineage code zeroes it).
    #[default]
    Off,
    /// Pressure-difference lift (Kok & Renno 2009, after Chepil 1958):
    /// FL = (π/8) ρa d² CL (|u_r(y+r)|² − |u_r(y−r)|²) e_y, CL = `ratio` · Cd, with Cd taken at
    /// the grain centre's Re (zero lift when the centre's relative speed is zero).
    PressureDifference {
        /// CL / Cd (0.85 in COMSALT).
        ratio: f64,
    },
}

impl Lift {
    /// The COMSALT lift, CL = 0.85 Cd.
    pub const COMSALT: Self = Lift::PressureDifference { ratio: 0.85 };
}

/// Everything that defines a wind profile. Build with [`WindConfig::new`] and adjust fields.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WindConfig {
    /// Imposed shear velocity u* (m/s); τ = ρa u*².
    pub shear_velocity: f64,
    /// Air properties.
    pub air: Air,
    /// Von Kármán constant (default [`KAPPA`]).
    pub kappa: f64,
    /// Roughness length y0 (m; default D/30).
    pub roughness: f64,
    /// The vertical grid (default cells of D/2 from 0 to the domain height).
    pub grid: Grid,
    /// Footprint area A = Lx·Lz (m²) that normalises the grain-borne stress.
    pub footprint_area: f64,
    /// Steps Nw accumulated per re-solve (default 100).
    pub window_steps: u32,
    /// Relaxation factor α: u ← α u_fresh + (1 − α) u (default 0.1).
    pub relaxation: f64,
    /// Bed-height rule (default solid fraction, 0.5 of bulk, bulk over 2 D).
    pub bed: BedRule,
    /// h0 at start (m; default the grid bottom).
    pub initial_bed_height: f64,
}

impl WindConfig {
    /// Defaults of saltation_physics.md §6 for grains of diameter `grain_diameter` (m) in a
    /// box of height `domain_height` (m) and footprint `footprint_area` (m²): Δy = D/2,
    /// y0 = D/30, κ = 0.4, Nw = 100, α = 0.1, solid-fraction bed rule, default air.
    ///
    /// ```
    /// use saltation_wind::WindConfig;
    /// let d = 200e-6;
    /// let c = WindConfig::new(0.1785, d, 700.0 * d, 50.0 * d * 7.5 * d)?;
    /// assert_eq!(c.grid.cells(), 1400);
    /// # Ok::<(), saltation_wind::WindError>(())
    /// ```
    pub fn new(
        shear_velocity: f64,
        grain_diameter: f64,
        domain_height: f64,
        footprint_area: f64,
    ) -> Result<Self, WindError> {
        positive("shear velocity", shear_velocity)?;
        positive("grain diameter", grain_diameter)?;
        positive("domain height", domain_height)?;
        positive("footprint area", footprint_area)?;
        let dy = grain_diameter / 2.0;
        let cells = (domain_height / dy - 1e-9).ceil().max(1.0) as usize;
        Ok(Self {
            shear_velocity,
            air: Air::default(),
            kappa: KAPPA,
            roughness: grain_diameter / 30.0,
            grid: Grid::new(0.0, dy, cells)?,
            footprint_area,
            window_steps: 100,
            relaxation: 0.1,
            bed: BedRule::SolidFraction {
                fraction: 0.5,
                bulk_window: 2.0 * grain_diameter,
            },
            initial_bed_height: 0.0,
        })
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), WindError> {
        positive("shear velocity", self.shear_velocity)?;
        self.air.validate()?;
        positive("von Karman constant", self.kappa)?;
        positive("roughness length y0", self.roughness)?;
        positive("footprint area", self.footprint_area)?;
        if self.window_steps == 0 {
            return Err(WindError::EmptyWindow);
        }
        if !(self.relaxation > 0.0 && self.relaxation <= 1.0) {
            return Err(WindError::BadRelaxation(self.relaxation));
        }
        if let BedRule::SolidFraction {
            fraction,
            bulk_window,
        } = self.bed
        {
            if !(fraction > 0.0 && fraction < 1.0) {
                return Err(WindError::BadFraction {
                    name: "bed solid-fraction ratio",
                    value: fraction,
                });
            }
            positive("bulk window", bulk_window)?;
        }
        if let BedRule::WindSpeed { fraction } = self.bed
            && !(fraction > 0.0 && fraction < 1.0)
        {
            return Err(WindError::BadFraction {
                name: "bed wind-speed ratio",
                value: fraction,
            });
        }
        finite("initial bed height", self.initial_bed_height)?;
        Ok(())
    }
}

/// What one profile update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateReport {
    /// Bed height h0 used for the new profile (m).
    pub bed_height: f64,
    /// h0 from the solid-fraction rule whenever solid bins were given and hold solid (m);
    /// evaluated for every rule (with fraction 0.5 and a 2 D window for the other rules, Δy = D/2
    /// assumed) so that the rules can be compared.
    pub solid_fraction_bed_height: Option<f64>,
    /// h0 from the lineage's wind-speed rule with fraction 0.1 (or the configured one), from
    /// this window's stress, before any step limit (m). Evaluated for every rule so that the
    /// two can be compared.
    pub wind_speed_bed_height: f64,
    /// Steps averaged in the window.
    pub steps: u32,
    /// Largest |Δu| over the nodes caused by this update (m/s).
    pub max_change: f64,
    /// Window-averaged grain-borne stress at the face just above h0 + y0 (Pa).
    pub surface_grain_stress: f64,
}

/// The mean wind u(y) ex over the bed, with its feedback state.
///
/// Lookups ([`Self::speed_at`], [`Self::fluid_force`]) take `&self` and are O(1) — share one
/// profile across threads. Between updates the caller fills [`GrainStressBins`] (one per thread
/// or per chunk, merged in any order: the sums are exact), hands each DEM step to
/// [`Self::record_step`], and calls [`Self::update`] when the window is full.
///
/// ```
/// use saltation_wind::{Cheng, Lift, WindConfig, WindProfile};
/// let d = 200e-6;
/// let cfg = WindConfig::new(0.1785, d, 700.0 * d, 50.0 * d * 7.5 * d)?;
/// let mut wind = WindProfile::new(cfg)?;
/// let mut bins = wind.new_stress_bins();
/// for _ in 0..cfg.window_steps {
///     bins.clear();
///     let y = 20.0 * d; // one grain at rest at 20 D
///     let f = wind.fluid_force(&Cheng, Lift::Off, y, d, [0.0; 3], [0.0; 3]);
///     bins.add(y, f[0])?;
///     wind.record_step(&bins)?;
/// }
/// let report = wind.update(None)?;
/// assert!(report.max_change > 0.0);
/// assert!(wind.speed_at(10.0 * d) > 0.0 && wind.speed_at(-1.0) == 0.0);
/// # Ok::<(), saltation_wind::WindError>(())
/// ```
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WindProfile {
    cfg: WindConfig,
    tau: f64,
    h0: f64,
    cutoff: f64,
    /// u at faces 0..=n (relaxed).
    nodes: Vec<f64>,
    /// Per cell (and one above the grid): u = a + b ln((y − h0) · c), see [`coefficients`].
    coef: Vec<[f64; 3]>,
    /// Scratch: the fresh solution.
    fresh: Vec<f64>,
    /// Window-averaged τg at faces 0..=n from the last update (Pa).
    tau_g: Vec<f64>,
    window: GrainStressBins,
    steps: u32,
    /// Per cell, for the h0 and cutoff of `logs_key` (their bits): the
    /// distance `dist` of its lower end above h0 (y0 in the first cell) and
    /// the logarithms [`Self::solve_fresh`] and [`Self::rebuild`] take,
    /// ln((y_hi − h0)/dist) and ln(dist); NaN for cells wholly below the
    /// cutoff, where none is used. They depend on h0 only, which stays put
    /// while the bed rests.
    logs: Vec<CellLogs>,
    logs_key: Option<[u64; 2]>,
}

impl WindProfile {
    /// A profile at the unladen log law u = (u*/κ) ln((y − h0)/y0) above h0 + y0, zero below.
    pub fn new(cfg: WindConfig) -> Result<Self, WindError> {
        cfg.validate()?;
        let n = cfg.grid.cells();
        let mut p = Self {
            cfg,
            tau: cfg.air.density * cfg.shear_velocity * cfg.shear_velocity,
            h0: 0.0,
            cutoff: 0.0,
            nodes: vec![0.0; n + 1],
            coef: vec![[0.0; 3]; n + 1],
            fresh: vec![0.0; n + 1],
            tau_g: vec![0.0; n + 1],
            window: GrainStressBins::new(cfg.grid),
            steps: 0,
            logs: vec![CellLogs::BELOW_CUTOFF; n],
            logs_key: None,
        };
        p.set_h0(cfg.initial_bed_height);
        p.reset_to_log_law();
        Ok(p)
    }

    fn set_h0(&mut self, h0: f64) {
        self.h0 = h0.max(self.cfg.grid.bottom());
        self.cutoff = self.h0 + self.cfg.roughness;
    }

    /// Drops the feedback state: τg = 0, the window is emptied, the profile is the unladen log
    /// law over the current h0.
    pub fn reset_to_log_law(&mut self) {
        self.tau_g.fill(0.0);
        self.window.clear();
        self.steps = 0;
        self.solve_fresh();
        self.nodes.copy_from_slice(&self.fresh);
        self.rebuild();
    }

    /// The configuration.
    pub fn config(&self) -> &WindConfig {
        &self.cfg
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.cfg.grid
    }

    /// Current bed height h0 (m). Grains whose centre is at or below it feel no wind.
    pub fn bed_height(&self) -> f64 {
        self.h0
    }

    /// Moves h0 (m; clamped to the grid bottom) and rebuilds the lookup from the current node
    /// speeds. Errors on a non-finite height.
    pub fn set_bed_height(&mut self, h0: f64) -> Result<(), WindError> {
        finite("bed height", h0)?;
        self.set_h0(h0);
        self.rebuild();
        Ok(())
    }

    /// Whether a grain with centre height `y` feels the wind (y > h0; decisions.md D6).
    #[inline]
    pub fn feels_wind(&self, y: f64) -> bool {
        y > self.h0
    }

    /// Changes the imposed shear velocity (for ramps of θ): τ becomes ρa u*² from the next
    /// [`Self::update`] on, and the profile relaxes toward it like any other change. Errors
    /// on u* ≤ 0 or non-finite.
    pub fn set_shear_velocity(&mut self, shear_velocity: f64) -> Result<(), WindError> {
        positive("shear velocity", shear_velocity)?;
        self.cfg.shear_velocity = shear_velocity;
        self.tau = self.cfg.air.density * shear_velocity * shear_velocity;
        Ok(())
    }

    /// Imposed total shear stress τ = ρa u*² (Pa).
    pub fn shear_stress(&self) -> f64 {
        self.tau
    }

    /// Wind speed at the faces of the grid (m/s), `cells + 1` values.
    pub fn node_speeds(&self) -> &[f64] {
        &self.nodes
    }

    /// Window-averaged grain-borne stress τg at the faces from the last update (Pa).
    pub fn grain_stress(&self) -> &[f64] {
        &self.tau_g
    }

    /// Air-borne shear stress of the current profile in cell `k` (Pa): the mixing-length stress
    /// ρa (κ (y − h0) du/dy)² with its sign, which is constant inside a cell because the
    /// profile is logarithmic there. `k = cells` is the region above the grid (τ). Zero for
    /// cells wholly below h0 + y0 and out-of-range `k`.
    pub fn air_stress(&self, k: usize) -> f64 {
        match self.coef.get(k) {
            Some(&[_, b, _]) => {
                let s = self.cfg.kappa * b;
                self.cfg.air.density * s * s.abs()
            }
            None => 0.0,
        }
    }

    /// Steps recorded in the current window.
    pub fn steps_in_window(&self) -> u32 {
        self.steps
    }

    /// A force accumulator on this profile's grid.
    pub fn new_stress_bins(&self) -> GrainStressBins {
        GrainStressBins::new(self.cfg.grid)
    }

    /// A solid-volume accumulator on this profile's grid.
    pub fn new_solid_bins(&self) -> SolidBins {
        SolidBins::new(self.cfg.grid)
    }

    /// Wind speed u(y) (m/s), O(1): zero at and below h0 + y0, logarithmic interpolation
    /// between the nodes of a cell, the unladen log law continued above the grid.
    /// Not checked (hot path): NaN gives NaN; use [`Self::try_speed_at`] to get an error.
    #[inline]
    pub fn speed_at(&self, y: f64) -> f64 {
        if y <= self.cutoff {
            return 0.0;
        }
        let [a, b, c] = self.coef[self.cfg.grid.cell_unchecked(y)];
        let u = a + b * ((y - self.h0) * c).ln();
        if u < 0.0 { 0.0 } else { u }
    }

    /// The unladen log law over the current h0, (u*/κ) ln((y − h0)/y0) above h0 + y0 and zero
    /// below: the reference for the wind reduction u(y)/u_unladen(y) in the saltation layer
    /// (saltation_physics.md P10). Not checked: NaN gives NaN.
    #[inline]
    pub fn unladen_speed_at(&self, y: f64) -> f64 {
        if y <= self.cutoff {
            return 0.0;
        }
        self.cfg.shear_velocity / self.cfg.kappa * ((y - self.h0) / self.cfg.roughness).ln()
    }

    /// [`Self::speed_at`] with a typed error for a NaN height (±∞ are errors too).
    pub fn try_speed_at(&self, y: f64) -> Result<f64, WindError> {
        finite("height", y)?;
        Ok(self.speed_at(y))
    }

    /// Fluid force (N) on a grain of diameter `diameter` with centre height `y`, velocity
    /// `velocity` and tracer (turbulent) air velocity `tracer`: drag from
    /// u_r = u(y) ex + u_s − v with `law`, plus the optional `lift`. Zero for a grain at or
    /// below h0. Not checked (hot path): NaN in gives NaN out.
    #[inline]
    pub fn fluid_force<L: DragLaw + ?Sized>(
        &self,
        law: &L,
        lift: Lift,
        y: f64,
        diameter: f64,
        velocity: [f64; 3],
        tracer: [f64; 3],
    ) -> [f64; 3] {
        if y <= self.h0 {
            return [0.0; 3];
        }
        let slip = tracer[0] - velocity[0];
        let ur = [
            self.speed_at(y) + slip,
            tracer[1] - velocity[1],
            tracer[2] - velocity[2],
        ];
        let mut f = drag_force(law, &self.cfg.air, diameter, ur);
        if let Lift::PressureDifference { ratio } = lift {
            let air = &self.cfg.air;
            let speed = (ur[0] * ur[0] + ur[1] * ur[1] + ur[2] * ur[2]).sqrt();
            let re = air.density * speed * diameter / air.viscosity;
            if re > 0.0 {
                let cd = law.cd_re(re) / re;
                let r = 0.5 * diameter;
                let up = self.speed_at(y + r) + slip;
                let dn = self.speed_at(y - r) + slip;
                f[1] += std::f64::consts::FRAC_PI_8
                    * air.density
                    * diameter
                    * diameter
                    * ratio
                    * cd
                    * (up * up - dn * dn);
            }
        }
        f
    }

    /// Adds one DEM step's binned grain forces to the window. Returns `true` once the window
    /// holds [`WindConfig::window_steps`] steps (time to call [`Self::update`]).
    pub fn record_step(&mut self, step: &GrainStressBins) -> Result<bool, WindError> {
        self.record_steps(step, 1)
    }

    /// Adds bins that hold the forces of `steps` DEM steps at once (a caller may keep one
    /// buffer per thread over the whole window and record it once). `steps = 0` adds forces
    /// without advancing the window. Returns `true` once the window is full.
    pub fn record_steps(&mut self, bins: &GrainStressBins, steps: u32) -> Result<bool, WindError> {
        self.window.merge(bins)?;
        self.steps = self.steps.saturating_add(steps);
        Ok(self.steps >= self.cfg.window_steps)
    }

    /// Changes the relaxation factor α ∈ (0, 1] from the next update on (e.g. 0.3 for the
    /// iterated start of saltation_physics.md §6.4, then back to the default).
    pub fn set_relaxation(&mut self, relaxation: f64) -> Result<(), WindError> {
        if !(relaxation > 0.0 && relaxation <= 1.0) {
            return Err(WindError::BadRelaxation(relaxation));
        }
        self.cfg.relaxation = relaxation;
        Ok(())
    }

    /// Changes the window length Nw ≥ 1 (steps already recorded are kept).
    pub fn set_window_steps(&mut self, steps: u32) -> Result<(), WindError> {
        if steps == 0 {
            return Err(WindError::EmptyWindow);
        }
        self.cfg.window_steps = steps;
        Ok(())
    }

    /// Re-solves the profile from the window-averaged grain-borne stress, relaxes the nodes
    /// toward it with α, updates h0 by the bed rule (`solid` is used by
    /// [`BedRule::SolidFraction`]), and empties the window.
    ///
    /// The fresh profile integrates du/dy = sign(τa) √(|τa|/ρa) / (κ (y − h0)) cell by cell
    /// with exact log increments, τa = τ − τg at the cell middle (mean of its faces), starting
    /// from u = 0 at h0 + y0 and clamping u ≥ 0.
    pub fn update(&mut self, solid: Option<&SolidBins>) -> Result<UpdateReport, WindError> {
        if self.steps == 0 {
            return Err(WindError::NoStepsRecorded);
        }
        if let Some(s) = solid
            && s.grid() != &self.cfg.grid
        {
            return Err(WindError::GridMismatch);
        }
        let n = self.cfg.grid.cells();
        let norm = 1.0 / (self.cfg.footprint_area * f64::from(self.steps));
        let raw = self.window.raw();
        let mut sum = raw[n];
        let mut tau_g = force_from_fixed(sum) * norm;
        self.tau_g[n] = tau_g;
        for k in (0..n).rev() {
            // An empty bin leaves the sum, and so its value, as it was.
            if raw[k] != 0 {
                sum = sum.wrapping_add(raw[k]);
                tau_g = force_from_fixed(sum) * norm;
            }
            self.tau_g[k] = tau_g;
        }
        let steps = self.steps;
        self.window.clear();
        self.steps = 0;

        // The solid-fraction rule is evaluated whenever solid bins are given (diagnostic for
        // the other rules, with the default fraction 0.5 and window 2 Δy·2).
        let (sf_fraction, sf_window, sf_rule) = match self.cfg.bed {
            BedRule::SolidFraction {
                fraction,
                bulk_window,
            } => (fraction, bulk_window, true),
            _ => (0.5, 4.0 * self.cfg.grid.dy(), false),
        };
        let solid_h0 = solid.and_then(|s| {
            solid_fraction_bed_height(s, self.cfg.footprint_area, sf_fraction, sf_window)
        });
        if sf_rule && let Some(h) = solid_h0 {
            self.set_h0(h);
        }

        let ws_fraction = match self.cfg.bed {
            BedRule::WindSpeed { fraction } => fraction,
            _ => 0.1,
        };
        let ws_h0 = self.wind_speed_bed_height(ws_fraction);
        if let BedRule::WindSpeed { .. } = self.cfg.bed {
            self.set_h0(ws_h0.max(self.h0 - self.cfg.grid.dy()));
        }

        self.solve_fresh();
        let a = self.cfg.relaxation;
        let mut max_change = 0.0_f64;
        for (u, &f) in self.nodes.iter_mut().zip(&self.fresh) {
            let new = a * f + (1.0 - a) * *u;
            max_change = max_change.max((new - *u).abs());
            *u = new;
        }
        self.rebuild();
        let surface = self
            .cfg
            .grid
            .cell_of(self.cutoff)
            .map_or(self.tau_g[0], |k| self.tau_g[(k + 1).min(n)]);
        Ok(UpdateReport {
            bed_height: self.h0,
            solid_fraction_bed_height: solid_h0,
            wind_speed_bed_height: ws_h0,
            steps,
            max_change,
            surface_grain_stress: surface,
        })
    }

    /// The iterated start of saltation_physics.md §6.4: repeats "grain forces from the current
    /// profile → re-solve → relax with `relaxation`" until the largest node change falls below
    /// `tolerance` × u* or `max_iterations` is reached, with h0 held. `forces` fills the (cleared)
    /// bins with one step's grain forces for the current profile (the grains do not move).
    /// The configured α is restored afterwards and the window is left empty. Returns the number
    /// of iterations and the last change (m/s): check it, because a large `relaxation` under a
    /// load with a strong feedback (many grains at rest in the wind) can cycle instead of
    /// converging — lower it then. Allocates one bins buffer (start-up only).
    ///
    /// ```
    /// use saltation_wind::{BedRule, Cheng, Lift, WindConfig, WindProfile};
    /// let d = 200e-6;
    /// let mut cfg = WindConfig::new(0.3, d, 700.0 * d, 50.0 * d * 7.5 * d)?;
    /// cfg.bed = BedRule::Fixed;
    /// cfg.initial_bed_height = 12.0 * d;
    /// let mut wind = WindProfile::new(cfg)?;
    /// let grains: Vec<f64> = (0..40).map(|i| (12.5 + 0.5 * i as f64) * d).collect();
    /// // grains moving at 90 % of the local wind
    /// let (iterations, change) = wind.converge(0.3, 10_000, 1e-4, |w, bins| {
    ///     for &y in &grains {
    ///         let v = [0.9 * w.speed_at(y), 0.0, 0.0];
    ///         bins.add(y, w.fluid_force(&Cheng, Lift::Off, y, d, v, [0.0; 3])[0])?;
    ///     }
    ///     Ok(())
    /// })?;
    /// assert!(change < 1e-4 * 0.3 && iterations < 10_000);
    /// # Ok::<(), saltation_wind::WindError>(())
    /// ```
    pub fn converge<F>(
        &mut self,
        relaxation: f64,
        max_iterations: u32,
        tolerance: f64,
        mut forces: F,
    ) -> Result<(u32, f64), WindError>
    where
        F: FnMut(&WindProfile, &mut GrainStressBins) -> Result<(), WindError>,
    {
        positive("convergence tolerance", tolerance)?;
        let saved = self.cfg.relaxation;
        self.set_relaxation(relaxation)?;
        let saved_rule = self.cfg.bed;
        self.cfg.bed = BedRule::Fixed;
        self.window.clear();
        self.steps = 0;
        let mut bins = self.new_stress_bins();
        let mut result = Ok((0, f64::INFINITY));
        for it in 1..=max_iterations.max(1) {
            bins.clear();
            if let Err(e) = forces(self, &mut bins) {
                result = Err(e);
                break;
            }
            if let Err(e) = self.record_steps(&bins, 1) {
                result = Err(e);
                break;
            }
            match self.update(None) {
                Ok(r) => {
                    result = Ok((it, r.max_change));
                    if r.max_change < tolerance * self.cfg.shear_velocity {
                        break;
                    }
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.cfg.relaxation = saved;
        self.cfg.bed = saved_rule;
        self.window.clear();
        self.steps = 0;
        result
    }

    /// The lineage rule on the current `tau_g`.
    fn wind_speed_bed_height(&self, fraction: f64) -> f64 {
        let g = self.cfg.grid;
        let rho = self.cfg.air.density;
        let span = (g.dy() / self.cfg.roughness).ln();
        let threshold = fraction * self.cfg.shear_velocity;
        for k in 0..g.cells() {
            let tau_a = self.tau - 0.5 * (self.tau_g[k] + self.tau_g[k + 1]);
            let du = tau_a.signum() * (tau_a.abs() / rho).sqrt() / self.cfg.kappa * span;
            if du > threshold {
                return g.face(k);
            }
        }
        g.top()
    }

    /// The per-cell logarithms of `logs` for the current h0 and cutoff.
    fn ensure_logs(&mut self) {
        let key = [self.h0.to_bits(), self.cutoff.to_bits()];
        if self.logs_key == Some(key) {
            return;
        }
        let g = self.cfg.grid;
        let (h0, cut) = (self.h0, self.cutoff);
        for (k, l) in self.logs.iter_mut().enumerate() {
            let y_hi = g.face(k + 1);
            if y_hi <= cut {
                *l = CellLogs::BELOW_CUTOFF;
                continue;
            }
            // distance of the cell's lower end above h0: exactly y0 in the first cell
            let dist = if g.face(k) <= cut {
                self.cfg.roughness
            } else {
                g.face(k) - h0
            };
            *l = CellLogs {
                dist,
                ln_ratio: ((y_hi - h0) / dist).ln(),
                ln_dist: dist.ln(),
            };
        }
        self.logs_key = Some(key);
    }

    /// The fresh (unrelaxed) profile from `tau_g` into `fresh`.
    fn solve_fresh(&mut self) {
        self.ensure_logs();
        let g = self.cfg.grid;
        let n = g.cells();
        let cut = self.cutoff;
        let rho = self.cfg.air.density;
        let kappa = self.cfg.kappa;
        // The slope of the last cell, for the air stress it came from (the
        // cells above the grains all have the same).
        let mut last: Option<(u64, f64)> = None;
        self.fresh[0] = 0.0;
        for k in 0..n {
            let y_hi = g.face(k + 1);
            if y_hi <= cut {
                self.fresh[k + 1] = 0.0;
                continue;
            }
            let u_lo = if g.face(k) <= cut { 0.0 } else { self.fresh[k] };
            let tau_a = self.tau - 0.5 * (self.tau_g[k] + self.tau_g[k + 1]);
            let slope = match last {
                Some((bits, slope)) if bits == tau_a.to_bits() => slope,
                _ => {
                    let slope = tau_a.signum() * (tau_a.abs() / rho).sqrt() / kappa;
                    last = Some((tau_a.to_bits(), slope));
                    slope
                }
            };
            let u = u_lo + slope * self.logs[k].ln_ratio;
            self.fresh[k + 1] = u.max(0.0);
        }
    }

    /// Per-cell log-interpolation coefficients from `nodes` and h0.
    fn rebuild(&mut self) {
        self.ensure_logs();
        let g = self.cfg.grid;
        let n = g.cells();
        let (h0, cut) = (self.h0, self.cutoff);
        for k in 0..n {
            let y_hi = g.face(k + 1);
            if y_hi <= cut {
                self.coef[k] = [0.0; 3];
                continue;
            }
            let u_lo = if g.face(k) <= cut { 0.0 } else { self.nodes[k] };
            let CellLogs {
                dist,
                ln_ratio,
                ln_dist,
            } = self.logs[k];
            let b = (self.nodes[k + 1] - u_lo) / ln_ratio;
            self.coef[k] = coefficients(u_lo, b, dist, ln_dist);
        }
        // Above the grid: the unladen log law continued from the top node.
        let b = self.cfg.shear_velocity / self.cfg.kappa;
        let top = g.top();
        let (dist, u_lo) = if top <= cut {
            (self.cfg.roughness, 0.0)
        } else {
            (top - h0, self.nodes[n])
        };
        self.coef[n] = coefficients(u_lo, b, dist, dist.ln());
    }
}

/// A cell's distance above h0 and the logarithms the profile takes of it
/// (`WindProfile::logs`).
#[derive(Debug, Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct CellLogs {
    dist: f64,
    ln_ratio: f64,
    ln_dist: f64,
}

impl CellLogs {
    /// A cell wholly below the cutoff: nothing of it is used.
    const BELOW_CUTOFF: Self = CellLogs {
        dist: f64::NAN,
        ln_ratio: f64::NAN,
        ln_dist: f64::NAN,
    };
}

/// Lookup coefficients [a, b, c] of a cell, u = a + b ln((y − h0) c), for a cell that starts
/// `dist` above h0 with speed `u_lo` and log slope `b`.
///
/// Where u_lo ≥ |b| the absolute form (a = u_lo − b ln dist, c = 1) is used: its rounding error
/// is a few ulps of u there, and libm's ln is about twice as fast far from 1 as near 1. Near
/// the bed or in choked cells (u_lo < |b|) the ratio form (a = u_lo, c = 1/dist) keeps full
/// relative precision of the small speeds.
#[inline]
fn coefficients(u_lo: f64, b: f64, dist: f64, ln_dist: f64) -> [f64; 3] {
    if u_lo > 0.0 && u_lo >= b.abs() {
        [u_lo - b * ln_dist, b, 1.0]
    } else {
        [u_lo, b, 1.0 / dist]
    }
}

/// h0 by the solid-fraction rule, `None` when there is no solid.
fn solid_fraction_bed_height(
    s: &SolidBins,
    area: f64,
    fraction: f64,
    bulk_window: f64,
) -> Option<f64> {
    solid_fraction_bed_height_scan(s, area, fraction, bulk_window, ScanEnd::HighestSolid)
}

/// Where the search for the densest window ends.
#[derive(Clone, Copy)]
enum ScanEnd {
    /// One window past the highest occupied bin: what the rule uses.
    HighestSolid,
    /// The top of the grid (the scan as it was; the tests' reference).
    #[cfg(test)]
    Top,
}

fn solid_fraction_bed_height_scan(
    s: &SolidBins,
    area: f64,
    fraction: f64,
    bulk_window: f64,
    scan_end: ScanEnd,
) -> Option<f64> {
    let g = *s.grid();
    let n = g.cells();
    let w = ((bulk_window / g.dy()).round() as usize).clamp(1, n);
    // Densest stretch of w cells (first one on ties). Once the window has
    // passed the highest solid, `run` adds +0 − +0 and stays as it was (it
    // is never −0), so nothing changes: the scan ends there. (With bins
    // that are never negative it could end once the highest solid has
    // entered the window, since `run` only falls after that; the w cells
    // more keep the bits even then, and cost nothing worth saving.)
    let end = match scan_end {
        ScanEnd::HighestSolid => s
            .highest_occupied()
            .map_or(w, |top| (top + w + 1).clamp(w, n)),
        #[cfg(test)]
        ScanEnd::Top => n,
    };
    let mut run: f64 = (0..w).map(|k| s.solid_fraction(k, area)).sum();
    let (mut best, mut best_k) = (run, 0usize);
    for k in w..end {
        run += s.solid_fraction(k, area) - s.solid_fraction(k - w, area);
        if run > best * (1.0 + 1e-12) {
            best = run;
            best_k = k + 1 - w;
        }
    }
    let bulk = best / w as f64;
    if bulk <= 0.0 {
        return None;
    }
    let target = fraction * bulk;
    let mut prev = s.solid_fraction(best_k, area);
    for k in best_k + 1..n {
        let phi = s.solid_fraction(k, area);
        if phi < target {
            let t = if prev > phi {
                (prev - target) / (prev - phi)
            } else {
                0.0
            };
            return Some(g.centre(k - 1) + t * g.dy());
        }
        prev = phi;
    }
    Some(g.top())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_solid_fraction_rule_stops_at_the_highest_solid_with_the_bits_of_the_full_scan() {
        let d = 2e-4;
        let grid = Grid::new(0.0, 0.5 * d, 400).unwrap();
        let area = 50.0 * 7.5 * d * d;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for case in 0..200 {
            let mut s = SolidBins::new(grid);
            // A bed of 1 to 12 layers, a third of its grains removed again
            // (the sliding sums then leave rounding residues), and now and
            // then a grain high in the air.
            let layers = 1 + case % 12;
            let mut added = Vec::new();
            for _ in 0..(40 * layers) {
                let y = rng.random_range(0.5 * d..(layers as f64 + 0.5) * d);
                let r = rng.random_range(0.35 * d..0.65 * d);
                s.add_sphere(y, r).unwrap();
                added.push((y, r));
            }
            for &(y, r) in added.iter().step_by(3) {
                s.remove_sphere(y, r).unwrap();
            }
            if case % 5 == 0 {
                s.add_sphere(rng.random_range(20.0 * d..150.0 * d), 0.5 * d)
                    .unwrap();
            }
            for w in [1usize, 2, 4, 9, 400] {
                let window = w as f64 * grid.dy();
                // The scan as it was before it learned to stop at the highest solid.
                let expected = solid_fraction_bed_height_scan(&s, area, 0.5, window, ScanEnd::Top);
                let got = solid_fraction_bed_height(&s, area, 0.5, window);
                assert_eq!(
                    got.map(f64::to_bits),
                    expected.map(f64::to_bits),
                    "case {case}, window {w} cells"
                );
            }
        }
        let empty = SolidBins::new(grid);
        assert_eq!(solid_fraction_bed_height(&empty, area, 0.5, d), None);
        assert_eq!(
            solid_fraction_bed_height_scan(&empty, area, 0.5, d, ScanEnd::Top),
            None
        );
    }
}
