//! 2-D dam break, column twice as high as wide (n^2 = 2), against Martin & Moyce (1952) Table 2.
//!
//! Run: `cargo run --release --features examples --example dam_break_martin_moyce [-- n_a]` (`n_a` particles across
//! the column, default 40). The column of width `a = 0.25 m` and height `2a` collapses in a
//! tank `4.4 a` wide. The surge front `Z = front / a` (front = rightmost fluid particle's outer
//! edge, measured from the inner wall surface) is compared at the tabulated
//! `T = t sqrt(2 g / a)`; the example asserts `|Z - Z_exp| <= 0.15` for `T <= 2.5` after
//! accounting for the experiment's gate-removal delay (`T` shifted by 0.175 as in Lethe's
//! dam-break example); the raw error without the shift is printed beside it.
//!
//! Scheme: number-density PPE source (relaxation 0.2) with artificial compressibility 0.45e-9
//! 1/Pa, explicit viscosity 1e-6 m^2/s, minimum-value gradient, collisions, warm-started
//! IC(0)-PCG at relative tolerance 1e-3 (env `PPE_RTOL`), radii 3.1 / 2.1 / 3.1 l0,
//! `dt = 1e-3 s * l0 / 0.025 m`.

use mps_fsw::mps_solvers::linear::{Pcg, SolverSettings};
use mps_fsw::mps_solvers::water_column::*;
use mps_fsw::mps_solvers::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n_a: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(40);
    let rtol: f64 = std::env::var("PPE_RTOL")
        .ok()
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(1e-3);
    let a = 0.25;
    let l0 = a / n_a as f64;
    let g = GRAVITY;
    let tank = (4.4 * n_a as f64).round() as usize;
    let mut p = Particles::<2>::tank(l0, [tank, 3 * n_a], [n_a, 2 * n_a], 2, 2)?;
    let dt = mps_basic_dt(l0);
    let mut step = mps_basic_step(
        mps_basic_config(l0, dt),
        p.len(),
        Pcg::ic0(SolverSettings::with_relative_tolerance(rtol)),
    )?;
    let t_scale = (2.0 * g / a).sqrt();
    let mut history = FrontHistory::new();
    history.push(0.0, surge_front(&p, l0, a));
    let t_end = 3.0 / t_scale;
    let wall = std::time::Instant::now();
    let mut iters = 0usize;
    while step.time() < t_end {
        let r = step.step(&mut p)?;
        iters += r.pressure.iterations;
        history.push(r.time * t_scale, surge_front(&p, l0, a));
    }
    let steps = step.steps();
    println!(
        "dam break n^2 = 2: a = {a} m, l0 = {l0} m, {} particles ({} fluid), dt = {dt:.3e} s, \
         {steps} steps, {:.2} ms/step, {:.1} PPE iterations/step",
        p.len(),
        p.count(ParticleKind::Fluid),
        1e3 * wall.elapsed().as_secs_f64() / steps as f64,
        iters as f64 / steps as f64
    );
    println!(
        "| T | Z (Martin & Moyce) | Z (MPS, raw) | error raw | Z (MPS at T - {GATE_DELAY}) | error with gate delay |"
    );
    println!("|---|---|---|---|---|---|");
    for &(t, z) in &MARTIN_MOYCE[1..] {
        if t > 3.0 {
            break;
        }
        let zr = history.at(t);
        let zs = history.at((t - GATE_DELAY).max(0.0));
        println!(
            "| {t:.2} | {z:.2} | {zr:.3} | {:+.3} | {zs:.3} | {:+.3} |",
            zr - z,
            zs - z
        );
    }
    let worst = history.worst_error(GATE_DELAY, 2.5);
    let worst_raw = history.worst_error(0.0, 2.5);
    println!(
        "largest |error| for T <= 2.5: {worst_raw:.3} raw, {worst:.3} with the gate delay (limit 0.15)"
    );
    if worst > 0.15 {
        return Err(format!("surge front off by {worst:.3} > 0.15 in Z").into());
    }
    Ok(())
}
