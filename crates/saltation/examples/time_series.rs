//! Burst statistics of any time series in a CSV file: a sample is active
//! when its value exceeds a threshold, bursts closer than the merge gap
//! merge, and sizes and waiting times get power-law fits (CSN); the silence
//! after the last burst enters the waiting-time distribution as a censored
//! wait (Kaplan–Meier), and the onsets are tested for a trend in their rate.
//!
//! ```text
//! cargo run --release --example time_series -- camera.csv --column crossings --dt 0.0333333 --gap 0.25
//! cargo run --release --example time_series -- series.csv --column airborne --dt 0.001 --threshold 0
//! ```

use std::io::Write;
use std::path::PathBuf;

use clap::Parser;
use saltation::bursts::trend::LaplaceTrend;
use saltation::fitting::fit_power_law;
use saltation::powerlaw::survival::Survival;
use saltation::run::detect_bursts;

#[derive(Debug, Parser)]
#[command(about = "Burst statistics of a CSV column")]
struct Args {
    /// The CSV file (with a header row).
    file: PathBuf,
    /// Column name (or 0-based index).
    #[arg(long, default_value = "1")]
    column: String,
    /// Sampling interval (s).
    #[arg(long)]
    dt: f64,
    /// A sample is active when its value exceeds this.
    #[arg(long, default_value_t = 0.0)]
    threshold: f64,
    /// Bursts separated by a quiet time of at most this (s) merge.
    #[arg(long, default_value_t = 0.25)]
    gap: f64,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a = Args::parse();
    let text =
        std::fs::read_to_string(&a.file).map_err(|e| format!("{}: {e}", a.file.display()))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().ok_or("empty file")?.split(',').collect();
    let col = match header.iter().position(|h| h.trim() == a.column) {
        Some(c) => c,
        None => a
            .column
            .parse::<usize>()
            .ok()
            .filter(|&c| c < header.len())
            .ok_or_else(|| format!("no column {:?} in {:?}", a.column, header))?,
    };
    let mut values = Vec::new();
    for (k, line) in lines.enumerate() {
        let f = line
            .split(',')
            .nth(col)
            .ok_or_else(|| format!("row {}: too few fields", k + 2))?;
        values.push(
            f.trim()
                .parse::<f64>()
                .map_err(|e| format!("row {}: {f:?}: {e}", k + 2))?,
        );
    }
    let stats = detect_bursts(&values, a.dt, a.threshold, a.gap, false)?;
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{}: column {:?}, {} samples of {} s",
        a.file.display(),
        header[col],
        values.len(),
        a.dt
    )?;
    writeln!(out, "bursts           {}", stats.count)?;
    match stats.mean_waiting_time() {
        Some(w) => writeln!(
            out,
            "mean waiting     {w:.4} s ({} waits)",
            stats.waiting_times.len()
        )?,
        None => writeln!(out, "mean waiting     - (fewer than two bursts)")?,
    }
    if let Ok(km) = Survival::kaplan_meier(&stats.waiting_times, &stats.censored_waiting_times) {
        writeln!(
            out,
            "censored waits   {} (the silence after the last burst, {:.4} s); Kaplan–Meier median {}",
            km.censored,
            km.longest_censored,
            km.median()
                .map_or("not reached".to_owned(), |m| format!("{m:.4} s"))
        )?;
    }
    match LaplaceTrend::of(&stats.onset_fractions) {
        Ok(t) => {
            let lr = t.lewis_robinson(&stats.waiting_times).ok();
            writeln!(
                out,
                "onset trend      Z = {:+.2} (p = {:.3}) over {} onsets{}",
                t.z,
                t.p_value,
                t.onsets,
                lr.map_or(String::new(), |l| format!(
                    "; Lewis–Robinson Z = {:+.2} (p = {:.3}, waits' CV {:.2})",
                    l.z, l.p_value, l.cv
                ))
            )?;
        }
        Err(_) => writeln!(out, "onset trend      - (no onset after the first burst)")?,
    }
    for (name, sample) in [
        ("sizes", &stats.sizes),
        ("waiting times", &stats.waiting_times),
    ] {
        match fit_power_law(sample) {
            Some(f) => writeln!(
                out,
                "{name:<16} power-law tail α = {:.3} above xmin = {:.4} (CCDF slope {:.3})",
                f.alpha,
                f.xmin,
                1.0 - f.alpha
            )?,
            None => writeln!(
                out,
                "{name:<16} too few values for a fit ({})",
                sample.len()
            )?,
        }
    }
    Ok(())
}
