//! Shared scenes and analytic solutions of the heat tests.
#![allow(dead_code)]

use mps_kernels::{
    regular_lattice, InverseDistance, LatticeConstants, NeighborList, NeighborSearch,
    OperatorContext,
};
use nalgebra::SVector;

/// A regular lattice with its neighbour list and constants.
pub struct Scene<const D: usize> {
    pub l0: f64,
    pub re: f64,
    pub pos: Vec<SVector<f64, D>>,
    pub list: NeighborList,
    pub consts: LatticeConstants,
}

impl<const D: usize> Scene<D> {
    /// `counts` particles per axis, spacing `l0`, first particle at `origin`, `r_e = 2.1 l0`.
    pub fn lattice(counts: [usize; D], l0: f64, origin: SVector<f64, D>) -> Self {
        let re = 2.1 * l0;
        let pos = regular_lattice::<D>(counts, l0, origin).expect("lattice");
        let list = NeighborSearch::<D>::new(re)
            .expect("search")
            .build(&pos)
            .expect("list");
        let consts = LatticeConstants::compute::<D, _>(&InverseDistance, re, l0).expect("consts");
        Self {
            l0,
            re,
            pos,
            list,
            consts,
        }
    }

    pub fn ctx(&self) -> OperatorContext<'_, D, InverseDistance> {
        OperatorContext::new(&self.pos, &self.list, InverseDistance, self.re, self.consts)
            .expect("ctx")
    }
}

/// Complementary error function, |relative error| < 1.2e-7 (Numerical Recipes `erfcc`,
/// Chebyshev fit); accurate enough for percent-level comparisons.
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let ans = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 {
        ans
    } else {
        2.0 - ans
    }
}

pub fn erf(x: f64) -> f64 {
    1.0 - erfc(x)
}
