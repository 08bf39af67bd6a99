//! Builds an FSW scene from a scene file and writes what it looks like before the first step:
//! a VTU file of all particles (role and joint-side tracer) and a PNG of the vertical section
//! through the tool axis along the weld, coloured by particle role.
//!
//! Run: `cargo run --release --features examples --example fsw_scene_preview -- scenes/model1_cylindrical.toml out/preview`

use mps_fsw::fsw_case::output::{
    render_section, ParticleFrame, SectionFill, SectionImage, SectionPlane,
};
use mps_fsw::fsw_case::{build_scene, JointSide, ParticleRole, SceneConfig, ToolPart};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let scene_path = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "scenes/model1_cylindrical.toml".into()),
    );
    let out = PathBuf::from(args.next().unwrap_or_else(|| "out/preview".into()));
    let cfg = SceneConfig::read(&scene_path)?;
    let scene = cfg.validate(&scene_path.display().to_string())?;
    let support = 3.1 * scene.plate.spacing;
    let s = build_scene(&scene.plate, &scene.tool, &scene.motion, support)?;
    let role: Vec<i32> = s
        .roles
        .iter()
        .map(|r| match r {
            ParticleRole::Workpiece => 0,
            ParticleRole::Edge => 1,
            ParticleRole::Tool(ToolPart::Shoulder) => 2,
            ParticleRole::Tool(ToolPart::Probe) => 3,
            ParticleRole::Tool(ToolPart::ProbeLateral) => 4,
        })
        .collect();
    let side: Vec<i32> = s
        .sides
        .iter()
        .map(|x| (*x == JointSide::Advancing) as i32)
        .collect();
    std::fs::create_dir_all(&out)?;
    ParticleFrame::new(&s.positions)
        .label("role", &role)?
        .label("advancing_side", &side)?
        .write(&out.join("scene.vtu"))?;
    let value: Vec<f64> = role.iter().map(|&r| r as f64).collect();
    let plane = SectionPlane {
        y0: scene.motion.start.y,
        half_width: 0.5 * scene.plate.spacing,
        spacing: scene.plate.spacing,
        fill: SectionFill::NearestParticle,
    };
    render_section(
        &out.join("section_roles.png"),
        &SectionImage {
            title:
                "particle roles (0 workpiece, 1 edge, 2 shoulder, 3 probe, 4 probe lateral face)",
            positions: &s.positions,
            values: &value,
            label: "role",
            range: Some((0.0, 4.0)),
            velocities: None,
            arrow_every: 1,
            include: None,
            axis_labels: ["x along the weld (mm)", "z (mm)"],
            colours: Default::default(),
        },
        &plane,
    )?;
    let count = |f: &dyn Fn(&ParticleRole) -> bool| s.roles.iter().filter(|r| f(r)).count();
    println!(
        "{}: {} particles ({} workpiece, {} edge, {} tool); wrote {}/scene.vtu and section_roles.png",
        scene_path.display(),
        s.positions.len(),
        count(&|r| *r == ParticleRole::Workpiece),
        count(&|r| *r == ParticleRole::Edge),
        count(&|r| matches!(r, ParticleRole::Tool(_))),
        out.display()
    );
    Ok(())
}
