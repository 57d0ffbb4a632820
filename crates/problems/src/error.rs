//! Why a problem file could not be used, and the parsing and checking helpers that name the key.

use finopt_model::ModelError;
use std::path::PathBuf;

/// Why a problem file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// The file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason (kept in the message, not as a separate cause).
        reason: std::io::Error,
    },
    /// The file is not valid TOML or does not match the schema (unknown or missing key, wrong type).
    #[error("{origin}: {}", parse_location(.key.as_deref(), *.line, *.column, .reason))]
    Parse {
        /// Where the text came from (a path or `<string>`).
        origin: String,
        /// The dotted key the error is about (`rays[1].mass_kg`), when the schema names one.
        key: Option<String>,
        /// 1-based line of the error in the text.
        line: usize,
        /// 1-based column of the error in the text.
        column: usize,
        /// The parser's reason, on one line.
        reason: String,
    },
    /// A value is non-physical or inconsistent.
    #[error("{origin}: {key}: {reason}")]
    Invalid {
        /// Where the text came from.
        origin: String,
        /// The offending key, e.g. `membrane.spacing_m`.
        key: String,
        /// Why it was rejected.
        reason: String,
    },
}

/// `key: reason (line L)`, or `line L, column C: reason` when no key is known.
fn parse_location(key: Option<&str>, line: usize, column: usize, reason: &str) -> String {
    match key {
        Some(key) => format!("{key}: {reason} (line {line})"),
        None => format!("line {line}, column {column}: {reason}"),
    }
}

/// 1-based (line, column) of byte `offset` in `text`.
fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Parses TOML text into `T`; a schema error names the dotted key (from the deserializer's path),
/// a syntax error its line and column.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, origin: &str) -> Result<T, ProblemError> {
    let parse_error = |error: &toml::de::Error, key: Option<String>| {
        let (line, column) = error.span().map_or((1, 1), |span| line_and_column(text, span.start));
        let reason = error.message().split_whitespace().collect::<Vec<_>>().join(" ");
        ProblemError::Parse { origin: origin.to_string(), key, line, column, reason }
    };
    let deserializer = toml::de::Deserializer::parse(text).map_err(|e| parse_error(&e, None))?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let key = (path != ".").then_some(path);
        parse_error(e.inner(), key)
    })
}

pub(crate) fn model_error(prefix: &str, error: ModelError, origin: &str) -> ProblemError {
    let ModelError::InvalidParameter { key, reason } = error;
    let key = if prefix.is_empty() { key } else { format!("{prefix}.{key}") };
    ProblemError::Invalid { origin: origin.to_string(), key, reason }
}

pub(crate) fn check_finite(
    invalid: &impl Fn(&str, String) -> ProblemError,
    key: &str,
    value: f64,
) -> Result<(), ProblemError> {
    if value.is_finite() { Ok(()) } else { Err(invalid(key, format!("must be a finite number (got {value})"))) }
}

pub(crate) fn check_non_negative(
    invalid: &impl Fn(&str, String) -> ProblemError,
    key: &str,
    value: f64,
) -> Result<(), ProblemError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(key, format!("must be a finite number ≥ 0 (got {value})")))
    }
}
