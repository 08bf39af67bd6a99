//! Tracers: the joint-side colours of the particles (advancing / retreating at `t = 0`, the
//! paper's Fig. 2 "plastic flow ... examined by particle trace"), the paths of a few seeded
//! particles through the stir zone, and an advancing/retreating **asymmetry** figure:
//!
//! ```text
//! f_RA = N(retreating at t = 0, now on the advancing side) / N(now on the advancing side)
//! f_AR = N(advancing at t = 0, now on the retreating side) / N(now on the retreating side)
//! ```
//!
//! over the workpiece particles **behind the tool** (tool-frame `x < 0` in the travel
//! direction, world `x < o_x(t)`), within the shoulder radius of the axis (the probe's diameter
//! in a plan view) and, in 3-D, between the plate's top and the probe tip: the share of
//! material carried across the joint line by the tool. Both are 0 before the tool has moved
//! material; the asymmetry of FSW shows as `f_RA != f_AR` (retreating-side material is swept
//! round the back of the probe onto the advancing side).

use crate::motion::ToolMotion;
use crate::scene::{joint_side, JointSide, ParticleRole};
use crate::simulation::{lift, FswSimulation};
use nalgebra::Vector3;

/// The stir-zone region of the asymmetry figure and of the tracer seeds (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StirZone {
    /// Radius (m) of the region about the tool axis: the shoulder's (the probe diameter in a
    /// plan view).
    pub radius: f64,
    /// Probe radius at the shoulder (m).
    pub probe_radius: f64,
    /// Probe length (m); 0 in a plan view.
    pub probe_length: f64,
    /// The joint line `y` (m).
    pub joint_y: f64,
    /// The plate's top `z` (m); 0 in a plan view.
    pub top: f64,
}

/// The two asymmetry shares `(f_RA, f_AR)` (see the [module docs](self)) of `sim` now; NaN
/// where a side holds no particle of the region.
pub fn asymmetry<const D: usize>(sim: &FswSimulation<D>, zone: &StirZone) -> (f64, f64) {
    let motion = sim.motion();
    let t = sim.time();
    let o = motion.origin(t);
    let (mut on_a, mut on_r, mut r_on_a, mut a_on_r) = (0usize, 0usize, 0usize, 0usize);
    let p = sim.particles();
    for ((x, role), side) in p.position.iter().zip(sim.roles()).zip(sim.sides()) {
        if *role != ParticleRole::Workpiece {
            continue;
        }
        let x = lift(x);
        let behind = x.x < o.x && (x.x - o.x).hypot(x.y - o.y) <= zone.radius;
        let deep = D == 2 || (x.z <= zone.top && x.z >= zone.top - zone.probe_length);
        if !(behind && deep) {
            continue;
        }
        match joint_side(motion, x.y - zone.joint_y) {
            JointSide::Advancing => {
                on_a += 1;
                r_on_a += (*side == JointSide::Retreating) as usize;
            }
            JointSide::Retreating => {
                on_r += 1;
                a_on_r += (*side == JointSide::Advancing) as usize;
            }
        }
    }
    let share = |k: usize, n: usize| {
        if n > 0 {
            k as f64 / n as f64
        } else {
            f64::NAN
        }
    };
    (share(r_on_a, on_a), share(a_on_r, on_r))
}

/// The seeded tracer particles of a run: the workpiece particles nearest to 8 points on a ring
/// of radius `R_p + 1.5 l0` about the probe (every 45 degrees) and 4 points ahead of it
/// (`x = o_x + R_p + 2 l0`, `y = y_joint +- 0.3 R_p, +- 0.7 R_p`), at mid-probe depth in 3-D,
/// from the particles at `t = 0` (`positions`, `roles`); no particle twice.
pub fn seed_particles(
    positions: &[Vector3<f64>],
    roles: &[ParticleRole],
    motion: &ToolMotion,
    zone: &StirZone,
    l0: f64,
    three_d: bool,
) -> Vec<usize> {
    let o = motion.start;
    let z = if three_d {
        o.z - 0.5 * zone.probe_length
    } else {
        0.0
    };
    let mut targets = Vec::new();
    let ring = zone.probe_radius + 1.5 * l0;
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::FRAC_PI_4;
        targets.push(Vector3::new(o.x + ring * a.cos(), o.y + ring * a.sin(), z));
    }
    for f in [-0.7, -0.3, 0.3, 0.7] {
        targets.push(Vector3::new(
            o.x + zone.probe_radius + 2.0 * l0,
            zone.joint_y + f * zone.probe_radius,
            z,
        ));
    }
    let mut seeds: Vec<usize> = Vec::new();
    for target in &targets {
        let best = positions
            .iter()
            .zip(roles)
            .enumerate()
            .filter(|(_, (_, r))| **r == ParticleRole::Workpiece)
            .map(|(i, (x, _))| (i, (x - target).norm_squared()))
            .fold(None, |acc: Option<(usize, f64)>, (i, d)| match acc {
                Some((_, bd)) if bd <= d => acc,
                _ => Some((i, d)),
            });
        if let Some((i, _)) = best {
            if !seeds.contains(&i) {
                seeds.push(i);
            }
        }
    }
    seeds
}
