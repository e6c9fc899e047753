//! Physics validations of the coupled simulator (saltation_physics.md §10).
//! Slow: `#[ignore]`d, run by `.ci/run` in release mode
//! (`cargo test -p saltation-tests --release -- --ignored`). docs/validation.md
//! says what each shows and what it does not.

use saltation::bed::{Bed, settled_bed};
use saltation::run::BurstStats;
use saltation::scene::BedConditioning;
use saltation::{RunOptions, RunReport, SceneConfig, Simulation, run_scene};
use saltation_tests::{bed_cache, ensure_cached_bed};

/// Per-cell sums of the air- and grain-borne stress over the samples in which
/// the cell lies wholly above that sample's h0 + y0 (the profile starts
/// there; below it τa is not defined), and the grain stress over all samples.
struct StressBalance {
    roughness: f64,
    samples: u64,
    sum: Vec<f64>,
    count: Vec<u64>,
    grain: Vec<f64>,
}

impl saltation::observe::Observer for StressBalance {
    fn observe(&mut self, s: &saltation::observe::Snapshot<'_>) {
        let w = s.wind.expect("observe_now hands the wind");
        self.samples += 1;
        for k in 0..self.sum.len() {
            let lower = w.bottom + k as f64 * w.cell;
            let y = lower + 0.5 * w.cell;
            let tg = w.grain_stress_at(y);
            self.grain[k] += tg;
            if lower > s.bed_height + self.roughness {
                self.sum[k] += w.air_stress_at(y) + tg;
                self.count[k] += 1;
            }
        }
    }
}

/// N4: in a run with transport, the time-averaged air-borne stress of the
/// wind profile (the mixing-length stress of the relaxed profile, not τ − τg
/// by definition) plus the grain-borne stress equals the imposed τ at every
/// height above the bed surface (2 %), and τa = τ where no grain ever was.
/// Small box (10 × 300 × 5 D, 3 layers; 300 D tall since 2026-12-22, when
/// the grains of the 150 D box's run reached its top and left no cell
/// untouched) at θ/θc = 6, transport started by feeding for 50 ms, 100 ms
/// of relaxation then 300 ms averaged.
#[test]
#[ignore = "slow validation; run in release with --ignored"]
fn n4_air_plus_grain_stress_balances_the_imposed_stress() {
    let mut scene = SceneConfig::small(10.0, 5.0, 3.0);
    // 300 D tall, so that the layer above the saltating grains is in the box.
    scene.box_d[1] = 300.0;
    scene.shields_ratio = saltation::Schedule::constant(6.0);
    scene.feed_rate = saltation::Schedule::constant(0.02).step(0.05, 0.0).unwrap();
    ensure_cached_bed(&scene, 1).unwrap();
    let (bed, _) = settled_bed(&scene, 1, &bed_cache()).unwrap();
    let mut sim = Simulation::new(scene.clone(), &bed, 1).unwrap();
    let cells = sim.wind().grain_stress().len() - 1;
    let mut balance = StressBalance {
        roughness: scene.roughness(),
        samples: 0,
        sum: vec![0.0; cells],
        count: vec![0; cells],
        grain: vec![0.0; cells],
    };
    let (relax, total) = (scene.steps_in(0.1), scene.steps_in(0.4));
    let mut airborne = 0usize;
    for k in 1..=total {
        sim.step().unwrap();
        if k > relax && k % 100 == 0 {
            sim.observe_now(&mut balance);
            airborne += saltation::observe::airborne_count(
                sim.dem().particles().position(),
                sim.bed_height() + scene.airborne_height_d * scene.diameter,
            );
        }
    }
    let tau = sim.wind().shear_stress();
    let n = balance.samples;
    let airborne = airborne as f64 / n as f64;
    let grain_share = balance.grain.iter().map(|g| g / n as f64 / tau);
    let grain_share = grain_share.fold(0.0, f64::max);
    let (mut worst, mut worst_y, mut checked, mut free) = (0.0f64, 0.0, 0, 0);
    let cell = scene.wind_cell_d * scene.diameter;
    for k in 0..cells {
        // cells above h0 + y0 in at least 90 % of the samples
        if (balance.count[k] as f64) < 0.9 * n as f64 {
            continue;
        }
        let mean = balance.sum[k] / balance.count[k] as f64;
        let err = (mean / tau - 1.0).abs();
        if err > worst {
            (worst, worst_y) = (err, (k as f64 + 0.5) * cell);
        }
        checked += 1;
        if balance.grain[k] == 0.0 {
            free += 1;
        }
    }
    eprintln!(
        "N4: {airborne:.2} airborne, largest τg/τ {grain_share:.3}; worst |⟨τa + τg⟩/τ − 1| = \
         {:.3} % at y = {worst_y:.3e} m over {checked} cells ({free} never reached by a grain)",
        100.0 * worst
    );
    assert!(
        airborne > 1.0 && grain_share > 0.3,
        "no transport to test the balance under: {airborne:.2} airborne, τg/τ ≤ {grain_share:.3}"
    );
    assert!(
        checked > 100 && free > 50,
        "{checked} cells checked, {free} free of grains"
    );
    assert!(
        worst < 0.02,
        "⟨τa + τg⟩ off τ by {:.2} % at y = {worst_y:.3e} m",
        100.0 * worst
    );
}

/// The tiny scene with the camera scaled to runs of a few tenths of a
/// second: 5 ms frames, bursts merge across quiet gaps of at most 20 ms.
fn short_run_scene(dissipation: f64) -> SceneConfig {
    let mut s = saltation_tests::tiny_scene();
    s.dissipation = dissipation;
    s.camera_frame = 0.005;
    s.burst_quiescence = 0.02;
    s
}

fn run(scene: &SceneConfig, duration: f64, seed: u64) -> RunReport {
    let mut o = RunOptions::new(duration);
    o.seed = seed;
    o.bed_cache = Some(bed_cache());
    run_scene(scene, &o).unwrap()
}

/// The seeds of the paper-box validations (P1, P2): fixed, the first four.
const PAPER_SEEDS: [u64; 4] = [1, 2, 3, 4];

/// The paper scene with its defaults (conditioned beds, the calibrated
/// T_L0, its camera) at ⟨ε⟩ = `dissipation`.
fn paper_scene(dissipation: f64) -> SceneConfig {
    SceneConfig {
        dissipation,
        ..SceneConfig::paper()
    }
}

/// One `duration` run of `scene` per seed of [`PAPER_SEEDS`], two at a time
/// (two plain threads, not rayon jobs: a rayon worker waiting inside the
/// engine's parallel loops could pick up another seed's job and block on a
/// bed its own stack is preparing), each bed prepared once per process and
/// cached (`saltation_tests::ensure_cached_bed`). Returns per seed the
/// run's burst statistics and the fraction of its 1 ms samples with nothing
/// airborne.
fn paper_runs(scene: &SceneConfig, duration: f64) -> Vec<(u64, BurstStats, f64)> {
    let one = |seed: u64| {
        ensure_cached_bed(scene, seed).unwrap();
        let r = run(scene, duration, seed);
        let a = &r.series.airborne;
        let quiet = a.iter().filter(|&&n| n == 0).count() as f64 / a.len() as f64;
        eprintln!(
            "⟨ε⟩ = {}, seed {seed}: mean flux {:.2e}, airborne mean {:.2}, bursts {}, \
             quiet {:.3} s, onsets {}, wall {:.1} s",
            scene.dissipation,
            r.summary.mean_flux,
            r.summary.airborne_mean,
            r.bursts.count,
            r.bursts.quiet_time,
            r.bursts.onsets,
            r.summary.wall_s
        );
        (seed, r.bursts, quiet)
    };
    PAPER_SEEDS
        .chunks(2)
        .flat_map(|pair| {
            std::thread::scope(|s| {
                let handles: Vec<_> = pair
                    .iter()
                    .map(|&seed| s.spawn(move || one(seed)))
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap())
                    .collect::<Vec<_>>()
            })
        })
        .collect()
}

/// P1 in the paper box: at θ/θc = 1.02 and ⟨ε⟩ = 0.005 and 0.01 kg m⁻¹ s⁻³
/// the paper scene (its defaults: conditioned beds, T_L0) shows no sustained
/// transport on the beds of seeds 1–4 over 0.2 s: no grain above h0 + 2D in
/// ≥ 99 % of the 1 ms samples and no burst in the camera.
#[test]
#[ignore = "slow validation; run in release with --ignored"]
fn p1_no_sustained_transport_at_low_dissipation_in_the_paper_box() {
    for eps in [0.005, 0.01] {
        for (seed, bursts, quiet) in paper_runs(&paper_scene(eps), 0.2) {
            assert!(
                quiet >= 0.99,
                "⟨ε⟩ = {eps}, seed {seed}: airborne in {:.1} % of samples",
                100.0 * (1.0 - quiet)
            );
            assert_eq!(
                bursts.count, 0,
                "⟨ε⟩ = {eps}, seed {seed}: bursts in the camera"
            );
        }
    }
}

/// The largest displacement (in D, periodic, sampled every 1 ms) of a grain
/// of `bed` over `duration` of `scene` with the tracers off: the mean wind
/// alone.
fn largest_move_under_the_mean_wind(scene: &SceneConfig, bed: &Bed, duration: f64) -> f64 {
    let mut still = scene.clone();
    still.dissipation = 0.0;
    let mut sim = Simulation::new(still, bed, 1).unwrap();
    let start = sim.dem().particles().position().to_vec();
    let [lx, _, lz] = scene.box_size();
    let mut largest: f64 = 0.0;
    for k in 1..=scene.steps_in(duration) {
        sim.step().unwrap();
        if k % 1000 == 0 {
            for (a, b) in start.iter().zip(sim.dem().particles().position()) {
                let mut dx = *b - *a;
                dx.x -= lx * (dx.x / lx).round();
                dx.z -= lz * (dx.z / lz).round();
                largest = largest.max(dx.length());
            }
        }
    }
    largest / scene.diameter
}

/// P1 on conditioned beds (docs/validation.md, `### P1 in the paper box`):
/// on the tiny box's beds of seeds 3 and 4 as they settle in still air, the
/// mean wind of θ/θc = 1.02 alone (no tracers) rolls a surface grain by more
/// than 0.5 D within 0.1 s — the start-up transient behind the paper box's
/// early entrainment — and on the same beds conditioned
/// (`SceneConfig::bed_conditioning`) it moves no grain by more than 0.1 D;
/// on the conditioned beds ⟨ε⟩ = 0.005 and 0.01 give no grain above h0 + 2D
/// in ≥ 99 % of the 1 ms samples and no burst over 0.3 s.
#[test]
#[ignore = "slow validation; run in release with --ignored"]
fn p1_conditioned_beds_keep_no_grain_the_mean_wind_moves_and_stay_quiet() {
    for seed in [3, 4] {
        let mut still = short_run_scene(0.01);
        still.bed_conditioning = None; // the bed as it settled in still air
        let (bed, _) = settled_bed(&still, seed, &bed_cache()).unwrap();
        let fresh = largest_move_under_the_mean_wind(&still, &bed, 0.1);
        assert!(
            fresh > 0.5,
            "seed {seed}: the mean wind moved no grain of the fresh bed ({fresh:.3} D): nothing to condition"
        );
        let mut conditioned = still.clone();
        conditioned.bed_conditioning = Some(BedConditioning::default());
        let (bed, _) = settled_bed(&conditioned, seed, &bed_cache()).unwrap();
        let after = largest_move_under_the_mean_wind(&conditioned, &bed, 0.1);
        assert!(
            after < 0.1,
            "seed {seed}: the mean wind still moves a grain of the conditioned bed by {after:.3} D"
        );
        for eps in [0.005, 0.01] {
            let mut scene = conditioned.clone();
            scene.dissipation = eps;
            let r = run(&scene, 0.3, seed);
            let s = &r.series;
            let quiet =
                s.airborne.iter().filter(|&&a| a == 0).count() as f64 / s.airborne.len() as f64;
            assert!(
                quiet >= 0.99,
                "seed {seed}, ⟨ε⟩ = {eps}: airborne in {:.1} % of samples",
                100.0 * (1.0 - quiet)
            );
            assert_eq!(r.bursts.count, 0, "seed {seed}, ⟨ε⟩ = {eps}: bursts");
        }
    }
}

/// P2 in the paper box: at θ/θc = 1.02 the mean waiting time between bursts
/// shrinks as ⟨ε⟩ grows from 0.02 through 0.04 to 0.06 kg m⁻¹ s⁻³, and at
/// 0.06 every bed entrains. Paper scene with its defaults (conditioned beds,
/// T_L0, the camera's 1/30 s frames), seeds 1–4, 0.2 s each. The waiting
/// time is the camera's quiet time per burst onset pooled over the seeds
/// (`BurstStats::quiet_time / onsets`, `saltation_bursts::QuietExposure`;
/// infinite without an onset): defined though a 0.2 s run holds at most one
/// burst. Between 0.04 and 0.06 it may tie (every bed entraining in its
/// first frame, the camera's resolution); it must not grow.
#[test]
#[ignore = "slow validation; run in release with --ignored"]
fn p2_mean_waiting_time_decreases_with_dissipation_in_the_paper_box() {
    let mut waits = Vec::new();
    for eps in [0.02, 0.04, 0.06] {
        let runs = paper_runs(&paper_scene(eps), 0.2);
        let quiet: f64 = runs.iter().map(|(_, b, _)| b.quiet_time).sum();
        let onsets: usize = runs.iter().map(|(_, b, _)| b.onsets).sum();
        let wait = if onsets > 0 {
            quiet / onsets as f64
        } else {
            f64::INFINITY
        };
        eprintln!("P2 ⟨ε⟩ = {eps}: quiet time {quiet:.3} s over {onsets} onsets: wait {wait:.3} s");
        if eps >= 0.06 {
            for (seed, b, _) in &runs {
                assert!(
                    b.onsets > 0,
                    "⟨ε⟩ = {eps}, seed {seed}: no burst onset in 0.2 s"
                );
            }
        }
        waits.push(wait);
    }
    assert!(
        waits[0] > waits[1] && waits[1] >= waits[2],
        "quiet time per onset {waits:?} s for ⟨ε⟩ = 0.02, 0.04, 0.06"
    );
}

/// N8: the saturated flux changes by less than 10 % when the contact
/// stiffness doubles (kn = 500 → 1000 N/m, dt = 1e-6 → 7.07e-7 s, the wind
/// window and tracer clocks kept in seconds), same bed and seed, as far as a
/// CI-sized run can tell. The flux is averaged over 5 s after a 0.3 s
/// transient; its standard error comes from ten block means of 500 ms (the
/// flux of this box swings by ±30 % over 0.5–1 s and its error grows up to
/// blocks of 0.5–2 s: 200 ms blocks gave 3.8 % per 5 s mean where 24 such
/// means scatter by 5.5 %, 500 ms blocks 4.5 %, docs/validation.md; so 5 s
/// give a standard error of the change of ≈ 6–8 %). The test fails when the
/// change exceeds 10 % by more than two standard errors, i.e. when these
/// runs show the flux to depend on kn beyond the tolerance; asserting
/// |change| < 10 % itself would fail on a true change of 2 % about one time
/// in four. It catches a sensitivity of ≳ 25–30 %, not one just over 10 %:
/// the speed-vs-error report measures the criterion itself, over six seeds
/// of 20 s at each kn (docs/validation.md).
#[test]
#[ignore = "slow validation; run in release with --ignored"]
fn n8_saturated_flux_change_when_kn_doubles_is_not_beyond_ten_percent_by_two_standard_errors() {
    use saltation::saturation::{n8_scene, saturated_flux, stiffer};
    let scene = n8_scene();
    let seed = 1;
    let (bed, _) = settled_bed(&scene, seed, &bed_cache()).unwrap();
    let stiff = stiffer(&scene, 2.0);
    let (transient, duration, block) = (0.3, 5.0, 0.5);
    let (soft, hard) = rayon::join(
        || saturated_flux(&scene, &bed, seed, transient, duration, block).unwrap(),
        || saturated_flux(&stiff, &bed, seed, transient, duration, block).unwrap(),
    );
    let (q1, q2) = (soft.flux, hard.flux);
    let mean = 0.5 * (q1.mean + q2.mean);
    let change = (q2.mean - q1.mean) / mean;
    // Standard error of the relative change: the runs decorrelate within a
    // few hops, so their errors add in quadrature.
    let se = q1.standard_error.hypot(q2.standard_error) / mean;
    eprintln!(
        "N8: q(kn = 500) = {:.4e} ± {:.1e}, q(kn = 1000) = {:.4e} ± {:.1e} kg/(m s) \
         ({} blocks of {} samples); change {:+.2} % ± {:.2} %; airborne {:.1} / {:.1}; \
         wall {:.1} s / {:.1} s",
        q1.mean,
        q1.standard_error,
        q2.mean,
        q2.standard_error,
        q1.blocks,
        q1.block_len,
        100.0 * change,
        100.0 * se,
        soft.airborne,
        hard.airborne,
        soft.wall_s,
        hard.wall_s
    );
    assert!(
        q1.mean > 0.0 && q2.mean > 0.0 && soft.airborne > 1.0 && hard.airborne > 1.0,
        "no sustained transport: q = {:.3e}, {:.3e}",
        q1.mean,
        q2.mean
    );
    // Without this the comparison below could not tell anything apart.
    assert!(
        se < 0.10,
        "standard error of the change {:.1} % is not below the 10 % tolerance",
        100.0 * se
    );
    assert!(
        change.abs() - 2.0 * se < 0.10,
        "saturated flux changes by {:+.1} % (± {:.1} %) when kn doubles: beyond 10 % by more \
         than two standard errors",
        100.0 * change,
        100.0 * se
    );
}
