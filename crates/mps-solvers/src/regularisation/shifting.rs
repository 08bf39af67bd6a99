//! Fickian particle shifting with a free-surface treatment and Taylor correction of the carried
//! fields.
//!
//! # Shift
//!
//! Particles are moved down the gradient of their concentration, as a diffusing species does
//! under Fick's law (Xu, Stansby & Laurence 2009; Lind, Xu, Stansby & Rogers 2012):
//!
//! ```text
//! delta r_i = -D_i grad C_i
//! ```
//!
//! The concentration gradient is the MPS form of the gradient of the kernel sum
//! (Lind et al.'s `grad C_i = sum_j V_j grad W_ij` with the MPS gradient stencil and `C_j = 1`),
//! on the gradient radius `r_e`:
//!
//! ```text
//! grad C_i = (d / n0) sum_{j != i} r_ij w(|r_ij|) / |r_ij|^2,     r_ij = x_j - x_i
//! ```
//!
//! It vanishes on a full, regular lattice and points towards where the neighbours crowd (every
//! neighbour counts: fluid, wall, dummy and tool particles, so a fluid particle is pushed away
//! from a wall it comes too close to, and a wall's full support does not pull it in).
//!
//! The diffusion coefficient (m^2 per step) has one of two forms ([`ShiftCoefficient`]):
//!
//! - `D_i = A l0^2`, the form of Lind et al. (2012) (their `D = A h^2` with the spacing for
//!   `h`), independent of the flow: the default, with `A = 0.2`. The shift is an explicit
//!   diffusion step of the particle positions; linearised about the square lattice (2-D,
//!   `w = r_e/r - 1`, `r_e = 2.1 l0`) one particle's displacement `e` feeds back as
//!   `-1.9 A e`, the zig-zag mode as about `-3.8 A e`, so the shift is monotone for
//!   `A < 0.26` and unstable beyond `A = 0.53`. In the Taylor–Green study
//!   (`docs/taylor_green.md`) `A = 0.1` is too weak to save the vortex at Courant number 0.1,
//!   0.2 and 0.3 keep the amplitude within 2 %, 0.4 and 0.5 add so much noise that the error
//!   reaches 4 to 9 %: 0.2 is the strongest value inside the monotone range;
//! - `D_i = A l0 |u_i| dt`, the velocity-scaled form of Skillen, Lind, Stansby & Rogers (2013),
//!   which stops shifting where the fluid is at rest (their `A = 2`).
//!
//! The shift is bounded: `|delta r_i| <= max_shift l0` (default `max_shift = 0.1`, the
//! `0.1 h` cap of Xu et al. 2009 with `h = l0`); a longer shift keeps its direction and is cut to
//! the bound. Fixed particles (walls, dummies, the tool: [`ParticleKind::is_fixed`]) are never
//! shifted; the particle count and kinds do not change.
//!
//! # Free surface
//!
//! At a free surface the concentration drops because the kernel support is truncated, not
//! because the particles are disordered, and the plain shift would spread the surface outwards.
//! After Khayyer, Gotoh & Shimizu (2017) (the optimised particle shifting, OPS), for particles on
//! the free surface and in its vicinity the shift is projected onto the surface's tangent plane:
//!
//! ```text
//! delta r_i = -D_i (I - n_i n_i^T) grad C_i,      n_i = -a_i / |a_i|,
//! a_i = sum_{j != i} w(|r_ij|; r_e,n) r_ij / |r_ij|
//! ```
//!
//! with the outward unit normal `n_i` from the neighbourhood asymmetry on the (larger)
//! number-density radius `r_e,n`, which follows the truncated support rather than the
//! nearest-neighbour disorder that `grad C_i` measures. "Surface" particles are those the step
//! flagged ([`SurfaceDetection`](crate::SurfaceDetection)); the "vicinity" are the fluid particles
//! with a surface particle within the gradient radius `r_e` (their support is truncated too).
//! Everywhere else the full shift applies. Note that an interior void is a free surface to the
//! detection: its particles do not move into it along its normal (the
//! [`SecondaryCriterion::Asymmetry`](crate::SecondaryCriterion::Asymmetry) detection flags fewer
//! such particles; [`ParticleShifting::project_at_surface`] switches the projection off).
//!
//! # Carried fields
//!
//! A shifted particle now samples the flow at `x_i + delta r_i`; every field it carries is
//! corrected by its first-order Taylor expansion (Xu et al. 2009), with the gradient evaluated on
//! the pre-shift state by the corrected gradient of Khayyer & Gotoh (2011)
//! ([`CorrectedGradient`], exact for linear fields):
//!
//! ```text
//! phi_i <- phi_i + <grad phi>_i . delta r_i,    <grad phi>_i = sum_j C_i g_ij (phi_j - phi_i)
//! ```
//!
//! for the velocity, every [`CarriedFields`] entry (scalars and vectors, e.g. the FSW
//! temperature) and, optionally ([`ParticleShifting::correct_pressure`]), the pressure (dummy
//! particles excluded from its gradient, as in the step's correction).
//!
//! # Determinism
//!
//! Every particle's shift and every correction is computed by one task from the pre-shift state,
//! summing over its neighbours in list order; the statistics are summed in particle order. The
//! result does not depend on the thread count.
//!
//! # References
//!
//! - Xu, R., Stansby, P., Laurence, D. (2009). Accuracy and stability in incompressible SPH
//!   (ISPH) based on the projection method and a new approach. J. Comput. Phys. 228, 6703–6725.
//! - Lind, S. J., Xu, R., Stansby, P. K., Rogers, B. D. (2012). Incompressible smoothed particle
//!   hydrodynamics for free-surface flows: a generalised diffusion-based algorithm for stability
//!   and validations for impulsive flows and propagating waves. J. Comput. Phys. 231, 1499–1523.
//! - Skillen, A., Lind, S., Stansby, P. K., Rogers, B. D. (2013). Incompressible smoothed particle
//!   hydrodynamics (SPH) with reduced temporal noise and generalised Fickian smoothing applied to
//!   body–water slam and efficient wave–body interaction. Comput. Methods Appl. Mech. Engrg. 265,
//!   163–173.
//! - Khayyer, A., Gotoh, H., Shimizu, Y. (2017). Comparative study on accuracy and conservation
//!   properties of two particle regularization schemes and proposal of an optimized particle
//!   shifting scheme in ISPH context. J. Comput. Phys. 332, 236–256.
//! - Khayyer, A., Gotoh, H. (2011). Enhancement of stability and accuracy of the moving particle
//!   semi-implicit method. J. Comput. Phys. 230, 3093–3118.

use super::{
    CarriedFields, Regularisation, RegularisationInput, RegularisationStats, RegularisationWork,
};
use crate::error::{check_len, StepError};
use crate::particles::{ParticleKind, Particles};
use mps_kernels::{
    CorrectedGradient, GradientScheme, NeighborList, OperatorContext, WeightFunction,
};
use nalgebra::SVector;
use rayon::prelude::*;

/// The diffusion coefficient `D_i` (m^2 per step) of the shift (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum ShiftCoefficient {
    /// `D_i = A l0^2` (Lind et al. 2012), `A > 0` dimensionless.
    Spacing {
        /// The coefficient `A`.
        a: f64,
    },
    /// `D_i = A l0 |u_i| dt` (Skillen et al. 2013), `A > 0` dimensionless.
    Velocity {
        /// The coefficient `A`.
        a: f64,
    },
}

impl ShiftCoefficient {
    /// `D_i` (m^2) for spacing `l0` (m), speed `|u_i|` (m/s) and step `dt` (s).
    #[inline]
    pub fn value(&self, l0: f64, speed: f64, dt: f64) -> f64 {
        match *self {
            Self::Spacing { a } => a * l0 * l0,
            Self::Velocity { a } => a * l0 * speed * dt,
        }
    }
}

/// Fickian particle shifting (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct ParticleShifting {
    /// The diffusion coefficient. Default `D = 0.2 l0^2` ([`ShiftCoefficient::Spacing`]).
    pub coefficient: ShiftCoefficient,
    /// Bound on one step's shift, as a fraction of `l0`, in `(0, 0.5]`. Default 0.1.
    pub max_shift: f64,
    /// Project the shift of surface and near-surface particles onto the surface's tangent plane
    /// (Khayyer et al. 2017). Default `true`.
    pub project_at_surface: bool,
    /// Taylor-correct the pressure too (it is recomputed by the next pressure solve; the
    /// correction only changes its warm start and what an output written between steps shows).
    /// Default `false`.
    pub correct_pressure: bool,
}

impl Default for ParticleShifting {
    fn default() -> Self {
        Self {
            coefficient: ShiftCoefficient::Spacing { a: 0.2 },
            max_shift: 0.1,
            project_at_surface: true,
            correct_pressure: false,
        }
    }
}

/// Relative size of `|a_i| / n0` below which a near-surface particle has no usable normal (its
/// neighbourhood is symmetric) and keeps the full shift.
const NORMAL_FLOOR: f64 = 1e-9;

impl ParticleShifting {
    /// The shifts `delta r_i` (m) of every particle at the current state of `p`, into `shift`
    /// (module docs), with the near-surface flags in `near`. Does not move anything.
    pub fn shifts<W: WeightFunction, const D: usize>(
        &self,
        input: &RegularisationInput<'_, W>,
        p: &Particles<D>,
        shift: &mut Vec<SVector<f64, D>>,
        near: &mut Vec<bool>,
    ) -> Result<(), StepError> {
        <Self as Regularisation<D>>::validate(self)?;
        let n = p.len();
        let ctx = input.gradient_context(&p.position)?;
        let kind = &p.kind;
        near.clear();
        near.resize(n, false);
        let surface = match input.surface {
            Some(s) if self.project_at_surface => {
                check_len("surface flags", n, s.len())?;
                Some(s)
            }
            _ => None,
        };
        if let Some(s) = surface {
            near.par_iter_mut().enumerate().for_each(|(i, f)| {
                *f = kind[i] == ParticleKind::Fluid
                    && (s[i] || ctx.pairs(i).any(|q| q.w > 0.0 && s[q.j]));
            });
        }
        let ctx_n = input.density_context(&p.position)?;
        let c = D as f64 / ctx.n0();
        let bound = self.max_shift * input.l0;
        let (l0, dt) = (input.l0, input.dt);
        let (near, vel) = (&*near, &p.velocity);
        shift.clear();
        shift.resize(n, SVector::zeros());
        shift.par_iter_mut().enumerate().for_each(|(i, s)| {
            if kind[i].is_fixed() {
                return;
            }
            let grad_c = ctx.pairs(i).fold(SVector::<f64, D>::zeros(), |acc, q| {
                if q.w > 0.0 {
                    acc + q.r_ij * (c * q.w / (q.r * q.r))
                } else {
                    acc
                }
            });
            let mut d = grad_c * (-self.coefficient.value(l0, vel[i].norm(), dt));
            if near[i] {
                let a = ctx_n.pairs(i).fold(SVector::<f64, D>::zeros(), |acc, q| {
                    if q.w > 0.0 {
                        acc + q.r_ij * (q.w / q.r)
                    } else {
                        acc
                    }
                });
                let norm = a.norm();
                if norm > NORMAL_FLOOR * ctx_n.n0() {
                    let normal = -a / norm;
                    d -= normal * normal.dot(&d);
                }
            }
            let len = d.norm();
            *s = if len > bound { d * (bound / len) } else { d };
        });
        Ok(())
    }
}

/// Fills `coef` (aligned with the list's pairs) with `g_ij . delta r_i` of the corrected
/// gradient's stencil for every shifted particle `i` (zero rows for the others).
fn taylor_coefficients<const D: usize, W: WeightFunction>(
    ctx: &OperatorContext<'_, D, W>,
    shift: &[SVector<f64, D>],
    coef: &mut Vec<f64>,
) {
    let list = ctx.list();
    coef.clear();
    coef.resize(list.num_pairs(), 0.0);
    let mut rows: Vec<&mut [f64]> = Vec::with_capacity(list.len());
    let mut rest = coef.as_mut_slice();
    for i in 0..list.len() {
        let (row, tail) = rest.split_at_mut(list.row_range(i).len());
        rows.push(row);
        rest = tail;
    }
    rows.into_par_iter()
        .enumerate()
        .for_each_init(Vec::new, |g, (i, row)| {
            if shift[i] == SVector::<f64, D>::zeros() {
                return;
            }
            CorrectedGradient.row_weights(ctx, i, g);
            for (c, gk) in row.iter_mut().zip(g.iter()) {
                *c = gk.dot(&shift[i]);
            }
        });
}

/// `phi_i += sum_j coef_ij (phi_j - phi_i)` for every particle, from the pre-correction values
/// (the increments go through `inc` first); neighbours `j` with `skip(j)` are left out. `zero`
/// is the zero of `T`.
fn correct_field<T, F>(
    list: &NeighborList,
    coef: &[f64],
    phi: &mut [T],
    inc: &mut Vec<T>,
    zero: T,
    skip: F,
) where
    T: Copy + Send + Sync + std::ops::Sub<Output = T> + std::ops::AddAssign,
    T: std::ops::Mul<f64, Output = T>,
    F: Fn(usize) -> bool + Sync,
{
    inc.clear();
    inc.resize(phi.len(), zero);
    let src = &*phi;
    inc.par_iter_mut().enumerate().for_each(|(i, d)| {
        let r = list.row_range(i);
        let mut acc = zero;
        for (&j, &c) in list.indices()[r.clone()].iter().zip(&coef[r]) {
            let j = j as usize;
            if c != 0.0 && !skip(j) {
                acc += (src[j] - src[i]) * c;
            }
        }
        *d = acc;
    });
    phi.par_iter_mut()
        .zip(inc.par_iter())
        .for_each(|(v, d)| *v += *d);
}

impl<const D: usize> Regularisation<D> for ParticleShifting {
    fn name(&self) -> &'static str {
        "particle shifting"
    }

    fn validate(&self) -> Result<(), StepError> {
        let a = match self.coefficient {
            ShiftCoefficient::Spacing { a } | ShiftCoefficient::Velocity { a } => a,
        };
        if !(a.is_finite() && a > 0.0) {
            return Err(StepError::InvalidParameter {
                name: "shifting coefficient A",
                value: format!("{a}"),
                hint: "A must be finite and > 0 (typically 0.1 - 0.3 for D = A l0^2, 2 - 8 for D = A l0 |u| dt)",
            });
        }
        if !(self.max_shift > 0.0 && self.max_shift <= 0.5) {
            return Err(StepError::InvalidParameter {
                name: "max_shift",
                value: format!("{}", self.max_shift),
                hint: "the bound on one step's shift is a fraction of l0 in (0, 0.5]; 0.1 is usual",
            });
        }
        Ok(())
    }

    fn acts_after_correction(&self) -> bool {
        true
    }

    /// Shifts the free particles and corrects velocity, the carried fields and optionally the
    /// pressure (module docs).
    fn after_correction<W: WeightFunction>(
        &self,
        input: &RegularisationInput<'_, W>,
        p: &mut Particles<D>,
        carried: &mut CarriedFields<'_, D>,
        work: &mut RegularisationWork<D>,
    ) -> Result<RegularisationStats, StepError> {
        let n = p.len();
        carried.validate(n)?;
        let mut shift = std::mem::take(&mut work.shift);
        let mut near = std::mem::take(&mut work.near_surface);
        let result = self.shifts(input, p, &mut shift, &mut near);
        work.near_surface = near;
        if let Err(e) = result {
            work.shift = shift;
            return Err(e);
        }
        let bound = self.max_shift * input.l0;
        let mut stats = RegularisationStats::default();
        let mut free = 0usize;
        let mut total = 0.0;
        for (s, k) in shift.iter().zip(&p.kind) {
            if k.is_fixed() {
                continue;
            }
            free += 1;
            let len = s.norm();
            total += len;
            stats.max_shift = stats.max_shift.max(len);
            stats.shifted += usize::from(len > 0.0);
            stats.limited += usize::from(len >= bound * (1.0 - 1e-12));
        }
        stats.mean_shift = if free > 0 { total / free as f64 } else { 0.0 };
        {
            let ctx = input.gradient_context(&p.position)?;
            taylor_coefficients(&ctx, &shift, &mut work.coef);
        }
        let (list, coef) = (input.list, &work.coef[..]);
        let zero = SVector::<f64, D>::zeros();
        correct_field(list, coef, &mut p.velocity, &mut work.vectors, zero, |_| {
            false
        });
        if self.correct_pressure {
            let kind = &p.kind;
            correct_field(list, coef, &mut p.pressure, &mut work.scalars, 0.0, |j| {
                kind[j] == ParticleKind::Dummy
            });
        }
        for (_, f) in carried.scalars.iter_mut() {
            correct_field(list, coef, f, &mut work.scalars, 0.0, |_| false);
        }
        for (_, f) in carried.vectors.iter_mut() {
            correct_field(list, coef, f, &mut work.vectors, zero, |_| false);
        }
        p.position
            .par_iter_mut()
            .zip(shift.par_iter())
            .for_each(|(x, s)| *x += s);
        work.shift = shift;
        Ok(stats)
    }
}
