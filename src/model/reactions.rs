//! Reactions: the residual at the DOFs the supports hold (the forces they exert on the shell),
//! summed at an edge or a corner, and their moment about a point.

use super::{gather_into, zeroed, Scratch, ShellModel};
use crate::model::ModelError;
use crate::shell::{loads, Order, V3};

impl ShellModel {
    /// The residual at every DOF (`3 I + i`, N) at unknowns `q`, the held ones included: there
    /// it is the force the supports exert on the shell (R = f_int − f_ext = f_support at
    /// equilibrium), at the free ones the out-of-balance force. `linear`: the residual of the
    /// linear analysis, `R(0) + K₀ u` (its solution balances that one, not the nonlinear R).
    /// One residual pass (one tangent pass at u = 0 for `linear`).
    pub fn full_residual(&self, q: &[f64], linear: bool) -> Result<Vec<f64>, ModelError> {
        let u = self.full(q);
        let mut out = vec![0.0; u.len()];
        let add = |functions: &[usize], r: &[f64], out: &mut [f64]| {
            for (f, rf) in functions.iter().zip(r.chunks_exact(3)) {
                (0..3).for_each(|i| out[3 * f + i] += rf[i]);
            }
        };
        let at = if linear { vec![0.0; u.len()] } else { u.clone() };
        let order = if linear { Order::Tangent } else { Order::Residual };
        let mut scratch = self.scratch.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let Scratch { wave, serial } = &mut *scratch;
        self.for_each_element(&at, order, None, wave, |e, l| {
            let functions = &self.mesh.elements[e].functions;
            let mut r = l.r.clone();
            if linear {
                let ul = crate::geometry::mesh::gather(functions, &u);
                for (a, ra) in r.iter_mut().enumerate() {
                    *ra += l.k[a * ul.len()..(a + 1) * ul.len()].iter().zip(&ul).map(|(k, x)| k * x).sum::<f64>();
                }
            }
            add(functions, &r, &mut out)
        })?;
        let c = &self.config;
        for p in &c.points {
            gather_into(&p.functions, &at, &mut serial.ul);
            let r = zeroed(&mut serial.r, serial.ul.len());
            loads::add_dead(&p.n, &p.force, &serial.ul, c.load_factor, r);
            add(&p.functions, r, &mut out);
        }
        for m in &c.moments {
            // Linear: the moment's load vector at u = 0 (its stiffness is not in K₀).
            self.edge_moment_terms(m, &at, Order::Residual, serial);
            add(&m.functions, &serial.r, &mut out);
        }
        for cl in &c.closures {
            self.closure_terms(cl, &at, Order::Residual, serial);
            add(&cl.functions, &serial.r, &mut out);
        }
        Ok(out)
    }

    /// The sum over the field functions at `place` of the full residual `r`
    /// ([`ShellModel::full_residual`]), N: an edge's first two rows (`u0` …), else the corner
    /// function at `uv`. At equilibrium the force the supports there exert on the shell.
    /// Also returns the functions summed over.
    pub fn reaction(&self, r: &[f64], place: &str, uv: Option<[f64; 2]>) -> (V3, Vec<usize>) {
        let functions: Vec<usize> = match (crate::geometry::mesh::Edge::parse(place), uv) {
            (Some(edge), _) => [0, 1].iter().flat_map(|&row| self.mesh.edge_row(edge, row)).collect(),
            (None, Some(uv)) if !crate::geometry::is_corner(uv, self.mesh.patch.closed) => {
                return self.point_reaction(r, uv)
            }
            (None, uv) => vec![self.mesh.corner_function(uv.expect("a reaction's point is validated"))],
        };
        (functions.iter().map(|f| V3::new(r[3 * f], r[3 * f + 1], r[3 * f + 2])).sum(), functions)
    }

    /// The force (N) of the point supports off the control points at `uv`, with the functions
    /// there. Each held combination `Σ N_I d_I,c = 0` acts on the shell as `λ N_I` at its
    /// functions, so at every DOF no other support holds the full residual is `Σ_k λ_k N^k_I`
    /// (point supports whose functions overlap share DOFs): the λ of every point support of a
    /// component solve those equations in least squares (exactly: the residual lies in the
    /// rows' span at equilibrium). A component the point does not hold has no force.
    fn point_reaction(&self, r: &[f64], uv: [f64; 2]) -> (V3, Vec<usize>) {
        let dofs = &self.config.dofs;
        let functions = self.mesh.basis_in(self.mesh.cell_of(uv), uv).0;
        let mut force = V3::zeros();
        for c in 0..3 {
            let rows: Vec<&crate::shell::dofs::Link> =
                dofs.links.iter().filter(|l| l.at.is_some() && l.dof % 3 == c).collect();
            let Some(target) = rows.iter().position(|l| l.at == Some(uv)) else { continue };
            // The DOFs of the rows that no other support holds (free, or linked by these).
            let mut columns: Vec<usize> = rows.iter().flat_map(|l| l.row.iter().map(|t| t.0)).collect();
            columns.sort_unstable();
            columns.dedup();
            columns.retain(|&d| dofs.equation[d].is_some() || dofs.links.iter().any(|l| l.dof == d));
            let a = nalgebra::DMatrix::from_fn(columns.len(), rows.len(), |i, k| {
                rows[k].row.iter().find(|t| t.0 == columns[i]).map_or(0.0, |t| t.1)
            });
            let b = nalgebra::DVector::from_iterator(columns.len(), columns.iter().map(|&d| r[d]));
            let lambda = (a.transpose() * &a).cholesky().map(|g| g.solve(&(a.transpose() * b)));
            force[c] = lambda.map_or(f64::NAN, |l| l[target]);
        }
        (force, functions)
    }

    /// The moment (N·m) about `about` of the reactions at `place` ([`ShellModel::reaction`]),
    /// `Σ_I (x_I − x₀) × R_I` with the current control points `x_I = X_I + u_I` (full DOFs `u`):
    /// the virtual work of a rigid rotation, exact where the field's space holds the geometry
    /// (None where it does not: [`crate::geometry::mesh::Mesh::isoparametric_net`]).
    pub fn reaction_moment(&self, r: &[f64], u: &[f64], place: &str, uv: Option<[f64; 2]>, about: V3) -> Option<V3> {
        let net = self.mesh.isoparametric_net()?;
        let (_, functions) = self.reaction(r, place, uv);
        Some(
            functions
                .iter()
                .map(|&f| {
                    let x = net[f] + V3::new(u[3 * f], u[3 * f + 1], u[3 * f + 2]);
                    (x - about).cross(&V3::new(r[3 * f], r[3 * f + 1], r[3 * f + 2]))
                })
                .sum(),
        )
    }
}
