//! Scalar fields given in study files: a number, or an expression of the reference position and
//! the study's named constants (parsed with `exmex`).
//!
//! Variables available in an expression: `x`, `y`, `z` (reference position, m), `r` (distance
//! from the z axis, m), `theta` (azimuth about z, rad), `u`, `v` (patch parameters in [0, 1]),
//! and every name in the study's `constants` table.

use exmex::prelude::*;
use exmex::{literal_matcher_from_pattern, FloatOpsFactory, MatchLiteral};

// Numbers with an exponent too (1e-3, 2.5E6): exmex's default literal pattern stops at the `e`,
// and "1e-3*g" failed to parse.
literal_matcher_from_pattern!(Number, r"^([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?");

/// A parsed expression of f64 values with [`Number`] literals.
type Parsed = FlatEx<f64, FloatOpsFactory<f64>, Number>;

/// Parses `text`, with the error naming the expression.
fn parse(text: &str) -> Result<Parsed, String> {
    Parsed::parse(text).map_err(|e| format!("cannot parse expression \"{text}\": {e}"))
}
use std::collections::BTreeMap;

/// A compiled scalar field.
#[derive(Clone, Debug)]
pub enum Field {
    /// A constant value.
    Constant(f64),
    /// A compiled expression and, for each of its variables (in exmex's order), where its value comes from.
    /// (Boxed: a compiled expression is ~1 kB, a constant 8 bytes, and most fields are constants.)
    Expr { text: String, expr: Box<Parsed>, slots: Vec<Slot> },
}

/// Source of one expression variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Slot {
    /// Position-dependent variable (index into [`PointVars::values`]).
    Point(usize),
    /// A constant's value, fixed at compile time.
    Value(f64),
}

/// Names of the position variables, in the order of [`PointVars::values`].
pub const POINT_VARS: [&str; 7] = ["x", "y", "z", "r", "theta", "u", "v"];

/// Names an expression reads as built-in constants (exmex's): a study constant with one of
/// these names would be silently shadowed, so study validation rejects them.
pub const BUILTIN_CONSTANTS: [&str; 6] = ["PI", "π", "E", "e", "TAU", "τ"];

/// Position variables at one point.
#[derive(Clone, Copy, Debug)]
pub struct PointVars {
    /// Values of [`POINT_VARS`].
    pub values: [f64; 7],
}

impl PointVars {
    /// Variables at reference position `x` (m) and patch parameters `(u, v)`.
    pub fn new(x: [f64; 3], uv: [f64; 2]) -> Self {
        let r = x[0].hypot(x[1]);
        PointVars { values: [x[0], x[1], x[2], r, x[1].atan2(x[0]), uv[0], uv[1]] }
    }
}

impl Field {
    /// Compiles a number or an expression string; errors name the unknown variable or the syntax problem.
    pub fn compile(spec: &crate::study::FieldSpec, constants: &BTreeMap<String, f64>) -> Result<Self, String> {
        let text = match spec {
            crate::study::FieldSpec::Number(v) => return Ok(Field::Constant(*v)),
            crate::study::FieldSpec::Expr(t) => t.clone(),
        };
        let expr = parse(&text)?;
        let mut slots = Vec::new();
        for name in expr.var_names() {
            if let Some(i) = POINT_VARS.iter().position(|v| v == name) {
                slots.push(Slot::Point(i));
            } else if let Some(c) = constants.get(name) {
                slots.push(Slot::Value(*c));
            } else {
                return Err(format!(
                    "expression \"{text}\" uses unknown variable `{name}` (known: {}, and the study's constants)",
                    POINT_VARS.join(", ")
                ));
            }
        }
        Ok(Field::Expr { text, expr: Box::new(expr), slots })
    }

    /// Value at a point; a non-finite value is an error naming the expression.
    pub fn eval(&self, at: &PointVars) -> Result<f64, String> {
        match self {
            Field::Constant(v) => Ok(*v),
            Field::Expr { text, expr, slots } => {
                let vals: Vec<f64> = slots
                    .iter()
                    .map(|s| match s {
                        Slot::Point(i) => at.values[*i],
                        Slot::Value(v) => *v,
                    })
                    .collect();
                let v = expr.eval(&vals).map_err(|e| format!("evaluating \"{text}\": {e}"))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(format!("expression \"{text}\" is not finite ({v}) at x = {:?}", &at.values[..3]))
                }
            }
        }
    }

    /// True when the field does not depend on position.
    pub fn is_constant(&self) -> bool {
        matches!(self, Field::Constant(_))
            || matches!(self, Field::Expr { slots, .. } if slots.iter().all(|s| matches!(s, Slot::Value(_))))
    }
}

/// An expression of one scalar parameter `p` and the study's constants: an analytic reference
/// curve y(p) of a study's `plot` section (e.g. `"0.7525*p"`).
#[derive(Clone, Debug)]
pub struct ParameterExpr {
    text: String,
    expr: Parsed,
    /// For each exmex variable: `None` for the parameter, else a constant's value.
    slots: Vec<Option<f64>>,
}

/// Name of the parameter variable in a [`ParameterExpr`].
pub const PARAMETER_VAR: &str = "p";

impl ParameterExpr {
    /// Compiles `text`. `p` is the parameter; so is `alias` (the stepped constant's own name,
    /// when the study parameter is `/constants/NAME`, so that it does not read its start value).
    /// Other variables must be study constants.
    pub fn compile(text: &str, alias: Option<&str>, constants: &BTreeMap<String, f64>) -> Result<Self, String> {
        let expr = parse(text)?;
        let mut slots = Vec::new();
        for name in expr.var_names() {
            if name == PARAMETER_VAR || Some(name.as_str()) == alias {
                slots.push(None);
            } else if let Some(c) = constants.get(name) {
                slots.push(Some(*c));
            } else {
                return Err(format!("expression \"{text}\" uses unknown variable `{name}` (known: {PARAMETER_VAR}, the parameter, and the study's constants)"));
            }
        }
        Ok(ParameterExpr { text: text.to_string(), expr, slots })
    }

    /// Value at parameter `p`; NaN where the expression is undefined (a plot skips it).
    pub fn eval(&self, p: f64) -> f64 {
        let vals: Vec<f64> = self.slots.iter().map(|s| s.unwrap_or(p)).collect();
        self.expr.eval(&vals).unwrap_or(f64::NAN)
    }

    /// The expression as written.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// A derived output: an expression of a state's other outputs (by name), their values at the
/// run's first point (`NAME_0`), the parameter (`p`, or the stepped constant's own name) and the
/// study's constants, e.g. `"mean_curvature / mean_curvature_0"` or `"gap / d0"`.
#[derive(Clone, Debug)]
pub struct OutputExpr {
    expr: Parsed,
    slots: Vec<OutputSlot>,
}

/// Source of one variable of an [`OutputExpr`].
#[derive(Clone, Debug, PartialEq)]
enum OutputSlot {
    /// The named output at the state.
    Output(String),
    /// The named output at the run's first point.
    Initial(String),
    /// The parameter.
    Parameter,
    /// A constant's value.
    Value(f64),
}

impl OutputExpr {
    /// Compiles `text` over the outputs `outputs` (those it may read), the parameter (`p`, and
    /// `alias` as in [`ParameterExpr::compile`]) and `constants`.
    pub fn compile(
        text: &str,
        outputs: &[&str],
        alias: Option<&str>,
        constants: &BTreeMap<String, f64>,
    ) -> Result<Self, String> {
        let expr = parse(text)?;
        let slot = |name: &str| -> Option<OutputSlot> {
            if outputs.contains(&name) {
                return Some(OutputSlot::Output(name.into()));
            }
            if let Some(base) = name.strip_suffix("_0").filter(|b| outputs.contains(b)) {
                return Some(OutputSlot::Initial(base.into()));
            }
            if name == PARAMETER_VAR || Some(name) == alias {
                return Some(OutputSlot::Parameter);
            }
            constants.get(name).map(|c| OutputSlot::Value(*c))
        };
        let slots = expr
            .var_names()
            .iter()
            .map(|name| {
                slot(name).ok_or_else(|| {
                    format!(
                        "expression \"{text}\" uses unknown variable `{name}` (known: the outputs {}, their first values NAME_0, {PARAMETER_VAR} for the parameter, and the study's constants)",
                        outputs.join(", ")
                    )
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(OutputExpr { expr, slots })
    }

    /// Value at a state with outputs `values` and parameter `p`, the run's first point having
    /// `initial`; NaN where the expression is undefined there (e.g. a ratio to a zero start).
    pub fn eval(&self, values: &BTreeMap<String, f64>, initial: &BTreeMap<String, f64>, p: f64) -> f64 {
        let get = |m: &BTreeMap<String, f64>, k: &str| m.get(k).copied().unwrap_or(f64::NAN);
        let vals: Vec<f64> = self
            .slots
            .iter()
            .map(|s| match s {
                OutputSlot::Output(k) => get(values, k),
                OutputSlot::Initial(k) => get(initial, k),
                OutputSlot::Parameter => p,
                OutputSlot::Value(c) => *c,
            })
            .collect();
        self.expr.eval(&vals).unwrap_or(f64::NAN)
    }
}
