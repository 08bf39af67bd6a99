//! Reliability of a run (issue 10), at reduced size so that each test takes seconds:
//!
//! - a run stopped halfway and resumed is bitwise identical to an uninterrupted one (2-D and
//!   3-D; frames, PVD, CSV but its timing column, summary but its wall time);
//! - SIGKILL at several points leaves only complete, parseable files, and `resume` then
//!   finishes the run bitwise as if it had not been killed;
//! - Ctrl-C (SIGINT) exits with 130 after writing a checkpoint, the pictures and an
//!   "interrupted" summary; a second Ctrl-C exits at once;
//! - a directory holding another run is refused without `--overwrite` and replaced with it;
//! - a failing step leaves a failure summary and the state before it;
//! - a checkpoint of another scene, or a damaged one, is refused;
//! - a full disk is a clear error and leaves no partial file (where a small tmpfs can be
//!   mounted; skipped with a message otherwise).

use mps_fsw::fsw_case::checkpoint::{verify, Checkpoint, CHECKPOINT_FILE};
use mps_fsw::fsw_case::output::read_frame;
use mps_fsw::fsw_case::rundir::{frame_step, is_temporary};
use mps_fsw::fsw_case::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::common::{tiny_plan, tiny_volume, validated, QUICK};

/// A fresh scratch directory of this test process.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mps-fsw-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn frames(dir: &Path) -> Vec<String> {
    names(dir)
        .into_iter()
        .filter(|n| frame_step(n).is_some())
        .collect()
}

/// The CSV without its last column (`step_seconds`, wall-clock timing).
fn csv_without_timing(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("series.csv"))
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string() + "\n")
        .collect()
}

/// The summary without its wall time and output directory lines.
fn summary_without_timing(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("summary.txt"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("wall time") && !l.starts_with("outputs"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// Asserts that two run directories hold bitwise the same results.
fn assert_same_run(a: &Path, b: &Path) {
    assert_eq!(frames(a), frames(b), "frame lists differ");
    for f in frames(a) {
        let (x, y) = (
            std::fs::read(a.join(&f)).unwrap(),
            std::fs::read(b.join(&f)).unwrap(),
        );
        assert!(x == y, "{f} differs between {a:?} and {b:?}");
    }
    assert_eq!(
        std::fs::read(a.join("particles.pvd")).unwrap(),
        std::fs::read(b.join("particles.pvd")).unwrap()
    );
    assert_eq!(csv_without_timing(a), csv_without_timing(b));
    for f in names(a)
        .into_iter()
        .filter(|n| n.ends_with(".png") || n == "probes.csv")
    {
        assert!(
            std::fs::read(a.join(&f)).unwrap() == std::fs::read(b.join(&f)).unwrap(),
            "{f} differs between {a:?} and {b:?}"
        );
    }
    assert_eq!(summary_without_timing(a), summary_without_timing(b));
    for d in [a, b] {
        assert!(
            names(d).iter().all(|n| !is_temporary(n)),
            "temporary left in {d:?}"
        );
        assert!(
            !d.join(CHECKPOINT_FILE).exists(),
            "a finished run keeps no checkpoint"
        );
    }
}

/// Runs `scene` to the end in `dir`.
fn reference(scene: &ValidatedScene, dir: &Path) -> RunSummary {
    run_scene(scene, dir, &mut |_| {}).unwrap()
}

/// Runs `scene` in `dir`, asks it to stop after step `stop_at` (it stops at the next multiple
/// of `physics.preconditioner_steps`, where a period of shared solver set-ups closes), then
/// resumes it to the end.
fn stop_and_resume(scene: &ValidatedScene, dir: &Path, stop_at: u64) {
    let period = scene.physics.preconditioner_steps as u64;
    let stopped = stop_at.div_ceil(period) * period;
    let stop = Arc::new(AtomicBool::new(false));
    let options = RunOptions {
        stop: Some(Arc::clone(&stop)),
        checkpoint_every: Some(0),
        ..RunOptions::default()
    };
    let s = run_scene_with(scene, dir, &options, &mut |p| {
        if p.step == stop_at {
            stop.store(true, Ordering::SeqCst);
        }
    })
    .unwrap();
    assert_eq!(s.status, RunStatus::Interrupted);
    assert_eq!(s.steps, stopped);
    let text = std::fs::read_to_string(dir.join("summary.txt")).unwrap();
    assert!(
        text.starts_with("status                interrupted"),
        "{text}"
    );
    // Stopped before the second half, the means are said to be missing, not printed as NaN.
    assert!(!text.contains("NaN"), "{text}");
    assert!(dir.join(CHECKPOINT_FILE).exists());
    let mut first = None;
    let s = resume_run(dir, &RunOptions::default(), &mut |p| {
        first.get_or_insert(p.step);
        assert_eq!(p.resumed_from, stopped);
    })
    .unwrap();
    assert_eq!(
        first,
        Some(stopped + 1),
        "the resumed run starts after the checkpoint"
    );
    assert_eq!(s.status, RunStatus::Finished);
}

#[test]
fn a_stopped_and_resumed_run_is_bitwise_identical_to_an_uninterrupted_one() {
    let t = Instant::now();
    // The plan view also with the state of issue 11: a Coulomb contact (its state evolves),
    // temperature-dependent AA6061, a dwell before the weld, probes and tracers.
    let coulomb = tiny_plan(120)
        + "\n[contact]\nmodel = \"coulomb\"\nfriction_coefficient = 0.4\n\n[material]\npreset = \"AA6061\"\n\n[process]\ndwell_s = 0.004\n";
    for (name, text, steps, stop_at) in [
        ("plan", tiny_plan(120), 120, 55),
        ("plan-coulomb", coulomb, 120, 47),
        ("volume", tiny_volume(30), 30, 17),
    ] {
        let scene = validated(&text);
        let (a, b) = (
            scratch(&format!("{name}-ref")),
            scratch(&format!("{name}-res")),
        );
        let r = reference(&scene, &a);
        assert_eq!(r.steps, steps);
        stop_and_resume(&scene, &b, stop_at);
        assert_same_run(&a, &b);
        let _ = std::fs::remove_dir_all(&a);
        let _ = std::fs::remove_dir_all(&b);
    }
    eprintln!("resume test: {:.1} s", t.elapsed().as_secs_f64());
}

/// The binary with `args`, its stderr captured.
fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_mps-fsw"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn stderr_of(child: Child) -> (i32, String) {
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Sends `signal` (e.g. "-INT") to a child process.
fn signal(child: &Child, signal: &str) {
    let ok = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {signal} failed");
}

/// Waits (at most 60 s) until `path` exists; `false` if the child ended first.
fn wait_for(child: &mut Child, path: &Path) -> bool {
    let t = Instant::now();
    while !path.exists() {
        if child.try_wait().unwrap().is_some() || t.elapsed() > Duration::from_secs(60) {
            return path.exists();
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    true
}

/// Checks that a (possibly killed) run directory holds only complete, consistent files: every
/// frame parses with the same point count, the PVD lists existing frames only, every CSV row
/// has its frame, at most one frame is not yet in the CSV and the PVD, a checkpoint verifies.
fn assert_consistent(dir: &Path, scene: &ValidatedScene) {
    let frames = frames(dir);
    assert!(!frames.is_empty());
    let mut points = None;
    for f in &frames {
        let frame = read_frame(&dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let (_, t) = frame.array("temperature_K").unwrap();
        assert_eq!(t.len(), frame.points, "{f}");
        assert_eq!(*points.get_or_insert(frame.points), frame.points, "{f}");
    }
    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
    let listed: Vec<&str> = pvd
        .lines()
        .filter_map(|l| l.split("file=\"").nth(1)?.split('"').next())
        .collect();
    assert!(pvd.trim_end().ends_with("</VTKFile>"), "{pvd}");
    for f in &listed {
        assert!(
            frames.iter().any(|g| g == f),
            "the PVD lists {f}, not on disk"
        );
    }
    let rows: Vec<Vec<f64>> = match std::fs::read_to_string(dir.join("series.csv")) {
        Ok(csv) => csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
            .collect(),
        Err(_) => Vec::new(),
    };
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(
            r.len(),
            mps_fsw::fsw_case::run::SERIES_COLUMNS.len()
                + mps_fsw::fsw_case::diagnostics::DIAGNOSTIC_COLUMNS.len()
        );
        let step = ((i + 1) * scene.output_every) as u64;
        let name = format!("frame_{:06}.vtu", step.min(scene.total_steps()));
        assert!(frames.contains(&name), "CSV row {i} has no frame {name}");
    }
    // frame 0 plus one frame per row, at most one more written before its row and entry
    assert!(
        (rows.len()..=rows.len() + 1).contains(&listed.len()),
        "{} rows, {} listed",
        rows.len(),
        listed.len()
    );
    assert!(
        (rows.len() + 1..=rows.len() + 2).contains(&frames.len()),
        "{} rows, {} frames",
        rows.len(),
        frames.len()
    );
    if dir.join(CHECKPOINT_FILE).exists() {
        verify(&dir.join(CHECKPOINT_FILE), scene.hash(), 2).unwrap();
    }
}

#[cfg(unix)]
#[test]
fn killed_runs_leave_complete_files_and_resume_bitwise() {
    let t = Instant::now();
    let dir = scratch("kill");
    let text = tiny_plan(400);
    let scene_path = dir.join("tiny.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let scene = validated(&text);
    let s = scene_path.to_str().unwrap();
    let reference = dir.join("reference");
    let (code, err) = stderr_of(spawn(&["run", s, "--out", reference.to_str().unwrap()]));
    assert_eq!(code, 0, "{err}");
    // Kill after the first checkpoint plus 0, 20 and 200 ms.
    for (k, extra) in [0u64, 20, 200].into_iter().enumerate() {
        let out = dir.join(format!("killed{k}"));
        let o = out.to_str().unwrap();
        let mut child = spawn(&["run", s, "--out", o, "--checkpoint-every", "20"]);
        if !wait_for(&mut child, &out.join(CHECKPOINT_FILE)) {
            panic!("the run ended before its first checkpoint");
        }
        std::thread::sleep(Duration::from_millis(extra));
        signal(&child, "-KILL");
        let (code, _) = stderr_of(child);
        if code == 0 {
            eprintln!("kill {k}: the run finished first");
            continue;
        }
        assert!(
            !out.join("summary.txt").exists(),
            "a killed run has no summary"
        );
        eprintln!("kill {k}: {} frames on disk", frames(&out).len());
        assert_consistent(&out, &scene);
        let (code, err) = stderr_of(spawn(&["resume", o]));
        assert_eq!(code, 0, "{err}");
        assert_same_run(&reference, &out);
    }
    eprintln!("kill test: {:.1} s", t.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn ctrl_c_checkpoints_writes_the_summary_and_exits_130() {
    let dir = scratch("ctrlc");
    let text = tiny_plan(400);
    let scene_path = dir.join("tiny.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let s = scene_path.to_str().unwrap();
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let mut child = spawn(&["run", s, "--out", o]);
    assert!(wait_for(&mut child, &out.join("frame_000020.vtu")));
    signal(&child, "-INT");
    let (code, err) = stderr_of(child);
    assert_eq!(code, 130, "{err}");
    assert!(err.contains("mps-fsw resume"), "{err}");
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert!(
        summary.starts_with("status                interrupted"),
        "{summary}"
    );
    assert!(!summary.contains("NaN"), "{summary}");
    for f in [
        CHECKPOINT_FILE,
        "temperature.png",
        "speed.png",
        "series.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing after Ctrl-C");
    }
    assert_consistent(&out, &validated(&text));
    // The resumed run then finishes.
    let (code, err) = stderr_of(spawn(&["resume", o]));
    assert_eq!(code, 0, "{err}");
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert!(
        summary.starts_with("status                finished"),
        "{summary}"
    );

    // A second Ctrl-C exits at once: with steps of the 3-D quick scene (~0.3 s each), the
    // run has no time to write its summary.
    let quick = dir.join("quick.toml");
    std::fs::write(&quick, QUICK).unwrap();
    let out2 = dir.join("twice");
    let mut child = spawn(&[
        "run",
        quick.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(wait_for(&mut child, &out2.join("frame_000000.vtu")));
    signal(&child, "-INT");
    std::thread::sleep(Duration::from_millis(20));
    signal(&child, "-INT");
    let (code, err) = stderr_of(child);
    assert_eq!(code, 130, "{err}");
    assert!(err.contains("exiting now"), "{err}");
    assert!(!out2.join("summary.txt").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn sigterm_is_handled_like_ctrl_c() {
    let dir = scratch("term");
    let scene_path = dir.join("tiny.toml");
    std::fs::write(&scene_path, tiny_plan(400)).unwrap();
    let out = dir.join("run");
    let mut child = spawn(&[
        "run",
        scene_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(wait_for(&mut child, &out.join("frame_000010.vtu")));
    signal(&child, "-TERM");
    let (code, err) = stderr_of(child);
    assert_eq!(code, 130, "{err}");
    assert!(out.join(CHECKPOINT_FILE).exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn another_run_in_the_directory_is_refused_unless_overwritten() {
    let dir = scratch("overwrite");
    let long = dir.join("long.toml");
    let short = dir.join("short.toml");
    std::fs::write(&long, tiny_plan(40)).unwrap();
    std::fs::write(&short, tiny_plan(20)).unwrap();
    let out = dir.join("run");
    let o = out.to_str().unwrap();
    let run = |args: &[&str]| stderr_of(spawn(args));
    assert_eq!(run(&["run", long.to_str().unwrap(), "--out", o]).0, 0);
    assert_eq!(frames(&out).len(), 5);
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join(".frame_000050.tmp.vtu"), "stale").unwrap();
    let (code, err) = run(&["run", short.to_str().unwrap(), "--out", o]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("another run") && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(frames(&out).len(), 5, "a refused run touches nothing");
    let (code, err) = run(&["run", short.to_str().unwrap(), "--out", o, "--overwrite"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        frames(&out),
        ["frame_000000.vtu", "frame_000010.vtu", "frame_000020.vtu"]
    );
    assert!(
        out.join("notes.txt").exists(),
        "--overwrite removes only run files"
    );
    assert!(names(&out).iter().all(|n| !is_temporary(n)));
    let (code, err) = run(&["resume", o]);
    assert_eq!(code, 2);
    assert!(err.contains("finished"), "{err}");
    // More threads than cores: capped with a warning, the run goes on.
    let (code, err) = run(&[
        "run",
        short.to_str().unwrap(),
        "--out",
        o,
        "--overwrite",
        "--threads",
        "100000",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: --threads 100000"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Stops a run of `text` in `dir` after `stop_at` steps (a checkpoint to play with).
fn interrupted_run(text: &str, dir: &Path, stop_at: u64) -> ValidatedScene {
    let scene = validated(text);
    let stop = Arc::new(AtomicBool::new(false));
    let options = RunOptions {
        stop: Some(Arc::clone(&stop)),
        scene_text: Some(text.to_string()),
        ..RunOptions::default()
    };
    run_scene_with(&scene, dir, &options, &mut |p| {
        if p.step == stop_at {
            stop.store(true, Ordering::SeqCst);
        }
    })
    .unwrap();
    scene
}

#[test]
fn a_blow_up_names_step_particle_and_field_and_keeps_the_state_before() {
    let dir = scratch("blowup");
    let out = dir.join("run");
    let text = tiny_plan(40) + "\n[physics]\nheat = false\n";
    let scene = interrupted_run(&text, &out, 12);
    // Poison one temperature in the checkpoint: the next step must stop on it.
    let path = out.join(CHECKPOINT_FILE);
    let mut c = Checkpoint::<2>::read(&path, scene.hash()).unwrap();
    c.sim.temperature[57] = f64::NAN;
    c.write(&path, scene.hash()).unwrap();
    let (code, err) = stderr_of(spawn(&["resume", out.to_str().unwrap()]));
    eprintln!("{err}");
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("particle 57") && err.contains("non-finite"),
        "{err}"
    );
    assert!(err.contains("hint:") && err.contains("physics."), "{err}");
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    assert!(
        summary.starts_with("status                FAILED in step 13"),
        "{summary}"
    );
    // The state before the failed step: the checkpoint and a frame.
    let kept = Checkpoint::<2>::read(&path, scene.hash()).unwrap();
    assert_eq!(kept.sim.steps, 12);
    assert!(kept.sim.temperature[57].is_nan());
    let frame = read_frame(&out.join("before_failure.vtu")).unwrap();
    assert!(frame.array("temperature_K").unwrap().1[57].is_nan());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn checkpoints_of_other_scenes_or_damaged_ones_are_refused() {
    let dir = scratch("mismatch");
    let out = dir.join("run");
    let text = tiny_plan(40);
    interrupted_run(&text, &out, 15);
    let o = out.to_str().unwrap();
    // Comments do not change the scene; a value does.
    std::fs::write(out.join("scene.toml"), format!("# a comment\n{text}")).unwrap();
    assert!(check_resume(&out, None).is_ok());
    std::fs::write(
        out.join("scene.toml"),
        text.replace("rotation_rpm = 500.0", "rotation_rpm = 400.0"),
    )
    .unwrap();
    let (code, err) = stderr_of(spawn(&["resume", o]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another scene"), "{err}");
    std::fs::write(out.join("scene.toml"), &text).unwrap();
    let bytes = std::fs::read(out.join(CHECKPOINT_FILE)).unwrap();
    std::fs::write(out.join(CHECKPOINT_FILE), &bytes[..bytes.len() / 2]).unwrap();
    let (code, err) = stderr_of(spawn(&["resume", o]));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("unusable"), "{err}");
    assert!(!out.join("frame_000020.vtu").exists(), "nothing ran");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Mounts a tmpfs of `kib` KiB at `dir`; `false` where that is not allowed.
#[cfg(target_os = "linux")]
fn mount_small(dir: &Path, kib: u64) -> bool {
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
        .arg(dir)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_a_clear_error_and_leaves_no_partial_file() {
    let dir = scratch("full");
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    if !mount_small(&disk, 256) {
        eprintln!("skipped: cannot mount a small tmpfs here (needs root); the disk-full check did not run");
        return;
    }
    let scene_path = dir.join("tiny.toml");
    let text = tiny_plan(400);
    std::fs::write(&scene_path, &text).unwrap();
    let out = disk.join("run");
    let result = stderr_of(spawn(&[
        "run",
        scene_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let listing = names(&out);
    eprintln!(
        "disk full: exit {}, {} files left: {}",
        result.0,
        listing.len(),
        result
            .1
            .lines()
            .find(|l| l.starts_with("error"))
            .unwrap_or("")
    );
    let check = std::panic::catch_unwind(|| {
        let (code, err) = &result;
        assert_eq!(*code, 1, "{err}");
        assert!(err.contains("No space left on device"), "{err}");
        assert!(listing.iter().all(|n| !is_temporary(n)), "{listing:?}");
        assert_consistent(&out, &validated(&text));
        // No summary (the disk is full), or one that says the run failed.
        if let Ok(s) = std::fs::read_to_string(out.join("summary.txt")) {
            assert!(s.starts_with("status                FAILED"), "{s}");
        }
    });
    let _ = Command::new("umount").arg(&disk).status();
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = check {
        std::panic::resume_unwind(e);
    }
}
