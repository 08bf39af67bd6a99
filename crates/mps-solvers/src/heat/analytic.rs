//! Conduction cases with analytic solutions (Carslaw & Jaeger 1959, secs. 2.4, 2.5, 10.3): the
//! scenes shared by the heat tests and the `thermal_validation` example, built once here so the
//! reduced-resolution tests and the full-resolution study run the same set-up.
//!
//! - [`HeatLattice`]: a regular lattice with its neighbour list and constants, `r_e = 2.1 l0`;
//! - [`SemiInfiniteSolid`]: a strip at `T0` whose fixed layers are held at `Ts` from `t = 0`,
//!   `T = T0 + (Ts - T0) erfc((x - x_s) / (2 sqrt(alpha t)))`;
//! - [`TwoBodyContact`]: two semi-infinite bodies at `T1` and `T2` brought into contact at
//!   `x = 0`, contact temperature `(e1 T1 + e2 T2) / (e1 + e2)` with the effusivities
//!   `e = sqrt(k rho c_p)`;
//! - [`GaussianPulse`]: the free-space pulse
//!   `T = T0 + A (s0^2 / s^2)^(D/2) exp(-r^2 / (2 s^2))`, `s^2 = s0^2 + 2 alpha t`;
//! - [`erf`] and [`erfc`].

use super::{HeatError, ThermalParticles};
use mps_kernels::{
    regular_lattice, InverseDistance, LatticeConstants, NeighborList, NeighborSearch,
    OperatorContext,
};
use nalgebra::SVector;

/// Complementary error function `erfc(x) = 1 - erf(x)`, relative error below `1.2e-7`
/// everywhere (the Chebyshev fit `erfcc` of Press et al., Numerical Recipes, 2nd ed., sec. 6.2):
/// enough for comparisons at the 1e-4 level.
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let p = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let a = t * p.exp();
    if x >= 0.0 {
        a
    } else {
        2.0 - a
    }
}

/// Error function `erf(x) = 1 - erfc(x)` (absolute error below `1.2e-7`, from [`erfc`]).
pub fn erf(x: f64) -> f64 {
    1.0 - erfc(x)
}

/// A regular lattice of spacing `l0` (m) with its neighbour list within `r_e = 2.1 l0` and the
/// lattice constants of the inverse-distance weight: the support of the heat operator.
#[derive(Clone, Debug)]
pub struct HeatLattice<const D: usize> {
    /// Spacing `l0` (m).
    pub l0: f64,
    /// Radius of the operator `r_e` (m).
    pub re: f64,
    /// Particle positions (m), axis 0 fastest.
    pub positions: Vec<SVector<f64, D>>,
    /// Neighbours within `r_e`.
    pub neighbors: NeighborList,
    /// `n0` and `lambda` of the full lattice.
    pub constants: LatticeConstants,
}

impl<const D: usize> HeatLattice<D> {
    /// `counts` particles per axis at spacing `l0` (m), the first at `origin` (m).
    pub fn new(counts: [usize; D], l0: f64, origin: SVector<f64, D>) -> Result<Self, HeatError> {
        let re = 2.1 * l0;
        let positions = regular_lattice::<D>(counts, l0, origin)?;
        let neighbors = NeighborSearch::<D>::new(re)?.build(&positions)?;
        let constants = LatticeConstants::compute::<D, _>(&InverseDistance, re, l0)?;
        Ok(Self {
            l0,
            re,
            positions,
            neighbors,
            constants,
        })
    }

    /// The operator context of the lattice (inverse-distance weight).
    pub fn context(&self) -> Result<OperatorContext<'_, D, InverseDistance>, HeatError> {
        Ok(OperatorContext::new(
            &self.positions,
            &self.neighbors,
            InverseDistance,
            self.re,
            self.constants,
        )?)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the lattice is empty.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// A 2-D strip `width` particles high: `fixed_layers` columns of fixed particles at `x < 0`
/// held at `surface` (K) from `t = 0`, and `length` columns of unknowns at `x >= 0`, initially at
/// `initial` (K), of conductivity `k` (W/(m K)) and volumetric heat capacity `rho_cp`
/// (J/(m^3 K)). The strip's sides and far end have nothing beyond them (adiabatic).
///
/// The surface of a fixed layer lies at its innermost particles, `x_s = -l0`, so while the
/// diffusion length `2 sqrt(alpha t)` stays well inside the strip
/// `T(x, t) = T0 + (Ts - T0) erfc((x - x_s) / (2 sqrt(alpha t)))`, `alpha = k / rho_cp`
/// (Carslaw & Jaeger 1959, sec. 2.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SemiInfiniteSolid {
    /// Columns of fixed particles (at least `r_e / l0`, so every unknown has full support).
    pub fixed_layers: usize,
    /// Columns of unknown particles.
    pub length: usize,
    /// Rows of the strip.
    pub width: usize,
    /// Initial temperature `T0` (K).
    pub initial: f64,
    /// Temperature `Ts` of the fixed layers (K).
    pub surface: f64,
    /// Thermal conductivity `k` (W/(m K)).
    pub k: f64,
    /// Volumetric heat capacity `rho c_p` (J/(m^3 K)).
    pub rho_cp: f64,
}

impl SemiInfiniteSolid {
    /// The strip's lattice at spacing `l0` (m): the first fixed column at `x = -fixed_layers l0`.
    pub fn lattice(&self, l0: f64) -> Result<HeatLattice<2>, HeatError> {
        HeatLattice::new(
            [self.fixed_layers + self.length, self.width],
            l0,
            SVector::from([-(self.fixed_layers as f64) * l0, 0.0]),
        )
    }

    /// The particles of `lattice` (fixed where `x < 0`, ambient of the convection terms
    /// `initial`, no convection) and the initial temperatures (K).
    pub fn particles(
        &self,
        lattice: &HeatLattice<2>,
    ) -> Result<(ThermalParticles, Vec<f64>), HeatError> {
        let mut p = ThermalParticles::uniform(lattice.len(), self.k, self.rho_cp, self.initial)?;
        let mut t = vec![self.initial; lattice.len()];
        for (i, x) in lattice.positions.iter().enumerate() {
            if x.x < -0.5 * lattice.l0 {
                p.fixed[i] = true;
                t[i] = self.surface;
            }
        }
        Ok((p, t))
    }

    /// Thermal diffusivity `alpha = k / (rho c_p)` (m^2/s).
    pub fn diffusivity(&self) -> f64 {
        self.k / self.rho_cp
    }

    /// Exact temperature (K) at `x` (m) and time `t` (s) on a lattice of spacing `l0` (m).
    pub fn exact(&self, x: f64, t: f64, l0: f64) -> f64 {
        let surface_x = -l0;
        self.initial
            + (self.surface - self.initial)
                * erfc((x - surface_x) / (2.0 * (self.diffusivity() * t).sqrt()))
    }
}

/// One of the two bodies of a [`TwoBodyContact`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactBody {
    /// Columns of particles.
    pub columns: usize,
    /// Initial temperature (K).
    pub temperature: f64,
    /// Thermal conductivity `k` (W/(m K)).
    pub k: f64,
    /// Volumetric heat capacity `rho c_p` (J/(m^3 K)).
    pub rho_cp: f64,
}

impl ContactBody {
    /// Thermal diffusivity `alpha = k / (rho c_p)` (m^2/s).
    pub fn diffusivity(&self) -> f64 {
        self.k / self.rho_cp
    }

    /// Thermal effusivity `e = sqrt(k rho c_p)` (W s^(1/2) / (m^2 K)).
    pub fn effusivity(&self) -> f64 {
        (self.k * self.rho_cp).sqrt()
    }
}

/// Two semi-infinite bodies in contact at `x = 0` from `t = 0` (Carslaw & Jaeger 1959,
/// sec. 2.15): `left` fills `x < 0`, `right` fills `x > 0`, on a 2-D strip `width` rows high, the
/// particle columns at `x = +-(j + 1/2) l0`. The contact temperature is constant,
/// `T_c = (e1 T1 + e2 T2) / (e1 + e2)`, and each body follows
/// `T = T_c + (T_k - T_c) erf(|x| / (2 sqrt(alpha_k t)))` while both diffusion lengths stay
/// inside the strip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBodyContact {
    /// The body at `x < 0`.
    pub left: ContactBody,
    /// The body at `x > 0`.
    pub right: ContactBody,
    /// Rows of the strip.
    pub width: usize,
}

impl TwoBodyContact {
    /// The strip's lattice at spacing `l0` (m).
    pub fn lattice(&self, l0: f64) -> Result<HeatLattice<2>, HeatError> {
        HeatLattice::new(
            [self.left.columns + self.right.columns, self.width],
            l0,
            SVector::from([-(self.left.columns as f64 - 0.5) * l0, 0.0]),
        )
    }

    /// The particles of `lattice` (each body's material, no fixed particle, no convection,
    /// ambient `T2`) and the initial temperatures (K).
    pub fn particles(
        &self,
        lattice: &HeatLattice<2>,
    ) -> Result<(ThermalParticles, Vec<f64>), HeatError> {
        let (l, r) = (self.left, self.right);
        let mut p = ThermalParticles::uniform(lattice.len(), l.k, l.rho_cp, r.temperature)?;
        let mut t = vec![l.temperature; lattice.len()];
        for (i, x) in lattice.positions.iter().enumerate() {
            if x.x > 0.0 {
                p.set_material(i, r.k, r.rho_cp)?;
                t[i] = r.temperature;
            }
        }
        Ok((p, t))
    }

    /// The constant contact temperature `T_c` (K).
    pub fn contact_temperature(&self) -> f64 {
        let (e1, e2) = (self.left.effusivity(), self.right.effusivity());
        (e1 * self.left.temperature + e2 * self.right.temperature) / (e1 + e2)
    }

    /// Exact temperature (K) at `x` (m) and time `t` (s).
    pub fn exact(&self, x: f64, t: f64) -> f64 {
        let tc = self.contact_temperature();
        let body = if x < 0.0 { self.left } else { self.right };
        tc + (body.temperature - tc) * erf(x.abs() / (2.0 * (body.diffusivity() * t).sqrt()))
    }

    /// The numerical contact temperature (K) from the temperatures `t` of the two columns next
    /// to the contact (`x = -l0/2` and `+l0/2`, averaged over the rows), by flux continuity over
    /// the two half spacings: `T_c = (k1 T_l + k2 T_r) / (k1 + k2)`.
    pub fn numerical_contact_temperature(&self, lattice: &HeatLattice<2>, t: &[f64]) -> f64 {
        let half = 0.5 * lattice.l0;
        let (mut tl, mut nl, mut tr, mut nr) = (0.0, 0.0, 0.0, 0.0);
        for (x, ti) in lattice.positions.iter().zip(t) {
            if (x.x + half).abs() < 1e-6 * lattice.l0 {
                tl += ti;
                nl += 1.0;
            }
            if (x.x - half).abs() < 1e-6 * lattice.l0 {
                tr += ti;
                nr += 1.0;
            }
        }
        let (k1, k2) = (self.left.k, self.right.k);
        (k1 * tl / nl + k2 * tr / nr) / (k1 + k2)
    }
}

/// A Gaussian temperature pulse of width `s0` (m) and amplitude `amplitude` (K) over the
/// background `background` (K), centred at the origin, in free space (Carslaw & Jaeger 1959,
/// sec. 10.3): `T = T0 + A (s0^2 / s^2)^(D/2) exp(-r^2 / (2 s^2))` with
/// `s^2 = s0^2 + 2 alpha t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussianPulse {
    /// Initial width `s0` (m).
    pub s0: f64,
    /// Peak excess at `t = 0` (K).
    pub amplitude: f64,
    /// Background temperature `T0` (K).
    pub background: f64,
}

impl GaussianPulse {
    /// Exact temperature (K) at `x` (m) after time `t` (s) in a medium of diffusivity
    /// `alpha` (m^2/s).
    pub fn exact<const D: usize>(&self, x: &SVector<f64, D>, t: f64, alpha: f64) -> f64 {
        let s2 = self.s0 * self.s0 + 2.0 * alpha * t;
        self.background
            + self.amplitude
                * (self.s0 * self.s0 / s2).powf(D as f64 / 2.0)
                * (-x.norm_squared() / (2.0 * s2)).exp()
    }

    /// Relative L2 error of the excess over all particles at time `t` (s),
    /// `||T - T_exact||_2 / ||T_exact - T0||_2`.
    pub fn relative_l2<const D: usize>(
        &self,
        positions: &[SVector<f64, D>],
        temperature: &[f64],
        t: f64,
        alpha: f64,
    ) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for (x, ti) in positions.iter().zip(temperature) {
            let e = self.exact(x, t, alpha);
            num += (ti - e).powi(2);
            den += (e - self.background).powi(2);
        }
        (num / den).sqrt()
    }
}
