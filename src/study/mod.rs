//! Study files: parsing with field paths in every error, semantic validation, and setting the
//! study parameter by JSON pointer.

#[macro_use]
mod tagged;
pub mod admission;
mod binding;
pub mod compile;
pub mod expr;
pub mod json;
mod messages;
pub mod runner;
mod schema;
mod validate;

pub use binding::{with_value, BoundStudy};
pub use schema::*;
pub use validate::{closed_directions, edge_exists, validate};

use std::fmt;
use std::path::Path;

/// One problem in a study file: where (a JSON pointer such as `/material/poisson`) and why.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldError {
    /// JSON pointer of the offending field (`""` for the whole document).
    pub path: String,
    /// What is wrong and what is expected.
    pub message: String,
}

impl FieldError {
    /// A new error at `path`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        FieldError { path: path.into(), message: message.into() }
    }
}

/// All problems found in a study file.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyError {
    /// File name or description of the source.
    pub source: String,
    /// The problems, in document order where possible.
    pub errors: Vec<FieldError>,
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "invalid study {}:", self.source)?;
        for e in &self.errors {
            let at = if e.path.is_empty() { "(document)" } else { &e.path };
            writeln!(f, "  {at}: {}", e.message)?;
        }
        Ok(())
    }
}

impl std::error::Error for StudyError {}

/// A parsed and validated study together with its JSON text (kept for the parameter binding
/// and for the result file).
#[derive(Clone, Debug)]
pub struct LoadedStudy {
    /// Typed study.
    pub study: Study,
    /// The document as parsed.
    pub json: serde_json::Value,
}

/// Reads, parses and validates a study file.
pub fn load(path: &Path) -> Result<LoadedStudy, StudyError> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| StudyError {
        source: source.clone(),
        errors: vec![FieldError::new("", format!("cannot read file: {e}"))],
    })?;
    parse(&text, &source)
}

/// Parses and validates a study from JSON text; `source` names it in errors. Duplicate keys,
/// a document that is not an object, the first deserialization error and every semantic
/// problem are reported, each at its JSON pointer.
pub fn parse(text: &str, source: &str) -> Result<LoadedStudy, StudyError> {
    let err = |errors| StudyError { source: source.to_string(), errors };
    let (json, mut errors) =
        json::parse_strict(text).map_err(|e| err(vec![FieldError::new("", format!("not valid JSON: {e}"))]))?;
    match from_value(&json) {
        Err(e) => errors.push(e),
        Ok(study) => {
            errors.extend(validate(&study, &json));
            if errors.is_empty() {
                return Ok(LoadedStudy { study, json });
            }
        }
    }
    Err(err(errors))
}

/// Typed study from a JSON value; the error carries the path of the failing field and says
/// what is accepted there.
pub fn from_value(json: &serde_json::Value) -> Result<Study, FieldError> {
    if !json.is_object() {
        return Err(FieldError::new(
            "",
            format!("not a study: the document must be a JSON object, got {}", json::describe(json)),
        ));
    }
    serde_path_to_error::deserialize(json).map_err(messages::located)
}
