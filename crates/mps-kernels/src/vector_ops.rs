//! Operators on vector fields built from a gradient stencil: divergence, velocity-gradient
//! tensor, strain-rate tensor and equivalent strain rate.

use crate::context::OperatorContext;
use crate::error::{check_len, Result};
use crate::gradient::GradientScheme;
use crate::weight::WeightFunction;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// Velocity-gradient tensor `L_i` (1/s for a velocity in m/s), `L_ab = du_a/dx_b`:
/// `L_i = sum_j (u_j - u_i) g_ij^T` with the stencil `g_ij` of `scheme`.
pub fn velocity_gradient<const D: usize, W: WeightFunction, S: GradientScheme<D>>(
    ctx: &OperatorContext<'_, D, W>,
    scheme: &S,
    u: &[SVector<f64, D>],
    out: &mut [SMatrix<f64, D, D>],
) -> Result<()> {
    velocity_gradient_where(ctx, scheme, u, |_| true, out)
}

/// [`velocity_gradient`] on the rows where `needed(i)` holds, the zero tensor on the others: for
/// a caller that reads only some rows (the viscosity of a wall particle is read only by its
/// pairs with the fluid).
pub fn velocity_gradient_where<const D: usize, W, S, F>(
    ctx: &OperatorContext<'_, D, W>,
    scheme: &S,
    u: &[SVector<f64, D>],
    needed: F,
    out: &mut [SMatrix<f64, D, D>],
) -> Result<()>
where
    W: WeightFunction,
    S: GradientScheme<D>,
    F: Fn(usize) -> bool + Sync,
{
    rows_where(
        ("velocity-gradient output", ctx.len(), u.len()),
        needed,
        SMatrix::zeros(),
        out,
        |i, g| scheme.vector_gradient_at(ctx, i, u, g),
    )
}

/// Divergence `<div u>_i = sum_j (u_j - u_i) . g_ij` (1/s for a velocity in m/s), the trace of
/// the velocity gradient; for the standard scheme this is
/// `(d/n0) sum_j (u_j - u_i) . r_ij w_ij / |r_ij|^2`.
pub fn divergence<const D: usize, W: WeightFunction, S: GradientScheme<D>>(
    ctx: &OperatorContext<'_, D, W>,
    scheme: &S,
    u: &[SVector<f64, D>],
    out: &mut [f64],
) -> Result<()> {
    divergence_where(ctx, scheme, u, |_| true, out)
}

/// [`divergence`] on the rows where `needed(i)` holds, `0` on the others: for a caller that
/// reads only some rows (the pressure source reads only the unknowns of the pressure equation).
pub fn divergence_where<const D: usize, W, S, F>(
    ctx: &OperatorContext<'_, D, W>,
    scheme: &S,
    u: &[SVector<f64, D>],
    needed: F,
    out: &mut [f64],
) -> Result<()>
where
    W: WeightFunction,
    S: GradientScheme<D>,
    F: Fn(usize) -> bool + Sync,
{
    rows_where(
        ("divergence output", ctx.len(), u.len()),
        needed,
        0.0,
        out,
        |i, g| scheme.divergence_at(ctx, i, u, g),
    )
}

/// `out[i] = row(i, scratch)` where `needed(i)`, `zero` elsewhere, one task per row with its
/// own stencil scratch; `(what, n, n_u)` names the output and the lengths the context (`n`) and
/// the vector field (`n_u`) have.
fn rows_where<const D: usize, T: Copy + Send + Sync>(
    (what, n, n_u): (&'static str, usize, usize),
    needed: impl Fn(usize) -> bool + Sync,
    zero: T,
    out: &mut [T],
    row: impl Fn(usize, &mut Vec<SVector<f64, D>>) -> T + Sync,
) -> Result<()> {
    check_len("vector field", n, n_u)?;
    check_len(what, n, out.len())?;
    out.par_iter_mut()
        .enumerate()
        .for_each_init(Vec::new, |g, (i, o)| {
            *o = if needed(i) { row(i, g) } else { zero }
        });
    Ok(())
}

/// Strain-rate tensor `eps = (L + L^T) / 2` (1/s) of a velocity-gradient tensor `L`.
#[inline]
pub fn strain_rate<const D: usize>(l: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    (l + l.transpose()) * 0.5
}

/// Equivalent (von Mises) strain rate `epsdot = sqrt(2/3 eps_ij eps_ij)` (1/s) of a strain-rate
/// tensor.
#[inline]
pub fn equivalent_strain_rate<const D: usize>(eps: &SMatrix<f64, D, D>) -> f64 {
    (2.0 / 3.0 * eps.component_mul(eps).sum()).sqrt()
}

/// Equivalent strain rate of every particle from its velocity-gradient tensor, into `out`.
pub fn equivalent_strain_rates<const D: usize>(
    velocity_gradients: &[SMatrix<f64, D, D>],
    out: &mut [f64],
) -> Result<()> {
    check_len("strain-rate output", velocity_gradients.len(), out.len())?;
    out.par_iter_mut()
        .zip(velocity_gradients.par_iter())
        .for_each(|(o, l)| *o = equivalent_strain_rate(&strain_rate(l)));
    Ok(())
}
