//! Particle regularisation: what the semi-implicit step does to the particle distribution beyond
//! advecting it, so that the particles keep sampling the continuum evenly.
//!
//! A [`Regularisation`] has two hooks in [`SemiImplicitStep`](crate::SemiImplicitStep):
//!
//! 1. [`Regularisation::at_predicted_positions`], at `r*` after the viscous prediction and
//!    advection, before the number density and the pressure solve (where MPS-Basic places its
//!    collision model);
//! 2. [`Regularisation::after_correction`], after the pressure correction `u^{k+1}, r^{k+1}`,
//!    before the step's checks (where particle shifting belongs: it acts on the final state of
//!    the step and corrects every carried field by a Taylor expansion).
//!
//! The implementations:
//!
//! - [`NoRegularisation`] does nothing;
//! - [`Collision`] is pairwise anti-penetration (Koshizuka et al.; MPS-Basic), first hook;
//! - [`ParticleShifting`] is Fickian particle shifting (Xu, Stansby & Laurence 2009; Lind et al.
//!   2012) with the free-surface treatment of Khayyer, Gotoh & Shimizu (2017) and first-order
//!   Taylor correction of the carried fields, second hook (see [`shifting`]).
//!
//! [`ParticleRegularisation`] is the choice the step's [`StepConfig`](crate::StepConfig) holds
//! (a plain `Copy` value, so that scene files can select it); it dispatches to the three.
//!
//! Fields the step does not own (temperature, tracers, any per-particle scalar or vector) are
//! registered in [`CarriedFields`] and passed to
//! [`SemiImplicitStep::step_with`](crate::SemiImplicitStep::step_with); the shifting corrects
//! them like the velocity.

pub mod collision;
pub mod shifting;

pub use collision::Collision;
pub use shifting::{ParticleShifting, ShiftCoefficient};

use crate::error::{check_len, StepError};
use crate::particles::Particles;
use mps_kernels::{LatticeConstants, NeighborList, OperatorContext, WeightFunction};
use nalgebra::SVector;

/// What a regularisation may use from the step: the neighbour list (valid for the current
/// positions, radius at least every effective radius; minimum-image on a periodic list), the
/// weight and the gradient and number-density radii with their lattice constants, the spacing,
/// the time step and, after the pressure solve, the free-surface flags.
#[derive(Debug, Clone, Copy)]
pub struct RegularisationInput<'s, W> {
    /// The step's neighbour list.
    pub list: &'s NeighborList,
    /// The weight function.
    pub weight: W,
    /// Effective radius of the gradient (m) and its lattice constants.
    pub gradient: (f64, LatticeConstants),
    /// Effective radius of the number density (m) and its lattice constants.
    pub density: (f64, LatticeConstants),
    /// Free-surface flags of this step (detected at `r*`); `None` before the detection
    /// (first hook).
    pub surface: Option<&'s [bool]>,
    /// Initial particle spacing `l0` (m).
    pub l0: f64,
    /// Time step `dt` (s).
    pub dt: f64,
}

impl<W: WeightFunction> RegularisationInput<'_, W> {
    /// The operator context of the radius and lattice constants `(r_e, c)` at `positions`.
    fn context<'p, const D: usize>(
        &'p self,
        positions: &'p [SVector<f64, D>],
        (r_e, c): (f64, LatticeConstants),
    ) -> Result<OperatorContext<'p, D, W>, StepError> {
        Ok(OperatorContext::new(
            positions,
            self.list,
            self.weight,
            r_e,
            c,
        )?)
    }
    /// The operator context of the gradient radius at `positions`.
    pub fn gradient_context<'p, const D: usize>(
        &'p self,
        positions: &'p [SVector<f64, D>],
    ) -> Result<OperatorContext<'p, D, W>, StepError> {
        self.context(positions, self.gradient)
    }
    /// The operator context of the number-density radius at `positions`.
    pub fn density_context<'p, const D: usize>(
        &'p self,
        positions: &'p [SVector<f64, D>],
    ) -> Result<OperatorContext<'p, D, W>, StepError> {
        self.context(positions, self.density)
    }
}

/// What a regularisation did in one step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RegularisationStats {
    /// Particle pairs that collided ([`Collision`]).
    pub collisions: usize,
    /// Particles moved by the shifting ([`ParticleShifting`]).
    pub shifted: usize,
    /// Shifts cut back to the bound `max_shift l0`.
    pub limited: usize,
    /// Largest shift `|delta r_i|` (m).
    pub max_shift: f64,
    /// Mean shift over the free (fluid) particles (m), summed in particle order.
    pub mean_shift: f64,
}

impl RegularisationStats {
    /// The statistics of two hooks of one step together: counts and mean shifts added (only one
    /// hook of a model shifts), the larger largest shift.
    pub fn merge(self, other: Self) -> Self {
        Self {
            collisions: self.collisions + other.collisions,
            shifted: self.shifted + other.shifted,
            limited: self.limited + other.limited,
            max_shift: self.max_shift.max(other.max_shift),
            mean_shift: self.mean_shift + other.mean_shift,
        }
    }
}

/// Scratch buffers of the regularisations, kept by the step between calls.
#[derive(Debug, Clone, Default)]
pub struct RegularisationWork<const D: usize> {
    pub(crate) vectors: Vec<SVector<f64, D>>,
    pub(crate) shift: Vec<SVector<f64, D>>,
    pub(crate) near_surface: Vec<bool>,
    pub(crate) coef: Vec<f64>,
    pub(crate) scalars: Vec<f64>,
}

/// Per-particle fields carried by the particles besides velocity and pressure (temperature,
/// tracers, ...), registered by the caller of
/// [`SemiImplicitStep::step_with`](crate::SemiImplicitStep::step_with). A regularisation that
/// moves particles corrects them (see [`shifting`]); each must hold one value per particle.
///
/// ```
/// use mps_solvers::CarriedFields;
/// let mut temperature = vec![293.0; 4];
/// let mut tracer = vec![nalgebra::Vector2::new(1.0, 0.0); 4];
/// let fields = CarriedFields::<2>::new()
///     .scalar("temperature", &mut temperature)
///     .vector("tracer", &mut tracer);
/// assert_eq!(fields.len(), 2);
/// ```
#[derive(Debug, Default)]
pub struct CarriedFields<'f, const D: usize> {
    pub(crate) scalars: FieldList<'f, f64>,
    pub(crate) vectors: FieldList<'f, SVector<f64, D>>,
}

/// Fields held in place up to four, the rest on the heap: the few fields a step carries are
/// registered without an allocation.
#[derive(Debug)]
pub(crate) struct FieldList<'f, T> {
    inline: [Option<(&'static str, &'f mut [T])>; 4],
    spill: Vec<(&'static str, &'f mut [T])>,
}

impl<T> Default for FieldList<'_, T> {
    fn default() -> Self {
        Self {
            inline: [None, None, None, None],
            spill: Vec::new(),
        }
    }
}

impl<'f, T> FieldList<'f, T> {
    /// Appends the field `name`.
    fn push(&mut self, name: &'static str, field: &'f mut [T]) {
        match self.inline.iter_mut().find(|slot| slot.is_none()) {
            Some(slot) => *slot = Some((name, field)),
            None => self.spill.push((name, field)),
        }
    }

    /// The number of fields.
    pub(crate) fn len(&self) -> usize {
        self.inline.iter().flatten().count() + self.spill.len()
    }

    /// The fields in the order they were added.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &(&'static str, &'f mut [T])> {
        self.inline.iter().flatten().chain(self.spill.iter())
    }

    /// The fields in the order they were added, mutably.
    pub(crate) fn iter_mut(&mut self) -> impl Iterator<Item = &mut (&'static str, &'f mut [T])> {
        self.inline
            .iter_mut()
            .flatten()
            .chain(self.spill.iter_mut())
    }
}

impl<'f, const D: usize> CarriedFields<'f, D> {
    /// No fields.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds the scalar field `name` (one value per particle, any unit).
    pub fn scalar(mut self, name: &'static str, field: &'f mut [f64]) -> Self {
        self.scalars.push(name, field);
        self
    }
    /// Adds the vector field `name` (one value per particle, any unit).
    pub fn vector(mut self, name: &'static str, field: &'f mut [SVector<f64, D>]) -> Self {
        self.vectors.push(name, field);
        self
    }
    /// Number of registered fields.
    pub fn len(&self) -> usize {
        self.scalars.len() + self.vectors.len()
    }
    /// Whether no field is registered.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Checks that every field has `n` entries.
    pub fn validate(&self, n: usize) -> Result<(), StepError> {
        for (name, f) in self.scalars.iter() {
            check_len(name, n, f.len())?;
        }
        for (name, f) in self.vectors.iter() {
            check_len(name, n, f.len())?;
        }
        Ok(())
    }
}

/// A particle regularisation with its two hooks in the step (module docs). Both default to doing
/// nothing. Implementations must keep the particle count and kinds, never move or change a fixed
/// (wall, dummy, tool) particle, and be deterministic for any thread count.
pub trait Regularisation<const D: usize> {
    /// Short name for reports.
    fn name(&self) -> &'static str;

    /// Checks the parameters.
    fn validate(&self) -> Result<(), StepError>;

    /// Whether [`after_correction`](Self::after_correction) does anything (lets the step skip
    /// the neighbour-list check it needs).
    fn acts_after_correction(&self) -> bool {
        false
    }

    /// First hook, at the predicted positions `r*` (before the number density).
    fn at_predicted_positions<W: WeightFunction>(
        &self,
        input: &RegularisationInput<'_, W>,
        p: &mut Particles<D>,
        work: &mut RegularisationWork<D>,
    ) -> Result<RegularisationStats, StepError> {
        let _ = (input, p, work);
        Ok(RegularisationStats::default())
    }

    /// Second hook, after the pressure correction (before the step's checks); `carried` are the
    /// caller's extra fields.
    fn after_correction<W: WeightFunction>(
        &self,
        input: &RegularisationInput<'_, W>,
        p: &mut Particles<D>,
        carried: &mut CarriedFields<'_, D>,
        work: &mut RegularisationWork<D>,
    ) -> Result<RegularisationStats, StepError> {
        let _ = (input, p, carried, work);
        Ok(RegularisationStats::default())
    }
}

/// No regularisation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NoRegularisation;

impl<const D: usize> Regularisation<D> for NoRegularisation {
    fn name(&self) -> &'static str {
        "none"
    }
    fn validate(&self) -> Result<(), StepError> {
        Ok(())
    }
}

/// The regularisation of a [`StepConfig`](crate::StepConfig): one of the three models.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(
        from = "crate::serde_repr::RegularisationForm",
        into = "crate::serde_repr::RegularisationForm"
    )
)]
pub enum ParticleRegularisation {
    /// [`NoRegularisation`] (the default).
    #[default]
    None,
    /// [`Collision`] at `r*`.
    Collision(Collision),
    /// [`ParticleShifting`] after the correction.
    Shifting(ParticleShifting),
}

impl<const D: usize> Regularisation<D> for ParticleRegularisation {
    fn name(&self) -> &'static str {
        match self {
            Self::None => <NoRegularisation as Regularisation<D>>::name(&NoRegularisation),
            Self::Collision(c) => <Collision as Regularisation<D>>::name(c),
            Self::Shifting(s) => <ParticleShifting as Regularisation<D>>::name(s),
        }
    }
    fn validate(&self) -> Result<(), StepError> {
        match self {
            Self::None => Ok(()),
            Self::Collision(c) => <Collision as Regularisation<D>>::validate(c),
            Self::Shifting(s) => <ParticleShifting as Regularisation<D>>::validate(s),
        }
    }
    fn acts_after_correction(&self) -> bool {
        matches!(self, Self::Shifting(_))
    }
    fn at_predicted_positions<W: WeightFunction>(
        &self,
        input: &RegularisationInput<'_, W>,
        p: &mut Particles<D>,
        work: &mut RegularisationWork<D>,
    ) -> Result<RegularisationStats, StepError> {
        match self {
            Self::Collision(c) => c.at_predicted_positions(input, p, work),
            Self::None | Self::Shifting(_) => Ok(RegularisationStats::default()),
        }
    }
    fn after_correction<W: WeightFunction>(
        &self,
        input: &RegularisationInput<'_, W>,
        p: &mut Particles<D>,
        carried: &mut CarriedFields<'_, D>,
        work: &mut RegularisationWork<D>,
    ) -> Result<RegularisationStats, StepError> {
        match self {
            Self::Shifting(s) => s.after_correction(input, p, carried, work),
            Self::None | Self::Collision(_) => Ok(RegularisationStats::default()),
        }
    }
}
