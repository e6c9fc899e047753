//! saltation-dem: broad phases (cell list vs parry BVH) on the settled 20 000-grain bed and
//! on a dilute tall scene, and one full DEM step on the bed.
//!
//! `cargo bench -p saltation-benches --bench dem`

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_dem::{
    BedFile, BroadPhase, BroadPhaseKind, CellList, Gravity, LinearSpringDashpot, ParryBvh,
    Particles, SimBox, SimConfig, Simulation,
};

const D: f64 = 2e-4;

fn bed() -> (Vec<DVec3>, Vec<f64>, SimBox) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/bed20k.csv");
    let bed = BedFile::read_path(path).expect("bed20k.csv");
    let r: Vec<f64> = bed.diameters.iter().map(|d| 0.5 * d).collect();
    let b = SimBox::new(bed.lx.unwrap(), 20.0 * D, bed.lz.unwrap()).unwrap();
    (bed.positions, r, b)
}

fn dilute() -> (Vec<DVec3>, Vec<f64>, SimBox) {
    let mut rng = Pcg64::seed_from_u64(3);
    let b = SimBox::new(50.0 * D, 700.0 * D, 8.0 * D).unwrap();
    let x = (0..5000)
        .map(|_| {
            DVec3::new(
                rng.random_range(0.0..b.lx()),
                rng.random_range(0.0..400.0 * D),
                rng.random_range(0.0..b.lz()),
            )
        })
        .collect();
    let r = (0..5000)
        .map(|_| 0.5 * D * rng.random_range(0.8..1.2))
        .collect();
    (x, r, b)
}

fn broad_phases(c: &mut Criterion) {
    let mut g = c.benchmark_group("dem_broad_phase");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    for (name, (x, r, b)) in [("bed20k", bed()), ("dilute5k", dilute())] {
        let mut pairs = Vec::new();
        let mut cl = CellList::new();
        g.bench_function(format!("cell_list/{name}"), |bch| {
            bch.iter(|| {
                cl.find_pairs(&x, &r, &b, 0.1 * D, &mut pairs);
                black_box(pairs.len())
            })
        });
        let mut bvh = ParryBvh::new();
        g.bench_function(format!("parry_bvh/{name}"), |bch| {
            bch.iter(|| {
                bvh.find_pairs(&x, &r, &b, 0.1 * D, &mut pairs);
                black_box(pairs.len())
            })
        });
    }
    g.finish();
}

fn step(c: &mut Criterion) {
    let (x, r, b) = bed();
    let mut g = c.benchmark_group("dem_step");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    for kind in [BroadPhaseKind::CellList, BroadPhaseKind::ParryBvh] {
        let p = Particles::from_spheres(&x, &r, 2650.0).unwrap();
        let law = LinearSpringDashpot::new(1e4, 0.9, 0.5).unwrap();
        let config = SimConfig {
            broad_phase: kind,
            skin: Some(0.1 * D),
            ..SimConfig::default()
        };
        let mut sim = Simulation::new(p, b, law, config).unwrap();
        let mut grav = Gravity::earth();
        g.bench_function(format!("bed20k_10_steps/{kind:?}"), |bch| {
            bch.iter(|| {
                for _ in 0..10 {
                    sim.step(&mut [&mut grav]);
                }
                black_box(sim.time())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, broad_phases, step);
criterion_main!(benches);
