//! An incompressible fluid in a closed box has no pressure reference: the step says so (with the
//! fix) instead of silently setting P = 0 everywhere; with a compressibility it runs.

use crate::common::plain_step;
use mps_solvers::*;
use nalgebra::Vector2;

/// A 6 x 6 fluid block closed on all four sides by two wall and two dummy layers.
fn closed_box(l0: f64) -> Particles<2> {
    let mut p = Particles::new();
    let n = 6i32;
    for i in -4..n + 4 {
        for j in -4..n + 4 {
            let outside = (-i).max(i - (n - 1)).max(-j).max(j - (n - 1));
            let kind = match outside {
                d if d <= 0 => ParticleKind::Fluid,
                1 | 2 => ParticleKind::Wall,
                _ => ParticleKind::Dummy,
            };
            let x = Vector2::new(i as f64 * l0, j as f64 * l0);
            p.push(kind, x, Vector2::zeros());
        }
    }
    p
}

fn step_with(compressibility: f64, l0: f64) -> Result<StepReport, StepError> {
    let mut config = StepConfig::new(
        l0,
        1000.0,
        Vector2::new(0.0, -9.81),
        TimeStepControl::Fixed(1e-3),
    );
    config.pressure.compressibility = compressibility;
    let mut step = plain_step(config)?;
    let mut p = closed_box(l0);
    step.step(&mut p)
}

#[test]
fn incompressible_closed_domain_is_an_error_naming_the_fix() {
    let l0 = 0.01;
    match step_with(0.0, l0) {
        Err(e @ StepError::ClosedDomain { unknowns }) => {
            // 36 fluid and 64 wall particles (the dummies take no part).
            assert_eq!(unknowns, 100);
            assert!(e.to_string().contains("compressibility"), "{e}");
        }
        other => panic!("expected ClosedDomain, got {other:?}"),
    }
    let report = step_with(0.45e-9, l0).expect("a compressible closed box runs");
    assert_eq!(report.pressure.isolated, 0);
    assert_eq!(report.pressure.unknowns, 100);
}
