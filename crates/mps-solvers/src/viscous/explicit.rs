//! Explicit (forward Euler) viscosity.

use super::*;

/// Explicit (forward Euler) viscosity:
/// `u*_i = u_i + dt ( (1/rho_i) sum_j a_ij (u_j - u_i) + g )` on free particles, with the
/// harmonic-mean coefficients of the module docs.
///
/// Before updating, the step is checked against the Gershgorin bound of
/// [`timestep`](crate::timestep): `dt max_i sum_j a_ij / rho_i <= max_viscous_number` (default 1,
/// the bound under which the update is stable and monotone); a violation is
/// [`StepError::StabilityLimit`] naming the limit and the largest admissible `dt`. `force = true`
/// skips the check (to demonstrate the instability); the prediction then still returns
/// [`StepError::NonFinite`] if the velocity overflows.
#[derive(Clone, Debug)]
pub struct ExplicitViscosity {
    /// Dynamic viscosity per particle (Pa s); walls need a value too (it enters the harmonic mean).
    pub eta: Vec<f64>,
    /// Periodic images, if any.
    pub images: Option<PeriodicImages>,
    /// Largest accepted explicit viscous number (default 1, the Gershgorin bound).
    pub max_viscous_number: f64,
    /// Skip the stability check (default `false`).
    pub force: bool,
    coeffs: Vec<f64>,
    old: Vec<f64>,
}

impl ExplicitViscosity {
    /// Explicit viscosity with the per-particle dynamic viscosity `eta` (Pa s).
    pub fn new(eta: Vec<f64>) -> Self {
        Self {
            eta,
            images: None,
            max_viscous_number: 1.0,
            force: false,
            coeffs: Vec::new(),
            old: Vec::new(),
        }
    }

    viscosity_field_methods!();

    /// With the stability check switched off (`force = true`) or on.
    pub fn forced(mut self, force: bool) -> Self {
        self.force = force;
        self
    }
}

impl<const D: usize> ViscousTerm<D> for ExplicitViscosity {
    fn predict<W: WeightFunction>(
        &mut self,
        ctx: &OperatorContext<'_, D, W>,
        rho: &[f64],
        fixed: &[bool],
        g: SVector<f64, D>,
        dt: f64,
        u: &mut [SVector<f64, D>],
    ) -> Result<ViscousStats, StepError> {
        let start = Instant::now();
        let n = ctx.len();
        let images = self.images.as_ref();
        check_common(n, rho, fixed, &g, dt, u, images)?;
        check_viscosity(n, &self.eta)?;
        let active = |i: usize| is_active(images, fixed, i);
        let rate = viscous_coefficients(ctx, &self.eta, rho, active, &mut self.coeffs);
        let number = dt * rate;
        if !self.force {
            check_explicit_viscous(dt, rate, self.max_viscous_number)?;
        }
        // Old velocities, flattened (component-major per particle), read through the images.
        self.old.clear();
        self.old.extend(u.iter().flat_map(|v| v.iter().copied()));
        let old = &self.old;
        let coeffs = &self.coeffs;
        let list = ctx.list();
        u.par_iter_mut().enumerate().for_each(|(i, ui)| {
            if !active(i) {
                return;
            }
            let range = list.row_range(i);
            let a = &coeffs[range];
            let mut lap = SVector::<f64, D>::zeros();
            for (&j, &aij) in list.neighbors(i).iter().zip(a) {
                let s = resolve(images, fixed, j as usize);
                for c in 0..D {
                    lap[c] += aij * (old[s * D + c] - old[i * D + c]);
                }
            }
            *ui += (lap / rho[i] + g) * dt;
        });
        if let Some(p) = images {
            p.refresh(fixed, u);
        }
        check_output(u)?;
        Ok(ViscousStats {
            method: ViscousMethod::Explicit,
            iterations: ComponentIterations::default(),
            relative_residual: 0.0,
            unknowns: 0,
            viscous_number: number,
            damping_per_mass: 0.0,
            pair_dissipation: 0.0,
            wall_power: 0.0,
            setup_seconds: 0.0,
            preconditioner_reused: false,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}
