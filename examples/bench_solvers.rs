//! Benchmark of the solver layer on dam breaks (issue: mps-solvers, "Benchmarks"): writes
//! `docs/performance_solvers.md`.
//!
//! Run: `cargo run --release --features examples --example bench_solvers [-- quick]` (`quick`: smaller cases, for a
//! smoke test; the page is then written to `out/performance_solvers_quick.md`).
//!
//! 1. **Step timing**: the MPS-Basic dam-break set-up (`bench_dam_break`: radii 3.1 / 2.1 /
//!    3.1 l0, number-density source with relaxation 0.2, compressibility 0.45e-9 1/Pa, explicit
//!    viscosity 1e-6 m^2/s, collisions, `dt = 1e-3 s * l0 / 0.025 m`, PPE relative tolerance
//!    1e-6 with warm start) in 2-D at about 10 000 and 100 000 particles and in 3-D at about
//!    70 000, with PCG-Jacobi, PCG-IC(0) and the sparse Cholesky: ms per step and PPE
//!    iterations per step over the first steps of the collapse.
//! 2. **Implicit viscosity at `nu dt / l0^2 = 1e5`**: one implicit viscous prediction (all
//!    components, relative tolerance 1e-8) on the same particle sets from a smooth velocity
//!    field, per viscous solver: seconds and iterations.
//! 3. **Matrix-free vs assembled PPE operator**: the pressure matrix of the initial state
//!    applied (a) as the assembled CSR matrix, (b) from the stencil aligned with the neighbour
//!    list (no CSR assembly), (c) fully matrix-free (weights recomputed from positions at every
//!    product); set-up time, time per product, and a Jacobi-PCG solve to 1e-6 with each.

use mps_fsw::mps_kernels::*;
use mps_fsw::mps_solvers::linear::{
    DirectCholesky, LinearOperator, LinearSolver, MatrixFreeOperator, Pcg, SolverSettings,
    UnknownMap,
};
use mps_fsw::mps_solvers::water_column::{mps_basic_config, mps_basic_dt, mps_basic_step};
use mps_fsw::mps_solvers::*;
use nalgebra::SVector;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::time::Instant;

/// A dam-break case: tank and column sizes (m) per dimension, spacing, steps to time.
struct Case<const D: usize> {
    name: &'static str,
    tank: [f64; D],
    column: [f64; D],
    l0: f64,
    steps: [usize; 3],
}

fn tank<const D: usize>(c: &Case<D>) -> Result<Particles<D>, StepError> {
    let nodes = |len: f64| (len / c.l0).round() as usize + 1;
    Particles::<D>::tank(c.l0, c.tank.map(nodes), c.column.map(nodes), 2, 2)
}

/// Mean ms per step, PPE iterations per step and PPE solve ms per step over `steps` steps.
fn time_steps<const D: usize, L: LinearSolver>(
    c: &Case<D>,
    solver: L,
    steps: usize,
) -> Result<(usize, f64, f64, f64, f64), StepError> {
    let mut p = tank(c)?;
    let n = p.len();
    let mut step = mps_basic_step(mps_basic_config::<D>(c.l0, mps_basic_dt(c.l0)), n, solver)?;
    let (mut it, mut solve, mut unknowns) = (0usize, 0.0, 0usize);
    let start = Instant::now();
    for _ in 0..steps {
        let r = step.step(&mut p)?;
        it += r.pressure.iterations;
        solve += r.pressure.solve_seconds;
        unknowns += r.pressure.unknowns;
    }
    let s = steps as f64;
    Ok((
        n,
        1e3 * start.elapsed().as_secs_f64() / s,
        it as f64 / s,
        1e3 * solve / s,
        unknowns as f64 / s,
    ))
}

/// One implicit viscous prediction at `nu dt / l0^2 = 1e5` from a smooth field.
fn viscous_solve<const D: usize>(
    c: &Case<D>,
    kind: SolverKind,
) -> Result<(f64, f64, Vec<usize>, usize), StepError> {
    let p = tank(c)?;
    let dt = 1e-3 * c.l0 / 0.025;
    let rho = 1000.0;
    let nu = 1e5 * c.l0 * c.l0 / dt;
    let re = 3.1 * c.l0;
    let list = NeighborSearch::<D>::new(re)?.build(&p.position)?;
    let consts = LatticeConstants::compute::<D, _>(&InverseDistance, re, c.l0)?;
    let ctx = OperatorContext::new(&p.position, &list, InverseDistance, re, consts)?;
    let fixed: Vec<bool> = p.kind.iter().map(|k| k.is_fixed()).collect();
    let mut u: Vec<SVector<f64, D>> = p
        .position
        .iter()
        .zip(&fixed)
        .map(|(x, &f)| {
            if f {
                SVector::zeros()
            } else {
                SVector::from_fn(|k, _| (10.0 * x[(k + 1) % D]).sin())
            }
        })
        .collect();
    let mut visc = ImplicitViscosity::uniform(p.len(), rho * nu)
        .with_solver(kind)
        .with_settings(SolverSettings::with_relative_tolerance(1e-8));
    let rhos = vec![rho; p.len()];
    let start = Instant::now();
    let stats = visc.predict(&ctx, &rhos, &fixed, SVector::zeros(), dt, &mut u)?;
    Ok((
        start.elapsed().as_secs_f64(),
        stats.setup_seconds,
        stats.iterations.to_vec(),
        stats.unknowns,
    ))
}

/// (label, set-up s, µs per product, PCG iterations, PCG solve s).
type OperatorRow = (String, f64, f64, usize, f64);

/// The PPE matrix `-(Laplacian)` on the non-surface fluid particles of the initial state, three
/// ways. Returns (label, set-up s, µs per product, PCG iterations, PCG solve s) per way.
fn matrix_free<const D: usize>(
    c: &Case<D>,
) -> Result<Vec<OperatorRow>, Box<dyn std::error::Error>> {
    let p = tank(c)?;
    let n = p.len();
    let re = 3.1 * c.l0;
    let list = NeighborSearch::<D>::new(re)?.build(&p.position)?;
    let consts = LatticeConstants::compute::<D, _>(&InverseDistance, re, c.l0)?;
    let ctx = OperatorContext::new(&p.position, &list, InverseDistance, re, consts)?;
    let mut nd = vec![0.0; n];
    number_density(&ctx, &mut nd)?;
    let unknown: Vec<bool> = (0..n)
        .map(|i| p.kind[i] == ParticleKind::Fluid && nd[i] >= 0.97 * consts.n0)
        .collect();
    let map = UnknownMap::from_mask(&unknown)?;
    let m = map.n_unknowns();
    let b: Vec<f64> = (0..m).map(|k| 1.0 + (k % 7) as f64).collect();
    let settings = SolverSettings::with_relative_tolerance(1e-6);
    let mut rows = Vec::new();
    let reps = 20;

    // (a) assembled CSR.
    let t = Instant::now();
    let stencil = assemble_laplacian(&ctx, &StandardLaplacian)?;
    let zeros = vec![0.0; n];
    let (a, _) = mps_fsw::mps_solvers::linear::assemble(
        n,
        &map,
        |i| {
            let row = stencil.row(i);
            let diag: f64 = row.values.iter().sum();
            (
                diag,
                row.columns
                    .iter()
                    .zip(row.values)
                    .map(|(&j, &w)| (j as usize, -w))
                    .collect::<Vec<_>>(),
            )
        },
        &zeros,
    )?;
    let setup = t.elapsed().as_secs_f64();
    rows.push((
        "assembled CSR".to_string(),
        setup,
        &a as &dyn LinearOperator,
    ));
    let mut out = Vec::new();
    let mut run = |label: String,
                   setup: f64,
                   op: &dyn LinearOperator|
     -> Result<(), Box<dyn std::error::Error>> {
        let mut y = vec![0.0; m];
        let t = Instant::now();
        for _ in 0..reps {
            op.apply(&b, &mut y);
        }
        let per = 1e6 * t.elapsed().as_secs_f64() / reps as f64;
        let mut x = vec![0.0; m];
        let mut pcg = Pcg::jacobi(settings);
        let stats = pcg.solve(op, &b, &mut x)?;
        out.push((label, setup, per, stats.iterations, stats.seconds));
        Ok(())
    };
    for (label, setup, op) in rows.drain(..) {
        run(label, setup, op)?;
    }

    // (b) from the stencil aligned with the neighbour list (no CSR assembly).
    let t = Instant::now();
    let stencil_b = assemble_laplacian(&ctx, &StandardLaplacian)?;
    let diag: Vec<f64> = map
        .particles()
        .iter()
        .map(|&i| stencil_b.row(i as usize).values.iter().sum())
        .collect();
    let setup = t.elapsed().as_secs_f64();
    let to_unknown: Vec<u32> = (0..n)
        .map(|i| map.unknown(i).map_or(u32::MAX, |u| u as u32))
        .collect();
    let parts = map.particles();
    let op_b = MatrixFreeOperator::new(m, |x: &[f64], y: &mut [f64]| {
        y.par_iter_mut().enumerate().for_each(|(k, yk)| {
            let row = stencil_b.row(parts[k] as usize);
            let mut s = 0.0;
            for (&j, &w) in row.columns.iter().zip(row.values) {
                let uj = to_unknown[j as usize];
                let xj = if uj == u32::MAX { 0.0 } else { x[uj as usize] };
                s += w * (x[k] - xj);
            }
            *yk = s;
        });
    })
    .with_diagonal(diag.clone())
    .map_err(|_| "diagonal length")?;
    run("stencil (no CSR)".into(), setup, &op_b)?;

    // (c) fully matrix-free: weights from positions at every product.
    let coef = 2.0 * D as f64 / (consts.lambda * consts.n0);
    let pos = &p.position;
    let w = InverseDistance;
    let op_c = MatrixFreeOperator::new(m, |x: &[f64], y: &mut [f64]| {
        y.par_iter_mut().enumerate().for_each(|(k, yk)| {
            let i = parts[k] as usize;
            let mut s = 0.0;
            for &j in list.neighbors(i) {
                let r = (pos[j as usize] - pos[i]).norm();
                let wij = if r > 0.0 { w.value(r, re) } else { 0.0 };
                let uj = to_unknown[j as usize];
                let xj = if uj == u32::MAX { 0.0 } else { x[uj as usize] };
                s += coef * wij * (x[k] - xj);
            }
            *yk = s;
        });
    })
    .with_diagonal(diag)
    .map_err(|_| "diagonal length")?;
    run("matrix-free (weights on the fly)".into(), 0.0, &op_c)?;
    Ok(out)
}

/// Picks the spacing (from a geometric sweep) whose tank has the particle count nearest `target`.
fn spacing_for<const D: usize>(tank_size: [f64; D], column: [f64; D], target: usize) -> f64 {
    let mut best = (f64::MAX, 0.01);
    let mut l0: f64 = 0.05;
    while l0 > 1e-4 {
        let nodes = |len: f64| (len / l0).round() as usize + 1;
        if let Ok(p) = Particles::<D>::tank(l0, tank_size.map(nodes), column.map(nodes), 2, 2) {
            let err = (p.len() as f64 / target as f64).ln().abs();
            if err < best.0 {
                best = (err, l0);
            }
            if p.len() > 2 * target {
                break;
            }
        }
        l0 *= 0.97;
    }
    // round to 4 significant digits for the report
    let mag = 10f64.powi(best.1.log10().floor() as i32 - 3);
    (best.1 / mag).round() * mag
}

fn section<const D: usize>(md: &mut String, c: &Case<D>) -> Result<(), Box<dyn std::error::Error>> {
    let n = tank(c)?.len();
    println!("{} ({n} particles, l0 = {:.4e} m)", c.name, c.l0);
    writeln!(
        md,
        "\n## {} dam break, {n} particles (l0 = {:.4e} m)\n",
        c.name, c.l0
    )?;
    writeln!(
        md,
        "| PPE solver | steps | ms/step | PPE solve ms/step | PPE unknowns | PPE iterations/step |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|")?;
    let s = SolverSettings::with_relative_tolerance(1e-6);
    for (k, name) in ["pcg-jacobi", "pcg-ic0", "direct-cholesky"]
        .iter()
        .enumerate()
    {
        let steps = c.steps[k];
        let r = match k {
            0 => time_steps(c, Pcg::jacobi(s), steps),
            1 => time_steps(c, Pcg::ic0(s), steps),
            _ => time_steps(
                c,
                DirectCholesky::new(SolverSettings::with_relative_tolerance(1e-9)),
                steps,
            ),
        };
        match r {
            Ok((_, ms, it, solve, unk)) => {
                println!("  {name}: {ms:.1} ms/step, {it:.1} iterations");
                writeln!(
                    md,
                    "| {name} | {steps} | {ms:.1} | {solve:.1} | {unk:.0} | {it:.1} |"
                )?;
            }
            Err(e) => writeln!(md, "| {name} | {steps} | failed: {e} | | | |")?,
        }
    }
    writeln!(md, "\nImplicit viscous prediction at `nu dt / l0^2 = 1e5` (all {D} components, relative tolerance 1e-8):\n")?;
    writeln!(
        md,
        "| viscous solver | unknowns | seconds (set-up) | iterations per component |"
    )?;
    writeln!(md, "|---|---|---|---|")?;
    for (kind, name) in [
        (SolverKind::PcgJacobi, "pcg-jacobi"),
        (SolverKind::PcgIc0, "pcg-ic0"),
        (SolverKind::Direct, "direct-cholesky"),
    ] {
        match viscous_solve(c, kind) {
            Ok((secs, setup, it, unk)) => {
                println!("  viscous {name}: {secs:.3} s, {it:?}");
                writeln!(md, "| {name} | {unk} | {secs:.3} ({setup:.3}) | {it:?} |")?;
            }
            Err(e) => writeln!(md, "| {name} | - | failed: {e} | |")?,
        }
    }
    writeln!(
        md,
        "\nPPE operator of the initial state, assembled vs matrix-free (Jacobi-PCG to 1e-6):\n"
    )?;
    writeln!(
        md,
        "| operator | set-up s | µs per product | PCG iterations | PCG solve s |"
    )?;
    writeln!(md, "|---|---|---|---|---|")?;
    for (label, setup, per, it, secs) in matrix_free(c)? {
        println!("  {label}: set-up {setup:.4} s, {per:.0} µs/product, {it} it, {secs:.3} s");
        writeln!(md, "| {label} | {setup:.4} | {per:.0} | {it} | {secs:.3} |")?;
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let quick = std::env::args().nth(1).as_deref() == Some("quick");
    let (t2, c2) = ([1.0, 0.6], [0.25, 0.5]);
    let (t3, c3) = ([0.5, 0.3, 0.2], [0.125, 0.25, 0.2]);
    let targets = if quick {
        [2_000, 5_000, 4_000]
    } else {
        [10_000, 100_000, 70_000]
    };
    let small = Case::<2> {
        name: "2-D",
        tank: t2,
        column: c2,
        l0: spacing_for(t2, c2, targets[0]),
        steps: [50, 50, 50],
    };
    let large = Case::<2> {
        name: "2-D",
        tank: t2,
        column: c2,
        l0: spacing_for(t2, c2, targets[1]),
        steps: [10, 10, 10],
    };
    let cube = Case::<3> {
        name: "3-D",
        tank: t3,
        column: c3,
        l0: spacing_for(t3, c3, targets[2]),
        steps: [5, 5, 2],
    };
    let mut md = String::new();
    writeln!(
        md,
        "# Solver benchmarks: PPE and implicit viscosity on dam breaks\n"
    )?;
    writeln!(md, "Command: `cargo run --release --features examples --example bench_solvers` ({} rayon threads). Set-up in the example's header: the MPS-Basic dam break (2-D tank 1.0 x 0.6 m, column 0.25 x 0.5 m; 3-D tank 0.5 x 0.3 x 0.2 m, column 0.125 x 0.25 x 0.2 m), 2 wall + 2 dummy layers, PPE to a relative residual of 1e-6 with warm start. Step timings are means over the first steps of the collapse from rest (the count is in the table), so they include the start-up.", rayon::current_num_threads())?;
    section(&mut md, &small)?;
    section(&mut md, &large)?;
    section(&mut md, &cube)?;
    let path = if quick {
        std::fs::create_dir_all("out")?;
        "out/performance_solvers_quick.md"
    } else {
        "docs/performance_solvers.md"
    };
    mps_fsw::output::write_atomic(std::path::Path::new(path), md.as_bytes())?;
    println!("wrote {path}");
    Ok(())
}
