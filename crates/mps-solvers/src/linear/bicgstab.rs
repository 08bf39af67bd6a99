//! Preconditioned BiCGStab for non-symmetric systems.

use super::dot::{axpy, axpy_norm2, bicgstab_direction, dot_unchecked, residual_from_product};
use super::precond::{Identity, Jacobi, Preconditioner};
use super::solver::{
    begin_krylov, ensure_len, first_non_finite, preconditioned_name, reported_tolerance,
};
use super::{BreakdownKind, LinearOperator, LinearSolver, SolveStats, SolverError, SolverSettings};

/// Right-preconditioned BiCGStab (van der Vorst 1992) with preconditioner `P`, for general
/// (non-symmetric) non-singular `A`, e.g. convection-diffusion or non-symmetric MPS stencils.
///
/// Starting from the caller's `x_0` with `r_0 = b - A x_0` and shadow residual `r_hat = r_0`:
///
/// ```text
/// rho_k = r_hat . r_k
/// p_k   = r_k + (rho_k / rho_{k-1}) (alpha_{k-1} / omega_{k-1}) (p_{k-1} - omega_{k-1} v_{k-1})
///         (p_0 = r_0)
/// y = M^{-1} p_k,  v_k = A y,  alpha_k = rho_k / (r_hat . v_k)
/// s = r_k - alpha_k v_k,  x <- x + alpha_k y          (stop here if ||s|| is small enough)
/// y = M^{-1} s,  t = A y,  omega_k = (t . s) / (t . t)
/// x <- x + omega_k y,  r_{k+1} = s - omega_k t
/// ```
///
/// One iteration costs two operator and two preconditioner applications. The same stopping test,
/// true-residual confirmation (restarting with a fresh shadow residual if it fails) and
/// deterministic reductions as [`Pcg`](super::Pcg) are used. Vanishing `rho`, `r_hat . v`, `t . t`
/// or `omega` is a [`SolverError::Breakdown`].
#[derive(Clone, Debug)]
pub struct BiCgStab<P> {
    /// Stopping criteria.
    pub settings: SolverSettings,
    precond: P,
    r: Vec<f64>,
    r_hat: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    y: Vec<f64>,
    t: Vec<f64>,
}

impl<P: Preconditioner> BiCgStab<P> {
    /// BiCGStab with the given settings and preconditioner.
    pub fn new(settings: SolverSettings, precond: P) -> Self {
        Self {
            settings,
            precond,
            r: Vec::new(),
            r_hat: Vec::new(),
            p: Vec::new(),
            v: Vec::new(),
            y: Vec::new(),
            t: Vec::new(),
        }
    }

    /// The preconditioner.
    pub fn preconditioner(&self) -> &P {
        &self.precond
    }
}

preconditioned_constructors!(BiCgStab, "BiCGStab");

impl<P: Preconditioner> LinearSolver for BiCgStab<P> {
    fn settings_mut(&mut self) -> Option<&mut SolverSettings> {
        Some(&mut self.settings)
    }
    fn name(&self) -> &'static str {
        preconditioned_name(
            [
                "bicgstab-jacobi",
                "bicgstab-ic0",
                "bicgstab",
                "bicgstab-preconditioned",
            ],
            self.precond.name(),
        )
    }

    fn prepare(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError> {
        self.precond.setup(op)
    }

    fn solve_prepared(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveStats, SolverError> {
        let run = begin_krylov(op, b, x, &self.settings, &mut self.precond)?;
        if let Some(done) = run.done() {
            return Ok(done);
        }
        let (start, n, b_norm, thr) = (run.start, run.n, run.b_norm, run.threshold);
        let stats = |it: usize, rr: f64| run.stats(it, rr);
        let breakdown = |kind: BreakdownKind, it: usize, rr: f64| SolverError::Breakdown {
            kind,
            iterations: it,
            relative_residual: rr.sqrt() / b_norm,
        };
        // A scalar the iteration divides by: finite and non-zero, else a breakdown of `kind`.
        let divisor = |value: f64, kind: BreakdownKind, it: usize, rr: f64| {
            if !value.is_finite() {
                Err(breakdown(BreakdownKind::NonFinite, it, rr))
            } else if value == 0.0 {
                Err(breakdown(kind, it, rr))
            } else {
                Ok(value)
            }
        };
        for w in [
            &mut self.r,
            &mut self.r_hat,
            &mut self.p,
            &mut self.v,
            &mut self.y,
            &mut self.t,
        ] {
            ensure_len(w, n);
        }
        let (r, r_hat, p, v, y, t) = (
            &mut self.r,
            &mut self.r_hat,
            &mut self.p,
            &mut self.v,
            &mut self.y,
            &mut self.t,
        );
        let precond = &self.precond;

        op.apply(x, r);
        let mut rr = residual_from_product(b, r);
        if !rr.is_finite() {
            return Err(SolverError::NonFinite {
                what: "initial guess x (or operator output)",
                index: first_non_finite(x),
            });
        }
        if rr.sqrt() <= thr {
            return Ok(stats(0, rr));
        }
        r_hat.copy_from_slice(r);
        let mut fresh = true;
        let (mut rho_old, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
        for it in 1..=self.settings.max_iterations {
            let rho = divisor(dot_unchecked(r_hat, r), BreakdownKind::RhoZero, it, rr)?;
            if fresh {
                p.copy_from_slice(r);
                fresh = false;
            } else {
                let beta = (rho / rho_old) * (alpha / omega);
                bicgstab_direction(r, beta, omega, v, p);
            }
            precond.apply(p, y);
            op.apply(y, v);
            let rv = divisor(
                dot_unchecked(r_hat, v),
                BreakdownKind::AlphaDenominatorZero,
                it,
                rr,
            )?;
            alpha = rho / rv;
            // s = r - alpha v (in r), x += alpha M^-1 p.
            let ss = axpy_norm2(-alpha, v, r);
            axpy(alpha, y, x);
            let mut converged = ss.sqrt() <= thr;
            rr = ss;
            if !converged {
                precond.apply(r, y);
                op.apply(y, t);
                let tt = divisor(dot_unchecked(t, t), BreakdownKind::OmegaZero, it, rr)?;
                omega = dot_unchecked(t, r) / tt;
                axpy(omega, y, x);
                rr = axpy_norm2(-omega, t, r);
                if !rr.is_finite() {
                    return Err(breakdown(BreakdownKind::NonFinite, it, f64::NAN));
                }
                converged = rr.sqrt() <= thr;
                if !converged && omega == 0.0 {
                    return Err(breakdown(BreakdownKind::OmegaZero, it, rr));
                }
            }
            if converged {
                // Confirm with the true residual b - A x (into t).
                op.apply(x, t);
                let rr_true = residual_from_product(b, t);
                if rr_true.sqrt() <= thr {
                    return Ok(stats(it, rr_true));
                }
                r.copy_from_slice(t);
                r_hat.copy_from_slice(t);
                rr = rr_true;
                fresh = true;
            }
            rho_old = rho;
        }
        op.apply(x, t);
        let rr_true = residual_from_product(b, t);
        Err(SolverError::NotConverged {
            iterations: self.settings.max_iterations,
            relative_residual: rr_true.sqrt() / b_norm,
            tolerance: reported_tolerance(&self.settings, b_norm),
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}
