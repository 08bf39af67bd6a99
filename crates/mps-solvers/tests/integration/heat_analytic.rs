//! Heat conduction against analytic solutions (reduced resolution; the full-resolution study
//! is `examples/thermal_validation.rs`, written to `docs/thermal.md`).

use crate::heat_support::{erf, erfc, Scene};
use mps_solvers::heat::{HeatSettings, HeatSolver, ThermalParticles, TimeScheme};
use nalgebra::Vector2;

const L0: f64 = 1e-3;

/// A1100 (paper Table 1): k = 234 W/(m K), rho c_p = 2710 * 900 J/(m^3 K).
const K_AL: f64 = 234.0;
const C_AL: f64 = 2710.0 * 900.0;

/// Semi-infinite solid at T0 for x >= 0, three layers of fixed particles (x < 0) held at Ts from
/// t = 0. The surface of a fixed layer lies at its innermost particles, x_s = -l0, so
/// `T = T0 + (Ts - T0) erfc((x - x_s) / (2 sqrt(alpha t)))`, run to a diffusion length
/// `2 sqrt(alpha t) = 24 l0`. The strip is 14 particles wide with adiabatic (neighbourless) sides.
/// Returns the max error over all unknown particles divided by the step `Ts - T0`.
fn semi_infinite(scheme: TimeScheme, dt_fraction: f64) -> f64 {
    let (nf, nx, ny) = (3usize, 80usize, 14usize);
    let scene = Scene::<2>::lattice([nf + nx, ny], L0, Vector2::new(-(nf as f64) * L0, 0.0));
    let ctx = scene.ctx();
    let (t0, ts) = (300.0, 400.0);
    let mut p = ThermalParticles::uniform(scene.pos.len(), K_AL, C_AL, 293.0).expect("particles");
    let mut t = vec![t0; scene.pos.len()];
    for (i, x) in scene.pos.iter().enumerate() {
        if x.x < -0.5 * L0 {
            p.fixed[i] = true;
            t[i] = ts;
        }
    }
    let alpha = K_AL / C_AL;
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme)).expect("solver");
    let dt_max = solver.max_explicit_dt(&ctx).expect("dt");
    let t_end = (12.0 * L0).powi(2) / alpha;
    let steps = (t_end / (dt_fraction * dt_max)).ceil() as usize;
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        solver.step(&ctx, dt, &mut t).expect("step");
    }
    let xs = -L0;
    let mut worst: f64 = 0.0;
    for (i, x) in scene.pos.iter().enumerate() {
        if !solver.particles().fixed[i] {
            let exact = t0 + (ts - t0) * erfc((x.x - xs) / (2.0 * (alpha * t_end).sqrt()));
            worst = worst.max((t[i] - exact).abs() / (ts - t0));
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

/// Gaussian pulse `T = T0 + A (s0^2/s^2)^(D/2) exp(-r^2 / (2 s^2))`, `s^2 = s0^2 + 2 alpha t`,
/// from `s^2 = s0^2` to `2 s0^2`. Returns the relative L2 error of the excess,
/// `||T - T_exact||_2 / ||T_exact - T0||_2` over all particles.
fn gaussian<const D: usize>(m: usize, s0: f64, scheme: TimeScheme, steps: usize) -> f64 {
    let origin = nalgebra::SVector::<f64, D>::repeat(-(m as f64) * L0);
    let scene = Scene::<D>::lattice([2 * m + 1; D], L0, origin);
    let ctx = scene.ctx();
    let n = scene.pos.len();
    let (t0, amp) = (300.0, 100.0);
    let alpha = K_AL / C_AL;
    let p = ThermalParticles::uniform(n, K_AL, C_AL, 293.0).expect("particles");
    let exact = |x: &nalgebra::SVector<f64, D>, s2: f64| {
        t0 + amp * (s0 * s0 / s2).powf(D as f64 / 2.0) * (-x.norm_squared() / (2.0 * s2)).exp()
    };
    let mut t: Vec<f64> = scene.pos.iter().map(|x| exact(x, s0 * s0)).collect();
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme)).expect("solver");
    let t_end = s0 * s0 / (2.0 * alpha);
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        solver.step(&ctx, dt, &mut t).expect("step");
    }
    let s2 = s0 * s0 + 2.0 * alpha * t_end;
    let (mut num, mut den) = (0.0, 0.0);
    for (x, ti) in scene.pos.iter().zip(&t) {
        let e = exact(x, s2);
        num += (ti - e).powi(2);
        den += (e - t0).powi(2);
    }
    let err = (num / den).sqrt();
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

/// Two semi-infinite bodies in contact at x = 0: A1100 (x < 0, at T1) and the paper's tool
/// (x > 0, at T2). Returns (max profile error / |T1 - T2|, contact-temperature error / |T1 - T2|).
fn two_material(scheme: TimeScheme, steps: usize) -> (f64, f64) {
    let al = materials::presets::a1100();
    let tool = materials::presets::paper_tool();
    use materials::ThermalProperties;
    let (k1, c1) = (
        al.thermal().conductivity(300.0),
        al.thermal().volumetric_heat_capacity(300.0),
    );
    let (k2, c2) = (
        tool.thermal().conductivity(300.0),
        tool.thermal().volumetric_heat_capacity(300.0),
    );
    let (n1, n2, ny) = (50usize, 30usize, 14usize);
    let scene = Scene::<2>::lattice(
        [n1 + n2, ny],
        L0,
        Vector2::new(-(n1 as f64 - 0.5) * L0, 0.0),
    );
    let ctx = scene.ctx();
    let n = scene.pos.len();
    let (t1, t2) = (600.0, 300.0);
    let mut p = ThermalParticles::uniform(n, k1, c1, 293.0).expect("particles");
    let mut t = vec![t1; n];
    for (i, x) in scene.pos.iter().enumerate() {
        if x.x > 0.0 {
            p.set_material(i, k2, c2).expect("material");
            t[i] = t2;
        }
    }
    let (a1, a2) = (k1 / c1, k2 / c2);
    let (e1, e2) = ((k1 * c1).sqrt(), (k2 * c2).sqrt());
    let tc = (e1 * t1 + e2 * t2) / (e1 + e2);
    let t_end = (3.0 * L0).powi(2) / a2; // 2 sqrt(a2 t) = 6 l0, 2 sqrt(a1 t) = 13.4 l0
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme)).expect("solver");
    let dt = t_end / steps as f64;
    for _ in 0..steps {
        solver.step(&ctx, dt, &mut t).expect("step");
    }
    let mut worst: f64 = 0.0;
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for (x, ti) in scene.pos.iter().zip(&t) {
        let exact = if x.x < 0.0 {
            tc + (t1 - tc) * erf(-x.x / (2.0 * (a1 * t_end).sqrt()))
        } else {
            tc + (t2 - tc) * erf(x.x / (2.0 * (a2 * t_end).sqrt()))
        };
        worst = worst.max((ti - exact).abs() / (t1 - t2));
        if (x.x + 0.5 * L0).abs() < 1e-9 {
            left.push(*ti);
        }
        if (x.x - 0.5 * L0).abs() < 1e-9 {
            right.push(*ti);
        }
    }
    let tl = left.iter().sum::<f64>() / left.len() as f64;
    let tr = right.iter().sum::<f64>() / right.len() as f64;
    // Flux continuity over two half spacings: T_c = (k1 T_l + k2 T_r) / (k1 + k2).
    let tc_num = (k1 * tl + k2 * tr) / (k1 + k2);
    let ec = (tc_num - tc).abs() / (t1 - t2);
    println!("{scheme:?}: T_c analytic {tc:.3} K, numerical {tc_num:.3} K, max profile err {worst:.3e}, contact err {ec:.3e}");
    (worst, ec)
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
