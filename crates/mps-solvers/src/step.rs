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
//!    warm-started from the previous pressure (a source that splits the projection,
//!    [`SplitSource`](crate::SplitSource), solves twice with one matrix and preconditioner:
//!    the velocities' pressure `P` from its divergence part, then the density part `P_d` of
//!    the positions' pressure `P^r = P + P_d`);
//! 7. correction on fluid particles `u' = -(dt/rho) <grad P>` with the chosen
//!    [`GradientScheme`] ([`MinimumValue`](mps_kernels::MinimumValue) is the usual choice;
//!    dummy particles are excluded from the gradient), `u^{k+1} = u* + u'`,
//!    `r^{k+1} = r* + dt u'` (split: `r^{k+1} = r* - (dt^2/rho) <grad P^r>`);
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
    may_be_unknown, PressureSettings, PressureSource, PressureStats, PressureSystem, SourceInput,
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
    divergence_where, number_density, CorrectedGradient, GradientScheme, LatticeConstants,
    PeriodicBox, StandardGradient, VerletNeighbors, WeightFunction,
};
use nalgebra::SVector;
use rayon::prelude::*;
use std::time::Instant;

mod builder;
mod checks;
mod config;
mod contexts;
mod correction;
mod projection;
mod report;
mod resume;
mod wall_forces;
mod walls;

pub use builder::{DefaultStep, StepBuilder};
use checks::{check_state, CheckInput};
pub use config::{DivergenceScheme, StepConfig, TimeStepControl};
use contexts::contexts_on;
pub use contexts::StepContexts;
use correction::CorrectionWork;
use projection::ProjectionWork;
pub use report::{StageSeconds, StepReport};
pub use walls::{set_wall_velocities, SlidingWall, StaticWalls, WallMotion, WallVelocity};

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
    projection: ProjectionWork,
    surface: Vec<bool>,
    rho: Vec<f64>,
    fixed: Vec<bool>,
    div: Vec<f64>,
    correction: CorrectionWork<D>,
    /// Which fixed particles' pair forces the step records (empty: none).
    wall_tally: Vec<bool>,
    /// The recorded pair forces on the fluid (N; N/m in 2-D), per particle.
    wall_force: Vec<SVector<f64, D>>,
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
            projection: ProjectionWork::default(),
            surface: Vec::new(),
            rho: Vec::new(),
            fixed: Vec::new(),
            div: Vec::new(),
            correction: CorrectionWork::default(),
            wall_tally: Vec::new(),
            wall_force: Vec::new(),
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

    /// The Verlet neighbour list (radius `max(r_e) + skin`, distances of its last build) and the
    /// number of rebuilds so far.
    pub fn verlet(&self) -> &VerletNeighbors<D> {
        &self.neighbors
    }

    /// The weight function.
    pub fn weight(&self) -> W {
        self.weight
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
        let constants = self.lattice_constants();
        let dt = cfg.time_step_for(p)?;
        self.rho.clear();
        self.rho.resize(n, cfg.rho);
        self.fixed.clear();
        self.fixed.extend(p.kind.iter().map(|k| k.is_fixed()));

        // 1. prescribed velocities.
        let moving = !self.walls.is_static();
        // New solver set-ups at every multiple of preconditioner_steps; in between the set-ups
        // of the step before, where the unknowns are the same.
        let share = self.step % cfg.preconditioner_steps as u64 != 0;
        self.viscous.allow_preconditioner_reuse(share);
        self.pressure.allow_preconditioner_reuse(share);
        set_wall_velocities(&self.walls, self.time, p);

        // 2. viscous + body-force prediction at r^k.
        let rebuilds_before = self.neighbors.rebuilds();
        let viscous = {
            let list = self.neighbors.current(&p.position)?;
            let ctx = contexts_on(&p.position, list, self.weight, &cfg, constants)?.laplacian;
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
        let ctx = contexts_on(&p.position, list, self.weight, &cfg, constants)?;
        let ctx_n = ctx.density;
        number_density(&ctx_n, &mut p.number_density)?;
        cfg.surface.detect(
            &ctx_n,
            &p.number_density,
            &p.kind,
            self.c_density.neighbors,
            &mut self.surface,
        )?;

        // 6. pressure Poisson equation.
        let ctx_g = ctx.gradient;
        let div_u = if self.source.needs_divergence() {
            self.div.resize(n, 0.0);
            // Only the rows that can be unknowns of the PPE read their divergence.
            let (kind, surface) = (&p.kind, &self.surface);
            let unknown = |i: usize| may_be_unknown(kind[i], surface[i]);
            let (u, div) = (&p.velocity, &mut self.div);
            match cfg.divergence {
                DivergenceScheme::Standard => {
                    divergence_where(&ctx_g, &StandardGradient, u, unknown, div)?
                }
                DivergenceScheme::Corrected => {
                    divergence_where(&ctx_g, &CorrectedGradient, u, unknown, div)?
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
        let ctx_l = ctx.laplacian;
        self.pressure.settings = cfg.pressure;
        if cfg.preconditioner_steps == 1 {
            // No set-up is ever shared: a reserve of held rows would only cost.
            self.pressure.settings.reserve_ratio = None;
        }
        let (pressure, position_pressure) = self.projection.solve(
            &mut self.pressure,
            &self.source,
            &mut self.solver,
            (&ctx_l, &p.kind, &self.surface, &input),
            share,
            &mut p.pressure,
        )?;

        let t_pressure = Instant::now();
        // 7. correction on fluid particles (a split projection moves them by its own pressure).
        let split = position_pressure.is_some();
        self.correction.compute(
            &ctx_g,
            &self.gradient,
            p,
            -dt / cfg.rho,
            &self.wall_tally,
            split.then(|| {
                self.projection
                    .position_pressure(&p.pressure, cfg.pressure.clamp_negative)
            }),
        );
        let correction_power =
            self.correction.apply(p, dt, split) * cfg.rho * cfg.l0.powi(D as i32) / dt;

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

        if !self.wall_tally.is_empty() {
            self.gather_wall_forces();
        }

        // 9. checks (sequential: the first offending particle is reported).
        let max_speed = check_state(
            p,
            &CheckInput {
                step: self.step,
                limit: cfg.runaway_courant * cfg.l0 / dt,
                l0: cfg.l0,
                du: &self.correction.du,
                surface: &self.surface,
                list: self.neighbors.last_current(),
            },
        )?;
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
            position_pressure,
            viscous,
            correction_power,
            seconds: secs(start, t_end),
            stages,
        })
    }
}
