//! Cubic Hermite dense output of one step from the values and derivatives at both
//! ends (Hairer–Nørsett–Wanner I, II.6 (6.7)); its interpolation error is `O(h^4)`.
//! The step's span `[t0, t1]` is the step loop's ([`super::common::DenseSpan`]).

/// The end values of the last accepted step and its interpolant.
#[derive(Clone, Debug)]
pub(crate) struct Hermite {
    /// State at `t0`.
    pub(crate) y0: Vec<f64>,
    /// Derivative at `t0`.
    pub(crate) f0: Vec<f64>,
    /// State at `t1`.
    pub(crate) y1: Vec<f64>,
    /// Derivative at `t1`.
    pub(crate) f1: Vec<f64>,
}

impl Hermite {
    /// Buffers for a state of length `n`.
    pub(crate) fn new(n: usize) -> Self {
        Self { y0: vec![0.0; n], f0: vec![0.0; n], y1: vec![0.0; n], f1: vec![0.0; n] }
    }

    /// Stores the end values and derivatives of an accepted step.
    pub(crate) fn store(&mut self, y0: &[f64], f0: &[f64], y1: &[f64], f1: &[f64]) {
        self.y0.copy_from_slice(y0);
        self.f0.copy_from_slice(f0);
        self.y1.copy_from_slice(y1);
        self.f1.copy_from_slice(f1);
    }

    /// Evaluates the cubic at the fraction `th` of the step of length `h` (s),
    /// extrapolating outside `[0, 1]`. No checks.
    pub(crate) fn eval(&self, th: f64, h: f64, out: &mut [f64]) {
        let th1 = th - 1.0;
        for (i, o) in out.iter_mut().enumerate() {
            let (y0, y1) = (self.y0[i], self.y1[i]);
            *o = (1.0 - th) * y0
                + th * y1
                + th * th1
                    * ((1.0 - 2.0 * th) * (y1 - y0) + th1 * h * self.f0[i] + th * h * self.f1[i]);
        }
    }
}
