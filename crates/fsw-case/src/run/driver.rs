//! The stepping loop of a run: steps, outputs, checkpoints, interruption and failure.

use super::files::{write_frame, write_pictures, write_series_plot, write_vtu};
use super::*;

/// Integer labels of the frames: particle kind (0 workpiece, 1 edge, 2 tool), joint side.
pub(super) struct Labels {
    pub(super) kind: Vec<i32>,
    pub(super) side: Vec<i32>,
}

/// The stepping loop, its outputs and its checkpoints, for either dimension.
pub(super) struct Driver<'a, const D: usize> {
    sim: FswSimulation<D>,
    scene: &'a ValidatedScene,
    out_dir: &'a Path,
    options: &'a RunOptions,
    labels: Labels,
    diagnostics: DiagnosticProbe<D>,
    series: TimeSeries,
    pvd: PvdIndex,
    /// Counters and sums (its rows and frames live in `series` and `pvd`, the probe and
    /// tracer rows in `observers`).
    tally: DriverState,
    observers: Observers,
    hash: u64,
    resumed_from: u64,
    /// The step being taken (for the failure summary).
    current: u64,
}

impl<'a, const D: usize> Driver<'a, D> {
    /// Sets up the outputs: a new run writes frame 0; a resumed one restores its checkpoint,
    /// drops what was written after it and rewrites the series and the index.
    pub(super) fn new(
        mut sim: FswSimulation<D>,
        scene: &'a ValidatedScene,
        out_dir: &'a Path,
        options: &'a RunOptions,
        resume: bool,
    ) -> Result<Self, RunError> {
        let labels = Labels {
            kind: sim
                .roles()
                .iter()
                .map(|r| match r {
                    ParticleRole::Workpiece => 0,
                    ParticleRole::Edge => 1,
                    ParticleRole::Tool(_) => 2,
                })
                .collect(),
            side: sim.sides().iter().map(|s| *s as i32).collect(),
        };
        let mut observers = Observers::new(&sim, scene, out_dir);
        let diagnostics = DiagnosticProbe::for_scene(scene)?;
        // The continuum diagnostics go before the timing column, which stays the last.
        let (physics, timing) = SERIES_COLUMNS.split_at(SERIES_COLUMNS.len() - 1);
        let columns: Vec<&str> = physics
            .iter()
            .chain(&DIAGNOSTIC_COLUMNS)
            .chain(timing)
            .copied()
            .collect();
        let mut series = TimeSeries::new(out_dir.join("series.csv"), &columns);
        let mut pvd = PvdIndex::new(out_dir.join("particles.pvd"));
        let hash = scene.hash();
        let mut tally = DriverState {
            total_steps: scene.total_steps(),
            last_peak: f64::NAN,
            last_max_speed: f64::NAN,
            ..DriverState::default()
        };
        if resume {
            let c = Checkpoint::<D>::read(&out_dir.join(CHECKPOINT_FILE), hash)?;
            sim.restore_state(&c.sim)?;
            rundir::prepare_resume(out_dir, sim.steps())?;
            let mut driver = c.driver;
            series.set_rows(std::mem::take(&mut driver.series_rows))?;
            pvd.set_entries(std::mem::take(&mut driver.frames));
            observers.restore(
                std::mem::take(&mut driver.probe_rows),
                std::mem::take(&mut driver.tracer_rows),
            )?;
            series.write()?;
            pvd.write()?;
            observers.write_probes()?;
            tally = driver;
        } else {
            rundir::clean_temporaries(out_dir)?;
            observers.sample(&sim)?;
            observers.step_pictures(&sim, scene, out_dir)?;
            observers.write_probes()?;
            write_frame(&sim, &labels, out_dir, &mut pvd)?;
        }
        let resumed_from = sim.steps();
        Ok(Self {
            sim,
            scene,
            out_dir,
            options,
            labels,
            diagnostics,
            series,
            pvd,
            tally,
            observers,
            hash,
            resumed_from,
            current: resumed_from,
        })
    }

    /// Steps to the end (or the stop request); on a failure writes the failure summary.
    pub(super) fn run(
        mut self,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<RunSummary, RunError> {
        let mut before = SimulationState::default();
        match self
            .steps(&mut before, progress)
            .and_then(|status| self.finish(status))
        {
            Ok(summary) => Ok(summary),
            Err(e) => {
                let kept = e.is_step_failure() && self.keep_state_before(&before).is_ok();
                self.write_failure(&e, kept);
                Err(e)
            }
        }
    }

    /// The stepping loop; `before` holds the state at the start of the last step.
    fn steps(
        &mut self,
        before: &mut SimulationState<D>,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<RunStatus, RunError> {
        let scene = self.scene;
        let total = self.tally.total_steps;
        let shoulder = scene.tool.shoulder.radius();
        let depth = -scene.tool.probe.z_range().0;
        let omega = self.sim.motion().omega();
        let start = Instant::now();
        let mut last_checkpoint = Instant::now();
        let mut last_checkpoint_step = self.sim.steps();
        let session_wall = self.tally.wall_seconds;
        for s in self.sim.steps() + 1..=total {
            self.current = s;
            self.sim.save_state(before);
            let t0 = self.sim.time();
            let recorded = s % scene.output_every as u64 == 0 || s == total;
            // The energy audit only where its figures reach the series.
            self.sim.set_energy_audit(recorded);
            let r = self.sim.step()?;
            if let Some(bad) = self.sim.find_non_finite() {
                return Err(SimError::BlowUp {
                    step: s,
                    time: t0,
                    field: bad.field,
                    particle: bad.particle,
                }
                .into());
            }
            let visc_it: usize = r.mps.viscous.iterations.iter().sum();
            let t = &mut self.tally;
            t.iterations.0 += visc_it as u64;
            t.iterations.1 += r.mps.pressure_iterations() as u64;
            // The second half of the run: steps s > total / 2 (the last total - total / 2).
            if s > total / 2 {
                t.half_sums[0] += r.loads.torque;
                t.half_sums[1] += omega * r.loads.torque;
                t.half_sums[2] += r.dissipation;
                t.half_sums[3] += self.sim.friction_heat();
                t.half_count += 1;
            }
            t.last_peak = r.peak_temperature;
            t.last_max_speed = r.mps.max_speed;
            if s % scene.probe_every as u64 == 0 || s == total {
                self.observers.sample(&self.sim)?;
            }
            if recorded {
                let sim = &self.sim;
                let mean_under = sim
                    .mean_temperature_near_tool(shoulder, depth)
                    .unwrap_or(f64::NAN);
                let split = sim.heat_split();
                let shares = split.shares();
                let asym = crate::tracers::asymmetry(sim, self.observers.zone());
                let shoulder_depth = if D == 3 {
                    scene.plate.thickness - sim.motion().origin(sim.time()).z
                } else {
                    0.0
                };
                let row = [
                    sim.time(),
                    r.peak_temperature,
                    mean_under,
                    r.mps.max_speed,
                    r.loads.torque,
                    omega * r.loads.torque,
                    r.loads.power,
                    r.loads.pair_torque,
                    r.loads.force.x,
                    r.dissipation,
                    r.plastic_heat,
                    sim.totals().plastic_heat,
                    r.heat_into_tool,
                    r.tool_contact_heat,
                    r.heat_to_air,
                    r.mps.pressure_iterations() as f64,
                    visc_it as f64,
                    sim.motion().phase(sim.time()).code(),
                    shoulder_depth,
                    sim.friction_heat(),
                    split.generated,
                    shares[0],
                    shares[1],
                    shares[2],
                    shares[3],
                    asym.0,
                    asym.1,
                    r.mps.viscous.pair_dissipation * sim.particle_volume(),
                    r.mps.viscous.wall_power * sim.particle_volume(),
                    r.mps.viscous.damping_per_mass * sim.particle_mass(),
                    r.mps.correction_power,
                    r.prediction_dissipation.unwrap_or(f64::NAN),
                    r.mps.seconds + r.heat.map_or(0.0, |h| h.seconds),
                ];
                let diagnostics = self.diagnostics.measure(sim).row(D);
                let (physics, timing) = row.split_at(row.len() - 1);
                let row: Vec<f64> = physics
                    .iter()
                    .chain(&diagnostics)
                    .chain(timing)
                    .copied()
                    .collect();
                // The frame and its pictures first, then its row, then its index entry.
                let name = format!("frame_{:06}.vtu", sim.steps());
                write_vtu(sim, &self.labels, &self.out_dir.join(&name))?;
                self.observers.step_pictures(sim, scene, self.out_dir)?;
                self.observers.write_probes()?;
                self.series.push(&row)?;
                self.pvd.push(sim.time(), &name)?;
            }
            self.tally.wall_seconds = session_wall + start.elapsed().as_secs_f64();
            progress(&Progress {
                step: s,
                total_steps: total,
                resumed_from: self.resumed_from,
                time: self.sim.time(),
                end_time: scene.end,
                elapsed: start.elapsed().as_secs_f64(),
            });
            let stop = self
                .options
                .stop
                .as_ref()
                .is_some_and(|f| f.load(Ordering::SeqCst));
            let due = match self.options.checkpoint_every {
                Some(0) => false,
                Some(n) => s >= last_checkpoint_step + n,
                None => last_checkpoint.elapsed().as_secs_f64() >= DEFAULT_CHECKPOINT_SECONDS,
            };
            // Checkpoints (and stops) only after a step that closes a period of shared solver
            // set-ups: a resumed run sets its solvers up afresh at its first step, as this run
            // does at the next, and the two stay bitwise the same.
            let closes = s % scene.physics.preconditioner_steps as u64 == 0;
            if s < total && closes && (stop || due) {
                self.checkpoint()?;
                last_checkpoint = Instant::now();
                last_checkpoint_step = s;
            }
            if stop && s < total && closes {
                return Ok(RunStatus::Interrupted);
            }
        }
        Ok(RunStatus::Finished)
    }

    /// Writes the checkpoint of the current state.
    fn checkpoint(&self) -> Result<(), RunError> {
        let c = Checkpoint {
            sim: self.sim.state(),
            driver: DriverState {
                series_rows: self.series.rows().to_vec(),
                frames: self.pvd.entries().to_vec(),
                probe_rows: self.observers.probe_rows().to_vec(),
                tracer_rows: self.observers.tracer_rows().to_vec(),
                ..self.tally.clone()
            },
        };
        c.write(&self.out_dir.join(CHECKPOINT_FILE), self.hash)?;
        Ok(())
    }

    /// After a failed step: the state before it as the checkpoint and as a VTU frame.
    fn keep_state_before(&mut self, before: &SimulationState<D>) -> Result<(), RunError> {
        if before.particles.is_empty() {
            return Ok(());
        }
        self.sim.restore_state(before)?;
        self.checkpoint()?;
        write_vtu(&self.sim, &self.labels, &self.out_dir.join(FAILURE_FRAME))?;
        Ok(())
    }

    /// The failure summary (best effort: with the disk full it may not be written, and the
    /// directory then has no summary, which also says the run did not finish).
    fn write_failure(&self, e: &RunError, kept: bool) {
        let mut text = format!(
            "status                FAILED in step {} of {}\nerror                 {e}\n",
            self.current, self.tally.total_steps,
        );
        if let Some(h) = e.hint() {
            text.push_str(&format!("hint                  {h}\n"));
        }
        if kept {
            text.push_str(&format!(
                "state before the step {CHECKPOINT_FILE} and {FAILURE_FRAME} (`mps-fsw resume {}` repeats the failing step)\n",
                self.out_dir.display()
            ));
        }
        let _ = write_atomic(&self.out_dir.join(SUMMARY_FILE), text.as_bytes());
    }

    /// Pictures, series plot and summary of the last state; a finished run drops its
    /// checkpoint (after the summary: a run killed in between still reads as finished).
    fn finish(&self, status: RunStatus) -> Result<RunSummary, RunError> {
        let out_dir = self.out_dir;
        write_pictures(&self.sim, self.scene, out_dir)?;
        if !self.series.is_empty() {
            write_series_plot(&self.series, out_dir, self.scene)?;
        }
        self.observers.write_probes()?;
        self.observers.finish(&self.sim, self.scene, out_dir)?;
        let t = &self.tally;
        let steps = self.sim.steps();
        let half = |k: usize| t.half_sums[k] / t.half_count as f64;
        let p = self.sim.particles();
        let fluid = p
            .kind
            .iter()
            .filter(|k| **k == mps_solvers::ParticleKind::Fluid)
            .count();
        let tools = (0..p.len()).filter(|&i| self.sim.is_tool(i)).count();
        let summary = RunSummary {
            status,
            kind: self.scene.kind,
            particles: p.len(),
            workpiece_particles: fluid,
            tool_particles: tools,
            steps,
            total_steps: t.total_steps,
            time: self.sim.time(),
            wall_seconds: t.wall_seconds,
            peak_temperature: self
                .series
                .column("peak_temperature_K")
                .unwrap_or_default()
                .into_iter()
                .fold(t.last_peak, f64::max),
            mean_torque: half(0),
            mean_power: half(1),
            mean_dissipation: half(2),
            max_speed: t.last_max_speed,
            mean_iterations: (
                t.iterations.0 as f64 / steps.max(1) as f64,
                t.iterations.1 as f64 / steps.max(1) as f64,
            ),
            diagnostics: DiagnosticSummary::from_series(&self.series, D == 2),
            materials: self.scene.materials.describe(),
            material: self.scene.materials.workpiece_name.clone(),
            contact: self.scene.contact.describe(),
            plastic_heat: self
                .scene
                .physics
                .plastic_heat_source
                .describe()
                .to_string(),
            process: describe_process(self.scene),
            mean_friction_heat: half(3),
            heat_split: self.sim.heat_split(),
            asymmetry: crate::tracers::asymmetry(&self.sim, self.observers.zone()),
            probe_peaks: self.observers.probe_peaks(),
            out_dir: out_dir.to_path_buf(),
        };
        let path = out_dir.join(SUMMARY_FILE);
        write_output(&path, format!("{summary}\n").as_bytes())?;
        if status == RunStatus::Finished {
            let _ = std::fs::remove_file(out_dir.join(CHECKPOINT_FILE));
        }
        Ok(summary)
    }
}
