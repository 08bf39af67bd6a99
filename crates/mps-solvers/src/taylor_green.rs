//! The 2-D Taylor–Green vortex in a periodic box (Taylor & Green 1937), the test where a
//! particle method without regularisation fails: the particles follow the flow into the
//! stagnation points and pile up along the stagnation streamlines (the diagonals between the
//! vortices), leaving empty bands between them (Xu, Stansby & Laurence 2009, sec. 4.1;
//! Lind et al. 2012).
//!
//! # Flow
//!
//! In the box `[0, L)^2`, periodic in both axes, with `k = 2 pi / L`, speed scale `U` and
//! kinematic viscosity `nu = U L / Re`, the exact solution of the incompressible Navier–Stokes
//! equations is
//!
//! ```text
//! u = -U cos(k x) sin(k y) F(t),   v = U sin(k x) cos(k y) F(t),   F(t) = exp(-2 nu k^2 t)
//! p = -(rho U^2 / 4) (cos 2kx + cos 2ky) F(t)^2
//! ```
//!
//! so in units of `L / U` the velocity amplitude decays as `exp(-8 pi^2 t / Re)` and the kinetic
//! energy as its square. The case is nondimensional: `L = 1 m`, `U = 1 m/s`, `rho = 1 kg/m^3`.
//!
//! # Discretisation
//!
//! `N x N` fluid particles on the lattice `((i + 1/2) l0, (j + 1/2) l0)`, `l0 = L / N`, with the
//! exact initial velocity and pressure; the real [`SemiImplicitStep`] with the periodic box,
//! explicit viscosity ([`ExplicitViscosity`], viscous number well below its limit at Re = 100),
//! the velocity-divergence (projection) source ([`VelocityDivergenceSource`]) with the corrected
//! divergence ([`DivergenceScheme::Corrected`]: the standard one sees a spurious divergence in
//! the strained particle arrangement near the stagnation points and feeds energy into the
//! flow, +4 % amplitude by `t = 0.1`) and a small artificial compressibility (a periodic box has
//! no Dirichlet particle; the diagonal term `alpha_c rho / dt^2 = 1e-3 k^2` fixes the constant
//! pressure mode and changes the Taylor–Green pressure mode by 0.05 %), no free surface
//! (detection threshold `beta` at its floor), the corrected pressure gradient
//! ([`CorrectedGradient`]), IC(0)-PCG at relative tolerance `1e-8`, fixed
//! `dt = courant l0 / U` (Courant number 0.05: the step's splitting, pressure at `r*`, damps a
//! rotation of rate `omega` by `omega^2 dt / 2` per unit time, about 1.7 % at `t = 1` for
//! `N = 32` and Courant number 0.1 without viscosity), and the regularisation under test.
//!
//! # Measures
//!
//! - [`amplitude`]: the least-squares amplitude of the velocity on the Taylor–Green mode at the
//!   particles' current positions, `A = sum_i u_i . phi(x_i) / sum_i |phi(x_i)|^2` with
//!   `phi = (-cos kx sin ky, sin kx cos ky)`; its ratio to `exp(-8 pi^2 t / Re)` minus one is the
//!   amplitude error;
//! - [`energy`]: the kinetic energy `sum_i |u_i|^2 / 2 l0^2` (J per m of depth); its ratio to the
//!   initial one against `exp(-16 pi^2 t / Re)`;
//! - [`largest_gap`]: the radius of the largest particle-free disc, in `l0` (sampled on a grid
//!   of spacing `l0 / 8`): `0.707` for the initial square lattice, `1.0` where one lattice
//!   particle is missing; the uniformity criterion is `largest gap < 1`, i.e. no hole the size
//!   of a particle's `l0` cell anywhere;
//! - [`empty_cells`]: the cells of the fixed `N x N` grid of size `l0` that hold no particle. 0
//!   for the initial lattice, but not a measure of uniformity once the particles have moved: a
//!   lattice translated by half a cell empties half of them, and a perfectly even but
//!   non-lattice arrangement (the glass that shifting produces) leaves some 7 % of them empty
//!   while every point is within `0.9 l0` of a particle. Reported beside the gap.

use crate::error::StepError;
use crate::linear::{Ic0, Pcg, SolverSettings};
use crate::particles::{ParticleKind, Particles};
use crate::pressure::VelocityDivergenceSource;
use crate::regularisation::ParticleRegularisation;
use crate::step::{DivergenceScheme, SemiImplicitStep, StaticWalls, StepConfig, TimeStepControl};
use crate::surface::SurfaceDetection;
use crate::viscous::ExplicitViscosity;
use mps_kernels::{CorrectedGradient, InverseDistance, PeriodicBox};
use nalgebra::Vector2;
use std::f64::consts::PI;
use std::time::Instant;

/// One Taylor–Green run (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaylorGreen {
    /// Particles per side `N` (`l0 = 1 / N` m), at least 8.
    pub resolution: usize,
    /// Reynolds number `U L / nu`.
    pub reynolds: f64,
    /// Courant number of the fixed step, `dt = courant l0 / U`.
    pub courant: f64,
    /// End time (s, in units of `L / U`).
    pub end_time: f64,
    /// The regularisation under test.
    pub regularisation: ParticleRegularisation,
    /// The divergence of the pressure source (default corrected, module docs).
    pub divergence: DivergenceScheme,
}

impl TaylorGreen {
    /// Re = 100 to `t = 1`, Courant number 0.05, with `regularisation`.
    pub fn new(resolution: usize, regularisation: ParticleRegularisation) -> Self {
        Self {
            resolution,
            reynolds: 100.0,
            courant: 0.05,
            end_time: 1.0,
            regularisation,
            divergence: DivergenceScheme::Corrected,
        }
    }

    /// Particle spacing `l0 = 1 / N` (m).
    pub fn l0(&self) -> f64 {
        1.0 / self.resolution as f64
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.courant * self.l0()
    }

    /// The analytic amplitude `exp(-8 pi^2 t / Re)` at time `t` (s).
    pub fn analytic_amplitude(&self, t: f64) -> f64 {
        (-8.0 * PI * PI * t / self.reynolds).exp()
    }

    /// The initial state: the lattice with the exact velocity and pressure at `t = 0`.
    pub fn initial_particles(&self) -> Particles<2> {
        let n = self.resolution;
        let l0 = self.l0();
        let mut p = Particles::new();
        for j in 0..n {
            for i in 0..n {
                let x = Vector2::new((i as f64 + 0.5) * l0, (j as f64 + 0.5) * l0);
                p.push(ParticleKind::Fluid, x, mode(&x));
                let k = 2.0 * PI;
                let last = p.len() - 1;
                p.pressure[last] = -0.25 * ((2.0 * k * x.x).cos() + (2.0 * k * x.y).cos());
            }
        }
        p
    }

    /// The step pipeline of the case (module docs).
    #[allow(clippy::type_complexity)]
    pub fn step(
        &self,
        n_particles: usize,
    ) -> Result<
        SemiImplicitStep<
            2,
            InverseDistance,
            ExplicitViscosity,
            VelocityDivergenceSource,
            CorrectedGradient,
            Pcg<Ic0>,
            StaticWalls,
        >,
        StepError,
    > {
        if self.resolution < 8 {
            return Err(StepError::InvalidParameter {
                name: "resolution",
                value: format!("{}", self.resolution),
                hint: "at least 8 particles per side (the box must hold 3 search radii)",
            });
        }
        crate::error::check_positive("reynolds", self.reynolds)?;
        crate::error::check_positive("courant", self.courant)?;
        crate::error::check_positive("end_time", self.end_time)?;
        let l0 = self.l0();
        let dt = self.dt();
        let mut cfg = StepConfig::new(l0, 1.0, Vector2::zeros(), TimeStepControl::Fixed(dt));
        let k = 2.0 * PI;
        cfg.pressure.compressibility = 1e-3 * k * k * dt * dt;
        cfg.pressure.clamp_negative = false;
        cfg.surface = SurfaceDetection {
            beta: f64::MIN_POSITIVE,
            ..SurfaceDetection::default()
        };
        cfg.regularisation = self.regularisation;
        cfg.divergence = self.divergence;
        cfg.periodic = Some(PeriodicBox::all(Vector2::zeros(), Vector2::repeat(1.0))?);
        SemiImplicitStep::new(
            cfg,
            InverseDistance,
            ExplicitViscosity::uniform(n_particles, 1.0 / self.reynolds),
            VelocityDivergenceSource,
            CorrectedGradient,
            Pcg::ic0(SolverSettings::with_relative_tolerance(1e-8)),
            StaticWalls,
        )
    }

    /// Runs the case to [`end_time`](Self::end_time), recording a [`Sample`] at `t = 0`, every
    /// `every` steps and at the end; a failing step ends the run early
    /// ([`TaylorGreenRun::failure`]).
    pub fn run(&self, every: usize) -> Result<TaylorGreenRun, StepError> {
        self.run_with(every, |_, _| {})
    }

    /// [`run`](Self::run), calling `observe(sample, particles)` at every sample (the particles
    /// as sampled, e.g. for pictures).
    pub fn run_with(
        &self,
        every: usize,
        mut observe: impl FnMut(&Sample, &Particles<2>),
    ) -> Result<TaylorGreenRun, StepError> {
        let start = Instant::now();
        let mut p = self.initial_particles();
        let mut step = self.step(p.len())?;
        let steps = (self.end_time / self.dt()).round().max(1.0) as usize;
        let e0 = energy(&p, self.l0());
        let sample = |p: &Particles<2>, t: f64| {
            let f = self.analytic_amplitude(t);
            Sample {
                time: t,
                amplitude_error: amplitude(p) / f - 1.0,
                energy_error: energy(p, self.l0()) / e0 / (f * f) - 1.0,
                largest_gap: largest_gap(p, self.resolution),
                empty_cells: empty_cells(p, self.resolution),
            }
        };
        let mut samples = vec![sample(&p, 0.0)];
        observe(&samples[0], &p);
        let mut failure = None;
        let mut max_shift: f64 = 0.0;
        let mut last_good = p.clone();
        for k in 1..=steps {
            last_good.clone_from(&p);
            match step.step(&mut p) {
                Ok(r) => max_shift = max_shift.max(r.regularisation.max_shift),
                Err(e) => {
                    failure = Some((step.time(), e));
                    p = last_good;
                    let before = step.time();
                    if samples.last().is_none_or(|s| s.time < before) {
                        samples.push(sample(&p, before));
                        observe(&samples[samples.len() - 1], &p);
                    }
                    break;
                }
            }
            if k % every.max(1) == 0 || k == steps {
                samples.push(sample(&p, step.time()));
                observe(&samples[samples.len() - 1], &p);
            }
        }
        Ok(TaylorGreenRun {
            case: *self,
            samples,
            failure,
            max_shift,
            particles: p,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}

/// The Taylor–Green mode `phi = (-cos kx sin ky, sin kx cos ky)`, `k = 2 pi` (unit box).
fn mode(x: &Vector2<f64>) -> Vector2<f64> {
    let k = 2.0 * PI;
    Vector2::new(
        -(k * x.x).cos() * (k * x.y).sin(),
        (k * x.x).sin() * (k * x.y).cos(),
    )
}

/// Least-squares amplitude of the fluid velocities on the Taylor–Green mode at the particles'
/// positions (module docs), summed in particle order.
pub fn amplitude(p: &Particles<2>) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for ((x, u), k) in p.position.iter().zip(&p.velocity).zip(&p.kind) {
        if *k == ParticleKind::Fluid {
            let m = mode(x);
            num += u.dot(&m);
            den += m.norm_squared();
        }
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Kinetic energy `sum_i |u_i|^2 / 2 * l0^2` (J per m of depth, `rho = 1`) of the fluid particles,
/// summed in particle order.
pub fn energy(p: &Particles<2>, l0: f64) -> f64 {
    p.velocity
        .iter()
        .zip(&p.kind)
        .filter(|(_, k)| **k == ParticleKind::Fluid)
        .map(|(u, _)| 0.5 * u.norm_squared() * l0 * l0)
        .sum()
}

/// Largest distance from a point of the unit box to its nearest particle, in units of
/// `l0 = 1 / n` (module docs): the largest value over the sample points `(a l0 / 8, b l0 / 8)`
/// (which include the centres of the initial lattice's squares), with periodic distances;
/// values above 3 are reported as 3.
pub fn largest_gap(p: &Particles<2>, n: usize) -> f64 {
    const CAP: usize = 3;
    let mut cells: Vec<Vec<Vector2<f64>>> = vec![Vec::new(); n * n];
    let cell = |v: f64| ((v.rem_euclid(1.0) * n as f64) as usize).min(n - 1);
    for x in &p.position {
        let w = Vector2::new(x.x.rem_euclid(1.0), x.y.rem_euclid(1.0));
        cells[cell(w.y) * n + cell(w.x)].push(w);
    }
    let l0 = 1.0 / n as f64;
    let sub = 8;
    let image = |d: f64| d - d.round();
    let mut worst: f64 = 0.0;
    for b in 0..n * sub {
        for a in 0..n * sub {
            let q = Vector2::new(a as f64 * l0 / sub as f64, b as f64 * l0 / sub as f64);
            let (cx, cy) = (a / sub, b / sub);
            let mut best = (CAP as f64 * l0).powi(2);
            let r = CAP as isize;
            for dy in -r..=r {
                for dx in -r..=r {
                    let ix = (cx as isize + dx).rem_euclid(n as isize) as usize;
                    let iy = (cy as isize + dy).rem_euclid(n as isize) as usize;
                    for x in &cells[iy * n + ix] {
                        let d = Vector2::new(image(x.x - q.x), image(x.y - q.y));
                        best = best.min(d.norm_squared());
                    }
                }
            }
            worst = worst.max(best.sqrt() / l0);
        }
    }
    worst
}

/// Number of cells of the `n x n` grid over the unit box (cell size `1 / n`) that hold no
/// particle (positions wrapped into the box).
pub fn empty_cells(p: &Particles<2>, n: usize) -> usize {
    let mut filled = vec![false; n * n];
    for x in &p.position {
        let c = |v: f64| ((v.rem_euclid(1.0) * n as f64) as usize).min(n - 1);
        filled[c(x.y) * n + c(x.x)] = true;
    }
    filled.iter().filter(|f| !**f).count()
}

/// The state of a run at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub time: f64,
    /// `A(t) / exp(-8 pi^2 t / Re) - 1`.
    pub amplitude_error: f64,
    /// `(E(t) / E(0)) / exp(-16 pi^2 t / Re) - 1` for the kinetic energy `E` ([`energy`]).
    pub energy_error: f64,
    /// [`largest_gap`] (in `l0`).
    pub largest_gap: f64,
    /// Empty `l0` cells.
    pub empty_cells: usize,
}

/// The outcome of [`TaylorGreen::run`].
#[derive(Debug, Clone)]
pub struct TaylorGreenRun {
    /// The case.
    pub case: TaylorGreen,
    /// Samples in time order (the first at `t = 0`).
    pub samples: Vec<Sample>,
    /// Time (s) and error of a step that failed, if the run ended early (the last sample and
    /// [`particles`](Self::particles) are then the state before that step).
    pub failure: Option<(f64, StepError)>,
    /// Largest single-step shift of the run (m).
    pub max_shift: f64,
    /// The final particles (before the failing step, if one failed).
    pub particles: Particles<2>,
    /// Wall-clock seconds of the run.
    pub seconds: f64,
}

impl TaylorGreenRun {
    /// The last sample.
    pub fn last(&self) -> Sample {
        self.samples[self.samples.len() - 1]
    }
    /// The largest number of empty cells over the samples.
    pub fn max_empty_cells(&self) -> usize {
        self.samples
            .iter()
            .map(|s| s.empty_cells)
            .max()
            .unwrap_or(0)
    }
    /// The largest gap over the samples (in `l0`).
    pub fn max_gap(&self) -> f64 {
        self.samples
            .iter()
            .map(|s| s.largest_gap)
            .fold(0.0, f64::max)
    }
}
