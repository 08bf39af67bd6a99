//! The checks of `[physics]` ([`FswPhysics::validate`]; the table deserialises into
//! [`FswPhysics`] itself), and the explicit heat step's limit on the initial lattice.

use super::in_range;
use crate::error::{short, FswError};
use crate::material::SceneMaterials;
use crate::scene::PlateSpec;
use crate::simulation::{FswPhysics, FswPressureSource};
use mps_solvers::heat::TimeScheme;
use mps_solvers::{ParticleRegularisation, SecondaryCriterion, ShiftCoefficient};

/// Largest `physics.preconditioner_steps`.
pub const MAX_PRECONDITIONER_STEPS: usize = 100;

/// Largest heat-transfer coefficient accepted for air or the backing plate, W/(m^2 K): above
/// the boiling-water range (about 1e5) no contact or convection coefficient is physical.
pub const MAX_HEAT_TRANSFER: f64 = 1e6;
/// Largest PPE compressibility accepted, 1/Pa: a thousand times softer than water (4.6e-10);
/// metals are near 1e-11.
pub const MAX_COMPRESSIBILITY: f64 = 1e-6;
/// Largest PPE relaxation `gamma` accepted: the sources' defaults are 0.01 (mixed) and 1
/// (number density); at 2 the reduced plan view already runs away within 40 steps.
pub const MAX_RELAXATION: f64 = 1.0;
/// Largest gravity accepted, m/s^2 (100 g).
pub const MAX_GRAVITY: f64 = 1e3;
/// Smallest relative solver tolerance accepted (below it rounding stalls the iteration).
pub const MIN_TOLERANCE: f64 = 1e-14;
/// Lowest ambient temperature accepted, K: the material data (Sellars–Tegart law, thermal
/// properties) are fitted at and above room temperature; far below it they are meaningless.
pub const MIN_AMBIENT: f64 = 200.0;

impl FswPhysics {
    /// Checks every value against its physical range and returns the first refusal, which
    /// names the scene key (`physics.air_h_w_m2k`, `physics.regularisation.max_shift`, ...), the
    /// value and the fix. `solidus` (K) bounds the ambient temperature from above.
    pub fn validate(&self, solidus: f64) -> Result<(), FswError> {
        let tol = |key: &'static str, x: f64| {
            if (MIN_TOLERANCE..1.0).contains(&x) {
                Ok(())
            } else {
                Err(FswError::key(
                    key,
                    x,
                    format!(
                        "a relative tolerance lies in [{}, 1), e.g. 1e-6",
                        short(MIN_TOLERANCE)
                    ),
                ))
            }
        };
        in_range(
            "physics.re_over_l0",
            self.re_over_l0,
            1.5,
            4.5,
            "the effective radius in units of l0 (the paper: about 2)",
        )?;
        let t = self.ambient;
        if !(t.is_finite() && t >= MIN_AMBIENT && t < solidus) {
            return Err(FswError::key(
                "physics.ambient_k",
                t,
                format!(
                    "the ambient temperature must lie in [{}, {}) K (the material data hold from about room temperature up to the workpiece's solidus, {} K): e.g. 293",
                    short(MIN_AMBIENT),
                    short(solidus),
                    short(solidus)
                ),
            ));
        }
        in_range(
            "physics.air_h_w_m2k",
            self.air_h,
            0.0,
            MAX_HEAT_TRANSFER,
            "the air heat-transfer coefficient (W/(m^2 K); still air 5 to 25, the paper 50)",
        )?;
        in_range(
            "physics.backing_h_w_m2k",
            self.backing_h,
            0.0,
            MAX_HEAT_TRANSFER,
            "the backing-plate heat-transfer coefficient (W/(m^2 K); 0 is adiabatic)",
        )?;
        in_range(
            "physics.compressibility_1_pa",
            self.compressibility,
            0.0,
            MAX_COMPRESSIBILITY,
            "the compressibility 1/K (1/Pa; aluminium 1/70e9 = 1.4e-11)",
        )?;
        in_range(
            "physics.neighbor_skin_over_l0",
            self.neighbor_skin_over_l0,
            0.0,
            2.0,
            "the Verlet skin in units of l0 (a larger skin rebuilds the list less often but keeps more pairs)",
        )?;
        tol("physics.viscous_tolerance", self.viscous_tolerance)?;
        tol("physics.pressure_tolerance", self.pressure_tolerance)?;
        if let FswPressureSource::Split(s) = self.pressure_source {
            tol(
                "physics.pressure_source.density_tolerance",
                s.density_tolerance,
            )?;
        }
        let relaxation = match self.pressure_source {
            FswPressureSource::Mixed(s) => s.relaxation,
            FswPressureSource::NumberDensity(s) => s.relaxation,
            FswPressureSource::Split(s) => s.relaxation,
        };
        in_range(
            "physics.pressure_source.relaxation",
            relaxation,
            0.0,
            MAX_RELAXATION,
            "the relaxation gamma of the density term (defaults 0.3 split, 0.01 mixed, 1 number density)",
        )?;
        let k = self.preconditioner_steps;
        if !(1..=MAX_PRECONDITIONER_STEPS).contains(&k) {
            return Err(FswError::key(
                "physics.preconditioner_steps",
                k as f64,
                "between 1 (a new IC(0) factorisation every step) and 100",
            ));
        }
        in_range(
            "physics.gravity_m_s2",
            self.gravity,
            0.0,
            MAX_GRAVITY,
            "gravity (m/s^2 along -z; 9.81 on Earth)",
        )?;
        self.check_regularisation()?;
        in_range(
            "physics.surface.beta",
            self.surface.beta,
            0.5,
            1.0,
            "the free-surface threshold beta of n* < beta n0 (default 0.97)",
        )?;
        match self.surface.secondary {
            SecondaryCriterion::None => {}
            SecondaryCriterion::Asymmetry { threshold } => {
                in_range(
                    "physics.surface.secondary.threshold",
                    threshold,
                    0.0,
                    1.0,
                    "the neighbourhood-asymmetry threshold of the free-surface detection (0.1 - 0.2 typical)",
                )?;
            }
            SecondaryCriterion::NeighborCount { ratio } => {
                in_range(
                    "physics.surface.secondary.ratio",
                    ratio,
                    0.5,
                    1.0,
                    "the share of the lattice's neighbour count below which a particle is on the surface (0.85 typical)",
                )?;
            }
        }
        Ok(())
    }

    /// The ranges of `physics.regularisation`'s parameters.
    fn check_regularisation(&self) -> Result<(), FswError> {
        match self.regularisation {
            ParticleRegularisation::None => {}
            ParticleRegularisation::Collision(c) => {
                in_range(
                    "physics.regularisation.distance",
                    c.distance,
                    0.05,
                    1.0,
                    "the collision distance in units of l0 (default 0.5)",
                )?;
                in_range(
                    "physics.regularisation.restitution",
                    c.restitution,
                    0.0,
                    1.0,
                    "the coefficient of restitution (default 0.2)",
                )?;
            }
            ParticleRegularisation::Shifting(s) => {
                match s.coefficient {
                    ShiftCoefficient::Spacing { a } => in_range(
                        "physics.regularisation.coefficient.a",
                        a,
                        0.01,
                        0.5,
                        "the shifting coefficient A of D = A l0^2 (default 0.2; above 0.26 the shift overshoots)",
                    )?,
                    ShiftCoefficient::Velocity { a } => in_range(
                        "physics.regularisation.coefficient.a",
                        a,
                        1e-3,
                        1e3,
                        "the shifting coefficient A of D = A l0 |u| dt (Skillen et al. 2013)",
                    )?,
                };
                in_range(
                    "physics.regularisation.max_shift",
                    s.max_shift,
                    0.001,
                    0.5,
                    "the bound on one step's shift in units of l0 (default 0.1)",
                )?;
            }
        }
        Ok(())
    }
}

/// The largest forward-Euler heat step (s) on the initial lattice:
/// `stability_limit / max_i (S_i + g_i) / C_i` with `S_i = 2 D k_i* / lambda` on a full
/// neighbourhood (`k_i*` the largest pair conductivity a particle of either material can have,
/// its own or the harmonic mean with the other material), `g = h / l0` the largest
/// heat-transfer coefficient: the limit the heat step checks at step 0. With
/// temperature-dependent properties, the largest `k` and smallest `rho c_p` between the
/// ambient temperature and the solidus.
pub(super) fn explicit_heat_dt(
    plan: bool,
    plate: &PlateSpec,
    physics: &FswPhysics,
    materials: &SceneMaterials,
) -> Result<f64, FswError> {
    use mps_kernels::{InverseDistance, LatticeConstants};
    let l0 = plate.spacing;
    let re = physics.re_over_l0 * l0;
    let (dim, lambda) = if plan {
        (
            2.0,
            LatticeConstants::compute::<2, _>(&InverseDistance, re, l0)?.lambda,
        )
    } else {
        (
            3.0,
            LatticeConstants::compute::<3, _>(&InverseDistance, re, l0)?.lambda,
        )
    };
    let range = (physics.ambient, materials.solidus().max(physics.ambient));
    let (kw, cw) = materials
        .workpiece_thermal
        .max_conductivity_and_min_capacity(range.0, range.1);
    let (kt, ct) = materials
        .tool_thermal
        .max_conductivity_and_min_capacity(range.0, range.1);
    let harmonic = 2.0 * kw * kt / (kw + kt);
    let g = physics.air_h.max(physics.backing_h) / l0;
    let rate = |k: f64, c: f64| (2.0 * dim * k.max(harmonic) / lambda + g) / c;
    let max_rate = rate(kw, cw).max(rate(kt, ct));
    let limit = mps_solvers::heat::HeatSettings::new(TimeScheme::ForwardEuler).stability_limit;
    Ok(limit / max_rate)
}
