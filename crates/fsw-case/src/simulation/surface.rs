//! Distance from the tool surface, for the stress-based tool loads.

use crate::tool::{Tool, ToolShape};
use nalgebra::Vector3;

/// Distance (m) from a tool-frame point outside the tool to the tool's surface (0 inside).
///
/// Used by the stress-based loads of [`FswSimulation`](super::FswSimulation): the shell
/// `0 < d < delta` around the tool carries the traction the tool exerts.
pub trait SurfaceDistance: Send + Sync + std::fmt::Debug {
    /// Distance (m) from the tool-frame point `p` (m) to the tool, 0 for points inside.
    fn distance(&self, p: &Vector3<f64>) -> f64;
}

/// Distance from an axisymmetric part `z in [lo, hi]`, radius `R(z)`: `hypot(max(rho - R(zc),
/// 0), dz)` with `zc` the clamped height and `dz` the distance beyond the end faces. Exact for a
/// cylinder; for a cone it measures the radial (not the normal) distance to the lateral face,
/// `1 / cos(half angle)` too large (3 % for the paper's 4 -> 2 mm probe).
pub fn part_distance<S: ToolShape + ?Sized>(shape: &S, p: &Vector3<f64>) -> f64 {
    let (lo, hi) = shape.z_range();
    let zc = p.z.clamp(lo, hi);
    let dz = (lo - p.z).max(p.z - hi).max(0.0);
    let dr = (p.x.hypot(p.y) - shape.radius_at(zc)).max(0.0);
    dr.hypot(dz)
}

impl<P: ToolShape> SurfaceDistance for Tool<P> {
    /// Distance to the union of shoulder and probe.
    fn distance(&self, p: &Vector3<f64>) -> f64 {
        part_distance(&self.shoulder, p).min(part_distance(&self.probe, p))
    }
}

/// The probe's cross-section in a plan view: a disc of radius `radius` (m) about the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Radius (m).
    pub radius: f64,
}

impl SurfaceDistance for Disc {
    fn distance(&self, p: &Vector3<f64>) -> f64 {
        (p.x.hypot(p.y) - self.radius).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tool::{CylindricalProbe, FlatShoulder};

    #[test]
    fn distances_to_shoulder_and_probe() {
        let tool = Tool {
            shoulder: FlatShoulder::new(6e-3, 2e-3).unwrap(),
            probe: CylindricalProbe::new(2e-3, 4e-3).unwrap(),
        };
        // beside the probe, below the shoulder face
        let d = tool.distance(&Vector3::new(3e-3, 0.0, -2e-3));
        assert!((d - 1e-3).abs() < 1e-15);
        // under the shoulder, away from the probe: the shoulder face is closer
        let d = tool.distance(&Vector3::new(4e-3, 0.0, -0.5e-3));
        assert!((d - 0.5e-3).abs() < 1e-15);
        // below the tip
        let d = tool.distance(&Vector3::new(0.0, 0.0, -5e-3));
        assert!((d - 1e-3).abs() < 1e-15);
        assert_eq!(tool.distance(&Vector3::new(0.0, 0.0, -1e-3)), 0.0);
        assert!((Disc { radius: 1.0 }.distance(&Vector3::new(0.0, 2.0, 0.0)) - 1.0).abs() < 1e-15);
    }
}
