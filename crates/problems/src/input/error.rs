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
    #[error("{}: {}: {}", shorten(.origin), shorten(.key), compact_message(.reason))]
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
        Some(key) => format!("{}: {} (line {line})", shorten(key), compact_message(reason)),
        None => format!("line {line}, column {column}: {}", compact_message(reason)),
    }
}

/// `value` for a message: its shortest exact form when short, else scientific (`1e300`, not a
/// 301-digit decimal).
pub fn compact_number(value: f64) -> String {
    let plain = value.to_string();
    if plain.len() <= 16 { plain } else { format!("{value:e}") }
}

/// The longest text quoted from the input in a message, in characters.
pub const MAX_QUOTED_CHARS: usize = 80;

/// `text` cut to [`MAX_QUOTED_CHARS`] characters for a message, saying how long it was.
pub fn shorten(text: &str) -> String {
    if text.chars().count() <= MAX_QUOTED_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(MAX_QUOTED_CHARS).collect();
    format!("{head}… ({} bytes)", text.len())
}

/// A message on one line: every control character (a newline, a tab quoted from the input)
/// written as its escape (`\n`), every run of more than 16 digits (a huge number printed in full)
/// in scientific form, and cut to a few quoted lengths.
pub fn compact_message(text: &str) -> String {
    let out = compact_numbers(&one_line(text));
    if out.chars().count() > 4 * MAX_QUOTED_CHARS { shorten_to(&out, 4 * MAX_QUOTED_CHARS) } else { out }
}

/// A message with every run of more than 16 digits (a huge number printed in full, `0.000…01`
/// or `1000…0`) written in scientific form; numbers already in scientific form are kept.
pub fn compact_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(4 * MAX_QUOTED_CHARS));
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..start]);
        let tail = &rest[start..];
        let mut end = tail.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(tail.len());
        // A number already in scientific form (`1.0000000000000001e2`, from compact_number)
        // keeps its exponent: compacting its mantissa alone would print `1e0e2`.
        let exponent = tail[end..].strip_prefix(['e', 'E']).map(|e| e.strip_prefix(['+', '-']).unwrap_or(e));
        let scientific = exponent.is_some_and(|e| e.starts_with(|c: char| c.is_ascii_digit()));
        if scientific {
            let after = &tail[end + 1..];
            let sign = usize::from(after.starts_with(['+', '-']));
            end += 1 + sign + after[sign..].find(|c: char| !c.is_ascii_digit()).unwrap_or(after.len() - sign);
        }
        let number = &tail[..end];
        match number.parse::<f64>() {
            Ok(value) if !scientific && number.len() > 16 => out.push_str(&format!("{value:e}")),
            _ => out.push_str(number),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

/// `text` with every control character written as its escape (`\n`, `\t`, `\u{1b}`).
pub fn one_line(text: &str) -> String {
    if !text.contains(char::is_control) {
        return text.to_string();
    }
    text.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}

fn shorten_to(text: &str, chars: usize) -> String {
    let head: String = text.chars().take(chars).collect();
    format!("{head}… (message cut, {} bytes)", text.len())
}

/// Largest text input finopt reads (a problem, gait or result file), bytes: the largest it writes
/// is well under 1 MiB per thousand rays.
pub const MAX_TEXT_INPUT_BYTES: u64 = 64 << 20;

/// Memory a parsed document takes per byte of its text (a JSON or TOML tree holds every number
/// and key as its own node).
const PARSED_BYTES_PER_TEXT_BYTE: f64 = 40.0;

/// Reads a file finopt takes as input, whole: an I/O error, anything but a regular file (a FIFO,
/// a device or a directory would block or never end; a symlink is followed), a file larger than
/// [`MAX_TEXT_INPUT_BYTES`] or than its parsed tree fits in memory (checked before reading, and
/// the read stops there if the file grows meanwhile).
pub fn read_input(path: &std::path::Path) -> Result<Vec<u8>, ProblemError> {
    use std::io::Read;
    let io = |reason: std::io::Error| ProblemError::Io { path: path.to_path_buf(), reason };
    let metadata = std::fs::metadata(path).map_err(io)?;
    if !metadata.is_file() {
        let kind = if metadata.is_dir() { "a directory" } else { "not a regular file (a FIFO, socket or device)" };
        return Err(io(std::io::Error::other(format!("it is {kind}; finopt reads regular files only"))));
    }
    let size = metadata.len();
    let too_large = |size: u64| {
        io(std::io::Error::other(format!(
            "it is {} bytes, more than any finopt problem, gait or result file (at most {} MiB)",
            size,
            MAX_TEXT_INPUT_BYTES >> 20
        )))
    };
    if size > MAX_TEXT_INPUT_BYTES {
        return Err(too_large(size));
    }
    let what = format!("parsing {} ({size} bytes)", path.display());
    crate::memory::check_fits(size as f64 * PARSED_BYTES_PER_TEXT_BYTE, &what)
        .map_err(|e| io(std::io::Error::other(e)))?;
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::with_capacity(size as usize);
    file.take(MAX_TEXT_INPUT_BYTES + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > MAX_TEXT_INPUT_BYTES {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Reads a text file as [`read_input`] does; invalid UTF-8 is named by its line, column and byte
/// offset.
pub fn read_text(path: &std::path::Path) -> Result<String, ProblemError> {
    let bytes = read_input(path)?;
    String::from_utf8(bytes).map_err(|error| {
        let offset = error.utf8_error().valid_up_to();
        let valid = std::str::from_utf8(&error.as_bytes()[..offset]).unwrap_or_default();
        let (line, column) = line_and_column(valid, offset);
        ProblemError::Parse {
            origin: path.display().to_string(),
            key: None,
            line,
            column,
            reason: format!("invalid UTF-8 at byte {offset} (the file must be UTF-8 text)"),
        }
    })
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
        let mut reason = compact_message(&error.message().split_whitespace().collect::<Vec<_>>().join(" "));
        // The parser says "duplicate key" without the key; its span holds it.
        if let (true, Some(span)) = (reason.starts_with("duplicate key"), error.span())
            && let Some(key) = text.get(span).map(str::trim).filter(|k| !k.is_empty())
        {
            reason = format!("duplicate key `{}` (a table or key given twice)", shorten(key));
        }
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
    ProblemError::Invalid { origin: origin.to_string(), key, reason: compact_message(&reason) }
}

pub(crate) fn check_finite(
    invalid: &impl Fn(&str, String) -> ProblemError,
    key: &str,
    value: f64,
) -> Result<(), ProblemError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(key, format!("must be a finite number (got {})", compact_number(value))))
    }
}

/// Checks `value` against its plausible range; a warning (accepted but unusual) is pushed onto
/// `warnings` as `key: warning`.
pub(crate) fn check_plausible(
    invalid: &impl Fn(&str, String) -> ProblemError,
    warnings: &mut Vec<String>,
    key: &str,
    value: f64,
    range: &crate::plausible::PlausibleRange,
) -> Result<(), ProblemError> {
    match range.check(value) {
        Ok(None) => Ok(()),
        Ok(Some(warning)) => {
            warnings.push(format!("{key}: {warning}"));
            Ok(())
        }
        Err(reason) => Err(invalid(key, reason)),
    }
}

pub(crate) fn check_non_negative(
    invalid: &impl Fn(&str, String) -> ProblemError,
    key: &str,
    value: f64,
) -> Result<(), ProblemError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(key, format!("must be a finite number ≥ 0 (got {})", compact_number(value))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_already_compacted_are_not_compacted_again() {
        let text = format!("{} is outside the plausible range", compact_number(100.00000000000001));
        assert_eq!(compact_message(&text), "1.0000000000000001e2 is outside the plausible range");
        assert_eq!(compact_message("got 2.5000000000000004e-4 and 1e300"), "got 2.5000000000000004e-4 and 1e300");
        assert_eq!(compact_message("got 123456789012345678901 rows"), "got 1.2345678901234568e20 rows");
        assert_eq!(compact_message("see line 12, e.g. 3 e 4"), "see line 12, e.g. 3 e 4");
    }
}
