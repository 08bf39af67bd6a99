//! The cell-linked-list search against brute force on random clouds.

use mps_kernels::{brute_force_neighbors, KernelError, NeighborList, NeighborSearch};
use nalgebra::SVector;
use proptest::prelude::*;

fn sorted_rows(list: &NeighborList) -> Vec<Vec<(u32, u64)>> {
    (0..list.len())
        .map(|i| {
            let mut row: Vec<(u32, u64)> = list
                .neighbors(i)
                .iter()
                .zip(list.neighbor_distances(i))
                .map(|(&j, &d)| (j, d.to_bits()))
                .collect();
            row.sort_unstable();
            row
        })
        .collect()
}

fn assert_matches_brute_force<const D: usize>(pos: &[SVector<f64, D>], radius: f64) {
    let fast = NeighborSearch::<D>::new(radius)
        .unwrap()
        .build(pos)
        .unwrap();
    let slow = brute_force_neighbors(pos, radius).unwrap();
    assert_eq!(fast.len(), pos.len());
    assert_eq!(sorted_rows(&fast), sorted_rows(&slow));
}

fn cloud<const D: usize>(max_n: usize, extent: f64) -> impl Strategy<Value = Vec<SVector<f64, D>>> {
    prop::collection::vec(prop::array::uniform(-extent..extent), 1..max_n)
        .prop_map(|v| v.into_iter().map(SVector::<f64, D>::from).collect())
}

/// Points on a coarse grid of step `step` (many exactly on cell faces and coincident).
fn snapped<const D: usize>(max_n: usize) -> impl Strategy<Value = Vec<SVector<f64, D>>> {
    prop::collection::vec(prop::array::uniform(-4i32..4), 1..max_n).prop_map(|v| {
        v.into_iter()
            .map(|a| SVector::<f64, D>::from(a.map(|k| k as f64 * 0.5)))
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn random_2d(pos in cloud::<2>(300, 5.0), radius in 0.05f64..4.0) {
        assert_matches_brute_force(&pos, radius);
    }

    #[test]
    fn random_3d(pos in cloud::<3>(300, 3.0), radius in 0.05f64..3.0) {
        assert_matches_brute_force(&pos, radius);
    }

    #[test]
    fn faces_and_coincident_2d(pos in snapped::<2>(200), k in 1usize..5) {
        // radius a multiple of the snapping step: pairs exactly at the radius and on cell faces.
        assert_matches_brute_force(&pos, 0.5 * k as f64);
    }

    #[test]
    fn faces_and_coincident_3d(pos in snapped::<3>(200), k in 1usize..5) {
        assert_matches_brute_force(&pos, 0.5 * k as f64);
    }

    #[test]
    fn very_sparse_3d(pos in cloud::<3>(60, 1e6), radius in 1e-3f64..10.0) {
        assert_matches_brute_force(&pos, radius);
    }

    #[test]
    fn very_dense_2d(pos in cloud::<2>(400, 0.01), radius in 0.001f64..0.05) {
        assert_matches_brute_force(&pos, radius);
    }
}

#[test]
fn widely_spread_and_single_points() {
    let pos = vec![
        SVector::<f64, 3>::new(-1e300, 0.0, 0.0),
        SVector::<f64, 3>::new(1e300, 0.0, 0.0),
        SVector::<f64, 3>::new(0.0, 0.0, 0.0),
        SVector::<f64, 3>::new(0.5, 0.0, 0.0),
    ];
    assert_matches_brute_force(&pos, 1.0);
    assert_matches_brute_force(&pos[..1], 1.0);
}

#[test]
fn rebuild_reuses_and_matches_and_is_thread_independent() {
    let pos: Vec<SVector<f64, 3>> = (0..2000)
        .map(|i| {
            let t = i as f64;
            SVector::<f64, 3>::new((t * 0.37).sin() * 5.0, (t * 0.71).cos() * 5.0, t * 1e-3)
        })
        .collect();
    let mut search = NeighborSearch::<3>::new(0.9).unwrap();
    let mut list = search.build(&pos).unwrap();
    let moved: Vec<_> = pos.iter().map(|p| p * 1.01).collect();
    search.rebuild(&moved, &mut list).unwrap();
    assert_eq!(
        sorted_rows(&list),
        sorted_rows(&brute_force_neighbors(&moved, 0.9).unwrap())
    );
    let lists: Vec<NeighborList> = [1, 2]
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| {
                    NeighborSearch::<3>::new(0.9)
                        .unwrap()
                        .build(&moved)
                        .unwrap()
                })
        })
        .collect();
    assert_eq!(lists[0], lists[1]);
}

#[test]
fn cell_order_is_a_permutation_that_keeps_neighbourhoods() {
    let pos: Vec<SVector<f64, 2>> = (0..500)
        .map(|i| SVector::<f64, 2>::new(((i * 7919) % 500) as f64 * 0.1, (i % 13) as f64 * 0.2))
        .collect();
    let mut search = NeighborSearch::<2>::new(0.3).unwrap();
    let perm = search.cell_order(&pos).unwrap();
    let reordered = perm.apply(&pos).unwrap();
    let back = perm.inverse().apply(&reordered).unwrap();
    assert_eq!(back, pos);
    let a = search.build(&pos).unwrap();
    let b = search.build(&reordered).unwrap();
    assert_eq!(a.num_pairs(), b.num_pairs());
}

#[test]
fn bad_input_is_a_typed_error() {
    assert!(matches!(
        NeighborSearch::<2>::new(0.0),
        Err(KernelError::NonPositiveRadius { .. })
    ));
    assert!(NeighborSearch::<2>::new(f64::NAN).is_err());
    let mut s = NeighborSearch::<2>::new(1.0).unwrap();
    assert_eq!(s.build(&[]), Err(KernelError::EmptyParticleSet));
    let bad = [
        SVector::<f64, 2>::new(0.0, 0.0),
        SVector::<f64, 2>::new(1.0, f64::NAN),
    ];
    assert!(matches!(
        s.build(&bad),
        Err(KernelError::NonFinitePosition {
            index: 1,
            component: 1,
            ..
        })
    ));
    let msg = s.build(&bad).unwrap_err().to_string();
    assert!(msg.contains("particle 1"), "{msg}");
}

#[test]
fn verlet_list_stays_complete_under_small_moves_and_rebuilds_when_needed() {
    use mps_kernels::VerletNeighbors;
    let mut pos: Vec<SVector<f64, 3>> =
        mps_kernels::regular_lattice::<3>([12; 3], 1.0, SVector::zeros()).unwrap();
    let cutoff = 2.1;
    let mut v = VerletNeighbors::<3>::new(cutoff, 0.4).unwrap();
    assert!(v.update(&pos).unwrap());
    let mut rebuilt = 0;
    for step in 0..40 {
        // a steady, particle-dependent drift plus a wobble: up to 0.03 l0 per step
        for (i, p) in pos.iter_mut().enumerate() {
            let (a, t) = (i as f64, (i * 31 + step * 7) as f64);
            *p += SVector::<f64, 3>::new((0.3 * a).sin(), (0.2 * a).cos(), 0.5 * t.sin()) * 0.02;
        }
        if v.update(&pos).unwrap() {
            rebuilt += 1;
        }
        let truth = brute_force_neighbors(&pos, cutoff).unwrap();
        for i in 0..pos.len() {
            let have = v.list().neighbors(i);
            assert!(
                truth.neighbors(i).iter().all(|j| have.contains(j)),
                "row {i} incomplete at step {step}"
            );
        }
    }
    assert!(rebuilt > 0 && rebuilt < 40, "rebuilt {rebuilt} times");
    assert!(VerletNeighbors::<3>::new(2.1, -1.0).is_err());
}

/// Reference `O(n^2)` periodic search: minimum-image distances, rows sorted by index.
fn brute_force_periodic<const D: usize>(
    pos: &[SVector<f64, D>],
    radius: f64,
    b: &PeriodicBox<D>,
) -> Vec<Vec<(u32, f64)>> {
    (0..pos.len())
        .map(|i| {
            (0..pos.len())
                .filter(|&j| j != i)
                .filter_map(|j| {
                    let r = b.minimum_image(&(pos[j] - pos[i])).norm();
                    (r <= radius).then_some((j as u32, r))
                })
                .collect()
        })
        .collect()
}

fn assert_periodic_matches<const D: usize>(
    pos: &[SVector<f64, D>],
    radius: f64,
    b: PeriodicBox<D>,
) {
    let list = NeighborSearch::<D>::new(radius)
        .unwrap()
        .with_periodic(b)
        .unwrap()
        .build(pos)
        .unwrap();
    assert_eq!(list.periods().unwrap(), b.lengths().as_slice());
    let truth = brute_force_periodic(pos, radius, &b);
    for (i, want) in truth.iter().enumerate() {
        let mut have: Vec<(u32, f64)> = list
            .neighbors(i)
            .iter()
            .copied()
            .zip(list.neighbor_distances(i).iter().copied())
            .collect();
        have.sort_by_key(|a| a.0);
        assert_eq!(have.len(), want.len(), "row {i}");
        for (h, w) in have.iter().zip(want) {
            assert_eq!(h.0, w.0, "row {i}");
            assert!(
                (h.1 - w.1).abs() <= 1e-12 * (1.0 + w.1),
                "row {i}: {h:?} vs {w:?}"
            );
        }
    }
}

use mps_kernels::PeriodicBox;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// Points anywhere (also outside the box: they are wrapped), periodic on both axes or on x
    /// only, radius up to a third of the shortest period.
    #[test]
    fn periodic_2d_matches_minimum_image_brute_force(
        pos in cloud::<2>(250, 4.0),
        frac in 0.05f64..0.333,
        only_x in any::<bool>(),
    ) {
        let b = PeriodicBox::new(
            SVector::<f64, 2>::new(-1.0, -2.0),
            SVector::<f64, 2>::new(2.0, 1.5),
            [true, !only_x],
        ).unwrap();
        assert_periodic_matches(&pos, frac * 3.0, b);
    }

    #[test]
    fn periodic_3d_matches_minimum_image_brute_force(
        pos in cloud::<3>(250, 2.0),
        frac in 0.05f64..0.333,
    ) {
        let b = PeriodicBox::all(SVector::<f64, 3>::zeros(), SVector::<f64, 3>::new(2.0, 2.5, 3.0))
            .unwrap();
        assert_periodic_matches(&pos, frac * 2.0, b);
    }
}

#[test]
fn periodic_lattice_rows_are_all_full_and_short_boxes_are_refused() {
    // A 10 x 10 lattice filling a periodic unit box: every particle has the 12 neighbours of the
    // infinite lattice within 2.1 l0, also at the edges.
    let l0 = 0.1;
    let pos =
        mps_kernels::regular_lattice::<2>([10, 10], l0, SVector::<f64, 2>::repeat(0.05)).unwrap();
    let b = PeriodicBox::all(SVector::zeros(), SVector::<f64, 2>::repeat(1.0)).unwrap();
    let list = NeighborSearch::<2>::new(2.1 * l0)
        .unwrap()
        .with_periodic(b)
        .unwrap()
        .build(&pos)
        .unwrap();
    for i in 0..pos.len() {
        assert_eq!(list.neighbors(i).len(), 12, "row {i}");
    }
    assert!(matches!(
        NeighborSearch::<2>::new(0.4).unwrap().with_periodic(b),
        Err(KernelError::InvalidParameter { .. })
    ));
}

#[test]
fn periodic_verlet_list_does_not_rebuild_when_particles_wrap() {
    use mps_kernels::VerletNeighbors;
    let l0 = 0.1;
    let mut pos =
        mps_kernels::regular_lattice::<2>([10, 10], l0, SVector::<f64, 2>::repeat(0.099)).unwrap();
    let b = PeriodicBox::all(SVector::zeros(), SVector::<f64, 2>::repeat(1.0)).unwrap();
    let mut v = VerletNeighbors::<2>::new(2.1 * l0, 0.4 * l0)
        .unwrap()
        .with_periodic(b)
        .unwrap();
    assert!(v.update(&pos).unwrap());
    // A uniform drift of 0.1 l0 carries the last column across x = 1; wrapped back, it has
    // moved 0.1 l0 by the minimum image, not 1 m.
    for p in &mut pos {
        *p = b.wrap(&(*p + SVector::<f64, 2>::new(0.1 * l0, 0.0)));
    }
    assert!(pos.iter().any(|p| p.x < 0.02));
    assert!(!v.update(&pos).unwrap());
    assert_eq!(v.rebuilds(), 1);
}
