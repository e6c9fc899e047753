//! Which grain leaves a quiet bed first, from where, and why: the diagnosis of
//! P1 in the paper box (docs/validation.md, `### P1 in the paper box`).
//!
//! `cargo run --release -p saltation --example p1_probe -- [--seed N] [--cache DIR]
//!  [--duration S] [--config JSON] [--top K] [--vtk FILE ...]`
//!
//! `--config` patches the paper scene with JSON fields of `SceneConfig`, e.g.
//! `'{"dissipation": 0.0, "shields_ratio": 0.95}'`.
//!
//! At t = 0 it classifies the exposed grains (centre above h0 − 1 D) by
//! * their height above h0 (in D),
//! * their contacts (gap below 1e-3 D, periodic images included) and how many of them hold the grain from below,
//! * the **pivot ratio** f*: the largest streamwise force, in units of the
//!   grain's weight, that the contact normals can balance together with the
//!   weight (the force (f, −1, 0) W lies in the cone spanned by the contact
//!   normals; frictionless pivoting, the usual pocket-geometry measure of
//!   entrainment; "none" when even f = 0 is outside the cone, i.e. the grain
//!   is held by friction alone or by sleeping),
//! * the **mean-wind ratio** f_w: the streamwise drag of the run's mean wind at
//!   its centre (unladen log law over h0 at the run's θ/θc, no tracer) over its
//!   weight,
//!
//! and prints the K grains with the largest f_w / f*. Then it runs and reports
//! the first grains that move by more than 0.5 D and the first that rise above
//! h0 + 2 D, with their t = 0 classification, and the time each happened.
//!
//! With `--vtk FILE ...` (snapshots a run wrote with `--snapshot-interval`)
//! it classifies each snapshot's grains the same way instead (h0 from the
//! snapshot's positions by the run's rule, the same mean wind) and prints
//! one summary line per file: how the exposed surface of a bed changes over
//! a record.
#![allow(clippy::print_stdout)]

use glam::DVec3;
use saltation::bed::{condition_bed, settled_bed};
use saltation::{SceneConfig, Simulation};
use saltation_wind::{Air, Cheng, drag_force};

/// Largest gap (in D) between two grains counted as a contact: settled
/// contacts overlap by ≈ m g / kn ≈ 1e-6 D, and a grain put to sleep may sit
/// a hair off a neighbour it rests on.
const CONTACT_GAP_D: f64 = 1e-3;

/// The t = 0 classification of one grain.
#[derive(Debug, Clone, Copy)]
struct Exposure {
    index: usize,
    height_d: f64,
    contacts: usize,
    supports: usize,
    /// Contacts whose centre is higher than this grain's, within 1.5 D
    /// horizontally (neighbours that shelter or hold it from above).
    above: usize,
    pivot: Option<f64>,
    wind_ratio: f64,
    status: char,
}

impl Exposure {
    fn mobility(&self) -> f64 {
        match self.pivot {
            _ if self.wind_ratio <= 0.0 => 0.0,
            Some(p) if p > 0.0 => self.wind_ratio / p,
            _ => f64::INFINITY,
        }
    }

    fn line(&self) -> String {
        format!(
            "grain {:5} h-h0 {:+.3} D contacts {} supports {} above {} pivot {} f_w {:.3} f_w/f* {:.3} status {}",
            self.index,
            self.height_d,
            self.contacts,
            self.supports,
            self.above,
            self.pivot.map_or("none".to_owned(), |p| format!("{p:.3}")),
            self.wind_ratio,
            self.mobility(),
            self.status
        )
    }
}

/// Whether `v` lies in the cone spanned by the unit vectors `u` (tolerance
/// `tol` on the coefficients): by Carathéodory, it is in the cone of at most
/// three of them.
fn in_cone(v: DVec3, u: &[DVec3], tol: f64) -> bool {
    let n = u.len();
    for a in 0..n {
        // one vector
        if v.cross(u[a]).length() < tol * v.length() && v.dot(u[a]) > 0.0 {
            return true;
        }
        for b in a + 1..n {
            // two: v in their plane with non-negative coefficients
            let nrm = u[a].cross(u[b]);
            if nrm.length() > 1e-12 && (v.dot(nrm) / nrm.length()).abs() < tol * v.length() {
                let g = [u[a].dot(u[a]), u[a].dot(u[b]), u[b].dot(u[b])];
                let (pa, pb) = (v.dot(u[a]), v.dot(u[b]));
                let det = g[0] * g[2] - g[1] * g[1];
                let ca = (pa * g[2] - pb * g[1]) / det;
                let cb = (pb * g[0] - pa * g[1]) / det;
                if ca >= -tol && cb >= -tol {
                    return true;
                }
            }
            for c in b + 1..n {
                let det = u[a].dot(u[b].cross(u[c]));
                if det.abs() < 1e-12 {
                    continue;
                }
                let ca = v.dot(u[b].cross(u[c])) / det;
                let cb = u[a].dot(v.cross(u[c])) / det;
                let cc = u[a].dot(u[b].cross(v)) / det;
                if ca >= -tol && cb >= -tol && cc >= -tol {
                    return true;
                }
            }
        }
    }
    false
}

/// The pivot ratio f* of a grain with contact normals `u` (unit vectors from
/// each contact partner towards the grain): the largest f ≥ 0 with
/// (−f, 1, 0) in their cone (the contacts balance a streamwise force f W and
/// the weight W); `None` if f = 0 is already outside.
fn pivot_ratio(u: &[DVec3]) -> Option<f64> {
    let tol = 1e-9;
    let ok = |f: f64| in_cone(DVec3::new(-f, 1.0, 0.0), u, tol);
    if !ok(0.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while ok(hi) && hi < 1e3 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

fn classify(sim: &Simulation, scene: &SceneConfig) -> Vec<Exposure> {
    let p = sim.dem().particles();
    let (pos, rad, st) = (p.position(), p.radius(), p.status());
    let [lx, _, lz] = scene.box_size();
    let d = scene.diameter;
    let h0 = sim.bed_height();
    let wind = sim.wind();
    let u_star = scene.shear_velocity(scene.shields_ratio.value(0.0));
    let air = Air {
        density: scene.air_density,
        viscosity: scene.air_viscosity,
    };
    let mut out = Vec::new();
    for i in 0..pos.len() {
        if pos[i].y < h0 - d {
            continue;
        }
        let mut normals = Vec::new();
        let mut above = 0;
        for j in 0..pos.len() {
            if j == i {
                continue;
            }
            let mut dx = pos[i] - pos[j];
            dx.x -= lx * (dx.x / lx).round();
            dx.z -= lz * (dx.z / lz).round();
            let dist = dx.length();
            if dist < rad[i] + rad[j] + CONTACT_GAP_D * d {
                normals.push(dx / dist);
            }
            if dist < rad[i] + rad[j] + 0.5 * d && dx.y < 0.0 && dx.x.hypot(dx.z) < 1.5 * d {
                above += 1;
            }
        }
        let supports = normals.iter().filter(|u| u.y > 0.0).count();
        // the unladen log law over h0 (the run's profile at t = 0)
        let y = pos[i].y;
        let u = if y > h0 + scene.roughness() {
            u_star / scene.von_karman * ((y - h0) / scene.roughness()).ln()
        } else {
            0.0
        };
        debug_assert!(wind.bed_height().is_finite());
        let weight = p.mass()[i] * scene.gravity;
        let fx = drag_force(&Cheng, &air, 2.0 * rad[i], [u, 0.0, 0.0])[0];
        out.push(Exposure {
            index: i,
            height_d: (y - h0) / d,
            contacts: normals.len(),
            supports,
            above,
            pivot: pivot_ratio(&normals),
            wind_ratio: if y > h0 { fx / weight } else { 0.0 },
            status: match st[i] {
                s if s.is_awake() => 'w',
                saltation_dem::Status::Asleep => 's',
                _ => 'f',
            },
        });
    }
    out
}

#[derive(Debug, clap::Parser)]
#[command(about = "Which grain leaves a quiet paper bed first, from where, and why")]
struct Args {
    /// Seed (bed and tracers).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated seconds.
    #[arg(long, default_value_t = 0.2)]
    duration: f64,
    /// JSON object of `SceneConfig` fields patched into the paper scene.
    #[arg(long)]
    config: Option<String>,
    /// Folder of cached settled beds (default: the system temp folder's `saltation-beds`).
    #[arg(long)]
    cache: Option<std::path::PathBuf>,
    /// How many grains to list.
    #[arg(long, default_value_t = 12)]
    top: usize,
    /// Classify these VTK snapshots (of a run of the same scene) instead.
    #[arg(long, num_args = 1..)]
    vtk: Vec<std::path::PathBuf>,
}

/// The one-line summary of a classification (the probe's first line).
fn exposure_summary(exposure: &[Exposure], scene: &SceneConfig) -> String {
    let above_h0 = exposure.iter().filter(|e| e.height_d > 0.0).count();
    // The wind acts only on centres above h0 (D6), and is zero up to h0 + y0.
    let above_y0 = exposure
        .iter()
        .filter(|e| e.height_d > scene.roughness_d)
        .count();
    let no_pivot = exposure.iter().filter(|e| e.pivot.is_none()).count();
    let movable = exposure.iter().filter(|e| e.mobility() > 1.0).count();
    let movable_half = exposure.iter().filter(|e| e.mobility() > 0.5).count();
    let mut heights: Vec<f64> = exposure
        .iter()
        .filter(|e| e.height_d > 0.0)
        .map(|e| e.height_d)
        .collect();
    heights.sort_by(f64::total_cmp);
    let median = heights
        .get(heights.len() / 2)
        .map_or("-".to_owned(), |h| format!("{h:.3} D"));
    format!(
        "{} grains within 1 D below h0 or above, {above_h0} above h0 ({above_y0} above h0 + y0, where the wind is not zero; median height of those above h0 {median}), {no_pivot} with no frictionless pocket, {movable} with f_w > f* ({movable_half} with f_w > f*/2)",
        exposure.len()
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Args {
        seed,
        duration,
        config,
        cache,
        top,
        vtk,
    } = clap::Parser::parse();
    let cache = cache.unwrap_or_else(|| std::env::temp_dir().join("saltation-beds"));
    let mut scene = SceneConfig::paper();
    if let Some(c) = config {
        scene = scene.patched(&c)?;
    }
    if !vtk.is_empty() {
        for path in &vtk {
            let saltation::output::VtkSnapshot {
                position, radius, ..
            } = saltation::output::read_vtk(path)?;
            let bed = saltation::bed::Bed {
                position,
                radius,
                status: None,
                settled: true,
                settling_time: 0.0,
                state: None,
            };
            let sim = Simulation::new(scene.clone(), &bed, seed)?;
            println!(
                "{}: h0 = {:.3} D, {}",
                path.display(),
                sim.bed_height() / scene.diameter,
                exposure_summary(&classify(&sim, &scene), &scene)
            );
        }
        return Ok(());
    }
    let bed = match scene.bed_conditioning {
        Some(c) => {
            let still = SceneConfig {
                bed_conditioning: None,
                ..scene.clone()
            };
            let (settled, _) = settled_bed(&still, seed, &cache)?;
            let t = std::time::Instant::now();
            let (bed, report) = condition_bed(&scene, &settled, &c)?;
            println!(
                "conditioned at θ/θc = {}: {} cycles, {:.3} s simulated ({:.1} s wall), {} grains moved > 0.5 D, largest displacement {:.2} D",
                c.shields_ratio,
                report.cycles,
                report.time,
                t.elapsed().as_secs_f64(),
                report.moved,
                report.max_displacement_d
            );
            bed
        }
        None => settled_bed(&scene, seed, &cache)?.0,
    };
    let mut sim = Simulation::new(scene.clone(), &bed, seed)?;
    let d = scene.diameter;
    let h0 = sim.bed_height();
    let exposure = classify(&sim, &scene);
    let mut by_mobility = exposure.clone();
    by_mobility.sort_by(|a, b| b.mobility().total_cmp(&a.mobility()));
    println!(
        "seed {seed}: h0 = {:.3} D, {}",
        h0 / d,
        exposure_summary(&exposure, &scene)
    );
    println!("most mobile by f_w/f* (mean wind at t = 0):");
    for e in by_mobility.iter().take(top) {
        println!("  {}", e.line());
    }
    let rank = |i: usize| by_mobility.iter().position(|e| e.index == i);

    let start: Vec<DVec3> = sim.dem().particles().position().to_vec();
    let [lx, _, lz] = scene.box_size();
    let mut moved: Vec<(f64, usize)> = Vec::new();
    let mut airborne: Vec<(f64, usize)> = Vec::new();
    let mut seen_moved = vec![false; start.len()];
    let mut seen_air = vec![false; start.len()];
    let every = scene.steps_in(1e-4).max(1);
    let steps = scene.steps_in(duration);
    let mut unwrapped = start.clone();
    let mut last = start.clone();
    // Histories (every 2 ms) of the grains within 0.3 D below h0 or above.
    let watched: Vec<usize> = exposure
        .iter()
        .filter(|e| e.height_d > -0.3)
        .map(|e| e.index)
        .collect();
    let mut history: Vec<Vec<String>> = vec![Vec::new(); watched.len()];
    let record = scene.steps_in(2e-3).max(1);
    for s in 1..=steps {
        sim.step()?;
        if s % every != 0 {
            continue;
        }
        let t = sim.time();
        let h0 = sim.bed_height();
        let p = sim.dem().particles();
        if s % record == 0 {
            for (k, &i) in watched.iter().enumerate() {
                history[k].push(format!(
                    "    t {t:.3} dx {:+.3} D dy {:+.3} D h-h0 {:+.3} D |v| {:.2e} {}",
                    (unwrapped[i].x - start[i].x) / d,
                    (unwrapped[i].y - start[i].y) / d,
                    (p.position()[i].y - h0) / d,
                    p.velocity()[i].length(),
                    if p.status()[i].is_awake() { 'w' } else { 's' }
                ));
            }
        }
        for (i, x) in p.position().iter().enumerate() {
            let mut dx = *x - last[i];
            dx.x -= lx * (dx.x / lx).round();
            dx.z -= lz * (dx.z / lz).round();
            unwrapped[i] += dx;
            last[i] = *x;
            if !seen_moved[i] && (unwrapped[i] - start[i]).length() > 0.5 * d {
                seen_moved[i] = true;
                moved.push((t, i));
            }
            if !seen_air[i] && x.y > h0 + scene.airborne_height_d * d {
                seen_air[i] = true;
                airborne.push((t, i));
            }
        }
        if airborne.len() >= 5 && moved.len() >= 10 {
            break;
        }
    }
    let describe = |(t, i): (f64, usize)| {
        let e = exposure.iter().find(|e| e.index == i);
        format!(
            "t = {t:.4} s  {}  rank {}",
            e.map_or(
                format!("grain {i:5} (deeper than h0 − 1 D at t = 0)"),
                |e| e.line()
            ),
            rank(i).map_or("-".to_owned(), |r| (r + 1).to_string())
        )
    };
    println!("first grains moved by > 0.5 D:");
    for m in moved.iter().take(10) {
        println!("  {}", describe(*m));
    }
    println!("first grains above h0 + {} D:", scene.airborne_height_d);
    for a in airborne.iter().take(5) {
        println!("  {}", describe(*a));
    }
    let show = |i: usize, what: &str| {
        if let Some(k) = watched.iter().position(|&w| w == i) {
            println!("history of grain {i} ({what}), every 2 ms:");
            for line in &history[k] {
                println!("{line}");
            }
        }
    };
    if let Some(&(_, i)) = airborne.first() {
        show(i, "first airborne");
    } else if let Some(&(_, i)) = moved.first() {
        show(i, "first moved");
    }
    {
        let p = sim.dem().particles();
        let mut by_disp: Vec<(f64, usize)> = (0..start.len())
            .map(|i| ((unwrapped[i] - start[i]).length() / d, i))
            .collect();
        by_disp.sort_by(|a, b| b.0.total_cmp(&a.0));
        println!("largest displacements at the end (D), with the speed now:");
        for &(l, i) in by_disp.iter().take(5) {
            println!(
                "  grain {i:5} {l:.4} D  |v| {:.2e} m/s  h-h0 {:+.3} D  {}",
                p.velocity()[i].length(),
                (p.position()[i].y - sim.bed_height()) / d,
                if p.status()[i].is_awake() { 'w' } else { 's' }
            );
        }
        let fastest = (0..start.len()).max_by(|&a, &b| {
            p.velocity()[a]
                .length()
                .total_cmp(&p.velocity()[b].length())
        });
        if let Some(i) = fastest {
            println!(
                "fastest grain now {i} at {:.2e} m/s, displaced {:.4} D, h-h0 {:+.3} D",
                p.velocity()[i].length(),
                (unwrapped[i] - start[i]).length() / d,
                (p.position()[i].y - sim.bed_height()) / d
            );
        }
    }
    println!(
        "end t = {:.4} s: {} grains moved > 0.5 D, {} airborne at some sample",
        sim.time(),
        moved.len(),
        airborne.len()
    );
    Ok(())
}
