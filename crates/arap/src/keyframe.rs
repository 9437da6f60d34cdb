//! Step 1 of an edit: static deformation of the key frame (ARAP, SR-ARAP), behind the
//! [`KeyframeEditor`] trait.

use crate::rotation::fit_rotation3 as fit_rotation;
use crate::ArapError;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use spacetime_blocktri::faer::sparse::{SparseColMat, Triplet};
use spacetime_blocktri::faer::Mat;
use spacetime_blocktri::{BlockTriError, DirectSolver, Factorisation, Ordering, Solver};
use spacetime_topology::SurfaceTopology;

/// Per-vertex constraint of a static edit: `Some(target)` fixes the vertex there.
pub type Targets = [Option<Vector3<f64>>];

/// Iteration control of a static edit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticOptions {
    /// Local-global iterations at most.
    pub max_iterations: usize,
    /// Stop once no vertex moves more than this between iterations (absolute; 0 runs
    /// every iteration, as libigl's `arap_solve` does).
    pub tolerance: f64,
}

impl Default for StaticOptions {
    fn default() -> Self {
        Self { max_iterations: 100, tolerance: 0.0 }
    }
}

/// What a static edit produced.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticResult {
    /// Deformed positions.
    pub positions: Vec<Vector3<f64>>,
    /// The energy after the initial guess and after each iteration.
    pub energy: Vec<f64>,
    /// Iterations performed.
    pub iterations: usize,
}

/// A key-frame editor: deforms one mesh so that the constrained vertices reach their
/// targets. The spacetime editor takes its step 1 from any implementation.
pub trait KeyframeEditor: Send + Sync {
    /// A short name (`arap`, `sr-arap`), for reports.
    fn name(&self) -> &'static str;

    /// Sets up the edit of `rest` once (libigl's `arap_precomputation`): what depends
    /// on which vertices `targets` constrains, not on where it puts them.
    fn prepare(
        &self,
        surface: &SurfaceTopology,
        rest: &[Vector3<f64>],
        targets: &Targets,
    ) -> Result<Box<dyn PreparedKeyframe>, ArapError>;

    /// Deforms `rest`, starting from `initial`: [`Self::prepare`], then one
    /// [`PreparedKeyframe::deform`].
    fn deform(
        &self,
        surface: &SurfaceTopology,
        rest: &[Vector3<f64>],
        targets: &Targets,
        initial: &[Vector3<f64>],
        options: &StaticOptions,
    ) -> Result<StaticResult, ArapError> {
        self.prepare(surface, rest, targets)?.deform(initial, options)
    }
}

/// A key-frame edit set up once ([`KeyframeEditor::prepare`]): it deforms again for
/// targets moved, the same vertices constrained (libigl's `arap_solve`).
pub trait PreparedKeyframe: Send + Sync {
    /// Moves the targets. `targets` must constrain the vertices the edit was prepared
    /// with (an error otherwise, naming the first vertex that differs).
    fn set_targets(&mut self, targets: &Targets) -> Result<(), ArapError>;

    /// Deforms the rest pose, starting from `initial`.
    fn deform(&self, initial: &[Vector3<f64>], options: &StaticOptions) -> Result<StaticResult, ArapError>;
}

/// Cotangent weights per edge, `w_ij = (cot a_ij + cot b_ij) / 2` over the one or two
/// triangles at the edge (libigl's `cotmatrix` entries).
pub fn cotangent_weights(surface: &SurfaceTopology, x: &[Vector3<f64>]) -> Vec<f64> {
    let mut w = vec![0.0; surface.n_edges()];
    for (f, tri) in surface.faces().iter().enumerate() {
        let edges = surface.face_edges(f);
        for c in 0..3 {
            let (a, b, o) = (tri[(c + 1) % 3], tri[(c + 2) % 3], tri[c]);
            let (u, v) = (x[a] - x[o], x[b] - x[o]);
            let cross = u.cross(&v).norm();
            w[edges[c]] += 0.5 * u.dot(&v) / cross;
        }
    }
    w
}

/// Static ARAP (Sorkine & Alexa 2007), spokes energy with cotangent weights:
/// `E = sum_i sum_(j in N(i)) w_ij |(x'_i - x'_j) - R_i (x_i - x_j)|^2`. Local step: `R_i`
/// from the SVD of `S_i = sum_j w_ij e_ij e'_ij^T`; global step: `L x' = b`,
/// `b_i = sum_j (w_ij / 2)(R_i + R_j) e_ij`, constrained vertices eliminated, the matrix
/// factorised once.
#[derive(Debug, Clone, Copy, Default)]
pub struct Arap;

/// SR-ARAP (Levi & Gotsman 2015) as docs/conventions.md fixes it: the ARAP energy plus
/// `beta * A * sum_i sum_j |R_i - R_j|_F^2` (`A` the rest area). The local step takes
/// `S_i = sum_j w_ij e_ij e'_ij^T + 2 beta A sum_j R_j^T`, updating the rotations one
/// vertex after another with the neighbours' newest rotations (Gauss-Seidel): each
/// update is then an exact minimiser over `R_i`, so the energy never increases.
#[derive(Debug, Clone, Copy)]
pub struct SrArap {
    /// The smoothness weight, 0.02 by default.
    pub beta: f64,
}

impl Default for SrArap {
    fn default() -> Self {
        Self { beta: 0.02 }
    }
}

impl KeyframeEditor for Arap {
    fn name(&self) -> &'static str {
        "arap"
    }

    fn prepare(
        &self,
        surface: &SurfaceTopology,
        rest: &[Vector3<f64>],
        targets: &Targets,
    ) -> Result<Box<dyn PreparedKeyframe>, ArapError> {
        Ok(Box::new(StaticProblem::new(surface, rest, targets, 0.0)?))
    }
}

impl KeyframeEditor for SrArap {
    fn name(&self) -> &'static str {
        "sr-arap"
    }

    fn prepare(
        &self,
        surface: &SurfaceTopology,
        rest: &[Vector3<f64>],
        targets: &Targets,
    ) -> Result<Box<dyn PreparedKeyframe>, ArapError> {
        Ok(Box::new(StaticProblem::new(surface, rest, targets, self.beta)?))
    }
}

/// A static edit set up once: weights, the free/fixed split and the factorised system,
/// with its own copies of the mesh, the rest pose and the targets.
pub struct StaticProblem {
    surface: SurfaceTopology,
    rest: Vec<Vector3<f64>>,
    targets: Vec<Option<Vector3<f64>>>,
    weights: Vec<f64>,
    smoothness: f64,
    free_index: Vec<usize>,
    free: Vec<usize>,
    solver: Option<DirectSolver>,
}

impl StaticProblem {
    /// Weights and the factorised `L_ff`; `beta > 0` adds the SR-ARAP term.
    pub fn new(
        surface: &SurfaceTopology,
        rest: &[Vector3<f64>],
        targets: &Targets,
        beta: f64,
    ) -> Result<Self, ArapError> {
        let n = surface.n_vertices();
        if rest.len() != n || targets.len() != n {
            let message = format!("{} positions and {} targets for {n} vertices", rest.len(), targets.len());
            return Err(ArapError::Targets { message });
        }
        if targets.iter().all(|t| t.is_none()) {
            return Err(ArapError::Unconstrained);
        }
        let weights = cotangent_weights(surface, rest);
        if let Some(e) = weights.iter().position(|w| !w.is_finite()) {
            let [a, b] = surface.edges()[e];
            return Err(ArapError::DegenerateEdge { edge: [a, b] });
        }
        let area: f64 = surface
            .faces()
            .iter()
            .map(|t| 0.5 * (rest[t[1]] - rest[t[0]]).cross(&(rest[t[2]] - rest[t[0]])).norm())
            .sum();
        let mut free_index = vec![usize::MAX; n];
        let free: Vec<usize> = (0..n).filter(|&i| targets[i].is_none()).collect();
        for (f, &i) in free.iter().enumerate() {
            free_index[i] = f;
        }
        let solver = if free.is_empty() {
            None
        } else {
            let mut t = Vec::new();
            for (f, &i) in free.iter().enumerate() {
                let mut diag = 0.0;
                for &(j, e) in surface.neighbours_with_edges(i) {
                    diag += weights[e];
                    if free_index[j] != usize::MAX {
                        t.push(Triplet::new(free_index[j], f, -weights[e]));
                    }
                }
                t.push(Triplet::new(f, f, diag));
            }
            let m = SparseColMat::try_new_from_triplets(free.len(), free.len(), &t).map_err(|e| {
                BlockTriError::Kernel { step: "the key frame's matrix assembly", reason: format!("{e:?}") }
            })?;
            Some(DirectSolver::new(&m, &Ordering::NestedDissection, Factorisation::Auto)?)
        };
        Ok(Self {
            surface: surface.clone(),
            rest: rest.to_vec(),
            targets: targets.to_vec(),
            weights,
            smoothness: beta * area,
            free_index,
            free,
            solver,
        })
    }

    /// Moves the targets; `targets` must constrain the same vertices as before (the
    /// factorisation depends on which are constrained, not on where they go).
    pub fn set_targets(&mut self, targets: &Targets) -> Result<(), ArapError> {
        if targets.len() != self.targets.len() {
            let message = format!("{} targets for {} vertices", targets.len(), self.targets.len());
            return Err(ArapError::Targets { message });
        }
        if let Some(i) = (0..targets.len()).find(|&i| targets[i].is_some() != self.targets[i].is_some()) {
            let now = if targets[i].is_some() { "constrained" } else { "free" };
            let message = format!("vertex {i} is {now} now but was not when the edit was prepared");
            return Err(ArapError::Targets { message });
        }
        self.targets.copy_from_slice(targets);
        Ok(())
    }

    /// Best rotations for `x` (Gauss-Seidel over vertices with the SR-ARAP term, from
    /// `previous`).
    fn rotations(&self, x: &[Vector3<f64>], previous: &mut [Matrix3<f64>]) {
        let covariance = |i: usize| -> Matrix3<f64> {
            let mut s = Matrix3::zeros();
            for &(j, e) in self.surface.neighbours_with_edges(i) {
                s += self.weights[e] * (self.rest[i] - self.rest[j]) * (x[i] - x[j]).transpose();
            }
            s
        };
        if self.smoothness == 0.0 {
            previous.par_iter_mut().enumerate().for_each(|(i, r)| *r = fit_rotation(&covariance(i)));
        } else {
            for i in 0..x.len() {
                let mut s = covariance(i);
                for &(j, _) in self.surface.neighbours_with_edges(i) {
                    s += 2.0 * self.smoothness * previous[j].transpose();
                }
                previous[i] = fit_rotation(&s);
            }
        }
    }

    /// The energy at `x` with the best rotations for `x` (for SR-ARAP, one Gauss-Seidel
    /// sweep from the identity).
    pub fn energy_at(&self, x: &[Vector3<f64>]) -> f64 {
        let mut r = vec![Matrix3::identity(); x.len()];
        self.rotations(x, &mut r);
        self.energy(x, &r)
    }

    /// The energy at `x` with rotations `r`. Per-vertex terms in parallel, summed in
    /// vertex order: the same bits on any number of threads (rayon's parallel `sum`
    /// splits by thread count, and float addition does not associate).
    pub fn energy(&self, x: &[Vector3<f64>], r: &[Matrix3<f64>]) -> f64 {
        let terms: Vec<f64> = (0..x.len())
            .into_par_iter()
            .map(|i| {
                let mut e = 0.0;
                for &(j, edge) in self.surface.neighbours_with_edges(i) {
                    let d = (x[i] - x[j]) - r[i] * (self.rest[i] - self.rest[j]);
                    e += self.weights[edge] * d.norm_squared();
                    if self.smoothness > 0.0 {
                        e += self.smoothness * (r[i] - r[j]).norm_squared();
                    }
                }
                e
            })
            .collect();
        terms.iter().sum()
    }

    /// The global step: constrained vertices at their targets, the free ones solving
    /// `L_ff x_f = b_f - L_fc x_c`.
    fn global(&self, r: &[Matrix3<f64>]) -> Result<Vec<Vector3<f64>>, ArapError> {
        let n = self.rest.len();
        let mut x: Vec<Vector3<f64>> = (0..n).map(|i| self.targets[i].unwrap_or(self.rest[i])).collect();
        let Some(solver) = &self.solver else { return Ok(x) };
        let mut b = Mat::<f64>::zeros(self.free.len(), 3);
        for (f, &i) in self.free.iter().enumerate() {
            let mut bi = Vector3::zeros();
            for &(j, e) in self.surface.neighbours_with_edges(i) {
                let w = self.weights[e];
                bi += 0.5 * w * (r[i] + r[j]) * (self.rest[i] - self.rest[j]);
                if self.free_index[j] == usize::MAX {
                    bi += w * x[j];
                }
            }
            for c in 0..3 {
                b[(f, c)] = bi[c];
            }
        }
        let (sol, _) = solver.solve_new(b.as_ref())?;
        for (f, &i) in self.free.iter().enumerate() {
            x[i] = Vector3::new(sol[(f, 0)], sol[(f, 1)], sol[(f, 2)]);
        }
        Ok(x)
    }

    /// Local-global iterations from `initial` (constrained vertices are set to their
    /// targets first).
    pub fn run(&self, initial: &[Vector3<f64>], options: &StaticOptions) -> Result<StaticResult, ArapError> {
        let mut x: Vec<Vector3<f64>> = initial.iter().enumerate().map(|(i, p)| self.targets[i].unwrap_or(*p)).collect();
        let mut r = vec![Matrix3::identity(); x.len()];
        self.rotations(&x, &mut r);
        let mut energy = vec![self.energy(&x, &r)];
        let mut iterations = 0;
        while iterations < options.max_iterations {
            iterations += 1;
            let next = self.global(&r)?;
            let moved = next.iter().zip(&x).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
            x = next;
            self.rotations(&x, &mut r);
            energy.push(self.energy(&x, &r));
            if moved < options.tolerance {
                break;
            }
        }
        Ok(StaticResult { positions: x, energy, iterations })
    }
}

impl PreparedKeyframe for StaticProblem {
    fn set_targets(&mut self, targets: &Targets) -> Result<(), ArapError> {
        StaticProblem::set_targets(self, targets)
    }

    fn deform(&self, initial: &[Vector3<f64>], options: &StaticOptions) -> Result<StaticResult, ArapError> {
        self.run(initial, options)
    }
}
