//! Exactness properties of the MPS operators.

use mps_kernels::*;
use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;

/// A `side^D` lattice of unit spacing, each coordinate shifted by `eps * u` with `u` in [-1, 1)
/// from a simple deterministic generator seeded by `seed`.
fn lattice<const D: usize>(side: usize, eps: f64, seed: u64) -> Vec<SVector<f64, D>> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    regular_lattice::<D>([side; D], 1.0, SVector::zeros())
        .unwrap()
        .into_iter()
        .map(|p| p.map(|x| x + eps * next()))
        .collect()
}

struct Setup<const D: usize> {
    pos: Vec<SVector<f64, D>>,
    list: NeighborList,
}

impl<const D: usize> Setup<D> {
    fn new(pos: Vec<SVector<f64, D>>, radius: f64) -> Self {
        let list = NeighborSearch::<D>::new(radius)
            .unwrap()
            .build(&pos)
            .unwrap();
        Self { pos, list }
    }
    fn ctx<W: WeightFunction>(&self, w: W, re: f64) -> OperatorContext<'_, D, W> {
        let c = LatticeConstants::compute::<D, W>(&w, re, 1.0).unwrap();
        OperatorContext::new(&self.pos, &self.list, w, re, c).unwrap()
    }
    /// Indices of particles at least `margin` from the lattice boundary.
    fn interior(&self, side: usize, margin: f64) -> Vec<usize> {
        let hi = (side - 1) as f64 - margin;
        (0..self.pos.len())
            .filter(|&i| self.pos[i].iter().all(|&x| x >= margin && x <= hi))
            .collect()
    }
}

fn grad<const D: usize, W: WeightFunction, S: GradientScheme<D>>(
    ctx: &OperatorContext<'_, D, W>,
    s: &S,
    phi: &[f64],
) -> Vec<SVector<f64, D>> {
    let mut out = vec![SVector::zeros(); phi.len()];
    gradient(ctx, s, phi, &mut out).unwrap();
    out
}

fn lap<const D: usize, W: WeightFunction, S: LaplacianScheme<D>>(
    ctx: &OperatorContext<'_, D, W>,
    s: &S,
    phi: &[f64],
) -> Vec<f64> {
    let mut out = vec![0.0; phi.len()];
    laplacian(ctx, s, phi, &mut out).unwrap();
    out
}

fn constant_fields_have_zero_derivatives<const D: usize>(side: usize, eps: f64) {
    let s = Setup::<D>::new(lattice::<D>(side, eps, 3), 3.1);
    let ctx = s.ctx(InverseDistance, 3.1);
    let qctx = s.ctx(Quadratic, 3.1);
    let phi = vec![7.25; s.pos.len()];
    let coef: Vec<f64> = (0..s.pos.len()).map(|i| 1.0 + (i % 7) as f64).collect();
    for g in [
        grad(&ctx, &StandardGradient, &phi),
        grad(&ctx, &MinimumValue(StandardGradient), &phi),
        grad(&ctx, &CorrectedGradient, &phi),
        grad(&qctx, &LeastSquaresGradient, &phi),
    ] {
        assert!(g.iter().all(|v| v.norm() == 0.0));
    }
    for l in [
        lap(&ctx, &StandardLaplacian, &phi),
        lap(
            &ctx,
            &VariableCoefficientLaplacian { coefficient: &coef },
            &phi,
        ),
        lap(&qctx, &LeastSquaresLaplacian, &phi),
    ] {
        assert!(l.iter().all(|v| *v == 0.0));
    }
    let st = assemble_laplacian(&ctx, &StandardLaplacian).unwrap();
    let mut out = vec![1.0; phi.len()];
    st.apply(&phi, &mut out).unwrap();
    assert!(out.iter().all(|v| *v == 0.0));
}

#[test]
fn constants_2d_and_3d() {
    constant_fields_have_zero_derivatives::<2>(12, 0.0);
    constant_fields_have_zero_derivatives::<2>(12, 0.2);
    constant_fields_have_zero_derivatives::<3>(7, 0.2);
}

fn laplacian_of_square<const D: usize>(side: usize, re: f64) {
    let s = Setup::<D>::new(lattice::<D>(side, 0.0, 0), re);
    for_weights(&s, re, |ctx| {
        let phi: Vec<f64> = s.pos.iter().map(|p| p[0] * p[0]).collect();
        let l = lap(ctx, &StandardLaplacian, &phi);
        let interior = s.interior(side, re.ceil());
        assert!(!interior.is_empty());
        for &i in &interior {
            assert!(((l[i] - 2.0) / 2.0).abs() < 1e-10, "lap x^2 = {}", l[i]);
        }
    });
}

fn for_weights<const D: usize>(
    s: &Setup<D>,
    re: f64,
    mut f: impl FnMut(&OperatorContext<'_, D, InverseDistance>),
) {
    f(&s.ctx(InverseDistance, re));
}

#[test]
fn standard_laplacian_of_x_squared_is_two() {
    laplacian_of_square::<2>(16, 2.1);
    laplacian_of_square::<2>(16, 3.1);
    laplacian_of_square::<3>(10, 2.1);
    laplacian_of_square::<3>(10, 3.1);
    // other weights too
    let s = Setup::<3>::new(lattice::<3>(10, 0.0, 0), 3.1);
    for ctx in [s.ctx(Quadratic, 3.1)] {
        let phi: Vec<f64> = s.pos.iter().map(|p| p[2] * p[2]).collect();
        let l = lap(&ctx, &StandardLaplacian, &phi);
        for i in s.interior(10, 4.0) {
            assert!(((l[i] - 2.0) / 2.0).abs() < 1e-10);
        }
    }
    let ctx = s.ctx(WendlandC2, 3.1);
    let phi: Vec<f64> = s.pos.iter().map(|p| p[1] * p[1]).collect();
    let l = lap(&ctx, &StandardLaplacian, &phi);
    for i in s.interior(10, 4.0) {
        assert!(((l[i] - 2.0) / 2.0).abs() < 1e-10);
    }
}

fn linear_field_exact<const D: usize>(side: usize, eps: f64, seed: u64, coeffs: &[f64]) {
    let s = Setup::<D>::new(lattice::<D>(side, eps, seed), 3.1);
    let b = SVector::<f64, D>::from_fn(|k, _| coeffs[k]);
    let phi: Vec<f64> = s.pos.iter().map(|p| 3.0 + b.dot(p)).collect();
    let scale = b.norm().max(1e-300);
    let ctx21 = s.ctx(InverseDistance, 2.1);
    let cg = grad(&ctx21, &CorrectedGradient, &phi);
    let qctx = s.ctx(Quadratic, 3.1);
    let lg = grad(&qctx, &LeastSquaresGradient, &phi);
    for i in 0..s.pos.len() {
        assert!(
            (cg[i] - b).norm() / scale < 1e-10,
            "corrected {} vs {}",
            cg[i],
            b
        );
        assert!((lg[i] - b).norm() / scale < 1e-10, "lsq {} vs {}", lg[i], b);
    }
    // Velocity gradient of u = A x is A for the exact schemes, and div u = tr A.
    let a = SMatrix::<f64, D, D>::from_fn(|r, c| coeffs[(r + 2 * c) % coeffs.len()]);
    let u: Vec<SVector<f64, D>> = s.pos.iter().map(|p| a * p).collect();
    let mut l = vec![SMatrix::<f64, D, D>::zeros(); u.len()];
    velocity_gradient(&ctx21, &CorrectedGradient, &u, &mut l).unwrap();
    let mut div = vec![0.0; u.len()];
    divergence(&qctx, &LeastSquaresGradient, &u, &mut div).unwrap();
    for i in 0..u.len() {
        assert!((l[i] - a).norm() / a.norm() < 1e-10);
        assert!((div[i] - a.trace()).abs() / a.norm() < 1e-10);
    }
    // The standard scheme's direct divergence is bitwise the trace of its velocity gradient,
    // and the masked form leaves the rows it skips at zero.
    let mut ls = vec![SMatrix::<f64, D, D>::zeros(); u.len()];
    velocity_gradient(&ctx21, &StandardGradient, &u, &mut ls).unwrap();
    let mut ds = vec![f64::NAN; u.len()];
    divergence_where(&ctx21, &StandardGradient, &u, |i| i % 3 != 0, &mut ds).unwrap();
    for i in 0..u.len() {
        let expected = if i % 3 != 0 { ls[i].trace() } else { 0.0 };
        assert_eq!(ds[i].to_bits(), expected.to_bits(), "row {i}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    #[test]
    fn corrected_and_least_squares_reproduce_linear_fields_2d(
        eps in 0.0f64..=0.2, seed in 0u64..1000, c in prop::array::uniform3(-5.0f64..5.0)
    ) {
        linear_field_exact::<2>(10, eps, seed, &c);
    }

    #[test]
    fn corrected_and_least_squares_reproduce_linear_fields_3d(
        eps in 0.0f64..=0.2, seed in 0u64..1000, c in prop::array::uniform3(-5.0f64..5.0)
    ) {
        linear_field_exact::<3>(6, eps, seed, &c);
    }
}

#[test]
fn least_squares_is_exact_for_quadratics_on_disorder() {
    let s = Setup::<2>::new(lattice::<2>(14, 0.2, 11), 3.1);
    let ctx = s.ctx(Quadratic, 3.1);
    let f = |p: &SVector<f64, 2>| {
        1.0 + 2.0 * p[0] - p[1] + 0.5 * p[0] * p[0] + 0.3 * p[0] * p[1] - 0.7 * p[1] * p[1]
    };
    let phi: Vec<f64> = s.pos.iter().map(f).collect();
    let g = grad(&ctx, &LeastSquaresGradient, &phi);
    let l = lap(&ctx, &LeastSquaresLaplacian, &phi);
    for i in s.interior(14, 3.0) {
        let p = s.pos[i];
        let exact = SVector::<f64, 2>::new(2.0 + p[0] + 0.3 * p[1], -1.0 + 0.3 * p[0] - 1.4 * p[1]);
        assert!((g[i] - exact).norm() < 1e-9 * exact.norm().max(1.0));
        assert!((l[i] - (1.0 - 1.4)).abs() < 1e-9);
    }
}

#[test]
fn standard_stencils_are_symmetric() {
    let s = Setup::<3>::new(lattice::<3>(8, 0.2, 5), 3.1);
    let ctx = s.ctx(InverseDistance, 3.1);
    let st = assemble_laplacian(&ctx, &StandardLaplacian).unwrap();
    assert_eq!(st.asymmetry(), 0.0);
    let coef: Vec<f64> = (0..s.pos.len())
        .map(|i| 10f64.powi((i % 5) as i32 - 2))
        .collect();
    let vc =
        assemble_laplacian(&ctx, &VariableCoefficientLaplacian { coefficient: &coef }).unwrap();
    assert!(vc.asymmetry() < 1e-15);
    // the assembled stencil evaluates exactly what `laplacian` evaluates
    let phi: Vec<f64> = s
        .pos
        .iter()
        .map(|p| (p[0] * 0.3).sin() + p[1] * p[2])
        .collect();
    let mut a = vec![0.0; phi.len()];
    vc.apply(&phi, &mut a).unwrap();
    let b = lap(
        &ctx,
        &VariableCoefficientLaplacian { coefficient: &coef },
        &phi,
    );
    for i in 0..phi.len() {
        assert!((a[i] - b[i]).abs() <= 1e-12 * b[i].abs().max(1.0));
    }
    // a row exposes its (j, a_ij) pairs and its diagonal
    let row = st.row(100);
    assert_eq!(row.columns.len(), row.values.len());
    assert!((row.diagonal + row.values.iter().sum::<f64>()).abs() < 1e-12);
}

#[test]
fn number_density_and_equivalent_strain_rate() {
    let s = Setup::<2>::new(lattice::<2>(12, 0.0, 0), 2.1);
    let ctx = s.ctx(InverseDistance, 2.1);
    let mut n = vec![0.0; s.pos.len()];
    number_density(&ctx, &mut n).unwrap();
    let n0 = ctx.n0();
    for i in s.interior(12, 3.0) {
        assert!((n[i] - n0).abs() < 1e-12 * n0);
    }
    assert!(n[0] < n0); // corner particle lacks support
                        // simple shear u = (g y, 0): eps_xy = g/2, epsdot = sqrt(2/3 * 2 (g/2)^2) = g/sqrt(3)
    let g = 4.0;
    let l = SMatrix::<f64, 2, 2>::new(0.0, g, 0.0, 0.0);
    let e = equivalent_strain_rate(&strain_rate(&l));
    assert!((e - g / 3f64.sqrt()).abs() < 1e-14);
    // uniaxial extension (3-D, incompressible): diag(1, -1/2, -1/2) * r -> epsdot = r
    let l3 = SMatrix::<f64, 3, 3>::from_diagonal(&SVector::<f64, 3>::new(2.0, -1.0, -1.0));
    assert!((equivalent_strain_rate(&strain_rate(&l3)) - 2.0).abs() < 1e-14);
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let s = Setup::<3>::new(lattice::<3>(9, 0.15, 2), 3.1);
    let ctx = s.ctx(Quadratic, 3.1);
    let phi: Vec<f64> = s
        .pos
        .iter()
        .map(|p| (p[0] + 2.0 * p[1]).sin() * p[2])
        .collect();
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| {
                (
                    grad(&ctx, &LeastSquaresGradient, &phi),
                    lap(&ctx, &LeastSquaresLaplacian, &phi),
                )
            })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn operator_errors_are_typed() {
    let s = Setup::<2>::new(lattice::<2>(5, 0.0, 0), 2.1);
    let c = LatticeConstants::compute::<2, _>(&InverseDistance, 3.1, 1.0).unwrap();
    assert!(matches!(
        OperatorContext::new(&s.pos, &s.list, InverseDistance, 3.1, c),
        Err(KernelError::RadiusTooLarge { .. })
    ));
    let ctx = s.ctx(InverseDistance, 2.1);
    let mut out = vec![0.0; 3];
    assert!(matches!(
        laplacian(&ctx, &StandardLaplacian, &[0.0; 25], &mut out),
        Err(KernelError::LengthMismatch { .. })
    ));
    let mut out = vec![0.0; 25];
    assert!(laplacian(
        &ctx,
        &VariableCoefficientLaplacian {
            coefficient: &[1.0]
        },
        &[0.0; 25],
        &mut out
    )
    .is_err());
    assert!(OperatorContext::new(&s.pos[..3], &s.list, InverseDistance, 2.1, c).is_err());
}

#[test]
fn least_squares_direct_evaluation_matches_its_stencil() {
    let s = Setup::<3>::new(lattice::<3>(8, 0.2, 9), 3.1);
    let ctx = s.ctx(Quadratic, 3.1);
    let phi: Vec<f64> = s
        .pos
        .iter()
        .map(|p| (0.4 * p[0]).sin() * p[1] + p[2] * p[2])
        .collect();
    let direct = lap(&ctx, &LeastSquaresLaplacian, &phi);
    let st = assemble_laplacian(&ctx, &LeastSquaresLaplacian).unwrap();
    let mut via = vec![0.0; phi.len()];
    st.apply(&phi, &mut via).unwrap();
    let gd = grad(&ctx, &LeastSquaresGradient, &phi);
    let mut w = Vec::new();
    for i in 0..phi.len() {
        assert!(
            (direct[i] - via[i]).abs() <= 1e-9 * (1.0 + via[i].abs()),
            "{} vs {}",
            direct[i],
            via[i]
        );
        LeastSquaresGradient.row_weights(&ctx, i, &mut w);
        let from_stencil = ctx
            .list()
            .neighbors(i)
            .iter()
            .zip(&w)
            .fold(SVector::<f64, 3>::zeros(), |acc, (&j, g)| {
                acc + g * (phi[j as usize] - phi[i])
            });
        assert!((gd[i] - from_stencil).norm() <= 1e-9 * (1.0 + from_stencil.norm()));
    }
}

/// On a periodic lattice the operators see the same neighbourhood at the box edges as inside:
/// the gradient and Laplacian of `sin(2 pi x / L)` have the same relative error at every particle
/// (within rounding of the lattice positions), every row's displacements sum to zero (a full,
/// symmetric neighbourhood through the minimum image), and the number density is `n0`.
#[test]
fn periodic_operators_have_no_edge() {
    use mps_kernels::PeriodicBox;
    let (n, l0) = (24usize, 1.0 / 24.0);
    let pos = regular_lattice::<2>([n, n], l0, nalgebra::Vector2::repeat(0.5 * l0)).unwrap();
    let b = PeriodicBox::all(nalgebra::Vector2::zeros(), nalgebra::Vector2::repeat(1.0)).unwrap();
    let re = 3.1 * l0;
    let list = NeighborSearch::<2>::new(re)
        .unwrap()
        .with_periodic(b)
        .unwrap()
        .build(&pos)
        .unwrap();
    let c = LatticeConstants::compute::<2, _>(&InverseDistance, re, l0).unwrap();
    let ctx = OperatorContext::new(&pos, &list, InverseDistance, re, c).unwrap();
    assert!(ctx.periods().is_some());
    let mut nd = vec![0.0; pos.len()];
    number_density(&ctx, &mut nd).unwrap();
    for v in &nd {
        assert!((v - c.n0).abs() < 1e-9 * c.n0, "{v} vs {}", c.n0);
    }
    let k = 2.0 * std::f64::consts::PI;
    let phi: Vec<f64> = pos.iter().map(|p| (k * p.x).sin()).collect();
    let mut g = vec![nalgebra::Vector2::zeros(); pos.len()];
    gradient(&ctx, &CorrectedGradient, &phi, &mut g).unwrap();
    let mut lap = vec![0.0; pos.len()];
    laplacian(&ctx, &StandardLaplacian, &phi, &mut lap).unwrap();
    // Relative error of the amplitude, identical at every particle: the ratio to the exact
    // derivative is one number over the whole box (the seam included).
    let ratio_g: Vec<f64> = (0..pos.len())
        .filter(|&i| (k * pos[i].x).cos().abs() > 0.5)
        .map(|i| g[i].x / (k * (k * pos[i].x).cos()))
        .collect();
    let ratio_l: Vec<f64> = (0..pos.len())
        .filter(|&i| (k * pos[i].x).sin().abs() > 0.5)
        .map(|i| lap[i] / (-k * k * (k * pos[i].x).sin()))
        .collect();
    for r in [&ratio_g, &ratio_l] {
        let (lo, hi) = r
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi - lo < 1e-9, "spread {lo}..{hi}");
        assert!((lo - 1.0).abs() < 0.03, "amplitude ratio {lo}");
    }
    // Every row is the full symmetric lattice neighbourhood, seam or not.
    for i in 0..pos.len() {
        let d: nalgebra::Vector2<f64> = ctx
            .pairs(i)
            .filter(|p| p.w > 0.0)
            .fold(nalgebra::Vector2::zeros(), |a, p| a + p.r_ij);
        assert!(d.norm() < 1e-12, "row {i} is not symmetric: {d}");
        assert_eq!(ctx.displacement(i, i), nalgebra::Vector2::zeros());
    }
}

/// A particle with three nearly coplanar neighbours (a fragment at a free surface): the
/// corrected gradient would divide by the moment matrix's tiny out-of-plane eigenvalue and turn
/// a difference of 0.1 into a normal derivative of about 10; the degenerate row keeps the
/// standard stencil instead (`MAX_CORRECTION_CONDITION`). This is the mechanism of the
/// one-step strain-rate burst (3.4e5 1/s) behind the temperature spikes of the FSW runs.
#[test]
fn degenerate_neighbourhoods_keep_the_standard_gradient() {
    let pos = vec![
        SVector::<f64, 3>::new(0.0, 0.0, 0.0),
        SVector::<f64, 3>::new(0.65, 0.0, 0.0),
        SVector::<f64, 3>::new(0.0, 0.7, 0.0),
        SVector::<f64, 3>::new(0.5, 0.5, 0.01),
    ];
    let re = 2.1;
    let s = Setup::new(pos, re);
    let ctx = s.ctx(InverseDistance, re);
    let phi = [0.0, 0.0, 0.0, 0.1];
    let corrected = grad(&ctx, &CorrectedGradient, &phi);
    let standard = grad(&ctx, &StandardGradient, &phi);
    assert!(
        corrected[0].norm() < 1.0,
        "corrected gradient amplified: {:?}",
        corrected[0]
    );
    assert!((corrected[0] - standard[0]).norm() < 1e-12);
    // A full neighbourhood keeps the correction: exact for a linear field.
    let side = 7;
    let s = Setup::new(lattice::<3>(side, 0.1, 3), re);
    let ctx = s.ctx(InverseDistance, re);
    let phi: Vec<f64> = s
        .pos
        .iter()
        .map(|x| 2.0 * x[0] - x[1] + 0.5 * x[2])
        .collect();
    let g = grad(&ctx, &CorrectedGradient, &phi);
    for i in s.interior(side, 2.5) {
        assert!((g[i] - SVector::<f64, 3>::new(2.0, -1.0, 0.5)).norm() < 1e-9);
    }
}
