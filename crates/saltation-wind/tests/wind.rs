//! Validation of the wind crate: saltation_physics.md §10 N2–N4 and the tests.

use rand::RngExt;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use saltation_wind::*;

const D: f64 = 200e-6;
const RHO_S: f64 = 2650.0;

fn paper_config(u_star: f64) -> WindConfig {
    WindConfig::new(u_star, D, 700.0 * D, 50.0 * D * 7.5 * D).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn no_grains_profile_equals_log_law_to_1e9() {
    let u_star = 0.1785;
    for h0 in [0.0, 12.0 * D, 12.3456 * D, 0.7 * D] {
        let mut cfg = paper_config(u_star);
        cfg.bed = BedRule::Fixed;
        cfg.initial_bed_height = h0;
        let mut wind = WindProfile::new(cfg).unwrap();
        let y0 = D / 30.0;
        let check = |w: &WindProfile| {
            for i in 0..20_000 {
                // heights from just above h0 + y0 to above the top of the grid
                let y = h0 + y0 * (1.0 + 1e-6) * (1.0 + (i as f64) * 1e-3).powf(1.6);
                let law = u_star / KAPPA * ((y - h0) / y0).ln();
                let u = w.speed_at(y);
                assert!((w.unladen_speed_at(y) - law).abs() <= 1e-12 * law.abs().max(1e-300));
                assert!(
                    (u - law).abs() <= 1e-9 * law.abs().max(1e-300),
                    "h0 {h0} y {y}: {u} vs {law}"
                );
            }
            assert!(w.speed_at(h0 + y0).abs() == 0.0);
            assert!(w.speed_at(h0 - D).abs() == 0.0);
        };
        check(&wind);
        // an update with an empty window keeps the log law
        let bins = wind.new_stress_bins();
        for _ in 0..cfg.window_steps {
            wind.record_step(&bins).unwrap();
        }
        let r = wind.update(None).unwrap();
        assert!(r.max_change < 1e-12);
        check(&wind);
    }
}

#[test]
fn shields_round_trip_and_decision_d4_shear_velocity() {
    let s = ShieldsScale::new(D, RHO_S, 1.174, GRAVITY).unwrap();
    let u = s.shear_velocity(THRESHOLD_SHIELDS).unwrap();
    assert!((u - 0.1785).abs() < 5e-5, "{u}");
    assert!((s.velocity_scale_squared() - 4.427).abs() < 1e-3);
    for theta in [0.0, 1e-6, 0.0072, 0.1, 0.72] {
        let back = s.shields_number(s.shear_velocity(theta).unwrap()).unwrap();
        assert!((back - theta).abs() <= 1e-14 * theta.max(1e-300));
    }
    let u102 = s.shear_velocity_at_ratio(1.02, THRESHOLD_SHIELDS).unwrap();
    assert!(rel(u102, u * 1.02f64.sqrt()) < 1e-14);
}

#[test]
fn settling_speed_of_200um_sand_is_1_155_within_half_percent() {
    let w = settling_speed(&Cheng, &Air::default(), D, RHO_S, GRAVITY).unwrap();
    assert!(rel(w, 1.155) < 0.005, "{w}");
    // drag at the settling speed balances the submerged weight to solver precision
    let f = drag_force(&Cheng, &Air::default(), D, [0.0, w, 0.0]);
    let weight = (RHO_S - 1.174) * GRAVITY * std::f64::consts::PI / 6.0 * D.powi(3);
    assert!(rel(f[1], weight) < 1e-12);
    // every law balances the weight at its own settling speed; smooth spheres (Schiller–Naumann)
    // fall faster than natural sand (Cheng)
    for law in [
        DragModel::SchillerNaumann,
        DragModel::Dallavalle(Dallavalle::ORIGINAL),
        DragModel::Dallavalle(Dallavalle::NATURAL_SAND),
    ] {
        let wl = settling_speed(&law, &Air::default(), D, RHO_S, GRAVITY).unwrap();
        let f = drag_force(&law, &Air::default(), D, [0.0, wl, 0.0]);
        assert!(rel(f[1], weight) < 1e-12, "{law:?}");
        if law == DragModel::SchillerNaumann {
            assert!(wl > w);
        }
    }
}

#[test]
fn drag_is_stokes_linear_at_small_re_for_every_law() {
    let air = Air::default();
    let laws: [(DragModel, f64); 4] = [
        (DragModel::Cheng, 32.0),
        (DragModel::SchillerNaumann, 24.0),
        (DragModel::Dallavalle(Dallavalle::ORIGINAL), 4.8 * 4.8),
        (DragModel::Dallavalle(Dallavalle::NATURAL_SAND), 24.0),
    ];
    for (law, stokes) in laws {
        assert!(rel(law.cd_re(0.0), stokes) < 1e-12, "{law:?}");
        for u in [1e-9, 1e-8, 1e-7] {
            // Re = 1.26e-5 .. 1.26e-3
            let f = drag_force(&law, &air, D, [u, 0.0, 0.0])[0];
            let stokes_f = std::f64::consts::FRAC_PI_8 * air.viscosity * D * stokes * u;
            assert!(rel(f, stokes_f) < 0.02, "{law:?} u {u}: {f} vs {stokes_f}");
        }
        let re = 1e-10;
        assert!(rel(law.cd(re) * re, stokes) < 1e-3, "{law:?}");
    }
}

#[test]
fn drag_coefficient_is_constant_at_large_re_for_every_law() {
    let laws: [(DragModel, f64); 3] = [
        (DragModel::Cheng, 1.0),
        (DragModel::SchillerNaumann, 0.44),
        (DragModel::Dallavalle(Dallavalle::ORIGINAL), 0.63 * 0.63),
    ];
    for (law, newton) in laws {
        assert!(rel(law.cd(1e10), newton) < 2e-3, "{law:?}");
        assert!(rel(law.cd(1e12), newton) < 2e-4, "{law:?}");
        // quadratic force law: doubling the speed quadruples the force
        let f1 = drag_force(&law, &Air::default(), 0.1, [100.0, 0.0, 0.0])[0];
        let f2 = drag_force(&law, &Air::default(), 0.1, [200.0, 0.0, 0.0])[0];
        assert!(rel(f2 / f1, 4.0) < 0.01, "{law:?}");
    }
    // the enum dispatches to the structs bit for bit
    for re in [0.0, 0.3, 7.0, 999.0, 1001.0, 1e6] {
        assert!(DragModel::Cheng.cd_re(re).to_bits() == Cheng.cd_re(re).to_bits());
        assert!(
            DragModel::SchillerNaumann.cd_re(re).to_bits() == SchillerNaumann.cd_re(re).to_bits()
        );
    }
}

#[test]
fn drag_points_along_the_relative_velocity() {
    let f = drag_force(&Cheng, &Air::default(), D, [3.0, -4.0, 0.0]);
    assert!(f[0] > 0.0 && f[1] < 0.0 && f[2].abs() == 0.0);
    assert!(rel(f[0] / f[1], -0.75) < 1e-14);
    let z = drag_force(&Cheng, &Air::default(), D, [0.0; 3]);
    assert!(z.iter().all(|c| c.abs() == 0.0));
}

/// Grain heights of a synthetic saltation layer: h0 + D/2 + exponential with decay 8 D,
/// truncated at 60 D above h0.
fn draw_height(rng: &mut Pcg64, h0: f64) -> f64 {
    loop {
        let e: f64 = -(1.0 - rng.random::<f64>()).ln() * 8.0 * D;
        if e < 59.5 * D {
            return h0 + 0.5 * D + e;
        }
    }
}

#[test]
fn time_averaged_air_plus_grain_stress_equals_total_within_2_percent() {
    let u_star = 0.1785 * 2.0;
    let h0 = 12.0 * D;
    let mut cfg = paper_config(u_star);
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = h0;
    let mut wind = WindProfile::new(cfg).unwrap();
    let tau = wind.shear_stress();
    let n = cfg.grid.cells();
    let grains = 40;
    // drag of a grain at rest scaled so that the layer carries ≈ half of τ at the bed
    let mut rng = Pcg64::seed_from_u64(7);
    let mut bins = wind.new_stress_bins();
    let (warm, windows) = (60, 240);
    let mut sum_ta = vec![0.0; n + 1];
    let mut sum_tg = vec![0.0; n + 1];
    let scale = 0.5 * tau * cfg.footprint_area
        / (grains as f64 * drag_force(&Cheng, &cfg.air, D, [1.5, 0.0, 0.0])[0]);
    for w in 0..warm + windows {
        for _ in 0..cfg.window_steps {
            bins.clear();
            for _ in 0..grains {
                let y = draw_height(&mut rng, h0);
                // a moving grain (vx = 40 % of the local wind) plus a noisy tracer velocity
                let u = wind.speed_at(y);
                let v = [0.4 * u, 0.0, 0.0];
                let us = [0.3 * u_star * (rng.random::<f64>() - 0.5), 0.0, 0.0];
                let f = wind.fluid_force(&Cheng, Lift::Off, y, D, v, us);
                bins.add(y, scale * f[0]).unwrap();
            }
            wind.record_step(&bins).unwrap();
        }
        wind.update(None).unwrap();
        if w >= warm {
            for k in 0..=n {
                sum_ta[k] += wind.air_stress(k);
                sum_tg[k] += wind.grain_stress()[k];
            }
        }
    }
    let m = windows as f64;
    let cut = h0 + D / 30.0;
    let mut worst = 0.0_f64;
    let mut max_tg = 0.0_f64;
    for k in 0..n {
        if cfg.grid.face(k + 1) <= cut {
            continue;
        }
        let ta = sum_ta[k] / m;
        let tg = 0.5 * (sum_tg[k] + sum_tg[k + 1]) / m;
        max_tg = max_tg.max(tg);
        worst = worst.max(((ta + tg) / tau - 1.0).abs());
    }
    assert!(max_tg > 0.3 * tau, "the load must be substantial: {max_tg}");
    assert!(worst < 0.02, "worst relative imbalance {worst}");
    // above the highest grain τa is τ
    for k in 0..=n {
        if cfg.grid.face(k) > h0 + 61.0 * D {
            assert!(rel(wind.air_stress(k), tau) < 1e-9, "cell {k}");
            assert!(wind.grain_stress()[k].abs() == 0.0);
        }
    }
    // and the wind in the layer is reduced below the log law
    let y = h0 + 5.0 * D;
    assert!(wind.speed_at(y) < 0.95 * wind.unladen_speed_at(y));
}

#[test]
fn relaxation_converges_without_oscillation_for_the_defaults() {
    let u_star = 0.3;
    let h0 = 12.0 * D;
    let mut cfg = paper_config(u_star);
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = h0;
    let mut wind = WindProfile::new(cfg).unwrap();
    // 30 grains at rest at fixed heights, their drag boosted to carry most of τ
    let heights: Vec<f64> = (0..30).map(|i| h0 + (1.0 + i as f64) * D).collect();
    let boost = 0.9 * wind.shear_stress() * cfg.footprint_area
        / (30.0 * drag_force(&Cheng, &cfg.air, D, [4.0, 0.0, 0.0])[0]);
    let probes = [h0 + 2.0 * D, h0 + 10.0 * D, h0 + 29.5 * D, h0 + 100.0 * D];
    let mut bins = wind.new_stress_bins();
    let mut history = vec![];
    let mut changes = vec![];
    for _ in 0..300 {
        loop {
            bins.clear();
            for &y in &heights {
                let f = wind.fluid_force(&Cheng, Lift::Off, y, D, [0.0; 3], [0.0; 3]);
                bins.add(y, boost * f[0]).unwrap();
            }
            if wind.record_step(&bins).unwrap() {
                break;
            }
        }
        let r = wind.update(None).unwrap();
        changes.push(r.max_change);
        history.push(probes.map(|y| wind.speed_at(y)));
    }
    // no ringing at any probe: the wind falls monotonically, apart from one overshoot of at most
    // 0.1 % of the total change (two decaying modes of opposite sign, no oscillating mode)
    for p in 0..probes.len() {
        let steps: Vec<f64> = history.windows(2).map(|w| w[1][p] - w[0][p]).collect();
        assert!(steps[0] < 0.0, "the load slows the wind");
        let turns = steps
            .windows(2)
            .filter(|w| w[0] * w[1] < 0.0 && w[0].abs().max(w[1].abs()) > 1e-14)
            .count();
        assert!(turns <= 1, "probe {p}: {turns} sign changes");
        let total = (history.last().unwrap()[p] - history[0][p]).abs();
        let overshoot: f64 = steps.iter().filter(|s| **s > 0.0).sum();
        assert!(
            overshoot <= 1e-3 * total,
            "probe {p}: overshoot {overshoot} of {total}"
        );
    }
    // the update size decays to nothing
    assert!(changes.last().unwrap() < &(1e-8 * u_star));
    // ... monotonically, down to rounding level
    assert!(
        changes
            .windows(2)
            .all(|w| w[0] < 1e-12 * u_star || w[1] <= w[0] * (1.0 + 1e-9))
    );
}

#[test]
fn a_load_that_would_reverse_the_wind_keeps_it_non_negative() {
    for alpha in [1.0, 0.1] {
        let mut cfg = paper_config(0.4);
        cfg.bed = BedRule::Fixed;
        cfg.initial_bed_height = 12.0 * D;
        cfg.relaxation = alpha;
        let mut wind = WindProfile::new(cfg).unwrap();
        let tau = wind.shear_stress();
        let mut bins = wind.new_stress_bins();
        // a band of grains between 14 D and 20 D carrying 3 τ
        for _ in 0..40 {
            for _ in 0..cfg.window_steps {
                bins.clear();
                for i in 0..12 {
                    let y = (14.0 + 0.5 * i as f64) * D;
                    bins.add(y, 3.0 * tau * cfg.footprint_area / 12.0).unwrap();
                }
                wind.record_step(&bins).unwrap();
            }
            wind.update(None).unwrap();
            assert!(wind.node_speeds().iter().all(|u| *u >= 0.0));
            for i in 0..4000 {
                let u = wind.speed_at(i as f64 * 0.1 * D);
                assert!(u.is_finite() && u >= 0.0);
            }
        }
        if alpha >= 1.0 {
            // up to where τg falls below τ (≈ 18 D) the reversed stress holds u at zero
            assert!(wind.speed_at(17.9 * D).abs() == 0.0);
            assert!(wind.speed_at(20.0 * D) > 0.0);
            // above the load the wind grows again with the full stress
            assert!(rel(wind.air_stress(100), tau) < 1e-12);
        }
    }
}

#[test]
fn a_grain_at_or_below_the_bed_feels_no_wind() {
    let mut cfg = paper_config(0.3);
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    let wind = WindProfile::new(cfg).unwrap();
    for y in [0.0, 5.0 * D, 12.0 * D] {
        let f = wind.fluid_force(
            &Cheng,
            Lift::COMSALT,
            y,
            D,
            [1.0, 2.0, 3.0],
            [0.5, 0.5, 0.5],
        );
        assert!(f.iter().all(|c| c.abs() == 0.0), "{y}");
    }
    // just above h0 (below h0 + y0) the mean wind is zero but the grain still feels drag
    let f = wind.fluid_force(&Cheng, Lift::Off, 12.01 * D, D, [1.0, 0.0, 0.0], [0.0; 3]);
    assert!(f[0] < 0.0);
}

#[test]
fn pressure_difference_lift_pushes_a_resting_grain_up_in_shear() {
    let mut cfg = paper_config(0.3);
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    let wind = WindProfile::new(cfg).unwrap();
    let y = 14.0 * D;
    let off = wind.fluid_force(&Cheng, Lift::Off, y, D, [0.0; 3], [0.0; 3]);
    let on = wind.fluid_force(&Cheng, Lift::COMSALT, y, D, [0.0; 3], [0.0; 3]);
    assert!(off[1].abs() == 0.0 && on[1] > 0.0);
    assert!(rel(on[0], off[0]) < 1e-15);
    // the formula: (π/8) ρ d² 0.85 Cd (u(y+r)² − u(y−r)²)
    let u = wind.speed_at(y);
    let re = cfg.air.density * u * D / cfg.air.viscosity;
    let up = wind.speed_at(y + D / 2.0);
    let dn = wind.speed_at(y - D / 2.0);
    let expect = std::f64::consts::FRAC_PI_8
        * cfg.air.density
        * D
        * D
        * 0.85
        * Cheng.cd(re)
        * (up * up - dn * dn);
    assert!(rel(on[1], expect) < 1e-12);
}

#[test]
fn stress_bins_merge_is_bit_identical_in_any_order_and_split() {
    let grid = Grid::new(0.0, D / 2.0, 200).unwrap();
    let mut rng = Pcg64::seed_from_u64(3);
    let samples: Vec<(f64, f64)> = (0..5000)
        .map(|_| {
            (
                rng.random::<f64>() * 120.0 * D,
                rng.random::<f64>() * 1e-6 - 3e-7,
            )
        })
        .collect();
    let mut reference = GrainStressBins::new(grid);
    for &(y, f) in &samples {
        reference.add(y, f).unwrap();
    }
    for parts in [2usize, 3, 7, 64] {
        let mut bufs = vec![GrainStressBins::new(grid); parts];
        for (i, &(y, f)) in samples.iter().enumerate() {
            bufs[(i * 31 + i / 5) % parts].add(y, f).unwrap();
        }
        let mut fwd = GrainStressBins::new(grid);
        for b in &bufs {
            fwd.merge(b).unwrap();
        }
        let mut rev = GrainStressBins::new(grid);
        for b in bufs.iter().rev() {
            rev.merge(b).unwrap();
        }
        assert_eq!(fwd, reference);
        assert_eq!(rev, reference);
    }
    let other = GrainStressBins::new(Grid::new(0.0, D, 200).unwrap());
    assert_eq!(
        reference.clone().merge(&other),
        Err(WindError::GridMismatch)
    );
}

#[test]
fn solid_fraction_rule_puts_the_bed_at_the_top_of_a_random_slab() {
    let d = D;
    let area = 50.0 * d * 7.5 * d;
    let mut cfg = WindConfig::new(0.2, d, 700.0 * d, area).unwrap();
    cfg.relaxation = 1.0;
    let mut wind = WindProfile::new(cfg).unwrap();
    let mut solid = wind.new_solid_bins();
    // centres uniform in [r, 12 D] at bulk φ ≈ 0.6
    let top = 12.0 * d;
    let v = std::f64::consts::PI / 6.0 * d.powi(3);
    let count = (0.6 * area * (top - 0.5 * d) / v) as usize;
    let mut rng = Pcg64::seed_from_u64(11);
    let mut total = 0.0;
    for _ in 0..count {
        let y = 0.5 * d + rng.random::<f64>() * (top - 0.5 * d);
        solid.add_sphere(y, 0.5 * d).unwrap();
        total += v;
    }
    let binned: f64 = (0..cfg.grid.cells()).map(|k| solid.cell_volume(k)).sum();
    assert!(rel(binned, total) < 1e-12);
    let bins = wind.new_stress_bins();
    wind.record_step(&bins).unwrap();
    let r = wind.update(Some(&solid)).unwrap();
    let h0 = r.solid_fraction_bed_height.unwrap();
    assert!((h0 - top).abs() < 0.5 * d, "h0 = {} D", h0 / d);
    assert!((wind.bed_height() - h0).abs() == 0.0);
    assert!(wind.speed_at(h0).abs() == 0.0 && wind.speed_at(h0 + d) > 0.0);
}

#[test]
fn bad_input_gives_typed_errors() {
    assert!(matches!(
        WindConfig::new(0.0, D, 1.0, 1.0),
        Err(WindError::NotPositive { .. })
    ));
    assert!(matches!(
        WindConfig::new(0.2, -D, 1.0, 1.0),
        Err(WindError::NotPositive { .. })
    ));
    let mut cfg = paper_config(0.2);
    cfg.shear_velocity = -1.0;
    assert!(WindProfile::new(cfg).is_err());
    let mut cfg = paper_config(0.2);
    cfg.roughness = 0.0;
    assert!(matches!(
        WindProfile::new(cfg),
        Err(WindError::NotPositive { .. })
    ));
    let mut cfg = paper_config(0.2);
    cfg.air.density = f64::NAN;
    assert!(WindProfile::new(cfg).is_err());
    let mut cfg = paper_config(0.2);
    cfg.relaxation = 0.0;
    assert_eq!(
        WindProfile::new(cfg).err(),
        Some(WindError::BadRelaxation(0.0))
    );
    let mut cfg = paper_config(0.2);
    cfg.window_steps = 0;
    assert_eq!(WindProfile::new(cfg).err(), Some(WindError::EmptyWindow));
    assert!(ShieldsScale::new(D, 1.0, 1.174, 9.81).is_err());
    assert!(ShieldsScale::new(D, RHO_S, 0.0, 9.81).is_err());
    assert!(settling_speed(&Cheng, &Air::default(), D, 1.0, 9.81).is_err());
    assert!(Grid::new(0.0, 1e-4, 0).is_err());

    let mut wind = WindProfile::new(paper_config(0.2)).unwrap();
    assert!(wind.try_speed_at(f64::NAN).is_err());
    assert!(wind.speed_at(f64::NAN).is_nan());
    assert!(wind.set_bed_height(f64::NAN).is_err());
    assert_eq!(wind.update(None).err(), Some(WindError::NoStepsRecorded));
    let mut bins = wind.new_stress_bins();
    assert!(bins.add(f64::NAN, 1.0).is_err());
    assert!(bins.add(1e-3, f64::INFINITY).is_err());
    assert!(bins.add(1e-3, 1e9).is_err());
    let mut solid = wind.new_solid_bins();
    assert!(solid.add_sphere(f64::NAN, 1e-4).is_err());
    assert!(solid.add_sphere(1e-3, 0.0).is_err());
    let foreign = SolidBins::new(Grid::new(0.0, D, 10).unwrap());
    bins.clear();
    wind.record_step(&bins).unwrap();
    assert_eq!(
        wind.update(Some(&foreign)).err(),
        Some(WindError::GridMismatch)
    );
}

#[test]
fn hard_case_zero_shields_ratio_is_a_typed_error() {
    let s = ShieldsScale::new(D, RHO_S, 1.174, GRAVITY).unwrap();
    let u = s.shear_velocity_at_ratio(0.0, THRESHOLD_SHIELDS).unwrap();
    assert!(u.abs() == 0.0);
    assert!(matches!(
        WindConfig::new(u, D, 700.0 * D, 1e-5),
        Err(WindError::NotPositive {
            name: "shear velocity",
            ..
        })
    ));
}

#[test]
fn hard_case_hundred_times_threshold_stays_finite_and_non_negative() {
    let s = ShieldsScale::new(D, RHO_S, 1.174, GRAVITY).unwrap();
    let u_star = s.shear_velocity_at_ratio(100.0, THRESHOLD_SHIELDS).unwrap();
    let mut cfg = paper_config(u_star);
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    let mut wind = WindProfile::new(cfg).unwrap();
    let mut rng = Pcg64::seed_from_u64(5);
    let mut bins = wind.new_stress_bins();
    for _ in 0..50 {
        for _ in 0..cfg.window_steps {
            bins.clear();
            for _ in 0..400 {
                let y = draw_height(&mut rng, 12.0 * D);
                let v = [
                    rng.random::<f64>() * 20.0,
                    rng.random::<f64>() * 10.0 - 5.0,
                    0.0,
                ];
                let f = wind.fluid_force(&Cheng, Lift::COMSALT, y, D, v, [0.0; 3]);
                assert!(f.iter().all(|c| c.is_finite()));
                bins.add(y, f[0]).unwrap();
            }
            wind.record_step(&bins).unwrap();
        }
        let r = wind.update(None).unwrap();
        assert!(r.max_change.is_finite());
        assert!(
            wind.node_speeds()
                .iter()
                .all(|u| u.is_finite() && *u >= 0.0)
        );
    }
    // the top of the domain still sees (nearly) the unladen wind
    let top = 699.0 * D;
    let law = u_star / KAPPA * ((top - 12.0 * D) / (D / 30.0)).ln();
    assert!(wind.speed_at(top) <= law * (1.0 + 1e-12));
    assert!(wind.speed_at(top) > 0.5 * law);
}

/// A settled-looking bed: grains on a jittered simple-cubic lattice, 12 layers, spacing 0.95 D
/// (φ ≈ 0.61 for spheres of diameter D).
fn lattice_bed(lx: f64, lz: f64, rng: &mut Pcg64) -> Vec<f64> {
    let a = 0.95 * D;
    let (nx, nz) = ((lx / a) as usize, (lz / a) as usize);
    let mut ys = vec![];
    for layer in 0..12 {
        for _ in 0..nx * nz {
            ys.push(0.5 * D + layer as f64 * a + 0.1 * D * (rng.random::<f64>() - 0.5));
        }
    }
    ys
}

#[test]
fn wind_speed_bed_rule_agrees_with_solid_fraction_rule_within_half_a_diameter() {
    let (lx, lz) = (20.0 * D, 7.5 * D);
    let mut rng = Pcg64::seed_from_u64(21);
    let bed = lattice_bed(lx, lz, &mut rng);
    let top = bed.iter().cloned().fold(0.0, f64::max);
    let mut cfg = WindConfig::new(0.25, D, 200.0 * D, lx * lz).unwrap();
    cfg.bed = BedRule::WindSpeed { fraction: 0.1 };
    cfg.window_steps = 10;
    // start 3 D above the bed: the rule must walk down (one cell per update) and stop there
    cfg.initial_bed_height = top + 3.0 * D;
    let mut wind = WindProfile::new(cfg).unwrap();
    let mut bins = wind.new_stress_bins();
    let mut solid = wind.new_solid_bins();
    for &y in &bed {
        solid.add_sphere(y, 0.5 * D).unwrap();
    }
    let mut reports = vec![];
    for _ in 0..150 {
        loop {
            bins.clear();
            for &y in &bed {
                let f = wind.fluid_force(&Cheng, Lift::Off, y, D, [0.0; 3], [0.0; 3]);
                bins.add(y, f[0]).unwrap();
            }
            if wind.record_step(&bins).unwrap() {
                break;
            }
        }
        reports.push(wind.update(Some(&solid)).unwrap());
    }
    let last = reports.last().unwrap();
    let sf = last.solid_fraction_bed_height.unwrap();
    assert!((sf - top).abs() < 0.6 * D, "solid-fraction h0 {} D", sf / D);
    // The rule flickers between two neighbouring faces: at the upper one the top layer sits
    // below h0, carries no stress, and the rule steps down one cell; there the exposed layer
    // chokes the wind and the rule steps back up. The upper face (where the lineage, whose bed
    // grains always carry stress, would stay) agrees with the solid-fraction rule within half
    // a diameter; the time mean, within 0.75 D (measured 0.68 D for this bed).
    let tail = &reports[100..];
    let (lo, hi) = tail.iter().fold((f64::MAX, f64::MIN), |(a, b), r| {
        (a.min(r.bed_height), b.max(r.bed_height))
    });
    assert!(
        hi - lo <= cfg.grid.dy() * 1.000_001,
        "range {} D",
        (hi - lo) / D
    );
    assert!(
        (hi - sf).abs() <= 0.5 * D,
        "upper h0 {} D vs {} D",
        hi / D,
        sf / D
    );
    let mean = tail.iter().map(|r| r.bed_height).sum::<f64>() / tail.len() as f64;
    assert!(
        (mean - sf).abs() <= 0.75 * D,
        "mean wind-speed h0 {} D vs solid-fraction {} D",
        mean / D,
        sf / D
    );
    // the wind over the bed is the grains' business: it is choked just above h0 and
    // log-like well above
    assert!(wind.speed_at(wind.bed_height() + 40.0 * D) > 3.0);
}

#[test]
fn many_threads_give_the_bit_identical_profile_of_one_thread() {
    fn assert_sync<T: Send + Sync>() {}
    assert_sync::<WindProfile>();
    let mut rng = Pcg64::seed_from_u64(9);
    let ys: Vec<f64> = (0..3000).map(|_| draw_height(&mut rng, 12.0 * D)).collect();
    let run = |threads: usize| {
        let mut cfg = paper_config(0.3);
        cfg.bed = BedRule::Fixed;
        cfg.initial_bed_height = 12.0 * D;
        cfg.window_steps = 5;
        let mut wind = WindProfile::new(cfg).unwrap();
        let mut per_thread = vec![wind.new_stress_bins(); threads];
        for _ in 0..20 {
            for _ in 0..cfg.window_steps {
                let chunk = ys.len().div_ceil(threads);
                std::thread::scope(|s| {
                    for (bins, part) in per_thread.iter_mut().zip(ys.chunks(chunk)) {
                        let w = &wind;
                        s.spawn(move || {
                            bins.clear();
                            for &y in part {
                                let f = w.fluid_force(
                                    &Cheng,
                                    Lift::Off,
                                    y,
                                    D,
                                    [0.3, 0.0, 0.0],
                                    [0.0; 3],
                                );
                                bins.add(y, 1e-2 * f[0]).unwrap();
                            }
                        });
                    }
                });
                let mut step = wind.new_stress_bins();
                // merge in reverse thread order: exactness makes the order irrelevant
                for b in per_thread.iter().rev() {
                    step.merge(b).unwrap();
                }
                wind.record_step(&step).unwrap();
            }
            wind.update(None).unwrap();
        }
        wind.node_speeds()
            .iter()
            .map(|u| u.to_bits())
            .collect::<Vec<u64>>()
    };
    let one = run(1);
    for threads in [2, 3, 8] {
        assert!(run(threads) == one, "{threads} threads differ");
    }
}

#[test]
fn recording_a_whole_window_at_once_equals_recording_each_step() {
    let mut cfg = paper_config(0.3);
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    cfg.window_steps = 7;
    let mut a = WindProfile::new(cfg).unwrap();
    let mut b = WindProfile::new(cfg).unwrap();
    let mut rng = Pcg64::seed_from_u64(4);
    let mut step = a.new_stress_bins();
    let mut whole = b.new_stress_bins();
    for _ in 0..cfg.window_steps {
        step.clear();
        // ranges that move from step to step exercise the partial clear and merge
        let base = 12.0 * D + rng.random::<f64>() * 40.0 * D;
        for _ in 0..50 {
            let y = base + rng.random::<f64>() * 5.0 * D;
            let f = rng.random::<f64>() * 1e-6;
            step.add(y, f).unwrap();
            whole.add(y, f).unwrap();
        }
        a.record_step(&step).unwrap();
    }
    assert!(b.record_steps(&whole, cfg.window_steps).unwrap());
    a.update(None).unwrap();
    b.update(None).unwrap();
    assert!(a.node_speeds() == b.node_speeds());
    assert!(a.grain_stress() == b.grain_stress());
    assert_eq!(a.set_relaxation(1.5), Err(WindError::BadRelaxation(1.5)));
    assert_eq!(a.set_window_steps(0), Err(WindError::EmptyWindow));
    assert!(a.set_relaxation(0.3).is_ok() && a.set_window_steps(10).is_ok());
    assert!(a.set_shear_velocity(0.0).is_err());
}

#[test]
fn iterated_start_reaches_the_fixed_point_of_the_default_relaxation() {
    let mut cfg = paper_config(0.3);
    cfg.bed = BedRule::Fixed;
    cfg.initial_bed_height = 12.0 * D;
    let heights: Vec<f64> = (0..30).map(|i| (13.0 + i as f64) * D).collect();
    // resting grains whose drag is scaled to carry ≈ 0.9 τ at 4 m/s in total
    let boost = 0.9 * 1.174 * 0.09 * cfg.footprint_area
        / (30.0 * drag_force(&Cheng, &cfg.air, D, [4.0, 0.0, 0.0])[0]);
    let load = |w: &WindProfile, bins: &mut GrainStressBins| {
        for &y in &heights {
            let f = w.fluid_force(&Cheng, Lift::Off, y, D, [0.0; 3], [0.0; 3]);
            bins.add(y, boost * f[0])?;
        }
        Ok(())
    };
    let mut fast = WindProfile::new(cfg).unwrap();
    let (it, change) = fast.converge(0.3, 10_000, 1e-10, load).unwrap();
    assert!(change < 1e-10 * 0.3 && it < 10_000, "{it} {change}");
    assert!((fast.config().relaxation - 0.1).abs() == 0.0);
    assert_eq!(fast.steps_in_window(), 0);
    // the default relaxation run long enough lands on the same profile
    let mut slow = WindProfile::new(cfg).unwrap();
    let mut bins = slow.new_stress_bins();
    for _ in 0..600 {
        bins.clear();
        load(&slow, &mut bins).unwrap();
        slow.record_step(&bins).unwrap();
        slow.update(None).unwrap();
    }
    for (a, b) in fast.node_speeds().iter().zip(slow.node_speeds()) {
        assert!((a - b).abs() <= 1e-8 * 0.3, "{a} vs {b}");
    }
    // the grains carried part of the stress: the wind in the layer is reduced
    let y = 20.0 * D;
    assert!(fast.speed_at(y) < 0.9 * fast.unladen_speed_at(y));
}
