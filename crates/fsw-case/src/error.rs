//! Typed errors of the FSW scene.

use thiserror::Error;

/// Invalid scene parameters, each naming the parameter, its value and what a valid one is.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FswError {
    /// A length, speed or other parameter that must be finite and > 0.
    #[error("{name} = {} is invalid: it must be finite and > 0 ({unit})", short(*value))]
    NotPositive {
        /// Parameter name as in the scene file.
        name: &'static str,
        /// Value given.
        value: f64,
        /// SI unit of the parameter.
        unit: &'static str,
    },
    /// A parameter outside its admissible range.
    #[error("{name} = {} is out of range: {hint}", short(*value))]
    OutOfRange {
        /// Parameter name as in the scene file.
        name: &'static str,
        /// Value given.
        value: f64,
        /// The admissible range and why.
        hint: &'static str,
    },
    /// A scene-file value refused: the key as written in the file (`tool.shoulder_diameter_mm`),
    /// the value in the file's units, what is wrong and the fix (with computed limits).
    #[error("{key} = {}: {hint}", short(*value))]
    Key {
        /// The key as written in the scene file, with its table (`time.dt_s`).
        key: &'static str,
        /// Value given, in the key's units.
        value: f64,
        /// What is wrong and how to fix it.
        hint: String,
    },
    /// A refused value of an entry of an array of tables (`probe[2].y_mm`), or of a key built
    /// at run time (`--set tool.rotation_rpm`): as [`FswError::Key`] with an owned key.
    #[error("{key} = {}: {hint}", short(*value))]
    Entry {
        /// The key with the entry's index, e.g. `probe[2].y_mm`.
        key: String,
        /// Value given, in the key's units.
        value: f64,
        /// What is wrong and how to fix it.
        hint: String,
    },
    /// The kernel layer refused an input (lattice, neighbour search).
    #[error(transparent)]
    Kernel(#[from] mps_kernels::KernelError),
}

impl FswError {
    /// A refused scene-file value (see [`FswError::Key`]).
    pub fn key(key: &'static str, value: f64, hint: impl Into<String>) -> Self {
        Self::Key {
            key,
            value,
            hint: hint.into(),
        }
    }
}

impl FswError {
    /// A refused value of an entry (see [`FswError::Entry`]).
    pub fn entry(key: impl Into<String>, value: f64, hint: impl Into<String>) -> Self {
        Self::Entry {
            key: key.into(),
            value,
            hint: hint.into(),
        }
    }
}

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(
    name: &'static str,
    value: f64,
    unit: &'static str,
) -> Result<f64, FswError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(FswError::NotPositive { name, value, unit })
    }
}

/// `value` of scene key `key` if finite and `> 0`, otherwise an error naming the key and `what`
/// it is.
pub(crate) fn finite_positive(key: &'static str, value: f64, what: &str) -> Result<f64, FswError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(FswError::key(
            key,
            value,
            format!("{what} must be finite and > 0"),
        ))
    }
}

/// A number for a message: plain for magnitudes in `[1e-3, 1e6)` (`0.5`, `12`, `-1`), short
/// scientific notation otherwise (`1e308`, `2.5e-12`, not a 309-digit integer), and `nan`, `inf`,
/// `-inf` as such.
pub fn short(value: f64) -> String {
    if value.is_nan() {
        "nan".into()
    } else if value.is_infinite() {
        if value > 0.0 { "inf" } else { "-inf" }.into()
    } else if value == 0.0 || (1e-3..1e6).contains(&value.abs()) {
        // Round to 6 significant digits so computed limits read well (2.3333e-5, not
        // 2.3333333333333334e-5); scene values print as written.
        let s = format!("{value}");
        if s.len() <= 10 {
            s
        } else {
            trim(format!("{value:.6}"))
        }
    } else {
        let s = format!("{value:e}");
        if s.len() <= 10 {
            s
        } else {
            let e = format!("{value:.4e}");
            match e.split_once('e') {
                Some((m, x)) => format!("{}e{x}", trim(m.to_string())),
                None => e,
            }
        }
    }
}

/// Drops trailing zeros (and a trailing point) of a fixed-point number.
fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn numbers_print_short() {
        assert_eq!(short(1e308), "1e308");
        assert_eq!(short(-1.0), "-1");
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(12.0), "12");
        assert_eq!(short(f64::NEG_INFINITY), "-inf");
        assert_eq!(short(f64::NAN), "nan");
        assert_eq!(short(1e-300), "1e-300");
        assert_eq!(short(2.0 / 3.0 * 1e-4), "6.6667e-5");
        assert_eq!(short(1.0 / 3.0), "0.333333");
        assert_eq!(short(6e6), "6e6");
    }
}
