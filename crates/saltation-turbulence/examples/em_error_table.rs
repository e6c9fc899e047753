//! Stationary-variance error of Euler–Maruyama against the exact scheme, for
//! the frozen-χ Sawford model at Re_λ = 970 (C0 = a0 = 6), as a markdown table.
//!
//! `cargo run --release -p saltation-turbulence --example em_error_table`
//!
//! The EM numbers are exact properties of the EM recursion
//! x ← (I + A h) x + sqrt(h) B z: its stationary covariance S solves the
//! discrete Lyapunov equation S = M S Mᵀ + h B Bᵀ (no sampling). The exact
//! scheme's column is the residual of Φ Σ Φᵀ + Q = Σ (round-off only).
//! Euler–Maruyama lives only here and in a test, never in the library.

#![allow(clippy::print_stdout)] // an example reports on stdout

use saltation_turbulence::{A0Law, Closure, ModelInputs, SigmaChi2Law};

/// Solves the 3×3 system for (S11, S12, S22) of S = M S Mᵀ + C.
fn discrete_lyapunov(mm: [[f64; 2]; 2], c22: f64) -> Option<[f64; 3]> {
    let [[a, b], [c, d]] = mm;
    // S11 = a²S11 + 2ab S12 + b² S22
    // S12 = ac S11 + (ad + bc) S12 + bd S22
    // S22 = c² S11 + 2cd S12 + d² S22 + c22
    let m = [
        [1.0 - a * a, -2.0 * a * b, -b * b],
        [-a * c, 1.0 - (a * d + b * c), -b * d],
        [-c * c, -2.0 * c * d, 1.0 - d * d],
    ];
    let rhs = [0.0, 0.0, c22];
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d0 = det(m);
    if d0.abs() < 1e-300 {
        return None;
    }
    Some(std::array::from_fn(|k| {
        let mut mk = m;
        for (r, row) in mk.iter_mut().enumerate() {
            row[k] = rhs[r];
        }
        det(mk) / d0
    }))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut inputs = ModelInputs::new(0.05 / 1.174, 1.5e-5, Closure::ReLambda(970.0));
    inputs.a0 = A0Law::Fixed(6.0);
    inputs.sigma_chi2 = SigmaChi2Law::Fixed(0.0);
    let model = inputs.build()?;
    let saw = model.sawford_at(0, 0.0);
    let (p, q) = (1.0 / saw.big_t(), 1.0 / saw.small_t());
    let (su, sa) = (saw.sigma_u2(), saw.sigma_a2());
    println!(
        "| h/t | EM spectral radius | EM var(a) error | EM var(u) error | exact var(a) error | exact var(u) error |"
    );
    println!("|---|---|---|---|---|---|");
    for x in [0.01, 0.1, 0.5, 1.0, 1.5, 1.9, 2.0, 2.5] {
        let h = x * saw.small_t();
        let mm = [[1.0, h], [-p * q * h, 1.0 - (p + q) * h]];
        // Eigenvalues of M: 1 − h/T and 1 − h/t.
        let radius = (1.0 - p * h).abs().max((1.0 - q * h).abs());
        let em = if radius < 1.0 {
            discrete_lyapunov(mm, h * saw.noise_intensity()).map(|s| {
                (
                    format!("{:+.2} %", 100.0 * (s[2] / sa - 1.0)),
                    format!("{:+.2} %", 100.0 * (s[0] / su - 1.0)),
                )
            })
        } else {
            None
        };
        let (ea, eu) = em.unwrap_or(("diverges".into(), "diverges".into()));
        let phi = saw.propagator(h)?;
        let qq = saw.noise_covariance(h)?;
        let s11 = phi[0][0] * phi[0][0] * su + phi[0][1] * phi[0][1] * sa + qq[0];
        let s22 = phi[1][0] * phi[1][0] * su + phi[1][1] * phi[1][1] * sa + qq[2];
        println!(
            "| {x} | {radius:.4} | {ea} | {eu} | {:.1e} | {:.1e} |",
            s22 / sa - 1.0,
            s11 / su - 1.0
        );
    }
    Ok(())
}
