//! Tool geometry: a flat shoulder with a probe (pin), in the tool's own frame.
//!
//! Tool frame: origin on the tool axis at the shoulder face, `z` along the axis pointing away
//! from the workpiece (up). The shoulder occupies `0 <= z <= shoulder_height`, the probe
//! `-probe_length <= z <= 0`. All lengths in m.

use crate::error::{positive, FswError};
use nalgebra::Vector3;

/// A solid of revolution about the tool axis, described by its radius profile `R(z)` (m) on an
/// axial interval, in the tool frame.
pub trait ToolShape: Send + Sync + std::fmt::Debug {
    /// Axial extent `(z_min, z_max)` (m) in the tool frame.
    fn z_range(&self) -> (f64, f64);
    /// Radius `R(z)` (m) of the solid at height `z` inside [`z_range`](Self::z_range).
    fn radius_at(&self, z: f64) -> f64;
    /// Short name for reports.
    fn name(&self) -> &'static str;

    /// Whether the tool-frame point `p` lies inside the solid (boundary included).
    fn contains(&self, p: &Vector3<f64>) -> bool {
        let (lo, hi) = self.z_range();
        p.z >= lo && p.z <= hi && p.x.hypot(p.y) <= self.radius_at(p.z)
    }

    /// Approximate distance (m) from an inside point to the lateral face, `R(z) - r`
    /// (exact for a cylinder; for a cone it is the horizontal distance).
    fn lateral_depth(&self, p: &Vector3<f64>) -> f64 {
        self.radius_at(p.z) - p.x.hypot(p.y)
    }
}

/// Flat shoulder: a cylinder of radius `radius` (m) and height `height` (m) above the face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatShoulder {
    radius: f64,
    height: f64,
}

impl FlatShoulder {
    /// A shoulder of `radius` and `height` (m, both > 0).
    pub fn new(radius: f64, height: f64) -> Result<Self, FswError> {
        Ok(Self {
            radius: positive("shoulder_radius", radius, "m")?,
            height: positive("shoulder_height", height, "m")?,
        })
    }
    /// Shoulder radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }
}

impl ToolShape for FlatShoulder {
    fn z_range(&self) -> (f64, f64) {
        (0.0, self.height)
    }
    fn radius_at(&self, _z: f64) -> f64 {
        self.radius
    }
    fn name(&self) -> &'static str {
        "flat shoulder"
    }
}

/// Cylindrical probe (the paper's Model 1): radius `radius` (m), length `length` (m) below the
/// shoulder face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylindricalProbe {
    radius: f64,
    length: f64,
}

impl CylindricalProbe {
    /// A probe of `radius` and `length` (m, both > 0).
    pub fn new(radius: f64, length: f64) -> Result<Self, FswError> {
        Ok(Self {
            radius: positive("probe_radius", radius, "m")?,
            length: positive("probe_length", length, "m")?,
        })
    }
}

impl ToolShape for CylindricalProbe {
    fn z_range(&self) -> (f64, f64) {
        (-self.length, 0.0)
    }
    fn radius_at(&self, _z: f64) -> f64 {
        self.radius
    }
    fn name(&self) -> &'static str {
        "cylindrical probe"
    }
}

/// Truncated conical probe (the paper's Model 2): radius `root_radius` (m) at the shoulder,
/// `tip_radius` (m) at the tip, length `length` (m); `R(z) = R_root + (R_root - R_tip) z / L`
/// for `-L <= z <= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConicalProbe {
    root_radius: f64,
    tip_radius: f64,
    length: f64,
}

impl ConicalProbe {
    /// A truncated cone; `0 < tip_radius <= root_radius`.
    pub fn new(root_radius: f64, tip_radius: f64, length: f64) -> Result<Self, FswError> {
        let root_radius = positive("probe_root_radius", root_radius, "m")?;
        let tip_radius = positive("probe_tip_radius", tip_radius, "m")?;
        if tip_radius > root_radius {
            return Err(FswError::OutOfRange {
                name: "probe_tip_radius",
                value: tip_radius,
                hint: "the tip radius must not exceed the root radius (a probe narrowing toward the tip)",
            });
        }
        Ok(Self {
            root_radius,
            tip_radius,
            length: positive("probe_length", length, "m")?,
        })
    }
}

impl ToolShape for ConicalProbe {
    fn z_range(&self) -> (f64, f64) {
        (-self.length, 0.0)
    }
    fn radius_at(&self, z: f64) -> f64 {
        self.root_radius + (self.root_radius - self.tip_radius) * z / self.length
    }
    fn name(&self) -> &'static str {
        "truncated conical probe"
    }
}

/// Which part of the tool a tool-frame point belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToolPart {
    /// Shoulder body.
    Shoulder,
    /// Probe, away from its lateral face.
    Probe,
    /// Probe lateral face (outermost layer): these particles carry the thread velocity.
    ProbeLateral,
}

/// A rigid FSW tool: a shoulder and a probe of any [`ToolShape`].
#[derive(Debug)]
pub struct Tool<P: ToolShape = CylindricalProbe> {
    /// The shoulder.
    pub shoulder: FlatShoulder,
    /// The probe.
    pub probe: P,
}

impl<P: ToolShape> Tool<P> {
    /// Classifies a tool-frame point: `None` outside the tool; `ProbeLateral` for probe points
    /// within `lateral_layer` (m, typically `l0`) of the lateral face and above the tip layer.
    pub fn classify(&self, p: &Vector3<f64>, lateral_layer: f64) -> Option<ToolPart> {
        if self.probe.contains(p) {
            let (lo, _) = self.probe.z_range();
            if self.probe.lateral_depth(p) < lateral_layer && p.z >= lo + lateral_layer {
                Some(ToolPart::ProbeLateral)
            } else {
                Some(ToolPart::Probe)
            }
        } else if self.shoulder.contains(p) {
            Some(ToolPart::Shoulder)
        } else {
            None
        }
    }
}

/// A probe of either shape, for scenes chosen at run time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyProbe {
    /// Cylindrical probe.
    Cylindrical(CylindricalProbe),
    /// Truncated conical probe.
    Conical(ConicalProbe),
}

impl ToolShape for AnyProbe {
    fn z_range(&self) -> (f64, f64) {
        match self {
            AnyProbe::Cylindrical(p) => p.z_range(),
            AnyProbe::Conical(p) => p.z_range(),
        }
    }
    fn radius_at(&self, z: f64) -> f64 {
        match self {
            AnyProbe::Cylindrical(p) => p.radius_at(z),
            AnyProbe::Conical(p) => p.radius_at(z),
        }
    }
    fn name(&self) -> &'static str {
        match self {
            AnyProbe::Cylindrical(p) => p.name(),
            AnyProbe::Conical(p) => p.name(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_contain_what_they_should() {
        let cyl = CylindricalProbe::new(2e-3, 4e-3).unwrap();
        assert!(cyl.contains(&Vector3::new(1.9e-3, 0.0, -1e-3)));
        assert!(!cyl.contains(&Vector3::new(2.1e-3, 0.0, -1e-3)));
        assert!(!cyl.contains(&Vector3::new(0.0, 0.0, -4.1e-3)));
        let cone = ConicalProbe::new(2e-3, 1e-3, 4e-3).unwrap();
        assert!((cone.radius_at(0.0) - 2e-3).abs() < 1e-15);
        assert!((cone.radius_at(-4e-3) - 1e-3).abs() < 1e-15);
        assert!((cone.radius_at(-2e-3) - 1.5e-3).abs() < 1e-15);
        assert!(!cone.contains(&Vector3::new(1.6e-3, 0.0, -2e-3)));
        assert!(ConicalProbe::new(1e-3, 2e-3, 4e-3).is_err());
        assert!(CylindricalProbe::new(-1.0, 4e-3).is_err());
        assert!(FlatShoulder::new(6e-3, f64::NAN).is_err());
    }

    #[test]
    fn classification() {
        let tool = Tool {
            shoulder: FlatShoulder::new(6e-3, 2e-3).unwrap(),
            probe: CylindricalProbe::new(2e-3, 4e-3).unwrap(),
        };
        let l0 = 0.5e-3;
        assert_eq!(
            tool.classify(&Vector3::new(1.8e-3, 0.0, -2e-3), l0),
            Some(ToolPart::ProbeLateral)
        );
        assert_eq!(
            tool.classify(&Vector3::new(0.5e-3, 0.0, -2e-3), l0),
            Some(ToolPart::Probe)
        );
        assert_eq!(
            tool.classify(&Vector3::new(1.8e-3, 0.0, -3.9e-3), l0),
            Some(ToolPart::Probe)
        );
        assert_eq!(
            tool.classify(&Vector3::new(5e-3, 0.0, 1e-3), l0),
            Some(ToolPart::Shoulder)
        );
        assert_eq!(tool.classify(&Vector3::new(5e-3, 0.0, -1e-3), l0), None);
    }
}
