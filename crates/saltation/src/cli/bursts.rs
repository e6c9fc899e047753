//! `saltation bursts`: detect bursts in a time series (CSV with a header,
//! or one value per line) and report sizes, durations and waiting times.
//!
//! A table of several columns says which holds the values: `--time-column`
//! (times in the first, values in the second, as in the `camera.csv` of
//! `saltation simulate`) or `--column N|NAME`; without either, a line of
//! several columns is an error rather than a guess.
//!
//! Times are exact: `--dt` and `--gap` are read as decimals or fractions
//! (`0.01`, `1001/30000`) and compared in integer ticks; `--time-column`
//! timestamps are read to the nanosecond.

use std::io::{BufRead, Write};

use saltation_bursts::{
    Activity, Config, Detection, GapConvention, Merge, MissingPolicy, QuietExposure, Rational,
    Segment, detect,
};
use serde_json::json;

use super::{CliError, Column, fields};

/// Arguments of `saltation bursts`.
#[derive(Debug, clap::Args)]
pub struct BurstsArgs {
    /// Sampling period in seconds, decimal or fraction (e.g. 1/30,
    /// 1001/30000, 0.01). Default 1.
    #[arg(long, value_name = "DT", conflicts_with = "time_column")]
    pub dt: Option<String>,
    /// The first column holds timestamps in seconds (strictly increasing);
    /// the value is the second column.
    #[arg(long)]
    pub time_column: bool,
    /// The column that holds the values: a number counted from 1 or a
    /// name of the header line. Default: the only column, or the second with
    /// --time-column. Without either flag a line of several columns is an
    /// error: which one holds the values is not guessed.
    #[arg(long, value_name = "N|NAME")]
    pub column: Option<Column>,
    /// Level rule: a sample is active when its value is > X (with
    /// --hysteresis: the entry level).
    #[arg(long, value_name = "X", conflicts_with = "increment")]
    pub threshold: Option<f64>,
    /// Increment rule (the paper's): |x_k − x_(k−1)| > X marks the sample
    /// with the larger value.
    #[arg(long, value_name = "X")]
    pub increment: Option<f64>,
    /// Hysteresis exit level: active from > --threshold until <= LOW.
    #[arg(long, value_name = "LOW", requires = "threshold")]
    pub hysteresis: Option<f64>,
    /// Merge gap in seconds: two active stretches are separate bursts only
    /// if the quiet time between them is > S. Default 0 (3 with the preset).
    #[arg(long, value_name = "S")]
    pub gap: Option<String>,
    /// How the quiet time compared with --gap is measured: `quiet-duration`
    /// (next start − previous end, the paper's) or `inter-onset` (difference
    /// of the two active samples' start times, one sample longer).
    #[arg(long, value_name = "NAME", default_value = "quiet-duration", value_parser = ["quiet-duration", "inter-onset"])]
    pub gap_convention: String,
    /// A named analysis: `carneiro2015` = increment > 30, gap > 3 s
    /// (Carneiro, Rasmussen & Herrmann 2015).
    #[arg(long, value_name = "NAME", value_parser = ["carneiro2015"], conflicts_with = "threshold")]
    pub preset: Option<String>,
    /// What a missing value (empty, nan) does: error, split (ends the
    /// segment) or inactive.
    #[arg(long, value_name = "POLICY", default_value = "error", value_parser = ["error", "split", "inactive"])]
    pub missing: String,
    /// Also fit power laws to the sizes and the waiting times; a sample that
    /// cannot be fitted (e.g. too few bursts) gives `{"error": why}` instead.
    #[arg(long)]
    pub fit: bool,
    /// With --fit: also test each fit against the exponential, stretched
    /// exponential, lognormal and power law with cutoff (`compare` in each
    /// fit, as `saltation fit --compare` writes it; the censored waiting-time
    /// fit's alternatives are fitted with the censored waits too).
    #[arg(long, requires = "fit")]
    pub compare: bool,
    /// With --compare: the Monte Carlo p-value of the censored waits'
    /// comparison with the exponential under memoryless onsets, from N
    /// simulated sets of records (`poisson_null` in `waiting_censored`):
    /// each record's onsets a Poisson process (at the rate --poisson-rate
    /// says) through its quiet time, the waits counted as here (between
    /// onsets; the last silence censored), fitted and compared as the
    /// observed ones (`saltation_powerlaw::memoryless::exponential_null`).
    /// Vuong's nominal p is conservative on small censored samples; this
    /// one is not.
    #[arg(long, value_name = "N", requires = "compare", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub poisson_null: Option<usize>,
    /// Seed of --poisson-null's simulated records (replicate i draws from
    /// its own stream: the same p for any thread count).
    #[arg(long, value_name = "S", default_value_t = 1, requires = "poisson_null")]
    pub seed: u64,
    /// The onset rate of --poisson-null's records: `per-record` (each its
    /// own onsets over its quiet time; a record without an onset has none)
    /// or `pooled` (one rate, all onsets over all quiet time).
    #[arg(long, value_name = "RATE", default_value = "per-record", value_parser = ["per-record", "pooled"], requires = "poisson_null")]
    pub poisson_rate: String,
    /// Print exactly one JSON object instead of the human summary.
    #[arg(long)]
    pub json: bool,
    /// Also draw the CCDFs of the (pooled) burst sizes and waiting times,
    /// with their power-law fits where one can be made (10 values or more),
    /// as `burst_sizes.svg` and `waiting_times.svg` in this folder (made if
    /// missing; those two files are replaced).
    #[arg(long, value_name = "DIR")]
    pub plot: Option<std::path::PathBuf>,
    /// The record starts from rest (a run from a settled bed, an experiment
    /// switched on): a burst near the start is an onset, not left-censored.
    #[arg(long)]
    pub from_rest: bool,
    /// Input file, `-` for standard input.
    #[arg(value_name = "FILE")]
    pub file: String,
    /// More input files: independent records (beds, sessions, sensors),
    /// each detected on its own with the same rule, then pooled: the bursts
    /// and waiting times of all records (a wait never spans two records),
    /// the quiet time and the onsets summed, the fits over the pooled
    /// samples. With `--json`, a `records` array gives each record's counts
    /// and its own `onset_trend`.
    #[arg(value_name = "MORE")]
    pub more: Vec<String>,
}

/// Nanosecond ticks for `--time-column`.
const NS: u64 = 1_000_000_000;

/// One record's detection and what the pooled report needs of it.
struct Record {
    file: String,
    samples: usize,
    detection: Detection,
    /// The quiet-time exposure, exact in ticks (the split's two parts add
    /// up to it only to rounding).
    quiet: QuietExposure,
    /// It split: before each segment's first burst, and after it.
    split: [QuietExposure; 2],
}

/// Reads and detects one record (errors name the file).
fn record(args: &BurstsArgs, file: &str) -> Result<Record, CliError> {
    let named = |e: CliError| match e {
        CliError::Input(m) => CliError::Input(format!("{file}: {m}")),
        e => e,
    };
    let input = read_input(file)?;
    let table = parse_table(&input, args.time_column, args.column.as_ref()).map_err(named)?;
    let cfg = build_config(args, &table)?;
    let detection = match &table.times {
        Some(t) => detect(&cfg, &[Segment::timestamps(t, &table.values)]),
        None => detect(&cfg, &[Segment::uniform(0, &table.values)]),
    }
    .map_err(|e| CliError::Input(format!("{file}: {e}")))?;
    let quiet = detection.quiet_exposure(cfg.time_base);
    let split = detection.quiet_exposure_split(cfg.time_base);
    Ok(Record {
        file: file.to_owned(),
        samples: table.values.len(),
        detection,
        quiet,
        split,
    })
}

/// `f` of every record's detection, pooled in the records' order.
fn pooled(records: &[Record], f: fn(&Detection) -> Vec<f64>) -> Vec<f64> {
    records.iter().flat_map(|r| f(&r.detection)).collect()
}

/// Every burst with the index of its record, in the records' order.
fn bursts(records: &[Record]) -> impl Iterator<Item = (usize, &saltation_bursts::Burst)> {
    (records.iter().enumerate()).flat_map(|(k, r)| r.detection.bursts.iter().map(move |b| (k, b)))
}

/// Runs `saltation bursts`.
pub fn run(args: &BurstsArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let files: Vec<&str> = std::iter::once(args.file.as_str())
        .chain(args.more.iter().map(String::as_str))
        .collect();
    if files.iter().filter(|f| **f == "-").count() > 1 {
        return Err(CliError::Input(
            "standard input (`-`) can be read only once".to_owned(),
        ));
    }
    let records = files
        .iter()
        .map(|f| record(args, f))
        .collect::<Result<Vec<_>, _>>()?;
    let sizes = pooled(&records, Detection::sizes);
    let waits = pooled(&records, Detection::quiet_times);
    let censored_waits = pooled(&records, Detection::censored_quiet_times);
    let fractions = pooled(&records, Detection::onset_fractions);
    let mut quiet = QuietExposure::default();
    let mut split = [QuietExposure::default(); 2];
    for r in &records {
        quiet += r.quiet;
        split[0] += r.split[0];
        split[1] += r.split[1];
    }
    let exposure = crate::output::exposure_json;
    let fits = if args.fit {
        let waiting = fit_or_why(&waits, args.compare);
        let mut censored = censored_fit_or_why(&waits, &censored_waits, &waiting, args.compare);
        if let (Some(replicates), Some(r)) = (
            args.poisson_null,
            censored["compare"]["exponential"]["R"].as_f64(),
        ) {
            let exposures: Vec<QuietExposure> = records.iter().map(|r| r.quiet).collect();
            censored["poisson_null"] = poisson_null(&exposures, r, replicates, args);
        }
        Some(json!({
            "size": fit_or_why(&sizes, args.compare),
            "waiting": waiting,
            "waiting_censored": censored,
        }))
    } else {
        None
    };
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).map_err(|source| CliError::Io {
            path: dir.display().to_string(),
            source,
        })?;
        crate::output::plot_burst_ccdfs(dir, "size", &sizes, &waits, &censored_waits)
            .map_err(|e| CliError::Library(Box::new(e)))?;
    }
    let io = |source| CliError::Io {
        path: "-".to_owned(),
        source,
    };
    let several = records.len() > 1;
    if args.json {
        let mut v = json!({
            "bursts": bursts(&records).map(|(k, b)| {
                let mut e = json!({
                    "start": b.start_seconds(),
                    "end": b.end_seconds(),
                    "duration": b.duration_seconds(),
                    "size": b.size,
                    "peak": b.peak,
                    "censored": b.censored(),
                });
                if several {
                    e["record"] = json!(k);
                }
                e
            }).collect::<Vec<_>>(),
            "waiting_times": waits,
            "quiet_time": quiet.quiet_seconds,
            "onsets": quiet.onsets,
            "quiet_time_per_onset": quiet.mean_wait(),
            // The same, split: the wait for a first onset (before each
            // record's first burst) and the wait between bursts (after it).
            "first_onset": exposure(&split[0]),
            "between_bursts": exposure(&split[1]),
            "onset_trend": crate::output::trend_json(&fractions, &waits),
            // The silences after each record's last burst (waits still
            // running at the end) and the waiting-time distribution with them.
            "censored_waiting_times": censored_waits,
            "waiting_survival": crate::output::waiting_survival_json(&waits, &censored_waits),
        });
        if several {
            v["records"] = records
                .iter()
                .map(|r| {
                    json!({
                        "file": r.file,
                        "samples": r.samples,
                        "bursts": r.detection.bursts.len(),
                        "waiting_times": r.detection.quiet_times().len(),
                        "censored_waiting_times": r.detection.censored_quiet_times(),
                        "quiet_time": r.quiet.quiet_seconds,
                        "onsets": r.quiet.onsets,
                        "onset_trend": crate::output::trend_json(
                            &r.detection.onset_fractions(),
                            &r.detection.quiet_times(),
                        ),
                    })
                })
                .collect();
        }
        if let Some(f) = fits {
            v["fits"] = f;
        }
        writeln!(out, "{v}").map_err(io)?;
    } else {
        let pooled = Pooled {
            sizes: &sizes,
            waits: &waits,
            censored_waits: &censored_waits,
            quiet,
            split,
            fractions: &fractions,
        };
        summary(&records, &pooled, fits.as_ref(), out).map_err(io)?;
    }
    Ok(())
}

fn read_input(file: &str) -> Result<String, CliError> {
    let io = |source| CliError::Io {
        path: file.to_owned(),
        source,
    };
    let mut s = String::new();
    if file == "-" {
        let stdin = std::io::stdin();
        for line in stdin.lock().lines() {
            s.push_str(&line.map_err(io)?);
            s.push('\n');
        }
    } else {
        s = std::fs::read_to_string(file).map_err(io)?;
    }
    Ok(s)
}

struct Table {
    values: Vec<f64>,
    times: Option<Vec<i64>>,
}

fn parse_value(s: &str) -> Option<f64> {
    if s.is_empty() || s.eq_ignore_ascii_case("nan") || s.eq_ignore_ascii_case("na") {
        return Some(f64::NAN);
    }
    s.parse::<f64>().ok()
}

/// Seconds (decimal, optional sign) → nanosecond ticks, exactly when the
/// text has at most 9 decimals, else rounded to the nearest nanosecond.
fn parse_time_ns(s: &str) -> Option<i64> {
    let (neg, body) = match s.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, s.strip_prefix('+').unwrap_or(s)),
    };
    let r: Rational = body.parse().ok()?;
    let ns = (u128::from(r.num()) * u128::from(NS) * 2 + u128::from(r.den()))
        / (2 * u128::from(r.den()));
    let ns = i64::try_from(ns).ok()?;
    Some(if neg { -ns } else { ns })
}

fn parse_table(input: &str, time_column: bool, column: Option<&Column>) -> Result<Table, CliError> {
    let mut values = Vec::new();
    let mut times = Vec::new();
    // The value column, found at the first line (a name needs the header).
    let mut col = None;
    let mut first = true;
    for (no, raw) in input.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f = fields(line);
        let bad = |what: &str| CliError::Input(format!("line {}: {what}: {line:?}", no + 1));
        let c = match col {
            Some(c) => c,
            None => {
                let c = match column {
                    None => usize::from(time_column),
                    Some(c) => c.position(&f).map_err(CliError::Input)?,
                };
                if time_column && c == 0 {
                    return Err(CliError::Input(
                        "--column names the time column of --time-column".to_owned(),
                    ));
                }
                *col.insert(c)
            }
        };
        if first && matches!(column, Some(Column::Name(_))) {
            first = false; // the header that named the column
            continue;
        }
        if f.len() <= c {
            return Err(bad(&if time_column && column.is_none() {
                "expected a time and a value column".to_owned()
            } else {
                format!("expected a value in column {}", c + 1)
            }));
        }
        let value = parse_value(f[c]);
        let time = if time_column {
            parse_time_ns(f[0])
        } else {
            Some(0)
        };
        match (value, time) {
            (Some(_), Some(_)) if f.len() > 1 && column.is_none() && !time_column => {
                return Err(bad(&format!(
                    "{} columns, and which one holds the values is not guessed: give \
                     --column N (or a header name), or --time-column when the first \
                     holds times in seconds (as in the camera.csv of `saltation simulate`)",
                    f.len()
                )));
            }
            (Some(v), Some(t)) => {
                values.push(v);
                if time_column {
                    times.push(t);
                }
            }
            _ if first => {} // a header line
            (None, _) => return Err(bad("not a number")),
            (_, None) => return Err(bad("not a time in seconds")),
        }
        first = false;
    }
    if values.is_empty() {
        return Err(CliError::Input("no samples in the input".to_owned()));
    }
    Ok(Table {
        values,
        times: time_column.then_some(times),
    })
}

fn parse_seconds(flag: &str, s: &str) -> Result<Rational, CliError> {
    s.parse::<Rational>()
        .map_err(|e| CliError::Input(format!("{flag}: {e}")))
}

fn build_config(args: &BurstsArgs, table: &Table) -> Result<Config, CliError> {
    let preset = args.preset.is_some();
    let activity = match (args.threshold, args.increment, args.hysteresis) {
        (Some(high), None, Some(low)) => Activity::hysteresis(high, low),
        (Some(t), None, None) => Activity::level(t),
        (None, Some(i), None) => Activity::increment(i),
        (None, None, None) if preset => Activity::increment(30.0),
        _ => {
            return Err(CliError::Input(
                "give one rule: --threshold X, --increment X or --preset carneiro2015".to_owned(),
            ));
        }
    };
    let gap = match &args.gap {
        Some(g) => parse_seconds("--gap", g)?,
        None if preset => Rational::integer(3),
        None => Rational::ZERO,
    };
    let mut cfg = if let Some(t) = &table.times {
        let mut iv: Vec<i64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        iv.sort_unstable();
        // Nominal period for the last sample: the median interval (1 s for
        // a single sample); non-positive intervals are rejected later.
        let period = iv.get(iv.len() / 2).copied().unwrap_or(NS as i64).max(1);
        Config::with_timestamps(
            Rational::new(1, NS).expect("non-zero"),
            period as u64,
            activity,
        )
    } else {
        let dt = match &args.dt {
            Some(d) => parse_seconds("--dt", d)?,
            None => Rational::integer(1),
        };
        Config::new(dt, activity)
    };
    cfg.merge = Merge::quiet_longer_than(gap);
    if args.gap_convention == "inter-onset" {
        cfg.merge.convention = GapConvention::OnsetDifference;
    }
    cfg.missing = match args.missing.as_str() {
        "split" => MissingPolicy::SplitSegment,
        "inactive" => MissingPolicy::TreatAsInactive,
        _ => MissingPolicy::Error,
    };
    cfg.quiet_before_start = args.from_rest;
    cfg.validate().map_err(|e| CliError::Input(e.to_string()))?;
    Ok(cfg)
}

fn stats(xs: &[f64]) -> String {
    if xs.is_empty() {
        return "none".to_owned();
    }
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!(
        "n = {}, mean = {mean:.6}, min = {min:.6}, max = {max:.6}",
        xs.len()
    )
}

/// The power-law fit of `sample` as `saltation fit --json` prints it, or,
/// when the sample cannot be fitted (too few values in the tail, all equal,
/// ...), `{"error": "why"}`: the bursts found are reported either way.
/// With `compare`, the fit's `compare` object is added.
fn fit_or_why(sample: &[f64], compare: bool) -> serde_json::Value {
    let opts = saltation_powerlaw::FitOptions::continuous();
    match saltation_powerlaw::fit(sample, &opts) {
        Ok(f) => {
            let mut v = serde_json::Value::Object(super::fit::fit_object(&f));
            if compare {
                v["compare"] = super::fit::compare_json(sample, &f);
            }
            v
        }
        Err(why) => json!({ "error": why.to_string() }),
    }
}

/// The waiting-time power law fitted with the censored waits
/// (`saltation_powerlaw::censored`, xmin by the KS scan against the
/// Kaplan–Meier curve, at least 10 completed waits in the tail): `{"xmin",
/// "alpha", "sigma", "completed", "censored", "ks", "loglik",
/// "at_plain_xmin"}`, the last the same fit above the xmin of the plain fit
/// of the completed waits (the effect of the censored waits alone), or
/// `{"error": why}`.
fn censored_fit_or_why(
    completed: &[f64],
    censored: &[f64],
    plain: &serde_json::Value,
    compare: bool,
) -> serde_json::Value {
    use super::fit::censored_object as object;
    use saltation_powerlaw::censored::{fit_censored, fit_censored_scan};
    let min_tail = saltation_powerlaw::FitOptions::continuous().min_tail;
    let mut v = match fit_censored_scan(completed, censored, min_tail) {
        Ok(f) => {
            let mut v = object(&f);
            if compare {
                v["compare"] = super::fit::compare_censored_json(completed, censored, &f);
            }
            v
        }
        Err(why) => return json!({ "error": why.to_string() }),
    };
    v["at_plain_xmin"] = match plain["xmin"]
        .as_f64()
        .map(|x| fit_censored(completed, censored, x))
    {
        Some(Ok(f)) => object(&f),
        Some(Err(why)) => json!({ "error": why.to_string() }),
        None => json!({ "error": "no fit of the completed waits to take xmin from" }),
    };
    v
}

/// `--poisson-null`: [`exponential_null`] of the records' quiet times and
/// onsets against the observed `r`, `replicates` times, with the xmin scan
/// (`min_tail`) and comparison of the observed fit ([`NullOptions`]'
/// defaults are those of `censored_fit_or_why`), as JSON (`{"error": why}`
/// where it cannot be run).
///
/// [`exponential_null`]: saltation_powerlaw::memoryless::exponential_null
/// [`NullOptions`]: saltation_powerlaw::memoryless::NullOptions
fn poisson_null(
    records: &[QuietExposure],
    r: f64,
    replicates: usize,
    args: &BurstsArgs,
) -> serde_json::Value {
    use saltation_powerlaw::memoryless::{NullOptions, OnsetRecord, Rates, exponential_null};
    let rates = match args.poisson_rate.as_str() {
        "pooled" => Rates::Pooled,
        _ => Rates::PerRecord,
    };
    let opts = NullOptions {
        replicates,
        seed: args.seed,
        rates,
        ..NullOptions::default()
    };
    let onsets: Vec<OnsetRecord> = records
        .iter()
        .map(|q| OnsetRecord::new(q.quiet_seconds, q.onsets))
        .collect();
    match exponential_null(&onsets, r, &opts) {
        Ok(t) => json!({
            "replicates": t.replicates,
            "fitted": t.fitted,
            "r": t.r,
            "beyond": t.beyond,
            "p": t.p,
            "rates": args.poisson_rate,
            "mean_waits": t.mean_waits,
        }),
        Err(why) => json!({ "error": why.to_string() }),
    }
}

/// What `run` pooled over the records, for the human summary.
struct Pooled<'a> {
    sizes: &'a [f64],
    waits: &'a [f64],
    censored_waits: &'a [f64],
    quiet: QuietExposure,
    split: [QuietExposure; 2],
    fractions: &'a [f64],
}

fn summary(
    records: &[Record],
    p: &Pooled<'_>,
    fits: Option<&serde_json::Value>,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let several = records.len() > 1;
    let (quiet, [first, between]) = (p.quiet, p.split);
    let bursts: Vec<_> = bursts(records).collect();
    if several {
        writeln!(out, "records: {}, pooled", records.len())?;
        for (k, r) in records.iter().enumerate() {
            writeln!(
                out,
                "  {k}: {}: {} samples, {} bursts, {} onsets, quiet {:.6} s",
                r.file,
                r.samples,
                r.detection.bursts.len(),
                r.quiet.onsets,
                r.quiet.quiet_seconds
            )?;
        }
    }
    let samples: usize = records.iter().map(|r| r.samples).sum();
    let segments: usize = records.iter().map(|r| r.detection.segments.len()).sum();
    let censored = bursts.iter().filter(|(_, b)| b.censored()).count();
    writeln!(out, "samples: {samples}, segments: {segments}")?;
    writeln!(
        out,
        "bursts: {} ({censored} censored, left out of the statistics)",
        bursts.len()
    )?;
    writeln!(out, "sizes: {}", stats(p.sizes))?;
    writeln!(
        out,
        "durations (s): {}",
        stats(&pooled(records, Detection::durations))
    )?;
    writeln!(out, "waiting (quiet) times (s): {}", stats(p.waits))?;
    writeln!(
        out,
        "  with the censored: {}",
        crate::output::waits_text(p.waits, p.censored_waits)
    )?;
    match quiet.mean_wait() {
        Some(w) => writeln!(
            out,
            "quiet time: {:.6} s over {} onsets ({w:.6} s per onset, censored ends included)",
            quiet.quiet_seconds, quiet.onsets
        )?,
        None => writeln!(
            out,
            "quiet time: {:.6} s, no onset (the mean wait exceeds it)",
            quiet.quiet_seconds
        )?,
    }
    for (what, q) in [
        ("before the first burst", first),
        ("after the first burst", between),
    ] {
        writeln!(out, "  {what}: {}", crate::output::exposure_text(&q, 6))?;
    }
    writeln!(
        out,
        "onset trend (Laplace, quiet-time clock, after the first burst): {}",
        crate::output::trend_text(p.fractions, p.waits)
    )?;
    if let Some(f) = fits {
        writeln!(out, "size fit: {}", f["size"])?;
        writeln!(out, "waiting-time fit: {}", f["waiting"])?;
        writeln!(
            out,
            "waiting-time fit with the censored waits (xmin by KS to Kaplan–Meier; \
             at_plain_xmin: the fit's above): {}",
            f["waiting_censored"]
        )?;
        let null = &f["waiting_censored"]["poisson_null"];
        if let (Some(p), Some(r)) = (null["p"].as_f64(), null["r"].as_f64()) {
            writeln!(
                out,
                "against memoryless onsets ({} rates): Monte Carlo p = {p:.4} ({} of {} fitted \
                 sets of Poisson records with R >= {r:.3}, of {} simulated)",
                null["rates"].as_str().unwrap_or("per-record"),
                null["beyond"],
                null["fitted"],
                null["replicates"]
            )?;
        } else if let Some(why) = null["error"].as_str() {
            writeln!(out, "against memoryless onsets: not run: {why}")?;
        }
    }
    if !bursts.is_empty() {
        let record = if several { "record " } else { "" };
        writeln!(
            out,
            "{record}{:>14} {:>14} {:>12} {:>14} {:>12}  censored",
            "start", "end", "duration", "size", "peak"
        )?;
        for (k, b) in bursts {
            let record = if several {
                format!("{k:>6} ")
            } else {
                String::new()
            };
            writeln!(
                out,
                "{record}{:>14.6} {:>14.6} {:>12.6} {:>14.6} {:>12.6}  {}",
                b.start_seconds(),
                b.end_seconds(),
                b.duration_seconds(),
                b.size,
                b.peak,
                if b.censored() { "yes" } else { "no" }
            )?;
        }
    }
    Ok(())
}
