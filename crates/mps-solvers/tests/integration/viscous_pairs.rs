//! Viscous prediction, continued: a linear field in 3-D, matrix reuse across steps, the
//! Crank-Nicolson option, the two pair forms' momentum and energy balances, and the wall
//! forces a prediction records (the channel set-up of `viscous.rs`).

use super::viscous::{channel, Flow, F, H, NU, RHO, ROWS, V0};
use mps_solvers::error::StepError;
use mps_solvers::linear::SolverKind;
use mps_solvers::viscous::channel::*;
use mps_solvers::viscous::*;
use nalgebra::Vector2;

/// A 10^3 lattice (`l0 = 1 mm`, `r_e = 2.1 l0`) whose outer 3 layers are fixed: positions,
/// neighbour list, lattice constants and the fixed flags.
fn cube_with_fixed_shell(
    l0: f64,
) -> (
    Vec<nalgebra::Vector3<f64>>,
    mps_kernels::NeighborList,
    mps_kernels::LatticeConstants,
    Vec<bool>,
) {
    use mps_kernels::{regular_lattice, InverseDistance, LatticeConstants, NeighborSearch};
    let nside = 10;
    let pos = regular_lattice::<3>([nside; 3], l0, nalgebra::Vector3::zeros()).expect("lattice");
    let re = 2.1 * l0;
    let list = NeighborSearch::<3>::new(re)
        .expect("search")
        .build(&pos)
        .expect("list");
    let consts = LatticeConstants::compute::<3, _>(&InverseDistance, re, l0).expect("consts");
    let layer = |x: f64| {
        let k = (x / l0).round() as usize;
        k < 3 || k >= nside - 3
    };
    let fixed: Vec<bool> = pos
        .iter()
        .map(|p| layer(p.x) || layer(p.y) || layer(p.z))
        .collect();
    (pos, list, consts, fixed)
}

#[test]
fn three_d_implicit_and_explicit_recover_a_linear_field() {
    use mps_kernels::{InverseDistance, OperatorContext};
    use nalgebra::Vector3;
    // 10^3 lattice; the outer 3 layers are fixed with the linear field u = (y, z, x) m/s (per m),
    // the interior starts at rest. The MPS Laplacian of a linear field vanishes on the full-support
    // lattice, so the linear field is the exact discrete steady state.
    let l0 = 1e-3;
    let (pos, list, consts, fixed) = cube_with_fixed_shell(l0);
    let ctx = OperatorContext::new(&pos, &list, InverseDistance, 2.1 * l0, consts).expect("ctx");
    let exact = |p: &Vector3<f64>| Vector3::new(p.y, p.z, p.x);
    let u0: Vec<Vector3<f64>> = pos
        .iter()
        .zip(&fixed)
        .map(|(p, &f)| if f { exact(p) } else { Vector3::zeros() })
        .collect();
    let n = pos.len();
    let rho = vec![RHO; n];
    let eta = RHO * NU;
    let err = |u: &[Vector3<f64>]| {
        pos.iter()
            .zip(u)
            .map(|(p, v)| (v - exact(p)).norm())
            .fold(0.0, f64::max)
    };
    // Both viscous forms keep a divergence-free linear field exact.
    let cases = [ViscousForm::Laplacian, ViscousForm::CentralForce]
        .into_iter()
        .flat_map(|f| {
            [
                SolverKind::PcgJacobi,
                SolverKind::PcgIc0,
                SolverKind::Direct,
            ]
            .map(|s| (f, s))
        });
    for (form, solver) in cases {
        let mut im = ImplicitViscosity::uniform(n, eta)
            .with_form(form)
            .with_solver(solver)
            .with_settings(mps_solvers::linear::SolverSettings::with_relative_tolerance(1e-12));
        let mut u = u0.clone();
        // One backward-Euler step leaves a relative deviation (rho/dt) / (smallest eigenvalue of
        // the viscous operator), about 1e-6 here; the second step removes it.
        let mut predict = |u: &mut [Vector3<f64>]| {
            im.predict(&ctx, &rho, &fixed, Vector3::zeros(), 1e6 * l0 * l0 / NU, u)
                .expect("implicit 3-D")
        };
        predict(&mut u);
        let s = predict(&mut u);
        let solves = if form == ViscousForm::Laplacian { 3 } else { 1 };
        assert_eq!(s.iterations.len(), solves);
        assert_eq!(s.unknowns, 4 * 4 * 4);
        eprintln!(
            "3-D linear field, {form:?}, {solver:?}: max error {:.2e} m/s, iterations {:?}",
            err(&u),
            s.iterations
        );
        assert!(err(&u) <= 1e-6 * 1e-2, "{solver:?}: {}", err(&u));
    }
    // Explicit below the limit converges to the same field.
    let mut ex = ExplicitViscosity::uniform(n, eta);
    let rate = mps_solvers::timestep::lattice_viscous_rate(3, NU, consts.lambda);
    let mut u = u0.clone();
    for _ in 0..400 {
        ex.predict(&ctx, &rho, &fixed, Vector3::zeros(), 0.9 / rate, &mut u)
            .expect("explicit 3-D");
    }
    assert!(err(&u) <= 1e-6, "explicit 3-D: {}", err(&u));
}

#[test]
fn matrix_reuse_across_steps_matches_fresh_assembly() {
    let ch = channel();
    let eta = ch.field(|y| 1e-3 * 10f64.powf(2.0 * y / H));
    let dt = 1e-2;
    let mut reused = ImplicitViscosity::new(eta.clone()).with_images(ch.images.clone());
    let mut u1 = ch.initial_velocity(0.0, V0);
    let mut u2 = u1.clone();
    for _ in 0..3 {
        ch.advance(&mut reused, RHO, F, dt, 1, &mut u1)
            .expect("reused");
        let mut fresh = ImplicitViscosity::new(eta.clone()).with_images(ch.images.clone());
        ch.advance(&mut fresh, RHO, F, dt, 1, &mut u2)
            .expect("fresh");
    }
    assert_eq!(u1, u2);
}

#[test]
fn crank_nicolson_option_is_more_accurate_in_time() {
    // Couette start-up at l0 = H/20, dt = 0.0225/10 (nu dt/l0^2 = 0.9): backward Euler vs
    // Crank-Nicolson at the first tabulated time.
    let ch = channel();
    let n = ch.len();
    let dt = 0.0225 / 10.0;
    let table = Flow::Couette.table().expect("table parses");
    let mut errs = Vec::new();
    for theta in [1.0, 0.5] {
        let mut im = ImplicitViscosity::uniform(n, RHO * NU)
            .with_images(ch.images.clone())
            .with_theta(theta);
        let mut u = ch.initial_velocity(0.0, V0);
        ch.advance(&mut im, RHO, 0.0, dt, 10, &mut u).expect("run");
        errs.push(ch.table_error(&u, Flow::Couette.top_speed(), &table, 0.0225));
    }
    eprintln!("Couette t=0.0225, l0=H/20, dt={dt:.2e}: rel L2 backward Euler {:.3e}, Crank-Nicolson {:.3e}", errs[0], errs[1]);
    assert!(errs[1] < errs[0]);
    let mut bad = ImplicitViscosity::uniform(n, 1.0).with_theta(0.0);
    let mut u = ch.initial_velocity(0.0, 0.0);
    let ctx = ch.context().expect("ctx");
    assert!(matches!(
        bad.predict(
            &ctx,
            &vec![RHO; n],
            &ch.fixed,
            Vector2::zeros(),
            1.0,
            &mut u
        ),
        Err(StepError::InvalidInput { .. })
    ));
}

/// Positions, neighbour list, lattice constants and viscosities of a 2-D block.
type Block = (
    Vec<Vector2<f64>>,
    mps_kernels::NeighborList,
    mps_kernels::LatticeConstants,
    Vec<f64>,
);

/// A 2-D block of `nodes` particles at spacing `l0` with its neighbour list (`r_e = 2.1 l0`),
/// lattice constants and a viscosity that grows 100-fold along x (1e-3 to 0.1 Pa s).
fn graded_block(nodes: [usize; 2], l0: f64) -> Block {
    use mps_kernels::{regular_lattice, InverseDistance, LatticeConstants, NeighborSearch};
    let re = 2.1 * l0;
    let pos = regular_lattice::<2>(nodes, l0, Vector2::zeros()).expect("lattice");
    let list = NeighborSearch::<2>::new(re)
        .expect("search")
        .build(&pos)
        .expect("list");
    let consts = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0).expect("consts");
    let eta = pos
        .iter()
        .map(|p| 1e-3 * 100f64.powf(p.x / 15e-3))
        .collect();
    (pos, list, consts, eta)
}

/// [`graded_block`] of 16 x 14 nodes whose two bottom and two top rows are walls (the fixed
/// flags returned last).
fn walled_graded_block(l0: f64) -> (Block, Vec<bool>) {
    let block = graded_block([16, 14], l0);
    let fixed = block
        .0
        .iter()
        .map(|p| p.y < 1.5 * l0 || p.y > 11.5 * l0)
        .collect();
    (block, fixed)
}

/// The central-force form conserves angular momentum, the MPS Laplacian does not; both conserve
/// linear momentum.
#[test]
fn central_force_form_conserves_angular_momentum() {
    use mps_kernels::{InverseDistance, OperatorContext};
    use mps_solvers::linear::SolverSettings;
    let l0 = 1e-3;
    // 2-D block of 16 x 12 free particles (no walls), a swirling velocity field and a viscosity
    // that varies by a factor 100 across it; one large implicit step.
    let (pos, list, consts, eta) = graded_block([16, 12], l0);
    let ctx = OperatorContext::new(&pos, &list, InverseDistance, 2.1 * l0, consts).expect("ctx");
    let n = pos.len();
    let rho = vec![RHO; n];
    let fixed = vec![false; n];
    let u0: Vec<Vector2<f64>> = pos
        .iter()
        .map(|p| {
            let (x, y) = (p.x / l0, p.y / l0);
            Vector2::new(
                (0.7 * y).sin() + 0.3 * (1.3 * x).cos(),
                (0.5 * x).cos() * y.sin(),
            ) * 1e-3
        })
        .collect();
    let momenta = |u: &[Vector2<f64>]| {
        let (mut p, mut l) = (Vector2::zeros(), 0.0);
        for ((x, v), r) in pos.iter().zip(u).zip(&rho) {
            p += v * *r;
            l += r * (x.x * v.y - x.y * v.x);
        }
        (p, l)
    };
    let (p0, l0_ang) = momenta(&u0);
    let scale_l = pos.iter().map(|x| x.norm()).fold(0.0, f64::max) * RHO * 1e-3 * n as f64;
    let scale_p = RHO * 1e-3 * n as f64;
    let mut drift = Vec::new();
    for form in [ViscousForm::Laplacian, ViscousForm::CentralForce] {
        let mut im = ImplicitViscosity::new(eta.clone())
            .with_form(form)
            .with_solver(SolverKind::Direct)
            .with_settings(SolverSettings::with_relative_tolerance(1e-12));
        let mut u = u0.clone();
        let s = im
            .predict(&ctx, &rho, &fixed, Vector2::zeros(), 0.05, &mut u)
            .expect("implicit");
        let (p, l) = momenta(&u);
        let (dp, dl) = ((p - p0).norm() / scale_p, (l - l0_ang).abs() / scale_l);
        eprintln!(
            "{form:?}: iterations {:?}, linear momentum drift {dp:.2e}, angular {dl:.2e}",
            s.iterations
        );
        assert!(dp < 1e-10, "{form:?} linear momentum {dp}");
        assert_eq!(
            s.iterations.len(),
            if form == ViscousForm::Laplacian { 2 } else { 1 }
        );
        drift.push(dl);
    }
    assert!(
        drift[1] < 1e-10,
        "central form angular momentum {}",
        drift[1]
    );
    assert!(drift[0] > 1e-4, "Laplacian angular momentum {}", drift[0]);
}

/// The energy audit of an implicit prediction closes exactly: with the pair forces at `u*`,
/// `KE(u*) - KE(u^k) + sum m |u* - u^k|^2 / 2 = dt V (wall_power - pair_dissipation)`, for
/// both viscous forms, with moving walls, a swirl and a viscosity that varies 100-fold.
#[test]
fn energy_audit_closes_the_implicit_steps_energy_balance() {
    use mps_kernels::{InverseDistance, OperatorContext};
    use mps_solvers::linear::SolverSettings;
    let l0 = 1e-3;
    let ((pos, list, consts, eta), fixed) = walled_graded_block(l0);
    let ctx = OperatorContext::new(&pos, &list, InverseDistance, 2.1 * l0, consts).expect("ctx");
    let n = pos.len();
    let rho = vec![RHO; n];
    // The bottom walls slide along x.
    let u0: Vec<Vector2<f64>> = pos
        .iter()
        .zip(&fixed)
        .map(|(p, &f)| {
            let (x, y) = (p.x / l0, p.y / l0);
            if f {
                Vector2::new(if y < 2.0 { 2e-3 } else { 0.0 }, 0.0)
            } else {
                Vector2::new((0.7 * y).sin(), (0.5 * x).cos() * y.sin()) * 1e-3
            }
        })
        .collect();
    let (dt, volume) = (0.05, l0 * l0);
    let mass = RHO * volume;
    for form in [ViscousForm::Laplacian, ViscousForm::CentralForce] {
        let mut im = ImplicitViscosity::new(eta.clone())
            .with_form(form)
            .with_solver(SolverKind::Direct)
            .with_settings(SolverSettings::with_relative_tolerance(1e-12));
        im.energy_audit = true;
        let mut u = u0.clone();
        let s = im
            .predict(&ctx, &rho, &fixed, Vector2::zeros(), dt, &mut u)
            .expect("implicit");
        let (mut d_ke, mut damping) = (0.0, 0.0);
        for ((a, b), &f) in u0.iter().zip(&u).zip(&fixed) {
            if !f {
                d_ke += 0.5 * mass * (b.norm_squared() - a.norm_squared());
                damping += 0.5 * mass * (b - a).norm_squared();
            }
        }
        assert!(
            (s.damping_per_mass * mass * dt - damping).abs() <= 1e-12 * damping,
            "{form:?}: damping {} against {damping}",
            s.damping_per_mass * mass * dt
        );
        let work = dt * volume * (s.wall_power - s.pair_dissipation);
        let scale = dt * volume * s.pair_dissipation;
        assert!(
            s.pair_dissipation > 0.0 && s.wall_power > 0.0,
            "{form:?}: {s:?}"
        );
        assert!(
            (d_ke + damping - work).abs() <= 1e-8 * scale,
            "{form:?}: KE change {d_ke:e} + damping {damping:e} against the pair work {work:e}"
        );
    }
}

/// The per-particle dissipation density of a prediction's `u*` sums to the audit's pair
/// dissipation, holds nothing on wall particles, and is zero for a rigid rotation with the
/// central-force form only: the MPS Laplacian's pair terms `|u_j - u_i|^2` see the rotation
/// (`omega^2 r_ij^2`), the central-force form's `((u_j - u_i) . e_ij)^2` does not.
#[test]
fn dissipation_density_sums_to_the_pair_dissipation_and_ignores_rotation_when_central() {
    use mps_kernels::{InverseDistance, OperatorContext};
    let l0 = 1e-3;
    let ((pos, list, consts, eta), fixed) = walled_graded_block(l0);
    let ctx = OperatorContext::new(&pos, &list, InverseDistance, 2.1 * l0, consts).expect("ctx");
    let rho = vec![RHO; pos.len()];
    let centre = Vector2::new(8.0 * l0, 6.5 * l0);
    let omega = 3.0; // rad/s
    let rotation = |p: &Vector2<f64>| Vector2::new(-(p.y - centre.y), p.x - centre.x) * omega;
    let swirl = |p: &Vector2<f64>| {
        let (x, y) = (p.x / l0, p.y / l0);
        Vector2::new((0.7 * y).sin(), (0.5 * x).cos() * y.sin()) * 1e-3
    };
    // dt large against l0^2 / nu: u* is the steady state the walls impose, which for walls
    // turning rigidly is the rigid rotation itself.
    let dt = 1e3;
    for form in [ViscousForm::Laplacian, ViscousForm::CentralForce] {
        for (name, field) in [
            ("swirl", &swirl as &dyn Fn(&Vector2<f64>) -> Vector2<f64>),
            ("rotation", &rotation),
        ] {
            let mut im = ImplicitViscosity::new(eta.clone())
                .with_form(form)
                .with_solver(SolverKind::Direct);
            im.energy_audit = true;
            let mut u: Vec<Vector2<f64>> = pos.iter().map(field).collect();
            let s = im
                .predict(&ctx, &rho, &fixed, Vector2::zeros(), dt, &mut u)
                .expect("implicit");
            let mut q = Vec::new();
            pair_dissipation_density(&ctx, form, &eta, &fixed, &u, &mut q).expect("field");
            assert_eq!(q.len(), pos.len());
            assert!(q
                .iter()
                .zip(&fixed)
                .all(|(&v, &f)| v >= 0.0 && (!f || v == 0.0)));
            let total: f64 = q.iter().sum();
            assert!(
                (total - s.pair_dissipation).abs() <= 1e-12 * s.pair_dissipation.max(1e-300),
                "{form:?} {name}: field {total:e} against the audit {:e}",
                s.pair_dissipation
            );
            // The scale of a pair term for this rotation: c |omega r|^2 with r ~ l0.
            let scale = eta.iter().copied().fold(0.0, f64::max) * omega * omega * 1e1;
            let largest = q.iter().copied().fold(0.0, f64::max);
            match (form, name) {
                (ViscousForm::CentralForce, "rotation") => {
                    assert!(largest <= 1e-9 * scale, "central force sees {largest:e}")
                }
                (ViscousForm::Laplacian, "rotation") => {
                    assert!(largest > 1e-3 * scale, "Laplacian rotation {largest:e}")
                }
                _ => assert!(total > 0.0, "{form:?} {name}: {total:e}"),
            }
        }
    }
}

#[test]
fn recorded_wall_forces_carry_the_couette_shear_stress() {
    // Steady Couette flow: the top wall (with its periodic images) drags the fluid with the
    // shear stress tau = eta V0 / H, so the viscous pair forces it exerts on the fluid sum to
    // tau W over the strip width W = columns l0. Measured at l0 = H / 20 (errors of the sum
    // against tau W):
    //
    // | r_e / l0 | Laplacian | central force |
    // |---|---|---|
    // | 2.1 | -0.22 % | -14.55 % |
    // | 3.1 | -1.67 % | -4.10 % |
    // | 4.1 | -3.21 % | -3.19 % |
    //
    // The central form's shortfall is the square lattice's anisotropy, not its (d + 2)
    // factor. Its shear response is that of the fourth moment
    // M_abcd = sum_j w_ij r_a r_b r_c r_d / r^2, whose lattice sums at r_e = 2.1 l0 give a shear
    // modulus G(theta) = G_iso (1 - 0.1455 cos 4 theta) for shear at angle theta to the lattice
    // axes (2-D, inverse-distance weight): -14.55 % along the axes (this channel), +14.55 % at
    // 45 degrees, exact on average, which (d + 2) normalises. A factor normalised on the
    // axis-aligned shear instead (lambda n0 / (d S), S = sum_j w_ij (x y)^2 / r^2) was tried:
    // +0.00 % here, but +20.09 % pair torque in the circular Couette check of the FSW crate
    // (+2.62 % with d + 2), so it was dropped.
    let eta = RHO * NU;
    for (re, form, tolerance) in [
        (2.1, ViscousForm::Laplacian, 0.02),
        (3.1, ViscousForm::Laplacian, 0.02),
        (3.1, ViscousForm::CentralForce, 0.05),
    ] {
        let ch = PeriodicChannel::new(H, ROWS, 4, re).expect("channel");
        let n = ch.len();
        let top: Vec<bool> = (0..n)
            .map(|i| ch.fixed[i] && ch.positions[i].y > 0.5 * H)
            .collect();
        let mut model = ImplicitViscosity::uniform(n, eta)
            .with_images(ch.images.clone())
            .with_form(form);
        assert!(ViscousTerm::<2>::wall_forces(&model).is_empty());
        ViscousTerm::<2>::record_wall_forces(&mut model, Some(&top));
        let mut u = ch.initial_velocity(0.0, V0);
        // Backward Euler is L-stable: large steps reach the steady state.
        let dt = 0.2 * H * H / NU;
        ch.advance(&mut model, RHO, 0.0, dt, 60, &mut u)
            .expect("advance");
        let f = ViscousTerm::<2>::wall_forces(&model);
        assert_eq!(f.len(), 2 * n);
        let (mut fx, mut fy) = (0.0, 0.0);
        for j in 0..n {
            if top[j] {
                fx += f[2 * j] * ch.l0 * ch.l0;
                fy += f[2 * j + 1] * ch.l0 * ch.l0;
            } else {
                assert_eq!((f[2 * j], f[2 * j + 1]), (0.0, 0.0), "particle {j}");
            }
        }
        let exact = eta * V0 / H * (4.0 * ch.l0);
        eprintln!(
            "r_e {re} l0, {form:?}: top-wall force ({fx:.4e}, {fy:.2e}) N/m, tau W = {exact:.4e} ({:+.2} %)",
            100.0 * (fx / exact - 1.0)
        );
        assert!(
            (fx / exact - 1.0).abs() < tolerance,
            "{form:?} at {re}: {fx} vs {exact}"
        );
        assert!(fy.abs() < 1e-6 * exact, "{form:?}: {fy}");
    }
}
