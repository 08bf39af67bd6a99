//! Unit tests of scene reading and validation.
use super::*;
use crate::simulation::FswPressureSource;
use mps_solvers::linear::SolverKind;
use mps_solvers::{NumberDensitySource, SplitSource};

const PAPER: &str = include_str!("../../../../scenes/model1_cylindrical.toml");

#[test]
fn paper_scene_validates() {
    let cfg = SceneConfig::parse(PAPER, "model1").unwrap();
    let s = cfg.validate("model1").unwrap();
    assert!((s.plate.spacing - 0.5e-3).abs() < 1e-15);
    assert!((s.motion.omega() - 52.35987755982988).abs() < 1e-12);
    assert_eq!(s.tool.probe.name(), "cylindrical probe");
}

fn with(replace: &str, by: &str) -> String {
    assert!(PAPER.contains(replace), "{replace}");
    PAPER.replacen(replace, by, 1)
}

fn err(text: &str) -> String {
    match SceneConfig::parse(text, "s.toml").and_then(|c| c.validate("s.toml")) {
        Ok(_) => panic!("accepted a bad scene"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_scenes_name_the_key() {
    let e = err(&with(
        "spacing_mm = 0.5",
        "spacing_mm = 0.5\nspacingg = 1.0",
    ));
    assert!(e.contains("spacingg"), "{e}");
    let e = err(&with("edge_layers = 3\n", ""));
    assert!(e.contains("edge_layers"), "{e}");
    let e = err(&with("spacing_mm = 0.5", "spacing_mm = -0.5"));
    assert!(e.contains("spacing"), "{e}");
    let e = err(&with(
        "shoulder_diameter_mm = 12.0",
        "shoulder_diameter_mm = 40.0",
    ));
    assert!(e.contains("shoulder"), "{e}");
    let e = err(&with("dt_s = 1.0e-4", "dt_s = 1.0e-3"));
    assert!(e.contains("dt_s") && e.contains("Courant"), "{e}");
    let e = err(&with("probe_length_mm = 4.0", "probe_length_mm = 5.9"));
    assert!(e.contains("probe_length_mm"), "{e}");
    let e = err(&with("rotation_rpm = 500.0", "rotation_rpm = \"fast\""));
    assert!(e.contains("rotation_rpm"), "{e}");
}

#[test]
fn optional_sections_resolve_with_defaults_and_name_bad_keys() {
    let s = SceneConfig::parse(PAPER, "m")
        .unwrap()
        .validate("m")
        .unwrap();
    assert_eq!(s.kind, SceneKind::Volume);
    assert_eq!(s.physics, FswPhysics::default());
    let text = format!(
        "{PAPER}\n[physics]\nheat = false\nviscous_solver = \"pcg_jacobi\"\npressure_source = {{ kind = \"number_density\" }}\nbacking_h_w_m2k = 1000.0\n"
    );
    let s = SceneConfig::parse(&text, "m")
        .unwrap()
        .validate("m")
        .unwrap();
    assert!(!s.physics.heat);
    assert_eq!(s.physics.viscous_solver, SolverKind::PcgJacobi);
    assert_eq!(s.physics.backing_h, 1000.0);
    assert!(matches!(
        s.physics.pressure_source,
        FswPressureSource::NumberDensity(NumberDensitySource { relaxation }) if relaxation == 1.0
    ));
    let split = format!(
        "{PAPER}\n[physics]\npressure_source = {{ kind = \"split\", relaxation = 0.2, density_tolerance = 0.05 }}\n"
    );
    let s = SceneConfig::parse(&split, "m")
        .unwrap()
        .validate("m")
        .unwrap();
    assert_eq!(
        s.physics.pressure_source,
        FswPressureSource::Split(SplitSource {
            relaxation: 0.2,
            density_tolerance: 0.05
        })
    );
    let e = err(&split.replace("0.05", "2.0"));
    assert!(e.contains("density_tolerance"), "{e}");
    let e = err(&format!("{PAPER}\n[physics]\nheat_source = 1.0\n"));
    assert!(e.contains("heat_source"), "{e}");
    let e = err(&format!("{PAPER}\n[physics]\nre_over_l0 = 10.0\n"));
    assert!(e.contains("re_over_l0"), "{e}");
    let e = err(&format!("{PAPER}\n[physics]\nviscous_tolerance = 2.0\n"));
    assert!(e.contains("viscous_tolerance"), "{e}");
    let plan = format!("[scene]\nkind = \"plan_view\"\n{PAPER}");
    let e = err(&plan);
    assert!(e.contains("tilt_deg"), "{e}");
    let s = SceneConfig::parse(&plan.replace("tilt_deg = 3.0", "tilt_deg = 0.0"), "p")
        .unwrap()
        .validate("p")
        .unwrap();
    assert_eq!(s.kind, SceneKind::PlanView);
    assert_eq!(s.motion.start.z, 0.0);
}

#[test]
fn canonical_text_reads_back_to_the_same_scene() {
    let text = format!(
        "{PAPER}\n[physics]\nregularisation = {{ kind = \"shifting\", max_shift = 0.05 }}\npressure_source = {{ kind = \"number_density\", relaxation = 0.5 }}\nsurface = {{ secondary = {{ kind = \"asymmetry\", threshold = 0.15 }} }}\n"
    );
    let cfg = SceneConfig::parse(&text, "m").unwrap();
    let canonical = cfg.canonical();
    let back = SceneConfig::parse(&canonical, "canonical").unwrap();
    assert_eq!(back, cfg, "{canonical}");
    // The default physics reads back too (the unit variants as `{ kind = "none" }`).
    let plain = SceneConfig::parse(PAPER, "m").unwrap();
    assert_eq!(SceneConfig::parse(&plain.canonical(), "c").unwrap(), plain);
}
