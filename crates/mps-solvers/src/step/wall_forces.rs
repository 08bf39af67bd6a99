//! The pair forces that recorded wall particles exert on the fluid in a step, gathered where
//! the step computes them: the viscous ones in the prediction, the pressure ones in the
//! correction.

use super::SemiImplicitStep;
use crate::viscous::ViscousTerm;
use nalgebra::SVector;

impl<const D: usize, W, V: ViscousTerm<D>, S, G, L, M> SemiImplicitStep<D, W, V, S, G, L, M> {
    /// Sets which fixed (wall) particles the step records the pair forces of
    /// ([`wall_forces`](Self::wall_forces)): `tally[j]` for particle `j` (one flag per
    /// particle); `None` records nothing (the default, which costs nothing).
    pub fn record_wall_forces(&mut self, tally: Option<&[bool]>) {
        self.wall_tally.clear();
        self.wall_tally.extend_from_slice(tally.unwrap_or(&[]));
        self.wall_force.clear();
        self.viscous.record_wall_forces(tally);
    }

    /// The pair forces (N; N/m in 2-D) that each recorded wall particle `j` exerted on the
    /// fluid in the last step, zero for the others (empty when nothing is recorded):
    ///
    /// ```text
    /// F_j = V [ sum_{i free} a_ij (u*_j - u*_i)  -  sum_{i fluid} g_ij (P_j - P^_i) ]
    /// ```
    ///
    /// with `V = l0^D`: the viscous pair terms of the prediction (at `r^k`, with its solution
    /// `u*` and coefficients, see [`ViscousTerm::wall_forces`]; viscous terms that do not
    /// record add nothing) and the pressure pair terms of the correction (at `r*`, with the
    /// step's gradient weights `g_ij` of row `i` and its reference pressure `P^_i`). Their sum
    /// over the particles of a body is the force the body exerts on the fluid, gathered where
    /// the step computes it rather than derived again afterwards.
    pub fn wall_forces(&self) -> &[SVector<f64, D>] {
        &self.wall_force
    }

    /// Adds the viscous and the pressure pair forces of the step into [`Self::wall_force`] (N).
    pub(super) fn gather_wall_forces(&mut self) {
        let volume = self.config.l0.powi(D as i32);
        let viscous = self.viscous.wall_forces();
        let pressure = &self.correction.wall_force;
        self.wall_force.clear();
        self.wall_force.extend((0..pressure.len()).map(|j| {
            let v = viscous
                .get(j * D..(j + 1) * D)
                .map_or(SVector::zeros(), SVector::<f64, D>::from_column_slice);
            (v + pressure[j]) * volume
        }));
    }
}
