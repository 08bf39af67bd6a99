//! Heat conduction against analytic solutions (reduced resolution; the full-resolution study
//! is `examples/thermal_validation.rs`, written to `docs/thermal.md`).

use mps_solvers::heat::analytic::{
    ContactBody, GaussianPulse, HeatLattice, SemiInfiniteSolid, TwoBodyContact,
};
use mps_solvers::heat::{HeatSettings, HeatSolver, ThermalParticles, TimeScheme};

const L0: f64 = 1e-3;

/// A1100 (paper Table 1): k = 234 W/(m K), rho c_p = 2710 * 900 J/(m^3 K).
const K_AL: f64 = 234.0;
const C_AL: f64 = 2710.0 * 900.0;

/// Semi-infinite solid at T0 for x >= 0, three layers of fixed particles (x < 0) held at Ts from
/// t = 0 ([`SemiInfiniteSolid`]: surface at x_s = -l0), run to a diffusion length
/// `2 sqrt(alpha t) = 24 l0`. The strip is 14 particles wide with adiabatic (neighbourless) sides.
/// Returns the max error over all unknown particles divided by the step `Ts - T0`.
fn semi_infinite(scheme: TimeScheme, dt_fraction: f64) -> f64 {
    let case = SemiInfiniteSolid {
        fixed_layers: 3,
        length: 80,
        width: 14,
        initial: 300.0,
        surface: 400.0,
        k: K_AL,
        rho_cp: C_AL,
    };
    let scene = case.lattice(L0).expect("lattice");
    let ctx = scene.context().expect("ctx");
    let (p, mut t) = case.particles(&scene).expect("particles");
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme)).expect("solver");
    let dt_max = solver.max_explicit_dt(&ctx).expect("dt");
    let t_end = (12.0 * L0).powi(2) / case.diffusivity();
    let steps = (t_end / (dt_fraction * dt_max)).ceil() as usize;
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        solver.step(&ctx, dt, &mut t).expect("step");
    }
    let mut worst: f64 = 0.0;
    for (i, x) in scene.positions.iter().enumerate() {
        if !solver.particles().fixed[i] {
            let exact = case.exact(x.x, t_end, L0);
            worst = worst.max((t[i] - exact).abs() / (case.surface - case.initial));
        }
    }
    println!("semi-infinite, {scheme:?}, {steps} steps: max error {worst:.4e} of the step");
    // Energy balance: everything stored came in through the fixed layer.
    let e = solver.ledger().energy;
    assert!(e.imbalance().abs() <= 1e-8 * e.change, "{e:?}");
    worst
}

#[test]
fn semi_infinite_implicit_matches_erfc() {
    let e = semi_infinite(TimeScheme::CrankNicolson, 2.0);
    assert!(e <= 0.01, "Crank-Nicolson: {e:.4e}");
    let e = semi_infinite(TimeScheme::BackwardEuler, 0.5);
    assert!(e <= 0.01, "backward Euler: {e:.4e}");
}

#[test]
fn semi_infinite_explicit_matches_erfc() {
    let e = semi_infinite(TimeScheme::ForwardEuler, 0.9);
    assert!(e <= 0.01, "forward Euler: {e:.4e}");
}

/// Gaussian pulse ([`GaussianPulse`]) from `s^2 = s0^2` to `2 s0^2`. Returns the relative L2
/// error of the excess, `||T - T_exact||_2 / ||T_exact - T0||_2` over all particles.
fn gaussian<const D: usize>(m: usize, s0: f64, scheme: TimeScheme, steps: usize) -> f64 {
    let origin = nalgebra::SVector::<f64, D>::repeat(-(m as f64) * L0);
    let scene = HeatLattice::<D>::new([2 * m + 1; D], L0, origin).expect("lattice");
    let ctx = scene.context().expect("ctx");
    let pulse = GaussianPulse {
        s0,
        amplitude: 100.0,
        background: 300.0,
    };
    let alpha = K_AL / C_AL;
    let p = ThermalParticles::uniform(scene.len(), K_AL, C_AL, 293.0).expect("particles");
    let mut t: Vec<f64> = scene
        .positions
        .iter()
        .map(|x| pulse.exact(x, 0.0, alpha))
        .collect();
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme)).expect("solver");
    let t_end = s0 * s0 / (2.0 * alpha);
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        solver.step(&ctx, dt, &mut t).expect("step");
    }
    let err = pulse.relative_l2(&scene.positions, &t, t_end, alpha);
    println!(
        "{D}-D Gaussian s0 = {} l0, {scheme:?}, nu = {:.3}: relative L2 error {err:.3e}",
        s0 / L0,
        solver.stability_number(&ctx, dt).expect("nu")
    );
    err
}

#[test]
fn gaussian_pulse_2d() {
    // Norm: relative L2 of the excess over all particles; tolerance 1 % (measured 0.65 %).
    let e = gaussian::<2>(20, 3.0 * L0, TimeScheme::ForwardEuler, 200);
    assert!(e <= 0.01, "explicit: {e:.3e}");
    let e = gaussian::<2>(20, 3.0 * L0, TimeScheme::CrankNicolson, 40);
    assert!(e <= 0.01, "Crank-Nicolson: {e:.3e}");
}

#[test]
fn gaussian_pulse_3d() {
    // Same norm; tolerance 2 % (measured 1.44 %: 3-D lattice truncation error at s0 = 3 l0).
    let e = gaussian::<3>(12, 3.0 * L0, TimeScheme::CrankNicolson, 40);
    assert!(e <= 0.02, "3-D Crank-Nicolson: {e:.3e}");
}

/// Two semi-infinite bodies in contact at x = 0 ([`TwoBodyContact`]): A1100 (x < 0, at T1) and
/// the paper's tool (x > 0, at T2). Returns (max profile error / |T1 - T2|, contact-temperature
/// error / |T1 - T2|).
fn two_material(scheme: TimeScheme, steps: usize) -> (f64, f64) {
    let case = contact_case(50, 30, 14);
    let scene = case.lattice(L0).expect("lattice");
    let ctx = scene.context().expect("ctx");
    let (p, mut t) = case.particles(&scene).expect("particles");
    // 2 sqrt(a2 t) = 6 l0, 2 sqrt(a1 t) = 13.4 l0.
    let t_end = (3.0 * L0).powi(2) / case.right.diffusivity();
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme)).expect("solver");
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        solver.step(&ctx, dt, &mut t).expect("step");
    }
    let step = case.left.temperature - case.right.temperature;
    let worst = scene
        .positions
        .iter()
        .zip(&t)
        .map(|(x, ti)| (ti - case.exact(x.x, t_end)).abs() / step)
        .fold(0.0, f64::max);
    let tc = case.contact_temperature();
    let tc_num = case.numerical_contact_temperature(&scene, &t);
    let ec = (tc_num - tc).abs() / step;
    println!("{scheme:?}: T_c analytic {tc:.3} K, numerical {tc_num:.3} K, max profile err {worst:.3e}, contact err {ec:.3e}");
    (worst, ec)
}

/// A1100 at 600 K (`left` columns) against the paper's tool at 300 K (`right` columns), their
/// properties at 300 K.
fn contact_case(left: usize, right: usize, width: usize) -> TwoBodyContact {
    use materials::ThermalProperties;
    let body = |m: &dyn ThermalProperties, columns: usize, temperature: f64| ContactBody {
        columns,
        temperature,
        k: m.conductivity(300.0),
        rho_cp: m.volumetric_heat_capacity(300.0),
    };
    TwoBodyContact {
        left: body(materials::presets::a1100().thermal(), left, 600.0),
        right: body(materials::presets::paper_tool().thermal(), right, 300.0),
        width,
    }
}

#[test]
fn two_material_contact_temperature() {
    // Contact temperature within 0.5 % of |T1 - T2| (measured 0.07 %), whole profile within
    // 2.5 % (measured 1.7 %).
    for scheme in [TimeScheme::CrankNicolson, TimeScheme::BackwardEuler] {
        let (profile, contact) = two_material(scheme, 100);
        assert!(contact <= 0.005, "{scheme:?}: contact {contact:.3e}");
        assert!(profile <= 0.025, "{scheme:?}: profile {profile:.3e}");
    }
}
