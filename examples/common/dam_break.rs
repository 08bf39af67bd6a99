//! The MPS-Basic 2-D dam break shared by `bench_dam_break` and `accuracy_vs_speed`: a
//! 0.25 m x 0.5 m water column in a 1.0 m x 0.6 m tank with MPS-Basic's settings
//! (`mps_solvers::water_column`), run to a given time with a given PPE solver.

// Shared by several examples, each of which uses a part.
#![allow(dead_code)]

use mps_fsw::mps_solvers::linear::LinearSolver;
use mps_fsw::mps_solvers::water_column::{mps_basic_config, mps_basic_dt, mps_basic_step};
use mps_fsw::mps_solvers::*;

/// Means per step over the run and the front at its end.
pub struct Row {
    pub ms: f64,
    pub iters: f64,
    pub unknowns: f64,
    pub solve_ms: f64,
    pub front: f64,
    pub steps: u64,
    /// Seconds of each stage of the step, summed over the run.
    pub stages: StageSeconds,
    /// Mean seconds per step of the PPE assembly (matrix and source).
    pub assemble_ms: f64,
    /// Share of the steps whose PPE kept the set-up of a step before.
    pub reused: f64,
}

/// Runs the dam break at spacing `l0` (m) to `t_end` (s) with `solver` for the PPE; returns the
/// particles and the means per step. `front` is the largest fluid `x` (m).
pub fn run<L: LinearSolver>(
    l0: f64,
    t_end: f64,
    solver: L,
) -> Result<(Particles<2>, Row), StepError> {
    run_sharing(l0, t_end, solver, 1)
}

/// [`run`] with the PPE's unknown numbering and preconditioner shared by `preconditioner_steps`
/// consecutive steps (`StepConfig::preconditioner_steps`; 1 = a new set-up every step).
pub fn run_sharing<L: LinearSolver>(
    l0: f64,
    t_end: f64,
    solver: L,
    preconditioner_steps: usize,
) -> Result<(Particles<2>, Row), StepError> {
    let nodes = |len: f64| (len / l0).round() as usize + 1;
    let mut p = Particles::<2>::tank(
        l0,
        [nodes(1.0), nodes(0.6)],
        [nodes(0.25), nodes(0.5)],
        2,
        2,
    )?;
    let dt = mps_basic_dt(l0);
    let mut config = mps_basic_config(l0, dt);
    config.preconditioner_steps = preconditioner_steps;
    let mut step = mps_basic_step(config, p.len(), solver)?;
    let (mut iters, mut unknowns, mut solve) = (0usize, 0usize, 0.0);
    let (mut stages, mut assemble, mut reused) = (StageSeconds::default(), 0.0, 0usize);
    let start = std::time::Instant::now();
    while step.time() < t_end - 0.5 * dt {
        let r = step.step(&mut p)?;
        iters += r.pressure.iterations;
        unknowns += r.pressure.unknowns;
        solve += r.pressure.solve_seconds;
        assemble += r.pressure.assemble_seconds;
        reused += usize::from(r.pressure.preconditioner_reused);
        stages += r.stages;
    }
    let steps = step.steps();
    let xmax = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .map(|i| p.position[i].x)
        .fold(f64::MIN, f64::max);
    let s = steps as f64;
    Ok((
        p,
        Row {
            ms: 1e3 * start.elapsed().as_secs_f64() / s,
            iters: iters as f64 / s,
            unknowns: unknowns as f64 / s,
            solve_ms: 1e3 * solve / s,
            front: xmax,
            steps,
            stages,
            assemble_ms: 1e3 * assemble / s,
            reused: reused as f64 / s,
        },
    ))
}
