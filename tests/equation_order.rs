//! Equations numbered in a nested-dissection elimination order (`dofs::EquationOrder`): the
//! same linear system as the DOF map's own numbering (solutions agree to round-off), a
//! factorization in the equations' own order with exactly the fill and the bits of the
//! dissection passed to faer as a custom ordering, and a numbering that survives parameter changes.

use stimshell::linalg::{FillOrdering, LdltOptions, LdltSolver};
use stimshell::model::{Parts, ShellModel};
use stimshell::shell::dofs::{self, EquationOrder, NESTED_DISSECTION_MIN};
use stimshell::shell::Order;
use stimshell::study::Study;

#[path = "common/shipped.rs"]
mod shipped;

/// The Scordelis–Lo roof with `n × n` cubic elements (1 206 equations at 16²).
fn scordelis(n: usize) -> Study {
    shipped::shipped_on("scordelis_lo.json", [n, n])
}

/// The full displacement vector of the linear solution K u = f, and the factor's non-zeros.
fn solve(m: &ShellModel, mut solver: LdltSolver) -> (Vec<f64>, usize) {
    let a = m.assemble(&vec![0.0; m.n_equations()], Order::Tangent).expect("assembly");
    solver.factorize(&m.pattern, a.tangent.as_ref().expect("tangent")).expect("factorization");
    let mut u: Vec<f64> = a.residual.iter().map(|r| -r).collect();
    solver.solve_in_place(&mut u);
    (m.full(&u), solver.factor_nnz())
}

#[test]
fn a_dissection_numbering_solves_the_same_system() {
    let s = scordelis(16);
    let natural = ShellModel::with_order(&s, 1.0, None, EquationOrder::Natural).unwrap();
    let dissected = ShellModel::with_order(&s, 1.0, None, EquationOrder::NestedDissection).unwrap();
    assert!(!natural.equations_in_elimination_order() && dissected.equations_in_elimination_order());
    assert_ne!(natural.config.dofs.equation, dissected.config.dofs.equation, "the numbering changed");
    let (a, _) = solve(&natural, natural.tangent_solver().unwrap());
    let (b, nnz_identity) = solve(&dissected, dissected.tangent_solver().unwrap());
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = a.iter().zip(&b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale;
    // Measured 4.2e-12: two elimination orders of one (thin, stiff) system differ by round-off.
    assert!(diff < 4e-11, "solutions differ by {diff:e} of the largest displacement");
    // The dissection given to faer as a custom ordering on the natural numbering has the same
    // factor as the renumbered equations taken in their own order.
    let order = dofs::nested_dissection(&natural.mesh, &natural.config.dofs).expect("open patch");
    let custom = LdltSolver::with_options(
        &natural.pattern,
        LdltOptions { ordering: FillOrdering::Custom(order), ..Default::default() },
    )
    .unwrap();
    let (c, nnz_custom) = solve(&natural, custom);
    assert_eq!(nnz_identity, nnz_custom);
    // The same entries eliminated in the same order: the same bits.
    assert!(c.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "custom and identity orderings differ");
}

#[test]
fn auto_numbers_by_dissection_from_the_threshold_on_open_patches() {
    let small = ShellModel::new(&scordelis(8), 1.0, None).unwrap();
    assert!(small.n_equations() < NESTED_DISSECTION_MIN && !small.equations_in_elimination_order());
    // 64² cubic elements: 13 198 equations, above the threshold.
    let large = ShellModel::new(&scordelis(64), 1.0, None).unwrap();
    assert!(large.n_equations() >= NESTED_DISSECTION_MIN && large.equations_in_elimination_order());
    // A closed direction has no dissection by one cut: the DOF map's numbering stays.
    let closed = shipped::shipped_on("cylinder_axial_compression.json", [8, 32]);
    let m = ShellModel::with_order(&closed, 1.0, None, EquationOrder::NestedDissection).unwrap();
    assert!(m.mesh.bases.iter().any(|b| b.is_periodic()), "the study's cylinder is closed");
    assert!(!m.equations_in_elimination_order());
}

#[test]
fn a_parameter_change_keeps_the_numbering() {
    let s = scordelis(12);
    let mut m = ShellModel::with_order(&s, 1.0, None, EquationOrder::NestedDissection).unwrap();
    let before = m.config.dofs.equation.clone();
    let mut thicker = s.clone();
    thicker.material.thickness = Some(0.3);
    // A section change, and one that rebuilds the DOF map from the supports: both keep the
    // model's numbering (a DOF map in another numbering would be refused as another structure).
    m.reconfigure_parts(&thicker, Parts { sections: true, ..Default::default() }).unwrap();
    m.reconfigure_parts(&thicker, Parts { dofs: true, ..Default::default() }).unwrap();
    m.reconfigure(&thicker, 1.0, None).unwrap();
    assert_eq!(m.config.dofs.equation, before);
}
