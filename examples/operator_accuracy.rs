//! Accuracy study of the MPS gradient and Laplacian schemes.
//!
//! Test field `phi = sin(2 pi x) sin(2 pi y)` on `[0, 1]^2` (and `sin sin sin` on `[0, 1]^3`),
//! square / cubic lattices of spacing `l0 = 1/n`, each coordinate perturbed by a uniform random
//! displacement in `[-eps l0, eps l0]`. Errors are taken over the particles in `[0.3, 0.7]^d`:
//! `rel_L2 = RMS|approx - exact| / max|exact|` (vector norm for gradients), the definition of
//! `data/mps_operator_convergence_computed.csv`. Writes `docs/operators.md` and
//! `docs/operators_convergence.png`.
//!
//! Run: `cargo run --release --example operator_accuracy`

use mps_fsw::mps_kernels::*;
use mps_fsw::output::write_atomic;
use mps_fsw::plot::{loglog_panels, Panel, Series};
use nalgebra::SVector;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;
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
enum Op {
    GradMps,
    GradCorrected,
    GradLsq,
    LapMps,
    LapLsq,
}

impl Op {
    const ALL: [Op; 5] = [
        Op::GradMps,
        Op::GradCorrected,
        Op::GradLsq,
        Op::LapMps,
        Op::LapLsq,
    ];
    /// Name as in the reference CSV.
    fn key(self) -> &'static str {
        match self {
            Op::GradMps => "grad_mps",
            Op::GradCorrected => "grad_cmps",
            Op::GradLsq => "grad_lsmps",
            Op::LapMps => "lap_mps",
            Op::LapLsq => "lap_lsmps",
        }
    }
    fn describe(self) -> &'static str {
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

struct Row {
    dim: usize,
    op: Op,
    eps: f64,
    n: usize,
    l0: f64,
    rel_l2: f64,
    rel_linf: f64,
    order: Option<f64>,
    ms: f64,
    particles: usize,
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

fn study<const D: usize>(op: Op, n: usize, eps: f64) -> Row {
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

/// Reference values (operator, eps, n) -> rel_L2 from the shared CSV, if present.
fn reference() -> Vec<(String, f64, usize, f64)> {
    let Ok(text) = std::fs::read_to_string("data/mps_operator_convergence_computed.csv") else {
        return Vec::new();
    };
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("operator"))
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some((
                f.first()?.to_string(),
                f.get(1)?.parse().ok()?,
                f.get(2)?.parse().ok()?,
                f.get(4)?.parse().ok()?,
            ))
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let epss = [0.0, 0.05, 0.2];
    let mut rows: Vec<Row> = Vec::new();
    for &eps in &epss {
        for op in Op::ALL {
            for n in [20, 40, 80, 160] {
                rows.push(study::<2>(op, n, eps));
            }
            for n in [10, 20, 40, 80] {
                rows.push(study::<3>(op, n, eps));
            }
        }
    }
    // observed order from the previous (coarser) row of the same operator, eps and dimension
    for k in 1..rows.len() {
        let (a, b) = rows.split_at_mut(k);
        let (prev, cur) = (&a[k - 1], &mut b[0]);
        if prev.dim == cur.dim && prev.op == cur.op && prev.eps == cur.eps {
            cur.order = Some((prev.rel_l2 / cur.rel_l2).ln() / (prev.l0 / cur.l0).ln());
        }
    }
    let refs = reference();
    let find_ref = |op: Op, eps: f64, n: usize| {
        refs.iter()
            .find(|r| r.0 == op.key() && (r.1 - eps).abs() < 1e-12 && r.2 == n)
            .map(|r| r.3)
    };

    let mut md = String::new();
    writeln!(md, "# MPS operator accuracy\n")?;
    writeln!(
        md,
        "Generated by `cargo run --release --example operator_accuracy` (do not edit by hand).\n\n\
         Test field `phi = sin(2 pi x) sin(2 pi y)` on `[0,1]^2` and `sin(2 pi x) sin(2 pi y) sin(2 pi z)` on \
         `[0,1]^3`; lattice spacing `l0 = 1/n` (`(n+1)^d` particles), every coordinate perturbed by a uniform \
         random displacement in `[-eps l0, eps l0]` (seeded LCG). Errors over the particles in `[0.3, 0.7]^d` \
         (full kernel support): `rel_L2 = RMS|approx - exact| / max|exact|`, `rel_Linf = max|approx - exact| / \
         max|exact|` (Euclidean norm for gradients), as in `data/mps_operator_convergence_computed.csv`. \
         Order `= log(e(2 l0)/e(l0)) / log 2` from the next coarser row. `n0` and `lambda` from the \
         unperturbed lattice. `ms` is the wall time of one evaluation of the operator over all particles \
         (release build, this machine's 2 threads; includes the per-row stencil construction).\n"
    )?;
    writeln!(md, "Schemes:\n")?;
    for op in Op::ALL {
        writeln!(md, "- `{}`: {}", op.key(), op.describe())?;
    }
    writeln!(md, "\n![convergence](operators_convergence.png)\n")?;
    for dim in [2usize, 3] {
        writeln!(md, "## {dim}-D\n")?;
        writeln!(
            md,
            "| operator | eps | n | particles | rel_L2 | rel_Linf | order (L2) | reference rel_L2 | ms |"
        )?;
        writeln!(md, "|---|---|---|---|---|---|---|---|---|")?;
        for r in rows.iter().filter(|r| r.dim == dim) {
            let reference = if dim == 2 {
                find_ref(r.op, r.eps, r.n).map_or("–".into(), |v| format!("{v:.3e}"))
            } else {
                "–".into()
            };
            writeln!(
                md,
                "| {} | {} | {} | {} | {:.3e} | {:.3e} | {} | {} | {:.1} |",
                r.op.key(),
                r.eps,
                r.n,
                r.particles,
                r.rel_l2,
                r.rel_linf,
                r.order.map_or("–".into(), |o| format!("{o:.2}")),
                reference,
                r.ms
            )?;
        }
        writeln!(md)?;
    }
    md.push_str(include_str!("operator_accuracy_discussion.md"));
    write_atomic(Path::new("docs/operators.md"), md.as_bytes())?;

    let panels: Vec<Panel> = epss
        .iter()
        .map(|&eps| Panel {
            title: format!("2-D, perturbation eps = {eps} l0"),
            series: Op::ALL
                .iter()
                .map(|&op| Series {
                    label: op.key().to_string(),
                    points: rows
                        .iter()
                        .filter(|r| r.dim == 2 && r.op == op && r.eps == eps)
                        .map(|r| (r.l0, r.rel_l2))
                        .collect(),
                })
                .collect(),
        })
        .collect();
    loglog_panels(
        Path::new("docs/operators_convergence.png"),
        &panels,
        "l0 (domain length 1)",
        "relative L2 error",
    )?;
    for r in &rows {
        println!(
            "{}D {:<11} eps={:<5} n={:<4} rel_L2={:.3e} order={}",
            r.dim,
            r.op.key(),
            r.eps,
            r.n,
            r.rel_l2,
            r.order.map_or("-".into(), |o| format!("{o:.2}"))
        );
    }
    println!("wrote docs/operators.md and docs/operators_convergence.png");
    Ok(())
}
