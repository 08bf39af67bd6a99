//! Reduced scenes shared by the integration tests: the default scenes shrunk so that a run
//! takes seconds, with thermocouple probes inside the small plates.
#![allow(dead_code)]

use mps_fsw::fsw_case::{SceneConfig, ValidatedScene};

pub const PLAN: &str = include_str!("../../scenes/plan_view.toml");
pub const QUICK: &str = include_str!("../../scenes/quick.toml");

/// A scene's text without its `[[probe]]` entries (they lie outside a shrunk plate).
pub fn without_probes(text: &str) -> &str {
    text.split("[[probe]]").next().unwrap_or(text)
}

/// The plan view shrunk to 320 particles; `steps` steps of 1e-4 s, a frame every 10, two
/// probes 1.5 mm from the joint line beside the probe's start.
pub fn tiny_plan(steps: u32) -> String {
    without_probes(PLAN)
        .replace("length_mm = 24.0", "length_mm = 10.0")
        .replace("width_mm = 16.0", "width_mm = 8.0")
        .replace("spacing_mm = 0.25", "spacing_mm = 0.5")
        .replace("end_s = 0.1", &format!("end_s = {}", steps as f64 * 1e-4))
        .replace("output_every = 100", "output_every = 10")
        + "\n[[probe]]\nname = \"AS\"\nx_mm = 5.0\ny_mm = 2.5\n\n[[probe]]\nname = \"RS\"\nx_mm = 5.0\ny_mm = 5.5\n"
}

/// The quick 3-D scene shrunk to about 5 800 particles (a 6 mm shoulder, 2 mm probe, 4 mm
/// plate); `steps` steps, a frame every 10, two probes at mid-thickness 1.5 mm from the joint.
pub fn tiny_volume(steps: u32) -> String {
    without_probes(QUICK)
        .replace("length_mm = 24.0", "length_mm = 14.0")
        .replace("width_mm = 20.0", "width_mm = 12.0")
        .replace("thickness_mm = 6.0", "thickness_mm = 4.0")
        .replace("shoulder_diameter_mm = 12.0", "shoulder_diameter_mm = 6.0")
        .replace("probe_length_mm = 4.0", "probe_length_mm = 1.5")
        .replace("probe_diameter_mm = 4.0", "probe_diameter_mm = 2.0")
        .replace("probe_tip_diameter_mm = 4.0", "probe_tip_diameter_mm = 2.0")
        .replace("end_s = 0.1", &format!("end_s = {}", steps as f64 * 1e-4))
        .replace("output_every = 100", "output_every = 10")
        + "\n[[probe]]\nname = \"AS\"\nx_mm = 7.0\ny_mm = 4.5\nz_mm = 2.0\n\n[[probe]]\nname = \"RS\"\nx_mm = 7.0\ny_mm = 7.5\nz_mm = 2.0\n"
}

/// The validated scene of `text`.
pub fn validated(text: &str) -> ValidatedScene {
    SceneConfig::parse(text, "test")
        .unwrap()
        .validate("test")
        .unwrap()
}
