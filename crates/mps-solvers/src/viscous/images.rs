//! Periodic images of the viscous models: a free image carries its source's velocity.

use super::*;

/// Marker for "not an image" in [`PeriodicImages`].
const NOT_IMAGE: u32 = u32::MAX;

/// Periodic images: particle `image` is a translated copy of particle `source` (both in the
/// positions and the neighbour list). A free (non-fixed) image carries its source's velocity: the
/// viscous models read `u[source]` through it, never compute a row for it, and write
/// `u[image] = u[source]` after the prediction. A fixed image is ordinary Dirichlet data.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PeriodicImages {
    source: Vec<u32>,
    images: Vec<(u32, u32)>,
}

impl PeriodicImages {
    /// Images over `n_particles` particles from `(image, source)` pairs. A source may not itself
    /// be an image, an image may appear once, and an image may not be its own source.
    pub fn new(n_particles: usize, pairs: &[(usize, usize)]) -> Result<Self, StepError> {
        if n_particles >= NOT_IMAGE as usize {
            return Err(StepError::Solver(SolverError::IndexOverflow {
                n: n_particles,
            }));
        }
        let mut source = vec![NOT_IMAGE; n_particles];
        let bad = |index: usize, reason: &'static str| StepError::InvalidInput {
            what: "periodic image pair",
            index,
            value: index as f64,
            reason,
        };
        for (k, &(im, src)) in pairs.iter().enumerate() {
            if im >= n_particles || src >= n_particles {
                return Err(bad(k, "image and source must be particle indices"));
            }
            if im == src {
                return Err(bad(k, "an image cannot be its own source"));
            }
            if source[im] != NOT_IMAGE {
                return Err(bad(k, "an image may appear only once"));
            }
            source[im] = src as u32;
        }
        for (k, &(_, src)) in pairs.iter().enumerate() {
            if source[src] != NOT_IMAGE {
                return Err(bad(k, "a source may not itself be an image"));
            }
        }
        Ok(Self {
            source,
            images: pairs.iter().map(|&(i, s)| (i as u32, s as u32)).collect(),
        })
    }

    /// Number of particles the table covers.
    pub fn n_particles(&self) -> usize {
        self.source.len()
    }

    /// Source of particle `i` if it is an image.
    pub fn source_of(&self, i: usize) -> Option<usize> {
        match self.source.get(i) {
            Some(&s) if s != NOT_IMAGE => Some(s as usize),
            _ => None,
        }
    }

    /// `(image, source)` pairs.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.images.iter().map(|&(i, s)| (i as usize, s as usize))
    }

    /// Copies `u[source]` into every free image (`fixed[image] == false`).
    pub fn refresh<T: Copy>(&self, fixed: &[bool], u: &mut [T]) {
        for &(im, src) in &self.images {
            if !fixed[im as usize] {
                u[im as usize] = u[src as usize];
            }
        }
    }
}

/// The particle whose velocity particle `j` carries: its source for a free image, else `j`.
#[inline]
pub(super) fn resolve(images: Option<&PeriodicImages>, fixed: &[bool], j: usize) -> usize {
    match images {
        Some(p) if !fixed[j] => p.source_of(j).unwrap_or(j),
        _ => j,
    }
}

/// Whether particle `i` gets a viscous row: free and not a (free) image.
#[inline]
pub(super) fn is_active(images: Option<&PeriodicImages>, fixed: &[bool], i: usize) -> bool {
    !fixed[i] && images.is_none_or(|p| p.source_of(i).is_none())
}
