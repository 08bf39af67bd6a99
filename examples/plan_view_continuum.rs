//! The continuum check of the plan view near the probe: the void and hole shares within two
//! probe radii of the tool axis (`DiagnosticProbe::near_axis`) every 100 steps of
//! `scenes/plan_view.toml` (or the scene given), against the workpiece cells there.
//!
//! Run: `cargo run --release --features examples --example plan_view_continuum [-- SCENE.toml]`
//! (about 20 s on 2 cores). The figures are in docs/fsw.md, "The reduced default scene and the
//! plan view".

use mps_fsw::fsw_case::diagnostics::DiagnosticProbe;
use mps_fsw::fsw_case::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/plan_view.toml".into());
    let scene = SceneConfig::read(std::path::Path::new(&path))?.validate(&path)?;
    let mut sim = plan_view_simulation(&scene)?;
    let probe = DiagnosticProbe::<2>::for_scene(&scene)?;
    let radius = 2.0 * scene.tool.probe.radius_at(0.0);
    let steps = (scene.end / scene.dt).round() as usize;
    println!("| step | t (s) | void share within 2 R | hole share within 2 R | cells there |");
    println!("|---|---|---|---|---|");
    for step in 0..=steps {
        if step > 0 {
            sim.step()?;
        }
        if step % 100 == 0 {
            let t = sim.time();
            let near = probe.near_axis_of(&sim, radius);
            println!(
                "| {step} | {t:.3} | {:.2} % | {:.2} % | {} |",
                100.0 * near.void_share(),
                100.0 * near.hole_share(),
                near.cells
            );
        }
    }
    Ok(())
}
