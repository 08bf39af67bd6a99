//! Water-column validation scenes of the semi-implicit step: the hydrostatic column and the
//! dam break against Martin & Moyce (1952), with the settings of the MPS-Basic reference code's
//! dam break (Koshizuka & Oka 1996 as MPS-Basic implements it). The one set-up behind the
//! step's tests and the `hydrostatic_column`, `dam_break_martin_moyce`, `bench_dam_break`,
//! `bench_solvers` and `accuracy_vs_speed` examples.
//!
//! # Settings ([`mps_basic_config`], [`mps_basic_step`])
//!
//! Water (`rho = 1000 kg/m^3`, kinematic viscosity `nu = 1e-6 m^2/s`, explicit), gravity
//! `9.81 m/s^2` along the last axis downwards, inverse-distance weight `r_e / r - 1`, radii
//! `3.1 / 2.1 / 3.1 l0` (number density / gradient / Laplacian, the [`StepConfig`] defaults),
//! number-density PPE source with relaxation `0.2`, artificial compressibility `0.45e-9 1/Pa`,
//! collisions ([`Collision::default`]), minimum-value pressure gradient, fixed walls.
//!
//! # Dam break (Martin & Moyce 1952, Table 2, `n^2 = 2`)
//!
//! A column of width `a` and height `2 a` collapses along `+x`. The surge front in units of the
//! column width is `Z = (x_max + l0) / a` ([`surge_front`]: the rightmost fluid particle's outer
//! edge `x_max + l0 / 2`, measured from the inner wall surface at `x = -l0 / 2`), in the time unit
//! `T = t sqrt(2 g / a)`. The measured fronts lag the ideal release by the gate-removal time;
//! [`GATE_DELAY`] (in `T`) is the shift that Lethe's dam-break comparison applies: the simulation
//! at `T - GATE_DELAY` is compared with the measurement at `T` ([`FrontHistory::worst_error`]).

use crate::error::StepError;
use crate::linear::LinearSolver;
use crate::particles::{ParticleKind, Particles};
use crate::pressure::NumberDensitySource;
use crate::regularisation::{Collision, ParticleRegularisation};
use crate::step::{SemiImplicitStep, StaticWalls, StepConfig, TimeStepControl};
use crate::viscous::ExplicitViscosity;
use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
use nalgebra::SVector;

/// Density of water (kg/m^3).
pub const WATER_DENSITY: f64 = 1000.0;
/// Kinematic viscosity of water `nu` (m^2/s).
pub const WATER_NU: f64 = 1e-6;
/// Gravitational acceleration (m/s^2).
pub const GRAVITY: f64 = 9.81;
/// Artificial compressibility of the PPE (1/Pa), MPS-Basic's value.
pub const COMPRESSIBILITY: f64 = 0.45e-9;

/// MPS-Basic's time step for spacing `l0` (m): `dt = 1e-3 s * l0 / 0.025 m`.
pub fn mps_basic_dt(l0: f64) -> f64 {
    1e-3 * l0 / 0.025
}

/// The step configuration of the module's settings for spacing `l0` (m) and the fixed step
/// `dt` (s); gravity along the last axis, downwards.
pub fn mps_basic_config<const D: usize>(l0: f64, dt: f64) -> StepConfig<D> {
    let mut gravity = SVector::<f64, D>::zeros();
    gravity[D - 1] = -GRAVITY;
    let mut config = StepConfig::new(l0, WATER_DENSITY, gravity, TimeStepControl::Fixed(dt));
    config.pressure.compressibility = COMPRESSIBILITY;
    config.regularisation = ParticleRegularisation::Collision(Collision::default());
    config
}

/// The semi-implicit step of the module's settings with the PPE solved by `L`.
pub type MpsBasicStep<const D: usize, L> = SemiImplicitStep<
    D,
    InverseDistance,
    ExplicitViscosity,
    NumberDensitySource,
    MinimumValue<StandardGradient>,
    L,
    StaticWalls,
>;

/// The step of [`MpsBasicStep`] with `config` (from [`mps_basic_config`], possibly adjusted) for
/// `n` particles, the PPE solved by `solver`.
pub fn mps_basic_step<const D: usize, L: LinearSolver>(
    config: StepConfig<D>,
    n: usize,
    solver: L,
) -> Result<MpsBasicStep<D, L>, StepError> {
    SemiImplicitStep::new(
        config,
        InverseDistance,
        ExplicitViscosity::uniform(n, WATER_DENSITY * WATER_NU),
        NumberDensitySource { relaxation: 0.2 },
        MinimumValue(StandardGradient),
        solver,
        StaticWalls,
    )
}

/// The hydrostatic measure of a water column: the mean pressure (Pa) of its bottom fluid layer
/// (centres within `l0 / 2` of the lowest fluid centre along the last axis) and the height (m)
/// of the highest fluid centre above the lowest. `(NaN, NaN)` without fluid particles.
pub fn bottom_pressure<const D: usize>(p: &Particles<D>, l0: f64) -> (f64, f64) {
    let v = D - 1;
    let height = |i: usize| p.position[i][v];
    let fluid = || (0..p.len()).filter(|&i| p.kind[i] == ParticleKind::Fluid);
    let low = fluid().map(height).fold(f64::INFINITY, f64::min);
    let high = fluid().map(height).fold(f64::NEG_INFINITY, f64::max);
    let (sum, count) = fluid()
        .filter(|&i| height(i) < low + 0.5 * l0)
        .fold((0.0, 0usize), |(s, c), i| (s + p.pressure[i], c + 1));
    if count == 0 {
        return (f64::NAN, f64::NAN);
    }
    (sum / count as f64, high - low)
}

/// Runs `step` for `steps` steps on the water column `p` at spacing `l0` (m) and returns the
/// means of [`bottom_pressure`] over the last third of the steps: the bottom pressure (Pa) to be
/// compared with `rho g h0`, and the column height (m); `(NaN, NaN)` for `steps = 0`.
pub fn settled_bottom_pressure<const D: usize, L: LinearSolver>(
    step: &mut MpsBasicStep<D, L>,
    p: &mut Particles<D>,
    l0: f64,
    steps: usize,
) -> Result<(f64, f64), StepError> {
    let (mut pressure, mut height, mut count) = (0.0, 0.0, 0usize);
    for k in 0..steps {
        step.step(p)?;
        if k >= steps * 2 / 3 {
            let (pb, h) = bottom_pressure(p, l0);
            pressure += pb;
            height += h;
            count += 1;
        }
    }
    if count == 0 {
        return Ok((f64::NAN, f64::NAN));
    }
    Ok((pressure / count as f64, height / count as f64))
}

/// Martin & Moyce (1952), Table 2, `n^2 = 2` (column twice as high as wide): `(T, Z)` with
/// `T = t sqrt(2 g / a)` and `Z` the surge front over the column width `a`; the first row is the
/// initial condition.
pub const MARTIN_MOYCE: [(f64, f64); 16] = [
    (0.00, 1.00),
    (0.41, 1.11),
    (0.84, 1.22),
    (1.19, 1.44),
    (1.43, 1.67),
    (1.63, 1.89),
    (1.83, 2.11),
    (1.98, 2.33),
    (2.20, 2.56),
    (2.32, 2.78),
    (2.51, 3.00),
    (2.65, 3.22),
    (2.83, 3.44),
    (2.98, 3.67),
    (3.11, 3.89),
    (3.33, 4.11),
];

/// The experiment's gate-removal delay in `T` (module docs).
pub const GATE_DELAY: f64 = 0.175;

/// The surge front `Z = (x_max + l0) / a` of the fluid particles of `p` at spacing `l0` (m) for
/// a column of width `a` (m) whose left edge particles sit at `x = 0` (module docs).
pub fn surge_front(p: &Particles<2>, l0: f64, a: f64) -> f64 {
    let x_max = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .map(|i| p.position[i].x)
        .fold(f64::NEG_INFINITY, f64::max);
    (x_max + l0) / a
}

/// The surge front over a run, `(T, Z)` in the order recorded (`T` increasing).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrontHistory {
    samples: Vec<(f64, f64)>,
}

impl FrontHistory {
    /// An empty history.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records the front `z` at time `t` (both nondimensional, module docs).
    pub fn push(&mut self, t: f64, z: f64) {
        self.samples.push((t, z));
    }

    /// The recorded samples.
    pub fn samples(&self) -> &[(f64, f64)] {
        &self.samples
    }

    /// The front at time `t`, interpolated linearly between the samples around it (extrapolated
    /// from the first or last two outside them); NaN with fewer than two samples.
    pub fn at(&self, t: f64) -> f64 {
        let s = &self.samples;
        if s.len() < 2 {
            return f64::NAN;
        }
        let k = s.partition_point(|h| h.0 < t).clamp(1, s.len() - 1);
        let ((t0, z0), (t1, z1)) = (s[k - 1], s[k]);
        z0 + (z1 - z0) * (t - t0) / (t1 - t0).max(1e-300)
    }

    /// The largest `|Z_sim(T - delay) - Z_exp(T)|` over the rows of [`MARTIN_MOYCE`] after the
    /// initial one with `T <= t_max` (the simulated time clamped at 0).
    pub fn worst_error(&self, delay: f64, t_max: f64) -> f64 {
        MARTIN_MOYCE[1..]
            .iter()
            .filter(|&&(t, _)| t <= t_max)
            .map(|&(t, z)| (self.at((t - delay).max(0.0)) - z).abs())
            .fold(0.0, f64::max)
    }
}
