//! SI params files (TOML): the keys, their meaning and their rules.

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::model::{ModelError, SiArm};

/// The keys of a params file, with their meaning (all required, SI units).
pub const PARAM_KEYS: [(&str, &str); 7] = [
    (
        "link1_length",
        "L1, distance between the hinges O1 and O2, m",
    ),
    (
        "com_distance",
        "l, distance from O2 to the centre of mass of link 2 with load, m",
    ),
    ("mass2", "m, mass of link 2 with its load, kg"),
    ("inertia1", "I1, inertia of link 1 about O1, kg·m²"),
    (
        "inertia2",
        "I2, inertia of link 2 with load about O2, kg·m²",
    ),
    ("torque1_max", "M1⁰, shoulder torque limit, N·m"),
    ("torque2_max", "M2⁰, elbow torque limit, N·m"),
];

/// A params file that cannot be used.
#[derive(Debug, Error)]
pub enum ParamsError {
    /// The file cannot be read.
    #[error("params file `{path}`: cannot read it: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not TOML.
    #[error("params file `{path}`: not valid TOML: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A required key is missing.
    #[error("params file `{path}`: lacks the key `{key}` ({meaning})")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// What it means.
        meaning: &'static str,
    },
    /// A key is not a number.
    #[error("params file `{path}`: key `{key}` must be a number, got {found}")]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What was there.
        found: String,
    },
    /// A key that is not one of [`PARAM_KEYS`].
    #[error("params file `{path}`: unknown key `{key}` (expected: {expected})")]
    Unknown {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// The keys allowed.
        expected: String,
    },
    /// The values break a rule of the model.
    #[error("params file `{path}`: {source}")]
    Model {
        /// The file.
        path: PathBuf,
        /// The rule broken.
        source: ModelError,
    },
}

/// Parses the text of a params file (see [`PARAM_KEYS`]); `path` is for messages.
///
/// ```
/// let text = "link1_length = 1.0\ncom_distance = 0.2\nmass2 = 10\ninertia1 = 3.3333333333333335\n\
///             inertia2 = 3.3333333333333335\ntorque1_max = 2\ntorque2_max = 1\n";
/// let si = regionmap::io::parse_params(text, "arm.toml".as_ref()).unwrap();
/// assert_eq!(si.mass2, 10.0);
/// ```
pub fn parse_params(text: &str, path: &Path) -> Result<SiArm, ParamsError> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ParamsError::Syntax {
            path: path.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
    for key in table.keys() {
        if !PARAM_KEYS.iter().any(|(k, _)| k == key) {
            return Err(ParamsError::Unknown {
                path: path.to_owned(),
                key: key.clone(),
                expected: PARAM_KEYS.map(|(k, _)| k).join(", "),
            });
        }
    }
    let get = |key: &'static str, meaning: &'static str| -> Result<f64, ParamsError> {
        match table.get(key) {
            None => Err(ParamsError::Missing {
                path: path.to_owned(),
                key,
                meaning,
            }),
            Some(toml::Value::Float(v)) => Ok(*v),
            Some(toml::Value::Integer(v)) => Ok(*v as f64),
            Some(other) => Err(ParamsError::NotANumber {
                path: path.to_owned(),
                key: key.to_owned(),
                found: other.to_string(),
            }),
        }
    };
    let v: Vec<f64> = PARAM_KEYS
        .iter()
        .map(|(k, m)| get(k, m))
        .collect::<Result<_, _>>()?;
    let si = SiArm {
        link1_length: v[0],
        com_distance: v[1],
        mass2: v[2],
        inertia1: v[3],
        inertia2: v[4],
        torque1_max: v[5],
        torque2_max: v[6],
    };
    si.to_dimensionless().map_err(|source| ParamsError::Model {
        path: path.to_owned(),
        source,
    })?;
    Ok(si)
}

/// Reads and parses a params file.
pub fn read_params(path: &Path) -> Result<SiArm, ParamsError> {
    let text = super::read_small_text(path).map_err(|source| ParamsError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse_params(&text, path)
}
