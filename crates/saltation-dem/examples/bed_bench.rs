//! Throughput of the DEM on a settled bed (the scene of the LAMMPS comparison).
//!
//! ```text
//! cargo run --release -p saltation-dem --example bed_bench -- --particles 20000 --steps 2000 --json
//! ```
//! Scene: the settled bed `../shared/data/bed20k.csv` (relative to the workspace
//! root), kn = 1e4 N/m, kt = 2/7 kn, e = 0.9, μ = 0.5, dt = tc/50 (tc of two
//! 200 µm grains), skin 0.1 D, gravity, bottom wall, periodic x and z.
#![allow(clippy::print_stdout, reason = "a benchmark program reports on stdout")]

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use glam::DVec3;
use saltation_dem::{
    BedFile, BroadPhaseKind, ContactLaw, DemError, Gravity, LinearSpringDashpot, Particles, SimBox,
    SimConfig, Simulation, SleepConfig, ViscousDamping,
};

#[derive(Parser, Debug)]
#[command(about = "DEM throughput on a settled bed")]
struct Args {
    /// Number of particles (the lowest ones of the bed file are used).
    #[arg(long, default_value_t = 20_000)]
    particles: usize,
    /// Timed steps.
    #[arg(long, default_value_t = 2_000)]
    steps: u64,
    /// Untimed warm-up steps before timing.
    #[arg(long, default_value_t = 50)]
    warmup: u64,
    /// Bed CSV (default: ../shared/data/bed20k.csv from the workspace root).
    #[arg(long)]
    bed: Option<PathBuf>,
    /// Rayon threads (default: rayon's default).
    #[arg(long)]
    threads: Option<usize>,
    /// Broad phase: `cell` or `bvh`.
    #[arg(long, default_value = "cell")]
    broad_phase: String,
    /// Switch sleeping on; the warm-up then runs until the bed has fallen asleep.
    #[arg(long)]
    sleep: bool,
    /// With --sleep: damped settling steps before the warm-up.
    #[arg(long, default_value_t = 20_000)]
    settle_steps: u64,
    /// With --sleep: damping rate (1/s) of the settling phase.
    #[arg(long, default_value_t = 1e5)]
    settle_damping: f64,
    /// Put this fraction of the grains (every grain whose index hashes below
    /// it) to sleep at the start, with sleeping on but no grain falling asleep
    /// or waking (a fixed awake fraction; replaces --sleep).
    #[arg(long)]
    asleep_fraction: Option<f64>,
    /// Time a loop of `step` instead of `run` (no pass fused across steps).
    #[arg(long)]
    step_loop: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let path = args.bed.clone().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bed20k.csv")
    });
    let bed = BedFile::read_path(&path)?;
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| run(&args, &bed, threads))
        .map_err(|e| -> Box<dyn std::error::Error> { e })
}

fn run(
    args: &Args,
    bed: &BedFile,
    threads: usize,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let n_file = bed.diameters.len();
    if args.particles == 0 || args.particles > n_file {
        return Err(Box::new(DemError::InconsistentParticles(format!(
            "--particles {} but the bed file has {n_file}",
            args.particles
        ))));
    }
    let mut order: Vec<usize> = (0..n_file).collect();
    order.sort_by(|&a, &b| bed.positions[a].y.total_cmp(&bed.positions[b].y));
    order.truncate(args.particles);
    order.sort_unstable();
    let rho = 2650.0;
    let d = 2e-4;
    let mut p = Particles::with_capacity(order.len());
    for &i in &order {
        p.push(bed.positions[i], 0.5 * bed.diameters[i], rho)?;
    }
    let lx = bed.lx.ok_or("bed file header lacks the x box length")?;
    let lz = bed.lz.ok_or("bed file header lacks the z box length")?;
    let ymax = p.position().iter().map(|x| x.y).fold(0.0, f64::max);
    let sim_box = SimBox::new(lx, ymax + 10.0 * d, lz)?;
    let law = LinearSpringDashpot::new(1e4, 0.9, 0.5)?;
    let m_d = rho * std::f64::consts::PI / 6.0 * d * d * d;
    let tc = law.contact_time(0.5 * m_d, 0.25 * d, 1.0);
    let dt = tc / 50.0;
    let broad_phase = match args.broad_phase.as_str() {
        "cell" => BroadPhaseKind::CellList,
        "bvh" => BroadPhaseKind::ParryBvh,
        other => return Err(format!("unknown broad phase `{other}` (cell or bvh)").into()),
    };
    let frozen = args.asleep_fraction.map(|_| SleepConfig {
        steps: u32::MAX,
        wake_speed: 1e9,
        wake_acceleration: 1e9,
        ..SleepConfig::default()
    });
    let sleep = frozen.or(args.sleep.then(SleepConfig::default));
    let config = SimConfig {
        dt: Some(dt),
        skin: Some(0.1 * d),
        broad_phase,
        sleep,
    };
    let mut sim = Simulation::new(p, sim_box, law, config)?;
    if let Some(f) = args.asleep_fraction {
        let st = sim.particles_mut().status_mut();
        for (i, s) in st.iter_mut().enumerate() {
            // A fixed pseudo-random pattern (splitmix64 of the index).
            let mut z = (i as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            if ((z >> 11) as f64) < f * (1u64 << 53) as f64 {
                *s = saltation_dem::Status::Asleep;
            }
        }
    }
    let mut g = Gravity::new(DVec3::new(0.0, -9.81, 0.0));
    if args.sleep && frozen.is_none() {
        // Let the bed come to rest first: damped settling, then undamped until it sleeps.
        let mut damp = ViscousDamping::new(args.settle_damping)?;
        for _ in 0..args.settle_steps {
            sim.step(&mut [&mut g, &mut damp]);
        }
    }
    let mut warm = args.warmup;
    if args.sleep && frozen.is_none() {
        warm = warm.max(u64::from(SleepConfig::default().steps) + 2_000);
    }
    sim.run(warm, &mut [&mut g]);
    let rebuilds0 = sim.rebuild_count();
    let cpu0 = process_cpu_seconds();
    let t0 = Instant::now();
    // `run` = `steps` calls of `step`, bit for bit (it fuses passes where it can).
    if args.step_loop {
        for _ in 0..args.steps {
            sim.step(&mut [&mut g]);
        }
    } else {
        sim.run(args.steps, &mut [&mut g]);
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = process_cpu_seconds().zip(cpu0).map(|(a, b)| a - b);
    let n = sim.particles().len();
    let awake = sim.awake().len();
    let rate = (n as f64) * (args.steps as f64) / wall;
    let out = serde_json::json!({
        "code": "saltation-dem",
        "particles": n,
        "steps": args.steps,
        "wall_s": wall,
        "particle_steps_per_s": rate,
        "threads": threads,
        "dt": dt,
        "broad_phase": args.broad_phase,
        "sleep": sleep.is_some(),
        "asleep_fraction": args.asleep_fraction,
        "step_loop": args.step_loop,
        "awake_at_end": awake,
        "rebuilds": sim.rebuild_count() - rebuilds0,
        "pairs": sim.pairs().len(),
        "max_speed_at_end": sim.particles().max_speed(),
        "cpu_s": cpu,
        "particle_steps_per_cpu_s": cpu.map(|c| (n as f64) * (args.steps as f64) / c),
    });
    if args.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

/// CPU time of all threads of this process (Linux `schedstat`), if available.
fn process_cpu_seconds() -> Option<f64> {
    let mut total = 0u64;
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let path = entry.ok()?.path().join("schedstat");
        let text = std::fs::read_to_string(path).ok()?;
        total += text.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total as f64 * 1e-9)
}
