//! Bounded, deterministic fuzzing of the study parser and validator (and of admission for the
//! studies that pass validation and are small): random JSON documents and random mutations of
//! the shipped studies (a random pointer replaced by a random JSON value of any type, deep
//! nesting and long strings included, or removed). Nothing may panic, and every rejection must
//! be a non-empty list of errors whose paths are JSON pointers into the document (or to the
//! parent of a missing field).

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed, TestRunner};
use serde_json::{Map, Value};
use stimshell::study;

/// A fixed seed and case count: the same cases on every run, well under 20 s in release mode.
fn runner(cases: u32, seed: u64) -> TestRunner {
    TestRunner::new(Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    })
}

/// Any JSON value: scalars (numbers of every magnitude, short and long strings, including
/// expression-like and pointer-like ones) and nested lists and objects, up to 12 levels.
fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        prop_oneof![any::<f64>(), -10.0..10.0f64, Just(0.0), Just(1e300), Just(-1e-300)]
            .prop_map(|x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)),
        prop_oneof![
            "[a-z_]{0,12}",
            Just("NaN".to_string()),
            Just("1/0".to_string()),
            Just("/material/thickness".to_string()),
            Just("u0".to_string()),
            ".{200,2000}",
        ]
        .prop_map(Value::String),
    ];
    leaf.prop_recursive(12, 64, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            prop::collection::vec(("[a-z_]{1,10}", inner), 0..6)
                .prop_map(|kv| Value::Object(kv.into_iter().collect::<Map<_, _>>())),
        ]
    })
}

/// Every pointer of `v`.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    out.push(at.clone());
    match v {
        Value::Object(m) => {
            m.iter().for_each(|(k, x)| pointers(x, format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")), out))
        }
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| pointers(x, format!("{at}/{i}"), out)),
        _ => {}
    }
}

/// The shipped studies as JSON.
fn shipped() -> Vec<Value> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files.iter().map(|f| serde_json::from_str(&std::fs::read_to_string(f).unwrap()).unwrap()).collect()
}

/// Parses `doc`; on rejection checks the error list and its paths; on acceptance of a small
/// study runs admission (which may refuse, with the same checks on its paths).
fn check(doc: &Value) -> Result<(), TestCaseError> {
    let text = doc.to_string();
    match study::parse(&text, "fuzz") {
        Ok(l) => {
            if stimshell::study::admission::memory_estimate(&l.study).bytes < 20_000_000 {
                if let Err(e) = stimshell::study::admission::admit(&l) {
                    check_paths(doc, &e)?;
                }
            }
            Ok(())
        }
        Err(e) => check_paths(doc, &e),
    }
}

fn check_paths(doc: &Value, e: &study::StudyError) -> Result<(), TestCaseError> {
    prop_assert!(!e.errors.is_empty(), "a rejection without errors");
    for err in &e.errors {
        let p = &err.path;
        prop_assert!(p.is_empty() || p.starts_with('/'), "not a JSON pointer: {p:?}");
        prop_assert!(!err.message.trim().is_empty(), "empty message at {p}");
        if doc.is_object() && !err.message.starts_with("not valid JSON") {
            let parent = p.rsplit_once('/').map_or("", |(a, _)| a);
            prop_assert!(
                doc.pointer(p).is_some() || doc.pointer(parent).is_some(),
                "{p} is not in the document (nor its parent): {}",
                err.message
            );
        }
    }
    Ok(())
}

#[test]
fn random_documents_are_rejected_cleanly() {
    runner(1500, 0x5717_5e11).run(&json_value(), |doc| check(&doc)).unwrap();
    // Documents that look like studies: random values under the study's own keys.
    let keys = ["name", "geometry", "discretization", "material", "stimulus", "supports", "parameter", "outputs"];
    let study_like = prop::collection::vec(json_value(), keys.len())
        .prop_map(move |vals| Value::Object(keys.iter().map(|k| k.to_string()).zip(vals).collect()));
    runner(1500, 0x0dd_ba11).run(&study_like, |doc| check(&doc)).unwrap();
}

#[test]
fn random_mutations_of_the_shipped_studies_are_rejected_cleanly() {
    let studies = shipped();
    let strategy = (0..studies.len(), any::<prop::sample::Index>(), prop::option::weighted(0.85, json_value()));
    runner(4000, 0x00c0_ffee)
        .run(&strategy, |(s, at, value)| {
            let mut doc = studies[s].clone();
            let mut all = Vec::new();
            pointers(&doc, String::new(), &mut all);
            let p = at.get(&all).clone();
            match (p.rsplit_once('/'), value) {
                (None, Some(v)) => doc = v,
                (None, None) => doc = Value::Null,
                (Some((parent, key)), v) => match (doc.pointer_mut(parent).unwrap(), v) {
                    (Value::Object(m), Some(v)) => {
                        m.insert(key.replace("~1", "/").replace("~0", "~"), v);
                    }
                    (Value::Object(m), None) => {
                        m.remove(&key.replace("~1", "/").replace("~0", "~"));
                    }
                    (Value::Array(a), Some(v)) => a[key.parse::<usize>().unwrap()] = v,
                    (Value::Array(a), None) => {
                        a.remove(key.parse::<usize>().unwrap());
                    }
                    _ => {}
                },
            }
            check(&doc)
        })
        .unwrap();
}

#[test]
fn random_text_is_rejected_cleanly() {
    runner(2000, 0x7e47)
        .run(&".{0,300}", |text| {
            if let Err(e) = study::parse(&text, "fuzz") {
                prop_assert!(!e.errors.is_empty());
                prop_assert!(e.errors.iter().all(|e| e.path.is_empty() || e.path.starts_with('/')));
            }
            Ok(())
        })
        .unwrap();
    // Deep nesting past serde_json's recursion limit is an error, not a stack overflow.
    let deep = format!("{}{}", "[".repeat(10_000), "]".repeat(10_000));
    assert!(study::parse(&deep, "deep").is_err());
}
