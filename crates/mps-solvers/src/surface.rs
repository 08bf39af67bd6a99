//! Free-surface detection for the pressure Poisson equation.
//!
//! Primary criterion (Koshizuka & Oka 1996): particle `i` is on the free surface when
//! `n*_i < beta n0` (`beta = 0.97` by default). A secondary criterion may be combined with it
//! ([`SecondaryCriterion`]). Surface particles get the Dirichlet condition `P = 0`; dummy
//! particles are never surface particles (they carry no pressure).

use crate::error::{check_len, StepError};
use crate::particles::ParticleKind;
use mps_kernels::{OperatorContext, WeightFunction};
use nalgebra::SVector;
use rayon::prelude::*;

/// An optional second test beside `n*_i < beta n0`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(
        from = "crate::serde_repr::SecondaryForm",
        into = "crate::serde_repr::SecondaryForm"
    )
)]
pub enum SecondaryCriterion {
    /// Number density only.
    #[default]
    None,
    /// Neighbour count (Tanaka & Masunaga 2010): a particle is **also** a surface particle when
    /// fewer than `ratio * N0` neighbours lie within the density radius, `N0` being the count of
    /// the ideal lattice (typically `ratio = 0.85`). Catches splashes and thin sheets that the
    /// density test misses. Combined with OR.
    NeighborCount {
        /// Fraction of the lattice neighbour count below which a particle is on the surface.
        ratio: f64,
    },
    /// Neighbourhood asymmetry: a particle that passes the density test stays a surface particle
    /// only if `|sum_j w_ij r_ij / |r_ij|| / n0 > threshold`, i.e. its neighbours lie mostly on
    /// one side (a full, symmetric lattice gives 0; a flat surface about 0.3 in 2-D). Removes
    /// spurious interior surface particles where the density dips. Combined with AND.
    Asymmetry {
        /// Threshold on the normalised asymmetry (typically 0.1 - 0.2).
        threshold: f64,
    },
}

/// Free-surface detection settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct SurfaceDetection {
    /// Threshold ratio `beta` of `n*_i < beta n0`. Default 0.97.
    pub beta: f64,
    /// Optional second criterion. Default none.
    pub secondary: SecondaryCriterion,
}

impl Default for SurfaceDetection {
    fn default() -> Self {
        Self {
            beta: 0.97,
            secondary: SecondaryCriterion::None,
        }
    }
}

impl SurfaceDetection {
    /// Checks `0 < beta <= 1` and the secondary criterion's parameter.
    pub fn validate(&self) -> Result<(), StepError> {
        if !(self.beta > 0.0 && self.beta <= 1.0) {
            return Err(StepError::InvalidParameter {
                name: "beta",
                value: format!("{}", self.beta),
                hint: "surface threshold ratio must be in (0, 1]; 0.97 is usual",
            });
        }
        let bad = match self.secondary {
            SecondaryCriterion::None => None,
            SecondaryCriterion::NeighborCount { ratio } => {
                (!(ratio > 0.0 && ratio <= 1.0)).then_some(("ratio", ratio))
            }
            SecondaryCriterion::Asymmetry { threshold } => {
                (!(threshold.is_finite() && threshold >= 0.0)).then_some(("threshold", threshold))
            }
        };
        match bad {
            Some((name, v)) => Err(StepError::InvalidParameter {
                name,
                value: format!("{v}"),
                hint: "neighbour ratio in (0, 1], asymmetry threshold finite and >= 0",
            }),
            None => Ok(()),
        }
    }

    /// Flags the free-surface particles into `surface` (resized to the particle count) and
    /// returns their number. `ctx` is the number-density context (its `r_e` and `n0`),
    /// `n` the number densities computed with it, `lattice_neighbors` the neighbour count `N0`
    /// of the ideal lattice within that `r_e`.
    pub fn detect<const D: usize, W: WeightFunction>(
        &self,
        ctx: &OperatorContext<'_, D, W>,
        n: &[f64],
        kind: &[ParticleKind],
        lattice_neighbors: usize,
        surface: &mut Vec<bool>,
    ) -> Result<usize, StepError> {
        self.validate()?;
        check_len("number density", ctx.len(), n.len())?;
        check_len("kind", ctx.len(), kind.len())?;
        surface.clear();
        surface.resize(ctx.len(), false);
        let limit = self.beta * ctx.n0();
        let n0 = ctx.n0();
        let secondary = self.secondary;
        surface.par_iter_mut().enumerate().for_each(|(i, s)| {
            if kind[i] == ParticleKind::Dummy {
                *s = false;
                return;
            }
            let by_density = n[i] < limit;
            *s = match secondary {
                SecondaryCriterion::None => by_density,
                SecondaryCriterion::NeighborCount { ratio } => {
                    by_density || {
                        let count = ctx.pairs(i).filter(|p| p.w > 0.0).count();
                        (count as f64) < ratio * lattice_neighbors as f64
                    }
                }
                SecondaryCriterion::Asymmetry { threshold } => {
                    by_density && {
                        let a = ctx
                            .pairs(i)
                            .filter(|p| p.w > 0.0)
                            .fold(SVector::<f64, D>::zeros(), |acc, p| {
                                acc + p.r_ij * (p.w / p.r)
                            });
                        a.norm() / n0 > threshold
                    }
                }
            };
        });
        Ok(surface.iter().filter(|&&s| s).count())
    }
}
