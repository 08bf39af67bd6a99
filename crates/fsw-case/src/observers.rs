//! What a run records beyond its time series, frames and pictures of the last state: the
//! thermocouple probes (`probes.csv`, `probes.png`; [`crate::probes`]), the tracer pictures
//! (joint-side colours on the vertical section through the tool axis and on a horizontal plan
//! section at mid-probe depth at every output step, `tracer_section_NNNNNN.png` and
//! `tracer_plan_NNNNNN.png`; the paths of the seeded particles at the end, `tracer_paths.png`;
//! [`crate::tracers`]).
//!
//! The probe and tracer samples are taken every `time.probe_every` steps; their rows are part
//! of the checkpoint, so a resumed run writes the same files.

use crate::config::ValidatedScene;
use crate::output::chart::{line_panels, Axes, Panel, Series};
use crate::output::tracer::{
    render_tracer_paths, TracerPath, TracerPicture, ADVANCING_COLOUR, EDGE_COLOUR,
    RETREATING_COLOUR, TOOL_COLOUR,
};
use crate::output::{
    render_section, ColourMap, OutputError, SectionFill, SectionImage, SectionPlane, TimeSeries,
};
use crate::probes::{interpolate, ProbeSpec};
use crate::rundir::{PROBES_FILE, PROBES_PLOT, TRACER_PATHS};
use crate::scene::{joint_side, JointSide, ParticleRole};
use crate::simulation::{lift, FswSimulation};
use crate::tool::ToolShape;
use crate::tracers::{seed_particles, StirZone};
use nalgebra::Vector3;
use std::path::Path;

/// The name of the tracer section picture of step `step`.
pub(crate) fn tracer_section_name(step: u64) -> String {
    format!("tracer_section_{step:06}.png")
}

/// The name of the tracer plan picture of step `step`.
pub(crate) fn tracer_plan_name(step: u64) -> String {
    format!("tracer_plan_{step:06}.png")
}

/// The probes and tracers of a run (see the [module docs](self)).
#[derive(Debug)]
pub(crate) struct Observers {
    probes: Vec<ProbeSpec>,
    series: TimeSeries,
    seeds: Vec<usize>,
    seed_sides: Vec<JointSide>,
    tracer_rows: Vec<Vec<f64>>,
    zone: StirZone,
    re: f64,
    mid_depth: f64,
}

impl Observers {
    /// The observers of `scene` for the simulation `sim` at `t = 0` (the seeds are chosen
    /// from its particles), writing into `out_dir`.
    pub(crate) fn new<const D: usize>(
        sim: &FswSimulation<D>,
        scene: &ValidatedScene,
        out_dir: &Path,
    ) -> Self {
        let mut columns = vec!["time_s".to_string(), "phase".to_string()];
        columns.extend(scene.probes.iter().map(|p| format!("{}_K", p.name)));
        let refs: Vec<&str> = columns.iter().map(String::as_str).collect();
        let zone = stir_zone(scene, D == 3);
        let positions: Vec<Vector3<f64>> = sim.particles().position.iter().map(lift).collect();
        let seeds = seed_particles(
            &positions,
            sim.roles(),
            sim.motion(),
            &zone,
            sim.spacing(),
            D == 3,
        );
        let seed_sides = seeds.iter().map(|&i| sim.sides()[i]).collect();
        Self {
            probes: scene.probes.clone(),
            series: TimeSeries::new(out_dir.join(PROBES_FILE), &refs),
            seeds,
            seed_sides,
            tracer_rows: Vec::new(),
            zone,
            re: scene.physics.re_over_l0 * scene.plate.spacing,
            mid_depth: scene.motion.start.z - 0.5 * zone.probe_length,
        }
    }

    /// The stir zone of the asymmetry figure.
    pub(crate) fn zone(&self) -> &StirZone {
        &self.zone
    }

    /// Restores the rows of a checkpoint.
    pub(crate) fn restore(
        &mut self,
        probe_rows: Vec<Vec<f64>>,
        tracer_rows: Vec<Vec<f64>>,
    ) -> Result<(), OutputError> {
        let width = 1 + 3 * self.seeds.len();
        if let Some(r) = tracer_rows.iter().find(|r| r.len() != width) {
            return Err(OutputError::LengthMismatch {
                field: "tracer sample".into(),
                expected: width,
                found: r.len(),
            });
        }
        self.series.set_rows(probe_rows)?;
        self.tracer_rows = tracer_rows;
        Ok(())
    }

    /// The rows of `probes.csv` so far.
    pub(crate) fn probe_rows(&self) -> &[Vec<f64>] {
        self.series.rows()
    }

    /// The tracer samples so far.
    pub(crate) fn tracer_rows(&self) -> &[Vec<f64>] {
        &self.tracer_rows
    }

    /// Samples the probes and the tracers at the current state.
    pub(crate) fn sample<const D: usize>(
        &mut self,
        sim: &FswSimulation<D>,
    ) -> Result<(), OutputError> {
        let p = &sim.particles().position;
        let mut row = vec![sim.time(), sim.motion().phase(sim.time()).code()];
        row.extend(
            self.probes
                .iter()
                .map(|q| interpolate(p, sim.temperature(), &q.position, self.re)),
        );
        self.series.append(&row)?;
        let mut t = Vec::with_capacity(1 + 3 * self.seeds.len());
        t.push(sim.time());
        for &i in &self.seeds {
            t.extend(lift(&p[i]).iter());
        }
        self.tracer_rows.push(t);
        Ok(())
    }

    /// Writes `probes.csv` (when the scene has probes).
    pub(crate) fn write_probes(&self) -> Result<(), OutputError> {
        if self.probes.is_empty() {
            return Ok(());
        }
        self.series.write()
    }

    /// The highest reading of every probe so far (K; NaN for a probe that never read a
    /// particle).
    pub(crate) fn probe_peaks(&self) -> Vec<(String, f64)> {
        self.probes
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let peak = self
                    .series
                    .rows()
                    .iter()
                    .map(|r| r[2 + k])
                    .filter(|v| v.is_finite())
                    .fold(f64::NAN, f64::max);
                (p.name.clone(), peak)
            })
            .collect()
    }

    /// The tracer pictures of the current state: joint-side colours on the vertical section
    /// through the tool axis (3-D) and on the plan section at mid-probe depth.
    pub(crate) fn step_pictures<const D: usize>(
        &self,
        sim: &FswSimulation<D>,
        scene: &ValidatedScene,
        out_dir: &Path,
    ) -> Result<(), OutputError> {
        let l0 = sim.spacing();
        let code: Vec<f64> = sim
            .roles()
            .iter()
            .zip(sim.sides())
            .map(|(r, s)| match (r, s) {
                (ParticleRole::Workpiece, JointSide::Advancing) => 0.0,
                (ParticleRole::Workpiece, JointSide::Retreating) => 1.0,
                (ParticleRole::Tool(_), _) => 2.0,
                (ParticleRole::Edge, _) => 3.0,
            })
            .collect();
        let cats = [
            (ADVANCING_COLOUR, "advancing at t = 0"),
            (RETREATING_COLOUR, "retreating at t = 0"),
            (TOOL_COLOUR, "tool"),
            (EDGE_COLOUR, "rigid edge"),
        ];
        let t = sim.time();
        let phase = sim.motion().phase(t).name();
        let name = scene.tool.probe.name();
        let pos: Vec<Vector3<f64>> = sim.particles().position.iter().map(lift).collect();
        let step = sim.steps();
        // The vertical section's picture; the plan section's differs in title, positions and
        // vertical axis.
        let section = SectionImage {
            title: "",
            positions: &pos,
            values: &code,
            label: "material",
            range: Some((0.0, 3.0)),
            velocities: None,
            arrow_every: 1,
            include: None,
            axis_labels: ["x along the weld (mm)", "z (mm)"],
            colours: ColourMap::Categories(&cats),
        };
        if D == 3 {
            let title = format!(
                "joint-side tracers, {name}, t = {t:.3} s, {phase} (section through the tool axis)"
            );
            render_section(
                &out_dir.join(tracer_section_name(step)),
                &SectionImage {
                    title: &title,
                    ..section
                },
                &SectionPlane::lattice_layer(sim.motion().origin(t).y, l0),
            )?;
        }
        // The plan section: draw (x, y) by passing y as the picture's vertical axis and
        // selecting the slab in z.
        let plan: Vec<Vector3<f64>> = pos.iter().map(|v| Vector3::new(v.x, v.z, v.y)).collect();
        let (plane, where_) = if D == 3 {
            let plane = SectionPlane::lattice_layer(self.mid_depth, l0);
            (
                plane,
                format!(
                    "plan section at mid-probe depth, z = {:.2} mm",
                    plane.y0 * 1e3
                ),
            )
        } else {
            (
                SectionPlane {
                    y0: 0.0,
                    half_width: 1.0,
                    spacing: l0,
                    fill: SectionFill::NearestParticle,
                },
                "plan view".to_string(),
            )
        };
        let title = format!("joint-side tracers, {name}, t = {t:.3} s, {phase} ({where_})");
        render_section(
            &out_dir.join(tracer_plan_name(step)),
            &SectionImage {
                title: &title,
                positions: &plan,
                axis_labels: ["x along the weld (mm)", "y across the joint (mm)"],
                ..section
            },
            &plane,
        )
    }

    /// At the end: `probes.png` (when the scene has probes) and `tracer_paths.png`.
    pub(crate) fn finish<const D: usize>(
        &self,
        sim: &FswSimulation<D>,
        scene: &ValidatedScene,
        out_dir: &Path,
    ) -> Result<(), OutputError> {
        if !self.probes.is_empty() && !self.series.is_empty() {
            self.probe_plot(scene, out_dir)?;
        }
        if self.seeds.is_empty() || self.tracer_rows.is_empty() {
            return Ok(());
        }
        let paths: Vec<TracerPath> = self
            .seed_sides
            .iter()
            .enumerate()
            .map(|(k, &side)| TracerPath {
                side,
                points: self
                    .tracer_rows
                    .iter()
                    .map(|r| Vector3::new(r[1 + 3 * k], r[2 + 3 * k], r[3 + 3 * k]))
                    .collect(),
            })
            .collect();
        let o = sim.motion().origin(sim.time());
        let title = format!(
            "paths of {} seeded particles, {}, t = 0 to {:.3} s (probe outline at the end)",
            self.seeds.len(),
            scene.tool.probe.name(),
            sim.time()
        );
        render_tracer_paths(
            &out_dir.join(TRACER_PATHS),
            &TracerPicture {
                title: &title,
                paths: &paths,
                probe: (o.x, o.y, self.zone.probe_radius),
                side_view: D == 3,
            },
        )
    }

    /// `probes.png`: the probe temperatures over time, one panel per joint side.
    fn probe_plot(&self, scene: &ValidatedScene, out_dir: &Path) -> Result<(), OutputError> {
        let time = self.series.column("time_s").unwrap_or_default();
        let mut panels: Vec<Panel> = Vec::new();
        for side in [JointSide::Advancing, JointSide::Retreating] {
            let series: Vec<Series> = self
                .probes
                .iter()
                .filter(|p| joint_side(&scene.motion, p.position.y - self.zone.joint_y) == side)
                .map(|p| Series {
                    label: format!(
                        "{} ({:.1} mm from the joint)",
                        p.name,
                        (p.position.y - self.zone.joint_y).abs() * 1e3
                    ),
                    points: time
                        .iter()
                        .copied()
                        .zip(
                            self.series
                                .column(&format!("{}_K", p.name))
                                .unwrap_or_default(),
                        )
                        .collect(),
                })
                .collect();
            if !series.is_empty() {
                panels.push(Panel {
                    title: format!(
                        "thermocouples, {} side (K)",
                        match side {
                            JointSide::Advancing => "advancing",
                            JointSide::Retreating => "retreating",
                        }
                    ),
                    series,
                });
            }
        }
        line_panels(
            &out_dir.join(PROBES_PLOT),
            &panels,
            "time (s)",
            "temperature (K)",
            Axes::Linear,
        )
    }
}

/// The stir zone of a scene (see [`StirZone`]).
pub(crate) fn stir_zone(scene: &ValidatedScene, three_d: bool) -> StirZone {
    let probe_radius = scene.tool.probe.radius_at(0.0);
    StirZone {
        radius: if three_d {
            scene.tool.shoulder.radius()
        } else {
            2.0 * probe_radius
        },
        probe_radius,
        probe_length: if three_d {
            -scene.tool.probe.z_range().0
        } else {
            0.0
        },
        joint_y: 0.5 * scene.plate.width,
        top: if three_d { scene.plate.thickness } else { 0.0 },
    }
}
