//! Validation of the MPS heat-conduction solve (`mps_solvers::heat`) against analytic solutions,
//! at full resolution (the reduced versions are `crates/mps-solvers/tests/heat_*.rs`).
//!
//! Cases: semi-infinite solid with a fixed surface temperature (erfc), insulated end (Fourier
//! series: accuracy of the neighbourless adiabatic boundary), Gaussian pulse in 2-D and 3-D, two
//! materials in contact (A1100 and the paper's tool), Newton cooling of a lumped body, energy
//! conservation of an adiabatic box, and the explicit stability limit. Prints an error table and
//! writes `docs/thermal.md` with `docs/thermal_profiles.png` and `docs/thermal_cooling.png`.
//!
//! Run: `cargo run --release --features examples --example thermal_validation`

use mps_fsw::materials::{self, ThermalProperties};
use mps_fsw::mps_kernels::*;
use mps_fsw::mps_solvers::heat::analytic::{
    ContactBody, GaussianPulse, HeatLattice, SemiInfiniteSolid, TwoBodyContact,
};
use mps_fsw::mps_solvers::heat::{
    HeatError, HeatSettings, HeatSolver, ThermalParticles, TimeScheme,
};
use mps_fsw::mps_solvers::linear::SolverSettings;
use mps_fsw::output::write_atomic;
use mps_fsw::plot::{line_panels, Axes, Panel, Series};
use nalgebra::SVector;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

type Res<T> = std::result::Result<T, Box<dyn std::error::Error>>;
/// `(x, numerical, exact)` samples of a profile or curve.
type Profile = Vec<(f64, f64, f64)>;
/// Three scalar results and a profile.
type ThreeAndProfile = (f64, f64, f64, Profile);
const L0: f64 = 1e-3;
const K_AL: f64 = 234.0;
const C_AL: f64 = 2710.0 * 900.0;

/// One row of the error table.
struct Row {
    case: String,
    scheme: String,
    metric: String,
    value: f64,
    tolerance: String,
    note: String,
}

fn scheme_name(s: TimeScheme) -> String {
    s.name().to_string()
}

fn run<const D: usize>(
    solver: &mut HeatSolver,
    ctx: &OperatorContext<'_, D, InverseDistance>,
    t_end: f64,
    steps: usize,
    t: &mut [f64],
) -> Res<usize> {
    let dt = t_end / steps as f64;
    let mut it = 0;
    for _ in 0..steps {
        it += solver.step(ctx, dt, t)?.iterations;
    }
    Ok(it)
}

/// A1100 strip at 300 K with 3 fixed layers at 400 K: `length` columns of unknowns, `width` rows.
fn strip(length: usize, width: usize) -> SemiInfiniteSolid {
    SemiInfiniteSolid {
        fixed_layers: 3,
        length,
        width,
        initial: 300.0,
        surface: 400.0,
        k: K_AL,
        rho_cp: C_AL,
    }
}

/// Semi-infinite solid (2-D strip, 3 fixed layers, surface at x_s = -l0). Returns (max error over
/// all unknowns, max error on the centre rows, max error on the two side rows, profile of the
/// centre row at the end) as fractions of the step.
fn semi_infinite(scheme: TimeScheme, dt_fraction: f64) -> Res<ThreeAndProfile> {
    let ny = 24usize;
    let case = strip(160, ny);
    let scene = case.lattice(L0)?;
    let ctx = scene.context()?;
    let (p, mut t) = case.particles(&scene)?;
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme))?;
    let t_end = (24.0 * L0).powi(2) / case.diffusivity(); // 2 sqrt(alpha t) = 48 l0
    let steps = (t_end / (dt_fraction * solver.max_explicit_dt(&ctx)?)).ceil() as usize;
    run(&mut solver, &ctx, t_end, steps, &mut t)?;
    let (mut all, mut centre, mut side) = (0.0f64, 0.0f64, 0.0f64);
    let mut profile = Vec::new();
    let ymax = (ny - 1) as f64 * L0;
    for (i, x) in scene.positions.iter().enumerate() {
        if solver.particles().fixed[i] {
            continue;
        }
        let exact = case.exact(x.x, t_end, L0);
        let e = (t[i] - exact).abs() / (case.surface - case.initial);
        all = all.max(e);
        if (x.y - 0.5 * ymax).abs() < 1.01 * L0 {
            centre = centre.max(e);
        }
        if x.y < 0.5 * L0 || x.y > ymax - 0.5 * L0 {
            side = side.max(e);
        }
        if (x.y - 12.0 * L0).abs() < 1e-9 && x.x < 100.0 * L0 {
            profile.push((x.x / L0, t[i], exact));
        }
    }
    Ok((all, centre, side, profile))
}

/// Slab between a fixed surface (x_s = -l0) and an insulated end (no particles beyond
/// x = (n - 1/2) l0), so L = (n + 1/2) l0. Fourier series solution. Returns (max error in the
/// last r_e before the insulated end, max error elsewhere) as fractions of the step, at
/// Fourier number alpha t / L^2 = fo.
fn insulated_end(fo: f64) -> Res<(f64, f64)> {
    let nx = 40usize;
    let case = strip(nx, 24);
    let scene = case.lattice(L0)?;
    let ctx = scene.context()?;
    let (p, mut t) = case.particles(&scene)?;
    let (t0, ts, alpha) = (case.initial, case.surface, case.diffusivity());
    // Surface at x_s = -l0, insulated wall at (nx - 1/2) l0.
    let len = (nx as f64 + 0.5) * L0;
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(TimeScheme::CrankNicolson))?;
    let t_end = fo * len * len / alpha;
    run(&mut solver, &ctx, t_end, 400, &mut t)?;
    let (mut near, mut far) = (0.0f64, 0.0f64);
    for (i, x) in scene.positions.iter().enumerate() {
        if solver.particles().fixed[i] {
            continue;
        }
        let xi = x.x + L0;
        let mut theta = 0.0;
        for m in 0..200 {
            let k = (2 * m + 1) as f64 * std::f64::consts::PI / (2.0 * len);
            theta += 4.0 / ((2 * m + 1) as f64 * std::f64::consts::PI)
                * (k * xi).sin()
                * (-k * k * alpha * t_end).exp();
        }
        let exact = ts + (t0 - ts) * theta;
        let e = (t[i] - exact).abs() / (ts - t0);
        if x.x > (nx as f64 - 0.5) * L0 - 2.1 * L0 {
            near = near.max(e);
        } else {
            far = far.max(e);
        }
    }
    Ok((near, far))
}

/// Gaussian pulse from s^2 = s0^2 to 2 s0^2; relative L2 error of the excess over all particles.
fn gaussian<const D: usize>(s0_l0: f64, scheme: TimeScheme, steps: usize) -> Res<f64> {
    let m = (7.0 * s0_l0).ceil() as usize;
    let s0 = s0_l0 * L0;
    let scene = HeatLattice::<D>::new([2 * m + 1; D], L0, SVector::repeat(-(m as f64) * L0))?;
    let ctx = scene.context()?;
    let pulse = GaussianPulse {
        s0,
        amplitude: 100.0,
        background: 300.0,
    };
    let alpha = K_AL / C_AL;
    let mut t: Vec<f64> = scene
        .positions
        .iter()
        .map(|x| pulse.exact(x, 0.0, alpha))
        .collect();
    let p = ThermalParticles::uniform(scene.len(), K_AL, C_AL, 293.0)?;
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme))?;
    let t_end = s0 * s0 / (2.0 * alpha);
    run(&mut solver, &ctx, t_end, steps, &mut t)?;
    Ok(pulse.relative_l2(&scene.positions, &t, t_end, alpha))
}

/// A1100 (x < 0, 600 K) against the paper's tool (x > 0, 300 K). Returns (T_c analytic,
/// T_c numerical, max profile error / |T1 - T2|, profile along the centre row).
fn two_material(scheme: TimeScheme, steps: usize) -> Res<ThreeAndProfile> {
    let body = |m: &dyn ThermalProperties, columns: usize, temperature: f64| ContactBody {
        columns,
        temperature,
        k: m.conductivity(300.0),
        rho_cp: m.volumetric_heat_capacity(300.0),
    };
    let case = TwoBodyContact {
        left: body(materials::presets::a1100().thermal(), 100, 600.0),
        right: body(materials::presets::paper_tool().thermal(), 60, 300.0),
        width: 16,
    };
    let scene = case.lattice(L0)?;
    let ctx = scene.context()?;
    let (p, mut t) = case.particles(&scene)?;
    // 2 sqrt(a2 t) = 12 l0, 2 sqrt(a1 t) = 27 l0.
    let t_end = (6.0 * L0).powi(2) / case.right.diffusivity();
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme))?;
    run(&mut solver, &ctx, t_end, steps, &mut t)?;
    let step = case.left.temperature - case.right.temperature;
    let mut worst = 0.0f64;
    let mut profile = Vec::new();
    for (x, ti) in scene.positions.iter().zip(&t) {
        let exact = case.exact(x.x, t_end);
        worst = worst.max((ti - exact).abs() / step);
        if (x.y - 8.0 * L0).abs() < 1e-9 && x.x.abs() < 50.0 * L0 {
            profile.push((x.x / L0, *ti, exact));
        }
    }
    let tc_num = case.numerical_contact_temperature(&scene, &t);
    Ok((case.contact_temperature(), tc_num, worst, profile))
}

/// Lumped Newton cooling of a square (2-D) or cube (3-D) of side n l0, faces exposed counted
/// per particle. Returns (max relative error of the excess, curve (t/tau, numerical, exact)).
fn newton<const D: usize>(nside: usize, scheme: TimeScheme) -> Res<(f64, Profile)> {
    let scene = HeatLattice::<D>::new([nside; D], L0, SVector::zeros())?;
    let ctx = scene.context()?;
    let n = scene.positions.len();
    let (k, c, h, t_inf, t0) = (1.0e5, C_AL, 5000.0, 293.0, 600.0);
    let mut p = ThermalParticles::uniform(n, k, c, t_inf)?;
    let last = (nside - 1) as f64 * L0;
    for (i, x) in scene.positions.iter().enumerate() {
        let faces = (0..D)
            .map(|a| (x[a] < 0.5 * L0) as usize + (x[a] > last - 0.5 * L0) as usize)
            .sum::<usize>();
        p.convection[i] = h * faces as f64;
    }
    let side = nside as f64 * L0;
    let tau = c * side.powi(D as i32) / (h * 2.0 * D as f64 * side.powi(D as i32 - 1));
    let mut t = vec![t0; n];
    let mut solver = HeatSolver::new(p, L0, HeatSettings::new(scheme))?;
    let steps = 300;
    let dt = 2.0 * tau / steps as f64;
    let (mut worst, mut curve) = (0.0f64, vec![(0.0, 1.0, 1.0)]);
    for s in 1..=steps {
        solver.step(&ctx, dt, &mut t)?;
        let mean = t.iter().sum::<f64>() / n as f64;
        let exact = (-(s as f64) * dt / tau).exp();
        let got = (mean - t_inf) / (t0 - t_inf);
        worst = worst.max((got - exact).abs() / exact);
        if s % 10 == 0 {
            curve.push((s as f64 * dt / tau, got, exact));
        }
    }
    Ok((worst, curve))
}

/// Adiabatic two-material box, random field, 1000 steps: relative energy drift.
fn adiabatic_box(scheme: TimeScheme) -> Res<f64> {
    let scene = HeatLattice::<2>::new([40, 30], L0, SVector::zeros())?;
    let ctx = scene.context()?;
    let n = scene.positions.len();
    let mut p = ThermalParticles::uniform(n, K_AL, C_AL, 293.0)?;
    for (i, x) in scene.positions.iter().enumerate() {
        if x.x > 19.5 * L0 {
            p.set_material(i, 24.0, 2710.0 * 460.0)?;
        }
    }
    let mut seed = 7u64;
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            300.0 + 200.0 * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect();
    let mut settings = HeatSettings::new(scheme);
    settings.linear = SolverSettings::with_relative_tolerance(1e-12);
    let mut solver = HeatSolver::new(p, L0, settings)?;
    let dt_max = solver.max_explicit_dt(&ctx)?;
    let dt = if scheme == TimeScheme::ForwardEuler {
        0.9 * dt_max
    } else {
        5.0 * dt_max
    };
    let e0 = solver.thermal_energy::<2>(&t)?;
    for _ in 0..1000 {
        solver.step(&ctx, dt, &mut t)?;
    }
    let e1 = solver.thermal_energy::<2>(&t)?;
    Ok((e1 - e0) / e0)
}

/// Forward Euler on a random field at step number nu (limit enforcement off): growth of the
/// max deviation from the mean over 200 steps, and whether the field left the initial range.
fn explicit_at(nu: f64) -> Res<(String, bool)> {
    let scene = HeatLattice::<2>::new([30, 30], L0, SVector::zeros())?;
    let ctx = scene.context()?;
    let n = scene.positions.len();
    let p = ThermalParticles::uniform(n, K_AL, C_AL, 293.0)?;
    let mut seed = 3u64;
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            300.0 + 10.0 * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect();
    let mut settings = HeatSettings::new(TimeScheme::ForwardEuler);
    settings.enforce_stability = false;
    let mut solver = HeatSolver::new(p, L0, settings)?;
    let dt = nu * solver.max_explicit_dt(&ctx)?;
    let dev = |t: &[f64]| {
        let m = t.iter().sum::<f64>() / t.len() as f64;
        t.iter().map(|x| (x - m).abs()).fold(0.0, f64::max)
    };
    let d0 = dev(&t);
    let mut left_range = false;
    for _ in 0..200 {
        match solver.step(&ctx, dt, &mut t) {
            Ok(_) => left_range |= t.iter().any(|&x| !(300.0..=310.0).contains(&x)),
            Err(HeatError::NonFinite { .. }) => return Ok(("overflow (NaN/inf)".into(), true)),
            Err(e) => return Err(e.into()),
        }
    }
    Ok((format!("{:.3e}", dev(&t) / d0), left_range))
}

/// Escapes `|` for a Markdown table cell.
fn esc(s: &str) -> String {
    s.replace('|', "\\|")
}

fn main() -> Res<()> {
    let start = Instant::now();
    let mut rows: Vec<Row> = Vec::new();
    let mut push =
        |case: &str, scheme: String, metric: &str, value: f64, tol: &str, note: String| {
            println!("{case:<34} {scheme:<16} {metric:<38} {value:>11.3e}  (tol {tol}) {note}");
            rows.push(Row {
                case: case.into(),
                scheme,
                metric: metric.into(),
                value,
                tolerance: tol.into(),
                note,
            });
        };

    // 1. Semi-infinite solid.
    let mut erfc_profile = Vec::new();
    for (scheme, frac) in [
        (TimeScheme::ForwardEuler, 0.9),
        (TimeScheme::BackwardEuler, 1.0),
        (TimeScheme::CrankNicolson, 4.0),
    ] {
        let (all, centre, side, profile) = semi_infinite(scheme, frac)?;
        push(
            "semi-infinite, fixed surface (erfc)",
            scheme_name(scheme),
            "max |T - T_exact| / step, all",
            all,
            "1e-2",
            format!("centre rows {centre:.2e}, adiabatic side rows {side:.2e}; dt = {frac} dt_max"),
        );
        if scheme == TimeScheme::CrankNicolson {
            erfc_profile = profile;
        }
    }
    // 2. Insulated end.
    for fo in [0.1, 0.3] {
        let (near, far) = insulated_end(fo)?;
        push(
            "insulated end (Fourier series)",
            scheme_name(TimeScheme::CrankNicolson),
            &format!("max err / step near wall, Fo = {fo}"),
            near,
            "-",
            format!("elsewhere {far:.2e}"),
        );
    }
    // 3. Gaussian pulse.
    for s0 in [3.0, 6.0] {
        let e = gaussian::<2>(s0, TimeScheme::CrankNicolson, 80)?;
        push(
            "Gaussian pulse 2-D",
            scheme_name(TimeScheme::CrankNicolson),
            &format!("relative L2 of excess, s0 = {s0} l0"),
            e,
            "1e-2",
            String::new(),
        );
    }
    let e = gaussian::<2>(3.0, TimeScheme::ForwardEuler, 400)?;
    push(
        "Gaussian pulse 2-D",
        scheme_name(TimeScheme::ForwardEuler),
        "relative L2 of excess, s0 = 3 l0",
        e,
        "1e-2",
        String::new(),
    );
    for s0 in [3.0, 4.5] {
        let e = gaussian::<3>(s0, TimeScheme::CrankNicolson, 40)?;
        push(
            "Gaussian pulse 3-D",
            scheme_name(TimeScheme::CrankNicolson),
            &format!("relative L2 of excess, s0 = {s0} l0"),
            e,
            "2e-2",
            String::new(),
        );
    }
    // 4. Two materials.
    let mut contact_profile = Vec::new();
    for scheme in [TimeScheme::CrankNicolson, TimeScheme::BackwardEuler] {
        let (tc, tc_num, worst, profile) = two_material(scheme, 200)?;
        push(
            "two materials (A1100 | tool)",
            scheme_name(scheme),
            "|T_c,MPS - T_c| / |T1 - T2|",
            (tc_num - tc).abs() / 300.0,
            "5e-3",
            format!("T_c = {tc:.2} K analytic, {tc_num:.2} K MPS; profile max err {worst:.2e}"),
        );
        if scheme == TimeScheme::CrankNicolson {
            contact_profile = profile;
        }
    }
    // 5. Newton cooling.
    let (e2, curve) = newton::<2>(20, TimeScheme::CrankNicolson)?;
    push(
        "Newton cooling 2-D (20 x 20)",
        scheme_name(TimeScheme::CrankNicolson),
        "max rel. err of mean excess, 2 tau",
        e2,
        "2e-2",
        String::new(),
    );
    let (e3, _) = newton::<3>(10, TimeScheme::BackwardEuler)?;
    push(
        "Newton cooling 3-D (10^3)",
        scheme_name(TimeScheme::BackwardEuler),
        "max rel. err of mean excess, 2 tau",
        e3,
        "2e-2",
        "first-order time error, dt = tau/150".into(),
    );
    // 6. Adiabatic box.
    for scheme in [
        TimeScheme::ForwardEuler,
        TimeScheme::BackwardEuler,
        TimeScheme::CrankNicolson,
    ] {
        let d = adiabatic_box(scheme)?;
        push(
            "adiabatic box, 1000 steps",
            scheme_name(scheme),
            "relative energy drift",
            d.abs(),
            "1e-10",
            if scheme == TimeScheme::ForwardEuler {
                "dt = 0.9 dt_max".into()
            } else {
                "dt = 5 dt_max, PCG rtol 1e-12".into()
            },
        );
    }
    // 7. Explicit limit.
    let mut stability = Vec::new();
    for nu in [0.5, 1.0, 1.5, 1.9, 2.5] {
        let (growth, left) = explicit_at(nu)?;
        println!(
            "explicit at nu = {nu}: deviation growth over 200 steps {growth}, left range {left}"
        );
        stability.push((nu, growth, left));
    }
    let elapsed = start.elapsed().as_secs_f64();

    // Figures.
    std::fs::create_dir_all("docs")?;
    let pick = |v: &[(f64, f64, f64)], num: bool| -> Vec<(f64, f64)> {
        v.iter()
            .map(|&(x, a, b)| (x, if num { a } else { b }))
            .collect()
    };
    let series = |label: &str, points: Vec<(f64, f64)>| Series {
        label: label.into(),
        points,
    };
    line_panels(
        Path::new("docs/thermal_profiles.png"),
        &[
            Panel {
                title: "semi-infinite solid, 2 sqrt(alpha t) = 48 l0".into(),
                series: vec![
                    series("MPS (Crank-Nicolson)", pick(&erfc_profile, true)),
                    series("erfc", pick(&erfc_profile, false)),
                ],
            },
            Panel {
                title: "A1100 | tool contact".into(),
                series: vec![
                    series("MPS (Crank-Nicolson)", pick(&contact_profile, true)),
                    series("analytic", pick(&contact_profile, false)),
                ],
            },
        ],
        "x / l0",
        "T (K)",
        Axes::Linear,
    )?;
    line_panels(
        Path::new("docs/thermal_cooling.png"),
        &[Panel {
            title: "Newton cooling, 20 x 20 body".into(),
            series: vec![
                series("MPS (Crank-Nicolson)", pick(&curve, true)),
                series("exp(-t / tau)", pick(&curve, false)),
            ],
        }],
        "t / tau",
        "(T - T_inf) / (T0 - T_inf)",
        Axes::Linear,
    )?;

    // Page.
    let mut md = String::new();
    writeln!(md, "# Thermal validation\n")?;
    writeln!(
        md,
        "Generated by `cargo run --release --features examples --example thermal_validation` (this page and the two \
         figures; {elapsed:.0} s). Solver: `mps_solvers::heat` (harmonic-mean conductivity through \
         `VariableCoefficientLaplacian`, `r_e = 2.1 l0`, inverse-distance weight, `l0 = 1 mm`, \
         square/cubic lattices). Reduced-resolution versions with the same tolerances are the \
         tests `crates/mps-solvers/tests/integration/heat_analytic.rs` and `heat_conservation.rs` \
         (`cargo test -p mps-solvers --release --test integration heat_`).\n"
    )?;
    writeln!(md, "## Error table\n")?;
    writeln!(md, "| case | scheme | metric | value | tolerance | notes |")?;
    writeln!(md, "|---|---|---|---|---|---|")?;
    for r in &rows {
        writeln!(
            md,
            "| {} | {} | {} | {:.3e} | {} | {} |",
            esc(&r.case),
            esc(&r.scheme),
            esc(&r.metric),
            r.value,
            r.tolerance,
            esc(&r.note)
        )?;
    }
    writeln!(md, "\n![profiles](thermal_profiles.png)\n")?;
    writeln!(md, "![cooling](thermal_cooling.png)\n")?;
    writeln!(md, "## Explicit stability limit\n")?;
    writeln!(
        md,
        "Forward Euler on a 30 x 30 block with a random 300-310 K field, limit enforcement \
         switched off, 200 steps at step number `nu = dt max_i (S_i + g_i)/C_i`:\n"
    )?;
    writeln!(
        md,
        "| nu | growth of max deviation from the mean | left [300, 310] K |"
    )?;
    writeln!(md, "|---|---|---|")?;
    for (nu, g, l) in &stability {
        writeln!(md, "| {nu} | {g} | {l} |")?;
    }
    md.push_str(DISCUSSION);
    write_atomic(Path::new("docs/thermal.md"), md.as_bytes())?;
    println!("wrote docs/thermal.md, docs/thermal_profiles.png, docs/thermal_cooling.png ({elapsed:.1} s)");
    Ok(())
}

const DISCUSSION: &str = r#"
`nu <= 1` is the default limit (`HeatSettings::stability_limit`): every coefficient of the
forward-Euler update is then non-negative, so the new temperature is a convex combination of old
temperatures, the ambient and the source (discrete maximum principle: no new extrema). The same
`nu <= 1` (more precisely `dt max_i (2 S_i + g_i)/C_i <= 2`) is the Gershgorin sufficient bound
for L2 stability, so the limit is safe on any particle distribution. The true threshold of a given
distribution is `dt lambda_max = 2`, with `lambda_max` the largest eigenvalue of
`C^-1 (L + G)`, somewhere between `nu = 1` and `nu = 2`: on the full 2-D lattice with
`r_e = 2.1 l0` the table shows growth already at `nu = 1.5` (per-step amplification about
1.017, i.e. the threshold is just below 1.5), and between 1 and that threshold the shortest
wavelengths decay with a sign flip every step. A step with `nu > limit` is refused with
`HeatError::StabilityLimit { limit, value, max, hint }` (`max` is the largest admissible `dt`).
On a full lattice `nu = 2 D alpha dt / lambda`: with `r_e = 2.1 l0` and the inverse-distance
weight (`lambda = 1.39 l0^2` in 2-D, `1.70 l0^2` in 3-D) that is `2.88 alpha dt / l0^2` in 2-D
and `3.53 alpha dt / l0^2` in 3-D. With A1100 and the paper's `dt = 1e-4 s`, `l0 = 0.5 mm`
(`alpha dt / l0^2 = 0.038`) that is `nu` of about 0.11 (2-D) and 0.14 (3-D), so the explicit
path is usable there with a wide margin (convective particles add `h dt / (l0 rho c_p)`, about
4e-6, negligible); the tool (`alpha = 1.9e-5 m^2/s`) is five times further from
the limit.

## How to read the cases

- **Fixed temperature.** Fixed particles are unknown-free: they enter only the right-hand side
  through their couplings. Three layers (more than `r_e`) are used so that the first unknown rows
  have full support. The effective surface of such a layer is at its innermost particle row
  (`x_s = -l0` for layers at `x < 0`); measured against `x_s = -l0/2` the error is about 4 times
  larger.
- **Adiabatic boundaries.** No particles, no flux: the neighbourless boundary conserves energy
  exactly (adiabatic box rows). Its *consistency* is first order: a boundary row sees only part
  of the stencil, so `sum_j a_ij (T_j - T_i)` is about `f d2T/dx^2` with `f < 1` along the wall
  and carries a spurious normal term. In the erfc strip the two side rows are such walls (the
  field there should be the same as in the centre): compare "adiabatic side rows" with "centre
  rows" in the notes. The insulated-end case measures it normal to the wall against the exact
  Fourier series of a slab with `dT/dx = 0` at `x = (n - 1/2) l0`: the error in the last `r_e`
  before the wall is the figure to quote for the adiabatic condition.
- **Two materials.** The analytic contact temperature of two semi-infinite bodies is
  `T_c = (e1 T1 + e2 T2)/(e1 + e2)`, `e = sqrt(k rho c_p)` (A1100: `e = 23 890`, tool:
  `e = 5 470 W s^0.5/(m^2 K)`). The MPS value is read from the two particle rows next to the
  interface as `(k1 T_l + k2 T_r)/(k1 + k2)` (flux continuity over two half spacings). The
  harmonic mean is exactly the series resistance of the two half spacings for nearest neighbours;
  longer pairs that straddle the interface are only approximately right, which is where the
  profile error sits.
- **Gaussian pulse.** Norm: `||T - T_exact||_2 / ||T_exact - T0||_2` over all particles, the pulse
  spreading from `s^2 = s0^2` to `2 s0^2`. The error is the lattice truncation error of the MPS
  Laplacian (second order on a regular lattice: halving `l0/s0` divides it by about 4).
- **Newton cooling.** `h` on surface particles becomes the volumetric sink `h (T - T_inf)/l0`;
  particles with several exposed faces carry `h` times their number of faces, so the discrete
  surface equals the geometric one (`A = 2 D (n l0)^(D-1)`). With `k = 1e5 W/(m K)` the Biot
  number is below 1e-3 and the mean excess must follow `exp(-h A t / (rho c V))`.
- **Energy.** Conduction terms cancel in pairs (`a_ij = a_ji` bitwise), so forward Euler conserves
  energy to rounding. The implicit schemes solve for the increment `dT`, so the conservation error
  is the solver residual relative to the change per step, not to the stored energy; with PCG
  `rtol = 1e-12` it stays far below `1e-10` over 1000 steps. `HeatStats::energy` and
  `HeatSolver::ledger` report source, convective loss, inflow through fixed particles and the
  change of stored energy per step and cumulatively; they balance up to the solver residual.

## Coupled use (issue 4, item 3)

`cargo run --release --features examples --example coupled_shear_heating` runs the per-step loop of the FSW case on a
2 mm A1100 layer sheared between plates at 293 K (top plate 0.314 m/s, `l0 = 0.1 mm`,
`dt = 1e-4 s`): temperature and strain rate -> `PlasticViscosity` -> implicit viscous solve
(harmonic-mean `eta`, plate velocities on the right-hand side) -> `Q = beta 3 eta epsdot^2` ->
backward-Euler heat step. It reaches a steady state with a peak of about 336 K and a mid-layer
viscosity of about 3.0e5 Pa s, where the dissipated power equals the heat conducted into the
plates (`-fixed_inflow / dt`) to better than 1e-4 (the example fails beyond 3 %). Because the heat
step is conservative, that balance is the statement that the field has become steady, not an
independent accuracy check.
"#;
