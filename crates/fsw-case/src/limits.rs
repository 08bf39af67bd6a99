//! Resource limits checked before any work: the particle count and the memory a scene needs,
//! estimated from the scene file alone (nothing is built or allocated), against the machine's
//! available memory or a `--max-particles` override.

use crate::config::{SceneKind, ValidatedScene};
use crate::error::{short, FswError};

/// Peak memory per particle of a 3-D run (bytes): measured 4.96 kB (peak resident set of 10
/// steps with the default solvers: 122 MB at 24 850 particles, 290 MB at 59 410, slope
/// 4 957 B), plus 10 %: neighbour lists (about 60 neighbours within `r_e + skin`), the
/// viscous and pressure matrices and their IC(0) factors, per-particle fields, and the copy
/// of the state kept before every step for the blow-up check (about 0.4 kB).
pub const BYTES_PER_PARTICLE_3D: f64 = 5500.0;

/// Peak memory per particle of a 2-D (plan-view) run (bytes; about 20 neighbours): measured
/// 2.28 kB as for [`BYTES_PER_PARTICLE_3D`] (65 MB at 24 576 particles, 229 MB at 98 304),
/// plus 10 %.
pub const BYTES_PER_PARTICLE_2D: f64 = 2500.0;

/// Memory every run needs besides its particles (bytes): the program, thread stacks, fonts.
pub const BASE_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// Particle cap where the available memory cannot be read (not Linux).
pub const FALLBACK_MAX_PARTICLES: u64 = 20_000_000;

/// Neighbour lists index particles with 32-bit integers.
pub const HARD_MAX_PARTICLES: u64 = u32::MAX as u64 - 1;

/// What a scene needs, estimated before building it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResourceEstimate {
    /// Particles (all kinds), from the lattice dimensions.
    pub particles: f64,
    /// Peak memory (bytes).
    pub bytes: f64,
    /// Memory available on this machine (bytes; `None` where it cannot be read).
    pub available: Option<u64>,
}

/// The particle count and peak memory of `scene` (see [`BYTES_PER_PARTICLE_3D`]), from its
/// dimensions: the plate's lattice `nx ny nz` (its edges included; the probe's particles
/// replace the workpiece ones they overlap) plus, in 3-D, the shoulder's lattice points above
/// the plate. In 2-D the plate's `nx ny` points.
pub fn estimate(scene: &ValidatedScene) -> ResourceEstimate {
    let p = &scene.plate;
    let l0 = p.spacing;
    let count = |len: f64| (len / l0).round().max(1.0);
    let particles = match scene.kind {
        SceneKind::PlanView => count(p.length) * count(p.width),
        SceneKind::Volume => {
            let r = scene.tool.shoulder.radius();
            // The run keeps tool points within r + thickness of the tool surface (all of a
            // shoulder of ordinary height).
            let height = (scene.config.tool.shoulder_height_mm * 1e-3).min(r + p.thickness + l0);
            count(p.length) * count(p.width) * count(p.thickness)
                + std::f64::consts::PI * (r / l0).powi(2) * (height / l0).ceil()
        }
    };
    let per = match scene.kind {
        SceneKind::PlanView => BYTES_PER_PARTICLE_2D,
        SceneKind::Volume => BYTES_PER_PARTICLE_3D,
    };
    ResourceEstimate {
        particles,
        bytes: BASE_BYTES + particles * per,
        available: available_memory(),
    }
}

/// Memory available for a new process (bytes): `MemAvailable` of `/proc/meminfo` on Linux,
/// `None` elsewhere or when it cannot be read.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// Bytes in binary units for messages (`22.4 GiB`).
pub fn human_bytes(bytes: f64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    if v >= 1024.0 {
        format!("{} TiB", short(v.round()))
    } else {
        format!("{v:.1} {}", UNITS[unit])
    }
}

/// Refuses a scene that cannot fit, before anything is built: more particles than
/// `max_particles` when given (the override), else more memory than the machine has available
/// (or [`FALLBACK_MAX_PARTICLES`] where that cannot be read), and never more than the 32-bit
/// index range. The error names `plate.spacing_mm`, the key most likely to change, with the
/// estimate and the available memory.
pub fn check_resources(
    scene: &ValidatedScene,
    max_particles: Option<u64>,
) -> Result<ResourceEstimate, FswError> {
    let e = estimate(scene);
    let spacing_mm = scene.plate.spacing * 1e3;
    let needs = format!(
        "the scene needs about {} particles and {} of memory",
        short(e.particles.round()),
        human_bytes(e.bytes)
    );
    let refuse = |why: String| Err(FswError::key("plate.spacing_mm", spacing_mm, why));
    if e.particles > HARD_MAX_PARTICLES as f64 {
        return refuse(format!(
            "{needs}, beyond the {} particles the neighbour lists can index: use a coarser spacing or a smaller plate",
            short(HARD_MAX_PARTICLES as f64)
        ));
    }
    let override_hint = format!(
        "use a coarser spacing or a smaller plate, or pass --max-particles {} to run it anyway",
        e.particles.ceil()
    );
    match (max_particles, e.available) {
        (Some(max), _) => {
            if e.particles > max as f64 {
                return refuse(format!(
                    "{needs}, more than --max-particles {max}: use a coarser spacing or a smaller plate, or raise --max-particles"
                ));
            }
        }
        (None, Some(avail)) => {
            if e.bytes > avail as f64 {
                return refuse(format!(
                    "{needs}, but this machine has {} available: {override_hint}",
                    human_bytes(avail as f64)
                ));
            }
        }
        (None, None) => {
            if e.particles > FALLBACK_MAX_PARTICLES as f64 {
                return refuse(format!(
                    "{needs}, more than the {} particles allowed where the available memory cannot be read: {override_hint}",
                    short(FALLBACK_MAX_PARTICLES as f64)
                ));
            }
        }
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SceneConfig;
    use crate::scene::{build_plan_view, build_scene};
    use crate::tool::ToolShape;

    fn scene(text: &str) -> ValidatedScene {
        SceneConfig::parse(text, "s")
            .unwrap()
            .validate("s")
            .unwrap()
    }

    #[test]
    fn the_estimate_matches_the_built_scenes() {
        let quick = scene(include_str!("../../../scenes/quick.toml"));
        let built = build_scene(
            &quick.plate,
            &quick.tool,
            &quick.motion,
            quick.tool.shoulder.radius() + quick.plate.thickness,
        )
        .unwrap()
        .positions
        .len() as f64;
        let est = estimate(&quick).particles;
        assert!((est / built - 1.0).abs() < 0.03, "{est} vs {built}");
        let plan = scene(include_str!("../../../scenes/plan_view.toml"));
        let r = plan.tool.probe.radius_at(0.0);
        let mut motion = plan.motion;
        motion.start.z = 0.0;
        let built = build_plan_view(&plan.plate, r, &motion, r)
            .unwrap()
            .positions
            .len() as f64;
        let est = estimate(&plan).particles;
        assert!((est / built - 1.0).abs() < 0.03, "{est} vs {built}");
    }

    #[test]
    fn huge_scenes_are_refused_naming_the_spacing() {
        let text = include_str!("../../../scenes/model1_cylindrical.toml")
            .replace("spacing_mm = 0.5", "spacing_mm = 0.01")
            .replace("dt_s = 1.0e-4", "dt_s = 1.0e-6")
            + "\n[physics]\nheat = false\n";
        let s = scene(&text);
        let e = check_resources(&s, None).unwrap_err().to_string();
        assert!(
            e.contains("plate.spacing_mm") && e.contains("particles"),
            "{e}"
        );
        assert!(check_resources(&s, Some(1000)).is_err());
        let fine = scene(include_str!("../../../scenes/quick.toml"));
        assert!(check_resources(&fine, Some(30_000)).is_ok());
        let e = check_resources(&fine, Some(1000)).unwrap_err().to_string();
        assert!(e.contains("--max-particles 1000"), "{e}");
        assert_eq!(human_bytes(1536.0), "1.5 KiB");
    }
}
