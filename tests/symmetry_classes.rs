//! The stability classes of a symmetry-reduced patch (`model::symmetry`) against the whole
//! structure: a free square plate under an isotropic natural curvature, modelled as a quarter
//! with two symmetry planes and as the whole plate. The quarter's own tangent sees only the
//! modes symmetric about both planes; its side classes must find the whole plate's other
//! instabilities at the same curvature, and the whole plate's modes must have the parities of
//! the classes that found them.

use nalgebra::{Matrix3, Vector3};
use serde_json::{json, Value};
use stimshell::results::rundir::RunDir;
use stimshell::results::series::Sampler;
use stimshell::results::vtk::PointArray;
use stimshell::study;
use stimshell::study::runner::{self, RunSummary};

const OWN: &str = "u0 symmetric, v0 symmetric";
const AS: &str = "u0 antisymmetric, v0 symmetric";
const SA: &str = "u0 symmetric, v0 antisymmetric";
const AA: &str = "u0 antisymmetric, v0 antisymmetric";
/// A curvature on the spherical branch, below the first instability, where both runs record
/// a state.
const TARGET: f64 = 0.012;

fn run(doc: &Value, tag: &str) -> (RunSummary, std::path::PathBuf) {
    let loaded = study::parse(&doc.to_string(), tag).unwrap_or_else(|e| panic!("{e}"));
    let dir = std::env::temp_dir().join(format!("stimshell-symmetry-{tag}-{}", std::process::id()));
    (runner::run(&loaded, &dir, &mut |_| {}).unwrap(), dir)
}

/// The plate's common part: side 1, t = 1e-3, E = 1, ν = ½, natural curvature k along both
/// parameter directions, continuation in k from 0 to `end`.
fn plate(geometry: Value, elements: usize, points: Value, supports: Value, end: f64) -> Value {
    json!({
        "name": "iso_plate", "geometry": geometry,
        "discretization": {"degree": 3, "elements": [elements, elements]},
        "material": {"young": 1.0, "poisson": 0.5, "thickness": 0.001},
        "constants": {"k": 0.0},
        "stimulus": {"type": "orthotropic", "direction": "u", "curvature": ["k", "k"]},
        "points": points, "supports": supports,
        "parameter": {"name": "k", "path": "/constants/k", "start": 0.0, "end": end, "steps": 6, "targets": [TARGET]},
        "solver": {"tolerance": 1e-9, "max_iterations": 30},
        "outputs": [{"name": "mean_curvature", "type": "mean_curvature"}],
        "continuation": {"ds": 0.005}
    })
}

/// The quarter [0, ½]² with symmetry planes x = 0 (u0) and y = 0 (v0), centre held in z.
fn quarter(elements: usize, end: f64) -> Value {
    plate(
        json!({"type": "rectangle", "lx": 0.5, "ly": 0.5}),
        elements,
        json!({"centre": {"uv": [0.0, 0.0]}}),
        json!([
            {"type": "symmetry", "at": "u0", "normal": "x"},
            {"type": "symmetry", "at": "v0", "normal": "y"},
            {"type": "fixed", "at": "centre", "components": ["z"]}
        ]),
        end,
    )
}

/// The whole plate [−½, ½]² (a control net with a breakpoint on each symmetry plane, so that
/// its mesh of `elements` continues the quarter's), its six rigid motions held by springs
/// of 1e-12 N/m at the centre (x, y, z), at (½, 0) (y, z) and at (0, ½) (z): points the
/// symmetric path does not move, so they carry no force.
fn whole(elements: usize, end: f64) -> Value {
    let g = [0.0, 1.0 / 6.0, 1.0 / 3.0, 2.0 / 3.0, 5.0 / 6.0, 1.0];
    let points: Vec<[f64; 3]> = g.iter().flat_map(|v| g.iter().map(move |u| [u - 0.5, v - 0.5, 0.0])).collect();
    let knots = vec![0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0];
    let spring = |at: &str, c: &[&str]| json!({"type": "spring", "at": at, "stiffness": 1e-12, "components": c});
    plate(
        json!({"type": "control_net", "degree": [3, 3], "knots": [knots.clone(), knots], "points": points}),
        elements,
        json!({"centre": {"uv": [0.5, 0.5]}, "east": {"uv": [1.0, 0.5]}, "north": {"uv": [0.5, 1.0]}}),
        json!([spring("centre", &["x", "y", "z"]), spring("east", &["y", "z"]), spring("north", &["z"])]),
        end,
    )
}

/// The parities of a whole-plate mode about the planes x = 0 and y = 0: ±1 for a mode even or
/// odd across the plane (φ(Rp) = ±Rφ(p)), from the mode file's control-point displacements
/// (the control net is symmetric about both planes). The weak springs leave the six rigid
/// motions with eigenvalues next to the critical one's zero, so the mode carries some of them:
/// they are projected out first (the control points of the flat plate are at the Greville
/// abscissae, where a rigid motion is exact).
fn parities(dir: &std::path::Path, mode: &str, elements: usize) -> [f64; 2] {
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(dir.join(mode)).unwrap()).unwrap();
    let [nu, nv] = [0, 1].map(|k| doc["control_net"][k].as_u64().unwrap() as usize);
    let mut phi: Vec<f64> = doc["displacements"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|d| [0, 1, 2].map(|c| d[c].as_f64().unwrap()))
        .collect();
    let knots: Vec<f64> =
        (0..elements + 7).map(|k| (k.saturating_sub(3).min(elements)) as f64 / elements as f64).collect();
    let greville: Vec<f64> =
        (0..elements + 3).map(|i| (knots[i + 1] + knots[i + 2] + knots[i + 3]) / 3.0 - 0.5).collect();
    let mut rigid: Vec<Vec<f64>> = (0..6)
        .map(|m| {
            (0..nu * nv)
                .flat_map(|f| {
                    let p = [greville[f % nu], greville[f / nu], 0.0];
                    let mut v = [0.0; 3];
                    if m < 3 {
                        v[m] = 1.0;
                    } else {
                        let w: [f64; 3] = std::array::from_fn(|k| if k == m - 3 { 1.0 } else { 0.0 });
                        v = [w[1] * p[2] - w[2] * p[1], w[2] * p[0] - w[0] * p[2], w[0] * p[1] - w[1] * p[0]];
                    }
                    v
                })
                .collect()
        })
        .collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for m in 0..6 {
        for k in 0..m {
            let c = dot(&rigid[m], &rigid[k]);
            let (done, rest) = rigid.split_at_mut(m);
            rest[0].iter_mut().zip(&done[k]).for_each(|(x, y)| *x -= c * y);
        }
        let n = dot(&rigid[m], &rigid[m]).sqrt();
        rigid[m].iter_mut().for_each(|x| *x /= n);
        let c = dot(&phi, &rigid[m]);
        phi.iter_mut().zip(&rigid[m]).for_each(|(x, y)| *x -= c * y);
    }
    let norm = dot(&phi, &phi);
    [0, 1].map(|plane| {
        let mut c = 0.0;
        for j in 0..nv {
            for i in 0..nu {
                let (mi, mj) = if plane == 0 { (nu - 1 - i, j) } else { (i, nv - 1 - j) };
                let (a, b) = (3 * (i + nu * j), 3 * (mi + nu * mj));
                c += (0..3).map(|k| phi[a + k] * phi[b + k] * if k == plane { -1.0 } else { 1.0 }).sum::<f64>();
            }
        }
        c / norm
    })
}

#[test]
fn the_quarter_plates_classes_find_the_whole_plates_instabilities() {
    let (q, qdir) = run(&quarter(8, 0.03), "quarter");
    let classes: Value = serde_json::from_str::<Value>(&std::fs::read_to_string(qdir.join("result.json")).unwrap())
        .unwrap()["stability_classes"]
        .clone();
    assert_eq!(classes["own"], OWN);
    assert_eq!(classes["copies"], 4);
    // The free plate's rigid motions by parity (translation x and rotation about y are odd
    // across x = 0 and even across y = 0, …; translation z, held at the centre, is even-even).
    let removed: Vec<(String, u64)> = classes["checked"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["class"].as_str().unwrap().to_string(), c["rigid_motions_removed"].as_u64().unwrap()))
        .collect();
    assert_eq!(removed, vec![(AS.into(), 2), (SA.into(), 2), (AA.into(), 1)]);

    let located: Vec<(f64, String)> =
        q.events.iter().filter(|e| e.kind == "bifurcation").map(|e| (e.parameter, e.family.clone().unwrap())).collect();
    let families: Vec<&str> = located.iter().map(|e| e.1.as_str()).collect();
    assert_eq!(&families[..2], [OWN, AA], "{located:?}");
    let mut last: Vec<&str> = families[2..].to_vec();
    last.sort();
    assert_eq!(last, [AS, SA], "{located:?}");
    // The two antisymmetric-symmetric classes are images of each other under the square's
    // diagonal reflection: the same critical curvature (measured 3.6e-10 apart, location error
    // estimates up to 5.7e-10 relative).
    let (k_as, k_sa) = (located[2].0, located[3].0);
    assert!((k_as - k_sa).abs() <= 3e-9 * k_as, "{k_as} vs {k_sa}");
    // Without the side classes the quarter would stay stable past the second instability.
    let after = q.steps.iter().find(|s| s.parameter > located[1].0 && s.parameter < located[2].0).unwrap();
    assert_eq!(after.negative_eigenvalues, Some(2));
    assert_eq!(after.families.as_ref().unwrap()[AA], 1);

    // Load stepping counts the classes too: at every step the whole structure's count is the
    // number of crossings the continuation located below it.
    let mut stepped = quarter(8, 0.03);
    stepped["solver"]["method"] = "stepping".into();
    let (st, _) = run(&stepped, "quarter-stepping");
    for step in &st.steps {
        let below = located.iter().filter(|(k, _)| *k < step.parameter).count();
        assert_eq!(step.negative_eigenvalues, Some(below), "stepping at k = {}", step.parameter);
    }

    let (w, wdir) = run(&whole(16, 0.02), "whole");
    let found: Vec<_> = w.events.iter().filter(|e| e.kind == "bifurcation").collect();
    assert_eq!(found.len(), 2, "{found:?}");
    // The whole plate's first two instabilities at the quarter's curvatures (same element size:
    // measured 1.9e-9 and 1.3e-8 apart; the springs move them by 6e-10), with the parities of
    // the classes that found them.
    for ((k, family), ev) in located.iter().zip(&found) {
        let gap = (ev.parameter - k).abs() / k;
        assert!(gap <= 1.3e-7, "{family}: quarter {k}, whole plate {} ({gap:.1e})", ev.parameter);
        let [px, py] = parities(&wdir, ev.mode.as_deref().unwrap(), 16);
        let expected = if family == OWN { [1.0, 1.0] } else { [-1.0, -1.0] };
        // Measured 1 − 3.2e-5 and 1 − 1.5e-5: the inverse iteration's mode carries a little of
        // the neighbouring modes.
        let off = (px - expected[0]).abs().max((py - expected[1]).abs());
        assert!(off < 3e-4, "{family}: parities {px}, {py}");
        // The eigen solves leave the springs' rigid motions out (the first mode was 0.89 of them
        // before): the mode file's measure of them, 2.1e-8 and 0 (what is left is the
        // located mode's refinement on the path, which is not deflated).
        let mode: Value =
            serde_json::from_str(&std::fs::read_to_string(wdir.join(ev.mode.as_deref().unwrap())).unwrap()).unwrap();
        let rigid = mode["rigid_motion"].as_f64().unwrap();
        eprintln!("{family}: parities {px}, {py}, rigid motion {rigid:.1e}");
        assert!(rigid < 2e-7, "{family}: rigid motion {rigid}");
    }
    assert_eq!(w.steps.last().unwrap().negative_eigenvalues, Some(2));
    assert_mirrored_like_the_whole_plate(&qdir, &wdir, [located[1].0, found[1].parameter]);
}

/// The rigid motion (Kabsch) that best maps the points `b` onto `a`, applied to `b`: the whole
/// plate's springs fix its gauge differently from the quarter's symmetry planes.
fn aligned(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let centre = |v: &[Vector3<f64>]| v.iter().sum::<Vector3<f64>>() / v.len() as f64;
    let (ca, cb) = (centre(a), centre(b));
    let h: Matrix3<f64> = a.iter().zip(b).map(|(x, y)| (y - cb) * (x - ca).transpose()).sum();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (vt.transpose() * u.transpose()).determinant().signum();
    let r = vt.transpose() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    b.iter().map(|y| r * (y - cb) + ca).collect()
}

fn vectors(a: &PointArray) -> Vec<Vector3<f64>> {
    a.values.chunks_exact(3).map(|v| Vector3::new(v[0], v[1], v[2])).collect()
}

/// The step of a run recorded at exactly `p`.
fn step_at(run: &RunDir, p: f64) -> usize {
    run.steps.iter().find(|s| s.parameter == p).unwrap_or_else(|| panic!("no step at {p}")).step
}

/// The quarter's state and its antisymmetric mode mirrored to the whole structure against the
/// whole plate's, on the same sampling grid (the quarter's 8 elements mirrored are the whole
/// plate's 16).
fn assert_mirrored_like_the_whole_plate(qdir: &std::path::Path, wdir: &std::path::Path, k_aa: [f64; 2]) {
    let (q, w) = (RunDir::open(qdir, None).unwrap(), RunDir::open(wdir, None).unwrap());
    let (mut qs, mut ws) = (Sampler::mirrored(&q, 2).unwrap(), Sampler::new(&w, 2).unwrap());
    let uq = qs.full(&q.state(step_at(&q, TARGET)).unwrap()).unwrap();
    let uw = ws.full(&w.state(step_at(&w, TARGET)).unwrap()).unwrap();
    let mirrored = qs.whole(&uq, Vec::new(), &[]).0;
    assert_eq!(mirrored.size, ws.grid.size);
    let a: Vec<Vector3<f64>> = mirrored.points.iter().map(|x| Vector3::new(x[0], x[1], x[2])).collect();
    let b: Vec<Vector3<f64>> = ws.positions(&uw).iter().map(|x| Vector3::new(x[0], x[1], x[2])).collect();
    let b = aligned(&a, &b);
    let gap = a.iter().zip(&b).map(|(x, y)| (x - y).norm()).fold(0.0, f64::max);
    let sag =
        a.iter().map(|x| x.z).fold(f64::NEG_INFINITY, f64::max) - a.iter().map(|x| x.z).fold(f64::INFINITY, f64::min);
    println!("mirrored quarter vs whole plate at k = {TARGET}: largest gap {gap:.2e} m, sag {sag:.3e} m");
    // Measured 1.7e-12 m against a sag of 2.4e-3 m (7e-10 of it).
    assert!(gap <= 1.5e-11 && sag > 2e-3, "mirrored quarter vs whole plate: {gap:e} m (sag {sag:e} m)");

    // The antisymmetric-antisymmetric mode, mirrored with its parity, is the whole plate's.
    let mode_of = |run: &RunDir, k: f64| {
        let modes = run.modes().unwrap();
        modes.into_iter().find(|m| m.parameter == k).unwrap_or_else(|| panic!("no mode at {k}"))
    };
    let (mq, mw) = (mode_of(&q, k_aa[0]), mode_of(&w, k_aa[1]));
    assert_eq!(mq.antisymmetric_about, ["u0", "v0"]);
    let uq = qs.full(&q.state(mq.step).unwrap()).unwrap();
    let phi_q = PointArray::vectors("mode", &qs.displacements(&mq.displacements));
    let (_, arrays) = qs.whole(&uq, vec![phi_q], &mq.antisymmetric_about);
    let fq = vectors(&arrays[0]);
    let fw: Vec<Vector3<f64>> =
        ws.displacements(&mw.displacements).iter().map(|x| Vector3::new(x[0], x[1], x[2])).collect();
    // The whole plate's mode carries a little of its rigid motions (weak springs): compare the
    // parts orthogonal to them on the grid (positions of the reference plate).
    let reference = ws.positions(&vec![0.0; mw.displacements.len()]);
    let strip = |f: &[Vector3<f64>]| -> Vec<f64> {
        let mut v: Vec<f64> = f.iter().flat_map(|x| [x.x, x.y, x.z]).collect();
        let mut basis: Vec<Vec<f64>> = Vec::new();
        for m in 0..6 {
            let mut r: Vec<f64> = reference
                .iter()
                .flat_map(|p| {
                    let p = Vector3::new(p[0], p[1], p[2]);
                    let e = Vector3::from_fn(|k, _| if k == m % 3 { 1.0 } else { 0.0 });
                    let x = if m < 3 { e } else { e.cross(&p) };
                    [x.x, x.y, x.z]
                })
                .collect();
            for b in &basis {
                let c: f64 = r.iter().zip(b).map(|(x, y)| x * y).sum();
                r.iter_mut().zip(b).for_each(|(x, y)| *x -= c * y);
            }
            let n = r.iter().map(|x| x * x).sum::<f64>().sqrt();
            r.iter_mut().for_each(|x| *x /= n);
            let c: f64 = v.iter().zip(&r).map(|(x, y)| x * y).sum();
            v.iter_mut().zip(&r).for_each(|(x, y)| *x -= c * y);
            basis.push(r);
        }
        v
    };
    let (vq, vw) = (strip(&fq), strip(&fw));
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let cosine = dot(&vq, &vw).abs() / (dot(&vq, &vq) * dot(&vw, &vw)).sqrt();
    println!("mirrored antisymmetric mode vs whole plate's: 1 − cos = {:.2e}", 1.0 - cosine);
    // Measured 1 − 7.3e-6 (the whole plate's mode carries a little of its neighbours).
    assert!(1.0 - cosine < 7e-5, "mirrored quarter mode vs whole plate mode: cos = {cosine}");
}
