//! Every bad input is a clear error: a table of bad scene files and command lines, each
//! refused by `mps-fsw` with exit code 2, a message naming the scene key (or the flag) to
//! change, no panic, and no file written. Run with `-- --nocapture` to read the messages.

use std::path::{Path, PathBuf};
use std::process::Command;

const MODEL1: &str = include_str!("../../scenes/model1_cylindrical.toml");
const PLAN: &str = include_str!("../../scenes/plan_view.toml");

/// A scratch directory of this test process.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mps-fsw-bad-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `text` with the first `from` replaced by `to` (which must be there).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "the scene has no `{from}`");
    text.replacen(from, to, 1)
}

/// `text` with a `[physics]` table holding `line`.
fn physics(text: &str, line: &str) -> String {
    format!("{text}\n[physics]\n{line}\n")
}

/// Runs the binary in `cwd`; returns the exit code (-1 for a signal) and stderr.
fn cli(cwd: &Path, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_mps-fsw"))
        .current_dir(cwd)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Every file below `dir` (relative names).
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

/// A bad scene file: its text and the key the message must name.
struct BadScene {
    text: String,
    key: &'static str,
}

fn bad_scenes() -> Vec<BadScene> {
    let m = MODEL1;
    let p = PLAN;
    let s = |text: String, key: &'static str| BadScene { text, key };
    vec![
        // Values that once panicked or exhausted memory.
        s(edit(m, "dt_s = 1.0e-4", "dt_s = 1e-300"), "time.end_s"),
        s(
            edit(
                &edit(m, "end_s = 0.82", "end_s = 1e308"),
                "traverse_mm_per_min = 500.0",
                "traverse_mm_per_min = 0.0",
            ),
            "time.end_s",
        ),
        s(
            edit(m, "length_mm = 40.0", "length_mm = 1e308"),
            "plate.length_mm",
        ),
        s(
            edit(m, "width_mm = 30.0", "width_mm = 1e308"),
            "plate.width_mm",
        ),
        s(
            edit(
                &edit(m, "spacing_mm = 0.5", "spacing_mm = 0.001"),
                "dt_s = 1.0e-4",
                "dt_s = 5e-7",
            ) + "\n[physics]\nheat = false\n",
            "plate.spacing_mm",
        ),
        s(
            edit(
                &edit(p, "spacing_mm = 0.25", "spacing_mm = 0.0001"),
                "dt_s = 1.0e-4",
                "dt_s = 1e-7",
            ) + "\n[physics]\nheat = false\n",
            "plate.spacing_mm",
        ),
        s(
            edit(
                &edit(m, "spacing_mm = 0.5", "spacing_mm = 0.05"),
                "dt_s = 1.0e-4",
                "dt_s = 1e-6",
            ) + "\n[physics]\nheat_scheme = \"backward_euler\"\n",
            "plate.spacing_mm",
        ),
        s(edit(m, "dt_s = 1.0e-4", "dt_s = 1e-12"), "time.end_s"),
        // Accepted silently before.
        s(edit(m, "end_s = 0.82", "end_s = 0.5e-4"), "time.end_s"),
        s(
            edit(m, "edge_layers = 3", "edge_layers = 0"),
            "plate.edge_layers",
        ),
        s(
            edit(m, "edge_layers = 3", "edge_layers = 1"),
            "plate.edge_layers",
        ),
        s(
            edit(m, "thread_pitch_mm = 0.7", "thread_pitch_mm = 1000.0"),
            "time.dt_s",
        ),
        s(
            edit(m, "shoulder_height_mm = 2.0", "shoulder_height_mm = 1e308"),
            "tool.shoulder_height_mm",
        ),
        s(physics(m, "ambient_k = 1.0"), "physics.ambient_k"),
        s(physics(m, "ambient_k = 1e6"), "physics.ambient_k"),
        s(physics(m, "ambient_k = 1e308"), "physics.ambient_k"),
        s(physics(m, "ambient_k = -20.0"), "physics.ambient_k"),
        // Messages naming internal quantities before.
        s(
            edit(
                m,
                "shoulder_diameter_mm = 12.0",
                "shoulder_diameter_mm = -1.0",
            ),
            "tool.shoulder_diameter_mm",
        ),
        s(
            edit(m, "rotation_rpm = 500.0", "rotation_rpm = -inf"),
            "tool.rotation_rpm",
        ),
        s(
            edit(m, "probe_diameter_mm = 4.0", "probe_diameter_mm = nan"),
            "tool.probe_diameter_mm",
        ),
        s(
            physics(
                m,
                "pressure_source = { kind = \"mixed\", relaxation = 1e308 }",
            ),
            "physics.pressure_source.relaxation",
        ),
        s(physics(m, "gravity_m_s2 = 1e308"), "physics.gravity_m_s2"),
        s(
            physics(m, "compressibility_1_pa = 1e308"),
            "physics.compressibility_1_pa",
        ),
        s(physics(m, "air_h_w_m2k = 1e12"), "physics.air_h_w_m2k"),
        s(
            physics(m, "backing_h_w_m2k = -5.0"),
            "physics.backing_h_w_m2k",
        ),
        s(edit(p, "dt_s = 1.0e-4", "dt_s = 4.4e-4"), "time.dt_s"),
        // Geometry.
        s(
            edit(
                m,
                "shoulder_diameter_mm = 12.0",
                "shoulder_diameter_mm = 40.0",
            ),
            "tool.shoulder_diameter_mm",
        ),
        s(
            edit(m, "probe_length_mm = 4.0", "probe_length_mm = 5.9"),
            "tool.probe_length_mm",
        ),
        s(
            edit(m, "probe_diameter_mm = 4.0", "probe_diameter_mm = 14.0"),
            "tool.probe_diameter_mm",
        ),
        s(
            edit(
                m,
                "probe_tip_diameter_mm = 4.0",
                "probe_tip_diameter_mm = 3.0",
            ),
            "tool.probe_tip_diameter_mm",
        ),
        s(
            edit(
                &edit(m, "probe = \"cylindrical\"", "probe = \"conical\""),
                "probe_tip_diameter_mm = 4.0",
                "probe_tip_diameter_mm = 5.0",
            ),
            "tool.probe_tip_diameter_mm",
        ),
        s(
            edit(m, "spacing_mm = 0.5", "spacing_mm = -0.5"),
            "plate.spacing_mm",
        ),
        s(
            edit(m, "thickness_mm = 6.0", "thickness_mm = 0.0"),
            "plate.thickness_mm",
        ),
        s(
            edit(m, "tilt_deg = 3.0", "tilt_deg = 45.0"),
            "tool.tilt_deg",
        ),
        s(edit(p, "tilt_deg = 0.0", "tilt_deg = 2.0"), "tool.tilt_deg"),
        s(
            edit(
                m,
                "traverse_mm_per_min = 500.0",
                "traverse_mm_per_min = -1.0",
            ),
            "tool.traverse_mm_per_min",
        ),
        s(
            edit(m, "end_s = 0.82", "end_s = 100.0"),
            "tool.shoulder_diameter_mm",
        ),
        // Time and numerics.
        s(edit(m, "dt_s = 1.0e-4", "dt_s = 1.0e-3"), "time.dt_s"),
        s(
            edit(m, "output_every = 100", "output_every = 0"),
            "time.output_every",
        ),
        s(
            edit(
                &edit(m, "output_every = 100", "output_every = 1"),
                "dt_s = 1.0e-4",
                "dt_s = 1.0e-6",
            ),
            "time.output_every",
        ),
        s(physics(m, "re_over_l0 = 10.0"), "physics.re_over_l0"),
        s(
            physics(m, "viscous_tolerance = 0.0"),
            "physics.viscous_tolerance",
        ),
        s(
            physics(m, "pressure_tolerance = nan"),
            "physics.pressure_tolerance",
        ),
        // Parse errors.
        s(
            edit(m, "spacing_mm = 0.5", "spacing_mm = 0.5\nspacingg = 1.0"),
            "spacingg",
        ),
        s(edit(m, "edge_layers = 3\n", ""), "edge_layers"),
        s(
            edit(m, "edge_layers = 3", "edge_layers = -3"),
            "edge_layers",
        ),
        s(
            edit(m, "rotation_rpm = 500.0", "rotation_rpm = \"fast\""),
            "rotation_rpm",
        ),
        s(physics(m, "heat_scheme = \"leapfrog\""), "heat_scheme"),
        s(physics(m, "heat_source = 1.0"), "heat_source"),
    ]
}

#[test]
fn bad_scene_files_are_refused_naming_the_key() {
    let dir = scratch("scenes");
    let cases = bad_scenes();
    for (k, case) in cases.iter().enumerate() {
        let scene = dir.join(format!("bad{k}.toml"));
        std::fs::write(&scene, &case.text).unwrap();
        let out = dir.join(format!("out{k}"));
        let (code, err) = cli(
            &dir,
            &[
                "run",
                scene.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        );
        println!("[{k}] {}", err.trim_end());
        assert_eq!(code, 2, "case {k} ({}): {err}", case.key);
        assert!(
            err.contains(case.key),
            "case {k}: no `{}` in: {err}",
            case.key
        );
        assert!(!err.contains("panicked"), "case {k}: {err}");
        assert!(!out.exists(), "case {k}: a refused scene created {out:?}");
        // Values print short: no 309-digit integers.
        assert!(
            !err.contains("00000000000000000000"),
            "case {k}: long number in {err}"
        );
    }
    // Only the scene files themselves are there.
    assert_eq!(files(&dir).len(), cases.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_command_lines_are_refused_naming_the_flag() {
    let dir = scratch("cli");
    let scene = dir.join("quick.toml");
    std::fs::write(&scene, include_str!("../../scenes/quick.toml")).unwrap();
    let big = dir.join("big.toml");
    std::fs::write(&big, " ".repeat(2 << 20)).unwrap();
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, [0xff_u8, 0xfe, 0x00, 0x41]).unwrap();
    let file_out = dir.join("a_file");
    std::fs::write(&file_out, "x").unwrap();
    let s = scene.to_str().unwrap();
    let mut cases: Vec<(Vec<&str>, &str)> = vec![
        (vec![], "usage"),
        (vec!["simulate"], "run"),
        (vec!["run"], "scene file"),
        (
            vec!["run", s, "--threads", "1", "--threads", "2"],
            "--threads",
        ),
        (vec!["run", s, "--threads", "0"], "--threads"),
        (vec!["run", s, "--threads", "many"], "--threads"),
        (vec!["run", s, "--out", ""], "--out"),
        (vec!["run", s, "--out"], "--out"),
        (vec!["run", s, "--out", "a", "--out", "b"], "--out"),
        (
            vec!["run", s, "--checkpoint-every", "-1"],
            "--checkpoint-every",
        ),
        (vec!["run", s, "--max-particles", "0"], "--max-particles"),
        (vec!["run", s, "--max-particles", "100"], "--max-particles"),
        (vec!["run", s, "--speed", "3"], "--speed"),
        (vec!["run", s, "other.toml"], "other.toml"),
        (vec!["run", "no/such/scene.toml"], "no/such/scene.toml"),
        (vec!["run", dir.to_str().unwrap()], "directory"),
        (vec!["run", big.to_str().unwrap()], "larger than"),
        (vec!["run", binary.to_str().unwrap()], "UTF-8"),
        (
            vec!["run", s, "--out", file_out.to_str().unwrap()],
            "not a directory",
        ),
        (vec!["resume"], "directory"),
        (vec!["resume", "no/such/run"], "no/such/run"),
        (vec!["resume", dir.to_str().unwrap()], "checkpoint"),
        (vec!["resume", dir.to_str().unwrap(), "--out", "x"], "--out"),
    ];
    if Path::new("/dev/zero").exists() {
        // An endless stream is not read until memory runs out.
        cases.push((vec!["run", "/dev/zero"], "larger than"));
    }
    for (k, (args, needle)) in cases.iter().enumerate() {
        let before = files(&dir);
        let (code, err) = cli(&dir, args);
        println!("[{k}] {args:?}: {}", err.lines().next().unwrap_or(""));
        assert_eq!(code, 2, "case {k} {args:?}: {err}");
        assert!(
            err.contains(needle),
            "case {k} {args:?}: no `{needle}` in: {err}"
        );
        assert!(!err.contains("panicked"), "case {k}: {err}");
        assert_eq!(files(&dir), before, "case {k} {args:?} wrote a file");
    }
    // Help is not an error.
    let (code, _) = cli(&dir, &["--help"]);
    assert_eq!(code, 0);
    let _ = std::fs::remove_dir_all(&dir);
}
