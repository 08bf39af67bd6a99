//! `mps-fsw`: the friction stir welding simulator's command line.
//!
//! ```text
//! mps-fsw run SCENE.toml [--out DIR] [--threads N]
//! ```
//!
//! Reads and validates the scene file (an unknown key, a missing value, a negative spacing, a
//! tool leaving the plate or a time step beyond the Courant limit is reported with the key and
//! the fix before any work starts), runs it with a progress bar (step, simulated time, ETA),
//! writes VTU/PVD, CSV and PNG outputs into `DIR` (default `out/<scene name>`) and prints a
//! summary.

use indicatif::{ProgressBar, ProgressStyle};
use mps_fsw::fsw_case::{run_scene, SceneConfig};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: mps-fsw run SCENE.toml [--out DIR] [--threads N]

  SCENE.toml   scene file (see scenes/: quick.toml, model1_cylindrical.toml,
               model2_conical.toml, plan_view.toml)
  --out DIR    run directory (default out/<scene file stem>)
  --threads N  worker threads (default: all cores); results do not depend on N";

struct Args {
    scene: PathBuf,
    out: Option<PathBuf>,
    threads: Option<usize>,
}

fn parse(mut args: impl Iterator<Item = String>) -> Result<Args, String> {
    match args.next().as_deref() {
        Some("run") => {}
        Some("-h" | "--help" | "help") | None => return Err(String::new()),
        Some(other) => return Err(format!("unknown command `{other}`: the command is `run`")),
    }
    let mut scene = None;
    let mut out = None;
    let mut threads = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--out" => out = Some(PathBuf::from(args.next().ok_or("--out needs a directory")?)),
            "--threads" => {
                let v = args.next().ok_or("--threads needs a number")?;
                let n: usize = v
                    .parse()
                    .ok()
                    .filter(|&n| n > 0)
                    .ok_or(format!("--threads {v}: give a whole number >= 1"))?;
                threads = Some(n);
            }
            "-h" | "--help" => return Err(String::new()),
            s if s.starts_with('-') => return Err(format!("unknown option `{s}`")),
            s if scene.is_none() => scene = Some(PathBuf::from(s)),
            s => return Err(format!("unexpected argument `{s}`: give one scene file")),
        }
    }
    Ok(Args {
        scene: scene.ok_or("give a scene file, e.g. scenes/quick.toml")?,
        out,
        threads,
    })
}

fn main() -> ExitCode {
    let args = match parse(std::env::args().skip(1)) {
        Ok(a) => a,
        Err(msg) => {
            if msg.is_empty() {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {msg}\n\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    if let Some(n) = args.threads {
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("error: could not start {n} threads: {e}");
            return ExitCode::FAILURE;
        }
    }
    let path = args.scene.display().to_string();
    let scene = match SceneConfig::read(&args.scene).and_then(|c| c.validate(&path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let out = args.out.unwrap_or_else(|| {
        let stem = args
            .scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        PathBuf::from("out").join(stem)
    });
    eprintln!(
        "{}: {:?} model, l0 = {} mm, dt = {} s to {} s, {} threads, outputs in {}",
        path,
        scene.kind,
        scene.plate.spacing * 1e3,
        scene.dt,
        scene.end,
        rayon::current_num_threads(),
        out.display()
    );
    let bar = ProgressBar::new((scene.end / scene.dt).round() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} step {pos}/{len}  t = {msg}  elapsed {elapsed_precise}  ETA {eta_precise}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let result = run_scene(&scene, &out, &mut |p| {
        bar.set_position(p.step);
        bar.set_message(format!("{:.4} s", p.time));
    });
    bar.finish_and_clear();
    match result {
        Ok(summary) => {
            println!("{summary}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
