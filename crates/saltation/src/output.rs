//! Outputs of a run: CSV time series, VTK particle snapshots for ParaView,
//! and SVG plots (flux series, CCDFs with their power-law fits).
//!
//! Every writer takes a path and returns an [`OutputError`] naming it.
//!
//! ```
//! use saltation::output::write_columns_csv;
//!
//! let dir = std::env::temp_dir().join("saltation-doc-output");
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("series.csv");
//! write_columns_csv(&path, &["time", "flux"], &[&[0.0, 0.001], &[0.0, 0.5]]).unwrap();
//! let text = std::fs::read_to_string(&path).unwrap();
//! assert_eq!(text.lines().next(), Some("time,flux"));
//! assert_eq!(text.lines().count(), 3);
//! ```

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use glam::DVec3;
use plotters::prelude::*;

use saltation_bursts::QuietExposure;
use saltation_powerlaw::survival::Survival;

use crate::observe::{Hop, Impact, ProfileRow};

/// Writing an output file failed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The file could not be created or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The plot could not be drawn.
    #[error("{path}: plotting failed: {message}")]
    Plot {
        /// The file.
        path: PathBuf,
        /// What the plotting library said.
        message: String,
    },
    /// The columns given have different lengths or names.
    #[error("{path}: {message}")]
    Shape {
        /// The file.
        path: PathBuf,
        /// What is inconsistent.
        message: String,
    },
    /// A file read back ([`read_vtk`]) is not in the format this crate writes.
    #[error("{path}: line {line}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The 1-based line where it went wrong.
        line: usize,
        /// What was expected.
        message: String,
    },
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

fn create(path: &Path) -> Result<BufWriter<File>, OutputError> {
    File::create(path).map(BufWriter::new).map_err(io_err(path))
}

/// Writes equally long columns as CSV with a header row. Values are written
/// with Rust's shortest round-trip formatting.
pub fn write_columns_csv(
    path: &Path,
    names: &[&str],
    columns: &[&[f64]],
) -> Result<(), OutputError> {
    if names.len() != columns.len() {
        return Err(OutputError::Shape {
            path: path.to_owned(),
            message: format!("{} names for {} columns", names.len(), columns.len()),
        });
    }
    let rows = columns.first().map_or(0, |c| c.len());
    if columns.iter().any(|c| c.len() != rows) {
        return Err(OutputError::Shape {
            path: path.to_owned(),
            message: "columns of different lengths".to_owned(),
        });
    }
    let mut w = create(path)?;
    let e = io_err(path);
    writeln!(w, "{}", names.join(",")).map_err(&e)?;
    let mut line = String::new();
    for r in 0..rows {
        line.clear();
        for (c, col) in columns.iter().enumerate() {
            if c > 0 {
                line.push(',');
            }
            line.push_str(&col[r].to_string());
        }
        writeln!(w, "{line}").map_err(&e)?;
    }
    w.flush().map_err(&e)
}

/// Writes the time-averaged height profiles as CSV.
pub fn write_profiles_csv(path: &Path, rows: &[ProfileRow]) -> Result<(), OutputError> {
    let col = |f: fn(&ProfileRow) -> f64| rows.iter().map(f).collect::<Vec<_>>();
    let cols = [
        col(|r| r.y),
        col(|r| r.concentration),
        col(|r| r.velocity),
        col(|r| r.mass_flux),
        col(|r| r.wind_speed),
        col(|r| r.grain_stress),
        col(|r| r.air_stress),
    ];
    let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
    write_columns_csv(
        path,
        &[
            "y",
            "concentration",
            "velocity",
            "mass_flux",
            "wind_speed",
            "grain_stress",
            "air_stress",
        ],
        &refs,
    )
}

/// Writes the hops as CSV, one row per hop.
pub fn write_hops_csv(path: &Path, hops: &[Hop]) -> Result<(), OutputError> {
    let mut w = create(path)?;
    let e = io_err(path);
    writeln!(
        w,
        "particle,lift_off_time,duration,length,max_height,lift_off_speed,lift_off_angle,impact_speed,impact_angle"
    )
    .map_err(&e)?;
    for h in hops {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{}",
            h.particle,
            h.lift_off_time,
            h.duration,
            h.length,
            h.max_height,
            h.lift_off_speed,
            h.lift_off_angle,
            h.impact_speed,
            h.impact_angle
        )
        .map_err(&e)?;
    }
    w.flush().map_err(&e)
}

/// Writes the splash statistics as CSV, one row per impact: `time, particle,
/// x, z, impact_speed, impact_angle` (degrees below the horizontal),
/// `ejecta, ejecta_mean_speed, rebound_speed` (empty when there is none) and
/// `complete` (1 when the whole ejection window was observed).
pub fn write_splash_csv(path: &Path, impacts: &[Impact]) -> Result<(), OutputError> {
    let mut w = create(path)?;
    let e = io_err(path);
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    writeln!(
        w,
        "time,particle,x,z,impact_speed,impact_angle,ejecta,ejecta_mean_speed,rebound_speed,complete"
    )
    .map_err(&e)?;
    for i in impacts {
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{}",
            i.time,
            i.particle,
            i.x,
            i.z,
            i.speed,
            i.angle,
            i.ejecta,
            opt(i.ejecta_mean_speed),
            opt(i.rebound_speed),
            u8::from(i.complete)
        )
        .map_err(&e)?;
    }
    w.flush().map_err(&e)
}

/// Writes particles as a legacy ASCII VTK poly-data file (points with
/// `radius`, `velocity` and an integer `status` per point) that ParaView
/// opens directly (use the "Point Gaussian" or glyph representation with the
/// radius array).
pub fn write_vtk(
    path: &Path,
    time: f64,
    position: &[DVec3],
    velocity: &[DVec3],
    radius: &[f64],
    status: &[u8],
) -> Result<(), OutputError> {
    let n = position.len();
    if velocity.len() != n || radius.len() != n || status.len() != n {
        return Err(OutputError::Shape {
            path: path.to_owned(),
            message: "position, velocity, radius and status differ in length".to_owned(),
        });
    }
    let mut w = create(path)?;
    let e = io_err(path);
    writeln!(w, "# vtk DataFile Version 3.0").map_err(&e)?;
    writeln!(w, "saltation particles at t = {time} s").map_err(&e)?;
    writeln!(w, "ASCII\nDATASET POLYDATA\nPOINTS {n} double").map_err(&e)?;
    for p in position {
        writeln!(w, "{} {} {}", p.x, p.y, p.z).map_err(&e)?;
    }
    writeln!(w, "VERTICES {n} {}", 2 * n).map_err(&e)?;
    for i in 0..n {
        writeln!(w, "1 {i}").map_err(&e)?;
    }
    writeln!(
        w,
        "POINT_DATA {n}\nSCALARS radius double 1\nLOOKUP_TABLE default"
    )
    .map_err(&e)?;
    for r in radius {
        writeln!(w, "{r}").map_err(&e)?;
    }
    writeln!(w, "SCALARS status int 1\nLOOKUP_TABLE default").map_err(&e)?;
    for s in status {
        writeln!(w, "{s}").map_err(&e)?;
    }
    writeln!(w, "VECTORS velocity double").map_err(&e)?;
    for v in velocity {
        writeln!(w, "{} {} {}", v.x, v.y, v.z).map_err(&e)?;
    }
    w.flush().map_err(&e)
}

/// A particle snapshot read back by [`read_vtk`].
#[derive(Debug, Clone, PartialEq)]
pub struct VtkSnapshot {
    /// Simulated time of the snapshot (s).
    pub time: f64,
    /// Centres (m).
    pub position: Vec<DVec3>,
    /// Velocities (m/s).
    pub velocity: Vec<DVec3>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Engine statuses (`saltation_dem::Status as u8`).
    pub status: Vec<u8>,
}

/// Reads a snapshot written by [`write_vtk`] (the `snapshots/` of a run),
/// with the bits it was written with (floats are written in their shortest
/// exact form). A file in another layout is an [`OutputError::Format`] that
/// names the line.
///
/// ```
/// use glam::DVec3;
/// use saltation::output::{read_vtk, write_vtk};
/// let path = std::env::temp_dir().join(format!("read_vtk_doc_{}.vtk", std::process::id()));
/// let (x, v) = ([DVec3::new(1e-3, 2e-4, 0.1)], [DVec3::new(0.5, -1.0 / 3.0, 0.0)]);
/// write_vtk(&path, 0.25, &x, &v, &[1e-4], &[1]).unwrap();
/// let s = read_vtk(&path).unwrap();
/// assert_eq!((s.time, s.position[0], s.velocity[0], s.status[0]), (0.25, x[0], v[0], 1));
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn read_vtk(path: &Path) -> Result<VtkSnapshot, OutputError> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    let mut r = VtkReader {
        path,
        lines: text.lines().collect(),
        at: 0,
    };
    r.exact("# vtk DataFile Version 3.0")?;
    let title = r.line("the title")?;
    let time = title
        .strip_prefix("saltation particles at t = ")
        .and_then(|t| t.strip_suffix(" s"))
        .and_then(|t| t.parse::<f64>().ok())
        .ok_or_else(|| r.bad("expected `saltation particles at t = T s`"))?;
    r.exact("ASCII")?;
    r.exact("DATASET POLYDATA")?;
    let points = r.line("POINTS")?;
    let n: usize = points
        .strip_prefix("POINTS ")
        .and_then(|p| p.strip_suffix(" double"))
        .and_then(|p| p.parse().ok())
        .ok_or_else(|| r.bad("expected `POINTS N double`"))?;
    let position = r.vectors(n, "a point")?;
    r.exact(&format!("VERTICES {n} {}", 2 * n))?;
    for _ in 0..n {
        r.line("a vertex")?;
    }
    r.exact(&format!("POINT_DATA {n}"))?;
    r.exact("SCALARS radius double 1")?;
    r.exact("LOOKUP_TABLE default")?;
    let radius = (0..n)
        .map(|_| r.number("a radius"))
        .collect::<Result<_, _>>()?;
    r.exact("SCALARS status int 1")?;
    r.exact("LOOKUP_TABLE default")?;
    let status = (0..n)
        .map(|_| {
            let l = r.line("a status")?;
            l.trim()
                .parse::<u8>()
                .map_err(|_| r.bad("expected a status (0–255)"))
        })
        .collect::<Result<_, _>>()?;
    r.exact("VECTORS velocity double")?;
    let velocity = r.vectors(n, "a velocity")?;
    Ok(VtkSnapshot {
        time,
        position,
        velocity,
        radius,
        status,
    })
}

/// The lines of a snapshot being read, and where [`read_vtk`] is.
struct VtkReader<'a> {
    path: &'a Path,
    lines: Vec<&'a str>,
    /// Lines read so far (the last one read is line `at`, 1-based).
    at: usize,
}

impl<'a> VtkReader<'a> {
    fn bad(&self, message: &str) -> OutputError {
        OutputError::Format {
            path: self.path.to_owned(),
            line: self.at.max(1),
            message: message.to_owned(),
        }
    }

    fn line(&mut self, what: &str) -> Result<&'a str, OutputError> {
        match self.lines.get(self.at) {
            Some(l) => {
                self.at += 1;
                Ok(l)
            }
            None => Err(self.bad(&format!("the file ends before {what}"))),
        }
    }

    fn exact(&mut self, want: &str) -> Result<(), OutputError> {
        if self.line(want)? == want {
            Ok(())
        } else {
            Err(self.bad(&format!("expected `{want}`")))
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, OutputError> {
        let l = self.line(what)?;
        l.trim()
            .parse()
            .map_err(|_| self.bad(&format!("expected {what}, a number")))
    }

    fn vectors(&mut self, n: usize, what: &str) -> Result<Vec<DVec3>, OutputError> {
        (0..n)
            .map(|_| {
                let l = self.line(what)?;
                let v: Result<Vec<f64>, _> = l.split_whitespace().map(str::parse).collect();
                match v.as_deref() {
                    Ok(&[x, y, z]) => Ok(DVec3::new(x, y, z)),
                    _ => Err(self.bad(&format!("expected {what}, three numbers"))),
                }
            })
            .collect()
    }
}

fn plot_err(path: &Path) -> impl Fn(String) -> OutputError + '_ {
    move |message| OutputError::Plot {
        path: path.to_owned(),
        message,
    }
}

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (lo - 1.0, hi + 1.0)
    }
}

/// Plots a time series (e.g. the flux) as an SVG line chart.
pub fn plot_series_svg(
    path: &Path,
    title: &str,
    y_label: &str,
    time: &[f64],
    values: &[f64],
) -> Result<(), OutputError> {
    let perr = plot_err(path);
    let root = SVGBackend::new(path, (900, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
    let (t0, t1) = padded(
        time.first().copied().unwrap_or(0.0),
        time.last().copied().unwrap_or(1.0),
    );
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = if lo.is_finite() {
        padded(lo, hi)
    } else {
        (0.0, 1.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(|e| perr(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_label)
        .draw()
        .map_err(|e| perr(e.to_string()))?;
    chart
        .draw_series(LineSeries::new(
            time.iter().copied().zip(values.iter().copied()),
            &BLUE,
        ))
        .map_err(|e| perr(e.to_string()))?;
    root.present().map_err(|e| perr(e.to_string()))
}

/// Empirical complementary CDF P(X ≥ x) of the positive values of a sample,
/// as sorted `(x, P)` pairs.
pub fn ccdf(sample: &[f64]) -> Vec<(f64, f64)> {
    let mut xs: Vec<f64> = sample
        .iter()
        .copied()
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    xs.sort_by(f64::total_cmp);
    let n = xs.len() as f64;
    xs.iter()
        .enumerate()
        .map(|(i, &x)| (x, (n - i as f64) / n))
        .collect()
}

/// A continuous power-law fit to draw over a CCDF: P(X ≥ x) ∝ x^(1 − α)
/// for x ≥ `xmin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CcdfFit {
    /// Lower bound of the power-law tail.
    pub xmin: f64,
    /// Density exponent α (CCDF slope 1 − α).
    pub alpha: f64,
}

/// Plots the CCDF of a sample on log–log axes as SVG, with an optional
/// power-law fit (anchored at the empirical CCDF value at `xmin`).
pub fn plot_ccdf_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    sample: &[f64],
    fit: Option<CcdfFit>,
) -> Result<(), OutputError> {
    plot_ccdf_and_survival_svg(path, title, x_label, sample, fit, None)
}

/// A log-axis tick value with at most three significant digits (a log
/// axis's ticks are products like 0.30000000000000004).
fn tick_label(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let decimals = (2 - v.log10().floor() as i32).max(0) as usize;
    let text = format!("{v:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

/// [`plot_ccdf_svg`], and where `survival` is given its Kaplan–Meier curve
/// in the same P(X ≥ x) convention (S just before each completed value),
/// as green steps labelled with its number of censored values, with the
/// power law fitted with the censored values (its `CcdfFit`) as a dashed
/// green line anchored on that curve at its xmin.
fn plot_ccdf_and_survival_svg(
    path: &Path,
    title: &str,
    x_label: &str,
    sample: &[f64],
    fit: Option<CcdfFit>,
    survival: Option<(&Survival, Option<CcdfFit>)>,
) -> Result<(), OutputError> {
    let (survival, censored_fit) = match survival {
        Some((s, f)) => (Some(s), f),
        None => (None, None),
    };
    let perr = plot_err(path);
    let points = ccdf(sample);
    // The Kaplan–Meier steps: level S(t_{j−1}) up to t_j, then down to
    // S(t_j) (which is P(W ≥ t) just before each step, as the dots are),
    // flat past the last completed wait to the longest censored one; only
    // the positive points a log–log chart can draw.
    let km: Vec<(f64, f64)> = survival.map_or(Vec::new(), |s| {
        let mut steps = Vec::with_capacity(2 * s.time.len() + 1);
        let mut level = 1.0;
        for (&t, &v) in s.time.iter().zip(&s.survival) {
            steps.extend([(t, level), (t, v)]);
            level = v;
        }
        if let Some(&last) = s.time.last() {
            let end = s.longest_censored.max(last);
            steps.push((end, level));
        }
        steps.retain(|p| p.0 > 0.0 && p.1 > 0.0);
        steps
    });
    let root = SVGBackend::new(path, (600, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
    let (xlo, xhi) = match (points.first(), points.last()) {
        (Some(a), Some(b)) if b.0 > a.0 => {
            (a.0 * 0.8, km.last().map_or(b.0, |k| k.0.max(b.0)) * 1.25)
        }
        (Some(a), _) => (a.0 * 0.5, a.0 * 2.0),
        _ => (1.0, 10.0),
    };
    let ylo = points
        .iter()
        .chain(&km)
        .map(|p| p.1)
        .filter(|&p| p > 0.0)
        .fold(f64::INFINITY, f64::min);
    let ylo = if ylo.is_finite() { ylo * 0.5 } else { 0.1 };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((xlo..xhi).log_scale(), (ylo..1.2).log_scale())
        .map_err(|e| perr(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("P(X ≥ x)")
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .draw()
        .map_err(|e| perr(e.to_string()))?;
    chart
        .draw_series(
            points
                .iter()
                .map(|&(x, p)| Circle::new((x, p), 3, BLUE.filled())),
        )
        .map_err(|e| perr(e.to_string()))?;
    let mut legend = false;
    if let Some(s) = survival.filter(|_| !km.is_empty()) {
        chart
            .draw_series(LineSeries::new(km.iter().copied(), GREEN.stroke_width(2)))
            .map_err(|e| perr(e.to_string()))?
            .label(format!("Kaplan–Meier ({} censored)", s.censored))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
        legend = true;
        if let Some(f) = censored_fit {
            // P(W ≥ xmin) on the Kaplan–Meier curve: S after the last step
            // below xmin.
            let below = s.time.partition_point(|&t| t < f.xmin);
            let anchor = if below == 0 {
                1.0
            } else {
                s.survival[below - 1]
            };
            let xmax = km.last().map_or(f.xmin, |p| p.0);
            if anchor > 0.0 && xmax > f.xmin {
                let line = (0..=50).map(|k| {
                    let x = f.xmin * (xmax / f.xmin).powf(k as f64 / 50.0);
                    (x, anchor * (x / f.xmin).powf(1.0 - f.alpha))
                });
                chart
                    .draw_series(DashedLineSeries::new(line, 6, 4, GREEN.stroke_width(2)))
                    .map_err(|e| perr(e.to_string()))?
                    .label(format!(
                        "with the censored: α = {:.2}, xmin = {:.3}",
                        f.alpha, f.xmin
                    ))
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
            }
        }
    }
    if let Some(f) = fit {
        legend = true;
        let anchor = points
            .iter()
            .find(|p| p.0 >= f.xmin)
            .map(|p| p.1)
            .unwrap_or(1.0);
        let xmax = points.last().map_or(f.xmin, |p| p.0);
        let line = (0..=50).map(|k| {
            let x = f.xmin * (xmax / f.xmin).powf(k as f64 / 50.0);
            (x, anchor * (x / f.xmin).powf(1.0 - f.alpha))
        });
        chart
            .draw_series(LineSeries::new(line, RED.stroke_width(2)))
            .map_err(|e| perr(e.to_string()))?
            .label(format!("α = {:.2}, xmin = {:.3}", f.alpha, f.xmin))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    }
    if legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE)
            .border_style(BLACK)
            .draw()
            .map_err(|e| perr(e.to_string()))?;
    }
    root.present().map_err(|e| perr(e.to_string()))
}

/// The CCDFs of burst sizes and waiting times as `burst_sizes.svg` and
/// `waiting_times.svg` in `dir`, each with its power-law fit where one can
/// be made ([`fit_power_law`](crate::fitting::fit_power_law): 10 values or
/// more); `size_label` names the size's unit. Where `censored_waits` (the
/// silences after each record's last burst,
/// `saltation_bursts::Detection::censored_quiet_times`) is not empty, the
/// waiting-time plot also draws the Kaplan–Meier curve of the completed
/// and censored waits together ([`waiting_survival_json`]) and the power
/// law fitted with them (`saltation_powerlaw::censored::fit_censored_scan`).
///
/// ```
/// let dir = std::env::temp_dir().join("saltation-doc-ccdfs");
/// std::fs::create_dir_all(&dir).unwrap();
/// let sizes: Vec<f64> = (1..=40).map(|k| 40.0 / k as f64).collect();
/// saltation::output::plot_burst_ccdfs(&dir, "size", &sizes, &[1.0, 2.0], &[5.0]).unwrap();
/// assert!(std::fs::read_to_string(dir.join("burst_sizes.svg")).unwrap().contains("α ="));
/// let waits = std::fs::read_to_string(dir.join("waiting_times.svg")).unwrap();
/// assert!(waits.contains("Kaplan–Meier (1 censored)"));
/// ```
pub fn plot_burst_ccdfs(
    dir: &Path,
    size_label: &str,
    sizes: &[f64],
    waiting_times: &[f64],
    censored_waits: &[f64],
) -> Result<(), OutputError> {
    let fit = crate::fitting::fit_power_law;
    plot_ccdf_svg(
        &dir.join("burst_sizes.svg"),
        "burst sizes",
        size_label,
        sizes,
        fit(sizes),
    )?;
    let survival = (!censored_waits.is_empty())
        .then(|| Survival::kaplan_meier(waiting_times, censored_waits).ok())
        .flatten();
    // The fit with the censored waits, as `saltation bursts --fit` makes it
    // (the plain fit's minimum tail).
    let min_tail = saltation_powerlaw::FitOptions::continuous().min_tail;
    let censored_fit = survival.as_ref().and_then(|_| {
        saltation_powerlaw::censored::fit_censored_scan(waiting_times, censored_waits, min_tail)
            .ok()
            .map(|f| CcdfFit {
                xmin: f.xmin,
                alpha: f.alpha,
            })
    });
    plot_ccdf_and_survival_svg(
        &dir.join("waiting_times.svg"),
        "waiting times",
        "waiting time (s)",
        waiting_times,
        fit(waiting_times),
        survival.as_ref().map(|s| (s, censored_fit)),
    )
}

/// The Kaplan–Meier estimate of the waiting-time distribution
/// (`saltation_powerlaw::survival`) from the completed waits and the censored
/// ones (the silences after each record's last burst), as the
/// `waiting_survival` key of `saltation bursts` and `saltation simulate`
/// writes it: `{"completed", "censored", "median", "time", "survival",
/// "std_error", "at_risk"}` (`survival[j]` = P(wait > `time[j]`), Greenwood
/// standard errors; `median` `null` when S never reaches ½), or `{"error":
/// why}` without any wait.
///
/// ```
/// let v = saltation::output::waiting_survival_json(&[1.0, 2.0, 4.0], &[3.0]);
/// assert_eq!((v["completed"].as_u64(), v["censored"].as_u64()), (Some(3), Some(1)));
/// assert_eq!(v["median"], 2.0);
/// assert_eq!(v["survival"][0], 0.75);
/// assert!(saltation::output::waiting_survival_json(&[], &[])["error"].is_string());
/// ```
pub fn waiting_survival_json(completed: &[f64], censored: &[f64]) -> serde_json::Value {
    match Survival::kaplan_meier(completed, censored) {
        Ok(s) => serde_json::json!({
            "completed": s.completed(),
            "censored": s.censored,
            "median": s.median(),
            "time": s.time,
            "survival": s.survival,
            "std_error": s.std_error,
            "at_risk": s.at_risk,
        }),
        Err(why) => serde_json::json!({ "error": why.to_string() }),
    }
}

/// The waits for people: how many completed and censored, the longest
/// censored, and the Kaplan–Meier median against the completed waits' own.
pub(crate) fn waits_text(completed: &[f64], censored: &[f64]) -> String {
    let Ok(s) = Survival::kaplan_meier(completed, censored) else {
        return "no wait".to_owned();
    };
    let median = |m: Option<f64>| m.map_or("not reached".to_owned(), |m| format!("{m:.3} s"));
    let plain = Survival::kaplan_meier(completed, &[])
        .ok()
        .and_then(|p| p.median());
    format!(
        "{} completed, {} censored (the silences after each record's last burst{}); \
         median {} with them (Kaplan–Meier), {} of the completed ones alone",
        s.completed(),
        s.censored,
        if s.censored > 0 {
            format!(", up to {:.3} s", s.longest_censored)
        } else {
            String::new()
        },
        median(s.median()),
        median(plain)
    )
}

/// A continuation probe's verdict as JSON: `same_bits` (true, false, or
/// null without a probe) and `probe_steps` (null without a probe), as in a
/// resumed run's metadata and `saltation simulate --json`.
///
/// ```
/// use saltation::sim::Continuation;
/// let v = saltation::output::continuation_json(Continuation::Same { steps: 1000 });
/// assert_eq!(v["same_bits"], true);
/// assert_eq!(v["probe_steps"], 1000);
/// assert!(saltation::output::continuation_json(Continuation::Unknown)["same_bits"].is_null());
/// ```
pub fn continuation_json(c: crate::sim::Continuation) -> serde_json::Value {
    serde_json::json!({"same_bits": c.same_bits(), "probe_steps": c.probe_steps()})
}

/// A continuation probe's verdict in words, for the text reports of
/// `saltation simulate --resume` and `saltation checkpoint`.
pub(crate) fn continuation_text(c: crate::sim::Continuation) -> String {
    use crate::sim::Continuation;
    match c {
        Continuation::Same { steps } => format!(
            "the writer's bits (this build stepped the saved state {steps} steps as it did)"
        ),
        Continuation::Differs { steps } => format!(
            "NOT the writer's bits: this build stepped the saved state {steps} steps to others \
             (another version, compiler or target); the same model, its own rounding"
        ),
        Continuation::Unknown => "not checked (the checkpoint has no continuation probe)".into(),
    }
}

/// A quiet-time exposure as the JSON object every output of ours prints
/// for it: `quiet_time` (s), `onsets` and `quiet_time_per_onset` (s, `null`
/// without an onset).
///
/// ```
/// use saltation::bursts::QuietExposure;
/// let q = QuietExposure { quiet_seconds: 6.0, onsets: 2 };
/// let v = saltation::output::exposure_json(&q);
/// assert_eq!(v["quiet_time_per_onset"], 3.0);
/// assert_eq!(v["onsets"], 2);
/// ```
pub fn exposure_json(q: &QuietExposure) -> serde_json::Value {
    serde_json::json!({
        "quiet_time": q.quiet_seconds,
        "onsets": q.onsets,
        "quiet_time_per_onset": q.mean_wait(),
    })
}

/// Laplace's trend test (`saltation_bursts::trend`) of the onsets after each
/// record's first burst, on the quiet-time clock, as the `onset_trend` key of
/// `saltation bursts` and `saltation simulate` writes it: `{"onsets",
/// "early", "z", "p_value", "fractions", "lewis_robinson"}`, or `{"error":
/// why}` when no onset follows a first burst. `waits` are the quiet times
/// between consecutive bursts (`Detection::quiet_times`), the waits of that
/// clock; `"lewis_robinson"` is the test's form whose null is any renewal
/// process, `{"waits", "cv", "z", "p_value"}`, or `{"error": why}` with
/// fewer than two waits.
///
/// ```
/// // onsets at 1 and 3 of 4 quiet seconds; waits 1 and 2
/// let v = saltation::output::trend_json(&[0.25, 0.75], &[1.0, 2.0]);
/// assert_eq!(v["onsets"], 2);
/// assert_eq!(v["lewis_robinson"]["waits"], 2);
/// assert!(v["lewis_robinson"]["cv"].as_f64().unwrap() > 0.4);
/// assert!(saltation::output::trend_json(&[], &[])["error"].is_string());
/// ```
pub fn trend_json(fractions: &[f64], waits: &[f64]) -> serde_json::Value {
    match saltation_bursts::trend::LaplaceTrend::of(fractions) {
        Ok(t) => serde_json::json!({
            "onsets": t.onsets,
            "early": t.early,
            "z": t.z,
            "p_value": t.p_value,
            "fractions": fractions,
            "lewis_robinson": match t.lewis_robinson(waits) {
                Ok(l) => serde_json::json!({
                    "waits": l.waits,
                    "cv": l.cv,
                    "z": l.z,
                    "p_value": l.p_value,
                }),
                Err(why) => serde_json::json!({ "error": why.to_string() }),
            },
        }),
        Err(why) => serde_json::json!({ "error": why.to_string() }),
    }
}

/// A p-value for people: two decimals, or two digits of mantissa below 0.01.
fn p_text(p: f64) -> String {
    if p >= 0.01 {
        format!("{p:.2}")
    } else {
        format!("{p:.1e}")
    }
}

/// The trend test in words, for the human summary (`waits` as in
/// [`trend_json`]).
pub(crate) fn trend_text(fractions: &[f64], waits: &[f64]) -> String {
    let Ok(t) = saltation_bursts::trend::LaplaceTrend::of(fractions) else {
        return "no onset after a first burst to test".to_owned();
    };
    let lr = t.lewis_robinson(waits).ok();
    let when = if t.z < 0.0 { "early" } else { "late" };
    let rate = if t.z < 0.0 { "falls" } else { "rises" };
    let reading = match (t.p_value < 0.05, lr.map(|l| l.p_value < 0.05)) {
        (false, _) => "no trend resolved".to_owned(),
        (true, Some(false)) => format!(
            "onsets come {when}, but no more than waits of this spread give by chance: \
             clustering, no trend resolved"
        ),
        (true, Some(true)) => format!(
            "onsets come {when}: a rate that {rate}, even for the spread of the completed waits \
             (Lewis–Robinson)"
        ),
        (true, None) => format!(
            "onsets come {when}: a rate that {rate}, or onsets that cluster (the null is Poisson)"
        ),
    };
    let lr_text = lr.map_or(String::new(), |l| {
        format!(
            "; waits' CV {:.2}, Lewis–Robinson Z = {:+.2}, p = {}",
            l.cv,
            l.z,
            p_text(l.p_value)
        )
    });
    format!(
        "{} onsets, {} in the first half; Z = {:+.2}, two-sided p = {}{lr_text}: {reading}",
        t.onsets,
        t.early,
        t.z,
        p_text(t.p_value)
    )
}

/// A quiet-time exposure for people, with `decimals` digits: "Q s over N
/// onsets (W s per onset)", or "Q s, no onset". The human summaries of
/// `saltation simulate` and `saltation bursts` print it.
pub(crate) fn exposure_text(q: &QuietExposure, decimals: usize) -> String {
    match q.mean_wait() {
        Some(w) => format!(
            "{:.decimals$} s over {} onsets ({w:.decimals$} s per onset)",
            q.quiet_seconds, q.onsets
        ),
        None => format!("{:.decimals$} s, no onset", q.quiet_seconds),
    }
}

/// Serializes a [`QuietExposure`] as [`exposure_json`] writes it.
pub(crate) fn serialize_exposure<S: serde::Serializer>(
    q: &QuietExposure,
    s: S,
) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&exposure_json(q), s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("saltation-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn a_snapshot_reads_back_with_its_bits_and_a_bad_one_names_its_line() {
        let path = tmp("round_trip.vtk");
        let x: Vec<DVec3> = (0..50)
            .map(|i| DVec3::new(1.0 / (i as f64 + 3.0), 1e-7 * i as f64, -0.1 / 7.0))
            .collect();
        let v: Vec<DVec3> = x.iter().map(|p| *p * -2.0 / 3.0).collect();
        let r: Vec<f64> = (0..50).map(|i| 1e-4 * (1.0 + i as f64 / 97.0)).collect();
        let st: Vec<u8> = (0..50).map(|i| (i % 3) as u8).collect();
        write_vtk(&path, 1.0 / 3.0, &x, &v, &r, &st).unwrap();
        let back = read_vtk(&path).unwrap();
        let bits = |a: &[DVec3]| {
            a.iter()
                .flat_map(|p| p.to_array().map(f64::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(back.time.to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(bits(&back.position), bits(&x));
        assert_eq!(bits(&back.velocity), bits(&v));
        assert_eq!(
            back.radius.iter().map(|r| r.to_bits()).collect::<Vec<_>>(),
            r.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(back.status, st);
        let text = std::fs::read_to_string(&path).unwrap();
        let line = |k: usize| text.lines().nth(k - 1).unwrap().to_owned();
        for (k, replacement, says) in [
            (
                1,
                "# vtk DataFile Version 2.0",
                "expected `# vtk DataFile Version 3.0`",
            ),
            (2, "particles", "saltation particles at t"),
            (8, "0.1 0.2", "three numbers"),
            (5 + 50 + 1 + 50 + 4, "x", "a radius, a number"),
        ] {
            let bad: String = text
                .lines()
                .enumerate()
                .map(|(i, l)| if i + 1 == k { replacement.to_owned() } else { l.to_owned() } + "\n")
                .collect();
            std::fs::write(&path, bad).unwrap();
            match read_vtk(&path) {
                Err(OutputError::Format {
                    line: at, message, ..
                }) => {
                    assert_eq!(at, k, "{message} (line {k} was `{}`)", line(k));
                    assert!(message.contains(says), "{message}");
                }
                other => panic!("line {k}: {other:?}"),
            }
        }
        std::fs::write(&path, &text[..text.len() / 2]).unwrap();
        assert!(matches!(read_vtk(&path), Err(OutputError::Format { .. })));
        assert!(matches!(
            read_vtk(&tmp("none.vtk")),
            Err(OutputError::Io { .. })
        ));
    }

    #[test]
    fn ccdf_starts_at_one_and_ignores_non_positive_values() {
        let c = ccdf(&[3.0, 1.0, 2.0, 0.0, -1.0, f64::NAN]);
        assert_eq!(c.len(), 3);
        assert_relative_eq!(c[0].0, 1.0);
        assert_relative_eq!(c[0].1, 1.0);
        assert_relative_eq!(c[2].1, 1.0 / 3.0);
    }

    #[test]
    fn vtk_file_lists_every_particle_with_its_arrays() {
        let p = tmp("snap.vtk");
        let pos = [DVec3::new(0.0, 1.0, 2.0), DVec3::new(3.0, 4.0, 5.0)];
        let vel = [DVec3::X, DVec3::Y];
        write_vtk(&p, 0.5, &pos, &vel, &[1e-4, 2e-4], &[0, 1]).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("POINTS 2 double"));
        assert!(text.contains("SCALARS radius double 1"));
        assert!(text.contains("VECTORS velocity double"));
        assert!(write_vtk(&p, 0.5, &pos, &vel, &[1e-4], &[0, 1]).is_err());
    }

    #[test]
    fn plots_are_written_as_svg() {
        let p = tmp("flux.svg");
        plot_series_svg(&p, "flux", "q", &[0.0, 1.0, 2.0], &[0.0, 1.0, 0.5]).unwrap();
        assert!(std::fs::read_to_string(&p).unwrap().contains("<svg"));
        let p = tmp("ccdf.svg");
        let sample: Vec<f64> = (1..100).map(|k| 1.0 / (k as f64 / 100.0)).collect();
        plot_ccdf_svg(
            &p,
            "sizes",
            "size",
            &sample,
            Some(CcdfFit {
                xmin: 1.5,
                alpha: 2.0,
            }),
        )
        .unwrap();
        assert!(std::fs::read_to_string(&p).unwrap().contains("<svg"));
    }

    #[test]
    fn unwritable_path_names_the_file() {
        let bad = Path::new("/nonexistent-dir-saltation/x.csv");
        let e = write_columns_csv(bad, &["a"], &[&[1.0]]).unwrap_err();
        assert!(e.to_string().contains("nonexistent-dir-saltation"));
    }
}
