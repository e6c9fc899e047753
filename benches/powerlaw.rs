//! saltation-powerlaw: full fits with the exhaustive xmin scan, the bootstrap, and the
//! censored fit's xmin scan.
//!
//! `cargo bench -p saltation-benches --bench powerlaw`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use saltation_powerlaw::{
    BootstrapOptions, FitOptions, Fitter, Law, PowerLaw, bootstrap_p, fit, stream,
};

fn sample(law: Law, alpha: f64, n: usize, seed: u64) -> Vec<f64> {
    let dist = PowerLaw::new(law, alpha, 1.0, None).expect("valid law");
    let mut rng = stream(seed, 0);
    (0..n).map(|_| dist.sample(&mut rng)).collect()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("powerlaw");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    for n in [1_000usize, 10_000, 100_000] {
        let xs = sample(Law::Continuous, 2.5, n, 20090661);
        let mut fitter = Fitter::new();
        let opts = FitOptions::continuous();
        g.bench_function(format!("fit_continuous_exhaustive_n{n}"), |b| {
            b.iter(|| fitter.fit(black_box(&xs), &opts).expect("fit"))
        });
    }
    let xs = sample(Law::Discrete, 2.5, 10_000, 7);
    let mut fitter = Fitter::new();
    let opts = FitOptions::discrete();
    g.bench_function("fit_discrete_exhaustive_n10000", |b| {
        b.iter(|| fitter.fit(black_box(&xs), &opts).expect("fit"))
    });
    let xs = sample(Law::Continuous, 2.5, 1_000, 3);
    let opts = FitOptions::continuous();
    let f = fit(&xs, &opts).expect("fit");
    g.bench_function("bootstrap_100_reps_n1000", |b| {
        b.iter(|| {
            bootstrap_p(
                black_box(&xs),
                &f,
                &opts,
                &BootstrapOptions { reps: 100, seed: 1 },
            )
            .expect("boot")
        })
    });
    // The censored fit's xmin scan: 2 000 values, one in ten censored at a
    // uniform fraction of its value.
    let xs = sample(Law::Continuous, 2.0, 2_000, 5);
    let (mut seen, mut cut) = (Vec::new(), Vec::new());
    for (i, &x) in xs.iter().enumerate() {
        if i % 10 == 0 {
            cut.push(x * (0.1 + 0.9 * ((i * 7919) % 1000) as f64 / 1000.0));
        } else {
            seen.push(x);
        }
    }
    g.bench_function("fit_censored_scan_n2000", |b| {
        b.iter(|| {
            saltation_powerlaw::censored::fit_censored_scan(black_box(&seen), &cut, 50)
                .expect("censored fit")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
