//! Adaptive explicit Dormand–Prince 5(4) with PI step-size control and 4th-order
//! dense output, after Hairer's DOPRI5 code (Hairer–Nørsett–Wanner I, II.4–II.6).

use super::common::{all_finite, dense_head, error_norm, FsalTableau};
use super::control::{PiController, StepSize};
use super::stepper::{integrator, Attempt, FirstStage, Stages, Trial, Work};
use super::{IntegrateError, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

/// Dormand & Prince (1980) tableau, as printed in Hairer–Nørsett–Wanner I, Table II.5.2
/// and used in DOPRI5; the last row is the 5th-order weight vector (FSAL).
const DOPRI5: FsalTableau = FsalTableau {
    c: &[1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
};

/// Number of stages (the 7th is `f(t + h, y1)`).
const STAGES: usize = DOPRI5.stages();

/// Error weights `b - b_hat` of the embedded 4th-order solution (DOPRI5's `E1..E7`).
const E: [f64; STAGES] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Dense-output weights of Shampine (1986), DOPRI5's `D1..D7` (Hairer–Nørsett–Wanner I,
/// II.6 (6.12)); they give the 5th coefficient of the 4th-order continuous extension.
const D: [f64; STAGES] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// `out = 0 + (h w_1) k_1 + (h w_3) k_3 + ... + (h w_7) k_7` for DOPRI5's weight
/// vectors with `w_2 = 0` (E and D): `common::combine` with `y0 = None`, the same sums in
/// the same order, in one pass over `out`.
fn weighted_sum(out: &mut [f64], h: f64, w: &[f64; STAGES], k: &[f64]) {
    debug_assert!(w[1] == 0.0);
    let n = out.len();
    let (k1, k3, k4, k5, k6, k7) = (&k[..n], &k[2 * n..3 * n], &k[3 * n..4 * n], &k[4 * n..5 * n], &k[5 * n..6 * n], &k[6 * n..7 * n]);
    let (c1, c3, c4, c5, c6, c7) = (h * w[0], h * w[2], h * w[3], h * w[4], h * w[5], h * w[6]);
    for i in 0..n {
        out[i] = 0.0 + c1 * k1[i] + c3 * k3[i] + c4 * k4[i] + c5 * k5[i] + c6 * k6[i] + c7 * k7[i];
    }
}

/// Order of the propagated solution, for the initial step.
const ORDER: i32 = 5;
/// PI gain (Hairer–Nørsett–Wanner I, II.4: beta = 0.04 for DOPRI5).
const BETA: f64 = 0.04;
/// Largest step growth of one step.
const FAC_MAX: f64 = 10.0;

integrator! {
    /// Adaptive Dormand–Prince 5(4) integrator (local extrapolation, FSAL: 6 evaluations
    /// per accepted step), with error norm RMS of `err_i / (atol + rtol max(|y0_i|, |y1_i|))`,
    /// step at most `options.dt`, automatic initial step, and the 4th-order continuous
    /// extension of DOPRI5 as dense output.
    pub struct Rk45(Dopri5);
    /// Allocates the workspace for systems of dimension `dim`.
    fn new;
}

/// The stages of [`Rk45`]: the Dormand–Prince derivatives, trial state, error
/// estimate and dense-output coefficients.
#[derive(Clone, Debug)]
struct Dopri5 {
    n: usize,
    /// Stage derivatives, `STAGES * n`; the first holds `f(t1, y1)` between steps.
    k: Vec<f64>,
    /// Stage state scratch, `n`.
    ys: Vec<f64>,
    /// Trial state, and the last accepted state between steps, `n`.
    y1: Vec<f64>,
    /// Error estimate scratch, `n`.
    err: Vec<f64>,
    /// Dense-output coefficients `rcont1..rcont5` of DOPRI5, `5 n`.
    rcont: Vec<f64>,
}

impl Dopri5 {
    /// Stores DOPRI5's dense-output coefficients of the accepted step `h` from `y0`.
    fn store_dense(&mut self, h: f64, y0: &[f64]) {
        let n = self.n;
        let (r, r5) = self.rcont.split_at_mut(4 * n);
        weighted_sum(r5, h, &D, &self.k);
        dense_head(r, h, y0, &self.y1, &self.k[..n], &self.k[(STAGES - 1) * n..]);
    }

    /// The six stages after the first of one Dormand-Prince step of size `h` from
    /// `(t, y0)`, `k[..n] = f(t, y0)` on entry: as [`FsalTableau::run`] with
    /// [`DOPRI5`] (the same sums in the same order, so the same bits), written out
    /// stage by stage so that each element of each stage is one pass over the
    /// earlier derivatives. Leaves `y1` and `k[6n..] = f(t + h, y1)`.
    fn run_stages<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, y0: &[f64]) -> u64 {
        let n = self.n;
        let a = DOPRI5.a;
        let c = DOPRI5.c;
        let (k1, rest) = self.k.split_at_mut(n);
        let (k2, rest) = rest.split_at_mut(n);
        let (k3, rest) = rest.split_at_mut(n);
        let (k4, rest) = rest.split_at_mut(n);
        let (k5, rest) = rest.split_at_mut(n);
        let (k6, k7) = rest.split_at_mut(n);
        let (ys, y1) = (&mut self.ys[..n], &mut self.y1[..n]);
        let y0 = &y0[..n];
        let w = |row: &[f64], j: usize| h * row[j];
        let c2 = w(a[0], 0);
        for i in 0..n {
            ys[i] = y0[i] + c2 * k1[i];
        }
        sys.rhs(t + c[0] * h, ys, k2);
        let (c31, c32) = (w(a[1], 0), w(a[1], 1));
        for i in 0..n {
            ys[i] = y0[i] + c31 * k1[i] + c32 * k2[i];
        }
        sys.rhs(t + c[1] * h, ys, k3);
        let (c41, c42, c43) = (w(a[2], 0), w(a[2], 1), w(a[2], 2));
        for i in 0..n {
            ys[i] = y0[i] + c41 * k1[i] + c42 * k2[i] + c43 * k3[i];
        }
        sys.rhs(t + c[2] * h, ys, k4);
        let (c51, c52, c53, c54) = (w(a[3], 0), w(a[3], 1), w(a[3], 2), w(a[3], 3));
        for i in 0..n {
            ys[i] = y0[i] + c51 * k1[i] + c52 * k2[i] + c53 * k3[i] + c54 * k4[i];
        }
        sys.rhs(t + c[3] * h, ys, k5);
        let (c61, c62, c63, c64, c65) = (w(a[4], 0), w(a[4], 1), w(a[4], 2), w(a[4], 3), w(a[4], 4));
        for i in 0..n {
            ys[i] = y0[i] + c61 * k1[i] + c62 * k2[i] + c63 * k3[i] + c64 * k4[i] + c65 * k5[i];
        }
        sys.rhs(t + c[4] * h, ys, k6);
        // The 5th-order solution (b_2 = 0), then the FSAL stage at it.
        let (b1, b3, b4, b5, b6) = (w(a[5], 0), w(a[5], 2), w(a[5], 3), w(a[5], 4), w(a[5], 5));
        for i in 0..n {
            y1[i] = y0[i] + b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i];
        }
        sys.rhs_at_end(t + c[5] * h, y1, k7);
        6
    }
}

impl Stages for Dopri5 {
    const KIND: IntegratorKind = IntegratorKind::Rk45;
    const NAME: &'static str = "rk45";
    const ORDER: i32 = ORDER;
    type Control = StepSize;

    fn new(n: usize, _o: &IntegratorOptions) -> Self {
        let v = |k: usize| vec![0.0; k * n];
        Self { n, k: v(STAGES), ys: v(1), y1: v(1), err: v(1), rcont: v(5) }
    }

    fn control(o: &IntegratorOptions) -> StepSize {
        StepSize::new(o, PiController::new(ORDER as f64, BETA, FAC_MAX))
    }

    #[inline]
    fn first_stage(&mut self) -> FirstStage<'_> {
        FirstStage { f0: &mut self.k[..self.n], kept: None, scratch: [&mut self.ys, &mut self.err] }
    }

    #[inline]
    fn end(&self) -> &[f64] {
        &self.y1
    }

    #[inline]
    fn attempt<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, w: &mut Work<'_>) -> Result<Attempt, IntegrateError> {
        w.stats.rhs_evals += self.run_stages(sys, s.t0, s.h, s.y0);
        weighted_sum(&mut self.err, s.h, &E, &self.k);
        let err = error_norm(&self.err, s.y0, &self.y1, w.opts);
        Ok(Attempt::judge(err, || all_finite(&self.y1) && all_finite(&self.k[(STAGES - 1) * self.n..])))
    }

    #[inline]
    fn accept<S: OdeSystem + ?Sized>(&mut self, _sys: &mut S, s: &Trial<'_>, _stats: &mut Stats) -> Result<(), IntegrateError> {
        self.store_dense(s.h, s.y0);
        // f(t1, y1) is the next step's first stage (FSAL).
        self.k.copy_within((STAGES - 1) * self.n.., 0);
        Ok(())
    }

    fn interpolate(&self, th: f64, _h: f64, out: &mut [f64]) {
        let n = self.n;
        let r = &self.rcont;
        let th1 = 1.0 - th;
        for (i, o) in out.iter_mut().enumerate() {
            *o = r[i]
                + th * (r[n + i] + th1 * (r[2 * n + i] + th * (r[3 * n + i] + th1 * r[4 * n + i])));
        }
    }

    fn first_stage_store(&mut self) -> Option<&mut [f64]> {
        Some(&mut self.k[..self.n])
    }
}

#[cfg(test)]
mod tests {
    use super::super::common::combine;
    use super::*;

    /// A nonlinear test system: a pendulum chain with a cubic spring per component.
    struct Chain;
    impl OdeSystem for Chain {
        fn dim(&self) -> usize {
            7
        }
        fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) {
            for i in 0..y.len() {
                let next = y[(i + 1) % y.len()];
                dydt[i] = next.sin() - 0.3 * y[i] * y[i] * y[i] + (i as f64) * t.cos();
            }
        }
    }

    /// The stages written out, and the E and D sums, are the generic tableau's and
    /// `combine`'s to the bit (same sums, same order).
    #[test]
    fn written_out_stages_equal_the_tableau_to_the_bit() {
        let n = 7;
        let opts = IntegratorOptions::default();
        let mut rk = <Dopri5 as Stages>::new(n, &opts);
        let y0: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.8).collect();
        for &(t, h) in &[(0.0, 1e-3), (1.7, 0.25), (-3.0, 2.0)] {
            let mut sys = Chain;
            sys.rhs(t, &y0, &mut rk.k[..n]);
            let mut k = rk.k.clone();
            let (mut ys, mut y1) = (vec![0.0; n], vec![0.0; n]);
            let evals = DOPRI5.run(&mut sys, t, h, &y0, &mut k, &mut ys, &mut y1);
            assert_eq!(rk.run_stages(&mut sys, t, h, &y0), evals);
            assert_eq!(rk.k, k, "stage derivatives");
            assert_eq!(rk.y1, y1, "5th-order solution");
            for w in [&E, &D] {
                let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
                weighted_sum(&mut a, h, w, &rk.k);
                combine(&mut b, None, h, w, &rk.k);
                assert_eq!(a, b);
            }
        }
    }
}
