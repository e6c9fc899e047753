//! The image-pipeline hard cases of `shared/docs/bursts.md` §6.6.

use saltation_bursts::BurstError;
use saltation_bursts::video::{
    GreyWeights, WhiteCounter, histogram_u8, limited_range_luma_to_grey, otsu_level, rgb8_to_grey,
};

#[test]
fn u8_grey_15_is_black_and_16_is_white_at_0_06() {
    let c = WhiteCounter::carneiro2015(1, 2).unwrap();
    assert_eq!(c.count_u8(&[15, 16]).unwrap(), 1);
    assert_eq!(c.count_f32(&[15.0 / 255.0, 16.0 / 255.0]).unwrap(), 1);
    // The level itself is black (strict >).
    assert_eq!(c.count_f32(&[0.06, 0.0600001]).unwrap(), 1);
}

#[test]
fn red_pixels_under_rec601_and_rec709() {
    let mut g = Vec::new();
    rgb8_to_grey(&[255, 0, 0], GreyWeights::Rec601, &mut g).unwrap();
    assert!((g[0] - 0.2989).abs() < 1e-6);
    rgb8_to_grey(&[255, 0, 0], GreyWeights::Rec709, &mut g).unwrap();
    assert!((g[0] - 0.2126).abs() < 1e-6);
    let c = WhiteCounter::carneiro2015(2, 1).unwrap();
    let frame = [255, 0, 0, 60, 0, 0];
    assert_eq!(
        c.count_rgb8(&frame, GreyWeights::Rec601, &mut g).unwrap(),
        2
    );
    assert!((g[1] - 0.0703).abs() < 1e-4);
    assert_eq!(
        c.count_rgb8(&frame, GreyWeights::Rec709, &mut g).unwrap(),
        1
    );
    assert!((g[1] - 0.0500).abs() < 1e-4);
}

#[test]
fn limited_range_black_is_not_white_after_normalisation() {
    let y = vec![16u8; 64];
    let c = WhiteCounter::carneiro2015(8, 8).unwrap();
    // Regression guard: read as full range, every pixel would be white.
    assert_eq!(c.count_u8(&y).unwrap(), 64);
    let mut g = Vec::new();
    limited_range_luma_to_grey(&y, &mut g);
    assert_eq!(c.count_f32(&g).unwrap(), 0);
}

#[test]
fn otsu_splits_a_bimodal_histogram_between_its_modes_and_is_0_on_a_constant_image() {
    let mut h = [0u64; 256];
    h[40] = 1000;
    h[200] = 300;
    let t = otsu_level(&h);
    assert_eq!(t, 40); // first maximum: every t in [40, 200) separates equally
    let c = WhiteCounter::otsu(1, 2, &h).unwrap();
    assert_eq!(c.count_u8(&[40, 41]).unwrap(), 1);
    let mut flat = [0u64; 256];
    flat[128] = 100;
    assert_eq!(otsu_level(&flat), 0);
    assert_eq!(otsu_level(&[0; 256]), 0);
}

#[test]
fn otsu_agrees_with_imageproc_on_8bit_images() {
    // Deterministic pseudo-random bimodal images of several shapes.
    let mut state = 0x1234_5678u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as u32
    };
    for case in 0..20 {
        let (w, h) = (17 + case * 3, 11 + case);
        let (a, b) = (next() % 128, 128 + next() % 128);
        let spread = 1 + next() % 40;
        let px: Vec<u8> = (0..w * h)
            .map(|_| {
                let centre = if next() % 3 == 0 { b } else { a };
                (centre as i64 + (next() % (2 * spread)) as i64 - spread as i64).clamp(0, 255) as u8
            })
            .collect();
        let img = image::GrayImage::from_raw(w, h, px.clone()).unwrap();
        let mut hist = [0u64; 256];
        histogram_u8(&px, &mut hist);
        assert_eq!(
            otsu_level(&hist),
            imageproc::contrast::otsu_level(&img),
            "case {case}"
        );
    }
    // imageproc's own gradient example.
    let px: Vec<u8> = (0u8..26).map(|x| x * 10).collect();
    let mut hist = [0u64; 256];
    histogram_u8(&px, &mut hist);
    assert_eq!(otsu_level(&hist), 120);
}

#[test]
fn roi_mask_excludes_a_flickering_hot_pixel() {
    let mut mask = vec![true; 16];
    mask[5] = false;
    let c = WhiteCounter::carneiro2015(4, 4)
        .unwrap()
        .with_mask(mask)
        .unwrap();
    let mut f = vec![0u8; 16];
    for frame in 0..10 {
        f[5] = if frame % 2 == 0 { 255 } else { 0 };
        assert_eq!(c.count_u8(&f).unwrap(), 0);
    }
    f[6] = 200;
    assert_eq!(c.count_u8(&f).unwrap(), 1);
}

#[test]
fn wrong_frame_and_mask_sizes_and_bad_levels_are_errors() {
    let c = WhiteCounter::carneiro2015(4, 4).unwrap();
    assert!(matches!(
        c.count_u8(&[0; 15]),
        Err(BurstError::FrameSize { got: 15, .. })
    ));
    assert!(c.count_f32(&[0.0; 17]).is_err());
    let mut g = Vec::new();
    assert!(c.count_rgb8(&[0; 16], GreyWeights::Rec601, &mut g).is_err());
    assert!(c.clone().with_mask(vec![true; 3]).is_err());
    assert!(WhiteCounter::new(4, 4, f32::NAN).is_err());
    assert!(WhiteCounter::new(0, 4, 0.1).is_err());
    // A level at or above 1 makes every 8-bit pixel black.
    let none = WhiteCounter::new(1, 1, 1.0).unwrap();
    assert_eq!(none.count_u8(&[255]).unwrap(), 0);
}

#[test]
fn white_counts_of_synthetic_frames_feed_the_paper_detector() {
    use saltation_bursts::{Config, Rational, detect_series};
    // 200 frames of 32×32 at 30 fps, a blob of 64 bright pixels in frames 50..60.
    let c = WhiteCounter::carneiro2015(32, 32).unwrap();
    let counts: Vec<f64> = (0..200)
        .map(|k| {
            let mut f = vec![3u8; 1024];
            if (50..60).contains(&k) {
                f[..64].fill(250);
            }
            c.count_u8(&f).unwrap() as f64
        })
        .collect();
    let d = detect_series(
        &Config::carneiro2015(Rational::new(1, 30).unwrap()),
        &counts,
    )
    .unwrap();
    assert_eq!(d.bursts.len(), 1);
    assert_eq!(
        (d.bursts[0].first_sample, d.bursts[0].last_sample),
        (50, 59)
    );
    assert!((d.bursts[0].size - 640.0 / 30.0).abs() < 1e-9);
}

#[cfg(feature = "image")]
#[test]
fn png_folder_counts_frames_in_name_order() {
    use saltation_bursts::video::count_png_folder;
    let dir = std::env::temp_dir().join(format!("saltation-bursts-png-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for k in 0..3u8 {
        let mut img = image::RgbImage::new(4, 2);
        for i in 0..=k {
            img.put_pixel(u32::from(i), 0, image::Rgb([60, 0, 0]));
        }
        img.save(dir.join(format!("frame_{k:03}.png"))).unwrap();
    }
    let c = WhiteCounter::carneiro2015(4, 2).unwrap();
    assert_eq!(
        count_png_folder(&dir, &c, GreyWeights::Rec601).unwrap(),
        vec![1, 2, 3]
    );
    assert_eq!(
        count_png_folder(&dir, &c, GreyWeights::Rec709).unwrap(),
        vec![0, 0, 0]
    );
    let wrong = WhiteCounter::carneiro2015(3, 3).unwrap();
    assert!(count_png_folder(&dir, &wrong, GreyWeights::Rec601).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
