//! TOML handling: the parsed default table, parsing a user's text, rejecting keys the default lacks, and
//! merging a user table over the default key by key.

use super::{ConfigError, DEFAULT_CASE_TOML};

/// The embedded default case as a TOML table, parsed once (every case and sweep point is merged over it).
pub fn default_table() -> &'static toml::Table {
    static TABLE: std::sync::OnceLock<toml::Table> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| DEFAULT_CASE_TOML.parse().expect("the embedded default case parses"))
}

pub(super) fn parse_table(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    text.parse::<toml::Table>().map_err(|e| ConfigError::Parse {
        origin: origin.to_string(),
        message: e.to_string().trim().to_string(),
    })
}

/// Every key of `user` must exist in `reference` (the full default case), with tables where it has tables.
pub(super) fn reject_unknown_keys(
    user: &toml::Table,
    reference: &toml::Table,
    prefix: &str,
    origin: &str,
) -> Result<(), ConfigError> {
    for (key, value) in user {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match (reference.get(key), value) {
            (None, _) => {
                let allowed: Vec<&str> = reference.keys().map(String::as_str).collect();
                return Err(ConfigError::Parse {
                    origin: origin.to_string(),
                    message: format!("unknown key `{path}`; allowed here: {}", allowed.join(", ")),
                });
            }
            (Some(toml::Value::Table(r)), toml::Value::Table(u)) => reject_unknown_keys(u, r, &path, origin)?,
            (Some(toml::Value::Table(_)), other) => {
                return Err(ConfigError::Parse {
                    origin: origin.to_string(),
                    message: format!("`{path}` must be a table, not the {} `{other}`", other.type_str()),
                });
            }
            _ => {}
        }
    }
    Ok(())
}

/// Merges `over` into `base`: tables recursively, every other value replaced.
pub fn merge_into(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_into(b, o),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}
