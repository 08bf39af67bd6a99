//! The FSW run end to end at reduced size: the run driver writes every output, the coupled step
//! is independent of the thread count, and the CLI refuses bad input before any work starts.

use mps_fsw::fsw_case::*;
use std::path::PathBuf;
use std::process::Command;

use crate::common::tiny_plan;

const MODEL1: &str = include_str!("../../scenes/model1_cylindrical.toml");

/// The plan-view scene shrunk to a few hundred particles and 20 steps.
fn tiny_plan_view() -> String {
    tiny_plan(20)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mps-fsw-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn a_run_writes_every_output_atomically() {
    let scene = SceneConfig::parse(&tiny_plan_view(), "tiny")
        .unwrap()
        .validate("tiny")
        .unwrap();
    let out = scratch("outputs");
    let mut calls = 0;
    let summary = run_scene(&scene, &out, &mut |p| {
        calls += 1;
        assert_eq!(p.step, calls);
        assert!(p.eta_seconds() >= 0.0);
    })
    .unwrap();
    assert_eq!(calls, 20);
    assert_eq!(summary.steps, 20);
    assert!(summary.peak_temperature > 293.0, "{summary}");
    assert!(summary.mean_torque > 0.0, "{summary}");
    for f in [
        "particles.pvd",
        "frame_000000.vtu",
        "frame_000010.vtu",
        "frame_000020.vtu",
        "series.csv",
        "series.png",
        "temperature.png",
        "speed.png",
        "summary.txt",
        "probes.csv",
        "probes.png",
        "tracer_plan_000000.png",
        "tracer_plan_000020.png",
        "tracer_paths.png",
    ] {
        let meta = std::fs::metadata(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(meta.len() > 0, "{f} is empty");
    }
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "header + one row per output step");
    assert!(csv.starts_with("time_s,peak_temperature_K"));
    let probes = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    assert!(probes.starts_with("time_s,phase,AS_K,RS_K\n"), "{probes}");
    // a sample every output_every / 10 = 1 step, and one at t = 0
    assert_eq!(probes.lines().count(), 1 + 21);
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    for line in [
        "material              A1100",
        "contact               sticking",
        "heat split",
        "asymmetry",
        "probe peaks",
    ] {
        assert!(summary.contains(line), "{line}: {summary}");
    }
    // No temporary file is left behind.
    for entry in std::fs::read_dir(&out).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "left {name}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_coupled_step_does_not_depend_on_the_thread_count() {
    let scene = SceneConfig::parse(&tiny_plan_view(), "tiny")
        .unwrap()
        .validate("tiny")
        .unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut motion = scene.motion;
            motion.start.z = 0.0;
            let radius = scene.tool.probe.radius_at(0.0);
            let particles = build_plan_view(&scene.plate, radius, &motion, radius).unwrap();
            let mut sim = FswSimulation::<2>::new(
                particles,
                motion,
                Box::new(Disc { radius }),
                scene.plate.spacing,
                scene.dt,
                FswMaterials::paper(293.0),
                scene.physics,
            )
            .unwrap();
            let mut torque = Vec::new();
            for _ in 0..5 {
                torque.push(sim.step().unwrap().loads.torque);
            }
            (
                sim.particles().position.clone(),
                sim.temperature().to_vec(),
                torque,
            )
        })
    };
    assert_eq!(run(1), run(2));
}

fn cli(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mps-fsw"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_cli_names_the_bad_key_before_any_work_starts() {
    let dir = scratch("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = [
        ("spacing_mm = 0.5", "spacing_mm = -0.5", "spacing"),
        ("edge_layers = 3\n", "", "edge_layers"),
        ("dt_s = 1.0e-4", "dt_s = 1.0e-3", "dt_s"),
        (
            "shoulder_diameter_mm = 12.0",
            "shoulder_diameter_mm = 40.0",
            "shoulder",
        ),
        (
            "output_every = 100",
            "output_every = 100\nspeed = 3",
            "speed",
        ),
    ];
    for (from, to, key) in bad {
        let path = dir.join("bad.toml");
        std::fs::write(&path, MODEL1.replacen(from, to, 1)).unwrap();
        let out = dir.join("out");
        let (code, err) = cli(&[
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(key), "{key}: {err}");
        assert!(!out.exists(), "a refused scene must not create outputs");
    }
    let (code, err) = cli(&["run", "scenes/quick.toml", "--threads", "0"]);
    assert_eq!(code, 2);
    assert!(err.contains("--threads"), "{err}");
    let (code, err) = cli(&["simulate"]);
    assert_eq!(code, 2);
    assert!(err.contains("run"), "{err}");
    let (code, err) = cli(&["run", "no/such/scene.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such/scene.toml"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
