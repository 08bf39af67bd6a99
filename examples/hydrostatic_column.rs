//! Hydrostatic water column in a closed-bottom tank, 2-D and 3-D, 10 000 steps each.
//!
//! Run: `cargo run --release --features examples --example hydrostatic_column [-- steps [2|3]]` (default 10 000 steps,
//! both dimensions). 2-D: radii 3.1 / 2.1 / 3.1 l0; 3-D: 2.1 l0 for every operator.
//! Asserts: the bottom pressure (mean over the bottom fluid layer, time-averaged over the last
//! third of the run) is within 2 % of `rho g h0`, `h0 = (N - 1/2) l0` the depth of the bottom
//! layer's centres below the free surface (half a spacing above the top particles' centres), and
//! no fluid particle has penetrated the wall (centre past the inner wall-particle layer) at the
//! end. Also prints the error against `h` = height of the highest fluid particle above the
//! bottom layer (where MPS imposes `P = 0`; sensitive to a single lifted particle) and the count
//! of fluid particles whose centre lies beyond the nominal wall surface (half a spacing outside
//! the outermost fluid node).

use mps_fsw::mps_solvers::linear::{Pcg, SolverSettings};
use mps_fsw::mps_solvers::water_column::{
    mps_basic_config, mps_basic_step, settled_bottom_pressure, GRAVITY, WATER_DENSITY,
};
use mps_fsw::mps_solvers::*;

fn run<const D: usize>(
    l0: f64,
    width: usize,
    height: usize,
    steps: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let (rho, g) = (WATER_DENSITY, GRAVITY);
    let mut tank = [width; D];
    tank[D - 1] = height + 4;
    let mut fluid = [width; D];
    fluid[D - 1] = height;
    let mut p = Particles::<D>::tank(l0, tank, fluid, 2, 2)?;
    let mut cfg = mps_basic_config::<D>(l0, 1e-3);
    if D == 3 {
        // 3-D: r_e = 2.1 l0 for every operator (32 lattice neighbours instead of 120 at 3.1 l0).
        cfg.r_e_density = 2.1 * l0;
        cfg.r_e_laplacian = 2.1 * l0;
    }
    let mut step = mps_basic_step(
        cfg,
        p.len(),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-6)),
    )?;
    let wall = std::time::Instant::now();
    let (pb, h) = settled_bottom_pressure(&mut step, &mut p, l0, steps)?;
    let h0 = (height as f64 - 0.5) * l0;
    let err = pb / (rho * g * h0) - 1.0;
    let escaped: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .filter(|&i| {
            let x = &p.position[i];
            (0..D).any(|a| x[a] < -0.5 * l0 || (a + 1 < D && x[a] > (tank[a] as f64 - 0.5) * l0))
        })
        .collect();
    for &i in &escaped {
        println!(
            "  beyond the nominal wall surface: particle {i} at {:?}",
            p.position[i].as_slice()
        );
    }
    // Penetration: centre past the inner wall-particle layer.
    let outside = escaped
        .iter()
        .filter(|&&i| {
            let x = &p.position[i];
            (0..D).any(|a| x[a] < -l0 || (a + 1 < D && x[a] > tank[a] as f64 * l0))
        })
        .count();
    println!(
        "{D}-D: {} particles ({} fluid), {steps} steps in {:.1} s: bottom pressure {pb:.1} Pa, \
         rho g h0 = {:.1} Pa (error {:+.2} %), rho g h(top layer) = {:.1} Pa (error {:+.2} %), \
         fluid particles beyond the nominal wall surface: {}, past the wall particles: {outside}",
        p.len(),
        p.count(ParticleKind::Fluid),
        wall.elapsed().as_secs_f64(),
        rho * g * h0,
        100.0 * err,
        rho * g * h,
        100.0 * (pb / (rho * g * h) - 1.0),
        escaped.len()
    );
    if err.abs() > 0.02 || outside > 0 {
        return Err(format!("{D}-D hydrostatic check failed").into());
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(10_000);
    let dims: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(0);
    if dims != 3 {
        run::<2>(0.01, 20, 40, steps)?;
    }
    if dims != 2 {
        run::<3>(0.02, 6, 12, steps)?;
    }
    Ok(())
}
