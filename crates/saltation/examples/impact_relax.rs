//! What one impact costs the paper bed, and what a sleeping rule changes in
//! its splash: a grain hits the settled paper bed (4 831 grains, kn = 500 N/m,
//! e = 0.9, dt = 1e-6 s, gravity, no wind) at 2 m/s and 12° below the
//! horizontal, at several places; for each sleeping rule the awake
//! grain-steps over the 20 ms after the impact (the cost) and the splash:
//! the impactor's rebound speed, the bed grains lifted above the bed top + D
//! (ejected), and those displaced more than 0.1 D and 0.5 D. Reference:
//! sleeping off; chaotic floor: sleeping off with the impact speed × (1 + 1e-9).
//!
//! `cargo run --release -p saltation --example impact_relax -- [--seed N] [--impacts K] [--ms T] [--rules a,b,..]`
//!
//! Rules: `off`, `default`, or `+`-joined changes of the defaults: `speedV`, `stepsN`, `wakeV`,
//! e.g. `steps300`, `speed1e-3+steps300`,
//! `wake3e-3`, `wake1e-2`, and `still`: the facade's displacement rule
//! (`SceneConfig::still_sleep` with `StillSleep::default()`, applied here the
//! same way from outside the engine: an awake bed grain whose centre stayed
//! within 1e-4 D of its anchor for 1000 steps, slower than 1e-2 m/s, is put
//! to sleep, checked every 250 steps, at least 16 at a time).
#![allow(clippy::print_stdout)]

use std::time::Instant;

use glam::DVec3;
use saltation::SceneConfig;
use saltation::bed::settled_bed;
use saltation::scene::StillSleep;
use saltation_dem::{
    Gravity, LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation, SleepConfig, Status,
};

struct Outcome {
    awake_steps: u64,
    wall: f64,
    rebound: f64,
    ejected: usize,
    moved01: usize,
    moved05: usize,
    last_busy_ms: f64,
    disp: Vec<DVec3>,
}

/// A rule name: `off`, `default`, or `+`-joined tokens `speedV`, `stepsN`,
/// `wakeV`, `disp` changing the defaults (e.g. `speed1e-3+steps300`).
fn rule(name: &str) -> Result<(Option<SleepConfig>, bool), String> {
    let mut s = SleepConfig::default();
    let mut disp = false;
    if name == "off" {
        return Ok((None, false));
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
        } else {
            return Err(bad());
        }
    }
    Ok((Some(s), disp))
}

#[allow(clippy::too_many_arguments)]
fn impact(
    scene: &SceneConfig,
    pos: &[DVec3],
    rad: &[f64],
    status: &[Status],
    sleep: Option<SleepConfig>,
    disp_rule: bool,
    x0: f64,
    dv: f64,
    steps: u64,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    let d = scene.diameter;
    let [lx, ly, lz] = scene.box_size();
    let particles = Particles::from_spheres(pos, rad, scene.grain_density)?;
    let law = LinearSpringDashpot::new(scene.stiffness, scene.restitution, scene.friction)?
        .with_tangential_stiffness(scene.stiffness_ratio * scene.stiffness)?;
    let config = SimConfig {
        dt: Some(scene.dt),
        sleep,
        skin: Some(scene.skin_d * d),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(particles, SimBox::new(lx, ly, lz)?, law, config)?;
    if sleep.is_some() {
        sim.particles_mut().status_mut().copy_from_slice(status);
    }
    let mut g = Gravity::new(DVec3::new(0.0, -scene.gravity, 0.0));
    let n_bed = pos.len();
    let top = pos.iter().map(|x| x.y).fold(0.0, f64::max);
    let angle = 12f64.to_radians();
    let v = 2.0 * (1.0 + dv);
    let k = sim.add_particle(
        DVec3::new(x0, top + 1.5 * d, 0.5 * lz),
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
        sim.step(&mut [&mut g]);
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
    Ok(Outcome {
        awake_steps,
        wall,
        rebound,
        ejected: ejected.iter().filter(|e| **e).count(),
        moved01,
        moved05,
        last_busy_ms: last_busy as f64 * scene.dt * 1e3,
        disp,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut seed = 1u64;
    let mut impacts = 4usize;
    let mut ms = 20.0;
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
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let scene = SceneConfig::paper();
    let cache = std::env::temp_dir().join("saltation-beds");
    let (bed, _) = settled_bed(&scene, seed, &cache)?;
    let status = bed
        .status
        .clone()
        .unwrap_or_else(|| vec![Status::Asleep; bed.radius.len()]);
    let steps = scene.steps_in(ms * 1e-3);
    let lx = scene.box_size()[0];
    println!(
        "seed {seed}, {} grains, {impacts} impacts at 2 m/s, 12 deg, {ms} ms each",
        bed.radius.len()
    );
    println!(
        "| rule | impact x (D) | awake grain-steps | wall s | rebound m/s | ejected | moved > 0.1 D | moved > 0.5 D | busy until ms | rms displacement vs off (D) | vs default (D) |"
    );
    let mut sums: Vec<(String, [f64; 8], usize)> = Vec::new();
    for m in 0..impacts {
        let x0 = (m as f64 + 0.1) / impacts as f64 * lx;
        let off = impact(
            &scene,
            &bed.position,
            &bed.radius,
            &status,
            None,
            false,
            x0,
            0.0,
            steps,
        )?;
        let mut cases: Vec<(String, Outcome)> = Vec::new();
        for r in &rules {
            if r == "off" {
                continue;
            }
            let (sc, dr) = rule(r)?;
            cases.push((
                r.clone(),
                impact(
                    &scene,
                    &bed.position,
                    &bed.radius,
                    &status,
                    sc,
                    dr,
                    x0,
                    0.0,
                    steps,
                )?,
            ));
        }
        let (sc, _) = rule("default")?;
        cases.push((
            "default, v x (1 + 1e-9)".into(),
            impact(
                &scene,
                &bed.position,
                &bed.radius,
                &status,
                sc,
                false,
                x0,
                1e-9,
                steps,
            )?,
        ));
        cases.push((
            "off, v x (1 + 1e-9)".into(),
            impact(
                &scene,
                &bed.position,
                &bed.radius,
                &status,
                None,
                false,
                x0,
                1e-9,
                steps,
            )?,
        ));
        let mut all = vec![("off".to_string(), off)];
        all.extend(cases);
        let off_disp = all[0].1.disp.clone();
        let def_disp = all
            .iter()
            .find(|(n, _)| n == "default")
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
                "| {name} | {:.1} | {:.3e} | {:.2} | {:.4} | {} | {} | {} | {:.1} | {:.4} | {:.4} |",
                x0 / scene.diameter,
                o.awake_steps,
                o.wall,
                o.rebound,
                o.ejected,
                o.moved01,
                o.moved05,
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
        }
    }
    println!("\nmeans over the impacts:");
    println!(
        "| rule | awake grain-steps | wall s | rebound m/s | ejected | moved > 0.1 D | moved > 0.5 D | rms displacement vs off (D) | vs default (D) |"
    );
    for (name, s, n) in &sums {
        let k = *n as f64;
        println!(
            "| {name} | {:.3e} | {:.2} | {:.4} | {:.2} | {:.1} | {:.1} | {:.4} | {:.4} |",
            s[0] / k,
            s[1] / k,
            s[2] / k,
            s[3] / k,
            s[4] / k,
            s[5] / k,
            s[6] / k,
            s[7] / k
        );
    }
    Ok(())
}
