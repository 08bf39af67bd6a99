//! Benchmark: the MPS-Basic 2-D dam break (the case bundled with MPS-Basic; its published figures are quoted in docs/performance_step.md) with our semi-implicit step.
//!
//! Run: `cargo run --release --features examples --example bench_dam_break [-- t_end [l0 ...]]` (simulated time
//! `t_end` in s, default 0.3; spacings default 0.025 0.0125 0.00625 0.003125).
//!
//! Same set-up as MPS-Basic: a 0.25 m x 0.5 m water column (lattice nodes on both edges) in a
//! 1.0 m wide, 0.6 m high tank, 2 wall and 2 dummy layers, `dt = 1e-3 s * l0 / 0.025 m`, radii
//! 3.1 / 2.1 / 3.1 l0 (number density / gradient / Laplacian), number-density source with
//! relaxation 0.2, compressibility 0.45e-9 1/Pa, surface by `n < 0.97 n0`, explicit viscosity
//! `nu = 1e-6`, collisions (distance 0.5 l0, restitution 0.2). Differences: only the true
//! unknowns are in the matrix, the PPE is solved with warm start to a relative tolerance of 1e-6
//! (iterative solvers), and the solver is PCG (Jacobi or IC(0)) or the sparse Cholesky.
//! Prints ms/step (mean over the run, whole step), PPE unknowns and iterations per step, and the
//! front position, then the stages of the step. `PPE_RTOL` sets the tolerance (default 1e-6),
//! `SOLVER` runs one solver only, `PRECONDITIONER_STEPS` shares the PPE set-up (numbering and
//! preconditioner) by that many steps (`StepConfig::preconditioner_steps`; default 1, and the
//! direct solver always factorises anew).

#[path = "common/dam_break.rs"]
mod dam_break;

use dam_break::run_sharing;
use mps_fsw::mps_solvers::linear::{DirectCholesky, Pcg, SolverSettings};
use mps_fsw::mps_solvers::ParticleKind;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let t_end = args.first().copied().unwrap_or(0.3);
    let spacings = if args.len() > 1 {
        args[1..].to_vec()
    } else {
        vec![0.025, 0.0125, 0.00625, 0.003125]
    };
    println!(
        "threads: {}, simulated time {t_end} s",
        rayon::current_num_threads()
    );
    println!("| l0 [m] | particles (fluid / wall / dummy) | dt [s] | steps | solver | ms/step | PPE ms/step | PPE unknowns | iterations/step | front x at t_end [m] |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let rtol: f64 = std::env::var("PPE_RTOL")
        .ok()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1e-6);
    let only: Option<String> = std::env::var("SOLVER").ok();
    let share: usize = std::env::var("PRECONDITIONER_STEPS")
        .ok()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1);
    println!("PPE relative tolerance {rtol:e} (PPE_RTOL), set-up shared by {share} steps (PRECONDITIONER_STEPS)");
    let settings = SolverSettings::with_relative_tolerance(rtol);
    let mut stage_rows = Vec::new();
    for &l0 in &spacings {
        for name in ["pcg-jacobi", "pcg-ic0", "direct-cholesky"] {
            if only.as_deref().is_some_and(|o| o != name) {
                continue;
            }
            let res = match name {
                "pcg-jacobi" => run_sharing(l0, t_end, Pcg::jacobi(settings), share),
                "pcg-ic0" => run_sharing(l0, t_end, Pcg::ic0(settings), share),
                _ => run_sharing(
                    l0,
                    t_end,
                    DirectCholesky::new(SolverSettings::with_relative_tolerance(1e-9)),
                    // A stale factorisation does not solve the new matrix: always fresh.
                    1,
                ),
            };
            match res {
                Ok((p, r)) => {
                    let st = &r.stages;
                    let ms = |total: f64| 1e3 * total / r.steps as f64;
                    stage_rows.push(format!(
                        "| {l0} | {name} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} % |",
                        ms(st.viscous),
                        ms(st.advect_neighbors),
                        ms(st.density_surface),
                        r.assemble_ms,
                        r.solve_ms,
                        ms(st.pressure) - r.assemble_ms - r.solve_ms,
                        ms(st.correction),
                        100.0 * r.reused,
                    ));
                    println!(
                    "| {l0} | {} ({} / {} / {}) | {:.3e} | {} | {name} | {:.2} | {:.2} | {:.0} | {:.1} | {:.4} |",
                    p.len(),
                    p.count(ParticleKind::Fluid),
                    p.count(ParticleKind::Wall),
                    p.count(ParticleKind::Dummy),
                    1e-3 * l0 / 0.025,
                    r.steps,
                    r.ms,
                    r.solve_ms,
                    r.unknowns,
                    r.iters,
                    r.front
                    )
                }
                Err(e) => println!("| {l0} | - | - | - | {name} | failed: {e} |"),
            }
        }
    }
    println!();
    println!("Stages, ms per step (the PPE split into its assembly, its solve with the preconditioner set-up, and the rest: numbering, source, write-back):");
    println!("| l0 [m] | solver | viscous | advection, collisions, list | density, surface, divergence | PPE assembly | PPE solve | PPE rest | correction, checks | PPE set-up kept |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for row in stage_rows {
        println!("{row}");
    }
    Ok(())
}
