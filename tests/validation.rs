//! Physics validations of the coupled simulator (saltation_physics.md §10).
//! Slow: `#[ignore]`d, run by `.ci/run` in release mode
//! (`cargo test -p saltation-tests --release -- --ignored`). docs/validation.md
//! says what each shows and what it does not.

use saltation::Simulation;
use saltation::bed::settled_bed;
use saltation::observe::HeightProfiles;
use saltation_tests::bed_cache;

/// N4: in a run, the time-averaged air-borne stress of the wind profile plus
/// the grain-borne stress equals the imposed τ at every height above the bed
/// surface (2 %), and τa → τ above the grains.
#[test]
#[ignore = "slow validation; run in release with --ignored"]
fn n4_air_plus_grain_stress_balances_the_imposed_stress() {
    let mut scene = saltation_tests::tiny_scene();
    scene.dissipation = 0.06;
    scene.lagrangian_time = 1.0; // grains move: the balance is tested under transport
    let (bed, _) = settled_bed(&scene, 3, &bed_cache()).unwrap();
    let mut sim = Simulation::new(scene.clone(), &bed, 2).unwrap();
    let cell = scene.wind_cell_d * scene.diameter;
    let cells = (scene.box_size()[1] / cell).ceil() as usize;
    let mut prof = HeightProfiles::new(cell, cells);
    // 20 ms of relaxation (200 windows of 0.1 ms at α = 0.1), then 60 ms averaged.
    for k in 0..80_000u64 {
        sim.step().unwrap();
        if k >= 20_000 && k % 100 == 99 {
            sim.observe_now(&mut prof);
        }
    }
    let tau = sim.wind().shear_stress();
    let h0 = sim.bed_height();
    let top_grain = sim
        .dem()
        .particles()
        .position()
        .iter()
        .map(|p| p.y)
        .fold(0.0, f64::max);
    let mut checked = 0;
    for row in prof.rows() {
        // cells wholly above h0 + y0 (the profile starts there)
        if row.y - 0.5 * cell <= h0 + scene.roughness() {
            continue;
        }
        let sum = row.air_stress + row.grain_stress;
        assert!(
            (sum / tau - 1.0).abs() < 0.02,
            "y = {:.3e} m: τa + τg = {sum:.4e} Pa, τ = {tau:.4e} Pa",
            row.y
        );
        if row.y > top_grain + cell {
            assert!(
                (row.air_stress / tau - 1.0).abs() < 0.02,
                "τa → τ above the grains"
            );
        }
        checked += 1;
    }
    assert!(checked > 50);
}
