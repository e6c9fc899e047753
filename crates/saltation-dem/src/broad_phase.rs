//! Neighbour search: all pairs within `r_i + r_j + skin` (periodic in x and z).

use glam::DVec3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy, BvhWorkspace};

use crate::SimBox;

/// A broad phase finds every pair `(i, j)`, `i < j`, whose minimum-image
/// centre distance is below `r_i + r_j + skin`.
///
/// The engine keeps the result as a persistent Verlet pair list (with the
/// contact histories) and calls the broad phase again only once some particle
/// has moved more than `skin / 2` since the last call.
pub trait BroadPhase: Send + std::fmt::Debug {
    /// Replaces `pairs` with all pairs within range, sorted ascending by `(i, j)`,
    /// without duplicates. The box's periodic sides must be at least twice the
    /// largest range `2 r_max + skin` (the engine checks this).
    fn find_pairs(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        pairs: &mut Vec<[u32; 2]>,
    );

    /// The same pair set as [`find_pairs`](Self::find_pairs) at the current
    /// positions, given the list `old` that `find_pairs` returned at the last
    /// build and `moved[i]`, whether particle `i` has moved since then (same
    /// radii, box and skin). Pairs of two unmoved particles are kept from
    /// `old`; only the moved particles' neighbourhoods are searched. The
    /// default searches everything.
    #[allow(clippy::too_many_arguments)]
    fn update_pairs(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        moved: &[bool],
        old: &[[u32; 2]],
        pairs: &mut Vec<[u32; 2]>,
    ) {
        let _ = (moved, old);
        self.find_pairs(positions, radii, sim_box, skin, pairs);
    }

    /// The pairs within range that have at least one particle with
    /// `moved[i]` (sorted ascending by `(i, j)`, without duplicates): the
    /// part of the pair set that [`update_pairs`](Self::update_pairs)
    /// searches for, the rest being the pairs of two unmoved particles of the
    /// last build. Returns `false` (leaving `pairs` unspecified) when this
    /// broad phase does not search by particle, as by default.
    fn moved_pairs(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        moved: &[bool],
        pairs: &mut Vec<[u32; 2]>,
    ) -> bool {
        let _ = (positions, radii, sim_box, skin, moved, pairs);
        false
    }
}

/// Which broad phase a [`crate::Simulation`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BroadPhaseKind {
    /// [`CellList`] (the default: the faster one in `benches/dem.rs`).
    #[default]
    CellList,
    /// [`ParryBvh`].
    ParryBvh,
}

impl BroadPhaseKind {
    /// A fresh broad phase of this kind.
    pub fn build(self) -> Box<dyn BroadPhase> {
        match self {
            BroadPhaseKind::CellList => Box::new(CellList::new()),
            BroadPhaseKind::ParryBvh => Box::new(ParryBvh::new()),
        }
    }
}

#[inline(always)]
fn within(sim_box: &SimBox, xi: DVec3, xj: DVec3, range: f64) -> bool {
    sim_box.minimum_image(xi - xj).length_squared() < range * range
}

#[inline(always)]
fn wrap_cell(c: i64, n: usize) -> usize {
    if c < 0 {
        (c + n as i64) as usize
    } else if c >= n as i64 {
        (c - n as i64) as usize
    } else {
        c as usize
    }
}

/// Uniform cell list with particles sorted into cell order (counting sort),
/// periodic in x and z; the reference broad phase.
///
/// ```
/// use glam::DVec3;
/// use saltation_dem::{BroadPhase, CellList, SimBox};
/// let b = SimBox::new(1.0, 1.0, 1.0)?;
/// let x = [DVec3::new(0.01, 0.5, 0.5), DVec3::new(0.99, 0.5, 0.5), DVec3::new(0.5, 0.5, 0.5)];
/// let mut pairs = Vec::new();
/// CellList::new().find_pairs(&x, &[0.01; 3], &b, 0.005, &mut pairs);
/// assert_eq!(pairs, vec![[0, 1]]); // across the periodic x boundary
/// # Ok::<(), saltation_dem::DemError>(())
/// ```
#[derive(Debug, Default, Clone)]
pub struct CellList {
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
    sorted_pos: Vec<DVec3>,
    sorted_rad: Vec<f64>,
    scratch: Vec<u32>,
    fresh: Vec<[u32; 2]>,
    /// The grid of the last full binning, with the box sides and skin it was
    /// made for; `update_pairs` keeps it while the radii are the same.
    grid: Option<(Grid, [u64; 3])>,
    /// Each particle's slot in `sorted` at the last full binning.
    slot_of: Vec<u32>,
    /// Each particle's position as last filed (in `sorted_pos` or `extra`).
    filed_x: Vec<DVec3>,
    /// The radii of the last full binning.
    filed_r: Vec<f64>,
    /// Particles that left their cell since the last full binning (their slot's
    /// position is NaN, which no distance test accepts); searched one by one.
    extra: Vec<u32>,
    is_extra: Vec<bool>,
}

/// At most this many particles out of their cell before `update_pairs` bins
/// afresh.
const MAX_EXTRA: usize = 32;

impl CellList {
    /// An empty cell list (buffers grow on first use and are reused).
    pub fn new() -> Self {
        Self::default()
    }
}

/// The cell grid of one build: cells of at least `2 r_max + skin` per side.
#[derive(Debug, Clone, Copy)]
struct Grid {
    nx: usize,
    ny: usize,
    nz: usize,
    csx: f64,
    csz: f64,
    cs: f64,
    ymin: f64,
}

impl Grid {
    #[inline(always)]
    fn cell_xyz(&self, p: DVec3) -> (usize, usize, usize) {
        let ix = ((p.x / self.csx) as usize).min(self.nx - 1);
        let iz = ((p.z / self.csz) as usize).min(self.nz - 1);
        let iy = (((p.y - self.ymin) / self.cs) as usize).min(self.ny - 1);
        (ix, iy, iz)
    }
    #[inline(always)]
    fn key(&self, ix: usize, iy: usize, iz: usize) -> usize {
        (iy * self.nz + iz) * self.nx + ix
    }
}

/// Distinct neighbour offsets per periodic axis (fewer than 3 cells: no duplicates).
fn offsets(n: usize) -> &'static [i64] {
    match n {
        1 => &[0],
        2 => &[0, 1],
        _ => &[-1, 0, 1],
    }
}

impl CellList {
    /// Sorts all particles into the cells of a fresh grid (counting sort).
    fn bin(&mut self, positions: &[DVec3], radii: &[f64], sim_box: &SimBox, skin: f64) -> Grid {
        let n = positions.len();
        let rmax = radii.iter().copied().fold(0.0, f64::max);
        let cs = 2.0 * rmax + skin;
        let nx = ((sim_box.lx() / cs).floor() as usize).max(1);
        let nz = ((sim_box.lz() / cs).floor() as usize).max(1);
        let (ymin, ymax) = positions
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.y), b.max(p.y))
            });
        let ny = (((ymax - ymin) / cs).floor() as usize + 1).max(1);
        let g = Grid {
            nx,
            ny,
            nz,
            csx: sim_box.lx() / nx as f64,
            csz: sim_box.lz() / nz as f64,
            cs,
            ymin,
        };
        let ncell = nx * ny * nz;
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for p in positions {
            let (ix, iy, iz) = g.cell_xyz(*p);
            let k = g.key(ix, iy, iz) as u32;
            self.cell_of.push(k);
            self.cell_start[k as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.cell_start[..ncell]);
        for (i, &k) in self.cell_of.iter().enumerate() {
            let slot = &mut self.scratch[k as usize];
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        self.sorted_pos.clear();
        self.sorted_rad.clear();
        for &i in &self.sorted {
            self.sorted_pos.push(positions[i as usize]);
            self.sorted_rad.push(radii[i as usize]);
        }
        self.slot_of.clear();
        self.slot_of.resize(n, 0);
        for (s, &i) in self.sorted.iter().enumerate() {
            self.slot_of[i as usize] = s as u32;
        }
        self.filed_x.clear();
        self.filed_x.extend_from_slice(positions);
        self.filed_r.clear();
        self.filed_r.extend_from_slice(radii);
        self.extra.clear();
        self.is_extra.clear();
        self.is_extra.resize(n, false);
        self.grid = Some((g, [sim_box.lx(), sim_box.lz(), skin].map(f64::to_bits)));
        g
    }

    /// The grid of the last full binning with the particles that moved since
    /// filed anew (in their slot when still in their cell, else in `extra`),
    /// while the radii, box and skin are the same and few left their cells;
    /// else a full binning. Which pairs a search finds does not depend on the
    /// grid (each cell spans at least the largest range, and a particle
    /// filed in a clamped cell is still within one cell of its neighbours'),
    /// only the order it finds them in.
    fn refile(&mut self, positions: &[DVec3], radii: &[f64], sim_box: &SimBox, skin: f64) -> Grid {
        let n = positions.len();
        let bits = |x: &DVec3| x.to_array().map(f64::to_bits);
        if let Some((g, key)) = self.grid
            && key == [sim_box.lx(), sim_box.lz(), skin].map(f64::to_bits)
            && self.filed_x.len() == n
            && self.filed_r.as_slice() == radii
        {
            for (i, x) in positions.iter().enumerate() {
                if bits(x) == bits(&self.filed_x[i]) {
                    continue;
                }
                self.filed_x[i] = *x;
                if self.is_extra[i] {
                    continue;
                }
                let (ix, iy, iz) = g.cell_xyz(*x);
                let s = self.slot_of[i] as usize;
                if g.key(ix, iy, iz) as u32 == self.cell_of[i] {
                    self.sorted_pos[s] = *x;
                } else {
                    self.sorted_pos[s] = DVec3::NAN;
                    self.is_extra[i] = true;
                    self.extra.push(i as u32);
                }
            }
            if self.extra.len() <= MAX_EXTRA {
                return g;
            }
        }
        self.bin(positions, radii, sim_box, skin)
    }

    /// Calls `hit(j)` for every particle `j ≠ i` within `r_i + r_j + skin` of
    /// particle `i` (at `xi`, radius `ri`), in cell order.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn neighbours(
        &self,
        g: &Grid,
        sim_box: &SimBox,
        skin: f64,
        i: usize,
        xi: DVec3,
        ri: f64,
        mut hit: impl FnMut(u32),
    ) {
        let (ix, iy, iz) = g.cell_xyz(xi);
        let (ox, oz) = (offsets(g.nx), offsets(g.nz));
        for dy in [-1i64, 0, 1] {
            let y = iy as i64 + dy;
            if y < 0 || y >= g.ny as i64 {
                continue;
            }
            for &dz in oz {
                let z = wrap_cell(iz as i64 + dz, g.nz);
                for &dx in ox {
                    let x = wrap_cell(ix as i64 + dx, g.nx);
                    let k = g.key(x, y as usize, z);
                    let (a, b) = (self.cell_start[k] as usize, self.cell_start[k + 1] as usize);
                    for s in a..b {
                        let j = self.sorted[s];
                        if j as usize != i
                            && within(
                                sim_box,
                                xi,
                                self.sorted_pos[s],
                                ri + self.sorted_rad[s] + skin,
                            )
                        {
                            hit(j);
                        }
                    }
                }
            }
        }
        for &j in &self.extra {
            let j = j as usize;
            if j != i && within(sim_box, xi, self.filed_x[j], ri + self.filed_r[j] + skin) {
                hit(j as u32);
            }
        }
    }
}

impl CellList {
    /// The pairs within range with a moved particle, sorted, from the moved
    /// particles' neighbourhoods (a pair of two moved particles found once,
    /// from its first particle), on the kept grid.
    fn search_moved(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        moved: &[bool],
        fresh: &mut Vec<[u32; 2]>,
    ) {
        let g = self.refile(positions, radii, sim_box, skin);
        fresh.clear();
        for (i, _) in moved.iter().enumerate().filter(|(_, m)| **m) {
            self.neighbours(&g, sim_box, skin, i, positions[i], radii[i], |j| {
                let j = j as usize;
                if !moved[j] || j > i {
                    fresh.push([i.min(j) as u32, i.max(j) as u32]);
                }
            });
        }
        fresh.sort_unstable();
    }
}

impl BroadPhase for CellList {
    fn moved_pairs(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        moved: &[bool],
        pairs: &mut Vec<[u32; 2]>,
    ) -> bool {
        if positions.len() < 2 || moved.len() != positions.len() {
            return false;
        }
        self.search_moved(positions, radii, sim_box, skin, moved, pairs);
        true
    }

    fn find_pairs(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        pairs: &mut Vec<[u32; 2]>,
    ) {
        pairs.clear();
        let n = positions.len();
        if n < 2 {
            return;
        }
        let g = self.bin(positions, radii, sim_box, skin);
        // Pairs, emitted per particle i in ascending order of i (so the output is sorted).
        let mut js: Vec<u32> = std::mem::take(&mut self.scratch);
        for i in 0..n {
            js.clear();
            self.neighbours(&g, sim_box, skin, i, positions[i], radii[i], |j| {
                if j as usize > i {
                    js.push(j);
                }
            });
            js.sort_unstable();
            pairs.extend(js.iter().map(|&j| [i as u32, j]));
        }
        self.scratch = js;
    }

    fn update_pairs(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        moved: &[bool],
        old: &[[u32; 2]],
        pairs: &mut Vec<[u32; 2]>,
    ) {
        let n = positions.len();
        if n < 2 || moved.len() != n {
            return self.find_pairs(positions, radii, sim_box, skin, pairs);
        }
        let mut fresh = std::mem::take(&mut self.fresh);
        self.search_moved(positions, radii, sim_box, skin, moved, &mut fresh);
        // Merge with the kept pairs of two unmoved particles (both sorted, disjoint):
        // before each fresh pair, the kept ones below it. Pairs compare as
        // `i << 32 | j` (the order of `[i, j]`).
        pairs.clear();
        let key = |pr: &[u32; 2]| (u64::from(pr[0]) << 32) | u64::from(pr[1]);
        let kept = |pr: &[u32; 2]| !(moved[pr[0] as usize] || moved[pr[1] as usize]);
        let mut k = 0;
        for f in &fresh {
            let kf = key(f);
            while let Some(o) = old.get(k).filter(|o| key(o) < kf) {
                if kept(o) {
                    pairs.push(*o);
                }
                k += 1;
            }
            pairs.push(*f);
        }
        pairs.extend(old[k.min(old.len())..].iter().filter(|o| kept(o)));
        self.fresh = fresh;
    }
}

/// parry3d-f64's [`Bvh`] over AABBs inflated by half the skin, with periodic
/// images of the grains near the x and z boundaries added as extra leaves.
///
/// The tree is kept between calls: the leaves' boxes are updated in place
/// (`insert_or_update_partially`, images that appeared or vanished inserted or
/// removed) and the tree is rebuilt over its own storage (`Bvh::rebuild`), so
/// that a pair-list build allocates nothing once the sizes have settled.
#[derive(Default)]
pub struct ParryBvh {
    aabbs: Vec<Aabb>,
    image_of: Vec<u32>,
    workspace: BvhWorkspace,
    raw: Vec<[u32; 2]>,
    bvh: Option<Bvh>,
    /// Leaves in `bvh` (ids `0..leaves`).
    leaves: usize,
}

impl std::fmt::Debug for ParryBvh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParryBvh")
            .field("leaves", &self.aabbs.len())
            .finish()
    }
}

impl ParryBvh {
    /// An empty BVH broad phase.
    pub fn new() -> Self {
        Self::default()
    }
}

impl BroadPhase for ParryBvh {
    fn find_pairs(
        &mut self,
        positions: &[DVec3],
        radii: &[f64],
        sim_box: &SimBox,
        skin: f64,
        pairs: &mut Vec<[u32; 2]>,
    ) {
        pairs.clear();
        let n = positions.len();
        if n < 2 {
            return;
        }
        self.aabbs.clear();
        self.image_of.clear();
        for (p, r) in positions.iter().zip(radii) {
            self.aabbs
                .push(Aabb::from_half_extents(*p, DVec3::splat(r + 0.5 * skin)));
        }
        let (lx, lz) = (sim_box.lx(), sim_box.lz());
        for (i, (p, r)) in positions.iter().zip(radii).enumerate() {
            let h = r + 0.5 * skin;
            let sx = if p.x - h < 0.0 {
                Some(lx)
            } else if p.x + h >= lx {
                Some(-lx)
            } else {
                None
            };
            let sz = if p.z - h < 0.0 {
                Some(lz)
            } else if p.z + h >= lz {
                Some(-lz)
            } else {
                None
            };
            let shifts = [
                sx.map(|s| DVec3::new(s, 0.0, 0.0)),
                sz.map(|s| DVec3::new(0.0, 0.0, s)),
                sx.zip(sz).map(|(a, b)| DVec3::new(a, 0.0, b)),
            ];
            for shift in shifts.into_iter().flatten() {
                self.aabbs
                    .push(Aabb::from_half_extents(*p + shift, DVec3::splat(h)));
                self.image_of.push(i as u32);
            }
        }
        let m = self.aabbs.len();
        match &mut self.bvh {
            Some(bvh) => {
                for (id, aabb) in self.aabbs.iter().enumerate() {
                    bvh.insert_or_update_partially(*aabb, id as u32, 0.0);
                }
                for id in m..self.leaves {
                    bvh.remove(id as u32);
                }
                bvh.rebuild(&mut self.workspace, BvhBuildStrategy::Binned);
            }
            None => {
                self.bvh = Some(Bvh::from_leaves(BvhBuildStrategy::Binned, &self.aabbs));
            }
        }
        self.leaves = m;
        let Some(bvh) = &self.bvh else { return };
        let raw = &mut self.raw;
        raw.clear();
        let image_of = &self.image_of;
        let n32 = n as u32;
        bvh.traverse_bvtt_single_tree::<false>(&mut self.workspace, &mut |a: u32, b: u32| {
            let ia = if a < n32 {
                a
            } else {
                image_of[(a - n32) as usize]
            };
            let ib = if b < n32 {
                b
            } else {
                image_of[(b - n32) as usize]
            };
            if ia == ib || (a >= n32 && b >= n32) {
                return;
            }
            let (i, j) = if ia < ib { (ia, ib) } else { (ib, ia) };
            if within(
                sim_box,
                positions[i as usize],
                positions[j as usize],
                radii[i as usize] + radii[j as usize] + skin,
            ) {
                raw.push([i, j]);
            }
        });
        raw.sort_unstable();
        raw.dedup();
        pairs.extend_from_slice(raw);
    }
}
