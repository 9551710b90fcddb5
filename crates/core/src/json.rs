//! JSON text into a [`Value`], refusing a key given twice in one object.
//!
//! `serde_json::from_str::<Value>` keeps the last of two equal keys, so
//! `{"speed_m_s": 10, "speed_m_s": 20}` would silently run at 20 m/s. [`parse`] builds the same
//! `Value` (same numbers, same key order) through a visitor that stops at a repeated key.

use crate::error::{Error, Result};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};

/// Marks the visitor's duplicate-key error among serde_json's, to become [`Error::DuplicateKey`].
const DUPLICATE: &str = "\u{0}duplicate key ";

/// A `Value` deserialised with duplicate keys refused.
struct Strict(Value);

impl<'de> Deserialize<'de> for Strict {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Strict, D::Error> {
        deserializer.deserialize_any(StrictVisitor).map(Strict)
    }
}

struct StrictVisitor;

impl<'de> Visitor<'de> for StrictVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> std::result::Result<Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_u64<E>(self, v: u64) -> std::result::Result<Value, E> {
        Ok(Value::from(v))
    }
    fn visit_f64<E>(self, v: f64) -> std::result::Result<Value, E> {
        // As serde_json's own Value: a non-finite number cannot occur in JSON text.
        Ok(serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number))
    }
    fn visit_str<E>(self, v: &str) -> std::result::Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> std::result::Result<Value, E> {
        Ok(Value::String(v))
    }
    fn visit_unit<E>(self) -> std::result::Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(Strict(v)) = seq.next_element()? {
            items.push(v);
        }
        Ok(Value::Array(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Value, A::Error> {
        let mut out = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                return Err(de::Error::custom(format!("{DUPLICATE}{key}")));
            }
            let Strict(value) = map.next_value()?;
            out.insert(key, value);
        }
        Ok(Value::Object(out))
    }
}

/// Parses JSON text as `serde_json::from_str::<Value>` does, except that a key given twice in one
/// object (at any depth) is [`Error::DuplicateKey`], with the line of its second occurrence.
/// Syntax errors are [`Error::Json`].
pub fn parse(text: &str) -> Result<Value> {
    match serde_json::from_str::<Strict>(text) {
        Ok(Strict(value)) => Ok(value),
        Err(e) => {
            let message = e.to_string();
            match message.strip_prefix(DUPLICATE) {
                Some(rest) => {
                    let key = rest.split(" at line ").next().unwrap_or(rest).to_string();
                    Err(Error::DuplicateKey { key, line: e.line() })
                }
                None => Err(json_error(&e)),
            }
        }
    }
}

/// Turns a serde_json error into the core's error, with its line and column.
pub fn json_error(e: &serde_json::Error) -> Error {
    let message = e.to_string();
    // serde_json appends " at line L column C"; keep only the description.
    let message = message.split(" at line ").next().unwrap_or(&message).to_string();
    Error::Json { line: e.line(), column: e.column(), message }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_value_as_serde_json_without_duplicates() {
        let text = r#"{"b": [1, -2, 3.5, 1e-300, 18446744073709551615, "x", null, true], "a": {"z": 0.1, "y": {}}}"#;
        let ours = parse(text).unwrap();
        let theirs: Value = serde_json::from_str(text).unwrap();
        assert_eq!(ours, theirs);
        assert_eq!(ours.to_string(), theirs.to_string(), "same key order and numbers");
    }

    #[test]
    fn a_duplicate_key_at_any_depth_is_named_with_its_line() {
        let e = parse("{\"speed_m_s\": 10,\n \"speed_m_s\": 20}").unwrap_err();
        assert_eq!(e, Error::DuplicateKey { key: "speed_m_s".into(), line: 2 });
        let e = parse("{\"grid\": {\n\"a\": [1],\n\n\"a\": [2]}}").unwrap_err();
        assert_eq!(e, Error::DuplicateKey { key: "a".into(), line: 4 });
        // The same key in two different objects is fine.
        parse(r#"{"base": {"a": 1}, "grid": {"a": [1]}}"#).unwrap();
        // Syntax errors stay syntax errors.
        assert!(matches!(parse("{\"a\": }"), Err(Error::Json { .. })));
    }
}
