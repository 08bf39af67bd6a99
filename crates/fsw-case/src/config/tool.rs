//! The checks of the `[tool]` section: the probe and shoulder shapes, the tilt and the motion.

use super::{finite_positive, AnyProbe, PlateConfig, ProbeKind, ToolConfig, MM};
use crate::error::{short, FswError};
use crate::motion::ToolMotion;
use crate::process::ProcessSchedule;
use crate::tool::{ConicalProbe, CylindricalProbe, FlatShoulder};
use nalgebra::Vector3;

impl ToolConfig {
    /// The probe and the shoulder (m), after checking their sizes against each other and the
    /// particle spacing of `p`, and the tilt (none in a plan view).
    pub(super) fn shape(
        &self,
        p: &PlateConfig,
        plan: bool,
    ) -> Result<(AnyProbe, FlatShoulder), FswError> {
        let t = self;
        finite_positive(
            "tool.shoulder_diameter_mm",
            t.shoulder_diameter_mm,
            "the shoulder diameter",
        )?;
        finite_positive(
            "tool.shoulder_height_mm",
            t.shoulder_height_mm,
            "the shoulder height",
        )?;
        if t.shoulder_height_mm > t.shoulder_diameter_mm {
            return Err(FswError::key(
                "tool.shoulder_height_mm",
                t.shoulder_height_mm,
                format!(
                    "the shoulder modelled above the plate is at most its diameter ({} mm; the paper: 2 mm): tool particles deeper than r_e inside the tool are never anyone's neighbour",
                    short(t.shoulder_diameter_mm)
                ),
            ));
        }
        finite_positive(
            "tool.probe_length_mm",
            t.probe_length_mm,
            "the probe length",
        )?;
        finite_positive(
            "tool.probe_diameter_mm",
            t.probe_diameter_mm,
            "the probe diameter",
        )?;
        finite_positive(
            "tool.probe_tip_diameter_mm",
            t.probe_tip_diameter_mm,
            "the probe tip diameter",
        )?;
        if t.probe_diameter_mm >= t.shoulder_diameter_mm {
            return Err(FswError::key(
                "tool.probe_diameter_mm",
                t.probe_diameter_mm,
                format!(
                    "the probe must be narrower than the shoulder (tool.shoulder_diameter_mm = {})",
                    short(t.shoulder_diameter_mm)
                ),
            ));
        }
        let min_probe = 2.0 * p.spacing_mm;
        if t.probe_diameter_mm < min_probe {
            return Err(FswError::key(
                "tool.probe_diameter_mm",
                t.probe_diameter_mm,
                format!(
                    "a probe thinner than two particle spacings ({} mm) has no particles: enlarge it or refine plate.spacing_mm",
                    short(min_probe)
                ),
            ));
        }
        // The tip against the root: equal for a cylinder, at most the root for a cone.
        let (tip, root) = (t.probe_tip_diameter_mm, t.probe_diameter_mm);
        let tip_hint = match t.probe {
            ProbeKind::Cylindrical if tip != root => Some(format!(
                "a cylindrical probe has probe_tip_diameter_mm = probe_diameter_mm ({}); use probe = \"conical\" for a tapered one",
                short(root)
            )),
            ProbeKind::Conical if tip > root => Some(format!(
                "a conical probe narrows toward the tip: give at most probe_diameter_mm = {}",
                short(root)
            )),
            _ => None,
        };
        if let Some(hint) = tip_hint {
            return Err(FswError::key("tool.probe_tip_diameter_mm", tip, hint));
        }
        let probe = match t.probe {
            ProbeKind::Cylindrical => AnyProbe::Cylindrical(CylindricalProbe::new(
                0.5 * root * MM,
                t.probe_length_mm * MM,
            )?),
            ProbeKind::Conical => AnyProbe::Conical(ConicalProbe::new(
                0.5 * root * MM,
                0.5 * tip * MM,
                t.probe_length_mm * MM,
            )?),
        };
        let shoulder =
            FlatShoulder::new(0.5 * t.shoulder_diameter_mm * MM, t.shoulder_height_mm * MM)?;
        if !t.tilt_deg.is_finite() || t.tilt_deg.abs() >= 45.0 {
            return Err(FswError::key(
                "tool.tilt_deg",
                t.tilt_deg,
                "the tilt must be finite and below 45 degrees (the paper: 3)",
            ));
        }
        if plan && t.tilt_deg != 0.0 {
            return Err(FswError::key(
                "tool.tilt_deg",
                t.tilt_deg,
                "a plan view (scene.kind = \"plan_view\") has no tilt: set tilt_deg = 0.0",
            ));
        }
        Ok((probe, shoulder))
    }

    /// The tool's motion from its plunged position `start` (m) with the process `schedule`,
    /// after checking the rotation, traverse and thread.
    pub(super) fn motion(
        &self,
        start: Vector3<f64>,
        schedule: ProcessSchedule,
    ) -> Result<ToolMotion, FswError> {
        let t = self;
        if !(t.rotation_rpm.is_finite() && t.rotation_rpm != 0.0) {
            return Err(FswError::key(
                "tool.rotation_rpm",
                t.rotation_rpm,
                "the rotation speed must be finite and non-zero (rev/min; negative turns clockwise)",
            ));
        }
        if !(t.traverse_mm_per_min.is_finite() && t.traverse_mm_per_min >= 0.0) {
            return Err(FswError::key(
                "tool.traverse_mm_per_min",
                t.traverse_mm_per_min,
                "the traverse speed must be finite and >= 0 (mm/min)",
            ));
        }
        if !(t.thread_pitch_mm.is_finite() && t.thread_pitch_mm >= 0.0) {
            return Err(FswError::key(
                "tool.thread_pitch_mm",
                t.thread_pitch_mm,
                "the thread pitch must be finite and >= 0 (mm per revolution; 0 disables the thread)",
            ));
        }
        let mut motion = ToolMotion::from_paper_units(
            t.rotation_rpm,
            t.traverse_mm_per_min,
            t.tilt_deg,
            t.thread_pitch_mm,
            start,
        )?;
        motion.thread_direction = t.thread_direction;
        motion.schedule = schedule;
        Ok(motion)
    }
}
