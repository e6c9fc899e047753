//! N1 (binary normal collision), oblique impacts against the Coulomb limits, N6 (elastic gas).

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_dem::{ContactLaw, LinearSpringDashpot, Particles, SimBox, SimConfig, Simulation};

const RHO: f64 = 2650.0;
const D: f64 = 2e-4;

fn config(dt: f64) -> SimConfig {
    SimConfig {
        dt: Some(dt),
        ..SimConfig::default()
    }
}

/// Two spheres approaching head-on; returns (measured e, measured tc).
fn binary(r1: f64, r2: f64, e: f64) -> (f64, f64, f64) {
    let law = LinearSpringDashpot::new(1e4, e, 0.5).unwrap();
    let mut p = Particles::new();
    let y = 50.0 * D;
    let gap = 0.02 * D;
    p.push(DVec3::new(10.0 * D, y, 5.0 * D), r1, RHO).unwrap();
    p.push(DVec3::new(10.0 * D + r1 + r2 + gap, y, 5.0 * D), r2, RHO)
        .unwrap();
    let v = 1.0;
    p.velocity_mut()[0] = DVec3::new(0.5 * v, 0.0, 0.0);
    p.velocity_mut()[1] = DVec3::new(-0.5 * v, 0.0, 0.0);
    let (m1, m2) = (p.mass()[0], p.mass()[1]);
    let meff = m1 * m2 / (m1 + m2);
    let tc = law.contact_time(meff, r1 * r2 / (r1 + r2), v);
    let dt = tc / 400.0;
    let b = SimBox::new(40.0 * D, 100.0 * D, 10.0 * D).unwrap();
    let mut sim = Simulation::new(p, b, law, config(dt)).unwrap();
    let overlap = |s: &Simulation| {
        let x = s.particles().position();
        r1 + r2 - (x[1] - x[0]).length()
    };
    let steps = (20.0 * tc / dt) as usize;
    let (e_meas, tc_meas) =
        head_on_outcome(&mut sim, overlap, v, |s| s.step_count() < steps as u64);
    (e_meas, tc_meas, tc)
}

/// Steps a head-on collision of particles 0 and 1 while `go` holds; returns
/// the measured restitution (relative speed after / `v`) and the contact time
/// (zero crossings of `overlap`, linearly interpolated between steps).
fn head_on_outcome<L: ContactLaw>(
    sim: &mut Simulation<L>,
    overlap: impl Fn(&Simulation<L>) -> f64,
    v: f64,
    go: impl Fn(&Simulation<L>) -> bool,
) -> (f64, f64) {
    let dt = sim.dt();
    let (mut t_in, mut t_out) = (None, None);
    let mut prev = overlap(sim);
    while go(sim) {
        sim.step(&mut []);
        let o = overlap(sim);
        let t = sim.time();
        if prev <= 0.0 && o > 0.0 && t_in.is_none() {
            t_in = Some(t - dt * o / (o - prev));
        }
        if prev > 0.0 && o <= 0.0 && t_in.is_some() && t_out.is_none() {
            t_out = Some(t - dt * o / (o - prev));
        }
        prev = o;
    }
    let vrel = sim.particles().velocity()[1].x - sim.particles().velocity()[0].x;
    (vrel / v, t_out.unwrap() - t_in.unwrap())
}

#[test]
fn n1_binary_collision_matches_restitution_and_contact_time_within_one_percent() {
    for &(r1, r2) in &[(0.5 * D, 0.5 * D), (0.3 * D, 0.7 * D)] {
        for &e in &[0.9, 0.95] {
            let (e_meas, tc_meas, tc) = binary(r1, r2, e);
            eprintln!(
                "N1: r1 {r1:e} r2 {r2:e} e {e}: e_meas {e_meas}, tc_meas/tc {}",
                tc_meas / tc
            );
            assert!(
                (e_meas / e - 1.0).abs() < 0.01,
                "e: measured {e_meas}, target {e} (r1 {r1}, r2 {r2})"
            );
            assert!(
                (tc_meas / tc - 1.0).abs() < 0.01,
                "tc: measured {tc_meas}, formula {tc}"
            );
        }
    }
}

#[test]
fn clipped_normal_force_never_attracts_so_low_restitution_rebounds_faster_than_the_formula() {
    // The no-attraction clip ends the contact early; the formula e is only reached for e near 1.
    let (e_meas, _, _) = binary(0.5 * D, 0.5 * D, 0.5);
    eprintln!("clip: target e 0.5, measured {e_meas}");
    assert!(e_meas > 0.5 && e_meas < 0.6);
}

#[test]
fn n1_wall_collision_uses_the_grain_mass_and_matches_restitution() {
    let law = LinearSpringDashpot::new(1e4, 0.9, 0.5).unwrap();
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, 0.52 * D, 5.0 * D), 0.5 * D, RHO)
        .unwrap();
    p.velocity_mut()[0] = DVec3::new(0.0, -1.0, 0.0);
    let tc = law.contact_time(p.mass()[0], 0.5 * D, 1.0);
    let b = SimBox::new(10.0 * D, 10.0 * D, 10.0 * D).unwrap();
    let mut sim = Simulation::new(p, b, law, config(tc / 400.0)).unwrap();
    for _ in 0..4000 {
        sim.step(&mut []);
    }
    let vy = sim.particles().velocity()[0].y;
    assert!((vy / 0.9 - 1.0).abs() < 0.01, "rebound speed {vy}");
}

/// A sphere hits the bottom wall with normal speed `vn` and tangential speed `vt`;
/// returns (tangential velocity of the centre, ω_z r, normal rebound speed) after.
fn oblique(vn: f64, vt: f64, mu: f64) -> (f64, f64, f64, f64) {
    let law = LinearSpringDashpot::new(1e4, 0.9, mu).unwrap();
    let r = 0.5 * D;
    let mut p = Particles::new();
    p.push(DVec3::new(5.0 * D, r * 1.01, 5.0 * D), r, RHO)
        .unwrap();
    p.velocity_mut()[0] = DVec3::new(vt, -vn, 0.0);
    let m = p.mass()[0];
    let tc = law.contact_time(m, r, vn);
    let b = SimBox::new(10.0 * D, 10.0 * D, 10.0 * D).unwrap();
    let mut sim = Simulation::new(p, b, law, config(tc / 400.0)).unwrap();
    while sim.time() < 10.0 * tc {
        sim.step(&mut []);
    }
    let v = sim.particles().velocity()[0];
    let w = sim.particles().angular_velocity()[0];
    let wn = 1.0 / (1.0 - (law.normal_damping(m) / (2.0 * m)).powi(2) / (law.kn() / m)).sqrt();
    (v.x, w.z * r, v.y, wn)
}

#[test]
fn oblique_impact_in_the_sliding_limit_matches_the_coulomb_impulse() {
    let (vn, vt, mu, e) = (1.0, 5.0, 0.5, 0.9);
    let (vx, wr, vy, _) = oblique(vn, vt, mu);
    let j = mu * (1.0 + e) * vn; // tangential impulse per mass
    assert!((vy / (e * vn) - 1.0).abs() < 0.01, "normal rebound {vy}");
    assert!(
        ((vx - (vt - j)) / j).abs() < 0.01,
        "vx {vx}, expected {}",
        vt - j
    );
    // Angular impulse: I Δω = r m j → ω r = (5/2) j, spinning forward (ω_z < 0 for +x sliding).
    assert!(
        ((-wr) / (2.5 * j) - 1.0).abs() < 0.01,
        "ω r {wr}, expected {}",
        -2.5 * j
    );
}

#[test]
fn oblique_impact_in_the_sticking_limit_reverses_the_contact_point_velocity() {
    // With kt = 2/7 kn the tangential oscillator has the normal frequency; without
    // slip it turns over by the phase ω_n tc = π ω_n/ω_d during the contact.
    let (vn, vt) = (1.0, 0.1);
    let (vx, wr, _, ratio) = oblique(vn, vt, 100.0);
    let contact_point = vx + wr; // v_x − (ω × r n)_x with n = +y: v_x + ω_z r
    let expected = (std::f64::consts::PI * ratio).cos() * vt;
    assert!(
        ((contact_point - expected) / vt).abs() < 0.01,
        "contact-point velocity {contact_point}, expected {expected}"
    );
    // Moment of the tangential impulse about the contact point is zero: v_x − (2/5) ω r is conserved.
    assert!(((vx - 0.4 * wr) - vt).abs() < 1e-9 * vt.max(1.0));
}

#[test]
fn oblique_impact_never_exceeds_the_coulomb_bound() {
    for &vt in &[0.05, 0.2, 0.5, 1.0, 2.0, 5.0] {
        let (vn, mu, e) = (1.0, 0.5, 0.9);
        let (vx, _, _, _) = oblique(vn, vt, mu);
        assert!(
            vt - vx <= mu * (1.0 + e) * vn * 1.01,
            "tangential impulse beyond μ(1+e)vn at vt = {vt}"
        );
    }
}

#[test]
fn n6_elastic_frictionless_gas_conserves_energy_to_1e_4_over_1e5_steps() {
    let law = LinearSpringDashpot::new(1e4, 1.0, 0.0).unwrap();
    let b = SimBox::new(8.0 * D, 8.0 * D, 8.0 * D)
        .unwrap()
        .with_top_wall(true);
    let mut rng = Pcg64::seed_from_u64(6);
    let mut p = Particles::new();
    for ix in 0..4 {
        for iy in 0..4 {
            for iz in 0..4 {
                let x = DVec3::new(
                    ix as f64 * 2.0 + 1.0,
                    iy as f64 * 2.0 + 1.0,
                    iz as f64 * 2.0 + 1.0,
                ) * D;
                let i = p
                    .push(x, 0.5 * D * rng.random_range(0.8..1.2), RHO)
                    .unwrap();
                p.velocity_mut()[i] = DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
            }
        }
    }
    let m = p.mass()[0];
    let tc = law.contact_time(0.5 * m, 0.25 * D, 1.0);
    let mut sim = Simulation::new(p, b, law, config(tc / 50.0)).unwrap();
    let e0 = sim.particles().kinetic_energy() + sim.elastic_energy();
    let mut contacts = 0usize;
    for _ in 0..100_000 {
        sim.step(&mut []);
        contacts += sim
            .particles()
            .force()
            .iter()
            .filter(|f| f.length_squared() > 0.0)
            .count();
    }
    let e1 = sim.particles().kinetic_energy() + sim.elastic_energy();
    // Many particle-steps in contact: the gas really collides.
    assert!(
        contacts > 10_000,
        "only {contacts} particle-steps in contact"
    );
    eprintln!(
        "N6: relative energy drift {:e}, {contacts} particle-steps in contact",
        (e1 - e0) / e0
    );
    assert!(
        ((e1 - e0) / e0).abs() < 1e-4,
        "relative energy drift {}",
        (e1 - e0) / e0
    );
}

/// Head-on collision of two 200 µm grains under Hertz–Mindlin; returns (e, tc measured, tc formula).
fn binary_hertz(e: f64, v: f64) -> (f64, f64, f64) {
    use saltation_dem::HertzMindlin;
    let law = HertzMindlin::new(1e8, 0.25, e, 0.5).unwrap();
    let r = 0.5 * D;
    let mut p = Particles::new();
    p.push(DVec3::new(10.0 * D, 50.0 * D, 5.0 * D), r, RHO)
        .unwrap();
    p.push(DVec3::new(11.001 * D, 50.0 * D, 5.0 * D), r, RHO)
        .unwrap();
    p.velocity_mut()[0] = DVec3::new(0.5 * v, 0.0, 0.0);
    p.velocity_mut()[1] = DVec3::new(-0.5 * v, 0.0, 0.0);
    let meff = 0.5 * p.mass()[0];
    let tc = law.contact_time(meff, 0.5 * r, v);
    let dt = tc / 400.0;
    let b = SimBox::new(40.0 * D, 100.0 * D, 10.0 * D).unwrap();
    let mut sim = Simulation::new(p, b, law, config(dt)).unwrap();
    let overlap = |s: &Simulation<HertzMindlin>| {
        2.0 * r - (s.particles().position()[1] - s.particles().position()[0]).length()
    };
    let until = 10.0 * tc + 0.001 * D / v;
    let (e_meas, tc_meas) = head_on_outcome(&mut sim, overlap, v, |s| s.time() < until);
    (e_meas, tc_meas, tc)
}

#[test]
fn hertz_mindlin_elastic_collision_matches_hertz_contact_time() {
    let (e, tc_meas, tc) = binary_hertz(1.0, 1.0);
    eprintln!("Hertz e=1: e {e}, tc_meas/tc {}", tc_meas / tc);
    assert!((e - 1.0).abs() < 1e-3);
    assert!((tc_meas / tc - 1.0).abs() < 0.01);
}

#[test]
fn hertz_mindlin_restitution_is_close_to_target_and_speed_independent() {
    let (e1, _, _) = binary_hertz(0.9, 0.5);
    let (e2, _, _) = binary_hertz(0.9, 5.0);
    eprintln!("Hertz e=0.9: e at 0.5 m/s {e1}, at 5 m/s {e2}");
    assert!((e1 / 0.9 - 1.0).abs() < 0.03 && (e2 / 0.9 - 1.0).abs() < 0.03);
    assert!((e1 - e2).abs() < 0.005);
}
