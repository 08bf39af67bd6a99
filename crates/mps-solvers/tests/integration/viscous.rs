//! Viscous prediction: start-up Couette / Poiseuille (Morris, Fox & Zhu 1997) with explicit and
//! implicit viscosity, stability at large diffusion numbers, variable viscosity (factor 1e4),
//! typed errors, determinism. Reduced resolution: `l0 = H / 20`, 4-column periodic strip,
//! `r_e = 2.1 l0` (the full-resolution figures come from `examples/couette_poiseuille.rs`).

use mps_solvers::error::StepError;
use mps_solvers::linear::SolverKind;
use mps_solvers::viscous::channel::*;
use mps_solvers::viscous::morris::{startup_dt, variable_viscosity_poiseuille_run, STEADY_TIME};
use mps_solvers::viscous::*;
use nalgebra::Vector2;

pub(crate) use mps_solvers::viscous::morris::{
    MorrisFlow as Flow, BODY_ACCELERATION as F, HEIGHT as H, NU, PLATE_SPEED as V0, RHO,
};
pub(crate) const ROWS: usize = 20;

pub(crate) fn channel() -> PeriodicChannel {
    PeriodicChannel::new(H, ROWS, 4, 2.1).expect("channel")
}

#[test]
fn series_solutions_match_the_tables() {
    for flow in Flow::BOTH {
        for s in flow.table().expect("table parses") {
            let u = flow.exact(s.y, s.t);
            assert!(
                (u - s.u).abs() <= 1e-12 + 1e-6 * 2.5e-5,
                "{flow:?} t={} y={}: {u} vs {}",
                s.t,
                s.y,
                s.u
            );
        }
    }
}

#[test]
fn morris_startup_explicit_and_implicit_within_two_percent() {
    let ch = channel();
    let n = ch.len();
    // Explicit: largest dt that divides the first tabulated time and keeps dt * rate <= 0.9.
    let dt = startup_dt(&ch);
    for flow in Flow::BOTH {
        let mut ex = ExplicitViscosity::uniform(n, RHO * NU).with_images(ch.images.clone());
        let e = flow.startup(&ch, &mut ex, dt).expect("explicit").errors;
        let mut im = ImplicitViscosity::uniform(n, RHO * NU).with_images(ch.images.clone());
        let i = flow.startup(&ch, &mut im, dt).expect("implicit").errors;
        for ((t, ee), (_, ei)) in e.iter().zip(&i) {
            eprintln!("{flow:?} l0=H/{ROWS} dt={dt:.3e} t={t}: rel L2 explicit {ee:.3e}, implicit {ei:.3e}");
            assert!(*ee <= 0.02, "{flow:?} explicit t={t}: {ee}");
            assert!(*ei <= 0.02, "{flow:?} implicit t={t}: {ei}");
        }
    }
}

fn steady(flow: Flow) -> impl Fn(f64) -> f64 {
    move |y| flow.exact(y, f64::INFINITY)
}

#[test]
fn implicit_reaches_steady_state_at_any_diffusion_number_explicit_is_refused_or_blows_up() {
    let ch = channel();
    let n = ch.len();
    for flow in Flow::BOTH {
        for number in [1.0, 1e2, 1e4, 1e6] {
            let dt = number * ch.l0 * ch.l0 / NU;
            // Implicit: march to 2 H^2/nu (at least 5 steps).
            for solver in [
                SolverKind::PcgJacobi,
                SolverKind::PcgIc0,
                SolverKind::Direct,
            ] {
                let mut im = ImplicitViscosity::uniform(n, RHO * NU)
                    .with_images(ch.images.clone())
                    .with_solver(solver);
                let run = flow.steady(&ch, &mut im, dt).expect("implicit");
                let err = run.error;
                eprintln!(
                    "{flow:?} nu dt/l0^2 = {number:e}: implicit {solver:?} {} steps, {} iterations (max {} per solve), rel L2 vs steady {err:.3e}",
                    run.summary.steps, run.summary.iterations, run.summary.max_iterations
                );
                assert!(err <= 0.01, "{flow:?} {number} {solver:?}: {err}");
            }
            // Explicit: refused with the typed error.
            let mut ex = ExplicitViscosity::uniform(n, RHO * NU).with_images(ch.images.clone());
            let mut u = ch.initial_velocity(0.0, flow.top_speed());
            match ch.advance(&mut ex, RHO, flow.body_acceleration(), dt, 1, &mut u) {
                Err(StepError::StabilityLimit {
                    value, max, limit, ..
                }) => {
                    assert!(value > max && limit.contains("viscous"));
                }
                other => panic!("{flow:?} {number}: explicit not refused: {other:?}"),
            }
            // Forced: blows up (NaN error or growth by 1e6 over the steady maximum) within 200 steps.
            let mut ex = ex.forced(true);
            let umax = flow.steady_max_speed();
            let mut blew = false;
            for _ in 0..200 {
                match ch.advance(&mut ex, RHO, flow.body_acceleration(), dt, 1, &mut u) {
                    Err(StepError::NonFinite { .. }) => {
                        blew = true;
                        break;
                    }
                    Err(e) => panic!("unexpected {e}"),
                    Ok(_) if ch.max_fluid_speed(&u) > 1e6 * umax => {
                        blew = true;
                        break;
                    }
                    Ok(_) => {}
                }
            }
            assert!(blew, "{flow:?} {number}: forced explicit did not blow up");
        }
    }
}

#[test]
fn explicit_below_its_limit_is_stable() {
    let ch = channel();
    let rate = mps_solvers::timestep::lattice_viscous_rate(2, NU, ch.constants.lambda);
    let dt = 0.95 / rate;
    let mut ex = ExplicitViscosity::uniform(ch.len(), RHO * NU).with_images(ch.images.clone());
    let mut u = ch.initial_velocity(0.0, V0);
    let steps = (STEADY_TIME / dt).ceil() as usize;
    let run = ch
        .advance(&mut ex, RHO, 0.0, dt, steps, &mut u)
        .expect("explicit within limit");
    assert!(run.viscous_number <= 0.95 + 1e-12);
    let err = ch.relative_l2(&u, steady(Flow::Couette));
    assert!(err <= 0.01, "{err}");
}

#[test]
fn variable_viscosity_poiseuille_factor_1e4() {
    // The harmonic mean is second-order accurate in the viscosity ratio between neighbours:
    // at l0 = H/20 neighbours differ by 10^0.2 (relative L2 3.5 %), at H/40 by 10^0.1.
    let rows = 40;
    let ch = PeriodicChannel::new(H, rows, 4, 2.1).expect("channel");
    let mut prev: Option<Vec<Vector2<f64>>> = None;
    for solver in [
        SolverKind::PcgJacobi,
        SolverKind::PcgIc0,
        SolverKind::Direct,
    ] {
        let run = variable_viscosity_poiseuille_run(&ch, 4.0, solver).expect("implicit");
        let (u, err) = (run.velocity, run.error);
        eprintln!(
            "variable viscosity (1e4) l0=H/{rows} {solver:?}: rel L2 {err:.3e}, {} iterations",
            run.summary.iterations
        );
        assert!(err <= 0.02, "{solver:?}: {err}");
        if let Some(p) = &prev {
            let d = ch.relative_l2(&u, |y| interpolate(&ch.profile(p, 0.0, 0.0), y));
            assert!(d <= 1e-6, "solvers disagree: {d}");
        }
        prev = Some(u);
    }
}

#[test]
fn fixed_particles_untouched_and_no_viscosity_is_gravity_only() {
    let ch = channel();
    let ctx = ch.context().expect("ctx");
    let n = ch.len();
    let rho = vec![RHO; n];
    let g = Vector2::new(1.0, -9.81);
    let u0 = ch.initial_velocity(0.3, 0.7);
    let mut u = u0.clone();
    NoViscosity
        .predict(&ctx, &rho, &ch.fixed, g, 1e-3, &mut u)
        .expect("none");
    for i in 0..n {
        let expect = if ch.fixed[i] { u0[i] } else { u0[i] + g * 1e-3 };
        assert_eq!(u[i], expect);
    }
    let mut im = ImplicitViscosity::uniform(n, 1.0).with_images(ch.images.clone());
    let mut u = u0.clone();
    im.predict(&ctx, &rho, &ch.fixed, g, 1.0, &mut u)
        .expect("implicit");
    for i in (0..n).filter(|&i| ch.fixed[i]) {
        assert_eq!(u[i], u0[i]);
    }
    // Images carry their source's value.
    for (im_i, src) in ch.images.pairs() {
        if !ch.fixed[im_i] {
            assert_eq!(u[im_i], u[src]);
        }
    }
}

#[test]
fn typed_errors_on_bad_input() {
    let ch = channel();
    let ctx = ch.context().expect("ctx");
    let n = ch.len();
    let rho = vec![RHO; n];
    let mut u = ch.initial_velocity(0.0, 0.0);
    let mut im = ImplicitViscosity::uniform(n - 1, 1.0);
    assert!(matches!(
        im.predict(&ctx, &rho, &ch.fixed, Vector2::zeros(), 1.0, &mut u),
        Err(StepError::LengthMismatch { .. })
    ));
    let mut im = ImplicitViscosity::uniform(n, 1.0);
    assert!(matches!(
        im.predict(&ctx, &rho[1..], &ch.fixed, Vector2::zeros(), 1.0, &mut u),
        Err(StepError::LengthMismatch { .. })
    ));
    assert!(matches!(
        im.predict(&ctx, &rho, &ch.fixed, Vector2::zeros(), -1.0, &mut u),
        Err(StepError::InvalidInput { .. })
    ));
    let mut bad = vec![1.0; n];
    bad[3] = f64::NAN;
    let mut im = ImplicitViscosity::new(bad);
    assert!(matches!(
        im.predict(&ctx, &rho, &ch.fixed, Vector2::zeros(), 1.0, &mut u),
        Err(StepError::InvalidInput { index: 3, .. })
    ));
    u[ch.column[2]].x = f64::NAN;
    let mut ex = ExplicitViscosity::uniform(n, 1e-9);
    assert!(matches!(
        ex.predict(&ctx, &rho, &ch.fixed, Vector2::zeros(), 1e-6, &mut u),
        Err(StepError::NonFinite { .. })
    ));
    // All particles prescribed: nothing to solve, nothing changes.
    let all_fixed = vec![true; n];
    let mut u = ch.initial_velocity(0.1, 0.2);
    let before = u.clone();
    let mut im = ImplicitViscosity::uniform(n, 1.0);
    let s = im
        .predict(&ctx, &rho, &all_fixed, Vector2::new(1.0, 0.0), 1.0, &mut u)
        .expect("all fixed");
    assert_eq!(s.unknowns, 0);
    assert_eq!(u, before);
    // Zero viscosity: implicit reduces to u* = u + dt g.
    let mut im = ImplicitViscosity::uniform(n, 0.0).with_images(ch.images.clone());
    let mut u = ch.initial_velocity(0.0, 0.0);
    im.predict(&ctx, &rho, &ch.fixed, Vector2::new(1.0, 0.0), 0.5, &mut u)
        .expect("inviscid");
    assert!((u[ch.column[3]].x - 0.5).abs() < 1e-12);
    assert!(PeriodicImages::new(4, &[(0, 0)]).is_err());
    assert!(PeriodicImages::new(4, &[(0, 1), (1, 2)]).is_err());
    assert!(PeriodicImages::new(4, &[(0, 9)]).is_err());
    assert!(PeriodicImages::new(4, &[(0, 1), (0, 2)]).is_err());
    assert!(PeriodicImages::new(4, &[(0, 1), (2, 1)]).is_ok());
}

#[test]
fn deterministic_across_thread_counts() {
    let ch = channel();
    let eta = ch.field(|y| 1e-3 * 10f64.powf(2.0 * y / H));
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut im = ImplicitViscosity::new(eta.clone()).with_images(ch.images.clone());
            let mut u = ch.initial_velocity(0.0, V0);
            ch.advance(&mut im, RHO, F, 1e-2, 3, &mut u).expect("run");
            let mut ex = ExplicitViscosity::new(eta.clone()).with_images(ch.images.clone());
            ch.advance(&mut ex, RHO, F, 1e-6, 3, &mut u).expect("run");
            u
        })
    };
    assert_eq!(run(1), run(2));
}
