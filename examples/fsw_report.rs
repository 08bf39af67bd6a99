//! The comparison of the paper's two models (issue: fsw-case, "the paper's comparison"): reads
//! the run directories of `scenes/model1_cylindrical.toml` and `scenes/model2_conical.toml`,
//! measures the flow and temperature the paper discusses, and writes `docs/fsw.md` (with
//! `examples/fsw_report_head.md` in front) and the pictures into `docs/fsw/`.
//!
//! ```sh
//! cargo run --release -- run scenes/model1_cylindrical.toml --out out/model1
//! cargo run --release -- run scenes/model2_conical.toml --out out/model2
//! cargo run --release --features examples --example fsw_report -- out/model1 out/model2
//! ```
//!
//! Measures, on the workpiece particles of the last frames (tool frame: `r` from the axis, `z`
//! along it, 0 at the shoulder face, negative into the plate; velocities relative to the
//! traversing tool origin):
//! - the meridional (r, z) flow below the shoulder, azimuthally averaged on 0.5 mm bins: the
//!   circulation `Gamma = closed integral of (u_r dr + u_z dz)` around the rectangle
//!   `R_p + 0.5 mm <= r <= R_s - 0.5 mm`, `-L + 0.5 mm <= z <= -0.5 mm` (counter-clockwise in
//!   the (r, z) plane: positive = up at the outer edge, in toward the axis under the shoulder,
//!   down along the probe), the mean `u_z` next to the probe and under the outer shoulder, and
//!   the RMS meridional speed against the RMS circumferential one;
//! - the mean temperature below the probe tip (`-L - 1 mm <= z <= -L`, `r <= 2 mm`), next to the
//!   probe and under the shoulder.

use mps_fsw::fsw_case::diagnostics::DiagnosticProbe;
use mps_fsw::fsw_case::output::{
    read_frame, render_section, SectionImage, SectionPlane, HOLE_RADIUS_OVER_L0,
};
use mps_fsw::fsw_case::{SceneConfig, ToolShape, ValidatedScene};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const MM: f64 = 1e-3;

/// A table row: label, the measure, its scale to the printed unit.
type Row = (&'static str, fn(&Measures) -> f64, f64);

/// Flow and temperature measures of one frame.
#[derive(Debug, Clone, Copy, Default)]
struct Measures {
    time: f64,
    circulation: f64,
    uz_near_probe: f64,
    uz_outer: f64,
    meridional_rms: f64,
    circumferential_rms: f64,
    t_tip: f64,
    t_probe: f64,
    t_shoulder: f64,
    max_speed: f64,
    /// Mean circumferential speed in the top layer (-0.5 mm <= z <= 0) on rings 1 mm wide
    /// centred at r = 2.5, 3.5, 4.5, 5.5 mm.
    ring_speed: [f64; 4],
    /// Highest and 99.9th-percentile temperature of the workpiece particles (K).
    t_max: f64,
    t_p999: f64,
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn measure(
    frame: &Path,
    time: f64,
    scene: &ValidatedScene,
) -> Result<Measures, Box<dyn std::error::Error>> {
    let f = read_frame(frame)?;
    let pos = f.vectors("Points").ok_or("no Points")?;
    let vel = f.vectors("velocity_m_s").ok_or("no velocity")?;
    let temp = f.array("temperature_K").ok_or("no temperature")?.1;
    let kind = f.array("kind").ok_or("no kind")?.1;
    let m = &scene.motion;
    let rot = m.orientation(time);
    let (rs, len) = (scene.tool.shoulder.radius(), -scene.tool.probe.z_range().0);
    let rp = scene.tool.probe.radius_at(0.0);
    let bin = 0.5 * MM;
    let nr = (rs / bin).ceil() as usize + 1;
    let nz = (len / bin).ceil() as usize + 1;
    let mut bins = vec![(0.0, 0.0, 0usize); nr * nz];
    let (mut uz_in, mut uz_out, mut merid, mut circ) = (vec![], vec![], vec![], vec![]);
    let (mut t_tip, mut t_probe, mut t_sh) = (vec![], vec![], vec![]);
    let mut max_speed: f64 = 0.0;
    let mut rings: [Vec<f64>; 4] = Default::default();
    let mut t_work: Vec<f64> = Vec::new();
    for i in 0..pos.len() {
        if kind[i] != 0.0 {
            continue;
        }
        max_speed = max_speed.max(vel[i].norm());
        t_work.push(temp[i]);
        let local = m.to_tool(&pos[i], time);
        let r = local.x.hypot(local.y);
        let z = local.z;
        let u = rot.inverse() * (vel[i] - Vector3::x() * m.traverse_speed);
        if r == 0.0 {
            continue;
        }
        let (ur, ut) = (
            (local.x * u.x + local.y * u.y) / r,
            (local.x * u.y - local.y * u.x) / r,
        );
        if (-0.5 * MM..=0.0).contains(&z) {
            let k = ((r / MM) - 2.0).floor();
            if (0.0..4.0).contains(&k) {
                rings[k as usize].push(ut);
            }
        }
        if (-len - MM..=-len).contains(&z) && r <= 2.0 * MM {
            t_tip.push(temp[i]);
        }
        if (-len..=0.0).contains(&z) && r <= rs {
            t_sh.push(temp[i]);
            merid.push(ur * ur + u.z * u.z);
            circ.push(ut * ut);
            if r <= scene.tool.probe.radius_at(z) + MM {
                uz_in.push(u.z);
                t_probe.push(temp[i]);
            } else {
                uz_out.push(u.z);
            }
            let (ir, iz) = ((r / bin) as usize, ((-z) / bin) as usize);
            if ir < nr && iz < nz {
                let b = &mut bins[iz * nr + ir];
                b.0 += ur;
                b.1 += u.z;
                b.2 += 1;
            }
        }
    }
    // Circulation around the rectangle on the bin grid (bin centres).
    let at = |ir: usize, iz: usize| {
        let b = bins[iz * nr + ir];
        if b.2 == 0 {
            (0.0, 0.0)
        } else {
            (b.0 / b.2 as f64, b.1 / b.2 as f64)
        }
    };
    let r0 = ((rp + 0.5 * MM) / bin).round() as usize;
    let r1 = (((rs - 0.5 * MM) / bin).round() as usize).min(nr - 1);
    let z0 = 1usize; // z = -0.75 mm (bin centre below the shoulder face)
    let z1 = ((((len - 0.5 * MM) / bin).round() as usize).min(nz - 1)).max(z0 + 1);
    let mut gamma = 0.0;
    // (r, z) plane, counter-clockwise with r to the right and z up: bottom edge (deep, z1)
    // outward, outer edge upward, top edge (under the shoulder, z0) inward, inner edge downward.
    for ir in r0..r1 {
        gamma += at(ir, z1).0 * bin;
        gamma -= at(ir, z0).0 * bin;
    }
    for iz in z0..z1 {
        // iz grows downward (z = -iz bin): dz = +bin going up
        gamma += at(r1, iz).1 * bin;
        gamma -= at(r0, iz).1 * bin;
    }
    Ok(Measures {
        time,
        circulation: gamma,
        uz_near_probe: mean(&uz_in),
        uz_outer: mean(&uz_out),
        meridional_rms: mean(&merid).sqrt(),
        circumferential_rms: mean(&circ).sqrt(),
        t_tip: mean(&t_tip),
        t_probe: mean(&t_probe),
        t_shoulder: mean(&t_sh),
        max_speed,
        ring_speed: [0, 1, 2, 3].map(|k| mean(&rings[k])),
        t_max: t_work.iter().copied().fold(f64::MIN, f64::max),
        t_p999: {
            t_work.sort_by(f64::total_cmp);
            t_work[((t_work.len() as f64 * 0.999) as usize).min(t_work.len() - 1)]
        },
    })
}

/// The run's frames `(time, path)` from its PVD index.
fn frames(dir: &Path) -> Result<Vec<(f64, PathBuf)>, Box<dyn std::error::Error>> {
    let pvd = std::fs::read_to_string(dir.join("particles.pvd"))?;
    let mut out = Vec::new();
    for line in pvd.lines().filter(|l| l.contains("<DataSet")) {
        let get = |key: &str| -> Option<String> {
            let k = format!("{key}=\"");
            let s = line.find(&k)? + k.len();
            let e = line[s..].find('"')? + s;
            Some(line[s..e].to_string())
        };
        if let (Some(t), Some(f)) = (get("timestep"), get("file")) {
            out.push((t.parse()?, dir.join(f)));
        }
    }
    Ok(out)
}

/// Column `name` of a run's `series.csv`.
fn column(dir: &Path, name: &str) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(dir.join("series.csv"))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty series")?.split(',').collect();
    let k = header
        .iter()
        .position(|h| *h == name)
        .ok_or(format!("no column {name}"))?;
    Ok(lines
        .filter_map(|l| l.split(',').nth(k).and_then(|v| v.parse().ok()))
        .collect())
}

struct Model {
    label: &'static str,
    dir: PathBuf,
    scene: ValidatedScene,
    last: Measures,
    averaged: Measures,
    summary: String,
}

fn load(
    label: &'static str,
    dir: &Path,
    scene_file: &str,
) -> Result<Model, Box<dyn std::error::Error>> {
    let scene = SceneConfig::read(Path::new(scene_file))?.validate(scene_file)?;
    let fr = frames(dir)?;
    let tail: Vec<&(f64, PathBuf)> = fr.iter().rev().take(5).collect();
    let mut all = Vec::new();
    for (t, f) in &tail {
        all.push(measure(f, *t, &scene)?);
    }
    let last = all[0];
    let avg = |g: fn(&Measures) -> f64| all.iter().map(g).sum::<f64>() / all.len() as f64;
    let averaged = Measures {
        time: avg(|m| m.time),
        circulation: avg(|m| m.circulation),
        uz_near_probe: avg(|m| m.uz_near_probe),
        uz_outer: avg(|m| m.uz_outer),
        meridional_rms: avg(|m| m.meridional_rms),
        circumferential_rms: avg(|m| m.circumferential_rms),
        t_tip: avg(|m| m.t_tip),
        t_probe: avg(|m| m.t_probe),
        t_shoulder: avg(|m| m.t_shoulder),
        max_speed: avg(|m| m.max_speed),
        ring_speed: [0, 1, 2, 3]
            .map(|k| all.iter().map(|m| m.ring_speed[k]).sum::<f64>() / all.len() as f64),
        t_max: avg(|m| m.t_max),
        t_p999: avg(|m| m.t_p999),
    };
    // The summary names the output directory, a path of the machine that ran it: left out of
    // the report, which names the command instead.
    let summary: String = std::fs::read_to_string(dir.join("summary.txt"))
        .unwrap_or_default()
        .lines()
        .filter(|l| !l.starts_with("outputs "))
        .map(|l| format!("{l}\n"))
        .collect();
    Ok(Model {
        label,
        dir: dir.to_path_buf(),
        scene,
        last,
        averaged,
        summary,
    })
}

/// The last frame of a run: positions, velocities, temperatures and kinds, at `time`.
struct FinalState {
    time: f64,
    pos: Vec<Vector3<f64>>,
    vel: Vec<Vector3<f64>>,
    temp: Vec<f64>,
    kind: Vec<f64>,
}

fn final_state(dir: &Path) -> Result<FinalState, Box<dyn std::error::Error>> {
    let (time, path) = frames(dir)?.pop().ok_or("no frame")?;
    let f = read_frame(&path)?;
    Ok(FinalState {
        time,
        pos: f.vectors("Points").ok_or("no Points")?,
        vel: f.vectors("velocity_m_s").ok_or("no velocity")?,
        temp: f.array("temperature_K").ok_or("no temperature")?.1.to_vec(),
        kind: f.array("kind").ok_or("no kind")?.1.to_vec(),
    })
}

/// Void and hole volumes (mm^3) of a final state: all of the plate's envelope, and the part
/// behind the probe, by `fsw_case::diagnostics`' own definitions.
fn continuum(
    s: &FinalState,
    scene: &ValidatedScene,
) -> Result<[f64; 4], Box<dyn std::error::Error>> {
    let probe = DiagnosticProbe::<3>::for_scene(scene)?;
    let workpiece: Vec<bool> = s.kind.iter().map(|k| *k == 0.0).collect();
    let c = probe.continuum(&s.pos, &workpiece, &scene.motion, s.time);
    let v = probe.envelope().cell_volume() * 1e9;
    Ok([
        c.voids.len() as f64 * v,
        c.holes.len() as f64 * v,
        c.voids_behind as f64 * v,
        c.holes_behind as f64 * v,
    ])
}

/// Temperature and speed sections through the tool axis of both models' last frames, on the
/// same colour scales (nearest-particle pictures: white is a true hole), into `docs/fsw/`.
fn render_sections(
    models: &[Model],
    states: &[FinalState],
) -> Result<(), Box<dyn std::error::Error>> {
    let workpiece = |s: &FinalState| -> Vec<usize> {
        (0..s.kind.len()).filter(|&i| s.kind[i] == 0.0).collect()
    };
    let ambient = models[0].scene.physics.ambient;
    let t_hi = states
        .iter()
        .flat_map(|s| workpiece(s).into_iter().map(move |i| s.temp[i]))
        .fold(ambient, f64::max);
    let u_hi = states
        .iter()
        .flat_map(|s| workpiece(s).into_iter().map(move |i| s.vel[i].norm()))
        .fold(0.0, f64::max);
    for ((m, s), tag) in models.iter().zip(states).zip(["model1", "model2"]) {
        let l0 = m.scene.plate.spacing;
        let plane = SectionPlane::lattice_layer(m.scene.motion.origin(s.time).y, l0);
        let speed: Vec<f64> = s.vel.iter().map(|u| u.norm()).collect();
        let name = m.scene.tool.probe.name();
        let title_t = format!(
            "temperature, {name}, t = {:.3} s (section through the tool axis)",
            s.time
        );
        let img = SectionImage {
            title: &title_t,
            positions: &s.pos,
            values: &s.temp,
            label: "T (K)",
            range: Some((ambient, t_hi)),
            velocities: None,
            arrow_every: 1,
            include: None,
            axis_labels: ["x along the weld (mm)", "z (mm)"],
            colours: Default::default(),
        };
        render_section(
            Path::new(&format!("docs/fsw/{tag}_temperature.png")),
            &img,
            &plane,
        )?;
        let title_u = format!(
            "speed and velocity, {name}, t = {:.3} s (section through the tool axis)",
            s.time
        );
        let img = SectionImage {
            title: &title_u,
            values: &speed,
            label: "|u| (m/s)",
            range: Some((0.0, u_hi)),
            velocities: Some(&s.vel),
            arrow_every: 2,
            ..img
        };
        render_section(
            Path::new(&format!("docs/fsw/{tag}_speed.png")),
            &img,
            &plane,
        )?;
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (d1, d2) = match args.as_slice() {
        [a, b, ..] => (PathBuf::from(a), PathBuf::from(b)),
        _ => (PathBuf::from("out/model1"), PathBuf::from("out/model2")),
    };
    let models = [
        load(
            "Model 1 (cylindrical probe)",
            &d1,
            "scenes/model1_cylindrical.toml",
        )?,
        load("Model 2 (conical probe)", &d2, "scenes/model2_conical.toml")?,
    ];
    let head = include_str!("fsw_report_head.md");
    let mut md = String::from(head);
    std::fs::create_dir_all("docs/fsw")?;
    writeln!(md, "\n## Runs\n")?;
    for m in &models {
        writeln!(md, "### {}\n\n```text\n{}```\n", m.label, m.summary)?;
    }
    writeln!(md, "## Time series\n")?;
    writeln!(
        md,
        "| quantity | {} | {} |",
        models[0].label, models[1].label
    )?;
    writeln!(md, "|---|---|---|")?;
    let tail_mean = |dir: &Path, col: &str, from: f64| -> Result<f64, Box<dyn std::error::Error>> {
        let t = column(dir, "time_s")?;
        let v = column(dir, col)?;
        let sel: Vec<f64> = t
            .iter()
            .zip(&v)
            .filter(|(t, _)| **t >= from)
            .map(|(_, v)| *v)
            .collect();
        Ok(mean(&sel))
    };
    let last = |dir: &Path, col: &str| -> Result<f64, Box<dyn std::error::Error>> {
        Ok(column(dir, col)?.last().copied().unwrap_or(f64::NAN))
    };
    let rows: [(&str, &str, bool); 10] = [
        (
            "peak temperature of any particle at the end (K)",
            "peak_temperature_K",
            false,
        ),
        (
            "mean temperature under the shoulder at the end (K)",
            "mean_temperature_under_shoulder_K",
            false,
        ),
        (
            "tool torque, mean over t >= 0.62 s (N m)",
            "tool_torque_N_m",
            true,
        ),
        (
            "omega M, mean over t >= 0.62 s (W)",
            "omega_times_torque_W",
            true,
        ),
        (
            "viscous dissipation, mean over t >= 0.62 s (W)",
            "viscous_dissipation_W",
            true,
        ),
        (
            "plastic heat, mean over t >= 0.62 s (W)",
            "plastic_heat_W",
            true,
        ),
        (
            "heat conducted into the tool, mean over t >= 0.62 s (W; the contact heat released in the tool's first layer is not in it)",
            "heat_into_tool_W",
            true,
        ),
        (
            "contact heat released in the tool's first layer, mean over t >= 0.62 s (W)",
            "tool_contact_heat_W",
            true,
        ),
        (
            "heat to air, mean over t >= 0.62 s (W)",
            "heat_to_air_W",
            true,
        ),
        (
            "traverse force on the workpiece, mean over t >= 0.62 s (N)",
            "traverse_force_N",
            true,
        ),
    ];
    for (label, col, averaged) in rows {
        let v: Vec<f64> = models
            .iter()
            .map(|m| {
                if averaged {
                    tail_mean(&m.dir, col, 0.62)
                } else {
                    last(&m.dir, col)
                }
            })
            .collect::<Result<_, _>>()?;
        writeln!(md, "| {label} | {:.1} | {:.1} |", v[0], v[1])?;
    }
    let ratio: Vec<f64> = models
        .iter()
        .map(|m| -> Result<f64, Box<dyn std::error::Error>> {
            Ok(tail_mean(&m.dir, "viscous_dissipation_W", 0.62)?
                / tail_mean(&m.dir, "omega_times_torque_W", 0.62)?)
        })
        .collect::<Result<_, _>>()?;
    writeln!(
        md,
        "| energy closure: dissipation / omega M over t >= 0.62 s | {:.3} | {:.3} |",
        ratio[0], ratio[1]
    )?;
    writeln!(md, "\nIn the FSW flow the dissipation falls {:.0} % (Model 1) and {:.0} % (Model 2) short of `omega M`, against 2.5 % in the resolved circular-Couette check. The convergence study above (\"Energy closure and resolution\") shows the cause: at `l0 = 0.5 mm` the stress-based torque, read over a shell `2 l0` thick that is as thick as the sticking layer, is too high; the closure error falls from 16 % to 6 % from `l0 = 0.5` to `0.25 mm` on the quick scene.", 100.0 * (1.0 - ratio[0]), 100.0 * (1.0 - ratio[1]))?;
    writeln!(md, "\n## The paper's findings, measured\n")?;
    writeln!(md, "Workpiece particles of the last five frames (t = {:.2} to {:.2} s), tool frame, velocities relative to the traversing tool; definitions in the header of `examples/fsw_report.rs`.\n", models[0].averaged.time - 0.02, models[0].last.time)?;
    writeln!(
        md,
        "| measure | {} | {} |",
        models[0].label, models[1].label
    )?;
    writeln!(md, "|---|---|---|")?;
    let meas: [Row; 8] = [
        (
            "meridional circulation Gamma below the shoulder (mm^2/s)",
            |m| m.circulation,
            1e6,
        ),
        (
            "mean u_z next to the probe (mm/s; < 0 = down)",
            |m| m.uz_near_probe,
            1e3,
        ),
        (
            "mean u_z under the outer shoulder (mm/s)",
            |m| m.uz_outer,
            1e3,
        ),
        (
            "RMS meridional speed below the shoulder (mm/s)",
            |m| m.meridional_rms,
            1e3,
        ),
        (
            "RMS circumferential speed below the shoulder (mm/s)",
            |m| m.circumferential_rms,
            1e3,
        ),
        ("mean temperature below the probe tip (K)", |m| m.t_tip, 1.0),
        ("mean temperature next to the probe (K)", |m| m.t_probe, 1.0),
        (
            "mean temperature below the shoulder, probe depth (K)",
            |m| m.t_shoulder,
            1.0,
        ),
    ];
    for (label, g, scale) in meas {
        writeln!(
            md,
            "| {label} | {:.2} | {:.2} |",
            g(&models[0].averaged) * scale,
            g(&models[1].averaged) * scale
        )?;
    }
    let (a, b) = (&models[0].averaged, &models[1].averaged);
    writeln!(md, "\n- **Circulating flow below the shoulder**: the meridional circulation is {:.2} mm^2/s with the cylindrical probe and {:.2} mm^2/s with the conical one (ratio {:.2}); the meridional flow is {:.1} % of the circumferential one in Model 1 and {:.1} % in Model 2. Answer: {}", a.circulation * 1e6, b.circulation * 1e6, a.circulation / b.circulation, 100.0 * a.meridional_rms / a.circumferential_rms, 100.0 * b.meridional_rms / b.circumferential_rms, if a.circulation > 1.2 * b.circulation && b.circulation > 0.0 { "both models circulate in the same sense (down along the probe, out at depth, up under the outer shoulder); the cylindrical probe's circulation is the stronger, the conical probe weakens it but does not remove it, so the paper's 'no such circulation with Model 2' is reproduced only as a weaker circulation." } else if a.circulation > 0.0 && b.circulation <= 0.0 { "a circulation with Model 1 and none with Model 2, as the paper reports." } else { "no clear difference between the models." })?;
    writeln!(md, "- **Temperature at the probe tip**: {:.1} K below the cylindrical tip, {:.1} K below the conical one ({:+.1} K). Answer: {}", a.t_tip, b.t_tip, b.t_tip - a.t_tip, if b.t_tip < a.t_tip { "yes, Model 2 is cooler at the probe tip, as the paper reports." } else { "no, Model 2 is not cooler at the probe tip." })?;
    writeln!(md, "- **How firm these two answers are**: the runs of 2026-12-17 (before the pressure solve kept its set-up across free-surface changes, f37bb7c) gave a circulation of 3.85 and 1.71 mm^2/s (ratio 2.25) and a mean traverse force of -293 and -260 N. Between those runs and these the torque, `omega M` and dissipation moved by 2.1 % at most and the tip temperatures by 0.3 K, but the circulation ratio fell from 2.25 to {:.2} and Model 1's traverse force went to {:.0} N. The circulation and the traverse force depend on solver details at `l0 = 0.5 mm`: they are not converged, and the circulation comparison is not yet a measurement of the probe shape.", a.circulation / b.circulation, tail_mean(&models[0].dir, "traverse_force_N", 0.62)?)?;
    writeln!(md, "\n## Sanity against published figures\n")?;
    writeln!(
        md,
        "| check | expected | {} | {} |",
        models[0].label, models[1].label
    )?;
    writeln!(md, "|---|---|---|---|")?;
    let omega = models[0].scene.motion.omega();
    let rim =
        models[0].scene.tool.shoulder.radius() * omega + models[0].scene.motion.traverse_speed;
    writeln!(md, "| largest workpiece speed (m/s) | below the shoulder rim speed R_s omega + v = {rim:.3} | {:.3} | {:.3} |", models[0].last.max_speed, models[1].last.max_speed)?;
    for (k, r) in [2.5, 3.5, 4.5, 5.5].iter().enumerate() {
        writeln!(md, "| circumferential speed just below the shoulder at r = {r} mm (m/s) | below r omega = {:.3} (no-slip on the shoulder face: the first layer lags) | {:.3} | {:.3} |", r * MM * omega, models[0].averaged.ring_speed[k], models[1].averaged.ring_speed[k])?;
    }
    writeln!(md, "| workpiece temperature at 0.82 s, 99.9th percentile / highest (K) | rising toward the steady 700-770 K (Arbegast-Hartley at 500 rpm, 500 mm/min); not reached in 0.82 s from room temperature; below the solidus 916 K | {:.0} / {:.0} | {:.0} / {:.0} |", models[0].last.t_p999, models[0].last.t_max, models[1].last.t_p999, models[1].last.t_max)?;
    let series_max = |m: &Model| -> Result<f64, Box<dyn std::error::Error>> {
        Ok(column(&m.dir, "peak_temperature_K")?
            .into_iter()
            .fold(f64::MIN, f64::max))
    };
    writeln!(md, "| highest temperature of any particle at any output step (K) | below the solidus 916 K | {:.0} | {:.0} |", series_max(&models[0])?, series_max(&models[1])?)?;
    writeln!(md, "\nThe single-particle temperature spikes of the earlier runs (896 K in Model 1, 929 K in Model 2, above the solidus) are gone: they came from the corrected gradient on particles with a few nearly coplanar neighbours at the shoulder rim (one such particle reached a strain rate of 3.4e5 1/s for one step), which now keep the standard gradient (`mps_kernels::gradient`, conditioning bound 100; regression test `degenerate_neighbourhoods_keep_the_standard_gradient`). The largest spike indicator (highest temperature minus the 99.9th percentile) over all outputs is {:.1} K in Model 1 and {:.1} K in Model 2 (issue bar: 50 K). What is left is of another kind. In the 2026-12-24 runs (the code of bda36c1) the largest spike of Model 1 (37.8 K at 0.73 s: 533.4 K against a 99.9th percentile of 495.5 K) is a flash particle 1.5 mm above the plate and 0.6 mm outside the shoulder's radius, with 1 workpiece and 4 tool particles within 2.1 `l0`; that of Model 2 (51.7 K at 0.64 s: 529.6 K against 478.0 K, just above the issue's bar) is a flash particle 1.55 mm above the plate and 0.76 mm outside the rim, with 2 workpiece and 2 tool particles within 2.1 `l0`. The 2026-12-17 runs had the same kind of particle (38.4 and 46.4 K). Isolated particles dragged along the shoulder's side heat up with almost nothing to conduct to.", column(&models[0].dir, "spike_indicator_K")?.into_iter().fold(f64::MIN, f64::max), column(&models[1].dir, "spike_indicator_K")?.into_iter().fold(f64::MIN, f64::max))?;
    let states = [final_state(&models[0].dir)?, final_state(&models[1].dir)?];
    writeln!(md, "\n## Continuum at the end of the runs\n")?;
    writeln!(md, "Last frame of each run (`fsw_case::diagnostics`' definitions: a void is a cell of the plate's `l0` lattice inside the initial workpiece envelope, below the local free surface and off the tool, holding no particle; a hole is a void whose centre lies farther than {HOLE_RADIUS_OVER_L0} `l0` from every particle, which a regular lattice of any orientation never leaves; `behind the probe` is the part between the axis's start and the probe's trailing edge within a shoulder radius of the weld line).\n")?;
    writeln!(
        md,
        "| measure | {} | {} |",
        models[0].label, models[1].label
    )?;
    writeln!(md, "|---|---|---|")?;
    let c = [
        continuum(&states[0], &models[0].scene)?,
        continuum(&states[1], &models[1].scene)?,
    ];
    let work =
        |m: &Model| m.scene.plate.length * m.scene.plate.width * m.scene.plate.thickness * 1e9;
    for (k, label) in [
        "void volume (mm^3)",
        "hole volume (mm^3)",
        "void volume behind the probe (mm^3)",
        "hole volume behind the probe (mm^3)",
    ]
    .iter()
    .enumerate()
    {
        writeln!(
            md,
            "| {label} | {:.2} ({:.2} % of the plate) | {:.2} ({:.2} %) |",
            c[0][k],
            100.0 * c[0][k] / work(&models[0]),
            c[1][k],
            100.0 * c[1][k] / work(&models[1])
        )?;
    }
    let spike_max = |m: &Model| -> f64 {
        column(&m.dir, "spike_indicator_K")
            .map_or(f64::NAN, |v| v.into_iter().fold(f64::MIN, f64::max))
    };
    writeln!(md, "| spike indicator (highest T - 99.9th percentile), largest over the outputs (K) | {:.1} | {:.1} |", spike_max(&models[0]), spike_max(&models[1]))?;
    render_sections(&models, &states)?;
    for (m, tag) in models.iter().zip(["model1", "model2"]) {
        let from = m.dir.join("series.png");
        if from.exists() {
            std::fs::copy(&from, format!("docs/fsw/{tag}_series.png"))?;
        }
    }
    writeln!(
        md,
        "\n## Pictures: vertical section through the tool axis along the weld at t = 0.82 s\n"
    )?;
    writeln!(
        md,
        "| Model 1 (cylindrical) | Model 2 (conical) |\n|---|---|"
    )?;
    for pic in ["temperature", "speed", "series"] {
        writeln!(
            md,
            "| ![](fsw/model1_{pic}.png) | ![](fsw/model2_{pic}.png) |"
        )?;
    }
    writeln!(md, "\nBoth sections are drawn from the last frames on one colour scale per field (temperature from the ambient to the hottest workpiece particle of either run, speed from 0 to the fastest), by nearest particle: white is a true hole, farther than 0.95 `l0` from every particle, and the tool (the shoulder above z = 6 mm and the probe) is drawn with its own particles. What the 2026-12-24 runs show (the same structures, at the same places, as the 2026-12-17 runs): the workpiece is continuous below the shoulder and around the probe, except just behind the tool. The holes (hole volume {:.2} and {:.2} mm^3, table above) sit between the probe and the shoulder's trailing rim, where material leaves the tool's trailing side: in Model 1 one pocket under the shoulder's heel (about x = 22 to 24.5 mm, 4.6 to 5.8 mm above the bottom) and a narrow gap along the probe's trailing side below it (about z = 3.3 to 4.3 mm); in Model 2 several smaller ones at the same place and one beside the probe's root on the leading side (about x = 28 mm, z = 5.3 to 5.6 mm). Behind the shoulder the top surface is ragged and raised by up to about 0.4 mm, with a detached fragment of flash above it in Model 2 (about x = 19.5 to 20.3 mm, z = 6.7 to 7.4 mm); at the shoulder's leading rim (x = 33 mm) flash climbs the shoulder's side to about z = 7 mm in both models; the flash of the summaries, {:.1} and {:.1} mm^3, is this material outside the shoulder radius. Nothing in the model pushes metal back under the heel: the tool's position is prescribed and the pressure stays on the hydrostatic scale (\"What the pressure field is\", above).", c[0][1], c[1][1], column(&models[0].dir, "flash_volume_mm3")?.last().copied().unwrap_or(f64::NAN), column(&models[1].dir, "flash_volume_mm3")?.last().copied().unwrap_or(f64::NAN))?;
    // The contact, probe, tracer and sweep studies of the quick scene (their own commands).
    md.push('\n');
    md.push_str(include_str!("fsw_report_studies.md"));
    mps_fsw::output::write_atomic(Path::new("docs/fsw.md"), md.as_bytes())?;
    println!("wrote docs/fsw.md");
    Ok(())
}
