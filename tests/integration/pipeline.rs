//! End-to-end use of the facade: the kernels' pipeline from a lattice to a solved Poisson
//! problem assembled from the same Laplacian stencil that evaluates fields.

use mps_fsw::mps_kernels::*;
use mps_fsw::mps_solvers::linear::{assemble, LinearSolver, Pcg, SolverSettings, UnknownMap};
use nalgebra::Vector2;

/// `lap phi = 2` on a square with `phi = x^2` on the boundary layers: the standard Laplacian is
/// exact for quadratics on the regular lattice, so the discrete solution is `x^2` itself.
#[test]
fn poisson_solve_from_the_assembled_stencil_recovers_x_squared() {
    let (side, l0) = (24usize, 1e-2);
    let pos = regular_lattice::<2>([side; 2], l0, Vector2::zeros()).unwrap();
    let re = 3.1 * l0;
    let list = NeighborSearch::<2>::new(re).unwrap().build(&pos).unwrap();
    let consts = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0).unwrap();
    let ctx = OperatorContext::new(&pos, &list, InverseDistance, re, consts).unwrap();
    let stencil = assemble_laplacian(&ctx, &StandardLaplacian).unwrap();

    let margin = 3.0 * l0 + 1e-9;
    let hi = (side - 1) as f64 * l0 - margin;
    let interior: Vec<bool> = pos
        .iter()
        .map(|p| p.iter().all(|&x| x >= margin && x <= hi))
        .collect();
    let exact: Vec<f64> = pos.iter().map(|p| p.x * p.x).collect();
    let map = UnknownMap::from_mask(&interior).unwrap();
    // The Laplacian is negative definite on the unknowns: assemble M = -A (SPD) and solve
    // M x = -2 with the boundary values moved to the right-hand side.
    let row = |i: usize| {
        let r = stencil.row(i);
        let off: Vec<(usize, f64)> = r
            .columns
            .iter()
            .zip(r.values)
            .map(|(&j, &a)| (j as usize, -a))
            .collect();
        (-r.diagonal, off)
    };
    let (matrix, mut rhs) = assemble(pos.len(), &map, row, &exact).unwrap();
    rhs.iter_mut().for_each(|b| *b -= 2.0);
    let mut x = vec![0.0; map.n_unknowns()];
    let settings = SolverSettings {
        relative_tolerance: 1e-12,
        ..SolverSettings::default()
    };
    let stats = Pcg::jacobi(settings).solve(&matrix, &rhs, &mut x).unwrap();
    assert!(stats.iterations > 0);
    let mut worst = 0.0f64;
    for (u, &xu) in x.iter().enumerate() {
        let p = map.particle(u).unwrap();
        worst = worst.max((xu - exact[p]).abs());
    }
    assert!(worst < 1e-9, "max error {worst}");
}
