//! Thermocouple probes: `[[probe]]` entries of a scene file, each a named point fixed in the
//! plate (plate coordinates: the plate spans `[0, length] x [0, width] x [0, thickness]`, the
//! joint line is `y = width / 2`, the top surface `z = thickness`), read every
//! `time.probe_every` steps by MPS-weight interpolation of the particle temperatures:
//!
//! ```text
//! T(x_p) = sum_j w(|x_j - x_p|) T_j / sum_j w(|x_j - x_p|),   w(r) = r_e / r - 1  (r < r_e)
//! ```
//!
//! over every particle within the effective radius `r_e` (workpiece, edge and tool: a
//! thermocouple reads whatever is at its place), the Shepard-normalised form of the MPS
//! weighted average (Koshizuka & Oka 1996). The normalisation makes it exact for a uniform
//! field, and the weight's singularity at `r = 0` makes it interpolating: a probe on a
//! particle (closer than `1e-9 l0`) reads that particle's temperature. A probe with no particle
//! within `r_e` (above a surface that has moved away) reads NaN.
//!
//! ```toml
//! [[probe]]
//! name = "AS_4mm"      # letters, digits, '_', '-', '.'; unique
//! x_mm = 12.0
//! y_mm = 6.0           # the joint line is at width_mm / 2
//! z_mm = 3.0           # height above the plate's bottom (ignored in a plan view)
//! ```

use crate::error::{short, FswError};
use crate::simulation::lift;
use nalgebra::{SVector, Vector3};
use serde::{Deserialize, Serialize};

/// One `[[probe]]` entry of a scene file (mm, plate coordinates).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProbeConfig {
    /// Name: the CSV column is `<name>_K`.
    pub name: String,
    /// Position along the weld (mm).
    pub x_mm: f64,
    /// Position across the joint (mm; the joint line is at `plate.width_mm / 2`).
    pub y_mm: f64,
    /// Height above the plate's bottom (mm); not used (and optional) in a plan view.
    pub z_mm: Option<f64>,
}

/// A validated probe (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeSpec {
    /// Name.
    pub name: String,
    /// Position (m), world frame (`z = 0` in a plan view).
    pub position: Vector3<f64>,
}

/// Most probes a scene may carry.
pub const MAX_PROBES: usize = 64;

/// Longest probe name (characters).
pub const MAX_PROBE_NAME: usize = 40;

/// Validates the `[[probe]]` entries of a scene of plate `length x width x thickness` (m)
/// (`plan`: a plan view, no height); every refusal names the entry (`probe[2].y_mm`).
pub fn validate_probes(
    probes: &[ProbeConfig],
    length: f64,
    width: f64,
    thickness: f64,
    plan: bool,
) -> Result<Vec<ProbeSpec>, FswError> {
    if probes.len() > MAX_PROBES {
        return Err(FswError::entry(
            format!("probe[{}]", MAX_PROBES),
            probes.len() as f64,
            format!("a scene carries at most {MAX_PROBES} probes"),
        ));
    }
    let mut out: Vec<ProbeSpec> = Vec::with_capacity(probes.len());
    for (k, p) in probes.iter().enumerate() {
        let key = |field: &str| format!("probe[{k}].{field}");
        let name_ok = !p.name.is_empty()
            && p.name.chars().count() <= MAX_PROBE_NAME
            && p.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
        if !name_ok {
            return Err(FswError::entry(
                key("name"),
                p.name.chars().count() as f64,
                format!("a probe name is 1 to {MAX_PROBE_NAME} letters, digits, '_', '-' or '.' (it becomes a CSV column), e.g. \"AS_4mm\" (the value shown is its length)"),
            ));
        }
        if out.iter().any(|q| q.name == p.name) {
            return Err(FswError::entry(
                key("name"),
                k as f64,
                format!(
                    "the name \"{}\" is taken by an earlier probe: give each probe its own name",
                    p.name
                ),
            ));
        }
        let within = |field: &str, v: f64, hi_mm: f64| {
            if v.is_finite() && v >= 0.0 && v <= hi_mm {
                Ok(v * 1e-3)
            } else {
                Err(FswError::entry(
                    key(field),
                    v,
                    format!(
                        "the probe must lie in the plate: 0 <= {field} <= {} (plate coordinates, mm)",
                        short(hi_mm)
                    ),
                ))
            }
        };
        let x = within("x_mm", p.x_mm, length * 1e3)?;
        let y = within("y_mm", p.y_mm, width * 1e3)?;
        let z = match (plan, p.z_mm) {
            (true, _) => 0.0,
            (false, Some(z)) => within("z_mm", z, thickness * 1e3)?,
            (false, None) => {
                return Err(FswError::entry(
                    key("z_mm"),
                    f64::NAN,
                    "a probe in a 3-D scene needs its height above the plate's bottom, z_mm (e.g. mid-thickness)",
                ))
            }
        };
        out.push(ProbeSpec {
            name: p.name.clone(),
            position: Vector3::new(x, y, z),
        });
    }
    Ok(out)
}

/// The MPS-weight (Shepard) interpolation of `values` at `point` (m) from particles at
/// `positions` (m) within `re` (m); see the [module docs](self). NaN when no particle is
/// within `re`.
pub fn interpolate<const D: usize>(
    positions: &[SVector<f64, D>],
    values: &[f64],
    point: &Vector3<f64>,
    re: f64,
) -> f64 {
    let exact = 1e-9 * re;
    let (mut num, mut den) = (0.0, 0.0);
    for (x, v) in positions.iter().zip(values) {
        let r = (lift(x) - point).norm();
        if r < exact {
            return *v;
        }
        if r < re {
            let w = re / r - 1.0;
            num += w * v;
            den += w;
        }
    }
    if den > 0.0 {
        num / den
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn lattice(l0: f64) -> Vec<Vector3<f64>> {
        let mut v = Vec::new();
        for k in 0..6 {
            for j in 0..6 {
                for i in 0..6 {
                    v.push(Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * l0);
                }
            }
        }
        v
    }

    #[test]
    fn a_probe_on_a_particle_reads_it_and_a_uniform_field_is_read_exactly() {
        let l0 = 0.5e-3;
        let re = 2.1 * l0;
        let pos = lattice(l0);
        let t: Vec<f64> = (0..pos.len())
            .map(|i| 293.0 + (i * 37 % 101) as f64)
            .collect();
        for i in [0, 77, 130] {
            assert_eq!(interpolate(&pos, &t, &pos[i], re), t[i]);
        }
        let uniform = vec![612.5; pos.len()];
        let p = Vector3::new(1.23e-3, 1.61e-3, 0.97e-3);
        let v = interpolate(&pos, &uniform, &p, re);
        assert!((v - 612.5).abs() < 1e-12, "{v}");
        // a linear field on the lattice interior, read between particles: within the field's
        // range around the point (a weighted mean of the neighbours)
        let lin: Vec<f64> = pos.iter().map(|x| 300.0 + 1e5 * x.x).collect();
        let v = interpolate(&pos, &lin, &p, re);
        assert!((v - (300.0 + 1e5 * p.x)).abs() < 1e5 * re, "{v}");
        assert!(interpolate(&pos, &t, &Vector3::new(1.0, 1.0, 1.0), re).is_nan());
    }

    #[test]
    fn probe_entries_are_checked_with_their_key() {
        let ok = ProbeConfig {
            name: "AS_2mm".into(),
            x_mm: 12.0,
            y_mm: 8.0,
            z_mm: Some(3.0),
        };
        let v = validate_probes(std::slice::from_ref(&ok), 0.024, 0.02, 0.006, false).unwrap();
        assert!((v[0].position - Vector3::new(0.012, 0.008, 0.003)).norm() < 1e-15);
        let cases = [
            (
                vec![
                    ok.clone(),
                    ProbeConfig {
                        y_mm: 30.0,
                        name: "b".into(),
                        ..ok.clone()
                    },
                ],
                "probe[1].y_mm",
            ),
            (vec![ok.clone(), ok.clone()], "probe[1].name"),
            (
                vec![ProbeConfig {
                    name: "a b".into(),
                    ..ok.clone()
                }],
                "probe[0].name",
            ),
            (
                vec![ProbeConfig {
                    z_mm: None,
                    ..ok.clone()
                }],
                "probe[0].z_mm",
            ),
        ];
        for (probes, key) in cases {
            let e = validate_probes(&probes, 0.024, 0.02, 0.006, false)
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{key}: {e}");
        }
        // a plan view ignores the height
        let plan = ProbeConfig {
            z_mm: None,
            ..ok.clone()
        };
        assert_eq!(
            validate_probes(&[plan], 0.024, 0.02, 0.006, true).unwrap()[0]
                .position
                .z,
            0.0
        );
    }
}
