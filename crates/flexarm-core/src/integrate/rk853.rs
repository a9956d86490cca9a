//! Adaptive explicit Dormand–Prince 8(5,3) with 7th-order dense output, after
//! Hairer's DOP853 code (Hairer–Nørsett–Wanner I, II.5 and II.10, the method of
//! Dormand & Prince 1980 as modified by Hairer: a 5th- and a 3rd-order error
//! estimate combined into one of order 8).
//!
//! One step: stages 1..12 (the 12th at `t + h`, not at the solution), the 8th-order
//! solution `y1 = y0 + h sum b_i k_i`, and the error norm
//! `|h| E5 / sqrt(dim (E5 + 0.01 E3))` with `E5`, `E3` the squared scaled norms of
//! the 5th- and 3rd-order differences (DOP853's formula: it behaves like `h^8` for
//! small steps and like the 5th-order estimate for large ones). An accepted step
//! evaluates `k13 = f(t + h, y1)` (first same as last: the next step's first stage)
//! and three more stages for the continuous extension of order 7 (`CONTD8` of
//! DOP853). So: 11 evaluations per rejected attempt, 15 per accepted step.
//!
//! Step-size control as DOP853's defaults: `h_new = h * clamp(0.9 err^(-1/8), 0.333,
//! 6)`, no growth right after a rejection, PI gain beta = 0; the automatic initial
//! step of HNW I, II.4 for order 8. The stiffness detection of DOP853 is left out
//! (use `implicit` for stiff arms, docs/integrators.md).
//!
//! Coefficients: the DOP853 tableau as published with Hairer's code (`dop853.f`,
//! 1989 version; the same values in Hairer–Nørsett–Wanner's tables and in
//! Numerical Recipes, 3rd ed., §17.2), to 30 significant digits.

use super::common::{all_finite, dense_head};
use super::control::{PiController, StepSize};
use super::stepper::{integrator, Attempt, FirstStage, Stages, Trial, Work};
use super::{IntegrateError, IntegratorKind, IntegratorOptions, OdeSystem, Stats};

/// Number of derivative vectors: 12 stages, `f(t + h, y1)` and 3 dense-output stages.
const K: usize = 16;

/// Nodes `c_1..c_16` (index 0 is stage 1; `c_13 = 1` is the FSAL stage).
const C: [f64; K] = [
    0.0,
    0.526001519587677318785587544488e-01,
    0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510e+00,
    0.281649658092772603273242802490e+00,
    0.333333333333333333333333333333e+00,
    0.25e+00,
    0.307692307692307692307692307692e+00,
    0.651282051282051282051282051282e+00,
    0.6e+00,
    0.857142857142857142857142857142e+00,
    1.0,
    1.0,
    0.1e+00,
    0.2e+00,
    0.777777777777777777777777777778e+00,
];

/// 8th-order weights `b_1..b_12` (`b_2..b_5 = 0`).
const B: [f64; 12] = [
    5.42937341165687622380535766363e-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.45031289275240888144113950566e0,
    1.89151789931450038304281599044e0,
    -5.8012039600105847814672114227e0,
    3.1116436695781989440891606237e-1,
    -1.52160949662516078556178806805e-1,
    2.01365400804030348374776537501e-1,
    4.47106157277725905176885569043e-2,
];

/// The 3rd-order comparison weights `bhh_1, bhh_2, bhh_3`, on stages 1, 9 and 12.
const BHH: [f64; 3] = [
    0.244094488188976377952755905512e+00,
    0.733846688281611857341361741547e+00,
    0.220588235294117647058823529412e-01,
];

/// Weights of the 5th-order error estimate `er_1..er_12` (`er_2..er_5 = 0`).
const ER: [f64; 12] = [
    0.1312004499419488073250102996e-01,
    0.0,
    0.0,
    0.0,
    0.0,
    -0.1225156446376204440720569753e+01,
    -0.4957589496572501915214079952e+00,
    0.1664377182454986536961530415e+01,
    -0.3503288487499736816886487290e+00,
    0.3341791187130174790297318841e+00,
    0.8192320648511571246570742613e-01,
    -0.2235530786388629525884427845e-01,
];

/// The Runge–Kutta matrix: row `i` (stage `i + 1`) holds `a_{i+1, 1..i}`; rows 1..11
/// are stages 2..12, row 12 is unused (stage 13 is `f(t + h, y1)`), rows 13..15 are
/// the dense-output stages 14..16.
const A: [[f64; K]; K] = {
    let mut a = [[0.0; K]; K];
    a[1][0] = 5.26001519587677318785587544488e-2;
    a[2][0] = 1.97250569845378994544595329183e-2;
    a[2][1] = 5.91751709536136983633785987549e-2;
    a[3][0] = 2.95875854768068491816892993775e-2;
    a[3][2] = 8.87627564304205475450678981324e-2;
    a[4][0] = 2.41365134159266685502369798665e-1;
    a[4][2] = -8.84549479328286085344864962717e-1;
    a[4][3] = 9.24834003261792003115737966543e-1;
    a[5][0] = 3.7037037037037037037037037037e-2;
    a[5][3] = 1.70828608729473871279604482173e-1;
    a[5][4] = 1.25467687566822425016691814123e-1;
    a[6][0] = 3.7109375e-2;
    a[6][3] = 1.70252211019544039314978060272e-1;
    a[6][4] = 6.02165389804559606850219397283e-2;
    a[6][5] = -1.7578125e-2;
    a[7][0] = 3.70920001185047927108779319836e-2;
    a[7][3] = 1.70383925712239993810214054705e-1;
    a[7][4] = 1.07262030446373284651809199168e-1;
    a[7][5] = -1.53194377486244017527936158236e-2;
    a[7][6] = 8.27378916381402288758473766002e-3;
    a[8][0] = 6.24110958716075717114429577812e-1;
    a[8][3] = -3.36089262944694129406857109825e0;
    a[8][4] = -8.68219346841726006818189891453e-1;
    a[8][5] = 2.75920996994467083049415600797e1;
    a[8][6] = 2.01540675504778934086186788979e1;
    a[8][7] = -4.34898841810699588477366255144e1;
    a[9][0] = 4.77662536438264365890433908527e-1;
    a[9][3] = -2.48811461997166764192642586468e0;
    a[9][4] = -5.90290826836842996371446475743e-1;
    a[9][5] = 2.12300514481811942347288949897e1;
    a[9][6] = 1.52792336328824235832596922938e1;
    a[9][7] = -3.32882109689848629194453265587e1;
    a[9][8] = -2.03312017085086261358222928593e-2;
    a[10][0] = -9.3714243008598732571704021658e-1;
    a[10][3] = 5.18637242884406370830023853209e0;
    a[10][4] = 1.09143734899672957818500254654e0;
    a[10][5] = -8.14978701074692612513997267357e0;
    a[10][6] = -1.85200656599969598641566180701e1;
    a[10][7] = 2.27394870993505042818970056734e1;
    a[10][8] = 2.49360555267965238987089396762e0;
    a[10][9] = -3.0467644718982195003823669022e0;
    a[11][0] = 2.27331014751653820792359768449e0;
    a[11][3] = -1.05344954667372501984066689879e1;
    a[11][4] = -2.00087205822486249909675718444e0;
    a[11][5] = -1.79589318631187989172765950534e1;
    a[11][6] = 2.79488845294199600508499808837e1;
    a[11][7] = -2.85899827713502369474065508674e0;
    a[11][8] = -8.87285693353062954433549289258e0;
    a[11][9] = 1.23605671757943030647266201528e1;
    a[11][10] = 6.43392746015763530355970484046e-1;
    // Dense-output stages 14..16 (k13 = f(t + h, y1) is column 12).
    a[13][0] = 5.61675022830479523392909219681e-2;
    a[13][6] = 2.53500210216624811088794765333e-1;
    a[13][7] = -2.46239037470802489917441475441e-1;
    a[13][8] = -1.24191423263816360469010140626e-1;
    a[13][9] = 1.5329179827876569731206322685e-1;
    a[13][10] = 8.20105229563468988491666602057e-3;
    a[13][11] = 7.56789766054569976138603589584e-3;
    a[13][12] = -8.298e-3;
    a[14][0] = 3.18346481635021405060768473261e-2;
    a[14][5] = 2.83009096723667755288322961402e-2;
    a[14][6] = 5.35419883074385676223797384372e-2;
    a[14][7] = -5.49237485713909884646569340306e-2;
    a[14][10] = -1.08347328697249322858509316994e-4;
    a[14][11] = 3.82571090835658412954920192323e-4;
    a[14][12] = -3.40465008687404560802977114492e-4;
    a[14][13] = 1.41312443674632500278074618366e-1;
    a[15][0] = -4.28896301583791923408573538692e-1;
    a[15][5] = -4.69762141536116384314449447206e0;
    a[15][6] = 7.68342119606259904184240953878e0;
    a[15][7] = 4.06898981839711007970213554331e0;
    a[15][8] = 3.56727187455281109270669543021e-1;
    a[15][12] = -1.39902416515901462129418009734e-3;
    a[15][13] = 2.9475147891527723389556272149e0;
    a[15][14] = -9.15095847217987001081870187138e0;
    a
};

/// Dense-output weights `d_{4..7, j}` on the 16 derivative vectors (DOP853's
/// `D41..D716`; columns 2..5 are zero): the 5th to 8th coefficients of the
/// continuous extension.
const D: [[f64; K]; 4] = [
    [
        -0.84289382761090128651353491142e+01, 0.0, 0.0, 0.0, 0.0,
        0.56671495351937776962531783590e+00, -0.30689499459498916912797304727e+01,
        0.23846676565120698287728149680e+01, 0.21170345824450282767155149946e+01,
        -0.87139158377797299206789907490e+00, 0.22404374302607882758541771650e+01,
        0.63157877876946881815570249290e+00, -0.88990336451333310820698117400e-01,
        0.18148505520854727256656404962e+02, -0.91946323924783554000451984436e+01,
        -0.44360363875948939664310572000e+01,
    ],
    [
        0.10427508642579134603413151009e+02, 0.0, 0.0, 0.0, 0.0,
        0.24228349177525818288430175319e+03, 0.16520045171727028198505394887e+03,
        -0.37454675472269020279518312152e+03, -0.22113666853125306036270938578e+02,
        0.77334326684722638389603898808e+01, -0.30674084731089398182061213626e+02,
        -0.93321305264302278729567221706e+01, 0.15697238121770843886131091075e+02,
        -0.31139403219565177677282850411e+02, -0.93529243588444783865713862664e+01,
        0.35816841486394083752465898540e+02,
    ],
    [
        0.19985053242002433820987653617e+02, 0.0, 0.0, 0.0, 0.0,
        -0.38703730874935176555105901742e+03, -0.18917813819516756882830838328e+03,
        0.52780815920542364900561016686e+03, -0.11573902539959630126141871134e+02,
        0.68812326946963000169666922661e+01, -0.10006050966910838403183860980e+01,
        0.77771377980534432092869265740e+00, -0.27782057523535084065932004339e+01,
        -0.60196695231264120758267380846e+02, 0.84320405506677161018159903784e+02,
        0.11992291136182789328035130030e+02,
    ],
    [
        -0.25693933462703749003312586129e+02, 0.0, 0.0, 0.0, 0.0,
        -0.15418974869023643374053993627e+03, -0.23152937917604549567536039109e+03,
        0.35763911791061412378285349910e+03, 0.93405324183624310003907691704e+02,
        -0.37458323136451633156875139351e+02, 0.10409964950896230045147246184e+03,
        0.29840293426660503123344363579e+02, -0.43533456590011143754432175058e+02,
        0.96324553959188282948394950600e+02, -0.39177261675615439165231486172e+02,
        -0.14972683625798562581422125276e+03,
    ],
];

/// Order of the propagated solution, for the initial step.
const ORDER: i32 = 8;
/// DOP853's step-size factor limits (`FAC1`, `FAC2`) and exponent `1/8`.
const FAC_MIN: f64 = 0.333;
const FAC_MAX: f64 = 6.0;

/// `out = y0 + h sum_j w[j] k_j` over the derivative vectors `k` (length `n` each,
/// back to back), skipping zero weights.
fn stage_state(out: &mut [f64], y0: &[f64], h: f64, w: &[f64], k: &[f64]) {
    let n = out.len();
    out.copy_from_slice(y0);
    for (j, &wj) in w.iter().enumerate() {
        if wj != 0.0 {
            let c = h * wj;
            for (o, v) in out.iter_mut().zip(&k[j * n..(j + 1) * n]) {
                *o += c * v;
            }
        }
    }
}

/// `out = sum_j w[j] k_j` (no `h`), skipping zero weights.
fn weighted(out: &mut [f64], w: &[f64], k: &[f64]) {
    let n = out.len();
    out.fill(0.0);
    for (j, &wj) in w.iter().enumerate() {
        if wj != 0.0 {
            for (o, v) in out.iter_mut().zip(&k[j * n..(j + 1) * n]) {
                *o += wj * v;
            }
        }
    }
}

integrator! {
    /// Adaptive Dormand–Prince 8(5,3) integrator (see the module documentation): FSAL,
    /// 12 evaluations per accepted step plus 3 for its 7th-order dense output, step at
    /// most `options.largest_step()`, the error norm of DOP853.
    pub struct Rk853(Dop853);
    /// Allocates the workspace (20 vectors of length `dim`) for systems of dimension
    /// `dim`.
    fn new;
}

/// The stages of [`Rk853`]: DOP853's derivatives, trial state, error estimates and
/// dense-output coefficients.
#[derive(Clone, Debug)]
struct Dop853 {
    n: usize,
    /// Derivative vectors `k_1..k_16`, `16 n`; `k_1` holds `f(t1, y1)` between steps.
    k: Vec<f64>,
    /// Stage state scratch, `n`.
    ys: Vec<f64>,
    /// Trial state, and the last accepted state between steps, `n`.
    y1: Vec<f64>,
    /// `sum b_i k_i` (the increment over h), then error scratch, `n`.
    bk: Vec<f64>,
    /// Error scratch, `n`.
    err: Vec<f64>,
    /// Dense-output coefficients `cont_1..cont_8` of DOP853, `8 n`.
    cont: Vec<f64>,
}

impl Dop853 {
    /// Stages 2..12 of a step of size `h` from `(t, y0)` (`k_1 = f(t, y0)` on entry),
    /// the 8th-order solution in `y1` and `sum b_i k_i` in `bk`; returns DOP853's
    /// error norm (non-finite if a stage was).
    fn error_estimate<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, y0: &[f64], w: &mut Work<'_>) -> f64 {
        let n = self.n;
        for i in 1..12 {
            let (done, rest) = self.k.split_at_mut(i * n);
            stage_state(&mut self.ys, y0, h, &A[i][..i], done);
            sys.rhs(t + C[i] * h, &self.ys, &mut rest[..n]);
        }
        w.stats.rhs_evals += 11;
        weighted(&mut self.bk, &B, &self.k[..12 * n]);
        for ((y1, y), bk) in self.y1.iter_mut().zip(y0).zip(&self.bk) {
            *y1 = y + h * bk;
        }
        // The two error estimates (DOP853: ERR2 of order 3, ERR of order 5).
        weighted(&mut self.err, &ER, &self.k[..12 * n]);
        let (k1, k9, k12) = (&self.k[..n], &self.k[8 * n..9 * n], &self.k[11 * n..12 * n]);
        let (mut e5, mut e3) = (0.0, 0.0);
        for i in 0..n {
            let sk = w.opts.atol + w.opts.rtol * y0[i].abs().max(self.y1[i].abs());
            let d3 = self.bk[i] - BHH[0] * k1[i] - BHH[1] * k9[i] - BHH[2] * k12[i];
            e3 += (d3 / sk) * (d3 / sk);
            e5 += (self.err[i] / sk) * (self.err[i] / sk);
        }
        let mut deno = e5 + 0.01 * e3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * e5 * (1.0 / (n as f64 * deno)).sqrt()
    }

    /// The accepted step `h` from `y0` (`y1`, `k_1..k_13` known): evaluates the dense
    /// stages 14..16 and stores DOP853's `cont_1..cont_8`.
    fn store_dense<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64, h: f64, y0: &[f64], stats: &mut Stats) {
        let n = self.n;
        for i in 13..16 {
            let (done, rest) = self.k.split_at_mut(i * n);
            stage_state(&mut self.ys, y0, h, &A[i][..i], done);
            sys.rhs(t + C[i] * h, &self.ys, &mut rest[..n]);
        }
        stats.rhs_evals += 3;
        let (c, c5) = self.cont.split_at_mut(4 * n);
        dense_head(c, h, y0, &self.y1, &self.k[..n], &self.k[12 * n..13 * n]);
        for (r, d) in D.iter().enumerate() {
            let out = &mut c5[r * n..(r + 1) * n];
            weighted(out, d, &self.k);
            for o in out.iter_mut() {
                *o *= h;
            }
        }
    }
}

impl Stages for Dop853 {
    const KIND: IntegratorKind = IntegratorKind::Rk853;
    const NAME: &'static str = "dop853";
    const ORDER: i32 = ORDER;
    type Control = StepSize;

    fn new(n: usize, _o: &IntegratorOptions) -> Self {
        let v = |k: usize| vec![0.0; k * n];
        Self { n, k: v(K), ys: v(1), y1: v(1), bk: v(1), err: v(1), cont: v(8) }
    }

    fn control(o: &IntegratorOptions) -> StepSize {
        StepSize::new(o, PiController::with_limits(ORDER as f64, 1.0 / 8.0, 0.0, FAC_MIN, FAC_MAX))
    }

    fn first_stage(&mut self) -> FirstStage<'_> {
        FirstStage { f0: &mut self.k[..self.n], kept: None, scratch: [&mut self.ys, &mut self.err] }
    }

    fn end(&self) -> &[f64] {
        &self.y1
    }

    fn attempt<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, w: &mut Work<'_>) -> Result<Attempt, IntegrateError> {
        let err = self.error_estimate(sys, s.t0, s.h, s.y0, w);
        Ok(Attempt::judge(err, || all_finite(&self.y1)))
    }

    fn accept<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, s: &Trial<'_>, stats: &mut Stats) -> Result<(), IntegrateError> {
        let n = self.n;
        // k13 = f(t + h, y1): the next step's first stage (FSAL).
        let (_, k13) = self.k.split_at_mut(12 * n);
        sys.rhs_at_end(s.t1, &self.y1, &mut k13[..n]);
        stats.rhs_evals += 1;
        if !all_finite(&self.k[12 * n..13 * n]) {
            return Err(IntegrateError::NonFinite { t: s.t0 });
        }
        self.store_dense(sys, s.t0, s.h, s.y0, stats);
        if !all_finite(&self.cont) {
            return Err(IntegrateError::NonFinite { t: s.t0 });
        }
        self.k.copy_within(12 * n..13 * n, 0);
        Ok(())
    }

    fn interpolate(&self, s: f64, _h: f64, out: &mut [f64]) {
        let n = self.n;
        let c = &self.cont;
        let s1 = 1.0 - s;
        for (i, o) in out.iter_mut().enumerate() {
            *o = c[i]
                + s * (c[n + i]
                    + s1 * (c[2 * n + i]
                        + s * (c[3 * n + i]
                            + s1 * (c[4 * n + i]
                                + s * (c[5 * n + i] + s1 * (c[6 * n + i] + s * c[7 * n + i]))))));
        }
    }

    fn first_stage_store(&mut self) -> Option<&mut [f64]> {
        Some(&mut self.k[..self.n])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tableau's row sums are the nodes (`sum_j a_ij = c_i`) and the weights
    /// sum to 1: a check that no coefficient was mistyped.
    #[test]
    fn row_sums_are_the_nodes() {
        for i in (1..12).chain(13..16) {
            let s: f64 = A[i].iter().sum();
            assert!((s - C[i]).abs() < 1e-14, "row {i}: {s} vs {}", C[i]);
        }
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        // The error weights and the 3rd-order comparison are consistent: both
        // differences vanish on a constant derivative.
        assert!(ER.iter().sum::<f64>().abs() < 1e-14);
        assert!((BHH.iter().sum::<f64>() - 1.0).abs() < 1e-14);
    }
}
