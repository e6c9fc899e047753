//! The simulation box: periodic in x and z, walls in y.

use glam::DVec3;

use crate::DemError;

/// Simulation box `[0, lx) × [0, ly] × [0, lz)`.
///
/// x and z are periodic (positions are wrapped on every move, pair vectors use
/// the minimum image); y has a frictional wall at `y = 0` and, optionally, a
/// reflecting wall at `y = ly`. Without the top wall `ly` is only informative
/// and grains may leave the box through the top.
///
/// ```
/// use saltation_dem::SimBox;
/// let b = SimBox::new(0.01, 0.14, 0.0015)?.with_top_wall(true);
/// assert!(b.top_wall());
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimBox {
    lx: f64,
    ly: f64,
    lz: f64,
    top_wall: bool,
}

impl SimBox {
    /// A box of the given side lengths (metres), without a top wall.
    pub fn new(lx: f64, ly: f64, lz: f64) -> Result<Self, DemError> {
        for (name, v) in [("lx", lx), ("ly", ly), ("lz", lz)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(DemError::InvalidParameter {
                    name,
                    value: v,
                    reason: "box sides must be finite and positive",
                });
            }
        }
        Ok(Self {
            lx,
            ly,
            lz,
            top_wall: false,
        })
    }

    /// Switches the top wall at `y = ly` on or off.
    pub fn with_top_wall(mut self, on: bool) -> Self {
        self.top_wall = on;
        self
    }

    /// Streamwise (periodic) length.
    pub fn lx(&self) -> f64 {
        self.lx
    }
    /// Height (wall-bounded).
    pub fn ly(&self) -> f64 {
        self.ly
    }
    /// Spanwise (periodic) length.
    pub fn lz(&self) -> f64 {
        self.lz
    }
    /// Whether the top wall is present.
    pub fn top_wall(&self) -> bool {
        self.top_wall
    }
    /// Footprint area `lx · lz`.
    pub fn footprint(&self) -> f64 {
        self.lx * self.lz
    }

    /// Minimum-image version of a difference vector whose x and z components
    /// lie in `(-l, l)` (true for differences of wrapped positions).
    #[inline(always)]
    pub fn minimum_image(&self, mut d: DVec3) -> DVec3 {
        let hx = 0.5 * self.lx;
        let hz = 0.5 * self.lz;
        if d.x > hx {
            d.x -= self.lx;
        } else if d.x < -hx {
            d.x += self.lx;
        }
        if d.z > hz {
            d.z -= self.lz;
        } else if d.z < -hz {
            d.z += self.lz;
        }
        d
    }

    /// Minimum-image difference for arbitrary (possibly far apart) positions.
    #[inline]
    pub fn minimum_image_any(&self, mut d: DVec3) -> DVec3 {
        d.x -= self.lx * (d.x / self.lx).round();
        d.z -= self.lz * (d.z / self.lz).round();
        d
    }

    /// Wraps a position into `[0, lx) × · × [0, lz)`.
    #[inline(always)]
    pub fn wrap(&self, mut p: DVec3) -> DVec3 {
        p.x = wrap1(p.x, self.lx);
        p.z = wrap1(p.z, self.lz);
        p
    }
}

#[inline(always)]
fn wrap1(x: f64, l: f64) -> f64 {
    if (0.0..l).contains(&x) {
        x
    } else {
        let w = x - l * (x / l).floor();
        // `floor` rounding can give exactly `l` for tiny negative x.
        if w >= l { w - l } else { w }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_maps_into_half_open_interval() {
        let b = SimBox::new(1.0, 1.0, 2.0).unwrap();
        let p = b.wrap(DVec3::new(-1e-18, 0.5, 4.5));
        assert!((0.0..1.0).contains(&p.x));
        assert!((p.z - 0.5).abs() < 1e-15);
        let q = b.wrap(DVec3::new(3.25, 0.0, -0.5));
        assert!((q.x - 0.25).abs() < 1e-15 && (q.z - 1.5).abs() < 1e-15);
    }

    #[test]
    fn minimum_image_picks_the_nearest_copy() {
        let b = SimBox::new(1.0, 1.0, 1.0).unwrap();
        let d = b.minimum_image(DVec3::new(0.9, 0.9, -0.8));
        assert!(
            (d.x + 0.1).abs() < 1e-15 && (d.y - 0.9).abs() < 1e-15 && (d.z - 0.2).abs() < 1e-15
        );
    }

    #[test]
    fn non_positive_box_is_a_typed_error() {
        assert!(SimBox::new(0.0, 1.0, 1.0).is_err());
        assert!(SimBox::new(1.0, f64::NAN, 1.0).is_err());
    }
}
