//! Cubic Hermite dense output of one step from the values and derivatives at both
//! ends (Hairer–Nørsett–Wanner I, II.6 (6.7)); its interpolation error is `O(h^4)`.

use super::common::DenseSpan;
use super::IntegrateError;

/// The end values of the last accepted step, `[t0, t1]`, and its interpolant.
#[derive(Clone, Debug)]
pub(crate) struct Hermite {
    /// The step `[t0, t1]`.
    pub(crate) span: DenseSpan,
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
        Self {
            span: DenseSpan::default(),
            y0: vec![0.0; n],
            f0: vec![0.0; n],
            y1: vec![0.0; n],
            f1: vec![0.0; n],
        }
    }

    /// Stores the step `[t0, t1]` with its end values and derivatives.
    pub(crate) fn store(
        &mut self,
        t0: f64,
        t1: f64,
        y0: &[f64],
        f0: &[f64],
        y1: &[f64],
        f1: &[f64],
    ) {
        self.span.store(t0, t1);
        self.y0.copy_from_slice(y0);
        self.f0.copy_from_slice(f0);
        self.y1.copy_from_slice(y1);
        self.f1.copy_from_slice(f1);
    }

    /// True if `(t, y)` is exactly the end of the stored step, so that the caller did
    /// not move the state since and `f1` is the derivative there.
    pub(crate) fn continues_at(&self, t: f64, y: &[f64]) -> bool {
        self.span.ends_at(t) && y == self.y1.as_slice()
    }

    /// Evaluates the cubic at `t`, extrapolating outside `[t0, t1]`. No checks.
    pub(crate) fn eval(&self, t: f64, out: &mut [f64]) {
        let h = self.span.t1 - self.span.t0;
        let th = (t - self.span.t0) / h;
        let th1 = th - 1.0;
        for (i, o) in out.iter_mut().enumerate() {
            let (y0, y1) = (self.y0[i], self.y1[i]);
            *o = (1.0 - th) * y0
                + th * y1
                + th * th1
                    * ((1.0 - 2.0 * th) * (y1 - y0) + th1 * h * self.f0[i] + th * h * self.f1[i]);
        }
    }

    /// Checked dense output at `t` in `[t0, t1]`.
    pub(crate) fn interpolate(&self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        self.span.check(t, out.len(), self.y0.len())?;
        self.eval(t, out);
        Ok(())
    }
}
