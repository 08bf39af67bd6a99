//! The split projection ([`SplitSource`]): its density term moves the particles and leaves the
//! velocities alone, where the mixed source of the same relaxation sets the fluid moving.

use super::semi_implicit::config;
use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use mps_solvers::linear::{Pcg, SolverSettings};
use mps_solvers::*;
use nalgebra::{SVector, Vector2};

/// A water tank at rest without gravity whose fluid within `3 l0` of a point in its middle was
/// pulled 5 % towards that point (number density up to about 1.1 n0 there), after `steps`
/// steps with `source`: (largest fluid speed, largest `n* / n0 - 1` of the last step's fluid
/// particles within `5 l0` of the point, the same at the first step).
fn compressed_patch<S: PressureSource>(source: S, steps: usize) -> (f64, f64, f64) {
    let l0 = 0.01;
    let mut p = Particles::<2>::tank(l0, [16, 14], [16, 10], 2, 2).unwrap();
    let centre = Vector2::new(7.5 * l0, 4.5 * l0);
    for i in 0..p.len() {
        let r = p.position[i] - centre;
        if p.kind[i] == ParticleKind::Fluid && r.norm() < 3.0 * l0 {
            p.position[i] = centre + r * 0.95;
        }
    }
    let mut cfg = config(l0, 1e-3);
    cfg.gravity = SVector::zeros();
    let mut step = SemiImplicitStep::new(
        cfg,
        InverseDistance,
        NoViscosity,
        source,
        MinimumValue(StandardGradient),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-10)),
        StaticWalls,
    )
    .unwrap();
    let n0 = step.lattice_constants()[0].n0;
    let near: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid && (p.position[i] - centre).norm() < 5.0 * l0)
        .collect();
    let excess = |p: &Particles<2>| {
        near.iter()
            .map(|&i| p.number_density[i] / n0 - 1.0)
            .fold(0.0, f64::max)
    };
    let mut first = 0.0;
    for s in 0..steps {
        step.step(&mut p).unwrap();
        if s == 0 {
            first = excess(&p);
        }
    }
    let speed = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .map(|i| p.velocity[i].norm())
        .fold(0.0, f64::max);
    (speed, excess(&p), first)
}

#[test]
fn the_split_projection_closes_a_density_error_through_the_positions_only() {
    let split = SplitSource {
        relaxation: 0.5,
        density_tolerance: 1e-6,
    };
    let (speed, last, first) = compressed_patch(split, 6);
    eprintln!("split: speed {speed:.3e} m/s, n*/n0 - 1 near the patch {first:.4} -> {last:.4}");
    // At rest without gravity the divergence part is zero: no velocity at all.
    assert_eq!(speed, 0.0);
    assert!(first > 0.05, "the patch starts compressed: {first}");
    assert!(
        last < 0.5 * first,
        "the positions relax the density error: {first} -> {last}"
    );
    // The mixed source of the same relaxation corrects through the velocities.
    let mixed = MixedSource { relaxation: 0.5 };
    let (speed, last_mixed, _) = compressed_patch(mixed, 6);
    eprintln!(
        "mixed: speed {speed:.3e} m/s, n*/n0 - 1 near the patch {first:.4} -> {last_mixed:.4}"
    );
    assert!(
        speed > 1e-3,
        "the mixed source sets the fluid moving: {speed}"
    );
    // A bad density tolerance is refused with its name.
    let bad = SplitSource {
        relaxation: 0.3,
        density_tolerance: 0.0,
    };
    let e = SemiImplicitStep::new(
        config(0.01, 1e-3),
        InverseDistance,
        NoViscosity,
        bad,
        MinimumValue(StandardGradient),
        Pcg::ic0(SolverSettings::default()),
        StaticWalls,
    )
    .err()
    .expect("refused");
    assert!(e.to_string().contains("density_tolerance"), "{e}");
}
