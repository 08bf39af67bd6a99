//! Validation of the pressure part and the composed semi-implicit step at reduced resolution:
//! hydrostatic column (2-D), dam break against Martin & Moyce (1952) (2-D), typed errors.
#![allow(clippy::needless_range_loop)]

use crate::common::plain_step;
use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use mps_solvers::linear::{Pcg, SolverSettings};
use mps_solvers::water_column::*;
use mps_solvers::*;
use nalgebra::{SVector, Vector2};

pub(crate) use mps_solvers::water_column::{GRAVITY as G, WATER_DENSITY as RHO};

/// The MPS-Basic settings ([`mps_basic_config`]) in 2-D at spacing `l0` (m) and step `dt` (s).
pub(crate) fn config(l0: f64, dt: f64) -> StepConfig<2> {
    mps_basic_config(l0, dt)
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
    let mut step = mps_basic_step(
        config(l0, dt),
        p.len(),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-6)),
    )
    .unwrap();
    let (pb, hh) = settled_bottom_pressure(&mut step, &mut p, l0, 3000).unwrap();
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

#[test]
fn dam_break_front_2d_coarse() {
    // a = 0.25 m column of 20 x 40 particles, tank 4.4 a wide.
    let n_a = 20;
    let a = 0.25;
    let l0 = a / n_a as f64;
    let mut p = Particles::<2>::tank(l0, [88, 60], [n_a, 2 * n_a], 2, 2).unwrap();
    let mut step = mps_basic_step(
        config(l0, mps_basic_dt(l0)),
        p.len(),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-3)),
    )
    .unwrap();
    let t_scale = (2.0 * G / a).sqrt();
    let mut history = FrontHistory::new();
    history.push(0.0, surge_front(&p, l0, a));
    while step.time() * t_scale < 2.6 {
        let r = step.step(&mut p).unwrap();
        history.push(r.time * t_scale, surge_front(&p, l0, a));
    }
    // Against Martin & Moyce (1952) to T = 2.51, with the gate-removal delay of the experiment.
    for &(t, z) in &MARTIN_MOYCE[1..11] {
        let e = history.at(t - GATE_DELAY) - z;
        eprintln!("T = {t:.2}: Z = {z:.2}, MPS {:.3} ({e:+.3})", z + e);
    }
    let worst = history.worst_error(GATE_DELAY, 2.51);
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
