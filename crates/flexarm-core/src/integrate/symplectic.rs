//! The 2-stage Gauss–Legendre collocation method: implicit, order 4, symplectic and
//! symmetric, with a fixed step, for canonical Hamiltonian systems `y = [q; p]`
//! whether or not the Hamiltonian is separable.
//!
//! Coefficients: Hairer–Lubich–Wanner, *Geometric Numerical Integration*, §II.1.3,
//! Table 1.3 (Kuntzmann & Butcher 1964): `c = 1/2 -+ sqrt(3)/6`,
//! `A = [[1/4, 1/4 - sqrt(3)/6], [1/4 + sqrt(3)/6, 1/4]]`, `b = [1/2, 1/2]`.
//!
//! The stage increments `Z_i = Y_i - y0` solve `Z = h (A x I) F(Z)`; they are found by
//! simplified Newton with the `2 dim x 2 dim` matrix `I - h A x J`, `J` a
//! forward-difference Jacobian kept across steps while the iteration converges
//! quickly, and iterated to rounding level (until the increment is at the level of
//! the unit roundoff or stops decreasing) so that the energy error stays bounded.
//! The update `y1 = y0 + h sum b_i F_i` is added with compensated summation, as
//! recommended for long integrations by Hairer, McLachlan & Razakarivony,
//! "Achieving Brouwer's law with implicit Runge–Kutta methods", BIT 48 (2008). The
//! initial stage guess extrapolates the previous step's interpolant; dense output is
//! cubic Hermite, its end derivative costing one evaluation per step that the next
//! step reuses.

use super::common::{all_finite, combine};
use super::control::FixedStep;
use super::hermite::Hermite;
use super::newton::{Jacobian, NewtonMatrix};
use super::stepper::{integrator, Attempt, FirstStage, Stages, Trial, Work};
use super::{IntegrateError, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

/// `sqrt(3) / 6`.
const SQRT3_6: f64 = 0.288_675_134_594_812_882_254_574_390_250_978_73;
/// Number of stages.
const STAGES: usize = 2;
/// Nodes.
const C: [f64; STAGES] = [0.5 - SQRT3_6, 0.5 + SQRT3_6];
/// Runge–Kutta matrix.
const A: [[f64; STAGES]; STAGES] = [[0.25, 0.25 - SQRT3_6], [0.25 + SQRT3_6, 0.25]];
/// Weights.
const B: [f64; STAGES] = [0.5, 0.5];

/// Most simplified-Newton iterations of one step.
const MAX_ITER: usize = 30;
/// Converged when the largest increment is below this times `max |y|`.
const TOL: f64 = 4.0 * f64::EPSILON;
/// An increment that stops decreasing below this (relative) is at rounding level.
const STALL_TOL: f64 = 1e-12;
/// More iterations than this in a step ask for a new Jacobian at the next step.
const SLOW_ITER: usize = 8;

integrator! {
    /// Fixed-step 2-stage Gauss–Legendre method (see the module documentation): step
    /// `options.dt`, the step that reaches `t_end` shortened to land on it exactly.
    /// Symplectic for Hamiltonian systems with `y = [q; p]` (any even `dim`); usable on
    /// any system. Work per step: 2 evaluations per Newton iteration (typically 3–8),
    /// one for the end derivative; a Jacobian (`dim` evaluations) and an LU of
    /// `2 dim x 2 dim` only when the iteration slows down or the step size changes.
    pub struct GaussLegendre4(Gauss2);
    /// Allocates the workspace (a `dim x dim` and a `2 dim x 2 dim` matrix and a few
    /// vectors) for systems of dimension `dim`; only `options.dt` is used.
    fn new;
}

/// The stages of [`GaussLegendre4`]: stage increments and derivatives, Newton's
/// workspace, the Jacobian and LU, the compensated sum, the Hermite dense output.
#[derive(Clone, Debug)]
struct Gauss2 {
    n: usize,
    /// Stage increments `Z_1, Z_2`, `2 n`.
    z: Vec<f64>,
    /// Stage derivatives `F_1, F_2`, `2 n`.
    fz: Vec<f64>,
    /// Newton residual and increment, `2 n`.
    g: Vec<f64>,
    /// Stage state scratch, `n`.
    ys: Vec<f64>,
    /// Derivative at the step's start, `n`.
    f0: Vec<f64>,
    /// New state, `n`.
    y1: Vec<f64>,
    /// Derivative at the new state, `n`.
    f1: Vec<f64>,
    /// Rounding error carried by compensated summation, `n`.
    comp: Vec<f64>,
    /// The Jacobian, `n x n`, kept across steps while the iteration converges fast.
    jac: Jacobian,
    /// The iteration matrix `I - h A x J` and its LU, `2n x 2n`.
    matrix: NewtonMatrix,
    /// The step continues from the last one (its first stage was kept): the stage
    /// guess extrapolates the last step's dense output and the compensation carries on.
    continues: bool,
    /// The last step's ends; `dense.f1` is the next step's first stage.
    dense: Hermite,
}

impl Gauss2 {
    /// Factors `I - h A x J`. False if singular.
    fn factor(&mut self, h: f64, stats: &mut Stats) -> bool {
        let n = self.n;
        let m = STAGES * n;
        for i in 0..STAGES {
            for r in 0..n {
                let row = &mut self.matrix.lu[(i * n + r) * m..(i * n + r + 1) * m];
                for j in 0..STAGES {
                    let ha = h * A[i][j];
                    for (l, jv) in row[j * n..(j + 1) * n]
                        .iter_mut()
                        .zip(&self.jac.m[r * n..(r + 1) * n])
                    {
                        *l = -ha * jv;
                    }
                }
                row[i * n + r] += 1.0;
            }
        }
        self.matrix.factor(h, stats)
    }

    /// Simplified Newton on the stages of a step of size `h` from `(t, y)`, starting
    /// from `z`; leaves the converged `Z` and `F(Z)` in `z`, `fz`. Returns the number of
    /// iterations, or `None` if the iteration diverged or did not converge.
    fn newton<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        h: f64,
        stats: &mut Stats,
    ) -> Option<usize> {
        let n = self.n;
        let scale = y.iter().fold(f64::MIN_POSITIVE, |m, v| m.max(v.abs()));
        let mut dn_old = f64::INFINITY;
        for it in 1..=MAX_ITER {
            for (i, c) in C.iter().enumerate() {
                combine(
                    &mut self.ys,
                    Some(y),
                    1.0,
                    &[1.0],
                    &self.z[i * n..(i + 1) * n],
                );
                sys.rhs(t + c * h, &self.ys, &mut self.fz[i * n..(i + 1) * n]);
            }
            stats.rhs_evals += STAGES as u64;
            if !all_finite(&self.fz) {
                return None;
            }
            // g = h (A x I) F - Z, the negative residual.
            for (i, a) in A.iter().enumerate() {
                let gi = &mut self.g[i * n..(i + 1) * n];
                combine(gi, None, h, a, &self.fz);
                for (g, z) in gi.iter_mut().zip(&self.z[i * n..(i + 1) * n]) {
                    *g -= z;
                }
            }
            self.matrix.solve(&mut self.g);
            let mut dn = 0.0f64;
            for (z, g) in self.z.iter_mut().zip(&self.g) {
                *z += g;
                dn = dn.max(g.abs());
            }
            let dn = dn / scale;
            if dn <= TOL || (dn >= dn_old && dn <= STALL_TOL) {
                return Some(it);
            }
            if dn >= dn_old || !dn.is_finite() {
                return None;
            }
            dn_old = dn;
        }
        None
    }
}

impl Stages for Gauss2 {
    const KIND: IntegratorKind = IntegratorKind::Symplectic;
    const NAME: &'static str = "gauss4";
    const ORDER: i32 = 4;
    type Control = FixedStep;

    fn new(n: usize, _o: &IntegratorOptions) -> Self {
        let v = |k: usize| vec![0.0; k * n];
        Self {
            n,
            z: v(STAGES),
            fz: v(STAGES),
            g: v(STAGES),
            ys: v(1),
            f0: v(1),
            y1: v(1),
            f1: v(1),
            comp: v(1),
            jac: Jacobian::new(n),
            matrix: NewtonMatrix::new(STAGES * n),
            continues: false,
            dense: Hermite::new(n),
        }
    }

    fn control(o: &IntegratorOptions) -> FixedStep {
        FixedStep::new(o)
    }

    fn first_stage(&mut self) -> FirstStage<'_> {
        FirstStage { f0: &mut self.f0, kept: Some(&self.dense.f1), scratch: [&mut self.ys, &mut self.y1] }
    }

    fn end(&self) -> &[f64] {
        &self.dense.y1
    }

    fn prepare(&mut self, fresh: bool) {
        self.continues = !fresh;
        if fresh {
            self.comp.fill(0.0);
        }
        self.jac.fresh = false;
    }

    fn attempt<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, w: &mut Work<'_>) -> Result<Attempt, IntegrateError> {
        let (n, t, h, y) = (self.n, s.t0, s.h, s.y0);
        if !self.jac.valid || self.jac.refresh {
            if !self.jac.evaluate(sys, t, y, &self.f0, [&mut self.ys, &mut self.f1], w.stats) {
                return Err(IntegrateError::NonFinite { t });
            }
            self.matrix.forget();
        }
        if !self.matrix.holds(h) && !self.factor(h, w.stats) {
            if self.jac.fresh {
                return Err(IntegrateError::SingularMatrix { t });
            }
            self.jac.refresh = true;
            return Ok(Attempt::Retry);
        }
        // Stage guess: the previous step's interpolant extrapolated, else Euler.
        for (i, c) in C.iter().enumerate() {
            let zi = &mut self.z[i * n..(i + 1) * n];
            if self.continues {
                self.dense.eval(w.last.theta(t + c * h), w.last.h(), zi);
                for (z, y) in zi.iter_mut().zip(y.iter()) {
                    *z -= y;
                }
            } else {
                combine(zi, None, c * h, &[1.0], &self.f0);
            }
        }
        match self.newton(sys, t, y, h, w.stats) {
            Some(iters) => {
                self.jac.refresh = iters > SLOW_ITER;
                Ok(Attempt::Accept(0.0))
            }
            None if self.jac.fresh => Err(IntegrateError::NewtonFailed { t, h }),
            None => {
                self.jac.refresh = true;
                Ok(Attempt::Retry)
            }
        }
    }

    fn accept<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, stats: &mut Stats) -> Result<(), IntegrateError> {
        // y1 = y0 + (h sum b_i F_i + comp) with compensated summation: the new
        // rounding error goes to ys, and into comp only on success.
        combine(&mut self.ys, Some(&self.comp), s.h, &B, &self.fz);
        for ((y1, e), y0) in self.y1.iter_mut().zip(self.ys.iter_mut()).zip(s.y0.iter()) {
            let inc = *e;
            *y1 = y0 + inc;
            *e = (y0 - *y1) + inc;
        }
        sys.rhs(s.t1, &self.y1, &mut self.f1);
        stats.rhs_evals += 1;
        if !(all_finite(&self.y1) && all_finite(&self.f1)) {
            return Err(IntegrateError::NonFinite { t: s.t0 });
        }
        self.comp.copy_from_slice(&self.ys);
        self.dense.store(s.y0, &self.f0, &self.y1, &self.f1);
        Ok(())
    }

    fn interpolate(&self, th: f64, h: f64, out: &mut [f64]) {
        self.dense.eval(th, h, out)
    }
}
