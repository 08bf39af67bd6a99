//! Rigid tool motion: rotation, traverse, tilt, and the thread velocity.
//!
//! World frame: `x` along the welding (joint) line, `y` across it, `z` up; the workpiece top
//! surface is `z = surface_z`. The tool axis is tilted by `tilt` (rad) about the `y` axis so
//! that the axis leans back against the travel direction (the usual heel-down tilt). The
//! translation follows a [`ProcessSchedule`] (plunge, dwell, weld); the default schedule welds
//! from `t = 0`, the paper's case.

use crate::error::{positive, FswError};
use crate::process::{Phase, ProcessSchedule};
use nalgebra::{Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

/// Sense of the thread-induced axial flow on the probe's lateral face (scene key
/// `tool.thread_direction = "toward_tip"` or `"toward_shoulder"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ThreadDirection {
    /// Material is driven along the axis toward the probe tip (the default; the paper does not state the direction).
    #[default]
    TowardTip,
    /// Material is driven toward the shoulder.
    TowardShoulder,
}

/// The tool's rigid motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolMotion {
    /// Rotation speed (rev/s); positive = counter-clockwise seen from above (about +axis).
    pub revolutions_per_second: f64,
    /// Traverse speed along `+x` (m/s).
    pub traverse_speed: f64,
    /// Tilt angle (rad) about `y`, the axis leaning back against the travel direction.
    pub tilt: f64,
    /// Position of the tool-frame origin (axis at the shoulder face) at `t = 0` (m).
    pub start: Vector3<f64>,
    /// Thread pitch (m per revolution); zero disables the thread velocity.
    pub thread_pitch: f64,
    /// Thread direction.
    pub thread_direction: ThreadDirection,
    /// Plunge, dwell and weld phases of the translation ([`ProcessSchedule`]); `start` is the
    /// position at the end of the plunge.
    pub schedule: ProcessSchedule,
}

impl ToolMotion {
    /// Motion from the paper's units: `rpm` (rev/min), `traverse_mm_per_min`, `tilt_deg`,
    /// `thread_pitch_mm`; `start` in m.
    pub fn from_paper_units(
        rpm: f64,
        traverse_mm_per_min: f64,
        tilt_deg: f64,
        thread_pitch_mm: f64,
        start: Vector3<f64>,
    ) -> Result<Self, FswError> {
        positive("rotation_rpm", rpm.abs(), "rev/min")?;
        if !(traverse_mm_per_min.is_finite() && traverse_mm_per_min >= 0.0) {
            return Err(FswError::OutOfRange {
                name: "traverse_mm_per_min",
                value: traverse_mm_per_min,
                hint: "the traverse speed must be finite and >= 0",
            });
        }
        if !(tilt_deg.is_finite() && (0.0..45.0).contains(&tilt_deg.abs())) {
            return Err(FswError::OutOfRange {
                name: "tilt_deg",
                value: tilt_deg,
                hint: "the tilt must be finite and below 45 degrees",
            });
        }
        if !(thread_pitch_mm.is_finite() && thread_pitch_mm >= 0.0) {
            return Err(FswError::OutOfRange {
                name: "thread_pitch_mm",
                value: thread_pitch_mm,
                hint: "the thread pitch must be finite and >= 0 (0 disables the thread)",
            });
        }
        Ok(Self {
            revolutions_per_second: rpm / 60.0,
            traverse_speed: traverse_mm_per_min * 1e-3 / 60.0,
            tilt: tilt_deg.to_radians(),
            start,
            thread_pitch: thread_pitch_mm * 1e-3,
            thread_direction: ThreadDirection::default(),
            schedule: ProcessSchedule::default(),
        })
    }

    /// Angular speed `omega = 2 pi n_s` (rad/s).
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.revolutions_per_second
    }

    /// Unit tool axis in the world frame (pointing up, away from the workpiece).
    pub fn axis(&self) -> Unit<Vector3<f64>> {
        // Rotating +z by -tilt about +y leans the top of the axis toward -x (behind the tool).
        Unit::new_normalize(
            Rotation3::from_axis_angle(&Vector3::y_axis(), -self.tilt) * Vector3::z(),
        )
    }

    /// Tool-frame to world-frame rotation at time `t` (tilt, then spin about the tool axis).
    pub fn orientation(&self, t: f64) -> Rotation3<f64> {
        let tilt = Rotation3::from_axis_angle(&Vector3::y_axis(), -self.tilt);
        let spin = Rotation3::from_axis_angle(&Vector3::z_axis(), self.omega() * t);
        tilt * spin
    }

    /// World position of the tool-frame origin at time `t` (m): `start` plus the schedule's
    /// offset ([`ProcessSchedule::offset`]; `start + v t e_x` when welding from `t = 0`).
    pub fn origin(&self, t: f64) -> Vector3<f64> {
        self.start + self.schedule.offset(t, self.traverse_speed)
    }

    /// Translation velocity of the tool at time `t` (m/s) ([`ProcessSchedule::velocity`]).
    pub fn translation_velocity(&self, t: f64) -> Vector3<f64> {
        self.schedule.velocity(t, self.traverse_speed)
    }

    /// Rotation velocity `omega a x (x - o(t))` (m/s) of the tool point at world position `x`
    /// at time `t`: the tangential part of the rigid velocity on an axisymmetric tool.
    pub fn rotation_velocity(&self, x: &Vector3<f64>, t: f64) -> Vector3<f64> {
        let w = self.axis().into_inner() * self.omega();
        w.cross(&(x - self.origin(t)))
    }

    /// Process phase at time `t` (s).
    pub fn phase(&self, t: f64) -> Phase {
        self.schedule.phase(t)
    }

    /// World position at time `t` of the material point with tool-frame position `p` (m).
    pub fn to_world(&self, p: &Vector3<f64>, t: f64) -> Vector3<f64> {
        self.origin(t) + self.orientation(t) * p
    }

    /// Tool-frame coordinates of the world point `x` at time `t` (m).
    pub fn to_tool(&self, x: &Vector3<f64>, t: f64) -> Vector3<f64> {
        self.orientation(t).inverse() * (x - self.origin(t))
    }

    /// Rigid-body velocity (m/s) of the tool point at world position `x` at time `t`:
    /// `v = v_T(t) + omega a x (x - o(t))`, `a` the unit axis, `v_T` the translation velocity
    /// (`v_traverse e_x` in the weld, `-v_p e_z` in the plunge, 0 in the dwell).
    pub fn rigid_velocity(&self, x: &Vector3<f64>, t: f64) -> Vector3<f64> {
        self.translation_velocity(t) + self.rotation_velocity(x, t)
    }

    /// Thread velocity (m/s) added on the probe's lateral face: `u = pitch n_s` along the axis,
    /// toward the tip (`-a`) or the shoulder (`+a`). The sense of rotation does not change it:
    /// the direction is a parameter (the paper, eq. 15).
    pub fn thread_velocity(&self) -> Vector3<f64> {
        let speed = self.thread_pitch * self.revolutions_per_second.abs();
        let sign = match self.thread_direction {
            ThreadDirection::TowardTip => -1.0,
            ThreadDirection::TowardShoulder => 1.0,
        };
        self.axis().into_inner() * (sign * speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> ToolMotion {
        ToolMotion::from_paper_units(500.0, 500.0, 3.0, 0.7, Vector3::new(0.0, 0.0, 6e-3)).unwrap()
    }

    #[test]
    fn rim_speed_is_r_omega() {
        let m = ToolMotion {
            tilt: 0.0,
            traverse_speed: 0.0,
            ..paper()
        };
        assert!((m.omega() - 52.3599).abs() < 1e-4);
        let v = m.rigid_velocity(&(m.origin(0.0) + Vector3::new(6e-3, 0.0, 0.0)), 0.0);
        assert!((v.norm() - 0.314159).abs() < 1e-5, "{v}");
        assert!(v.y > 0.0); // counter-clockwise seen from above
    }

    #[test]
    fn traverse_and_tilt() {
        let m = paper();
        assert!((m.traverse_speed - 500e-3 / 60.0).abs() < 1e-15);
        assert!((m.origin(0.6).x - 0.6 * 500e-3 / 60.0).abs() < 1e-15);
        let a = m.axis();
        assert!((a.z - 3f64.to_radians().cos()).abs() < 1e-14);
        assert!(a.x < 0.0, "axis leans back against travel");
        // round trip world <-> tool frame
        let p = Vector3::new(1e-3, -2e-3, -3e-3);
        let x = m.to_world(&p, 0.37);
        assert!((m.to_tool(&x, 0.37) - p).norm() < 1e-15);
        // the rigid velocity is the time derivative of the world position of a tool point
        let h = 1e-7;
        let fd = (m.to_world(&p, 0.37 + h) - m.to_world(&p, 0.37 - h)) / (2.0 * h);
        assert!((fd - m.rigid_velocity(&x, 0.37)).norm() < 1e-7);
    }

    #[test]
    fn thread_velocity_is_pitch_times_revolutions() {
        let m = paper();
        let u = m.thread_velocity();
        assert!((u.norm() - 0.7e-3 * 500.0 / 60.0).abs() < 1e-15);
        assert!(u.dot(&m.axis()) < 0.0, "default drives toward the tip");
        let up = ToolMotion {
            thread_direction: ThreadDirection::TowardShoulder,
            ..m
        };
        assert!(up.thread_velocity().dot(&m.axis()) > 0.0);
        let none = ToolMotion {
            thread_pitch: 0.0,
            ..m
        };
        assert_eq!(none.thread_velocity().norm(), 0.0);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let o = Vector3::zeros();
        assert!(ToolMotion::from_paper_units(0.0, 500.0, 3.0, 0.7, o).is_err());
        assert!(ToolMotion::from_paper_units(500.0, -1.0, 3.0, 0.7, o).is_err());
        assert!(ToolMotion::from_paper_units(500.0, 500.0, 60.0, 0.7, o).is_err());
        assert!(ToolMotion::from_paper_units(500.0, 500.0, 3.0, f64::NAN, o).is_err());
    }
}
