//! The operator accuracy study shared by `operator_accuracy` and `accuracy_vs_speed`: the test
//! field, the perturbed lattices, and one evaluation of a gradient or Laplacian scheme with its
//! error and wall time.

// Shared by several examples, each of which uses a part.
#![allow(dead_code)]

use mps_fsw::mps_kernels::*;
use nalgebra::SVector;
use std::f64::consts::PI;
use std::time::Instant;

/// Uniform numbers in [-1, 1) from a seeded 64-bit LCG (reproducible, no dependency).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[derive(Clone, Copy, PartialEq)]
/// The schemes compared.
pub enum Op {
    GradMps,
    GradCorrected,
    GradLsq,
    LapMps,
    LapLsq,
}

impl Op {
    pub const ALL: [Op; 5] = [
        Op::GradMps,
        Op::GradCorrected,
        Op::GradLsq,
        Op::LapMps,
        Op::LapLsq,
    ];
    /// Name as in the reference CSV.
    pub fn key(self) -> &'static str {
        match self {
            Op::GradMps => "grad_mps",
            Op::GradCorrected => "grad_cmps",
            Op::GradLsq => "grad_lsmps",
            Op::LapMps => "lap_mps",
            Op::LapLsq => "lap_lsmps",
        }
    }
    pub fn describe(self) -> &'static str {
        match self {
            Op::GradMps => "standard MPS gradient, w = r_e/r - 1, r_e = 2.1 l0",
            Op::GradCorrected => {
                "corrected (inverse moment matrix) gradient, w = r_e/r - 1, r_e = 2.1 l0"
            }
            Op::GradLsq => {
                "least-squares (LSMPS-A, 2nd order) gradient, w = (1 - r/r_e)^2, r_e = 3.1 l0"
            }
            Op::LapMps => "standard MPS Laplacian 2d/(lambda n0), w = r_e/r - 1, r_e = 3.1 l0",
            Op::LapLsq => {
                "least-squares (LSMPS-A, 2nd order) Laplacian, w = (1 - r/r_e)^2, r_e = 3.1 l0"
            }
        }
    }
    fn re(self) -> f64 {
        match self {
            Op::GradMps | Op::GradCorrected => 2.1,
            _ => 3.1,
        }
    }
}

/// One evaluation: errors over the inner particles and the wall time.
pub struct Row {
    pub dim: usize,
    pub op: Op,
    pub eps: f64,
    pub n: usize,
    pub l0: f64,
    pub rel_l2: f64,
    pub rel_linf: f64,
    pub order: Option<f64>,
    pub ms: f64,
    pub particles: usize,
}

fn field<const D: usize>(p: &SVector<f64, D>) -> (f64, SVector<f64, D>, f64) {
    let k = 2.0 * PI;
    let s: Vec<f64> = (0..D).map(|a| (k * p[a]).sin()).collect();
    let c: Vec<f64> = (0..D).map(|a| (k * p[a]).cos()).collect();
    let phi: f64 = s.iter().product();
    let grad = SVector::<f64, D>::from_fn(|a, _| {
        k * c[a] * (0..D).filter(|&b| b != a).map(|b| s[b]).product::<f64>()
    });
    (phi, grad, -(D as f64) * k * k * phi)
}

/// Evaluates `op` on the `n`-per-unit-length lattice perturbed by `eps l0`.
pub fn study<const D: usize>(op: Op, n: usize, eps: f64) -> Row {
    let l0 = 1.0 / n as f64;
    let mut rng = Lcg(12345 + n as u64);
    let pos: Vec<SVector<f64, D>> = regular_lattice::<D>([n + 1; D], l0, SVector::zeros())
        .expect("valid lattice")
        .into_iter()
        .map(|p| p.map(|x| x + eps * l0 * rng.next()))
        .collect();
    let re = op.re() * l0;
    let list = NeighborSearch::<D>::new(re)
        .and_then(|mut s| s.build(&pos))
        .expect("neighbour search");
    let eval: Vec<usize> = (0..pos.len())
        .filter(|&i| pos[i].iter().all(|&x| (0.3..=0.7).contains(&x)))
        .collect();
    let exact: Vec<_> = pos.iter().map(field).collect();
    let phi: Vec<f64> = exact.iter().map(|e| e.0).collect();
    let start = Instant::now();
    let errors: Vec<(f64, f64)> = match op {
        Op::GradMps | Op::GradCorrected | Op::GradLsq => {
            let mut g = vec![SVector::<f64, D>::zeros(); pos.len()];
            match op {
                Op::GradMps => run_grad(
                    &pos,
                    &list,
                    InverseDistance,
                    re,
                    l0,
                    &StandardGradient,
                    &phi,
                    &mut g,
                ),
                Op::GradCorrected => run_grad(
                    &pos,
                    &list,
                    InverseDistance,
                    re,
                    l0,
                    &CorrectedGradient,
                    &phi,
                    &mut g,
                ),
                _ => run_grad(
                    &pos,
                    &list,
                    Quadratic,
                    re,
                    l0,
                    &LeastSquaresGradient,
                    &phi,
                    &mut g,
                ),
            }
            eval.iter()
                .map(|&i| ((g[i] - exact[i].1).norm(), exact[i].1.norm()))
                .collect()
        }
        Op::LapMps | Op::LapLsq => {
            let mut l = vec![0.0; pos.len()];
            match op {
                Op::LapMps => run_lap(
                    &pos,
                    &list,
                    InverseDistance,
                    re,
                    l0,
                    &StandardLaplacian,
                    &phi,
                    &mut l,
                ),
                _ => run_lap(
                    &pos,
                    &list,
                    Quadratic,
                    re,
                    l0,
                    &LeastSquaresLaplacian,
                    &phi,
                    &mut l,
                ),
            }
            eval.iter()
                .map(|&i| ((l[i] - exact[i].2).abs(), exact[i].2.abs()))
                .collect()
        }
    };
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let scale = errors.iter().fold(0.0f64, |a, e| a.max(e.1));
    let rms = (errors.iter().map(|e| e.0 * e.0).sum::<f64>() / errors.len() as f64).sqrt();
    let max = errors.iter().fold(0.0f64, |a, e| a.max(e.0));
    Row {
        dim: D,
        op,
        eps,
        n,
        l0,
        rel_l2: rms / scale,
        rel_linf: max / scale,
        order: None,
        ms,
        particles: pos.len(),
    }
}

#[allow(clippy::too_many_arguments)]
fn run_grad<const D: usize, W: WeightFunction, S: GradientScheme<D>>(
    pos: &[SVector<f64, D>],
    list: &NeighborList,
    w: W,
    re: f64,
    l0: f64,
    scheme: &S,
    phi: &[f64],
    out: &mut [SVector<f64, D>],
) {
    let c = LatticeConstants::compute::<D, W>(&w, re, l0).expect("lattice constants");
    let ctx = OperatorContext::new(pos, list, w, re, c).expect("context");
    gradient(&ctx, scheme, phi, out).expect("gradient");
}

#[allow(clippy::too_many_arguments)]
fn run_lap<const D: usize, W: WeightFunction, S: LaplacianScheme<D>>(
    pos: &[SVector<f64, D>],
    list: &NeighborList,
    w: W,
    re: f64,
    l0: f64,
    scheme: &S,
    phi: &[f64],
    out: &mut [f64],
) {
    let c = LatticeConstants::compute::<D, W>(&w, re, l0).expect("lattice constants");
    let ctx = OperatorContext::new(pos, list, w, re, c).expect("context");
    laplacian(&ctx, scheme, phi, out).expect("laplacian");
}
