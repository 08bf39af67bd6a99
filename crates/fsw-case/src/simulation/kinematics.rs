//! The tool as moving walls of the semi-implicit step: rigid velocity plus the thread velocity
//! on the probe's lateral face, and the exact rigid motion of every tool particle.

use crate::motion::ToolMotion;
use crate::scene::ParticleRole;
use crate::tool::ToolPart;
use mps_solvers::WallMotion;
use nalgebra::{SVector, Vector3};

/// Embeds a `D`-dimensional point in 3-D (`z = 0` in 2-D: the plan view's plane).
#[inline]
pub fn lift<const D: usize>(x: &SVector<f64, D>) -> Vector3<f64> {
    let mut v = Vector3::zeros();
    for (k, c) in x.iter().enumerate().take(3) {
        v[k] = *c;
    }
    v
}

/// The first `D` components of a 3-D vector (drops `z` in 2-D).
#[inline]
pub fn project<const D: usize>(v: &Vector3<f64>) -> SVector<f64, D> {
    SVector::<f64, D>::from_fn(|k, _| v[k])
}

/// What a fixed particle does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mover {
    /// Rigid workpiece edge: at rest.
    Still,
    /// Tool particle: rigid motion.
    Rigid,
    /// Tool particle on the probe's lateral face: rigid motion, and the thread velocity added to
    /// its prescribed velocity (not to its motion: the tool stays rigid).
    Threaded,
}

/// [`WallMotion`] of an FSW scene: edge particles at rest; tool particles with the rigid-body
/// velocity `v e_x + omega a x (x - o(t))` ([`ToolMotion::rigid_velocity`]), plus the thread
/// velocity `pitch n_s` along the axis ([`ToolMotion::thread_velocity`], the paper, eq. 15) on
/// [`ToolPart::ProbeLateral`] particles; positions follow the exact rigid motion
/// ([`ToolMotion::to_tool`] at `t`, [`ToolMotion::to_world`] at `t + dt`), so the tool keeps
/// its shape to rounding however many steps it turns.
///
/// In 2-D (the plan view) points are embedded in the plane `z = 0`; the motion must then have
/// no tilt (the axis is `z`) and its start must lie in the plane.
///
/// With a contact state `delta_i` ([`set_contact_state`](Self::set_contact_state), see
/// [`crate::contact`]) the prescribed velocity is `v_T(t) + delta_i (omega a x (x - o(t)) +
/// u_thread)`; without one (the default, sticking) it is the rigid velocity above. With a
/// uniform spin factor `d` ([`set_spin_factor`](Self::set_spin_factor), the constant slip
/// ratio's `delta = 1 - s`) the tool particles also *move* as they report: they turn at
/// `d omega` instead of `omega`. The tool is axisymmetric (the thread is a velocity, not a
/// shape), so the surface they represent is the same; only the discrete lattice of the
/// contact layer no longer stirs the metal it is told not to drive.
#[derive(Debug, Clone)]
pub struct ToolKinematics<const D: usize> {
    motion: ToolMotion,
    movers: Vec<Mover>,
    delta: Vec<f64>,
    spin: Option<f64>,
}

impl<const D: usize> ToolKinematics<D> {
    /// The walls of a scene with these particle roles.
    pub fn new(motion: ToolMotion, roles: &[ParticleRole]) -> Self {
        let movers = roles
            .iter()
            .map(|r| match r {
                ParticleRole::Tool(ToolPart::ProbeLateral) => Mover::Threaded,
                ParticleRole::Tool(_) => Mover::Rigid,
                _ => Mover::Still,
            })
            .collect();
        Self {
            motion,
            movers,
            delta: Vec::new(),
            spin: None,
        }
    }

    /// Makes the tool particles turn at `factor omega` (-) instead of `omega`; `None` or
    /// `Some(1.0)` is the rigid motion (bitwise).
    pub fn set_spin_factor(&mut self, factor: Option<f64>) {
        self.spin = factor.filter(|&f| f != 1.0);
    }

    /// Sets the contact state `delta_i` of every particle (one value per particle; only tool
    /// particles use theirs); an empty slice restores the sticking contact.
    pub fn set_contact_state(&mut self, delta: &[f64]) {
        self.delta.clear();
        self.delta.extend_from_slice(delta);
    }

    /// The contact state of every particle (empty: sticking).
    pub fn contact_state(&self) -> &[f64] {
        &self.delta
    }

    /// The tool motion.
    pub fn motion(&self) -> &ToolMotion {
        &self.motion
    }

    /// Whether particle `i` moves with the tool.
    pub fn is_tool(&self, i: usize) -> bool {
        self.movers[i] != Mover::Still
    }
}

impl<const D: usize> WallMotion<D> for ToolKinematics<D> {
    fn velocity(&self, t: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        if let (Some(&d), true) = (self.delta.get(i), self.movers[i] != Mover::Still) {
            let x = lift(x);
            let m = &self.motion;
            let v = m.translation_velocity(t) + m.rotation_velocity(&x, t) * d;
            return project(&if self.movers[i] == Mover::Threaded {
                v + m.thread_velocity() * d
            } else {
                v
            });
        }
        match self.movers[i] {
            Mover::Still => SVector::zeros(),
            Mover::Rigid => project(&self.motion.rigid_velocity(&lift(x), t)),
            Mover::Threaded => {
                project(&(self.motion.rigid_velocity(&lift(x), t) + self.motion.thread_velocity()))
            }
        }
    }

    fn advance(&self, t: f64, dt: f64, i: usize, x: &SVector<f64, D>) -> SVector<f64, D> {
        match self.movers[i] {
            Mover::Still => *x,
            Mover::Rigid | Mover::Threaded => {
                let mut local = self.motion.to_tool(&lift(x), t);
                if let Some(f) = self.spin {
                    // The tool frame turns by omega dt; the particle by f omega dt.
                    let back = nalgebra::Rotation3::from_axis_angle(
                        &Vector3::z_axis(),
                        -(1.0 - f) * self.motion.omega() * dt,
                    );
                    local = back * local;
                }
                project(&self.motion.to_world(&local, t + dt))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn tool_particles_turn_rigidly_and_edges_stay() {
        let motion =
            ToolMotion::from_paper_units(500.0, 500.0, 3.0, 0.7, Vector3::new(0.02, 0.015, 0.006))
                .unwrap();
        let roles = [
            ParticleRole::Edge,
            ParticleRole::Tool(ToolPart::Shoulder),
            ParticleRole::Tool(ToolPart::ProbeLateral),
        ];
        let k = ToolKinematics::<3>::new(motion, &roles);
        let x = Vector3::new(0.021, 0.016, 0.004);
        let dt = 1e-4;
        assert_eq!(k.advance(0.0, dt, 0, &x), x);
        assert!(k.velocity(0.0, 0, &x).norm() == 0.0);
        // Distance to the moving axis point is preserved exactly by the rigid update.
        let mut y = x;
        for s in 0..1000 {
            y = k.advance(s as f64 * dt, dt, 1, &y);
        }
        let before = k.motion().to_tool(&x, 0.0);
        let after = k.motion().to_tool(&y, 1000.0 * dt);
        assert!(
            (before - after).norm() < 1e-15,
            "{}",
            (before - after).norm()
        );
        // The thread adds pitch n_s along the axis (toward the tip: -axis).
        let du = k.velocity(0.0, 2, &x) - k.velocity(0.0, 1, &x);
        let expect = -0.7e-3 * 500.0 / 60.0;
        assert!((du.dot(&motion.axis()) - expect).abs() < 1e-15);
        // 2-D: the plane's rotation about z.
        let m2 = ToolMotion::from_paper_units(60.0, 0.0, 0.0, 0.0, Vector3::zeros()).unwrap();
        let k2 = ToolKinematics::<2>::new(m2, &roles);
        let v = k2.velocity(0.0, 1, &Vector2::new(1.0, 0.0));
        assert!((v - Vector2::new(0.0, 2.0 * std::f64::consts::PI)).norm() < 1e-12);
        // Contact state: delta = 1 is bitwise the sticking velocity, delta = 0 keeps only the
        // translation, the edge stays at rest.
        let mut s = k.clone();
        s.set_contact_state(&[1.0, 1.0, 1.0]);
        for i in 0..3 {
            assert_eq!(s.velocity(0.3, i, &x), k.velocity(0.3, i, &x));
        }
        s.set_contact_state(&[0.0, 0.0, 0.0]);
        assert_eq!(s.velocity(0.3, 1, &x), motion.translation_velocity(0.3));
        assert_eq!(s.velocity(0.3, 2, &x), motion.translation_velocity(0.3));
        assert_eq!(s.velocity(0.3, 0, &x), Vector3::zeros());
    }
}
