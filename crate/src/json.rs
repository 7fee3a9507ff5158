//! Settings from JSON as overlays on their defaults.
//!
//! A settings struct nested in another may have defaults of its own that
//! differ from its type's `Default` (the adjoint method's `al.rho0` is 1000,
//! `AlSettings::default()`'s 10). serde's `#[serde(default)]` fills a missing
//! field from the field type's `Default`, so a partial nested object would
//! lose the parent's values. Merging the given JSON object into the JSON of
//! the parent's default, recursively, keeps every documented default at
//! every depth. Every settings struct has `#[serde(default)]` as well, for
//! the fields JSON cannot hold (see [`overlay_defaults`]).

use crate::error::FieldError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

/// `T` from `text`, every field it leaves out taken from `T::default()`;
/// "" (or blanks) gives the default. A parse error names `what` as its field.
pub fn overlay_defaults<T>(text: &str, what: &str) -> Result<T, FieldError>
where
    T: Serialize + DeserializeOwned + Default,
{
    if text.trim().is_empty() {
        return Ok(T::default());
    }
    let malformed =
        |e: serde_json::Error| FieldError::new(what, format!("malformed {what} JSON: {e}"));
    let given: Value = serde_json::from_str(text).map_err(malformed)?;
    let mut merged = serde_json::to_value(T::default()).map_err(malformed)?;
    drop_nulls(&mut merged);
    merge(&mut merged, given);
    serde_json::from_value(merged).map_err(malformed)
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
}
