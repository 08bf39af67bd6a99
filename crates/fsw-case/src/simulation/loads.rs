//! What the tool exerts on the workpiece (force, torque, power) and the energy ledger of a run.

use super::{lift, FswSimulation, Step};
use mps_kernels::NeighborList;
use mps_solvers::{ParticleKind, Particles, StepError};
use nalgebra::Vector3;
use rayon::prelude::*;

/// Loads the tool exerts on the workpiece, evaluated two ways (`V = l0^D`; 2-D figures are per
/// metre of depth).
///
/// **Stress-based** ([`force`](Self::force), [`torque`](Self::torque), [`power`](Self::power)):
/// the traction `-sigma nu` on the workpiece's boundary with the tool (`sigma = -P I + 2 eta D`,
/// `nu` the tool's outward normal), written as a volume average over the shell `0 < d < delta` of workpiece
/// particles at distance `d` from the tool (weak form with the test function
/// `phi = 1 - d / delta`, exact for steady Stokes flow, `delta = 2 l0`):
///
/// ```text
/// F = -(1/delta) sum_shell V sigma_i nu_i,   M = -(1/delta) sum_shell V (a x (x_i - o)) . sigma_i nu_i,
/// P_mech = -(1/delta) sum_shell V u_rigid(x_i) . sigma_i nu_i
/// ```
///
/// (inertia, `Re << 1` in FSW, and the thread's share of the power are left out).
///
/// **Pair-based** ([`pair_force`](Self::pair_force), [`pair_torque`](Self::pair_torque),
/// [`pair_power`](Self::pair_power)): the step's own pair forces between workpiece particles `i`
/// and tool particles `j`, gathered by the step where it computes them
/// ([`SemiImplicitStep::wall_forces`](mps_solvers::SemiImplicitStep::wall_forces)):
/// `F_j = V [sum_i a_ij (u*_j - u*_i) - sum_i g_ij (P_j - P^_i)]` (`a_ij` the viscous Laplacian
/// coefficients of the prediction at `r^k` with its solution `u*`, `g_ij` the pressure-gradient
/// weights of the correction at `r*`), force `sum_j F_j`, torque `a . sum_j (x_j - o) x F_j`,
/// power `sum_j F_j . u_j` (with [`mps_solvers::ViscousForm::CentralForce`] the viscous part is
/// the central pair force `(d + 2) a_ij e_ij (e_ij . (u_j - u_i))` the step used). The vector
/// MPS Laplacian does not conserve angular momentum (a
/// rotating neighbourhood exerts pair forces `a_ij omega a x r_ij` on each particle that cancel
/// as forces but not as torques), so this torque misses a large part of the transmitted one in
/// a rotating flow: `docs/fsw.md` measures both against circular Couette flow.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ToolLoads {
    /// Force on the workpiece from the surface traction (N; N/m in 2-D), world frame.
    pub force: Vector3<f64>,
    /// Torque about the tool axis on the workpiece from the surface traction (N m; N in 2-D):
    /// what the spindle supplies.
    pub torque: f64,
    /// Mechanical power of the rigid tool motion against the traction (W; W/m in 2-D).
    pub power: f64,
    /// Force from the step's pair terms (N; N/m in 2-D).
    pub pair_force: Vector3<f64>,
    /// Torque from the step's pair terms (N m; N in 2-D).
    pub pair_torque: f64,
    /// Power `sum f_ij . u_j` of the step's pair terms (W; W/m in 2-D).
    pub pair_power: f64,
}

/// Time integrals of the energy flows since the start (J; J/m in 2-D).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyTotals {
    /// Mechanical work of the tool on the workpiece.
    pub mechanical_work: f64,
    /// Viscous dissipation.
    pub dissipation: f64,
    /// Plastic heat released.
    pub plastic_heat: f64,
    /// Heat conducted into the tool.
    pub heat_into_tool: f64,
    /// Heat lost to air (and backing plate).
    pub heat_to_air: f64,
}

/// Thickness of the shell of the stress-based tool loads, in `l0`.
const SHELL_LAYERS: f64 = 2.0;

/// The neighbour list of `step`'s contexts at the current positions of `particles` (radius
/// `r_e + skin`).
///
/// # Errors
/// As `SemiImplicitStep::contexts_at`: the list was updated for other positions.
pub(super) fn current_list<'s, const D: usize>(
    step: &'s Step<D>,
    particles: &'s Particles<D>,
) -> Result<&'s NeighborList, StepError> {
    Ok(step.contexts_at(&particles.position)?.gradient.list())
}

impl<const D: usize> FswSimulation<D> {
    /// The dissipation share `s_i` of every particle: 1 for workpiece particles, 1/2 for wall
    /// particles within `1.5 l0` of a workpiece particle (the first wall layer), 0 otherwise.
    pub(super) fn update_dissipation_share(&mut self) -> Result<(), StepError> {
        let limit2 = (1.5 * self.l0).powi(2);
        let p = &self.particles;
        let list = current_list(&self.step, p)?;
        self.share.par_iter_mut().enumerate().for_each(|(i, s)| {
            *s = if p.kind[i] == ParticleKind::Fluid {
                1.0
            } else if list.neighbors(i).iter().any(|&j| {
                let j = j as usize;
                p.kind[j] == ParticleKind::Fluid
                    && (p.position[j] - p.position[i]).norm_squared() < limit2
            }) {
                0.5
            } else {
                0.0
            };
        });
        Ok(())
    }

    /// Force, torque and power of the tool on the workpiece, stress- and pair-based (see
    /// [`ToolLoads`]).
    pub(super) fn tool_loads(&mut self) -> Result<ToolLoads, StepError> {
        let t = self.time();
        let motion = *self.motion();
        let origin = motion.origin(t);
        let axis = motion.axis().into_inner();
        let vol = self.particle_volume();
        let delta = SHELL_LAYERS * self.l0;
        let h = 1e-3 * self.l0;
        let p = &self.particles;
        let (eta, vgrad) = (&self.step.viscous.eta, &self.grad);
        let surface = &*self.surface;
        let distance = |x: &Vector3<f64>| surface.distance(&motion.to_tool(x, t));
        // One row per particle, in a buffer kept between steps.
        let mut per_particle = std::mem::take(&mut self.load_rows);
        per_particle.resize(p.len(), ToolLoads::default());
        let row = |i: usize| {
            let mut out = ToolLoads::default();
            if p.kind[i] != ParticleKind::Fluid {
                return out;
            }
            // Stress-based: the shell 0 < d < delta.
            let x = lift(&p.position[i]);
            let d = distance(&x);
            if d > 0.0 && d < delta {
                let mut nu = Vector3::zeros();
                for k in 0..D {
                    let mut e = Vector3::zeros();
                    e[k] = h;
                    nu[k] = (distance(&(x + e)) - distance(&(x - e))) / (2.0 * h);
                }
                if nu.norm() > 0.0 {
                    let nu = nu.normalize();
                    let l = &vgrad[i];
                    let mut sigma = nalgebra::Matrix3::<f64>::zeros();
                    for r in 0..D {
                        for c in 0..D {
                            sigma[(r, c)] = eta[i] * (l[(r, c)] + l[(c, r)]);
                        }
                        sigma[(r, r)] -= p.pressure[i];
                    }
                    let traction = -(sigma * nu) * (vol / delta);
                    let r = x - origin;
                    out.force = traction;
                    out.torque = axis.cross(&r).dot(&traction);
                    out.power = motion.rigid_velocity(&x, t).dot(&traction);
                }
            }
            out
        };
        per_particle
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, out)| *out = row(i));
        let mut loads = per_particle
            .iter()
            .fold(ToolLoads::default(), |acc, l| ToolLoads {
                force: acc.force + l.force,
                torque: acc.torque + l.torque,
                power: acc.power + l.power,
                ..ToolLoads::default()
            });
        // Pair-based: the pair forces the step recorded for the tool particles, in particle
        // order.
        for (j, f) in self.step.wall_forces().iter().enumerate() {
            if !self.is_tool[j] {
                continue;
            }
            let f = lift(f);
            loads.pair_force += f;
            loads.pair_torque += (lift(&p.position[j]) - origin).cross(&f).dot(&axis);
            loads.pair_power += f.dot(&lift(&p.velocity[j]));
        }
        self.load_rows = per_particle;
        Ok(loads)
    }
}
