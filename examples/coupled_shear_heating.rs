//! Coupled viscous/thermal example (issue 4, item 3): an A1100 layer sheared between two plates,
//! viscosity from `materials::PlasticViscosity` (Sellars-Tegart) at the local `(T, epsdot)`,
//! temperature raised by its own dissipation `Q = beta 3 eta epsdot^2` (= `beta sigma epsdot`
//! where the viscosity is not regularised) and conducted into the plates.
//!
//! The per-step loop is the one the FSW case uses:
//! temperature and strain rate -> viscosity -> implicit viscous solve -> heat source -> heat step.
//!
//! Set-up (2-D): plates of three particle layers below and above the layer, held at
//! `T_w = 293 K`; the bottom plate at rest, the top one moving at `U` along x. The flow is
//! unidirectional (`u = u_x(y)`), so particles are kept in place (simple shear only translates
//! them along x, and the x-ends are neighbourless, adiabatic ends). The implicit viscous step is
//! `(rho/dt) u* - <div(eta grad u*)> = (rho/dt) u^n` with the harmonic-mean variable-coefficient
//! Laplacian, plate velocities moved to the right-hand side (docs/theory.md).
//!
//! Steady-state check: the dissipated heat per unit time `P_diss = V sum_i Q_i` equals the heat
//! conducted into the plates, `-fixed_inflow / dt` of the heat step (within 3 %).
//!
//! Run: `cargo run --release --features examples --example coupled_shear_heating`

use mps_fsw::materials::{presets, HeatGeneration, ThermalProperties, ViscosityModel};
use mps_fsw::mps_kernels::*;
use mps_fsw::mps_solvers::heat::{HeatSettings, HeatSolver, ThermalParticles, TimeScheme};
use mps_fsw::mps_solvers::linear::SolverKind;
use mps_fsw::mps_solvers::linear::SolverSettings;
use mps_fsw::mps_solvers::viscous::{ImplicitViscosity, ViscousTerm};
use nalgebra::{Matrix2, Vector2};

/// Outcome of a run: steady-state ratio of dissipation to conducted heat, peak temperature (K).
pub struct Outcome {
    /// `P_diss / P_out` at the last step.
    pub ratio: f64,
    /// Peak temperature (K).
    pub t_max: f64,
}

type Res<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn main() -> Res<()> {
    let out = run(30, 20, true)?;
    let ok = (out.ratio - 1.0).abs() <= 0.03;
    println!(
        "steady state: dissipation / conducted out = {:.4} ({}within 3 %), peak T = {:.2} K",
        out.ratio,
        if ok { "" } else { "NOT " },
        out.t_max
    );
    if ok {
        Ok(())
    } else {
        Err("energy balance not reached within 3 %".into())
    }
}

/// Runs the sheared layer with `nx` columns and `nfluid` fluid rows (plus three plate rows on
/// each side) for four thermal diffusion times; prints a table when `report`.
pub fn run(nx: usize, nfluid: usize, report: bool) -> Res<Outcome> {
    let l0 = 1.0e-4; // m
    let nplate = 3usize;
    let ny = nfluid + 2 * nplate;
    let re = 2.1 * l0;
    let pos = regular_lattice::<2>([nx, ny], l0, Vector2::new(0.0, -(nplate as f64) * l0))?;
    let list = NeighborSearch::<2>::new(re)?.build(&pos)?;
    let consts = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0)?;
    let ctx = OperatorContext::new(&pos, &list, InverseDistance, re, consts)?;
    let n = pos.len();
    let h = nfluid as f64 * l0; // gap between the plate surfaces (innermost plate rows)
    let y_top = (nfluid as f64 - 0.5) * l0;
    let is_bottom = |i: usize| pos[i].y < -0.5 * l0;
    let is_top = |i: usize| pos[i].y > y_top;
    let is_plate = |i: usize| is_bottom(i) || is_top(i);

    let al = presets::a1100();
    let visc = al.plastic_viscosity();
    let heat_gen = HeatGeneration::default();
    let rho = al.thermal().density(293.0);
    let (k, c) = (
        al.thermal().conductivity(293.0),
        al.thermal().volumetric_heat_capacity(293.0),
    );
    let (u_wall, t_wall, dt) = (0.314, 293.0, 1.0e-4); // m/s (r omega at 6 mm), K, s (paper)

    // Fields.
    let mut u: Vec<Vector2<f64>> = (0..n)
        .map(|i| Vector2::new(if is_top(i) { u_wall } else { 0.0 }, 0.0))
        .collect();
    let mut temperature = vec![t_wall; n];
    let mut particles = ThermalParticles::uniform(n, k, c, t_wall)?;
    for i in 0..n {
        particles.fixed[i] = is_plate(i);
    }
    let mut heat = HeatSolver::new(particles, l0, HeatSettings::new(TimeScheme::BackwardEuler))?;
    let fixed: Vec<bool> = (0..n).map(is_plate).collect();
    let rho_field = vec![rho; n];
    let mut viscous = ImplicitViscosity::new(vec![0.0; n])
        .with_solver(SolverKind::PcgIc0)
        .with_settings(SolverSettings::with_relative_tolerance(1e-10));
    let mut grad = vec![Matrix2::zeros(); n];
    let mut epsdot = vec![0.0; n];
    let mut eta = vec![0.0; n];
    let vol = l0 * l0;
    let tau_th = h * h / (k / c);
    let steps = (4.0 * tau_th / dt).ceil() as usize;
    if report {
        println!(
        "A1100 layer {} mm thick, U = {u_wall} m/s, plates at {t_wall} K, dt = {dt} s, {steps} steps (4 H^2/alpha)",
        h * 1e3
    );
        println!(
            "{:>8} {:>10} {:>12} {:>12} {:>12} {:>9}",
            "t (s)", "T_max (K)", "eta_mid", "P_diss W/m", "P_out W/m", "ratio"
        );
    }
    let mut ratio = f64::NAN;
    for s in 1..=steps {
        // 1. strain rate and viscosity from the current velocity and temperature.
        velocity_gradient(&ctx, &CorrectedGradient, &u, &mut grad)?;
        equivalent_strain_rates(&grad, &mut epsdot)?;
        for i in 0..n {
            eta[i] = visc.eta(epsdot[i], temperature[i]);
        }
        // Plates carry the viscosity of the adjacent fluid: the harmonic mean across the wall
        // then uses the fluid value (a wall with its own huge or zero viscosity would over- or
        // under-couple).
        for i in 0..n {
            if is_plate(i) {
                let row = if is_bottom(i) {
                    nplate
                } else {
                    nplate + nfluid - 1
                };
                eta[i] = eta[row * nx + i % nx];
            }
        }
        // 2. implicit viscous step (docs/theory.md), plate velocities as Dirichlet data.
        viscous.set_viscosity(&eta);
        viscous.predict(&ctx, &rho_field, &fixed, Vector2::zeros(), dt, &mut u)?;
        // 3. heat source from the new velocity field.
        velocity_gradient(&ctx, &CorrectedGradient, &u, &mut grad)?;
        equivalent_strain_rates(&grad, &mut epsdot)?;
        let mut p_diss = 0.0;
        {
            let q = &mut heat.particles_mut().source;
            for i in 0..n {
                q[i] = if is_plate(i) {
                    0.0
                } else {
                    heat_gen.rate_from_viscosity(eta[i], epsdot[i])
                };
                p_diss += q[i] * vol;
            }
        }
        // 4. heat step.
        let stats = heat.step(&ctx, dt, &mut temperature)?;
        let p_out = -stats.energy.fixed_inflow / dt;
        ratio = p_diss / p_out;
        if report && (s % (steps / 10).max(1) == 0 || s == steps) {
            let tmax = temperature.iter().cloned().fold(f64::MIN, f64::max);
            let mid = (nplate + nfluid / 2) * nx + nx / 2;
            println!(
                "{:>8.4} {:>10.2} {:>12.3e} {:>12.4e} {:>12.4e} {:>9.4}",
                s as f64 * dt,
                tmax,
                eta[mid],
                p_diss,
                p_out,
                ratio
            );
        }
    }
    let t_max = temperature.iter().cloned().fold(f64::MIN, f64::max);
    Ok(Outcome { ratio, t_max })
}
