//! Benchmark of the coupled FSW step: the stage table on 1 and 2 threads for a cut of a scene,
//! the cost per particle-step and the memory per particle across sizes, and the bandwidth of the
//! sparse matrix-vector product (on the scene's matrix and on a lattice matrix larger than the L3
//! cache) against the machine's STREAM-triad bandwidth.
//!
//! Run: `cargo run --release --features examples --example bench_fsw -- [--scene S.toml] [--steps N]
//! [--threads 1,2] [--sizes [SCENE@]MM,...] [--write docs/performance_fsw.md]`
//! (defaults: `scenes/model1_cylindrical.toml`, 40 steps after 10 warm-up steps, threads 1 and
//! 2, no size sweep unless `--sizes` is given). The same steps run on each thread count from the
//! same initial state, and the results of the last step are compared bitwise across thread
//! counts. `--sizes` lists particle spacings in mm for the size sweep, each optionally on its own
//! scene (`scenes/quick.toml@0.5`) (2 warm-up and 3 timed
//! steps each, on the largest thread count). `--write` writes the Markdown report, opened by
//! `examples/bench_fsw_head.md`, to the given file (atomically: `write_atomic`).

use mps_fsw::fsw_case::{volume_simulation, FswStepReport, SceneConfig, ValidatedScene};
use mps_fsw::mps_kernels::NeighborSearch;
use mps_fsw::mps_solvers::linear::CsrMatrix;
use mps_fsw::mps_solvers::StageSeconds;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::time::Instant;

/// Mean seconds per step of each stage over the timed steps.
#[derive(Default, Clone)]
struct Stages {
    steps: usize,
    total: f64,
    mps: StageSeconds,
    viscosity: f64,
    dissipation: f64,
    loads: f64,
    heat: f64,
    visc_it: f64,
    ppe_it: f64,
    rebuilds: f64,
    visc_setup: f64,
    ppe_assembly: f64,
}

impl Stages {
    fn add(&mut self, r: &FswStepReport, wall: f64) {
        self.steps += 1;
        self.total += wall;
        self.mps += r.mps.stages;
        self.viscosity += r.stages.viscosity;
        self.dissipation += r.stages.dissipation;
        self.loads += r.stages.loads;
        self.heat += r.stages.heat;
        self.visc_it += r.mps.viscous.iterations.iter().sum::<usize>() as f64;
        self.ppe_it += r.mps.pressure_iterations() as f64;
        self.rebuilds += r.mps.rebuilds as f64;
        self.visc_setup += r.mps.viscous.setup_seconds;
        self.ppe_assembly += r.mps.pressure.assemble_seconds;
    }
    fn rows(&self) -> Vec<(&'static str, f64)> {
        let n = self.steps.max(1) as f64;
        let ms = |v: f64| 1e3 * v / n;
        vec![
            (
                "viscous prediction (assembly, IC(0), 3-component PCG)",
                ms(self.mps.viscous),
            ),
            (
                "advection + neighbour list at r*",
                ms(self.mps.advect_neighbors),
            ),
            (
                "number density, free surface, divergence",
                ms(self.mps.density_surface),
            ),
            ("pressure Poisson equation", ms(self.mps.pressure)),
            ("  of which assembly", ms(self.ppe_assembly)),
            ("correction + checks", ms(self.mps.correction)),
            (
                "velocity gradient, strain rate, viscosity",
                ms(self.viscosity),
            ),
            ("dissipation", ms(self.dissipation)),
            ("tool loads", ms(self.loads)),
            ("heat", ms(self.heat)),
            ("**whole step**", ms(self.total)),
        ]
    }
}

fn run(scene: &mps_fsw::fsw_case::ValidatedScene, warm: usize, steps: usize) -> (Stages, Vec<f64>) {
    let mut sim = volume_simulation(scene).unwrap_or_else(|e| panic!("scene: {e}"));
    // As in a run between its outputs: no energy audit.
    sim.set_energy_audit(false);
    for _ in 0..warm {
        sim.step().unwrap_or_else(|e| panic!("step: {e}"));
    }
    let mut st = Stages::default();
    for _ in 0..steps {
        let t = Instant::now();
        let r = sim.step().unwrap_or_else(|e| panic!("step: {e}"));
        st.add(&r, t.elapsed().as_secs_f64());
    }
    let mut digest: Vec<f64> = sim.temperature().to_vec();
    digest.extend(
        sim.particles()
            .position
            .iter()
            .flat_map(|x| x.iter().copied()),
    );
    (st, digest)
}

/// Command-line options.
struct Options {
    scene: String,
    steps: usize,
    threads: Vec<usize>,
    sizes: Vec<(Option<String>, f64)>,
    write: Option<String>,
    /// Internal (`--size-point SCENE@MM`): measure one size-sweep point and print it.
    size_point: Option<(String, f64)>,
}

fn parse_list<T: std::str::FromStr>(s: &str, what: &str) -> Vec<T> {
    s.split(',')
        .map(|v| {
            v.trim()
                .parse()
                .unwrap_or_else(|_| panic!("{what}: `{v}` is not a number"))
        })
        .collect()
}

fn options() -> Options {
    let mut o = Options {
        scene: "scenes/model1_cylindrical.toml".into(),
        steps: 40,
        threads: vec![1, 2],
        sizes: Vec::new(),
        write: None,
        size_point: None,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--scene" => o.scene = value(),
            "--steps" => o.steps = parse_list::<usize>(&value(), "--steps")[0],
            "--threads" => o.threads = parse_list(&value(), "--threads"),
            "--sizes" => {
                o.sizes = value()
                    .split(',')
                    .map(|item| match item.split_once('@') {
                        Some((scene, mm)) => {
                            (Some(scene.to_string()), parse_list(mm, "--sizes")[0])
                        }
                        None => (None, parse_list(item, "--sizes")[0]),
                    })
                    .collect()
            }
            "--write" => o.write = Some(value()),
            // Internal: one point of the size sweep, run in a child process of its own.
            "--size-point" => {
                let v = value();
                let (scene, mm) = v
                    .split_once('@')
                    .unwrap_or_else(|| panic!("--size-point wants SCENE@MM, got `{v}`"));
                o.size_point = Some((scene.to_string(), parse_list(mm, "--size-point")[0]));
            }
            other => {
                panic!("unknown argument `{other}` (see the doc comment of examples/bench_fsw.rs)")
            }
        }
    }
    o
}

fn read_scene(path: &str, spacing_mm: Option<f64>) -> ValidatedScene {
    let mut config =
        SceneConfig::read(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e}"));
    if let Some(s) = spacing_mm {
        config.plate.spacing_mm = s;
    }
    config.validate(path).unwrap_or_else(|e| panic!("{e}"))
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Resident set size of this process in bytes (Linux; 0 elsewhere).
fn rss_bytes() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map_or(0.0, |kb| kb * 1024.0)
}

/// One point of the size sweep.
struct SizePoint {
    spacing_mm: f64,
    particles: usize,
    ms_per_step: f64,
    us_per_particle_step: f64,
    bytes_per_particle: f64,
    visc_it: f64,
    ppe_it: f64,
    /// µs per particle-step in the viscous and pressure stages (assembly, set-up, solve).
    us_solves: f64,
}

impl SizePoint {
    /// The point as one line of numbers (what a `--size-point` child prints).
    fn line(&self) -> String {
        format!(
            "size-point {} {} {} {} {} {} {} {}",
            self.spacing_mm,
            self.particles,
            self.ms_per_step,
            self.us_per_particle_step,
            self.bytes_per_particle,
            self.visc_it,
            self.ppe_it,
            self.us_solves
        )
    }
    fn parse(line: &str) -> Option<Self> {
        let v: Vec<f64> = line
            .strip_prefix("size-point ")?
            .split_whitespace()
            .map(|x| x.parse().ok())
            .collect::<Option<_>>()?;
        (v.len() == 8).then(|| SizePoint {
            spacing_mm: v[0],
            particles: v[1] as usize,
            ms_per_step: v[2],
            us_per_particle_step: v[3],
            bytes_per_particle: v[4],
            visc_it: v[5],
            ppe_it: v[6],
            us_solves: v[7],
        })
    }
}

/// One size-sweep point measured in a child process of its own, so that its memory figure is
/// not hidden by storage that an earlier point freed and the allocator kept resident.
fn size_point_in_child(path: &str, spacing_mm: f64, threads: usize) -> SizePoint {
    let exe = std::env::current_exe().expect("path of this benchmark");
    let out = std::process::Command::new(exe)
        .args([
            "--size-point",
            &format!("{path}@{spacing_mm}"),
            "--threads",
            &threads.to_string(),
        ])
        .output()
        .unwrap_or_else(|e| panic!("size point {path}@{spacing_mm}: {e}"));
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().find_map(SizePoint::parse).unwrap_or_else(|| {
        panic!(
            "size point {path}@{spacing_mm} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

fn size_point(path: &str, spacing_mm: f64) -> SizePoint {
    let scene = read_scene(path, Some(spacing_mm));
    let before = rss_bytes();
    let mut sim = volume_simulation(&scene).unwrap_or_else(|e| panic!("scene: {e}"));
    sim.set_energy_audit(false);
    for _ in 0..2 {
        sim.step().unwrap_or_else(|e| panic!("step: {e}"));
    }
    let mut st = Stages::default();
    for _ in 0..3 {
        let t = Instant::now();
        let r = sim.step().unwrap_or_else(|e| panic!("step: {e}"));
        st.add(&r, t.elapsed().as_secs_f64());
    }
    let n = sim.particles().position.len();
    let bytes = (rss_bytes() - before).max(0.0);
    let per_step = st.total / st.steps as f64;
    SizePoint {
        spacing_mm,
        particles: n,
        ms_per_step: 1e3 * per_step,
        us_per_particle_step: 1e6 * per_step / n as f64,
        bytes_per_particle: bytes / n as f64,
        visc_it: st.visc_it / st.steps as f64,
        ppe_it: st.ppe_it / st.steps as f64,
        us_solves: 1e6 * (st.mps.viscous + st.mps.pressure) / st.steps as f64 / n as f64,
    }
}

/// STREAM triad `a = b + s c` on `n` doubles: best of 5, bytes counted as 24 per element (the
/// STREAM convention).
fn triad_gb_s(n: usize) -> f64 {
    let b = vec![1.0f64; n];
    let c = vec![2.0f64; n];
    let mut a = vec![0.0f64; n];
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        a.par_chunks_mut(1 << 16)
            .zip(b.par_chunks(1 << 16).zip(c.par_chunks(1 << 16)))
            .for_each(|(a, (b, c))| {
                for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
                    *a = b + 3.0 * c;
                }
            });
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&a);
    24.0 * n as f64 / best / 1e9
}

/// Side of the cubic lattice of the second SpMV matrix: 70^3 = 343 000 rows, about 130 MB moved
/// per product, four times the largest L3 cache seen on the project's VMs (32 MiB).
const LATTICE_SIDE: usize = 70;

/// An MPS Laplacian-pattern matrix (radius `re`, weight `re / r - 1`, diagonal `1 - sum`) on
/// the points `pos`, rows in their order.
fn laplacian_pattern(pos: &[nalgebra::Vector3<f64>], re: f64) -> CsrMatrix {
    let list = NeighborSearch::<3>::new(re)
        .and_then(|mut s| s.build(pos))
        .unwrap_or_else(|e| panic!("neighbours: {e}"));
    CsrMatrix::from_row_fn(pos.len(), |i| {
        let w: Vec<(usize, f64)> = list
            .neighbors(i)
            .iter()
            .zip(list.neighbor_distances(i))
            .map(|(&j, &r)| (j as usize, -(re / r - 1.0)))
            .collect();
        (1.0 - w.iter().map(|e| e.1).sum::<f64>(), w)
    })
    .unwrap_or_else(|e| panic!("matrix: {e}"))
}

/// Bytes one SpMV must move: values (8) and column indices (4) per entry, row pointers (8) per
/// row, `x` read and `y` written once (8 + 8 per row).
fn spmv_bytes(a: &CsrMatrix) -> f64 {
    (12 * a.nnz() + 24 * a.dim()) as f64
}

fn spmv_gb_s(a: &CsrMatrix) -> f64 {
    let x: Vec<f64> = (0..a.dim()).map(|i| 1.0 + (i % 7) as f64).collect();
    let mut y = vec![0.0; a.dim()];
    let mut best = f64::INFINITY;
    for _ in 0..20 {
        let t = Instant::now();
        a.spmv(&x, &mut y).expect("spmv");
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&y);
    spmv_bytes(a) / best / 1e9
}

fn main() {
    let o = options();
    let max_threads = o.threads.iter().copied().max().unwrap_or(1);
    if let Some((path, mm)) = &o.size_point {
        println!(
            "{}",
            pool(max_threads).install(|| size_point(path, *mm)).line()
        );
        return;
    }
    let scene = read_scene(&o.scene, None);
    let warm = 10;
    let mut results = Vec::new();
    for &t in &o.threads {
        let (st, digest) = pool(t).install(|| run(&scene, warm, o.steps));
        eprintln!(
            "{t} thread(s): {:.1} ms per step",
            1e3 * st.total / st.steps as f64
        );
        results.push((t, st, digest));
    }
    let same = results.windows(2).all(|w| w[0].2 == w[1].2);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Stage table\n\nScene `{}` (l0 = {} mm), steps {}..{} (ms per step, mean over the timed steps).\n",
        o.scene,
        1e3 * scene.plate.spacing,
        warm + 1,
        warm + o.steps
    );
    let _ = write!(md, "| stage (ms per step) |");
    for (t, ..) in &results {
        let _ = write!(md, " {t} thread(s) |");
    }
    let _ = write!(md, "\n|---|");
    for _ in &results {
        let _ = write!(md, "---|");
    }
    let _ = writeln!(md);
    let rows: Vec<Vec<(&str, f64)>> = results.iter().map(|r| r.1.rows()).collect();
    for k in 0..rows[0].len() {
        let _ = write!(md, "| {} |", rows[0][k].0);
        for r in &rows {
            let _ = write!(md, " {:.1} |", r[k].1);
        }
        let _ = writeln!(md);
    }
    let st = &results[0].1;
    let n = st.steps as f64;
    let _ = writeln!(
        md,
        "\nViscous iterations per step (3 components summed) {:.1}, pressure {:.1}, Verlet rebuilds per step {:.2}.",
        st.visc_it / n,
        st.ppe_it / n,
        st.rebuilds / n
    );
    if results.len() > 1 {
        let t1 = results[0].1.total;
        for r in &results[1..] {
            let _ = writeln!(md, "Speed-up on {} threads: {:.2}x.", r.0, t1 / r.1.total);
        }
        let _ = writeln!(
            md,
            "Results of the last step bitwise identical across thread counts: {same}."
        );
    }
    if !o.sizes.is_empty() {
        let _ = writeln!(
            md,
            "\n## Size sweep\n\n`plate.spacing_mm` overridden; {max_threads} thread(s), 2 warm-up and 3 timed steps each, each size in a process of its own. Memory: resident-set growth of that process from before the scene was built to after the timed steps, per particle.\n\n| scene | l0 (mm) | particles | ms per step | µs per particle-step | of which the two solves | the rest | bytes per particle | viscous its | PPE its |\n|---|---|---|---|---|---|---|---|---|---|"
        );
        let mut points = Vec::new();
        for (path, s) in &o.sizes {
            let path = path.as_deref().unwrap_or(&o.scene);
            let s = *s;
            let p = size_point_in_child(path, s, max_threads);
            eprintln!(
                "l0 {s} mm: {} particles, {:.2} us per particle-step",
                p.particles, p.us_per_particle_step
            );
            let _ = writeln!(
                md,
                "| `{path}` | {} | {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.0} | {:.1} | {:.1} |",
                p.spacing_mm,
                p.particles,
                p.ms_per_step,
                p.us_per_particle_step,
                p.us_solves,
                p.us_per_particle_step - p.us_solves,
                p.bytes_per_particle,
                p.visc_it,
                p.ppe_it
            );
            points.push(p);
        }
        let lo = points
            .iter()
            .map(|p| p.us_per_particle_step)
            .fold(f64::INFINITY, f64::min);
        let hi = points
            .iter()
            .map(|p| p.us_per_particle_step)
            .fold(0.0, f64::max);
        let _ = writeln!(
            md,
            "\nCost per particle-step from the cheapest to the dearest size: {:.2}x.",
            hi / lo
        );
        let spread = |f: &dyn Fn(&SizePoint) -> f64| {
            let v = points.iter().map(f);
            v.clone().fold(0.0, f64::max) / v.fold(f64::INFINITY, f64::min)
        };
        let _ = writeln!(
            md,
            "The two solves alone: {:.2}x; everything else: {:.2}x; solver iterations per step (viscous + PPE): {:.2}x.",
            spread(&|p| p.us_solves),
            spread(&|p| p.us_per_particle_step - p.us_solves),
            spread(&|p| p.visc_it + p.ppe_it)
        );
    }
    let _ = writeln!(
        md,
        "\n## SpMV bandwidth\n\nMPS Laplacian-pattern matrices (r_e = 2.1 l0, weight `r_e / r - 1`): one on the scene's particles in the simulation's cell order, one on a {LATTICE_SIDE}^3 cubic lattice, four times the 32 MiB L3 cache of the largest VM measured here, so that its products stream from memory. Bytes moved per product: values 8 B + column 4 B per entry, 24 B per row for row pointer, x and y. Best of 20 products; triad `a = b + 3 c` on 2^25 doubles, 24 B per element, best of 5.\n\n| matrix | rows | entries per row | MB per product | threads | SpMV GB/s | triad GB/s | SpMV / triad |\n|---|---|---|---|---|---|---|---|"
    );
    let lattice = mps_fsw::mps_kernels::regular_lattice::<3>(
        [LATTICE_SIDE; 3],
        scene.plate.spacing,
        nalgebra::Vector3::zeros(),
    )
    .unwrap_or_else(|e| panic!("lattice: {e}"));
    let scene_pos = volume_simulation(&scene)
        .unwrap_or_else(|e| panic!("scene: {e}"))
        .particles()
        .position
        .clone();
    for (name, pos) in [
        ("the scene's particles", &scene_pos),
        ("cubic lattice", &lattice),
    ] {
        let a = laplacian_pattern(pos, 2.1 * scene.plate.spacing);
        for &t in &o.threads {
            let (s, tr) = pool(t).install(|| (spmv_gb_s(&a), triad_gb_s(1 << 25)));
            let _ = writeln!(
                md,
                "| {name} | {} | {:.1} | {:.1} | {t} | {s:.2} | {tr:.2} | {:.0} % |",
                a.dim(),
                a.nnz() as f64 / a.dim() as f64,
                spmv_bytes(&a) / 1e6,
                100.0 * s / tr
            );
        }
    }
    print!("{md}");
    if let Some(path) = o.write {
        let head = include_str!("bench_fsw_head.md");
        let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
        let text = format!(
            "{head}\n_Generated by `cargo run --release --features examples --example bench_fsw -- {}`; load average at the end: {}._\n\n{md}",
            std::env::args().skip(1).collect::<Vec<_>>().join(" "),
            load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
        );
        mps_fsw::output::write_atomic(std::path::Path::new(&path), text.as_bytes())
            .unwrap_or_else(|e| panic!("writing {path}: {e}"));
        eprintln!("wrote {path}");
    }
}
