//! What one impact costs the paper bed, and what a sleeping rule changes in
//! its splash: a grain hits the settled paper bed (4 831 grains, kn = 500 N/m,
//! e = 0.9, dt = 1e-6 s, gravity, no wind) at 2 m/s and 12° below the
//! horizontal, at several places; for each sleeping rule the awake
//! grain-steps over the 20 ms after the impact (the cost) and the splash:
//! the impactor's rebound speed, the bed grains lifted above the bed top + D
//! (ejected), and those displaced more than 0.1 D and 0.5 D. Reference:
//! sleeping off; chaotic floor: sleeping off with the impact speed × (1 + 1e-9).
//!
//! `cargo run --release -p saltation --example impact_relax -- [--seed N] [--impacts K] [--ms T] [--rules a,b,..]
//!  [--chaos a,b,..] [--reference R] [--springs no] [--tangential-damping R] [--rolling MU] [--impact-speed V]
//!  [--trace T1,T2,..]`
//!
//! `--chaos a,b,..`: the rules that also run with the impact speed × (1 + 1e-9),
//! their chaotic floor (default `default`; `off` always does); `--reference R`:
//! the rule the last column's rms displacement difference is taken against
//! (default `default`). "deepest > 0.1 D": the depth below the bed top, at the
//! start, of the deepest bed grain displaced by more than 0.1 D; after the
//! means, the grains displaced by more than 0.1 D by depth (summed over the
//! impacts).
//!
//! Every run starts from the cached engine state of the settled bed (its
//! tangential and wall springs too, as `saltation::Simulation` does);
//! `--springs no` starts from the positions and statuses alone, as this
//! example did before 2026-12-14. `--tangential-damping R` (γt = R γn) and
//! `--rolling MU` (rolling resistance, μ_r = MU, η_r = 0.3) change the contact
//! model of every run, for diagnosis; `--impact-speed 0` drops the grain from
//! 50 D instead (it does not reach the bed within 15 ms): the bed alone. `--trace T1,T2,..` (ms after the start)
//! runs one impact per rule and, instead of the table, prints the awake set
//! at those times (for `off`: the grains above a sleeping threshold) by depth
//! below the bed top, speed, spin |ω| r and |F|/m (decade bins), how many of
//! them have a contact at the Coulomb cap and how many are quiet, the bed's
//! kinetic energy, and the wake and sleep events since the previous time:
//! re-wakes of grains that had fallen asleep, |F|/m at the last awake step
//! of a grain falling asleep and one step after a wake, and the waker (the
//! fastest awake partner in contact, classified by its contact-point speed).
//!
//! Rules: `off`, `default`, or `+`-joined changes of the defaults: `speedV`, `stepsN`, `wakeV`, `accV`,
//! e.g. `steps300`, `speed1e-3+steps300`,
//! `wake3e-3`, `wake1e-2`, `deepV` (the sleep speed V for the grains more than
//! 2.5 D below the highest centre: `Simulation::set_deep_sleep`, as the
//! facade's `SceneConfig::deep_sleep` places it 2 D below h0), `deepstepsN`
//! (the quiet steps those deep grains need: `Simulation::set_deep_sleep_steps`),
//! `spongeF@R` (a diagnostic absorbing layer: a viscous force −m γ v on the
//! awake grains from F D below h0 down, γ growing as the square of the depth
//! into it to R 1/s at the lowest centre), `frozenF` (a
//! frozen floor F D below h0, i.e. F + 0.5 D below the highest centre:
//! `Simulation::set_frozen_below`, as the facade's `SceneConfig::frozen_depth_d`
//! places it; combine it with `deepV` for the facade's default rule), `fixedF`
//! (every grain F D below h0 fixed at the start: `Simulation::fix_below`, as
//! the facade's `fixed_depth_d` until 2026-12-22, when the frozen floor
//! replaced it), and `still`: the facade's displacement rule
//! (`SceneConfig::still_sleep` with `StillSleep::default()`, applied here the
//! same way from outside the engine: an awake bed grain whose centre stayed
//! within 1e-4 D of its anchor for 1000 steps, slower than 1e-2 m/s, is put
//! to sleep, checked every 250 steps, at least 16 at a time).
#![allow(clippy::print_stdout)]

use std::time::Instant;

use glam::DVec3;
use saltation::SceneConfig;
use saltation::bed::{Bed, restore_engine, settled_bed};
use saltation::scene::StillSleep;
use saltation_dem::{
    Gravity, LinearSpringDashpot, Particles, RollingResistance, SimBox, SimConfig, Simulation,
    SleepConfig, Status,
};

/// The settled bed a run starts from: the cached engine state (tangential
/// and wall springs, velocities, statuses, sleep counters: what
/// `saltation::Simulation` starts from), or with `springs` false only the
/// positions and statuses (no springs: the bed of this example before
/// 2026-12-14, which creeps as it finds its friction again).
struct Start<'a> {
    scene: &'a SceneConfig,
    bed: &'a Bed,
    springs: bool,
    /// Diagnostic changes of the contact model (`--tangential-damping R`,
    /// `--rolling MU`): γt = R γn, and rolling resistance with μ_r = MU.
    tangential_damping: f64,
    rolling: Option<f64>,
    /// Impact speed (m/s; `--impact-speed`, default 2).
    impact_speed: f64,
}

/// The engine's height-dependent settings of a rule: the deep sleep speed
/// (`deepV`) and the frozen floor's depth below h0 in D (`frozenF`).
#[derive(Clone, Copy, Default)]
struct Levels {
    deep: Option<f64>,
    /// `deepstepsN`: the quiet steps of the deep grains
    /// (`Simulation::set_deep_sleep_steps`).
    deep_steps: Option<u32>,
    frozen: Option<f64>,
    /// `fixedF`: every grain F D below h0 fixed at the start
    /// (`Simulation::fix_below`, as the facade's retired `fixed_depth_d`).
    fixed: Option<f64>,
    /// `spongeF@R`: a viscous sponge from F D below h0 down to the lowest
    /// centre, its rate growing as the square of the depth into it to R
    /// (1/s) at the bottom (a diagnostic: an absorbing layer, as if the bed
    /// went on below).
    sponge: Option<(f64, f64)>,
}

/// The sponge of `spongeF@R`: −m γ(y) v on every awake grain below `top`,
/// γ = rate ((top − y) / (top − bottom))².
struct Sponge {
    top: f64,
    bottom: f64,
    rate: f64,
}

impl saltation_dem::Forcing for Sponge {
    fn apply(
        &mut self,
        ctx: &saltation_dem::ForcingContext<'_>,
        particles: &saltation_dem::ParticleView<'_>,
        force: &mut [DVec3],
    ) {
        for &i in ctx.awake {
            let i = i as usize;
            let y = particles.position[i].y;
            if y < self.top {
                let f = ((self.top - y) / (self.top - self.bottom)).min(1.0);
                force[i] -= self.rate * f * f * particles.mass[i] * particles.velocity[i];
            }
        }
    }

    fn touches_non_awake(&self) -> bool {
        false
    }
}

impl Levels {
    /// The sponge of the rule, if any, on `bed` (grain diameter `d`).
    fn sponge(&self, bed: &Bed, d: f64) -> Option<Sponge> {
        let (depth, rate) = self.sponge?;
        let top = bed.position.iter().map(|x| x.y).fold(f64::MIN, f64::max);
        let bottom = bed.position.iter().map(|x| x.y).fold(f64::MAX, f64::min);
        Some(Sponge {
            top: top - (depth + 0.5) * d,
            bottom,
            rate,
        })
    }
}

impl Start<'_> {
    fn engine(
        &self,
        sleep: Option<SleepConfig>,
        levels: Levels,
    ) -> Result<Simulation<LinearSpringDashpot>, Box<dyn std::error::Error>> {
        let mut sim = self.engine_inner(sleep)?;
        // h0 taken as half a diameter below the highest centre.
        let top = self.bed.position.iter().map(|x| x.y).fold(0.0, f64::max);
        let d = self.scene.diameter;
        if let Some(speed) = levels.deep {
            // As the facade's `deep_sleep` (2 D below h0).
            sim.set_deep_sleep(Some((top - 2.5 * d, speed)))?;
        }
        sim.set_deep_sleep_steps(levels.deep_steps)?;
        if let Some(depth) = levels.frozen {
            // As the facade's `frozen_depth_d` (F D below h0).
            sim.set_frozen_below(Some(top - (depth + 0.5) * d))?;
        }
        if let Some(depth) = levels.fixed {
            // As the facade's retired `fixed_depth_d` (F D below the initial h0).
            sim.fix_below(top - (depth + 0.5) * d);
        }
        Ok(sim)
    }

    fn engine_inner(
        &self,
        sleep: Option<SleepConfig>,
    ) -> Result<Simulation<LinearSpringDashpot>, Box<dyn std::error::Error>> {
        let scene = self.scene;
        let [lx, ly, lz] = scene.box_size();
        // The scene's law with the diagnostic dashpot (on the scene's bed).
        let law = SceneConfig {
            tangential_damping_ratio: self.tangential_damping,
            ..scene.clone()
        }
        .contact_law()?;
        let config = SimConfig {
            dt: Some(scene.dt),
            sleep,
            skin: Some(scene.skin_d * scene.diameter),
            ..SimConfig::default()
        };
        let bed = self.bed;
        let rolling = match self.rolling {
            Some(mu) => Some(RollingResistance::new(
                scene.stiffness_ratio * scene.stiffness,
                mu,
                0.3,
            )?),
            None => None,
        };
        if self.springs
            && let Some(state) = &bed.state
        {
            let mut sim = restore_engine(scene, state, bed.radius.len(), law, config)?;
            if rolling.is_some() {
                sim.set_rolling_resistance(rolling);
            }
            return Ok(sim);
        }
        let particles = Particles::from_spheres(&bed.position, &bed.radius, scene.grain_density)?;
        let mut sim = Simulation::new(particles, SimBox::new(lx, ly, lz)?, law, config)?;
        if rolling.is_some() {
            sim.set_rolling_resistance(rolling);
        }
        if sleep.is_some() {
            let status = bed
                .status
                .clone()
                .unwrap_or_else(|| vec![Status::Asleep; bed.radius.len()]);
            sim.particles_mut().status_mut().copy_from_slice(&status);
        }
        Ok(sim)
    }
}

struct Outcome {
    awake_steps: u64,
    wall: f64,
    rebound: f64,
    ejected: usize,
    moved01: usize,
    moved05: usize,
    last_busy_ms: f64,
    /// Depth below the bed top (D, at the start) of the deepest bed grain
    /// displaced by more than 0.1 D (0 if none).
    deepest01: f64,
    /// Bed grains displaced by more than 0.1 D, by their depth below the bed
    /// top at the start: < 1, 1–2, 2–3, 3–4, 4–6, ≥ 6 D.
    moved01_by_depth: [usize; 6],
    disp: Vec<DVec3>,
}

/// A rule name: `off`, `default`, or `+`-joined tokens `speedV`, `stepsN`,
/// `wakeV`, `accV` (the acceleration acceptance, m/s²), `deepV`, `frozenF`, `fixedF`,
/// `deepstepsN`, `spongeF@R`, `still` changing the defaults (e.g. `speed1e-3+steps300`).
fn rule(name: &str) -> Result<(Option<SleepConfig>, bool, Levels), String> {
    let mut s = SleepConfig::default();
    let mut disp = false;
    let mut levels = Levels::default();
    if name == "off" {
        return Ok((None, false, levels));
    }
    for t in name.split('+') {
        let bad = || format!("bad rule token {t}");
        if t == "default" {
        } else if t == "still" {
            disp = true;
        } else if let Some(v) = t.strip_prefix("speed") {
            s.speed = v.parse().map_err(|_| bad())?;
        } else if let Some(v) = t.strip_prefix("steps") {
            s.steps = v.parse().map_err(|_| bad())?;
        } else if let Some(v) = t.strip_prefix("wake") {
            s.wake_speed = v.parse().map_err(|_| bad())?;
        } else if let Some(v) = t.strip_prefix("deepsteps") {
            levels.deep_steps = Some(v.parse().map_err(|_| bad())?);
        } else if let Some(v) = t.strip_prefix("deep") {
            levels.deep = Some(v.parse().map_err(|_| bad())?);
        } else if let Some(v) = t.strip_prefix("frozen") {
            levels.frozen = Some(v.parse().map_err(|_| bad())?);
        } else if let Some(v) = t.strip_prefix("fixed") {
            levels.fixed = Some(v.parse().map_err(|_| bad())?);
        } else if let Some(v) = t.strip_prefix("sponge") {
            let (f, r) = v.split_once('@').ok_or_else(bad)?;
            let (f, r): (f64, f64) = (f.parse().map_err(|_| bad())?, r.parse().map_err(|_| bad())?);
            if !(f.is_finite() && r.is_finite() && r >= 0.0) {
                return Err(bad());
            }
            levels.sponge = Some((f, r));
        } else if let Some(v) = t.strip_prefix("acc") {
            s.acceleration = v.parse().map_err(|_| bad())?;
        } else {
            return Err(bad());
        }
    }
    Ok((Some(s), disp, levels))
}

#[allow(clippy::too_many_arguments)]
fn impact(
    start: &Start,
    (sleep, levels): (Option<SleepConfig>, Levels),
    disp_rule: bool,
    x0: f64,
    dv: f64,
    steps: u64,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    let scene = start.scene;
    let d = scene.diameter;
    let [_, _, lz] = scene.box_size();
    let mut sim = start.engine(sleep, levels)?;
    let pos = &start.bed.position;
    let mut g = Gravity::new(DVec3::new(0.0, -scene.gravity, 0.0));
    let mut sponge = levels.sponge(start.bed, d);
    let n_bed = pos.len();
    let top = pos.iter().map(|x| x.y).fold(0.0, f64::max);
    let angle = 12f64.to_radians();
    let v = start.impact_speed * (1.0 + dv);
    // With no impact speed the grain starts 50 D above the bed (it falls
    // ≈ 5 D in 15 ms): the bed's own evolution, for comparison.
    let y0 = if start.impact_speed > 0.0 { 1.5 } else { 50.0 };
    let k = sim.add_particle(
        DVec3::new(x0, top + y0 * d, 0.5 * lz),
        DVec3::new(v * angle.cos(), -v * angle.sin(), 0.0),
        0.5 * d,
        scene.grain_density,
    )?;
    let x_start: Vec<DVec3> = sim.particles().position()[..n_bed].to_vec();
    let mut ejected = vec![false; n_bed];
    let still = StillSleep::default();
    let mut anchor = x_start.clone();
    let mut since = vec![0u64; n_bed];
    let mut was_awake = vec![false; n_bed];
    let (mut awake_steps, mut rebound, mut hit, mut last_busy) = (0u64, f64::NAN, false, 0u64);
    let t0 = Instant::now();
    for s in 1..=steps {
        match sponge.as_mut() {
            Some(sp) => sim.step(&mut [&mut g, sp]),
            None => sim.step(&mut [&mut g]),
        }
        let awake = sim.awake().to_vec();
        awake_steps += awake.len() as u64;
        if awake.len() > 10 {
            last_busy = s;
        }
        let p = sim.particles();
        for &i in &awake {
            let i = i as usize;
            if i < n_bed && p.position()[i].y > top + d {
                ejected[i] = true;
            }
        }
        let (xk, vk) = (p.position()[k], p.velocity()[k]);
        if vk.y < 0.0 && xk.y < top + d {
            hit = true;
        }
        if hit && rebound.is_nan() && vk.y > 0.0 && xk.y > top + 1.5 * d {
            rebound = vk.length();
        }
        if disp_rule && s % still.every == 0 {
            let tol = still.displacement_d * d;
            let tol2 = tol * tol;
            let vmax2 = still.max_speed * still.max_speed;
            let mut put = Vec::new();
            for &i in &awake {
                let i = i as usize;
                if i >= n_bed {
                    continue;
                }
                let x = p.position()[i];
                if !was_awake[i]
                    || sim.sim_box().minimum_image(x - anchor[i]).length_squared() > tol2
                {
                    anchor[i] = x;
                    since[i] = s;
                } else if s - since[i] >= still.steps
                    && p.velocity()[i].length_squared() < vmax2
                    && p.angular_velocity()[i].length_squared() * p.radius()[i].powi(2) < vmax2
                {
                    put.push(i);
                }
            }
            for (i, w) in was_awake.iter_mut().enumerate() {
                *w = p.status()[i].is_awake();
            }
            if put.len() >= still.min_grains {
                let pm = sim.particles_mut();
                for &i in &put {
                    pm.status_mut()[i] = Status::Asleep;
                    pm.velocity_mut()[i] = DVec3::ZERO;
                    pm.angular_velocity_mut()[i] = DVec3::ZERO;
                    was_awake[i] = false;
                }
            }
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let b = *sim.sim_box();
    let p = sim.particles();
    let disp: Vec<DVec3> = (0..n_bed)
        .map(|i| b.minimum_image(p.position()[i] - x_start[i]))
        .collect();
    let moved01 = disp.iter().filter(|u| u.length() > 0.1 * d).count();
    let moved05 = disp.iter().filter(|u| u.length() > 0.5 * d).count();
    let deepest01 = disp
        .iter()
        .zip(&x_start)
        .filter(|(u, _)| u.length() > 0.1 * d)
        .map(|(_, x)| (top - x.y) / d)
        .fold(0.0, f64::max);
    let mut moved01_by_depth = [0usize; 6];
    for (u, x) in disp.iter().zip(&x_start) {
        if u.length() > 0.1 * d {
            let z = (top - x.y) / d;
            let bin = [1.0, 2.0, 3.0, 4.0, 6.0]
                .iter()
                .take_while(|b| z >= **b)
                .count();
            moved01_by_depth[bin] += 1;
        }
    }
    Ok(Outcome {
        awake_steps,
        wall,
        rebound,
        ejected: ejected.iter().filter(|e| **e).count(),
        moved01,
        moved05,
        last_busy_ms: last_busy as f64 * scene.dt * 1e3,
        deepest01,
        moved01_by_depth,
        disp,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut seed = 1u64;
    let mut impacts = 4usize;
    let mut ms = 20.0;
    let mut springs = true;
    let mut tangential_damping = 0.0;
    let mut rolling: Option<f64> = None;
    let mut impact_speed = 2.0;
    let mut trace_at: Option<Vec<f64>> = None;
    let mut chaos: Vec<String> = vec!["default".into()];
    let mut reference = "default".to_string();
    let mut rules: Vec<String> = [
        "off",
        "default",
        "steps300",
        "steps100",
        "speed3e-4",
        "speed1e-3",
        "wake3e-3",
        "wake1e-2",
        "still",
    ]
    .map(String::from)
    .to_vec();
    let args: Vec<String> = std::env::args().skip(1).collect();
    for w in args.chunks(2) {
        let v = w.get(1).cloned().unwrap_or_default();
        match w[0].as_str() {
            "--seed" => seed = v.parse()?,
            "--impacts" => impacts = v.parse()?,
            "--ms" => ms = v.parse()?,
            "--rules" => rules = v.split(',').map(String::from).collect(),
            "--chaos" => chaos = v.split(',').map(String::from).collect(),
            "--reference" => reference = v,
            "--springs" => springs = v != "no",
            "--tangential-damping" => tangential_damping = v.parse()?,
            "--rolling" => rolling = Some(v.parse()?),
            "--impact-speed" => impact_speed = v.parse()?,
            "--trace" => trace_at = Some(v.split(',').map(str::parse).collect::<Result<_, _>>()?),
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let scene = SceneConfig::paper();
    let cache = std::env::temp_dir().join("saltation-beds");
    let (bed, _) = settled_bed(&scene, seed, &cache)?;
    let start = Start {
        scene: &scene,
        bed: &bed,
        springs,
        tangential_damping,
        rolling,
        impact_speed,
    };
    let steps = scene.steps_in(ms * 1e-3);
    let lx = scene.box_size()[0];
    if let Some(at) = trace_at {
        for m in 0..impacts {
            let x0 = (m as f64 + 0.1) / impacts as f64 * lx;
            for r in &rules {
                trace(&start, r, x0, steps, &at)?;
            }
        }
        return Ok(());
    }
    println!(
        "seed {seed}, {} grains, {impacts} impacts at 2 m/s, 12 deg, {ms} ms each",
        bed.radius.len()
    );
    println!(
        "| rule | impact x (D) | awake grain-steps | wall s | rebound m/s | ejected | moved > 0.1 D | moved > 0.5 D | deepest > 0.1 D (D) | busy until ms | rms displacement vs off (D) | vs {reference} (D) |"
    );
    let mut sums: Vec<(String, [f64; 9], usize)> = Vec::new();
    let mut deepest: Vec<(String, f64, [usize; 6])> = Vec::new();
    for m in 0..impacts {
        let x0 = (m as f64 + 0.1) / impacts as f64 * lx;
        let off = impact(&start, (None, Levels::default()), false, x0, 0.0, steps)?;
        let mut cases: Vec<(String, Outcome)> = Vec::new();
        for r in &rules {
            if r == "off" {
                continue;
            }
            let (sc, dr, levels) = rule(r)?;
            cases.push((r.clone(), impact(&start, (sc, levels), dr, x0, 0.0, steps)?));
        }
        for r in &chaos {
            if r == "off" {
                continue;
            }
            let (sc, dr, levels) = rule(r)?;
            cases.push((
                format!("{r}, v x (1 + 1e-9)"),
                impact(&start, (sc, levels), dr, x0, 1e-9, steps)?,
            ));
        }
        cases.push((
            "off, v x (1 + 1e-9)".into(),
            impact(&start, (None, Levels::default()), false, x0, 1e-9, steps)?,
        ));
        let mut all = vec![("off".to_string(), off)];
        all.extend(cases);
        let off_disp = all[0].1.disp.clone();
        let def_disp = all
            .iter()
            .find(|(n, _)| *n == reference)
            .map_or_else(|| off_disp.clone(), |(_, o)| o.disp.clone());
        let rms_of = |a: &[DVec3], b: &[DVec3]| {
            (a.iter()
                .zip(b)
                .map(|(x, y)| (*x - *y).length_squared())
                .sum::<f64>()
                / a.len() as f64)
                .sqrt()
                / scene.diameter
        };
        for (name, o) in &all {
            let rms = rms_of(&o.disp, &off_disp);
            let rms_def = rms_of(&o.disp, &def_disp);
            println!(
                "| {name} | {:.1} | {:.3e} | {:.2} | {:.4} | {} | {} | {} | {:.2} | {:.1} | {:.4} | {:.4} |",
                x0 / scene.diameter,
                o.awake_steps,
                o.wall,
                o.rebound,
                o.ejected,
                o.moved01,
                o.moved05,
                o.deepest01,
                o.last_busy_ms,
                rms,
                rms_def
            );
            let row = [
                o.awake_steps as f64,
                o.wall,
                o.rebound,
                o.ejected as f64,
                o.moved01 as f64,
                o.moved05 as f64,
                rms,
                rms_def,
                o.deepest01,
            ];
            match sums.iter_mut().find(|s| &s.0 == name) {
                Some(s) => {
                    for (a, b) in s.1.iter_mut().zip(row) {
                        *a += b;
                    }
                    s.2 += 1;
                }
                None => sums.push((name.clone(), row, 1)),
            }
            match deepest.iter_mut().find(|s| &s.0 == name) {
                Some(s) => {
                    s.1 = s.1.max(o.deepest01);
                    for (a, b) in s.2.iter_mut().zip(o.moved01_by_depth) {
                        *a += b;
                    }
                }
                None => deepest.push((name.clone(), o.deepest01, o.moved01_by_depth)),
            }
        }
    }
    println!("\nmeans over the impacts:");
    println!(
        "| rule | awake grain-steps | wall s | rebound m/s | ejected | moved > 0.1 D | moved > 0.5 D | deepest > 0.1 D (D), mean / max | rms displacement vs off (D) | vs {reference} (D) |"
    );
    for ((name, s, n), (_, dmax, _)) in sums.iter().zip(&deepest) {
        let k = *n as f64;
        println!(
            "| {name} | {:.3e} | {:.2} | {:.4} | {:.2} | {:.1} | {:.1} | {:.2} / {dmax:.2} | {:.4} | {:.4} |",
            s[0] / k,
            s[1] / k,
            s[2] / k,
            s[3] / k,
            s[4] / k,
            s[5] / k,
            s[8] / k,
            s[6] / k,
            s[7] / k
        );
    }
    println!(
        "\nbed grains displaced > 0.1 D, summed over the impacts, by depth below the top at the start:"
    );
    println!("| rule | < 1 D | 1-2 D | 2-3 D | 3-4 D | 4-6 D | >= 6 D |");
    for (name, _, h) in &deepest {
        println!(
            "| {name} | {} | {} | {} | {} | {} | {} |",
            h[0], h[1], h[2], h[3], h[4], h[5]
        );
    }
    Ok(())
}

/// Decade bins: `< a`, `a..10a`, `10a..100a`, `>= 100a`.
fn bin4(x: f64, a: f64) -> usize {
    if x < a {
        0
    } else if x < 10.0 * a {
        1
    } else if x < 100.0 * a {
        2
    } else {
        3
    }
}

/// `--trace`: one impact per rule, with the awake set classified at a list of
/// times after the impact and the wake/sleep events between them.
fn trace(
    start: &Start,
    name: &str,
    x0: f64,
    steps: u64,
    at_ms: &[f64],
) -> Result<(), Box<dyn std::error::Error>> {
    let scene = start.scene;
    let (sleep, _, levels) = rule(name)?;
    let sc = sleep.unwrap_or_default();
    let d = scene.diameter;
    let [_, _, lz] = scene.box_size();
    let mut sim = start.engine(sleep, levels)?;
    let pos0 = start.bed.position.clone();
    let n_bed = pos0.len();
    let mut g = Gravity::new(DVec3::new(0.0, -scene.gravity, 0.0));
    let mut sponge = levels.sponge(start.bed, d);
    let top = pos0.iter().map(|x| x.y).fold(0.0, f64::max);
    let angle = 12f64.to_radians();
    let k = sim.add_particle(
        DVec3::new(x0, top + 1.5 * d, 0.5 * lz),
        DVec3::new(
            start.impact_speed * angle.cos(),
            -start.impact_speed * angle.sin(),
            0.0,
        ),
        0.5 * d,
        scene.grain_density,
    )?;
    let n = n_bed + 1;
    let (kn, kt, mu) = (
        scene.stiffness,
        scene.stiffness_ratio * scene.stiffness,
        scene.friction,
    );
    // The bed's own imbalance at the start: |F|/m of every grain as if awake.
    {
        let mut probe = start.engine(None, Levels::default())?;
        probe.prime(&mut [&mut g]);
        let p = probe.particles();
        let mut h = [0usize; 4];
        for i in 0..n_bed {
            h[bin4(p.force()[i].length() / p.mass()[i], 1.0)] += 1;
        }
        let st = start.bed.status.clone().unwrap_or_default();
        let asleep = st.iter().filter(|s| **s == Status::Asleep).count();
        println!(
            "[{name}] bed at start: {asleep} of {n_bed} asleep; |F|/m of all grains as if awake <1, 1-10, 10-100, >=100 m/s2: {h:?}"
        );
    }
    let mut prev: Vec<Status> = sim.particles().status().to_vec();
    let mut last_acc = vec![0.0f64; n];
    let mut wakes = vec![0u32; n];
    let mut slept_after = vec![false; n];
    let mut generation = vec![u32::MAX; n];
    for i in 0..n {
        if prev[i].is_awake() {
            generation[i] = 0;
        }
    }
    generation[k] = 0;
    let mut just_woken: Vec<usize> = Vec::new();
    // Interval counters.
    let mut iv_wakes = 0usize;
    let mut iv_rewakes = 0usize;
    let mut iv_sleeps = 0usize;
    let mut iv_sleep_acc = [0usize; 4];
    let mut iv_woken_acc = [0usize; 4];
    let mut iv_waker = [0usize; 4]; // impactor, |vc|<wake, approach vn<wake, else
    let mut iv_no_waker = 0usize;
    let mut iv_gen_max = 0u32;
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut adj_build = u64::MAX;
    let mut awake_steps = 0u64;
    let (mut above_steps, mut held_steps) = (0u64, 0u64);
    let mut last_loud = vec![0u64; n_bed];
    let marks: Vec<u64> = at_ms.iter().map(|t| scene.steps_in(t * 1e-3)).collect();
    println!(
        "[{name}] t ms | awake (off: above a threshold) | quiet | depth <1,1-2,2-4,4-8,>=8 D | speed <1e-5,..,>=1e-3 | spin wr | |F|/m <1,..,>=100 | with a sliding contact | KE bed J; below the top layer and slower than 1e-2 m/s: translation, rotation | wakes | of them re-wakes | sleeps | |F|/m at sleep | |F|/m 1 step after wake | waker: impactor, |v_c|<wake, v_n approach<wake, other | no waker found | max generation | awake grain-steps"
    );
    for s in 1..=steps {
        match sponge.as_mut() {
            Some(sp) => sim.step(&mut [&mut g, sp]),
            None => sim.step(&mut [&mut g]),
        }
        let reb = sim.rebuild_count();
        if reb != adj_build {
            adj_build = reb;
            adj.iter_mut().for_each(Vec::clear);
            for (q, [i, j]) in sim.pairs().iter().enumerate() {
                adj[*i as usize].push(q);
                adj[*j as usize].push(q);
            }
        }
        let b = *sim.sim_box();
        let p = sim.particles();
        let (x, v, w, r, m, f, st) = (
            p.position(),
            p.velocity(),
            p.angular_velocity(),
            p.radius(),
            p.mass(),
            p.force(),
            p.status(),
        );
        for &i in &just_woken {
            if st[i].is_awake() {
                iv_woken_acc[bin4(f[i].length() / m[i], 1.0)] += 1;
            }
        }
        just_woken.clear();
        let mut n_awake = 0usize;
        for i in 0..n {
            let now = st[i];
            if now.is_awake() {
                n_awake += 1;
            }
            if prev[i] == Status::Asleep && now.is_awake() {
                iv_wakes += 1;
                wakes[i] += 1;
                if slept_after[i] {
                    iv_rewakes += 1;
                }
                just_woken.push(i);
                // The waker: an awake partner in contact faster than the wake speed.
                let mut best: Option<(usize, DVec3)> = None;
                for &q in &adj[i] {
                    let [a, c] = sim.pairs()[q];
                    let o = if a as usize == i { c } else { a } as usize;
                    if !prev[o].is_awake() || v[o].length() <= sc.wake_speed {
                        continue;
                    }
                    let dx = b.minimum_image(x[i] - x[o]);
                    if dx.length() < r[i] + r[o] {
                        let nrm = dx.normalize();
                        if best.is_none_or(|(bo, _)| v[o].length() > v[bo].length()) {
                            best = Some((o, nrm));
                        }
                    }
                }
                match best {
                    None => iv_no_waker += 1,
                    Some((o, nrm)) => {
                        let gen_o = if generation[o] == u32::MAX {
                            0
                        } else {
                            generation[o]
                        };
                        generation[i] = gen_o + 1;
                        iv_gen_max = iv_gen_max.max(generation[i]);
                        let vc = v[o] + w[o].cross(r[o] * nrm);
                        if o == k {
                            iv_waker[0] += 1;
                        } else if vc.length() <= sc.wake_speed {
                            iv_waker[1] += 1;
                        } else if vc.dot(nrm) <= sc.wake_speed {
                            iv_waker[2] += 1;
                        } else {
                            iv_waker[3] += 1;
                        }
                    }
                }
            } else if prev[i].is_awake() && now == Status::Asleep {
                iv_sleeps += 1;
                slept_after[i] = true;
                iv_sleep_acc[bin4(last_acc[i], 1.0)] += 1;
            }
            if now.is_awake() {
                last_acc[i] = f[i].length() / m[i];
            }
            prev[i] = now;
        }
        awake_steps += n_awake as u64;
        if sleep.is_none() {
            // The bed grains above a threshold now, and those above one within
            // the last `sc.steps` steps (what the rule would keep awake if the
            // wake were exact).
            let (v2, a2) = (sc.speed * sc.speed, sc.acceleration * sc.acceleration);
            for i in 0..n_bed {
                let loud = v[i].length_squared() >= v2
                    || w[i].length_squared() * r[i] * r[i] >= v2
                    || f[i].length_squared() >= a2 * m[i] * m[i];
                if loud {
                    above_steps += 1;
                    last_loud[i] = s;
                }
                if last_loud[i] > 0 && s - last_loud[i] < u64::from(sc.steps) {
                    held_steps += 1;
                }
            }
        }
        if let Some(mi) = marks.iter().position(|&t| t == s) {
            let off = sleep.is_none();
            let (v2, a2) = (sc.speed * sc.speed, sc.acceleration * sc.acceleration);
            let mut cnt = 0usize;
            let mut quiet = 0usize;
            let mut depth = [0usize; 5];
            let (mut hv, mut hw, mut ha) = ([0usize; 4], [0usize; 4], [0usize; 4]);
            let mut sliding = vec![false; n];
            for (q, [a, c]) in sim.pairs().iter().enumerate() {
                let (a, c) = (*a as usize, *c as usize);
                let dx = b.minimum_image(x[a] - x[c]);
                let dl = dx.length();
                let ov = r[a] + r[c] - dl;
                if ov <= 0.0 {
                    continue;
                }
                let nrm = dx / dl;
                let meff = m[a] * m[c] / (m[a] + m[c]);
                let vn = (v[a] - v[c]).dot(nrm);
                let fnm = (kn * ov - sim.law().normal_damping(meff) * vn).max(0.0);
                let xi = sim.contact_histories()[q];
                if kt * xi.length() >= mu * fnm * (1.0 - 1e-9) {
                    sliding[a] = true;
                    sliding[c] = true;
                }
            }
            let mut n_slide = 0usize;
            let mut ke = 0.0;
            let (mut ke_t, mut ke_r) = (0.0, 0.0);
            for i in 0..n_bed {
                ke += 0.5 * m[i] * v[i].length_squared()
                    + 0.5 * p.inertia()[i] * w[i].length_squared();
                if v[i].length() < 1e-2 && (top - x[i].y) > d {
                    ke_t += 0.5 * m[i] * v[i].length_squared();
                    ke_r += 0.5 * p.inertia()[i] * w[i].length_squared();
                }
                let ri = r[i];
                let q = v[i].length_squared() < v2
                    && w[i].length_squared() * ri * ri < v2
                    && f[i].length_squared() < a2 * m[i] * m[i];
                let counted = if off { !q } else { st[i].is_awake() };
                if !counted {
                    continue;
                }
                cnt += 1;
                if q {
                    quiet += 1;
                }
                let dd = (top - x[i].y) / d;
                depth[if dd < 1.0 {
                    0
                } else if dd < 2.0 {
                    1
                } else if dd < 4.0 {
                    2
                } else if dd < 8.0 {
                    3
                } else {
                    4
                }] += 1;
                hv[bin4(v[i].length(), 1e-5)] += 1;
                hw[bin4(w[i].length() * ri, 1e-5)] += 1;
                ha[bin4(f[i].length() / m[i], 1.0)] += 1;
                if sliding[i] {
                    n_slide += 1;
                }
            }
            println!(
                "[{name}] {:.1} | {cnt} | {quiet} | {depth:?} | {hv:?} | {hw:?} | {ha:?} | {n_slide} | {ke:.3e} {ke_t:.3e} {ke_r:.3e} | {iv_wakes} | {iv_rewakes} | {iv_sleeps} | {iv_sleep_acc:?} | {iv_woken_acc:?} | {iv_waker:?} | {iv_no_waker} | {iv_gen_max} | {awake_steps:.3e}",
                at_ms[mi],
                awake_steps = awake_steps as f64
            );
            iv_wakes = 0;
            iv_rewakes = 0;
            iv_sleeps = 0;
            iv_sleep_acc = [0; 4];
            iv_woken_acc = [0; 4];
            iv_waker = [0; 4];
            iv_no_waker = 0;
            iv_gen_max = 0;
        }
    }
    if sleep.is_none() {
        println!(
            "[{name}] bed grain-steps above a sleeping threshold: {above_steps:.3e}; within {} steps of being above one: {held_steps:.3e}",
            sc.steps,
            above_steps = above_steps as f64,
            held_steps = held_steps as f64
        );
    }
    let multi = wakes.iter().filter(|w| **w >= 2).count();
    let once = wakes.iter().filter(|w| **w >= 1).count();
    println!(
        "[{name}] grains woken at least once: {once}, at least twice: {multi}, most wakes of one grain: {}",
        wakes.iter().max().unwrap_or(&0)
    );
    Ok(())
}
