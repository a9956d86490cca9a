//! Small dense linear algebra on caller-owned, row-major buffers: no allocation.
//!
//! The inertia matrix has at most 2 + [`crate::beam::MAX_MODES`] rows, so a plain
//! Cholesky factorisation in place beats any general-purpose routine here.

/// Cholesky factorisation `A = L L^T` in place on the row-major `d x d` buffer `a`
/// (only the lower triangle is read and written). Returns false if `A` is not
/// positive definite (a pivot <= 0 or non-finite).
pub fn cholesky_in_place(a: &mut [f64], d: usize) -> bool {
    debug_assert!(a.len() >= d * d);
    for j in 0..d {
        let mut s = a[j * d + j];
        for k in 0..j {
            s -= a[j * d + k] * a[j * d + k];
        }
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        let ljj = s.sqrt();
        a[j * d + j] = ljj;
        let inv = 1.0 / ljj;
        for i in j + 1..d {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= a[i * d + k] * a[j * d + k];
            }
            a[i * d + j] = s * inv;
        }
    }
    true
}

/// Solves `L L^T x = b` in place (`x` holds `b` on entry) with the factor from
/// [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &[f64], d: usize, x: &mut [f64]) {
    // Forward: L y = b.
    for i in 0..d {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i * d + k] * x[k];
        }
        x[i] = s / l[i * d + i];
    }
    // Backward: L^T x = y.
    for i in (0..d).rev() {
        let mut s = x[i];
        for k in i + 1..d {
            s -= l[k * d + i] * x[k];
        }
        x[i] = s / l[i * d + i];
    }
}

/// `y = A x` for a row-major `rows x cols` matrix.
#[inline]
pub fn mat_vec(a: &[f64], rows: usize, cols: usize, x: &[f64], y: &mut [f64]) {
    for i in 0..rows {
        y[i] = a[i * cols..(i + 1) * cols].iter().zip(x).map(|(aij, xj)| aij * xj).sum();
    }
}

/// Dot product of two equal-length slices.
#[inline]
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// Compensated dot product `sum x_i y_i` of the pairs (Ogita, Rump and Oishi's
/// Dot2: error-free products with `mul_add` and error-free sums): as accurate as
/// if computed in twice the working precision, then rounded. For the few
/// constants whose terms nearly cancel; not for the hot path.
pub fn dot2(pairs: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    let (mut s, mut c) = (0.0f64, 0.0f64);
    for (x, y) in pairs {
        let p = x * y;
        let ep = x.mul_add(y, -p);
        let t = s + p;
        let z = t - s;
        let es = (s - (t - z)) + (p - z);
        s = t;
        c += es + ep;
    }
    s + c
}
