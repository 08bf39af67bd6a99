//! The FSW particle scene: a plate on a lattice with rigid edges, and the tool's particles on
//! the same lattice replacing the workpiece particles they overlap.

use crate::error::{positive, FswError};
use crate::motion::ToolMotion;
use crate::tool::{Tool, ToolPart, ToolShape};
use nalgebra::{SVector, Vector2, Vector3};

/// What a scene particle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParticleRole {
    /// Workpiece metal, treated as a viscous fluid.
    Workpiece,
    /// Rigid workpiece edge (clamped sides and bottom): wall particles at rest.
    Edge,
    /// Tool particle (rigid, moving with the tool), by part.
    Tool(ToolPart),
}

/// Side of the joint line, for the advancing/retreating tracer colours (paper Fig. 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointSide {
    /// Where the tool's rotation velocity points along the travel direction.
    Advancing,
    /// Where it points against the travel direction.
    Retreating,
}

/// Plate geometry and discretisation (m). The plate spans `[0, length] x [0, width] x
/// [0, thickness]`, the joint line is `y = width / 2`, the top surface `z = thickness`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateSpec {
    /// Length along the welding direction `x` (m).
    pub length: f64,
    /// Width across the joint `y` (m).
    pub width: f64,
    /// Thickness `z` (m).
    pub thickness: f64,
    /// Particle spacing `l0` (m).
    pub spacing: f64,
    /// Number of rigid edge layers on the sides and the bottom (at least the support
    /// `ceil(r_e / l0)` so that edge particles have full number density).
    pub edge_layers: usize,
}

impl PlateSpec {
    /// Checks the plate parameters.
    pub fn validate(&self) -> Result<(), FswError> {
        positive("plate_length", self.length, "m")?;
        positive("plate_width", self.width, "m")?;
        positive("plate_thickness", self.thickness, "m")?;
        positive("spacing", self.spacing, "m")?;
        let min_side = self.length.min(self.width).min(self.thickness);
        if (2 * self.edge_layers + 1) as f64 * self.spacing > min_side {
            return Err(FswError::OutOfRange {
                name: "edge_layers",
                value: self.edge_layers as f64,
                hint: "the rigid edge layers leave no workpiece interior: use fewer layers or a finer spacing",
            });
        }
        Ok(())
    }
}

/// A generated scene: positions (m), roles and joint sides, struct-of-arrays.
#[derive(Debug, Clone)]
pub struct Scene<const D: usize = 3> {
    /// Particle positions (m).
    pub positions: Vec<SVector<f64, D>>,
    /// Role of each particle.
    pub roles: Vec<ParticleRole>,
    /// Joint side of each particle at `t = 0` (tracer colour).
    pub sides: Vec<JointSide>,
}

impl<const D: usize> Scene<D> {
    /// The same particles in cell order (cells of edge `radius`, m: the neighbour-search
    /// radius), so that neighbours lie close in memory: every per-particle pass (neighbour
    /// search, operators, the matrix products) then reads its neighbours' data from the caches
    /// instead of main memory. A fixed permutation of the three fields.
    ///
    /// # Errors
    /// [`FswError::Kernel`] for a non-finite position or radius.
    pub fn in_cell_order(self, radius: f64) -> Result<Self, FswError> {
        let perm = mps_kernels::NeighborSearch::<D>::new(radius)?.cell_order(&self.positions)?;
        Ok(Self {
            positions: perm.apply(&self.positions)?,
            roles: perm.apply(&self.roles)?,
            sides: perm.apply(&self.sides)?,
        })
    }
}

impl<const D: usize> Default for Scene<D> {
    fn default() -> Self {
        Self {
            positions: Vec::new(),
            roles: Vec::new(),
            sides: Vec::new(),
        }
    }
}

impl<const D: usize> Scene<D> {
    /// Number of particles whose role satisfies `pred`.
    pub fn count(&self, pred: impl Fn(ParticleRole) -> bool) -> usize {
        self.roles.iter().filter(|&&r| pred(r)).count()
    }
}

/// Builds the scene at `t = 0`: plate lattice points (workpiece or edge), minus those the tool
/// overlaps, plus tool lattice points above the plate (shoulder) within `support` (m, the
/// largest effective radius) of the tool surface, so that every workpiece particle next to the
/// tool sees a full neighbourhood. Tool points deeper than `support` inside the tool are
/// omitted (they would never be anyone's neighbour).
pub fn build_scene<P: ToolShape>(
    plate: &PlateSpec,
    tool: &Tool<P>,
    motion: &ToolMotion,
    support: f64,
) -> Result<Scene<3>, FswError> {
    plate.validate()?;
    positive("support radius", support, "m")?;
    let l0 = plate.spacing;
    let count = |len: f64| (len / l0).round() as i64;
    let (nx, ny, nz) = (
        count(plate.length),
        count(plate.width),
        count(plate.thickness),
    );
    let shoulder_top = support.max(l0) + l0;
    // A plunge starts the tool above the plate: build its lattice that much higher.
    let raised = (motion.origin(0.0).z - plate.thickness).max(0.0);
    let nz_top = count(plate.thickness + raised + shoulder_top);
    let layers = plate.edge_layers as i64;
    let joint_y = 0.5 * plate.width;
    let mut scene = Scene::default();
    // Cell-centred lattice: particle (i, j, k) sits at ((i, j, k) + 1/2) l0 and stands for the
    // cube of edge l0 around it, so the plate's particles fill exactly its volume.
    for k in 0..nz_top {
        for j in 0..ny {
            for i in 0..nx {
                let x = Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * l0;
                let local = motion.to_tool(&x, 0.0);
                let in_plate = k < nz;
                let role = match tool.classify(&local, l0) {
                    Some(part) => {
                        if depth_inside(tool, &local) > support {
                            continue;
                        }
                        ParticleRole::Tool(part)
                    }
                    None if in_plate => {
                        let edge = i < layers
                            || i >= nx - layers
                            || j < layers
                            || j >= ny - layers
                            || k < layers;
                        if edge {
                            ParticleRole::Edge
                        } else {
                            ParticleRole::Workpiece
                        }
                    }
                    None => continue,
                };
                let side = joint_side(motion, x.y - joint_y);
                scene.positions.push(x);
                scene.roles.push(role);
                scene.sides.push(side);
            }
        }
    }
    Ok(scene)
}

/// The 2-D plan-view scene: a horizontal slice through the probe (`x` along the weld, `y`
/// across), for quick studies of the advancing/retreating asymmetry. The plate is
/// `plate.length x plate.width` (its thickness is ignored) with `plate.edge_layers` rigid layers
/// on all four sides; the probe is a disc of radius `probe_radius` (m) centred on the tool axis
/// at `t = 0`, its outer layer marked [`ToolPart::ProbeLateral`], points deeper than `support`
/// omitted. Tilt and thread are out of plane and ignored.
pub fn build_plan_view(
    plate: &PlateSpec,
    probe_radius: f64,
    motion: &ToolMotion,
    support: f64,
) -> Result<Scene<2>, FswError> {
    positive("probe_radius", probe_radius, "m")?;
    positive("support radius", support, "m")?;
    positive("plate_length", plate.length, "m")?;
    positive("plate_width", plate.width, "m")?;
    let l0 = positive("spacing", plate.spacing, "m")?;
    let count = |len: f64| (len / l0).round() as i64;
    let (nx, ny) = (count(plate.length), count(plate.width));
    let layers = plate.edge_layers as i64;
    if 2 * layers + 1 > nx.min(ny) {
        return Err(FswError::OutOfRange {
            name: "edge_layers",
            value: layers as f64,
            hint: "the rigid edge layers leave no workpiece interior: use fewer layers or a finer spacing",
        });
    }
    let centre = Vector2::new(motion.start.x, motion.start.y);
    if centre.x - probe_radius < (layers as f64 + 1.0) * l0
        || centre.y - probe_radius < (layers as f64 + 1.0) * l0
        || centre.x + probe_radius > plate.length - (layers as f64 + 1.0) * l0
        || centre.y + probe_radius > plate.width - (layers as f64 + 1.0) * l0
    {
        return Err(FswError::OutOfRange {
            name: "probe_radius",
            value: probe_radius,
            hint: "the probe must lie inside the plate, clear of the rigid edge layers",
        });
    }
    let mut scene = Scene::<2>::default();
    for j in 0..ny {
        for i in 0..nx {
            let x = Vector2::new(i as f64 + 0.5, j as f64 + 0.5) * l0;
            let depth = probe_radius - (x - centre).norm();
            let role = if depth >= 0.0 {
                if depth > support {
                    continue;
                }
                ParticleRole::Tool(if depth < l0 {
                    ToolPart::ProbeLateral
                } else {
                    ToolPart::Probe
                })
            } else if i < layers || i >= nx - layers || j < layers || j >= ny - layers {
                ParticleRole::Edge
            } else {
                ParticleRole::Workpiece
            };
            scene.positions.push(x);
            scene.roles.push(role);
            scene.sides.push(joint_side(motion, x.y - centre.y));
        }
    }
    Ok(scene)
}

/// Side of the joint at lateral offset `dy` (m) from the joint line: advancing where the
/// rotation velocity `omega a x (0, dy, 0)` points along the travel direction `+x`.
pub fn joint_side(motion: &ToolMotion, dy: f64) -> JointSide {
    let w = motion.axis().into_inner() * motion.omega();
    if w.cross(&Vector3::new(0.0, dy, 0.0)).x >= 0.0 {
        JointSide::Advancing
    } else {
        JointSide::Retreating
    }
}

/// Depth (m) of a tool-frame point inside the tool: the smallest distance to a face of the part
/// containing it (lateral face or an end face).
fn depth_inside<P: ToolShape>(tool: &Tool<P>, p: &Vector3<f64>) -> f64 {
    if tool.probe.contains(p) {
        // The probe continues into the shoulder: only its lateral face and tip are surfaces.
        let (lo, _) = tool.probe.z_range();
        tool.probe.lateral_depth(p).min(p.z - lo)
    } else {
        let (lo, hi) = tool.shoulder.z_range();
        tool.shoulder.lateral_depth(p).min(p.z - lo).min(hi - p.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tool::{ConicalProbe, CylindricalProbe, FlatShoulder};

    fn plate(l0: f64) -> PlateSpec {
        PlateSpec {
            length: 40e-3,
            width: 30e-3,
            thickness: 6e-3,
            spacing: l0,
            edge_layers: 3,
        }
    }

    fn motion() -> ToolMotion {
        ToolMotion::from_paper_units(500.0, 500.0, 3.0, 0.7, Vector3::new(20e-3, 15e-3, 6e-3))
            .unwrap()
    }

    #[test]
    fn paper_geometry_lands_near_the_papers_particle_count() {
        let l0 = 0.5e-3;
        let cyl = Tool {
            shoulder: FlatShoulder::new(6e-3, 2e-3).unwrap(),
            probe: CylindricalProbe::new(2e-3, 4e-3).unwrap(),
        };
        let cone = Tool {
            shoulder: FlatShoulder::new(6e-3, 2e-3).unwrap(),
            probe: ConicalProbe::new(2e-3, 1e-3, 4e-3).unwrap(),
        };
        let s1 = build_scene(&plate(l0), &cyl, &motion(), 3.1 * l0).unwrap();
        let s2 = build_scene(&plate(l0), &cone, &motion(), 3.1 * l0).unwrap();
        for s in [&s1, &s2] {
            eprintln!(
                "particles {} tool {} edge {}",
                s.positions.len(),
                s.count(|r| matches!(r, ParticleRole::Tool(_))),
                s.count(|r| r == ParticleRole::Edge)
            );
            let n = s.positions.len();
            // 80 x 60 x 12 = 57 600 plate particles, plus the shoulder above the plate
            assert!((57_000..62_000).contains(&n), "{n}");
            assert!(s.count(|r| matches!(r, ParticleRole::Tool(ToolPart::ProbeLateral))) > 100);
            assert!(s.count(|r| r == ParticleRole::Edge) > 10_000);
        }
        // the conical probe displaces less metal than the cylindrical one
        let probe = |s: &Scene| {
            s.count(|r| {
                matches!(
                    r,
                    ParticleRole::Tool(ToolPart::Probe | ToolPart::ProbeLateral)
                )
            })
        };
        assert!(probe(&s2) < probe(&s1));
        // no two particles at the same place
        let mut keys: Vec<(i64, i64, i64)> = s1
            .positions
            .iter()
            .map(|p| {
                (
                    (p.x / l0).round() as i64,
                    (p.y / l0).round() as i64,
                    (p.z / l0).round() as i64,
                )
            })
            .collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), s1.positions.len());
    }

    #[test]
    fn plan_view_has_a_ring_of_probe_particles() {
        let l0 = 0.25e-3;
        let p = PlateSpec {
            length: 20e-3,
            width: 12e-3,
            thickness: 1.0,
            spacing: l0,
            edge_layers: 3,
        };
        let m = ToolMotion::from_paper_units(500.0, 500.0, 0.0, 0.0, Vector3::new(6e-3, 6e-3, 0.0))
            .unwrap();
        let s = build_plan_view(&p, 2e-3, &m, 3.1 * l0).unwrap();
        let ring = s.count(|r| r == ParticleRole::Tool(ToolPart::ProbeLateral));
        // about 2 pi R / l0 = 50 particles in the outer layer
        assert!((40..70).contains(&ring), "{ring}");
        assert_eq!(s.positions.len(), s.roles.len());
        let adv = s
            .sides
            .iter()
            .zip(&s.positions)
            .filter(|(a, x)| **a == JointSide::Advancing && x.y > 6e-3)
            .count();
        assert_eq!(
            adv, 0,
            "counter-clockwise, travel +x: the advancing side is y < joint"
        );
        assert!(build_plan_view(&p, 7e-3, &m, 3.1 * l0).is_err());
    }

    #[test]
    fn sides_follow_rotation() {
        let m = motion();
        // counter-clockwise seen from above, travel +x: the advancing side is y < joint
        assert_eq!(joint_side(&m, -1e-3), JointSide::Advancing);
        assert_eq!(joint_side(&m, 1e-3), JointSide::Retreating);
        let cw = ToolMotion {
            revolutions_per_second: -m.revolutions_per_second,
            ..m
        };
        assert_eq!(joint_side(&cw, -1e-3), JointSide::Retreating);
    }

    #[test]
    fn bad_plates_are_errors() {
        let cyl = Tool {
            shoulder: FlatShoulder::new(6e-3, 2e-3).unwrap(),
            probe: CylindricalProbe::new(2e-3, 4e-3).unwrap(),
        };
        let mut p = plate(0.5e-3);
        p.spacing = -1.0;
        assert!(build_scene(&p, &cyl, &motion(), 1e-3).is_err());
        let mut p = plate(0.5e-3);
        p.edge_layers = 10;
        assert!(matches!(
            p.validate(),
            Err(FswError::OutOfRange {
                name: "edge_layers",
                ..
            })
        ));
    }
}
