//! The shipped studies (`studies/`) as the tests start from them.
#![allow(dead_code)] // each test crate uses a part

use std::path::Path;

/// The JSON of the shipped study `name` (e.g. `"scordelis_lo.json"`).
pub fn shipped(name: &str) -> serde_json::Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies").join(name);
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The shipped study `name` on `elements`, parsed and validated.
pub fn shipped_on(name: &str, elements: [usize; 2]) -> stimshell::study::Study {
    let mut v = shipped(name);
    v["discretization"]["elements"] = serde_json::json!(elements);
    stimshell::study::parse(&v.to_string(), name).unwrap_or_else(|e| panic!("{e}")).study
}
