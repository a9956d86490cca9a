//! Central differences, the tests' independent check of analytic derivatives.

/// `(f(a + h e_k) - f(a - h e_k)) / (2 h)`: the central difference of `f` at `a`
/// along coordinate `k`, step `h` (error O(h^2)).
pub fn central<const N: usize>(f: impl Fn(&[f64]) -> [f64; N], a: &[f64], k: usize, h: f64) -> [f64; N] {
    let (mut ap, mut am) = (a.to_vec(), a.to_vec());
    ap[k] += h;
    am[k] -= h;
    let (fp, fm) = (f(&ap), f(&am));
    std::array::from_fn(|r| (fp[r] - fm[r]) / (2.0 * h))
}
