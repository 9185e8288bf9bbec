//! A [`Choice`] in TOML, written and read as its name: `#[serde(with = "choice")]`.

use eft_core::Choice;
use serde::{Deserialize, Deserializer, Serializer};

/// The names of `T`'s variants, quoted and comma-separated, for messages.
pub fn names<T: Choice>() -> String {
    let quoted: Vec<String> = T::ALL.iter().map(|c| format!("\"{}\"", c.name())).collect();
    quoted.join(", ")
}

/// The variant of `T` called `name`, or a message listing the names.
pub fn parse<T: Choice>(name: &str) -> Result<T, String> {
    T::from_name(name).ok_or_else(|| format!("\"{name}\" is not one of {}", names::<T>()))
}

pub(crate) fn serialize<T: Choice, S: Serializer>(c: &T, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(c.name())
}

pub(crate) fn deserialize<'de, T: Choice, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
    let name = String::deserialize(d)?;
    parse(&name).map_err(serde::de::Error::custom)
}

/// The JSON Schema of a `T` in TOML: one of its names
/// (`#[schemars(schema_with = "choice::schema::<T>")]`).
pub(crate) fn schema<T: Choice>(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
    let names: Vec<&str> = T::ALL.iter().map(|c| c.name()).collect();
    schemars::json_schema!({ "type": "string", "enum": names })
}
