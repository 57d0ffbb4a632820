//! Duplicate keys in a JSON document: serde_json keeps the last of two equal keys silently, so
//! a gait file with `"harmonics"` twice would mean whichever came last. This pass refuses them,
//! naming the dotted key.

use super::{GaitError, gait_error};
use serde::de::{DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use std::cell::RefCell;
use std::collections::HashSet;

/// Refuses a JSON text in which some object has the same key twice (the key named by its path,
/// e.g. `parameters.amplitude_deg`).
pub(crate) fn check_unique_keys(text: &str) -> Result<(), GaitError> {
    let duplicate = RefCell::new(None);
    let mut deserializer = serde_json::Deserializer::from_str(text);
    match (Unique { path: String::new(), duplicate: &duplicate }).deserialize(&mut deserializer) {
        Ok(()) => Ok(()),
        Err(error) => match duplicate.into_inner() {
            Some(path) => Err(gait_error(
                crate::error::shorten(&path),
                format!("appears twice (line {}); give each key once", error.line()),
            )),
            None => Err(gait_error("", crate::error::compact_message(&format!("not valid JSON: {error}")))),
        },
    }
}

/// A visitor of any JSON value that fails on the first duplicate key, recording its path.
struct Unique<'a> {
    path: String,
    duplicate: &'a RefCell<Option<String>>,
}

impl Unique<'_> {
    fn child(&self, path: String) -> Self {
        Unique { path, duplicate: self.duplicate }
    }
}

impl<'de> DeserializeSeed<'de> for Unique<'_> {
    type Value = ();

    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<(), D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Unique<'_> {
    type Value = ();

    fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
        formatter.write_str("any JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        Ok(())
    }

    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        Ok(())
    }

    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        Ok(())
    }

    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        Ok(())
    }

    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        Ok(())
    }

    fn visit_unit<E>(self) -> Result<(), E> {
        Ok(())
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let mut index = 0;
        while seq.next_element_seed(self.child(format!("{}[{index}]", self.path)))?.is_some() {
            index += 1;
        }
        Ok(())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let mut seen = HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            let path = if self.path.is_empty() { key.clone() } else { format!("{}.{key}", self.path) };
            if !seen.insert(key) {
                *self.duplicate.borrow_mut() = Some(path);
                return Err(serde::de::Error::custom("duplicate key"));
            }
            map.next_value_seed(self.child(path))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_keys_are_named_by_path() {
        assert!(check_unique_keys(r#"{"a": 1, "b": {"c": [1, {"d": 2}]}}"#).is_ok());
        let error = check_unique_keys(r#"{"a": 1, "a": 2}"#).unwrap_err();
        assert_eq!(error.key, "a");
        let error = check_unique_keys("{\"p\": {\"x\": 1,\n \"x\": 2}}").unwrap_err();
        assert_eq!((error.key.as_str(), error.reason.contains("line 2")), ("p.x", true));
        let error = check_unique_keys(r#"{"l": [{"y": 1, "y": 1}]}"#).unwrap_err();
        assert_eq!(error.key, "l[0].y");
    }
}
