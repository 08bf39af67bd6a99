//! The Taylor–Green vortex study of particle shifting (`mps_solvers::taylor_green`): Re = 100
//! in the periodic unit box to `t = 1`, at N = 32, 48 and 64 particles per side, with the
//! default particle shifting and without regularisation, through the real semi-implicit step.
//!
//! Writes `docs/taylor_green.md` (table: resolution, shifting, amplitude and energy errors at
//! `t = 1`, largest particle-free gap, empty `l0` cells, wall time; then three N = 32 variants
//! with shifting that isolate error sources: the standard divergence, no viscosity, Courant
//! number 0.1), `docs/taylor_green_decay.png` (amplitude error and largest gap against time) and
//! the particle pictures (N = 32, coloured by speed over the analytic amplitude)
//! `docs/taylor_green_particles_shifting.png` (t = 1), `..._no_shifting.png` (without shifting,
//! the last sample before the amplitude error exceeds 2 %) and `..._no_shifting_failure.png`
//! (the last state before the step fails).
//!
//! Run: `cargo run --release --features examples --example taylor_green` (a few minutes on 2 cores).

use mps_fsw::mps_solvers::taylor_green::{Sample, TaylorGreen, TaylorGreenRun};
use mps_fsw::mps_solvers::{DivergenceScheme, ParticleRegularisation, ParticleShifting, Particles};
use mps_fsw::output::{render_section, write_atomic, SectionFill, SectionImage, SectionPlane};
use mps_fsw::plot::{line_panels, Axes, Panel, Series};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::Path;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

const RESOLUTIONS: [usize; 3] = [32, 48, 64];
/// Resolution of the particle pictures.
const PICTURE_N: usize = 32;

/// One particle picture: positions in units of `L` (the section renderer draws mm, so the box is
/// scaled by 1e-3 to read `x / L`), coloured by the speed over the analytic amplitude `U F(t)`
/// on a fixed scale.
fn picture(path: &Path, title: &str, p: &Particles<2>, n: usize, amplitude: f64) -> Res<()> {
    let positions: Vec<Vector3<f64>> = p
        .position
        .iter()
        .map(|x| Vector3::new(x.x.rem_euclid(1.0), 0.0, x.y.rem_euclid(1.0)) * 1e-3)
        .collect();
    let speed: Vec<f64> = p.velocity.iter().map(|u| u.norm() / amplitude).collect();
    let img = SectionImage {
        title,
        positions: &positions,
        values: &speed,
        label: "|u| / (U F(t))",
        range: Some((0.0, 1.0)),
        velocities: None,
        arrow_every: 1,
        include: None,
        axis_labels: ["x / L", "y / L"],
        colours: Default::default(),
    };
    // Squares of 0.66 l0: even particles leave thin white seams, crowding and holes show.
    let plane = SectionPlane {
        y0: 0.0,
        half_width: 1.0,
        spacing: 0.6e-3 / n as f64,
        fill: SectionFill::Squares,
    };
    render_section(path, &img, &plane)?;
    Ok(())
}

fn describe(run: &TaylorGreenRun) -> (String, String, String) {
    let end: Sample = run.last();
    match &run.failure {
        None => (
            format!("{:+.2} %", 100.0 * end.amplitude_error),
            format!("{:+.2} %", 100.0 * end.energy_error),
            "t = 1".to_string(),
        ),
        Some((t, _)) => ("–".into(), "–".into(), format!("step failed at t = {t:.3}")),
    }
}

fn main() -> Res<()> {
    let shifting = ParticleShifting::default();
    let mut rows = String::new();
    let mut amplitude_panel = Panel {
        title: "amplitude error (%), with shifting".into(),
        series: Vec::new(),
    };
    let mut gap_panel = Panel {
        title: "largest particle-free gap (l0)".into(),
        series: Vec::new(),
    };
    let mut failures = String::new();
    for &n in &RESOLUTIONS {
        for (k, reg) in [
            ParticleRegularisation::Shifting(shifting),
            ParticleRegularisation::None,
        ]
        .into_iter()
        .enumerate()
        {
            let case = TaylorGreen::new(n, reg);
            let every = ((0.0125 / case.dt()).round() as usize).max(1);
            let name = if k == 0 { "shifting" } else { "no_shifting" };
            let mut last: Option<(f64, Particles<2>)> = None;
            let mut onset: Option<(f64, Particles<2>)> = None;
            let run = case.run_with(every, |s, p| {
                if n == PICTURE_N {
                    if s.amplitude_error.abs() < 0.02 {
                        onset = Some((s.time, p.clone()));
                    }
                    last = Some((s.time, p.clone()));
                }
            })?;
            let mut pictures = vec![(last, name.to_string(), "")];
            if k == 1 {
                pictures[0].1 = format!("{name}_failure");
                pictures[0].2 = " (last state before the step fails)";
                pictures.push((onset, name.to_string(), " (amplitude still within 2 %)"));
            }
            for (state, file, note) in pictures {
                if let Some((t, p)) = state {
                    let title = format!(
                        "Taylor-Green Re = 100, N = {n}, {}, t = {t:.3}{note}",
                        if k == 0 {
                            "particle shifting"
                        } else {
                            "no shifting"
                        }
                    );
                    picture(
                        Path::new(&format!("docs/taylor_green_particles_{file}.png")),
                        &title,
                        &p,
                        n,
                        case.analytic_amplitude(t),
                    )?;
                }
            }
            let (amp, energy, reached) = describe(&run);
            let end = run.last();
            writeln!(
                rows,
                "| {n} | {} | {} | {reached} | {amp} | {energy} | {:.3} | {:.3} | {} of {} | {:.3} | {:.1} |",
                n * n,
                if k == 0 { "on" } else { "off" },
                end.largest_gap,
                run.max_gap(),
                end.empty_cells,
                n * n,
                run.max_shift * n as f64,
                run.seconds
            )?;
            if let Some((t, e)) = &run.failure {
                writeln!(failures, "- N = {n}, no shifting, t = {t:.3}: {e}")?;
            }
            if k == 0 {
                amplitude_panel.series.push(Series {
                    label: format!("N = {n}"),
                    points: run
                        .samples
                        .iter()
                        .map(|s| (s.time, 100.0 * s.amplitude_error))
                        .collect(),
                });
            }
            gap_panel.series.push(Series {
                label: format!("N = {n}, shifting {}", if k == 0 { "on" } else { "off" }),
                points: run
                    .samples
                    .iter()
                    .map(|s| (s.time, s.largest_gap))
                    .collect(),
            });
            println!(
                "N = {n:>3}, shifting {:>3}: {reached}, amplitude {amp}, energy {energy}, gap {:.3} (worst {:.3}) l0, empty cells {}, {:.1} s",
                if k == 0 { "on" } else { "off" },
                end.largest_gap,
                run.max_gap(),
                end.empty_cells,
                run.seconds
            );
        }
    }
    line_panels(
        Path::new("docs/taylor_green_decay.png"),
        &[amplitude_panel, gap_panel],
        "t U / L",
        "",
        Axes::Linear,
    )?;
    // Variants at N = 32 with shifting: each changes one thing of the case.
    let mut variants = String::new();
    let base = TaylorGreen::new(32, ParticleRegularisation::Shifting(shifting));
    let cases = [
        ("as above", base),
        (
            "standard divergence in the pressure source",
            TaylorGreen {
                divergence: DivergenceScheme::Standard,
                ..base
            },
        ),
        (
            "no viscosity (Re = 1e12; exact amplitude 1)",
            TaylorGreen {
                reynolds: 1e12,
                ..base
            },
        ),
        (
            "Courant number 0.1",
            TaylorGreen {
                courant: 0.1,
                ..base
            },
        ),
    ];
    for (what, case) in cases {
        let every = ((0.0125 / case.dt()).round() as usize).max(1);
        let run = case.run(every)?;
        let (amp, energy, reached) = describe(&run);
        let at = |t: f64| {
            run.samples
                .iter()
                .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
                .map_or(f64::NAN, |s| 100.0 * s.amplitude_error)
        };
        writeln!(
            variants,
            "| {what} | {reached} | {:+.2} % | {amp} | {energy} | {:.3} | {:.1} |",
            at(0.1),
            run.max_gap(),
            run.seconds
        )?;
        println!(
            "N = 32 variant {what}: {reached}, amplitude at 0.1 {:+.2} %, at 1 {amp}",
            at(0.1)
        );
    }
    let md = format!(
        "{}\n## Results\n\n\
         | N | particles | shifting | reached | amplitude error at t = 1 | energy error at t = 1 | largest gap at the end (l0) | largest gap over the run (l0) | empty l0 cells at the end | largest shift (l0) | wall time (s) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n{rows}\n\
         Failures without shifting:\n\n{failures}\n\
         ## What each part costs (N = 32, shifting on)\n\n\
         | variant | reached | amplitude error at t = 0.1 | amplitude error at t = 1 | energy error at t = 1 | largest gap over the run (l0) | wall time (s) |\n\
         |---|---|---|---|---|---|---|\n{variants}\n{}",
        include_str!("taylor_green_head.md"),
        include_str!("taylor_green_tail.md")
    );
    write_atomic(Path::new("docs/taylor_green.md"), md.as_bytes())?;
    println!("wrote docs/taylor_green.md, docs/taylor_green_decay.png, docs/taylor_green_particles_*.png");
    Ok(())
}
