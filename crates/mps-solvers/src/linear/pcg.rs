//! Preconditioned conjugate gradient for symmetric positive definite systems.

use super::dot::{cg_update, dot_unchecked, residual_from_product, xpby};
use super::multi::{self, MAX_K};
use super::precond::{Identity, Jacobi, Preconditioner};
use super::solver::{
    begin_krylov, check_multi_dims, ensure_len, first_non_finite, preconditioned_name,
    ready_preconditioner, reported_tolerance,
};
use super::Ic0;
use super::{LinearOperator, LinearSolver, SolveStats, SolverError, SolverSettings};
use std::time::Instant;

/// Preconditioned conjugate gradient (Hestenes & Stiefel 1952) with preconditioner `P`.
///
/// For SPD `A` and SPD `M`, starting from the caller's `x_0` (warm start):
///
/// ```text
/// r_0 = b - A x_0,  z_0 = M^{-1} r_0,  p_0 = z_0
/// alpha_k = (r_k . z_k) / (p_k . A p_k)
/// x_{k+1} = x_k + alpha_k p_k,   r_{k+1} = r_k - alpha_k A p_k
/// z_{k+1} = M^{-1} r_{k+1},  beta_k = (r_{k+1} . z_{k+1}) / (r_k . z_k)
/// p_{k+1} = z_{k+1} + beta_k p_k
/// ```
///
/// It stops when `||r_k|| <= max(rtol ||b||, atol)`; the true residual `b - A x` is then computed
/// once more and, should rounding have let the recursive residual drift below the true one, the
/// iteration restarts from the true residual. All reductions are the fixed-tree dot products of
/// [`dot`](super::dot), so results are bitwise independent of the number of rayon threads. One
/// iteration costs one operator application, one preconditioner application, two dot products and
/// three vector updates; the four work vectors are allocated once and reused.
#[derive(Clone, Debug)]
pub struct Pcg<P> {
    /// Stopping criteria.
    pub settings: SolverSettings,
    precond: P,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

impl<P: Preconditioner> Pcg<P> {
    /// PCG with the given settings and preconditioner.
    pub fn new(settings: SolverSettings, precond: P) -> Self {
        Self {
            settings,
            precond,
            r: Vec::new(),
            z: Vec::new(),
            p: Vec::new(),
            q: Vec::new(),
        }
    }

    /// The preconditioner (e.g. to read [`Ic0::shift`]).
    pub fn preconditioner(&self) -> &P {
        &self.precond
    }

    /// Mutable access to the preconditioner's settings.
    pub fn preconditioner_mut(&mut self) -> &mut P {
        &mut self.precond
    }
}

preconditioned_constructors!(Pcg, "CG", ic0);

impl<P: Preconditioner> LinearSolver for Pcg<P> {
    fn settings_mut(&mut self) -> Option<&mut SolverSettings> {
        Some(&mut self.settings)
    }
    fn name(&self) -> &'static str {
        preconditioned_name(["pcg-jacobi", "pcg-ic0", "cg", "pcg"], self.precond.name())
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
        for v in [&mut self.r, &mut self.z, &mut self.p, &mut self.q] {
            ensure_len(v, n);
        }
        let (r, z, p, q) = (&mut self.r, &mut self.z, &mut self.p, &mut self.q);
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
        // (Re)start from the residual in `r`: z = M^-1 r, p = z.
        let restart = |r: &[f64], z: &mut [f64], p: &mut [f64], it: usize, rr: f64| {
            precond.apply(r, z);
            let rz = dot_unchecked(r, z);
            if !rz.is_finite() || rz <= 0.0 {
                return Err(SolverError::Breakdown {
                    kind: if rz.is_finite() {
                        super::BreakdownKind::IndefinitePreconditioner
                    } else {
                        super::BreakdownKind::NonFinite
                    },
                    iterations: it,
                    relative_residual: rr.sqrt() / b_norm,
                });
            }
            p.copy_from_slice(z);
            Ok(rz)
        };
        let mut rz = restart(r, z, p, 0, rr)?;
        for it in 1..=self.settings.max_iterations {
            op.apply(p, q);
            let pq = dot_unchecked(p, q);
            if !pq.is_finite() || pq <= 0.0 {
                return Err(SolverError::Breakdown {
                    kind: if pq.is_finite() {
                        super::BreakdownKind::IndefiniteOperator
                    } else {
                        super::BreakdownKind::NonFinite
                    },
                    iterations: it,
                    relative_residual: rr.sqrt() / b_norm,
                });
            }
            let alpha = rz / pq;
            rr = cg_update(alpha, p, q, x, r);
            if !rr.is_finite() {
                return Err(SolverError::Breakdown {
                    kind: super::BreakdownKind::NonFinite,
                    iterations: it,
                    relative_residual: f64::NAN,
                });
            }
            if rr.sqrt() <= thr {
                // Confirm with the true residual b - A x (into q).
                op.apply(x, q);
                let rr_true = residual_from_product(b, q);
                if rr_true.sqrt() <= thr {
                    return Ok(stats(it, rr_true));
                }
                r.copy_from_slice(q);
                rr = rr_true;
                rz = restart(r, z, p, it, rr)?;
                continue;
            }
            precond.apply(r, z);
            let rz_new = dot_unchecked(r, z);
            if !rz_new.is_finite() || rz_new <= 0.0 {
                return Err(SolverError::Breakdown {
                    kind: if rz_new.is_finite() {
                        super::BreakdownKind::IndefinitePreconditioner
                    } else {
                        super::BreakdownKind::NonFinite
                    },
                    iterations: it,
                    relative_residual: rr.sqrt() / b_norm,
                });
            }
            xpby(z, rz_new / rz, p);
            rz = rz_new;
        }
        // Report the true residual of the last iterate.
        op.apply(x, q);
        let rr_true = residual_from_product(b, q);
        Err(SolverError::NotConverged {
            iterations: self.settings.max_iterations,
            relative_residual: rr_true.sqrt() / b_norm,
            tolerance: reported_tolerance(&self.settings, b_norm),
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    fn solve_prepared_multi(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
        k: usize,
        stats: &mut [SolveStats],
    ) -> Result<(), SolverError> {
        let start = Instant::now();
        let n = check_multi_dims(op, b, x, k, stats.len())?;
        ready_preconditioner(op, n, &self.settings, &mut self.precond)?;
        let b_norm2 = multi::dots(b, b, k);
        let mut thr = [0.0; MAX_K];
        let mut b_norm = [0.0; MAX_K];
        for c in 0..k {
            b_norm[c] = b_norm2[c].sqrt();
            if !b_norm[c].is_finite() {
                return Err(SolverError::NonFinite {
                    what: "right-hand side b",
                    index: first_non_finite(b),
                });
            }
            thr[c] = self.settings.threshold(b_norm[c]);
        }
        for v in [&mut self.r, &mut self.z, &mut self.p, &mut self.q] {
            ensure_len(v, n * k);
        }
        let (r, z, p, q) = (&mut self.r, &mut self.z, &mut self.p, &mut self.q);
        let precond = &self.precond;
        // A component with b = 0 has the solution 0 and is done at once.
        for c in 0..k {
            if b_norm[c] == 0.0 {
                for row in x.chunks_exact_mut(k) {
                    row[c] = 0.0;
                }
            }
        }
        op.apply_multi(x, r, k);
        let mut rr = multi::residual_from_product(b, r, k);
        let mut done = [true; MAX_K];
        let mut iters = [0usize; MAX_K];
        for c in 0..k {
            if !rr[c].is_finite() {
                return Err(SolverError::NonFinite {
                    what: "initial guess x (or operator output)",
                    index: first_non_finite(x),
                });
            }
            done[c] = b_norm[c] == 0.0 || rr[c].sqrt() <= thr[c];
        }
        let rel = |rr: f64, c: usize| {
            if b_norm[c] > 0.0 {
                rr.sqrt() / b_norm[c]
            } else {
                0.0
            }
        };
        let breakdown = |kind, it: usize, rr: f64, c: usize| SolverError::Breakdown {
            kind,
            iterations: it,
            relative_residual: rel(rr, c),
        };
        let kind_of = |v: f64, indefinite| {
            if v.is_finite() {
                indefinite
            } else {
                super::BreakdownKind::NonFinite
            }
        };
        let mut rz = [0.0; MAX_K];
        let mut it = 0;
        if done[..k].iter().any(|d| !d) {
            precond.apply_multi(r, z, k);
            let rz0 = multi::dots(r, z, k);
            for c in (0..k).filter(|&c| !done[c]) {
                if !rz0[c].is_finite() || rz0[c] <= 0.0 {
                    return Err(breakdown(
                        kind_of(rz0[c], super::BreakdownKind::IndefinitePreconditioner),
                        0,
                        rr[c],
                        c,
                    ));
                }
                rz[c] = rz0[c];
            }
            p.copy_from_slice(z);
        }
        while done[..k].iter().any(|d| !d) {
            if it >= self.settings.max_iterations {
                let c = (0..k).find(|&c| !done[c]).unwrap_or(0);
                op.apply_multi(x, q, k);
                let rr_true = multi::residual_from_product(b, q, k);
                return Err(SolverError::NotConverged {
                    iterations: it,
                    relative_residual: rel(rr_true[c], c),
                    tolerance: reported_tolerance(&self.settings, b_norm[c]),
                    seconds: start.elapsed().as_secs_f64(),
                });
            }
            it += 1;
            op.apply_multi(p, q, k);
            let pq = multi::dots(p, q, k);
            let mut alpha = [0.0; MAX_K];
            for c in (0..k).filter(|&c| !done[c]) {
                if !pq[c].is_finite() || pq[c] <= 0.0 {
                    return Err(breakdown(
                        kind_of(pq[c], super::BreakdownKind::IndefiniteOperator),
                        it,
                        rr[c],
                        c,
                    ));
                }
                alpha[c] = rz[c] / pq[c];
            }
            let rr_new = multi::cg_update(&alpha, p, q, x, r, k);
            let mut converged_now = false;
            for c in (0..k).filter(|&c| !done[c]) {
                rr[c] = rr_new[c];
                iters[c] = it;
                if !rr[c].is_finite() {
                    return Err(breakdown(super::BreakdownKind::NonFinite, it, f64::NAN, c));
                }
                converged_now |= rr[c].sqrt() <= thr[c];
            }
            if converged_now {
                // Confirm against the true residual b - A x (all components at once).
                op.apply_multi(x, q, k);
                let rr_true = multi::dots_residual(b, q, k);
                let mut restart = false;
                for c in 0..k {
                    if done[c] || rr[c].sqrt() > thr[c] {
                        continue;
                    }
                    if rr_true[c].sqrt() <= thr[c] {
                        done[c] = true;
                        rr[c] = rr_true[c];
                    } else {
                        restart = true;
                    }
                }
                if restart {
                    // Restart the unfinished components from the true residual.
                    r.copy_from_slice(q);
                    let rr_all = multi::residual_from_product(b, r, k);
                    precond.apply_multi(r, z, k);
                    let rz0 = multi::dots(r, z, k);
                    for c in 0..k {
                        if done[c] {
                            continue;
                        }
                        rr[c] = rr_all[c];
                        if !rz0[c].is_finite() || rz0[c] <= 0.0 {
                            return Err(breakdown(
                                kind_of(rz0[c], super::BreakdownKind::IndefinitePreconditioner),
                                it,
                                rr[c],
                                c,
                            ));
                        }
                        rz[c] = rz0[c];
                    }
                    let keep = [0.0; MAX_K];
                    multi::xpby(z, &keep, p, k);
                    continue;
                }
                if done[..k].iter().all(|&d| d) {
                    break;
                }
            }
            precond.apply_multi(r, z, k);
            let rz_new = multi::dots(r, z, k);
            let mut beta = [0.0; MAX_K];
            for c in (0..k).filter(|&c| !done[c]) {
                if !rz_new[c].is_finite() || rz_new[c] <= 0.0 {
                    return Err(breakdown(
                        kind_of(rz_new[c], super::BreakdownKind::IndefinitePreconditioner),
                        it,
                        rr[c],
                        c,
                    ));
                }
                beta[c] = rz_new[c] / rz[c];
                rz[c] = rz_new[c];
            }
            multi::xpby(z, &beta, p, k);
        }
        let seconds = start.elapsed().as_secs_f64();
        for c in 0..k {
            stats[c] = SolveStats {
                iterations: iters[c],
                relative_residual: rel(rr[c], c),
                seconds,
            };
        }
        Ok(())
    }
}
