//! The contact condition between tool and workpiece: the paper's **sticking** contact (the
//! default), a constant **slip** ratio, and **Coulomb** friction capped by the yield shear
//! stress, all through the contact-state variable of Schmidt, Hattel & Wert ("An analytical
//! model for the heat generation in friction stir welding", Modelling Simul. Mater. Sci. Eng.
//! 12 (2004) 143–157):
//!
//! ```text
//! delta = v_matrix / v_tool        1: sticking, 0: sliding, between: partial sliding/sticking
//! ```
//!
//! the ratio of the workpiece's tangential velocity at the contact to the tool's. A sticking
//! model over-predicts torque and heat (Colegrove & Shercliff, "3-Dimensional CFD modelling of
//! flow round a threaded friction stir welding tool profile", J. Mater. Process. Technol. 169
//! (2005) 320–327, who introduce slip for that reason).
//!
//! # In the particle model
//!
//! The tool particles are walls whose prescribed velocity the workpiece sees (no-slip on the
//! first wall layer). With a contact state `delta_j` per tool particle the prescribed velocity
//! becomes
//!
//! ```text
//! u_j = v_T(t) + delta_j (omega a x (x_j - o(t)) + u_thread)
//! ```
//!
//! (translation `v_T` unchanged: the tool still pushes the metal ahead of it; the rotation and
//! the thread velocity are tangential on an axisymmetric tool, so this scales the tangential
//! velocity). With a constant slip ratio the tool particles also turn at `delta omega` (the tool
//! is axisymmetric, so the surface they stand for is unchanged, and the discrete lattice of the
//! contact layer does not stir the metal it no longer drives); with Coulomb friction (a state
//! per particle) they keep the exact rigid motion. With `delta = 1` the
//! velocity is bitwise the sticking one.
//!
//! - **slip ratio** `s`: `delta = 1 - s` everywhere (`s = 0` sticking, `s = 1` full slip: no
//!   tangential drive, no torque);
//! - **Coulomb**: sticking where the friction stress `mu p` reaches the yield shear stress
//!   `tau_y` of the adjacent metal, sliding below it (the criterion of Schmidt, Hattel & Wert
//!   2004), here interpolated linearly: the target state
//!   `delta_j* = min(1, mu p_j / tau_j)` with `p_j` the contact pressure (the scene's
//!   `contact.contact_pressure_mpa`, or the mean positive particle pressure of the workpiece
//!   neighbours of tool particle `j`) and `tau_j = sqrt(3) eta epsdot` (the von Mises shear
//!   stress `sigma / sqrt(3)`, mean over the same neighbours), relaxed towards it with the
//!   time constant [`CONTACT_RELAXATION_S`] (`delta_j += min(dt / t_r, 1) (delta_j* - delta_j)`)
//!   so that the explicit update of the state does not oscillate.
//!
//! # Friction heat
//!
//! Where the workpiece slips, the tool does work against the interface shear that the flow does
//! not receive. The interface transmits the same shear stress to both sides, so the spindle
//! torque is the torque `M` the metal receives (the stress-based
//! [`ToolLoads::torque`](crate::simulation::ToolLoads::torque)), the spindle power is
//! `omega M`, the metal takes
//! `delta omega M` of it (it moves at `delta omega r` at the contact) and the interface turns the
//! rest, `(1 - delta) omega M`, into heat. Per tool particle of the first layer (next to the
//! workpiece), per unit volume,
//!
//! ```text
//! Q_j = c (1 - delta_j) w_j,   w_j = tau_j |omega a x (x_j - o)| / l0,   c = omega M / sum_j V w_j
//! ```
//!
//! (`tau_j` the equivalent shear stress `sqrt(3) eta epsdot` of the adjacent metal, so `w_j`
//! distributes the interface power like shear stress times tool speed per area `l0^(D-1)` over
//! the particle volume `l0^D`; `c` scales the distribution to the step's spindle power, `M` of
//! the same step, zero where `omega M <= 0`). The heat is released in those tool particles and
//! conducted from there into tool and workpiece, as the contact heating of the first wall layer.
//! For a constant slip ratio the friction heat is exactly `s omega M`: the total heat input
//! stays `omega M`, a share `s` of it moves from the metal's plastic dissipation to the
//! interface, and full slip (`M = 0`: no tangential drive) releases none. The slip ratio lowers
//! the torque only as much as the metal's flow stress falls with the lower strain rate (little,
//! for a viscoplastic metal); the Coulomb model lowers it where `mu p < tau_y` caps the contact
//! shear (Colegrove & Shercliff 2005's reason for slip).

use crate::error::{short, FswError};
use serde::{Deserialize, Serialize};

/// Time constant (s) of the Coulomb contact state's relaxation towards its target.
pub const CONTACT_RELAXATION_S: f64 = 1e-3;

/// The contact condition (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ContactModel {
    /// The paper's sticking contact: `delta = 1`.
    #[default]
    Sticking,
    /// A constant slip ratio `s` in `[0, 1]`: `delta = 1 - s`.
    Slip {
        /// Slip ratio `s` (-).
        slip_ratio: f64,
    },
    /// Coulomb friction capped by the yield shear stress:
    /// `delta* = min(1, mu p / tau)`.
    Coulomb {
        /// Friction coefficient `mu` (-).
        friction_coefficient: f64,
        /// Prescribed contact pressure `p` (Pa); `None`: the particle pressure next to the tool.
        contact_pressure: Option<f64>,
    },
}

impl ContactModel {
    /// Whether the contact is the paper's sticking one.
    pub fn is_sticking(&self) -> bool {
        matches!(self, ContactModel::Sticking)
    }

    /// The initial contact state `delta` of every tool particle: 1 (sticking and Coulomb,
    /// whose state then evolves), `1 - s` for a slip ratio `s`.
    pub fn initial_state(&self) -> f64 {
        match self {
            ContactModel::Slip { slip_ratio } => 1.0 - slip_ratio,
            _ => 1.0,
        }
    }

    /// One line for the summary.
    pub fn describe(&self) -> String {
        match self {
            ContactModel::Sticking => "sticking (the paper's)".into(),
            ContactModel::Slip { slip_ratio } => format!(
                "slip ratio {} (contact state delta = {})",
                short(*slip_ratio),
                short(1.0 - slip_ratio)
            ),
            ContactModel::Coulomb {
                friction_coefficient,
                contact_pressure,
            } => format!(
                "Coulomb mu = {}, capped by the yield shear stress, contact pressure {}",
                short(*friction_coefficient),
                contact_pressure.map_or("from the particles".into(), |p| format!(
                    "{} MPa",
                    short(p * 1e-6)
                ))
            ),
        }
    }
}

/// The Coulomb target state `min(1, mu p / tau)` for friction coefficient `mu`, contact
/// pressure `p` (Pa, negative counts as 0) and yield shear stress `tau` (Pa); 1 where
/// `tau <= 0` (metal at rest sticks).
pub fn coulomb_state(mu: f64, p: f64, tau: f64) -> f64 {
    if tau > 0.0 {
        (mu * p.max(0.0) / tau).min(1.0)
    } else {
        1.0
    }
}

/// The relaxation factor `min(dt / t_r, 1)` of one step of `dt` (s), `t_r` =
/// [`CONTACT_RELAXATION_S`].
pub fn relaxation(dt: f64) -> f64 {
    (dt / CONTACT_RELAXATION_S).min(1.0)
}

/// Contact model name in a scene file.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ContactName {
    /// Sticking (default).
    Sticking,
    /// Constant slip ratio (`contact.slip_ratio`).
    Slip,
    /// Coulomb friction capped by the yield shear stress (`contact.friction_coefficient`,
    /// optional `contact.contact_pressure_mpa`).
    Coulomb,
}

/// `[contact]` (optional): the contact condition.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    /// `"sticking"`, `"slip"` or `"coulomb"`; default: `"slip"` when `slip_ratio` is given,
    /// `"coulomb"` when `friction_coefficient` is, else `"sticking"`.
    pub model: Option<ContactName>,
    /// Slip ratio `s = 1 - delta` in `[0, 1]` (model `"slip"`).
    pub slip_ratio: Option<f64>,
    /// Friction coefficient `mu` in `(0, 2]` (model `"coulomb"`).
    pub friction_coefficient: Option<f64>,
    /// Prescribed contact pressure (MPa) of model `"coulomb"` (e.g. the axial force over the
    /// shoulder area); absent: the particle pressure next to the tool.
    pub contact_pressure_mpa: Option<f64>,
}

impl ContactConfig {
    /// The contact model, refusing keys of another model and values out of range with the key.
    pub fn resolve(&self) -> Result<ContactModel, FswError> {
        // Without a model, the key given names it: slip_ratio a slip, friction_coefficient
        // a Coulomb contact (so that a sweep can set either alone).
        let model = match (self.model, self.slip_ratio, self.friction_coefficient) {
            (Some(m), _, _) => m,
            (None, Some(_), Some(f)) => {
                return Err(FswError::key(
                    "contact.friction_coefficient",
                    f,
                    "give either slip_ratio (model \"slip\") or friction_coefficient (model \"coulomb\"), not both",
                ))
            }
            (None, Some(_), None) => ContactName::Slip,
            (None, None, Some(_)) => ContactName::Coulomb,
            (None, None, None) => ContactName::Sticking,
        };
        let unused = |key: &'static str, v: Option<f64>, for_model: &str| match v {
            Some(x) => Err(FswError::key(
                key,
                x,
                format!(
                    "this key is for contact.model = \"{for_model}\": remove it or set that model"
                ),
            )),
            None => Ok(()),
        };
        // The keys of the Coulomb model, refused by the other models.
        let no_coulomb_keys = || {
            unused(
                "contact.friction_coefficient",
                self.friction_coefficient,
                "coulomb",
            )?;
            unused(
                "contact.contact_pressure_mpa",
                self.contact_pressure_mpa,
                "coulomb",
            )
        };
        match model {
            ContactName::Sticking => {
                unused("contact.slip_ratio", self.slip_ratio, "slip")?;
                no_coulomb_keys()?;
                Ok(ContactModel::Sticking)
            }
            ContactName::Slip => {
                no_coulomb_keys()?;
                match self.slip_ratio {
                    Some(s) if (0.0..=1.0).contains(&s) => Ok(ContactModel::Slip { slip_ratio: s }),
                    Some(s) => Err(FswError::key(
                        "contact.slip_ratio",
                        s,
                        "the slip ratio 1 - delta lies in [0, 1]: 0 sticks (the paper), 1 slips fully",
                    )),
                    None => Err(FswError::key(
                        "contact.slip_ratio",
                        f64::NAN,
                        "contact.model = \"slip\" needs slip_ratio in [0, 1], e.g. 0.3",
                    )),
                }
            }
            ContactName::Coulomb => {
                unused("contact.slip_ratio", self.slip_ratio, "slip")?;
                let mu = match self.friction_coefficient {
                    Some(m) if m.is_finite() && m > 0.0 && m <= 2.0 => m,
                    Some(m) => return Err(FswError::key(
                        "contact.friction_coefficient",
                        m,
                        "the friction coefficient lies in (0, 2] (steel on aluminium 0.3 to 0.6)",
                    )),
                    None => {
                        return Err(FswError::key(
                            "contact.friction_coefficient",
                            f64::NAN,
                            "contact.model = \"coulomb\" needs friction_coefficient, e.g. 0.4",
                        ))
                    }
                };
                let p = match self.contact_pressure_mpa {
                    None => None,
                    Some(p) if p.is_finite() && p > 0.0 && p <= 1e4 => Some(p * 1e6),
                    Some(p) => {
                        return Err(FswError::key(
                            "contact.contact_pressure_mpa",
                            p,
                            "the contact pressure lies in (0, 1e4] MPa (an FSW shoulder: 10 to 200 MPa)",
                        ))
                    }
                };
                Ok(ContactModel::Coulomb {
                    friction_coefficient: mu,
                    contact_pressure: p,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coulomb_state_sticks_when_friction_reaches_yield() {
        assert_eq!(coulomb_state(0.4, 100e6, 20e6), 1.0);
        assert!((coulomb_state(0.4, 25e6, 20e6) - 0.5).abs() < 1e-15);
        assert_eq!(coulomb_state(0.4, -5e6, 20e6), 0.0);
        assert_eq!(coulomb_state(0.4, 5e6, 0.0), 1.0);
        assert_eq!(relaxation(1e-4), 0.1);
        assert_eq!(relaxation(1.0), 1.0);
    }

    #[test]
    fn contact_tables_resolve_and_bad_keys_are_named() {
        let ok = |c: ContactConfig| c.resolve().unwrap();
        assert_eq!(ok(ContactConfig::default()), ContactModel::Sticking);
        let slip = ContactConfig {
            model: Some(ContactName::Slip),
            slip_ratio: Some(0.25),
            ..Default::default()
        };
        assert_eq!(ok(slip).initial_state(), 0.75);
        // the key names the model
        let implied = ContactConfig {
            slip_ratio: Some(0.5),
            ..Default::default()
        };
        assert_eq!(ok(implied), ContactModel::Slip { slip_ratio: 0.5 });
        let implied = ContactConfig {
            friction_coefficient: Some(0.5),
            ..Default::default()
        };
        assert!(matches!(ok(implied), ContactModel::Coulomb { .. }));
        let bad = [
            (
                ContactConfig {
                    model: Some(ContactName::Slip),
                    slip_ratio: Some(1.5),
                    ..Default::default()
                },
                "contact.slip_ratio",
            ),
            (
                ContactConfig {
                    model: Some(ContactName::Slip),
                    ..Default::default()
                },
                "contact.slip_ratio",
            ),
            (
                ContactConfig {
                    model: Some(ContactName::Sticking),
                    slip_ratio: Some(0.5),
                    ..Default::default()
                },
                "contact.slip_ratio",
            ),
            (
                ContactConfig {
                    slip_ratio: Some(0.5),
                    friction_coefficient: Some(0.3),
                    ..Default::default()
                },
                "contact.friction_coefficient",
            ),
            (
                ContactConfig {
                    model: Some(ContactName::Coulomb),
                    friction_coefficient: Some(-0.1),
                    ..Default::default()
                },
                "contact.friction_coefficient",
            ),
            (
                ContactConfig {
                    model: Some(ContactName::Coulomb),
                    friction_coefficient: Some(0.3),
                    contact_pressure_mpa: Some(0.0),
                    ..Default::default()
                },
                "contact.contact_pressure_mpa",
            ),
        ];
        for (c, key) in bad {
            let e = c.resolve().unwrap_err().to_string();
            assert!(e.contains(key), "{key}: {e}");
        }
    }
}
