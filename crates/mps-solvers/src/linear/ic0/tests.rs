use super::*;
use crate::linear::partition::SlabPartition;
use crate::linear::{CsrBuilder, UnknownMap};

#[test]
fn ic0_is_exact_for_tridiagonal() {
    // IC(0) of a tridiagonal SPD matrix has no dropped fill: M = A up to the single-precision
    // storage of L.
    let n = 50;
    let mut b = CsrBuilder::new(n);
    for i in 0..n {
        let mut e = Vec::new();
        if i > 0 {
            e.push((i - 1, -1.0));
        }
        if i + 1 < n {
            e.push((i + 1, -1.0));
        }
        b.push_row(2.5, e).expect("row");
    }
    let a = b.finish().expect("matrix");
    let mut ic = Ic0::new();
    ic.setup(&a).expect("ic0");
    assert_eq!(ic.shift(), 0.0);
    let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
    let mut r = vec![0.0; n];
    a.spmv(&x, &mut r).expect("spmv");
    let mut z = vec![0.0; n];
    ic.apply(&r, &mut z);
    for i in 0..n {
        assert!((z[i] - x[i]).abs() < 1e-6, "{} vs {}", z[i], x[i]);
    }
}

/// A 2-D 9-point Laplacian on an `nx x ny` grid, unknowns numbered by `map`.
fn grid_matrix(nx: usize, ny: usize, map: &UnknownMap) -> CsrMatrix {
    let at = |i: usize| (i % nx, i / nx);
    let unknown = |x: isize, y: isize| {
        (x >= 0 && y >= 0 && (x as usize) < nx && (y as usize) < ny)
            .then(|| map.unknown(y as usize * nx + x as usize))
            .flatten()
    };
    CsrMatrix::from_row_fn(map.n_unknowns(), |u| {
        let (x, y) = at(map.particle(u).expect("particle"));
        let mut e = Vec::new();
        for dy in -1..=1isize {
            for dx in -1..=1isize {
                if (dx, dy) != (0, 0) {
                    if let Some(v) = unknown(x as isize + dx, y as isize + dy) {
                        e.push((v, -1.0));
                    }
                }
            }
        }
        (8.5, e)
    })
    .expect("matrix")
    .with_groups(map.groups().clone())
    .expect("groups")
}

fn apply_on_threads(p: &Ic0, r: &[f64], k: usize, threads: usize) -> Vec<f64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    let mut z = vec![0.0; r.len()];
    pool.install(|| p.apply_multi(r, &mut z, k));
    z
}

#[test]
fn grouped_schedule_matches_sequential_and_any_thread_count() {
    let (nx, ny) = (160, 12);
    let pos: Vec<nalgebra::Vector2<f64>> = (0..nx * ny)
        .map(|i| nalgebra::Vector2::new((i % nx) as f64, (i / nx) as f64))
        .collect();
    let part = SlabPartition::slabs_of_size(&pos, |_| true, 1.5, 300);
    let map = UnknownMap::partitioned(&part, |_| true).expect("map");
    let a = grid_matrix(nx, ny, &map);
    assert!(a.groups().len() >= 3, "{:?}", a.groups());
    let seq = a
        .clone()
        .with_groups(RowGroups::single(a.dim()))
        .expect("groups");
    let (mut p_par, mut p_seq) = (Ic0::new(), Ic0::new());
    p_par.setup(&a).expect("grouped");
    p_seq.setup(&seq).expect("sequential");
    assert_eq!(p_par.parallel_groups(), a.groups().len());
    assert_eq!(p_seq.parallel_groups(), 1);
    // The factorisation is the sequential one, bitwise.
    assert_eq!(p_par.l_val, p_seq.l_val);
    let r: Vec<f64> = (0..a.dim() * 3)
        .map(|i| ((i * 7) % 13) as f64 - 6.0)
        .collect();
    let z1 = apply_on_threads(&p_par, &r, 3, 1);
    let z2 = apply_on_threads(&p_par, &r, 3, 2);
    let z_seq = apply_on_threads(&p_seq, &r, 3, 2);
    assert_eq!(z1, z2, "thread count changed the result");
    let scale = z_seq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in z1.iter().zip(&z_seq) {
        assert!((a - b).abs() <= 1e-12 * scale, "{a} vs {b}");
    }
    // One component of the multi-vector apply equals the single-vector apply.
    let r0: Vec<f64> = r.chunks(3).map(|c| c[1]).collect();
    let y = apply_on_threads(&p_par, &r0, 1, 2);
    for (u, v) in y.iter().zip(z1.chunks(3)) {
        assert_eq!(*u, v[1]);
    }
}
