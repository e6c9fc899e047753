//! Parameters from physical inputs (turbulence_sde.md §2–§4, §7) and typed errors.

use saltation_turbulence::{
    A0Law, ChiTime, Closure, ModelInputs, PAPER_AIR_DENSITY, SigmaChi2Law, TracerBatch,
    TurbulenceError,
};

const NU: f64 = 1.5e-5;

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

#[test]
fn volumetric_dissipation_is_divided_by_the_air_density() {
    let a = ModelInputs::from_volumetric_dissipation(
        0.05,
        PAPER_AIR_DENSITY,
        NU,
        Closure::ReLambda(970.0),
    )
    .unwrap();
    assert!(rel(a.mean_dissipation, 0.05 / 1.174) < 1e-15);
    assert!(matches!(
        ModelInputs::from_volumetric_dissipation(0.05, 0.0, NU, Closure::ReLambda(970.0)),
        Err(TurbulenceError::NotPositive { .. })
    ));
}

#[test]
fn re_lambda_closure_gives_the_kolmogorov_relations() {
    let eps = 0.04;
    let m = ModelInputs::new(eps, NU, Closure::ReLambda(970.0))
        .build()
        .unwrap();
    assert!(rel(m.sigma_u2(), 970.0 * (NU * eps / 15.0).sqrt()) < 1e-14);
    assert!(rel(m.kolmogorov_time(), (NU / eps).sqrt()) < 1e-15);
    assert!(rel(m.re_lambda(), 970.0) < 1e-14);
    // T_L*/τ_η = 2 Re_λ/(√15 C0) = 83.5 at 970.
    let ratio = m.lagrangian_time() / m.kolmogorov_time();
    assert!(rel(ratio, 2.0 * 970.0 / (15f64.sqrt() * 6.0)) < 1e-14);
    assert!((ratio - 83.5).abs() < 0.05);
    // T_χ defaults to T_L*.
    assert!(rel(m.chi_time(), m.lagrangian_time()) < 1e-15);
}

#[test]
fn the_three_closures_describe_the_same_flow() {
    let eps = 0.03;
    let a = ModelInputs::new(eps, NU, Closure::ReLambda(500.0))
        .build()
        .unwrap();
    let b = ModelInputs::new(eps, NU, Closure::SigmaU(a.sigma_u2().sqrt()))
        .build()
        .unwrap();
    let c = ModelInputs::new(eps, NU, Closure::LagrangianTime(a.lagrangian_time()))
        .build()
        .unwrap();
    for m in [b, c] {
        assert!(rel(m.sigma_u2(), a.sigma_u2()) < 1e-14);
        assert!(rel(m.re_lambda(), 500.0) < 1e-13);
        assert!(rel(m.sigma_chi2(), a.sigma_chi2()) < 1e-13);
    }
}

#[test]
fn sigma_chi2_law_reproduces_the_spec_table() {
    // turbulence_sde.md §3.2: σ_χ² = 0.19 + 0.25 ln(T_L*/τ_η), C0 = 6.
    for (re, s2) in [
        (140.0, 0.81),
        (300.0, 1.00),
        (690.0, 1.21),
        (970.0, 1.30),
        (2000.0, 1.48),
    ] {
        let m = ModelInputs::new(0.04, NU, Closure::ReLambda(re))
            .build()
            .unwrap();
        assert!(
            (m.sigma_chi2() - s2).abs() < 0.006,
            "Re {re}: {}",
            m.sigma_chi2()
        );
    }
}

#[test]
fn a0_is_converted_to_the_conditional_constant() {
    let m = ModelInputs::new(0.04, NU, Closure::ReLambda(970.0))
        .build()
        .unwrap();
    assert!(rel(m.a0(), 5.0 / (1.0 + 110.0 / 970.0)) < 1e-14);
    assert!((m.a0() - 4.49).abs() < 0.01);
    assert!(
        rel(
            m.a0_conditional(),
            m.a0() * (-3.0 * m.sigma_chi2() / 8.0).exp()
        ) < 1e-14
    );
    // Unconditional acceleration variance a0 ν^{-1/2} ε^{3/2}.
    assert!(
        rel(
            m.acceleration_variance(),
            m.a0() * 0.04f64.powf(1.5) / NU.sqrt()
        ) < 1e-13
    );
    let mut i = ModelInputs::new(0.04, NU, Closure::ReLambda(970.0));
    i.a0 = A0Law::Rk62Fit;
    let r = i.build().unwrap();
    assert!((r.a0() - 4.65).abs() < 0.02, "{}", r.a0());
}

#[test]
fn the_small_time_scale_is_near_c0_tau_eta_over_2_a0c() {
    let m = ModelInputs::new(0.04, NU, Closure::ReLambda(970.0))
        .build()
        .unwrap();
    let s = m.sawford_at(0, 0.0);
    let guess = m.c0() * m.kolmogorov_time() / (2.0 * m.a0_conditional());
    assert!(rel(s.small_t(), guess) < 0.02);
    assert!(rel(s.big_t() - s.small_t(), m.lagrangian_time()) < 1e-13);
    // The local time scales follow the local ε = ⟨ε⟩e^χ.
    let hot = m.sawford_at(0, 2.0);
    assert!(
        rel(
            hot.big_t() - hot.small_t(),
            m.lagrangian_time() * (-2.0f64).exp()
        ) < 1e-13
    );
    assert!(rel(hot.sigma_a2(), m.conditional_acceleration_variance(0, 2.0)) < 1e-13);
}

#[test]
fn invalid_inputs_are_typed_errors() {
    let ok = ModelInputs::new(0.04, NU, Closure::ReLambda(970.0));
    let cases: Vec<ModelInputs> = vec![
        ModelInputs {
            mean_dissipation: 0.0,
            ..ok
        },
        ModelInputs {
            mean_dissipation: -1.0,
            ..ok
        },
        ModelInputs {
            mean_dissipation: f64::NAN,
            ..ok
        },
        ModelInputs {
            mean_dissipation: f64::INFINITY,
            ..ok
        },
        ModelInputs {
            viscosity: 0.0,
            ..ok
        },
        ModelInputs {
            closure: Closure::ReLambda(0.0),
            ..ok
        },
        ModelInputs {
            closure: Closure::SigmaU(-1.0),
            ..ok
        },
        ModelInputs {
            closure: Closure::LagrangianTime(f64::NAN),
            ..ok
        },
        ModelInputs { c0: 0.0, ..ok },
        ModelInputs {
            a0: A0Law::Fixed(-4.5),
            ..ok
        },
        ModelInputs {
            sigma_chi2: SigmaChi2Law::Fixed(-0.1),
            ..ok
        },
        ModelInputs {
            chi_time: ChiTime::Seconds(0.0),
            ..ok
        },
        ModelInputs {
            chi_time: ChiTime::LagrangianTimes(f64::INFINITY),
            ..ok
        },
        ModelInputs {
            anisotropy: [1.0, 0.0, 1.0],
            ..ok
        },
    ];
    for c in cases {
        assert!(c.build().is_err(), "{c:?}");
    }
    // At very low Re the refined law goes negative: a typed error, not a clamp.
    let low = ModelInputs {
        closure: Closure::ReLambda(2.0),
        ..ok
    };
    assert!(matches!(
        low.build(),
        Err(TurbulenceError::SigmaChi2Negative { .. })
    ));
    let low_fixed = ModelInputs {
        sigma_chi2: SigmaChi2Law::Fixed(0.2),
        ..low
    };
    assert!(low_fixed.build().is_ok());
}

#[test]
fn zero_dissipation_is_an_error_and_extreme_dissipation_is_an_error_or_finite() {
    let ok = ModelInputs::new(0.04, NU, Closure::ReLambda(970.0));
    assert!(matches!(
        ModelInputs {
            mean_dissipation: 0.0,
            ..ok
        }
        .build(),
        Err(TurbulenceError::NotPositive { .. })
    ));
    // Out of f64 range: a typed error.
    for eps in [1e300, 1e-300] {
        assert!(
            matches!(
                ModelInputs {
                    mean_dissipation: eps,
                    ..ok
                }
                .build(),
                Err(TurbulenceError::DerivedOutOfRange { .. })
            ),
            "eps = {eps}"
        );
    }
    // Huge but representable (1e8 m²/s³, 1e-12 m²/s³): finite, stationary stepping.
    for eps in [1e8, 1e-12] {
        let m = ModelInputs {
            mean_dissipation: eps,
            ..ok
        }
        .build()
        .unwrap();
        let mut b = TracerBatch::new(m, 64, 1);
        for k in [1e-9, 1e-3, 1.0, 1e3] {
            b.step(k * m.kolmogorov_time()).unwrap();
        }
        for c in 0..3 {
            assert!(
                b.velocity(c)
                    .iter()
                    .chain(b.acceleration(c))
                    .all(|x| x.is_finite())
            );
        }
    }
}

#[test]
fn zero_sigma_chi2_is_the_pure_sawford_model() {
    let mut i = ModelInputs::new(0.04, NU, Closure::ReLambda(970.0));
    i.sigma_chi2 = SigmaChi2Law::Fixed(0.0);
    let m = i.build().unwrap();
    assert!(rel(m.a0_conditional(), m.a0()) < 1e-15);
    let mut b = TracerBatch::new(m, 16, 3);
    b.step(0.01).unwrap();
    assert!(b.chi().iter().all(|&c| c.abs() < 1e-300));
    assert!((m.acceleration_flatness() - 3.0).abs() < 1e-15);
}
