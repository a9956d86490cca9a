//! Linear algebra of the implicit integrators on preallocated row-major buffers:
//! a finite-difference Jacobian kept across steps ([`Jacobian`]), an in-place LU
//! factorisation with partial pivoting, and the iteration matrix of simplified
//! Newton kept with the step size it was factored for ([`NewtonMatrix`]). Nothing
//! here allocates.

use super::common::all_finite;
use super::{OdeSystem, Stats};

/// Forward-difference Jacobian `jac[r * n + c] = d f_r / d y_c` at `(t, y)`, one column
/// per evaluation, with the increment `sqrt(eps * max(1e-5, |y_c|))` of Hairer's
/// RADAU5/SDIRK4 codes. `f0 = f(t, y)`; `yp` and `fp` are scratch of length `n`.
/// Returns false if a perturbed derivative is non-finite.
pub(crate) fn fd_jacobian<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    jac: &mut [f64],
    yp: &mut [f64],
    fp: &mut [f64],
) -> bool {
    let n = y.len();
    yp.copy_from_slice(y);
    for c in 0..n {
        let yc = y[c];
        let delta = (f64::EPSILON * yc.abs().max(1e-5)).sqrt();
        yp[c] = yc + delta;
        // The increment actually represented, to cancel the rounding of yc + delta.
        let delta = yp[c] - yc;
        sys.rhs(t, yp, fp);
        yp[c] = yc;
        let inv = 1.0 / delta;
        for r in 0..n {
            let d = (fp[r] - f0[r]) * inv;
            if !d.is_finite() {
                return false;
            }
            jac[r * n + c] = d;
        }
    }
    true
}

/// LU factorisation `P A = L U` in place on the row-major `n x n` buffer `a`
/// (Golub–Van Loan, algorithm 3.4.1): `L` (unit diagonal) below, `U` on and above the
/// diagonal, row `k` swapped with row `piv[k]` at elimination step `k`. Returns false
/// if a pivot is zero or non-finite.
pub(crate) fn lu_factor(a: &mut [f64], n: usize, piv: &mut [usize]) -> bool {
    for k in 0..n {
        let mut p = k;
        let mut max = a[k * n + k].abs();
        for r in k + 1..n {
            let v = a[r * n + k].abs();
            if v > max {
                max = v;
                p = r;
            }
        }
        if !(max > 0.0 && max.is_finite()) {
            return false;
        }
        piv[k] = p;
        if p != k {
            for c in 0..n {
                a.swap(k * n + c, p * n + c);
            }
        }
        let inv = 1.0 / a[k * n + k];
        for r in k + 1..n {
            let l = a[r * n + k] * inv;
            a[r * n + k] = l;
            if l != 0.0 {
                for c in k + 1..n {
                    a[r * n + c] -= l * a[k * n + c];
                }
            }
        }
    }
    true
}

/// Solves `A x = b` in place (`x` holds `b` on entry) with the factors of [`lu_factor`].
pub(crate) fn lu_solve(lu: &[f64], n: usize, piv: &[usize], x: &mut [f64]) {
    for (k, &p) in piv.iter().enumerate().take(n) {
        x.swap(k, p);
    }
    for r in 1..n {
        let s: f64 = (0..r).map(|c| lu[r * n + c] * x[c]).sum();
        x[r] -= s;
    }
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| lu[r * n + c] * x[c]).sum();
        x[r] = (x[r] - s) / lu[r * n + r];
    }
}

/// The LU factors of a simplified-Newton iteration matrix (`I - h gamma J` of
/// SDIRK4, `I - h A x J` of Gauss–Legendre; `m x m` row-major) and the step size
/// they were made for: kept while neither `h` nor the Jacobian changes.
#[derive(Clone, Debug)]
pub(crate) struct NewtonMatrix {
    /// The matrix as the method assembles it, then its LU factors, `m x m`.
    pub(crate) lu: Vec<f64>,
    /// Row pivots, `m`.
    piv: Vec<usize>,
    /// Step size the factors are for, s (NaN: none).
    h: f64,
}

impl NewtonMatrix {
    /// Buffers for an `m x m` matrix, no factors yet.
    pub(crate) fn new(m: usize) -> Self {
        Self { lu: vec![0.0; m * m], piv: vec![0; m], h: f64::NAN }
    }

    /// True if the factors are those for the step `h`.
    #[inline]
    pub(crate) fn holds(&self, h: f64) -> bool {
        h == self.h
    }

    /// Forgets the factors (the Jacobian changed).
    pub(crate) fn forget(&mut self) {
        self.h = f64::NAN;
    }

    /// Factors the matrix just assembled in `lu` for the step `h`, counting the
    /// factorisation in `stats`. False if it is singular (then no factors are kept).
    pub(crate) fn factor(&mut self, h: f64, stats: &mut Stats) -> bool {
        stats.factorizations += 1;
        let ok = lu_factor(&mut self.lu, self.piv.len(), &mut self.piv);
        self.h = if ok { h } else { f64::NAN };
        ok
    }

    /// Solves `A x = b` in place with the factors (`x` holds `b` on entry).
    #[inline]
    pub(crate) fn solve(&self, x: &mut [f64]) {
        lu_solve(&self.lu, self.piv.len(), &self.piv, x)
    }
}

/// A forward-difference Jacobian `d f / d y` kept across steps while Newton
/// converges fast, and the flags of when to evaluate it again.
#[derive(Clone, Debug)]
pub(crate) struct Jacobian {
    /// The Jacobian at the point it was last evaluated, row-major `n x n`.
    pub(crate) m: Vec<f64>,
    /// `m` holds a Jacobian (possibly from an earlier point).
    pub(crate) valid: bool,
    /// `m` was evaluated during the current step.
    pub(crate) fresh: bool,
    /// Evaluate it again before the next attempt.
    pub(crate) refresh: bool,
}

impl Jacobian {
    /// Room for an `n x n` Jacobian, none yet.
    pub(crate) fn new(n: usize) -> Self {
        Self { m: vec![0.0; n * n], valid: false, fresh: false, refresh: false }
    }

    /// Evaluates it at `(t, y)` by [`fd_jacobian`] (`f0 = f(t, y)`, `n` evaluations,
    /// counted in `stats` with the Jacobian; `scratch` two vectors of length `n`).
    /// False, leaving it invalid, if `f0` or a perturbed derivative is non-finite.
    pub(crate) fn evaluate<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        y: &[f64],
        f0: &[f64],
        scratch: [&mut [f64]; 2],
        stats: &mut Stats,
    ) -> bool {
        stats.jacobians += 1;
        stats.rhs_evals += y.len() as u64;
        let [yp, fp] = scratch;
        self.valid = all_finite(f0) && fd_jacobian(sys, t, y, f0, &mut self.m, yp, fp);
        if self.valid {
            self.fresh = true;
            self.refresh = false;
        }
        self.valid
    }
}
