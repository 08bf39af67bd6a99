//! The scene-file forms of the two enums whose variant without data must still refuse unknown
//! keys (feature `serde`). serde ignores the other keys of a unit variant in a `kind`-tagged
//! table (`{ kind = "none", max_shift = 0.1 }` would pass silently); an empty struct variant
//! refuses them. Each form converts to and from its public type and holds nothing else.

use crate::{Collision, ParticleRegularisation, ParticleShifting, SecondaryCriterion};
use serde::{Deserialize, Serialize};

/// [`ParticleRegularisation`] as a scene file spells it.
#[derive(Clone, Copy, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum RegularisationForm {
    None {},
    Collision(Collision),
    Shifting(ParticleShifting),
}

impl From<RegularisationForm> for ParticleRegularisation {
    fn from(f: RegularisationForm) -> Self {
        match f {
            RegularisationForm::None {} => Self::None,
            RegularisationForm::Collision(c) => Self::Collision(c),
            RegularisationForm::Shifting(s) => Self::Shifting(s),
        }
    }
}

impl From<ParticleRegularisation> for RegularisationForm {
    fn from(r: ParticleRegularisation) -> Self {
        match r {
            ParticleRegularisation::None => Self::None {},
            ParticleRegularisation::Collision(c) => Self::Collision(c),
            ParticleRegularisation::Shifting(s) => Self::Shifting(s),
        }
    }
}

/// [`SecondaryCriterion`] as a scene file spells it.
#[derive(Clone, Copy, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum SecondaryForm {
    None {},
    NeighborCount { ratio: f64 },
    Asymmetry { threshold: f64 },
}

impl From<SecondaryForm> for SecondaryCriterion {
    fn from(f: SecondaryForm) -> Self {
        match f {
            SecondaryForm::None {} => Self::None,
            SecondaryForm::NeighborCount { ratio } => Self::NeighborCount { ratio },
            SecondaryForm::Asymmetry { threshold } => Self::Asymmetry { threshold },
        }
    }
}

impl From<SecondaryCriterion> for SecondaryForm {
    fn from(c: SecondaryCriterion) -> Self {
        match c {
            SecondaryCriterion::None => Self::None {},
            SecondaryCriterion::NeighborCount { ratio } => Self::NeighborCount { ratio },
            SecondaryCriterion::Asymmetry { threshold } => Self::Asymmetry { threshold },
        }
    }
}
