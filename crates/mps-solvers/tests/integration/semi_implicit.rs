//! Validation of the pressure part and the composed semi-implicit step at reduced resolution:
//! hydrostatic column (2-D), dam break against Martin & Moyce (1952) (2-D), typed errors.
#![allow(clippy::needless_range_loop)]

use crate::common::plain_step;
use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use mps_solvers::linear::{Pcg, SolverSettings};
use mps_solvers::*;
use nalgebra::{SVector, Vector2};

pub(crate) const G: f64 = 9.81;
pub(crate) const RHO: f64 = 1000.0;

pub(crate) fn config(l0: f64, dt: f64) -> StepConfig<2> {
    let mut c = StepConfig::new(l0, RHO, Vector2::new(0.0, -G), TimeStepControl::Fixed(dt));
    c.pressure.compressibility = 0.45e-9;
    c.regularisation = ParticleRegularisation::Collision(Collision::default());
    c
}

/// Mean pressure of the bottom fluid layer and the height of the top fluid layer above it (m).
fn bottom_pressure(p: &Particles<2>, l0: f64) -> (f64, f64) {
    let fluid: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .collect();
    let ymin = fluid
        .iter()
        .map(|&i| p.position[i].y)
        .fold(f64::MAX, f64::min);
    let ymax = fluid
        .iter()
        .map(|&i| p.position[i].y)
        .fold(f64::MIN, f64::max);
    let bottom: Vec<f64> = fluid
        .iter()
        .filter(|&&i| p.position[i].y < ymin + 0.5 * l0)
        .map(|&i| p.pressure[i])
        .collect();
    (
        bottom.iter().sum::<f64>() / bottom.len() as f64,
        ymax - ymin,
    )
}

fn inside_tank(x: &SVector<f64, 2>, l0: f64, width_nodes: usize) -> bool {
    x.x > -0.5 * l0 && x.x < (width_nodes as f64 - 0.5) * l0 && x.y > -0.5 * l0
}

#[test]
fn hydrostatic_column_2d() {
    let l0 = 0.01;
    let (w, h) = (12, 24);
    let mut p = Particles::<2>::tank(l0, [w, h + 4], [w, h], 2, 2).unwrap();
    let dt = 1e-3;
    let mut step = SemiImplicitStep::new(
        config(l0, dt),
        InverseDistance,
        ExplicitViscosity::uniform(p.len(), RHO * 1e-6),
        NumberDensitySource { relaxation: 0.2 },
        MinimumValue(StandardGradient),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-6)),
        StaticWalls,
    )
    .unwrap();
    let steps = 3000;
    let (mut acc, mut acc_h, mut count) = (0.0, 0.0, 0);
    for k in 0..steps {
        step.step(&mut p).unwrap();
        if k >= steps * 2 / 3 {
            let (pb, hh) = bottom_pressure(&p, l0);
            acc += pb;
            acc_h += hh;
            count += 1;
        }
    }
    let pb = acc / count as f64;
    let hh = acc_h / count as f64;
    let h0 = (h as f64 - 0.5) * l0;
    eprintln!(
        "bottom pressure {pb:.2} Pa; rho g h(top layer) = {:.2} ({:+.2} %), rho g h0 = {:.2} ({:+.2} %)",
        RHO * G * hh,
        100.0 * (pb / (RHO * G * hh) - 1.0),
        RHO * G * h0,
        100.0 * (pb / (RHO * G * h0) - 1.0)
    );
    assert!((pb / (RHO * G * h0) - 1.0).abs() < 0.02);
    for i in 0..p.len() {
        if p.kind[i] == ParticleKind::Fluid {
            assert!(
                inside_tank(&p.position[i], l0, w),
                "particle {i} left the tank"
            );
        }
    }
}

/// Martin & Moyce (1952) Table 2 (n^2 = 2) up to T = 2.51, `(T, Z)`.
const MARTIN_MOYCE: [(f64, f64); 10] = [
    (0.41, 1.11),
    (0.84, 1.22),
    (1.19, 1.44),
    (1.43, 1.67),
    (1.63, 1.89),
    (1.83, 2.11),
    (1.98, 2.33),
    (2.20, 2.56),
    (2.32, 2.78),
    (2.51, 3.00),
];

#[test]
fn dam_break_front_2d_coarse() {
    // a = 0.25 m column of 20 x 40 particles, tank 4.4 a wide.
    let n_a = 20;
    let a = 0.25;
    let l0 = a / n_a as f64;
    let mut p = Particles::<2>::tank(l0, [88, 60], [n_a, 2 * n_a], 2, 2).unwrap();
    let mut step = SemiImplicitStep::new(
        config(l0, 5e-4),
        InverseDistance,
        ExplicitViscosity::uniform(p.len(), RHO * 1e-6),
        NumberDensitySource { relaxation: 0.2 },
        MinimumValue(StandardGradient),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-3)),
        StaticWalls,
    )
    .unwrap();
    let t_scale = (2.0 * G / a).sqrt();
    let front = |p: &Particles<2>| {
        (0..p.len())
            .filter(|&i| p.kind[i] == ParticleKind::Fluid)
            .map(|i| p.position[i].x)
            .fold(f64::MIN, f64::max)
            / a
            + l0 / a
    };
    let mut hist = vec![(0.0, front(&p))];
    while step.time() * t_scale < 2.6 {
        let r = step.step(&mut p).unwrap();
        hist.push((r.time * t_scale, front(&p)));
    }
    // Gate-removal delay of the experiment (as in Lethe's dam-break comparison): 0.175 in T.
    let z_at = |t: f64| {
        let k = hist.partition_point(|h| h.0 < t).clamp(1, hist.len() - 1);
        let ((t0, z0), (t1, z1)) = (hist[k - 1], hist[k]);
        z0 + (z1 - z0) * (t - t0) / (t1 - t0)
    };
    let mut worst: f64 = 0.0;
    for (t, z) in MARTIN_MOYCE {
        let e = z_at(t - 0.175) - z;
        eprintln!("T = {t:.2}: Z = {z:.2}, MPS {:.3} ({e:+.3})", z + e);
        worst = worst.max(e.abs());
    }
    assert!(worst <= 0.15, "front error {worst}");
}

#[test]
fn non_finite_state_is_a_typed_error() {
    let l0 = 0.02;
    let mut p = Particles::<2>::tank(l0, [6, 8], [6, 4], 2, 2).unwrap();
    let mut step = plain_step(config(l0, 1e-3)).unwrap();
    step.step(&mut p).unwrap();
    let i = (0..p.len())
        .find(|&i| p.kind[i] == ParticleKind::Fluid)
        .unwrap();
    p.velocity[i].y = f64::NAN;
    match step.step(&mut p) {
        Err(StepError::NonFinite {
            step: Some(1),
            particle,
            quantity: "velocity",
        }) => assert_eq!(particle, i),
        other => panic!("unexpected {other:?}"),
    }
    // A runaway particle: the message says the speed came before the pressure correction
    // (no viscosity here: it was given), and what to check for that.
    p.velocity[i].y = 0.0;
    p.velocity[i].x = 1e3;
    let e = step.step(&mut p).unwrap_err();
    match &e {
        StepError::Runaway {
            particle,
            predicted_speed,
            correction_speed,
            nearest_over_l0,
            ..
        } => {
            assert_eq!(*particle, i);
            assert!(*predicted_speed > *correction_speed);
            // It left its neighbours behind in one step.
            assert!(nearest_over_l0.is_infinite());
        }
        other => panic!("unexpected {other:?}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("found:") && msg.contains("no neighbour"),
        "{msg}"
    );
    assert!(
        msg.contains("check the prescribed wall velocities"),
        "{msg}"
    );
}

#[test]
fn invalid_parameters_and_stability_limits_are_typed_errors() {
    let l0 = 0.02;
    let mut c = config(l0, 1e-3);
    c.rho = -1.0;
    assert!(matches!(
        SemiImplicitStep::new(
            c,
            InverseDistance,
            NoViscosity,
            NumberDensitySource::default(),
            StandardGradient,
            Pcg::jacobi(SolverSettings::default()),
            StaticWalls,
        ),
        Err(StepError::InvalidParameter { name: "rho", .. })
    ));
    // Explicit viscosity beyond its diffusion limit is refused.
    let mut p = Particles::<2>::tank(l0, [6, 8], [6, 4], 2, 2).unwrap();
    let mut step = SemiImplicitStep::new(
        config(l0, 1e-3),
        InverseDistance,
        ExplicitViscosity::uniform(p.len(), RHO * 10.0),
        NumberDensitySource::default(),
        StandardGradient,
        Pcg::jacobi(SolverSettings::default()),
        StaticWalls,
    )
    .unwrap();
    assert!(matches!(
        step.step(&mut p),
        Err(StepError::StabilityLimit { .. })
    ));
}

#[test]
fn moving_wall_and_mixed_source_run_and_are_deterministic() {
    // A lid-free box whose walls translate at 0.1 m/s in x: after a few steps the fluid moves
    // along, and two runs give bitwise identical states.
    let run = || {
        let l0 = 0.02;
        let mut p = Particles::<2>::tank(l0, [8, 10], [8, 6], 2, 2).unwrap();
        let mut step = SemiImplicitStep::new(
            config(l0, 1e-3),
            InverseDistance,
            ExplicitViscosity::uniform(p.len(), RHO * 1e-6),
            MixedSource::default(),
            MinimumValue(StandardGradient),
            Pcg::ic0(SolverSettings::default()),
            WallVelocity(|_t: f64, _i: usize, _x: &SVector<f64, 2>| Vector2::new(0.1, 0.0)),
        )
        .unwrap();
        for _ in 0..50 {
            step.step(&mut p).unwrap();
        }
        p
    };
    let a = run();
    let b = run();
    assert_eq!(a, b);
    let wall = (0..a.len())
        .find(|&i| a.kind[i] == ParticleKind::Wall)
        .unwrap();
    assert!((a.velocity[wall].x - 0.1).abs() < 1e-15);
    let mean_u: f64 = (0..a.len())
        .filter(|&i| a.kind[i] == ParticleKind::Fluid)
        .map(|i| a.velocity[i].x)
        .sum::<f64>()
        / a.count(ParticleKind::Fluid) as f64;
    assert!(
        mean_u > 0.0,
        "fluid should be dragged by the moving walls: {mean_u}"
    );
}

#[test]
fn sliding_walls_drag_the_fluid_and_stay_in_place() {
    // The walls of an open box slide along x at 0.1 m/s without moving: the fluid is dragged,
    // the wall particles keep their positions bitwise.
    let l0 = 0.02;
    let mut p = Particles::<2>::tank(l0, [8, 10], [8, 6], 2, 2).unwrap();
    let start = p.position.clone();
    let mut step = SemiImplicitStep::new(
        config(l0, 1e-3),
        InverseDistance,
        ExplicitViscosity::uniform(p.len(), RHO * 1e-6),
        // The source chosen at run time, boxed.
        Box::new(MixedSource::default()) as Box<dyn PressureSource + Send>,
        MinimumValue(StandardGradient),
        Pcg::ic0(SolverSettings::default()),
        SlidingWall(|_t: f64, _i: usize, _x: &SVector<f64, 2>| Vector2::new(0.1, 0.0)),
    )
    .unwrap();
    for _ in 0..50 {
        step.step(&mut p).unwrap();
    }
    for i in (0..p.len()).filter(|&i| p.kind[i].is_fixed()) {
        assert_eq!(p.position[i], start[i], "wall particle {i} moved");
    }
    let fluid: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .collect();
    let mean_u = fluid.iter().map(|&i| p.velocity[i].x).sum::<f64>() / fluid.len() as f64;
    assert!(
        mean_u > 1e-3,
        "fluid should be dragged by the sliding walls: {mean_u}"
    );
}
