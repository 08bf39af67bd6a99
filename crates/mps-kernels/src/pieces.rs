//! Parallel work over consecutive pieces of mutable storage, without allocating.
//!
//! A row-parallel assembly or triangular sweep writes disjoint, variable-length ranges of one or
//! more output arrays (the entries of a chunk of CSR rows, the right-hand-side values of the same
//! rows). [`try_for_each_piece`] hands each task its own mutable pieces by halving the storage
//! recursively under `rayon::join`, so no list of pieces is collected: the step that calls it
//! every iteration allocates nothing.
//!
//! ```
//! use mps_kernels::pieces::for_each_piece;
//!
//! // Rows of lengths 1, 2, 3 in one value array: each task fills its row with the row number.
//! let row_ptr = [0usize, 1, 3, 6];
//! let mut values = vec![0u32; 6];
//! for_each_piece(0..3, values.as_mut_slice(), &|r| row_ptr[r], &|r, row: &mut [u32]| {
//!     row.fill(r as u32)
//! });
//! assert_eq!(values, [0, 1, 1, 2, 2, 2]);
//! ```

use rayon::prelude::*;
use std::convert::Infallible;
use std::ops::Range;

/// Mutable storage that splits at an offset: a slice (at an index), or a tuple of storages each
/// split at its own offset (the entries and the right-hand side of the same rows).
pub trait Pieces: Sized + Send {
    /// Where a split lies: one absolute offset per slice.
    type At: Copy;
    /// Splits storage that begins at absolute offset `start` at absolute offset `mid`
    /// (`start <= mid`), into the part before `mid` and the part from it.
    fn split_between(self, start: Self::At, mid: Self::At) -> (Self, Self);
}

impl<T: Send> Pieces for &mut [T] {
    type At = usize;
    #[inline]
    fn split_between(self, start: usize, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid - start)
    }
}

impl<A: Pieces, B: Pieces> Pieces for (A, B) {
    type At = (A::At, B::At);
    #[inline]
    fn split_between(self, start: Self::At, mid: Self::At) -> (Self, Self) {
        let (a0, a1) = self.0.split_between(start.0, mid.0);
        let (b0, b1) = self.1.split_between(start.1, mid.1);
        ((a0, b0), (a1, b1))
    }
}

impl<A: Pieces, B: Pieces, C: Pieces> Pieces for (A, B, C) {
    type At = (A::At, B::At, C::At);
    #[inline]
    fn split_between(self, start: Self::At, mid: Self::At) -> (Self, Self) {
        let (a0, a1) = self.0.split_between(start.0, mid.0);
        let (b0, b1) = self.1.split_between(start.1, mid.1);
        let (c0, c1) = self.2.split_between(start.2, mid.2);
        ((a0, b0, c0), (a1, b1, c1))
    }
}

/// Calls `f(k, piece_k)` for every piece `k` of `range`, in parallel: piece `k` of `data` runs
/// from `start(k)` to `start(k + 1)` (the last one to the end of `data`, which begins at
/// `start(range.start)`). Returns the error of the first failing piece in piece order, so the
/// result does not depend on the thread count. Allocates nothing (recursive halving under
/// `rayon::join`).
pub fn try_for_each_piece<P, E, S, F>(
    range: Range<usize>,
    data: P,
    start: &S,
    f: &F,
) -> Result<(), E>
where
    P: Pieces,
    E: Send,
    S: Fn(usize) -> P::At + Sync,
    F: Fn(usize, P) -> Result<(), E> + Sync,
{
    match range.len() {
        0 => Ok(()),
        1 => f(range.start, data),
        len => {
            let mid = range.start + len / 2;
            let (a, b) = data.split_between(start(range.start), start(mid));
            let (ra, rb) = rayon::join(
                || try_for_each_piece(range.start..mid, a, start, f),
                || try_for_each_piece(mid..range.end, b, start, f),
            );
            ra.and(rb)
        }
    }
}

/// [`try_for_each_piece`] for work that cannot fail.
pub fn for_each_piece<P, S, F>(range: Range<usize>, data: P, start: &S, f: &F)
where
    P: Pieces,
    S: Fn(usize) -> P::At + Sync,
    F: Fn(usize, P) + Sync,
{
    let r: Result<(), Infallible> = try_for_each_piece(range, data, start, &|k, p| {
        f(k, p);
        Ok(())
    });
    match r {
        Ok(()) => {}
        Err(never) => match never {},
    }
}

/// Headroom a growing buffer reserves beyond what it needs: a quarter.
const HEADROOM_DIVISOR: usize = 4;

/// `v.resize(len, value)`, except that a buffer which must grow reserves a quarter more than
/// `len`: storage sized by the number of pairs or unknowns, which changes a little from step to
/// step, is allocated once and then reused instead of being reallocated whenever it grows by a
/// few entries.
#[inline]
pub fn resize_with_headroom<T: Clone>(v: &mut Vec<T>, len: usize, value: T) {
    if len > v.capacity() {
        v.reserve_exact(len + len / HEADROOM_DIVISOR - v.len());
    }
    v.resize(len, value);
}

/// Elements per task of [`equal_slices`] and [`copy_into`]: large enough that a task's cost
/// dwarfs rayon's hand-off, small enough for both cores to share a 59 410-particle field.
const COPY_CHUNK: usize = 4096;

/// `a == b` (element-wise `PartialEq`, so a NaN never equals itself), compared in parallel
/// chunks: the bitwise check of a particle field against a cached copy (1.4 MB for 59 410
/// positions in 3-D) was a serial pass that kept the second core idle.
pub fn equal_slices<T: PartialEq + Sync>(a: &[T], b: &[T]) -> bool {
    a.len() == b.len()
        && a.par_chunks(COPY_CHUNK)
            .zip(b.par_chunks(COPY_CHUNK))
            .all(|(x, y)| x == y)
}

/// `dst` becomes a copy of `src` (its storage reused, grown with
/// [`resize_with_headroom`]), copied in parallel chunks.
pub fn copy_into<T: Copy + Send + Sync>(dst: &mut Vec<T>, src: &[T]) {
    let Some(&first) = src.first() else {
        dst.clear();
        return;
    };
    resize_with_headroom(dst, src.len(), first);
    dst.par_chunks_mut(COPY_CHUNK)
        .zip(src.par_chunks(COPY_CHUNK))
        .for_each(|(d, s)| d.copy_from_slice(s));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pieces_of_two_slices_split_at_their_own_offsets() {
        // Three rows of 2, 0 and 3 entries, one right-hand-side value per row.
        let row_ptr = [0usize, 2, 2, 5];
        let (mut vals, mut rhs) = (vec![0.0; 5], vec![0.0; 3]);
        for_each_piece(
            0..3,
            (vals.as_mut_slice(), rhs.as_mut_slice()),
            &|r| (row_ptr[r], r),
            &|r, (v, b): (&mut [f64], &mut [f64])| {
                assert_eq!(v.len(), row_ptr[r + 1] - row_ptr[r]);
                v.fill(r as f64 + 1.0);
                b[0] = v.len() as f64;
            },
        );
        assert_eq!(vals, [1.0, 1.0, 3.0, 3.0, 3.0]);
        assert_eq!(rhs, [2.0, 0.0, 3.0]);
    }

    #[test]
    fn a_growing_buffer_reserves_headroom() {
        let mut v: Vec<u8> = Vec::new();
        resize_with_headroom(&mut v, 100, 0);
        assert_eq!(v.len(), 100);
        assert!(v.capacity() >= 125);
        let ptr = v.as_ptr();
        resize_with_headroom(&mut v, 120, 1);
        assert_eq!(v.as_ptr(), ptr, "no reallocation within the headroom");
    }

    #[test]
    fn the_first_error_in_piece_order_is_returned() {
        let mut v = vec![0u8; 64];
        let r = try_for_each_piece(0..64, v.as_mut_slice(), &|k| k, &|k, _: &mut [u8]| {
            if k % 10 == 7 {
                Err(k)
            } else {
                Ok(())
            }
        });
        assert_eq!(r, Err(7));
    }

    #[test]
    fn parallel_compare_and_copy_match_the_serial_ones() {
        // Several chunks, the last one short; a difference only in the very last element.
        let a: Vec<f64> = (0..3 * COPY_CHUNK + 17).map(|i| i as f64 * 0.5).collect();
        let mut b = Vec::new();
        copy_into(&mut b, &a);
        assert_eq!(a, b);
        assert!(equal_slices(&a, &b));
        *b.last_mut().unwrap() += 1.0;
        assert!(!equal_slices(&a, &b));
        assert!(!equal_slices(&a, &b[..b.len() - 1]), "lengths differ");
        // A NaN never equals itself, as with `==` on slices.
        let nan = [f64::NAN];
        assert!(!equal_slices(&nan, &nan));
        // Copying a shorter or an empty slice shrinks the copy.
        copy_into(&mut b, &a[..5]);
        assert_eq!(b, &a[..5]);
        copy_into(&mut b, &[]);
        assert!(b.is_empty());
    }
}
