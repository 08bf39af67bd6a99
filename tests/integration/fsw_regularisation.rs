//! The FSW scenes' particle regularisation key (`physics.regularisation`, a table tagged by
//! `kind` that deserialises into `ParticleRegularisation` itself): what each selects, and that a
//! bad value is refused naming its key.

use mps_fsw::fsw_case::{FswPhysics, SceneConfig};
use mps_fsw::mps_solvers::{Collision, ParticleRegularisation, ParticleShifting, ShiftCoefficient};

const QUICK: &str = include_str!("../../scenes/quick.toml");

/// The physics of `QUICK` with `lines` in its `[physics]` table, or the error message.
fn physics(lines: &str) -> Result<FswPhysics, String> {
    let text = format!("{QUICK}\n[physics]\n{lines}\n");
    SceneConfig::parse(&text, "quick.toml")
        .map_err(|e| e.to_string())?
        .validate("quick.toml")
        .map(|s| s.physics)
        .map_err(|e| e.to_string())
}

#[test]
fn regularisation_keys_select_the_model() {
    assert_eq!(
        physics("regularisation = { kind = \"none\" }")
            .unwrap()
            .regularisation,
        ParticleRegularisation::None
    );
    assert_eq!(
        physics("regularisation = { kind = \"collision\" }")
            .unwrap()
            .regularisation,
        ParticleRegularisation::Collision(Collision::default())
    );
    assert_eq!(
        physics("regularisation = { kind = \"collision\", restitution = 0.5 }")
            .unwrap()
            .regularisation,
        ParticleRegularisation::Collision(Collision {
            restitution: 0.5,
            ..Collision::default()
        })
    );
    assert_eq!(
        physics("regularisation = { kind = \"shifting\" }")
            .unwrap()
            .regularisation,
        ParticleRegularisation::Shifting(ParticleShifting::default())
    );
    let r = physics(
        "regularisation = { kind = \"shifting\", max_shift = 0.05, coefficient = { kind = \"spacing\", a = 0.1 } }",
    )
    .unwrap()
    .regularisation;
    assert_eq!(
        r,
        ParticleRegularisation::Shifting(ParticleShifting {
            coefficient: ShiftCoefficient::Spacing { a: 0.1 },
            max_shift: 0.05,
            ..ParticleShifting::default()
        })
    );
    // The same as a sub-table.
    let r = physics(
        "[physics.regularisation]\nkind = \"shifting\"\nmax_shift = 0.05\ncoefficient = { kind = \"velocity\", a = 2.0 }",
    )
    .unwrap()
    .regularisation;
    assert_eq!(
        r,
        ParticleRegularisation::Shifting(ParticleShifting {
            coefficient: ShiftCoefficient::Velocity { a: 2.0 },
            max_shift: 0.05,
            ..ParticleShifting::default()
        })
    );
    let s = physics(
        "surface = { beta = 0.95, secondary = { kind = \"asymmetry\", threshold = 0.15 } }",
    )
    .unwrap()
    .surface;
    assert_eq!(s.beta, 0.95);
    assert_eq!(
        s.secondary,
        mps_fsw::mps_solvers::SecondaryCriterion::Asymmetry { threshold: 0.15 }
    );
    // No key: the FSW default.
    assert_eq!(
        physics("heat = true").unwrap().regularisation,
        FswPhysics::default().regularisation
    );
}

#[test]
fn bad_regularisation_values_name_their_key() {
    for (lines, key) in [
        ("regularisation = { kind = \"smoothing\" }", "smoothing"),
        ("regularisation = \"shifting\"", "regularisation"),
        ("regularisation = 1", "regularisation"),
        (
            "regularisation = { kind = \"shifting\", max_shift = 0.9 }",
            "physics.regularisation.max_shift",
        ),
        (
            "regularisation = { kind = \"shifting\", max_shift = -0.1 }",
            "physics.regularisation.max_shift",
        ),
        (
            "regularisation = { kind = \"shifting\", coefficient = { kind = \"spacing\", a = 2.0 } }",
            "physics.regularisation.coefficient.a",
        ),
        // A shifting parameter without shifting is a typo, not a silent no-op.
        (
            "regularisation = { kind = \"none\", max_shift = 0.1 }",
            "max_shift",
        ),
        (
            "regularisation = { kind = \"collision\", max_shift = 0.1 }",
            "max_shift",
        ),
        (
            "regularisation = { kind = \"collision\", restitution = 1.5 }",
            "physics.regularisation.restitution",
        ),
        ("max_shift = 0.1", "max_shift"),
        // The flat keys of earlier versions: refused, with the new spelling.
        ("regularisation = \"shifting\"", "kind = \"shifting\""),
        ("max_shift_over_l0 = 0.1", "regularisation = { kind = \"shifting\", max_shift"),
        ("pressure_relaxation = 0.1", "pressure_source = { kind"),
        ("surface_asymmetry = 0.1", "secondary = { kind = \"asymmetry\""),
        // The free-surface detection's table follows the same rules.
        (
            "surface = { secondary = { kind = \"none\", threshold = 0.1 } }",
            "threshold",
        ),
        (
            "surface = { secondary = { kind = \"asymmetry\", threshold = 2.0 } }",
            "physics.surface.secondary.threshold",
        ),
    ] {
        let e = physics(lines).expect_err(lines);
        assert!(e.contains(key), "{lines}: {e}");
    }
}
