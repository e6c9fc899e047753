//! The time-step rule and the smallest pair (saltation_physics.md §4): with the
//! paper defaults (kn = 500 N/m, e = 0.9, dt = 1e-6 s) the D-pair has
//! tc/dt ≈ 10.5 but a 0.55 D pair, the smallest of the truncated size
//! distribution, only ≈ 4.3. These tests measure what that costs in
//! restitution and contact time (figures in docs/validation.md) and bound it.

use glam::DVec3;
use saltation_dem::{ContactLaw, LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation};

const RHO: f64 = 2650.0;
const D: f64 = 2e-4;

/// Head-on collision of diameters `d1`, `d2` at 1 m/s closing speed with the
/// paper's contacts at time step `dt`, first touching at the fraction `phase`
/// of a step; returns (e_meas / e, tc_meas / tc, tc / dt, min_contact_time).
fn collide(d1: f64, d2: f64, dt: f64, phase: f64) -> (f64, f64, f64, f64) {
    let e = 0.9;
    let law = LinearSpringDashpot::new(500.0, e, 0.5).unwrap();
    let (r1, r2) = (0.5 * d1, 0.5 * d2);
    let mut p = Particles::new();
    let y = 50.0 * D;
    p.push(DVec3::new(10.0 * D, y, 5.0 * D), r1, RHO).unwrap();
    let v = 1.0;
    // Start just apart: ten steps' travel plus `phase` of one.
    let gap = (10.0 + phase) * v * dt;
    p.push(DVec3::new(10.0 * D + r1 + r2 + gap, y, 5.0 * D), r2, RHO)
        .unwrap();
    p.velocity_mut()[0] = DVec3::new(0.5 * v, 0.0, 0.0);
    p.velocity_mut()[1] = DVec3::new(-0.5 * v, 0.0, 0.0);
    // Forty D-grains at rest far away make the mean-radius pair of the
    // time-step rule a D-pair, as in a bed (no forcing: they stay put).
    for k in 0..40 {
        let x = DVec3::new(
            (1.0 + 2.0 * (k % 20) as f64) * D,
            (10.0 + 2.0 * (k / 20) as f64) * D,
            5.0 * D,
        );
        p.push(x, 0.5 * D, RHO).unwrap();
    }
    let (m1, m2) = (p.mass()[0], p.mass()[1]);
    let tc = law.contact_time(m1 * m2 / (m1 + m2), r1 * r2 / (r1 + r2), v);
    let b = SimBox::new(40.0 * D, 100.0 * D, 10.0 * D).unwrap();
    let config = SimConfig {
        dt: Some(dt),
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(p, b, law, config).unwrap();
    let min_tc = sim.min_contact_time();
    let overlap = |s: &Simulation| {
        let x = s.particles().position();
        r1 + r2 - (x[1] - x[0]).length()
    };
    let (mut t_in, mut t_out) = (None, None);
    let mut prev = overlap(&sim);
    while t_out.is_none() && sim.time() < 100.0 * tc {
        sim.step(&mut []);
        let o = overlap(&sim);
        let t = sim.time();
        // Linear interpolation of the zero crossings of the overlap.
        if prev <= 0.0 && o > 0.0 && t_in.is_none() {
            t_in = Some(t - dt * o / (o - prev));
        }
        if prev > 0.0 && o <= 0.0 && t_in.is_some() {
            t_out = Some(t - dt * o / (o - prev));
        }
        prev = o;
    }
    let vrel = sim.particles().velocity()[1].x - sim.particles().velocity()[0].x;
    (
        vrel / v / e,
        (t_out.unwrap() - t_in.unwrap()) / tc,
        tc / dt,
        min_tc,
    )
}

#[test]
fn min_contact_time_is_the_contact_time_of_the_two_lightest_grains() {
    for (d1, d2) in [(0.55 * D, 0.55 * D), (0.55 * D, D), (D, D)] {
        let (_, _, ratio, min_tc) = collide(d1, d2, 1e-6, 0.5);
        assert_eq!((min_tc / 1e-6).to_bits(), ratio.to_bits(), "{d1} {d2}");
    }
}

#[test]
fn small_pairs_at_the_paper_time_step_keep_restitution_and_contact_time_within_bounds() {
    // Reference: the D-pair at tc/dt ≈ 10.5, the rule's regime.
    let dt = 1e-6;
    let mut rows = Vec::new();
    for (name, d1, d2) in [
        ("1 D – 1 D", D, D),
        ("0.55 D – 1 D", 0.55 * D, D),
        ("0.55 D – 0.55 D", 0.55 * D, 0.55 * D),
    ] {
        // The worst over 16 phases of the first touch within a step.
        let (mut steps, mut e_worst, mut tc_worst) = (0.0, 1.0, 1.0);
        let (mut e_mean, mut tc_mean) = (0.0, 0.0);
        for k in 0..16 {
            let (e_ratio, tc_ratio, s, _) = collide(d1, d2, dt, k as f64 / 16.0);
            steps = s;
            e_mean += e_ratio / 16.0;
            tc_mean += tc_ratio / 16.0;
            if (e_ratio - 1.0).abs() > (e_worst - 1.0_f64).abs() {
                e_worst = e_ratio;
            }
            if (tc_ratio - 1.0).abs() > (tc_worst - 1.0_f64).abs() {
                tc_worst = tc_ratio;
            }
        }
        eprintln!(
            "{name}: tc/dt {steps:.2}; e_meas/e − 1: mean {:+.4}, worst {:+.4}; tc_meas/tc − 1: mean {:+.4}, worst {:+.4}",
            e_mean - 1.0,
            e_worst - 1.0,
            tc_mean - 1.0,
            tc_worst - 1.0
        );
        rows.push((steps, e_worst, tc_worst));
    }
    // Same resolution check as the tc/dt ≥ 8 rule is meant to guarantee for the D-pair.
    assert!(rows[0].0 > 10.0 && rows[2].0 < 4.5);
    for (steps, e_ratio, tc_ratio) in rows {
        // Bounds: the worst-phase errors measured at this commit
        // (docs/validation.md), rounded up: 1.6 % / 0.9 % for the D-pair,
        // 5.2 % / 2.5 % (0.55 D – 1 D) and 3.5 % / 3.8 % (0.55 D – 0.55 D).
        let (e_tol, tc_tol) = if steps > 8.0 {
            (0.02, 0.01)
        } else {
            (0.06, 0.04)
        };
        assert!(
            (e_ratio - 1.0).abs() < e_tol,
            "tc/dt {steps}: e ratio {e_ratio}"
        );
        assert!(
            (tc_ratio - 1.0).abs() < tc_tol,
            "tc/dt {steps}: tc ratio {tc_ratio}"
        );
    }
}
