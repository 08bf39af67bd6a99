//! Periodic boxes: position wrapping and the minimum-image convention.
//!
//! Along a periodic axis `k` of length `L_k` the domain is the interval `[lo_k, lo_k + L_k)`, and
//! a point `x` is the same as `x + m L_k e_k` for every integer `m`. Particles interact through
//! the nearest of these images (minimum image, Allen & Tildesley, *Computer Simulation of
//! Liquids*, 1987, sec. 1.5):
//!
//! ```text
//! r_ij,k = (x_j - x_i)_k - L_k round((x_j - x_i)_k / L_k)      (periodic axis k)
//! r_ij,k = (x_j - x_i)_k                                         (other axes)
//! ```
//!
//! This is exact for every pair closer than `L_k / 2` along each periodic axis; the neighbour
//! search requires `L_k >= 3 r` for its search radius `r` (so that the three wrapped cells of a
//! stencil are distinct), which keeps every neighbour pair well inside that limit.
//!
//! A [`PeriodicBox`] is given to [`NeighborSearch::with_periodic`](crate::NeighborSearch::with_periodic)
//! (or [`VerletNeighbors::with_periodic`](crate::VerletNeighbors::with_periodic)); the lists it
//! builds record their periods ([`NeighborList::periods`](crate::NeighborList::periods)) and every
//! [`OperatorContext`](crate::OperatorContext) built on such a list uses minimum-image
//! displacements, so all operators are periodic without further changes.

use crate::error::{KernelError, Result};
use nalgebra::SVector;

/// An axis-aligned box, periodic along some (or all) axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox<const D: usize> {
    lower: SVector<f64, D>,
    /// Period `L_k` (m) of each axis; 0 on non-periodic axes.
    length: SVector<f64, D>,
}

impl<const D: usize> PeriodicBox<D> {
    /// A box from `lower` to `upper` (m), periodic along the axes with `periodic[k] == true`.
    /// On those axes `upper_k - lower_k` is the period and must be finite and `> 0`; the other
    /// axes are unbounded (their bounds are ignored).
    pub fn new(
        lower: SVector<f64, D>,
        upper: SVector<f64, D>,
        periodic: [bool; D],
    ) -> Result<Self> {
        let mut length = SVector::<f64, D>::zeros();
        for k in 0..D {
            if !periodic[k] {
                continue;
            }
            let l = upper[k] - lower[k];
            if !(lower[k].is_finite() && upper[k].is_finite() && l > 0.0 && l.is_finite()) {
                return Err(KernelError::InvalidParameter {
                    name: "periodic box",
                    value: format!("axis {k}: [{}, {})", lower[k], upper[k]),
                    hint: "along a periodic axis the bounds must be finite with upper > lower",
                });
            }
            length[k] = l;
        }
        if length.iter().all(|&l| l == 0.0) {
            return Err(KernelError::InvalidParameter {
                name: "periodic box",
                value: format!("{periodic:?}"),
                hint: "at least one axis must be periodic (use no box for a non-periodic domain)",
            });
        }
        Ok(Self { lower, length })
    }

    /// A box from `lower` to `upper` (m), periodic along every axis.
    pub fn all(lower: SVector<f64, D>, upper: SVector<f64, D>) -> Result<Self> {
        Self::new(lower, upper, [true; D])
    }

    /// Lower corner (m).
    pub fn lower(&self) -> SVector<f64, D> {
        self.lower
    }

    /// Periods `L_k` (m); 0 on non-periodic axes.
    pub fn lengths(&self) -> SVector<f64, D> {
        self.length
    }

    /// Whether axis `k` is periodic.
    pub fn is_periodic(&self, k: usize) -> bool {
        k < D && self.length[k] > 0.0
    }

    /// `x` mapped into the box along the periodic axes: `lo_k + (x_k - lo_k) mod L_k`, in
    /// `[lo_k, lo_k + L_k)`; other components unchanged.
    #[inline]
    pub fn wrap(&self, x: &SVector<f64, D>) -> SVector<f64, D> {
        let mut y = *x;
        for k in 0..D {
            let l = self.length[k];
            if l > 0.0 {
                let mut t = (x[k] - self.lower[k]).rem_euclid(l);
                // rem_euclid of a tiny negative value rounds to l itself.
                if t >= l {
                    t = 0.0;
                }
                y[k] = self.lower[k] + t;
            }
        }
        y
    }

    /// The minimum image of a displacement `d` (m) (module docs).
    #[inline]
    pub fn minimum_image(&self, d: &SVector<f64, D>) -> SVector<f64, D> {
        minimum_image(d, &self.length)
    }
}

/// Minimum image of the displacement `d` (m) for periods `lengths` (m, 0 = not periodic):
/// `d_k - L_k round(d_k / L_k)` on the periodic axes (for `|d_k| < 2^51 L_k`; a tie rounds to
/// even, so a displacement of exactly `L_k / 2` may keep either sign).
#[inline]
pub fn minimum_image<const D: usize>(
    d: &SVector<f64, D>,
    lengths: &SVector<f64, D>,
) -> SVector<f64, D> {
    // Adding and subtracting 1.5 * 2^52 rounds to the nearest integer (ties to even) for
    // |x| < 2^51 in two additions; f64::round is a library call on baseline x86-64.
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let mut r = *d;
    for k in 0..D {
        let l = lengths[k];
        if l > 0.0 {
            let m = (r[k] / l + ROUND) - ROUND;
            r[k] -= l * m;
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn wrap_and_minimum_image() {
        let b = PeriodicBox::new(
            Vector2::new(-1.0, 0.0),
            Vector2::new(1.0, 0.0),
            [true, false],
        )
        .unwrap();
        assert_eq!(b.lengths(), Vector2::new(2.0, 0.0));
        assert!(b.is_periodic(0) && !b.is_periodic(1));
        let w = b.wrap(&Vector2::new(2.5, 7.0));
        assert!((w.x - 0.5).abs() < 1e-15 && w.y == 7.0);
        let w = b.wrap(&Vector2::new(-1.0 - 1e-17, 0.0));
        assert!((-1.0..1.0).contains(&w.x));
        assert_eq!(b.wrap(&Vector2::new(-1.0, 0.0)).x, -1.0);
        let d = b.minimum_image(&Vector2::new(1.9, 5.0));
        assert!((d.x + 0.1).abs() < 1e-15 && d.y == 5.0);
        let d = b.minimum_image(&Vector2::new(-1.2, 0.0));
        assert!((d.x - 0.8).abs() < 1e-15);
    }

    #[test]
    fn bad_boxes_are_typed_errors() {
        let z = Vector2::zeros();
        assert!(PeriodicBox::new(z, Vector2::new(1.0, 1.0), [false, false]).is_err());
        assert!(PeriodicBox::all(z, Vector2::new(1.0, 0.0)).is_err());
        assert!(PeriodicBox::all(z, Vector2::new(f64::NAN, 1.0)).is_err());
        assert!(PeriodicBox::new(z, Vector2::new(1.0, -1.0), [true, false]).is_ok());
    }
}
