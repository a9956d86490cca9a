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

use super::common::{advance, all_finite, check_new, clip_step, combine, StepBook, FIXED_SLACK};
use super::hermite::Hermite;
use super::newton::{fd_jacobian, lu_factor, lu_solve};
use super::{IntegrateError, Integrator, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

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

/// Fixed-step 2-stage Gauss–Legendre method (see the module documentation): step
/// `options.dt`, the step that reaches `t_end` shortened to land on it exactly.
/// Symplectic for Hamiltonian systems with `y = [q; p]` (any even `dim`); usable on
/// any system. Work per step: 2 evaluations per Newton iteration (typically 3–8),
/// one for the end derivative; a Jacobian (`dim` evaluations) and an LU of
/// `2 dim x 2 dim` only when the iteration slows down or the step size changes.
#[derive(Clone, Debug)]
pub struct GaussLegendre4 {
    dt: f64,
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
    /// Jacobian at the point it was last evaluated, row-major `n x n`.
    jac: Vec<f64>,
    /// LU factors of `I - h_lu A x J`, row-major `2n x 2n`.
    lu: Vec<f64>,
    /// Row pivots of `lu`, `2 n`.
    piv: Vec<usize>,
    /// Step size `lu` was factored for (NaN: none).
    h_lu: f64,
    /// `jac` holds a Jacobian (possibly from an earlier point).
    jac_valid: bool,
    /// Recompute `jac` before the next attempt.
    jac_refresh: bool,
    dense: Hermite,
    /// Argument checks, FSAL reuse of `dense.f1`, counters.
    book: StepBook,
}

impl GaussLegendre4 {
    /// Stable name of the method.
    pub const NAME: &'static str = "gauss4";

    /// Allocates the workspace (a `dim x dim` and a `2 dim x 2 dim` matrix and a few
    /// vectors) for systems of dimension `dim`; only `options.dt` is used.
    pub fn new(dim: usize, options: &IntegratorOptions) -> Result<Self, IntegrateError> {
        check_new(dim, options)?;
        let v = |k: usize| vec![0.0; k * dim];
        Ok(Self {
            dt: options.dt,
            n: dim,
            z: v(STAGES),
            fz: v(STAGES),
            g: v(STAGES),
            ys: v(1),
            f0: v(1),
            y1: v(1),
            f1: v(1),
            comp: v(1),
            jac: v(dim),
            lu: v(4 * dim),
            piv: vec![0; STAGES * dim],
            h_lu: f64::NAN,
            jac_valid: false,
            jac_refresh: false,
            dense: Hermite::new(dim),
            book: StepBook::new(dim),
        })
    }

    /// Factors `I - h A x J` into `lu`. False if singular.
    fn factor(&mut self, h: f64) -> bool {
        let n = self.n;
        let m = STAGES * n;
        for i in 0..STAGES {
            for r in 0..n {
                let row = &mut self.lu[(i * n + r) * m..(i * n + r + 1) * m];
                for j in 0..STAGES {
                    let ha = h * A[i][j];
                    for (l, jv) in row[j * n..(j + 1) * n]
                        .iter_mut()
                        .zip(&self.jac[r * n..(r + 1) * n])
                    {
                        *l = -ha * jv;
                    }
                }
                row[i * n + r] += 1.0;
            }
        }
        self.book.stats.factorizations += 1;
        let ok = lu_factor(&mut self.lu, m, &mut self.piv);
        self.h_lu = if ok { h } else { f64::NAN };
        ok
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
            self.book.stats.rhs_evals += STAGES as u64;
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
            lu_solve(&self.lu, STAGES * n, &self.piv, &mut self.g);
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

impl Integrator for GaussLegendre4 {
    fn kind(&self) -> IntegratorKind {
        IntegratorKind::Symplectic
    }

    fn dim(&self) -> usize {
        self.n
    }

    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: &mut f64,
        y: &mut [f64],
        t_end: f64,
    ) -> Result<(), IntegrateError> {
        let n = self.n;
        let ends_here = self.dense.continues_at(*t, y);
        let continues = !self.book.begin(sys, *t, y, t_end, ends_here, Some(&self.dense.f1), &mut self.f0)?;
        if !continues {
            self.comp.fill(0.0);
        }
        let (h, lands) = clip_step(*t, t_end, self.dt, FIXED_SLACK);
        let mut jac_fresh = false;
        loop {
            if !self.jac_valid || self.jac_refresh {
                self.book.stats.jacobians += 1;
                self.book.stats.rhs_evals += n as u64;
                self.jac_valid = fd_jacobian(
                    sys,
                    *t,
                    y,
                    &self.f0,
                    &mut self.jac,
                    &mut self.ys,
                    &mut self.f1,
                );
                if !self.jac_valid {
                    return Err(IntegrateError::NonFinite { t: *t });
                }
                self.jac_refresh = false;
                self.h_lu = f64::NAN;
                jac_fresh = true;
            }
            if h != self.h_lu && !self.factor(h) {
                if jac_fresh {
                    return Err(IntegrateError::SingularMatrix { t: *t });
                }
                self.jac_refresh = true;
                self.book.stats.rejected += 1;
                continue;
            }
            // Stage guess: the previous step's interpolant extrapolated, else Euler.
            for (i, c) in C.iter().enumerate() {
                let zi = &mut self.z[i * n..(i + 1) * n];
                if continues {
                    self.dense.eval(*t + c * h, zi);
                    for (z, y) in zi.iter_mut().zip(y.iter()) {
                        *z -= y;
                    }
                } else {
                    combine(zi, None, c * h, &[1.0], &self.f0);
                }
            }
            match self.newton(sys, *t, y, h) {
                Some(iters) => {
                    self.jac_refresh = iters > SLOW_ITER;
                    break;
                }
                None if jac_fresh => return Err(IntegrateError::NewtonFailed { t: *t, h }),
                None => {
                    self.jac_refresh = true;
                    self.book.stats.rejected += 1;
                }
            }
        }
        // y1 = y0 + (h sum b_i F_i + comp) with compensated summation: the new
        // rounding error goes to ys, and into comp only on success.
        combine(&mut self.ys, Some(&self.comp), h, &B, &self.fz);
        for ((y1, s), y0) in self.y1.iter_mut().zip(self.ys.iter_mut()).zip(y.iter()) {
            let inc = *s;
            *y1 = y0 + inc;
            *s = (y0 - *y1) + inc;
        }
        let t1 = advance(*t, h, t_end, lands);
        sys.rhs(t1, &self.y1, &mut self.f1);
        self.book.stats.rhs_evals += 1;
        if !(all_finite(&self.y1) && all_finite(&self.f1)) {
            return Err(IntegrateError::NonFinite { t: *t });
        }
        self.comp.copy_from_slice(&self.ys);
        self.dense.store(*t, t1, y, &self.f0, &self.y1, &self.f1);
        *t = t1;
        y.copy_from_slice(&self.y1);
        self.book.accepted();
        Ok(())
    }

    fn try_interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        self.dense.interpolate(t, out)
    }

    fn reset(&mut self) {
        self.book.reset();
    }

    fn stats(&self) -> Stats {
        self.book.stats
    }

    fn t_prev(&self) -> f64 {
        self.dense.span.t0
    }
}
