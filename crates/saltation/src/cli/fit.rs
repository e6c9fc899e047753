//! `saltation fit`: fit a power law (Clauset, Shalizi & Newman 2009) to any sample.
//!
//! Input: FILE (or `-` for stdin) with one number per line, or a CSV whose
//! first numeric column is used (`--column N|NAME` picks another, and the
//! human report names the column read from a table of several); blank
//! lines and `#` comments are skipped; a non-numeric first line is taken as
//! the header (of one column, as in the `waiting_times.csv` of `saltation
//! simulate`, or of several); any other bad line, and a value the law
//! refuses, is an error that names the line.
//!
//! With `--json`, exactly one JSON object is written, with keys `alpha`,
//! `xmin`, `xmax`, `n`, `ntail`, `sigma`, `ks`, `loglik`, `p` (null without
//! `--bootstrap`) and, with `--compare`, `compare` (each alternative with `R`,
//! `p`, its fitted parameters, `loglik` and `at_bound`, true when the fit
//! ends on one of the default parameter bounds of
//! [`saltation_powerlaw::Bounds`], a degenerate fit; `R` is Vuong's
//! normalised ratio for the non-nested alternatives and the raw
//! log-likelihood ratio for the nested cutoff, positive favours the power law).
//!
//! With `--censored FILE`, FILE holds right-censored values (waits still
//! running when a record ended, known only to exceed what was seen): the
//! JSON gains `censored`, the continuous law fitted to the sample and them
//! together (`saltation_powerlaw::censored`: `alpha`, `xmin`, `sigma`,
//! `completed`, `censored`, `ks` to the Kaplan–Meier curve, `loglik`, and
//! `p`, null without `--bootstrap`, else the censored bootstrap's p-value;
//! xmin by the KS scan unless `--xmin`), and with `--compare` its own
//! `compare` (the same keys, each alternative fitted with the censored
//! values too, `saltation_powerlaw::censored::compare_censored`). The other
//! keys stay those of the sample alone.

use std::io::{BufRead, Write};

use saltation_powerlaw::{
    Alternative, BootstrapOptions, Fit, FitError, FitOptions, bootstrap_p, compare, fit,
};
use serde_json::{Map, Value, json};

use super::{CliError, Column, fields};

/// Arguments of `saltation fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// Fit the exact discrete power law (values must be integers >= 1).
    #[arg(long)]
    pub discrete: bool,
    /// Fix xmin instead of choosing it by the KS scan.
    #[arg(long, value_name = "X")]
    pub xmin: Option<f64>,
    /// Truncate the law at xmax (values above it are left out of the tail).
    #[arg(long, value_name = "X")]
    pub xmax: Option<f64>,
    /// Bootstrap goodness-of-fit p-value with N synthetic data sets (CSN: 2500).
    #[arg(long, value_name = "N")]
    pub bootstrap: Option<usize>,
    /// Seed of the bootstrap (the result does not depend on the thread count).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Compare with the exponential, stretched exponential, lognormal and
    /// power law with cutoff on the same tail (not with --xmax).
    #[arg(long)]
    pub compare: bool,
    /// Right-censored values (one per line or a CSV, as FILE): also fit the
    /// continuous law with them, with --bootstrap its p-value and with
    /// --compare its comparisons (not with --discrete or --xmax).
    #[arg(long, value_name = "CENSORED")]
    pub censored: Option<String>,
    /// Write one JSON object instead of the human-readable report.
    #[arg(long)]
    pub json: bool,
    /// The column of FILE that holds the sample: a number counted from 1 or
    /// a name of its header line. Default: the first column whose first
    /// value is a number. The --censored file is read as before.
    #[arg(long, value_name = "N|NAME")]
    pub column: Option<Column>,
    /// The sample: one number per line or a CSV; `-` reads stdin.
    #[arg(value_name = "FILE")]
    pub file: String,
}

fn fit_error(e: FitError) -> CliError {
    match e {
        FitError::EmptySample
        | FitError::NonFinite { .. }
        | FitError::NonPositive { .. }
        | FitError::Negative { .. }
        | FitError::NotInteger { .. }
        | FitError::InvalidOption(_)
        | FitError::XmaxNotAboveXmin { .. } => CliError::Input(e.to_string()),
        other => CliError::Library(Box::new(other)),
    }
}

/// Reads a sample: one number per line, or the first numeric column of a CSV.
pub fn read_sample(reader: &mut dyn BufRead, path: &str) -> Result<Vec<f64>, CliError> {
    read_column(reader, path, None).map(|s| s.values)
}

/// A sample read from a file, with where each value stood.
struct Sample {
    values: Vec<f64>,
    /// The line (from 1) of each value.
    lines: Vec<usize>,
    /// The column read (from 0), and the number of columns of its first line.
    column: usize,
    columns: usize,
}

/// Reads the values of `column` of a table (`None`: the first column whose
/// first value is a number); a non-numeric first line is its header.
fn read_column(
    reader: &mut dyn BufRead,
    path: &str,
    column: Option<&Column>,
) -> Result<Sample, CliError> {
    let mut sample = Sample {
        values: Vec::new(),
        lines: Vec::new(),
        column: 0,
        columns: 1,
    };
    let mut col: Option<usize> = None;
    let mut seen_line = false;
    let mut line = String::new();
    let mut lineno = 0usize;
    let bad =
        |lineno: usize, what: String| CliError::Input(format!("{path}: line {lineno}: {what}"));
    loop {
        line.clear();
        let read = reader.read_line(&mut line).map_err(|source| CliError::Io {
            path: path.to_owned(),
            source,
        })?;
        if read == 0 {
            break;
        }
        lineno += 1;
        let text = line.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let fields = fields(text);
        let first = !seen_line;
        seen_line = true;
        let c = match (col, column) {
            (Some(c), _) => c,
            (None, Some(named @ Column::Name(_))) => {
                // The first line is the header that holds the name.
                let c = named.position(&fields).map_err(|m| bad(lineno, m))?;
                (sample.column, sample.columns) = (c, fields.len());
                col = Some(c);
                continue;
            }
            (None, Some(Column::Index(c))) => *c,
            (None, None) => match fields.iter().position(|f| f.parse::<f64>().is_ok()) {
                Some(c) => c,
                None if first => continue, // a header (one column or several)
                None => return Err(bad(lineno, format!("not a number: {text:?}"))),
            },
        };
        let Some(&field) = fields.get(c) else {
            return Err(bad(lineno, format!("no column {} in {text:?}", c + 1)));
        };
        let value: f64 = match field.parse() {
            Ok(v) => v,
            Err(_) if first => continue, // a header
            Err(_) => return Err(bad(lineno, format!("not a number: {field:?}"))),
        };
        if col.is_none() {
            (sample.column, sample.columns) = (c, fields.len());
            col = Some(c);
        }
        if !value.is_finite() {
            return Err(bad(lineno, format!("value is not finite: {field:?}")));
        }
        sample.values.push(value);
        sample.lines.push(lineno);
    }
    Ok(sample)
}

/// A fit's error about one value, told by the file and line it came from:
/// `index` counts over `files`' values in turn (the censored fits check
/// the sample and the censored values together).
fn located(e: FitError, files: &[(&str, &Sample)]) -> CliError {
    let (index, what) = match &e {
        FitError::NonFinite { index, value } => (*index, format!("{value} is not finite")),
        FitError::NonPositive {
            index,
            value,
            law,
            bound,
        } => (
            *index,
            format!("{value}: the {law} power law needs values {bound}"),
        ),
        FitError::Negative { index, value } => (*index, format!("{value}: times must be >= 0")),
        FitError::NotInteger { index, value } => (
            *index,
            format!("{value} is not an integer, but the discrete law was asked for"),
        ),
        _ => return fit_error(e),
    };
    let mut i = index;
    for (path, s) in files {
        match s.lines.get(i) {
            Some(line) => return CliError::Input(format!("{path}: line {line}: {what}")),
            None => i -= s.lines.len(),
        }
    }
    fit_error(e)
}

/// A fit as the JSON object of `saltation fit --json` (`p` null: no bootstrap).
pub(crate) fn fit_object(f: &Fit) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("alpha".into(), json!(f.dist.alpha));
    m.insert("xmin".into(), json!(f.dist.xmin));
    m.insert("xmax".into(), f.dist.xmax.map_or(Value::Null, |x| json!(x)));
    m.insert("n".into(), json!(f.n));
    m.insert("ntail".into(), json!(f.ntail));
    m.insert("sigma".into(), json!(f.sigma));
    m.insert("ks".into(), json!(f.ks));
    m.insert("loglik".into(), json!(f.loglik));
    m.insert("p".into(), Value::Null);
    m
}

/// The JSON object that `saltation fit [--discrete] --json` prints for
/// `sample` with default options (xmin by the exhaustive KS scan, no xmax,
/// no bootstrap: `p` is null, no `compare`).
///
/// ```
/// let sample: Vec<f64> = (0..500).map(|i| (1.0 - (i as f64 + 0.5) / 500.0).powf(-1.0 / 1.5)).collect();
/// let v = saltation::cli::fit::fit_json(&sample, false).unwrap();
/// assert!(v["alpha"].as_f64().unwrap() > 2.0);
/// assert!(v["p"].is_null());
/// ```
pub fn fit_json(sample: &[f64], discrete: bool) -> Result<Value, CliError> {
    let opts = if discrete {
        FitOptions::discrete()
    } else {
        FitOptions::continuous()
    };
    let f = fit(sample, &opts).map_err(fit_error)?;
    Ok(Value::Object(fit_object(&f)))
}

/// The report's line for a bootstrap p-value; `what` names the bootstrap.
fn p_line(b: &saltation_powerlaw::Bootstrap, what: &str, seed: u64) -> String {
    format!(
        "  p      = {:.4}  ({what}{} of {} replicates with D >= observed, {} failed, seed {seed})",
        b.p, b.exceed, b.fitted, b.failed
    )
}

/// Reads `column` of `path` (`-`: standard input).
fn read_path(path: &str, column: Option<&Column>) -> Result<Sample, CliError> {
    if path == "-" {
        let stdin = std::io::stdin();
        let mut lock = stdin.lock();
        read_column(&mut lock, "-", column)
    } else {
        let file = std::fs::File::open(path).map_err(|source| CliError::Io {
            path: path.to_owned(),
            source,
        })?;
        read_column(&mut std::io::BufReader::new(file), path, column)
    }
}

/// The censored fit as JSON (see the module documentation), without `p`.
pub(crate) fn censored_object(f: &saltation_powerlaw::censored::CensoredFit) -> Value {
    json!({
        "alpha": f.alpha,
        "xmin": f.xmin,
        "sigma": f.sigma,
        "completed": f.completed,
        "censored": f.censored,
        "ks": f.ks,
        "loglik": f.loglik,
    })
}

/// Runs `saltation fit`.
pub fn run(args: &FitArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if args.censored.is_some() && (args.discrete || args.xmax.is_some()) {
        return Err(CliError::Input(
            "--censored fits the continuous law without --xmax; --discrete and --xmax are \
             not implemented with it"
                .to_owned(),
        ));
    }
    if args.censored.as_deref() == Some("-") && args.file == "-" {
        return Err(CliError::Input(
            "standard input (`-`) can be read only once".to_owned(),
        ));
    }
    let read = read_path(&args.file, args.column.as_ref())?;
    let censored_read = match &args.censored {
        Some(path) => Some(read_path(path, None)?),
        None => None,
    };
    let mut files = vec![(args.file.as_str(), &read)];
    if let (Some(path), Some(c)) = (&args.censored, &censored_read) {
        files.push((path.as_str(), c));
    }
    let located = |e| located(e, &files);
    let sample: &[f64] = &read.values;
    let censored: Option<&[f64]> = censored_read.as_ref().map(|c| c.values.as_slice());
    let mut opts = if args.discrete {
        FitOptions::discrete()
    } else {
        FitOptions::continuous()
    };
    opts.xmin = args.xmin;
    opts.xmax = args.xmax;
    if args.compare && args.xmax.is_some() {
        return Err(CliError::Input(
            "--compare is implemented for fits without --xmax only".to_owned(),
        ));
    }
    let f = fit(sample, &opts).map_err(located)?;
    let mut obj = fit_object(&f);
    let mut boot = None;
    if let Some(reps) = args.bootstrap {
        let b = bootstrap_p(
            sample,
            &f,
            &opts,
            &BootstrapOptions {
                reps,
                seed: args.seed,
            },
        )
        .map_err(fit_error)?;
        obj.insert("p".into(), json!(b.p));
        boot = Some(b);
    }
    // An alternative that cannot be fitted is reported as such; the fit and
    // the other alternatives stand.
    let comps = if args.compare {
        test_plain(sample, &f)
    } else {
        Vec::new()
    };
    if args.compare {
        obj.insert("compare".into(), tested_json(&comps));
    }
    let censored_fit = match censored {
        Some(c) => Some(
            match args.xmin {
                Some(x) => saltation_powerlaw::censored::fit_censored(sample, c, x),
                None => saltation_powerlaw::censored::fit_censored_scan(sample, c, opts.min_tail),
            }
            .map_err(located)?,
        ),
        None => None,
    };
    let censored_boot = match (&censored_fit, censored, args.bootstrap) {
        (Some(f), Some(c), Some(reps)) => Some(
            saltation_powerlaw::censored::bootstrap_censored_p(
                sample,
                c,
                f,
                args.xmin.is_none().then_some(opts.min_tail),
                &BootstrapOptions {
                    reps,
                    seed: args.seed,
                },
            )
            .map_err(fit_error)?,
        ),
        _ => None,
    };
    let censored_comps = match (&censored_fit, censored, args.compare) {
        (Some(cf), Some(cut), true) => test_censored(sample, cut, cf),
        _ => Vec::new(),
    };
    if let Some(c) = &censored_fit {
        let mut v = censored_object(c);
        v["p"] = censored_boot.map_or(Value::Null, |b| json!(b.p));
        if args.compare {
            v["compare"] = tested_json(&censored_comps);
        }
        obj.insert("censored".into(), v);
    }
    let io = |source| CliError::Io {
        path: "-".to_owned(),
        source,
    };
    if args.json {
        writeln!(out, "{}", Value::Object(obj)).map_err(io)?;
        return Ok(());
    }
    let law = if args.discrete {
        "discrete"
    } else {
        "continuous"
    };
    writeln!(out, "power-law fit ({law}, Clauset-Shalizi-Newman 2009)").map_err(io)?;
    if read.columns > 1 {
        writeln!(
            out,
            "  sample: column {} of the {} of {} (--column picks another)",
            read.column + 1,
            read.columns,
            args.file
        )
        .map_err(io)?;
    }
    writeln!(
        out,
        "  alpha  = {:.6} ± {:.6}  (density exponent; CCDF slope {:.6})",
        f.dist.alpha,
        f.sigma,
        1.0 - f.dist.alpha
    )
    .map_err(io)?;
    writeln!(
        out,
        "  xmin   = {}{}",
        f.dist.xmin,
        if args.xmin.is_some() {
            " (fixed)"
        } else {
            " (KS scan)"
        }
    )
    .map_err(io)?;
    if let Some(xmax) = f.dist.xmax {
        writeln!(out, "  xmax   = {xmax}").map_err(io)?;
    }
    writeln!(out, "  n      = {}, ntail = {}", f.n, f.ntail).map_err(io)?;
    writeln!(out, "  KS D   = {:.6}", f.ks).map_err(io)?;
    writeln!(out, "  loglik = {:.6}", f.loglik).map_err(io)?;
    if let Some(b) = boot {
        writeln!(out, "{}", p_line(&b, "", args.seed)).map_err(io)?;
    }
    for c in &comps {
        writeln!(out, "{}", tested_line(c)).map_err(io)?;
    }
    if let Some(c) = &censored_fit {
        writeln!(
            out,
            "with the {} censored values ({} at or above xmin): alpha = {:.6} ± {:.6}, xmin = {}{}, \
             {} seen whole in the tail, KS D to Kaplan–Meier = {:.6}",
            censored.map_or(0, <[f64]>::len),
            c.censored,
            c.alpha,
            c.sigma,
            c.xmin,
            if args.xmin.is_some() {
                " (fixed)"
            } else {
                " (KS scan)"
            },
            c.completed,
            c.ks
        )
        .map_err(io)?;
        if let Some(b) = censored_boot {
            writeln!(out, "{}", p_line(&b, "censored bootstrap: ", args.seed)).map_err(io)?;
        }
        for c in &censored_comps {
            writeln!(out, "{}  [censored]", tested_line(c)).map_err(io)?;
        }
    }
    Ok(())
}

/// An alternative and its test against the power law, or why it could not be fitted.
type Tested = (
    Alternative,
    Result<saltation_powerlaw::Comparison, FitError>,
);

/// The four alternatives against `f` (a fit of `sample`), as the `compare`
/// object of `saltation fit --json`; an alternative that cannot be fitted
/// gives `{"error": why}`.
pub(crate) fn compare_json(sample: &[f64], f: &Fit) -> Value {
    tested_json(&test_plain(sample, f))
}

/// [`compare_json`] for a fit with censored values
/// (`saltation_powerlaw::censored::compare_censored`).
pub(crate) fn compare_censored_json(
    completed: &[f64],
    censored: &[f64],
    f: &saltation_powerlaw::censored::CensoredFit,
) -> Value {
    tested_json(&test_censored(completed, censored, f))
}

/// The four alternatives tested against the fit `f` of `sample`.
fn test_plain(sample: &[f64], f: &Fit) -> Vec<Tested> {
    Alternative::ALL
        .iter()
        .map(|&alt| (alt, compare(sample, f, alt)))
        .collect()
}

/// The four alternatives tested against a fit with censored values.
fn test_censored(
    completed: &[f64],
    censored: &[f64],
    f: &saltation_powerlaw::censored::CensoredFit,
) -> Vec<Tested> {
    let opts = saltation_powerlaw::CompareOptions::default();
    Alternative::ALL
        .iter()
        .map(|&alt| {
            let c =
                saltation_powerlaw::censored::compare_censored(completed, censored, f, alt, &opts);
            (alt, c)
        })
        .collect()
}

/// The `compare` object: each alternative's comparison, or `{"error": why}`.
fn tested_json(tested: &[Tested]) -> Value {
    Value::Object(
        tested
            .iter()
            .map(|(alt, c)| {
                let v = match c {
                    Ok(c) => comparison_object(c),
                    Err(why) => json!({ "error": why.to_string() }),
                };
                (alt.name().to_owned(), v)
            })
            .collect(),
    )
}

/// The report's line for one alternative: its comparison, or why not.
fn tested_line((alt, c): &Tested) -> String {
    match c {
        Ok(c) => comparison_line(c),
        Err(why) => format!("  vs {:<22} not fitted: {why}", alt.name()),
    }
}

/// One alternative's comparison as JSON: `R`, `p`, its parameters,
/// `loglik`, `at_bound`.
fn comparison_object(c: &saltation_powerlaw::Comparison) -> Value {
    let mut o = Map::new();
    o.insert("R".into(), json!(c.r));
    o.insert("p".into(), json!(c.p));
    for (k, v) in &c.params {
        o.insert((*k).into(), json!(v));
    }
    o.insert("loglik".into(), json!(c.loglik));
    o.insert("at_bound".into(), json!(c.at_bound));
    Value::Object(o)
}

/// The report's line for one alternative's comparison.
fn comparison_line(c: &saltation_powerlaw::Comparison) -> String {
    let params: Vec<String> = c
        .params
        .iter()
        .map(|(k, v)| format!("{k} = {v:.6}"))
        .collect();
    format!(
        "  vs {:<22} R = {:>9.4}  p = {:.4}  ({}){}",
        c.alternative.name(),
        c.r,
        c.p,
        params.join(", "),
        if c.at_bound { "  [at a bound]" } else { "" }
    )
}
