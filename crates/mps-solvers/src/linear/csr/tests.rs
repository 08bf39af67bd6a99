use super::*;

fn small() -> CsrMatrix {
    let mut b = CsrBuilder::new(3);
    b.push_row(4.0, [(1, -1.0), (2, -0.5), (1, -1.0)])
        .expect("row 0");
    b.push_row(4.0, [(0, -2.0), (1, 1.0)]).expect("row 1");
    b.push_row(3.0, [(0, -0.5)]).expect("row 2");
    b.finish().expect("matrix")
}

#[test]
fn builder_sorts_merges_and_stores_diagonal() {
    let a = small();
    assert_eq!(a.row_ptr(), &[0, 3, 5, 7]);
    assert_eq!(a.col_idx(), &[0, 1, 2, 0, 1, 0, 2]);
    assert_eq!(a.values(), &[4.0, -2.0, -0.5, -2.0, 5.0, -0.5, 3.0]);
    assert_eq!(a.get(1, 1), Some(5.0));
    assert_eq!(a.get(2, 1), Some(0.0));
    assert_eq!(a.get(3, 1), None);
    assert!(a.is_symmetric(0.0));
    let mut y = vec![0.0; 3];
    a.spmv(&[1.0, 2.0, 3.0], &mut y).expect("spmv");
    assert_eq!(y, vec![4.0 - 4.0 - 1.5, -2.0 + 10.0, -0.5 + 9.0]);
    assert!(a.spmv(&[1.0], &mut y).is_err());
}

#[test]
fn builder_errors() {
    let mut b = CsrBuilder::new(2);
    assert!(matches!(
        b.push_row(1.0, [(2, 1.0)]),
        Err(SolverError::IndexOutOfRange { .. })
    ));
    assert!(matches!(
        b.push_row(f64::NAN, []),
        Err(SolverError::NonFinite { .. })
    ));
    b.push_row(1.0, []).expect("row");
    assert!(b.clone().finish().is_err());
    b.push_row(1.0, []).expect("row");
    assert!(b.push_row(1.0, []).is_err());
}

#[test]
fn raw_roundtrip_and_validation() {
    let a = small();
    let b = CsrMatrix::try_from_raw(
        3,
        a.row_ptr().to_vec(),
        a.col_idx().to_vec(),
        a.values().to_vec(),
    )
    .expect("valid");
    assert_eq!(a, b);
    assert!(CsrMatrix::try_from_raw(2, vec![0, 1, 2], vec![1, 0], vec![1.0, 1.0]).is_err());
    assert!(CsrMatrix::try_from_raw(2, vec![0, 1, 2], vec![0, 2], vec![1.0, 1.0]).is_err());
}

#[test]
fn refill_keeps_pattern() {
    let mut a = small();
    a.refill(|i| {
        (
            10.0 + i as f64,
            if i == 0 { vec![(2, 7.0)] } else { vec![] },
        )
    })
    .expect("refill");
    assert_eq!(a.get(0, 0), Some(10.0));
    assert_eq!(a.get(0, 2), Some(7.0));
    assert_eq!(a.get(0, 1), Some(0.0));
    assert_eq!(a.get(2, 2), Some(12.0));
    let err = a.refill(|i| (1.0, if i == 1 { vec![(2, 1.0)] } else { vec![] }));
    assert_eq!(err, Err(SolverError::PatternMismatch { row: 1, col: 2 }));
}

#[test]
fn faer_conversion_matches_dense() {
    let a = small();
    let f = a.to_faer();
    let dense = a.to_dense();
    let fd = f.to_dense();
    for i in 0..3 {
        for j in 0..3 {
            assert_eq!(fd[(i, j)], dense[(i, j)]);
        }
    }
}

#[test]
fn parallel_build_equals_sequential() {
    let n = 5000;
    let row = |i: usize| {
        let mut e = Vec::new();
        if i > 0 {
            e.push((i - 1, -1.0));
        }
        if i + 1 < n {
            e.push((i + 1, -1.0));
        }
        (2.5, e)
    };
    let a = CsrMatrix::from_row_fn(n, row).expect("parallel");
    let mut b = CsrBuilder::new(n);
    for i in 0..n {
        let (d, e) = row(i);
        b.push_row(d, e).expect("row");
    }
    assert_eq!(a, b.finish().expect("sequential"));
}

#[test]
fn a_multi_vector_product_equals_the_single_products_bitwise() {
    // Rows of 1 to 13 entries (the four partial sums and their tail), irrational values so
    // that a different order of the additions would show in the last bits; every width,
    // the unrolled ones (2 to 4) and the generic one (5, 6).
    let n = 300;
    let mut b = CsrBuilder::new(n);
    for i in 0..n {
        let offs: Vec<(usize, f64)> = (1..=(i % 13))
            .map(|d| ((i + 7 * d) % n, -((i * d) as f64 + 0.1).sqrt()))
            .collect();
        b.push_row(20.0 + (i as f64).sin(), offs).expect("row");
    }
    let a = b.finish().expect("matrix");
    for k in 1..=6 {
        let x: Vec<f64> = (0..n * k).map(|t| (t as f64 * 0.37).cos()).collect();
        let mut y = vec![0.0; n * k];
        a.spmv_multi(&x, &mut y, k).expect("multi");
        for c in 0..k {
            let xc: Vec<f64> = (0..n).map(|i| x[i * k + c]).collect();
            let mut yc = vec![0.0; n];
            a.spmv(&xc, &mut yc).expect("single");
            for i in 0..n {
                assert_eq!(y[i * k + c].to_bits(), yc[i].to_bits(), "k {k} row {i}");
            }
        }
    }
}
