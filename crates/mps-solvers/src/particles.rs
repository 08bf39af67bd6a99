//! Struct-of-arrays particle state for the semi-implicit step, and a tank-scene builder.

use crate::error::{check_len, check_positive, StepError};
use nalgebra::SVector;

/// Role of a particle in the semi-implicit step (docs/theory.md, boundaries).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParticleKind {
    /// Fluid: velocity predicted and corrected, position advected, pressure unknown unless it
    /// is on the free surface.
    Fluid,
    /// Wall: rigid, velocity prescribed (see [`crate::step::WallMotion`]), takes part in the
    /// pressure solve (unknown unless on the free surface).
    Wall,
    /// Dummy: outer wall layers that only complete the number density of the wall particles;
    /// no pressure, not in the pressure gradient, velocity prescribed like walls.
    Dummy,
}

impl ParticleKind {
    /// Whether the velocity is prescribed (wall or dummy).
    #[inline]
    pub fn is_fixed(self) -> bool {
        !matches!(self, ParticleKind::Fluid)
    }
}

/// Particle state in struct-of-arrays layout, all SI: positions (m), velocities (m/s),
/// pressure (Pa), number density (dimensionless, from the last pressure step) and kind.
///
/// The arrays are public for direct access; [`validate`](Self::validate) checks that they have one
/// entry per particle and are finite (the step calls it before every step).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles<const D: usize> {
    /// Positions `r_i` (m).
    pub position: Vec<SVector<f64, D>>,
    /// Velocities `u_i` (m/s).
    pub velocity: Vec<SVector<f64, D>>,
    /// Pressure `P_i` (Pa).
    pub pressure: Vec<f64>,
    /// Number density `n_i` at the last pressure solve (dimensionless).
    pub number_density: Vec<f64>,
    /// Particle kinds.
    pub kind: Vec<ParticleKind>,
}

impl<const D: usize> Particles<D> {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a particle at `x` (m) with velocity `u` (m/s), zero pressure and number density.
    pub fn push(&mut self, kind: ParticleKind, x: SVector<f64, D>, u: SVector<f64, D>) {
        self.position.push(x);
        self.velocity.push(u);
        self.pressure.push(0.0);
        self.number_density.push(0.0);
        self.kind.push(kind);
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Number of particles of `kind`.
    pub fn count(&self, kind: ParticleKind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Checks that every array has one entry per particle, that there is at least one particle,
    /// and that positions, velocities and pressures are finite.
    pub fn validate(&self) -> Result<(), StepError> {
        let n = self.position.len();
        if n == 0 {
            return Err(StepError::InvalidParameter {
                name: "particles",
                value: "0".into(),
                hint: "the particle set must not be empty",
            });
        }
        check_len("velocity", n, self.velocity.len())?;
        check_len("pressure", n, self.pressure.len())?;
        check_len("number density", n, self.number_density.len())?;
        check_len("kind", n, self.kind.len())?;
        for i in 0..n {
            let quantity = if !self.position[i].iter().all(|v| v.is_finite()) {
                "position"
            } else if !self.velocity[i].iter().all(|v| v.is_finite()) {
                "velocity"
            } else if !self.pressure[i].is_finite() {
                "pressure"
            } else {
                continue;
            };
            return Err(StepError::NonFinite {
                step: Some(0),
                particle: i,
                quantity,
            });
        }
        Ok(())
    }

    /// A rectangular tank with a fluid block in its corner, on the lattice `x = k l0` (integer
    /// `k` per axis; the last axis is vertical, gravity along `-e_{D-1}`):
    ///
    /// - fluid nodes `0 <= k_a < fluid_nodes[a]` on every axis;
    /// - the tank interior is `0 <= k_a < tank_nodes[a]` (the vertical count is the wall height);
    /// - `wall_layers` layers of wall particles below the floor and beside the side walls (in
    ///   every horizontal axis), from `k = -1` outwards and from `k = tank_nodes[a]` outwards,
    ///   up to the wall height;
    /// - then `dummy_layers` layers of dummy particles outside the walls, also up to the wall
    ///   height.
    ///
    /// The inner wall surface lies half a spacing outside the outermost fluid node, at
    /// `x = -l0/2`. With `fluid_nodes = [11, 21]`, `tank_nodes = [41, 25]` and `l0 = 0.025` this
    /// is the MPS-Basic dam break (231 fluid, 190 wall, 206 dummy particles).
    pub fn tank(
        l0: f64,
        tank_nodes: [usize; D],
        fluid_nodes: [usize; D],
        wall_layers: usize,
        dummy_layers: usize,
    ) -> Result<Self, StepError> {
        check_positive("l0", l0)?;
        if D < 2 {
            return Err(StepError::InvalidParameter {
                name: "D",
                value: format!("{D}"),
                hint: "a tank needs at least two dimensions",
            });
        }
        for a in 0..D {
            if fluid_nodes[a] > tank_nodes[a] || tank_nodes[a] == 0 {
                return Err(StepError::InvalidParameter {
                    name: "fluid_nodes/tank_nodes",
                    value: format!("{fluid_nodes:?} / {tank_nodes:?}"),
                    hint: "the fluid block must fit inside a non-empty tank",
                });
            }
        }
        let layers = (wall_layers + dummy_layers) as i64;
        let lo = [-layers; D];
        let mut hi = [0i64; D];
        for a in 0..D {
            hi[a] = tank_nodes[a] as i64 + if a + 1 < D { layers } else { 0 };
        }
        let mut p = Self::new();
        let mut k = lo;
        loop {
            // Distance (in layers) outside the interior: max over axes.
            let mut outside = 0i64;
            let mut in_fluid = true;
            for a in 0..D {
                let d = if k[a] < 0 {
                    -k[a]
                } else if a + 1 < D && k[a] >= tank_nodes[a] as i64 {
                    k[a] - tank_nodes[a] as i64 + 1
                } else {
                    0
                };
                outside = outside.max(d);
                in_fluid &= k[a] >= 0 && k[a] < fluid_nodes[a] as i64;
            }
            let x = SVector::<f64, D>::from_fn(|a, _| k[a] as f64 * l0);
            let kind = if outside == 0 {
                in_fluid.then_some(ParticleKind::Fluid)
            } else if outside <= wall_layers as i64 {
                Some(ParticleKind::Wall)
            } else {
                Some(ParticleKind::Dummy)
            };
            if let Some(kind) = kind {
                p.push(kind, x, SVector::zeros());
            }
            // Odometer over the box lo..hi (axis 0 fastest).
            let mut a = 0;
            loop {
                k[a] += 1;
                if k[a] < hi[a] {
                    break;
                }
                k[a] = lo[a];
                a += 1;
                if a == D {
                    return Ok(p);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mps_basic_counts() {
        let p = Particles::<2>::tank(0.025, [41, 25], [11, 21], 2, 2).unwrap();
        assert_eq!(p.count(ParticleKind::Fluid), 231);
        assert_eq!(p.len(), 627);
        let p = Particles::<2>::tank(0.003125, [321, 193], [81, 161], 2, 2).unwrap();
        assert_eq!(p.count(ParticleKind::Fluid), 13041);
        assert_eq!(p.len(), 15901);
        assert!(p.validate().is_ok());
    }

    #[test]
    fn validation_catches_bad_state() {
        let mut p = Particles::<2>::tank(0.1, [3, 3], [2, 2], 1, 1).unwrap();
        p.velocity[3].x = f64::NAN;
        assert!(matches!(
            p.validate(),
            Err(StepError::NonFinite { particle: 3, .. })
        ));
        p.velocity[3].x = 0.0;
        p.pressure.pop();
        assert!(matches!(
            p.validate(),
            Err(StepError::LengthMismatch { .. })
        ));
        assert!(Particles::<2>::tank(0.1, [3, 3], [4, 2], 1, 1).is_err());
    }
}
