//! Per-grain cost of the wind lookup, the drag laws and the stress binning, and the cost of one
//! profile update on the paper grid, as the **minimum** over repetitions (robust on a loaded
//! machine, unlike a mean), side by side with a bare `f64::ln` loop over the same grains.
//!
//! Run: `cargo run --release -p saltation-wind --example wind_cost`
//! (the criterion bench `cargo bench -p saltation-benches --bench wind` measures the same
//! loops with means and confidence intervals).

use std::hint::black_box;
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_wind::{
    BedRule, Cheng, Dallavalle, DragLaw, Lift, SchillerNaumann, WindConfig, WindProfile,
};

const D: f64 = 200e-6;
const N: usize = 100_000;

fn min_ns_per_grain(reps: usize, mut f: impl FnMut() -> f64) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..reps {
        let t = Instant::now();
        black_box(f());
        best = best.min(t.elapsed().as_nanos() as f64 / N as f64);
    }
    best
}

fn drag_sum<L: DragLaw>(w: &WindProfile, law: &L, lift: Lift, ys: &[f64], vs: &[[f64; 3]]) -> f64 {
    let mut s = 0.0;
    for (&y, &v) in ys.iter().zip(vs) {
        let f = w.fluid_force(law, lift, black_box(y), D, v, [0.0; 3]);
        s += f[0] + f[1];
    }
    s
}

fn main() {
    let mut cfg = WindConfig::new(0.1785 * 1.5, D, 700.0 * D, 50.0 * D * 7.5 * D).unwrap();
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    let mut wind = WindProfile::new(cfg).unwrap();
    let mut rng = Pcg64::seed_from_u64(1);
    let ys: Vec<f64> = (0..N)
        .map(|_| 12.0 * D + 10.0 * D * -(1.0 - rng.random::<f64>()).ln())
        .collect();
    let vs: Vec<[f64; 3]> = (0..N)
        .map(|_| {
            [
                2.0 * rng.random::<f64>(),
                rng.random::<f64>() - 0.5,
                0.1 * (rng.random::<f64>() - 0.5),
            ]
        })
        .collect();
    let reps = 40;
    let ln = min_ns_per_grain(reps, || ys.iter().map(|&y| black_box(y).ln()).sum());
    let lookup = min_ns_per_grain(reps, || {
        ys.iter().map(|&y| wind.speed_at(black_box(y))).sum()
    });
    let cheng = min_ns_per_grain(reps, || drag_sum(&wind, &Cheng, Lift::Off, &ys, &vs));
    let sn = min_ns_per_grain(reps, || {
        drag_sum(&wind, &SchillerNaumann, Lift::Off, &ys, &vs)
    });
    let dv = min_ns_per_grain(reps, || {
        drag_sum(&wind, &Dallavalle::NATURAL_SAND, Lift::Off, &ys, &vs)
    });
    let lift = min_ns_per_grain(reps, || drag_sum(&wind, &Cheng, Lift::COMSALT, &ys, &vs));
    let mut bins = wind.new_stress_bins();
    let binned = min_ns_per_grain(reps, || {
        bins.clear();
        for (&y, &v) in ys.iter().zip(&vs) {
            let f = wind.fluid_force(&Cheng, Lift::Off, black_box(y), D, v, [0.0; 3]);
            bins.add(y, f[0]).unwrap();
        }
        0.0
    });
    let mut step = wind.new_stress_bins();
    for (&y, &v) in ys.iter().zip(&vs).take(2000) {
        let f = wind.fluid_force(&Cheng, Lift::Off, y, D, v, [0.0; 3]);
        step.add(y, 1e-3 * f[0]).unwrap();
    }
    let mut update_us = f64::MAX;
    for _ in 0..200 {
        let t = Instant::now();
        wind.record_step(&step).unwrap();
        black_box(wind.update(None).unwrap());
        update_us = update_us.min(t.elapsed().as_nanos() as f64 * 1e-3);
    }
    eprintln!("minimum over {reps} repetitions of {N} grains (ns per grain):");
    eprintln!("  bare f64::ln              {ln:7.1}");
    eprintln!(
        "  wind lookup u(y)          {lookup:7.1}   ({:.2}× ln)",
        lookup / ln
    );
    eprintln!("  lookup + Cheng drag       {cheng:7.1}");
    eprintln!("  lookup + Schiller–Naumann {sn:7.1}");
    eprintln!("  lookup + Dallavalle       {dv:7.1}");
    eprintln!("  lookup + Cheng + lift     {lift:7.1}");
    eprintln!("  lookup + Cheng + binning  {binned:7.1}");
    eprintln!("profile update, 1 400 cells (min of 200): {update_us:.1} µs");
}
