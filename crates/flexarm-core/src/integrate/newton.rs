//! Linear algebra of the implicit integrators on preallocated row-major buffers:
//! a finite-difference Jacobian and an in-place LU factorisation with partial
//! pivoting. Nothing here allocates.

use super::OdeSystem;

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
