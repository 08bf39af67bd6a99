//! The periodic 2-D Taylor–Green vortex at Re = 100 through the real semi-implicit step
//! (`mps_solvers::taylor_green`), reduced resolution `N = 32` (the full study, N = 32, 48 and 64, is
//! `cargo run --release --features examples --example taylor_green`, written to `docs/taylor_green.md`).

use mps_solvers::taylor_green::TaylorGreen;
use mps_solvers::*;

/// With particle shifting the velocity amplitude follows `exp(-8 pi^2 t / Re)` within 2 % at
/// `t = 1` and the kinetic energy its square within 4 %, and the particles stay even: from
/// `t = 0.3` on no point of the box is farther than `l0` from a particle (no hole the size of one
/// missing particle), and during the initial strain transient (`t` about 0.2, when the lattice
/// is first stretched across the stagnation points) the largest gap stays below `1.1 l0`.
/// Without shifting the same case fails: the particles crowd onto the stagnation streamlines,
/// holes of more than `2 l0` open and the step runs away well before `t = 1`.
#[test]
fn taylor_green_vortex_needs_and_passes_with_shifting() {
    let shifted = TaylorGreen::new(
        32,
        ParticleRegularisation::Shifting(ParticleShifting::default()),
    )
    .run(16)
    .unwrap();
    let end = shifted.last();
    eprintln!(
        "shifting: t = {:.3}, amplitude error {:+.4}, energy error {:+.4}, largest gap {:.3} l0 \
         (worst {:.3}), empty l0 cells {}, {:.1} s",
        end.time,
        end.amplitude_error,
        end.energy_error,
        end.largest_gap,
        shifted.max_gap(),
        end.empty_cells,
        shifted.seconds
    );
    assert!(shifted.failure.is_none(), "{:?}", shifted.failure);
    assert!((end.time - 1.0).abs() < 1e-9);
    assert!(
        end.amplitude_error.abs() < 0.02,
        "amplitude {}",
        end.amplitude_error
    );
    assert!(end.energy_error.abs() < 0.04, "energy {}", end.energy_error);
    assert!(
        shifted.max_gap() < 1.1,
        "largest gap {} l0",
        shifted.max_gap()
    );
    let late = shifted
        .samples
        .iter()
        .filter(|s| s.time >= 0.3)
        .map(|s| s.largest_gap)
        .fold(0.0, f64::max);
    assert!(late < 1.0, "largest gap after t = 0.3: {late} l0");
    assert!(shifted.max_shift > 0.0 && shifted.max_shift <= 0.1 / 32.0 * (1.0 + 1e-12));

    let plain = TaylorGreen::new(32, ParticleRegularisation::None)
        .run(4)
        .unwrap();
    let (t_fail, _) = plain
        .failure
        .as_ref()
        .expect("the unshifted vortex must fail");
    eprintln!(
        "no shifting: failed at t = {t_fail:.3}, largest gap before {:.3} l0",
        plain.max_gap()
    );
    assert!(*t_fail < 0.5, "failed only at t = {t_fail}");
    // The unshifted vortex opens a hole wider than a spacing before it fails (the shifted one
    // stays below 1 l0 above).
    assert!(
        plain.max_gap() > 1.0,
        "largest gap without shifting {}",
        plain.max_gap()
    );
}
