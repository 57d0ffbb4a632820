//! Where an output came from: the finopt version and commit that wrote it, the SHA-256 of the
//! problem file it was computed for, and the command line. Every JSON output carries it under
//! `provenance`, so a result can be reproduced, and `export` can refuse a result computed for
//! another problem than the one given.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// The provenance record of one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// finopt's version (the workspace version).
    pub finopt_version: String,
    /// The git commit finopt was built from (null when not built from a git checkout).
    pub git_commit: Option<String>,
    /// Lowercase hex SHA-256 of the problem file's bytes (null when there was no file).
    pub problem_sha256: Option<String>,
    /// The command line, program name first (or the Python call).
    pub command: Vec<String>,
}

impl Provenance {
    /// The provenance of an output of `command` on a problem file of `problem_file_bytes`, by
    /// a finopt built from `git_commit`.
    pub fn new(git_commit: Option<&str>, problem_file_bytes: Option<&[u8]>, command: Vec<String>) -> Self {
        Self {
            finopt_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: git_commit.filter(|c| !c.is_empty()).map(str::to_string),
            problem_sha256: problem_file_bytes.map(sha256_hex),
            command,
        }
    }

    /// The provenance a JSON output records under `provenance` (None for a document without one,
    /// e.g. a hand-written gait file).
    pub fn of_document(document: &serde_json::Value) -> Option<Self> {
        serde_json::from_value(document.get("provenance")?.clone()).ok()
    }
}

/// Lowercase hex SHA-256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// `document` as a JSON value with `provenance` added as its last key (a document that is not
/// a JSON object is wrapped as `{"document": …, "provenance": …}`).
pub fn stamp(document: &impl Serialize, provenance: &Provenance) -> serde_json::Result<serde_json::Value> {
    let record = serde_json::to_value(provenance)?;
    Ok(match serde_json::to_value(document)? {
        serde_json::Value::Object(mut map) => {
            map.insert("provenance".to_string(), record);
            serde_json::Value::Object(map)
        }
        other => serde_json::json!({ "document": other, "provenance": record }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_known_inputs() {
        // FIPS 180-2 test vectors.
        assert_eq!(sha256_hex(b""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    #[test]
    fn a_stamped_document_keeps_its_keys_and_gives_its_provenance_back() {
        let provenance =
            Provenance::new(Some("abc123"), Some(b"name = \"p\"\n"), vec!["finopt".into(), "check".into()]);
        let stamped =
            stamp(&serde_json::json!({"objective": 1.5, "gait": {"family": "fourier"}}), &provenance).unwrap();
        let keys: Vec<&String> = stamped.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["objective", "gait", "provenance"]);
        assert_eq!(Provenance::of_document(&stamped), Some(provenance.clone()));
        assert_eq!(provenance.problem_sha256.as_deref().map(str::len), Some(64));
        assert_eq!(Provenance::of_document(&serde_json::json!({"family": "fourier"})), None);
        assert_eq!(Provenance::new(Some(""), None, vec![]).git_commit, None);
    }
}
