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

use mps_fsw::mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use mps_fsw::mps_solvers::linear::{Pcg, SolverSettings};
use mps_fsw::mps_solvers::*;
use nalgebra::SVector;

fn run<const D: usize>(
    l0: f64,
    width: usize,
    height: usize,
    steps: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let (rho, g) = (1000.0, 9.81);
    let mut tank = [width; D];
    tank[D - 1] = height + 4;
    let mut fluid = [width; D];
    fluid[D - 1] = height;
    let mut p = Particles::<D>::tank(l0, tank, fluid, 2, 2)?;
    let mut gravity = SVector::<f64, D>::zeros();
    gravity[D - 1] = -g;
    let dt = 1e-3;
    let mut cfg = StepConfig::new(l0, rho, gravity, TimeStepControl::Fixed(dt));
    if D == 3 {
        // 3-D: r_e = 2.1 l0 for every operator (32 lattice neighbours instead of 120 at 3.1 l0).
        cfg.r_e_density = 2.1 * l0;
        cfg.r_e_laplacian = 2.1 * l0;
    }
    cfg.pressure.compressibility = 0.45e-9;
    cfg.regularisation = ParticleRegularisation::Collision(Collision::default());
    let mut step = SemiImplicitStep::new(
        cfg,
        InverseDistance,
        ExplicitViscosity::uniform(p.len(), rho * 1e-6),
        NumberDensitySource { relaxation: 0.2 },
        MinimumValue(StandardGradient),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-6)),
        StaticWalls,
    )?;
    let v = D - 1;
    let wall = std::time::Instant::now();
    let (mut acc_p, mut acc_h, mut count) = (0.0, 0.0, 0usize);
    for k in 0..steps {
        step.step(&mut p)?;
        if k >= steps * 2 / 3 {
            let fl: Vec<usize> = (0..p.len())
                .filter(|&i| p.kind[i] == ParticleKind::Fluid)
                .collect();
            let ymin = fl
                .iter()
                .map(|&i| p.position[i][v])
                .fold(f64::MAX, f64::min);
            let ymax = fl
                .iter()
                .map(|&i| p.position[i][v])
                .fold(f64::MIN, f64::max);
            let bottom: Vec<f64> = fl
                .iter()
                .filter(|&&i| p.position[i][v] < ymin + 0.5 * l0)
                .map(|&i| p.pressure[i])
                .collect();
            acc_p += bottom.iter().sum::<f64>() / bottom.len() as f64;
            acc_h += ymax - ymin;
            count += 1;
        }
    }
    let pb = acc_p / count as f64;
    let h = acc_h / count as f64;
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
