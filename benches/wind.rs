//! saltation-wind: profile update on the paper grid (1 400 cells) and wind lookup + drag for
//! 10⁵ grains. Run: `cargo bench -p saltation-benches --bench wind`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_wind::{
    BedRule, Cheng, Dallavalle, DragLaw, Lift, SchillerNaumann, WindConfig, WindProfile,
};

const D: f64 = 200e-6;
const GRAINS: usize = 100_000;

fn paper_wind() -> WindProfile {
    let mut cfg = WindConfig::new(0.1785 * 1.5, D, 700.0 * D, 50.0 * D * 7.5 * D).unwrap();
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    WindProfile::new(cfg).unwrap()
}

/// Heights of a saltation layer (exponential, decay 10 D, above 12 D) and grain velocities.
fn grains() -> (Vec<f64>, Vec<[f64; 3]>) {
    let mut rng = Pcg64::seed_from_u64(1);
    let ys = (0..GRAINS)
        .map(|_| 12.0 * D + 10.0 * D * -(1.0 - rng.random::<f64>()).ln())
        .collect();
    let vs = (0..GRAINS)
        .map(|_| {
            [
                2.0 * rng.random::<f64>(),
                rng.random::<f64>() - 0.5,
                0.1 * (rng.random::<f64>() - 0.5),
            ]
        })
        .collect();
    (ys, vs)
}

fn drag_loop<L: DragLaw>(wind: &WindProfile, law: &L, ys: &[f64], vs: &[[f64; 3]]) -> f64 {
    let mut s = 0.0;
    for (&y, &v) in ys.iter().zip(vs) {
        let f = wind.fluid_force(law, Lift::Off, y, D, v, [0.0; 3]);
        s += f[0] + f[1];
    }
    s
}

fn bench(c: &mut Criterion) {
    let mut wind = paper_wind();
    let (ys, vs) = grains();

    let mut g = c.benchmark_group("wind_grains_1e5");
    g.measurement_time(Duration::from_secs(3))
        .sample_size(20)
        .throughput(Throughput::Elements(GRAINS as u64));
    // references: the libm calls the lookup (ln) and the Cheng law (cbrt) cannot avoid
    g.bench_function("baseline_ln", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &y in &ys {
                s += black_box(y).ln();
            }
            s
        })
    });
    g.bench_function("baseline_cbrt", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &y in &ys {
                s += black_box(y).cbrt();
            }
            s
        })
    });
    g.bench_function("lookup", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &y in &ys {
                s += wind.speed_at(black_box(y));
            }
            s
        })
    });
    g.bench_function("lookup_drag_cheng", |b| {
        b.iter(|| drag_loop(&wind, &Cheng, black_box(&ys), &vs))
    });
    g.bench_function("lookup_drag_schiller_naumann", |b| {
        b.iter(|| drag_loop(&wind, &SchillerNaumann, black_box(&ys), &vs))
    });
    g.bench_function("lookup_drag_dallavalle", |b| {
        b.iter(|| drag_loop(&wind, &Dallavalle::NATURAL_SAND, black_box(&ys), &vs))
    });
    g.bench_function("lookup_drag_cheng_lift", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for (&y, &v) in ys.iter().zip(&vs) {
                let f = wind.fluid_force(&Cheng, Lift::COMSALT, black_box(y), D, v, [0.0; 3]);
                s += f[0] + f[1];
            }
            s
        })
    });
    let mut bins = wind.new_stress_bins();
    g.bench_function("lookup_drag_cheng_bin", |b| {
        b.iter(|| {
            bins.clear();
            for (&y, &v) in ys.iter().zip(&vs) {
                let f = wind.fluid_force(&Cheng, Lift::Off, black_box(y), D, v, [0.0; 3]);
                bins.add(y, f[0]).unwrap();
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("wind_profile_1400_cells");
    g.measurement_time(Duration::from_secs(3)).sample_size(20);
    let mut step = wind.new_stress_bins();
    for (&y, &v) in ys.iter().zip(&vs).take(2000) {
        let f = wind.fluid_force(&Cheng, Lift::Off, y, D, v, [0.0; 3]);
        step.add(y, 1e-3 * f[0]).unwrap();
    }
    g.bench_function("record_step", |b| {
        b.iter(|| wind.record_step(black_box(&step)).unwrap())
    });
    g.bench_function("record_step_and_update", |b| {
        b.iter(|| {
            wind.record_step(black_box(&step)).unwrap();
            wind.update(None).unwrap()
        })
    });
    // solid-fraction bed height from a 4 800-grain bed (the paper scene), binned exactly
    let mut cfg = *wind.config();
    cfg.bed = BedRule::SolidFraction {
        fraction: 0.5,
        bulk_window: 2.0 * D,
    };
    let mut wind_sf = WindProfile::new(cfg).unwrap();
    let mut solid = wind_sf.new_solid_bins();
    let mut rng = Pcg64::seed_from_u64(2);
    let bed: Vec<f64> = (0..4800)
        .map(|_| 0.5 * D + 11.5 * D * rng.random::<f64>())
        .collect();
    g.bench_function("bin_4800_spheres_and_update", |b| {
        b.iter(|| {
            solid.clear();
            for &y in &bed {
                solid.add_sphere(y, 0.5 * D).unwrap();
            }
            wind_sf.record_step(black_box(&step)).unwrap();
            wind_sf.update(Some(&solid)).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
