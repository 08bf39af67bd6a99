//! Energy conservation, convective loss and the explicit stability limit of the heat solve.

use mps_solvers::heat::analytic::HeatLattice;
use mps_solvers::heat::{HeatError, HeatSettings, HeatSolver, ThermalParticles, TimeScheme};
use mps_solvers::linear::SolverSettings;
use nalgebra::{Vector2, Vector3};

const L0: f64 = 1e-3;

/// Deterministic pseudo-random numbers in [0, 1).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// Two-material adiabatic box (A1100 left half, paper tool right half) with a random initial
/// field, no source, no convection, nothing fixed.
fn adiabatic_box(scheme: TimeScheme, rtol: f64) -> (f64, usize) {
    let scene = HeatLattice::<2>::new([16, 12], L0, Vector2::zeros()).expect("lattice");
    let ctx = scene.context().expect("ctx");
    let n = scene.positions.len();
    let mut p = ThermalParticles::uniform(n, 234.0, 2710.0 * 900.0, 293.0).expect("particles");
    for (i, x) in scene.positions.iter().enumerate() {
        if x.x > 7.5 * L0 {
            p.set_material(i, 24.0, 2710.0 * 460.0).expect("material");
        }
    }
    let mut seed = 7;
    let mut t: Vec<f64> = (0..n).map(|_| 300.0 + 200.0 * lcg(&mut seed)).collect();
    let mut settings = HeatSettings::new(scheme);
    settings.linear = SolverSettings::with_relative_tolerance(rtol);
    let mut solver = HeatSolver::new(p, L0, settings).expect("solver");
    let dt_max = solver.max_explicit_dt(&ctx).expect("dt");
    let dt = if scheme == TimeScheme::ForwardEuler {
        0.9 * dt_max
    } else {
        5.0 * dt_max
    };
    let e0 = solver.thermal_energy::<2>(&t).expect("energy");
    let mut iters = 0;
    for _ in 0..1000 {
        let s = solver.step(&ctx, dt, &mut t).expect("step");
        iters += s.iterations;
    }
    let e1 = solver.thermal_energy::<2>(&t).expect("energy");
    let spread =
        t.iter().cloned().fold(f64::MIN, f64::max) - t.iter().cloned().fold(f64::MAX, f64::min);
    println!(
        "{scheme:?}: relative energy drift {:.3e}, final spread {spread:.3e} K, {iters} iterations",
        (e1 - e0) / e0
    );
    ((e1 - e0).abs() / e0, iters)
}

#[test]
fn adiabatic_box_conserves_energy_explicit() {
    let (drift, _) = adiabatic_box(TimeScheme::ForwardEuler, 1e-10);
    assert!(drift <= 1e-10, "explicit drift {drift:.3e}");
}

#[test]
fn adiabatic_box_conserves_energy_implicit() {
    let (drift, _) = adiabatic_box(TimeScheme::BackwardEuler, 1e-12);
    assert!(drift <= 1e-10, "backward Euler drift {drift:.3e}");
    let (drift, _) = adiabatic_box(TimeScheme::CrankNicolson, 1e-12);
    assert!(drift <= 1e-10, "Crank-Nicolson drift {drift:.3e}");
}

/// Lumped body: high conductivity, `h` on the surface (corners with two exposed faces carry
/// `2 h`), so `T - T_inf = (T0 - T_inf) exp(-h A t / (rho c V))` with `A = 4 n l0`,
/// `V = n^2 l0^2` per unit depth.
fn newton_cooling(scheme: TimeScheme) -> f64 {
    let nside = 10usize;
    let scene = HeatLattice::<2>::new([nside, nside], L0, Vector2::zeros()).expect("lattice");
    let ctx = scene.context().expect("ctx");
    let n = scene.positions.len();
    let (k, c, h, t_inf, t0) = (1.0e5, 2710.0 * 900.0, 5000.0, 293.0, 600.0);
    let mut p = ThermalParticles::uniform(n, k, c, t_inf).expect("particles");
    let last = (nside - 1) as f64 * L0;
    for (i, x) in scene.positions.iter().enumerate() {
        let faces = [
            x.x < 0.5 * L0,
            x.x > last - 0.5 * L0,
            x.y < 0.5 * L0,
            x.y > last - 0.5 * L0,
        ]
        .iter()
        .filter(|b| **b)
        .count();
        p.convection[i] = h * faces as f64;
    }
    let mut t = vec![t0; n];
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme)).expect("solver");
    let side = nside as f64 * L0;
    let tau = c * side * side / (h * 4.0 * side);
    let steps = 200;
    let dt = 1.5 * tau / steps as f64;
    let e0 = solver.thermal_energy::<2>(&t).expect("energy");
    let mut worst: f64 = 0.0;
    for s in 1..=steps {
        solver.step(&ctx, dt, &mut t).expect("step");
        let mean = t.iter().sum::<f64>() / n as f64;
        let exact = (-(s as f64) * dt / tau).exp();
        let got = (mean - t_inf) / (t0 - t_inf);
        worst = worst.max((got - exact).abs() / exact);
    }
    let e1 = solver.thermal_energy::<2>(&t).expect("energy");
    let lost = solver.ledger().energy.convection_loss;
    assert!(
        ((e0 - e1) - lost).abs() <= 1e-8 * lost,
        "ledger: stored energy fell by {} J/m, convection loss {} J/m",
        e0 - e1,
        lost
    );
    println!("{scheme:?}: Newton cooling max relative error {worst:.3e} over 1.5 tau");
    worst
}

#[test]
fn newton_cooling_matches_lumped_exponential() {
    assert!(newton_cooling(TimeScheme::BackwardEuler) <= 0.02);
    assert!(newton_cooling(TimeScheme::CrankNicolson) <= 0.02);
}

fn random_block() -> (HeatLattice<3>, Vec<f64>, HeatSolver) {
    let scene = HeatLattice::<3>::new([8, 8, 8], L0, Vector3::zeros()).expect("lattice");
    let n = scene.positions.len();
    let mut seed = 11;
    let t: Vec<f64> = (0..n).map(|_| 300.0 + 10.0 * lcg(&mut seed)).collect();
    let p = ThermalParticles::uniform(n, 234.0, 2710.0 * 900.0, 293.0).expect("particles");
    let solver =
        HeatSolver::new(p, L0, HeatSettings::new(TimeScheme::ForwardEuler)).expect("solver");
    (scene, t, solver)
}

#[test]
fn explicit_step_beyond_limit_is_refused() {
    let (scene, mut t, mut solver) = random_block();
    let ctx = scene.context().expect("ctx");
    let dt_max = solver.max_explicit_dt(&ctx).expect("dt");
    let before = t.clone();
    match solver.step(&ctx, 1.01 * dt_max, &mut t) {
        Err(HeatError::StabilityLimit {
            limit, value, max, ..
        }) => {
            assert_eq!(limit, 1.0);
            assert!((value - 1.01).abs() < 1e-12, "nu = {value}");
            assert!((max / dt_max - 1.0).abs() < 1e-12);
        }
        other => panic!("expected StabilityLimit, got {other:?}"),
    }
    assert_eq!(t, before, "a refused step must not touch the field");
    // At the limit the step is accepted and obeys the maximum principle.
    let (lo, hi) = (300.0, 310.0);
    for _ in 0..50 {
        solver
            .step(&ctx, dt_max, &mut t)
            .expect("step at the limit");
        assert!(t.iter().all(|&x| (lo..=hi).contains(&x)));
    }
    // The error message says what to do.
    let e = solver.step(&ctx, 2.0 * dt_max, &mut t).unwrap_err();
    assert!(e.to_string().contains("reduce dt"), "{e}");
}

#[test]
fn forced_explicit_step_beyond_limit_blows_up() {
    let (scene, mut t, mut solver) = random_block();
    let ctx = scene.context().expect("ctx");
    let dt_max = solver.max_explicit_dt(&ctx).expect("dt");
    solver.settings_mut().enforce_stability = false;
    let mut blew_up = false;
    for _ in 0..400 {
        match solver.step(&ctx, 3.0 * dt_max, &mut t) {
            Ok(_) => {
                if t.iter().any(|x| x.abs() > 1e12) {
                    blew_up = true;
                    break;
                }
            }
            Err(HeatError::NonFinite { .. }) => {
                blew_up = true;
                break;
            }
            Err(e) => panic!("unexpected error {e}"),
        }
    }
    assert!(blew_up, "forward Euler at 3x the limit should diverge");
}

#[test]
fn invalid_inputs_are_typed_errors() {
    let (scene, mut t, mut solver) = random_block();
    let ctx = scene.context().expect("ctx");
    assert!(matches!(
        solver.step(&ctx, -1.0, &mut t),
        Err(HeatError::InvalidParameter { name: "dt", .. })
    ));
    assert!(matches!(
        solver.step(&ctx, 1e-6, &mut t[1..].to_vec()),
        Err(HeatError::LengthMismatch { .. })
    ));
    t[5] = f64::NAN;
    assert!(matches!(
        solver.step(&ctx, 1e-6, &mut t),
        Err(HeatError::NonFinite { particle: 5 })
    ));
    t[5] = 300.0;
    solver.particles_mut().conductivity[3] = -1.0;
    assert!(matches!(
        solver.step(&ctx, 1e-6, &mut t),
        Err(HeatError::InvalidParameter {
            name: "conductivity",
            index: Some(3),
            ..
        })
    ));
    let p = ThermalParticles::uniform(4, 1.0, 1.0, 293.0).expect("particles");
    assert!(HeatSolver::new(p.clone(), 0.0, HeatSettings::default()).is_err());
    let s = HeatSettings {
        stability_limit: 3.0,
        ..HeatSettings::default()
    };
    assert!(HeatSolver::new(p, 1e-3, s).is_err());
    assert!(ThermalParticles::uniform(4, 1.0, 0.0, 293.0).is_err());
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let run = |threads: usize, scheme: TimeScheme| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let (scene, mut t, mut solver) = random_block();
            solver.settings_mut().scheme = scheme;
            solver.particles_mut().convection[0] = 50.0;
            solver.particles_mut().fixed[1] = true;
            let ctx = scene.context().expect("ctx");
            let dt = 0.5 * solver.max_explicit_dt(&ctx).expect("dt");
            let mut energy = Vec::new();
            for _ in 0..20 {
                energy.push(solver.step(&ctx, dt, &mut t).expect("step").energy);
            }
            (t, energy)
        })
    };
    for scheme in [TimeScheme::ForwardEuler, TimeScheme::BackwardEuler] {
        let (t1, e1) = run(1, scheme);
        let (t4, e4) = run(4, scheme);
        assert_eq!(
            t1, t4,
            "{scheme:?}: temperatures differ between 1 and 4 threads"
        );
        assert_eq!(
            e1, e4,
            "{scheme:?}: energy terms differ between 1 and 4 threads"
        );
    }
}

/// An implicit solve on particles that do not move keeps its matrix and preconditioner from
/// the second step on (and assembles again when a conductivity changes); the temperatures
/// agree with a solver that assembles every step to the solve's tolerance.
#[test]
fn a_static_implicit_problem_reuses_its_matrix() {
    let scene = HeatLattice::<2>::new([16, 12], L0, Vector2::zeros()).expect("lattice");
    let ctx = scene.context().expect("ctx");
    let n = scene.positions.len();
    let p = ThermalParticles::uniform(n, 234.0, 2710.0 * 900.0, 293.0).expect("particles");
    let mut seed = 11;
    let t0: Vec<f64> = (0..n).map(|_| 300.0 + 200.0 * lcg(&mut seed)).collect();
    let settings = HeatSettings::new(TimeScheme::BackwardEuler);
    let mut solver = HeatSolver::new(p.clone(), L0, settings).expect("solver");
    let dt = 5.0 * solver.max_explicit_dt(&ctx).expect("dt");
    let (mut t, mut fresh_t) = (t0.clone(), t0);
    let mut reused = Vec::new();
    for _ in 0..5 {
        reused.push(solver.step(&ctx, dt, &mut t).expect("step").matrix_reused);
        // A new solver every step assembles and sets up from scratch.
        let mut fresh = HeatSolver::new(p.clone(), L0, settings).expect("solver");
        assert!(
            !fresh
                .step(&ctx, dt, &mut fresh_t)
                .expect("step")
                .matrix_reused
        );
    }
    assert_eq!(reused, [false, true, true, true, true]);
    let diff = t
        .iter()
        .zip(&fresh_t)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(diff < 1e-6, "largest difference {diff:.3e} K");
    // A changed conductivity is a new matrix, then kept again.
    solver
        .particles_mut()
        .set_material(0, 24.0, 2710.0 * 460.0)
        .expect("material");
    assert!(!solver.step(&ctx, dt, &mut t).expect("step").matrix_reused);
    assert!(solver.step(&ctx, dt, &mut t).expect("step").matrix_reused);
    // So is another time step.
    assert!(
        !solver
            .step(&ctx, 0.5 * dt, &mut t)
            .expect("step")
            .matrix_reused
    );
}
