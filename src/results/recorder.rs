//! The recorder of a run: steps, events and branches collected and streamed to the run
//! directory as they are found, with the outputs, spectra and modes of every recorded state.

use crate::linalg::Inertia;
use crate::model::problem::ShellProblem;
use crate::path::continuation::{self, Critical, Point, State};
use crate::path::hermite;
use crate::path::problem::Problem;
use crate::path::stability;
use crate::results::output;
use crate::results::states::{Driver, StateRecord};
use crate::results::{BranchRecord, EventRecord, FurtherMode, ResultWriter, StepRecord};
use crate::shell::Order;
use crate::study::runner::Progress;
use std::collections::BTreeMap;
use std::time::Instant;

/// The part of a critical mode's M-norm (of the model's own class) beyond which the rigid
/// motions that only springs hold are not projected out of it: the remainder, under 44 % of the
/// norm, would be the round-off of an eigen solve that returned the springs' motion.
const RESOLVED_RIGID: f64 = 0.9;
/// Collects the records of a run and streams them to its directory as they are found.
pub(crate) struct Recorder<'a> {
    pub(crate) writer: ResultWriter,
    pub(crate) steps: Vec<StepRecord>,
    pub(crate) events: Vec<EventRecord>,
    /// Every branch line written (a plan, then its end).
    pub(crate) branches: Vec<BranchRecord>,
    pub(crate) warnings: Vec<String>,
    pub(crate) log: &'a mut dyn FnMut(&Progress),
    pub(crate) pname: String,
    /// Branch being recorded and its depth.
    pub(crate) branch: usize,
    pub(crate) depth: usize,
    /// Start vector of the next eigen-solve.
    pub(crate) warm: Option<Vec<f64>>,
    /// Continuous edge rotations at the last recorded state of the path being followed (rad).
    pub(crate) history: Vec<f64>,
    /// The previous step of the branch being recorded (for turning points of outputs).
    pub(crate) previous: Option<usize>,
    /// Branches planned at bifurcations and not yet followed: id → start state.
    pub(crate) plans: BTreeMap<usize, State>,
    /// The stability classes of a symmetry-reduced model: its own and its side classes' labels
    /// (`ShellProblem::stability_classes`); None without symmetry planes.
    pub(crate) classes: Option<(String, Vec<String>)>,
}

/// Driver state of a continuation point as a state record (step and branch set on recording).
pub(crate) fn continuation_record(pt: &Point) -> StateRecord {
    let s = &pt.state;
    StateRecord {
        driver: Driver::Continuation,
        resumable: matches!(pt.kind, continuation::Kind::Start | continuation::Kind::Regular),
        p: s.p,
        u: s.u.clone(),
        tu: s.tu.clone(),
        tp: s.tp,
        ds: s.ds,
        s: s.s,
        w: s.w,
        steps: s.steps,
        ..Default::default()
    }
}

/// The continuation state of a record.
pub(crate) fn continuation_state(r: &StateRecord) -> State {
    State { u: r.u.clone(), p: r.p, tu: r.tu.clone(), tp: r.tp, ds: r.ds, s: r.s, w: r.w, steps: r.steps }
}

pub(crate) fn kind_name(k: continuation::Kind) -> String {
    serde_json::to_value(k).expect("kinds serialize").as_str().expect("a string").to_string()
}

impl Recorder<'_> {
    pub(crate) fn io<T>(&self, r: std::io::Result<T>) -> Result<T, String> {
        r.map_err(|e| format!("writing results to {}: {e}", self.writer.dir().display()))
    }

    /// Writes a branch line and keeps it.
    pub(crate) fn branch_line(&mut self, b: BranchRecord) -> Result<(), String> {
        let r = self.writer.branch(&b);
        self.io(r)?;
        self.branches.push(b);
        Ok(())
    }

    /// The last line of branch `id`.
    pub(crate) fn branch_of(&self, id: usize) -> Option<&BranchRecord> {
        self.branches.iter().rev().find(|b| b.id == id)
    }

    /// Starts recording branch `id` (its plan, or the main path).
    pub(crate) fn open_branch(&mut self, id: usize) {
        self.branch = id;
        self.depth = self.branch_of(id).map_or(0, |b| b.depth);
        self.previous = None;
        let parent = self.branch_of(id).and_then(|b| b.parent_event);
        (self.log)(&Progress {
            name: self.pname.clone(),
            parameter: f64::NAN,
            step: self.steps.len(),
            ds: 0.0,
            iterations: 0,
            kind: format!("branch {id} from event {}", parent.map_or(-1, |p| p as i64)),
        });
    }

    pub(crate) fn close_branch(&mut self, id: usize, status: &Result<Option<String>, String>) -> Result<(), String> {
        let mut line = self.branch_of(id).cloned().unwrap_or_else(|| main_branch(0));
        line.status = match status {
            Ok(None) => "completed".to_string(),
            Ok(Some(end)) => format!("completed ({end})"),
            Err(e) => format!("stopped: {e}"),
        };
        line.record = self.steps.len();
        self.branch_line(line)
    }

    /// Plans the first `room` branches of a bifurcation (event `event`, recorded as step
    /// `step`): both directions along each of its modes in turn (one mode at a simple point, a
    /// basis of the critical eigenspace at a multiple one).
    pub(crate) fn plan_branches(
        &mut self,
        pt: &Point,
        event: usize,
        step: usize,
        ds: f64,
        room: usize,
    ) -> Result<(), String> {
        let Some(c) = pt.critical.as_ref() else { return Ok(()) };
        let modes = std::iter::once(&c.mode).chain(c.further_modes.iter().map(|(_, x)| x));
        let starts = modes.enumerate().flat_map(|(k, x)| [(k, x, 1.0), (k, x, -1.0)]);
        for (mode, x, sign) in starts.take(room) {
            let Some(state) = continuation::branch_start(&pt.state, x, sign, ds) else { continue };
            let id = self.branches.iter().map(|b| b.id).max().unwrap_or(0) + 1;
            self.branch_line(BranchRecord {
                id,
                parent_event: Some(event),
                direction: sign,
                mode,
                depth: self.depth + 1,
                start_step: Some(step),
                status: "planned".into(),
                record: step,
            })?;
            self.plans.insert(id, state);
        }
        Ok(())
    }

    /// Lowest eigenvalues (and the inertia, where the driver did not record it) at the state.
    pub(crate) fn spectrum(&mut self, pr: &mut ShellProblem, state: &StateRecord, rec: &mut StepRecord) {
        if rec.negative_eigenvalues.is_none() {
            match pr.factorize(&state.u, state.p).map(|f| f.inertia) {
                Ok(i) => {
                    rec.negative_eigenvalues = Some(i.negative);
                    rec.stable = Some(i.negative == 0 && i.zero == 0);
                    // A step the path drivers did not count (load stepping): the side classes here.
                    if rec.families.is_none() {
                        self.side_counts(pr, state, i, rec);
                    }
                }
                Err(e) => rec.eigen_error = Some(format!("inertia: {e}")),
            }
        }
        let k = pr.study.stability.eigenvalues;
        if k == 0 {
            return;
        }
        let t = Instant::now();
        let spectrum = stability::lowest_eigenvalues(pr, &state.u, state.p, k, self.warm.as_deref());
        pr.timing.eigen_s += t.elapsed().as_secs_f64();
        pr.timing.eigen_solves += 1;
        match spectrum {
            Ok(s) => {
                pr.timing.eigen_operator_applications += s.solves;
                rec.lowest_eigenvalues = Some(s.values);
                self.warm = Some(s.first_vector);
            }
            Err(e) => rec.eigen_error = Some(e),
        }
    }

    /// The stability class of a critical point of a symmetry-reduced model, and the point's
    /// notes with what the class means for following it.
    fn class_of(&self, c: &Critical) -> (Option<String>, Vec<String>) {
        let mut notes = c.notes.clone();
        let Some((own, side)) = &self.classes else { return (None, notes) };
        let label = match c.class {
            None => own.clone(),
            Some(k) => {
                notes.push(format!(
                    "symmetry class {} (the mode is antisymmetric about a symmetry plane of the model): located on the symmetric path, not followed — a model without that plane follows it",
                    side[k]
                ));
                side[k].clone()
            }
        };
        (Some(label), notes)
    }

    /// The unstable counts before and after a critical point: its operator's, or for a
    /// symmetry-reduced model the whole structure's (the other classes' counts at the point,
    /// from `rec.families`, added).
    /// None for a symmetry-reduced model whose other classes were not counted at the point.
    fn whole_counts(&self, c: &Critical, rec: &StepRecord) -> Option<[usize; 2]> {
        let own = [c.negative.0, c.negative.1];
        let Some((own_label, side)) = &self.classes else { return Some(own) };
        let families = rec.families.as_ref()?;
        let critical = c.class.map_or(own_label.as_str(), |k| side[k].as_str());
        let others: usize = families.iter().filter(|(label, _)| label.as_str() != critical).map(|(_, n)| n).sum();
        Some(own.map(|n| n + others))
    }

    /// The whole structure's stability at a point of a symmetry-reduced model: the count per
    /// class (the model's own from its tangent, the side classes' from theirs) and their sum.
    /// Where the own tangent is singular (a located point of its own) the sum is not given.
    pub(crate) fn class_counts(&self, pt: &Point, rec: &mut StepRecord) {
        let Some((_, side)) = &self.classes else { return };
        if side.len() == pt.side.len() {
            self.set_class_counts(pt.inertia, &pt.side, rec);
        } else {
            // Not the whole structure's count: none here, so that `spectrum` counts every class.
            (rec.negative_eigenvalues, rec.stable) = (None, None);
        }
    }

    /// `rec`'s count per class from the side classes' `counts` and the own tangent's inertia
    /// `own`, and with `own` the whole structure's sum (none without it: a singular own tangent).
    fn set_class_counts(&self, own: Option<Inertia>, counts: &[usize], rec: &mut StepRecord) {
        let Some((own_label, side)) = &self.classes else { return };
        let mut families: BTreeMap<String, usize> = side.iter().cloned().zip(counts.iter().copied()).collect();
        if let Some(i) = own {
            families.insert(own_label.clone(), i.negative);
            let total = i.negative + counts.iter().sum::<usize>();
            rec.negative_eigenvalues = Some(total);
            rec.stable = Some(total == 0 && i.zero == 0);
        }
        rec.families = Some(families);
    }

    /// The side classes' counts at a state whose own inertia is `own`, into `rec` as
    /// [`Recorder::class_counts`] does for a continuation point.
    fn side_counts(&self, pr: &mut ShellProblem, state: &StateRecord, own: Inertia, rec: &mut StepRecord) {
        let Some((_, side)) = &self.classes else { return };
        let counts: Result<Vec<usize>, _> = (0..side.len()).map(|c| pr.side_count(&state.u, state.p, c)).collect();
        match counts {
            Ok(counts) => self.set_class_counts(Some(own), &counts, rec),
            Err(e) => {
                // The whole structure's count is not known: none rather than the own class's.
                (rec.negative_eigenvalues, rec.stable) = (None, None);
                rec.eigen_error = Some(format!("side classes: {e}"));
            }
        }
    }

    /// Writes a critical mode as control-point displacements (JSON) and as a VTK grid; a mode of
    /// the model's own class without the rigid motions only springs hold
    /// ([`crate::path::problem::Deflation::split`]), unless it is mostly such a
    /// motion ([`RESOLVED_RIGID`]). Returns the part of its M-norm that is such a motion.
    pub(crate) fn write_mode(
        &self,
        pr: &ShellProblem,
        name: &str,
        c: &Critical,
        rec: &StepRecord,
        u: &[f64],
    ) -> Result<f64, String> {
        let (full, removed) = match c.class {
            None => {
                let (mode, removed) = match pr.deflation() {
                    Some(d) => d.split(&c.mode, |x, y| pr.apply_mass(x, y)),
                    None => (c.mode.clone(), 0.0),
                };
                // A mode that is mostly rigid motion keeps it: its remainder is not the critical mode.
                (pr.model.direction_field(if removed > RESOLVED_RIGID { &c.mode } else { &mode }), removed)
            }
            Some(k) => (pr.class_direction_field(k, &c.mode), 0.0),
        };
        let [nu, nv] = pr.model.control_net();
        let antisymmetric: Vec<&str> = c.class.map_or(Vec::new(), |k| pr.class_antisymmetric(k));
        let doc = serde_json::json!({
            "kind": rec.kind, "parameter": rec.parameter, "eigenvalue": c.eigenvalue, "alignment": c.alignment,
            "multiplicity": c.multiplicity, "control_net": [nu, nv], "antisymmetric_about": antisymmetric,
            "rigid_motion": removed, "rigid_motion_projected_out": removed > 1e-3 && removed <= RESOLVED_RIGID,
            "note": "displacement of each field control point (index i + n_u j; at a C1 pole its two rows are replaced by three functions at the end: the pole's displacement and its slopes), M-normalized mode",
            "displacements": full.chunks(3).collect::<Vec<_>>(),
        });
        let path = self.writer.dir().join(name);
        std::fs::create_dir_all(path.parent().expect("modes dir")).map_err(|e| e.to_string())?;
        std::fs::write(&path, doc.to_string()).map_err(|e| format!("writing {}: {e}", path.display()))?;
        let state = pr.model.full(u);
        let grid = crate::results::vtk::grid(&pr.model, 4);
        let vts = path.with_extension("vts");
        crate::results::vtk::write_vts(&vts, &pr.model, &grid, &state, &[("mode", &full)])
            .map_err(|e| format!("writing {}: {e}", vts.display()))?;
        Ok(removed)
    }

    /// Writes the model's own linear-buckling modes `(λ, φ)` as `modes/buckling_K.json` (K from
    /// 1, λ ascending), control-point displacements in the format of the event modes, so that
    /// an `imperfection` of `type` `mode` can read them. Returns the files' names.
    pub(crate) fn write_buckling_modes(
        &self,
        pr: &ShellProblem,
        modes: &[(f64, Vec<f64>)],
        p0: f64,
    ) -> Result<Vec<String>, String> {
        let [nu, nv] = pr.model.control_net();
        let dir = self.writer.dir().join("modes");
        std::fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        let mut names = Vec::new();
        for (k, (lambda, mode)) in modes.iter().enumerate() {
            let full = pr.model.direction_field(mode);
            let doc = serde_json::json!({
                "kind": "linear_buckling", "multiplier": lambda, "critical_parameter": p0 + lambda,
                "control_net": [nu, nv],
                "note": "displacement of each field control point (index i + n_u j; at a C1 pole its two rows are replaced by three functions at the end), the mode of (K0 + lambda KG) phi = 0 about the start, scaled as ARPACK returned it",
                "displacements": full.chunks(3).collect::<Vec<_>>(),
            });
            let name = format!("modes/buckling_{}.json", k + 1);
            let path = self.writer.dir().join(&name);
            std::fs::write(&path, doc.to_string()).map_err(|e| format!("writing {}: {e}", path.display()))?;
            names.push(name);
        }
        Ok(names)
    }

    /// Energies and outputs at a state; the edge rotations are unwrapped from the path's last
    /// recorded state, so the energy of an edge moment is continuous through any number of turns.
    pub(crate) fn evaluate(
        &mut self,
        pr: &mut ShellProblem,
        state: &mut StateRecord,
        rec: &mut StepRecord,
    ) -> Result<(), String> {
        pr.set_parameter(state.p).map_err(|e| e.to_string())?;
        let mut energy = pr.model.assemble(&state.u, Order::Energy).map_err(|e| e.to_string())?.energy;
        let (rotations, extra_work) = pr.model.unwrapped_edge_rotations(&state.u, &self.history);
        energy.work += extra_work;
        let initial = self.steps.first().map(|r| &r.values);
        rec.values = output::evaluate(&pr.study, &pr.model, (&state.u, state.p), &energy, initial)?;
        rec.energy = Some(energy.total());
        rec.stretching_energy = Some(energy.strain.stretching);
        rec.bending_energy = Some(energy.strain.bending);
        state.history = rotations.clone();
        self.history = rotations;
        Ok(())
    }

    /// d(output)/ds along the unit path tangent by a central difference along it, or — at the
    /// edge of the parameter's valid range — the one-sided three-point formula (both O(h²)).
    pub(crate) fn rates(&self, pr: &mut ShellProblem, state: &StateRecord) -> Result<BTreeMap<String, f64>, String> {
        let h = 1e-4 * state.ds.max(f64::MIN_POSITIVE);
        let energies = pr.study.outputs.iter().any(|o| needs_energy(&o.kind));
        let initial = self.steps.first().map(|r| &r.values);
        let mut at = |t: f64| -> Result<BTreeMap<String, f64>, String> {
            let u: Vec<f64> = state.u.iter().zip(&state.tu).map(|(x, d)| x + t * d).collect();
            pr.set_parameter(state.p + t * state.tp).map_err(|e| e.to_string())?;
            let mut energy = crate::model::EnergyParts::default();
            if energies {
                energy = pr.model.assemble(&u, Order::Energy).map_err(|e| e.to_string())?.energy;
                energy.work += pr.model.unwrapped_edge_rotations(&u, &state.history).1;
            }
            output::evaluate(&pr.study, &pr.model, (&u, state.p + t * state.tp), &energy, initial)
        };
        let combine = |terms: &[(f64, &BTreeMap<String, f64>)]| -> BTreeMap<String, f64> {
            terms[0].1.keys().map(|k| (k.clone(), terms.iter().map(|(c, v)| c * v[k]).sum::<f64>() / h)).collect()
        };
        match (at(h), at(-h)) {
            (Ok(plus), Ok(minus)) => Ok(combine(&[(0.5, &plus), (-0.5, &minus)])),
            (Err(_), Ok(minus)) => {
                let (zero, minus2) = (at(0.0)?, at(-2.0 * h)?);
                Ok(combine(&[(1.5, &zero), (-2.0, &minus), (0.5, &minus2)]))
            }
            (Ok(plus), Err(_)) => {
                let (zero, plus2) = (at(0.0)?, at(2.0 * h)?);
                Ok(combine(&[(-1.5, &zero), (2.0, &plus), (-0.5, &plus2)]))
            }
            (Err(e), Err(_)) => Err(e),
        }
    }

    /// Turning points of outputs between the previous step of the branch and `rec` (a sign
    /// change of d(value)/ds), located by cubic Hermite interpolation in the path length.
    pub(crate) fn turning_points(
        &mut self,
        rec: &StepRecord,
        resolution: &BTreeMap<String, f64>,
    ) -> Result<(), String> {
        let Some(a) = self.previous.map(|i| self.steps[i].clone()) else { return Ok(()) };
        let (Some(sa), Some(sb), Some(pa), Some(pb)) = (a.arclength, rec.arclength, a.dp_ds, rec.dp_ds) else {
            return Ok(());
        };
        let h = sb - sa;
        for (name, &ra) in &a.rates {
            let Some(&rb) = rec.rates.get(name) else { continue };
            let (va, vb) = (a.values[name], rec.values[name]);
            // A rate at the noise level of its difference quotient has no sign (an energy at the
            // unloaded start, whose slope vanishes there), nor has one whose change over the step
            // is below the output's resolution (an output zero by symmetry, in round-off).
            let floor = resolution.get(name).copied().unwrap_or(0.0).max(1e-9 * va.abs().max(vb.abs()));
            let noise = (1e-9 * ((vb - va).abs() / h + ra.abs() + rb.abs())).max(floor / h.max(f64::MIN_POSITIVE));
            if !(ra * rb < 0.0 && ra.abs() > noise && rb.abs() > noise && h > 0.0) {
                continue;
            }
            let Some(t) = hermite_stationary(va, vb, ra * h, rb * h) else { continue };
            let t_linear = ra / (ra - rb);
            let p_at = |t: f64| hermite::value(a.parameter, rec.parameter, pa * h, pb * h, t);
            let values = a
                .values
                .iter()
                .filter_map(|(k, &x)| {
                    let (y, dx, dy) = (*rec.values.get(k)?, a.rates.get(k)? * h, rec.rates.get(k)? * h);
                    Some((k.clone(), hermite::value(x, y, dx, dy, t)))
                })
                .collect();
            let ev = EventRecord {
                kind: "turning_point".into(),
                parameter: p_at(t),
                values,
                step: a.step,
                branch: rec.branch,
                record: self.steps.len(),
                output: Some(name.clone()),
                parameter_error: Some((p_at(t) - p_at(t_linear)).abs()),
                notes: vec![format!(
                    "d({name})/ds changes sign between steps {} and {}: located by cubic Hermite interpolation in the path length (error estimate: the change from linear interpolation of the rate)",
                    a.step, rec.step
                )],
                ..Default::default()
            };
            let r = self.writer.event(&ev);
            self.io(r)?;
            self.events.push(ev);
        }
        Ok(())
    }

    /// Evaluates, streams and keeps a state: outputs, energies, stability, rates and turning
    /// points (continuation), and for a critical point its mode and event. Returns the index of
    /// the event it recorded, if any.
    pub(crate) fn record(
        &mut self,
        pr: &mut ShellProblem,
        mut state: StateRecord,
        mut rec: StepRecord,
        critical: Option<&Critical>,
    ) -> Result<Option<usize>, String> {
        let index = self.steps.len();
        (rec.step, rec.branch, state.step, state.branch) = (index, self.branch, index, self.branch);
        self.evaluate(pr, &mut state, &mut rec)?;
        if !state.tu.is_empty() {
            rec.rates = self.rates(pr, &state)?;
        }
        self.spectrum(pr, &state, &mut rec);
        state.eigen_start = self.warm.clone().unwrap_or_default();
        self.turning_points(&rec, &output_resolution(pr))?;
        let mut event = None;
        if let Some(c) = critical {
            let mode = format!("modes/step{index:05}_{}.json", rec.kind);
            let t = Instant::now();
            let removed = self.write_mode(pr, &mode, c, &rec, &state.u)?;
            let mut further_modes = Vec::new();
            for (k, (eigenvalue, x)) in c.further_modes.iter().enumerate() {
                let file = format!("modes/step{index:05}_{}_{}.json", rec.kind, k + 1);
                let further = Critical { eigenvalue: *eigenvalue, mode: x.clone(), ..c.clone() };
                self.write_mode(pr, &file, &further, &rec, &state.u)?;
                further_modes.push(FurtherMode { file, eigenvalue: *eigenvalue });
            }
            pr.timing.output_s += t.elapsed().as_secs_f64();
            // A side class's mode lives in its own unknowns: no branch starts from it.
            if c.class.is_none() {
                state.mode = c.mode.clone();
                state.further_modes = c.further_modes.iter().map(|(_, x)| x.clone()).collect();
            }
            let (family, mut notes) = self.class_of(c);
            if removed > RESOLVED_RIGID {
                notes.push(format!(
                    "the critical mode is {:.4} % (of its M-norm) rigid motion that only springs hold: the eigen solve cannot tell it from the critical mode (a weak spring's eigenvalue, about k/‖u‖²_M, is as near zero), so the written mode is not the critical one; hold the rigid motions by supports, stiffer springs or symmetry planes",
                    100.0 * removed
                ));
            } else if removed > 1e-3 {
                notes.push(format!(
                    "the critical mode carried rigid motion that only springs hold ({:.1} % of its M-norm), projected out of the written mode",
                    100.0 * removed
                ));
            }
            let counts = self.whole_counts(c, &rec);
            let ev = EventRecord {
                kind: rec.kind.clone(),
                parameter: rec.parameter,
                values: rec.values.clone(),
                step: index,
                branch: self.branch,
                record: index,
                multiplicity: Some(c.multiplicity),
                eigenvalue: Some(c.eigenvalue),
                alignment: Some(c.alignment),
                negative_eigenvalues: counts,
                located_by: Some(c.located_by),
                parameter_error: Some(c.parameter_error),
                factorizations: Some(c.factorizations),
                residual_evaluations: Some(c.residuals),
                mode: Some(mode),
                further_modes,
                family,
                notes,
                ..Default::default()
            };
            let r = self.writer.event(&ev);
            self.io(r)?;
            event = Some(self.events.len());
            self.events.push(ev);
        }
        (self.log)(&Progress {
            name: self.pname.clone(),
            parameter: rec.parameter,
            step: index,
            ds: state.ds,
            iterations: rec.newton_iterations,
            kind: rec.kind.clone(),
        });
        let t = Instant::now();
        let r = self.writer.step(&rec, &state);
        pr.timing.output_s += t.elapsed().as_secs_f64();
        self.io(r)?;
        self.steps.push(rec);
        self.previous = Some(index);
        Ok(event)
    }
}

/// The absolute resolution of each output: 1e-9 of the model size for lengths (m), of 1/size
/// for mean curvature, 1/size² for Gaussian curvature; energies are resolved relative to their
/// own value.
pub(crate) fn output_resolution(pr: &ShellProblem) -> BTreeMap<String, f64> {
    use crate::study::OutputKind::*;
    let size = pr.length_scale();
    let res = |k: &crate::study::OutputKind| match k {
        Displacement { .. } | Position { .. } | Distance { .. } => 1e-9 * size,
        MeanCurvature {} => 1e-9 / size,
        GaussianCurvature {} => 1e-9 / (size * size),
        Volume { .. } => 1e-9 * size * size * size,
        SectionRotation { .. } => 1e-9,
        _ => 0.0,
    };
    pr.study.outputs.iter().map(|o| (o.name.clone(), res(&o.kind))).collect()
}

/// Outputs computed from the energies (the others need only the displacements).
pub(crate) fn needs_energy(k: &crate::study::OutputKind) -> bool {
    use crate::study::OutputKind::*;
    matches!(k, StretchingEnergy {} | BendingEnergy {} | StrainEnergy {} | ExternalPotential {} | TotalEnergy {})
}

/// The t ∈ (0, 1) where the Hermite interpolant is stationary, when its derivative (a quadratic)
/// changes sign once there.
pub(crate) fn hermite_stationary(a: f64, b: f64, da: f64, db: f64) -> Option<f64> {
    let (alpha, beta, gamma) = hermite::slope_coefficients(a, b, da, db);
    let roots: Vec<f64> = if alpha.abs() <= 1e-14 * (beta.abs() + gamma.abs()) {
        vec![-gamma / beta]
    } else {
        let disc = beta * beta - 4.0 * alpha * gamma;
        if disc < 0.0 {
            return None;
        }
        hermite::quadratic_roots(alpha, beta, gamma, disc).to_vec()
    };
    roots.into_iter().filter(|t| *t > 0.0 && *t < 1.0).min_by(f64::total_cmp)
}

/// The line of the main path when it starts.
pub(crate) fn main_branch(record: usize) -> BranchRecord {
    BranchRecord {
        id: 0,
        parent_event: None,
        direction: 1.0,
        mode: 0,
        depth: 0,
        start_step: None,
        status: "running".into(),
        record,
    }
}

/// The solver's data of an accepted point: iterations, the residual against its scale and limit,
/// halvings, round-off acceptance and the last update.
pub(crate) struct Solve {
    pub(crate) iterations: usize,
    pub(crate) residual: [f64; 3],
    pub(crate) cuts: usize,
    pub(crate) round_off: bool,
    pub(crate) update: f64,
}

impl Solve {
    /// The solver's data of a continuation point. A point whose recorded residual meets its
    /// limit is converged by the residual test, whatever an earlier solve of it flagged (a
    /// located point keeps the flag of the iterate it was refined from).
    pub(crate) fn of(pt: &Point) -> Solve {
        Solve {
            iterations: pt.iterations,
            residual: [pt.residual_norm, pt.residual_scale, pt.residual_limit],
            cuts: pt.retries,
            round_off: pt.round_off && pt.residual_norm > pt.residual_limit,
            update: pt.update,
        }
    }

    /// The solver's data of a load step.
    pub(crate) fn of_step(st: &crate::path::solver::Step) -> Solve {
        let sol = &st.solution;
        Solve {
            iterations: sol.iterations,
            residual: [sol.residual_norm, sol.scale, sol.limit],
            cuts: st.cuts,
            round_off: sol.round_off,
            update: sol.update,
        }
    }
}

/// The state record of a load step of the parameter `p` (with the stepping's own fields for a
/// restart) and its kind (`start` or `step`).
pub(crate) fn stepping_record(
    st: &crate::path::solver::Step,
    p: &crate::study::ParameterSpec,
) -> (StateRecord, &'static str) {
    let state = StateRecord {
        driver: Driver::Stepping,
        resumable: true,
        p: st.p,
        u: st.solution.u.clone(),
        ds: (p.end - p.start) / p.steps as f64,
        target: st.target,
        cuts: st.cuts_after,
        ..Default::default()
    };
    (state, if st.p == p.start { "start" } else { "step" })
}

/// A step record with the solver's data of a point.
pub(crate) fn blank(kind: &str, p: f64, s: Solve) -> StepRecord {
    StepRecord {
        parameter: p,
        newton_iterations: s.iterations,
        residual_norm: s.residual[0],
        residual_scale: s.residual[1],
        residual_limit: s.residual[2],
        step_cuts: s.cuts,
        round_off: s.round_off,
        newton_update: s.update.is_finite().then_some(s.update),
        kind: kind.into(),
        ..Default::default()
    }
}
