//! Fits a power law to a file of numbers (one per line) and prints one line:
//! `xmin alpha ks loglik ntail sigma seconds p seconds_bootstrap` (p = -1 without REPS). Used by the peer comparison
//! scripts in `benches/powerlaw/`.
//!
//! `cargo run --release -p saltation-powerlaw --example fit_file -- c|d two-sided|clauset MIN_TAIL FILE [REPS SEED]`
#![allow(clippy::print_stdout)]

use saltation_powerlaw::{BootstrapOptions, FitOptions, Fitter, KsConvention, bootstrap_p};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 && args.len() != 7 {
        return Err("usage: fit_file c|d two-sided|clauset MIN_TAIL FILE [REPS SEED]".into());
    }
    let text = std::fs::read_to_string(&args[4])?;
    let sample: Vec<f64> = text
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()?;
    let mut opts = if args[1] == "d" {
        FitOptions::discrete()
    } else {
        FitOptions::continuous()
    };
    opts.ks = if args[2] == "clauset" {
        KsConvention::Clauset
    } else {
        KsConvention::TwoSided
    };
    opts.min_tail = args[3].parse()?;
    let mut fitter = Fitter::new();
    let t0 = std::time::Instant::now();
    let f = fitter.fit(&sample, &opts)?;
    let secs = t0.elapsed().as_secs_f64();
    let (p, boot_secs) = if args.len() == 7 {
        let b = BootstrapOptions {
            reps: args[5].parse()?,
            seed: args[6].parse()?,
        };
        let t1 = std::time::Instant::now();
        let r = bootstrap_p(&sample, &f, &opts, &b)?;
        (r.p, t1.elapsed().as_secs_f64())
    } else {
        (-1.0, 0.0)
    };
    println!(
        "{:.17e} {:.17e} {:.17e} {:.17e} {} {:.17e} {:.6} {} {:.6}",
        f.dist.xmin, f.dist.alpha, f.ks, f.loglik, f.ntail, f.sigma, secs, p, boot_secs
    );
    Ok(())
}
