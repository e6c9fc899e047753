//! The vertical grid and the caller-owned binning buffers (grain stress and solid volume).

use crate::error::{WindError, finite, positive};

/// Uniform vertical cells: face k sits at `bottom + k·dy`, k = 0..=cells.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Grid {
    bottom: f64,
    dy: f64,
    inv_dy: f64,
    cells: usize,
}

impl Grid {
    /// A grid of `cells` cells of height `dy` (m) starting at `bottom` (m).
    ///
    /// ```
    /// use saltation_wind::Grid;
    /// let g = Grid::new(0.0, 100e-6, 1400)?;
    /// assert_eq!(g.cell_of(150e-6), Some(1));
    /// assert!((g.top() - 0.14).abs() < 1e-12);
    /// # Ok::<(), saltation_wind::WindError>(())
    /// ```
    pub fn new(bottom: f64, dy: f64, cells: usize) -> Result<Self, WindError> {
        finite("grid bottom", bottom)?;
        positive("cell height", dy)?;
        if cells == 0 {
            return Err(WindError::EmptyGrid);
        }
        Ok(Self {
            bottom,
            dy,
            inv_dy: 1.0 / dy,
            cells,
        })
    }

    /// Height of the lowest face (m).
    pub fn bottom(&self) -> f64 {
        self.bottom
    }

    /// Height of the highest face (m).
    pub fn top(&self) -> f64 {
        self.face(self.cells)
    }

    /// Cell height Δy (m).
    pub fn dy(&self) -> f64 {
        self.dy
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// Height of face `k` (m); face k is the bottom of cell k.
    #[inline]
    pub fn face(&self, k: usize) -> f64 {
        self.bottom + k as f64 * self.dy
    }

    /// Height of the centre of cell `k` (m).
    #[inline]
    pub fn centre(&self, k: usize) -> f64 {
        self.bottom + (k as f64 + 0.5) * self.dy
    }

    /// The cell that holds height `y`: `None` below the grid, `Some(cells)` at or above the top
    /// (the open "above" slot), NaN gives `None`.
    #[inline]
    pub fn cell_of(&self, y: f64) -> Option<usize> {
        if y >= self.bottom {
            let k = ((y - self.bottom) * self.inv_dy) as usize;
            Some(k.min(self.cells))
        } else {
            None
        }
    }

    #[inline]
    pub(crate) fn cell_unchecked(&self, y: f64) -> usize {
        // NaN and negatives saturate to 0.
        (((y - self.bottom) * self.inv_dy) as usize).min(self.cells)
    }
}

/// Fixed-point scale of the force accumulator: 2⁸⁰ units per newton.
const FORCE_SCALE: f64 = 1_208_925_819_614_629_174_706_176.0;
/// Largest single force accepted (N).
pub const MAX_GRAIN_FORCE: f64 = 1e6;
/// Fixed-point scale of the volume accumulator: 2¹⁰⁰ units per m³.
const VOLUME_SCALE: f64 = 1_267_650_600_228_229_401_496_703_205_376.0;
/// Largest single grain volume accepted (m³).
pub const MAX_GRAIN_VOLUME: f64 = 1.0;

/// Caller-owned accumulator of the grains' streamwise fluid force, binned by the height of the
/// grain centre on the profile's grid (plus one open bin above the top).
///
/// Sums are kept in 128-bit fixed point (2⁻⁸⁰ N resolution, wrapping two's-complement
/// additions), so addition is exact and associative: filling one buffer per thread and merging
/// them in **any** order gives bit-identical totals for any thread count.
///
/// ```
/// use saltation_wind::{Grid, GrainStressBins};
/// let grid = Grid::new(0.0, 1e-4, 10)?;
/// let (mut a, mut b) = (GrainStressBins::new(grid), GrainStressBins::new(grid));
/// a.add(2.5e-4, 1e-7)?;
/// b.add(2.6e-4, 2e-7)?;
/// b.add(5.0, 1e-7)?; // above the grid: counts on every face
/// a.merge(&b)?;
/// assert!((a.cell_force(2) - 3e-7).abs() < 1e-20);
/// assert!((a.force_above(0.0) - 4e-7).abs() < 1e-20);
/// # Ok::<(), saltation_wind::WindError>(())
/// ```
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GrainStressBins {
    grid: Grid,
    /// `cells + 1` bins, the last is "above the grid".
    bins: Vec<i128>,
    /// Bins outside `lo..hi` are zero (so that merge and clear touch only the loaded range).
    lo: usize,
    hi: usize,
}

impl PartialEq for GrainStressBins {
    /// Same grid and same sums (the tracked loaded range does not matter).
    fn eq(&self, other: &Self) -> bool {
        self.grid == other.grid && self.bins == other.bins
    }
}

impl GrainStressBins {
    /// An empty accumulator for `grid` (allocates once; reuse it with [`Self::clear`]).
    pub fn new(grid: Grid) -> Self {
        Self {
            grid,
            bins: vec![0; grid.cells + 1],
            lo: 0,
            hi: 0,
        }
    }

    /// The grid the bins follow.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    #[inline]
    fn touch(&mut self, k: usize) {
        if self.lo == self.hi {
            self.lo = k;
            self.hi = k + 1;
        } else {
            self.lo = self.lo.min(k);
            self.hi = self.hi.max(k + 1);
        }
    }

    /// Adds a grain's streamwise fluid force `fx` (N, positive downwind) at its centre height
    /// `y` (m). Grains below the grid carry stress on no face and are ignored.
    /// Errors: non-finite `y` or `fx`, |fx| > [`MAX_GRAIN_FORCE`].
    #[inline]
    pub fn add(&mut self, y: f64, fx: f64) -> Result<(), WindError> {
        if !y.is_finite() {
            return Err(WindError::NotFinite {
                name: "grain height",
                value: y,
            });
        }
        if !fx.is_finite() {
            return Err(WindError::NotFinite {
                name: "grain force",
                value: fx,
            });
        }
        if fx.abs() > MAX_GRAIN_FORCE {
            return Err(WindError::OutOfRange {
                name: "grain force",
                value: fx,
                limit: MAX_GRAIN_FORCE,
            });
        }
        if let Some(k) = self.grid.cell_of(y) {
            self.bins[k] = self.bins[k].wrapping_add(force_to_fixed(fx));
            self.touch(k);
        }
        Ok(())
    }

    /// Adds another accumulator's bins (same grid). Exact: order does not matter. Costs in
    /// proportion to the range of cells `other` was loaded in, not to the grid size.
    pub fn merge(&mut self, other: &Self) -> Result<(), WindError> {
        if self.grid != other.grid {
            return Err(WindError::GridMismatch);
        }
        if other.lo == other.hi {
            return Ok(());
        }
        let (lo, hi) = (other.lo, other.hi);
        for (a, b) in self.bins[lo..hi].iter_mut().zip(&other.bins[lo..hi]) {
            *a = a.wrapping_add(*b);
        }
        self.touch(lo);
        self.touch(hi - 1);
        Ok(())
    }

    /// Resets every bin to zero (no allocation; touches only the loaded range).
    pub fn clear(&mut self) {
        let (lo, hi) = (self.lo, self.hi);
        self.bins[lo..hi].fill(0);
        self.lo = 0;
        self.hi = 0;
    }

    /// Total force binned in cell `k` (N); `k = cells` is the open bin above the grid.
    pub fn cell_force(&self, k: usize) -> f64 {
        self.bins.get(k).map_or(0.0, |&q| q as f64 / FORCE_SCALE)
    }

    /// Total force of all binned grains in cells whose bottom face is at or above the face
    /// just below `y` — i.e. the force above face `cell_of(y)` (N). Below the grid: everything.
    pub fn force_above(&self, y: f64) -> f64 {
        let k = self.grid.cell_of(y).unwrap_or(0);
        let s = self.bins[k..]
            .iter()
            .fold(0i128, |acc, &q| acc.wrapping_add(q));
        s as f64 / FORCE_SCALE
    }

    pub(crate) fn raw(&self) -> &[i128] {
        &self.bins
    }
}

/// Caller-owned accumulator of solid volume per cell, used by the default bed-height rule
/// (h0 where the solid fraction first drops below a fraction of the bulk value).
///
/// Each sphere's volume is split exactly among the cells it crosses. Sums are in 128-bit fixed
/// point (2⁻¹⁰⁰ m³ resolution), so merging per-thread buffers in any order is bit-identical.
///
/// ```
/// use saltation_wind::{Grid, SolidBins};
/// let grid = Grid::new(0.0, 1e-4, 10)?;
/// let mut s = SolidBins::new(grid);
/// s.add_sphere(2e-4, 1e-4)?; // centre on a face: half in cell 1, half in cell 2
/// let v = 4.0 / 3.0 * std::f64::consts::PI * 1e-12;
/// assert!((s.cell_volume(1) - v / 2.0).abs() < 1e-25);
/// assert!((s.cell_volume(2) - v / 2.0).abs() < 1e-25);
/// # Ok::<(), saltation_wind::WindError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SolidBins {
    grid: Grid,
    bins: Vec<i128>,
}

impl SolidBins {
    /// An empty accumulator for `grid`.
    pub fn new(grid: Grid) -> Self {
        Self {
            grid,
            bins: vec![0; grid.cells],
        }
    }

    /// The grid the bins follow.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Adds a sphere of centre height `y` and radius `radius`, split exactly among the cells
    /// (the parts outside the grid are dropped).
    pub fn add_sphere(&mut self, y: f64, radius: f64) -> Result<(), WindError> {
        self.sphere(y, radius, false)
    }

    /// Takes away a sphere added before with the same `y` and `radius`. Exact (the sums are
    /// integers): the bins return bit for bit to what they would hold without that sphere, so a
    /// caller may keep the bins of grains at rest and move only the grains that moved.
    ///
    /// ```
    /// use saltation_wind::{Grid, SolidBins};
    /// let grid = Grid::new(0.0, 1e-4, 10)?;
    /// let mut s = SolidBins::new(grid);
    /// s.add_sphere(3.3e-4, 1e-4)?;
    /// let before = s.clone();
    /// s.add_sphere(2.7e-4, 1.2e-4)?;
    /// s.remove_sphere(2.7e-4, 1.2e-4)?;
    /// assert_eq!(s, before);
    /// # Ok::<(), saltation_wind::WindError>(())
    /// ```
    pub fn remove_sphere(&mut self, y: f64, radius: f64) -> Result<(), WindError> {
        self.sphere(y, radius, true)
    }

    fn sphere(&mut self, y: f64, radius: f64, remove: bool) -> Result<(), WindError> {
        finite("grain height", y)?;
        positive("grain radius", radius)?;
        let vol = 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        if vol > MAX_GRAIN_VOLUME {
            return Err(WindError::OutOfRange {
                name: "grain volume",
                value: vol,
                limit: MAX_GRAIN_VOLUME,
            });
        }
        let g = self.grid;
        let lo = y - radius;
        let hi = y + radius;
        if hi <= g.bottom || lo >= g.top() {
            return Ok(());
        }
        let k0 = g.cell_unchecked(lo.max(g.bottom));
        let k1 = g.cell_unchecked(hi).min(g.cells - 1);
        // Volume of the cap below height z (relative to the centre): π(r²z − z³/3 + 2r³/3).
        let r2 = radius * radius;
        let prim = |z: f64| {
            let z = z.clamp(-radius, radius);
            std::f64::consts::PI * (r2 * z - z * z * z / 3.0)
        };
        for k in k0..=k1 {
            let a = g.face(k) - y;
            let b = g.face(k + 1) - y;
            let v = prim(b) - prim(a);
            if v > 0.0 {
                let q = (v * VOLUME_SCALE) as i128;
                self.bins[k] = if remove {
                    self.bins[k].wrapping_sub(q)
                } else {
                    self.bins[k].wrapping_add(q)
                };
            }
        }
        Ok(())
    }

    /// Adds a grain's whole volume (m³) to the cell of its centre (the "by centre" option).
    pub fn add_by_centre(&mut self, y: f64, volume: f64) -> Result<(), WindError> {
        finite("grain height", y)?;
        positive("grain volume", volume)?;
        if volume > MAX_GRAIN_VOLUME {
            return Err(WindError::OutOfRange {
                name: "grain volume",
                value: volume,
                limit: MAX_GRAIN_VOLUME,
            });
        }
        if let Some(k) = self.grid.cell_of(y)
            && k < self.grid.cells
        {
            self.bins[k] = self.bins[k].wrapping_add((volume * VOLUME_SCALE) as i128);
        }
        Ok(())
    }

    /// Adds another accumulator (same grid). Exact: order does not matter.
    pub fn merge(&mut self, other: &Self) -> Result<(), WindError> {
        if self.grid != other.grid {
            return Err(WindError::GridMismatch);
        }
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a = a.wrapping_add(*b);
        }
        Ok(())
    }

    /// Resets every bin to zero.
    pub fn clear(&mut self) {
        self.bins.fill(0);
    }

    /// Solid volume in cell `k` (m³).
    pub fn cell_volume(&self, k: usize) -> f64 {
        self.bins.get(k).map_or(0.0, |&q| q as f64 / VOLUME_SCALE)
    }

    /// The highest cell holding solid, `None` when every cell is empty.
    pub(crate) fn highest_occupied(&self) -> Option<usize> {
        self.bins.iter().rposition(|&q| q != 0)
    }

    /// Solid volume fraction of cell `k` for a footprint `area` (m²).
    pub fn solid_fraction(&self, k: usize, area: f64) -> f64 {
        self.cell_volume(k) / (area * self.grid.dy)
    }
}

/// A force (|fx| ≤ [`MAX_GRAIN_FORCE`]) in units of 2⁻⁸⁰ N, truncated toward zero.
///
/// Split in two 40-bit halves so that both conversions are native f64 → i64 ones (a direct
/// f64 → i128 cast is a slow library call). Both products by powers of two and the
/// subtraction are exact.
#[inline]
pub(crate) fn force_to_fixed(fx: f64) -> i128 {
    const HALF: f64 = 1_099_511_627_776.0; // 2⁴⁰
    let hi = (fx * HALF).trunc();
    let lo = ((fx * HALF - hi) * HALF) as i64;
    ((hi as i64 as i128) << 40) + lo as i128
}

/// Converts a fixed-point force sum to newtons.
#[inline]
pub(crate) fn force_from_fixed(q: i128) -> f64 {
    q as f64 / FORCE_SCALE
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_conversion_equals_the_direct_i128_cast() {
        let mut x = 1e-30_f64;
        while x < MAX_GRAIN_FORCE {
            for v in [x, -x, x * 1.234_567_89, -x * 7.654_321] {
                if v.abs() <= MAX_GRAIN_FORCE {
                    assert_eq!(force_to_fixed(v), (v * FORCE_SCALE) as i128, "{v}");
                }
            }
            x *= 1.37;
        }
        assert_eq!(force_to_fixed(0.0), 0);
        assert_eq!(
            force_to_fixed(MAX_GRAIN_FORCE),
            (MAX_GRAIN_FORCE * FORCE_SCALE) as i128
        );
    }
}
