//! Reference values and tolerances of the tests, one entry per check in `tests/reference.toml`:
//! `reference("coupled.disk_drag")` is the entry `disk_drag` of its `[coupled]` table.
//! A bound (a residual, a difference between runs) has the exact value 0.
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// One checked quantity: its reference value and the tolerance it is asserted to.
#[derive(Clone, Copy, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    pub value: f64,
    pub tol: f64,
}

pub type Table = BTreeMap<String, BTreeMap<String, Reference>>;

pub const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference.toml");

/// The whole file, read once per test binary.
pub fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(|| {
        let text = std::fs::read_to_string(PATH).unwrap_or_else(|e| panic!("{PATH}: {e}"));
        toml::from_str(&text).unwrap_or_else(|e| panic!("{PATH}: {e}"))
    })
}

/// The entry `table.key`; panics naming it when tests/reference.toml has none.
pub fn reference(name: &str) -> Reference {
    let (group, key) = name
        .split_once('.')
        .unwrap_or_else(|| panic!("reference {name:?}: expected \"table.key\""));
    *table()
        .get(group)
        .and_then(|t| t.get(key))
        .unwrap_or_else(|| panic!("{PATH}: no entry {key} in [{group}]"))
}

/// The tolerance of the entry `table.key`.
pub fn tol(name: &str) -> f64 {
    reference(name).tol
}
