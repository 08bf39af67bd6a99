//! Particle shifting (`mps_solvers::regularisation::shifting`): regularisation of a disturbed
//! lattice, exact Taylor correction of linear fields, fixed particles, the free-surface
//! treatment, carried fields through the step, thread-count independence and typed errors.
#![allow(clippy::needless_range_loop)]

use crate::common::{plain_step, Rng};
use mps_kernels::{
    number_density, InverseDistance, LatticeConstants, NeighborList, NeighborSearch,
    OperatorContext, PeriodicBox,
};
use mps_solvers::linear::{Pcg, SolverSettings};
use mps_solvers::regularisation::{RegularisationInput, RegularisationWork};
use mps_solvers::*;
use nalgebra::{SVector, Vector2};

const RE_G: f64 = 2.1;
const RE_N: f64 = 3.1;

/// The input of a direct call: gradient radius 2.1 l0, density radius 3.1 l0.
fn input<'a>(
    list: &'a NeighborList,
    l0: f64,
    surface: Option<&'a [bool]>,
) -> RegularisationInput<'a, InverseDistance> {
    let c = |r: f64| LatticeConstants::compute::<2, _>(&InverseDistance, r * l0, l0).unwrap();
    RegularisationInput {
        list,
        weight: InverseDistance,
        gradient: (RE_G * l0, c(RE_G)),
        density: (RE_N * l0, c(RE_N)),
        surface,
        l0,
        dt: 1e-3,
    }
}

fn list_of(p: &Particles<2>, l0: f64, periodic: Option<PeriodicBox<2>>) -> NeighborList {
    let mut s = NeighborSearch::<2>::new(RE_N * l0).unwrap();
    if let Some(b) = periodic {
        s = s.with_periodic(b).unwrap();
    }
    s.build(&p.position).unwrap()
}

/// `side x side` fluid particles at `((i + 1/2) l0, (j + 1/2) l0)`, each coordinate moved by up
/// to `eps l0`.
fn disturbed_block(side: usize, l0: f64, eps: f64, seed: u64) -> Particles<2> {
    let mut rng = Rng::new(seed);
    let mut p = Particles::new();
    for j in 0..side {
        for i in 0..side {
            let x = Vector2::new(
                (i as f64 + 0.5 + eps * rng.range(-1.0, 1.0)) * l0,
                (j as f64 + 0.5 + eps * rng.range(-1.0, 1.0)) * l0,
            );
            p.push(ParticleKind::Fluid, x, Vector2::zeros());
        }
    }
    p
}

/// Smallest pair distance (in l0) and the RMS of `n_i / n0 - 1` on the gradient radius.
fn disorder(p: &Particles<2>, list: &NeighborList, l0: f64) -> (f64, f64) {
    let c = LatticeConstants::compute::<2, _>(&InverseDistance, RE_G * l0, l0).unwrap();
    let ctx = OperatorContext::new(&p.position, list, InverseDistance, RE_G * l0, c).unwrap();
    let mut n = vec![0.0; p.len()];
    number_density(&ctx, &mut n).unwrap();
    let rms = (n.iter().map(|v| (v / c.n0 - 1.0).powi(2)).sum::<f64>() / n.len() as f64).sqrt();
    let dmin = (0..p.len())
        .flat_map(|i| ctx.pairs(i).map(|q| q.r).collect::<Vec<_>>())
        .fold(f64::MAX, f64::min);
    (dmin / l0, rms)
}

/// A lattice disturbed by up to 0.3 l0 in a periodic box relaxes under repeated shifting: the
/// closest pair opens from about 0.45 l0 to above 0.85 l0 and the number-density scatter drops
/// more than fivefold, while no single shift exceeds the 0.1 l0 bound (which the first,
/// strongly disordered step does reach) and the particles keep their count and kinds. A
/// perfect lattice is not moved.
#[test]
fn shifting_regularises_a_disturbed_lattice() {
    let (side, l0) = (24, 1.0 / 24.0);
    let b = PeriodicBox::all(Vector2::zeros(), Vector2::repeat(1.0)).unwrap();
    let mut p = disturbed_block(side, l0, 0.3, 7);
    let model = ParticleShifting::default();
    let mut work = RegularisationWork::default();
    let (d0, rms0) = disorder(&p, &list_of(&p, l0, Some(b)), l0);
    assert!(d0 < 0.6 && rms0 > 0.1, "start: {d0} {rms0}");
    for it in 0..40 {
        let list = list_of(&p, l0, Some(b));
        let before = p.position.clone();
        let s = model
            .after_correction(
                &input(&list, l0, None),
                &mut p,
                &mut CarriedFields::new(),
                &mut work,
            )
            .unwrap();
        if it == 0 {
            assert!(s.limited > 0, "the first step reaches the bound");
        }
        for (x, y) in p.position.iter().zip(&before) {
            assert!((x - y).norm() <= 0.1 * l0 * (1.0 + 1e-12));
        }
        assert!(s.max_shift <= 0.1 * l0 * (1.0 + 1e-12));
        for x in &mut p.position {
            *x = b.wrap(x);
        }
    }
    assert_eq!(p.len(), side * side);
    assert_eq!(p.count(ParticleKind::Fluid), side * side);
    let (d1, rms1) = disorder(&p, &list_of(&p, l0, Some(b)), l0);
    eprintln!("closest pair {d0:.3} -> {d1:.3} l0, n scatter {rms0:.4} -> {rms1:.4}");
    assert!(d1 > 0.85, "closest pair {d1} l0");
    assert!(rms1 < rms0 / 5.0, "scatter {rms0} -> {rms1}");

    let mut lattice = disturbed_block(side, l0, 0.0, 1);
    let list = list_of(&lattice, l0, Some(b));
    let s = model
        .after_correction(
            &input(&list, l0, None),
            &mut lattice,
            &mut CarriedFields::new(),
            &mut work,
        )
        .unwrap();
    assert!(
        s.max_shift < 1e-12 * l0,
        "a lattice moved by {}",
        s.max_shift
    );
}

/// The corrected gradient is exact for linear fields, so after a shift every linear field a
/// particle carries (velocity, pressure when asked, registered scalars and vectors) equals the
/// field at its new position, on a disordered block with edges.
#[test]
fn taylor_correction_is_exact_for_linear_fields() {
    let l0 = 0.01;
    let mut p = disturbed_block(16, l0, 0.25, 3);
    let u = |x: &Vector2<f64>| {
        Vector2::new(
            1.0 + 20.0 * x.x - 30.0 * x.y,
            -0.5 + 10.0 * x.x + 40.0 * x.y,
        )
    };
    let temp = |x: &Vector2<f64>| 300.0 + 5e3 * x.x - 2e3 * x.y;
    let pres = |x: &Vector2<f64>| 1e3 + 3e4 * x.x;
    let tracer = |x: &Vector2<f64>| Vector2::new(x.y, -2.0 * x.x);
    for i in 0..p.len() {
        let x = p.position[i];
        p.velocity[i] = u(&x);
        p.pressure[i] = pres(&x);
    }
    let mut t: Vec<f64> = p.position.iter().map(temp).collect();
    let mut v: Vec<Vector2<f64>> = p.position.iter().map(tracer).collect();
    let t_before = t.clone();
    let list = list_of(&p, l0, None);
    let model = ParticleShifting {
        correct_pressure: true,
        ..ParticleShifting::default()
    };
    let before = p.clone();
    let mut carried = CarriedFields::new()
        .scalar("temperature", &mut t)
        .vector("tracer", &mut v);
    let s = model
        .after_correction(
            &input(&list, l0, None),
            &mut p,
            &mut carried,
            &mut RegularisationWork::default(),
        )
        .unwrap();
    assert!(s.shifted > 100 && s.max_shift > 0.01 * l0, "{s:?}");
    let mut moved = 0.0f64;
    for i in 0..p.len() {
        let x = p.position[i];
        moved = moved.max((t[i] - t_before[i]).abs());
        assert!((p.velocity[i] - u(&x)).norm() < 1e-9, "velocity {i}");
        assert!((p.pressure[i] - pres(&x)).abs() < 1e-7, "pressure {i}");
        assert!((t[i] - temp(&x)).abs() < 1e-9, "temperature {i}");
        assert!((v[i] - tracer(&x)).norm() < 1e-12, "tracer {i}");
        assert_eq!(p.kind[i], before.kind[i]);
    }
    assert!(
        moved > 0.1,
        "the temperature must actually change: {moved} K"
    );
}

/// Wall and dummy particles of a tank are never moved nor changed; the fluid particles are.
#[test]
fn fixed_particles_are_never_shifted() {
    let l0 = 0.01;
    let mut p = Particles::<2>::tank(l0, [14, 12], [14, 8], 2, 2).unwrap();
    let mut rng = Rng::new(11);
    for i in 0..p.len() {
        if p.kind[i] == ParticleKind::Fluid {
            p.position[i] += Vector2::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2)) * l0;
        }
        p.velocity[i] = Vector2::new(0.1, 0.0);
    }
    let list = list_of(&p, l0, None);
    let c = LatticeConstants::compute::<2, _>(&InverseDistance, RE_N * l0, l0).unwrap();
    let ctx = OperatorContext::new(&p.position, &list, InverseDistance, RE_N * l0, c).unwrap();
    let mut n = vec![0.0; p.len()];
    number_density(&ctx, &mut n).unwrap();
    let mut surface = Vec::new();
    SurfaceDetection::default()
        .detect(&ctx, &n, &p.kind, c.neighbors, &mut surface)
        .unwrap();
    let before = p.clone();
    let s = ParticleShifting::default()
        .after_correction(
            &input(&list, l0, Some(&surface)),
            &mut p,
            &mut CarriedFields::new(),
            &mut RegularisationWork::default(),
        )
        .unwrap();
    assert!(s.shifted > 50);
    let mut fluid_moved = 0;
    for i in 0..p.len() {
        assert_eq!(p.kind[i], before.kind[i]);
        if p.kind[i].is_fixed() {
            assert_eq!(
                p.position[i], before.position[i],
                "fixed particle {i} moved"
            );
            assert_eq!(p.velocity[i], before.velocity[i]);
        } else if p.position[i] != before.position[i] {
            fluid_moved += 1;
        }
    }
    assert!(fluid_moved > 50);
}

/// A fluid layer, periodic along x, on a wall, with its free surface on top. On the regular
/// lattice the full Fickian shift lifts the surface rows (the truncated support reads as a
/// concentration gradient); projected onto the tangent plane (Khayyer et al. 2017) the shift of
/// every particle has no vertical component. With the top row disordered along x, 20 projected
/// shifts even out its spacing while its height stays, whereas the unprojected shifts raise it.
#[test]
fn free_surface_shift_is_tangential() {
    let (w, h, l0) = (24usize, 8usize, 0.01);
    let b = PeriodicBox::new(
        Vector2::zeros(),
        Vector2::new(w as f64 * l0, 0.0),
        [true, false],
    )
    .unwrap();
    let layer = |disorder: f64| {
        let mut rng = Rng::new(5);
        let mut p = Particles::<2>::new();
        for j in -3..h as i64 {
            for i in 0..w {
                let kind = if j < 0 {
                    ParticleKind::Wall
                } else {
                    ParticleKind::Fluid
                };
                let dx = if j == h as i64 - 1 {
                    disorder * rng.range(-1.0, 1.0)
                } else {
                    0.0
                };
                let x = Vector2::new((i as f64 + 0.5 + dx) * l0, j as f64 * l0);
                p.push(kind, x, Vector2::zeros());
            }
        }
        p
    };
    let surface_of = |p: &Particles<2>, list: &NeighborList| {
        let c = LatticeConstants::compute::<2, _>(&InverseDistance, RE_N * l0, l0).unwrap();
        let ctx = OperatorContext::new(&p.position, list, InverseDistance, RE_N * l0, c).unwrap();
        let mut n = vec![0.0; p.len()];
        number_density(&ctx, &mut n).unwrap();
        let mut s = Vec::new();
        SurfaceDetection::default()
            .detect(&ctx, &n, &p.kind, c.neighbors, &mut s)
            .unwrap();
        s
    };
    let shift = |p: &mut Particles<2>, project: bool| {
        let list = list_of(p, l0, Some(b));
        let surface = surface_of(p, &list);
        let model = ParticleShifting {
            project_at_surface: project,
            ..ParticleShifting::default()
        };
        let before = p.position.clone();
        model
            .after_correction(
                &input(&list, l0, Some(&surface)),
                p,
                &mut CarriedFields::new(),
                &mut RegularisationWork::default(),
            )
            .unwrap();
        for x in &mut p.position {
            *x = b.wrap(x);
        }
        let lift = p
            .position
            .iter()
            .zip(&before)
            .map(|(x, y)| (x.y - y.y).abs())
            .fold(0.0f64, f64::max);
        (surface, lift)
    };
    // Regular lattice.
    let mut p = layer(0.0);
    let (surface, lift) = shift(&mut p, true);
    let top: Vec<usize> = (0..p.len())
        .filter(|&i| p.kind[i] == ParticleKind::Fluid && p.position[i].y > (h as f64 - 1.5) * l0)
        .collect();
    assert!(
        top.iter().all(|&i| surface[i]),
        "the top row is the free surface"
    );
    assert!(
        lift < 1e-12 * l0,
        "projected shifts lifted a particle by {lift}"
    );
    let (_, lift) = shift(&mut layer(0.0), false);
    assert!(
        lift > 0.01 * l0,
        "unprojected shifts should lift the surface: {lift}"
    );

    // Top row disordered along x.
    let spacing_scatter = |p: &Particles<2>| {
        let mut xs: Vec<f64> = top.iter().map(|&i| p.position[i].x).collect();
        xs.sort_by(f64::total_cmp);
        let gaps: Vec<f64> = (0..xs.len())
            .map(|k| {
                let next = if k + 1 < xs.len() {
                    xs[k + 1]
                } else {
                    xs[0] + w as f64 * l0
                };
                next - xs[k]
            })
            .collect();
        (gaps.iter().map(|g| (g / l0 - 1.0).powi(2)).sum::<f64>() / gaps.len() as f64).sqrt()
    };
    let height =
        |p: &Particles<2>| top.iter().map(|&i| p.position[i].y).sum::<f64>() / top.len() as f64;
    let (mut proj, mut free) = (layer(0.3), layer(0.3));
    let (s0, h0) = (spacing_scatter(&proj), height(&proj));
    for _ in 0..20 {
        shift(&mut proj, true);
        shift(&mut free, false);
    }
    let (s1, h1, h_free) = (spacing_scatter(&proj), height(&proj), height(&free));
    eprintln!(
        "top row: spacing scatter {s0:.3} -> {s1:.3}; height change {:+.4} l0 projected, {:+.4} l0 unprojected",
        (h1 - h0) / l0,
        (h_free - h0) / l0
    );
    assert!(s1 < 0.5 * s0, "tangential regularisation: {s0} -> {s1}");
    assert!(
        ((h1 - h0) / l0).abs() < 0.05,
        "projected surface moved {}",
        (h1 - h0) / l0
    );
    assert!(
        (h_free - h0) / l0 > 0.05,
        "unprojected surface rose only {}",
        (h_free - h0) / l0
    );
}

/// A uniform flow through a periodic box carries a temperature `sin(2 pi x) cos(2 pi y)` while
/// the shifting regularises the disturbed particles: registered with `step_with`, the
/// temperature follows the advected field `T(x - U t)` to the second-order Taylor remainder;
/// an unregistered copy, left at its particles' old values, is ten times further off. The
/// velocity stays uniform.
#[test]
fn carried_fields_follow_the_shifted_particles_through_the_step() {
    let (side, l0) = (24usize, 1.0 / 24.0);
    let flow = Vector2::new(1.0, 0.5);
    let mut p = disturbed_block(side, l0, 0.25, 9);
    for u in &mut p.velocity {
        *u = flow;
    }
    let k = 2.0 * std::f64::consts::PI;
    let field = |x: &Vector2<f64>| (k * x.x).sin() * (k * x.y).cos();
    let mut t: Vec<f64> = p.position.iter().map(field).collect();
    // Left at each particle's initial value: right for pure advection, wrong once shifted.
    let stale = t.clone();
    let dt = 0.1 * l0;
    let mut cfg = StepConfig::new(l0, 1.0, Vector2::zeros(), TimeStepControl::Fixed(dt));
    cfg.pressure.compressibility = 1e-3 * k * k * dt * dt;
    cfg.pressure.clamp_negative = false;
    cfg.surface.beta = f64::MIN_POSITIVE;
    cfg.divergence = DivergenceScheme::Corrected;
    cfg.regularisation = ParticleRegularisation::Shifting(ParticleShifting::default());
    cfg.periodic = Some(PeriodicBox::all(Vector2::zeros(), Vector2::repeat(1.0)).unwrap());
    let mut step = SemiImplicitStep::new(
        cfg,
        InverseDistance,
        NoViscosity,
        VelocityDivergenceSource,
        mps_kernels::CorrectedGradient,
        Pcg::ic0(SolverSettings::with_relative_tolerance(1e-10)),
        StaticWalls,
    )
    .unwrap();
    let mut shifted = 0;
    for _ in 0..40 {
        let r = step
            .step_with(
                &mut p,
                &mut CarriedFields::new().scalar("temperature", &mut t),
            )
            .unwrap();
        shifted += r.regularisation.shifted;
    }
    assert!(shifted > 1000);
    let time = step.time();
    let (mut err, mut err_stale) = (0.0f64, 0.0f64);
    for i in 0..p.len() {
        let exact = field(&(p.position[i] - flow * time));
        err = err.max((t[i] - exact).abs());
        err_stale = err_stale.max((stale[i] - exact).abs());
        assert!(
            (p.velocity[i] - flow).norm() < 1e-9,
            "velocity {i}: {}",
            p.velocity[i]
        );
    }
    eprintln!("carried temperature error {err:.2e}, unregistered {err_stale:.2e}");
    assert!(err < 5e-3, "carried field error {err}");
    assert!(
        err_stale > 10.0 * err,
        "unregistered {err_stale} vs registered {err}"
    );
    let mut short = vec![0.0; 3];
    assert!(matches!(
        step.step_with(
            &mut p,
            &mut CarriedFields::new().scalar("temperature", &mut short)
        ),
        Err(StepError::LengthMismatch {
            what: "temperature",
            ..
        })
    ));
}

/// The whole shifted step (periodic Taylor–Green vortex) gives bitwise identical particles and
/// carried fields on 1 and 2 threads.
#[test]
fn shifting_step_is_thread_count_independent() {
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let case = taylor_green::TaylorGreen::new(
                    16,
                    ParticleRegularisation::Shifting(ParticleShifting::default()),
                );
                let mut p = case.initial_particles();
                let mut t: Vec<f64> = p.position.iter().map(|x| x.x * x.y).collect();
                let mut step = case.step(p.len()).unwrap();
                for _ in 0..60 {
                    step.step_with(&mut p, &mut CarriedFields::new().scalar("t", &mut t))
                        .unwrap();
                }
                (p, t)
            })
    };
    let (a, ta) = run(1);
    let (b, tb) = run(2);
    assert!(a == b, "particles differ between 1 and 2 threads");
    assert!(
        ta.iter().zip(&tb).all(|(x, y)| x.to_bits() == y.to_bits()),
        "carried field differs"
    );
}

/// Bad shifting parameters are typed errors, from the model and from the step configuration.
#[test]
fn bad_shifting_parameters_are_typed_errors() {
    let bad = [
        ParticleShifting {
            coefficient: ShiftCoefficient::Spacing { a: 0.0 },
            ..ParticleShifting::default()
        },
        ParticleShifting {
            coefficient: ShiftCoefficient::Velocity { a: f64::NAN },
            ..ParticleShifting::default()
        },
        ParticleShifting {
            max_shift: 0.0,
            ..ParticleShifting::default()
        },
        ParticleShifting {
            max_shift: 0.6,
            ..ParticleShifting::default()
        },
    ];
    for s in bad {
        assert!(matches!(
            Regularisation::<2>::validate(&s),
            Err(StepError::InvalidParameter { .. })
        ));
        let mut cfg =
            StepConfig::<2>::new(0.01, 1000.0, Vector2::zeros(), TimeStepControl::Fixed(1e-3));
        cfg.regularisation = ParticleRegularisation::Shifting(s);
        let made = plain_step(cfg);
        assert!(
            matches!(made, Err(StepError::InvalidParameter { .. })),
            "{s:?}"
        );
    }
    assert!(Regularisation::<2>::validate(&ParticleShifting::default()).is_ok());
    let short = SVector::<f64, 2>::zeros();
    let mut v = vec![short; 2];
    assert!(matches!(
        CarriedFields::new().vector("tracer", &mut v).validate(3),
        Err(StepError::LengthMismatch {
            what: "tracer",
            expected: 3,
            found: 2
        })
    ));
}
