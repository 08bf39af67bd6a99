//! What one step did: [`StepReport`] and its stage timings.

use super::*;

/// Wall-clock seconds of the stages of one step (for benchmarks; not part of the results).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageSeconds {
    /// Wall velocities, viscous prediction (assembly, preconditioner, solve).
    pub viscous: f64,
    /// Advection, anti-penetration and the neighbour list at `r*` (rebuilds included).
    pub advect_neighbors: f64,
    /// Number density, free surface and velocity divergence.
    pub density_surface: f64,
    /// Pressure Poisson equation (assembly and solve).
    pub pressure: f64,
    /// Pressure-gradient correction and the checks.
    pub correction: f64,
}

impl std::ops::AddAssign for StageSeconds {
    /// Adds another step's stage seconds, stage by stage (totals over a run).
    fn add_assign(&mut self, other: Self) {
        self.viscous += other.viscous;
        self.advect_neighbors += other.advect_neighbors;
        self.density_surface += other.density_surface;
        self.pressure += other.pressure;
        self.correction += other.correction;
    }
}

/// What one step did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepReport {
    /// Number of completed steps after this one.
    pub step: u64,
    /// Time after the step (s).
    pub time: f64,
    /// The step used (s).
    pub dt: f64,
    /// Largest fluid speed after the step (m/s).
    pub max_speed: f64,
    /// Neighbour-list rebuilds during the step (0 to 3).
    pub rebuilds: usize,
    /// Particle pairs that collided (anti-penetration).
    pub collisions: usize,
    /// What the regularisation did (collisions, shifts).
    pub regularisation: RegularisationStats,
    /// Pressure solve statistics (in a split projection, of the velocities' pressure).
    pub pressure: PressureStats,
    /// In a split projection ([`PressureSource::splits_projection`]), the statistics of the
    /// second solve, for the density part of the positions' pressure (on the set-up of the
    /// first).
    pub position_pressure: Option<PressureStats>,
    /// Rate at which the pressure correction changed the kinetic energy of the particles,
    /// `sum_i m_i (u*_i . du_i + |du_i|^2 / 2) / dt` with `du_i = -(dt/rho) <grad P>_i` and
    /// `m_i = rho l0^D` (W in 3-D, W per metre of depth in 2-D). An exact projection of the
    /// velocity onto a divergence-free field removes kinetic energy (`<= 0`); the discrete MPS
    /// correction need not (the minimum-value gradient's pair forces are all repulsive), and
    /// what it adds is dissipated by the viscous term of the next steps.
    pub correction_power: f64,
    /// Viscous prediction statistics.
    pub viscous: ViscousStats,
    /// Wall-clock seconds of the whole step.
    pub seconds: f64,
    /// Wall-clock seconds of its stages.
    pub stages: StageSeconds,
}

impl StepReport {
    /// Iterations of the step's pressure solves: the one solve, or both of a split projection.
    pub fn pressure_iterations(&self) -> usize {
        self.pressure.iterations + self.position_pressure.map_or(0, |p| p.iterations)
    }
}
