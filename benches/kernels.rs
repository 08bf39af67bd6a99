//! Criterion benchmarks of the neighbour search and every MPS operator on 3-D cubic lattices.
//!
//! `cargo bench --features examples --bench kernels` runs all; filter with e.g. `cargo bench --features examples --bench kernels -- search`.
//! Sizes: 41^3 = 68 921 and (search only) 100^3 = 1 000 000 particles; radii 2.1 l0 and 3.1 l0; 1 and 2
//! threads (rayon pools built here). Figures are recorded in docs/performance.md.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use mps_fsw::mps_kernels::*;
use nalgebra::{SMatrix, Vector3};
use std::time::Duration;
#[path = "fixtures.rs"]
mod fixtures;
use fixtures::{lattice, pool, shuffled_sorted};

const SIDES: [usize; 2] = [41, 100];
const RADII: [f64; 2] = [2.1, 3.1];
const THREADS: [usize; 2] = [1, 2];

fn search(c: &mut Criterion) {
    let mut g = c.benchmark_group("search");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for side in SIDES {
        for re in RADII {
            for (order, pos) in [
                ("lattice", lattice(side)),
                ("shuffled_sorted", shuffled_sorted(side, re)),
            ] {
                g.throughput(Throughput::Elements(pos.len() as u64));
                for t in THREADS {
                    let p = pool(t);
                    let mut s = NeighborSearch::<3>::new(re).expect("radius");
                    let mut list = s.build(&pos).expect("build");
                    let id =
                        BenchmarkId::new(format!("{}/re{re}/{order}", pos.len()), format!("{t}t"));
                    g.bench_function(id, |b| {
                        b.iter(|| p.install(|| s.rebuild(&pos, &mut list).expect("rebuild")))
                    });
                }
            }
        }
    }
    g.finish();
}

fn operators(c: &mut Criterion) {
    let mut g = c.benchmark_group("ops");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    // 70 000 particles only: at 10^6 particles one least-squares call takes seconds, which
    // criterion's minimum of 10 samples turns into many minutes. The 10^6 operator figures
    // come from `cargo run --release --features examples --example bench_kernels` (median of 3).
    for side in [SIDES[0]] {
        let pos = lattice(side);
        let n = pos.len();
        let phi: Vec<f64> = pos.iter().map(|p| (0.1 * p.x).sin() * p.y + p.z).collect();
        let u: Vec<Vector3<f64>> = pos
            .iter()
            .map(|p| Vector3::new(p.y, -p.x, 0.1 * p.z))
            .collect();
        let coef: Vec<f64> = (0..n).map(|i| 1.0 + (i % 3) as f64).collect();
        g.throughput(Throughput::Elements(n as u64));
        for re in RADII {
            let list = NeighborSearch::<3>::new(re)
                .and_then(|mut s| s.build(&pos))
                .expect("list");
            let consts = LatticeConstants::compute::<3, _>(&InverseDistance, re, 1.0).expect("n0");
            let ctx = OperatorContext::new(&pos, &list, InverseDistance, re, consts).expect("ctx");
            let qconsts = LatticeConstants::compute::<3, _>(&Quadratic, re, 1.0).expect("n0");
            let qctx = OperatorContext::new(&pos, &list, Quadratic, re, qconsts).expect("ctx");
            let mut s_out = vec![0.0; n];
            let mut v_out = vec![Vector3::zeros(); n];
            let mut m_out = vec![SMatrix::<f64, 3, 3>::zeros(); n];
            for t in THREADS {
                let p = pool(t);
                let name = |op: &str| BenchmarkId::new(format!("{op}/{n}/re{re}"), format!("{t}t"));
                g.bench_function(name("number_density"), |b| {
                    b.iter(|| p.install(|| number_density(&ctx, &mut s_out).expect("op")))
                });
                g.bench_function(name("grad_standard"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            gradient(&ctx, &StandardGradient, &phi, &mut v_out).expect("op")
                        })
                    })
                });
                g.bench_function(name("grad_min_value"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            gradient(&ctx, &MinimumValue(StandardGradient), &phi, &mut v_out)
                                .expect("op")
                        })
                    })
                });
                g.bench_function(name("grad_corrected"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            gradient(&ctx, &CorrectedGradient, &phi, &mut v_out).expect("op")
                        })
                    })
                });
                g.bench_function(name("grad_least_squares"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            gradient(&qctx, &LeastSquaresGradient, &phi, &mut v_out).expect("op")
                        })
                    })
                });
                g.bench_function(name("lap_standard"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            laplacian(&ctx, &StandardLaplacian, &phi, &mut s_out).expect("op")
                        })
                    })
                });
                g.bench_function(name("lap_variable"), |b| {
                    let s = VariableCoefficientLaplacian { coefficient: &coef };
                    b.iter(|| p.install(|| laplacian(&ctx, &s, &phi, &mut s_out).expect("op")))
                });
                g.bench_function(name("lap_least_squares"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            laplacian(&qctx, &LeastSquaresLaplacian, &phi, &mut s_out).expect("op")
                        })
                    })
                });
                g.bench_function(name("lap_assemble_standard"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            assemble_laplacian(&ctx, &StandardLaplacian)
                                .expect("op")
                                .len()
                        })
                    })
                });
                g.bench_function(name("divergence_standard"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            divergence(&ctx, &StandardGradient, &u, &mut s_out).expect("op")
                        })
                    })
                });
                g.bench_function(name("velocity_gradient_standard"), |b| {
                    b.iter(|| {
                        p.install(|| {
                            velocity_gradient(&ctx, &StandardGradient, &u, &mut m_out).expect("op")
                        })
                    })
                });
            }
        }
    }
    g.finish();
}

criterion_group!(benches, search, operators);
criterion_main!(benches);
