//! Benchmark of the coupled FSW step (issue 13): the stage table on 1 and 2 threads for a cut of
//! a scene, printed as a Markdown table.
//!
//! Run: `cargo run --release --example bench_fsw -- [SCENE.toml] [STEPS] [THREADS...]`
//! (defaults: `scenes/model1_cylindrical.toml`, 40 steps after 10 warm-up steps, threads 1 and
//! 2). The same steps run on each thread count from the same initial state, and the results of
//! the last step are compared bitwise across thread counts.

use mps_fsw::fsw_case::{volume_simulation, FswStepReport, SceneConfig};
use std::time::Instant;

/// Mean seconds per step of each stage over the timed steps.
#[derive(Default, Clone)]
struct Stages {
    steps: usize,
    total: f64,
    viscous: f64,
    advect: f64,
    density: f64,
    pressure: f64,
    correction: f64,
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
        let m = &r.mps.stages;
        self.steps += 1;
        self.total += wall;
        self.viscous += m.viscous;
        self.advect += m.advect_neighbors;
        self.density += m.density_surface;
        self.pressure += m.pressure;
        self.correction += m.correction;
        self.viscosity += r.stages.viscosity;
        self.dissipation += r.stages.dissipation;
        self.loads += r.stages.loads;
        self.heat += r.stages.heat;
        self.visc_it += r.mps.viscous.iterations.iter().sum::<usize>() as f64;
        self.ppe_it += r.mps.pressure.iterations as f64;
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
                ms(self.viscous),
            ),
            ("advection + neighbour list at r*", ms(self.advect)),
            ("number density, free surface, divergence", ms(self.density)),
            ("pressure Poisson equation", ms(self.pressure)),
            ("  of which assembly", ms(self.ppe_assembly)),
            ("correction + checks", ms(self.correction)),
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

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .cloned()
        .unwrap_or_else(|| "scenes/model1_cylindrical.toml".into());
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(40);
    let mut threads: Vec<usize> = args.iter().skip(2).filter_map(|s| s.parse().ok()).collect();
    if threads.is_empty() {
        threads = vec![1, 2];
    }
    let scene = SceneConfig::read(std::path::Path::new(&path))
        .and_then(|c| c.validate(&path))
        .unwrap_or_else(|e| panic!("{e}"));
    let warm = 10;
    let mut results = Vec::new();
    for &t in &threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .expect("thread pool");
        let (st, digest) = pool.install(|| run(&scene, warm, steps));
        eprintln!(
            "{t} thread(s): {:.1} ms per step",
            1e3 * st.total / st.steps as f64
        );
        results.push((t, st, digest));
    }
    let same = results.windows(2).all(|w| w[0].2 == w[1].2);
    println!("scene `{path}`, steps {}..{}", warm + 1, warm + steps);
    print!("\n| stage (ms per step) |");
    for (t, ..) in &results {
        print!(" {t} thread(s) |");
    }
    print!("\n|---|");
    for _ in &results {
        print!("---|");
    }
    println!();
    let rows: Vec<Vec<(&str, f64)>> = results.iter().map(|r| r.1.rows()).collect();
    for k in 0..rows[0].len() {
        print!("| {} |", rows[0][k].0);
        for r in &rows {
            print!(" {:.1} |", r[k].1);
        }
        println!();
    }
    let st = &results[0].1;
    let n = st.steps as f64;
    println!(
        "\nviscous iterations per step (3 components summed) {:.1}, pressure {:.1}, Verlet rebuilds per step {:.2}",
        st.visc_it / n,
        st.ppe_it / n,
        st.rebuilds / n
    );
    if results.len() > 1 {
        let t1 = results[0].1.total;
        for r in &results[1..] {
            println!("speed-up {} threads: {:.2}x", r.0, t1 / r.1.total);
        }
        println!("results bitwise identical across thread counts: {same}");
    }
}
