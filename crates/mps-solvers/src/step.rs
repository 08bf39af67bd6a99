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
mod config;
mod report;
mod resume;
mod walls;

pub use builder::{DefaultStep, StepBuilder};
pub use config::{DivergenceScheme, StepConfig, TimeStepControl};
pub use report::{StageSeconds, StepReport};
pub use walls::{set_wall_velocities, SlidingWall, StaticWalls, WallMotion, WallVelocity};

/// Rows per parallel task of the pressure correction.
const CORRECTION_ROWS: usize = 512;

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
