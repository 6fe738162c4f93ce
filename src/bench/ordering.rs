//! A geometric nested-dissection ordering of a model's equations on its tensor-product control
//! net, for comparison with faer's AMD. faer 0.24 ships only AMD (`SymmetricOrdering::{Amd,
//! Identity, Custom}`), and METIS is not among this project's dependencies (no `metis` crate or
//! library is in the build), so this is the nested dissection measured here.
//!
//! Two functions of degree p couple when their indices differ by at most p in both directions,
//! so p consecutive columns (or rows) of control points separate the net: the box is cut along
//! its longer side, both halves are ordered first (recursively) and the separator last.

use crate::model::ShellModel;

/// Boxes with at most this many functions are ordered as they are (row by row).
const LEAF: usize = 64;

/// Nested-dissection elimination order (`perm[k]` = equation eliminated k-th) of an open patch;
/// `None` on a closed (periodic) direction, where one cut does not separate the net.
pub fn nested_dissection(model: &ShellModel) -> Option<Vec<usize>> {
    let b = &model.mesh.bases;
    if b[0].is_periodic() || b[1].is_periodic() {
        return None;
    }
    let p = b[0].degree().max(b[1].degree());
    let [nu, nv] = model.mesh.shape();
    let mut functions = Vec::with_capacity(nu * nv);
    dissect(p, [0, nu], [0, nv], &mut |i, j| functions.push(model.mesh.function(i, j)));
    let dofs = &model.config.dofs;
    let mut seen = vec![false; dofs.n_equations];
    let mut perm = Vec::with_capacity(dofs.n_equations);
    for f in functions {
        for c in 0..3 {
            if let Some(q) = dofs.equation[3 * f + c] {
                if !seen[q] {
                    seen[q] = true;
                    perm.push(q);
                }
            }
        }
    }
    (perm.len() == dofs.n_equations).then_some(perm)
}

/// Visits the functions of the box `[i0, i1) × [j0, j1)` in nested-dissection order.
fn dissect(p: usize, i: [usize; 2], j: [usize; 2], visit: &mut dyn FnMut(usize, usize)) {
    let (wi, wj) = (i[1] - i[0], j[1] - j[0]);
    // A cut needs at least one function on each side of its p separator columns.
    let can_cut = |w: usize| w >= p + 2;
    if wi * wj <= LEAF || !(can_cut(wi) || can_cut(wj)) {
        for jj in j[0]..j[1] {
            for ii in i[0]..i[1] {
                visit(ii, jj);
            }
        }
        return;
    }
    if (wi >= wj && can_cut(wi)) || !can_cut(wj) {
        let m = i[0] + (wi - p) / 2;
        dissect(p, [i[0], m], j, visit);
        dissect(p, [m + p, i[1]], j, visit);
        for jj in j[0]..j[1] {
            for ii in m..m + p {
                visit(ii, jj);
            }
        }
    } else {
        let m = j[0] + (wj - p) / 2;
        dissect(p, i, [j[0], m], visit);
        dissect(p, i, [m + p, j[1]], visit);
        for jj in m..m + p {
            for ii in i[0]..i[1] {
                visit(ii, jj);
            }
        }
    }
}
