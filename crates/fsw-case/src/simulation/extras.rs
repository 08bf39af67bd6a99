//! What the coupled step does beyond the paper's model, each with its own state, called from
//! [`FswSimulation::step`] through two hooks around the heat step:
//!
//! - **temperature-dependent thermal properties**: before the heat step, every particle's
//!   conductivity `k_i = k(T_i^n)` and volumetric heat capacity `C_i = rho(T_i^n) c_p(T_i^n)`
//!   from its material's [`ThermalLaw`] (tool particles the tool's, edge and workpiece
//!   particles the workpiece's); the heat step then uses them as constants over the step
//!   (explicit in the properties);
//! - **contact** ([`crate::contact`]): the friction heat of the slipping contact, released in
//!   the tool's first layer, and the Coulomb contact state's update for the next step;
//! - the **heat split** ([`HeatSplit`]): where the generated heat has gone.

use super::loads::current_list;
use super::{FswSimulation, StepError};
use crate::contact::{coulomb_state, relaxation, ContactModel};
use crate::material::ThermalLaw;
use crate::scene::ParticleRole;
use materials::ThermalProperties;
use mps_solvers::heat::ThermalParticles;
use mps_solvers::ParticleKind;
use rayon::prelude::*;

/// Where the generated heat has gone since the start (J; J/m in 2-D), from the heat step's own
/// terms:
///
/// ```text
/// generated = sum_steps dt V sum_i (Q_plastic,i + Q_friction,i)
/// workpiece = sum_steps V sum_{i plate} C_i (T_i^{n+1} - T_i^n)     (workpiece and edge particles)
/// tool      = sum_steps V sum_{i tool}  C_i (T_i^{n+1} - T_i^n)
/// backing   = sum_steps dt l0^(D-1) sum_{i bottom} h_b (T_i^theta - T_inf)
/// air       = (all convective loss) - backing
/// ```
///
/// (`T^theta = T^n + theta (T^{n+1} - T^n)`, `theta` of the heat scheme). The four parts add up
/// to the generated heat to the heat solver's energy balance (rounding for the explicit
/// scheme, the linear-solver tolerance for the implicit ones).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HeatSplit {
    /// Heat generated: plastic heat and friction heat (J).
    pub generated: f64,
    /// Heat stored in the plate (workpiece and edge particles) (J).
    pub workpiece: f64,
    /// Heat stored in the tool (J).
    pub tool: f64,
    /// Heat lost through the backing plate (J).
    pub backing: f64,
    /// Heat lost to the air (J); filled by [`FswSimulation::heat_split`].
    pub air: f64,
}

impl HeatSplit {
    /// Shares of the generated heat `[workpiece, tool, backing, air]` (-); NaN before any
    /// heat is generated.
    pub fn shares(&self) -> [f64; 4] {
        let g = if self.generated > 0.0 {
            self.generated
        } else {
            f64::NAN
        };
        [
            self.workpiece / g,
            self.tool / g,
            self.backing / g,
            self.air / g,
        ]
    }
}

/// The extra state of an [`FswSimulation`] (see the [module docs](self)).
#[derive(Debug, Clone, Default)]
pub(super) struct Extras {
    /// Thermal laws of workpiece and tool, when temperature-dependent.
    thermal: Option<(ThermalLaw, ThermalLaw)>,
    /// Contact model.
    contact: ContactModel,
    /// Contact state `delta_i` of every particle (empty: sticking).
    pub(super) delta: Vec<f64>,
    /// Friction heat source of every particle (W/m^3) for the coming heat step.
    friction_source: Vec<f64>,
    /// Friction heat of the last step (W).
    friction_heat: f64,
    /// Heat split totals (the air share is derived).
    pub(super) split: HeatSplit,
    /// `T^n` of the step being taken (scratch).
    t_prev: Vec<f64>,
    /// Per tool particle: mean positive pressure (Pa), mean shear stress (Pa) and count of
    /// its workpiece neighbours (scratch).
    near: Vec<(f64, f64, usize)>,
}

impl Extras {
    /// Adds the friction heat sources to the heat step's sources (nothing when sticking).
    pub(super) fn add_friction_sources(&self, th: &mut ThermalParticles) {
        if self.friction_source.is_empty() {
            return;
        }
        for (q, f) in th.source.iter_mut().zip(&self.friction_source) {
            *q += f;
        }
    }
}

impl<const D: usize> FswSimulation<D> {
    /// Makes the thermal properties temperature-dependent: `workpiece` for workpiece and edge
    /// particles, `tool` for tool particles, refreshed from `T^n` before every heat step.
    pub fn set_thermal_laws(&mut self, workpiece: ThermalLaw, tool: ThermalLaw) {
        self.extras.thermal = Some((workpiece, tool));
    }

    /// Sets the contact condition ([`crate::contact`]) and the initial contact state of every
    /// tool particle; [`ContactModel::Sticking`] is the paper's (and the default).
    pub fn set_contact_model(&mut self, model: ContactModel) {
        self.extras.contact = model;
        if model.is_sticking() {
            self.extras.delta.clear();
        } else {
            self.extras.delta = vec![model.initial_state(); self.particles.len()];
        }
        self.step.walls.set_contact_state(&self.extras.delta);
        self.step.walls.set_spin_factor(match model {
            ContactModel::Slip { slip_ratio } => Some(1.0 - slip_ratio),
            _ => None,
        });
    }

    /// The contact condition.
    pub fn contact_model(&self) -> ContactModel {
        self.extras.contact
    }

    /// Contact state `delta_i` of every particle (only tool particles' are used; empty for
    /// the sticking contact).
    pub fn contact_state(&self) -> &[f64] {
        &self.extras.delta
    }

    /// Friction heat released at the slipping contact in the last step (W; W/m in 2-D).
    pub fn friction_heat(&self) -> f64 {
        self.extras.friction_heat
    }

    /// Where the generated heat has gone since the start ([`HeatSplit`]).
    pub fn heat_split(&self) -> HeatSplit {
        HeatSplit {
            air: self.totals.heat_to_air - self.extras.split.backing,
            ..self.extras.split
        }
    }

    /// Volumetric heat capacity `C_i` (J/(m^3 K)) of every particle as the last heat step used
    /// it (empty with heat off).
    pub fn heat_capacity(&self) -> &[f64] {
        self.heat
            .as_ref()
            .map_or(&[][..], |h| &h.particles().heat_capacity)
    }

    /// Before the heat step: thermal properties at `T^n`, the friction heat sources (from the
    /// step's torque `torque`, N m; N in 2-D), the contact state for the next step, `T^n` kept
    /// for the heat split.
    pub(super) fn before_heat(&mut self, dt: f64, torque: f64) -> Result<(), StepError> {
        if let (Some((w, t)), Some(heat)) = (&self.extras.thermal, self.heat.as_mut()) {
            let th = heat.particles_mut();
            let (is_tool, temp) = (&self.is_tool, &self.temperature);
            th.conductivity
                .par_iter_mut()
                .zip(th.heat_capacity.par_iter_mut())
                .enumerate()
                .for_each(|(i, (k, c))| {
                    let law = if is_tool[i] { t } else { w };
                    *k = law.conductivity(temp[i]);
                    *c = law.volumetric_heat_capacity(temp[i]);
                });
        }
        if self.heat.is_some() {
            self.extras.t_prev.clear();
            self.extras.t_prev.extend_from_slice(&self.temperature);
        }
        if self.extras.contact.is_sticking() {
            return Ok(());
        }
        let n = self.particles.len();
        let motion = *self.step.walls.motion();
        let time = self.step.time();
        let p = &self.particles;
        let list = current_list(&self.step, p)?;
        let eta = &self.step.viscous.eta;
        let (eps, is_tool, share) = (&self.epsdot, &self.is_tool, &self.share);
        let ex = &mut self.extras;
        // Per tool particle: mean positive pressure and von Mises shear stress
        // sqrt(3) eta epsdot of its workpiece neighbours, and how many there are.
        ex.near.resize(n, (0.0, 0.0, 0));
        ex.near.par_iter_mut().enumerate().for_each(|(j, out)| {
            *out = (0.0, 0.0, 0);
            if !is_tool[j] {
                return;
            }
            let (mut ps, mut ts, mut c) = (0.0, 0.0, 0usize);
            for &i in list.neighbors(j) {
                let i = i as usize;
                if p.kind[i] == ParticleKind::Fluid {
                    ps += p.pressure[i].max(0.0);
                    ts += 3f64.sqrt() * eta[i] * eps[i];
                    c += 1;
                }
            }
            if c > 0 {
                *out = (ps / c as f64, ts / c as f64, c);
            }
        });
        let l0 = self.l0;
        let (near, delta) = (&ex.near, &ex.delta);
        // Contact weights w_j = tau_j |omega a x (x_j - o)| / l0 (W/m^3 at sticking), then the
        // sources Q_j = c (1 - delta_j) w_j with c scaling sum_j V w_j to the spindle power
        // omega M (see crate::contact).
        ex.friction_source.resize(n, 0.0);
        ex.friction_source
            .par_iter_mut()
            .enumerate()
            .for_each(|(j, q)| {
                let (_, tau, c) = near[j];
                *q = if c == 0 || share[j] == 0.0 {
                    0.0
                } else {
                    let x = super::lift(&p.position[j]);
                    tau * motion.rotation_velocity(&x, time).norm() / l0
                };
            });
        let vol = l0.powi(D as i32);
        let total: f64 = ex.friction_source.iter().sum::<f64>() * vol;
        let spindle = (motion.omega() * torque).max(0.0);
        let scale = if total > 0.0 && spindle.is_finite() {
            spindle / total
        } else {
            0.0
        };
        ex.friction_source
            .par_iter_mut()
            .zip(delta.par_iter())
            .for_each(|(q, d)| *q *= scale * (1.0 - d));
        ex.friction_heat = ex.friction_source.iter().sum::<f64>() * vol;
        if self.heat.is_none() {
            // Nothing to release the heat into: it is reported, not added.
            ex.friction_source.clear();
        }
        if let ContactModel::Coulomb {
            friction_coefficient: mu,
            contact_pressure,
        } = self.extras.contact
        {
            let r = relaxation(dt);
            let near = &self.extras.near;
            self.extras
                .delta
                .par_iter_mut()
                .enumerate()
                .for_each(|(j, d)| {
                    let (pm, tau, c) = near[j];
                    if c > 0 {
                        let target = coulomb_state(mu, contact_pressure.unwrap_or(pm), tau);
                        *d += r * (target - *d);
                    }
                });
            self.step.walls.set_contact_state(&self.extras.delta);
        }
        Ok(())
    }

    /// After the heat step of `dt` (s): the heat split.
    pub(super) fn after_heat(&mut self, dt: f64) {
        let Some(heat) = self.heat.as_ref() else {
            return;
        };
        let th = heat.particles();
        let vol = self.particle_volume();
        let face = self.l0.powi(D as i32 - 1);
        let theta = self.physics.heat_scheme.theta();
        let ambient = self.physics.ambient;
        let (mut plate, mut tool, mut backing, mut generated) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..self.temperature.len() {
            let (t1, t0) = (self.temperature[i], self.extras.t_prev[i]);
            let stored = th.heat_capacity[i] * (t1 - t0) * vol;
            match self.roles[i] {
                ParticleRole::Tool(_) => tool += stored,
                _ => plate += stored,
            }
            if self.bottom[i] {
                let t_theta = t0 + theta * (t1 - t0);
                backing += th.convection[i] * (t_theta - ambient) * face * dt;
            }
            generated += th.source[i] * vol * dt;
        }
        let s = &mut self.extras.split;
        s.generated += generated;
        s.workpiece += plate;
        s.tool += tool;
        s.backing += backing;
    }
}
