//! Tests of the stencil assembly.

use super::*;
use crate::linear::{assemble, UnknownMap};
use mps_kernels::{regular_lattice, NeighborSearch};
use nalgebra::Vector2;

struct Unit<'a> {
    dummy: &'a [bool],
}
impl StencilRows for Unit<'_> {
    fn diagonal(&self, i: usize) -> f64 {
        0.5 + (i % 3) as f64
    }
    fn participates(&self, j: usize) -> bool {
        !self.dummy[j]
    }
    fn coefficient(&self, i: usize, j: usize, r: f64) -> f64 {
        (2.1 / r - 1.0) * (1.0 + ((i + j) % 5) as f64)
    }
}

/// Numbered particles whose column entry says "known" get a held row (their diagonal
/// alone, scaled as the full row, with the known value on the right-hand side); every other
/// row equals the row of the system that does not number them.
#[test]
fn held_rows_keep_the_numbering_and_return_the_known_value() {
    let pos = regular_lattice::<2>([10, 8], 1.0, Vector2::zeros()).expect("lattice");
    let list = NeighborSearch::<2>::new(2.1)
        .expect("search")
        .build(&pos)
        .expect("list");
    let n = pos.len();
    let dummy: Vec<bool> = (0..n).map(|i| i % 13 == 0).collect();
    let numbered: Vec<bool> = (0..n).map(|i| !dummy[i]).collect();
    let held = |i: usize| numbered[i] && i % 5 == 2;
    let unknown: Vec<bool> = (0..n).map(|i| numbered[i] && !held(i)).collect();
    let rows = Unit { dummy: &dummy };
    let known: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).cos()).collect();
    let kv = KnownValues {
        values: &known,
        components: 1,
    };
    let assemble_with = |map: &UnknownMap, columns: Option<&[u32]>| {
        let (mut m, mut rhs) = (CsrMatrix::default(), Vec::new());
        assemble_stencil((map, columns), (&list, 2.1), &rows, kv, &mut m, &mut rhs)
            .expect("assembly");
        (m, rhs)
    };
    let wide = UnknownMap::from_mask(&numbered).expect("map");
    let columns: Vec<u32> = (0..n)
        .map(|i| {
            if held(i) {
                u32::MAX
            } else {
                wide.unknown_table()[i]
            }
        })
        .collect();
    let (m, rhs) = assemble_with(&wide, Some(&columns));
    let narrow = UnknownMap::from_mask(&unknown).expect("map");
    let (reference, rhs_ref) = assemble_with(&narrow, None);
    let mut held_rows = 0;
    for i in (0..n).filter(|&i| numbered[i]) {
        let u = wide.unknown(i).expect("numbered");
        if held(i) {
            held_rows += 1;
            let full: f64 = rows.diagonal(i)
                + list
                    .neighbors(i)
                    .iter()
                    .zip(list.neighbor_distances(i))
                    .filter(|&(&j, &r)| r < 2.1 && rows.participates(j as usize))
                    .map(|(&j, &r)| rows.coefficient(i, j as usize, r))
                    .sum::<f64>();
            for v in 0..wide.n_unknowns() {
                let expected = if v == u { full } else { 0.0 };
                let a = m.get(u, v).expect("in range");
                assert!((a - expected).abs() <= 1e-12 * full, "held row {i}: {a}");
            }
            assert!((rhs[u] - full * known[i]).abs() <= 1e-12 * full);
            continue;
        }
        let ur = narrow.unknown(i).expect("unknown");
        for j in (0..n).filter(|&j| numbered[j]) {
            let a = m
                .get(u, wide.unknown(j).expect("numbered"))
                .expect("in range");
            let b = narrow
                .unknown(j)
                .map_or(0.0, |v| reference.get(ur, v).expect("in"));
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{i} {j}: {a} {b}"
            );
        }
        assert!((rhs[u] - rhs_ref[ur]).abs() <= 1e-12 * rhs_ref[ur].abs().max(1.0));
    }
    assert!(held_rows > 5);
}

#[test]
fn matches_the_row_function_assembly() {
    let pos = regular_lattice::<2>([12, 9], 1.0, Vector2::zeros()).expect("lattice");
    let list = NeighborSearch::<2>::new(2.1)
        .expect("search")
        .build(&pos)
        .expect("list");
    let n = pos.len();
    let dummy: Vec<bool> = (0..n).map(|i| i % 17 == 0).collect();
    let unknown: Vec<bool> = (0..n).map(|i| !dummy[i] && i % 7 != 0).collect();
    let map = UnknownMap::from_mask(&unknown).expect("map");
    let rows = Unit { dummy: &dummy };
    let known: Vec<f64> = (0..n * 2).map(|i| (i as f64 * 0.37).sin()).collect();
    let mut m = CsrMatrix::default();
    let mut rhs = Vec::new();
    let known_values = KnownValues {
        values: &known,
        components: 2,
    };
    assemble_stencil(
        (&map, None),
        (&list, 2.1),
        &rows,
        known_values,
        &mut m,
        &mut rhs,
    )
    .expect("fast");
    for c in 0..2 {
        let known_c: Vec<f64> = (0..n).map(|i| known[i * 2 + c]).collect();
        let (reference, rhs_ref) = assemble(
            n,
            &map,
            |i| {
                let mut d = rows.diagonal(i);
                let mut e = Vec::new();
                for (&j, &r) in list.neighbors(i).iter().zip(list.neighbor_distances(i)) {
                    let j = j as usize;
                    if r < 2.1 && rows.participates(j) {
                        let cij = rows.coefficient(i, j, r);
                        d += cij;
                        e.push((j, -cij));
                    }
                }
                (d, e)
            },
            &known_c,
        )
        .expect("reference");
        assert!(!m.is_sorted());
        for u in 0..map.n_unknowns() {
            for v in 0..map.n_unknowns() {
                let (a, b) = (m.get(u, v).expect("in"), reference.get(u, v).expect("in"));
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                    "{u} {v}: {a} {b}"
                );
            }
            assert!((rhs[u * 2 + c] - rhs_ref[u]).abs() <= 1e-12 * rhs_ref[u].abs().max(1.0));
        }
    }
}
