//! The composed semi-implicit MPS step (Koshizuka & Oka 1996; docs/theory.md).
//!
//! One call of [`SemiImplicitStep::step`] advances the particles by `dt`:
//!
//! 1. prescribed velocities of wall and dummy particles from the [`WallMotion`] at `t^k`;
//! 2. viscous + body-force prediction `u*` by the [`ViscousTerm`] (at `r^k`);
//! 3. `r* = r^k + dt u*` (moving walls by [`WallMotion::advance`]: their prescribed velocity,
//!    or an exact rigid motion);
//! 4. the regularisation's first hook at `r*` ([`StepConfig::regularisation`]: collisions,
//!    [`Collision`]);
//! 5. number density `n*` (dummies included), free-surface detection ([`SurfaceDetection`]);
//! 6. pressure Poisson equation with the chosen [`PressureSource`] ([`PressureSystem`]),
//!    warm-started from the previous pressure;
//! 7. correction on fluid particles `u' = -(dt/rho) <grad P>` with the chosen
//!    [`GradientScheme`] ([`MinimumValue`](mps_kernels::MinimumValue) is the usual choice;
//!    dummy particles are excluded from the gradient), `u^{k+1} = u* + u'`,
//!    `r^{k+1} = r* + dt u'`;
//! 8. the regularisation's second hook (particle shifting, [`ParticleShifting`], which also
//!    corrects the caller's [`CarriedFields`]), then, in a periodic box
//!    ([`StepConfig::periodic`]), positions wrapped into the box;
//! 9. checks: a NaN or infinite value is [`StepError::NonFinite`], a fluid speed above
//!    `runaway_courant * l0 / dt` is [`StepError::Runaway`], both naming the step and particle.
//!
//! **Neighbour lists** are Verlet lists: built with radius `max(r_e) + skin` and rebuilt only when
//! some particle has moved more than `skin / 2` since the last build, so the list always contains
//! every pair within `r_e` (operators evaluate the actual distances; pairs beyond `r_e` have zero
//! weight). One list serves the three effective radii (number density, gradient, Laplacian).
//!
//! **Composition**: the viscous term, pressure source, gradient scheme, linear solver and wall
//! motion are type parameters, so a scene pays only for what it uses (e.g. `NoViscosity` is one
//! pass `u += g dt`, a density source skips the divergence, static walls skip the wall update).
//! Everything is deterministic for any rayon thread count: every per-particle value is computed by
//! one task in a fixed order and the linear solvers use fixed-tree reductions.

use crate::error::{check_positive, StepError};
use crate::linear::LinearSolver;
use crate::particles::{ParticleKind, Particles};
use crate::pressure::{
    PressureSettings, PressureSource, PressureStats, PressureSystem, SourceInput,
};
pub use crate::regularisation::Collision;
#[cfg(doc)]
use crate::regularisation::ParticleShifting;
use crate::regularisation::{
    CarriedFields, ParticleRegularisation, Regularisation, RegularisationInput,
    RegularisationStats, RegularisationWork,
};
use crate::surface::SurfaceDetection;
use crate::viscous::{ViscousStats, ViscousTerm};
use mps_kernels::{
    divergence, number_density, CorrectedGradient, GradientScheme, LatticeConstants, NeighborList,
    OperatorContext, PeriodicBox, StandardGradient, VerletNeighbors, WeightFunction,
};
use nalgebra::SVector;
use rayon::prelude::*;
use std::time::Instant;

mod builder;
mod resume;

pub use builder::{DefaultStep, StepBuilder};

/// Rows per parallel task of the pressure correction.
const CORRECTION_ROWS: usize = 512;

/// Prescribed velocity of wall and dummy particles as a function of time (moving walls, the tool).
pub trait WallMotion<const D: usize>: Sync {
    /// Velocity (m/s) of fixed particle `i` at position `x` (m) and time `t` (s).
    fn velocity(&self, t: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D>;
    /// Position (m) at `t + dt` of fixed particle `i`, at `x` at time `t`. The default advances
    /// it with its prescribed velocity, `x + dt u(t, i, x)`; a rigid rotating body (the FSW tool)
    /// overrides it with its exact motion, since the straight-line update drifts off the circle
    /// by a factor `sqrt(1 + (omega dt)^2)` per step.
    fn advance(&self, t: f64, dt: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        x + self.velocity(t, i, x) * dt
    }
    /// `true` when every wall is at rest (lets the step skip the wall update).
    fn is_static(&self) -> bool {
        false
    }
}

/// Writes the prescribed velocity at time `t` (s) of every wall and dummy particle of `p`
/// ([`WallMotion::velocity`], zero for static walls); fluid particles are left alone.
pub fn set_wall_velocities<const D: usize, M: WallMotion<D>>(
    walls: &M,
    t: f64,
    p: &mut Particles<D>,
) {
    let moving = !walls.is_static();
    p.velocity
        .par_iter_mut()
        .zip(p.position.par_iter())
        .zip(p.kind.par_iter())
        .enumerate()
        .filter(|(_, (_, k))| k.is_fixed())
        .for_each(|(i, ((u, x), _))| {
            *u = if moving {
                walls.velocity(t, i, x)
            } else {
                SVector::zeros()
            };
        });
}

/// Walls at rest: zero velocity, positions unchanged.
#[derive(Debug, Clone, Copy, Default)]
pub struct StaticWalls;

impl<const D: usize> WallMotion<D> for StaticWalls {
    fn velocity(&self, _t: f64, _i: usize, _x: &SVector<f64, D>) -> SVector<f64, D> {
        SVector::zeros()
    }
    fn is_static(&self) -> bool {
        true
    }
}

/// Wall motion given by a closure `f(t, i, x) -> u` (s, particle index, m -> m/s).
#[derive(Debug, Clone, Copy)]
pub struct WallVelocity<F>(pub F);

impl<const D: usize, F> WallMotion<D> for WallVelocity<F>
where
    F: Fn(f64, usize, &SVector<f64, D>) -> SVector<f64, D> + Sync,
{
    fn velocity(&self, t: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        (self.0)(t, i, x)
    }
}

/// Walls that keep their place while their surface moves tangentially: the velocity
/// `f(t, i, x) -> u` (s, particle index, m -> m/s) enters the viscous and pressure terms as a
/// wall velocity, but the particles never move (a lid-driven cavity's lid, a cylinder turning in
/// place, a belt). [`WallVelocity`] instead moves the walls with their velocity. The velocity
/// should be tangential to the wall: a normal component pushes fluid through a wall that stays.
///
/// No-slip lies on the first wall layer (the channel validation's convention), so give the
/// first layer the surface's velocity; with `D = 2`, a cylinder of centre `c` turning at
/// `omega` (rad/s) in place is `SlidingWall(|_, _, x| omega * Vector2::new(-(x.y - c.y), x.x - c.x))`.
#[derive(Debug, Clone, Copy)]
pub struct SlidingWall<F>(pub F);

impl<const D: usize, F> WallMotion<D> for SlidingWall<F>
where
    F: Fn(f64, usize, &SVector<f64, D>) -> SVector<f64, D> + Sync,
{
    fn velocity(&self, t: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        (self.0)(t, i, x)
    }
    fn advance(&self, _t: f64, _dt: f64, _i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        *x
    }
}

/// How the time step is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStepControl {
    /// Constant `dt` (s).
    Fixed(f64),
    /// From the advection (CFL) limit: `dt = courant * l0 / max(u_max, |g| dt_max)`, clamped to
    /// `[dt_min, dt_max]` (s). Put an explicit-viscosity diffusion limit into `dt_max`.
    Adaptive {
        /// Courant number (typically 0.1 - 0.2).
        courant: f64,
        /// Smallest step (s).
        dt_min: f64,
        /// Largest step (s).
        dt_max: f64,
    },
}

/// The stencil of the velocity divergence `<div u*>` of the pressure source (when the source
/// needs it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum DivergenceScheme {
    /// The standard MPS divergence `(d/n0) sum_j (u_j - u_i) . r_ij w_ij / |r_ij|^2`
    /// (Koshizuka & Oka 1996). The default.
    #[default]
    Standard,
    /// The corrected divergence `sum_j (u_j - u_i) . C_i g_ij` ([`CorrectedGradient`], Khayyer
    /// & Gotoh 2011): exact for linear velocity fields on any particle distribution, so a
    /// divergence-free flow over a strained particle arrangement has no spurious source (the
    /// standard form gives `tr(A M)` with `M` the anisotropic moment of the arrangement).
    Corrected,
}

/// Parameters of the semi-implicit step (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConfig<const D: usize> {
    /// Initial particle spacing `l0` (m).
    pub l0: f64,
    /// Fluid density `rho` (kg/m^3).
    pub rho: f64,
    /// Gravity `g` (m/s^2).
    pub gravity: SVector<f64, D>,
    /// Effective radius of the number density (PPE source, surface detection) (m).
    pub r_e_density: f64,
    /// Effective radius of the pressure gradient (m).
    pub r_e_gradient: f64,
    /// Effective radius of the Laplacian (PPE matrix and viscous term) (m).
    pub r_e_laplacian: f64,
    /// Verlet skin added to the largest radius of the neighbour search (m).
    pub skin: f64,
    /// Free-surface detection.
    pub surface: SurfaceDetection,
    /// Pressure-solve settings (compressibility, clamping).
    pub pressure: PressureSettings,
    /// Time-step control.
    pub time_step: TimeStepControl,
    /// Particle regularisation (none, collisions, shifting). Default none.
    pub regularisation: ParticleRegularisation,
    /// Periodic box (the Taylor–Green vortex): neighbours and displacements by the minimum
    /// image, positions wrapped at the end of every step. Default `None`.
    pub periodic: Option<PeriodicBox<D>>,
    /// Stencil of the velocity divergence of the pressure source. Default standard.
    pub divergence: DivergenceScheme,
    /// A fluid particle faster than `runaway_courant * l0 / dt` stops the run. Default 2.
    pub runaway_courant: f64,
    /// With a fixed `dt`: refuse a step whose Courant number `u_max dt / l0` exceeds this
    /// ([`StepError::StabilityLimit`]). Default `None` (not checked).
    pub max_courant: Option<f64>,
}

impl<const D: usize> StepConfig<D> {
    /// A configuration with the MPS-Basic choices: radii 3.1 / 2.1 / 3.1 `l0` (density / gradient /
    /// Laplacian), skin 0.3 `l0`, `beta = 0.97`, no compressibility, negative pressure clamped,
    /// no regularisation, not periodic.
    pub fn new(l0: f64, rho: f64, gravity: SVector<f64, D>, time_step: TimeStepControl) -> Self {
        Self {
            l0,
            rho,
            gravity,
            r_e_density: 3.1 * l0,
            r_e_gradient: 2.1 * l0,
            r_e_laplacian: 3.1 * l0,
            skin: 0.3 * l0,
            surface: SurfaceDetection::default(),
            pressure: PressureSettings::default(),
            time_step,
            regularisation: ParticleRegularisation::None,
            periodic: None,
            divergence: DivergenceScheme::Standard,
            runaway_courant: 2.0,
            max_courant: None,
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), StepError> {
        check_positive("l0", self.l0)?;
        check_positive("rho", self.rho)?;
        check_positive("r_e_density", self.r_e_density)?;
        check_positive("r_e_gradient", self.r_e_gradient)?;
        check_positive("r_e_laplacian", self.r_e_laplacian)?;
        check_positive("runaway_courant", self.runaway_courant)?;
        if !(self.skin.is_finite() && self.skin >= 0.0) {
            return Err(StepError::InvalidParameter {
                name: "skin",
                value: format!("{}", self.skin),
                hint: "Verlet skin must be finite and >= 0 (m)",
            });
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(StepError::InvalidParameter {
                name: "gravity",
                value: format!("{:?}", self.gravity.as_slice()),
                hint: "gravity must be finite",
            });
        }
        match self.time_step {
            TimeStepControl::Fixed(dt) => check_positive("dt", dt)?,
            TimeStepControl::Adaptive {
                courant,
                dt_min,
                dt_max,
            } => {
                check_positive("courant", courant)?;
                check_positive("dt_min", dt_min)?;
                check_positive("dt_max", dt_max)?;
                if dt_min > dt_max {
                    return Err(StepError::InvalidParameter {
                        name: "dt_min",
                        value: format!("{dt_min}"),
                        hint: "dt_min must not exceed dt_max",
                    });
                }
            }
        }
        Regularisation::<D>::validate(&self.regularisation)?;
        if let Some(c) = self.max_courant {
            check_positive("max_courant", c)?;
        }
        self.surface.validate()
    }
}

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
    /// Pressure solve statistics.
    pub pressure: PressureStats,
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

/// The three contexts of `config`'s radii with their lattice constants `[density, gradient,
/// Laplacian]` on `list`, whose stored distances are those of `pos`.
fn contexts_on<'a, const D: usize, W: WeightFunction>(
    pos: &'a [SVector<f64, D>],
    list: &'a NeighborList,
    w: W,
    config: &StepConfig<D>,
    [c_n, c_g, c_l]: [LatticeConstants; 3],
) -> Result<StepContexts<'a, D, W>, StepError> {
    let (re_n, re_g, re_l) = (
        config.r_e_density,
        config.r_e_gradient,
        config.r_e_laplacian,
    );
    Ok(StepContexts {
        density: OperatorContext::with_current_distances(pos, list, w, re_n, c_n)?,
        gradient: OperatorContext::with_current_distances(pos, list, w, re_g, c_g)?,
        laplacian: OperatorContext::with_current_distances(pos, list, w, re_l, c_l)?,
    })
}

/// The operator contexts of a step's three effective radii at one set of positions, sharing
/// one neighbour list ([`SemiImplicitStep::contexts`]).
#[derive(Debug, Clone, Copy)]
pub struct StepContexts<'a, const D: usize, W: WeightFunction> {
    /// The number-density radius `r_e,n` with its lattice constants.
    pub density: OperatorContext<'a, D, W>,
    /// The gradient radius `r_e,grad` with its lattice constants.
    pub gradient: OperatorContext<'a, D, W>,
    /// The Laplacian radius `r_e,lap` with its lattice constants.
    pub laplacian: OperatorContext<'a, D, W>,
}

/// The semi-implicit MPS step, generic over the weight `W`, viscous term `V`, pressure source `S`,
/// gradient scheme `G`, linear solver `L` and wall motion `M`. Keeps the neighbour list, the PPE
/// buffers and the time between calls.
///
/// A water column collapsing in a tank (MPS-Basic's settings: number-density source,
/// artificial compressibility, minimum-value pressure gradient):
///
/// ```
/// use mps_kernels::{InverseDistance, MinimumValue, StandardGradient};
/// use mps_solvers::linear::{Pcg, SolverSettings};
/// use mps_solvers::*;
/// use nalgebra::Vector2;
///
/// let l0 = 0.02; // particle spacing (m)
/// // 12 x 10 tank nodes, a 5 x 6 water column, 2 wall and 2 dummy layers.
/// let mut particles = Particles::<2>::tank(l0, [12, 10], [5, 6], 2, 2)?;
/// let gravity = Vector2::new(0.0, -9.81); // m/s^2
/// let mut config = StepConfig::new(l0, 1000.0, gravity, TimeStepControl::Fixed(1e-3));
/// config.pressure.compressibility = 0.45e-9; // 1/Pa
/// let mut step = SemiImplicitStep::new(
///     config,
///     InverseDistance,
///     NoViscosity,
///     NumberDensitySource::default(),
///     MinimumValue(StandardGradient),
///     Pcg::ic0(SolverSettings::default()),
///     StaticWalls,
/// )?;
/// for _ in 0..5 {
///     step.step(&mut particles)?;
/// }
/// assert_eq!(step.steps(), 5);
/// // The column has started to fall: the fluid moves, the walls do not.
/// let moving = (0..particles.len())
///     .filter(|&i| particles.kind[i] == ParticleKind::Fluid)
///     .any(|i| particles.velocity[i].norm() > 0.0);
/// assert!(moving);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct SemiImplicitStep<const D: usize, W, V, S, G, L, M = StaticWalls> {
    config: StepConfig<D>,
    weight: W,
    /// The viscous term.
    pub viscous: V,
    /// The pressure source.
    pub source: S,
    /// The gradient scheme of the correction.
    pub gradient: G,
    /// The linear solver of the PPE.
    pub solver: L,
    /// The wall motion.
    pub walls: M,
    c_density: LatticeConstants,
    c_gradient: LatticeConstants,
    c_laplacian: LatticeConstants,
    neighbors: VerletNeighbors<D>,
    pressure: PressureSystem,
    surface: Vec<bool>,
    rho: Vec<f64>,
    fixed: Vec<bool>,
    div: Vec<f64>,
    p_grad: Vec<f64>,
    du: Vec<SVector<f64, D>>,
    /// Pressure-gradient stencil buffers, one per chunk of [`CORRECTION_ROWS`] rows.
    row_scratch: Vec<Vec<SVector<f64, D>>>,
    /// Kinetic-energy change of the correction per unit mass, per particle.
    ke_change: Vec<f64>,
    regularisation: RegularisationWork<D>,
    time: f64,
    step: u64,
}

impl<const D: usize, W, V, S, G, L, M> SemiImplicitStep<D, W, V, S, G, L, M>
where
    W: WeightFunction,
    V: ViscousTerm<D>,
    S: PressureSource,
    G: GradientScheme<D>,
    L: LinearSolver,
    M: WallMotion<D>,
{
    /// A step pipeline from its parts; checks the configuration and computes the lattice constants
    /// `n0`, `lambda` of each radius. Time starts at 0.
    pub fn new(
        config: StepConfig<D>,
        weight: W,
        viscous: V,
        source: S,
        gradient: G,
        solver: L,
        walls: M,
    ) -> Result<Self, StepError> {
        config.validate()?;
        source.validate()?;
        let c = |r| LatticeConstants::compute::<D, W>(&weight, r, config.l0);
        let cutoff = config
            .r_e_density
            .max(config.r_e_gradient)
            .max(config.r_e_laplacian);
        Ok(Self {
            c_density: c(config.r_e_density)?,
            c_gradient: c(config.r_e_gradient)?,
            c_laplacian: c(config.r_e_laplacian)?,
            neighbors: match config.periodic {
                None => VerletNeighbors::new(cutoff, config.skin)?,
                Some(b) => VerletNeighbors::new(cutoff, config.skin)?.with_periodic(b)?,
            },
            pressure: PressureSystem::new(config.pressure),
            surface: Vec::new(),
            rho: Vec::new(),
            fixed: Vec::new(),
            div: Vec::new(),
            p_grad: Vec::new(),
            du: Vec::new(),
            row_scratch: Vec::new(),
            ke_change: Vec::new(),
            regularisation: RegularisationWork::default(),
            time: 0.0,
            step: 0,
            config,
            weight,
            viscous,
            source,
            gradient,
            solver,
            walls,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &StepConfig<D> {
        &self.config
    }
    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Number of completed steps.
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// Free-surface flags of the last step.
    pub fn surface(&self) -> &[bool] {
        &self.surface
    }
    /// Lattice constants of the number-density, gradient and Laplacian radii.
    pub fn lattice_constants(&self) -> [LatticeConstants; 3] {
        [self.c_density, self.c_gradient, self.c_laplacian]
    }

    /// The step's neighbour list at `pos`: every pair within the largest effective radius,
    /// with its distance at `pos` (filtered from the Verlet list, which is rebuilt first if some
    /// particle moved more than half the skin since the last build; cached while `pos` is
    /// unchanged). Callers evaluating operators after a step (strain rate, heat, diagnostics)
    /// share it, with [`OperatorContext::with_current_distances`].
    pub fn neighbor_list(&mut self, pos: &[SVector<f64, D>]) -> Result<&NeighborList, StepError> {
        Ok(self.neighbors.current(pos)?)
    }

    /// The operator contexts of the step's three effective radii at `pos`, on the step's
    /// neighbour list ([`neighbor_list`](Self::neighbor_list)) with its stored distances: what
    /// an operator evaluated after a step (strain rate, heat, loads, diagnostics) uses, named
    /// by radius rather than by position in [`lattice_constants`](Self::lattice_constants).
    /// Updates the list for `pos` first; [`contexts_at`](Self::contexts_at) is the read-only
    /// form for a list already updated.
    pub fn contexts<'s>(
        &'s mut self,
        pos: &'s [SVector<f64, D>],
    ) -> Result<StepContexts<'s, D, W>, StepError> {
        let list = self.neighbors.current(pos)?;
        contexts_on(
            pos,
            list,
            self.weight,
            &self.config,
            [self.c_density, self.c_gradient, self.c_laplacian],
        )
    }

    /// As [`contexts`](Self::contexts) without updating the neighbour list, so that the step
    /// can be borrowed alongside (its viscosity field, say).
    ///
    /// # Errors
    /// [`StepError::InvalidInput`] when the list was last updated for other positions: call
    /// [`neighbor_list`](Self::neighbor_list) with `pos` first.
    pub fn contexts_at<'s>(
        &'s self,
        pos: &'s [SVector<f64, D>],
    ) -> Result<StepContexts<'s, D, W>, StepError> {
        let list = self
            .neighbors
            .current_for(pos)
            .ok_or(StepError::InvalidInput {
            what: "positions of contexts_at",
            index: 0,
            value: f64::NAN,
            reason:
                "the neighbour list was updated for other positions: call neighbor_list(pos) first",
        })?;
        contexts_on(
            pos,
            list,
            self.weight,
            &self.config,
            self.lattice_constants(),
        )
    }

    /// The Verlet neighbour list (radius `max(r_e) + skin`, distances of its last build) and the
    /// number of rebuilds so far.
    pub fn verlet(&self) -> &VerletNeighbors<D> {
        &self.neighbors
    }

    /// The weight function.
    pub fn weight(&self) -> W {
        self.weight
    }

    fn max_fluid_speed(p: &Particles<D>) -> f64 {
        p.velocity
            .iter()
            .zip(&p.kind)
            .filter(|(_, k)| **k == ParticleKind::Fluid)
            .map(|(u, _)| u.norm())
            .fold(0.0, f64::max)
    }

    /// The time step for the current state.
    fn choose_dt(&self, p: &Particles<D>) -> Result<f64, StepError> {
        let umax = Self::max_fluid_speed(p);
        match self.config.time_step {
            TimeStepControl::Fixed(dt) => {
                if let Some(cmax) = self.config.max_courant {
                    let c = umax * dt / self.config.l0;
                    if c > cmax {
                        return Err(StepError::StabilityLimit {
                            limit: "CFL (u_max dt / l0)",
                            value: c,
                            max: cmax,
                            hint: "reduce dt or use TimeStepControl::Adaptive".to_string(),
                        });
                    }
                }
                Ok(dt)
            }
            TimeStepControl::Adaptive {
                courant,
                dt_min,
                dt_max,
            } => {
                let u = umax.max(self.config.gravity.norm() * dt_max);
                let dt = if u > 0.0 {
                    courant * self.config.l0 / u
                } else {
                    dt_max
                };
                Ok(dt.clamp(dt_min, dt_max))
            }
        }
    }

    /// Advances `particles` by one step; see the module documentation for the sequence.
    /// On error the particle state is partly updated and should be discarded.
    pub fn step(&mut self, p: &mut Particles<D>) -> Result<StepReport, StepError> {
        self.step_with(p, &mut CarriedFields::new())
    }

    /// [`step`](Self::step) with extra per-particle fields (temperature, ...) that the
    /// regularisation corrects when it moves particles (one value per particle each).
    pub fn step_with(
        &mut self,
        p: &mut Particles<D>,
        carried: &mut CarriedFields<'_, D>,
    ) -> Result<StepReport, StepError> {
        let start = Instant::now();
        p.validate().map_err(|e| match e {
            StepError::NonFinite {
                particle, quantity, ..
            } => StepError::NonFinite {
                step: Some(self.step),
                particle,
                quantity,
            },
            e => e,
        })?;
        let n = p.len();
        carried.validate(n)?;
        let cfg = self.config;
        let dt = self.choose_dt(p)?;
        self.rho.clear();
        self.rho.resize(n, cfg.rho);
        self.fixed.clear();
        self.fixed.extend(p.kind.iter().map(|k| k.is_fixed()));

        // 1. prescribed velocities.
        let moving = !self.walls.is_static();
        set_wall_velocities(&self.walls, self.time, p);

        // 2. viscous + body-force prediction at r^k.
        let rebuilds_before = self.neighbors.rebuilds();
        let viscous = {
            let list = self.neighbors.current(&p.position)?;
            let ctx = OperatorContext::with_current_distances(
                &p.position,
                list,
                self.weight,
                cfg.r_e_laplacian,
                self.c_laplacian,
            )?;
            self.viscous.predict(
                &ctx,
                &self.rho,
                &self.fixed,
                cfg.gravity,
                dt,
                &mut p.velocity,
            )?
        };

        let t_viscous = Instant::now();
        // 3. r* = r^k + dt u* (fluid; moving walls follow WallMotion::advance).
        {
            let walls = &self.walls;
            let t = self.time;
            p.position
                .par_iter_mut()
                .zip(p.velocity.par_iter())
                .zip(p.kind.par_iter())
                .enumerate()
                .for_each(|(i, ((x, u), k))| {
                    if !k.is_fixed() {
                        *x += u * dt;
                    } else if moving {
                        *x = walls.advance(t, dt, i, x);
                    }
                });
        }
        // 4. regularisation at r* (collisions; the Verlet list, distances recomputed).
        let regularisation = if matches!(cfg.regularisation, ParticleRegularisation::Collision(_)) {
            self.neighbors.update(&p.position)?;
            cfg.regularisation.at_predicted_positions(
                &RegularisationInput {
                    list: self.neighbors.list(),
                    weight: self.weight,
                    gradient: (cfg.r_e_gradient, self.c_gradient),
                    density: (cfg.r_e_density, self.c_density),
                    surface: None,
                    l0: cfg.l0,
                    dt,
                },
                p,
                &mut self.regularisation,
            )?
        } else {
            RegularisationStats::default()
        };

        // 5. number density and free surface.
        self.neighbors.current(&p.position)?;
        let t_advect = Instant::now();
        let list = self.neighbors.last_current();
        let ctx_n = OperatorContext::with_current_distances(
            &p.position,
            list,
            self.weight,
            cfg.r_e_density,
            self.c_density,
        )?;
        number_density(&ctx_n, &mut p.number_density)?;
        cfg.surface.detect(
            &ctx_n,
            &p.number_density,
            &p.kind,
            self.c_density.neighbors,
            &mut self.surface,
        )?;

        // 6. pressure Poisson equation.
        let ctx_g = OperatorContext::with_current_distances(
            &p.position,
            list,
            self.weight,
            cfg.r_e_gradient,
            self.c_gradient,
        )?;
        let div_u = if self.source.needs_divergence() {
            self.div.resize(n, 0.0);
            match cfg.divergence {
                DivergenceScheme::Standard => {
                    divergence(&ctx_g, &StandardGradient, &p.velocity, &mut self.div)?
                }
                DivergenceScheme::Corrected => {
                    divergence(&ctx_g, &CorrectedGradient, &p.velocity, &mut self.div)?
                }
            }
            Some(&self.div[..])
        } else {
            None
        };
        let t_density = Instant::now();
        let input = SourceInput {
            n_star: &p.number_density,
            n0: self.c_density.n0,
            div_u,
            rho: cfg.rho,
            dt,
        };
        let ctx_l = OperatorContext::with_current_distances(
            &p.position,
            list,
            self.weight,
            cfg.r_e_laplacian,
            self.c_laplacian,
        )?;
        self.pressure.settings = cfg.pressure;
        let pressure = self.pressure.solve(
            &ctx_l,
            &p.kind,
            &self.surface,
            &self.source,
            &input,
            &mut self.solver,
            &mut p.pressure,
        )?;

        let t_pressure = Instant::now();
        // 7. correction on fluid particles.
        self.p_grad.clear();
        self.p_grad
            .extend(p.pressure.iter().zip(&p.kind).map(|(&pr, &k)| {
                if k == ParticleKind::Dummy {
                    f64::INFINITY
                } else {
                    pr
                }
            }));
        self.du.resize(n, SVector::zeros());
        {
            let scheme = &self.gradient;
            let pg = &self.p_grad;
            let kind = &p.kind;
            let factor = -dt / cfg.rho;
            // One stencil buffer per chunk of rows, kept between steps.
            self.row_scratch
                .resize_with(n.div_ceil(CORRECTION_ROWS), Vec::new);
            self.du
                .par_chunks_mut(CORRECTION_ROWS)
                .zip(self.row_scratch.par_iter_mut())
                .enumerate()
                .for_each(|(t, (chunk, g))| {
                    for (i, du) in (t * CORRECTION_ROWS..).zip(chunk.iter_mut()) {
                        if kind[i] != ParticleKind::Fluid {
                            *du = SVector::zeros();
                            continue;
                        }
                        scheme.row_weights(&ctx_g, i, g);
                        let hat = scheme.reference_value(&ctx_g, i, pg);
                        let grad = list
                            .neighbors(i)
                            .iter()
                            .zip(g.iter())
                            .filter(|(&j, _)| kind[j as usize] != ParticleKind::Dummy)
                            .fold(SVector::<f64, D>::zeros(), |acc, (&j, gk)| {
                                acc + gk * (pg[j as usize] - hat)
                            });
                        *du = grad * factor;
                    }
                });
        }
        // Kinetic energy the correction adds per unit mass, u* . du + |du|^2 / 2, per particle.
        self.ke_change.resize(n, 0.0);
        p.velocity
            .par_iter_mut()
            .zip(p.position.par_iter_mut())
            .zip(self.du.par_iter())
            .zip(self.ke_change.par_iter_mut())
            .for_each(|(((u, x), du), e)| {
                *e = u.dot(du) + 0.5 * du.norm_squared();
                *u += du;
                *x += du * dt;
            });
        let correction_power =
            crate::linear::dot::sum(&self.ke_change) * cfg.rho * cfg.l0.powi(D as i32) / dt;

        // 8. regularisation after the correction (shifting), periodic wrap.
        let regularisation = if Regularisation::<D>::acts_after_correction(&cfg.regularisation) {
            let after = cfg.regularisation.after_correction(
                &RegularisationInput {
                    list: self.neighbors.current(&p.position)?,
                    weight: self.weight,
                    gradient: (cfg.r_e_gradient, self.c_gradient),
                    density: (cfg.r_e_density, self.c_density),
                    surface: Some(&self.surface),
                    l0: cfg.l0,
                    dt,
                },
                p,
                carried,
                &mut self.regularisation,
            )?;
            regularisation.merge(after)
        } else {
            regularisation
        };
        if let Some(b) = &cfg.periodic {
            p.position.par_iter_mut().for_each(|x| *x = b.wrap(x));
        }

        let rebuilds = self.neighbors.rebuilds() - rebuilds_before;

        // 9. checks (sequential: the first offending particle is reported).
        let limit = cfg.runaway_courant * cfg.l0 / dt;
        let mut max_speed: f64 = 0.0;
        for i in 0..n {
            let quantity = if !p.velocity[i].iter().all(|v| v.is_finite()) {
                Some("velocity")
            } else if !p.position[i].iter().all(|v| v.is_finite()) {
                Some("position")
            } else if !p.pressure[i].is_finite() {
                Some("pressure")
            } else {
                None
            };
            if let Some(quantity) = quantity {
                return Err(StepError::NonFinite {
                    step: Some(self.step),
                    particle: i,
                    quantity,
                });
            }
            if p.kind[i] == ParticleKind::Fluid {
                let speed = p.velocity[i].norm();
                if speed > limit {
                    let list = self.neighbors.last_current();
                    let nearest = list
                        .neighbor_distances(i)
                        .iter()
                        .copied()
                        .fold(f64::INFINITY, f64::min);
                    return Err(StepError::Runaway {
                        step: self.step,
                        particle: i,
                        speed,
                        limit,
                        predicted_speed: (p.velocity[i] - self.du[i]).norm(),
                        correction_speed: self.du[i].norm(),
                        nearest_over_l0: nearest / cfg.l0,
                        free_surface: self.surface.get(i).copied().unwrap_or(false),
                    });
                }
                max_speed = max_speed.max(speed);
            }
        }
        self.time += dt;
        self.step += 1;
        let t_end = Instant::now();
        let secs = |a: Instant, b: Instant| (b - a).as_secs_f64();
        let stages = StageSeconds {
            viscous: secs(start, t_viscous),
            advect_neighbors: secs(t_viscous, t_advect),
            density_surface: secs(t_advect, t_density),
            pressure: secs(t_density, t_pressure),
            correction: secs(t_pressure, t_end),
        };
        Ok(StepReport {
            step: self.step,
            time: self.time,
            dt,
            max_speed,
            rebuilds,
            collisions: regularisation.collisions,
            regularisation,
            pressure,
            viscous,
            correction_power,
            seconds: secs(start, t_end),
            stages,
        })
    }
}
