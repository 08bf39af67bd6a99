//! Linear-solver layer, continued: typed errors, indefinite systems, the IC(0) shift fallback,
//! the direct solver's symbolic reuse, several right-hand sides, and empty systems.

use super::linear_solvers::{spd_solvers, tight};
use crate::common::*;
use mps_solvers::linear::{
    assemble, BiCgStab, BreakdownKind, CsrBuilder, CsrMatrix, DirectCholesky, Ic0, Jacobi,
    LinearOperator, LinearSolver, Pcg, SolverError, SolverSettings, UnknownMap,
};

#[test]
fn typed_errors_for_bad_input() {
    let (a, b) = Grid::new(2, 5).system();
    let n = a.dim();
    let mut pcg = Pcg::<Jacobi>::jacobi(SolverSettings::default());
    let mut x = vec![0.0; n];
    assert!(matches!(
        pcg.solve(&a, &b[..n - 1], &mut x),
        Err(SolverError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        pcg.solve(&a, &b, &mut x[..n - 1]),
        Err(SolverError::DimensionMismatch { .. })
    ));
    let mut bad = b.clone();
    bad[3] = f64::NAN;
    assert_eq!(
        pcg.solve(&a, &bad, &mut x),
        Err(SolverError::NonFinite {
            what: "right-hand side b",
            index: 3
        })
    );
    let mut x_bad = vec![0.0; n];
    x_bad[2] = f64::INFINITY;
    assert!(matches!(
        pcg.solve(&a, &b, &mut x_bad),
        Err(SolverError::NonFinite { .. })
    ));
    pcg.settings.relative_tolerance = -1.0;
    assert!(matches!(
        pcg.solve(&a, &b, &mut x),
        Err(SolverError::InvalidSettings { .. })
    ));
}

#[test]
fn indefinite_systems_are_reported() {
    // diag(1, -1): CG meets p^T A p = 0 at once.
    let mut bld = CsrBuilder::new(2);
    bld.push_row(1.0, []).expect("row");
    bld.push_row(-1.0, []).expect("row");
    let a = bld.finish().expect("matrix");
    let b = [1.0, 1.0];
    let mut x = [0.0; 2];
    match Pcg::plain(SolverSettings::default()).solve(&a, &b, &mut x) {
        Err(SolverError::Breakdown { kind, .. }) => {
            assert_eq!(kind, BreakdownKind::IndefiniteOperator)
        }
        other => panic!("expected breakdown, got {other:?}"),
    }
    match Pcg::jacobi(SolverSettings::default()).solve(&a, &b, &mut x) {
        Err(SolverError::Breakdown { kind, .. }) => {
            assert_eq!(kind, BreakdownKind::IndefinitePreconditioner)
        }
        other => panic!("expected breakdown, got {other:?}"),
    }
    assert!(matches!(
        DirectCholesky::default().solve(&a, &b, &mut x),
        Err(SolverError::NotPositiveDefinite { .. })
    ));
    assert!(matches!(
        Pcg::ic0(SolverSettings::default()).solve(&a, &b, &mut x),
        Err(SolverError::Ic0Breakdown { row: 1, .. })
    ));
    // BiCGStab breaks down on this right-hand side (r_hat^T A r = 0) ...
    assert!(matches!(
        BiCgStab::plain(SolverSettings::default()).solve(&a, &b, &mut x),
        Err(SolverError::Breakdown {
            kind: BreakdownKind::AlphaDenominatorZero,
            ..
        })
    ));
    // ... but solves the indefinite, non-singular system for another one.
    let b = [1.0, 2.0];
    BiCgStab::plain(SolverSettings::default())
        .solve(&a, &b, &mut x)
        .expect("bicgstab");
    assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] + 2.0).abs() < 1e-12);
}

#[test]
fn ic0_shift_fallback_on_spd_matrix_without_ic0() {
    // A = B B^T for a random sparse B is SPD but not an M-matrix; IC(0) on its pattern can meet a
    // non-positive pivot. Search seeds for such a case and check that the shifted factorisation
    // still gives a convergent PCG.
    let mut found = false;
    for seed in 0..200u64 {
        let n = 40;
        let mut rng = Rng::new(seed);
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for (i, c) in cols.iter_mut().enumerate() {
            c.push((i, 1.0));
            for _ in 0..3 {
                c.push((rng.index(n), rng.range(-1.0, 1.0)));
            }
        }
        let dense_b = {
            let mut m = nalgebra::DMatrix::<f64>::zeros(n, n);
            for (i, c) in cols.iter().enumerate() {
                for &(j, v) in c {
                    m[(i, j)] += v;
                }
            }
            m
        };
        let dense_a = &dense_b * dense_b.transpose();
        let a = CsrMatrix::from_row_fn(n, |i| {
            let off: Vec<(usize, f64)> = (0..n)
                .filter(|&j| j != i && dense_a[(i, j)] != 0.0)
                .map(|j| (j, dense_a[(i, j)]))
                .collect();
            (dense_a[(i, i)], off)
        })
        .expect("matrix");
        let mut ic = Ic0::new();
        use mps_solvers::linear::Preconditioner;
        if ic.setup(&a).is_ok() && ic.shift() > 0.0 {
            let b = rng.vector(n);
            let cond = {
                let ev = dense_a.clone().symmetric_eigenvalues();
                ev.max() / ev.min()
            };
            eprintln!("seed {seed}: cond {cond:.2e}");
            let mut pcg = Pcg::ic0(SolverSettings::default());
            let mut x = vec![0.0; n];
            let stats = pcg.solve(&a, &b, &mut x).expect("shifted IC(0) PCG");
            let reference = dense_solve(&a, &b);
            eprintln!(
                "IC(0) shift fallback: seed {seed}, shift {:.1e}, {} iterations, error {:.1e}",
                pcg.preconditioner().shift(),
                stats.iterations,
                rel_err(&x, &reference)
            );
            assert!(pcg.preconditioner().shift() > 0.0);
            assert!(rel_err(&x, &reference) < 1e-6);
            found = true;
            break;
        }
    }
    assert!(found, "no seed needed the IC(0) shift");
}

#[test]
fn direct_solver_reuses_symbolic_analysis_and_handles_refill() {
    let (mut a, b) = Grid::new(2, 15).system();
    let mut direct = DirectCholesky::new(tight());
    let mut x = vec![0.0; a.dim()];
    direct.solve(&a, &b, &mut x).expect("first");
    let len = direct.factor_len();
    assert!(len > 0);
    // Same pattern, new values (2 A): x must halve.
    for v in a.values_mut() {
        *v *= 2.0;
    }
    let mut x2 = vec![0.0; a.dim()];
    direct.solve(&a, &b, &mut x2).expect("refilled");
    assert_eq!(direct.factor_len(), len);
    assert!(x.iter().zip(&x2).all(|(p, q)| (p - 2.0 * q).abs() < 1e-10));
    // A stale factorisation (values changed without prepare) is caught by the residual check,
    // not returned silently.
    for v in a.values_mut() {
        *v *= 3.0;
    }
    let err = direct.solve_prepared(&a, &b, &mut x2);
    assert!(
        matches!(err, Err(SolverError::NotConverged { .. })),
        "{err:?}"
    );
    // New pattern: a fresh analysis.
    let (a3, b3) = Grid::new(2, 9).system();
    let mut x3 = vec![0.0; a3.dim()];
    direct.solve(&a3, &b3, &mut x3).expect("new pattern");
    assert!(rel_err(&x3, &dense_solve(&a3, &b3)) < 1e-10);
}

#[test]
fn prepared_solver_serves_several_right_hand_sides() {
    let (a, b) = mps_laplacian_3d(8, 2.1);
    let mut rng = Rng::new(11);
    let rhs: Vec<Vec<f64>> = (0..3)
        .map(|_| b.iter().map(|v| v * rng.range(0.5, 1.5)).collect())
        .collect();
    let mut solvers: Vec<Box<dyn LinearSolver>> = vec![
        Box::new(Pcg::ic0(tight())),
        Box::new(DirectCholesky::new(tight())),
    ];
    for s in solvers.iter_mut() {
        s.prepare(&a).expect("prepare");
        for r in &rhs {
            let mut x = vec![0.0; a.dim()];
            s.solve_prepared(&a, r, &mut x).expect("solve");
            assert!(rel_err(&x, &dense_solve(&a, r)) < 1e-8);
        }
    }
}

#[test]
fn unknown_map_with_no_unknowns_gives_empty_system() {
    let map = UnknownMap::from_fn(4, |_| false).expect("map");
    let (a, rhs) = assemble(4, &map, |_| (1.0, vec![(1, -1.0)]), &[0.0; 4]).expect("assemble");
    assert_eq!(a.dim(), 0);
    assert!(rhs.is_empty());
    let mut x: Vec<f64> = Vec::new();
    let stats = Pcg::jacobi(SolverSettings::default())
        .solve(&a, &[], &mut x)
        .expect("empty solve");
    assert_eq!(stats.iterations, 0);
    assert_eq!(LinearOperator::dim(&a), 0);
    for mut s in spd_solvers(SolverSettings::default()) {
        let stats = s.solve(&a, &[], &mut x).expect("empty solve");
        assert_eq!(stats.iterations, 0, "{}", s.name());
    }
}
