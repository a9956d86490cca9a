//! The sensor chains and the modal estimator: from the true sample to what the
//! law reads.

use super::filter::{Delay, LowPass, Noise};
use super::{RateSource, SensorSettings};
use crate::model::Model;

/// One measured sample: what the sensors report at a control period's start.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measured {
    /// Joint angles, rad: integer counts times the resolution, plus the bias.
    pub theta: [f64; 2],
    /// Joint rates, rad/s.
    pub theta_dot: [f64; 2],
    /// Link 2's strain-gauge angle, rad.
    pub strain_gauge_angle: f64,
    /// A flexible link 1's strain-gauge angle, rad (0 for a rigid link 1).
    pub link1_strain_gauge_angle: f64,
    /// Normal force, N.
    pub normal_force: f64,
    /// The measured force exceeds the contact threshold.
    pub in_contact: bool,
}

/// The static gauge inversion shared by every law that reads modal coordinates
/// (docs/controller.md, "What each law sees"): per flexible link, the modal
/// vector is the static tip-load deflection shape `psi = K^-1 phi(l)` scaled so
/// that its gauge reading equals the measured gauge, `q = psi g / (c . psi)` (`c`
/// the gauge's reading per unit modal coordinate); the modal rates are the
/// estimate differenced through the rate filter.
#[derive(Clone, Debug, PartialEq)]
pub struct ModalEstimator {
    /// Link 1's modes `a[2..2 + n1]` per unit gauge reading (empty for a rigid link 1).
    shape1: Vec<f64>,
    /// Link 2's modes `a[2 + n1..]` per unit gauge reading.
    shape2: Vec<f64>,
    /// Rate filters of the modal coordinates (the joint rates' filter, differencing).
    rate: Vec<RateFilter>,
}

impl ModalEstimator {
    /// The estimator of `model`'s modes, its rates filtered like the joint rates
    /// (`cutoff_hz`, `damping`), sampled every `h` s.
    pub fn new(model: &Model, cutoff_hz: f64, damping: Option<f64>, h: f64) -> Self {
        let d = model.dof();
        let n1 = model.link1_modes();
        let k = model.stiffness_matrix();
        // Reading per unit modal coordinate and tip deflection per unit modal
        // coordinate, both linear in q: evaluated on unit vectors.
        let mut unit = vec![0.0; d];
        let mut probe = |f: &dyn Fn(&[f64]) -> f64, j: usize| {
            unit[j] = 1.0;
            let x = f(&unit);
            unit[j] = 0.0;
            x
        };
        let mut c1 = vec![0.0; n1];
        let mut tip1 = vec![0.0; n1];
        for j in 0..n1 {
            c1[j] = probe(&|a| model.link1_strain_gauge_angle(a), 2 + j);
            tip1[j] = probe(&|a| model.link1_tip_deflection(a).0, 2 + j);
        }
        let n2 = model.link2_modes();
        let mut c2 = vec![0.0; n2];
        let mut tip2 = vec![0.0; n2];
        for j in 0..n2 {
            c2[j] = probe(&|a| model.strain_gauge_angle(a), 2 + n1 + j);
            tip2[j] = probe(&|a| model.tip_deflection(a), 2 + n1 + j);
        }
        let shape = |off: usize, n: usize, c: &[f64], tip: &[f64]| -> Vec<f64> {
            if n == 0 {
                return Vec::new();
            }
            let kb = nalgebra::DMatrix::from_fn(n, n, |i, j| k[(off + i) * d + off + j]);
            let psi = kb.lu().solve(&nalgebra::DVector::from_column_slice(tip)).unwrap_or(nalgebra::DVector::zeros(n));
            let reading: f64 = psi.iter().zip(c).map(|(p, c)| p * c).sum();
            psi.iter().map(|p| if reading != 0.0 { p / reading } else { 0.0 }).collect()
        };
        let shape1 = shape(2, n1, &c1, &tip1);
        let shape2 = shape(2 + n1, n2, &c2, &tip2);
        let rate = (0..n1 + n2).map(|_| RateFilter::new(RateSource::Difference, cutoff_hz, damping, h)).collect();
        Self { shape1, shape2, rate }
    }

    /// Link 2's modal coordinates per unit gauge reading (the scaled static shape).
    pub fn shape(&self) -> &[f64] {
        &self.shape2
    }

    /// The modal coordinates and rates from the gauges `g1`, `g2` (rad), into
    /// `q` and `q_dot` (length n1 + n2 each).
    #[inline]
    pub fn estimate_into(&mut self, g1: f64, g2: f64, q: &mut [f64], q_dot: &mut [f64]) {
        let n1 = self.shape1.len();
        for (qj, s) in q[..n1].iter_mut().zip(&self.shape1) {
            *qj = s * g1;
        }
        for (qj, s) in q[n1..].iter_mut().zip(&self.shape2) {
            *qj = s * g2;
        }
        for ((qd, f), qj) in q_dot.iter_mut().zip(&mut self.rate).zip(q.iter()) {
            *qd = f.sample(*qj, 0.0);
        }
    }

    fn reset(&mut self) {
        self.rate.iter_mut().for_each(RateFilter::reset);
    }
}

/// A rate from a sampled signal: differenced (`Difference`: `(x[k] - x[k-1]) /
/// h`, then a first-order low-pass; with a damping ratio, the second-order
/// filter's own derivative output of the signal, `s wc^2 / (s^2 + 2 zeta wc s +
/// wc^2)`), or a measured rate filtered (`True`).
#[derive(Clone, Debug, PartialEq)]
struct RateFilter {
    differentiate: bool,
    second_order: bool,
    filter: LowPass,
    h: f64,
    prev: Option<f64>,
}

impl RateFilter {
    fn new(source: RateSource, cutoff_hz: f64, damping: Option<f64>, h: f64) -> Self {
        let filter = LowPass::new(cutoff_hz, damping, h);
        let second_order = matches!(filter, LowPass::Second { .. });
        Self { differentiate: source == RateSource::Difference, second_order, filter, h, prev: None }
    }

    /// The rate at this sample: of the signal `x` when differentiating, else of
    /// the measured rate `rate`.
    #[inline]
    fn sample(&mut self, x: f64, rate: f64) -> f64 {
        if !self.differentiate {
            return self.filter.sample(rate).0;
        }
        if self.second_order {
            return self.filter.sample(x).1;
        }
        let prev = self.prev.replace(x).unwrap_or(x);
        self.filter.sample((x - prev) / self.h).0
    }

    fn reset(&mut self) {
        self.filter.reset();
        self.prev = None;
    }
}

/// Every sensor chain of a run, built once from `[sensors]` (every buffer sized
/// at build: sampling allocates nothing).
#[derive(Clone, Debug, PartialEq)]
pub struct SensorChain {
    settings: SensorSettings,
    angle_noise: [Noise; 2],
    angle_delay: Delay<[f64; 2]>,
    rate_noise: [Noise; 2],
    rate_filter: [RateFilter; 2],
    rate_delay: Delay<[f64; 2]>,
    gauge_noise: [Noise; 2],
    gauge_filter: [LowPass; 2],
    gauge_delay: Delay<[f64; 2]>,
    force_noise: Noise,
    force_filter: LowPass,
    force_delay: Delay<f64>,
    threshold: f64,
    flexible_link1: bool,
    /// The estimator of the modal coordinates.
    pub estimator: ModalEstimator,
    /// The last sample.
    pub measured: Measured,
}

impl SensorChain {
    /// The chains of `settings` (validated by the scenario) for `model`, sampled
    /// every `h` s.
    pub fn new(settings: &SensorSettings, model: &Model, h: f64) -> Self {
        let seed = settings.seed as u64;
        let s = settings;
        let noise = |std: f64, name: &str| Noise::new(std, seed, name);
        let jr = &s.joint_rate;
        let rate = || RateFilter::new(jr.source, jr.cutoff_hz, jr.damping, h);
        let gauge = || LowPass::new(s.strain_gauge.cutoff_hz, None, h);
        Self {
            settings: s.clone(),
            angle_noise: [noise(s.joint_angle.noise_std, "joint_angle.1"), noise(s.joint_angle.noise_std, "joint_angle.2")],
            angle_delay: Delay::new(s.joint_angle.delay_periods as usize, None, [0.0; 2]),
            rate_noise: [noise(jr.noise_std, "joint_rate.1"), noise(jr.noise_std, "joint_rate.2")],
            rate_filter: [rate(), rate()],
            rate_delay: Delay::new(jr.delay_periods as usize, None, [0.0; 2]),
            gauge_noise: [noise(s.strain_gauge.noise_std, "strain_gauge.link2"), noise(s.strain_gauge.noise_std, "strain_gauge.link1")],
            gauge_filter: [gauge(), gauge()],
            gauge_delay: Delay::new(s.strain_gauge.delay_periods as usize, None, [0.0; 2]),
            force_noise: noise(s.force.noise_std, "force"),
            force_filter: LowPass::new(s.force.cutoff_hz, None, h),
            force_delay: Delay::new(s.force.delay_periods as usize, None, 0.0),
            threshold: s.force.threshold(),
            flexible_link1: model.link1_modes() > 0,
            estimator: ModalEstimator::new(model, jr.cutoff_hz, jr.damping, h),
            measured: Measured::default(),
        }
    }

    /// The settings the chains were built from.
    pub fn settings(&self) -> &SensorSettings {
        &self.settings
    }

    /// Back to the start of a run (the noise streams from their seeds, filters
    /// and delays empty).
    pub fn reset(&mut self) {
        self.angle_noise.iter_mut().chain(&mut self.rate_noise).chain(&mut self.gauge_noise).for_each(Noise::reset);
        self.force_noise.reset();
        self.angle_delay.reset();
        self.rate_filter.iter_mut().for_each(RateFilter::reset);
        self.rate_delay.reset();
        self.gauge_filter.iter_mut().for_each(LowPass::reset);
        self.gauge_delay.reset();
        self.force_filter.reset();
        self.force_delay.reset();
        self.estimator.reset();
        self.measured = Measured::default();
    }

    /// Samples every chain: the true joint angles and rates `theta`,
    /// `theta_dot`, the true gauges `g1` (link 1's; 0 when rigid), `g2` and the
    /// true normal force `force`.
    pub fn sample(&mut self, theta: [f64; 2], theta_dot: [f64; 2], g1: f64, g2: f64, force: f64) -> Measured {
        let s = &self.settings;
        // Encoders: count the true angle (gain error, noise before the count),
        // then add the home offset in software.
        let ja = &s.joint_angle;
        let mut angle = [0.0; 2];
        for i in 0..2 {
            let x = theta[i] * (1.0 + ja.gain_error) + self.angle_noise[i].draw();
            let counted = if ja.resolution > 0.0 { (x / ja.resolution).round() * ja.resolution } else { x };
            angle[i] = counted + ja.bias[i];
        }
        let angle = self.angle_delay.sample(angle);
        let jr = &s.joint_rate;
        let mut rate = [0.0; 2];
        for i in 0..2 {
            let tacho = theta_dot[i] * (1.0 + jr.gain_error) + self.rate_noise[i].draw();
            rate[i] = self.rate_filter[i].sample(angle[i], tacho);
        }
        let rate = self.rate_delay.sample(rate);
        let sg = &s.strain_gauge;
        let mut gauge = [0.0; 2];
        for (i, g) in [g2, g1].into_iter().enumerate() {
            if i == 1 && !self.flexible_link1 {
                continue;
            }
            let x = g * (1.0 + sg.gain_error) + sg.bias + self.gauge_noise[i].draw();
            gauge[i] = self.gauge_filter[i].sample(x).0;
        }
        let gauge = self.gauge_delay.sample(gauge);
        let f = &s.force;
        let mut x = force * (1.0 + f.gain_error) + f.bias + self.force_noise.draw();
        if f.range > 0.0 {
            x = x.clamp(-f.range, f.range);
        }
        let x = self.force_filter.sample(x).0;
        let normal_force = self.force_delay.sample(x);
        self.measured = Measured {
            theta: angle,
            theta_dot: rate,
            strain_gauge_angle: gauge[0],
            link1_strain_gauge_angle: gauge[1],
            normal_force,
            in_contact: normal_force > self.threshold,
        };
        self.measured
    }
}
