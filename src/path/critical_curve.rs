//! Critical curves: the first critical point of the path for each value of a second parameter.

use crate::model::problem::ShellProblem;
use crate::path::continuation::{self, Point, Start};
use crate::path::problem::Problem;
use crate::study::runner::{continuation_settings, Progress};
use crate::study::{self, LoadedStudy};

/// The first located fold or bifurcation of the path for each value of a second parameter
/// (critical voltage against thickness, critical thickness against the metric's curvature):
/// `{"path", "parameter", "points": [{"value", "critical", "kind", "multiplicity", "class"?} |
/// {"value", "error"}]}` (`class`: the side stability class of the point, a circumferential
/// family of a shell of revolution or a symmetry class). On the model the study runs on
/// (`/model`).
pub fn critical_curve(
    loaded: &LoadedStudy,
    cc: &crate::study::CriticalCurveSpec,
    log: &mut dyn FnMut(&Progress),
) -> serde_json::Value {
    let mut points = Vec::new();
    for &v in &cc.values {
        let point = critical_point(loaded, &cc.path, v).unwrap_or_else(|e| serde_json::json!({"value": v, "error": e}));
        log(&Progress {
            name: cc.path.clone(),
            parameter: v,
            step: points.len(),
            ds: 0.0,
            iterations: 0,
            kind: format!("critical curve point: {point}"),
        });
        points.push(point);
    }
    serde_json::json!({"path": cc.path, "parameter": loaded.study.parameter.path, "points": points})
}

fn critical_point(loaded: &LoadedStudy, path: &str, value: f64) -> Result<serde_json::Value, String> {
    let mut json = loaded.json.clone();
    *json.pointer_mut(path).ok_or("critical_curve path vanished")? = serde_json::json!(value);
    let study = study::from_value(&json).map_err(|e| e.message)?;
    let one = LoadedStudy { study, json };
    let mut set = continuation_settings(&one.study);
    set.stop_at_event = true;
    let p0 = one.study.parameter.start;
    let (p, kind, m, class) = if crate::study::runner::revolution::applies(&one) {
        let (mut pr, _) = crate::study::runner::revolution::translate_path(&one)?;
        first_critical(&mut pr, p0, &set)?
    } else {
        first_critical(&mut ShellProblem::new(&one).map_err(|e| e.to_string())?, p0, &set)?
    };
    let mut point = serde_json::json!({"value": value, "critical": p, "kind": kind, "multiplicity": m});
    if let Some(class) = class {
        point["class"] = class.into();
    }
    Ok(point)
}

/// The first located fold or bifurcation of the path from u = 0 at p0: its parameter value,
/// kind, multiplicity and (a side class's point) the class.
fn first_critical<P: Problem>(
    pr: &mut P,
    p0: f64,
    set: &continuation::Settings,
) -> Result<(f64, String, usize, Option<String>), String> {
    let classes = pr.side_classes();
    let mut found = None;
    let mut emit = |pt: &Point, _: &mut P| -> Result<(), String> {
        if let Some(c) = &pt.critical {
            let kind = serde_json::to_value(pt.kind).unwrap().as_str().unwrap().to_string();
            found.get_or_insert((pt.state.p, kind, c.multiplicity, c.class.map(|k| classes[k].clone())));
        }
        Ok(())
    };
    let zero = vec![0.0; pr.dim()];
    continuation::follow(pr, Start::Fresh { u0: zero, p0 }, set, &mut emit).map_err(|e| e.to_string())?;
    found.ok_or_else(|| "no fold or bifurcation in the parameter range".to_string())
}
