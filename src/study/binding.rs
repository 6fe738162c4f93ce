//! The stepped parameter and the critical curve's second parameter are JSON pointers to numbers
//! of the study: every value they take is put at the pointer and the whole study validated
//! again, so that e.g. a thickness stepped from 0.1 to −0.05 is refused before any work
//! (`/parameter/end: -0.05 puts /material/thickness outside its range: must be a positive
//! finite number, got -0.05`) and, during a run, a step that would leave the range is an error
//! the path follower can cut.

use super::validate::validate_fields;
use super::{from_value, FieldError, FieldSpec, LoadSpec, StimulusSpec, Study};
use serde_json::Value;

/// A study with its stepped pointer bound once. Where the pointer names one of the numbers
/// studies step (the material's thickness, Young's modulus or Poisson's ratio, a constant, a
/// dielectric voltage, a `layers` amount, an isotropic stimulus's constant stretch or
/// curvature, a pressure's value, a volume ratio), each value is set on the study parsed once
/// and the study validated with its own checks; any other pointer puts the value into the JSON
/// and reads the study again ([`with_value`]). Either way a value outside a field's range is
/// the same error at the same field.
#[derive(Clone, Debug)]
pub struct BoundStudy {
    json: Value,
    pointer: String,
    /// The study, when the pointer has a typed setter.
    parsed: Option<Study>,
}

impl BoundStudy {
    /// `study` (read from `json`) with `pointer` bound.
    pub fn new(json: &Value, study: &Study, pointer: &str) -> Self {
        let typed = !pointer.contains('~') && set_typed(&mut study.clone(), pointer, 0.0);
        BoundStudy { json: json.clone(), pointer: pointer.to_string(), parsed: typed.then(|| study.clone()) }
    }

    /// The bound JSON pointer.
    pub fn pointer(&self) -> &str {
        &self.pointer
    }

    /// Whether values are set by a typed setter (not by reading the study again).
    pub fn is_typed(&self) -> bool {
        self.parsed.is_some()
    }

    /// The study with `value` at the pointer, validated ([`with_value`]'s errors).
    pub fn at(&self, value: f64) -> Result<Study, FieldError> {
        let Some(parsed) = &self.parsed else { return with_value(&self.json, &self.pointer, value) };
        if !value.is_finite() {
            return Err(FieldError::new(&self.pointer, format!("{value} is not a finite number")));
        }
        let mut study = parsed.clone();
        set_typed(&mut study, &self.pointer, value);
        match validate_fields(&study, &self.json).into_iter().next() {
            None => Ok(study),
            Some(e) => Err(FieldError::new(&self.pointer, outside(value, &self.pointer, &e))),
        }
    }
}

/// Sets `v` at `pointer` of `s` if the pointer is one of [`BoundStudy`]'s typed fields and
/// holds a number there; false (nothing set) otherwise.
fn set_typed(s: &mut Study, pointer: &str, v: f64) -> bool {
    fn put(slot: &mut f64, v: f64) -> bool {
        *slot = v;
        true
    }
    let some = |slot: &mut Option<f64>| slot.as_mut().is_some_and(|x| put(x, v));
    let number = |f: &mut FieldSpec| match f {
        FieldSpec::Number(x) => put(x, v),
        FieldSpec::Expr(_) => false,
    };
    let parts: Vec<&str> = pointer.split('/').skip(1).collect();
    match parts.as_slice() {
        ["material", "thickness"] => some(&mut s.material.thickness),
        ["material", "young"] => some(&mut s.material.young),
        ["material", "poisson"] => some(&mut s.material.poisson),
        ["constants", name] => s.constants.get_mut(*name).is_some_and(|c| put(c, v)),
        ["stimulus", field] => match (s.stimulus.as_mut(), *field) {
            (Some(StimulusSpec::Dielectric { voltage, .. }), "voltage") => put(voltage, v),
            (Some(StimulusSpec::Layers { amount, .. }), "amount") => number(amount),
            (Some(StimulusSpec::Isotropic { stretch, .. }), "stretch") => number(stretch),
            (Some(StimulusSpec::Isotropic { curvature, .. }), "curvature") => number(curvature),
            _ => false,
        },
        ["loads", k, field] => match (k.parse::<usize>().ok().and_then(|k| s.loads.get_mut(k)), *field) {
            (Some(LoadSpec::Pressure { value, .. }), "value") => put(value, v),
            (Some(LoadSpec::Volume { ratio, .. }), "ratio") => put(ratio, v),
            _ => false,
        },
        _ => false,
    }
}

/// The study with the number at `pointer` replaced by `value` (the parameter binding), validated:
/// a value outside the field's range (or one that makes another field invalid, e.g. a constant
/// in an expression) is an error at `pointer` that says which range.
pub fn with_value(json: &Value, pointer: &str, value: f64) -> Result<Study, FieldError> {
    let j = substituted(json, pointer, value)?;
    let study = from_value(&j)?;
    match validate_fields(&study, &j).into_iter().next() {
        None => Ok(study),
        Some(e) => Err(FieldError::new(pointer, outside(value, pointer, &e))),
    }
}

/// `json` with `value` at `pointer` (which must hold a number).
fn substituted(json: &Value, pointer: &str, value: f64) -> Result<Value, FieldError> {
    let mut j = json.clone();
    let slot = j.pointer_mut(pointer).ok_or_else(|| {
        FieldError::new(
            "/parameter/path",
            format!("`{pointer}` does not exist in the study: it must point to a number"),
        )
    })?;
    if !slot.is_number() {
        return Err(FieldError::new("/parameter/path", format!("`{pointer}` is not a number in the study")));
    }
    if !value.is_finite() {
        return Err(FieldError::new(pointer, format!("{value} is not a finite number")));
    }
    *slot = serde_json::json!(value);
    Ok(j)
}

/// "`value` puts `pointer` outside its range: …", naming the field that fails when it is
/// another one than `pointer` itself.
fn outside(value: f64, pointer: &str, e: &FieldError) -> String {
    if e.path == pointer {
        format!("{value} puts {pointer} outside its range: {}", e.message)
    } else {
        format!("{value} at {pointer} makes {} invalid: {}", e.path, e.message)
    }
}

/// Validates the study at every value the parameter (`start`, `end`, `min`, `max`, `targets`)
/// and the critical curve (`values`, with the parameter at `start`) put at their pointers;
/// pushes the new problems (paths not already in `errors`) at the value's own field.
pub(crate) fn check_values(s: &Study, json: &Value, errors: &mut Vec<FieldError>) {
    let bad_path = |p: &str| errors.iter().any(|e| e.path == p);
    let param = &s.parameter;
    let stepped = param.path != "load_factor" && !bad_path("/parameter/path");
    let mut found = Vec::new();
    if stepped {
        let mut values = vec![("/parameter/start".to_string(), param.start), ("/parameter/end".to_string(), param.end)];
        values.extend(param.min.map(|v| ("/parameter/min".to_string(), v)));
        values.extend(param.max.map(|v| ("/parameter/max".to_string(), v)));
        values.extend(param.targets.iter().enumerate().map(|(i, v)| (format!("/parameter/targets/{i}"), *v)));
        for (at, v) in values {
            found.extend(check_one(json, &[(param.path.as_str(), v)], &at, errors));
        }
    }
    if let Some(cc) = s.critical_curve.as_ref().filter(|_| !bad_path("/critical_curve/path")) {
        for (i, v) in cc.values.iter().enumerate() {
            let mut subs = vec![(cc.path.as_str(), *v)];
            if stepped {
                subs.push((param.path.as_str(), param.start));
            }
            found.extend(check_one(json, &subs, &format!("/critical_curve/values/{i}"), errors));
        }
    }
    errors.extend(found);
}

/// The first new problem of the study with the substitutions `subs`, reported at `at`.
fn check_one(json: &Value, subs: &[(&str, f64)], at: &str, known: &[FieldError]) -> Option<FieldError> {
    let mut j = json.clone();
    for (pointer, v) in subs {
        j = match substituted(&j, pointer, *v) {
            Ok(j) => j,
            Err(e) => return Some(FieldError::new(at, e.message)),
        };
    }
    let study = match from_value(&j) {
        Ok(s) => s,
        Err(e) => return Some(FieldError::new(at, outside(subs[0].1, subs[0].0, &e))),
    };
    let new = validate_fields(&study, &j).into_iter().find(|e| !known.iter().any(|k| k.path == e.path))?;
    Some(FieldError::new(at, outside(subs[0].1, subs[0].0, &new)))
}
