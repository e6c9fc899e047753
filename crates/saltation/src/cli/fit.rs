//! `saltation fit`: fit a power law (Clauset, Shalizi & Newman 2009) to any sample.
//!
//! Input: FILE (or `-` for stdin) with one number per line, or a CSV whose
//! first numeric column is used; blank lines and `#` comments are skipped;
//! a non-numeric first line of a CSV is taken as its header; any other bad
//! line is an error that names the line.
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

use super::CliError;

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
    let mut out = Vec::new();
    let mut column: Option<usize> = None;
    let mut seen_data_line = false;
    let mut line = String::new();
    let mut lineno = 0usize;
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
        let fields: Vec<&str> = text.split([',', ';', '\t']).map(str::trim).collect();
        let col = match column {
            Some(c) => c,
            None => match fields.iter().position(|f| f.parse::<f64>().is_ok()) {
                Some(c) => {
                    column = Some(c);
                    c
                }
                None if !seen_data_line && fields.len() > 1 => {
                    seen_data_line = true; // a CSV header
                    continue;
                }
                None => {
                    return Err(CliError::Input(format!(
                        "{path}: line {lineno}: not a number: {text:?}"
                    )));
                }
            },
        };
        seen_data_line = true;
        let field = fields.get(col).copied().unwrap_or("");
        let value: f64 = field.parse().map_err(|_| {
            CliError::Input(format!("{path}: line {lineno}: not a number: {field:?}"))
        })?;
        if !value.is_finite() {
            return Err(CliError::Input(format!(
                "{path}: line {lineno}: value is not finite: {field:?}"
            )));
        }
        out.push(value);
    }
    Ok(out)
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

/// Reads the sample of `path` (`-`: standard input).
fn read_path(path: &str) -> Result<Vec<f64>, CliError> {
    if path == "-" {
        let stdin = std::io::stdin();
        let mut lock = stdin.lock();
        read_sample(&mut lock, "-")
    } else {
        let file = std::fs::File::open(path).map_err(|source| CliError::Io {
            path: path.to_owned(),
            source,
        })?;
        read_sample(&mut std::io::BufReader::new(file), path)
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
    let sample = read_path(&args.file)?;
    let censored = match &args.censored {
        Some(path) => Some(read_path(path)?),
        None => None,
    };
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
    let f = fit(&sample, &opts).map_err(fit_error)?;
    let mut obj = fit_object(&f);
    let mut boot = None;
    if let Some(reps) = args.bootstrap {
        let b = bootstrap_p(
            &sample,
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
        test_plain(&sample, &f)
    } else {
        Vec::new()
    };
    if args.compare {
        obj.insert("compare".into(), tested_json(&comps));
    }
    let censored_fit = match &censored {
        Some(c) => Some(
            match args.xmin {
                Some(x) => saltation_powerlaw::censored::fit_censored(&sample, c, x),
                None => saltation_powerlaw::censored::fit_censored_scan(&sample, c, opts.min_tail),
            }
            .map_err(fit_error)?,
        ),
        None => None,
    };
    let censored_boot = match (&censored_fit, &censored, args.bootstrap) {
        (Some(f), Some(c), Some(reps)) => Some(
            saltation_powerlaw::censored::bootstrap_censored_p(
                &sample,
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
    let censored_comps = match (&censored_fit, &censored, args.compare) {
        (Some(cf), Some(cut), true) => test_censored(&sample, cut, cf),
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
            censored.as_ref().map_or(0, Vec::len),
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
