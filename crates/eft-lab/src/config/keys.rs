//! Reading and setting a configuration by dotted key (`controller.rate_hz`,
//! `sensors.lvdt.noise_std`): the one implementation behind the CLI's flags, a batch's
//! sweep and Python's `Config[...]`.

use super::{LabConfig, parse_config};
use crate::error::LabError;

/// A bad key: not `section.key`, no such section, or no such key in it.
fn unknown(key: &str) -> LabError {
    LabError::field(key, "is not a configuration key".into())
}

fn table_of(cfg: &LabConfig) -> Result<toml::Table, LabError> {
    toml::Table::try_from(cfg).map_err(LabError::internal)
}

fn from_table(table: toml::Table, key: &str) -> Result<LabConfig, LabError> {
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| LabError::field(key, e.message().trim_end().to_string()))
}

/// `value` with integers turned into floats where the key holds floats (`rate_hz = 2048`,
/// `masses_kg = [1000, 2000]`).
fn coerce(current: Option<&toml::Value>, value: toml::Value) -> toml::Value {
    use toml::Value as V;
    match (current, value) {
        (Some(V::Float(_)), V::Integer(i)) => V::Float(i as f64),
        (Some(V::Array(a)), V::Array(b)) if a.first().is_some_and(V::is_float) => V::Array(
            b.into_iter()
                .map(|x| match x {
                    V::Integer(i) => V::Float(i as f64),
                    other => other,
                })
                .collect(),
        ),
        (_, value) => value,
    }
}

/// Keys whose value may be absent from the resolved TOML (optional sections).
const OPTIONAL: [&str; 1] = ["specimen.hysteresis"];

impl LabConfig {
    /// The value at dotted `key`, as TOML; errors name the key.
    pub fn get(&self, key: &str) -> Result<toml::Value, LabError> {
        let mut node = toml::Value::Table(table_of(self)?);
        for part in key.split('.') {
            node = match node {
                toml::Value::Table(mut t) => t.remove(part).ok_or_else(|| unknown(key))?,
                _ => return Err(unknown(key)),
            };
        }
        Ok(node)
    }

    /// Whether dotted `key` is a configuration key (one that holds a value, or an optional
    /// one that [`LabConfig::set`] accepts).
    pub fn has_key(&self, key: &str) -> bool {
        OPTIONAL.contains(&key) || self.get(key).is_ok()
    }

    /// Every dotted key that holds a value, in the TOML's order (sensor channels expanded).
    pub fn keys(&self) -> Result<Vec<String>, LabError> {
        let mut out = Vec::new();
        for (section, value) in table_of(self)? {
            let Some(t) = value.as_table() else {
                out.push(section);
                continue;
            };
            for (k, v) in t {
                match v.as_table() {
                    Some(inner) => out.extend(inner.keys().map(|k2| format!("{section}.{k}.{k2}"))),
                    None => out.push(format!("{section}.{k}")),
                }
            }
        }
        Ok(out)
    }

    /// Set dotted `key` to `value`, checked by deserialising the whole configuration again;
    /// integers are accepted where the key holds floats. Setting a section's `preset` to a
    /// name other than "custom" replaces the whole section by the preset (the valve keeps
    /// its flow law), as the `--valve` flag does. Unknown keys and ill-typed values are
    /// errors naming the key; nothing changes on error.
    pub fn set(&mut self, key: &str, value: toml::Value) -> Result<(), LabError> {
        let (section, field) = key.split_once('.').ok_or_else(|| unknown(key))?;
        let mut table = table_of(self)?;
        if field == "preset" && value.as_str().is_some_and(|p| p != "custom") {
            let name = value.as_str().unwrap_or_default();
            let text = format!("[{section}]\npreset = {}\n", toml::Value::from(name));
            let preset = parse_config(&text, &format!("<{key}>"))
                .map_err(|_| LabError::field(key, format!("unknown preset \"{name}\"")))?;
            let mut sec = table_of(&preset)?
                .remove(section)
                .ok_or_else(|| unknown(key))?;
            if let (Some(t), Some(flow)) = (sec.as_table_mut(), self.flow_law_of(section)) {
                t.insert("flow".into(), flow);
            }
            table.insert(section.into(), sec);
            *self = from_table(table, key)?;
            return Ok(());
        }
        let mut node = table.get_mut(section).ok_or_else(|| unknown(key))?;
        let mut parts: Vec<&str> = field.split('.').collect();
        let last = parts.pop().unwrap_or_default();
        for part in parts {
            node = node.get_mut(part).ok_or_else(|| unknown(key))?;
        }
        let slot = node.as_table_mut().ok_or_else(|| unknown(key))?;
        if !slot.contains_key(last) && !OPTIONAL.contains(&key) {
            return Err(unknown(key));
        }
        let value = coerce(slot.get(last), value);
        slot.insert(last.into(), value);
        *self = from_table(table, key)?;
        Ok(())
    }

    /// The valve's flow law, kept across a change of valve preset.
    fn flow_law_of(&self, section: &str) -> Option<toml::Value> {
        (section == "valve").then(|| toml::Value::from(self.valve.flow.name()))
    }
}
