//! Stress-balance error of the wind feedback against its two knobs, the window length Nw and
//! the relaxation factor α, under a synthetic, time-varying grain load; writes the section
//! `## Wind feedback window and relaxation` of `docs/speed-vs-error.md`.
//!
//! Run: `cargo run --release -p saltation-wind --example feedback_knobs`
//! (`-- --quick` for a shorter run; `-- --stdout` to print the section instead of writing it).
//!
//! The load: 40 grains per DEM step (dt = 1e-6 s) at heights drawn from an exponential
//! saltation layer (decay 8 D above h0 = 12 D), each moving at 40 % of the local wind with a
//! random tracer velocity, their drag scaled so that the layer carries about half of τ, and
//! the number of loaded grains modulated by 1 + 0.5 sin(2π t / 10 ms) (bursts).
//! u* = 2 × 0.1785 m/s, D = 200 µm, the paper grid (1 400 cells of D/2).
//!
//! Errors (relative to τ, worst height in the layer):
//! * mean: |⟨τa⟩ + ⟨τg⟩ − τ| of the time averages after the transient (the N4 criterion);
//! * tracking: rms over time of |τa(t) + τg(t) − τ|, with τg(t) the stress the grains exerted
//!   over each 100-step (0.1 ms) interval and τa(t) the air stress of the profile they felt
//!   meanwhile — it sees both the noise of short windows and the lag of slow relaxation.

use std::fmt::Write as _;
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_wind::{BedRule, Cheng, Lift, WindConfig, WindProfile, drag_force};

const D: f64 = 200e-6;
const DT: f64 = 1e-6;
const REF: usize = 100;

struct Outcome {
    mean_err: f64,
    track_err: f64,
}

/// Wind cost per DEM step, as (grain work per step, one update), each the minimum over
/// repetitions so that the shared machine's noise does not decide the table.
fn costs() -> (f64, f64) {
    let mut cfg = WindConfig::new(2.0 * 0.1785, D, 700.0 * D, 50.0 * D * 7.5 * D).unwrap();
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    cfg.window_steps = u32::MAX;
    let mut wind = WindProfile::new(cfg).unwrap();
    let mut rng = Pcg64::seed_from_u64(1);
    let ys: Vec<f64> = (0..40)
        .map(|_| 12.5 * D + 8.0 * D * -(1.0 - rng.random::<f64>()).ln())
        .collect();
    let mut bins = wind.new_stress_bins();
    let (mut step_ns, mut update_ns) = (f64::MAX, f64::MAX);
    for _ in 0..30 {
        let t0 = Instant::now();
        for _ in 0..1000 {
            bins.clear();
            for &y in &ys {
                let u = wind.speed_at(y);
                let f = wind.fluid_force(&Cheng, Lift::Off, y, D, [0.4 * u, 0.0, 0.0], [0.0; 3]);
                bins.add(y, f[0]).unwrap();
            }
            wind.record_step(&bins).unwrap();
        }
        step_ns = step_ns.min(t0.elapsed().as_nanos() as f64 / 1000.0);
        let t0 = Instant::now();
        for _ in 0..100 {
            wind.record_step(&bins).unwrap();
            wind.update(None).unwrap();
        }
        update_ns = update_ns.min(t0.elapsed().as_nanos() as f64 / 100.0);
    }
    (step_ns, update_ns)
}

fn run(window: u32, alpha: f64, steps: usize) -> Outcome {
    let u_star = 2.0 * 0.1785;
    let h0 = 12.0 * D;
    let mut cfg = WindConfig::new(u_star, D, 700.0 * D, 50.0 * D * 7.5 * D).unwrap();
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = h0;
    cfg.window_steps = window;
    cfg.relaxation = alpha;
    let mut wind = WindProfile::new(cfg).unwrap();
    let tau = wind.shear_stress();
    let n = cfg.grid.cells();
    let grains = 40usize;
    let scale = 0.5 * tau * cfg.footprint_area
        / (grains as f64 * drag_force(&Cheng, &cfg.air, D, [1.5, 0.0, 0.0])[0]);
    let mut rng = Pcg64::seed_from_u64(42);
    let mut bins = wind.new_stress_bins();
    let mut reference = wind.new_stress_bins();
    let mut ta_ref = vec![0.0; n];
    let (mut sum_ta, mut sum_tg) = (vec![0.0; n], vec![0.0; n]);
    let (mut samples, mut track_sq) = (0usize, 0.0);
    let transient = steps / 5;
    // only cells inside the loaded layer are scored
    let top_cell = cfg.grid.cell_of(h0 + 60.0 * D).unwrap();
    let first_cell = cfg.grid.cell_of(h0 + D / 30.0).unwrap() + 1;
    for step in 0..steps {
        let t = step as f64 * DT;
        let load = 1.0 + 0.5 * (2.0 * std::f64::consts::PI * t / 0.01).sin();
        let k = (grains as f64 * load).round() as usize;
        let draws: Vec<(f64, f64)> = (0..k)
            .map(|_| {
                let y = h0 + 0.5 * D + 8.0 * D * -(1.0 - rng.random::<f64>()).ln();
                (y.min(h0 + 59.5 * D), rng.random::<f64>() - 0.5)
            })
            .collect();
        bins.clear();
        for &(y, r) in &draws {
            let u = wind.speed_at(y);
            let f = wind.fluid_force(
                &Cheng,
                Lift::Off,
                y,
                D,
                [0.4 * u, 0.0, 0.0],
                [0.3 * u_star * r, 0.0, 0.0],
            );
            bins.add(y, scale * f[0]).unwrap();
        }
        if wind.record_step(&bins).unwrap() {
            wind.update(None).unwrap();
        }
        // the reference interval: grain stress exerted and air stress felt over 100 steps
        reference.merge(&bins).unwrap();
        for (kc, ta) in ta_ref.iter_mut().enumerate() {
            *ta += wind.air_stress(kc);
        }
        if (step + 1) % REF == 0 {
            if step >= transient {
                let mut above = 0.0;
                let mut worst = 0.0_f64;
                let mut tg_faces = vec![0.0; top_cell + 2];
                for kc in (0..=top_cell + 1).rev() {
                    above += reference.cell_force(kc);
                    tg_faces[kc] = above / (cfg.footprint_area * REF as f64);
                }
                above = reference.cell_force(n)
                    + (top_cell + 2..n)
                        .map(|c| reference.cell_force(c))
                        .sum::<f64>();
                for kc in (0..=top_cell + 1).rev() {
                    tg_faces[kc] += above / (cfg.footprint_area * REF as f64);
                }
                for kc in first_cell..=top_cell {
                    let tg = 0.5 * (tg_faces[kc] + tg_faces[kc + 1]);
                    let ta = ta_ref[kc] / REF as f64;
                    worst = worst.max(((ta + tg) / tau - 1.0).abs());
                    sum_ta[kc] += ta;
                    sum_tg[kc] += tg;
                }
                track_sq += worst * worst;
                samples += 1;
            }
            reference.clear();
            ta_ref.fill(0.0);
        }
    }
    let m = samples as f64;
    let mean_err = (first_cell..=top_cell)
        .map(|kc| ((sum_ta[kc] + sum_tg[kc]) / (m * tau) - 1.0).abs())
        .fold(0.0, f64::max);
    Outcome {
        mean_err,
        track_err: (track_sq / m).sqrt(),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let to_stdout = args.iter().any(|a| a == "--stdout");
    let steps = if quick { 20_000 } else { 100_000 };
    let windows = [1u32, 10, 100, 1000];
    let alphas = [0.01, 0.03, 0.1, 0.3, 1.0];
    let (step_ns, update_ns) = costs();
    eprintln!("grain work {step_ns:.0} ns/step, update {update_ns:.0} ns");
    let cost = |w: u32| step_ns + update_ns / f64::from(w);
    let mut rows = vec![];
    for &w in &windows {
        for &a in &alphas {
            let o = run(w, a, steps);
            eprintln!(
                "Nw {w:5} α {a:5}: mean {:.4} tracking {:.4}",
                o.mean_err, o.track_err
            );
            rows.push((w, a, o));
        }
    }
    let mut md = String::new();
    writeln!(md, "## Wind feedback window and relaxation\n").unwrap();
    writeln!(
        md,
        "Generated by `cargo run --release -p saltation-wind --example feedback_knobs` \
         ({} DEM steps of 1e-6 s per cell of the table; the first fifth discarded). Load: 40 \
         grains per step in an exponential saltation layer (decay 8 D over h0 = 12 D), moving at \
         40 % of the local wind with random tracer velocities, drag scaled to carry ≈ τ/2, the \
         grain count modulated by 1 + 0.5 sin(2π t / 10 ms); u* = 0.357 m/s, D = 200 µm, \
         1 400 cells of D/2. Errors are relative to τ, at the worst height of the layer:\n",
        steps
    )
    .unwrap();
    writeln!(
        md,
        "* **mean**: |⟨τa⟩ + ⟨τg⟩ − τ| of the time averages (criterion N4, target < 2 %);\n\
         * **tracking**: rms over time of |τa + τg − τ| over 0.1 ms intervals — τg exerted by the \
         grains in the interval, τa of the profile they felt. It grows with the noise of short \
         windows with α near 1 and with the lag of long memories (memory ≈ Nw·dt/α);\n\
         * **cost**: wind work per DEM step = grain work (40 lookups + Cheng drags + binning + \
         record_step: {:.2} µs) + one update ({:.1} µs for 1 400 cells) / Nw; both are minima \
         over 30 repetitions on the shared 2-core machine.\n",
        step_ns * 1e-3,
        update_ns * 1e-3
    )
    .unwrap();
    writeln!(
        md,
        "| Nw | α | memory Nw·dt/α (ms) | mean error | tracking error | cost (µs/step) |"
    )
    .unwrap();
    writeln!(md, "|---:|---:|---:|---:|---:|---:|").unwrap();
    for (w, a, o) in &rows {
        let default = if *w == 100 && (*a - 0.1).abs() < 1e-12 {
            " **(default)**"
        } else {
            ""
        };
        writeln!(
            md,
            "| {w}{default} | {a} | {:.2} | {:.2} % | {:.2} % | {:.2} |",
            f64::from(*w) * DT / a * 1e3,
            100.0 * o.mean_err,
            100.0 * o.track_err,
            cost(*w) * 1e-3
        )
        .unwrap();
    }
    let find = |w: u32, a: f64| {
        rows.iter()
            .find(|(rw, ra, _)| *rw == w && (*ra - a).abs() < 1e-12)
            .map(|(_, _, o)| o)
            .unwrap()
    };
    let def = find(100, 0.1);
    writeln!(
        md,
        "\n**Why the default is Nw = 100, α = 0.1.** Re-solving every step (Nw = 1, the \
         lineage's scheme) costs {:.1}× the default's wind work per step here for a gain that \
         only shows against a load modulated every 10 ms; the default keeps the time-averaged \
         balance at {:.2} % (inside the 2 % of N4) with a memory of 1 ms, 50× shorter than the \
         air's own response time near the top of the layer (y/u* ≈ 0.05 s), so the physical \
         lag of the wind, not the numerical one, dominates. α = 1 (no relaxation) rings at \
         Nw ≤ 100: the strong negative feedback of the grain drag on the wind makes the \
         undamped iteration oscillate, and the clamp u ≥ 0 biases the mean by several per \
         cent; at Nw = 1000 its mean is right but it tracks the load poorly. Memories of 10 ms \
         or more (α = 0.01 at Nw ≥ 100, α ≤ 0.1 at Nw = 1000) lag the load. For faster \
         bursts, lower Nw (to 10) rather than raise α.\n",
        cost(1) / cost(100),
        100.0 * def.mean_err
    )
    .unwrap();
    if to_stdout {
        let mut out = std::io::stdout().lock();
        std::io::Write::write_all(&mut out, md.as_bytes()).unwrap();
        return;
    }
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/speed-vs-error.md");
    let old = std::fs::read_to_string(&path).unwrap_or_else(|_| {
        "# Speed against error\n\nEvery speed knob of the workspace, measured as speed against \
         error. Each section is generated by the example it names.\n\n"
            .to_string()
    });
    let heading = "## Wind feedback window and relaxation";
    let new = match old.find(heading) {
        Some(start) => {
            let rest = &old[start + heading.len()..];
            let end = rest
                .find("\n## ")
                .map_or(old.len(), |e| start + heading.len() + e + 1);
            format!("{}{}{}", &old[..start], md, &old[end..])
        }
        None => format!(
            "{}{}{}",
            old,
            if old.ends_with("\n\n") { "" } else { "\n" },
            md
        ),
    };
    std::fs::write(&path, new).unwrap();
    eprintln!("wrote {}", path.display());
}
