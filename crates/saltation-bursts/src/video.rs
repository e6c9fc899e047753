//! Video front end: frames → grey → binary → white-pixel count per frame.
//!
//! The paper's workflow (MATLAB `rgb2gray` / `im2bw` idiom): grey on
//! [0, 1] with Rec.601 luma weights, white iff grey `>` 0.06 (strict), the
//! activity of a frame is its number of white pixels inside an optional
//! region of interest. Otsu's level can replace the fixed level; compute it
//! once from calibration frames (per-frame Otsu on empty frames splits
//! camera noise).
//!
//! ```
//! use saltation_bursts::video::{GreyWeights, WhiteCounter};
//! let counter = WhiteCounter::carneiro2015(2, 2).unwrap();
//! // u8 grey: 0.06 × 255 = 15.3, so 15 is black and 16 is white.
//! assert_eq!(counter.count_u8(&[15, 16, 255, 0]).unwrap(), 2);
//! // A dim red pixel is white under Rec.601 and black under Rec.709.
//! let rgb = [60, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0];
//! let mut grey = Vec::new();
//! assert_eq!(counter.count_rgb8(&rgb, GreyWeights::Rec601, &mut grey).unwrap(), 1);
//! assert_eq!(counter.count_rgb8(&rgb, GreyWeights::Rec709, &mut grey).unwrap(), 0);
//! ```

use crate::BurstError;

/// Luma weights for RGB → grey, applied to the gamma-encoded values scaled
/// to [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum GreyWeights {
    /// ITU-R BT.601 as in MATLAB `rgb2gray`: 0.2989 R + 0.5870 G + 0.1140 B
    /// (the default: the convention the paper's workflow implies).
    #[default]
    Rec601,
    /// ITU-R BT.709: 0.2126 R + 0.7152 G + 0.0722 B (what the `image` crate
    /// uses).
    Rec709,
    /// Any weights `[r, g, b]`.
    Custom([f32; 3]),
}

impl GreyWeights {
    /// The `[r, g, b]` coefficients.
    pub fn coefficients(self) -> [f32; 3] {
        match self {
            GreyWeights::Rec601 => [0.2989, 0.5870, 0.1140],
            GreyWeights::Rec709 => [0.2126, 0.7152, 0.0722],
            GreyWeights::Custom(w) => w,
        }
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), BurstError> {
    if got == expected {
        Ok(())
    } else {
        Err(BurstError::FrameSize {
            what,
            got,
            expected,
        })
    }
}

/// Interleaved 8-bit RGB → grey in [0, 1]; `out` is resized to the number
/// of pixels. Errors if `rgb.len()` is not a multiple of 3.
pub fn rgb8_to_grey(
    rgb: &[u8],
    weights: GreyWeights,
    out: &mut Vec<f32>,
) -> Result<(), BurstError> {
    let [wr, wg, wb] = weights.coefficients();
    interleaved_to_grey(rgb, out, |p| {
        (wr * f32::from(p[0]) + wg * f32::from(p[1]) + wb * f32::from(p[2])) / 255.0
    })
}

/// Interleaved RGB in [0, 1] → grey; `out` is resized to the number of
/// pixels.
pub fn rgb_f32_to_grey(
    rgb: &[f32],
    weights: GreyWeights,
    out: &mut Vec<f32>,
) -> Result<(), BurstError> {
    let [wr, wg, wb] = weights.coefficients();
    interleaved_to_grey(rgb, out, |p| wr * p[0] + wg * p[1] + wb * p[2])
}

/// Maps each 3-sample pixel of an interleaved RGB frame through `grey` into
/// `out` (cleared first); a frame length that is not a multiple of 3 is an error.
fn interleaved_to_grey<T>(
    rgb: &[T],
    out: &mut Vec<f32>,
    grey: impl Fn(&[T]) -> f32,
) -> Result<(), BurstError> {
    if !rgb.len().is_multiple_of(3) {
        return Err(BurstError::FrameSize {
            what: "RGB frame (not a multiple of 3)",
            got: rgb.len(),
            expected: rgb.len() / 3 * 3,
        });
    }
    out.clear();
    out.extend(rgb.chunks_exact(3).map(grey));
    Ok(())
}

/// Limited-range ("TV", 16–235) luma of a YUV video → grey in [0, 1]:
/// `(Y − 16) / 219`, clamped. Without this, black (Y = 16 ≈ 0.063) is
/// already above the paper's 0.06.
pub fn limited_range_luma_to_grey(y: &[u8], out: &mut Vec<f32>) {
    out.clear();
    out.extend(
        y.iter()
            .map(|&v| ((f32::from(v) - 16.0) / 219.0).clamp(0.0, 1.0)),
    );
}

/// Adds the 256-bin histogram of an 8-bit grey frame into `hist`.
pub fn histogram_u8(frame: &[u8], hist: &mut [u64; 256]) {
    for &p in frame {
        hist[usize::from(p)] += 1;
    }
}

/// Adds the 256-bin histogram of a grey frame in [0, 1] into `hist`
/// (bin = round(255·g), clamped; non-finite pixels are skipped).
pub fn histogram_f32(frame: &[f32], hist: &mut [u64; 256]) {
    for &g in frame.iter().filter(|g| g.is_finite()) {
        hist[(g * 255.0).round().clamp(0.0, 255.0) as usize] += 1;
    }
}

/// Otsu's level of a 256-bin histogram: the bin `t` maximising the
/// between-class variance of `[0, t]` against `(t, 255]`, so that a pixel
/// is white iff its 8-bit value is `> t` (grey `> t/255`). Same algorithm,
/// arithmetic and tie rule (first maximum) as `imageproc::contrast::otsu_level`;
/// an empty or one-valued histogram gives 0.
pub fn otsu_level(hist: &[u64; 256]) -> u8 {
    let total: u64 = hist.iter().sum();
    let total_sum = hist
        .iter()
        .enumerate()
        .fold(0f64, |s, (t, &h)| s + (t as u64 * h) as f64);
    let mut bg_sum = 0f64;
    let mut bg_w = 0u64;
    let mut best_var = 0f64;
    let mut best = 0u8;
    for (t, &h) in hist.iter().enumerate() {
        bg_w += h;
        if bg_w == 0 {
            continue;
        }
        let fg_w = total - bg_w;
        if fg_w == 0 {
            break;
        }
        bg_sum += (t as u64 * h) as f64;
        let fg_sum = total_sum - bg_sum;
        let d = bg_sum / bg_w as f64 - fg_sum / fg_w as f64;
        let var = bg_w as f64 * fg_w as f64 * d.powi(2);
        if var > best_var {
            best_var = var;
            best = t as u8;
        }
    }
    best
}

/// Counts white pixels (grey `>` level, strict) per frame of a fixed size,
/// inside an optional region-of-interest mask.
#[derive(Debug, Clone, PartialEq)]
pub struct WhiteCounter {
    width: usize,
    height: usize,
    level: f32,
    /// Smallest 8-bit value that is white (256: none).
    cut: u16,
    mask: Option<Vec<bool>>,
}

impl WhiteCounter {
    /// A counter for `width × height` frames, white iff grey `> level`
    /// (`level` finite; grey of an 8-bit pixel `g` is `g / 255`, compared
    /// unrounded).
    pub fn new(width: usize, height: usize, level: f32) -> Result<WhiteCounter, BurstError> {
        if !level.is_finite() {
            return Err(BurstError::NonFinite {
                what: "binarisation level",
                value: f64::from(level),
            });
        }
        if width == 0 || height == 0 {
            return Err(BurstError::NonPositive { what: "frame size" });
        }
        if width
            .checked_mul(height)
            .and_then(|p| p.checked_mul(3))
            .is_none()
        {
            return Err(BurstError::Overflow("frame size"));
        }
        let cut = (0u16..=255)
            .find(|&g| f32::from(g) / 255.0 > level)
            .unwrap_or(256);
        Ok(WhiteCounter {
            width,
            height,
            level,
            cut,
            mask: None,
        })
    }

    /// The paper's binarisation: white iff grey > 0.06.
    pub fn carneiro2015(width: usize, height: usize) -> Result<WhiteCounter, BurstError> {
        WhiteCounter::new(width, height, 0.06)
    }

    /// A counter at Otsu's level of the calibration histogram (see
    /// [`otsu_level`]): white iff the 8-bit value is `> t`.
    pub fn otsu(
        width: usize,
        height: usize,
        hist: &[u64; 256],
    ) -> Result<WhiteCounter, BurstError> {
        let t = otsu_level(hist);
        let mut c = WhiteCounter::new(width, height, f32::from(t) / 255.0)?;
        c.cut = u16::from(t) + 1;
        Ok(c)
    }

    /// Restricts counting to pixels where `mask` is true (row-major,
    /// `width × height`).
    pub fn with_mask(mut self, mask: Vec<bool>) -> Result<WhiteCounter, BurstError> {
        check_len("mask", mask.len(), self.pixels())?;
        self.mask = Some(mask);
        Ok(self)
    }

    /// Pixels per frame.
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// The binarisation level.
    pub fn level(&self) -> f32 {
        self.level
    }

    /// White pixels of an 8-bit grey frame.
    pub fn count_u8(&self, frame: &[u8]) -> Result<u64, BurstError> {
        check_len("grey frame", frame.len(), self.pixels())?;
        let Ok(cut) = u8::try_from(self.cut) else {
            return Ok(0);
        };
        Ok(match &self.mask {
            None => count_at_least(frame, cut),
            Some(m) => count_at_least_masked(frame, m, cut),
        })
    }

    /// White pixels of a grey frame in [0, 1] (NaN pixels are black).
    pub fn count_f32(&self, frame: &[f32]) -> Result<u64, BurstError> {
        check_len("grey frame", frame.len(), self.pixels())?;
        let l = self.level;
        Ok(match &self.mask {
            None => frame.iter().filter(|&&g| g > l).count() as u64,
            Some(m) => frame
                .iter()
                .zip(m)
                .filter(|&(&g, &keep)| keep && g > l)
                .count() as u64,
        })
    }

    /// White pixels of an interleaved 8-bit RGB frame; `scratch` holds the
    /// grey frame (reused between calls).
    pub fn count_rgb8(
        &self,
        rgb: &[u8],
        weights: GreyWeights,
        scratch: &mut Vec<f32>,
    ) -> Result<u64, BurstError> {
        check_len("RGB frame", rgb.len(), 3 * self.pixels())?;
        rgb8_to_grey(rgb, weights, scratch)?;
        self.count_f32(scratch)
    }
}

/// Number of bytes `>= cut`, in blocks that vectorise.
fn count_at_least(data: &[u8], cut: u8) -> u64 {
    const B: usize = 4096;
    let mut total = 0u64;
    for block in data.chunks(B) {
        let c: u32 = block.iter().map(|&p| u32::from(p >= cut)).sum();
        total += u64::from(c);
    }
    total
}

fn count_at_least_masked(data: &[u8], mask: &[bool], cut: u8) -> u64 {
    const B: usize = 4096;
    let mut total = 0u64;
    for (block, m) in data.chunks(B).zip(mask.chunks(B)) {
        let c: u32 = block
            .iter()
            .zip(m)
            .map(|(&p, &k)| u32::from((p >= cut) & k))
            .sum();
        total += u64::from(c);
    }
    total
}

/// A grey frame in [0, 1], row-major.
#[cfg(feature = "image")]
#[derive(Debug, Clone, PartialEq)]
pub struct GreyFrame {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Grey values, row-major.
    pub pixels: Vec<f32>,
}

/// Reads one PNG as grey in [0, 1] (feature `image`): 8- and 16-bit grey
/// images are used as they are (g / 255 or g / 65535), colour images are
/// converted with `weights` (alpha ignored).
#[cfg(feature = "image")]
pub fn load_grey_png(
    path: &std::path::Path,
    weights: GreyWeights,
) -> Result<GreyFrame, BurstError> {
    let err = |why: String| BurstError::Frames {
        path: path.display().to_string(),
        why,
    };
    let img = image::open(path).map_err(|e| err(e.to_string()))?;
    let (width, height) = (img.width() as usize, img.height() as usize);
    let mut pixels = Vec::with_capacity(width * height);
    match img {
        image::DynamicImage::ImageLuma8(g) => {
            pixels.extend(g.as_raw().iter().map(|&v| f32::from(v) / 255.0));
        }
        image::DynamicImage::ImageLuma16(g) => {
            pixels.extend(g.as_raw().iter().map(|&v| f32::from(v) / 65535.0));
        }
        other => {
            let rgb = other.to_rgb32f();
            rgb_f32_to_grey(rgb.as_raw(), weights, &mut pixels)?;
        }
    }
    Ok(GreyFrame {
        width,
        height,
        pixels,
    })
}

/// The `.png` files of a folder in file-name order (feature `image`).
#[cfg(feature = "image")]
pub fn png_files(dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, BurstError> {
    let err = |why: String| BurstError::Frames {
        path: dir.display().to_string(),
        why,
    };
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| err(e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(err("no .png files".to_owned()));
    }
    Ok(files)
}

/// White-pixel count of every PNG frame of a folder, in file-name order
/// (feature `image`). Every frame must have the counter's size.
#[cfg(feature = "image")]
pub fn count_png_folder(
    dir: &std::path::Path,
    counter: &WhiteCounter,
    weights: GreyWeights,
) -> Result<Vec<u64>, BurstError> {
    png_files(dir)?
        .iter()
        .map(|p| {
            let f = load_grey_png(p, weights)?;
            counter.count_f32(&f.pixels)
        })
        .collect()
}
