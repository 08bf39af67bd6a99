//! Viscous prediction: start-up Couette / Poiseuille (Morris, Fox & Zhu 1997) with explicit and
//! implicit viscosity, stability at large diffusion numbers, variable viscosity (factor 1e4),
//! typed errors, determinism. Reduced resolution: `l0 = H / 20`, 4-column periodic strip,
//! `r_e = 2.1 l0` (the full-resolution figures come from `examples/couette_poiseuille.rs`).

use mps_solvers::error::StepError;
use mps_solvers::linear::SolverKind;
use mps_solvers::viscous::channel::*;
use mps_solvers::viscous::*;
use nalgebra::Vector2;

pub(crate) const H: f64 = 1e-3;
pub(crate) const NU: f64 = 1e-6;
pub(crate) const RHO: f64 = 1000.0;
pub(crate) const F: f64 = 2e-4;
pub(crate) const V0: f64 = 2.5e-5;
pub(crate) const ROWS: usize = 20;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Flow {
    Poiseuille,
    Couette,
}

impl Flow {
    pub(crate) fn table(self) -> Vec<ProfileSample> {
        let text = match self {
            Flow::Poiseuille => include_str!("data/morris1997_poiseuille_startup_series.csv"),
            Flow::Couette => include_str!("data/morris1997_couette_startup_series.csv"),
        };
        parse_profile_table(text).expect("table parses")
    }
    pub(crate) fn gx(self) -> f64 {
        if self == Flow::Poiseuille {
            F
        } else {
            0.0
        }
    }
    pub(crate) fn top(self) -> f64 {
        if self == Flow::Couette {
            V0
        } else {
            0.0
        }
    }
    pub(crate) fn exact(self, y: f64, t: f64) -> f64 {
        match self {
            Flow::Poiseuille => poiseuille_startup(y, t, H, NU, F),
            Flow::Couette => couette_startup(y, t, H, NU, V0),
        }
    }
}

pub(crate) fn channel() -> PeriodicChannel {
    PeriodicChannel::new(H, ROWS, 4, 2.1).expect("channel")
}

#[test]
fn series_solutions_match_the_tables() {
    for flow in [Flow::Poiseuille, Flow::Couette] {
        for s in flow.table() {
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

/// Marches `model` through the tabulated times (steady: t = 2 H^2/nu) and returns the errors.
fn startup_errors<V: ViscousTerm<2>>(
    ch: &PeriodicChannel,
    model: &mut V,
    flow: Flow,
    dt: f64,
) -> Vec<(f64, f64)> {
    let table = flow.table();
    let mut u = ch.initial_velocity(0.0, flow.top());
    let mut t_now = 0.0;
    let mut out = Vec::new();
    for t in table_times(&table) {
        let target = if t.is_infinite() { 2.0 * H * H / NU } else { t };
        let steps = ((target - t_now) / dt).round() as usize;
        ch.advance(model, RHO, flow.gx(), dt, steps, &mut u)
            .expect("advance");
        t_now += steps as f64 * dt;
        out.push((t, ch.table_error(&u, flow.top(), &table, t)));
    }
    out
}

#[test]
fn morris_startup_explicit_and_implicit_within_two_percent() {
    let ch = channel();
    let n = ch.len();
    // Explicit: largest dt that divides the first tabulated time and keeps dt * rate <= 0.9.
    let rate = mps_solvers::timestep::lattice_viscous_rate(2, NU, ch.constants.lambda);
    let m = (0.0225 * rate / 0.9).ceil();
    let dt = 0.0225 / m;
    for flow in [Flow::Poiseuille, Flow::Couette] {
        let mut ex = ExplicitViscosity::uniform(n, RHO * NU).with_images(ch.images.clone());
        let e = startup_errors(&ch, &mut ex, flow, dt);
        let mut im = ImplicitViscosity::uniform(n, RHO * NU).with_images(ch.images.clone());
        let i = startup_errors(&ch, &mut im, flow, dt);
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
    for flow in [Flow::Poiseuille, Flow::Couette] {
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
                let steps = ((2.0 * H * H / NU / dt).ceil() as usize).max(5);
                let mut u = ch.initial_velocity(0.0, flow.top());
                let run = ch
                    .advance(&mut im, RHO, flow.gx(), dt, steps, &mut u)
                    .expect("implicit");
                let err = ch.relative_l2(&u, steady(flow));
                eprintln!(
                    "{flow:?} nu dt/l0^2 = {number:e}: implicit {solver:?} {steps} steps, {} iterations (max {} per solve), rel L2 vs steady {err:.3e}",
                    run.iterations, run.max_iterations
                );
                assert!(err <= 0.01, "{flow:?} {number} {solver:?}: {err}");
            }
            // Explicit: refused with the typed error.
            let mut ex = ExplicitViscosity::uniform(n, RHO * NU).with_images(ch.images.clone());
            let mut u = ch.initial_velocity(0.0, flow.top());
            match ch.advance(&mut ex, RHO, flow.gx(), dt, 1, &mut u) {
                Err(StepError::StabilityLimit {
                    value, max, limit, ..
                }) => {
                    assert!(value > max && limit.contains("viscous"));
                }
                other => panic!("{flow:?} {number}: explicit not refused: {other:?}"),
            }
            // Forced: blows up (NaN error or growth by 1e6 over the steady maximum) within 200 steps.
            let mut ex = ex.forced(true);
            let umax = if flow == Flow::Couette {
                V0
            } else {
                F * H * H / (8.0 * NU)
            };
            let mut blew = false;
            for _ in 0..200 {
                match ch.advance(&mut ex, RHO, flow.gx(), dt, 1, &mut u) {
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
    let steps = (2.0 * H * H / NU / dt).ceil() as usize;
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
    let eta0 = RHO * NU;
    let decades = 4.0;
    // Wall particles get the profile's extension (they enter the harmonic mean).
    let eta = ch.field(|y| eta0 * 10f64.powf(decades * y / H));
    let exact = |y: f64| variable_viscosity_poiseuille(y, H, RHO, F, eta0, decades);
    let mut prev: Option<Vec<Vector2<f64>>> = None;
    for solver in [
        SolverKind::PcgJacobi,
        SolverKind::PcgIc0,
        SolverKind::Direct,
    ] {
        let mut im = ImplicitViscosity::new(eta.clone())
            .with_images(ch.images.clone())
            .with_solver(solver);
        let mut u = ch.initial_velocity(0.0, 0.0);
        // dt = 1e3 H^2 rho / eta_min: a few steps reach the steady state.
        let run = ch
            .advance(&mut im, RHO, F, 1e3 * H * H / NU, 5, &mut u)
            .expect("implicit");
        let err = ch.relative_l2(&u, exact);
        eprintln!(
            "variable viscosity (1e4) l0=H/{rows} {solver:?}: rel L2 {err:.3e}, {} iterations",
            run.iterations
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
