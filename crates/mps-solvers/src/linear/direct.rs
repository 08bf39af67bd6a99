//! Direct sparse Cholesky solve through faer (the reference solver for 2-D and small systems).

use super::dot::{axpy, residual_from_product};
use super::solver::{check_dims, ensure_len, reported_tolerance, rhs_norm};
use super::{CsrMatrix, LinearOperator, LinearSolver, SolveStats, SolverError, SolverSettings};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::linalg::solvers::LltError;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};
use std::time::Instant;

/// Symbolic analysis and numeric storage kept while the sparsity pattern is unchanged.
struct Factor {
    n: usize,
    /// Copy of the CSR pattern (`row_ptr`, `col_idx`) in faer's index type: read as a CSC matrix it
    /// is `A^T`, which equals `A` for the symmetric matrices this solver accepts.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    scratch: MemBuffer,
    /// Whether `l_values` holds a valid numeric factorisation.
    numeric_ok: bool,
}

impl Factor {
    fn pattern_matches(&self, a: &CsrMatrix) -> bool {
        self.n == a.dim()
            && self.col_ptr == a.row_ptr()
            && self.row_idx.len() == a.col_idx().len()
            && self
                .row_idx
                .iter()
                .zip(a.col_idx())
                .all(|(&r, &c)| r == c as usize)
    }
}

/// Sparse direct solve `A = L L^T` with faer 0.24 (AMD ordering, simplicial or supernodal
/// factorisation chosen by faer), for symmetric positive definite [`CsrMatrix`] operators.
///
/// Only the lower triangle (`j <= i`) of the CSR matrix is read, so the matrix must be symmetric
/// (check with [`CsrMatrix::is_symmetric`] when unsure). [`prepare`](LinearSolver::prepare)
/// computes the symbolic analysis (ordering and elimination structure) when the pattern is new
/// and keeps it, together with the factor's storage and the faer workspace, while the pattern is
/// unchanged, so a refilled matrix pays only the numeric factorisation. After the triangular solves
/// the true residual `||b - A x||` is checked against the [`SolverSettings`] tolerance and up to
/// [`max_refinements`](Self::max_refinements) steps of iterative refinement
/// `x <- x + (L L^T)^{-1} (b - A x)` are taken; [`SolveStats::iterations`] counts them.
/// A non-positive pivot is [`SolverError::NotPositiveDefinite`]. The initial content of `x` is
/// ignored.
///
/// Memory: fill-in makes this expensive in 3-D (measured: about 1.4 GB and 10-23 s
/// for a 69k-unknown MPS pressure matrix); use it for 2-D, small systems and as the test oracle.
pub struct DirectCholesky {
    /// Tolerance of the residual check (`max_iterations` is not used; see `max_refinements`).
    pub settings: SolverSettings,
    /// Maximum number of iterative-refinement steps. Default 3.
    pub max_refinements: usize,
    /// Let faer use the rayon pool for the factorisation and solves (`Par::rayon(0)`); otherwise
    /// `Par::Seq`. Default `false`: faer's parallel kernels are not bitwise reproducible across
    /// thread counts (measured: the residual differed in the last bits between pools of 1 and 2
    /// threads), while `Par::Seq` is.
    pub parallel: bool,
    factor: Option<Factor>,
    r: Vec<f64>,
    d: Vec<f64>,
}

impl std::fmt::Debug for DirectCholesky {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DirectCholesky")
            .field("settings", &self.settings)
            .field("max_refinements", &self.max_refinements)
            .field("parallel", &self.parallel)
            .field("factor_len", &self.factor_len())
            .finish()
    }
}

impl Default for DirectCholesky {
    fn default() -> Self {
        Self::new(SolverSettings::default())
    }
}

fn backend<E: std::fmt::Debug>(e: E) -> SolverError {
    SolverError::Backend {
        message: format!("{e:?}"),
    }
}

impl DirectCholesky {
    /// A direct solver with the given residual tolerance.
    pub fn new(settings: SolverSettings) -> Self {
        Self {
            settings,
            max_refinements: 3,
            parallel: false,
            factor: None,
            r: Vec::new(),
            d: Vec::new(),
        }
    }

    /// Number of stored values of the Cholesky factor `L` (0 before the first factorisation);
    /// a measure of fill-in and memory (8 bytes each).
    pub fn factor_len(&self) -> usize {
        self.factor.as_ref().map_or(0, |f| f.l_values.len())
    }

    fn par(&self) -> Par {
        if self.parallel {
            Par::rayon(0)
        } else {
            Par::Seq
        }
    }

    /// Symbolic analysis of a new pattern.
    fn analyse(a: &CsrMatrix, par: Par) -> Result<Factor, SolverError> {
        let n = a.dim();
        let col_ptr: Vec<usize> = a.row_ptr().to_vec();
        let row_idx: Vec<usize> = a.col_idx().iter().map(|&c| c as usize).collect();
        // CsrMatrix guarantees sorted, in-range, consistent arrays, so `new_checked` holds.
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(backend)?;
        let req = StackReq::or(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        );
        let scratch = MemBuffer::try_new(req).map_err(backend)?;
        let len = symbolic.len_val();
        let mut l_values = Vec::new();
        l_values.try_reserve_exact(len).map_err(backend)?;
        l_values.resize(len, 0.0);
        Ok(Factor {
            n,
            col_ptr,
            row_idx,
            symbolic,
            l_values,
            scratch,
            numeric_ok: false,
        })
    }

    /// `rhs <- (L L^T)^{-1} rhs` with the current factor.
    fn solve_in_place(f: &mut Factor, rhs: &mut [f64], par: Par) {
        let n = f.n;
        let llt = LltRef::<'_, usize, f64>::new(&f.symbolic, &f.l_values);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            par,
            MemStack::new(&mut f.scratch),
        );
    }
}

impl LinearSolver for DirectCholesky {
    fn settings_mut(&mut self) -> Option<&mut SolverSettings> {
        Some(&mut self.settings)
    }
    fn name(&self) -> &'static str {
        "direct-cholesky"
    }

    fn prepare(&mut self, op: &dyn LinearOperator) -> Result<(), SolverError> {
        let a = op.as_csr().ok_or(SolverError::RequiresAssembledMatrix {
            who: "DirectCholesky",
        })?;
        // faer reads the rows as the columns of a CSC matrix: they must be sorted.
        let sorted;
        let a = if a.is_sorted() {
            a
        } else {
            sorted = a.to_sorted();
            &sorted
        };
        let par = self.par();
        let reuse = self.factor.as_ref().is_some_and(|f| f.pattern_matches(a));
        if !reuse {
            self.factor = None;
            self.factor = Some(Self::analyse(a, par)?);
        }
        let Some(f) = self.factor.as_mut() else {
            return Err(SolverError::Backend {
                message: "symbolic factorisation missing".into(),
            });
        };
        f.numeric_ok = false;
        let n = f.n;
        let mat = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, &f.col_ptr, None, &f.row_idx),
            a.values(),
        );
        f.symbolic
            .factorize_numeric_llt::<f64>(
                &mut f.l_values,
                mat,
                Side::Upper,
                LltRegularization::default(),
                par,
                MemStack::new(&mut f.scratch),
                Default::default(),
            )
            .map_err(|e| match e {
                LltError::NonPositivePivot { index } => {
                    SolverError::NotPositiveDefinite { pivot: index }
                }
            })?;
        f.numeric_ok = true;
        Ok(())
    }

    fn solve_prepared(
        &mut self,
        op: &dyn LinearOperator,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveStats, SolverError> {
        let start = Instant::now();
        let n = check_dims(op, b, x)?;
        self.settings.validate()?;
        if !self
            .factor
            .as_ref()
            .is_some_and(|f| f.numeric_ok && f.n == n)
        {
            self.prepare(op)?;
        }
        let Some(b_norm) = rhs_norm(b, x)? else {
            return Ok(SolveStats::trivial(start));
        };
        let par = self.par();
        let thr = self.settings.threshold(b_norm);
        ensure_len(&mut self.r, n);
        ensure_len(&mut self.d, n);
        let Some(f) = self.factor.as_mut() else {
            return Err(SolverError::Backend {
                message: "factorisation missing".into(),
            });
        };
        x.copy_from_slice(b);
        Self::solve_in_place(f, x, par);
        op.apply(x, &mut self.r);
        let mut rr = residual_from_product(b, &mut self.r);
        let mut refinements = 0;
        while rr.is_finite() && rr.sqrt() > thr && refinements < self.max_refinements {
            self.d.copy_from_slice(&self.r);
            Self::solve_in_place(f, &mut self.d, par);
            axpy(1.0, &self.d, x);
            op.apply(x, &mut self.r);
            rr = residual_from_product(b, &mut self.r);
            refinements += 1;
        }
        let rel = rr.sqrt() / b_norm;
        if rr.sqrt() <= thr {
            Ok(SolveStats {
                iterations: refinements,
                relative_residual: rel,
                seconds: start.elapsed().as_secs_f64(),
            })
        } else {
            Err(SolverError::NotConverged {
                iterations: refinements,
                relative_residual: rel,
                tolerance: reported_tolerance(&self.settings, b_norm),
                seconds: start.elapsed().as_secs_f64(),
            })
        }
    }
}
