//! Selection of the candidates within a radius, shared by the cell search and the Verlet
//! filter.
//!
//! The obvious compaction loop (write every candidate, advance the cursor on a hit) makes the
//! address of each store depend on the distance test of the candidate before, so every
//! iteration waits for the previous one's load, subtraction and comparison: about 17 cycles per
//! candidate on a Zen 1 core. A branch on the test instead mispredicts about every other
//! candidate (half of a Verlet row lies beyond `r_e`). Here the distances of up to 64
//! candidates are computed first, independently, into the output slots with a bit mask of the
//! hits, and only the hits are then written, by walking the mask's set bits: 3.3 times faster
//! on the Model 1 lattice (3.3 million candidates, 1 thread: 50 to 15 ms).

use nalgebra::SVector;

/// Candidates tested per mask word.
const WORD: usize = 64;

/// Writes the candidates `cand[q]` (with `cand[q] != skip`) whose displacement
/// `d_q = disp(q, cand[q])` has `|d_q|^2 <= r2max` to `idx[..n]`, and their squared distances
/// (m^2) to `d2[..n]`, in candidate order; returns `n`. `idx` and `d2` must hold at least
/// `cand.len()` entries.
#[inline]
pub(crate) fn select_within<const D: usize>(
    cand: &[u32],
    disp: impl Fn(usize, u32) -> SVector<f64, D>,
    r2max: f64,
    skip: u32,
    idx: &mut [u32],
    d2: &mut [f64],
) -> usize {
    debug_assert!(idx.len() >= cand.len() && d2.len() >= cand.len());
    let mut n = 0;
    for (w, chunk) in cand.chunks(WORD).enumerate() {
        let base = w * WORD;
        // The word's squared distances go to its own slots of `d2` (at or after every hit
        // written so far), then the hits are compacted in place, in order.
        let slots = &mut d2[base..base + chunk.len()];
        let mut mask = 0u64;
        for (q, (&j, slot)) in chunk.iter().zip(slots.iter_mut()).enumerate() {
            let d = disp(base + q, j);
            let mut r2 = 0.0;
            for k in 0..D {
                r2 += d[k] * d[k];
            }
            *slot = r2;
            mask |= (((r2 <= r2max) & (j != skip)) as u64) << q;
        }
        while mask != 0 {
            let q = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            idx[n] = chunk[q];
            d2[n] = d2[base + q];
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn keeps_the_hits_in_order_and_skips_the_row_itself() {
        // 150 candidates on a line (three mask words), every third one beyond the radius.
        let x: Vec<f64> = (0..150)
            .map(|q| if q % 3 == 0 { 2.0 } else { 0.5 })
            .collect();
        let cand: Vec<u32> = (0..150).collect();
        let (mut idx, mut d2) = (vec![0; 150], vec![0.0; 150]);
        let n = select_within(
            &cand,
            |q, _| Vector2::new(x[q], 0.0),
            1.0,
            7,
            &mut idx,
            &mut d2,
        );
        let want: Vec<u32> = (0..150).filter(|q| q % 3 != 0 && *q != 7).collect();
        assert_eq!(&idx[..n], &want[..]);
        assert!(d2[..n].iter().all(|&v| v == 0.25));
    }
}
