//! Memory a study needs, estimated from its discretization alone (before anything is built),
//! and the memory the machine has, so that a study that cannot fit (`elements: [4096, 4096]`)
//! is refused at once instead of aborting on an allocation hours into a run.
//!
//! What a run holds, per item (sizes from the types, `size_of`):
//! - per Gauss point: the point (`QuadPoint`: position, weights, reference forms; its basis
//!   is the tensor product of 1-D tables, negligible) and, for the configuration and the
//!   runner's cache of 3 more, a `Section` and a `Natural`;
//! - per element: its function list and the tangent pattern's scatter map (`u32` per local
//!   pair);
//! - per stored tangent entry (lower triangle): its row index and 8 bytes in each of
//!   [`MATRIX_COPIES`] value arrays (tangent, mass matrix, assembly buffers);
//! - per factor entry: 8 bytes of L (plus faer's workspace, counted as [`FACTOR_OVERHEAD`]).
//!
//! The factor size is estimated from the node count N (control points) and the stencil width
//! 2p + 1 of a degree-p field: nnz(L) ≈ C_L (2p + 1)² N^{4/3} ([`FACTOR_C`], measured) under
//! faer's AMD ordering (the fill of these 2-D meshes grows like N^{4/3} there, between nested
//! dissection's and a band's N^{3/2}), and ≈ C_D (2p + 1)² N^{5/4} ([`FACTOR_C_DISSECTION`])
//! where the model numbers its equations by nested dissection (from 10⁴ unknowns on open
//! patches).
//!
//! The whole estimate against a run (`/usr/bin/time -v stimshell run`, 3 eigenvalues per
//! step, the equations numbered by nested dissection): Scordelis–Lo at 96×96 elements (29006
//! unknowns, linear) peaked at 0.346 GB resident, estimated 0.359 GB; at 128×128 0.610 GB,
//! estimated 0.670 GB.

use crate::geometry::mesh::QuadPoint;
use crate::shell::dofs::NESTED_DISSECTION_MIN;
use crate::shell::{Natural, Section};
use crate::study::{closed_directions, Study};

/// Value arrays of the tangent's size alive at once in a run: the tangent, the mass matrix,
/// the kept last tangent and two assembly buffers.
const MATRIX_COPIES: u64 = 5;

/// Configurations (sections and natural strains per Gauss point) alive at once when the
/// parameter is a study field: the model's and the problem's cache of three (a load factor
/// keeps the model's alone).
const CONFIGURATIONS: u64 = 4;

/// Factor storage over its values (faer's numeric workspace, pivoting arrays).
const FACTOR_OVERHEAD: f64 = 1.3;

/// C_L of nnz(L) ≈ C_L (2p + 1)² N^{4/3}, calibrated against `LdltSolver::new(&model.pattern)
/// .factor_nnz()` of built models (rectangles clamped on one edge unless noted; measured
/// factor / estimate in brackets): degree 3, 16×16 elements (N = 361 control points) 1.56e5
/// (0.80); 32×32 (1225) 9.51e5 (0.94); 64×64 (4489) 5.70e6 (1.01); 96×96 (9801) 1.60e7
/// (1.01); 160×160 (26569) 6.06e7 (1.01); 256×256 (67081) 2.07e8 (1.00); 8×64 (737) 2.35e5
/// (0.46); 128×32 (4585) 5.00e6 (0.86); closed cylinder 32×32 (1120) 9.81e5 (1.11); degree 2,
/// 48×48 (2500) 1.47e6 (1.12), 128×128 (16900) 1.58e7 (0.94), 256×256 (66564) 8.24e7 (0.79);
/// degree 4, 24×24 (784) 6.97e5 (0.77); degree 5, 20×20 (625) 6.01e5 (0.60). Every one is
/// within a factor 2.2, and `tests/admission.rs` checks the 64×64 one.
const FACTOR_C: f64 = 1.55;

/// C_D of nnz(L) ≈ C_D (2p + 1)² N^{5/4} when the equations are numbered by nested dissection
/// (from [`NESTED_DISSECTION_MIN`] unknowns on open patches), calibrated against the factor of
/// the dissection (docs/benchmarks.md, "LDLᵀ options", ND nnz): degree 3, 64² elements (N =
/// 4489) 5.45e6 (C 3.02), 128² (17161) 2.91e7 (3.02), 256² (67081) 1.50e8 (2.84); degree 2,
/// 128² (16900) 1.58e7 (3.27), 256² (66564) 7.90e7 (2.96). The dissection's fill grows like
/// N^{1.21–1.25} over these sizes, slower than AMD's N^{4/3}.
const FACTOR_C_DISSECTION: f64 = 3.0;

/// The estimated memory of a run of a study, and the sizes it comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryEstimate {
    /// Field functions (control points of the displacement).
    pub functions: usize,
    /// Unknowns before supports remove any (3 per function).
    pub unknowns: usize,
    /// Elements.
    pub elements: usize,
    /// Surface Gauss points.
    pub gauss_points: usize,
    /// Stored tangent entries (lower triangle with the diagonal).
    pub tangent_nnz: u64,
    /// Estimated entries of the LDLᵀ factor L.
    pub factor_nnz: u64,
    /// Estimated peak memory of a run, bytes.
    pub bytes: u64,
}

impl MemoryEstimate {
    /// The estimate in GB (10⁹ bytes).
    pub fn gb(&self) -> f64 {
        self.bytes as f64 / 1e9
    }
}

/// Functions of the field in one direction: n + p open (C^{p−1} everywhere), n periodic.
fn functions_along(elements: usize, degree: usize, closed: bool) -> usize {
    if closed {
        elements
    } else {
        elements + degree
    }
}

/// Estimates the memory of a run of `study` from its discretization (nothing is built; the
/// arithmetic saturates, so absurd sizes give huge estimates instead of overflowing).
pub fn memory_estimate(study: &Study) -> MemoryEstimate {
    let d = &study.discretization;
    let p = d.degree as u64;
    let closed = closed_directions(&study.geometry);
    let n = [0, 1].map(|k| functions_along(d.elements[k], d.degree, closed[k]) as u64);
    let functions = n[0].saturating_mul(n[1]);
    let elements = (d.elements[0] as u64).saturating_mul(d.elements[1] as u64);
    let q = d.quadrature.unwrap_or(d.degree + 1) as u64;
    let gauss_points = elements.saturating_mul(q * q);
    let local = 3 * (p + 1) * (p + 1);
    // Each function couples with the (2p+1)² functions whose supports overlap its own: 9 such
    // 3×3 blocks, half of them in the lower triangle.
    let tangent_nnz = functions.saturating_mul(9 * (2 * p + 1) * (2 * p + 1) / 2 + 3);
    let width = (2 * p + 1) as f64;
    // Nested dissection numbers the equations from NESTED_DISSECTION_MIN on, on open patches.
    let dissected = 3 * functions >= NESTED_DISSECTION_MIN as u64 && !closed.iter().any(|c| *c);
    let (c, exponent) = if dissected { (FACTOR_C_DISSECTION, 1.25) } else { (FACTOR_C, 4.0 / 3.0) };
    let factor_nnz = (c * width * width * (functions as f64).powf(exponent)).min(u64::MAX as f64) as u64;
    let configurations = if study.parameter.path == "load_factor" { 1 } else { CONFIGURATIONS };
    let per_point = std::mem::size_of::<QuadPoint>() as u64
        + configurations * (std::mem::size_of::<Section>() + std::mem::size_of::<Natural>()) as u64;
    // The scatter map holds three u32 positions per pair of local functions (3×3 blocks).
    let nf = (p + 1) * (p + 1);
    let per_element = 120 + nf * 8 + nf * (nf + 1) / 2 * 12 + local * 16;
    let bytes = [
        gauss_points.saturating_mul(per_point),
        elements.saturating_mul(per_element),
        tangent_nnz.saturating_mul(8 + 8 * MATRIX_COPIES),
        (factor_nnz as f64 * 8.0 * FACTOR_OVERHEAD).min(u64::MAX as f64) as u64,
        functions.saturating_mul(3 * 8 * 40),
    ]
    .into_iter()
    .fold(0u64, u64::saturating_add);
    MemoryEstimate {
        functions: functions as usize,
        unknowns: 3 * functions as usize,
        elements: elements as usize,
        gauss_points: gauss_points as usize,
        tangent_nnz,
        factor_nnz,
        bytes,
    }
}

/// Memory available to a new process, bytes: `MemAvailable` of /proc/meminfo, or
/// [`FALLBACK_BYTES`] where that cannot be read.
pub fn available_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| mem_available(&t)).unwrap_or(FALLBACK_BYTES)
}

/// Assumed available memory when /proc/meminfo is unreadable (8 GB).
pub const FALLBACK_BYTES: u64 = 8_000_000_000;

/// `MemAvailable:  123456 kB` → bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb.saturating_mul(1024))
}

/// What sampling a run's surface for `vtk` or `shape` holds per step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SamplingEstimate {
    /// Grid points per step: (n_u K + 1)(n_v K + 1).
    pub points: u64,
    /// Bytes of the samples of one step plus the model they are evaluated on.
    pub bytes: u64,
}

/// Bytes per grid point of `stimshell vtk`: parameters, positions, displacements, the point
/// fields and their arrays (13 numbers), and the ASCII text of 16 numbers of 25 characters.
pub const VTK_BYTES_PER_POINT: u64 = 16 + 24 + 24 + 80 + 104 + 24 + 16 * 26;

/// Bytes per grid point of `stimshell shape`: parameters, the reference, deformed and shifted
/// positions, two triangles of three indices per grid cell and their projections.
pub const SHAPE_BYTES_PER_POINT: u64 = 16 + 3 * 24 + 2 * 3 * 8 + 2 * 24;

/// The memory of sampling `study`'s surface with `per_element` intervals per element and
/// direction, at `bytes_per_point` ([`VTK_BYTES_PER_POINT`], [`SHAPE_BYTES_PER_POINT`]).
pub fn sampling_estimate(study: &Study, per_element: usize, bytes_per_point: u64) -> SamplingEstimate {
    let e = study.discretization.elements;
    let side = |n: usize| (n as u64).saturating_mul(per_element as u64).saturating_add(1);
    let points = side(e[0]).saturating_mul(side(e[1]));
    let bytes = points.saturating_mul(bytes_per_point).saturating_add(memory_estimate(study).bytes);
    SamplingEstimate { points, bytes }
}

/// Refuses sampling `study`'s surface with `per_element` intervals when one step's samples
/// (see [`sampling_estimate`]) exceed the available memory; the message gives the size.
pub fn check_sampling(study: &Study, per_element: usize, bytes_per_point: u64) -> Result<SamplingEstimate, String> {
    let est = sampling_estimate(study, per_element, bytes_per_point);
    let available = available_memory();
    if est.bytes > available {
        return Err(format!(
            "--per-element {per_element}: sampling {} points per step ({}×{} elements, {per_element}² intervals each) needs about {:.1} GB but {:.1} GB are available; use a smaller --per-element",
            est.points,
            study.discretization.elements[0],
            study.discretization.elements[1],
            est.bytes as f64 / 1e9,
            available as f64 / 1e9
        ));
    }
    Ok(est)
}
