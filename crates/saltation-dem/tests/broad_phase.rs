//! Both broad phases return the same pair set as brute force, dense and dilute, across periodic sides.

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use saltation_dem::{BroadPhase, CellList, ParryBvh, SimBox};

fn brute(x: &[DVec3], r: &[f64], b: &SimBox, skin: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let d = b.minimum_image_any(x[i] - x[j]).length();
            if d < r[i] + r[j] + skin {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

fn check(x: &[DVec3], r: &[f64], b: &SimBox, skin: f64) -> usize {
    let reference = brute(x, r, b, skin);
    let mut cl = Vec::new();
    CellList::new().find_pairs(x, r, b, skin, &mut cl);
    let mut bvh = Vec::new();
    ParryBvh::new().find_pairs(x, r, b, skin, &mut bvh);
    assert_eq!(cl, reference, "cell list differs from brute force");
    assert_eq!(bvh, reference, "parry BVH differs from brute force");
    reference.len()
}

fn radii(n: usize, rng: &mut Pcg64, d: f64) -> Vec<f64> {
    (0..n)
        .map(|_| 0.5 * d * rng.random_range(0.7..1.3))
        .collect()
}

#[test]
fn cell_list_and_bvh_agree_with_brute_force_on_a_dense_periodic_bed() {
    let d = 2e-4;
    let b = SimBox::new(12.0 * d, 100.0 * d, 7.5 * d).unwrap();
    let mut rng = Pcg64::seed_from_u64(1);
    let mut x = Vec::new();
    for iy in 0..8 {
        for iz in 0..7 {
            for ix in 0..12 {
                let p = DVec3::new(
                    ix as f64 + 0.5,
                    iy as f64 + 0.5,
                    iz as f64 * 7.5 / 7.0 + 0.5,
                ) * d
                    + DVec3::new(
                        rng.random_range(-0.1..0.1),
                        rng.random_range(-0.1..0.1),
                        rng.random_range(-0.1..0.1),
                    ) * d;
                x.push(b.wrap(p));
            }
        }
    }
    let r = radii(x.len(), &mut rng, d);
    let n = check(&x, &r, &b, 0.1 * d);
    assert!(n > x.len(), "dense scene must have many pairs, got {n}");
}

#[test]
fn cell_list_and_bvh_agree_with_brute_force_on_a_dilute_tall_scene() {
    let d = 2e-4;
    let b = SimBox::new(20.0 * d, 700.0 * d, 8.0 * d).unwrap();
    let mut rng = Pcg64::seed_from_u64(2);
    let x: Vec<DVec3> = (0..600)
        .map(|_| {
            DVec3::new(
                rng.random_range(0.0..b.lx()),
                rng.random_range(0.0..60.0 * d),
                rng.random_range(0.0..b.lz()),
            )
        })
        .collect();
    let r = radii(x.len(), &mut rng, d);
    let n = check(&x, &r, &b, 0.1 * d);
    assert!(
        n > 10,
        "dilute scene should still have a few pairs, got {n}"
    );
}

#[test]
fn pairs_across_the_periodic_corner_are_found() {
    let b = SimBox::new(1.0, 1.0, 1.0).unwrap();
    let x = [
        DVec3::new(0.01, 0.5, 0.01),
        DVec3::new(0.99, 0.5, 0.99),
        DVec3::new(0.99, 0.5, 0.01),
        DVec3::new(0.5, 0.5, 0.5),
    ];
    let r = [0.02; 4];
    assert_eq!(check(&x, &r, &b, 0.01), 3);
}

#[test]
fn a_reused_bvh_agrees_with_brute_force_as_grains_move_and_images_change() {
    // One ParryBvh (its tree updated in place) over a sequence of scenes whose
    // grains move, cross the periodic sides (images appear and vanish) and
    // change in number.
    let d = 2e-4;
    let b = SimBox::new(10.0 * d, 100.0 * d, 6.0 * d).unwrap();
    let mut rng = Pcg64::seed_from_u64(5);
    let mut x: Vec<DVec3> = (0..300)
        .map(|_| {
            DVec3::new(
                rng.random_range(0.0..b.lx()),
                rng.random_range(0.0..8.0 * d),
                rng.random_range(0.0..b.lz()),
            )
        })
        .collect();
    let mut r = radii(x.len(), &mut rng, d);
    let mut bvh = ParryBvh::new();
    let mut pairs = Vec::new();
    for round in 0..12 {
        for p in x.iter_mut() {
            let step = DVec3::new(
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.6..0.6),
            ) * d;
            *p = b.wrap(*p + step);
            p.y = p.y.max(0.0);
        }
        if round % 4 == 3 {
            // Fewer grains: leaves beyond the new count are removed.
            x.truncate(x.len() - 40);
            r.truncate(x.len());
        }
        bvh.find_pairs(&x, &r, &b, 0.1 * d, &mut pairs);
        assert_eq!(pairs, brute(&x, &r, &b, 0.1 * d), "round {round}");
    }
}

#[test]
fn updating_the_pairs_of_the_moved_grains_gives_the_full_search_pair_set() {
    // A dense periodic bed where a few grains move a lot (across cells and the
    // periodic sides) and the rest stay put: the partial update from the old
    // list must equal a fresh search, round after round.
    let d = 2e-4;
    let b = SimBox::new(12.0 * d, 40.0 * d, 7.5 * d).unwrap();
    let mut rng = Pcg64::seed_from_u64(7);
    let mut x: Vec<DVec3> = (0..600)
        .map(|_| {
            b.wrap(
                DVec3::new(
                    rng.random_range(0.0..12.0),
                    rng.random_range(0.5..10.0),
                    rng.random_range(0.0..7.5),
                ) * d,
            )
        })
        .collect();
    let r = radii(x.len(), &mut rng, d);
    let skin = 0.3 * d;
    let mut cl = CellList::new();
    let mut old = Vec::new();
    cl.find_pairs(&x, &r, &b, skin, &mut old);
    let mut moved_total = 0;
    for round in 0..20 {
        let mut moved = vec![false; x.len()];
        for _ in 0..(5 + round * 3) {
            let i = rng.random_range(0..x.len());
            moved[i] = true;
            let step = DVec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-3.0..3.0),
            ) * d;
            let mut y = b.wrap(x[i] + step);
            y.y = y.y.clamp(0.5 * d, 12.0 * d);
            x[i] = y;
        }
        moved_total += moved.iter().filter(|m| **m).count();
        let mut updated = Vec::new();
        cl.update_pairs(&x, &r, &b, skin, &moved, &old, &mut updated);
        let mut fresh = Vec::new();
        CellList::new().find_pairs(&x, &r, &b, skin, &mut fresh);
        assert_eq!(updated, fresh, "round {round}");
        assert_eq!(updated, brute(&x, &r, &b, skin), "round {round}");
        // The trait's default (the BVH) searches everything: same set.
        let mut bvh = Vec::new();
        ParryBvh::new().update_pairs(&x, &r, &b, skin, &moved, &old, &mut bvh);
        assert_eq!(bvh, fresh, "round {round} (BVH)");
        old = updated;
    }
    assert!(moved_total > 100);
}

#[test]
fn updates_on_a_kept_grid_give_the_full_search_pair_set_as_grains_creep_and_leave_their_cells() {
    // Many rounds on one cell list: most moved grains creep (and stay in their
    // cells), a few jump (out of their cells, above the first bed top and
    // below its bottom), so the update refiles on its kept grid and bins
    // afresh once too many left their cells; every round must equal a fresh
    // search. Then new radii (same count) must not reuse the grid.
    let d = 2e-4;
    let b = SimBox::new(12.0 * d, 40.0 * d, 7.5 * d).unwrap();
    let mut rng = Pcg64::seed_from_u64(11);
    let mut x: Vec<DVec3> = (0..800)
        .map(|_| {
            DVec3::new(
                rng.random_range(0.0..12.0),
                rng.random_range(1.0..8.0),
                rng.random_range(0.0..7.5),
            ) * d
        })
        .collect();
    let mut r = radii(x.len(), &mut rng, d);
    let skin = 0.3 * d;
    let mut cl = CellList::new();
    let mut old = Vec::new();
    cl.find_pairs(&x, &r, &b, skin, &mut old);
    let (mut crept, mut jumped) = (0, 0);
    for round in 0..60 {
        let mut moved = vec![false; x.len()];
        for k in 0..20 {
            let i = rng.random_range(0..x.len());
            moved[i] = true;
            let jump = k < 2;
            let s = if jump { 4.0 } else { 0.02 };
            let step = DVec3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            ) * d;
            let mut y = b.wrap(x[i] + step);
            y.y = y.y.clamp(0.5 * d, 14.0 * d);
            x[i] = y;
            if jump {
                jumped += 1;
            } else {
                crept += 1;
            }
        }
        let mut updated = Vec::new();
        cl.update_pairs(&x, &r, &b, skin, &moved, &old, &mut updated);
        let mut fresh = Vec::new();
        CellList::new().find_pairs(&x, &r, &b, skin, &mut fresh);
        assert_eq!(updated, fresh, "round {round}");
        old = updated;
    }
    assert!(crept > 1000 && jumped > 100);
    // New radii, the same positions, everyone searched (`moved` all set, as
    // the radii of the old list's pairs changed): the pairs of the new radii,
    // not those of the radii the kept grid was filed with.
    for ri in &mut r {
        *ri *= 1.05;
    }
    let moved = vec![true; x.len()];
    let mut updated = Vec::new();
    cl.update_pairs(&x, &r, &b, skin, &moved, &old, &mut updated);
    assert_eq!(updated, brute(&x, &r, &b, skin));
    assert!(updated.len() > old.len(), "the larger radii add pairs");
}
