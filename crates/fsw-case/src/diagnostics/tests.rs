use super::*;
use nalgebra::{Vector2, Vector3};

/// Cell-centred lattice filling `env` (3-D).
fn lattice3(env: &Envelope<3>) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for k in 0..env.cells[2] {
        for j in 0..env.cells[1] {
            for i in 0..env.cells[0] {
                out.push(env.centre(&[i, j, k]));
            }
        }
    }
    out
}

#[test]
fn a_removed_block_is_the_void_volume() {
    let l0 = 1e-3;
    let env = Envelope::<3>::new(Vector3::new(0.0, 0.0, 0.0), [10, 8, 6], l0).unwrap();
    let full = lattice3(&env);
    let wp = vec![true; full.len()];
    assert!(void_cells(&env, &full, &wp, &|_| false).is_empty());
    // Remove a 3 x 2 x 2 block at x 2..5, y 3..5, z 1..3 (below the top layer z = 5).
    let pos: Vec<_> = full
        .iter()
        .copied()
        .filter(|x| {
            let c = env.cell_of(x).unwrap();
            !((2..5).contains(&c[0]) && (3..5).contains(&c[1]) && (1..3).contains(&c[2]))
        })
        .collect();
    let wp = vec![true; pos.len()];
    let voids = void_cells(&env, &pos, &wp, &|_| false);
    assert_eq!(voids.len(), 12);
    assert!((voids.len() as f64 * env.cell_volume() * 1e9 - 12.0).abs() < 1e-9);
    // Every cell of the removed block is a true hole: its centre lies l0 or more from
    // the particles left.
    assert_eq!(hole_cells(&env, &pos, &voids).len(), 12);
    // Cells excluded (inside the tool) are not voids.
    let voids = void_cells(&env, &pos, &wp, &|x: &Vector3<f64>| x.x < 3e-3);
    assert_eq!(voids.len(), 8);
}

/// A lattice turned by 30 degrees about the vertical and tilted by 3 degrees (a stirred
/// zone's particles) leaves cells of the plate lattice empty, but no hole.
#[test]
fn a_turned_lattice_has_voids_but_no_holes() {
    let l0 = 1e-3;
    let env = Envelope::<3>::new(Vector3::new(0.0, 0.0, 0.0), [12, 12, 12], l0).unwrap();
    let c = Vector3::new(6e-3, 6e-3, 6e-3);
    let (a, t) = (30f64.to_radians(), 3f64.to_radians());
    let mut pos = Vec::new();
    for k in -12i32..12 {
        for j in -12i32..12 {
            for i in -12i32..12 {
                let p = Vector3::new(i as f64, j as f64, k as f64) * l0;
                let q = Vector3::new(
                    a.cos() * p.x - a.sin() * p.y,
                    a.sin() * p.x + a.cos() * p.y,
                    p.z,
                );
                let q = Vector3::new(
                    q.x,
                    t.cos() * q.y - t.sin() * q.z,
                    t.sin() * q.y + t.cos() * q.z,
                );
                pos.push(c + q);
            }
        }
    }
    // No free surface inside the envelope: the lattice overfills it.
    let wp = vec![true; pos.len()];
    let voids = void_cells(&env, &pos, &wp, &|_| false);
    assert!(voids.len() > 50, "{} voids", voids.len());
    assert!(hole_cells(&env, &pos, &voids).is_empty());
}

#[test]
fn cells_above_the_local_free_surface_are_not_voids() {
    let l0 = 1e-3;
    let env = Envelope::<3>::new(Vector3::zeros(), [4, 4, 5], l0).unwrap();
    // The top two layers of column (1, 1) are gone: a dent in the surface, not a void.
    let pos: Vec<_> = lattice3(&env)
        .into_iter()
        .filter(|x| {
            let c = env.cell_of(x).unwrap();
            !(c[0] == 1 && c[1] == 1 && c[2] >= 3)
        })
        .collect();
    let wp = vec![true; pos.len()];
    assert!(void_cells(&env, &pos, &wp, &|_| false).is_empty());
    // A hole under the surface of that column is one.
    let pos: Vec<_> = pos
        .into_iter()
        .filter(|x| {
            let c = env.cell_of(x).unwrap();
            !(c[0] == 1 && c[1] == 1 && c[2] == 1)
        })
        .collect();
    let wp = vec![true; pos.len()];
    assert_eq!(void_cells(&env, &pos, &wp, &|_| false), vec![[1, 1, 1]]);
    // A shifted (non-lattice) particle still fills its cell.
    let moved: Vec<_> = pos
        .iter()
        .map(|x| x + Vector3::new(0.3, -0.2, 0.1) * l0)
        .collect();
    assert_eq!(void_cells(&env, &moved, &wp, &|_| false), vec![[1, 1, 1]]);
}

#[test]
fn plan_view_voids_and_plate_envelope() {
    let l0 = 0.5e-3;
    let env = Envelope::<2>::new(Vector2::new(1e-3, 1e-3), [6, 4], l0).unwrap();
    let mut pos = Vec::new();
    for j in 0..4 {
        for i in 0..6 {
            if (i, j) != (2, 1) && (i, j) != (3, 1) {
                pos.push(env.centre(&[i, j]));
            }
        }
    }
    let wp = vec![true; pos.len()];
    let v = void_cells(&env, &pos, &wp, &|_| false);
    assert_eq!(v, vec![[2, 1], [3, 1]]);
    // The row mm^2 figure: two cells of 0.25 mm^2.
    // The two missing particles are a true hole.
    let h = hole_cells(&env, &pos, &v);
    assert_eq!(h, v);
    let d = FswDiagnostics {
        void_volume: v.len() as f64 * env.cell_volume(),
        hole_volume: h.len() as f64 * env.cell_volume(),
        void_behind: 0.0,
        weld_length: 0.0,
        low_density_share: 0.0,
        interior_density_ratio: 1.0,
        flash_volume: 0.0,
        spike: 0.0,
        temperature_p999: 293.0,
    };
    assert!((d.row(2)[0] - 0.5).abs() < 1e-12);
    assert!((d.row(2)[1] - 0.5).abs() < 1e-12);
    assert_eq!(d.row(2)[2], 0.0);

    let plate = PlateSpec {
        length: 10e-3,
        width: 6e-3,
        thickness: 3e-3,
        spacing: 1e-3,
        edge_layers: 2,
    };
    let e3 = Envelope::<3>::of_plate(&plate).unwrap();
    assert_eq!(e3.cells, [6, 2, 1]);
    assert_eq!(e3.origin, Vector3::new(2e-3, 2e-3, 2e-3));
    let e2 = Envelope::<2>::of_plate(&plate).unwrap();
    assert_eq!(e2.cells, [6, 2]);
    assert!(Envelope::<2>::new(Vector2::zeros(), [0, 3], 1.0).is_err());
    assert!(Envelope::<2>::new(Vector2::zeros(), [1, 3], 0.0).is_err());
}

#[test]
fn interior_density_counts_interior_particles_only() {
    let l0 = 1e-3;
    let env = Envelope::<3>::new(Vector3::zeros(), [4, 4, 6], l0).unwrap();
    let pos = lattice3(&env);
    let wp = vec![true; pos.len()];
    let n0 = 10.0;
    // Surface layers (within r_e = 2.1 l0 of the column top at z = 5.5 l0: k = 4, 5, and
    // k = 3 at 3.5 l0 > 5.5 - 2.1) are left out: interior k = 0..3 = 3 layers of 16.
    let mut n = vec![n0; pos.len()];
    // Low density on the top layer (surface, not counted) and on 4 interior particles.
    for (i, x) in pos.iter().enumerate() {
        let c = env.cell_of(x).unwrap();
        if c[2] == 5 || (c[2] == 1 && c[0] < 2 && c[1] < 2) {
            n[i] = 0.85 * n0;
        }
    }
    let d = interior_density(&env, &pos, &wp, &n, n0, 2.1 * l0);
    assert!((d.low_share - 4.0 / 48.0).abs() < 1e-12, "{d:?}");
    // The mean over the same 48: 44 at n0 and 4 at 0.85 n0.
    assert!(
        (d.mean_ratio - (44.0 + 4.0 * 0.85) / 48.0).abs() < 1e-12,
        "{d:?}"
    );
    // Tool or edge particles do not count.
    let none = vec![false; pos.len()];
    let d = interior_density(&env, &pos, &none, &n, n0, 2.1 * l0);
    assert_eq!((d.low_share, d.mean_ratio), (0.0, 0.0));
    // 2-D: every workpiece particle counts.
    let p2 = vec![Vector2::new(0.5e-3, 0.5e-3), Vector2::new(1.5e-3, 0.5e-3)];
    let e2 = Envelope::<2>::new(Vector2::zeros(), [2, 1], l0).unwrap();
    let d = interior_density(&e2, &p2, &[true, true], &[8.0, 12.0], 10.0, 2.1e-3);
    assert_eq!(d.low_share, 0.5);
    assert!((d.mean_ratio - 1.0).abs() < 1e-12);
}

#[test]
fn flash_counts_workpiece_above_the_top_outside_the_shoulder() {
    let l0 = 1e-3;
    let pos = vec![
        Vector3::new(0.0, 0.0, 6.5e-3),  // above, under the shoulder
        Vector3::new(8e-3, 0.0, 6.5e-3), // above, outside: flash
        Vector3::new(0.0, 9e-3, 6.2e-3), // above, outside: flash
        Vector3::new(9e-3, 0.0, 5.5e-3), // below the top
        Vector3::new(9e-3, 1e-3, 7e-3),  // a tool particle
    ];
    let wp = [true, true, true, true, false];
    let v = flash_volume(&pos, &wp, 6e-3, &Vector3::zeros(), 5e-3, l0);
    assert!((v - 2e-9).abs() < 1e-21);
    let p2 = vec![Vector2::new(9e-3, 9e-3)];
    assert_eq!(
        flash_volume(&p2, &[true], 0.0, &Vector3::zeros(), 1e-3, l0),
        0.0
    );
}

#[test]
fn spike_indicator_sees_one_hot_particle() {
    // 2000 particles at 500 K and one at 900 K: the 99.9th percentile (rank 2000 of 2001)
    // is 500 K, the indicator 400 K.
    let t = std::iter::repeat_n(500.0, 2000).chain(std::iter::once(900.0));
    let (max, p, s) = spike_indicator(t);
    assert_eq!((max, p, s), (900.0, 500.0, 400.0));
    // A smooth field: the indicator is the top 0.1 % spread only.
    let t = (0..1000).map(|i| 300.0 + i as f64 * 0.1);
    let (_, p, s) = spike_indicator(t);
    assert!(
        (p - 399.8).abs() < 1e-9 && (s - 0.1).abs() < 1e-9,
        "{p} {s}"
    );
    assert!(spike_indicator(std::iter::empty()).0.is_nan());
}
