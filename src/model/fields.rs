//! What a patch model offers to post-processing (outputs, pictures, VTK, mode files): fields
//! of a state at any point of the surface, the parameter lines a picture samples, the full
//! field of a direction in the unknowns, surface averages and products with its matrices.
//! Post-processing asks these instead of reaching into the mesh, the pattern or the DOF map.

use super::ShellModel;
use crate::geometry::mesh::{gather, LocalBasis, QuadPoint};
use crate::linalg::{Inertia, LdltSolver, LinalgError, SymmetricMatrix};
use crate::shell::{self, loads, Forms, V3};

impl ShellModel {
    /// Length of a full-DOF field: 3 per field function (control point), index `3 f + c`: the
    /// tensor-product functions in the order `i + n_u j` (those a C¹ pole leaves), then three
    /// per pole (`geometry::pole`).
    pub fn full_len(&self) -> usize {
        3 * self.mesh.n_functions()
    }

    /// Field functions (control points of the displacement) per direction, `[n_u, n_v]`.
    pub fn control_net(&self) -> [usize; 2] {
        self.mesh.shape()
    }

    /// The full-DOF field (m per unit of `q`) of a direction `q` in the unknowns, e.g. a mode
    /// or a path tangent: prescribed DOFs zero, tied DOFs equal.
    pub fn direction_field(&self, q: &[f64]) -> Vec<f64> {
        self.config.dofs.expand(q, 0.0)
    }

    /// Parameter values of a grid with `per_element` equal intervals in every element along
    /// u and v (element boundaries are grid lines), from 0 to 1.
    pub fn parameter_lines(&self, per_element: usize) -> [Vec<f64>; 2] {
        [0, 1].map(|d| {
            let b = self.mesh.bases[d].breakpoints();
            let mut v: Vec<f64> = b
                .windows(2)
                .flat_map(|w| (0..per_element).map(move |k| w[0] + (w[1] - w[0]) * k as f64 / per_element as f64))
                .collect();
            v.push(*b.last().expect("breakpoints"));
            v
        })
    }

    /// Reference position (m) at parameters `uv`.
    pub fn reference_position(&self, uv: [f64; 2]) -> V3 {
        self.mesh.reference_point(uv)
    }

    /// The reference-area average of `f` of the current forms over the surface (Gauss
    /// quadrature of the model), for full DOFs `u`; an error where the current surface is
    /// degenerate at a Gauss point.
    pub fn area_average<const N: usize>(
        &self,
        u: &[f64],
        f: impl Fn(&Forms) -> [f64; N],
    ) -> Result<[f64; N], shell::ShellError> {
        let (mut sum, mut area) = ([0.0; N], 0.0);
        self.each_current_point(u, |qp, frame, _| {
            let current = Forms::new(frame)?;
            sum.iter_mut().zip(f(&current)).for_each(|(s, v)| *s += v * qp.area);
            area += qp.area;
            Ok(())
        })?;
        Ok(sum.map(|s| s / area))
    }

    /// ⅓∮(x − x₀)·(a₁×a₂) dθ¹dθ² over the current surface of full DOFs `u`, m³: the volume
    /// enclosed by it and the cones from `origin` to its edges (the pressure's potential per
    /// unit pressure, [`crate::shell::loads::pressure_terms`]).
    pub fn enclosed_volume(&self, u: &[f64], origin: V3) -> f64 {
        let mut volume = 0.0;
        let visited = self.each_current_point(u, |qp, frame, x| {
            volume += qp.param_weight * (x - origin).dot(&frame.a[0].cross(&frame.a[1]));
            Ok(())
        });
        visited.expect("the volume asks nothing that can fail");
        volume / 3.0
    }

    /// Calls `f` at every Gauss point with the point, the current frame of full DOFs `u` and the
    /// current position there (m), element by element; stops at `f`'s first error.
    fn each_current_point(
        &self,
        u: &[f64],
        mut f: impl FnMut(&QuadPoint, shell::SurfaceFrame, V3) -> Result<(), shell::ShellError>,
    ) -> Result<(), shell::ShellError> {
        let mut basis = LocalBasis::default();
        for (e, el) in self.mesh.elements.iter().enumerate() {
            let ul = gather(&el.functions, u);
            for qi in el.points.clone() {
                let qp = &self.mesh.points[qi];
                self.mesh.point_basis_into(e, qi, &mut basis);
                let frame = shell::current_frame(&qp.reference.frame, &basis.derivs(), &ul);
                f(qp, frame, qp.x + loads::displacement(&basis.n, &ul))?;
            }
        }
        Ok(())
    }

    /// y = A x for a matrix `a` on the tangent's pattern (a tangent, a mass matrix, a
    /// difference of tangents), x and y in the unknowns.
    pub fn apply(&self, a: &SymmetricMatrix, x: &[f64], y: &mut [f64]) {
        self.pattern.mul_vec(a, x, y);
    }

    /// Factorizes a matrix `a` on the tangent's pattern with `solver` (one that
    /// [`ShellModel::tangent_solver`] made): its inertia, or why it failed.
    pub fn factorize(&self, solver: &mut LdltSolver, a: &SymmetricMatrix) -> Result<Inertia, LinalgError> {
        solver.factorize(&self.pattern, a)
    }

    /// Current position and frame at parameters `uv` for full DOFs `u`.
    pub fn current_at(&self, uv: [f64; 2], u: &[f64]) -> (V3, V3) {
        let mut w = Vec::with_capacity(1);
        let x0 = self.fields_at(uv, &[u], &mut w);
        (x0 + w[0], w[0])
    }

    /// Reference position (m) at parameters `uv`, with the displacement (m) there of each of the
    /// full-DOF `fields` appended to `out`: one basis evaluation for all of them (a picture of a
    /// state and its mode samples three fields at every grid point).
    pub fn fields_at(&self, uv: [f64; 2], fields: &[&[f64]], out: &mut Vec<V3>) -> V3 {
        let cell = self.mesh.cell_of(uv);
        let (f, b) = self.mesh.basis_in(cell, uv);
        out.extend(fields.iter().map(|u| loads::displacement(&b.n, &gather(&f, u))));
        self.mesh.reference_point(uv)
    }

    /// Reference and current fundamental forms at parameters `uv` for full DOFs `u`: the
    /// kernel's kinematics ([`shell::current_frame`], [`Forms::new`]) at any point, e.g. for
    /// post-processing (a point on an element boundary uses the upper element, like
    /// [`ShellModel::current_at`]).
    pub fn forms_at(&self, uv: [f64; 2], u: &[f64]) -> Result<(Forms, Forms), shell::ShellError> {
        let cell = self.mesh.cell_of(uv);
        let (f, b) = self.mesh.basis_in(cell, uv);
        let reference = self.mesh.reference_frame(uv);
        let current = shell::current_frame(&reference, &b.derivs(), &gather(&f, u));
        Ok((Forms::new(reference)?, Forms::new(current)?))
    }
}
