//! Process phases of a weld: the **plunge** (the rotating tool descends into the plate), the
//! **dwell** (it turns in place and heats the plate) and the **weld** (it traverses along the
//! joint line). Miyake, Miyasaka et al. name the three and simulate only the weld; a scene
//! without a `[process]` table does the same.
//!
//! The schedule moves the tool-frame origin `o(t)` (the axis point on the shoulder face) in the
//! world frame; the rotation `omega` runs throughout:
//!
//! ```text
//! o(t) = o_0 + ( v_w max(t - t_w, 0),  0,  max(h_p - v_p t, 0) )
//! t_p  = h_p / v_p        (end of the plunge; 0 without one)
//! t_w  = t_p + t_d        (start of the weld, t_d the dwell time)
//! ```
//!
//! with `o_0` the plunged position (shoulder face `plunge depth` below the plate's top, above
//! the plate's centre), `h_p` the plunge height (the distance the tool descends), `v_p` the
//! plunge speed and `v_w` the traverse speed. The tool therefore reaches its depth at exactly
//! `t_p = h_p / v_p`. The translation velocity is the derivative,
//! `(v_w [t >= t_w], 0, -v_p [t < t_p])`.

use nalgebra::Vector3;

/// Time (s) by which a time below a phase boundary still counts as at the boundary: the
/// rounding that a sum of millions of time steps can carry, far below any step.
pub const PHASE_TIME_TOLERANCE: f64 = 1e-9;

/// A phase of the process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The tool descends at the plunge speed.
    Plunge,
    /// The tool turns in place.
    Dwell,
    /// The tool traverses along the joint line.
    Weld,
}

impl Phase {
    /// The code written to `series.csv` and `probes.csv` (column `phase`): 0 plunge, 1 dwell,
    /// 2 weld.
    pub fn code(self) -> f64 {
        match self {
            Phase::Plunge => 0.0,
            Phase::Dwell => 1.0,
            Phase::Weld => 2.0,
        }
    }

    /// Lower-case name for titles and summaries.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Plunge => "plunge",
            Phase::Dwell => "dwell",
            Phase::Weld => "weld",
        }
    }
}

/// The translation schedule of the tool (see the [module docs](self)); SI units. The default
/// is the paper's case: no plunge, no dwell, welding from `t = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProcessSchedule {
    /// Distance `h_p` (m) the tool descends during the plunge (0: no plunge).
    pub plunge_height: f64,
    /// Plunge speed `v_p` (m/s); used only when [`plunge_height`](Self::plunge_height) `> 0`.
    pub plunge_speed: f64,
    /// Dwell time `t_d` (s) between the plunge and the weld.
    pub dwell: f64,
}

impl ProcessSchedule {
    /// Whether the schedule has a plunge.
    pub fn has_plunge(&self) -> bool {
        self.plunge_height > 0.0
    }

    /// End of the plunge `t_p = h_p / v_p` (s); 0 without a plunge.
    pub fn plunge_end(&self) -> f64 {
        if self.has_plunge() {
            self.plunge_height / self.plunge_speed
        } else {
            0.0
        }
    }

    /// Start of the weld `t_w = t_p + t_d` (s).
    pub fn weld_start(&self) -> f64 {
        self.plunge_end() + self.dwell
    }

    /// The phase at time `t` (s): plunge on `[0, t_p)`, dwell on `[t_p, t_w)`, weld from `t_w`;
    /// a time within [`PHASE_TIME_TOLERANCE`] below a boundary counts as at it (a run's time is
    /// a sum of steps and carries their rounding).
    pub fn phase(&self, t: f64) -> Phase {
        if t < self.plunge_end() - PHASE_TIME_TOLERANCE {
            Phase::Plunge
        } else if t < self.weld_start() - PHASE_TIME_TOLERANCE {
            Phase::Dwell
        } else {
            Phase::Weld
        }
    }

    /// Offset (m) of the tool origin from its plunged start position at time `t` (s):
    /// `(v_w max(t - t_w, 0), 0, max(h_p - v_p t, 0))` with `v_w` = `traverse_speed` (m/s).
    /// Without plunge and dwell it is `(v_w t, 0, 0)` bitwise.
    pub fn offset(&self, t: f64, traverse_speed: f64) -> Vector3<f64> {
        let x = if self.phase(t) == Phase::Weld {
            traverse_speed * (t - self.weld_start()).max(0.0)
        } else {
            0.0
        };
        let z = if self.has_plunge() && self.phase(t) == Phase::Plunge {
            (self.plunge_height - self.plunge_speed * t).max(0.0)
        } else {
            0.0
        };
        Vector3::new(x, 0.0, z)
    }

    /// Translation velocity (m/s) of the tool at time `t` (s): `(v_w, 0, 0)` in the weld,
    /// `(0, 0, -v_p)` in the plunge, zero in the dwell.
    pub fn velocity(&self, t: f64, traverse_speed: f64) -> Vector3<f64> {
        match self.phase(t) {
            Phase::Plunge => Vector3::new(0.0, 0.0, -self.plunge_speed),
            Phase::Dwell => Vector3::zeros(),
            Phase::Weld => Vector3::new(traverse_speed, 0.0, 0.0),
        }
    }

    /// Time (s) the tool spends welding up to `end` (s): `max(end - t_w, 0)`.
    pub fn weld_time(&self, end: f64) -> f64 {
        (end - self.weld_start()).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_and_offsets_follow_the_schedule() {
        let s = ProcessSchedule {
            plunge_height: 2e-3,
            plunge_speed: 0.1,
            dwell: 0.05,
        };
        assert!((s.plunge_end() - 0.02).abs() < 1e-15);
        assert!((s.weld_start() - 0.07).abs() < 1e-15);
        assert_eq!(s.phase(0.0), Phase::Plunge);
        assert_eq!(s.phase(0.03), Phase::Dwell);
        assert_eq!(s.phase(0.07), Phase::Weld);
        let v = 1e-2;
        assert!((s.offset(0.0, v) - Vector3::new(0.0, 0.0, 2e-3)).norm() < 1e-18);
        assert!((s.offset(0.01, v).z - 1e-3).abs() < 1e-15);
        assert_eq!(s.offset(0.02, v), Vector3::zeros());
        assert!((s.offset(0.17, v).x - 1e-3).abs() < 1e-15);
        // the velocity is the derivative of the offset
        for t in [0.005, 0.04, 0.1] {
            let h = 1e-6;
            let fd = (s.offset(t + h, v) - s.offset(t - h, v)) / (2.0 * h);
            assert!((fd - s.velocity(t, v)).norm() < 1e-9, "{t}");
        }
        // the paper's case: welding from t = 0, exactly v t
        let w = ProcessSchedule::default();
        assert_eq!(w.phase(0.0), Phase::Weld);
        assert_eq!(w.offset(0.37, v), Vector3::new(v * 0.37, 0.0, 0.0));
        assert_eq!(w.weld_time(0.5), 0.5);
    }
}
