//! Point sets and thread pools shared by `benches/kernels.rs` and `examples/bench_kernels.rs`
//! (included by both with `#[path]`), so that both measure exactly the same inputs.

use mps_fsw::mps_kernels::{regular_lattice, NeighborSearch};
use nalgebra::Vector3;

/// A rayon pool of `threads` threads.
pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// The `side^3` cubic lattice of unit spacing, in lattice order.
pub fn lattice(side: usize) -> Vec<Vector3<f64>> {
    regular_lattice::<3>([side; 3], 1.0, Vector3::zeros()).expect("lattice")
}

/// The lattice shuffled by a fixed xorshift permutation, then put into our cell order (the
/// "shuffled, then sorted" case of the CompactNSearch figures quoted in `docs/performance.md`).
pub fn shuffled_sorted(side: usize, radius: f64) -> Vec<Vector3<f64>> {
    let mut pos = lattice(side);
    let mut state = 0x9E3779B97F4A7C15u64;
    for i in (1..pos.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        pos.swap(i, (state % (i as u64 + 1)) as usize);
    }
    let perm = NeighborSearch::<3>::new(radius)
        .and_then(|mut s| s.cell_order(&pos))
        .expect("cell order");
    perm.apply(&pos).expect("permute")
}
