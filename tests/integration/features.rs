//! What FSW users ask of the simulator (issue 11), at reduced size so that each test takes
//! seconds:
//!
//! - every new scene section runs and each bad key is refused with its name;
//! - AA6061 transmits a higher torque than A1100 (a stronger alloy) and the summary names it;
//! - temperature-dependent thermal properties follow the temperature;
//! - a plunge reaches its depth at the time its speed implies, displaces the workpiece (no
//!   particle deeper than half a spacing inside the tool at any step) and keeps every particle;
//! - full slip transmits no torque from the probe's lateral face; zero slip is the sticking run;
//! - a probe on a particle reads that particle's temperature, one in a uniform field reads it;
//! - the heat split closes;
//! - a sweep of three points writes the combined table.

use crate::common::{tiny_plan, tiny_volume, validated};
use mps_fsw::fsw_case::output::read_frame;
use mps_fsw::fsw_case::sweep::{build_sweep, run_sweep};
use mps_fsw::fsw_case::*;
use mps_fsw::materials::ThermalProperties;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mps-fsw-feat-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn err(text: &str) -> String {
    match SceneConfig::parse(text, "s.toml").and_then(|c| c.validate("s.toml")) {
        Ok(_) => panic!("accepted a bad scene:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// The CSV of `dir/file` without its last column when `drop_last` (wall-clock timing).
fn csv(dir: &Path, file: &str, drop_last: bool) -> String {
    std::fs::read_to_string(dir.join(file))
        .unwrap()
        .lines()
        .map(|l| {
            if drop_last {
                l.rsplit_once(',').map_or(l, |(a, _)| a).to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The values of column `name` of a CSV file.
fn column(dir: &Path, file: &str, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join(file)).unwrap();
    let mut lines = text.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

fn run(text: &str, dir: &Path) -> RunSummary {
    run_scene(&validated(text), dir, &mut |_| {}).unwrap()
}

#[test]
fn new_scene_sections_run_and_each_bad_key_is_named() {
    let t = Instant::now();
    let all = tiny_plan(10)
        + "\n[material]\npreset = \"AA7075\"\nheat_fraction = 0.85\n\n[tool_material]\npreset = \"H13\"\n\n[contact]\nmodel = \"slip\"\nslip_ratio = 0.2\n\n[process]\ndwell_s = 0.0005\n";
    let dir = scratch("sections");
    let s = run(&all, &dir);
    assert_eq!(s.steps, 10);
    assert_eq!(s.material, "AA7075");
    assert!(s.contact.starts_with("slip ratio 0.2"), "{}", s.contact);
    assert!(s.process.contains("dwell"), "{}", s.process);
    let _ = std::fs::remove_dir_all(&dir);
    let plan = tiny_plan(10);
    let vol = tiny_volume(10);
    let cases: Vec<(String, &str)> = vec![
        (
            format!("{plan}\n[material]\npreset = \"AA9999\"\n"),
            "preset",
        ),
        (
            format!("{plan}\n[material]\npreset = \"A1100\"\nn = 0.0\n"),
            "material.n",
        ),
        (
            format!("{plan}\n[material]\nalpha_per_mpa = 0.05\n"),
            "material.ln_a",
        ),
        (format!("{plan}\n[material]\nhardness = 3\n"), "hardness"),
        (
            format!("{plan}\n[tool_material]\ndensity_kg_m3 = -1.0\n"),
            "tool_material.density_kg_m3",
        ),
        (
            format!("{plan}\n[contact]\nmodel = \"slip\"\nslip_ratio = 2.0\n"),
            "contact.slip_ratio",
        ),
        (
            format!("{plan}\n[contact]\nmodel = \"coulomb\"\n"),
            "contact.friction_coefficient",
        ),
        (format!("{plan}\n[contact]\nmodel = \"glue\"\n"), "model"),
        (
            format!("{plan}\n[process]\ndwell_s = -1.0\n"),
            "process.dwell_s",
        ),
        (
            format!("{plan}\n[process]\nplunge_speed_mm_per_min = 60.0\n"),
            "process.plunge_speed_mm_per_min",
        ),
        (
            format!("{vol}\n[process]\nplunge_speed_mm_per_min = 0.0\n"),
            "process.plunge_speed_mm_per_min",
        ),
        (
            format!(
                "{vol}\n[process]\nplunge_speed_mm_per_min = 600.0\nplunge_start_gap_mm = -3.0\n"
            ),
            "process.plunge_start_gap_mm",
        ),
        (
            format!("{vol}\n[process]\nplunge_depth_mm = 1.0\n"),
            "process.plunge_depth_mm",
        ),
        (
            format!("{vol}\n[process]\nplunge_speed_mm_per_min = 1e6\n"),
            "dt_s",
        ),
        (
            format!("{vol}\n[process]\nplunge_rate = 1.0\n"),
            "plunge_rate",
        ),
        (vol.replace("y_mm = 7.5", "y_mm = 30.0"), "probe[1].y_mm"),
        (
            vol.replace("name = \"RS\"", "name = \"AS\""),
            "probe[1].name",
        ),
        (vol.replace("z_mm = 2.0\n\n", "\n"), "probe[0].z_mm"),
        (
            vol.replace("output_every = 10", "output_every = 10\nprobe_every = 0"),
            "time.probe_every",
        ),
    ];
    for (text, key) in &cases {
        let e = err(text);
        assert!(e.contains(key), "{key}: {e}");
    }
    eprintln!(
        "scene sections: {} refusals, {:.1} s",
        cases.len(),
        t.elapsed().as_secs_f64()
    );
}

#[test]
fn aa6061_transmits_a_higher_torque_than_a1100_and_the_summary_names_it() {
    let t = Instant::now();
    let base = tiny_volume(20);
    let (a, b) = (scratch("a1100"), scratch("aa6061"));
    let soft = run(&base, &a);
    let hard = run(&format!("{base}\n[material]\npreset = \"AA6061\"\n"), &b);
    eprintln!(
        "tiny volume, 20 steps: mean torque A1100 {:.4} N m, AA6061 {:.4} N m (ratio {:.3}); omega M {:.1} / {:.1} W ({:.1} s)",
        soft.mean_torque,
        hard.mean_torque,
        hard.mean_torque / soft.mean_torque,
        soft.mean_power,
        hard.mean_power,
        t.elapsed().as_secs_f64()
    );
    // Sellars-Tegart at 293 K and 10 1/s: 183 MPa (A1100), 282 MPa (AA6061).
    assert!(hard.mean_torque > 1.1 * soft.mean_torque);
    let text = std::fs::read_to_string(b.join("summary.txt")).unwrap();
    assert!(text.contains("material              AA6061"), "{text}");
    assert!(text.contains("temperature-dependent"), "{text}");
    let text = std::fs::read_to_string(a.join("summary.txt")).unwrap();
    assert!(text.contains("material              A1100"), "{text}");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn temperature_dependent_properties_follow_the_temperature() {
    let scene = validated(&format!(
        "{}\n[material]\npreset = \"AA6061\"\n",
        tiny_plan(2)
    ));
    let mut sim = plan_view_simulation(&scene).unwrap();
    let law = &scene.materials.workpiece_thermal;
    assert!(law.is_temperature_dependent());
    for (i, t) in sim.temperature_mut().iter_mut().enumerate() {
        *t = 400.0 + (i % 7) as f64 * 50.0;
    }
    let before = sim.temperature().to_vec();
    sim.step().unwrap();
    let c = sim.heat_capacity();
    for i in (0..c.len()).filter(|&i| !sim.is_tool(i)) {
        // C_i = rho(T_i^n) c_p(T_i^n) of the AA6061 table, exactly
        assert_eq!(
            c[i],
            law.volumetric_heat_capacity(before[i]),
            "particle {i}"
        );
    }
    // 400 K and 700 K differ by 10.7 % in rho c_p: 2678 x 993.7 against 2600 x 1133 J/(m^3 K)
    let ratio = law.volumetric_heat_capacity(700.0) / law.volumetric_heat_capacity(400.0);
    assert!((ratio - 1.107).abs() < 0.002, "{ratio}");
}

#[test]
fn a_plunge_reaches_its_depth_on_time_and_displaces_without_deleting() {
    let t = Instant::now();
    // The probe tip starts 0.5 mm above the plate and plunges 2 mm (1.5 mm probe + 0.5 mm gap)
    // at 0.05 m/s: the shoulder face reaches the top at t_p = 0.04 s, step 400.
    let text = tiny_volume(430).replace("tilt_deg = 3.0", "tilt_deg = 0.0")
        + "\n[process]\nplunge_speed_mm_per_min = 3000.0\nplunge_start_gap_mm = 0.5\ndwell_s = 0.002\n";
    let scene = validated(&text);
    let mut sim = volume_simulation(&scene).unwrap();
    let l0 = scene.plate.spacing;
    let count = |v: f64| (v / l0).round() as usize;
    let lattice =
        count(scene.plate.length) * count(scene.plate.width) * count(scene.plate.thickness);
    let plate = |sim: &FswSimulation<3>| {
        sim.roles()
            .iter()
            .filter(|r| matches!(r, ParticleRole::Workpiece | ParticleRole::Edge))
            .count()
    };
    // The tool starts above the plate: the whole plate lattice is there, none replaced.
    assert_eq!(plate(&sim), lattice);
    let n = sim.particles().len();
    let tool_z = |sim: &FswSimulation<3>| {
        (0..sim.particles().len())
            .filter(|&i| sim.is_tool(i))
            .map(|i| sim.particles().position[i].z)
            .fold(f64::MAX, f64::min)
    };
    let z0 = tool_z(&sim);
    let top = scene.plate.thickness;
    assert!(z0 > top, "the probe tip starts above the plate: {z0}");
    let t_p = scene.motion.schedule.plunge_end();
    assert!((t_p - 0.04).abs() < 1e-15, "{t_p}");
    // Inside the tool: deeper than half a spacing (the tool's particles stand for its surface
    // to l0 / 2), i.e. the point and its six neighbours at l0 / 2 all inside the tool.
    let inside = |sim: &FswSimulation<3>| {
        let m = sim.motion();
        let in_tool = |p: &nalgebra::Vector3<f64>| {
            scene.tool.shoulder.contains(p) || scene.tool.probe.contains(p)
        };
        let (mut deep, mut shallow) = (0, 0);
        for i in (0..sim.particles().len()).filter(|&i| sim.roles()[i] == ParticleRole::Workpiece) {
            let local = m.to_tool(&sim.particles().position[i], sim.time());
            if !in_tool(&local) {
                continue;
            }
            let all = (0..3).all(|k| {
                let mut e = nalgebra::Vector3::zeros();
                e[k] = 0.5 * l0;
                in_tool(&(local + e)) && in_tool(&(local - e))
            });
            if all {
                deep += 1;
            } else {
                shallow += 1;
            }
        }
        (deep, shallow)
    };
    let (mut max_inside, mut max_shallow) = (0, 0);
    for step in 1..=430u64 {
        sim.step().unwrap();
        let (deep, shallow) = inside(&sim);
        max_inside = max_inside.max(deep);
        max_shallow = max_shallow.max(shallow);
        if step == 399 {
            assert_eq!(sim.motion().phase(sim.time()), Phase::Plunge);
        }
        if step == 400 {
            assert_eq!(sim.motion().phase(sim.time()), Phase::Dwell);
            let dz = z0 - tool_z(&sim);
            assert!(
                (dz - 2e-3).abs() < 1e-12,
                "the tool descended {dz} m by t_p"
            );
            assert_eq!(sim.motion().origin(sim.time()).z, scene.motion.start.z);
        }
    }
    assert_eq!(sim.motion().phase(sim.time()), Phase::Weld);
    // Still descended by exactly 2 mm, and nothing lost: same particles, all finite, the
    // whole plate lattice still there.
    assert!((z0 - tool_z(&sim) - 2e-3).abs() < 1e-12);
    assert_eq!(sim.particles().len(), n);
    assert_eq!(plate(&sim), lattice);
    assert!(sim.find_non_finite().is_none());
    let p = sim.particles();
    let risen = (0..n)
        .filter(|&i| sim.roles()[i] == ParticleRole::Workpiece && p.position[i].z > top)
        .count();
    eprintln!(
        "plunge: {} workpiece particles above the original top (flash), at most {max_inside} deeper than l0/2 inside the tool and {max_shallow} within l0/2 of its surface at any step, {} at the end, peak {:.1} K ({:.1} s)",
        risen,
        inside(&sim).0 + inside(&sim).1,
        sim.temperature().iter().copied().fold(0.0, f64::max),
        t.elapsed().as_secs_f64()
    );
    assert_eq!(max_inside, 0, "workpiece particles inside the tool");
}

#[test]
fn full_slip_transmits_no_lateral_torque_and_zero_slip_is_the_sticking_run() {
    let t = Instant::now();
    let base = tiny_plan(30);
    let dirs = [
        scratch("stick"),
        scratch("slip0"),
        scratch("slip1"),
        scratch("coulomb"),
    ];
    let stick = run(&base, &dirs[0]);
    let slip0 = run(
        &format!("{base}\n[contact]\nmodel = \"slip\"\nslip_ratio = 0.0\n"),
        &dirs[1],
    );
    let slip1 = run(
        &format!("{base}\n[contact]\nmodel = \"slip\"\nslip_ratio = 1.0\n"),
        &dirs[2],
    );
    let coulomb = run(
        &format!("{base}\n[contact]\nmodel = \"coulomb\"\nfriction_coefficient = 0.3\n"),
        &dirs[3],
    );
    eprintln!(
        "plan view, 30 steps: mean torque stick {:.5e}, slip 0 {:.5e}, slip 1 {:.5e}, Coulomb 0.3 {:.5e} N m/m; friction heat (slip 1) {:.3e} W/m ({:.1} s)",
        stick.mean_torque,
        slip0.mean_torque,
        slip1.mean_torque,
        coulomb.mean_torque,
        slip1.mean_friction_heat,
        t.elapsed().as_secs_f64()
    );
    // zero slip is bitwise the sticking run (series and probes; the timing column aside)
    assert_eq!(
        csv(&dirs[0], "series.csv", true),
        csv(&dirs[1], "series.csv", true)
    );
    assert_eq!(
        csv(&dirs[0], "probes.csv", false),
        csv(&dirs[1], "probes.csv", false)
    );
    // full slip: the probe's lateral face transmits (almost) no torque
    let ratio = (slip1.mean_torque / stick.mean_torque).abs();
    assert!(ratio < 1e-3, "full slip keeps {ratio} of the torque");
    // full slip: no torque, so no spindle power to turn into friction heat
    assert!(slip1.mean_friction_heat.abs() < 0.02 * stick.mean_power);
    // Coulomb: between the two
    assert!(coulomb.mean_torque < stick.mean_torque && coulomb.mean_torque > slip1.mean_torque);
    for d in &dirs {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn probes_read_the_particle_they_sit_on_and_a_uniform_field() {
    // One probe exactly on the corner particle of the rigid edge (the cell-centred lattice
    // puts it at (l0/2, l0/2) = (0.25, 0.25) mm), one between particles.
    let text = tiny_plan(20)
        + "\n[[probe]]\nname = \"on_edge\"\nx_mm = 0.25\ny_mm = 0.25\n\n[[probe]]\nname = \"between\"\nx_mm = 3.1\ny_mm = 2.9\n";
    let dir = scratch("probes");
    run(&text, &dir);
    let last = format!("frame_{:06}.vtu", 20);
    let frame = read_frame(&dir.join(&last)).unwrap();
    let pos = frame.vectors("Points").unwrap();
    let (_, temp) = frame.array("temperature_K").unwrap();
    let k = pos
        .iter()
        .position(|p| (p.x - 0.25e-3).abs() < 1e-12 && (p.y - 0.25e-3).abs() < 1e-12)
        .expect("the corner particle");
    let reading = *column(&dir, "probes.csv", "on_edge_K").last().unwrap();
    assert_eq!(
        reading, temp[k],
        "the probe on a particle reads its temperature"
    );
    let _ = std::fs::remove_dir_all(&dir);
    // Heat off: a uniform 293 K field, read as such by every probe at every sample.
    let dir = scratch("uniform");
    run(&format!("{text}\n[physics]\nheat = false\n"), &dir);
    for name in ["AS_K", "RS_K", "on_edge_K", "between_K"] {
        for v in column(&dir, "probes.csv", name) {
            assert!((v - 293.0).abs() < 1e-10, "{name}: {v}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_heat_split_closes_and_names_the_backing_plate() {
    let text = tiny_volume(20).replace(
        "output_every = 10",
        "output_every = 10\n\n[physics]\nbacking_h_w_m2k = 5000.0\n",
    );
    let scene = validated(&text);
    let mut sim = volume_simulation(&scene).unwrap();
    for t in sim.temperature_mut() {
        *t = 350.0; // a warm plate: the backing plate and the air take heat from the start
    }
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let h = sim.heat_split();
    let s = h.shares();
    eprintln!("heat split after 20 steps: {h:?}, shares {s:?}");
    // generated = stored + lost: to the rounding of the explicit heat step. The plate was
    // preheated, so its stored share is negative where the losses exceed the generation.
    let sum: f64 = s.iter().sum();
    assert!((sum - 1.0).abs() < 1e-9, "shares sum to {sum}");
    assert!(h.backing > 0.0 && h.air > 0.0 && h.generated > 0.0);
}

#[test]
fn a_sweep_of_three_points_writes_the_combined_table() {
    let t = Instant::now();
    let text = tiny_plan(10);
    let values: Vec<String> = ["300", "500", "700"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let sweep = build_sweep(&text, "tiny", "tool.rotation_rpm", &values, None).unwrap();
    let dir = scratch("sweep");
    let summary = run_sweep(&sweep, &dir, &RunOptions::default(), &mut |_, _| {}).unwrap();
    assert_eq!(summary.points.len(), 3);
    let table = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert_eq!(table.lines().count(), 4, "{table}");
    assert!(
        table.starts_with("tool.rotation_rpm,finished,mean_torque_N_m"),
        "{table}"
    );
    for v in ["300", "500", "700"] {
        let d = dir.join(format!("rotation_rpm_{v}"));
        let s = std::fs::read_to_string(d.join("summary.txt")).unwrap();
        assert!(s.starts_with("status                finished"), "{s}");
        let scene = std::fs::read_to_string(d.join("scene.toml")).unwrap();
        assert!(scene.contains(&format!("rotation_rpm = {v}.0")), "{scene}");
    }
    assert!(std::fs::metadata(dir.join("sweep.png")).unwrap().len() > 0);
    let report = std::fs::read_to_string(dir.join("sweep.txt")).unwrap();
    assert!(report.contains("omega M ~ tool.rotation_rpm^"), "{report}");
    let power: Vec<f64> = column(&dir, "sweep.csv", "mean_power_W");
    assert!(power[0] < power[1] && power[1] < power[2], "{power:?}");
    eprintln!("sweep:\n{report}({:.1} s)", t.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
    // The CLI refuses a point the scene refuses, naming the key, before any run.
    let out = scratch("sweep-cli");
    let o = Command::new(env!("CARGO_BIN_EXE_mps-fsw"))
        .args([
            "sweep",
            "scenes/quick.toml",
            "--set",
            "tool.rotation_rpm=500,50000",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("tool.rotation_rpm = 50000") && e.contains("time.dt_s"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn every_scene_file_validates() {
    let mut seen = 0;
    for dir in ["scenes", "scenes/studies"] {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let text = std::fs::read_to_string(&path).unwrap();
                let name = path.display().to_string();
                let scene = SceneConfig::parse(&text, &name)
                    .and_then(|c| c.validate(&name))
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
                if name.ends_with("plunge_dwell_weld.toml") {
                    let s = scene.motion.schedule;
                    assert!(s.has_plunge() && s.dwell > 0.0 && scene.end > s.weld_start());
                }
                seen += 1;
            }
        }
    }
    assert!(seen >= 9, "{seen} scene files");
}

/// `DiagnosticProbe::near_axis` on the plan view's initial lattice: no void within two probe
/// radii, about `pi (4 R^2 - R^2) / l0^2` workpiece cells there, and a removed 1 mm square of
/// workpiece counted as voids and holes against the same cells.
#[test]
fn voids_near_the_axis_are_counted_against_the_workpiece_cells_there() {
    use mps_fsw::fsw_case::diagnostics::DiagnosticProbe;
    let scene = validated(crate::common::PLAN);
    let sim = plan_view_simulation(&scene).unwrap();
    let probe = DiagnosticProbe::<2>::for_scene(&scene).unwrap();
    let r = scene.tool.probe.radius_at(0.0);
    let (p, t, motion) = (sim.particles(), sim.time(), sim.motion());
    let wp: Vec<bool> = sim
        .roles()
        .iter()
        .map(|r| *r == ParticleRole::Workpiece)
        .collect();
    let c = probe.continuum(&p.position, &wp, motion, t);
    let full = probe.near_axis(&c, motion, t, 2.0 * r);
    assert_eq!((full.voids, full.holes), (0, 0));
    let l0 = scene.plate.spacing;
    let annulus = std::f64::consts::PI * 3.0 * r * r / (l0 * l0);
    assert!(
        (full.cells as f64 / annulus - 1.0).abs() < 0.1,
        "{} cells against {annulus:.0}",
        full.cells
    );
    // A 1 mm square of workpiece 1.5 R ahead of the axis taken out.
    let o = motion.origin(t);
    let inside = |i: usize| {
        let x = p.position[i];
        wp[i] && (x.x - (o.x + 1.5 * r)).abs() < 0.5e-3 && (x.y - o.y).abs() < 0.5e-3
    };
    let keep: Vec<usize> = (0..p.len()).filter(|&i| !inside(i)).collect();
    let removed = p.len() - keep.len();
    assert_eq!(removed, 16, "4 x 4 cells of 0.25 mm");
    let pos: Vec<_> = keep.iter().map(|&i| p.position[i]).collect();
    let wp2: Vec<bool> = keep.iter().map(|&i| wp[i]).collect();
    let near = probe.near_axis(&probe.continuum(&pos, &wp2, motion, t), motion, t, 2.0 * r);
    assert_eq!(near.cells, full.cells);
    assert_eq!(near.voids, removed);
    // Each empty cell's centre lies a whole l0 from the nearest particle left: all are holes.
    assert_eq!(near.holes, removed);
    assert!((near.void_share() - removed as f64 / full.cells as f64).abs() < 1e-12);
}
