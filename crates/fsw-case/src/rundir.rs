//! Run directories: one run per directory, never two mixed. A new run refuses a directory that
//! holds another run's files unless asked to overwrite it (then those files, and only those,
//! are removed first); stale temporaries of interrupted atomic writes (`.name.tmp.ext`) are
//! removed at every start; a resumed run drops the frames written after its checkpoint.

use std::path::Path;

/// A run directory that cannot be used as asked (another run in it, cannot be listed or
/// cleaned, nothing to resume).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("run directory {path}: {reason}")]
pub struct DirectoryError {
    /// The directory.
    pub path: String,
    /// What is wrong and what to do.
    pub reason: String,
}

impl DirectoryError {
    /// The error for `dir` with `reason`.
    pub fn new(dir: &Path, reason: impl Into<String>) -> Self {
        Self {
            path: dir.display().to_string(),
            reason: reason.into(),
        }
    }
}

/// The thermocouple series of a run (`[[probe]]` entries).
pub const PROBES_FILE: &str = "probes.csv";
/// The plot of [`PROBES_FILE`].
pub const PROBES_PLOT: &str = "probes.png";
/// The tracer paths picture written at the end of a run.
pub const TRACER_PATHS: &str = "tracer_paths.png";

/// The scene file as the run read it, kept in its directory for `mps-fsw resume`.
pub const SCENE_FILE: &str = "scene.toml";
/// The run's summary (written when it finishes, is interrupted or fails).
pub const SUMMARY_FILE: &str = "summary.txt";
/// The state before a failed step, as a VTU frame for inspection.
pub const FAILURE_FRAME: &str = "before_failure.vtu";

/// Files a run writes besides its frames and its pictures of every output step.
const RUN_FILES: [&str; 12] = [
    "particles.pvd",
    "series.csv",
    "series.png",
    "temperature.png",
    "speed.png",
    PROBES_FILE,
    PROBES_PLOT,
    TRACER_PATHS,
    SUMMARY_FILE,
    crate::checkpoint::CHECKPOINT_FILE,
    SCENE_FILE,
    FAILURE_FRAME,
];

/// Prefixes of the pictures written at every output step (`tracer_plan_NNNNNN.png`).
const STEP_PICTURES: [&str; 2] = ["tracer_section_", "tracer_plan_"];

/// The step of a frame file name `frame_NNNNNN.vtu`, or `None` for any other name.
pub fn frame_step(name: &str) -> Option<u64> {
    let digits = name.strip_prefix("frame_")?.strip_suffix(".vtu")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The step of a file written at an output step: a frame `frame_NNNNNN.vtu` or a picture
/// `tracer_section_NNNNNN.png` / `tracer_plan_NNNNNN.png`; `None` for any other name.
pub fn output_step(name: &str) -> Option<u64> {
    if let Some(s) = frame_step(name) {
        return Some(s);
    }
    let digits = STEP_PICTURES
        .iter()
        .find_map(|p| name.strip_prefix(p))?
        .strip_suffix(".png")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// Whether `name` is a temporary sibling of an atomic write (`.name.tmp.ext`, see
/// [`temporary_sibling`](crate::output::temporary_sibling)).
pub fn is_temporary(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp")
}

/// Whether `name` is a file a run writes (frames, index, series, pictures, summary,
/// checkpoint, scene copy) or a temporary of one.
pub fn is_run_file(name: &str) -> bool {
    output_step(name).is_some() || RUN_FILES.contains(&name) || is_temporary(name)
}

fn dir_error(dir: &Path, reason: impl Into<String>) -> DirectoryError {
    DirectoryError::new(dir, reason)
}

fn io_error(dir: &Path, what: &str, e: std::io::Error) -> DirectoryError {
    dir_error(dir, format!("{what}: {e}"))
}

/// The names of the run files in `dir` (empty when `dir` does not exist), sorted.
pub fn run_files(dir: &Path) -> Result<Vec<String>, DirectoryError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io_error(dir, "cannot list it", e)),
    };
    let mut names = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| io_error(dir, "cannot list it", e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if is_run_file(&name) && entry.file_type().is_ok_and(|t| t.is_file()) {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

/// Checks that `dir` can take a new run, without touching it: refuses an empty path, a path
/// that is not a directory, and a directory holding another run's files unless `overwrite`.
pub fn check_new(dir: &Path, overwrite: bool) -> Result<(), DirectoryError> {
    if dir.as_os_str().is_empty() {
        return Err(dir_error(
            dir,
            "the output directory is empty (--out ''): give a directory, e.g. --out out/run1",
        ));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(dir_error(
            dir,
            "it exists and is not a directory: give another --out",
        ));
    }
    let found: Vec<String> = run_files(dir)?
        .into_iter()
        .filter(|n| !is_temporary(n))
        .collect();
    if !found.is_empty() && !overwrite {
        let frames = found.iter().filter(|n| frame_step(n).is_some()).count();
        let others: Vec<&str> = found
            .iter()
            .filter(|n| output_step(n).is_none())
            .map(String::as_str)
            .collect();
        return Err(dir_error(
            dir,
            format!(
                "it holds another run ({frames} frames{}{}): give another --out, continue it with `mps-fsw resume {}`, or pass --overwrite to replace it",
                if others.is_empty() { "" } else { ", " },
                others.join(", "),
                dir.display()
            ),
        ));
    }
    Ok(())
}

/// Prepares `dir` for a new run ([`check_new`] first): removes the earlier run's files when
/// `overwrite`, removes stale temporaries, creates the directory.
pub fn prepare_new(dir: &Path, overwrite: bool) -> Result<(), DirectoryError> {
    check_new(dir, overwrite)?;
    for name in run_files(dir)? {
        std::fs::remove_file(dir.join(&name))
            .map_err(|e| io_error(dir, &format!("cannot remove {name} of the earlier run"), e))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| io_error(dir, "cannot create it", e))
}

/// Removes stale temporaries of interrupted atomic writes; returns how many.
pub fn clean_temporaries(dir: &Path) -> Result<usize, DirectoryError> {
    let stale: Vec<String> = run_files(dir)?
        .into_iter()
        .filter(|n| is_temporary(n))
        .collect();
    for name in &stale {
        std::fs::remove_file(dir.join(name))
            .map_err(|e| io_error(dir, &format!("cannot remove the stale temporary {name}"), e))?;
    }
    Ok(stale.len())
}

/// Removes the frames and step pictures of steps after `step` (written after the checkpoint a
/// run resumes from; the resumed run writes them again, bitwise the same) and files that
/// describe an ended session (summary, failure frame).
pub fn prepare_resume(dir: &Path, step: u64) -> Result<(), DirectoryError> {
    clean_temporaries(dir)?;
    for name in run_files(dir)? {
        let stale = output_step(&name).is_some_and(|s| s > step)
            || name == SUMMARY_FILE
            || name == FAILURE_FRAME;
        if stale {
            std::fs::remove_file(dir.join(&name))
                .map_err(|e| io_error(dir, &format!("cannot remove {name}"), e))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_classified() {
        assert_eq!(frame_step("frame_000120.vtu"), Some(120));
        assert_eq!(frame_step("frame_1234567.vtu"), Some(1_234_567));
        assert_eq!(frame_step("frame_.vtu"), None);
        assert_eq!(frame_step("frame_12a.vtu"), None);
        assert!(is_temporary(".frame_000010.tmp.vtu"));
        assert!(is_run_file("series.csv") && !is_run_file("notes.txt"));
        assert_eq!(output_step("tracer_plan_000300.png"), Some(300));
        assert_eq!(output_step("tracer_section_12.png"), Some(12));
        assert_eq!(output_step("tracer_plan_.png"), None);
        assert!(is_run_file("probes.csv") && is_run_file("tracer_paths.png"));
    }

    #[test]
    fn another_run_is_refused_then_replaced() {
        let dir = std::env::temp_dir().join(format!("mps-fsw-rundir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        prepare_new(&dir, false).unwrap();
        for f in [
            "frame_000000.vtu",
            "summary.txt",
            ".series.tmp.csv",
            "notes.txt",
        ] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        let e = check_new(&dir, false).unwrap_err().to_string();
        assert!(
            e.contains("another run") && e.contains("--overwrite"),
            "{e}"
        );
        prepare_new(&dir, true).unwrap();
        let left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(left, vec!["notes.txt".to_string()]);
        assert!(check_new(Path::new(""), true).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
