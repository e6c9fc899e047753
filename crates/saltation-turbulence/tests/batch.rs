//! Batch stepping: reproducible per-tracer streams, thread-count independence,
//! subsets, the caller's generator, and steps from 1e-9 to 1e3 τ_η.

use rand::SeedableRng;
use saltation_turbulence::{
    Closure, ModelInputs, TracerBatch, TracerModel, TurbulenceError, tracer_rng,
};

fn model() -> TracerModel {
    ModelInputs::new(0.05 / 1.174, 1.5e-5, Closure::ReLambda(970.0))
        .build()
        .unwrap()
}

fn run(threads: usize, n: usize, subset: Option<&[usize]>) -> TracerBatch {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let m = model();
        let mut b = TracerBatch::new(m, n, 2015);
        for k in 0..20 {
            let h = [1e-6, 1e-3, 0.05, 3.0][k % 4];
            match subset {
                Some(idx) => b.step_indices(h, idx).unwrap(),
                None => b.step(h).unwrap(),
            }
        }
        b
    })
}

fn bits(b: &TracerBatch) -> Vec<u64> {
    (0..3)
        .flat_map(|c| b.velocity(c).iter().chain(b.acceleration(c)))
        .chain(b.chi())
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn batch_is_bit_identical_for_any_thread_count() {
    let n = 5000;
    let reference = bits(&run(1, n, None));
    for threads in [2, 3, 4] {
        assert_eq!(bits(&run(threads, n, None)), reference, "{threads} threads");
    }
    let idx: Vec<usize> = (0..n).filter(|i| i % 3 != 1).collect();
    let sub = bits(&run(1, n, Some(&idx)));
    for threads in [2, 4] {
        assert_eq!(
            bits(&run(threads, n, Some(&idx))),
            sub,
            "subset, {threads} threads"
        );
    }
}

#[test]
fn tracer_i_follows_its_own_documented_stream() {
    let m = model();
    let mut b = TracerBatch::new(m, 10, 99);
    b.step(1e-4).unwrap();
    b.step(0.2).unwrap();
    for i in 0..10 {
        let mut rng = tracer_rng(99, i as u64);
        let mut s = m.stationary_state(&mut rng);
        m.step(&mut s, 1e-4, &mut rng).unwrap();
        m.step(&mut s, 0.2, &mut rng).unwrap();
        assert_eq!(b.state(i).unwrap(), s, "tracer {i}");
    }
}

#[test]
fn subset_stepping_moves_only_the_listed_tracers() {
    let m = model();
    let mut all = TracerBatch::new(m, 3000, 5);
    let mut sub = all.clone();
    let idx: Vec<usize> = (0..3000).filter(|i| i % 7 == 0).collect();
    all.step(1e-3).unwrap();
    sub.step_indices(1e-3, &idx).unwrap();
    let fresh = TracerBatch::new(m, 3000, 5);
    for i in 0..3000 {
        if i % 7 == 0 {
            assert_eq!(sub.state(i), all.state(i));
        } else {
            assert_eq!(sub.state(i), fresh.state(i));
        }
    }
    // Stepping every index through the list is the same as stepping all.
    let every: Vec<usize> = (0..3000).collect();
    let mut by_list = TracerBatch::new(m, 3000, 5);
    by_list.step_indices(1e-3, &every).unwrap();
    assert_eq!(bits(&by_list), bits(&all));
}

#[test]
fn bad_index_lists_and_steps_are_typed_errors() {
    let mut b = TracerBatch::new(model(), 10, 1);
    let before = bits(&b);
    assert!(matches!(
        b.step_indices(1e-3, &[1, 1]),
        Err(TurbulenceError::IndicesNotIncreasing { .. })
    ));
    assert!(matches!(
        b.step_indices(1e-3, &[3, 2]),
        Err(TurbulenceError::IndicesNotIncreasing { .. })
    ));
    assert!(matches!(
        b.step_indices(1e-3, &[3, 10]),
        Err(TurbulenceError::IndexOutOfRange { .. })
    ));
    for h in [-1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(b.step(h), Err(TurbulenceError::InvalidStep(_))));
    }
    assert_eq!(bits(&b), before, "a rejected call changes nothing");
    assert!(b.step_indices(1e-3, &[]).is_ok());
    assert!(b.step(0.0).is_ok());
}

#[test]
fn caller_generator_gives_a_reproducible_sequence() {
    let m = model();
    let go = || {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut b = TracerBatch::with_rng(m, 50, 0, &mut rng);
        for _ in 0..5 {
            b.step_with_rng(1e-3, &mut rng).unwrap();
        }
        // Also through a trait object.
        let dynrng: &mut dyn rand::Rng = &mut rng;
        b.step_with_rng(1e-3, dynrng).unwrap();
        bits(&b)
    };
    assert_eq!(go(), go());
}

#[test]
fn steps_from_1e_minus_9_to_1e3_kolmogorov_times_stay_finite() {
    let m = model();
    let tau = m.kolmogorov_time();
    let mut b = TracerBatch::new(m, 2000, 8);
    let mut x = 1e-9;
    while x <= 1e3 {
        b.step(x * tau).unwrap();
        for c in 0..3 {
            assert!(
                b.velocity(c)
                    .iter()
                    .chain(b.acceleration(c))
                    .all(|v| v.is_finite()),
                "h = {x} tau"
            );
        }
        assert!(b.chi().iter().all(|v| v.is_finite()));
        x *= 10.0;
    }
}

#[test]
fn resize_adds_tracers_as_if_the_batch_had_been_created_larger() {
    let m = model();
    let mut b = TracerBatch::new(m, 10, 4);
    b.step(1e-3).unwrap();
    b.resize(25);
    let fresh = TracerBatch::new(m, 25, 4);
    for i in 10..25 {
        assert_eq!(b.state(i), fresh.state(i));
    }
    b.resize(5);
    assert_eq!(b.len(), 5);
}

#[test]
fn subcycled_tracers_interpolate_hold_when_inactive_and_reject_bad_times() {
    use saltation_turbulence::SubcycledBatch;
    let m = model();
    let h = 1e-3;
    let mut sc = SubcycledBatch::new(TracerBatch::new(m, 50, 9), h, 0.0).unwrap();
    let start = sc.batch().clone();
    // Only even tracers are active in the next interval.
    let active: Vec<usize> = (0..50).step_by(2).collect();
    assert_eq!(sc.advance_to(1.5 * h, Some(&active)).unwrap(), 1);
    let (t0, t1) = sc.interval();
    assert!((t0 - h).abs() < 1e-18 && (t1 - 2.0 * h).abs() < 1e-18);
    let vb = |v: [f64; 3]| v.map(f64::to_bits);
    for i in 0..50 {
        let u0 = vb(sc.velocity_at(i, t0).unwrap());
        let um = vb(sc.velocity_at(i, 0.5 * (t0 + t1)).unwrap());
        let u1 = vb(sc.velocity_at(i, t1).unwrap());
        assert_eq!(u1, vb(sc.batch().state(i).unwrap().u));
        if i % 2 == 1 {
            // Held exactly over the interval.
            assert_eq!(u0, um);
            assert_eq!(u0, u1);
        } else {
            assert_ne!(u0, u1);
        }
    }
    // Odd tracers were held, even ones stepped once more.
    let mut once = start.clone();
    once.step(h).unwrap();
    assert_eq!(sc.batch().state(1), start.state(1));
    assert_eq!(sc.batch().state(0), once.state(0));
    assert!(sc.velocity_at(0, 3.0 * h).is_err());
    assert!(sc.velocity_at(0, 0.5 * h).is_err());
    assert!(sc.velocity_at(50, t1).is_err());
    assert!(sc.advance_to(f64::NAN, None).is_err());
    assert!(SubcycledBatch::new(start, 0.0, 0.0).is_err());
    sc.resize(60);
    let u_new = vb(sc.velocity_at(55, t0).unwrap());
    assert_eq!(u_new, vb(sc.velocity_at(55, t1).unwrap()));
}
