//! Physics checks of the coupled FSW simulation (issue: fsw-case, "Checks"), at reduced
//! resolution. Each runs the library's `FswSimulation`, the code path of the scenes.
//!
//! - rigid rotation: a probe turning inside a fixed circular wall, uniform viscosity, no heat:
//!   the steady circular-Couette profile `u_theta = A r + B / r` within 3 % (relative L2 over
//!   the fluid), and the tool torque against `M = 4 pi eta omega R1^2 R2^2 / (R2^2 - R1^2)`;
//! - energy closure: `omega M` and the viscous dissipation `sum 3 eta epsdot^2 V` agree within
//!   5 % in that steady flow, and the plastic heat is 0.9 of the dissipation;
//! - thread: the net axial mass flux along a 3-D probe has the sign the thread direction sets
//!   and (almost) vanishes with zero pitch;
//! - plan view: the 2-D slice closes its energy balance within 5 % on the strain rate of the
//!   viscous prediction `u*`, while the strain rate of the corrected velocity overshoots it.

use mps_fsw::fsw_case::*;
use mps_fsw::materials::{ConstantViscosity, HeatGeneration};
use mps_fsw::mps_solvers::heat::TimeScheme;
use mps_fsw::mps_solvers::{ParticleKind, ViscousForm};
use nalgebra::{Vector2, Vector3};

fn uniform_materials(eta: f64, rho: f64) -> FswMaterials {
    FswMaterials {
        viscosity: Box::new(ConstantViscosity::new(eta).unwrap()),
        density: rho,
        workpiece_thermal: (234.0, rho * 900.0),
        tool_thermal: (24.0, rho * 460.0),
        heat_generation: HeatGeneration::default(),
    }
}

/// A probe of radius `r1` turning at `omega` inside a fixed ring of radius `r2`, on the
/// cell-centred lattice of spacing `l0` (particles in `r1 - 3 l0 < r < r2 + 3 l0`).
fn annulus(r1: f64, r2: f64, l0: f64) -> Scene<2> {
    let mut scene = Scene::<2>::default();
    let n = ((r2 + 3.0 * l0) / l0).ceil() as i64;
    for j in -n..n {
        for i in -n..n {
            let x = Vector2::new(i as f64 + 0.5, j as f64 + 0.5) * l0;
            let r = x.norm();
            let role = if r < r1 - 3.0 * l0 || r > r2 + 3.0 * l0 {
                continue;
            } else if r < r1 {
                ParticleRole::Tool(ToolPart::Probe)
            } else if r <= r2 {
                ParticleRole::Workpiece
            } else {
                ParticleRole::Edge
            };
            scene.positions.push(x);
            scene.roles.push(role);
            scene.sides.push(if x.y >= 0.0 {
                JointSide::Advancing
            } else {
                JointSide::Retreating
            });
        }
    }
    scene
}

/// What the circular-Couette check measures (see the module docs).
struct CouetteFigures {
    /// Relative L2 error of `u_theta` over the fluid.
    l2: f64,
    /// Stress-based torque over the exact one, minus 1.
    torque_error: f64,
    /// `|omega M - dissipation| / (omega M)`.
    closure: f64,
    /// Pair-term torque over the exact one.
    pair_torque_ratio: f64,
    report: FswStepReport,
}

fn circular_couette(form: ViscousForm) -> CouetteFigures {
    let (r1, r2, l0) = (1e-3, 3e-3, 0.1e-3);
    let (eta, rho) = (5.4, 2700.0);
    let rpm = 100.0;
    let omega = rpm * 2.0 * std::f64::consts::PI / 60.0;
    let motion = ToolMotion::from_paper_units(rpm, 0.0, 0.0, 0.0, Vector3::zeros()).unwrap();
    let physics = FswPhysics {
        heat: true,
        air_h: 0.0,
        heat_scheme: TimeScheme::BackwardEuler,
        viscous_form: form,
        ..FswPhysics::default()
    };
    let dt = 2e-4;
    let mut sim = FswSimulation::<2>::new(
        annulus(r1, r2, l0),
        motion,
        Box::new(Disc { radius: r1 }),
        l0,
        dt,
        uniform_materials(eta, rho),
        physics,
    )
    .unwrap();
    // Diffusion time (r2 - r1)^2 / nu = 2 ms: 30 steps of 0.2 ms are 3 of them, and the
    // slowest mode has decayed by exp(-30).
    let mut last = None;
    for _ in 0..30 {
        last = Some(sim.step().unwrap());
    }
    let r = last.unwrap();
    // No-slip lies on the first wall layer (as in the channel validation of mps-solvers): the
    // first tool and ring layers of the cell-centred lattice sit half a spacing inside.
    let (q1, q2) = (r1 - 0.5 * l0, r2 + 0.5 * l0);
    let (a, b) = (
        -omega * q1 * q1 / (q2 * q2 - q1 * q1),
        omega * q1 * q1 * q2 * q2 / (q2 * q2 - q1 * q1),
    );
    let p = sim.particles();
    let (mut num, mut den) = (0.0, 0.0);
    for i in (0..p.len()).filter(|&i| p.kind[i] == ParticleKind::Fluid) {
        let x = p.position[i];
        let rad = x.norm();
        let tangent = Vector2::new(-x.y, x.x) / rad;
        let exact = a * rad + b / rad;
        num += (p.velocity[i].dot(&tangent) - exact).powi(2);
        den += exact * exact;
    }
    let l2 = (num / den).sqrt();
    let m_exact =
        4.0 * std::f64::consts::PI * eta * omega * q1 * q1 * q2 * q2 / (q2 * q2 - q1 * q1);
    let power = omega * r.loads.torque;
    let closure = (power - r.dissipation).abs() / power;
    eprintln!(
        "circular Couette ({form:?}), l0 = (r2 - r1)/20: L2 {l2:.4}, torque {:.4e} vs {m_exact:.4e} N m/m ({:+.2} %), \
         omega M {power:.4e} W/m, dissipation {:.4e} W/m (closure {:.2} %), mechanical power {:.4e}; \
         pair-term torque {:.4e} ({:+.2} %)",
        r.loads.torque,
        100.0 * (r.loads.torque / m_exact - 1.0),
        r.dissipation,
        100.0 * closure,
        r.loads.power,
        r.loads.pair_torque,
        100.0 * (r.loads.pair_torque / m_exact - 1.0),
    );
    // Pure rotation: the mechanical power is omega M (no traverse, no thread).
    assert!((r.loads.power - power).abs() < 1e-9 * power);
    // The first wall layer's half cells carry a few per cent of it.
    assert!(r.interface_dissipation > 0.0 && r.interface_dissipation < 0.1 * r.dissipation);
    // 90 % of the dissipation is released as heat.
    assert!((r.plastic_heat - 0.9 * r.dissipation).abs() < 1e-9 * r.dissipation);
    // In this steady flow the pressure correction is small: the dissipation of the prediction
    // `u*` agrees with that of `u^{k+1}`.
    let pred = r
        .prediction_dissipation
        .expect("energy audit on by default");
    eprintln!(
        "circular Couette ({form:?}): dissipation of u* / of u^k+1 = {:.5}",
        pred / r.dissipation
    );
    assert!(
        (pred / r.dissipation - 1.0).abs() < 0.01,
        "prediction {pred:.4e} against {:.4e} W/m",
        r.dissipation
    );
    CouetteFigures {
        l2,
        torque_error: r.loads.torque / m_exact - 1.0,
        closure,
        pair_torque_ratio: r.loads.pair_torque / m_exact,
        report: r,
    }
}

#[test]
fn rotating_probe_in_a_fixed_ring_gives_circular_couette_flow_and_closes_the_energy_balance() {
    let f = circular_couette(ViscousForm::Laplacian);
    assert!(f.l2 < 0.03, "relative L2 {}", f.l2);
    assert!(f.closure < 0.05, "closure {}", f.closure);
    assert!(f.torque_error.abs() < 0.1);
    // The pair-term torque misses much of it: the vector MPS Laplacian does not conserve
    // angular momentum (documented in ToolLoads and docs/fsw.md).
    assert!(f.pair_torque_ratio < 0.7, "{}", f.pair_torque_ratio);
    assert_eq!(f.report.mps.viscous.iterations.len(), 2);
}

/// The central-force viscous form in the same flow: the same profile, and its pair forces, which
/// act along the lines of centres, transmit the whole torque.
#[test]
fn central_force_form_gives_circular_couette_flow_and_transmits_the_torque_through_its_pairs() {
    let f = circular_couette(ViscousForm::CentralForce);
    // Measured: L2 4.0 % (the Laplacian's 2.2 %: the pair-projected form has the larger error
    // constant next to the walls, where the support is cut), closure 0.8 % (2.4 %), pair-term
    // torque +2.4 % of the exact one (-45 %).
    assert!(f.l2 < 0.05, "relative L2 {}", f.l2);
    assert!(f.closure < 0.02, "closure {}", f.closure);
    assert!(f.torque_error.abs() < 0.1);
    assert!(
        (f.pair_torque_ratio - 1.0).abs() < 0.1,
        "pair torque / exact {}",
        f.pair_torque_ratio
    );
    assert_eq!(f.report.mps.viscous.iterations.len(), 1);
}

/// A small 3-D scene: 4 mm probe 4 mm long, 8 mm shoulder, no tilt or traverse, 500 rpm, in a
/// 16 x 16 x 8 mm plate at `l0 = 1 mm` (the whole tool kept).
fn small_tool(
    pitch_mm: f64,
    direction: ThreadDirection,
) -> (Scene<3>, Tool<CylindricalProbe>, ToolMotion, f64) {
    let l0 = 1e-3;
    let plate = PlateSpec {
        length: 16e-3,
        width: 16e-3,
        thickness: 8e-3,
        spacing: l0,
        edge_layers: 2,
    };
    let tool = Tool {
        shoulder: FlatShoulder::new(4e-3, 2e-3).unwrap(),
        probe: CylindricalProbe::new(2e-3, 4e-3).unwrap(),
    };
    let mut motion =
        ToolMotion::from_paper_units(500.0, 0.0, 0.0, pitch_mm, Vector3::new(8e-3, 8e-3, 8e-3))
            .unwrap();
    motion.thread_direction = direction;
    let scene = build_scene(&plate, &tool, &motion, 10e-3).unwrap();
    (scene, tool, motion, l0)
}

/// Net axial mass flux (kg/s) of workpiece particles next to the probe's lateral face, along
/// the tool axis, after a few steps of a 3-D tool turning in a uniform-viscosity plate.
fn axial_flux(pitch_mm: f64, direction: ThreadDirection) -> f64 {
    let (scene, tool, motion, l0) = small_tool(pitch_mm, direction);
    let physics = FswPhysics {
        heat: false,
        gravity: 0.0,
        ..FswPhysics::default()
    };
    let rho = 2700.0;
    let mut sim = FswSimulation::<3>::new(
        scene,
        motion,
        Box::new(tool),
        l0,
        1e-4,
        uniform_materials(1e3, rho),
        physics,
    )
    .unwrap();
    for _ in 0..5 {
        sim.step().unwrap();
    }
    let axis = motion.axis().into_inner();
    let p = sim.particles();
    let vol = l0.powi(3);
    let t = sim.time();
    let (flux, length) = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid)
        .filter_map(|i| {
            let local = motion.to_tool(&p.position[i], t);
            let r = local.x.hypot(local.y);
            (r < 2e-3 + 2.0 * l0 && (-4e-3..0.0).contains(&local.z))
                .then(|| rho * vol * p.velocity[i].dot(&axis))
        })
        .fold((0.0, 4e-3), |(f, l), m| (f + m, l));
    flux / length
}

#[test]
fn thread_drives_axial_flow_with_the_sign_of_its_direction() {
    let tip = axial_flux(0.7, ThreadDirection::TowardTip);
    let shoulder = axial_flux(0.7, ThreadDirection::TowardShoulder);
    let none = axial_flux(0.0, ThreadDirection::TowardTip);
    eprintln!(
        "axial mass flux along the probe: toward tip {tip:.3e}, toward shoulder {shoulder:.3e}, no pitch {none:.3e} kg/s"
    );
    assert!(tip < 0.0, "{tip}");
    assert!(shoulder > 0.0, "{shoulder}");
    assert!(none.abs() < 0.05 * tip.abs().min(shoulder.abs()), "{none}");
}

/// Heat lost (W) through air and backing plate after a few heated steps of the small 3-D tool.
fn heat_loss(backing_h: f64) -> (f64, f64) {
    let (scene, tool, motion, l0) = small_tool(0.0, ThreadDirection::TowardTip);
    let physics = FswPhysics {
        backing_h,
        ..FswPhysics::default()
    };
    let mut sim = FswSimulation::<3>::new(
        scene,
        motion,
        Box::new(tool),
        l0,
        1e-4,
        FswMaterials::paper(293.0),
        physics,
    )
    .unwrap();
    // A preheated plate (400 K) in 293 K air, so that the sinks have something to take.
    sim.temperature_mut().iter_mut().for_each(|t| *t = 400.0);
    let mut last = None;
    for _ in 0..5 {
        last = Some(sim.step().unwrap());
    }
    let r = last.unwrap();
    (r.heat_to_air, r.plastic_heat)
}

#[test]
fn the_backing_plate_is_an_extra_heat_sink_off_by_default() {
    let (air, q) = heat_loss(0.0);
    let (with_backing, q_b) = heat_loss(1e4);
    eprintln!("heat loss: air only {air:.4e} W, with a 1e4 W/(m^2 K) backing plate {with_backing:.4e} W (plastic heat {q:.3e} / {q_b:.3e} W)");
    assert!(air >= 0.0);
    assert!(with_backing > air, "{with_backing} vs {air}");
    assert_eq!(FswPhysics::default().backing_h, 0.0);
}

/// The plastic heat against the viscous solve's own dissipation on the reduced quick scene
/// (about 5 800 particles, 30 steps). The normalised source is `beta` times the pair
/// dissipation of the step's `u*` (under the updated viscosity, at the new positions: within
/// 2 % of the solve's own audit); the paper's continuum source `beta 3 eta epsdot^2` falls
/// short of it (kernel smoothing of the thin shear layer at `l0 = 0.5 mm`). Measured at step
/// 30: continuum 0.712 of `beta` times the pair dissipation, normalised 0.999; against the
/// stress-based `omega M` of this small tool (probe radius 2 `l0`, 3 ms from rest): 0.551 and
/// 0.769, the pair dissipation itself 0.774 and 0.771.
#[test]
fn the_normalised_plastic_heat_follows_the_viscous_dissipation_the_continuum_source_misses() {
    use crate::common::{tiny_volume, validated};
    use mps_fsw::fsw_case::run::volume_simulation;
    let run = |extra: &str| {
        let scene = validated(&format!("{}{extra}", tiny_volume(30)));
        let mut sim = volume_simulation(&scene).unwrap();
        let mut last = None;
        for _ in 0..30 {
            last = Some(sim.step().unwrap());
        }
        let r = last.unwrap();
        let beta = 0.9;
        let power = r.loads.torque * sim.motion().omega();
        let pair = r.mps.viscous.pair_dissipation * sim.particle_volume();
        (
            r.plastic_heat / (beta * pair),
            r.plastic_heat / (beta * power),
            pair / power,
        )
    };
    let (continuum, continuum_m, pair_c) = run("");
    let (normalised, normalised_m, pair_n) =
        run("\n[physics]\nplastic_heat_source = \"normalised\"\n");
    eprintln!(
        "tiny volume, step 30: plastic heat / (beta pair dissipation): continuum {continuum:.4}, \
         normalised {normalised:.4}; against beta omega M {continuum_m:.4} / {normalised_m:.4}; \
         pair dissipation / omega M {pair_c:.4} / {pair_n:.4}"
    );
    assert!((normalised - 1.0).abs() < 0.02, "normalised {normalised}");
    assert!(continuum < 0.9, "continuum {continuum}");
}

/// What the plan view (`scenes/plan_view.toml`, 6 144 particles at `l0 = 0.25 mm`) gives over
/// `steps` steps with the pressure source `source` (the scene's default for `None`).
struct PlanViewContinuum {
    /// Largest share of the hole cells among the envelope's cells within two probe radii of
    /// the axis, over the outputs every 100 steps.
    max_hole_share: f64,
    /// Largest low-density share over the same outputs.
    max_low_density: f64,
    /// Strain-rate dissipation of `u^{k+1}` over `omega M`, every 10th step of the second half.
    corrected: f64,
    /// The same for the viscous prediction `u*`.
    predicted: f64,
    /// Pair dissipation of the viscous solve over `omega M`, on the same steps.
    pair: f64,
}

fn plan_view_continuum(source: Option<FswPressureSource>, steps: usize) -> PlanViewContinuum {
    use mps_fsw::fsw_case::diagnostics::DiagnosticProbe;
    let mut scene = SceneConfig::parse(crate::common::PLAN, "plan_view")
        .unwrap()
        .validate("plan_view")
        .unwrap();
    if let Some(s) = source {
        scene.physics.pressure_source = s;
    }
    let mut sim = plan_view_simulation(&scene).unwrap();
    let probe = DiagnosticProbe::<2>::for_scene(&scene).unwrap();
    let radius = 2.0 * scene.tool.probe.radius_at(0.0);
    let omega = sim.motion().omega();
    let volume = sim.particle_volume();
    let (mut power, mut corrected, mut predicted, mut pair) = (0.0, 0.0, 0.0, 0.0);
    let (mut max_hole_share, mut max_low_density) = (0.0f64, 0.0f64);
    for step in 1..=steps {
        let r = sim.step().unwrap();
        if step > steps / 2 && step % 10 == 0 {
            power += omega * r.loads.torque;
            corrected += r.dissipation;
            predicted += r
                .prediction_dissipation
                .expect("energy audit on by default");
            pair += r.mps.viscous.pair_dissipation * volume;
        }
        if step % 100 == 0 {
            let near = probe.near_axis_of(&sim, radius);
            max_hole_share = max_hole_share.max(near.hole_share());
            max_low_density = max_low_density.max(probe.measure(&sim).low_density_share);
        }
    }
    PlanViewContinuum {
        max_hole_share,
        max_low_density,
        corrected: corrected / power,
        predicted: predicted / power,
        pair: pair / power,
    }
}

/// The plan view to 1 000 steps (0.1 s) with the split projection: no hole cell within two
/// probe radii of the axis at any output (the bar: 0.5 % of the cells), a low-density
/// share below 1 %; its energy balance over steps 501 to 1 000 (docs/fsw.md, "The split
/// projection"): the pair dissipation of the viscous solve within 5 % of `omega M`, the
/// strain-rate dissipation of the viscous prediction `u*` about 7 % above it, that of
/// `u^{k+1}` about 20 % (the correction's particle-scale roughness). The default, the mixed
/// source with `gamma = 0.01`, opens holes at the probe's trailing edge there (1.68 % of the
/// cells at step 600) and closes the balance on `u*` within 5 %.
#[test]
fn the_plan_view_keeps_its_holes_closed_with_the_split_projection() {
    use mps_fsw::mps_solvers::SplitSource;
    let split = plan_view_continuum(Some(FswPressureSource::Split(SplitSource::default())), 1000);
    eprintln!(
        "plan view, split projection, 1000 steps: hole share within 2 R at most {:.2} %, \
         low-density share at most {:.2} %; steps 501-1000: dissipation / omega M {:.3} \
         (u^k+1), {:.3} (u*), pair {:.3}",
        100.0 * split.max_hole_share,
        100.0 * split.max_low_density,
        split.corrected,
        split.predicted,
        split.pair
    );
    assert_eq!(split.max_hole_share, 0.0);
    assert!(split.max_low_density < 0.01, "{}", split.max_low_density);
    assert!((split.pair - 1.0).abs() < 0.05, "pair: {}", split.pair);
    assert!(
        (split.predicted - 1.0).abs() < 0.1,
        "prediction: {}",
        split.predicted
    );
    assert!(split.corrected > split.predicted + 0.05, "corrected");
    let mixed = plan_view_continuum(None, 600);
    eprintln!(
        "plan view, mixed source gamma = 0.01 (the default), 600 steps: hole share within 2 R \
         at most {:.2} %; steps 301-600: dissipation / omega M {:.3} (u^k+1), {:.3} (u*), pair {:.3}",
        100.0 * mixed.max_hole_share,
        mixed.corrected,
        mixed.predicted,
        mixed.pair
    );
    assert!(mixed.max_hole_share > 0.005, "{}", mixed.max_hole_share);
    assert!(
        (mixed.predicted - 1.0).abs() < 0.05,
        "prediction: {}",
        mixed.predicted
    );
    assert!(mixed.corrected > mixed.predicted + 0.05, "corrected");
}
