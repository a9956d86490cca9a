//! Stage `kinematics`: where the arm is, in the base frame (X, Y in m, angles in
//! rad from the X axis). The tip position `r(l2) = l1 e(theta1) + l2 e(theta12) +
//! dE n(theta12)` (paper eq. 12; with `axial_shortening` `l2 + u_l` for l2, `u_l =
//! -1/2 q^T S_l q` the tip's axial shortening: `axial.rs`), points along either
//! link, the tip Jacobian `d[X, Y]/da` (2 x d), its velocity product `J_dot a_dot`
//! (m/s^2) and the tip velocity; the tip deflection dE in link 2's rotating frame
//! (m), the tip's axial shortening u_l (m) and the strain-gauge angles (rad) of
//! both links. No inertia: these read `a` (and `a_dot`) only.

use super::{Model, MAX_DOF};
use crate::beam::BeamModes;
use crate::linalg::dot;

/// sin and cos of theta1 and of theta12 = theta1 + theta2.
#[derive(Clone, Copy, Debug)]
pub(super) struct Trig {
    pub(super) s1: f64,
    pub(super) c1: f64,
    pub(super) s12: f64,
    pub(super) c12: f64,
}

impl Model {
    /// Position in the base frame of the point at arc length `x` (m) along link 2,
    /// deflection included (and with `axial_shortening` its axial shortening u(x):
    /// the point at `x + u(x)` along link 2's axis), m.
    pub fn point_position(&self, a: &[f64], x: f64) -> [f64; 2] {
        if self.slow {
            return self.slow_point_position(a, x);
        }
        let (s1, c1) = a[0].sin_cos();
        let (s12, c12) = (a[0] + a[1]).sin_cos();
        let l1 = self.params.link1.length;
        let delta = self.beam.deflection(x, &a[2..]);
        [l1 * c1 + x * c12 - delta * s12, l1 * s1 + x * s12 + delta * c12]
    }

    /// sin and cos of theta1 and theta12, computed once for the tip functions.
    pub(super) fn trig(a: &[f64]) -> Trig {
        let (s1, c1) = a[0].sin_cos();
        let (s12, c12) = (a[0] + a[1]).sin_cos();
        Trig { s1, c1, s12, c12 }
    }

    fn tip_position_trig(&self, a: &[f64], t: &Trig) -> [f64; 2] {
        let l1 = self.params.link1.length;
        let l2 = self.params.link2.length;
        let de = self.beam.tip_deflection(&a[2..]);
        [l1 * t.c1 + l2 * t.c12 - de * t.s12, l1 * t.s1 + l2 * t.s12 + de * t.c12]
    }

    /// Tip position [X, Y] in the base frame, m (paper eq. 12). Unchecked.
    #[inline]
    pub fn tip_position(&self, a: &[f64]) -> [f64; 2] {
        if self.slow {
            return self.slow_tip_position(a);
        }
        self.tip_position_trig(a, &Self::trig(a))
    }

    /// Tip deflection `dE = delta(l2)` in link 2's rotating frame, m. Unchecked.
    #[inline]
    pub fn tip_deflection(&self, a: &[f64]) -> f64 {
        self.beam.tip_deflection(&a[2 + self.n1()..])
    }

    /// The tip's axial shortening `u_l = -1/2 q^T S_l q` along link 2's axis (m, <= 0),
    /// with `arm.link2.axial_shortening`; 0 without it. The tip sits at `(l2 + u_l,
    /// dE)` in link 2's frame. Unchecked.
    #[inline]
    pub fn tip_shortening(&self, a: &[f64]) -> f64 {
        // One test on the paths without the key (the circle's gap, the laws).
        if self.axial.is_none() {
            return 0.0;
        }
        self.tip_shortening_with_key(a)
    }

    #[cold]
    #[inline(never)]
    fn tip_shortening_with_key(&self, a: &[f64]) -> f64 {
        let q = &a[2 + self.n1()..2 + self.n1() + self.n];
        -0.5 * crate::beam::quadratic_form(&self.beam.s_l, q)
    }

    /// The tip's distance along link 2's axis, `l2 + u_l` (m; [`Model::tip_shortening`]):
    /// exactly `l2` without `arm.link2.axial_shortening`, with nothing added, so
    /// that the paths taking it (the circle's gap, the laws' elbow) keep the
    /// paper case's arithmetic and cost without the key. Unchecked.
    #[inline]
    pub fn tip_axis_length(&self, a: &[f64]) -> f64 {
        let l2 = self.params.link2.length;
        if self.axial.is_none() {
            return l2;
        }
        l2 + self.tip_shortening_with_key(a)
    }

    /// `du_l/dq = -S_l q` over link 2's modes (length n2, 1/m times m) into `out`:
    /// the gradient of [`Model::tip_shortening`] (zeros without the key). Unchecked.
    pub fn tip_shortening_gradient_into(&self, a: &[f64], out: &mut [f64]) {
        let n = self.n;
        if self.axial.is_none() {
            out[..n].fill(0.0);
            return;
        }
        let q = &a[2 + self.n1()..2 + self.n1() + n];
        crate::linalg::mat_vec(&self.beam.s_l, n, n, q, &mut out[..n]);
        for x in &mut out[..n] {
            *x = -*x;
        }
    }

    /// Whether link 2's axial shortening is in the model (`arm.link2.axial_shortening`).
    #[inline]
    pub fn has_axial_shortening(&self) -> bool {
        self.axial.is_some()
    }

    /// The strain-gauge deflection angle `theta_sg = ((l2 - x_g) / 3) delta''(x_g)`
    /// of link 2, rad, at `arm.link2.gauge_position` x_g: what a gauge calibrated on
    /// a static cantilever with a tip force reports, `L = l2 - x_g` being the
    /// distance from the gauge to the tip load (for that load, `delta''(x_g) = F L /
    /// EI`, so the gauge reads `F L^2 / (3 EI)`: the deflection of the beam beyond
    /// the gauge, seen as an angle from the gauge; at the clamp `delta(l2) / l2`).
    /// Unchecked.
    #[inline]
    pub fn strain_gauge_angle(&self, a: &[f64]) -> f64 {
        self.gauge.iter().zip(&a[2 + self.n1()..]).map(|(g, qj)| g * qj).sum()
    }

    /// Link 1's strain-gauge deflection angle `((l1 - x_g1) / 3) w1''(x_g1)`, rad, at
    /// `arm.link1.gauge_position` x_g1: the same calibration as
    /// [`Model::strain_gauge_angle`], on link 1 (0 for a rigid link 1). Unchecked.
    pub fn link1_strain_gauge_angle(&self, a: &[f64]) -> f64 {
        match &self.flex {
            None => 0.0,
            Some(f) => dot(&f.gauge, &a[2..2 + f.n1]),
        }
    }

    /// Tip Jacobian `d[X, Y]/da`, 2 x d row-major (m/rad, dimensionless per mode),
    /// into `out` (length 2d). Unchecked.
    pub fn tip_jacobian_into(&self, a: &[f64], out: &mut [f64]) {
        self.tip_jacobian_position_into(a, out);
    }

    /// [`Model::tip_jacobian_into`] that also returns [`Model::tip_position`]
    /// (equal to it bit for bit), evaluating the trigonometry once. Unchecked.
    pub fn tip_jacobian_position_into(&self, a: &[f64], out: &mut [f64]) -> [f64; 2] {
        if self.slow {
            return self.slow_tip_jacobian(a, out);
        }
        self.tip_jacobian_trig(a, &Self::trig(a), out)
    }

    fn tip_jacobian_trig(&self, a: &[f64], t: &Trig, out: &mut [f64]) -> [f64; 2] {
        let d = 2 + self.n;
        let [x, y] = self.tip_position_trig(a, t);
        let l1 = self.params.link1.length;
        // Rotations about joint 1 and joint 2 move the tip perpendicular to the arm.
        out[0] = -y;
        out[d] = x;
        out[1] = -(y - l1 * t.s1);
        out[d + 1] = x - l1 * t.c1;
        for j in 0..self.n {
            let tj = self.beam.tip[j];
            out[2 + j] = -tj * t.s12;
            out[d + 2 + j] = tj * t.c12;
        }
        [x, y]
    }

    /// Velocity-product part of the tip acceleration, `J_dot(a, a_dot) a_dot`, m/s^2
    /// (the tip acceleration when `a_ddot = 0`), base frame. Unchecked.
    ///
    /// With `r = l1 e(theta1) + Rot(theta12) [l2, dE]`: `-l1 w1^2 e(theta1)
    /// - w12^2 Rot(theta12) [l2, dE] - 2 w12 dE_dot e(theta12)`, where w1 and
    /// w12 are the absolute rates of link 1 and of link 2's frame.
    pub fn tip_bias_acceleration(&self, a: &[f64], v: &[f64]) -> [f64; 2] {
        if self.slow {
            return self.slow_tip_bias(a, v);
        }
        self.tip_bias_trig(a, v, &Self::trig(a))
    }

    /// The tip's position, Jacobian (into `jac`, 2 x d) and velocity-product
    /// acceleration at once: [`Model::tip_position`], [`Model::tip_jacobian_into`]
    /// and [`Model::tip_bias_acceleration`] (bit for bit), with one evaluation of
    /// the trigonometry. Unchecked (hot path of the contact stage).
    pub fn tip_terms_into(&self, a: &[f64], v: &[f64], jac: &mut [f64]) -> ([f64; 2], [f64; 2]) {
        if self.slow {
            return (self.slow_tip_jacobian(a, jac), self.slow_tip_bias(a, v));
        }
        let t = Self::trig(a);
        let tip = self.tip_jacobian_trig(a, &t, jac);
        (tip, self.tip_bias_trig(a, v, &t))
    }

    fn tip_bias_trig(&self, a: &[f64], v: &[f64], t: &Trig) -> [f64; 2] {
        let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
        let l1 = self.params.link1.length;
        let l2 = self.params.link2.length;
        let de = self.beam.tip_deflection(&a[2..]);
        let de_dot = self.beam.tip_deflection(&v[2..]);
        let w1 = v[0];
        let w12 = v[0] + v[1];
        let rx = l2 * c12 - de * s12;
        let ry = l2 * s12 + de * c12;
        [
            -l1 * w1 * w1 * c1 - w12 * w12 * rx - 2.0 * w12 * de_dot * c12,
            -l1 * w1 * w1 * s1 - w12 * w12 * ry - 2.0 * w12 * de_dot * s12,
        ]
    }

    /// Tip velocity `J(a) a_dot`, m/s. Unchecked.
    pub fn tip_velocity(&self, a: &[f64], a_dot: &[f64]) -> [f64; 2] {
        let d = self.dof();
        let mut j = [0.0; 2 * MAX_DOF];
        self.tip_jacobian_into(a, &mut j[..2 * d]);
        [dot(&j[..d], a_dot), dot(&j[d..2 * d], a_dot)]
    }

    /// Position in the base frame of the point at arc length `x` (m) along link 1,
    /// deflection included (rigid link 1: on its axis; with
    /// `arm.link1.axial_shortening` at `x + u1(x)` along link 1's root axis), m.
    pub fn link1_point_position(&self, a: &[f64], x: f64) -> [f64; 2] {
        let (s1, c1) = a[0].sin_cos();
        let (w, x) = match &self.flex {
            None => (0.0, x),
            Some(f) => {
                let q1 = &a[2..2 + f.n1];
                let xs = match &f.axial {
                    Some(t) => x + t.shortening(&f.beam, x, q1),
                    None => x,
                };
                (f.beam.deflection(x, q1), xs)
            }
        };
        [x * c1 - w * s1, x * s1 + w * c1]
    }

    /// Link 1's tip deflection `u = w1(l1)` (m) and slope `w1'(l1)` (rad) in its
    /// root frame; zeros for a rigid link 1. Unchecked.
    pub fn link1_tip_deflection(&self, a: &[f64]) -> (f64, f64) {
        match &self.flex {
            None => (0.0, 0.0),
            Some(f) => (dot(&f.beam.tip, &a[2..2 + f.n1]), dot(&f.beam.tip_slope, &a[2..2 + f.n1])),
        }
    }
}

/// `((l - x_g) / 3) phi_j''(x_g)` per mode: the strain-gauge angle per unit modal
/// coordinate of a beam of length `l` with its gauge at `x_g` (rad/m).
pub(super) fn gauge_factors(beam: &BeamModes, l: f64, x_g: f64) -> Vec<f64> {
    beam.modes.iter().map(|m| (l - x_g) / 3.0 * m.eval(x_g)[2]).collect()
}
