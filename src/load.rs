//! Loading problem files, with TOML syntax and schema errors turned into one line that names
//! the key: `p.toml: optimize.bounds.coefficient_deg: invalid length 0, expected an array of
//! length 2 (line 42)`.
//!
//! The TOML parser reports the line and column of an error with a snippet of the file; the
//! dotted key is recovered from the file's text at that position (the nearest table header
//! above it and the key on the line).

use anyhow::{Result, anyhow};
use finopt_problems::{Problem, ProblemError};
use std::path::Path;

/// Reads, parses and validates a problem file; every error is one line naming the key.
pub fn load_problem(path: &Path) -> Result<Problem> {
    match Problem::from_path(path) {
        Ok(problem) => Ok(problem),
        Err(ProblemError::Parse { origin, message }) => {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            Err(anyhow!("{}", one_line_parse_error(&origin, &message, &text)))
        }
        Err(error) => Err(error.into()),
    }
}

/// `origin: key: reason (line L)` from the TOML parser's multi-line message; the message as it
/// was (on one line) when it has no position.
fn one_line_parse_error(origin: &str, message: &str, text: &str) -> String {
    let Some((line, column)) = position(message) else {
        return format!("{origin}: {}", message.split_whitespace().collect::<Vec<_>>().join(" "));
    };
    // The reason follows the snippet's caret line.
    let lines: Vec<&str> = message.lines().collect();
    let after = lines.iter().position(|l| l.contains('^')).map_or(1, |i| i + 1);
    let reason = lines[after.min(lines.len())..].iter().map(|l| l.trim()).filter(|l| !l.is_empty()).collect::<Vec<_>>();
    let reason = if reason.is_empty() { "invalid".to_string() } else { reason.join(" ") };
    // A syntax error is often detected at the next table header: the position says more there.
    let key = key_at(text, line, column).filter(|_| !is_header_line(text, line) || reason.contains("field"));
    match key {
        Some(key) => format!("{origin}: {key}: {reason} (line {line})"),
        None => format!("{origin}: line {line}, column {column}: {reason}"),
    }
}

/// Whether 1-based `line` of `text` is a table header.
fn is_header_line(text: &str, line: usize) -> bool {
    line.checked_sub(1).and_then(|i| text.lines().nth(i)).is_some_and(|l| header(l).is_some())
}

/// `(line, column)` of `... at line L, column C` in the message's first line.
fn position(message: &str) -> Option<(usize, usize)> {
    let first = message.lines().next()?;
    let rest = &first[first.find("at line ")? + "at line ".len()..];
    let (line, rest) = rest.split_once(", column ")?;
    let column: String = rest.chars().take_while(char::is_ascii_digit).collect();
    Some((line.trim().parse().ok()?, column.parse().ok()?))
}

/// A table header `[a.b]` or `[[a]]`: its name and whether it is an array of tables.
fn header(line: &str) -> Option<(String, bool)> {
    let line = line.trim();
    let line = line.split_once('#').map_or(line, |(code, _)| code).trim_end();
    if let Some(inner) = line.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) {
        return Some((inner.trim().to_string(), true));
    }
    let inner = line.strip_prefix('[')?.strip_suffix(']')?;
    Some((inner.trim().to_string(), false))
}

/// The dotted name of the table whose header is line `index`: `optimize.bounds`, or `rays[2]`
/// for the third `[[rays]]`.
fn table_name(lines: &[&str], index: usize) -> Option<String> {
    let (name, array) = header(lines[index])?;
    if !array {
        return Some(name);
    }
    let before = lines[..index].iter().filter(|l| header(l).is_some_and(|(n, a)| a && n == name)).count();
    Some(format!("{name}[{before}]"))
}

/// The key name at the end of `segment`: `spacing_m`, or `ray1.b2_deg` unquoted.
fn key_before(segment: &str) -> Option<String> {
    let segment = segment.trim_end();
    let start = segment
        .char_indices()
        .rev()
        .take_while(|(_, c)| c.is_alphanumeric() || matches!(c, '_' | '-' | '.' | '"' | '\''))
        .last()
        .map(|(i, _)| i)?;
    let key = segment[start..].trim_matches(|c| c == '"' || c == '\'');
    (!key.is_empty()).then(|| key.to_string())
}

/// The dotted key at 1-based `line` and `column` of the TOML `text`.
fn key_at(text: &str, line: usize, column: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let index = line.checked_sub(1).filter(|&i| i < lines.len())?;
    if header(lines[index]).is_some() {
        return table_name(&lines, index);
    }
    // A value spanning several lines: its key is on the first of them.
    let is_key_line = |l: &str| {
        let l = l.trim_start();
        !l.starts_with('#') && l.contains('=')
    };
    let mut k = index;
    while !is_key_line(lines[k]) {
        if k == 0 || header(lines[k]).is_some() {
            return None;
        }
        k -= 1;
    }
    let text_line = lines[k];
    // Only the part before the error's column (on its own line) names keys.
    let end = if k == index {
        text_line.char_indices().nth(column.saturating_sub(1)).map_or(text_line.len(), |(i, _)| i)
    } else {
        text_line.len()
    };
    let prefix = &text_line[..end];
    let segments: Vec<&str> = prefix.split('=').collect();
    let mut keys: Vec<String> = segments[..segments.len() - 1].iter().filter_map(|s| key_before(s)).collect();
    // The error may point at a key itself (`unknown field`): a name followed by `=`.
    if k == index {
        let rest = &text_line[end..];
        let name: String =
            rest.chars().take_while(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '.' | '"' | '\'')).collect();
        if !name.is_empty() && rest[name.len()..].trim_start().starts_with('=') {
            keys.push(name.trim_matches(|c| c == '"' || c == '\'').to_string());
        }
    }
    let mut path: Vec<String> = keys.first().cloned().into_iter().collect();
    // Inside an inline table `{ a = 1, b = 2 }`: the innermost key too.
    if keys.len() > 1 && prefix.contains('{') {
        path.extend(keys.last().cloned());
    }
    if path.is_empty() {
        return None;
    }
    let table = (0..k).rev().find(|&i| header(lines[i]).is_some()).and_then(|i| table_name(&lines, i));
    let key = path.join(".");
    Some(match table {
        Some(table) => format!("{table}.{key}"),
        None => key,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# a comment = with an equals sign\nname = \"x\"\n[fin]\nray_count = 2\n[[rays]]\nmass_kg = 1\n\
                        [[rays]]\nmass_kg = \"heavy\"\n[optimize.bounds]\ncoefficient_deg = []\n\
                        [optimize.start]\ntraveling_sine = { amplitude_deg = 30.0, phase = 45.0 }\n[limits]\n\
                        torque_nm = [0.5,\n  \"x\"]\n";

    #[test]
    fn keys_are_found_from_the_position() {
        assert_eq!(key_at(TEXT, 2, 8).as_deref(), Some("name"));
        assert_eq!(key_at(TEXT, 3, 2).as_deref(), Some("fin"));
        assert_eq!(key_at(TEXT, 4, 13).as_deref(), Some("fin.ray_count"));
        assert_eq!(key_at(TEXT, 7, 1).as_deref(), Some("rays[1]"));
        assert_eq!(key_at(TEXT, 8, 11).as_deref(), Some("rays[1].mass_kg"));
        assert_eq!(key_at(TEXT, 10, 19).as_deref(), Some("optimize.bounds.coefficient_deg"));
        assert_eq!(key_at(TEXT, 12, 42).as_deref(), Some("optimize.start.traveling_sine.phase"));
        assert_eq!(key_at(TEXT, 15, 3).as_deref(), Some("limits.torque_nm"));
        assert_eq!(key_at(TEXT, 6, 1).as_deref(), Some("rays[0].mass_kg"), "pointing at the key");
        assert_eq!(key_at(TEXT, 1, 1), None, "a comment names no key");
        assert_eq!(key_at(TEXT, 99, 1), None);
    }

    #[test]
    fn parse_errors_become_one_line() {
        let message = "TOML parse error at line 10, column 19\n   |\n10 | coefficient_deg = []\n   |        \
                       ^^\ninvalid length 0, expected an array of length 2\n";
        assert_eq!(
            one_line_parse_error("p.toml", message, TEXT),
            "p.toml: optimize.bounds.coefficient_deg: invalid length 0, expected an array of length 2 (line 10)"
        );
        let message = "TOML parse error at line 1, column 1\n  |\n1 | # a\n  | ^\nmissing field `fluid`\n";
        assert_eq!(one_line_parse_error("p.toml", message, TEXT), "p.toml: line 1, column 1: missing field `fluid`");
        assert_eq!(one_line_parse_error("p.toml", "bad\nthing", TEXT), "p.toml: bad thing");
        let message = "TOML parse error at line 9, column 1\n  |\n9 | [optimize.bounds]\n  | ^\nmissing comma\n";
        assert_eq!(one_line_parse_error("p.toml", message, TEXT), "p.toml: line 9, column 1: missing comma");
    }
}
