//! Pairwise anti-penetration by collision (Koshizuka, Tamako & Oka 1998; the collision model of
//! MPS-Basic), at the predicted positions `r*`.

use super::{Regularisation, RegularisationInput, RegularisationStats, RegularisationWork};
use crate::error::{check_positive, StepError};
use crate::particles::{ParticleKind, Particles};
use mps_kernels::WeightFunction;
use nalgebra::SVector;
use rayon::prelude::*;

/// Anti-penetration by pairwise collision (Koshizuka et al.; MPS-Basic): when two particles are
/// closer than `distance * l0` and approach each other, the normal component of their relative
/// velocity is reversed with restitution coefficient `e`:
/// `u_i -= (1 + e) m_j/(m_i + m_j) ((u_i - u_j) . r_ij) r_ij / |r_ij|^2` with `r_ij = x_j - x_i`
/// (the minimum image in a periodic box), equal masses between fluid particles and infinite mass
/// for wall and dummy particles (`m_j/(m_i+m_j) = 1`). Velocities are updated from the
/// pre-collision state of all particles (Jacobi style, deterministic) and positions are shifted
/// by `dt` times the velocity change. Runs at the predicted positions `r*`, before the number
/// density, as in MPS-Basic.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Collision {
    /// Collision distance as a fraction of `l0`. Default 0.5.
    pub distance: f64,
    /// Coefficient of restitution `e` in `[0, 1]`. Default 0.2.
    pub restitution: f64,
}

impl Default for Collision {
    fn default() -> Self {
        Self {
            distance: 0.5,
            restitution: 0.2,
        }
    }
}

impl<const D: usize> Regularisation<D> for Collision {
    fn name(&self) -> &'static str {
        "collision"
    }

    fn validate(&self) -> Result<(), StepError> {
        check_positive("collision distance", self.distance)?;
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(StepError::InvalidParameter {
                name: "restitution",
                value: format!("{}", self.restitution),
                hint: "coefficient of restitution must be in [0, 1]",
            });
        }
        Ok(())
    }

    /// The collisions of the fluid particles; [`RegularisationStats::collisions`] counts the
    /// colliding (directed) pairs.
    fn at_predicted_positions<W: WeightFunction>(
        &self,
        input: &RegularisationInput<'_, W>,
        p: &mut Particles<D>,
        work: &mut RegularisationWork<D>,
    ) -> Result<RegularisationStats, StepError> {
        <Self as Regularisation<D>>::validate(self)?;
        let cd2 = (self.distance * input.l0).powi(2);
        let e = self.restitution;
        let dt = input.dt;
        let du = &mut work.vectors;
        du.resize(p.len(), SVector::zeros());
        let collisions = {
            let ctx = input.gradient_context(&p.position)?;
            let (vel, kind) = (&p.velocity, &p.kind);
            let list = input.list;
            let counts: Vec<usize> = du
                .par_iter_mut()
                .enumerate()
                .map(|(i, du)| {
                    *du = SVector::zeros();
                    if kind[i] != ParticleKind::Fluid {
                        return 0;
                    }
                    let mut hits = 0;
                    for &j in list.neighbors(i) {
                        let j = j as usize;
                        let r = ctx.displacement(i, j);
                        let d2 = r.norm_squared();
                        if d2 >= cd2 || d2 == 0.0 {
                            continue;
                        }
                        let approach = (vel[i] - vel[j]).dot(&r);
                        if approach > 0.0 {
                            let mass = if kind[j].is_fixed() { 1.0 } else { 0.5 };
                            *du -= r * ((1.0 + e) * mass * approach / d2);
                            hits += 1;
                        }
                    }
                    hits
                })
                .collect();
            counts.iter().sum()
        };
        p.velocity
            .par_iter_mut()
            .zip(p.position.par_iter_mut())
            .zip(du.par_iter())
            .for_each(|((u, x), du)| {
                *u += du;
                *x += du * dt;
            });
        Ok(RegularisationStats {
            collisions,
            ..RegularisationStats::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mps_kernels::{InverseDistance, LatticeConstants, NeighborSearch};
    use nalgebra::Vector2;

    /// Two fluid particles approaching head-on at 0.3 l0 and a fluid particle moving into a wall
    /// particle: the relative normal velocity is reversed and scaled by `e` (equal masses: each
    /// particle's normal velocity `v -> -e v`; wall: `v -> -e v` for the fluid particle alone),
    /// the tangential velocity is kept, positions move by `dt` times the velocity change, and
    /// a separating pair is left alone.
    #[test]
    fn collisions_reverse_the_approach_velocity_with_restitution() {
        let l0 = 0.01;
        let mut p = Particles::<2>::new();
        p.push(
            ParticleKind::Fluid,
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.5),
        );
        p.push(
            ParticleKind::Fluid,
            Vector2::new(0.3 * l0, 0.0),
            Vector2::new(-1.0, 0.5),
        );
        p.push(
            ParticleKind::Fluid,
            Vector2::new(1.0, 0.0),
            Vector2::new(0.0, -2.0),
        );
        p.push(
            ParticleKind::Wall,
            Vector2::new(1.0, -0.4 * l0),
            Vector2::zeros(),
        );
        p.push(
            ParticleKind::Fluid,
            Vector2::new(2.0, 0.0),
            Vector2::new(-1.0, 0.0),
        );
        p.push(
            ParticleKind::Fluid,
            Vector2::new(2.0 + 0.3 * l0, 0.0),
            Vector2::new(1.0, 0.0),
        );
        let re = 2.1 * l0;
        let list = NeighborSearch::<2>::new(re)
            .unwrap()
            .build(&p.position)
            .unwrap();
        let c = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0).unwrap();
        let dt = 1e-4;
        let input = RegularisationInput {
            list: &list,
            weight: InverseDistance,
            gradient: (re, c),
            density: (re, c),
            surface: None,
            l0,
            dt,
        };
        let before = p.clone();
        let model = Collision {
            distance: 0.5,
            restitution: 0.2,
        };
        let mut work = RegularisationWork::default();
        let stats = model
            .at_predicted_positions(&input, &mut p, &mut work)
            .unwrap();
        assert_eq!(stats.collisions, 3); // the head-on pair (both rows) and the wall pair
        let close = |a: Vector2<f64>, b: Vector2<f64>| (a - b).norm() < 1e-12;
        assert!(
            close(p.velocity[0], Vector2::new(-0.2, 0.5)),
            "{}",
            p.velocity[0]
        );
        assert!(
            close(p.velocity[1], Vector2::new(0.2, 0.5)),
            "{}",
            p.velocity[1]
        );
        assert!(
            close(p.velocity[2], Vector2::new(0.0, 0.4)),
            "{}",
            p.velocity[2]
        );
        assert_eq!(p.velocity[3], Vector2::zeros());
        assert_eq!(&p.velocity[4..], &before.velocity[4..]);
        for i in 0..p.len() {
            let moved = p.position[i] - before.position[i];
            assert!(close(moved, (p.velocity[i] - before.velocity[i]) * dt));
        }
        let bad = Collision {
            distance: 0.5,
            restitution: 1.5,
        };
        assert!(matches!(
            bad.at_predicted_positions(&input, &mut p, &mut work),
            Err(StepError::InvalidParameter {
                name: "restitution",
                ..
            })
        ));
    }
}
