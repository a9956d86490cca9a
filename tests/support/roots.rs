//! Roots of a scalar function by a scan for sign changes and bisection: the
//! tests' own root finder, independent of the library's (which the frequency
//! tests check against it).

/// The first `count` roots of `f` above 0: scans `x = h, 2h, ...` for a sign
/// change over `[x, x + h]` and bisects each bracket down to adjacent floats (200
/// halvings are more than any bracket of f64 needs). Loops until `count` are
/// found: the caller's `f` must have them.
pub fn roots(count: usize, h: f64, f: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(count);
    let mut x = h;
    while out.len() < count {
        let (mut lo, mut hi) = (x, x + h);
        if f(lo).signum() != f(hi).signum() {
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if f(lo).signum() == f(mid).signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            out.push(0.5 * (lo + hi));
        }
        x += h;
    }
    out
}
