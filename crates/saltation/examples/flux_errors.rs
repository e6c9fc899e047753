//! How well does a run's time average know its mean? The blocking scan
//! (`saltation::saturation::blocking_scan`, Flyvbjerg & Petersen 1989) of one
//! column of one or more `series.csv` files, after a transient: the standard
//! error of the mean for blocks of 1, 2, 4, … samples, and, for several runs
//! (seeds) of one setting, the scatter of their means beside those errors.
//!
//! A plateau of the scan is the standard error of the mean; a maximum and a
//! fall at long blocks means the series' fluctuations cancel over long
//! times, and an error read at a block length before the fall overestimates
//! the error of the mean. The scatter of independent runs' means checks both.
//!
//! ```text
//! cargo run --release -p saltation --example flux_errors -- out_s1/series.csv out_s2/series.csv --from 0.3
//! cargo run --release -p saltation --example flux_errors -- series.csv --column airborne --min-blocks 16
//! cargo run --release -p saltation --example flux_errors -- out_s*/series.csv --from 0.3 --windows 5 --block 0.5
//! ```
#![allow(clippy::print_stdout)]

use std::path::PathBuf;

use clap::Parser;
use saltation::saturation::{BlockMean, block_mean, blocking_scan};

#[derive(Debug, Parser)]
#[command(about = "Blocking scan of the standard error of a CSV column's mean")]
struct Args {
    /// `series.csv` files (or any CSV with a header row and a time column).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The column whose mean is taken.
    #[arg(long, default_value = "flux")]
    column: String,
    /// The time column (its spacing gives the block lengths in seconds).
    #[arg(long, default_value = "time")]
    time_column: String,
    /// Samples before this time (s) are the transient and are dropped.
    #[arg(long, default_value_t = 0.0)]
    from: f64,
    /// The scan's longest blocks leave at least this many blocks.
    #[arg(long, default_value_t = 8)]
    min_blocks: usize,
    /// Cut each file's samples (after `--from`) into consecutive windows of
    /// this many seconds (a remainder is dropped) and treat every window as a
    /// run: one line each, and the scatter of the window means at the end.
    #[arg(long)]
    windows: Option<f64>,
    /// Also give the error from blocks of this many seconds (rounded to
    /// whole samples; at least two blocks), per run and as a median.
    #[arg(long)]
    block: Option<f64>,
}

/// One run's (or window's) scan: its mean, the level with the largest
/// standard error and the level with the longest blocks.
struct Scanned {
    mean: f64,
    peak: BlockMean,
    last: BlockMean,
    /// The error from the `--block` length, if asked for.
    at_block: Option<BlockMean>,
}

fn scan(
    label: &str,
    values: &[f64],
    dt: f64,
    min_blocks: usize,
    block_len: Option<usize>,
    table: bool,
) -> Res<Scanned> {
    let scan = blocking_scan(values, min_blocks);
    let Some(&last) = scan.last() else {
        return Err(format!(
            "{label}: {} samples do not make {min_blocks} blocks",
            values.len()
        )
        .into());
    };
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let peak = *scan
        .iter()
        .max_by(|x, y| x.standard_error.total_cmp(&y.standard_error))
        .unwrap_or(&last);
    let own = |m: &BlockMean| 100.0 * m.standard_error_uncertainty() / m.mean.abs();
    if table {
        println!(
            "{label}: {} samples every {dt:.4} s, mean {mean:.6e}",
            values.len()
        );
        println!("| block (s) | blocks | standard error | relative | ± (its own uncertainty) |");
        println!("|---:|---:|---:|---:|---:|");
        for m in &scan {
            println!(
                "| {:.4} | {} | {:.4e} | {:.2} % | ± {:.2} % |",
                m.block_len as f64 * dt,
                m.blocks,
                m.standard_error,
                100.0 * m.relative_error(),
                own(m)
            );
        }
    }
    println!(
        "{label}: mean {mean:.6e}; largest error {:.2} % ± {:.2} % at blocks of {:.4} s; \
         longest blocks ({:.4} s): {:.2} % ± {:.2} %{}",
        100.0 * peak.relative_error(),
        own(&peak),
        peak.block_len as f64 * dt,
        last.block_len as f64 * dt,
        100.0 * last.relative_error(),
        own(&last),
        if table { "\n" } else { "" }
    );
    let at_block = match block_len {
        None => None,
        Some(len) => {
            let m = block_mean(values, len).ok_or_else(|| {
                format!(
                    "{label}: {} samples do not make two blocks of {len}",
                    values.len()
                )
            })?;
            println!(
                "{label}: blocks of {:.4} s ({}): {:.2} % ± {:.2} %",
                len as f64 * dt,
                m.blocks,
                100.0 * m.relative_error(),
                own(&m)
            );
            Some(m)
        }
    };
    Ok(Scanned {
        mean,
        peak,
        last,
        at_block,
    })
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// The samples of `column` at times ≥ `from`, and the sampling interval.
fn read(file: &PathBuf, column: &str, time_column: &str, from: f64) -> Res<(Vec<f64>, f64)> {
    let mut rd = csv::Reader::from_path(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let header = rd.headers()?.clone();
    let find = |name: &str| {
        header.iter().position(|h| h.trim() == name).ok_or_else(|| {
            let names: Vec<&str> = header.iter().collect();
            format!(
                "{}: no column {name:?} (columns: {})",
                file.display(),
                names.join(", ")
            )
        })
    };
    let (tc, vc) = (find(time_column)?, find(column)?);
    let (mut times, mut values) = (Vec::new(), Vec::new());
    for (k, row) in rd.records().enumerate() {
        let row = row?;
        let field = |c: usize| -> Res<f64> {
            let f = row.get(c).unwrap_or("");
            f.trim()
                .parse::<f64>()
                .map_err(|e| format!("{}: row {}: {f:?}: {e}", file.display(), k + 2).into())
        };
        let t = field(tc)?;
        if t >= from {
            times.push(t);
            values.push(field(vc)?);
        }
    }
    if values.len() < 2 {
        return Err(format!("{}: fewer than two samples after {from} s", file.display()).into());
    }
    if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
        return Err(format!(
            "{}: {column} at t = {} is not finite",
            file.display(),
            times[bad]
        )
        .into());
    }
    let dt = (times[times.len() - 1] - times[0]) / (times.len() - 1) as f64;
    Ok((values, dt))
}

fn main() -> Res<()> {
    let a = Args::parse();
    if !a.from.is_finite() {
        return Err(format!("--from {}: must be finite", a.from).into());
    }
    if let Some(w) = a.windows.filter(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(format!("--windows {w}: must be a positive number of seconds").into());
    }
    if let Some(b) = a.block.filter(|b| !(b.is_finite() && *b > 0.0)) {
        return Err(format!("--block {b}: must be a positive number of seconds").into());
    }
    let mut runs: Vec<Scanned> = Vec::new();
    for file in &a.files {
        let (values, dt) = read(file, &a.column, &a.time_column, a.from)?;
        let block_len = a.block.map(|b| ((b / dt).round() as usize).max(1));
        let name = format!("{} ({})", file.display(), a.column);
        match a.windows {
            None => runs.push(scan(&name, &values, dt, a.min_blocks, block_len, true)?),
            Some(w) => {
                let len = ((w / dt).round() as usize).max(1);
                if values.len() < len {
                    return Err(format!(
                        "{}: {} samples are shorter than one window of {w} s",
                        file.display(),
                        values.len()
                    )
                    .into());
                }
                for (k, chunk) in values.chunks_exact(len).enumerate() {
                    let t0 = a.from + k as f64 * len as f64 * dt;
                    let label = format!("{name} {t0:.3}–{:.3} s", t0 + len as f64 * dt);
                    runs.push(scan(&label, chunk, dt, a.min_blocks, block_len, false)?);
                }
            }
        }
    }
    if runs.len() >= 2 {
        let n = runs.len() as f64;
        let grand = runs.iter().map(|r| r.mean).sum::<f64>() / n;
        let sd = (runs.iter().map(|r| (r.mean - grand).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let median = |f: &dyn Fn(&Scanned) -> f64| {
            let mut v: Vec<f64> = runs.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        println!(
            "\n{} {}: mean of the means {grand:.6e}; standard deviation of the means {:.3} % of it \
             (the error of one mean, if they are independent; uncertain by ± {:.0} % of its value); \
             median largest error {:.3} %; median error of the longest blocks {:.3} %",
            runs.len(),
            if a.windows.is_some() {
                "windows"
            } else {
                "runs"
            },
            100.0 * sd / grand.abs(),
            100.0 / (2.0 * (n - 1.0)).sqrt(),
            100.0 * median(&|r: &Scanned| r.peak.relative_error()),
            100.0 * median(&|r: &Scanned| r.last.relative_error())
        );
        if let Some(b) = a.block {
            println!(
                "median error from blocks of {b} s: {:.3} %",
                100.0 * median(&|r: &Scanned| r.at_block.map_or(f64::NAN, |m| m.relative_error()))
            );
        }
    }
    Ok(())
}
