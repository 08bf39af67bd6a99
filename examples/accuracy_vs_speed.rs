//! Accuracy against speed: what each scheme, solver, tolerance, spacing and time step costs in
//! wall time and what it changes in the result.
//!
//! (a) Gradient and Laplacian schemes across resolutions (2-D and 3-D, lattices perturbed by
//!     0.05 l0): relative L2 error of `sin` test fields against the wall time of one evaluation.
//! (b) PPE solvers and tolerances on MPS-Basic's dam break (2-D, to t = 0.3 s): the surge front
//!     against Martin & Moyce (1952) and against the direct solve, and ms per step.
//! (c) The quick FSW scene (`scenes/quick.toml`, the first `--fsw-end` seconds, default 0.02 s):
//!     spacing (0.5 and 0.35 mm; 0.25 mm with `--fine`), time step (1, 2 and 3 x 1e-4 s) and
//!     solver tolerance (1e-6, 1e-4, 1e-3): energy-closure error `|dissipation / (omega M) - 1|`
//!     (means over the second half of the run), peak-temperature change against the reference
//!     (l0 = 0.5 mm, dt = 1e-4 s, tolerance 1e-6) and wall time.
//!
//! Writes `docs/accuracy_vs_speed.md` and `docs/accuracy_vs_speed_{operators,dam_break,fsw}.png`.
//! Run: `cargo run --release --features examples --example accuracy_vs_speed [-- --fsw-end 0.02] [--fine]`

#[path = "common/dam_break.rs"]
mod dam_break;
#[path = "common/operator_study.rs"]
mod operator_study;

use mps_fsw::fsw_case::{volume_simulation, SceneConfig};
use mps_fsw::mps_solvers::linear::{DirectCholesky, Pcg, SolverSettings};
use mps_fsw::output::write_atomic;
use mps_fsw::plot::{loglog_panels, Panel, Series};
use operator_study::{study, Op};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// (a): rows of scheme, dimension, n, particles, rel_L2, ms.
fn operators(md: &mut String) -> Res<()> {
    let eps = 0.05;
    writeln!(
        md,
        "## (a) Gradient and Laplacian schemes\n\nPerturbation 0.05 l0; error = relative L2 over the inner particles (definitions in `docs/operators.md`); time = one evaluation of the operator over all particles, 2 threads, including its per-row set-up.\n\n| scheme | dim | n | particles | rel L2 | ms |\n|---|---|---|---|---|---|"
    )?;
    let mut panels = Vec::new();
    for dim in [2usize, 3] {
        let mut series = Vec::new();
        for op in Op::ALL {
            let ns: &[usize] = if dim == 2 {
                &[20, 40, 80, 160]
            } else {
                &[10, 20, 40]
            };
            let mut points = Vec::new();
            for &n in ns {
                let r = if dim == 2 {
                    study::<2>(op, n, eps)
                } else {
                    study::<3>(op, n, eps)
                };
                writeln!(
                    md,
                    "| {} | {dim} | {n} | {} | {:.3e} | {:.2} |",
                    op.key(),
                    r.particles,
                    r.rel_l2,
                    r.ms
                )?;
                points.push((r.ms, r.rel_l2));
            }
            series.push(Series {
                label: op.key().to_string(),
                points,
            });
        }
        panels.push(Panel {
            title: format!("{dim}-D, eps = {eps} l0"),
            series,
        });
    }
    loglog_panels(
        Path::new("docs/accuracy_vs_speed_operators.png"),
        &panels,
        "wall time of one evaluation (ms)",
        "relative L2 error",
    )?;
    writeln!(md, "\n![operators](accuracy_vs_speed_operators.png)\n")?;
    Ok(())
}

/// Martin & Moyce's front `Z = x / a` at `T = t sqrt(2 g / a)` (linear interpolation).
fn martin_moyce(t: f64) -> Res<f64> {
    let text = std::fs::read_to_string("data/martin_moyce_1952_n2_2_front.csv")?;
    let table: Vec<(f64, f64)> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('T'))
        .filter_map(|l| {
            let mut f = l.split(',');
            Some((f.next()?.parse().ok()?, f.next()?.parse().ok()?))
        })
        .collect();
    let w = table
        .windows(2)
        .find(|w| w[0].0 <= t && t <= w[1].0)
        .ok_or("time outside the Martin & Moyce table")?;
    let s = (t - w[0].0) / (w[1].0 - w[0].0);
    Ok(w[0].1 + s * (w[1].1 - w[0].1))
}

/// (b): dam break per solver and tolerance.
fn dam_breaks(md: &mut String) -> Res<()> {
    let (a, g, t_end, delay): (f64, f64, f64, f64) = (0.25, 9.81, 0.3, 0.175);
    let t_scale = (2.0 * g / a).sqrt();
    // The measurement at T + 0.175 is compared with the simulation at T (the gate-removal delay
    // accepted as the experiment's time origin, `docs/dam_break.md`).
    let z_exp = martin_moyce(t_end * t_scale + delay)?;
    writeln!(
        md,
        "## (b) PPE solver and tolerance: MPS-Basic's dam break\n\nFront at t = {t_end} s (T = {:.3}); Martin & Moyce Z = {z_exp:.3} at T + {delay} (gate delay). Front = largest fluid x plus l0/2 (the wall surface lies l0/2 outside the first fluid node). 2 threads.\n\n| l0 (m) | particles | solver | tolerance | ms/step | front Z | vs Martin & Moyce | vs direct |\n|---|---|---|---|---|---|---|---|",
        t_end * t_scale
    )?;
    let mut series: Vec<Series> = Vec::new();
    for l0 in [0.0125, 0.00625] {
        let (p, direct) = dam_break::run(
            l0,
            t_end,
            DirectCholesky::new(SolverSettings::with_relative_tolerance(1e-9)),
        )?;
        let z_direct = (direct.front + 0.5 * l0) / a;
        writeln!(
            md,
            "| {l0} | {} | direct Cholesky | - | {:.2} | {z_direct:.4} | {:+.4} | 0 |",
            p.len(),
            direct.ms,
            z_direct - z_exp
        )?;
        for (name, ic0) in [("PCG-Jacobi", false), ("PCG-IC(0)", true)] {
            let mut points = Vec::new();
            for tol in [1e-2, 1e-3, 1e-4, 1e-6] {
                let s = SolverSettings::with_relative_tolerance(tol);
                let (_, r) = if ic0 {
                    dam_break::run(l0, t_end, Pcg::ic0(s))?
                } else {
                    dam_break::run(l0, t_end, Pcg::jacobi(s))?
                };
                let z = (r.front + 0.5 * l0) / a;
                writeln!(
                    md,
                    "| {l0} | {} | {name} | {tol:e} | {:.2} | {z:.4} | {:+.4} | {:+.4} |",
                    p.len(),
                    r.ms,
                    z - z_exp,
                    z - z_direct
                )?;
                points.push((r.ms, (z - z_exp).abs()));
            }
            series.push(Series {
                label: format!("{name}, l0 = {l0} m (tolerance 1e-2 .. 1e-6)"),
                points,
            });
        }
        series.push(Series {
            label: format!("direct, l0 = {l0} m"),
            points: vec![(direct.ms, (z_direct - z_exp).abs())],
        });
    }
    loglog_panels(
        Path::new("docs/accuracy_vs_speed_dam_break.png"),
        &[Panel {
            title: format!("dam break front at t = {t_end} s"),
            series,
        }],
        "ms per step",
        "|Z - Z (Martin & Moyce)|",
    )?;
    writeln!(md, "\n![dam break](accuracy_vs_speed_dam_break.png)\n")?;
    Ok(())
}

/// One quick-scene variant.
struct FswPoint {
    label: String,
    particles: usize,
    closure: f64,
    peak: f64,
    torque: f64,
    seconds: f64,
}

fn fsw_point(l0_mm: f64, dt: f64, tol: f64, end: f64) -> Res<FswPoint> {
    let path = "scenes/quick.toml";
    let mut config = SceneConfig::read(Path::new(path))?;
    config.plate.spacing_mm = l0_mm;
    config.time.dt_s = dt;
    config.time.end_s = end;
    config.physics.viscous_tolerance = tol;
    config.physics.pressure_tolerance = tol;
    let scene = config.validate(path)?;
    let mut sim = volume_simulation(&scene)?;
    let steps = (end / dt).round() as usize;
    let start = Instant::now();
    let (mut power, mut dissipation, mut torque, mut peak, mut k) = (0.0, 0.0, 0.0, 0.0f64, 0);
    for s in 0..steps {
        let r = sim.step()?;
        peak = peak.max(r.peak_temperature);
        if 2 * s >= steps {
            power += r.loads.power;
            dissipation += r.dissipation;
            torque += r.loads.torque;
            k += 1;
        }
    }
    Ok(FswPoint {
        label: format!("l0 {l0_mm} mm, dt {dt:e} s, tol {tol:e}"),
        particles: sim.particles().position.len(),
        closure: (dissipation / power - 1.0).abs(),
        peak,
        torque: torque / k.max(1) as f64,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// (c): the quick FSW scene across spacing, time step and tolerance.
fn fsw(md: &mut String, end: f64, fine: bool) -> Res<()> {
    let mut spacings = vec![0.5, 0.35];
    if fine {
        spacings.push(0.25);
    }
    let reference = fsw_point(0.5, 1e-4, 1e-6, end)?;
    eprintln!("(c) reference: {:.1} s", reference.seconds);
    let mut groups: Vec<(&str, Vec<FswPoint>)> = Vec::new();
    let mut tolerance = Vec::new();
    for tol in [1e-4, 1e-3] {
        tolerance.push(fsw_point(0.5, 1e-4, tol, end)?);
    }
    groups.push(("tolerance (l0 0.5 mm, dt 1e-4 s)", tolerance));
    let mut step = Vec::new();
    for dt in [2e-4, 3e-4] {
        step.push(fsw_point(0.5, dt, 1e-4, end)?);
    }
    groups.push(("time step (l0 0.5 mm, tolerance 1e-4)", step));
    let mut spacing = Vec::new();
    for &l0 in &spacings[1..] {
        spacing.push(fsw_point(l0, 1e-4, 1e-4, end)?);
        eprintln!("(c) l0 {l0} mm done");
    }
    groups.push(("spacing (dt 1e-4 s, tolerance 1e-4)", spacing));
    writeln!(
        md,
        "## (c) The quick FSW scene: spacing, time step, tolerance\n\n`scenes/quick.toml` to t = {end} s; closure = `|dissipation / (omega M) - 1|` from the means over the second half of the run (the start-up transient included: read differences, not levels); peak = highest particle temperature of the run; wall time of the whole run, 2 threads. Reference: l0 = 0.5 mm, dt = 1e-4 s, tolerance 1e-6.\n\n| variant | particles | closure error | peak T (K) | peak change (K) | mean torque (N m) | wall (s) |\n|---|---|---|---|---|---|---|"
    )?;
    let row = |md: &mut String, p: &FswPoint| -> Res<()> {
        writeln!(
            md,
            "| {} | {} | {:.4} | {:.1} | {:+.1} | {:.3} | {:.1} |",
            p.label,
            p.particles,
            p.closure,
            p.peak,
            p.peak - reference.peak,
            p.torque,
            p.seconds
        )?;
        Ok(())
    };
    row(md, &reference)?;
    let mut closure_series = Vec::new();
    let mut peak_series = Vec::new();
    for (name, points) in &groups {
        for p in points {
            row(md, p)?;
        }
        closure_series.push(Series {
            label: name.to_string(),
            points: points.iter().map(|p| (p.seconds, p.closure)).collect(),
        });
        peak_series.push(Series {
            label: name.to_string(),
            points: points
                .iter()
                .map(|p| (p.seconds, (p.peak - reference.peak).abs().max(1e-3)))
                .collect(),
        });
    }
    closure_series.push(Series {
        label: "reference".into(),
        points: vec![(reference.seconds, reference.closure)],
    });
    loglog_panels(
        Path::new("docs/accuracy_vs_speed_fsw.png"),
        &[
            Panel {
                title: "energy-closure error".into(),
                series: closure_series,
            },
            Panel {
                title: "|peak temperature change| (K)".into(),
                series: peak_series,
            },
        ],
        "wall time of the run (s)",
        "error",
    )?;
    writeln!(md, "\n![fsw](accuracy_vs_speed_fsw.png)\n")?;
    Ok(())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fine = args.iter().any(|a| a == "--fine");
    let end: f64 = match args.iter().position(|a| a == "--fsw-end") {
        Some(i) => args.get(i + 1).ok_or("--fsw-end needs seconds")?.parse()?,
        None => 0.02,
    };
    let mut md = String::from(
        "# Accuracy against speed\n\nGenerated by `cargo run --release --features examples --example accuracy_vs_speed` (do not edit by hand); \
         the machine's load average is printed at the end. Each chart puts an error on the y axis and \
         the wall time that bought it on the x axis: lower left is better.\n\n",
    );
    operators(&mut md)?;
    eprintln!("(a) done");
    dam_breaks(&mut md)?;
    eprintln!("(b) done");
    fsw(&mut md, end, fine)?;
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    writeln!(
        md,
        "_Load average at the end: {}._",
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    )?;
    write_atomic(Path::new("docs/accuracy_vs_speed.md"), md.as_bytes())?;
    println!("{md}");
    Ok(())
}
