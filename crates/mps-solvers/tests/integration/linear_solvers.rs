//! Linear-solver layer: every solver against a dense reference, warm starts, typed errors,
//! determinism across thread counts, Dirichlet assembly.

use crate::common::*;
use mps_solvers::linear::{
    assemble, BiCgStab, CsrBuilder, CsrMatrix, DirectCholesky, LinearSolver, MatrixFreeOperator,
    Pcg, SolveStats, SolverError, SolverSettings,
};

pub(crate) fn tight() -> SolverSettings {
    SolverSettings::with_relative_tolerance(1e-11)
}

/// All solvers for SPD systems.
pub(crate) fn spd_solvers(settings: SolverSettings) -> Vec<Box<dyn LinearSolver>> {
    vec![
        Box::new(Pcg::jacobi(settings)),
        Box::new(Pcg::ic0(settings)),
        Box::new(Pcg::plain(settings)),
        Box::new(BiCgStab::jacobi(settings)),
        Box::new(DirectCholesky::new(settings)),
    ]
}

fn check_all_against_dense(a: &CsrMatrix, b: &[f64], what: &str) {
    let reference = dense_solve(a, b);
    for mut s in spd_solvers(tight()) {
        let mut x = vec![0.0; a.dim()];
        let stats = s
            .solve(a, b, &mut x)
            .unwrap_or_else(|e| panic!("{what}: {} failed: {e}", s.name()));
        let err = rel_err(&x, &reference);
        eprintln!(
            "{what:>24} n={:6} {:>16}: {:4} iterations, relative residual {:.2e}, error vs dense {:.2e}",
            a.dim(),
            s.name(),
            stats.iterations,
            stats.relative_residual,
            err
        );
        assert!(stats.relative_residual <= 1e-11, "{what}: {}", s.name());
        assert!(err <= 1e-8, "{what}: {} error {err}", s.name());
    }
}

#[test]
fn random_spd_matrices_match_dense_reference() {
    for (seed, n, per_row) in [(1, 50, 4), (2, 120, 6), (3, 200, 10), (4, 300, 8)] {
        let a = random_spd(n, per_row, seed);
        assert!(a.is_symmetric(0.0));
        let b = Rng::new(seed + 100).vector(n);
        check_all_against_dense(&a, &b, &format!("random SPD seed {seed}"));
    }
}

#[test]
fn grid_laplacians_match_dense_reference() {
    let (a2, b2) = Grid::new(2, 20).system();
    assert_eq!(a2.dim(), 400);
    assert!(a2.is_symmetric(0.0));
    check_all_against_dense(&a2, &b2, "2-D 5-point");
    let (a3, b3) = Grid::new(3, 8).system();
    assert_eq!(a3.dim(), 512);
    check_all_against_dense(&a3, &b3, "3-D 7-point");
    let (am, bm) = mps_laplacian_3d(7, 2.1);
    assert!(am.is_symmetric(0.0));
    check_all_against_dense(&am, &bm, "3-D MPS r_e=2.1");
}

#[test]
fn warm_start_from_exact_solution_needs_at_most_one_iteration() {
    let (a, b) = Grid::new(3, 8).system();
    let exact = dense_solve(&a, &b);
    let mut solvers = spd_solvers(SolverSettings::default());
    solvers.push(Box::new(BiCgStab::plain(SolverSettings::default())));
    for mut s in solvers {
        let mut x = exact.clone();
        let stats = s.solve(&a, &b, &mut x).expect("solve");
        eprintln!(
            "warm start {:>16}: {} iterations",
            s.name(),
            stats.iterations
        );
        assert!(stats.iterations <= 1, "{}: {:?}", s.name(), stats);
        assert!(rel_err(&x, &exact) < 1e-8);
    }
}

#[test]
fn warm_start_from_previous_solution_saves_iterations() {
    let (a, b) = Grid::new(3, 12).system();
    let mut pcg = Pcg::jacobi(SolverSettings::default());
    let mut x = vec![0.0; a.dim()];
    let cold = pcg.solve(&a, &b, &mut x).expect("cold");
    // A slightly perturbed right-hand side, as between two time steps.
    let b2: Vec<f64> = b.iter().map(|v| v * 1.01).collect();
    let warm = pcg.solve(&a, &b2, &mut x).expect("warm");
    let mut x0 = vec![0.0; a.dim()];
    let cold2 = pcg.solve(&a, &b2, &mut x0).expect("cold 2");
    eprintln!(
        "warm start: cold {} iterations, warm {} (cold on same rhs {})",
        cold.iterations, warm.iterations, cold2.iterations
    );
    assert!(warm.iterations < cold2.iterations);
}

#[test]
fn iteration_cap_gives_typed_error_with_statistics() {
    let (a, b) = Grid::new(3, 8).system();
    let settings = SolverSettings {
        max_iterations: 2,
        ..SolverSettings::default()
    };
    let solvers: Vec<Box<dyn LinearSolver>> = vec![
        Box::new(Pcg::jacobi(settings)),
        Box::new(Pcg::ic0(settings)),
        Box::new(BiCgStab::jacobi(settings)),
    ];
    for mut s in solvers {
        let mut x = vec![0.0; a.dim()];
        match s.solve(&a, &b, &mut x) {
            Err(SolverError::NotConverged {
                iterations,
                relative_residual,
                tolerance,
                seconds,
            }) => {
                assert_eq!(iterations, 2);
                assert!(relative_residual > tolerance && relative_residual < 1.0);
                assert_eq!(tolerance, 1e-8);
                assert!(seconds >= 0.0);
                // x holds the last iterate: its true residual is the one reported.
                let mut r = vec![0.0; a.dim()];
                a.spmv(&x, &mut r).expect("spmv");
                let rn: f64 = r.iter().zip(&b).map(|(ri, bi)| (bi - ri).powi(2)).sum();
                let bn: f64 = b.iter().map(|v| v * v).sum();
                assert!(((rn / bn).sqrt() - relative_residual).abs() < 1e-12);
            }
            other => panic!("{}: expected NotConverged, got {other:?}", s.name()),
        }
    }
}

#[test]
fn zero_rhs_returns_zero_immediately() {
    let (a, _) = Grid::new(2, 6).system();
    let b = vec![0.0; a.dim()];
    let mut solvers = spd_solvers(SolverSettings::default());
    solvers.push(Box::new(BiCgStab::plain(SolverSettings::default())));
    for mut s in solvers {
        let mut x = vec![3.0; a.dim()];
        let stats = s.solve(&a, &b, &mut x).expect("solve");
        assert_eq!(stats.iterations, 0);
        assert_eq!(stats.relative_residual, 0.0);
        assert!(x.iter().all(|&v| v == 0.0), "{}", s.name());
    }
}

#[test]
fn bicgstab_solves_nonsymmetric_convection_diffusion() {
    let a = convection_diffusion_2d(20, 1.2);
    assert!(!a.is_symmetric(1e-3));
    let b = Rng::new(7).vector(a.dim());
    let reference = dense_solve(&a, &b);
    for (name, mut s) in [
        (
            "jacobi",
            Box::new(BiCgStab::jacobi(tight())) as Box<dyn LinearSolver>,
        ),
        ("plain", Box::new(BiCgStab::plain(tight()))),
    ] {
        let mut x = vec![0.0; a.dim()];
        let stats = s.solve(&a, &b, &mut x).expect("bicgstab");
        let err = rel_err(&x, &reference);
        eprintln!(
            "convection-diffusion n={} bicgstab-{name}: {} iterations, residual {:.2e}, error {:.2e}",
            a.dim(),
            stats.iterations,
            stats.relative_residual,
            err
        );
        assert!(err < 1e-8);
    }
}

fn iterations(s: &mut dyn LinearSolver, a: &CsrMatrix, b: &[f64]) -> SolveStats {
    let mut x = vec![0.0; a.dim()];
    s.solve(a, b, &mut x).expect("solve")
}

#[test]
fn ic0_needs_fewer_iterations_than_jacobi_on_3d_poisson() {
    let settings = SolverSettings::default();
    for (what, (a, b)) in [
        ("3-D 7-point 20^3", Grid::new(3, 20).system()),
        ("3-D MPS r_e=2.1 14^3", mps_laplacian_3d(14, 2.1)),
    ] {
        let j = iterations(&mut Pcg::jacobi(settings), &a, &b);
        let mut ic = Pcg::ic0(settings);
        let i = iterations(&mut ic, &a, &b);
        let c = iterations(&mut Pcg::plain(settings), &a, &b);
        eprintln!(
            "{what} (n={}, nnz={}): CG {} it, Jacobi-PCG {} it ({:.3} s), IC(0)-PCG {} it ({:.3} s), IC shift {}",
            a.dim(),
            a.nnz(),
            c.iterations,
            j.iterations,
            j.seconds,
            i.iterations,
            i.seconds,
            ic.preconditioner().shift()
        );
        assert!(i.iterations < j.iterations);
        assert_eq!(ic.preconditioner().shift(), 0.0);
    }
}

#[test]
fn results_are_bitwise_identical_for_1_and_2_threads() {
    // 27 000 unknowns: large enough for the parallel SpMV and the parallel reduction tree.
    let (a, b) = Grid::new(3, 30).system();
    let run = |threads: usize, make: &(dyn Fn() -> Box<dyn LinearSolver> + Sync)| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| {
                let mut s = make();
                let mut x = vec![0.0; a.dim()];
                let stats = s.solve(&a, &b, &mut x).expect("solve");
                (x, stats.iterations, stats.relative_residual)
            })
    };
    type Maker = Box<dyn Fn() -> Box<dyn LinearSolver> + Sync>;
    let makers: Vec<(&str, Maker)> = vec![
        (
            "pcg-jacobi",
            Box::new(|| Box::new(Pcg::jacobi(SolverSettings::default()))),
        ),
        (
            "pcg-ic0",
            Box::new(|| Box::new(Pcg::ic0(SolverSettings::default()))),
        ),
        (
            "bicgstab-jacobi",
            Box::new(|| Box::new(BiCgStab::jacobi(SolverSettings::default()))),
        ),
        (
            "direct",
            Box::new(|| Box::new(DirectCholesky::new(SolverSettings::default()))),
        ),
    ];
    for (name, make) in &makers {
        let (x1, i1, r1) = run(1, make.as_ref());
        let (x2, i2, r2) = run(2, make.as_ref());
        assert_eq!(i1, i2, "{name}");
        assert_eq!(r1.to_bits(), r2.to_bits(), "{name}");
        assert!(
            x1.iter().zip(&x2).all(|(a, b)| a.to_bits() == b.to_bits()),
            "{name}: solutions differ between 1 and 2 threads"
        );
    }
    // The assembly and the SpMV are deterministic too.
    let build = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| Grid::new(3, 30).system())
    };
    assert_eq!(build(1), build(2));
}

#[test]
fn dirichlet_assembly_matches_full_system_with_identity_rows() {
    // Reference: the full particle system with identity rows for the known particles, solved
    // densely; the reduced system must reproduce its interior values.
    for (d, m) in [(2, 9), (3, 5)] {
        let grid = Grid::new(d, m);
        let n = grid.n_particles();
        let source = |p: usize| 1.0 + 0.01 * p as f64;
        let mut full = CsrBuilder::new(n);
        let mut full_rhs = vec![0.0; n];
        for (p, rhs_p) in full_rhs.iter_mut().enumerate() {
            match grid.map.unknown(p) {
                Some(_) => {
                    let (diag, e) = grid.row(p);
                    full.push_row(diag, e).expect("row");
                    *rhs_p = source(p);
                }
                None => {
                    full.push_row(1.0, []).expect("row");
                    *rhs_p = grid.known[p];
                }
            }
        }
        let full = full.finish().expect("full");
        let full_x = dense_solve(&full, &full_rhs);

        let (a, mut rhs) = assemble(n, &grid.map, |p| grid.row(p), &grid.known).expect("assemble");
        assert_eq!(a.dim(), grid.map.n_unknowns());
        for (u, r) in rhs.iter_mut().enumerate() {
            *r += source(grid.map.particle(u).expect("particle"));
        }
        let mut x = vec![0.0; a.dim()];
        Pcg::ic0(tight()).solve(&a, &rhs, &mut x).expect("solve");
        let mut field = grid.known.clone();
        grid.map.scatter(&x, &mut field).expect("scatter");
        assert!(rel_err(&field, &full_x) < 1e-9, "d = {d}");
        // No identity rows: every row couples to something or is a genuine 1-unknown system.
        assert!(a.nnz() > a.dim());
    }
}

#[test]
fn matrix_free_operator_gives_the_same_result() {
    let (a, b) = Grid::new(3, 10).system();
    let mut diag = vec![0.0; a.dim()];
    a.diagonal_into(&mut diag).expect("diag");
    let op = MatrixFreeOperator::new(a.dim(), |x: &[f64], y: &mut [f64]| {
        a.spmv(x, y).expect("spmv")
    })
    .with_diagonal(diag)
    .map_err(|_| "length")
    .expect("diagonal");
    let mut x1 = vec![0.0; a.dim()];
    let mut x2 = vec![0.0; a.dim()];
    let s1 = Pcg::jacobi(SolverSettings::default())
        .solve(&a, &b, &mut x1)
        .expect("csr");
    let s2 = Pcg::jacobi(SolverSettings::default())
        .solve(&op, &b, &mut x2)
        .expect("matrix-free");
    assert_eq!(s1.iterations, s2.iterations);
    assert_eq!(x1, x2);
    // IC(0) and the direct solver need the assembled matrix.
    assert!(matches!(
        Pcg::ic0(SolverSettings::default()).solve(&op, &b, &mut x2),
        Err(SolverError::RequiresAssembledMatrix { .. })
    ));
    assert!(matches!(
        DirectCholesky::default().solve(&op, &b, &mut x2),
        Err(SolverError::RequiresAssembledMatrix { .. })
    ));
    // Jacobi needs a diagonal.
    let bare = MatrixFreeOperator::new(a.dim(), |x: &[f64], y: &mut [f64]| {
        a.spmv(x, y).expect("spmv")
    });
    assert!(matches!(
        Pcg::jacobi(SolverSettings::default()).solve(&bare, &b, &mut x2),
        Err(SolverError::RequiresDiagonal { .. })
    ));
    assert!(Pcg::plain(SolverSettings::default())
        .solve(&bare, &b, &mut x2)
        .is_ok());
}
