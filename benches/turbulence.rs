//! Tracer stepping throughput of `saltation-turbulence` (exact scheme), with an
//! Euler–Maruyama step of the same model as the speed reference.
//!
//! `cargo bench -p saltation-benches --bench turbulence`
//!
//! Throughput is in three-component tracer steps; the single-core groups run
//! in a one-thread rayon pool.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use saltation_turbulence::{Closure, ModelInputs, TracerBatch, TracerModel, tracer_rng};

const N: usize = 8192;

fn model() -> TracerModel {
    ModelInputs::new(0.05 / 1.174, 1.5e-5, Closure::ReLambda(970.0))
        .build()
        .expect("valid inputs")
}

/// Euler–Maruyama step of the same model (variant A, Itô form of the
/// well-mixed term), for speed comparison only: it is unstable for h ≳ 2t.
#[allow(clippy::too_many_arguments)]
fn em_step<R: Rng + ?Sized>(
    m: &TracerModel,
    h: f64,
    u: &mut [f64; 3],
    a: &mut [f64; 3],
    chi: &mut f64,
    rng: &mut R,
) {
    let s = m.sawford_at(0, *chi);
    let (p, q) = (1.0 / s.big_t(), 1.0 / s.small_t());
    let b = s.noise_intensity().sqrt() * h.sqrt();
    for c in 0..3 {
        let z: f64 = StandardNormal.sample(rng);
        let (uc, ac) = (u[c], a[c]);
        u[c] = uc + ac * h;
        a[c] = ac - ((p + q) * ac + p * q * uc) * h + b * z;
    }
    let s2 = m.sigma_chi2();
    let tc = m.chi_time();
    let xi: f64 = StandardNormal.sample(rng);
    let dchi = -(*chi - m.chi_mean()) * h / tc + (2.0 * s2 / tc * h).sqrt() * xi;
    let f = 1.0 + 0.75 * dchi + 0.5625 * s2 / tc * h;
    for ac in a.iter_mut() {
        *ac *= f;
    }
    *chi += dchi;
}

fn bench(c: &mut Criterion) {
    let m = model();
    let t = m.sawford_at(0, m.chi_mean()).small_t();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut g = c.benchmark_group("turbulence_single_core");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(N as u64));
    for (name, h) in [
        ("exact_dem_step_1e-6s", 1e-6),
        ("exact_h_1e-3t", 1e-3 * t),
        ("exact_h_0.1t", 0.1 * t),
        ("exact_h_0.5t", 0.5 * t),
        ("exact_h_2t", 2.0 * t),
    ] {
        let mut b = TracerBatch::new(m, N, 1);
        g.bench_function(name, |bch| {
            bch.iter(|| one.install(|| b.step(black_box(h)).expect("step")))
        });
    }
    let mut b = TracerBatch::new(m, N, 1);
    let idx: Vec<usize> = (0..N).step_by(4).collect();
    g.throughput(Throughput::Elements(idx.len() as u64));
    g.bench_function("exact_dem_step_quarter_subset", |bch| {
        bch.iter(|| one.install(|| b.step_indices(black_box(1e-6), &idx).expect("step")))
    });
    g.throughput(Throughput::Elements(N as u64));
    let mut states: Vec<_> = (0..N as u64)
        .map(|i| {
            let mut r = tracer_rng(1, i);
            (m.stationary_state(&mut r), r)
        })
        .collect();
    g.bench_function("euler_maruyama_dem_step_1e-6s", |bch| {
        bch.iter(|| {
            for (s, r) in states.iter_mut() {
                em_step(&m, black_box(1e-6), &mut s.u, &mut s.a, &mut s.chi, r);
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("turbulence_all_cores");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(8 * N as u64));
    let mut b = TracerBatch::new(m, 8 * N, 1);
    g.bench_function("exact_dem_step_1e-6s", |bch| {
        bch.iter(|| b.step(black_box(1e-6)).expect("step"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
