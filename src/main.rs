//! `mps-fsw`: the friction stir welding simulator's command line.
//!
//! ```text
//! mps-fsw run SCENE.toml [--out DIR] [--threads N] [--checkpoint-every N] [--max-particles N] [--overwrite]
//! mps-fsw resume DIR [--threads N] [--checkpoint-every N] [--max-particles N]
//! mps-fsw sweep SCENE.toml --set KEY=V1,V2,... [--out DIR] [--threads N] [--checkpoint-every N] [--max-particles N] [--overwrite]
//! ```
//!
//! Reads and validates the scene file (an unknown key, a missing value, a negative spacing, a
//! tool leaving the plate, a time step beyond the Courant or explicit-heat limit, a scene too
//! large for the machine's memory is reported with the key and the fix before any work starts
//! or any file is written), runs it with a progress bar (step, simulated time, ETA), writes
//! VTU/PVD, CSV and PNG outputs into `DIR` (default `out/<scene name>`) with checkpoints, and
//! prints a summary. Ctrl-C (or SIGTERM) finishes the current step, writes a checkpoint, the
//! pictures and the summary, and exits with 130; a second Ctrl-C exits at once.
//! `resume DIR` continues a checkpointed run, bitwise as if it had not stopped. `sweep` runs the
//! scene once per value of one key (`--set tool.rotation_rpm=300,500,700`), one run directory
//! per point under `DIR` (default `out/<scene name>_sweep`), and writes the combined
//! `sweep.csv`, `sweep.png` and `sweep.txt` with the trend check.
//!
//! Exit codes: 0 finished, 1 the run failed, 2 bad input (nothing written), 130 interrupted.

use indicatif::{ProgressBar, ProgressStyle};
use mps_fsw::fsw_case::checkpoint::CHECKPOINT_FILE;
use mps_fsw::fsw_case::rundir;
use mps_fsw::fsw_case::sweep::{build_sweep, parse_set, run_sweep};
use mps_fsw::fsw_case::{
    check_resources, check_resume, resume_run, run_scene_with, Progress, RunOptions, RunStatus,
    SceneConfig, ValidatedScene,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

const USAGE: &str = "usage: mps-fsw run SCENE.toml [--out DIR] [--threads N] [--checkpoint-every N]
                   [--max-particles N] [--overwrite]
       mps-fsw resume DIR [--threads N] [--checkpoint-every N] [--max-particles N]
       mps-fsw sweep SCENE.toml --set KEY=V1,V2,... [--out DIR] [--threads N]
                   [--checkpoint-every N] [--max-particles N] [--overwrite]

  run SCENE.toml        run a scene file (see scenes/: quick.toml, model1_cylindrical.toml,
                        model2_conical.toml, plan_view.toml, plunge_dwell_weld.toml)
  resume DIR            continue the checkpointed run in DIR (bitwise as if uninterrupted)
  sweep SCENE.toml      run the scene once per value of one key, e.g.
                        --set tool.rotation_rpm=300,500,700 (a point's run directory
                        DIR/rotation_rpm_300 can be resumed); combined sweep.csv, sweep.png,
                        sweep.txt in DIR (default out/<scene file stem>_sweep)
  --set KEY=V1,V2,...   the swept key as in the scene file and its values
  --out DIR             run directory (default out/<scene file stem>); refused if it holds
                        another run
  --overwrite           replace the run in DIR (its files are removed first)
  --threads N           worker threads (default: all cores; capped at the machine's);
                        results do not depend on N
  --checkpoint-every N  checkpoint every N steps (default: every 5 minutes; 0: only on Ctrl-C)
  --max-particles N     refuse scenes of more than N particles instead of checking the
                        available memory

Ctrl-C or SIGTERM: finish the step, checkpoint, write the summary and pictures, exit 130
(a second Ctrl-C exits at once). Exit codes: 0 done, 1 run failed, 2 bad input.";

/// Which command.
enum Command {
    Run(PathBuf),
    Resume(PathBuf),
    Sweep(PathBuf),
}

/// The parsed command line.
struct Args {
    command: Command,
    out: Option<PathBuf>,
    threads: Option<usize>,
    checkpoint_every: Option<u64>,
    max_particles: Option<u64>,
    overwrite: bool,
    set: Option<String>,
}

/// `Err(None)`: help asked for (exit 0); `Err(Some(msg))`: bad command line (exit 2).
fn parse(mut args: impl Iterator<Item = String>) -> Result<Args, Option<String>> {
    let (resume, sweep) = match args.next().as_deref() {
        Some("run") => (false, false),
        Some("resume") => (true, false),
        Some("sweep") => (false, true),
        Some("-h" | "--help" | "help") => return Err(None),
        None => return Err(Some("give a command: run, resume or sweep".into())),
        Some(other) => {
            return Err(Some(format!(
                "unknown command `{other}`: the commands are `run`, `resume` and `sweep`"
            )))
        }
    };
    let mut set = None;
    let mut target: Option<PathBuf> = None;
    let mut out = None;
    let mut threads = None;
    let mut checkpoint_every = None;
    let mut max_particles = None;
    let mut overwrite = false;
    let mut seen: Vec<String> = Vec::new();
    let number = |flag: &str, v: Option<String>, min: u64| -> Result<u64, Option<String>> {
        let v = v.ok_or_else(|| Some(format!("{flag} needs a number")))?;
        v.parse::<u64>()
            .ok()
            .filter(|&n| n >= min)
            .ok_or_else(|| Some(format!("{flag} {v}: give a whole number >= {min}")))
    };
    while let Some(a) = args.next() {
        if a.starts_with("--") && a != "--help" {
            if seen.contains(&a) {
                return Err(Some(format!("{a} is given twice: give it once")));
            }
            seen.push(a.clone());
        }
        match a.as_str() {
            "--out" if !resume => {
                let v = args
                    .next()
                    .ok_or_else(|| Some("--out needs a directory".to_string()))?;
                if v.is_empty() {
                    return Err(Some(
                        "--out '' is empty: give a directory, e.g. --out out/run1".into(),
                    ));
                }
                out = Some(PathBuf::from(v));
            }
            "--overwrite" if !resume => overwrite = true,
            "--threads" => {
                let n = number("--threads", args.next(), 1)?;
                threads = Some(usize::try_from(n).unwrap_or(usize::MAX));
            }
            "--checkpoint-every" => {
                checkpoint_every = Some(number("--checkpoint-every", args.next(), 0)?)
            }
            "--max-particles" => max_particles = Some(number("--max-particles", args.next(), 1)?),
            "--set" if sweep => {
                set = Some(args.next().ok_or_else(|| {
                    Some(
                        "--set needs KEY=V1,V2,..., e.g. --set tool.rotation_rpm=300,500,700"
                            .to_string(),
                    )
                })?)
            }
            "--set" => return Err(Some("--set is for `sweep`".into())),
            "-h" | "--help" => return Err(None),
            "--out" | "--overwrite" => {
                return Err(Some(format!(
                    "{a} is for `run`: `resume DIR` continues in DIR"
                )))
            }
            s if s.starts_with('-') => return Err(Some(format!("unknown option `{s}`"))),
            s if target.is_none() => {
                if s.is_empty() {
                    return Err(Some(
                        "an empty argument: give a scene file or directory".into(),
                    ));
                }
                target = Some(PathBuf::from(s));
            }
            s => {
                return Err(Some(format!(
                    "unexpected argument `{s}`: give one {}",
                    if resume { "directory" } else { "scene file" }
                )))
            }
        }
    }
    let command = match (resume, target) {
        (false, Some(t)) if sweep => Command::Sweep(t),
        (false, Some(t)) => Command::Run(t),
        (true, Some(t)) => Command::Resume(t),
        (false, None) => return Err(Some("give a scene file, e.g. scenes/quick.toml".into())),
        (true, None) => return Err(Some("give the run directory to resume".into())),
    };
    if sweep && set.is_none() {
        return Err(Some(
            "sweep needs --set KEY=V1,V2,..., e.g. --set tool.rotation_rpm=300,500,700".into(),
        ));
    }
    Ok(Args {
        command,
        out,
        threads,
        checkpoint_every,
        max_particles,
        overwrite,
        set,
    })
}

/// A refusal of bad input: message on stderr, exit 2.
fn refuse(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(2)
}

/// Reads, validates and size-checks the scene of `path` (`label` names it in messages).
fn load_scene(path: &Path, max_particles: Option<u64>) -> Result<(String, ValidatedScene), String> {
    let label = path.display().to_string();
    let text = SceneConfig::read_text(path).map_err(|e| e.to_string())?;
    let scene = SceneConfig::parse(&text, &label)
        .and_then(|c| c.validate(&label))
        .map_err(|e| e.to_string())?;
    check_resources(&scene, max_particles).map_err(|e| format!("scene file {label}: {e}"))?;
    Ok((text, scene))
}

/// Starts `n` worker threads, capped at the machine's parallelism with a warning.
fn set_threads(n: Option<usize>) -> Result<(), String> {
    let Some(mut n) = n else { return Ok(()) };
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    if n > cores {
        eprintln!("warning: --threads {n} is more than the {cores} cores here: using {cores}");
        n = cores;
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build_global()
        .map_err(|e| format!("could not start {n} threads: {e}"))
}

/// Ctrl-C / SIGTERM: the first sets `stop` (the run finishes the step and checkpoints), the
/// second exits at once with 130.
fn install_interrupt(stop: &Arc<AtomicBool>) {
    let flag = Arc::clone(stop);
    let set = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("\ninterrupted again: exiting now (the last checkpoint is kept)");
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: finishing the current step, then checkpoint, pictures and summary (Ctrl-C again to quit at once)"
        );
    });
    if let Err(e) = set {
        eprintln!("warning: Ctrl-C will not checkpoint ({e})");
    }
}

fn main() -> ExitCode {
    let args = match parse(std::env::args().skip(1)) {
        Ok(a) => a,
        Err(None) => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(Some(msg)) => {
            eprintln!("error: {msg}\n\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    if let Command::Sweep(path) = &args.command {
        return sweep_command(path, &args);
    }
    let (scene, out, text) = match &args.command {
        Command::Run(path) => {
            let (text, scene) = match load_scene(path, args.max_particles) {
                Ok(s) => s,
                Err(e) => return refuse(e),
            };
            let out = args.out.clone().unwrap_or_else(|| {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "run".into());
                PathBuf::from("out").join(stem)
            });
            if let Err(e) = rundir::check_new(&out, args.overwrite) {
                return refuse(e);
            }
            (scene, out, Some(text))
        }
        Command::Resume(dir) => match check_resume(dir, args.max_particles) {
            Ok(scene) => (scene, dir.clone(), None),
            Err(e) => return refuse(e),
        },
        Command::Sweep(_) => return ExitCode::FAILURE,
    };
    if let Err(e) = set_threads(args.threads) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let stop = Arc::new(AtomicBool::new(false));
    install_interrupt(&stop);
    eprintln!(
        "{}: {:?} model, l0 = {} mm, dt = {} s to {} s, {} threads, outputs in {}",
        match &args.command {
            Command::Run(p) | Command::Sweep(p) => p.display().to_string(),
            Command::Resume(d) => format!("resuming {}", d.display()),
        },
        scene.kind,
        scene.plate.spacing * 1e3,
        scene.dt,
        scene.end,
        rayon::current_num_threads(),
        out.display()
    );
    let bar = ProgressBar::new(scene.total_steps());
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} step {pos}/{len}  t = {msg}  elapsed {elapsed_precise}  ETA {eta_precise}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let options = RunOptions {
        checkpoint_every: args.checkpoint_every,
        stop: Some(Arc::clone(&stop)),
        overwrite: args.overwrite,
        max_particles: args.max_particles,
        scene_text: text,
    };
    let mut report = |p: &Progress| {
        bar.set_position(p.step);
        bar.set_message(format!("{:.4} s", p.time));
    };
    let result = match &args.command {
        Command::Run(_) | Command::Sweep(_) => run_scene_with(&scene, &out, &options, &mut report),
        Command::Resume(dir) => resume_run(dir, &options, &mut report),
    };
    bar.finish_and_clear();
    match result {
        Ok(summary) => {
            println!("{summary}");
            if summary.status == RunStatus::Interrupted {
                eprintln!(
                    "interrupted at step {}: continue with `mps-fsw resume {}`",
                    summary.steps,
                    out.display()
                );
                ExitCode::from(130)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            if let Some(h) = e.hint() {
                eprintln!("hint: {h}");
            }
            if e.is_step_failure() {
                eprintln!(
                    "the state before the failing step is in {} ({CHECKPOINT_FILE}, before_failure.vtu)",
                    out.display()
                );
            }
            ExitCode::FAILURE
        }
    }
}

/// `mps-fsw sweep SCENE.toml --set KEY=V1,V2,...`: every point checked before the first runs
/// (exit 2 naming the key and value), then the runs one after another with a progress bar
/// each; exit 0 when every point finished, 1 when one failed, 130 when interrupted.
fn sweep_command(path: &Path, args: &Args) -> ExitCode {
    let set = args.set.as_deref().unwrap_or_default();
    let (key, values) = match parse_set(set) {
        Ok(kv) => kv,
        Err(e) => return refuse(e),
    };
    let label = path.display().to_string();
    let text = match SceneConfig::read_text(path) {
        Ok(t) => t,
        Err(e) => return refuse(e),
    };
    let sweep = match build_sweep(&text, &label, &key, &values, args.max_particles) {
        Ok(s) => s,
        Err(e) => return refuse(e),
    };
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        PathBuf::from("out").join(format!("{stem}_sweep"))
    });
    for p in &sweep.points {
        if let Err(e) = rundir::check_new(&out.join(&p.dir_name), args.overwrite) {
            return refuse(e);
        }
    }
    if let Err(e) = set_threads(args.threads) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let stop = Arc::new(AtomicBool::new(false));
    install_interrupt(&stop);
    eprintln!(
        "{label}: sweep of {key} over {} ({} points, one after another, {} threads each), outputs in {}",
        values.join(", "),
        values.len(),
        rayon::current_num_threads(),
        out.display()
    );
    let options = RunOptions {
        checkpoint_every: args.checkpoint_every,
        stop: Some(Arc::clone(&stop)),
        overwrite: args.overwrite,
        max_particles: args.max_particles,
        scene_text: None,
    };
    let mut bar: Option<(usize, ProgressBar)> = None;
    let mut report = |k: usize, p: &Progress| {
        if bar.as_ref().is_none_or(|(i, _)| *i != k) {
            if let Some((_, b)) = bar.take() {
                b.finish_and_clear();
            }
            eprintln!("point {} of {}: {key} = {}", k + 1, values.len(), values[k]);
            let b = ProgressBar::new(p.total_steps);
            b.set_style(
                ProgressStyle::with_template(
                    "{bar:40} step {pos}/{len}  t = {msg}  elapsed {elapsed_precise}  ETA {eta_precise}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar = Some((k, b));
        }
        if let Some((_, b)) = &bar {
            b.set_position(p.step);
            b.set_message(format!("{:.4} s", p.time));
        }
    };
    let result = run_sweep(&sweep, &out, &options, &mut report);
    if let Some((_, b)) = bar.take() {
        b.finish_and_clear();
    }
    match result {
        Ok(summary) => {
            println!("{}", summary.report());
            println!("outputs: {}/sweep.csv, sweep.png, sweep.txt", out.display());
            if summary.interrupted {
                if let Some(p) = summary.points.last() {
                    eprintln!(
                        "interrupted: continue the point with `mps-fsw resume {}`",
                        p.dir.display()
                    );
                }
                ExitCode::from(130)
            } else if summary.points.iter().any(|p| p.outcome.is_err()) {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
