//! The summary of a run (`summary.txt`, also printed).

use super::*;

/// What a run reports when it finishes or is interrupted.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Finished or interrupted.
    pub status: RunStatus,
    /// Model run.
    pub kind: SceneKind,
    /// Particles (all kinds) and of them workpiece (fluid) particles.
    pub particles: usize,
    /// Workpiece particles.
    pub workpiece_particles: usize,
    /// Tool particles.
    pub tool_particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Steps of the whole run.
    pub total_steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Wall-clock seconds of the stepping (outputs included; all sessions of a resumed run).
    pub wall_seconds: f64,
    /// Highest temperature reached (K).
    pub peak_temperature: f64,
    /// Mean tool torque over the second half of the run (N m; N in 2-D).
    pub mean_torque: f64,
    /// Mean `omega * M` over the second half of the run (W; W/m in 2-D).
    pub mean_power: f64,
    /// Mean viscous dissipation over the second half (W; W/m in 2-D).
    pub mean_dissipation: f64,
    /// Largest workpiece speed at the end (m/s).
    pub max_speed: f64,
    /// Mean viscous and pressure solver iterations per step.
    pub mean_iterations: (f64, f64),
    /// Void, low-density, flash and spike figures of the run ([`crate::diagnostics`]).
    pub diagnostics: DiagnosticSummary,
    /// The materials ([`SceneMaterials::describe`](crate::SceneMaterials::describe)).
    pub materials: String,
    /// The workpiece's name (`"A1100"`, `"AA6061"`, ...).
    pub material: String,
    /// The contact condition ([`ContactModel::describe`](crate::ContactModel::describe)).
    pub contact: String,
    /// The plastic heat source ([`PlasticHeatSource::describe`](crate::PlasticHeatSource::describe)).
    pub plastic_heat: String,
    /// The process phases, e.g. `"plunge to 0.02 s, dwell to 0.05 s, weld"`.
    pub process: String,
    /// Mean friction heat of the slipping contact over the second half (W; W/m in 2-D).
    pub mean_friction_heat: f64,
    /// Where the generated heat has gone ([`HeatSplit`]).
    pub heat_split: HeatSplit,
    /// The asymmetry shares `(f_RA, f_AR)` at the end ([`crate::tracers`]).
    pub asymmetry: (f64, f64),
    /// Highest reading of every thermocouple probe (K).
    pub probe_peaks: Vec<(String, f64)>,
    /// Run directory.
    pub out_dir: PathBuf,
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let unit = |u3: &'static str, u2: &'static str| {
            if self.kind == SceneKind::PlanView {
                u2
            } else {
                u3
            }
        };
        match self.status {
            RunStatus::Finished => writeln!(f, "status                finished")?,
            RunStatus::Interrupted => writeln!(
                f,
                "status                interrupted at step {} of {}: continue with `mps-fsw resume {}`",
                self.steps,
                self.total_steps,
                self.out_dir.display()
            )?,
        }
        writeln!(f, "model                 {:?}", self.kind)?;
        writeln!(f, "material              {}", self.materials)?;
        writeln!(f, "contact               {}", self.contact)?;
        writeln!(f, "plastic heat          {}", self.plastic_heat)?;
        writeln!(f, "process               {}", self.process)?;
        writeln!(
            f,
            "particles             {} ({} workpiece, {} tool)",
            self.particles, self.workpiece_particles, self.tool_particles
        )?;
        writeln!(
            f,
            "steps                 {} to t = {:.4} s",
            self.steps, self.time
        )?;
        writeln!(
            f,
            "wall time             {:.1} s ({:.3} s per step)",
            self.wall_seconds,
            self.wall_seconds / self.steps.max(1) as f64
        )?;
        writeln!(f, "peak temperature      {:.1} K", self.peak_temperature)?;
        if self.mean_torque.is_finite() {
            writeln!(
                f,
                "mean torque           {:.3} {} (second half of the run)",
                self.mean_torque,
                unit("N m", "N m/m")
            )?;
            writeln!(
                f,
                "mean power omega M    {:.1} {} (dissipation {:.1})",
                self.mean_power,
                unit("W", "W/m"),
                self.mean_dissipation
            )?;
        } else {
            // No step of the second half was run (an interrupted run): no mean to give.
            writeln!(
                f,
                "mean torque, power    not yet: the means are over the second half of the run (steps after {}), which it has not reached",
                self.total_steps / 2
            )?;
        }
        if self.mean_friction_heat.is_finite() && self.mean_friction_heat != 0.0 {
            writeln!(
                f,
                "mean friction heat    {:.1} {} (second half of the run)",
                self.mean_friction_heat,
                unit("W", "W/m")
            )?;
        }
        let h = &self.heat_split;
        let sh = h.shares();
        writeln!(
            f,
            "heat split            {:.4e} {} generated: workpiece {:.1} %, tool {:.1} %, backing plate {:.1} %, air {:.1} % (sum {:.2} %)",
            h.generated,
            unit("J", "J/m"),
            100.0 * sh[0],
            100.0 * sh[1],
            100.0 * sh[2],
            100.0 * sh[3],
            100.0 * sh.iter().sum::<f64>()
        )?;
        writeln!(
            f,
            "asymmetry             behind the tool: {:.1} % of the advancing side's material came from the retreating side, {:.1} % of the retreating side's from the advancing side",
            100.0 * self.asymmetry.0,
            100.0 * self.asymmetry.1
        )?;
        if !self.probe_peaks.is_empty() {
            let list: Vec<String> = self
                .probe_peaks
                .iter()
                .map(|(n, t)| format!("{n} {t:.1}"))
                .collect();
            writeln!(f, "probe peaks (K)       {}", list.join(", "))?;
        }
        writeln!(f, "max workpiece speed   {:.4} m/s", self.max_speed)?;
        writeln!(
            f,
            "solver iterations     {:.1} viscous (3 components summed in 3-D), {:.1} pressure per step",
            self.mean_iterations.0, self.mean_iterations.1
        )?;
        writeln!(f, "{}", self.diagnostics)?;
        write!(f, "outputs               {}", self.out_dir.display())
    }
}
