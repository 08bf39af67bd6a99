//! The choices of the implicit viscous solve: the pair form of the viscous force and the
//! initial guess.

use nalgebra::SVector;

/// Initial guess of the implicit viscous solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ViscousWarmStart {
    /// The current velocity `u^k`.
    Current,
    /// The previous step's predicted velocity `u*^{k-1}` of each particle (the current velocity
    /// on the first step or when the particle count changed). The default: at large
    /// `nu dt / l0^2` the prediction is a nearly steady viscous flow that changes little from
    /// step to step, while `u^k` carries the last pressure correction; on the FSW case this
    /// saves about 35 % of the iterations (56.6 to 36.7 per step over the first 60 steps of
    /// Model 1) with the same results.
    #[default]
    PreviousPrediction,
}

/// Discretisation of the viscous term `div(sigma_visc)` of the implicit prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum ViscousForm {
    /// The MPS Laplacian of every component (Koshizuka & Oka 1996; the paper's scheme):
    /// `sum_j a_ij (u_j - u_i)`, which approximates `div(eta grad u)`. Pair forces along
    /// `u_j - u_i` conserve linear momentum but not angular momentum (a rigidly rotating
    /// neighbourhood is "sheared"), and with a variable viscosity the term
    /// `grad(u)^T grad(eta)` of the Newtonian stress is missing.
    #[default]
    Laplacian,
    /// The central-force (pair-projected) form
    /// `(d + 2) sum_j a_ij e_ij (e_ij . (u_j - u_i))`, `e_ij = (x_j - x_i)/|x_j - x_i|`
    /// (the pair viscous force of Espanol & Revenga 2003 and Monaghan 2005): every pair force acts
    /// along the line of centres, so angular momentum is conserved and a rigid rotation exerts no
    /// force. For a smooth field it approximates `div(eta (grad u + grad u^T + (div u) I))`
    /// (isotropic averages of `e e^T` against `(e . grad u . e) e`: a factor `1/(d+2)` times
    /// `lap u + 2 grad div u`), i.e. `div(2 eta D)` for incompressible flow: the full Newtonian
    /// stress with a variable viscosity. The `D` components are coupled: one system of `D n`
    /// unknowns with `D x D` pair blocks, still symmetric positive definite.
    CentralForce,
}

impl ViscousForm {
    /// The factor on the Laplacian's pair coefficient `a_ij`: 1 for the Laplacian, `d + 2`
    /// for the central form (`d` the dimension).
    pub fn coefficient_factor(self, d: usize) -> f64 {
        match self {
            Self::Laplacian => 1.0,
            Self::CentralForce => (d + 2) as f64,
        }
    }

    /// The velocity difference `du = u_j - u_i` of a pair as the form's pair force acts on it:
    /// `du` for the Laplacian, `e_ij (e_ij . du)` for the central form, with
    /// `e_ij = r_ij / r`, `r_ij = x_j - x_i` and `r = |r_ij|` (m; zero for coincident
    /// particles, `r = 0`). The viscous pair force is this times
    /// [`coefficient_factor`](Self::coefficient_factor)` a_ij`, its work rate that force dotted
    /// with `du`.
    pub fn pair_projection<const D: usize>(
        self,
        r_ij: &SVector<f64, D>,
        r: f64,
        du: &SVector<f64, D>,
    ) -> SVector<f64, D> {
        match self {
            Self::Laplacian => *du,
            Self::CentralForce if r > 0.0 => {
                let e = r_ij / r;
                e * e.dot(du)
            }
            Self::CentralForce => SVector::zeros(),
        }
    }

    /// The form's name as a scene file spells it (`"laplacian"`, `"central_force"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Laplacian => "laplacian",
            Self::CentralForce => "central_force",
        }
    }
}
