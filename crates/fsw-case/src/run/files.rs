//! The files of a run besides the series: VTU frames, the last state's pictures, the series
//! plot and the process description.

use super::*;

/// One VTU frame of the current state, indexed in the PVD file (the frame first: the index
/// lists only complete frames).
pub(super) fn write_frame<const D: usize>(
    sim: &FswSimulation<D>,
    labels: &Labels,
    out_dir: &Path,
    pvd: &mut PvdIndex,
) -> Result<(), OutputError> {
    let name = format!("frame_{:06}.vtu", sim.steps());
    write_vtu(sim, labels, &out_dir.join(&name))?;
    pvd.push(sim.time(), &name)
}

/// The current state as a VTU file at `path`.
pub(super) fn write_vtu<const D: usize>(
    sim: &FswSimulation<D>,
    labels: &Labels,
    path: &Path,
) -> Result<(), OutputError> {
    let p = sim.particles();
    ParticleFrame::new(&p.position)
        .vector("velocity_m_s", &p.velocity)?
        .scalar("pressure_Pa", &p.pressure)?
        .scalar("temperature_K", sim.temperature())?
        .scalar("viscosity_Pa_s", sim.viscosity())?
        .scalar("strain_rate_1_s", sim.strain_rate())?
        .label("kind", &labels.kind)?
        .label("joint_side", &labels.side)?
        .write(path)
}

/// Temperature and speed pictures of the last state: the vertical section `y = y_axis` through
/// the tool axis (3-D, one lattice layer) or the whole plane (plan view, `y` drawn upward).
pub(super) fn write_pictures<const D: usize>(
    sim: &FswSimulation<D>,
    scene: &ValidatedScene,
    out_dir: &Path,
) -> Result<(), OutputError> {
    let p = sim.particles();
    let l0 = sim.spacing();
    let plan = D == 2;
    // Pictures draw (x, z): the plan view's y goes to z.
    let to_picture = |v: Vector3<f64>| {
        if plan {
            Vector3::new(v.x, 0.0, v.y)
        } else {
            v
        }
    };
    let pos: Vec<Vector3<f64>> = p.position.iter().map(|x| to_picture(lift(x))).collect();
    let vel: Vec<Vector3<f64>> = p.velocity.iter().map(|u| to_picture(lift(u))).collect();
    let speed: Vec<f64> = p.velocity.iter().map(|u| u.norm()).collect();
    let plane = if plan {
        SectionPlane {
            y0: 0.0,
            half_width: 1.0,
            spacing: l0,
            fill: SectionFill::NearestParticle,
        }
    } else {
        SectionPlane::lattice_layer(sim.motion().origin(sim.time()).y, l0)
    };
    let labels = if plan {
        ["x along the weld (mm)", "y across the joint (mm)"]
    } else {
        ["x along the weld (mm)", "z (mm)"]
    };
    let view = if plan {
        "plan view"
    } else {
        "section through the tool axis"
    };
    let name = scene.tool.probe.name();
    let phase = sim.motion().phase(sim.time()).name();
    let title_t = format!(
        "temperature, {name}, t = {:.3} s, {phase} ({view})",
        sim.time()
    );
    let temperature = SectionImage {
        title: &title_t,
        positions: &pos,
        values: sim.temperature(),
        label: "T (K)",
        range: None,
        velocities: None,
        arrow_every: 1,
        include: None,
        axis_labels: labels,
        colours: Default::default(),
    };
    render_section(&out_dir.join("temperature.png"), &temperature, &plane)?;
    let title_u = format!(
        "speed and velocity, {name}, t = {:.3} s, {phase} ({view})",
        sim.time()
    );
    // The speed picture: the temperature picture's section with the speed and its arrows.
    render_section(
        &out_dir.join("speed.png"),
        &SectionImage {
            title: &title_u,
            values: &speed,
            label: "|u| (m/s)",
            velocities: Some(&vel),
            arrow_every: if plan { 7 } else { 2 },
            ..temperature
        },
        &plane,
    )
}

/// The process phases in words, e.g. `"plunge 3 mm at 600 mm/min to t = 0.3 s, dwell to
/// t = 0.35 s, then weld"`.
pub fn describe_process(scene: &ValidatedScene) -> String {
    let s = scene.motion.schedule;
    if !s.has_plunge() && s.dwell == 0.0 {
        return "weld from t = 0 (the paper's weld phase)".into();
    }
    let mut parts = Vec::new();
    if s.has_plunge() {
        parts.push(format!(
            "plunge {:.3} mm at {:.1} mm/min to t = {:.4} s",
            s.plunge_height * 1e3,
            s.plunge_speed * 6e4,
            s.plunge_end()
        ));
    }
    if s.dwell > 0.0 {
        parts.push(format!("dwell to t = {:.4} s", s.weld_start()));
    }
    parts.push(if scene.end > s.weld_start() {
        "then weld".into()
    } else {
        format!("(the run ends at t = {} s, before the weld)", scene.end)
    });
    parts.join(", ")
}

/// `series.png`: temperatures, torque, power balance, heat split, the process phase (the
/// shoulder's depth) and solver iterations over time.
pub(super) fn write_series_plot(
    series: &TimeSeries,
    out_dir: &Path,
    scene: &ValidatedScene,
) -> Result<(), OutputError> {
    let kind = scene.kind;
    let t = series.column("time_s").unwrap_or_default();
    let line = |col: &str, label: &str| Series {
        label: label.to_string(),
        points: t
            .iter()
            .copied()
            .zip(series.column(col).unwrap_or_default())
            .collect(),
    };
    let per = if kind == SceneKind::PlanView {
        " per m"
    } else {
        ""
    };
    let panels = [
        Panel {
            title: "temperature (K)".into(),
            series: vec![
                line("peak_temperature_K", "peak"),
                line(
                    "mean_temperature_under_shoulder_K",
                    "mean under the shoulder",
                ),
            ],
        },
        Panel {
            title: format!("tool torque (N m{per})"),
            series: vec![
                line("tool_torque_N_m", "M (surface traction)"),
                line("pair_torque_N_m", "M (pair terms)"),
            ],
        },
        Panel {
            title: format!("power (W{per})"),
            series: vec![
                line("omega_times_torque_W", "omega M"),
                line("viscous_dissipation_W", "dissipation (strain rate)"),
                line("pair_dissipation_W", "dissipation (the step's pair forces)"),
                line(
                    "prediction_dissipation_W",
                    "dissipation (strain rate of u*)",
                ),
                line("plastic_heat_W", "plastic heat"),
                line("heat_into_tool_W", "conducted into the tool"),
                line("tool_contact_heat_W", "contact heat in the tool"),
                line("friction_heat_W", "friction heat (slip)"),
            ],
        },
        Panel {
            title: "share of the generated heat".into(),
            series: vec![
                line("heat_share_workpiece", "workpiece"),
                line("heat_share_tool", "tool"),
                line("heat_share_backing", "backing plate"),
                line("heat_share_air", "air"),
            ],
        },
        Panel {
            title: process_title(scene),
            series: vec![Series {
                label: "shoulder depth below the top (mm)".into(),
                points: t
                    .iter()
                    .copied()
                    .zip(
                        series
                            .column("shoulder_depth_m")
                            .unwrap_or_default()
                            .into_iter()
                            .map(|d| d * 1e3),
                    )
                    .collect(),
            }],
        },
        Panel {
            title: "solver iterations per step".into(),
            series: vec![
                line("viscous_iterations", "viscous"),
                line("pressure_iterations", "pressure"),
            ],
        },
    ];
    // A panel without any finite point (the heat shares with the heat off) is left out, and so
    // is the process panel of a weld-only scene (the shoulder depth is constant there).
    let schedule = scene.motion.schedule;
    let phased = schedule.has_plunge() || schedule.dwell > 0.0;
    let panels: Vec<Panel> = panels
        .into_iter()
        .filter(|p| phased || !p.title.starts_with("process: "))
        .filter(|p| {
            p.series
                .iter()
                .flat_map(|s| s.points.iter())
                .any(|(x, y)| x.is_finite() && y.is_finite())
        })
        .collect();
    // Each panel's title names its quantity and unit.
    line_panels(
        &out_dir.join("series.png"),
        &panels,
        "time (s)",
        "",
        Axes::Linear,
    )
}

/// The title of the series plot's process panel: the phases and their boundaries.
fn process_title(scene: &ValidatedScene) -> String {
    let s = scene.motion.schedule;
    let mut t = "process: ".to_string();
    if s.has_plunge() {
        t.push_str(&format!(
            "{} to {:.3} s, ",
            Phase::Plunge.name(),
            s.plunge_end()
        ));
    }
    if s.dwell > 0.0 {
        t.push_str(&format!(
            "{} to {:.3} s, ",
            Phase::Dwell.name(),
            s.weld_start()
        ));
    }
    t.push_str(Phase::Weld.name());
    t
}
