//! The actuator chain: from the law's commanded torque to the torque applied at
//! the joints. In order: the computation delay (whole periods), the current
//! limit (a clip to `Kt I_max`), then the current loop's first-order lag and the
//! slew limit acting together on the applied torque in continuous time within
//! the period, `tau_a' = clamp(w_c (tau_s - tau_a), -r, r)`, solved in closed
//! form ([`TorqueProfile`]).

use super::filter::Delay;
use crate::scenario::Actuator;

/// The applied torque over one control period, an exact function of time: per
/// joint a ramp at the slew limit while the lag would ask for more, then the
/// lag's exponential towards the held set point (either alone when the other
/// is off; a step when both are).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueProfile {
    /// Start of the period, s.
    pub t0: f64,
    /// Applied torque at `t0`, N m.
    pub start: [f64; 2],
    /// The set point held over the period (commanded, delayed, clipped), N m.
    pub target: [f64; 2],
    /// Signed slope of the ramp, N m/s.
    slope: [f64; 2],
    /// Length of the ramp, s (0: none).
    ramp: [f64; 2],
    /// Torque at the ramp's end, N m.
    knee: [f64; 2],
    /// The lag's rate `w_c`, 1/s (0: none, the torque stays at the target once
    /// the ramp reaches it).
    rate: [f64; 2],
}

impl TorqueProfile {
    /// The torque from `start` at `t0` towards `target` with lag rates `wc`
    /// (1/s, 0 none) and slew limits `r` (N m/s, 0 none).
    pub fn new(t0: f64, start: [f64; 2], target: [f64; 2], wc: [f64; 2], r: [f64; 2]) -> Self {
        let mut p = Self { t0, start, target, slope: [0.0; 2], ramp: [0.0; 2], knee: start, rate: wc };
        for j in 0..2 {
            let e = target[j] - start[j];
            let sign = if e >= 0.0 { 1.0 } else { -1.0 };
            match (wc[j] > 0.0, r[j] > 0.0) {
                (false, false) => p.knee[j] = target[j],
                (true, false) => {}
                (false, true) => {
                    // tau' = r sign(e) until the target: a ramp, then held.
                    p.slope[j] = sign * r[j];
                    p.ramp[j] = e.abs() / r[j];
                    p.knee[j] = target[j];
                }
                (true, true) => {
                    // The lag asks for w_c |e|: the slew limit binds until |e| = r / w_c.
                    if wc[j] * e.abs() > r[j] {
                        p.slope[j] = sign * r[j];
                        p.ramp[j] = (e.abs() - r[j] / wc[j]) / r[j];
                        p.knee[j] = target[j] - sign * r[j] / wc[j];
                    }
                }
            }
        }
        p
    }

    /// The applied torque at time `t` (>= t0), N m.
    #[inline]
    pub fn at(&self, t: f64) -> [f64; 2] {
        let dt = t - self.t0;
        let mut tau = [0.0; 2];
        for j in 0..2 {
            tau[j] = if dt < self.ramp[j] {
                self.start[j] + self.slope[j] * dt
            } else if self.rate[j] > 0.0 {
                self.target[j] + (self.knee[j] - self.target[j]) * (-self.rate[j] * (dt - self.ramp[j])).exp()
            } else {
                self.knee[j]
            };
        }
        tau
    }

    /// The first ramp's end after `t`, s (infinite: none): where the torque's
    /// rate jumps, so that the integrator's step may end there.
    #[inline]
    pub fn next_kink(&self, t: f64) -> f64 {
        let mut k = f64::INFINITY;
        for j in 0..2 {
            let end = self.t0 + self.ramp[j];
            if self.ramp[j] > 0.0 && end > t {
                k = k.min(end);
            }
        }
        k
    }
}

/// The actuators' chain of a run ([`Actuator`]'s settings).
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorChain {
    limit: [f64; 2],
    wc: [f64; 2],
    rate_limit: [f64; 2],
    delay: Delay<[f64; 2]>,
}

impl ActuatorChain {
    /// The chain of `act` (`None`: no actuator table, nothing but the identity).
    pub fn new(act: Option<&Actuator>) -> Self {
        let two_pi = 2.0 * std::f64::consts::PI;
        match act {
            None => Self { limit: [f64::INFINITY; 2], wc: [0.0; 2], rate_limit: [0.0; 2], delay: Delay::new(0, Some([0.0; 2]), [0.0; 2]) },
            Some(a) => Self {
                limit: a.torque_limit(),
                wc: a.bandwidth_hz.map(|b| two_pi * b),
                rate_limit: a.rate_limit,
                // Before d commands have gone through, the torque held is zero.
                delay: Delay::new(a.delay_periods, Some([0.0; 2]), [0.0; 2]),
            },
        }
    }

    /// True when the applied torque moves within a period (a lag or a slew limit).
    pub fn dynamic(&self) -> bool {
        self.wc.iter().chain(&self.rate_limit).any(|x| *x > 0.0)
    }

    /// The set point of the coming period for the command `tau_cmd`: delayed,
    /// then clipped; and whether each joint's command (as it arrives) saturated.
    #[inline]
    pub fn set_point(&mut self, tau_cmd: [f64; 2]) -> ([f64; 2], [bool; 2]) {
        let arrived = self.delay.sample(tau_cmd);
        let s = crate::sim::saturate(arrived, self.limit);
        (s, [s[0] != arrived[0], s[1] != arrived[1]])
    }

    /// The applied torque over the period from `t0`, starting at `start`,
    /// towards `target`.
    pub fn profile(&self, t0: f64, start: [f64; 2], target: [f64; 2]) -> TorqueProfile {
        TorqueProfile::new(t0, start, target, self.wc, self.rate_limit)
    }

    /// Back to the start.
    pub fn reset(&mut self) {
        self.delay.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_reaches_one_minus_one_over_e_at_its_time_constant() {
        let wc = 2.0 * std::f64::consts::PI * 50.0;
        let p = TorqueProfile::new(0.0, [0.0; 2], [1.0, -2.0], [wc; 2], [0.0; 2]);
        let tau = p.at(1.0 / wc);
        let want = 1.0 - (-1.0f64).exp();
        assert!((tau[0] - want).abs() < 1e-15 && (tau[1] + 2.0 * want).abs() < 1e-15, "{tau:?}");
    }

    #[test]
    fn slew_then_lag_is_continuous_with_continuous_rate() {
        let (wc, r) = (100.0, 5.0);
        let p = TorqueProfile::new(0.0, [0.0; 2], [1.0, 0.01], [wc; 2], [r; 2]);
        // Joint 1: ramp until |e| = r / wc = 0.05, i.e. 0.95 / 5 = 0.19 s.
        let t_k = 0.19;
        assert!((p.next_kink(0.0) - t_k).abs() < 1e-15);
        let eps = 1e-9;
        let (a, b) = (p.at(t_k - eps)[0], p.at(t_k + eps)[0]);
        assert!((a - 0.95).abs() < 1e-8 && (b - 0.95).abs() < 1e-8);
        let slope_after = (p.at(t_k + 2e-6)[0] - p.at(t_k + 1e-6)[0]) / 1e-6;
        assert!((slope_after - r).abs() < 1e-3, "{slope_after}");
        // Joint 2 never reaches the slew limit (wc |e| = 1 < r): the exponential alone.
        assert!((p.at(0.01)[1] - 0.01 * (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        // The slew limit alone: a ramp, then held at the target.
        let q = TorqueProfile::new(0.0, [1.0, 0.0], [-1.0, 0.0], [0.0; 2], [4.0; 2]);
        assert_eq!(q.at(0.25), [0.0, 0.0]);
        assert_eq!(q.at(0.6), [-1.0, 0.0]);
    }
}
