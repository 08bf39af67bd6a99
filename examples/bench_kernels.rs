//! Benchmark table of the neighbour search and every MPS operator on 3-D cubic lattices of
//! 41^3 = 68 921 and 100^3 = 1 000 000 particles, r_e = 2.1 l0 and 3.1 l0, 1 and 2 threads.
//! Each figure is the median of `--repeats` (default 3) timed calls after one warm-up call.
//! Writes `docs/performance.md` (atomically) and prints the same tables.
//!
//! Run: `cargo run --release --features examples --example bench_kernels` (about 10 minutes on 2 cores; the
//! criterion benches in `benches/kernels.rs` measure the same calls with statistics).

use mps_fsw::mps_kernels::*;
use mps_fsw::output::write_atomic;
use nalgebra::{SMatrix, Vector3};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;
#[path = "../benches/fixtures.rs"]
mod fixtures;
use fixtures::{lattice, pool, shuffled_sorted};

fn median_ms(repeats: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Output buffers shared by the operator closures.
struct Bufs {
    s: Vec<f64>,
    v: Vec<Vector3<f64>>,
    m: Vec<SMatrix<f64, 3, 3>>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let repeats: usize = std::env::args()
        .skip_while(|a| a != "--repeats")
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let pools = [pool(1), pool(2)];
    let mut md = String::new();
    writeln!(
        md,
        "### Neighbour search (full rebuild of the CSR list: indices and distances)\n"
    )?;
    writeln!(md, "| particles | r_e | input order | neighbours/particle | 1 thread ms | 2 threads ms | µs/particle (2 t) | particles/s (2 t) | CompactNSearch 1 t / 2 t ms | speed-up vs it (2 t) |")?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|")?;
    // CompactNSearch figures measured by the peers' own benchmark on a machine of this kind (r = 2.1 spacing only).
    let cns = |n: usize, sorted: bool| match (n, sorted) {
        (68_921, false) => Some((72.0, 37.0)),
        (68_921, true) => Some((113.0, 70.0)),
        (1_000_000, false) => Some((2100.0, 1090.0)),
        (1_000_000, true) => Some((1840.0, 1020.0)),
        _ => None,
    };
    for side in [41, 100] {
        for re in [2.1, 3.1] {
            for sorted in [false, true] {
                let pos = if sorted {
                    shuffled_sorted(side, re)
                } else {
                    lattice(side)
                };
                let n = pos.len();
                let mut s = NeighborSearch::<3>::new(re)?;
                let mut list = s.build(&pos)?;
                let t: Vec<f64> = pools
                    .iter()
                    .map(|p| {
                        median_ms(repeats, || {
                            p.install(|| s.rebuild(&pos, &mut list).expect("rebuild"))
                        })
                    })
                    .collect();
                let per = list.num_pairs() as f64 / n as f64;
                let reference = if re == 2.1 { cns(n, sorted) } else { None };
                let line =
                    format!(
                    "| {n} | {re} l0 | {} | {per:.1} | {:.1} | {:.1} | {:.3} | {:.3e} | {} | {} |",
                    if sorted { "shuffled, then cell-sorted" } else { "lattice" },
                    t[0],
                    t[1],
                    t[1] * 1e3 / n as f64,
                    n as f64 / (t[1] * 1e-3),
                    reference.map_or("–".into(), |(a, b)| format!("{a} / {b}")),
                    reference.map_or("–".into(), |(_, b)| format!("{:.1}x", b / t[1])),
                );
                println!("{line}");
                writeln!(md, "{line}")?;
            }
        }
    }
    // The per-step cost with a Verlet skin: the displacement check alone.
    {
        let pos = lattice(41);
        let mut v = VerletNeighbors::<3>::new(2.1, 0.3)?;
        v.update(&pos)?;
        let t: Vec<f64> = pools
            .iter()
            .map(|p| {
                median_ms(repeats, || {
                    p.install(|| {
                        v.update(&pos).expect("update");
                    })
                })
            })
            .collect();
        let line = format!(
            "\nWith a Verlet skin (`VerletNeighbors`, cutoff 2.1 l0, skin 0.3 l0), a step that needs no rebuild costs only the displacement check: {:.2} ms (1 thread), {:.2} ms (2 threads) for 68 921 particles.\n",
            t[0], t[1]
        );
        println!("{line}");
        writeln!(md, "{line}")?;
    }

    writeln!(
        md,
        "### Operators (one evaluation over all particles, lattice order)\n"
    )?;
    writeln!(
        md,
        "| operator | particles | r_e | 1 thread ms | 2 threads ms | particles/s (2 t) |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|")?;
    for side in [41, 100] {
        let pos = lattice(side);
        let n = pos.len();
        let phi: Vec<f64> = pos.iter().map(|p| (0.1 * p.x).sin() * p.y + p.z).collect();
        let u: Vec<Vector3<f64>> = pos
            .iter()
            .map(|p| Vector3::new(p.y, -p.x, 0.1 * p.z))
            .collect();
        let coef: Vec<f64> = (0..n).map(|i| 1.0 + (i % 3) as f64).collect();
        for re in [2.1, 3.1] {
            let list = NeighborSearch::<3>::new(re)?.build(&pos)?;
            let ctx = OperatorContext::new(
                &pos,
                &list,
                InverseDistance,
                re,
                LatticeConstants::compute::<3, _>(&InverseDistance, re, 1.0)?,
            )?;
            let qctx = OperatorContext::new(
                &pos,
                &list,
                Quadratic,
                re,
                LatticeConstants::compute::<3, _>(&Quadratic, re, 1.0)?,
            )?;
            let mut bufs = Bufs {
                s: vec![0.0; n],
                v: vec![Vector3::zeros(); n],
                m: vec![SMatrix::<f64, 3, 3>::zeros(); n],
            };
            let vc = VariableCoefficientLaplacian { coefficient: &coef };
            type Op<'a> = Box<dyn Fn(&mut Bufs) + Sync + 'a>;
            let ops: Vec<(&str, Op)> = vec![
                (
                    "number density",
                    Box::new(|b: &mut Bufs| number_density(&ctx, &mut b.s).expect("op")),
                ),
                (
                    "gradient, standard",
                    Box::new(|b: &mut Bufs| {
                        gradient(&ctx, &StandardGradient, &phi, &mut b.v).expect("op")
                    }),
                ),
                (
                    "gradient, minimum value",
                    Box::new(|b: &mut Bufs| {
                        gradient(&ctx, &MinimumValue(StandardGradient), &phi, &mut b.v).expect("op")
                    }),
                ),
                (
                    "gradient, corrected",
                    Box::new(|b: &mut Bufs| {
                        gradient(&ctx, &CorrectedGradient, &phi, &mut b.v).expect("op")
                    }),
                ),
                (
                    "gradient, least squares",
                    Box::new(|b: &mut Bufs| {
                        gradient(&qctx, &LeastSquaresGradient, &phi, &mut b.v).expect("op")
                    }),
                ),
                (
                    "Laplacian, standard",
                    Box::new(|b: &mut Bufs| {
                        laplacian(&ctx, &StandardLaplacian, &phi, &mut b.s).expect("op")
                    }),
                ),
                (
                    "Laplacian, variable coefficient",
                    Box::new(|b: &mut Bufs| laplacian(&ctx, &vc, &phi, &mut b.s).expect("op")),
                ),
                (
                    "Laplacian, least squares",
                    Box::new(|b: &mut Bufs| {
                        laplacian(&qctx, &LeastSquaresLaplacian, &phi, &mut b.s).expect("op")
                    }),
                ),
                (
                    "Laplacian stencil assembly",
                    Box::new(|_: &mut Bufs| {
                        assemble_laplacian(&ctx, &StandardLaplacian).expect("op");
                    }),
                ),
                (
                    "divergence, standard",
                    Box::new(|b: &mut Bufs| {
                        divergence(&ctx, &StandardGradient, &u, &mut b.s).expect("op")
                    }),
                ),
                (
                    "velocity gradient, standard",
                    Box::new(|b: &mut Bufs| {
                        velocity_gradient(&ctx, &StandardGradient, &u, &mut b.m).expect("op")
                    }),
                ),
            ];
            for (name, f) in ops {
                let t: Vec<f64> = pools
                    .iter()
                    .map(|p| median_ms(repeats, || p.install(|| f(&mut bufs))))
                    .collect();
                let line = format!(
                    "| {name} | {n} | {re} l0 | {:.1} | {:.1} | {:.3e} |",
                    t[0],
                    t[1],
                    n as f64 / (t[1] * 1e-3)
                );
                println!("{line}");
                writeln!(md, "{line}")?;
            }
        }
    }
    let doc = format!(
        "{}\n{md}\n{}",
        include_str!("bench_kernels_head.md"),
        include_str!("bench_kernels_tail.md")
    );
    write_atomic(Path::new("docs/performance.md"), doc.as_bytes())?;
    println!("wrote docs/performance.md");
    Ok(())
}
