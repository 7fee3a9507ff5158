//! Inputs from JSON: problems, chains and settings, each error a
//! [`FieldError`] whose field is the path of the value at fault.
//!
//! Every input is parsed to a [`Value`] first and then deserialized from it
//! through `serde_path_to_error`, which tracks the path to the value that
//! failed (`chain.links[1].mass`, `sqp.backtrack`); deserializing from a
//! `Value` rather than from the text keeps serde_json's "at line 1 column
//! 307" out of messages that already name the field. A syntax error, where
//! there is no field yet, keeps its line and column.
//!
//! Unknown fields are refused at every depth, naming the nearest valid one.
//! They are found by comparing the keys given with those of the parsed
//! value serialized again, which at each object are exactly the fields of
//! its type (of the chosen variant, for a tagged enum). serde's own
//! `deny_unknown_fields` cannot do this here: it does not combine with
//! `#[serde(flatten)]` (a via-point's target), and settings are read as
//! overlays on their defaults (below), whose merged object has every field.
//!
//! # Settings as overlays on their defaults
//!
//! A settings struct nested in another may have defaults of its own that
//! differ from its type's `Default` (the adjoint method's `al.rho0` is 1000,
//! `AlSettings::default()`'s 10). serde's `#[serde(default)]` fills a missing
//! field from the field type's `Default`, so a partial nested object would
//! lose the parent's values. Merging the given JSON object into the JSON of
//! the parent's default, recursively, keeps every documented default at
//! every depth. Every settings struct has `#[serde(default)]` as well, for
//! the fields JSON cannot hold (see [`overlay_defaults`]).

use crate::error::{FieldError, Short};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

/// `T` from `text`. `what` names the whole input (`problem`, `chain`) in
/// errors about all of it; `root` is prepended to every path ("" for
/// paths from the top, `chain` so that a chain's fields read as in a
/// problem).
pub fn parse<T>(text: &str, what: &str, root: &str) -> Result<T, FieldError>
where
    T: Serialize + DeserializeOwned,
{
    let given = syntax(text, what)?;
    let value: T = tracked(&given, what, root)?;
    refuse_unknown(&given, &value, what, root)?;
    Ok(value)
}

/// `T` from `text`, every field it leaves out (or gives as null) taken from
/// `T::default()`; "" (or blanks) gives the default. Errors as in [`parse`], paths from the
/// top.
pub fn overlay_defaults<T>(text: &str, what: &str) -> Result<T, FieldError>
where
    T: Serialize + DeserializeOwned + Default,
{
    if text.trim().is_empty() {
        return Ok(T::default());
    }
    let given = syntax(text, what)?;
    let mut merged = as_value(&T::default(), what)?;
    drop_nulls(&mut merged);
    // A null given is the default too, so that the JSON of any settings
    // (where an infinite value is written as null) reads back as them.
    let mut overlay = given.clone();
    drop_nulls(&mut overlay);
    merge(&mut merged, overlay);
    let value: T = tracked(&merged, what, "")?;
    refuse_unknown(&given, &value, what, "")?;
    Ok(value)
}

/// `value` as a JSON value, through its text: `serde_json::to_value`
/// would add a second serializer of every input type to the page's wasm
/// (4.7 KB of its gzipped size) beside the one to text that exports need, for the
/// same value (the text is written to round-trip every f64).
fn as_value<T: Serialize>(value: &T, what: &str) -> Result<Value, FieldError> {
    let text =
        serde_json::to_string(value).map_err(|e| FieldError::new(what, format!("{what}: {e}")))?;
    serde_json::from_str(&text).map_err(|e| FieldError::new(what, format!("{what}: {e}")))
}

/// The JSON object of `text`; a syntax error, or another value than an
/// object (serde would read a struct from an array too), names the whole
/// input.
fn syntax(text: &str, what: &str) -> Result<Value, FieldError> {
    let v: Value = serde_json::from_str(text)
        .map_err(|e| FieldError::new(what, format!("malformed {what} JSON: {e}")))?;
    if !v.is_object() {
        return Err(FieldError::new(
            what,
            format!("{what} must be a JSON object, got {}", kind(&v)),
        ));
    }
    Ok(v)
}

/// What a JSON value is, in words.
fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "true or false",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// `T` from `v`, an error naming the path of the value that failed.
fn tracked<T: DeserializeOwned>(v: &Value, what: &str, root: &str) -> Result<T, FieldError> {
    serde_path_to_error::deserialize(v).map_err(|e| {
        let mut path = String::from(root);
        for segment in e.path() {
            match segment {
                serde_path_to_error::Segment::Seq { index } => {
                    path.push_str(&format!("[{index}]"));
                }
                serde_path_to_error::Segment::Map { key } => push_key(&mut path, key),
                // An externally tagged variant's name is not a field.
                serde_path_to_error::Segment::Enum { .. } => {}
                // Below a flattened or internally tagged value serde buffers
                // the input and the path ends: name what is known.
                serde_path_to_error::Segment::Unknown => break,
            }
        }
        let inner = e.inner().to_string();
        // A missing field is named by its own path, not its parent's.
        if let Some(name) = between(&inner, "missing field `", "`") {
            let parent = path.clone();
            push_key(&mut path, name);
            let hint = typo_of(v, &parent, root, name)
                .map(|k| format!(" (is `{k}` a misspelling of it?)"))
                .unwrap_or_default();
            return FieldError::new(path.clone(), format!("{path}: missing{hint}"));
        }
        let field = if path.is_empty() {
            what.to_string()
        } else {
            path
        };
        FieldError::new(field.clone(), format!("{field}: {}", readable(&inner)))
    })
}

fn push_key(path: &mut String, key: &str) {
    if !path.is_empty() {
        path.push('.');
    }
    path.push_str(key);
}

/// The text between the first `start` and the next `end` in `s`.
fn between<'a>(s: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let rest = &s[s.find(start)? + start.len()..];
    Some(&rest[..rest.find(end)?])
}

/// serde's "invalid type: floating point `1.5`, expected usize" as
/// "expected a whole number ≥ 0, got 1.5"; anything else unchanged.
fn readable(message: &str) -> String {
    let body = message
        .strip_prefix("invalid type: ")
        .or_else(|| message.strip_prefix("invalid value: "));
    let Some((got, expected)) = body.and_then(|b| b.split_once(", expected ")) else {
        return message.to_string();
    };
    let expected = match expected {
        "usize" | "u64" | "u32" | "u16" | "u8" => "a whole number ≥ 0",
        "f64" | "f32" => "a number",
        "a sequence" => "an array",
        "a boolean" => "true or false",
        e if e.starts_with("struct ") || e.starts_with("internally tagged enum") => "an object",
        e => e,
    };
    let got = match got {
        "map" => "an object".to_string(),
        "sequence" => "an array".to_string(),
        "unit value" => "null".to_string(),
        g => match g.split_once(" `") {
            // "floating point `1.5`", "integer `-1`", "boolean `true`"
            Some((_, v)) => {
                let v = v.trim_end_matches('`');
                v.parse::<f64>()
                    .map_or_else(|_| v.to_string(), |x| Short(x).to_string())
            }
            // "string \"abc\""
            None => g.strip_prefix("string ").unwrap_or(g).to_string(),
        },
    };
    format!("expected {expected}, got {got}")
}

/// A key of the object at `parent` in `v` that is close to `name`, for a
/// missing field whose value was probably given under a misspelt key.
fn typo_of(v: &Value, parent: &str, root: &str, name: &str) -> Option<String> {
    let rel = parent.strip_prefix(root).unwrap_or(parent);
    let object = at_path(v, rel.trim_start_matches('.'))?.as_object()?;
    object
        .keys()
        .filter(|k| *k != name && distance(k, name) <= close(name))
        .min_by_key(|k| distance(k, name))
        .cloned()
}

/// The value at a path written as `a.b[2].c` (relative to `v`).
fn at_path<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    let mut cur = v;
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let (key, indices) = part.split_once('[').map_or((part, ""), |(k, i)| (k, i));
        if !key.is_empty() {
            cur = cur.get(key)?;
        }
        for index in indices.split('[').filter(|i| !i.is_empty()) {
            cur = cur.get(index.trim_end_matches(']').parse::<usize>().ok()?)?;
        }
    }
    Some(cur)
}

/// Refuses the first key of `given` that the parsed `value` does not have,
/// at any depth, naming the nearest valid key.
fn refuse_unknown<T: Serialize>(
    given: &Value,
    value: &T,
    what: &str,
    root: &str,
) -> Result<(), FieldError> {
    let known = as_value(value, what)?;
    let mut path = String::from(root);
    match first_unknown(given, &known, &mut path) {
        None => Ok(()),
        Some((parent, key, valid)) => {
            let mut field = parent.clone();
            push_key(&mut field, &key);
            let nearest = valid
                .iter()
                .filter(|k| distance(k, &key) <= close(&key))
                .min_by_key(|k| distance(k, &key));
            let message = match nearest {
                Some(k) => {
                    let mut suggestion = parent.clone();
                    push_key(&mut suggestion, k);
                    format!("unknown field `{field}`: did you mean `{suggestion}`?")
                }
                None => {
                    let of = if parent.is_empty() { what } else { &parent };
                    format!(
                        "unknown field `{field}` (the fields of {of} are: {})",
                        valid.join(", ")
                    )
                }
            };
            Err(FieldError::new(field, message))
        }
    }
}

/// The first key in `given` absent from `known` at the same place: its
/// parent's path, the key, and the keys valid there.
fn first_unknown(
    given: &Value,
    known: &Value,
    path: &mut String,
) -> Option<(String, String, Vec<String>)> {
    match (given, known) {
        (Value::Object(g), Value::Object(k)) => {
            for (key, v) in g {
                match k.get(key) {
                    None => return Some((path.clone(), key.clone(), k.keys().cloned().collect())),
                    Some(kv) => {
                        let len = path.len();
                        push_key(path, key);
                        let found = first_unknown(v, kv, path);
                        path.truncate(len);
                        if found.is_some() {
                            return found;
                        }
                    }
                }
            }
            None
        }
        (Value::Array(g), Value::Array(k)) => {
            for (i, (gv, kv)) in g.iter().zip(k).enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                let found = first_unknown(gv, kv, path);
                path.truncate(len);
                if found.is_some() {
                    return found;
                }
            }
            None
        }
        _ => None,
    }
}

/// The edit distance within which a key counts as a misspelling of `name`.
fn close(name: &str) -> usize {
    (name.chars().count() / 3).max(2)
}

/// Levenshtein distance between `a` and `b`, by characters.
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (diagonal + usize::from(ca != *cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// Removes the fields whose default is written as null: JSON has no ±∞ (a
/// threshold that is off by default), and `#[serde(default)]` restores them.
fn drop_nulls(v: &mut Value) {
    if let Value::Object(m) = v {
        m.retain(|_, x| !x.is_null());
        m.values_mut().for_each(drop_nulls);
    }
}

/// Writes `given` over `base`: objects field by field, anything else whole.
fn merge(base: &mut Value, given: Value) {
    match (base, given) {
        (Value::Object(b), Value::Object(g)) => {
            for (k, v) in g {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objects_merge_field_by_field_and_other_values_replace() {
        let mut base = serde_json::json!({"a": {"x": 1, "y": 2}, "b": [1, 2], "c": 3});
        merge(
            &mut base,
            serde_json::json!({"a": {"y": 5}, "b": [7], "d": 4}),
        );
        assert_eq!(
            base,
            serde_json::json!({"a": {"x": 1, "y": 5}, "b": [7], "c": 3, "d": 4})
        );
    }

    #[test]
    fn edit_distances() {
        assert_eq!(distance("torque_limits", "torque_limit"), 1);
        assert_eq!(distance("backtrak", "backtrack"), 1);
        assert_eq!(distance("", "abc"), 3);
        assert_eq!(distance("kitten", "sitting"), 3);
        assert_eq!(distance("same", "same"), 0);
    }

    #[test]
    fn serde_messages_read_as_expected_and_got() {
        assert_eq!(
            readable("invalid type: floating point `1.5`, expected usize"),
            "expected a whole number ≥ 0, got 1.5"
        );
        assert_eq!(
            readable("invalid value: integer `-1`, expected usize"),
            "expected a whole number ≥ 0, got -1"
        );
        assert_eq!(
            readable("invalid type: string \"x\", expected f64"),
            "expected a number, got \"x\""
        );
        assert_eq!(
            readable("invalid type: map, expected a sequence"),
            "expected an array, got an object"
        );
        assert_eq!(
            readable("invalid type: floating point `1e300`, expected u64"),
            "expected a whole number ≥ 0, got 1e300"
        );
        assert_eq!(readable("something else"), "something else");
    }

    #[test]
    fn only_an_object_is_an_input() {
        for text in ["[1]", "3", "null", "\"x\""] {
            let e = parse::<crate::problem::PdGains>(text, "pd", "").unwrap_err();
            assert_eq!(e.field, "pd", "{text}");
            assert!(
                e.message.starts_with("pd must be a JSON object"),
                "{}",
                e.message
            );
        }
    }

    #[test]
    fn paths_lead_into_arrays_and_objects() {
        let v = serde_json::json!({"a": {"b": [{"c": 1}, {"c": 2}]}});
        assert_eq!(at_path(&v, "a.b[1].c"), Some(&serde_json::json!(2)));
        assert_eq!(at_path(&v, ""), Some(&v));
        assert_eq!(at_path(&v, "a.x"), None);
        assert_eq!(at_path(&v, "a.b[7]"), None);
    }
}
