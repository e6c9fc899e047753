//! Per-grain Verlet allowances: how far a grain may move from its position at
//! the last pair-list build before the list can miss a contact.
//!
//! # The rule
//!
//! At each build every grain gets an allowance `a_i`: `skin / 2` by default;
//! for an *isolated* grain (no pair in the new list, and not a wall
//! candidate: its gap to each wall is at least `skin`),
//! `a_i = max(skin, g_i) / 2`, where `g_i` is a lower bound of its surface gap
//! to every other grain (periodic minimum image) and to the walls, at the
//! build positions. The list is rebuilt once some grain has moved more than
//! its allowance; while none has, every touching pair is in the list and
//! every grain touching a wall is a wall candidate.
//!
//! # Proof
//!
//! *Pairs.* Let `(i, j)` be absent from the list built at `x_ref`, at surface
//! gap `s = |x_ref_i − x_ref_j| − r_i − r_j` (minimum image). Absent means
//! `s ≥ skin`; if `i` is isolated, `s ≥ g_i` (a lower bound of its gap to
//! every grain), and likewise for `j`. So `a_i ≤ max(skin, g_i) / 2 ≤ s / 2`
//! whether or not `i` is isolated, and the same for `j`. After displacements
//! `u_i`, `u_j` (`|u| ≤ a`), the centre distance of every image is at least
//! `|x_ref_i − x_ref_j| − |u_i| − |u_j| ≥ r_i + r_j + s − (a_i + a_j) ≥ r_i + r_j`:
//! no overlap. A pair in the list is evaluated anyway (a pair that does not
//! touch adds `+0` to the sums, and its history is reset to `+0` at
//! separation), so the forces do not depend on when the list was built.
//!
//! *Walls.* A non-candidate has wall gap `G ≥ skin` at the build; for an
//! isolated grain also `G ≥ g_i`, so `a_i ≤ G / 2 < G`: it cannot reach the
//! wall before the next build (a non-isolated one moves at most `skin / 2`).
//!
//! *Displacements* are measured as the minimum image of `x − x_ref`, which is
//! the true displacement while it stays below half a periodic side: the
//! allowance is capped at a quarter of the smaller periodic side, and once
//! any grain has moved `skin / 2` the check runs after every drift (so a
//! grain is caught at the first step it passes its allowance).
//!
//! `g_i` is found by brute force over all grains (`O(N)` per isolated grain)
//! for at most [`MAX_ISOLATED`] isolated grains; with more (a dilute gas),
//! everyone keeps `skin / 2`, so a build never costs `O(N²)`.

use glam::DVec3;

use crate::SimBox;

/// Most isolated grains that get a gap-based allowance at one build.
pub(crate) const MAX_ISOLATED: usize = 64;

/// The grains whose allowance exceeds `skin / 2`, as `(index, a_i²)` in
/// ascending index order (everyone else has `(skin / 2)²`), from the build
/// positions `x_ref`, the radii and the per-grain pair counts
/// (`csr_offset`, `n + 1` entries, of the list built at `x_ref`).
pub(crate) fn isolated_allowances(
    x_ref: &[DVec3],
    radius: &[f64],
    csr_offset: &[u32],
    sim_box: &SimBox,
    skin: f64,
    out: &mut Vec<(u32, f64)>,
) {
    out.clear();
    let n = x_ref.len();
    if csr_offset.len() != n + 1 || radius.len() != n {
        return;
    }
    let (ly, top) = (sim_box.ly(), sim_box.top_wall());
    // Wall gaps: the wall-candidate rule of `mark_wall_candidates`, at `x_ref`.
    let wall_gap = |i: usize| {
        let (y, r) = (x_ref[i].y, radius[i]);
        if top { (y - r).min(ly - r - y) } else { y - r }
    };
    let isolated = |i: usize| {
        let (y, r) = (x_ref[i].y, radius[i]);
        let candidate = y < r + skin || (top && y > ly - r - skin);
        csr_offset[i + 1] == csr_offset[i] && !candidate
    };
    let mut count = 0;
    for i in 0..n {
        if isolated(i) {
            count += 1;
            if count > MAX_ISOLATED {
                return;
            }
        }
    }
    if count == 0 {
        return;
    }
    let r_max = radius.iter().copied().fold(0.0, f64::max);
    let h = 0.5 * skin;
    let cap = 0.25 * sim_box.lx().min(sim_box.lz());
    for i in 0..n {
        if !isolated(i) {
            continue;
        }
        let xi = x_ref[i];
        // Smallest squared centre distance to any other grain; the gap bound
        // then takes the largest radius for the other grain.
        let mut m2 = f64::INFINITY;
        for (j, xj) in x_ref.iter().enumerate() {
            let d2 = sim_box.minimum_image(xi - *xj).length_squared();
            if j != i && d2 < m2 {
                m2 = d2;
            }
        }
        let g = (m2.sqrt() - radius[i] - r_max).min(wall_gap(i));
        // A relative margin far above the rounding of the sums above.
        let g = g - 1e-9 * g.abs();
        let a = (0.5 * skin.max(g)).min(cap);
        if a > h {
            out.push((i as u32, a * a));
        }
    }
}

/// Whether some grain of `grains` (or of all grains when `None`) has moved
/// farther than its allowance: `(skin / 2)²` = `h2` unless listed in `allow`
/// (sorted by index).
pub(crate) fn over_allowance(
    position: &[DVec3],
    x_ref: &[DVec3],
    sim_box: &SimBox,
    h2: f64,
    allow: &[(u32, f64)],
    grains: Option<&[&[u32]]>,
) -> bool {
    let d2 = |i: usize| {
        sim_box
            .minimum_image(position[i] - x_ref[i])
            .length_squared()
    };
    match grains {
        Some(lists) => lists.iter().flat_map(|l| l.iter()).any(|&i| {
            let a2 = match allow.binary_search_by_key(&i, |e| e.0) {
                Ok(k) => allow[k].1,
                Err(_) => h2,
            };
            d2(i as usize) > a2
        }),
        None => {
            if allow.iter().any(|&(i, a2)| d2(i as usize) > a2) {
                return true;
            }
            let mut next = allow.iter().map(|e| e.0 as usize).peekable();
            (0..position.len()).any(|i| {
                if next.peek() == Some(&i) {
                    next.next();
                    false
                } else {
                    d2(i) > h2
                }
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Per-grain pair counts (`csr_offset`) of the brute-force list within
    /// `r_i + r_j + skin`.
    fn offsets(x: &[DVec3], r: &[f64], b: &SimBox, skin: f64) -> Vec<u32> {
        let n = x.len();
        let mut count = vec![0u32; n];
        for i in 0..n {
            for j in i + 1..n {
                let range = r[i] + r[j] + skin;
                if b.minimum_image(x[i] - x[j]).length_squared() < range * range {
                    count[i] += 1;
                    count[j] += 1;
                }
            }
        }
        let mut off = vec![0u32; n + 1];
        for i in 0..n {
            off[i + 1] = off[i] + count[i];
        }
        off
    }

    #[test]
    fn allowances_stay_within_half_of_every_gap_and_skip_grains_with_neighbours() {
        let b = SimBox::new(1e-2, 2e-2, 1e-2).unwrap().with_top_wall(true);
        let skin = 2e-5;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        // A few clustered grains and a few far apart.
        let mut x = Vec::new();
        let mut r = Vec::new();
        for k in 0..40 {
            let spread = if k < 30 { 1e-3 } else { 1e-2 };
            x.push(DVec3::new(
                rng.random_range(0.0..spread),
                rng.random_range(2e-4..(2e-3 + spread)),
                rng.random_range(0.0..spread),
            ));
            r.push(rng.random_range(8e-5..1.2e-4));
        }
        let off = offsets(&x, &r, &b, skin);
        let mut allow = Vec::new();
        isolated_allowances(&x, &r, &off, &b, skin, &mut allow);
        assert!(!allow.is_empty(), "no isolated grain in the scene");
        for &(i, a2) in &allow {
            let i = i as usize;
            assert_eq!(off[i], off[i + 1], "grain {i} has a pair");
            let a = a2.sqrt();
            assert!(a > 0.5 * skin);
            for j in (0..x.len()).filter(|&j| j != i) {
                let gap = b.minimum_image(x[i] - x[j]).length() - r[i] - r[j];
                assert!(
                    2.0 * a <= gap,
                    "grain {i}: 2 a = {} > gap {gap} to {j}",
                    2.0 * a
                );
            }
            let wall = (x[i].y - r[i]).min(b.ly() - r[i] - x[i].y);
            assert!(2.0 * a <= wall && wall >= skin);
        }
    }

    #[test]
    fn more_isolated_grains_than_the_cap_all_keep_half_the_skin() {
        let b = SimBox::new(1.0, 1.0, 1.0).unwrap();
        let n = MAX_ISOLATED + 1;
        let x: Vec<DVec3> = (0..n)
            .map(|k| DVec3::new((k as f64 + 0.5) / n as f64, 0.5, 0.5))
            .collect();
        let r = vec![1e-4; n];
        let off = vec![0u32; n + 1];
        let mut allow = vec![(0, 1.0)];
        isolated_allowances(&x, &r, &off, &b, 1e-5, &mut allow);
        assert!(allow.is_empty());
        isolated_allowances(&x[1..], &r[1..], &off[1..], &b, 1e-5, &mut allow);
        assert_eq!(allow.len(), MAX_ISOLATED);
    }

    #[test]
    fn over_allowance_uses_each_grains_own_allowance() {
        let b = SimBox::new(1.0, 1.0, 1.0).unwrap();
        let x_ref = vec![DVec3::splat(0.5); 3];
        let mut x = x_ref.clone();
        let (h2, allow) = (1e-4, [(1u32, 1e-2)]);
        x[1].x += 0.05; // within its own allowance (0.1), beyond h = 0.01
        assert!(!over_allowance(&x, &x_ref, &b, h2, &allow, None));
        assert!(!over_allowance(&x, &x_ref, &b, h2, &allow, Some(&[&[1]])));
        x[2].z -= 0.011; // beyond h
        assert!(over_allowance(&x, &x_ref, &b, h2, &allow, None));
        assert!(over_allowance(
            &x,
            &x_ref,
            &b,
            h2,
            &allow,
            Some(&[&[1], &[2]])
        ));
        assert!(!over_allowance(
            &x,
            &x_ref,
            &b,
            h2,
            &allow,
            Some(&[&[0, 1]])
        ));
        x[1].x += 0.06; // beyond its own allowance
        assert!(over_allowance(&x, &x_ref, &b, h2, &allow, Some(&[&[1]])));
    }
}
