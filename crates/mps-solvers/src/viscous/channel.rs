//! Plane-channel validation scene for the viscous term: start-up Couette and Poiseuille flow
//! between two walls (Morris, Fox & Zhu 1997, J. Comput. Phys. 136:214-226) and Poiseuille flow
//! with a viscosity varying across the channel.
//!
//! # Geometry
//! 2-D, walls at `y = 0` and `y = H`, periodic in `x`. The particles sit on the lattice
//! `x = (i + 1/2) l0`, `y = j l0` with `l0 = H / rows`: rows `j = 1 .. rows-1` are fluid, rows
//! `j <= 0` the bottom wall and `j >= rows` the top wall (`ceil(r_e / l0)` layers each, so every
//! fluid particle has full support; the first wall row lies on the no-slip line). The strip has
//! `columns` particles in `x`; periodicity is made by image particles: translated copies of the
//! strip by multiples of its width `columns l0`, kept where they lie within `r_e` of it, registered
//! in [`PeriodicImages`] (fluid images carry their source's velocity, wall images are walls).
//!
//! These flows are unidirectional (`u = (u_x(y, t), 0)`, uniform in `x`), so advection vanishes
//! identically and the particles are kept at their initial positions: the scene exercises only the
//! viscous prediction (no pressure, no position update).
//!
//! # Reference solutions
//! [`poiseuille_startup`] and [`couette_startup`] are the series solutions (the same as
//! `tests/integration/data/morris1997_*.csv`); [`variable_viscosity_poiseuille`] is the exact steady profile
//! for `eta(y) = eta0 10^(decades y / H)`.

use super::{PeriodicImages, ViscousStats, ViscousTerm};
use crate::error::StepError;
use mps_kernels::{
    InverseDistance, LatticeConstants, NeighborList, NeighborSearch, OperatorContext,
};
use nalgebra::Vector2;
use std::f64::consts::PI;

/// Role of a particle in the channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChannelParticle {
    /// Fluid particle of the strip (free).
    Fluid,
    /// Bottom wall (`y <= 0`, fixed).
    BottomWall,
    /// Top wall (`y >= H`, fixed).
    TopWall,
    /// Periodic image of a fluid particle (free, carries its source's velocity).
    FluidImage,
    /// Periodic image of a wall particle (fixed).
    WallImage,
}

/// The periodic plane channel (module docs).
#[derive(Clone, Debug)]
pub struct PeriodicChannel {
    /// Channel height `H` (m).
    pub height: f64,
    /// Particle spacing `l0 = H / rows` (m).
    pub l0: f64,
    /// Effective radius `r_e` (m).
    pub r_e: f64,
    /// Lattice constants `n0`, `lambda` of the inverse-distance weight at `r_e`.
    pub constants: LatticeConstants,
    /// Particle positions (m).
    pub positions: Vec<Vector2<f64>>,
    /// Role of each particle.
    pub kind: Vec<ChannelParticle>,
    /// Prescribed-velocity mask (walls and wall images).
    pub fixed: Vec<bool>,
    /// Periodic image table.
    pub images: PeriodicImages,
    /// Neighbour list (radius `r_e`).
    pub list: NeighborList,
    /// Fluid particles of the first column, bottom to top (`y = l0 .. H - l0`).
    pub column: Vec<usize>,
}

impl PeriodicChannel {
    /// Channel of height `height` (m) with `rows` spacings across (`rows - 1` fluid rows),
    /// `columns` particles per row in the periodic strip, and `r_e = re_factor * l0`.
    pub fn new(
        height: f64,
        rows: usize,
        columns: usize,
        re_factor: f64,
    ) -> Result<Self, StepError> {
        let bad = |what: &'static str, value: f64, reason: &'static str| StepError::InvalidInput {
            what,
            index: 0,
            value,
            reason,
        };
        if !(height.is_finite() && height > 0.0) {
            return Err(bad("channel height", height, "must be finite and > 0"));
        }
        if rows < 2 {
            return Err(bad("rows", rows as f64, "need at least 2 spacings"));
        }
        if columns < 1 {
            return Err(bad("columns", columns as f64, "need at least 1 column"));
        }
        if !(re_factor.is_finite() && re_factor >= 1.0) {
            return Err(bad("r_e / l0", re_factor, "must be finite and >= 1"));
        }
        let l0 = height / rows as f64;
        let r_e = re_factor * l0;
        let constants = LatticeConstants::compute::<2, _>(&InverseDistance, r_e, l0)?;
        let layers = re_factor.ceil() as i64;
        let mut positions = Vec::new();
        let mut kind = Vec::new();
        let mut column = Vec::new();
        let rows_i = rows as i64;
        for j in (1 - layers)..(rows_i + layers) {
            for i in 0..columns {
                let k = if j <= 0 {
                    ChannelParticle::BottomWall
                } else if j >= rows_i {
                    ChannelParticle::TopWall
                } else {
                    if i == 0 {
                        column.push(positions.len());
                    }
                    ChannelParticle::Fluid
                };
                positions.push(Vector2::new((i as f64 + 0.5) * l0, j as f64 * l0));
                kind.push(k);
            }
        }
        let strip = positions.len();
        let width = columns as f64 * l0;
        let shifts = (r_e / width).ceil() as i64;
        let mut pairs = Vec::new();
        for s in (-shifts..=shifts).filter(|&s| s != 0) {
            for src in 0..strip {
                let p = positions[src] + Vector2::new(s as f64 * width, 0.0);
                if p.x >= -r_e && p.x <= width + r_e {
                    pairs.push((positions.len(), src));
                    positions.push(p);
                    kind.push(if kind[src] == ChannelParticle::Fluid {
                        ChannelParticle::FluidImage
                    } else {
                        ChannelParticle::WallImage
                    });
                }
            }
        }
        let fixed: Vec<bool> = kind
            .iter()
            .map(|k| !matches!(k, ChannelParticle::Fluid | ChannelParticle::FluidImage))
            .collect();
        let images = PeriodicImages::new(positions.len(), &pairs)?;
        let list = NeighborSearch::<2>::new(r_e)?.build(&positions)?;
        Ok(Self {
            height,
            l0,
            r_e,
            constants,
            positions,
            kind,
            fixed,
            images,
            list,
            column,
        })
    }

    /// Number of particles (strip, walls and images).
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Always `false`.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Operator context (inverse-distance weight, `r_e`, lattice constants).
    pub fn context(&self) -> Result<OperatorContext<'_, 2, InverseDistance>, StepError> {
        Ok(OperatorContext::new(
            &self.positions,
            &self.list,
            InverseDistance,
            self.r_e,
            self.constants,
        )?)
    }

    /// Velocity field at rest with the walls moving along `x` at `bottom` and `top` (m/s).
    pub fn initial_velocity(&self, bottom: f64, top: f64) -> Vec<Vector2<f64>> {
        self.positions
            .iter()
            .zip(&self.kind)
            .map(|(p, k)| match k {
                ChannelParticle::BottomWall => Vector2::new(bottom, 0.0),
                ChannelParticle::TopWall => Vector2::new(top, 0.0),
                ChannelParticle::WallImage if p.y <= 0.0 => Vector2::new(bottom, 0.0),
                ChannelParticle::WallImage => Vector2::new(top, 0.0),
                _ => Vector2::zeros(),
            })
            .collect()
    }

    /// Per-particle field `f(y)` (e.g. a viscosity profile), `y` in m.
    pub fn field(&self, f: impl Fn(f64) -> f64) -> Vec<f64> {
        self.positions.iter().map(|p| f(p.y)).collect()
    }

    /// `steps` predictions of `model` with density `rho` (kg/m^3, uniform), body acceleration
    /// `g = (gx, 0)` (m/s^2) and step `dt` (s). Returns the total solver iterations (all
    /// components), the largest relative residual and the wall-clock seconds.
    #[allow(clippy::too_many_arguments)]
    pub fn advance<V: ViscousTerm<2>>(
        &self,
        model: &mut V,
        rho: f64,
        gx: f64,
        dt: f64,
        steps: usize,
        u: &mut [Vector2<f64>],
    ) -> Result<RunSummary, StepError> {
        let ctx = self.context()?;
        let rho_field = vec![rho; self.len()];
        let mut summary = RunSummary::default();
        for step in 0..steps {
            let s: ViscousStats = model
                .predict(&ctx, &rho_field, &self.fixed, Vector2::new(gx, 0.0), dt, u)
                .map_err(|e| match e {
                    StepError::NonFinite {
                        particle, quantity, ..
                    } => StepError::NonFinite {
                        step: Some(step as u64),
                        particle,
                        quantity,
                    },
                    other => other,
                })?;
            summary.steps += 1;
            summary.iterations += s.iterations.iter().sum::<usize>();
            summary.max_iterations = summary
                .max_iterations
                .max(s.iterations.iter().copied().max().unwrap_or(0));
            summary.relative_residual = summary.relative_residual.max(s.relative_residual);
            summary.seconds += s.seconds;
            summary.viscous_number = s.viscous_number;
        }
        Ok(summary)
    }

    /// `u_x` profile of the first column with the wall values: `(y, u_x)` from `y = 0` to `H`.
    pub fn profile(&self, u: &[Vector2<f64>], bottom: f64, top: f64) -> Vec<(f64, f64)> {
        let mut p = Vec::with_capacity(self.column.len() + 2);
        p.push((0.0, bottom));
        p.extend(self.column.iter().map(|&i| (self.positions[i].y, u[i].x)));
        p.push((self.height, top));
        p
    }

    /// Relative L2 error `sqrt(sum (u_i - u_ref(y_i))^2 / sum u_ref(y_i)^2)` of `u_x` over the
    /// fluid particles of the first column (walls excluded: they are prescribed).
    pub fn relative_l2(&self, u: &[Vector2<f64>], reference: impl Fn(f64) -> f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for &i in &self.column {
            let r = reference(self.positions[i].y);
            num += (u[i].x - r).powi(2);
            den += r * r;
        }
        (num / den).sqrt()
    }

    /// Relative L2 error of the first column's `u_x` profile (walls at `bottom = 0` and `top`,
    /// m/s) against the rows of a reference `table` at time `t` (s), over its interior samples
    /// `0 < y < H`: `sqrt(sum (u(y_s) - u_s)^2 / sum u_s^2)` with `u(y_s)` interpolated linearly.
    pub fn table_error(
        &self,
        u: &[Vector2<f64>],
        top: f64,
        table: &[ProfileSample],
        t: f64,
    ) -> f64 {
        let prof = self.profile(u, 0.0, top);
        let (mut num, mut den) = (0.0, 0.0);
        for s in table
            .iter()
            .filter(|s| s.t == t && s.y > 0.0 && s.y < self.height * (1.0 - 1e-9))
        {
            num += (interpolate(&prof, s.y) - s.u).powi(2);
            den += s.u * s.u;
        }
        (num / den).sqrt()
    }

    /// Largest speed of the fluid particles (m/s); infinite if any is non-finite.
    pub fn max_fluid_speed(&self, u: &[Vector2<f64>]) -> f64 {
        self.column
            .iter()
            .map(|&i| {
                let s = u[i].norm();
                if s.is_finite() {
                    s
                } else {
                    f64::INFINITY
                }
            })
            .fold(0.0, f64::max)
    }
}

/// The distinct times (s) of a reference table, in the order they first appear.
pub fn table_times(table: &[ProfileSample]) -> Vec<f64> {
    let mut t: Vec<f64> = Vec::new();
    for s in table {
        if !t.contains(&s.t) {
            t.push(s.t);
        }
    }
    t
}

/// Linear interpolation of a profile `(y, value)` (sorted by `y`) at `y`.
pub fn interpolate(profile: &[(f64, f64)], y: f64) -> f64 {
    match profile.iter().position(|&(py, _)| py >= y) {
        Some(0) => profile[0].1,
        Some(k) => {
            let (y0, v0) = profile[k - 1];
            let (y1, v1) = profile[k];
            v0 + (v1 - v0) * (y - y0) / (y1 - y0)
        }
        None => profile.last().map_or(0.0, |p| p.1),
    }
}

/// Totals over a run of [`PeriodicChannel::advance`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// Steps taken.
    pub steps: usize,
    /// Solver iterations, summed over steps and components.
    pub iterations: usize,
    /// Largest iterations of one component solve.
    pub max_iterations: usize,
    /// Largest relative residual.
    pub relative_residual: f64,
    /// Wall-clock seconds in the viscous predictions.
    pub seconds: f64,
    /// Explicit viscous number `dt max_i sum_j a_ij/rho_i` of the last step.
    pub viscous_number: f64,
}

/// Start-up plane Poiseuille flow (Morris et al. 1997): fluid at rest at `t = 0` between fixed
/// plates `y = 0`, `y = h` (m), driven by the body acceleration `f` (m/s^2), kinematic viscosity
/// `nu` (m^2/s):
/// `u(y,t) = f/(2 nu) y (h - y) - sum_n 4 f h^2/(nu pi^3 (2n+1)^3) sin((2n+1) pi y/h)
/// exp(-(2n+1)^2 pi^2 nu t/h^2)` (m/s). `t = inf` gives the steady profile.
pub fn poiseuille_startup(y: f64, t: f64, h: f64, nu: f64, f: f64) -> f64 {
    let mut u = f / (2.0 * nu) * y * (h - y);
    if t.is_infinite() {
        return u;
    }
    for n in 0..20_000 {
        let m = (2 * n + 1) as f64;
        let decay = (-(m * m) * PI * PI * nu * t / (h * h)).exp();
        let term = 4.0 * f * h * h / (nu * PI.powi(3) * m.powi(3)) * (m * PI * y / h).sin() * decay;
        u -= term;
        if decay < 1e-18 || m.powi(3) > 1e15 {
            break;
        }
    }
    u
}

/// Start-up plane Couette flow (Morris et al. 1997): fluid at rest at `t = 0`, plate `y = 0`
/// fixed, plate `y = h` (m) moving at `v0` (m/s) from `t = 0`, kinematic viscosity `nu` (m^2/s):
/// `u(y,t) = v0 y/h + sum_n 2 v0 (-1)^n/(n pi) sin(n pi y/h) exp(-n^2 pi^2 nu t/h^2)` (m/s).
/// `t = inf` gives the linear steady profile.
pub fn couette_startup(y: f64, t: f64, h: f64, nu: f64, v0: f64) -> f64 {
    let mut u = v0 * y / h;
    if t.is_infinite() {
        return u;
    }
    for n in 1..200_000 {
        let nf = n as f64;
        let decay = (-(nf * nf) * PI * PI * nu * t / (h * h)).exp();
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        u += 2.0 * v0 * sign / (nf * PI) * (nf * PI * y / h).sin() * decay;
        if decay < 1e-18 {
            break;
        }
    }
    u
}

/// Exact steady Poiseuille profile (m/s) between fixed plates `y = 0`, `y = h` (m) for a body
/// acceleration `g` (m/s^2), density `rho` (kg/m^3) and the viscosity
/// `eta(y) = eta0 10^(decades y / h)` (Pa s).
///
/// From `d/dy (eta du/dy) = -rho g`: `eta du/dy = -rho g (y - c)`, so
/// `u(y) = -(rho g / eta0) (J(y) - c I(y))` with `k = decades ln(10) / h`,
/// `I(y) = int_0^y e^{-k s} ds = (1 - e^{-k y}) / k`,
/// `J(y) = int_0^y s e^{-k s} ds = (1 - e^{-k y} (1 + k y)) / k^2`, and `c = J(h) / I(h)` from
/// `u(h) = 0`. `decades = 0` is the parabola `rho g y (h - y) / (2 eta0)`.
pub fn variable_viscosity_poiseuille(
    y: f64,
    h: f64,
    rho: f64,
    g: f64,
    eta0: f64,
    decades: f64,
) -> f64 {
    if decades == 0.0 {
        return rho * g * y * (h - y) / (2.0 * eta0);
    }
    let k = decades * std::f64::consts::LN_10 / h;
    let i = |y: f64| -(-k * y).exp_m1() / k;
    let j = |y: f64| (1.0 - (-k * y).exp() * (1.0 + k * y)) / (k * k);
    let c = j(h) / i(h);
    -(rho * g / eta0) * (j(y) - c * i(y))
}

/// One sample of a tabulated start-up profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfileSample {
    /// Time (s); infinite for the steady profile.
    pub t: f64,
    /// Position across the channel (m).
    pub y: f64,
    /// Velocity `u_x` (m/s).
    pub u: f64,
}

/// Parses the `tests/integration/data/morris1997_*.csv` tables (`#` comment lines, a header
/// `t_s,y_m,y_over_L,u_m_s,u_over_umax`, `t_s = inf` for the steady profile).
pub fn parse_profile_table(text: &str) -> Result<Vec<ProfileSample>, StepError> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("t_s") {
            continue;
        }
        let cols: Vec<&str> = line.split(',').collect();
        let num = |c: usize| -> Result<f64, StepError> {
            let s = cols.get(c).map(|s| s.trim()).unwrap_or("");
            if s == "inf" {
                return Ok(f64::INFINITY);
            }
            s.parse::<f64>().map_err(|_| StepError::InvalidInput {
                what: "profile table entry",
                index: k + 1,
                value: f64::NAN,
                reason: "expected a number in columns t_s, y_m, u_m_s",
            })
        };
        out.push(ProfileSample {
            t: num(0)?,
            y: num(1)?,
            u: num(3)?,
        });
    }
    Ok(out)
}
