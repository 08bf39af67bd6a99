//! Continuum diagnostics of an FSW run, written every output step (`series.csv`, columns
//! [`DIAGNOSTIC_COLUMNS`]) and summarised at the end ([`DiagnosticSummary`]): is the workpiece
//! still a continuum near the tool, and are single particles overheating?
//!
//! - **Void volume** ([`void_cells`]): the plate's initial envelope (the workpiece region of the
//!   cell-centred plate lattice, inside the rigid edge layers) is cut into its lattice cells of
//!   edge `l0`; a cell is a void when it holds no particle of any kind, lies below the local free
//!   surface (3-D: its centre is below the highest workpiece particle of its `l0` column; a
//!   column without workpiece particle is not counted; the plan view has no free surface) and
//!   its centre is not inside the tool or within `l0 / 2` of its surface (the tool's particles
//!   are not on the plate lattice once it turns, and the first workpiece layer sits half a cell
//!   off the tool's surface). Reported as a volume (mm^3; mm^2 per mm of depth in the plan
//!   view) and, for the cells behind the probe (between the probe axis's start position and
//!   the probe's trailing edge, `x <= x_axis(t) - R_probe`, within a shoulder radius of the weld
//!   line), per mm of weld made (mm^3/mm; mm^2/mm in 2-D).
//! - **Hole volume** ([`hole_cells`]): the void cells whose centre lies farther than
//!   [`HOLE_RADIUS_OVER_L0`]` l0 = 0.95 l0` from every particle. The void count above, the definition the issue tracker set, also counts
//!   cells that are empty only because the particles there no longer sit on the plate's
//!   lattice: a regular lattice turned or tilted against the counting cells leaves some cells
//!   empty and puts two particles in others, and a stirred zone is exactly that. No point is
//!   farther than `sqrt(D)/2 l0` from a particle of a regular lattice of any orientation, so a
//!   cell centre farther than `0.95 l0` from every particle marks a true hole (a single
//!   missing particle among regular neighbours is one), one the nearest-particle section
//!   pictures show white.
//! - **Low-density share** ([`interior_density`]): of the workpiece particles away from the
//!   free surface (3-D: at least `r_e` below the top of their column; 2-D: all), the share
//!   whose number density `n` of the step's pressure solve (at `r*`, all neighbours counted) is
//!   below `0.9 n0`. Unlike the step's free-surface flags, which mark a particle next to an
//!   interior hole as "surface", this counts exactly the particles that border holes.
//! - **Interior density ratio** ([`interior_density`]): the mean `n / n0` of the same
//!   particles. Above 1 the workpiece is compressed: a drifting density error lets it hold
//!   less volume than it started with, and the volume it lost opens as holes elsewhere.
//! - **Flash volume** ([`flash_volume`]): workpiece particles whose centre lies above the
//!   plate's initial top surface and horizontally farther than the shoulder radius from the
//!   tool axis, times `l0^3` (mm^3; 0 in the plan view).
//! - **Spike indicator** ([`spike_indicator`]): the highest workpiece temperature minus the
//!   99.9th percentile (nearest rank) of the workpiece temperatures (K): a few particles far
//!   above the rest make it large, a smooth hot zone keeps it small.
//!
//! Every function is sequential and order-independent in its result (counts, a sort), so the
//! figures are bitwise identical for any thread count.

use crate::config::{SceneKind, ValidatedScene};
use crate::error::FswError;
use crate::motion::ToolMotion;
use crate::output::{TimeSeries, HOLE_RADIUS_OVER_L0};
use crate::scene::{ParticleRole, PlateSpec};
use crate::simulation::{lift, Disc, FswSimulation, SurfaceDistance};
use crate::tool::{Tool, ToolShape};
use mps_kernels::{InverseDistance, LatticeConstants};
use mps_solvers::ParticleKind;
use nalgebra::{SVector, Vector3};

mod cells;

pub use cells::{
    flash_volume, hole_cells, interior_density, spike_indicator, void_cells, Envelope,
    InteriorDensity,
};

/// Columns the diagnostics add to `series.csv` (after the run driver's own), units in the
/// names.
pub const DIAGNOSTIC_COLUMNS: [&str; 8] = [
    "void_volume_mm3",
    "hole_volume_mm3",
    "void_behind_probe_mm3_per_mm",
    "low_density_share",
    "interior_density_ratio",
    "flash_volume_mm3",
    "spike_indicator_K",
    "temperature_p999_K",
];

/// Number density below which a non-surface workpiece particle counts as low, in `n0`.
pub const LOW_DENSITY: f64 = 0.9;
/// Percentile of the spike indicator's reference temperature.
pub const SPIKE_PERCENTILE: f64 = 0.999;

/// The diagnostics of one state (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FswDiagnostics {
    /// Void volume in the envelope (m^3; m^2 in the plan view, per metre of depth).
    pub void_volume: f64,
    /// Void volume behind the probe (m^3; m^2 in 2-D).
    pub void_behind: f64,
    /// Hole volume, the void cells farther than `0.95 l0` from every particle (m^3; m^2 in
    /// 2-D).
    pub hole_volume: f64,
    /// Weld length behind the probe the previous figure is spread over (m): from the axis's
    /// start to the probe's trailing edge, 0 before the probe has left its start hole.
    pub weld_length: f64,
    /// Share of non-surface workpiece particles below `0.9 n0`.
    pub low_density_share: f64,
    /// Mean number density of the non-surface workpiece particles, in `n0`.
    pub interior_density_ratio: f64,
    /// Flash volume (m^3; 0 in the plan view).
    pub flash_volume: f64,
    /// Highest workpiece temperature minus its 99.9th percentile (K).
    pub spike: f64,
    /// The 99.9th percentile of the workpiece temperatures (K).
    pub temperature_p999: f64,
}

impl FswDiagnostics {
    /// Void volume behind the probe per length of weld (m^2; m in 2-D), 0 while no weld has
    /// been made.
    pub fn void_per_length(&self) -> f64 {
        if self.weld_length > 0.0 {
            self.void_behind / self.weld_length
        } else {
            0.0
        }
    }
    /// The [`DIAGNOSTIC_COLUMNS`] row (mm-based units as the names say; `D` the dimension).
    pub fn row(&self, dim: usize) -> [f64; 8] {
        let mm = |v: f64, power: i32| v * 1e3f64.powi(power);
        [
            mm(self.void_volume, dim as i32),
            mm(self.hole_volume, dim as i32),
            mm(self.void_per_length(), dim as i32 - 1),
            self.low_density_share,
            self.interior_density_ratio,
            mm(self.flash_volume, 3),
            self.spike,
            self.temperature_p999,
        ]
    }
}

/// The void and hole cells of one state ([`DiagnosticProbe::continuum`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Continuum<const D: usize> {
    /// The void cells ([`void_cells`]).
    pub voids: Vec<[usize; D]>,
    /// The holes among them ([`hole_cells`]).
    pub holes: Vec<[usize; D]>,
    /// Void cells behind the probe.
    pub voids_behind: usize,
    /// Hole cells behind the probe.
    pub holes_behind: usize,
    /// Weld length behind the probe (m): from the axis's start to the probe's trailing edge,
    /// 0 before the probe has left its start hole.
    pub weld_length: f64,
}

/// The void and hole cells near the tool axis ([`DiagnosticProbe::near_axis`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearAxis {
    /// The radius around the axis (m).
    pub radius: f64,
    /// Envelope cells within the radius and off the tool.
    pub cells: usize,
    /// Void cells among them.
    pub voids: usize,
    /// Hole cells among them.
    pub holes: usize,
    /// Volume of one cell (m^D).
    pub cell_volume: f64,
}

impl NearAxis {
    /// Void volume over the workpiece volume within the radius (0 to 1).
    pub fn void_share(&self) -> f64 {
        self.voids as f64 / self.cells.max(1) as f64
    }
    /// Hole volume over the workpiece volume within the radius (0 to 1).
    pub fn hole_share(&self) -> f64 {
        self.holes as f64 / self.cells.max(1) as f64
    }
}

/// What the diagnostics of a run need from its scene: the envelope, the tool's surface, the
/// shoulder and probe radii, the effective radius and `n0` of the number density.
#[derive(Debug)]
pub struct DiagnosticProbe<const D: usize> {
    envelope: Envelope<D>,
    tool: Box<dyn SurfaceDistance>,
    shoulder_radius: f64,
    probe_radius: f64,
    top: f64,
    r_e: f64,
    n0: f64,
}

impl<const D: usize> DiagnosticProbe<D> {
    /// The diagnostics of `scene` (a volume scene for `D = 3`, a plan view for `D = 2`).
    ///
    /// # Errors
    /// [`FswError::OutOfRange`] for a scene of the other dimension or a plate without
    /// workpiece cells; [`FswError::Kernel`]-type errors of the lattice constants are reported
    /// as out of range too.
    pub fn for_scene(scene: &ValidatedScene) -> Result<Self, FswError> {
        let want = if scene.kind == SceneKind::PlanView {
            2
        } else {
            3
        };
        if want != D {
            return Err(FswError::OutOfRange {
                name: "diagnostics dimension",
                value: D as f64,
                hint: "a volume scene has 3-D diagnostics, a plan view 2-D ones",
            });
        }
        let l0 = scene.plate.spacing;
        let probe_radius = scene.tool.probe.radius_at(0.0);
        let tool: Box<dyn SurfaceDistance> = if D == 2 {
            Box::new(Disc {
                radius: probe_radius,
            })
        } else {
            Box::new(Tool {
                shoulder: scene.tool.shoulder,
                probe: scene.tool.probe,
            })
        };
        let r_e = scene.physics.re_over_l0 * l0;
        let n0 = LatticeConstants::compute::<D, _>(&InverseDistance, r_e, l0)
            .map_err(|_| FswError::OutOfRange {
                name: "physics.re_over_l0",
                value: scene.physics.re_over_l0,
                hint: "the number density's lattice constants cannot be computed",
            })?
            .n0;
        Ok(Self {
            envelope: Envelope::of_plate(&scene.plate)?,
            tool,
            shoulder_radius: scene.tool.shoulder.radius(),
            probe_radius,
            top: (scene.plate.thickness / l0).round() * l0,
            r_e,
            n0,
        })
    }

    /// The envelope of the void count.
    pub fn envelope(&self) -> &Envelope<D> {
        &self.envelope
    }

    /// The void and hole cells of a state (module docs): particles at `positions` (`workpiece`
    /// marking the workpiece ones), the tool at time `t` (s) of `motion`; with the part behind
    /// the probe and the weld length it is spread over.
    pub fn continuum(
        &self,
        positions: &[SVector<f64, D>],
        workpiece: &[bool],
        motion: &ToolMotion,
        t: f64,
    ) -> Continuum<D> {
        let near_tool = |x: &SVector<f64, D>| self.near_tool(x, motion, t);
        let voids = void_cells(&self.envelope, positions, workpiece, &near_tool);
        let holes = hole_cells(&self.envelope, positions, &voids);
        let start = motion.origin(0.0);
        let trailing = motion.origin(t).x - self.probe_radius;
        let behind = |c: &&[usize; D]| {
            let x = self.envelope.centre(c);
            x[0] >= start.x && x[0] <= trailing && (x[1] - start.y).abs() <= self.shoulder_radius
        };
        Continuum {
            voids_behind: voids.iter().filter(behind).count(),
            holes_behind: holes.iter().filter(behind).count(),
            weld_length: (trailing - start.x).max(0.0),
            voids,
            holes,
        }
    }

    /// Whether `x` (m) lies inside the tool at time `t` of `motion` or within `l0 / 2` of its
    /// surface: the cells no void is counted in (module docs).
    fn near_tool(&self, x: &SVector<f64, D>, motion: &ToolMotion, t: f64) -> bool {
        self.tool.distance(&motion.to_tool(&lift(x), t)) < 0.5 * self.envelope.l0 * (1.0 + 1e-9)
    }

    /// The void and hole cells of `c` whose centre lies within `radius` (m) of the tool axis
    /// at time `t` of `motion` (the horizontal distance from the axis's point on the plate,
    /// [`ToolMotion::origin`]), against the envelope's cells there that are off the tool: the
    /// workpiece volume near the probe that a void could occupy (the plan-view check
    /// takes `radius` = two probe radii).
    pub fn near_axis(
        &self,
        c: &Continuum<D>,
        motion: &ToolMotion,
        t: f64,
        radius: f64,
    ) -> NearAxis {
        let o = motion.origin(t);
        let env = &self.envelope;
        let within = |cell: &[usize; D]| {
            let x = env.centre(cell);
            (x[0] - o.x).powi(2) + (x[1] - o.y).powi(2) <= radius * radius
        };
        let cells = (0..env.len())
            .map(|idx| env.unlinear(idx))
            .filter(|c| within(c) && !self.near_tool(&env.centre(c), motion, t))
            .count();
        NearAxis {
            radius,
            cells,
            voids: c.voids.iter().filter(|v| within(v)).count(),
            holes: c.holes.iter().filter(|v| within(v)).count(),
            cell_volume: env.cell_volume(),
        }
    }

    /// [`near_axis`](Self::near_axis) of `sim`'s current state: its void and hole cells
    /// within `radius` (m) of the tool axis.
    pub fn near_axis_of(&self, sim: &FswSimulation<D>, radius: f64) -> NearAxis {
        let t = sim.time();
        let c = self.continuum(
            &sim.particles().position,
            &workpiece_mask(sim),
            sim.motion(),
            t,
        );
        self.near_axis(&c, sim.motion(), t, radius)
    }

    /// The diagnostics of `sim`'s current state (module docs).
    pub fn measure(&self, sim: &FswSimulation<D>) -> FswDiagnostics {
        let p = sim.particles();
        let workpiece = workpiece_mask(sim);
        let l0 = self.envelope.l0;
        let c = self.continuum(&p.position, &workpiece, sim.motion(), sim.time());
        let cell = self.envelope.cell_volume();
        let interior = interior_density(
            &self.envelope,
            &p.position,
            &workpiece,
            &p.number_density,
            self.n0,
            self.r_e,
        );
        let (_, p999, spike) = spike_indicator(
            sim.temperature()
                .iter()
                .zip(&p.kind)
                .filter(|(_, k)| **k == ParticleKind::Fluid)
                .map(|(t, _)| *t),
        );
        FswDiagnostics {
            void_volume: c.voids.len() as f64 * cell,
            hole_volume: c.holes.len() as f64 * cell,
            void_behind: c.voids_behind as f64 * cell,
            weld_length: c.weld_length,
            low_density_share: interior.low_share,
            interior_density_ratio: interior.mean_ratio,
            flash_volume: flash_volume(
                &p.position,
                &workpiece,
                self.top,
                &sim.motion().origin(sim.time()),
                self.shoulder_radius,
                l0,
            ),
            spike,
            temperature_p999: p999,
        }
    }
}

/// Which particles of `sim` are workpiece.
fn workpiece_mask<const D: usize>(sim: &FswSimulation<D>) -> Vec<bool> {
    sim.roles()
        .iter()
        .map(|r| *r == ParticleRole::Workpiece)
        .collect()
}

/// The diagnostics of a whole run, from the [`DIAGNOSTIC_COLUMNS`] of its series.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DiagnosticSummary {
    /// Largest spike indicator of any output step (K).
    pub max_spike: f64,
    /// Void volume at the last output step (mm^3; mm^2 in the plan view).
    pub final_void: f64,
    /// Largest void volume of any output step (mm^3; mm^2 in the plan view).
    pub max_void: f64,
    /// Void volume behind the probe per mm of weld at the last output step (mm^3/mm; mm^2/mm).
    pub final_void_per_length: f64,
    /// Hole volume at the last output step (mm^3; mm^2 in the plan view).
    pub final_hole: f64,
    /// Largest hole volume of any output step (mm^3; mm^2 in the plan view).
    pub max_hole: f64,
    /// Low-density share at the last output step.
    pub final_low_density_share: f64,
    /// Largest low-density share of any output step.
    pub max_low_density_share: f64,
    /// Interior density ratio at the last output step (`n0`).
    pub final_interior_density: f64,
    /// Largest interior density ratio of any output step (`n0`).
    pub max_interior_density: f64,
    /// Flash volume at the last output step (mm^3).
    pub final_flash: f64,
    /// A plan view's summary: the volumes are areas (mm^2 per mm of depth).
    pub plan_view: bool,
}

impl DiagnosticSummary {
    /// The summary of `series` (zeros when it has no diagnostic columns or no row) of a volume
    /// run or, with `plan_view`, of a plan view (whose "volumes" are mm^2 per mm of depth).
    pub fn from_series(series: &TimeSeries, plan_view: bool) -> Self {
        let col = |name: &str| series.column(name).unwrap_or_default();
        let last = |v: &[f64]| v.last().copied().unwrap_or(0.0);
        let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        let (void, hole, per, low, dens, flash, spike) = (
            col("void_volume_mm3"),
            col("hole_volume_mm3"),
            col("void_behind_probe_mm3_per_mm"),
            col("low_density_share"),
            col("interior_density_ratio"),
            col("flash_volume_mm3"),
            col("spike_indicator_K"),
        );
        Self {
            max_spike: max(&spike),
            final_void: last(&void),
            max_void: max(&void),
            final_void_per_length: last(&per),
            final_hole: last(&hole),
            max_hole: max(&hole),
            final_low_density_share: last(&low),
            max_low_density_share: max(&low),
            final_interior_density: last(&dens),
            max_interior_density: max(&dens),
            final_flash: last(&flash),
            plan_view,
        }
    }
}

impl std::fmt::Display for DiagnosticSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "spike indicator       {:.1} K (largest of max T - 99.9th percentile over the outputs)",
            self.max_spike
        )?;
        let (unit, per) = if self.plan_view {
            ("mm^2 (per mm of depth)", "mm^2/mm")
        } else {
            ("mm^3", "mm^3/mm")
        };
        writeln!(
            f,
            "void volume           {:.3} {unit} at the end (largest {:.3}), {:.4} {per} behind the probe",
            self.final_void, self.max_void, self.final_void_per_length
        )?;
        writeln!(
            f,
            "hole volume           {:.3} {unit} at the end (largest {:.3}): void cells farther than 0.95 l0 from every particle",
            self.final_hole, self.max_hole
        )?;
        writeln!(
            f,
            "low-density share     {:.2} % at the end (largest {:.2} %) of non-surface workpiece particles below 0.9 n0",
            100.0 * self.final_low_density_share,
            100.0 * self.max_low_density_share
        )?;
        writeln!(
            f,
            "interior density      {:.5} n0 at the end (largest {:.5}): mean number density of the non-surface workpiece",
            self.final_interior_density, self.max_interior_density
        )?;
        write!(
            f,
            "flash volume          {:.3} mm^3 at the end",
            self.final_flash
        )
    }
}

#[cfg(test)]
mod tests;
