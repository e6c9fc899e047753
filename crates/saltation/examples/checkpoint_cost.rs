//! What a run checkpoint costs: its size, and the time to write it (to
//! memory and through `save_state_path`'s temporary file, synced; both
//! include the continuation probe's steps) and to read it back, without and
//! with the probe's check (of this build's own save), the minimum of
//! `--repeat` tries each. Reads a
//! `checkpoint.bin` that `saltation simulate --checkpoint-every S` wrote.
//!
//! ```text
//! cargo run --release --example checkpoint_cost -- run1/checkpoint.bin --repeat 5
//! ```

use std::path::PathBuf;
use std::time::Instant;

use clap::Parser;
use saltation::Simulation;

#[derive(Debug, Parser)]
#[command(about = "Size and write/read time of a saltation simulate checkpoint")]
struct Args {
    /// A checkpoint written by `saltation simulate --checkpoint-every`.
    checkpoint: PathBuf,
    /// Tries per measurement (the minimum is reported).
    #[arg(long, default_value_t = 5)]
    repeat: usize,
}

fn min_time(
    repeat: usize,
    mut f: impl FnMut() -> Result<(), Box<dyn std::error::Error>>,
) -> Result<f64, Box<dyn std::error::Error>> {
    let mut best = f64::INFINITY;
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        f()?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best)
}

#[allow(clippy::print_stdout)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let bytes =
        std::fs::read(&a.checkpoint).map_err(|e| format!("{}: {e}", a.checkpoint.display()))?;
    let sim = Simulation::load_state(bytes.as_slice())?;
    let load = min_time(a.repeat, || {
        Simulation::load_state(bytes.as_slice())?;
        Ok(())
    })?;
    let mut buf = Vec::with_capacity(bytes.len());
    let save = min_time(a.repeat, || {
        buf.clear();
        sim.save_state(&mut buf)?;
        Ok(())
    })?;
    // The check on this build's own checkpoint (the file may be of format 1,
    // without a probe).
    let mut verdict = None;
    let load_checked = min_time(a.repeat, || {
        verdict = Some(Simulation::load_state_checked(buf.as_slice())?.1);
        Ok(())
    })?;
    let tmp = std::env::temp_dir().join(format!("checkpoint_cost_{}.bin", std::process::id()));
    let save_file = min_time(a.repeat, || {
        sim.save_state_path(&tmp)?;
        Ok(())
    })?;
    let _ = std::fs::remove_file(&tmp);
    let obs = sim.observers();
    let mb = bytes.len() as f64 / 1e6;
    println!("checkpoint        {}", a.checkpoint.display());
    println!(
        "state             t = {:.3} s, {} grains, {} series samples, {} camera frames, {} hops, {} impacts",
        sim.time(),
        sim.grain_count(),
        obs.series.time.len(),
        obs.camera.counts.len(),
        obs.hops.hops.len(),
        obs.splash.impacts.len()
    );
    println!("size              {mb:.3} MB");
    println!(
        "save to memory    {:.1} ms ({:.0} MB/s)",
        1e3 * save,
        mb / save
    );
    println!(
        "save to file      {:.1} ms (temporary file, synced, renamed)",
        1e3 * save_file
    );
    println!(
        "load from memory  {:.1} ms ({:.0} MB/s)",
        1e3 * load,
        mb / load
    );
    println!(
        "load and check    {:.1} ms (the probe: {} steps of a copy and a second load; {:?})",
        1e3 * load_checked,
        sim.probe_steps(),
        verdict
    );
    println!("(minimum of {} tries each)", a.repeat.max(1));
    Ok(())
}
