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
    /// `x = -l0/2`. With wall particles at their prescribed velocity, no-slip holds on the
    /// **first wall layer** (at `k = -1`), not on that surface: the flow domain reaches half a
    /// cell into the walls (the channel validation, `docs/viscous_validation.md`). With
    /// `fluid_nodes = [11, 21]`, `tank_nodes = [41, 25]` and `l0 = 0.025` this is the MPS-Basic
    /// dam break (231 fluid, 190 wall, 206 dummy particles).
    pub fn tank(
        l0: f64,
        tank_nodes: [usize; D],
        fluid_nodes: [usize; D],
        wall_layers: usize,
        dummy_layers: usize,
    ) -> Result<Self, StepError> {
        Self::walled_box(
            l0,
            tank_nodes,
            fluid_nodes,
            wall_layers,
            dummy_layers,
            Walls::Tank,
        )
    }

    /// A closed box full of fluid: `interior_nodes[a]` fluid nodes `0 <= k_a < interior_nodes[a]`
    /// on every axis, surrounded on **every** side (the top too) by `wall_layers` wall and
    /// `dummy_layers` dummy layers, as [`tank`](Self::tank) builds them. No particle is on a
    /// free surface: give the pressure equation a reference (a compressibility, or one fixed
    /// pressure) or it refuses the closed domain. A lid-driven cavity is this box with the top
    /// walls sliding ([`SlidingWall`](crate::SlidingWall)); no-slip holds on the first wall
    /// layer.
    pub fn closed_box(
        l0: f64,
        interior_nodes: [usize; D],
        wall_layers: usize,
        dummy_layers: usize,
    ) -> Result<Self, StepError> {
        Self::walled_box(
            l0,
            interior_nodes,
            interior_nodes,
            wall_layers,
            dummy_layers,
            Walls::Closed,
        )
    }

    /// A fluid slab between a floor and a ceiling: `nodes[a]` fluid nodes on every axis, with
    /// `wall_layers` wall and `dummy_layers` dummy layers below `k_{D-1} = 0` and above
    /// `k_{D-1} = nodes[D-1] - 1`, and nothing beside it: the horizontal axes are meant to be
    /// periodic ([`StepConfig::periodic`](crate::StepConfig::periodic) with period
    /// `nodes[a] l0`). Plane Couette flow is this slab with the ceiling sliding; no-slip holds
    /// on the first wall layer, so the gap is `(nodes[D-1] + 1) l0` between the two first wall
    /// layers.
    pub fn slab(
        l0: f64,
        nodes: [usize; D],
        wall_layers: usize,
        dummy_layers: usize,
    ) -> Result<Self, StepError> {
        Self::walled_box(
            l0,
            nodes,
            nodes,
            wall_layers,
            dummy_layers,
            Walls::FloorAndCeiling,
        )
    }

    fn walled_box(
        l0: f64,
        tank_nodes: [usize; D],
        fluid_nodes: [usize; D],
        wall_layers: usize,
        dummy_layers: usize,
        walls: Walls,
    ) -> Result<Self, StepError> {
        check_positive("l0", l0)?;
        if D < 2 {
            return Err(StepError::InvalidParameter {
                name: "D",
                value: format!("{D}"),
                hint: "a tank, box or slab needs at least two dimensions",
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
        // Which sides of axis `a` carry walls: (below 0, above the interior).
        let walled = |a: usize| -> (bool, bool) {
            let vertical = a + 1 == D;
            match walls {
                Walls::Tank => (true, !vertical),
                Walls::Closed => (true, true),
                Walls::FloorAndCeiling => (vertical, vertical),
            }
        };
        let mut lo = [0i64; D];
        let mut hi = [0i64; D];
        for a in 0..D {
            let (below, above) = walled(a);
            lo[a] = if below { -layers } else { 0 };
            hi[a] = tank_nodes[a] as i64 + if above { layers } else { 0 };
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
                } else if k[a] >= tank_nodes[a] as i64 {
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

impl Particles<2> {
    /// A 2-D annulus of fluid between radii `r_inner < r_outer` (m) about the origin, on the
    /// cell-centred lattice `x = (k + 1/2) l0`: fluid where `r_inner <= |x| < r_outer`,
    /// `wall_layers` rings of wall particles (then `dummy_layers` of dummies) inside
    /// `r_inner` and outside `r_outer`, each ring one spacing thick. No-slip holds on the first
    /// wall layer, about half a spacing inside the radii: the circular-Couette check
    /// (`fsw-case`'s `tests/integration/fsw_checks.rs`) takes the walls' radii there. A turning inner
    /// cylinder is the inner walls with a [`SlidingWall`](crate::SlidingWall) velocity
    /// `omega (-y, x)`.
    pub fn annulus(
        l0: f64,
        r_inner: f64,
        r_outer: f64,
        wall_layers: usize,
        dummy_layers: usize,
    ) -> Result<Self, StepError> {
        check_positive("l0", l0)?;
        if !(r_inner.is_finite() && r_inner >= 0.0 && r_outer.is_finite() && r_outer > r_inner + l0)
        {
            return Err(StepError::InvalidParameter {
                name: "r_inner/r_outer",
                value: format!("{r_inner} / {r_outer}"),
                hint: "the radii must be finite with 0 <= r_inner and r_outer > r_inner + l0",
            });
        }
        let layers = (wall_layers + dummy_layers) as f64;
        let reach = r_outer + layers * l0;
        let n = (reach / l0).ceil() as i64 + 1;
        let mut p = Self::new();
        for j in -n..n {
            for i in -n..n {
                let x = SVector::<f64, 2>::new((i as f64 + 0.5) * l0, (j as f64 + 0.5) * l0);
                let r = x.norm();
                // Layers outside the fluid ring, counted in spacings (1 = first wall layer).
                let outside = if r < r_inner {
                    ((r_inner - r) / l0).ceil()
                } else if r >= r_outer {
                    ((r - r_outer) / l0).floor() + 1.0
                } else {
                    0.0
                };
                let kind = if outside == 0.0 {
                    Some(ParticleKind::Fluid)
                } else if outside <= wall_layers as f64 {
                    Some(ParticleKind::Wall)
                } else if outside <= layers {
                    Some(ParticleKind::Dummy)
                } else {
                    None
                };
                if let Some(kind) = kind {
                    p.push(kind, x, SVector::zeros());
                }
            }
        }
        Ok(p)
    }
}

/// Which sides of a lattice box carry walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Walls {
    /// Floor and side walls (an open tank).
    Tank,
    /// Every side.
    Closed,
    /// Floor and ceiling only (periodic horizontal axes).
    FloorAndCeiling,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_box_slab_and_annulus_counts() {
        // 4 x 3 fluid nodes, one wall layer and one dummy layer on every side: 8 x 7 in all.
        let p = Particles::<2>::closed_box(0.1, [4, 3], 1, 1).unwrap();
        assert_eq!(p.count(ParticleKind::Fluid), 12);
        assert_eq!(p.count(ParticleKind::Wall), 6 * 5 - 12);
        assert_eq!(p.count(ParticleKind::Dummy), 8 * 7 - 6 * 5);
        assert!(p.validate().is_ok());
        // A 3-D slab of 5 x 4 x 3 fluid nodes: two wall layers below and above, none beside.
        let p = Particles::<3>::slab(0.1, [5, 4, 3], 2, 0).unwrap();
        assert_eq!(p.count(ParticleKind::Fluid), 60);
        assert_eq!(p.count(ParticleKind::Wall), 5 * 4 * 4);
        assert_eq!(p.count(ParticleKind::Dummy), 0);
        let zs: Vec<f64> = p.position.iter().map(|x| x[2]).collect();
        assert!(zs.iter().all(|z| (-0.2 - 1e-12..=0.4 + 1e-12).contains(z)));
        // Annulus: the fluid area is close to pi (r2^2 - r1^2), walls inside and outside.
        let (l0, r1, r2) = (0.05, 1.0, 2.0);
        let p = Particles::<2>::annulus(l0, r1, r2, 2, 1).unwrap();
        let area = p.count(ParticleKind::Fluid) as f64 * l0 * l0;
        let exact = std::f64::consts::PI * (r2 * r2 - r1 * r1);
        assert!((area / exact - 1.0).abs() < 0.01, "{area} vs {exact}");
        for (x, k) in p.position.iter().zip(&p.kind) {
            let r = x.norm();
            match k {
                ParticleKind::Fluid => assert!((r1..r2).contains(&r)),
                ParticleKind::Wall => {
                    assert!(r < r1 && r >= r1 - 2.0 * l0 || r >= r2 && r < r2 + 2.0 * l0)
                }
                ParticleKind::Dummy => assert!(r < r1 - 2.0 * l0 || r >= r2 + 2.0 * l0),
            }
        }
        assert!(Particles::<2>::annulus(l0, 1.0, 1.01, 2, 1).is_err());
    }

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
