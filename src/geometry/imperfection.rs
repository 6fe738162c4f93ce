//! Geometric imperfections: the reference surface moved by a field in the displacement's own
//! spline space, `X' = X + Σ_I N_I ΔX_I`, so that the imperfect surface is exactly the perfect
//! one plus a field the model can represent (a mode of an earlier run, or the L²-projection of
//! a given vector field).

use crate::geometry::mesh::{Mesh, MeshError};
use crate::linalg::{LdltSolver, SymmetricPattern};
use crate::shell::{current_frame, Forms, V3};

impl Mesh {
    /// Moves the reference surface by the field with control-point shifts `shift` (one per
    /// field function, m): every Gauss point's position, forms and area element are those of
    /// `X + Σ N_I shift_I`. The exact geometry of the patch is kept as the perfect surface;
    /// [`Mesh::reference_frame`] and [`Mesh::reference_point`] include the shift.
    ///
    /// Errors: a Gauss point where the moved surface degenerates (the shift folds it).
    pub fn perturb(&mut self, shift: Vec<V3>) -> Result<(), MeshError> {
        assert_eq!(shift.len(), self.n_functions(), "perturb: one shift per field function");
        let flat: Vec<f64> = shift.iter().flat_map(|s| [s[0], s[1], s[2]]).collect();
        for e in 0..self.elements.len() {
            let local = crate::geometry::mesh::gather(&self.elements[e].functions, &flat);
            for qi in self.elements[e].points.clone() {
                let basis = self.point_basis(e, qi);
                let p = &mut self.points[qi];
                let frame = current_frame(&p.reference.frame, &basis.derivs(), &local);
                p.reference = Forms::new(frame).map_err(|source| MeshError::Degenerate { uv: p.uv, source })?;
                p.x += local.chunks_exact(3).zip(&basis.n).map(|(s, n)| V3::new(s[0], s[1], s[2]) * *n).sum::<V3>();
                p.area = p.param_weight * p.reference.jacobian;
            }
        }
        self.shift = Some(flat);
        Ok(())
    }

    /// The L²-projection onto the field space of a vector field given by its `values` at the
    /// Gauss points (index as [`Mesh::points`]): the control-point values `c` with
    /// `Σ_J M_IJ c_J = ∫ N_I f dA` (M the scalar mass matrix on the reference surface), exact
    /// for a field the space contains. Errors: the mass matrix does not factorize (it is
    /// positive definite on any mesh, so that would be a bug).
    pub fn project(&self, values: &[V3]) -> Result<Vec<V3>, String> {
        assert_eq!(values.len(), self.points.len(), "project: one value per Gauss point");
        let n = self.n_functions();
        let dofs: Vec<Vec<Option<usize>>> =
            self.elements.iter().map(|e| e.functions.iter().map(|f| Some(*f)).collect()).collect();
        let pattern = SymmetricPattern::new(n, &dofs).map_err(|e| e.to_string())?;
        let mut mass = pattern.zeros();
        let mut rhs = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for (e, el) in self.elements.iter().enumerate() {
            let k = el.functions.len();
            let mut local = vec![0.0; k * k];
            for qi in el.points.clone() {
                let (basis, p) = (self.point_basis(e, qi), &self.points[qi]);
                let value = values[qi];
                for a in 0..k {
                    let na = basis.n[a] * p.area;
                    // Both triangles: a function repeated in an element (periodic wrap) is
                    // scattered from its own entries.
                    for b in 0..k {
                        local[a * k + b] += na * basis.n[b];
                    }
                    for (c, r) in rhs.iter_mut().enumerate() {
                        r[el.functions[a]] += na * value[c];
                    }
                }
            }
            pattern.add_element(&mut mass, e, &local);
        }
        let mut solver = LdltSolver::new(&pattern).map_err(|e| e.to_string())?;
        let inertia = solver.factorize(&pattern, &mass).map_err(|e| format!("the mass matrix: {e}"))?;
        if inertia.negative > 0 || inertia.zero > 0 {
            return Err(format!("the mass matrix is not positive definite ({inertia:?})"));
        }
        for r in &mut rhs {
            solver.solve_in_place(r);
        }
        Ok((0..n).map(|i| V3::new(rhs[0][i], rhs[1][i], rhs[2][i])).collect())
    }
}
