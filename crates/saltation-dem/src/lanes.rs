//! Lane-parallel (SIMD) contact kinematics for the dense pair loop.
//!
//! The engine evaluates [`LANES`] pairs at once: their kinematics are gathered
//! into structs of arrays, the geometry (minimum image, distance, normal,
//! relative velocity) is computed with `wide` SIMD vectors, and the contact law gets
//! the batch through [`ContactLaw::force_lanes`]. Every operation is the same
//! IEEE operation, in the same order, as in the one-pair kernel, so the result
//! of each pair is bit-identical to the scalar path (tests/lanes.rs proves it);
//! which lane a pair lands in does not matter.

use glam::DVec3;
/// The SIMD type of one lane batch.
pub(crate) type F = wide::f64x4;

use crate::contact::ContactLaw;

/// Number of contacts a batch of [`ContactLanes`] holds.
pub const LANES: usize = 4;
// The kernel spells its lanes out.
const _: () = assert!(LANES == 4);

/// The kinematics of up to [`LANES`] contacts as structs of arrays (one lane
/// per contact), input of [`ContactLaw::force_lanes`].
///
/// Lanes with `active[l] == false` are padding or pairs out of contact: their
/// other fields hold unspecified finite values and their outputs are ignored.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactLanes {
    /// Which lanes hold a contact (overlap > 0).
    pub active: [bool; LANES],
    /// Overlap `r_i + r_j − |x_i − x_j|` per lane.
    pub overlap: [f64; LANES],
    /// Unit normal from `j` to `i`: x, y and z components, one array each.
    pub normal: [[f64; LANES]; 3],
    /// Normal relative speed per lane.
    pub normal_speed: [f64; LANES],
    /// Tangential relative velocity: x, y and z components.
    pub tangential_velocity: [[f64; LANES]; 3],
    /// Time step.
    pub dt: f64,
}

/// The forces of up to [`LANES`] contacts, output of [`ContactLaw::force_lanes`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForceLanes {
    /// Scalar normal force per lane (≥ 0).
    pub normal: [f64; LANES],
    /// Tangential force on `i`: x, y and z components.
    pub tangential: [[f64; LANES]; 3],
}

impl ContactLanes {
    /// The kinematics of lane `l` as a [`crate::ContactKinematics`].
    pub fn lane(&self, l: usize) -> crate::ContactKinematics {
        crate::ContactKinematics {
            overlap: self.overlap[l],
            normal: DVec3::new(self.normal[0][l], self.normal[1][l], self.normal[2][l]),
            normal_speed: self.normal_speed[l],
            tangential_velocity: DVec3::new(
                self.tangential_velocity[0][l],
                self.tangential_velocity[1][l],
                self.tangential_velocity[2][l],
            ),
            dt: self.dt,
        }
    }
}

/// Kinematics of one particle, packed for the pair kernel.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Kin {
    pub x: DVec3,
    pub r: f64,
    pub v: DVec3,
    /// Surface spin `r ω` (the pair kernel needs only this product).
    pub w: DVec3,
}

impl Kin {
    /// The record of a particle at `x` with radius `r`, velocity `v`, angular velocity `w`.
    #[inline(always)]
    pub fn new(x: DVec3, r: f64, v: DVec3, w: DVec3) -> Self {
        Self { x, r, v, w: r * w }
    }
}

/// Minimum image of one periodic component (`|d| < l`): the same operations
/// in `pair_one_detail` (the scalar reference) and [`pair_lanes`].
#[inline(always)]
fn min_image_scalar(d: f64, l: f64, h: f64) -> f64 {
    d - (if d > h { l } else { 0.0 }) + (if d < -h { l } else { 0.0 })
}

/// The force of one pair (the scalar kernel), updating its history; also
/// the normal force and the normal when in contact: the reference the SIMD
/// lanes are tested against, bit for bit.
#[cfg(test)]
pub(crate) fn pair_one_detail<L: ContactLaw>(
    law: &L,
    kin: &[Kin],
    pr: &[u32; 2],
    k: &L::PairConstants,
    h: &mut DVec3,
    pb: &Periodic,
    dt: f64,
) -> (PairForce, Option<(f64, DVec3)>) {
    let (a, c) = (&kin[pr[0] as usize], &kin[pr[1] as usize]);
    let mut d = a.x - c.x;
    d.x = min_image_scalar(d.x, pb.lx, pb.hx);
    d.z = min_image_scalar(d.z, pb.lz, pb.hz);
    let rs = a.r + c.r;
    let dist2 = d.length_squared();
    if dist2 >= rs * rs {
        *h = DVec3::ZERO;
        return (PairForce::default(), None);
    }
    let dist = dist2.sqrt();
    let n = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        DVec3::Y
    };
    // (r_i ω_i + r_j ω_j) × n; `w` holds r ω.
    let vr = a.v - c.v - (a.w + c.w).cross(n);
    let vn = vr.dot(n);
    let kin = crate::ContactKinematics {
        overlap: rs - dist,
        normal: n,
        normal_speed: vn,
        tangential_velocity: vr - vn * n,
        dt,
    };
    let (fnm, ft) = law.force(&kin, k, h);
    (
        PairForce {
            f: fnm * n + ft,
            c: n.cross(ft),
        },
        Some((fnm, n)),
    )
}

/// Force of one pair on its first particle, and `n × F_t`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct PairForce {
    pub f: DVec3,
    pub c: DVec3,
}

/// A vector of [`LANES`] 3-vectors as three `F`.
#[derive(Clone, Copy)]
pub(crate) struct V3 {
    pub x: F,
    pub y: F,
    pub z: F,
}

impl V3 {
    #[inline(always)]
    pub fn new(a: [[f64; LANES]; 3]) -> Self {
        Self {
            x: F::new(a[0]),
            y: F::new(a[1]),
            z: F::new(a[2]),
        }
    }
    #[inline(always)]
    pub fn to_arrays(self) -> [[f64; LANES]; 3] {
        [self.x.to_array(), self.y.to_array(), self.z.to_array()]
    }
    #[inline(always)]
    pub fn from_dvec3s(v: &[DVec3; LANES]) -> Self {
        Self {
            x: F::new([v[0].x, v[1].x, v[2].x, v[3].x]),
            y: F::new([v[0].y, v[1].y, v[2].y, v[3].y]),
            z: F::new([v[0].z, v[1].z, v[2].z, v[3].z]),
        }
    }
    #[inline(always)]
    pub fn lane(&self, l: usize) -> DVec3 {
        DVec3::new(
            self.x.as_array()[l],
            self.y.as_array()[l],
            self.z.as_array()[l],
        )
    }
    #[inline(always)]
    pub fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    /// `self * s` component-wise (glam's `DVec3 * f64`).
    #[inline(always)]
    pub fn scale(self, s: F) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    /// glam's `dot`: `(x·x) + (y·y) + (z·z)`, left to right.
    #[inline(always)]
    pub fn dot(self, o: Self) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// glam's `cross`, same operation order.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Self {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }
    #[inline(always)]
    pub fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
    /// Per lane: `self` where `m` is set, else `o`.
    #[inline(always)]
    pub fn select(m: F, a: Self, b: Self) -> Self {
        Self {
            x: m.select(a.x, b.x),
            y: m.select(a.y, b.y),
            z: m.select(a.z, b.z),
        }
    }
}

/// Box constants of the minimum image.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Periodic {
    pub lx: f64,
    pub lz: f64,
    pub hx: f64,
    pub hz: f64,
}

#[inline(always)]
fn min_image1(d: F, l: f64, h: f64) -> F {
    let (l, hp, hm) = (F::splat(l), F::splat(h), F::splat(-h));
    // `select(m, l, 0)` is `m & l`.
    d - (d.simd_gt(hp) & l) + (d.simd_lt(hm) & l)
}

/// The records of the grains of [`LANES`] pairs, their minimum-image
/// separations `x_i − x_j` and their radii: the gather of [`pair_lanes`] and
/// of the distance pass.
#[inline(always)]
#[allow(clippy::type_complexity, reason = "a private tuple of lane batches")]
fn separation<'k>(
    kin: &'k [Kin],
    pairs: &[[u32; 2]; LANES],
    pb: &Periodic,
) -> ([&'k Kin; LANES], [&'k Kin; LANES], V3, F, F) {
    let a = [
        &kin[pairs[0][0] as usize],
        &kin[pairs[1][0] as usize],
        &kin[pairs[2][0] as usize],
        &kin[pairs[3][0] as usize],
    ];
    let c = [
        &kin[pairs[0][1] as usize],
        &kin[pairs[1][1] as usize],
        &kin[pairs[2][1] as usize],
        &kin[pairs[3][1] as usize],
    ];
    let ax = V3::from_dvec3s(&[a[0].x, a[1].x, a[2].x, a[3].x]);
    let cx = V3::from_dvec3s(&[c[0].x, c[1].x, c[2].x, c[3].x]);
    let mut d = ax.sub(cx);
    d.x = min_image1(d.x, pb.lx, pb.hx);
    d.z = min_image1(d.z, pb.lz, pb.hz);
    let ri = F::new([a[0].r, a[1].r, a[2].r, a[3].r]);
    let rj = F::new([c[0].r, c[1].r, c[2].r, c[3].r]);
    (a, c, d, ri, rj)
}

/// Forces of [`LANES`] pairs, updating their histories; pairs out of contact
/// get a zero force and history.
#[inline(always)]
pub(crate) fn pair_lanes<L: ContactLaw>(
    law: &L,
    kin: &[Kin],
    pairs: &[[u32; 2]; LANES],
    consts: &[L::PairConstants; LANES],
    hist: &mut [DVec3; LANES],
    pb: &Periodic,
    dt: f64,
) -> PairLanes {
    let (a, c, d, ri, rj) = separation(kin, pairs, pb);
    let rs = ri + rj;
    let dist2 = d.dot(d);
    // Scalar kernel: `if dist2 >= rs²` → no contact (NaN stays "in contact").
    let apart = dist2.simd_ge(rs * rs);
    let apart_bits = apart.to_bitmask();
    let zero = F::splat(0.0);
    if apart_bits == (1 << LANES) - 1 {
        *hist = [DVec3::ZERO; LANES];
        let z = V3 {
            x: zero,
            y: zero,
            z: zero,
        };
        return PairLanes {
            f: z,
            c: z,
            ri,
            rj,
            n: z,
            fnm: zero,
        };
    }
    let dist = dist2.sqrt();
    let one = F::splat(1.0);
    let inv = one / dist;
    let mut n = d.scale(inv);
    let pos = dist.simd_gt(zero);
    if !pos.all() {
        // Coincident centres: the normal is +y, as in the scalar kernel.
        n = V3::select(
            pos,
            n,
            V3 {
                x: zero,
                y: one,
                z: zero,
            },
        );
    }
    let av = V3::from_dvec3s(&[a[0].v, a[1].v, a[2].v, a[3].v]);
    let aw = V3::from_dvec3s(&[a[0].w, a[1].w, a[2].w, a[3].w]);
    let cv = V3::from_dvec3s(&[c[0].v, c[1].v, c[2].v, c[3].v]);
    let cw = V3::from_dvec3s(&[c[0].w, c[1].w, c[2].w, c[3].w]);
    // vr = a.v − c.v − (r_i ω_i + r_j ω_j) × n, as glam evaluates it (`w` holds r ω).
    let vr = av.sub(cv).sub(aw.add(cw).cross(n));
    let vn = vr.dot(n);
    let vt = vr.sub(n.scale(vn));
    let lanes = ContactLanes {
        active: [
            apart_bits & 1 == 0,
            apart_bits & 2 == 0,
            apart_bits & 4 == 0,
            apart_bits & 8 == 0,
        ],
        overlap: (rs - dist).to_array(),
        normal: n.to_arrays(),
        normal_speed: vn.to_array(),
        tangential_velocity: vt.to_arrays(),
        dt,
    };
    let fo = law.force_lanes(&lanes, consts, hist);
    let fnm = F::new(fo.normal);
    let ft = V3::new(fo.tangential);
    let mut f = n.scale(fnm).add(ft);
    let mut cr = n.cross(ft);
    if apart_bits != 0 {
        // Pairs out of contact: exactly the scalar kernel's zero force and history.
        let z = V3 {
            x: zero,
            y: zero,
            z: zero,
        };
        f = V3::select(apart, z, f);
        cr = V3::select(apart, z, cr);
        for (l, h) in hist.iter_mut().enumerate() {
            if apart_bits & (1 << l) != 0 {
                *h = DVec3::ZERO;
            }
        }
    }
    PairLanes {
        f,
        c: cr,
        ri,
        rj,
        n,
        fnm,
    }
}

/// Output of [`pair_lanes`]: per lane the force on the first particle, `n × F_t`,
/// the two radii, and for the lanes in contact the normal (from the second
/// grain to the first) and the normal force, as the scalar kernel gives them
/// (`pair_one_detail`; what the rolling torque reads).
#[derive(Clone, Copy)]
pub(crate) struct PairLanes {
    pub f: V3,
    pub c: V3,
    pub ri: F,
    pub rj: F,
    pub n: V3,
    pub fnm: F,
}

/// Bit `l` set when pair `l` is further apart than `margin`
/// (`|d|² ≥ (r_i + r_j + margin)²`); with `margin = 0` this is
/// [`pair_lanes`]'s own out-of-contact test (`r_i + r_j + 0` is `r_i + r_j`),
/// on the positions and radii only.
#[inline(always)]
fn apart_bits(kin: &[Kin], pairs: &[[u32; 2]; LANES], pb: &Periodic, margin: f64) -> u32 {
    let (_, _, d, ri, rj) = separation(kin, pairs, pb);
    let rs = ri + rj;
    let rs = if margin > 0.0 {
        rs + F::splat(margin)
    } else {
        rs
    };
    d.dot(d).simd_ge(rs * rs).to_bitmask()
}

/// Whether pair `pr` is further apart than `margin` (`|d|² ≥ (r_i + r_j +
/// margin)²`, the test of [`apart_bits`] for one pair).
#[inline(always)]
pub(crate) fn apart_one(kin: &[Kin], pr: &[u32; 2], pb: &Periodic, margin: f64) -> bool {
    let (a, c) = (&kin[pr[0] as usize], &kin[pr[1] as usize]);
    let mut d = a.x - c.x;
    d.x = min_image_scalar(d.x, pb.lx, pb.hx);
    d.z = min_image_scalar(d.z, pb.lz, pb.hz);
    let rs = a.r + c.r + margin;
    d.length_squared() >= rs * rs
}

/// Calls `f(batch, first, len)` for the batches of [`LANES`] pairs of a list,
/// in order; a shorter last batch is padded with copies of its last pair.
#[inline(always)]
fn for_batches(pairs: &[[u32; 2]], mut f: impl FnMut(&[[u32; 2]; LANES], usize, usize)) {
    let (p4, pt) = pairs.as_chunks::<LANES>();
    for (b, p) in p4.iter().enumerate() {
        f(p, b * LANES, LANES);
    }
    if !pt.is_empty() {
        let t = pt.len();
        let p: [[u32; 2]; LANES] = std::array::from_fn(|l| pt[l.min(t - 1)]);
        f(&p, pairs.len() - t, t);
    }
}

/// Pairs per chunk of the dense loop ([`pair_chunk`]).
pub(crate) const CHUNK: usize = 256;

/// Forces of up to [`CHUNK`] pairs, updating their histories. A cheap distance
/// test first sorts out the pairs out of contact (their history becomes zero,
/// as in the scalar kernel; they get no call); the touching ones go through
/// [`pair_lanes`] [`LANES`] at a time (a shorter last batch is padded with
/// copies of its last pair), and `sink(q, out, m)` receives each batch: pair
/// `q[l]` (an index into this chunk) has the force of lane `l`, `l < m`, in
/// pair order. Each result equals the scalar kernel's, bit for bit; a pair out
/// of contact has the force +0 there, so leaving it out of a sum changes no
/// bit (a sum of finite terms started at +0 is never −0).
///
/// Pairs for which `inactive(pair)` holds (neither grain awake) are left
/// alone: no call, history untouched.
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "hot inline kernel on plain slices"
)]
pub(crate) fn pair_chunk<L: ContactLaw>(
    law: &L,
    kin: &[Kin],
    pairs: &[[u32; 2]],
    inactive: impl Fn(&[u32; 2]) -> bool,
    consts: &[L::PairConstants],
    hist: &mut [DVec3],
    pb: &Periodic,
    dt: f64,
    sink: impl FnMut(&[usize; LANES], &PairLanes, usize),
) {
    let n = pairs.len();
    debug_assert!(n <= CHUNK && consts.len() == n && hist.len() == n);
    pair_chunk_near(
        law,
        kin,
        pairs,
        &IN_ORDER[..n],
        inactive,
        consts,
        hist,
        pb,
        dt,
        sink,
    );
}

/// `IN_ORDER[l] == l`: the slots of a chunk whose constants and histories
/// lie in pair order ([`pair_chunk`]).
pub(crate) static IN_ORDER: [u32; CHUNK] = {
    let mut a = [0u32; CHUNK];
    let mut i = 0;
    while i < CHUNK {
        a[i] = i as u32;
        i += 1;
    }
    a
};

/// [`pair_chunk`] over a chunk of a sublist of the pair list (the near list,
/// the active pairs): pair `l` of the chunk has its constants and history at
/// `slot[l]` of `consts` and `hist` (the whole list's).
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "hot inline kernel on plain slices"
)]
pub(crate) fn pair_chunk_near<L: ContactLaw>(
    law: &L,
    kin: &[Kin],
    pairs: &[[u32; 2]],
    slot: &[u32],
    inactive: impl Fn(&[u32; 2]) -> bool,
    consts: &[L::PairConstants],
    hist: &mut [DVec3],
    pb: &Periodic,
    dt: f64,
    sink: impl FnMut(&[usize; LANES], &PairLanes, usize),
) {
    let n = pairs.len();
    debug_assert!(n <= CHUNK && slot.len() == n);
    let mut idx = [0u16; CHUNK + LANES];
    let mut m = 0usize;
    let (p4, pt) = pairs.as_chunks::<LANES>();
    let (s4, st) = slot.as_chunks::<LANES>();
    // Note the touching pairs; zero the histories of the others (branch-free).
    #[inline(always)]
    fn push(
        (bits, base, ss): (u32, usize, &[u32]),
        pairs: &[[u32; 2]],
        inactive: &impl Fn(&[u32; 2]) -> bool,
        hist: &mut [DVec3],
        idx: &mut [u16; CHUNK + LANES],
        m: &mut usize,
    ) {
        for (l, &q) in ss.iter().enumerate() {
            let off = u32::from(inactive(&pairs[base + l]));
            let apart = (bits >> l) & 1;
            idx[*m] = (base + l) as u16;
            *m += ((apart | off) ^ 1) as usize;
            let h = &mut hist[q as usize];
            *h = keep_if_zero(apart & (off ^ 1), *h);
        }
    }
    for (b, (p, s)) in p4.iter().zip(s4).enumerate() {
        let batch = (apart_bits(kin, p, pb, 0.0), b * LANES, &s[..]);
        push(batch, pairs, &inactive, hist, &mut idx, &mut m);
    }
    if !pt.is_empty() {
        let t = pt.len();
        let p: [[u32; 2]; LANES] = std::array::from_fn(|l| pt[l.min(t - 1)]);
        let batch = (apart_bits(kin, &p, pb, 0.0), n - t, st);
        push(batch, pairs, &inactive, hist, &mut idx, &mut m);
    }
    touching_batches(
        law,
        kin,
        pairs,
        &idx[..m],
        |l| slot[l] as usize,
        consts,
        hist,
        pb,
        dt,
        sink,
    );
}

/// Whether every component of `h` is +0 (the history of a pair apart).
#[inline(always)]
pub(crate) fn zero_bits(h: DVec3) -> bool {
    (h.x.to_bits() | h.y.to_bits() | h.z.to_bits()) == 0
}

/// `h` when `apart == 0`, else zero (branch-free).
#[inline(always)]
fn keep_if_zero(apart: u32, h: DVec3) -> DVec3 {
    let keep = u64::from(apart).wrapping_sub(1);
    DVec3::new(
        f64::from_bits(h.x.to_bits() & keep),
        f64::from_bits(h.y.to_bits() & keep),
        f64::from_bits(h.z.to_bits() & keep),
    )
}

/// The touching pairs `idx` (indices into `pairs`, ascending) through
/// [`pair_lanes`], [`LANES`] at a time; pair `l` has its constants and
/// history at `slot(l)`.
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "hot inline kernel on plain slices"
)]
fn touching_batches<L: ContactLaw>(
    law: &L,
    kin: &[Kin],
    pairs: &[[u32; 2]],
    idx: &[u16],
    slot: impl Fn(usize) -> usize,
    consts: &[L::PairConstants],
    hist: &mut [DVec3],
    pb: &Periodic,
    dt: f64,
    mut sink: impl FnMut(&[usize; LANES], &PairLanes, usize),
) {
    let m = idx.len();
    let mut s = 0;
    while s < m {
        let e = (s + LANES).min(m);
        let sel: [usize; LANES] = std::array::from_fn(|l| idx[(s + l).min(e - 1)] as usize);
        let g: [usize; LANES] = std::array::from_fn(|l| slot(sel[l]));
        let p = [pairs[sel[0]], pairs[sel[1]], pairs[sel[2]], pairs[sel[3]]];
        let k = [consts[g[0]], consts[g[1]], consts[g[2]], consts[g[3]]];
        let mut h = [hist[g[0]], hist[g[1]], hist[g[2]], hist[g[3]]];
        let res = pair_lanes(law, kin, &p, &k, &mut h, pb, dt);
        for l in 0..e - s {
            hist[g[l]] = h[l];
        }
        sink(&sel, &res, e - s);
        s = e;
    }
}

/// The near list of `pairs` at the positions of `kin`: the indices (ascending)
/// and the pairs that are closer than `margin` to contact
/// (`|d| < r_i + r_j + margin`) or hold a tangential history other than +0.
/// A pair left out is out of contact with the history the kernel would give
/// it (+0), and stays out of contact while no grain has moved `margin / 2`,
/// whatever the statuses: leaving it out changes no bit.
pub(crate) fn near_filter(
    kin: &[Kin],
    pairs: &[[u32; 2]],
    hist: &[DVec3],
    pb: &Periodic,
    margin: f64,
    near_idx: &mut Vec<u32>,
    near_pairs: &mut Vec<[u32; 2]>,
) {
    near_idx.clear();
    near_pairs.clear();
    for_batches(pairs, |p, base, t| {
        let bits = apart_bits(kin, p, pb, margin);
        for l in 0..t {
            if (bits >> l) & 1 == 0 || !zero_bits(hist[base + l]) {
                near_idx.push((base + l) as u32);
                near_pairs.push(p[l]);
            }
        }
    });
}

/// [`near_filter`] of a sublist of the pair list (the active pairs): pair
/// `l` of `pairs` has its history at `slot[l]` of `hist` (the whole list's);
/// a pair with `keep(pair, slot)` stays whatever its distance. Pushes the slots,
/// the pairs and the owners (`owner[l]`, carried along) kept, in the order
/// of `pairs`.
#[allow(
    clippy::too_many_arguments,
    reason = "plain slices and the three outputs"
)]
pub(crate) fn near_filter_slots(
    kin: &[Kin],
    pairs: &[[u32; 2]],
    slot: &[u32],
    owner: &[u32],
    hist: &[DVec3],
    pb: &Periodic,
    margin: f64,
    keep: impl Fn(&[u32; 2], u32) -> bool,
    near_idx: &mut Vec<u32>,
    near_pairs: &mut Vec<[u32; 2]>,
    near_owner: &mut Vec<u32>,
) {
    debug_assert_eq!(pairs.len(), slot.len());
    debug_assert_eq!(pairs.len(), owner.len());
    near_idx.clear();
    near_pairs.clear();
    near_owner.clear();
    for_batches(pairs, |p, base, t| {
        let bits = apart_bits(kin, p, pb, margin);
        for l in 0..t {
            let q = slot[base + l];
            if (bits >> l) & 1 == 0 || !zero_bits(hist[q as usize]) || keep(&p[l], q) {
                near_idx.push(q);
                near_pairs.push(p[l]);
                near_owner.push(owner[base + l]);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HertzMindlin, LinearSpringDashpot};
    use rand::{RngExt, SeedableRng};

    fn random_kin(rng: &mut rand_pcg::Pcg64, n: usize, l: f64) -> Vec<Kin> {
        (0..n)
            .map(|_| {
                let r = rng.random_range(0.5e-4..1.5e-4);
                let x = DVec3::new(
                    rng.random_range(0.0..l),
                    rng.random_range(0.0..4e-4),
                    rng.random_range(0.0..l),
                );
                let v = DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let w = DVec3::new(
                    rng.random_range(-1e4..1e4),
                    rng.random_range(-1e4..1e4),
                    rng.random_range(-1e4..1e4),
                );
                Kin::new(x, r, v, w)
            })
            .collect()
    }

    fn check<L: ContactLaw>(law: &L, consts: impl Fn(usize) -> L::PairConstants) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        // A box barely larger than two grains: many overlaps, periodic images,
        // sliding and sticking contacts, pairs out of contact.
        let l = 1.2e-3;
        let pb = Periodic {
            lx: l,
            lz: l,
            hx: 0.5 * l,
            hz: 0.5 * l,
        };
        let n = 64;
        let mut kin = random_kin(&mut rng, n, l);
        // Coincident centres.
        kin[1].x = kin[0].x;
        let mut pairs = Vec::new();
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                pairs.push([i, j]);
            }
        }
        let k: Vec<L::PairConstants> = (0..pairs.len()).map(&consts).collect();
        let h0: Vec<DVec3> = (0..pairs.len())
            .map(|_| {
                DVec3::new(
                    rng.random_range(-1e-5..1e-5),
                    rng.random_range(-1e-5..1e-5),
                    rng.random_range(-1e-5..1e-5),
                )
            })
            .collect();
        let h_in = h0.clone();
        let (mut hs, mut hv) = (h0.clone(), h0);
        let (scalar, contact): (Vec<PairForce>, Vec<_>) = pairs
            .iter()
            .zip(&k)
            .zip(hs.iter_mut())
            .map(|((p, k), h)| pair_one_detail(law, &kin, p, k, h, &pb, 1e-7))
            .unzip();
        let mut lanes = vec![PairForce::default(); pairs.len()];
        let mut lane_contact = vec![None; pairs.len()];
        // An odd length exercises padded last batches.
        let m = pairs.len() - 3;
        for (c, ((p, k), h)) in pairs[..m]
            .chunks(CHUNK)
            .zip(k[..m].chunks(CHUNK))
            .zip(hv[..m].chunks_mut(CHUNK))
            .enumerate()
        {
            pair_chunk(
                law,
                &kin,
                p,
                |_| false,
                k,
                h,
                &pb,
                1e-7,
                |q, out, len| {
                    for l in 0..len {
                        lanes[c * CHUNK + q[l]] = PairForce {
                            f: out.f.lane(l),
                            c: out.c.lane(l),
                        };
                        let fnm = out.fnm.as_array()[l];
                        lane_contact[c * CHUNK + q[l]] = Some((fnm, out.n.lane(l)));
                    }
                },
            );
        }
        let touching = scalar[..m].iter().filter(|f| f.f != DVec3::ZERO).count();
        assert!(
            touching > 100 && touching < m,
            "{touching} of {m} in contact"
        );
        // Many springs come out shorter than they went in (reset to the Coulomb
        // cap, or projected onto the new tangent plane).
        let sliding = (0..m)
            .filter(|&q| scalar[q].f != DVec3::ZERO && hs[q].length() < 0.99 * h_in[q].length())
            .count();
        assert!(sliding > 10, "{sliding} sliding contacts");
        let b = |v: &DVec3| v.to_array().map(f64::to_bits);
        for q in 0..m {
            assert_eq!(b(&scalar[q].f), b(&lanes[q].f), "force of pair {q}");
            assert_eq!(b(&scalar[q].c), b(&lanes[q].c), "n × F_t of pair {q}");
            assert_eq!(b(&hs[q]), b(&hv[q]), "history of pair {q}");
            // The normal force and the normal (what the rolling torque reads)
            // of each pair in contact; the others do not reach the sink.
            let bits = |c: Option<(f64, DVec3)>| c.map(|(f, n)| (f.to_bits(), b(&n)));
            assert_eq!(
                bits(contact[q]),
                bits(lane_contact[q]),
                "contact of pair {q}"
            );
        }
    }

    #[test]
    fn simd_linear_kernel_is_bit_identical_to_the_scalar_kernel() {
        let law = LinearSpringDashpot::new(1e4, 0.9, 0.5).unwrap();
        check(&law, |q| {
            law.pair_constants(1e-8 * (1.0 + (q % 7) as f64), 5e-5)
        });
        let damped = law.with_tangential_damping_ratio(0.4).unwrap();
        check(&damped, |q| {
            damped.pair_constants(1e-8 * (1.0 + (q % 5) as f64), 5e-5)
        });
    }

    #[test]
    fn default_lane_batches_of_other_laws_match_their_scalar_force() {
        let law = HertzMindlin::new(1e8, 0.25, 0.9, 0.5).unwrap();
        check(&law, |q| {
            law.pair_constants(1e-8 * (1.0 + (q % 3) as f64), 5e-5)
        });
    }
}
