//! saltation-bursts: streaming detector throughput (samples/s) and 8-bit
//! white-pixel counting (pixels/s), one core.
//!
//! `cargo bench -p saltation-benches --bench bursts`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use saltation_bursts::video::WhiteCounter;
use saltation_bursts::{Activity, Burst, Config, Detector, Merge, Rational, SegmentSummary, Sink};

/// Counts what the detector emits, without storing it.
#[derive(Default)]
struct Count {
    bursts: u64,
    size: f64,
}

impl Sink for Count {
    fn burst(&mut self, b: Burst) {
        self.bursts += 1;
        self.size += b.size;
    }
    fn segment(&mut self, _s: SegmentSummary) {}
}

/// `n` samples of noise in [0, 1) with bursts of height ~50 covering about
/// `active` of the time (deterministic LCG).
fn series(n: usize, active: f64) -> Vec<f64> {
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut u = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut x = Vec::with_capacity(n);
    while x.len() < n {
        let len = 1 + (u() * 40.0) as usize;
        let quiet = (len as f64 * (1.0 / active - 1.0) * 2.0 * u()) as usize;
        x.extend((0..quiet).map(|_| u()));
        x.extend((0..len).map(|_| 20.0 + 60.0 * u()));
    }
    x.truncate(n);
    x
}

fn detector_bench(c: &mut Criterion) {
    let n = 1 << 22;
    let mut g = c.benchmark_group("bursts/streaming");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(n as u64));
    // Pure quiet noise: the ceiling of the quiet-run scan.
    let quiet: Vec<f64> = series(n, 0.01).iter().map(|v| v.min(1.0)).collect();
    let level = Config::new(Rational::new(1, 1000).unwrap(), Activity::level(5.0));
    g.bench_function("level_quiet", |b| {
        b.iter(|| {
            let mut det = Detector::new(level.clone()).unwrap();
            let mut out = Count::default();
            det.push_slice(black_box(&quiet), &mut out).unwrap();
            det.finish(&mut out);
            black_box(out.bursts)
        })
    });
    for active in [0.01, 0.1] {
        let x = series(n, active);
        let mut cfg = Config::new(Rational::new(1, 1000).unwrap(), Activity::level(5.0));
        cfg.merge = Merge::quiet_longer_than(Rational::new(5, 1000).unwrap());
        g.bench_function(format!("level_active{active}"), |b| {
            b.iter(|| {
                let mut det = Detector::new(cfg.clone()).unwrap();
                let mut out = Count::default();
                for chunk in x.chunks(65536) {
                    det.push_slice(black_box(chunk), &mut out).unwrap();
                }
                det.finish(&mut out);
                black_box((out.bursts, out.size))
            })
        });
        // The paper's detector at 30 fps (gap 90 frames).
        let paper = Config::carneiro2015(Rational::new(1, 30).unwrap());
        g.bench_function(format!("increment_active{active}"), |b| {
            b.iter(|| {
                let mut det = Detector::new(paper.clone()).unwrap();
                let mut out = Count::default();
                for chunk in x.chunks(65536) {
                    det.push_slice(black_box(chunk), &mut out).unwrap();
                }
                det.finish(&mut out);
                black_box((out.bursts, out.size))
            })
        });
    }
    g.finish();
}

fn pixel_bench(c: &mut Criterion) {
    // A 2-megapixel frame, as the paper's camera.
    let (w, h) = (1920, 1080);
    let mut s = 12345u32;
    let frame: Vec<u8> = (0..w * h)
        .map(|_| {
            s = s.wrapping_mul(1664525).wrapping_add(1013904223);
            let v = (s >> 24) as u8;
            if v > 250 { v } else { v / 20 }
        })
        .collect();
    let counter = WhiteCounter::carneiro2015(w, h).unwrap();
    let mask: Vec<bool> = (0..w * h).map(|i| (i % w) > 100).collect();
    let masked = counter.clone().with_mask(mask).unwrap();
    let grey: Vec<f32> = frame.iter().map(|&v| f32::from(v) / 255.0).collect();
    let mut g = c.benchmark_group("bursts/white_pixels");
    g.measurement_time(Duration::from_secs(3)).sample_size(20);
    g.throughput(Throughput::Elements((w * h) as u64));
    g.bench_function("u8", |b| {
        b.iter(|| counter.count_u8(black_box(&frame)).unwrap())
    });
    g.bench_function("u8_masked", |b| {
        b.iter(|| masked.count_u8(black_box(&frame)).unwrap())
    });
    g.bench_function("f32", |b| {
        b.iter(|| counter.count_f32(black_box(&grey)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, detector_bench, pixel_bench);
criterion_main!(benches);
