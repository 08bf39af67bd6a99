//! The FSW scenes' particle regularisation keys (`physics.regularisation`,
//! `physics.max_shift_over_l0`, `physics.shift_coefficient`): what each selects, and that a bad
//! value is refused naming its key.

use mps_fsw::fsw_case::{FswPhysics, SceneConfig};
use mps_fsw::mps_solvers::{ParticleRegularisation, ParticleShifting, ShiftCoefficient};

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
        physics("regularisation = \"none\"").unwrap().regularisation,
        ParticleRegularisation::None
    );
    assert!(matches!(
        physics("regularisation = \"collision\"")
            .unwrap()
            .regularisation,
        ParticleRegularisation::Collision(_)
    ));
    assert_eq!(
        physics("regularisation = \"shifting\"")
            .unwrap()
            .regularisation,
        ParticleRegularisation::Shifting(ParticleShifting::default())
    );
    let r =
        physics("regularisation = \"shifting\"\nmax_shift_over_l0 = 0.05\nshift_coefficient = 0.1")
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
    // No key: the FSW default.
    assert_eq!(
        physics("heat = true").unwrap().regularisation,
        FswPhysics::default().regularisation
    );
}

#[test]
fn bad_regularisation_values_name_their_key() {
    for (lines, key) in [
        ("regularisation = \"smoothing\"", "regularisation"),
        ("regularisation = 1", "regularisation"),
        (
            "regularisation = \"shifting\"\nmax_shift_over_l0 = 0.9",
            "physics.max_shift_over_l0",
        ),
        (
            "regularisation = \"shifting\"\nmax_shift_over_l0 = -0.1",
            "physics.max_shift_over_l0",
        ),
        (
            "regularisation = \"shifting\"\nshift_coefficient = 2.0",
            "physics.shift_coefficient",
        ),
        (
            "regularisation = \"none\"\nmax_shift_over_l0 = 0.1",
            "physics.max_shift_over_l0",
        ),
        (
            "regularisation = \"collision\"\nshift_coefficient = 0.2",
            "physics.shift_coefficient",
        ),
        ("max_shift = 0.1", "max_shift"),
    ] {
        let e = physics(lines).expect_err(lines);
        assert!(e.contains(key), "{lines}: {e}");
    }
}
