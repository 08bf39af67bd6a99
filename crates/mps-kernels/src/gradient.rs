//! Gradient schemes of the MPS family, behind one trait.
//!
//! Every scheme writes the gradient of row `i` as a linear stencil
//! `<grad phi>_i = sum_j g_ij (phi_j - phihat_i)` with one vector `g_ij` (1/m) per neighbour.
//! The gradient of a scalar, the velocity-gradient tensor and the divergence are all evaluated
//! from that one stencil (see [`crate::vector_ops`]).

use crate::context::{OperatorContext, Pair};
use crate::error::{check_len, Result};
use crate::least_squares::{fit_values, with_fit};
use crate::weight::WeightFunction;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// A gradient discretisation `<grad phi>_i = sum_j g_ij (phi_j - phihat_i)`.
pub trait GradientScheme<const D: usize>: Sync {
    /// Fills `g` with the stencil vectors `g_ij` (1/m) of row `i`, one per neighbour-list entry
    /// of `i`, in list order.
    fn row_weights<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        g: &mut Vec<SVector<f64, D>>,
    );

    /// The reference value `phihat_i` subtracted from the neighbour values (default `phi_i`).
    fn reference_value<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        phi: &[f64],
    ) -> f64 {
        let _ = ctx;
        phi[i]
    }

    /// `<grad phi>_i` of one particle; `g` is scratch for the stencil. The default evaluates
    /// the stencil; schemes may override it with a cheaper direct formula of the same value.
    fn gradient_at<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        phi: &[f64],
        g: &mut Vec<SVector<f64, D>>,
    ) -> SVector<f64, D> {
        self.row_weights(ctx, i, g);
        let hat = self.reference_value(ctx, i, phi);
        ctx.list()
            .neighbors(i)
            .iter()
            .zip(g.iter())
            .fold(SVector::zeros(), |acc, (&j, gk)| {
                acc + gk * (phi[j as usize] - hat)
            })
    }

    /// Velocity-gradient tensor `L_i = sum_j (u_j - u_i) g_ij^T` (`L_ab = du_a/dx_b`) of one
    /// particle; `g` is scratch for the stencil. The default evaluates the stencil; schemes may
    /// override it with a single pass of the same value.
    fn vector_gradient_at<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        u: &[SVector<f64, D>],
        g: &mut Vec<SVector<f64, D>>,
    ) -> SMatrix<f64, D, D> {
        self.row_weights(ctx, i, g);
        let ui = u[i];
        ctx.list()
            .neighbors(i)
            .iter()
            .zip(g.iter())
            .fold(SMatrix::zeros(), |acc, (&j, gk)| {
                acc + (u[j as usize] - ui) * gk.transpose()
            })
    }

    /// Divergence `<div u>_i = tr L_i = sum_j (u_j - u_i) . g_ij` of one particle; `g` is
    /// scratch for the stencil. The default is the trace of
    /// [`vector_gradient_at`](Self::vector_gradient_at); schemes may override it with a cheaper
    /// pass of the same value.
    fn divergence_at<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        u: &[SVector<f64, D>],
        g: &mut Vec<SVector<f64, D>>,
    ) -> f64 {
        self.vector_gradient_at(ctx, i, u, g).trace()
    }

    /// Short name for reports.
    fn name(&self) -> &'static str;
}

/// The standard stencil vector `g0_ij = c r_ij w_ij / |r_ij|^2` (1/m) of a pair with `w > 0`,
/// `c = d / n0`: the one place of the formula for the stencil, the gradient sums and the
/// divergence.
#[inline]
fn standard_stencil<const D: usize>(p: &Pair<D>, c: f64) -> SVector<f64, D> {
    p.r_ij * (c * p.w / (p.r * p.r))
}

/// `sum_j (u_j - u_i) g0_ij^T` and the moment matrix `sum_j g0_ij r_ij^T` of the standard
/// stencil `g0_ij = (d/n0) r_ij w_ij / |r_ij|^2`, in one pass over the pairs of `i`.
#[inline]
fn standard_sums<const D: usize, W: WeightFunction>(
    ctx: &OperatorContext<'_, D, W>,
    i: usize,
    u: &[SVector<f64, D>],
) -> (SMatrix<f64, D, D>, SMatrix<f64, D, D>) {
    let c = D as f64 / ctx.n0();
    let ui = u[i];
    let mut a = SMatrix::<f64, D, D>::zeros();
    let mut m = SMatrix::<f64, D, D>::zeros();
    for p in ctx.pairs(i) {
        if p.w > 0.0 {
            let g0 = standard_stencil(&p, c);
            a += (u[p.j] - ui) * g0.transpose();
            m += g0 * p.r_ij.transpose();
        }
    }
    (a, m)
}

/// Standard MPS gradient (Koshizuka & Oka 1996):
/// `g_ij = (d / n0) r_ij w_ij / |r_ij|^2`.
#[derive(Debug, Clone, Copy, Default)]
pub struct StandardGradient;

impl<const D: usize> GradientScheme<D> for StandardGradient {
    fn row_weights<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        g: &mut Vec<SVector<f64, D>>,
    ) {
        let c = D as f64 / ctx.n0();
        g.clear();
        g.extend(ctx.pairs(i).map(|p| {
            if p.w > 0.0 {
                standard_stencil(&p, c)
            } else {
                SVector::zeros()
            }
        }));
    }
    fn vector_gradient_at<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        u: &[SVector<f64, D>],
        _g: &mut Vec<SVector<f64, D>>,
    ) -> SMatrix<f64, D, D> {
        standard_sums(ctx, i, u).0
    }
    /// The diagonal of `standard_sums`' `A` only (`D` products per pair instead of `2 D^2`),
    /// summed in the order of `trace`: bitwise the trace of the full tensor.
    fn divergence_at<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        u: &[SVector<f64, D>],
        _g: &mut Vec<SVector<f64, D>>,
    ) -> f64 {
        let c = D as f64 / ctx.n0();
        let ui = u[i];
        let mut diagonal = SVector::<f64, D>::zeros();
        for p in ctx.pairs(i) {
            if p.w > 0.0 {
                let g0 = standard_stencil(&p, c);
                diagonal += (u[p.j] - ui).component_mul(&g0);
            }
        }
        diagonal.iter().fold(0.0, |t, d| t + d)
    }
    fn name(&self) -> &'static str {
        "standard MPS"
    }
}

/// Minimum-value form for pressure (Koshizuka, Nobe & Oka 1998): the wrapped scheme's stencil
/// with `phihat_i = min(phi_i, min_j phi_j)` over the neighbours inside `r_e`, which keeps every
/// pair force repulsive and stabilises the pressure gradient.
#[derive(Debug, Clone, Copy, Default)]
pub struct MinimumValue<S = StandardGradient>(pub S);

impl<const D: usize, S: GradientScheme<D>> GradientScheme<D> for MinimumValue<S> {
    fn row_weights<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        g: &mut Vec<SVector<f64, D>>,
    ) {
        self.0.row_weights(ctx, i, g);
    }
    fn reference_value<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        phi: &[f64],
    ) -> f64 {
        ctx.pairs(i)
            .filter(|p| p.w > 0.0)
            .fold(phi[i], |m, p| m.min(phi[p.j]))
    }
    fn name(&self) -> &'static str {
        "minimum-value MPS"
    }
}

/// Corrected gradient with the inverse moment matrix (Khayyer & Gotoh 2011; Randles & Libersky
/// 1996): `g_ij = C_i (1/n0) r_ij w_ij / |r_ij|^2` with
/// `C_i = [(1/n0) sum_j w_ij r_ij r_ij^T / |r_ij|^2]^{-1}`. Exact for linear fields; first-order
/// accurate on disordered particles. Rows whose moment matrix is singular (isolated particles,
/// a one-sided free surface) or too ill-conditioned (`||C_i||_F |tr M_i| >= 100`, a few nearly
/// coplanar neighbours, see [`MAX_CORRECTION_CONDITION`]) fall back to the standard stencil.
#[derive(Debug, Clone, Copy, Default)]
pub struct CorrectedGradient;

impl<const D: usize> GradientScheme<D> for CorrectedGradient {
    fn row_weights<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        g: &mut Vec<SVector<f64, D>>,
    ) {
        StandardGradient.row_weights(ctx, i, g);
        // With the standard vectors g0_ij = (d/n0) r w / r^2, the moment matrix is
        // sum_j g0_ij r_ij^T / d, and C_i g0_ij / d is the corrected stencil.
        let mut moment = SMatrix::<f64, D, D>::zeros();
        for (gk, p) in g.iter().zip(ctx.pairs(i)) {
            moment += gk * p.r_ij.transpose();
        }
        if let Some(inv) = correction(&moment) {
            for gk in g.iter_mut() {
                *gk = inv * *gk;
            }
        }
    }
    /// One pass: `L_i = A_i C_i^T` with `A_i = sum_j (u_j - u_i) g0_ij^T` and the corrected
    /// stencil `g_ij = C_i g0_ij`.
    fn vector_gradient_at<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        u: &[SVector<f64, D>],
        _g: &mut Vec<SVector<f64, D>>,
    ) -> SMatrix<f64, D, D> {
        let (a, moment) = standard_sums(ctx, i, u);
        match correction(&moment) {
            Some(inv) => a * inv.transpose(),
            None => a,
        }
    }
    fn name(&self) -> &'static str {
        "corrected MPS"
    }
}

/// Largest conditioning figure `||C||_F |tr M|` of a moment matrix `M` (with `C = M^-1`)
/// for which the corrected gradient is used. The figure does not depend on the number of
/// neighbours, only on the shape of the neighbourhood: `D^1.5` (2.8 in 2-D, 5.2 in 3-D) for any
/// support whose moment matrix is isotropic (a full or half-space lattice neighbourhood). A
/// much larger one means
/// a degenerate neighbourhood (a particle with a few, nearly coplanar neighbours), where `C`
/// would amplify the velocity differences: in the FSW Model 1 run a top-surface particle with
/// three neighbours got a one-step strain rate of 3.4e5 1/s (against about 300 1/s around it),
/// and its plastic heat raised it by 1 270 K in one step. Such rows keep the standard stencil.
pub const MAX_CORRECTION_CONDITION: f64 = 100.0;

/// The inverse `C_i` of a moment matrix, or `None` where it is singular or too ill-conditioned
/// (`||C|| |tr M| >= MAX_CORRECTION_CONDITION`: a degenerate neighbourhood), where the
/// standard stencil is kept.
#[inline]
fn correction<const D: usize>(moment: &SMatrix<f64, D, D>) -> Option<SMatrix<f64, D, D>> {
    let scale = moment.trace().abs();
    let inv = moment.try_inverse()?;
    (scale > 0.0 && inv.norm() * scale < MAX_CORRECTION_CONDITION).then_some(inv)
}

/// Least-squares gradient (LSMPS type A, Tamai & Koshizuka 2014) with monomials up to second
/// order: `g_ij = (1/r_e) [M^{-1} p_j w_ij]_{0..d}` (the `least_squares` module). Exact for
/// quadratic fields, second-order accurate on disordered particles. Rows with a singular moment
/// matrix fall back to [`CorrectedGradient`].
#[derive(Debug, Clone, Copy, Default)]
pub struct LeastSquaresGradient;

impl<const D: usize> GradientScheme<D> for LeastSquaresGradient {
    fn row_weights<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        g: &mut Vec<SVector<f64, D>>,
    ) {
        let inv_re = 1.0 / ctx.r_e();
        let fitted = with_fit(ctx, i, |fit| {
            g.clear();
            g.extend(
                fit.iter()
                    .map(|s| SVector::<f64, D>::from_fn(|a, _| s[a] * inv_re)),
            );
        });
        if fitted.is_none() {
            CorrectedGradient.row_weights(ctx, i, g);
        }
    }
    fn gradient_at<W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        i: usize,
        phi: &[f64],
        g: &mut Vec<SVector<f64, D>>,
    ) -> SVector<f64, D> {
        match fit_values(ctx, i, phi) {
            Some(c) => SVector::<f64, D>::from_fn(|a, _| c[a] / ctx.r_e()),
            None => CorrectedGradient.gradient_at(ctx, i, phi, g),
        }
    }
    fn name(&self) -> &'static str {
        "least squares"
    }
}

/// `<grad phi>_i` (units of `phi` per m) of every particle with `scheme`, into `out`.
pub fn gradient<const D: usize, W: WeightFunction, S: GradientScheme<D>>(
    ctx: &OperatorContext<'_, D, W>,
    scheme: &S,
    phi: &[f64],
    out: &mut [SVector<f64, D>],
) -> Result<()> {
    check_len("scalar field", ctx.len(), phi.len())?;
    check_len("gradient output", ctx.len(), out.len())?;
    out.par_iter_mut()
        .enumerate()
        .for_each_init(Vec::new, |g, (i, o)| {
            *o = scheme.gradient_at(ctx, i, phi, g)
        });
    Ok(())
}
