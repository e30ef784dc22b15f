//! Serde helpers for floats that may be NaN or infinite, which JSON has no number for:
//! `serde_json` writes them as `null` and refuses to read `null` back as a float, so a state
//! holding one (a diverged episode's average, the log of a zero temperature) could be saved but
//! never restored. With `#[serde(with = "vts_core::nonfinite")]` on an `f64` (or
//! `vts_core::nonfinite::vec` on a `Vec<f64>`), a finite value is written as the number it is,
//! unchanged, and the others as the strings `"NaN"`, `"inf"` and `"-inf"`. Reading needs a
//! self-describing format (JSON, TOML: anything that says whether a value is a number or a
//! string), as serde's untagged enums do.
//!
//! ```
//! #[derive(serde::Serialize, serde::Deserialize)]
//! struct State {
//!     #[serde(with = "vts_core::nonfinite")]
//!     log_alpha: f64,
//!     #[serde(with = "vts_core::nonfinite::vec")]
//!     averages: Vec<f64>,
//! }
//!
//! let state = State { log_alpha: f64::NEG_INFINITY, averages: vec![1.5, f64::NAN] };
//! let json = serde_json::to_string(&state).unwrap();
//! assert_eq!(json, r#"{"log_alpha":"-inf","averages":[1.5,"NaN"]}"#);
//! let back: State = serde_json::from_str(&json).unwrap();
//! assert_eq!(back.log_alpha, f64::NEG_INFINITY);
//! assert!(back.averages[1].is_nan());
//! ```

use serde::{Deserialize, Deserializer, Serializer};

/// Writes `x` as a number if it is finite, else as `"NaN"`, `"inf"` or `"-inf"`.
pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
    let x = *x;
    if x.is_finite() {
        s.serialize_f64(x)
    } else if x.is_nan() {
        s.serialize_str("NaN")
    } else if x > 0.0 {
        s.serialize_str("inf")
    } else {
        s.serialize_str("-inf")
    }
}

/// Reads a number, or one of the strings [`serialize`] writes; any other string is an error
/// naming it.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Stored::deserialize(d)?.value()
}

/// A float as [`serialize`] writes it.
#[derive(Deserialize)]
#[serde(untagged)]
enum Stored {
    Number(f64),
    Named(String),
}

impl Stored {
    fn value<E: serde::de::Error>(self) -> Result<f64, E> {
        match self {
            Stored::Number(x) => Ok(x),
            Stored::Named(name) => match name.as_str() {
                "NaN" => Ok(f64::NAN),
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                _ => Err(E::custom(format!(
                    "expected a number, \"NaN\", \"inf\" or \"-inf\", got {name:?}"
                ))),
            },
        }
    }
}

/// The same for every element of a `Vec<f64>`.
pub mod vec {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use super::Stored;

    struct Float(f64);

    impl Serialize for Float {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            super::serialize(&self.0, s)
        }
    }

    /// Writes each element as [`super::serialize`] does.
    pub fn serialize<S: Serializer>(values: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(values.iter().map(|&x| Float(x)))
    }

    /// Reads each element as [`super::deserialize`] does.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Stored>::deserialize(d)?
            .into_iter()
            .map(Stored::value)
            .collect()
    }
}

/// Reading as [`super::deserialize`] does, and `null` as NaN: what `serde_json` writes for a NaN
/// `f64` serialised without this module. For a stored value that is checked after it is read
/// (a scheduler's alpha_m), so that a `null` reaches the check that names the key rather than
/// failing in the parser at a line and column.
///
/// ```
/// #[derive(serde::Deserialize)]
/// struct State {
///     #[serde(deserialize_with = "vts_core::nonfinite::or_null::deserialize")]
///     alpha_m: f64,
/// }
/// let s: State = serde_json::from_str(r#"{"alpha_m":null}"#).unwrap();
/// assert!(s.alpha_m.is_nan());
/// let s: State = serde_json::from_str(r#"{"alpha_m":"inf"}"#).unwrap();
/// assert_eq!(s.alpha_m, f64::INFINITY);
/// ```
pub mod or_null {
    use serde::{Deserialize, Deserializer};

    use super::Stored;

    /// Reads a number, `"NaN"`, `"inf"`, `"-inf"` or `null` (NaN).
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Option::<Stored>::deserialize(d)?.map_or(Ok(f64::NAN), Stored::value)
    }
}
