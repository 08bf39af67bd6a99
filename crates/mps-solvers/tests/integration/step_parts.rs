//! The composed semi-implicit step, continued: free-surface criteria, the adaptive time step,
//! rotating walls, preconditioners shared between steps and the wall forces a step records.
#![allow(clippy::needless_range_loop)]

use super::semi_implicit::{config, G, RHO};
use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use mps_solvers::linear::{Pcg, SolverSettings};
use mps_solvers::*;
use nalgebra::{SVector, Vector2};

#[test]
fn surface_detection_criteria() {
    use mps_kernels::{LatticeConstants, NeighborSearch, OperatorContext};
    let l0 = 1.0;
    let p = Particles::<2>::tank(l0, [10, 10], [10, 6], 2, 2).unwrap();
    let re = 2.1;
    let list = NeighborSearch::<2>::new(re)
        .unwrap()
        .build(&p.position)
        .unwrap();
    let c = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0).unwrap();
    let ctx = OperatorContext::new(&p.position, &list, InverseDistance, re, c).unwrap();
    let mut n = vec![0.0; p.len()];
    mps_kernels::number_density(&ctx, &mut n).unwrap();
    let mut s = Vec::new();
    let top =
        |p: &Particles<2>, i: usize| p.kind[i] == ParticleKind::Fluid && p.position[i].y == 5.0;
    let count = SurfaceDetection::default()
        .detect(&ctx, &n, &p.kind, c.neighbors, &mut s)
        .unwrap();
    assert!(count > 0);
    for i in 0..p.len() {
        if top(&p, i) {
            assert!(s[i], "top fluid particle {i} must be on the surface");
        }
        if p.kind[i] == ParticleKind::Fluid && p.position[i].y <= 3.0 {
            assert!(!s[i], "interior particle {i} is not on the surface");
        }
        if p.kind[i] == ParticleKind::Dummy {
            assert!(!s[i]);
        }
    }
    for secondary in [
        SecondaryCriterion::NeighborCount { ratio: 0.85 },
        SecondaryCriterion::Asymmetry { threshold: 0.1 },
    ] {
        let det = SurfaceDetection {
            beta: 0.97,
            secondary,
        };
        det.detect(&ctx, &n, &p.kind, c.neighbors, &mut s).unwrap();
        for i in 0..p.len() {
            if top(&p, i) {
                assert!(s[i], "{secondary:?}: top particle {i}");
            }
        }
    }
    let bad = SurfaceDetection {
        beta: 1.5,
        secondary: SecondaryCriterion::None,
    };
    assert!(bad.detect(&ctx, &n, &p.kind, c.neighbors, &mut s).is_err());
}

#[test]
fn adaptive_time_step_follows_the_cfl_limit() {
    let l0 = 0.02;
    let mut p = Particles::<2>::tank(l0, [20, 12], [6, 10], 2, 2).unwrap();
    let mut c = config(l0, 1e-3);
    c.time_step = TimeStepControl::Adaptive {
        courant: 0.2,
        dt_min: 1e-5,
        dt_max: 2e-3,
    };
    let mut step = SemiImplicitStep::new(
        c,
        InverseDistance,
        NoViscosity,
        VelocityDivergenceSource,
        MinimumValue(StandardGradient),
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-6)),
        StaticWalls,
    )
    .unwrap();
    let mut speed = 0.0;
    for _ in 0..100 {
        let r = step.step(&mut p).unwrap();
        assert!(r.dt <= 2e-3 && r.dt >= 1e-5);
        let u = f64::max(speed, G * 2e-3);
        assert!((r.dt - (0.2 * l0 / u).clamp(1e-5, 2e-3)).abs() < 1e-15);
        speed = r.max_speed;
    }
    assert!(speed > 0.1, "the column should collapse: {speed}");
}

/// Walls spinning rigidly about the box centre at `omega`, with the exact rigid motion.
struct Spin {
    centre: Vector2<f64>,
    omega: f64,
    exact: bool,
}

impl WallMotion<2> for Spin {
    fn velocity(&self, _t: f64, _i: usize, x: &SVector<f64, 2>) -> SVector<f64, 2> {
        let r = x - self.centre;
        Vector2::new(-r.y, r.x) * self.omega
    }
    fn advance(&self, t: f64, dt: f64, i: usize, x: &SVector<f64, 2>) -> SVector<f64, 2> {
        if !self.exact {
            return x + self.velocity(t, i, x) * dt;
        }
        let (s, c) = (self.omega * dt).sin_cos();
        let r = x - self.centre;
        self.centre + Vector2::new(c * r.x - s * r.y, s * r.x + c * r.y)
    }
}

#[test]
fn rotating_walls_keep_their_radius_with_an_exact_advance() {
    // omega dt = 0.05: the straight-line update grows every radius by sqrt(1 + 0.05^2) a step.
    let l0 = 0.02;
    let radii = |exact: bool| {
        let mut p = Particles::<2>::tank(l0, [8, 10], [8, 6], 2, 2).unwrap();
        let centre = Vector2::new(0.08, 0.1);
        let r0: Vec<f64> = p.position.iter().map(|x| (x - centre).norm()).collect();
        let mut step = SemiImplicitStep::new(
            config(l0, 1e-3),
            InverseDistance,
            NoViscosity,
            MixedSource::default(),
            MinimumValue(StandardGradient),
            Pcg::ic0(SolverSettings::default()),
            Spin {
                centre,
                omega: 50.0,
                exact,
            },
        )
        .unwrap();
        for _ in 0..20 {
            step.step(&mut p).unwrap();
        }
        (0..p.len())
            .filter(|&i| p.kind[i] != ParticleKind::Fluid)
            .map(|i| ((p.position[i] - centre).norm() / r0[i] - 1.0).abs())
            .fold(0.0f64, f64::max)
    };
    assert!(
        radii(true) < 1e-12,
        "exact rigid motion keeps radii: {}",
        radii(true)
    );
    let drift = radii(false);
    let expected = (1.0 + 0.05f64.powi(2)).powf(10.0) - 1.0; // 20 steps of sqrt(1 + (omega dt)^2)
    assert!(
        (drift - expected).abs() < 1e-9,
        "drift {drift} vs {expected}"
    );
}

/// Preconditioner set-ups shared by consecutive steps (`preconditioner_steps = 3`): the
/// viscous and pressure solves of a water tank with implicit viscosity keep the numbering and the
/// IC(0) factor of steps 0, 3, 6, ... (reported in the step report; the PPE while no particle
/// outside its numbering leaves the free surface), a solver used on its own sets up every time, and the state after 9
/// steps matches fresh set-ups every step to the solvers' tolerance.
#[test]
fn preconditioners_shared_between_steps_keep_the_solution() {
    let l0 = 0.025;
    let run = |steps_per_setup: usize| {
        let mut p = Particles::<2>::tank(l0, [16, 14], [16, 10], 2, 2).unwrap();
        let mut cfg = config(l0, 1e-3);
        cfg.preconditioner_steps = steps_per_setup;
        let viscous = ImplicitViscosity::uniform(p.len(), 1.0)
            .with_settings(SolverSettings::with_relative_tolerance(1e-10));
        let mut step = SemiImplicitStep::new(
            cfg,
            InverseDistance,
            viscous,
            NumberDensitySource { relaxation: 0.2 },
            MinimumValue(StandardGradient),
            Pcg::ic0(SolverSettings::with_relative_tolerance(1e-10)),
            StaticWalls,
        )
        .unwrap();
        let (mut reused, mut iterations) = (Vec::new(), Vec::new());
        for _ in 0..9 {
            let r = step.step(&mut p).unwrap();
            reused.push((
                r.viscous.preconditioner_reused,
                r.pressure.preconditioner_reused,
            ));
            iterations.push(r.viscous.iterations.iter().sum::<usize>());
        }
        (p, reused, iterations)
    };
    let (fresh, never, _) = run(1);
    assert!(never.iter().all(|&(v, p)| !v && !p), "{never:?}");
    let (shared, reused, its) = run(3);
    // Viscous: a new set-up at steps 0, 3 and 6; in between the kept one, unless the solve
    // before, on a kept set-up, took more than 1.5 times the iterations of its set-up's first
    // solve plus 2.
    let mut made = 0;
    for k in 0..9 {
        let expected =
            k % 3 != 0 && !(reused[k - 1].0 && its[k - 1] as f64 > 1.5 * its[made] as f64 + 2.0);
        assert_eq!(
            reused[k].0, expected,
            "step {k}: {reused:?}, iterations {its:?}"
        );
        if !reused[k].0 {
            made = k;
        }
    }
    assert!(
        reused.iter().filter(|r| r.0).count() >= 4,
        "{reused:?}, iterations {its:?}"
    );
    // The PPE numbers the surface particles near the unknowns' density with held rows
    // (PressureSettings::reserve_ratio), so its set-up too serves every step in between.
    let ppe = reused.iter().filter(|r| r.1).count();
    assert!(
        ppe >= 5,
        "PPE set-ups reused in {ppe} of 9 steps: {reused:?}"
    );
    assert!(reused.iter().step_by(3).all(|r| !r.1), "{reused:?}");
    // On its own, a viscous term sets up for every prediction.
    let mut p = Particles::<2>::tank(l0, [16, 14], [16, 10], 2, 2).unwrap();
    let fixed: Vec<bool> = p.kind.iter().map(|k| k.is_fixed()).collect();
    let mut alone = ImplicitViscosity::uniform(p.len(), 1.0);
    let list = mps_kernels::NeighborSearch::<2>::new(3.1 * l0)
        .unwrap()
        .build(&p.position)
        .unwrap();
    let consts =
        mps_kernels::LatticeConstants::compute::<2, _>(&InverseDistance, 3.1 * l0, l0).unwrap();
    let ctx =
        mps_kernels::OperatorContext::new(&p.position, &list, InverseDistance, 3.1 * l0, consts)
            .unwrap();
    let rho = vec![RHO; p.len()];
    for _ in 0..2 {
        let s = alone
            .predict(
                &ctx,
                &rho,
                &fixed,
                Vector2::new(0.0, -G),
                1e-3,
                &mut p.velocity,
            )
            .unwrap();
        assert!(!s.preconditioner_reused);
    }
    let (mut du, mut dp, mut u_scale, mut p_scale): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..fresh.len() {
        du = du.max((fresh.velocity[i] - shared.velocity[i]).norm());
        dp = dp.max((fresh.pressure[i] - shared.pressure[i]).abs());
        u_scale = u_scale.max(fresh.velocity[i].norm());
        p_scale = p_scale.max(fresh.pressure[i].abs());
    }
    assert!(p_scale > 0.0 && u_scale > 0.0);
    assert!(
        dp <= 1e-6 * p_scale,
        "pressure differs by {dp} of {p_scale} Pa"
    );
    assert!(
        du <= 1e-6 * u_scale,
        "velocity differs by {du} of {u_scale} m/s"
    );
}

/// The wall forces the step records over `steps` steps of a column settling in a tank, and
/// their mean over the second half (N/m), on `threads` threads.
fn recorded_column_forces(steps: usize, threads: usize) -> (Vec<Vector2<f64>>, Vector2<f64>, f64) {
    let l0 = 0.01;
    let (w, h) = (10, 12);
    let mut p = Particles::<2>::tank(l0, [w, h + 4], [w, h], 2, 2).unwrap();
    let mut step = SemiImplicitStep::builder(config(l0, 1e-3))
        .viscous(ImplicitViscosity::uniform(p.len(), RHO * 1e-6))
        .source(NumberDensitySource { relaxation: 0.2 })
        .solver(Pcg::ic0(SolverSettings::with_relative_tolerance(1e-6)))
        .build()
        .unwrap();
    assert!(step.wall_forces().is_empty(), "nothing recorded by default");
    let walls: Vec<bool> = p.kind.iter().map(|k| *k == ParticleKind::Wall).collect();
    step.record_wall_forces(Some(&walls));
    let n_fluid = p.kind.iter().filter(|k| **k == ParticleKind::Fluid).count();
    let weight = n_fluid as f64 * RHO * l0 * l0 * G;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut mean = Vector2::zeros();
    pool.install(|| {
        for k in 0..steps {
            step.step(&mut p).unwrap();
            let f = step.wall_forces();
            assert_eq!(f.len(), p.len());
            for (j, fj) in f.iter().enumerate() {
                if !walls[j] {
                    assert_eq!(*fj, Vector2::zeros(), "particle {j} is not recorded");
                }
            }
            if k >= steps / 2 {
                mean += f.iter().fold(Vector2::zeros(), |a, b| a + b) / (steps - steps / 2) as f64;
            }
        }
    });
    (step.wall_forces().to_vec(), mean, weight)
}

#[test]
fn recorded_wall_forces_hold_the_column_up_and_do_not_depend_on_the_thread_count() {
    // The pair forces of the wall particles on the fluid of a column at rest push it up and
    // not sideways (the tank is symmetric). They carry only a part of its weight: the
    // minimum-value pressure gradient's fluid-fluid pair terms are not antisymmetric, so the
    // fluid's own pairs hold most of it up (measured: 15.2 % on the walls at l0 = H / 12 over
    // 600 to 1 200 steps). The pair-based loads of a body are therefore a diagnostic of the
    // step's momentum exchange, not a measure of the traction (the stress-based loads of
    // fsw-case are).
    let (_, mean, weight) = recorded_column_forces(1200, 2);
    eprintln!(
        "wall forces on the fluid: ({:.4}, {:.4}) N/m, weight {weight:.4} N/m ({:.1} % of it on the walls)",
        mean.x,
        mean.y,
        100.0 * mean.y / weight
    );
    assert!(mean.y > 0.1 * weight && mean.y < 0.3 * weight, "{mean:?}");
    assert!(mean.x.abs() < 0.02 * mean.y, "{mean:?}");
    let (one, _, _) = recorded_column_forces(60, 1);
    let (two, _, _) = recorded_column_forces(60, 2);
    assert_eq!(one, two, "the recorded forces depend on the thread count");
}

/// A collapsing water column, where particles join and leave the free surface every step: with
/// the reserve of held rows (`PressureSettings::reserve_ratio`, the default) the PPE keeps its
/// set-up between the new ones at steps 0, 3, 6, ... (7 of the 8 steps that may: measured);
/// numbering only the unknowns, a change of the surface forces a new set-up on most of them (2
/// of 8). The pressures agree to the solver tolerance.
#[test]
fn held_surface_rows_let_the_pressure_set_up_serve_a_moving_surface() {
    let l0 = 0.02;
    let run = |reserve: Option<f64>| {
        let mut p = Particles::<2>::tank(l0, [40, 24], [14, 20], 2, 2).unwrap();
        let mut cfg = config(l0, 2e-3);
        cfg.preconditioner_steps = 3;
        cfg.pressure.reserve_ratio = reserve;
        let mut step = SemiImplicitStep::new(
            cfg,
            InverseDistance,
            NoViscosity,
            NumberDensitySource { relaxation: 0.2 },
            MinimumValue(StandardGradient),
            Pcg::ic0(SolverSettings::with_relative_tolerance(1e-10)),
            StaticWalls,
        )
        .unwrap();
        // Let the column start to fall, then count over 12 steps.
        for _ in 0..60 {
            step.step(&mut p).unwrap();
        }
        let (mut reused, mut held) = (0, 0);
        for _ in 0..12 {
            let r = step.step(&mut p).unwrap();
            reused += usize::from(r.pressure.preconditioner_reused);
            held = held.max(r.pressure.held);
        }
        (p, reused, held)
    };
    let (with, reused_with, held) = run(Some(0.9));
    let (without, reused_without, none_held) = run(None);
    assert_eq!(none_held, 0);
    assert!(held > 0, "no surface particle held");
    // 8 of the 12 steps may keep a set-up (the others are multiples of 3).
    assert!(
        reused_with >= 7,
        "set-ups reused in {reused_with} of 12 steps"
    );
    assert!(
        reused_without <= 4,
        "without the reserve {reused_without} of 12 steps reused the set-up"
    );
    let scale = without.pressure.iter().fold(0.0f64, |m, p| m.max(p.abs()));
    let worst = (0..with.len()).fold(0.0f64, |m, i| {
        m.max((with.pressure[i] - without.pressure[i]).abs())
    });
    assert!(
        scale > 0.0 && worst <= 1e-6 * scale,
        "{worst} of {scale} Pa"
    );
}
