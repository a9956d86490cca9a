//! The discrete elements of the chains: low-pass filters discretised exactly at
//! the control period (zero-order hold), delays of whole periods, and the noise
//! streams.

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Zero-order-hold discretisation over `h` s of the second-order filter with
/// states (y, y'): `y'' = wc^2 (u - y) - 2 zeta wc y'`: transition matrix
/// (row-major) and input vector, from the exponential of the augmented 3 x 3
/// matrix. The one implementation of the rig's filters: the state-space law's
/// (`theta1_dot_filtered`, the gauge filters) and the sensors' rate filter.
pub fn filter_zoh(wc: f64, zeta: f64, h: f64) -> ([f64; 4], [f64; 2]) {
    let m = nalgebra::Matrix3::new(0.0, 1.0, 0.0, -wc * wc, -2.0 * zeta * wc, wc * wc, 0.0, 0.0, 0.0) * h;
    let e = m.exp();
    ([e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]], [e[(0, 2)], e[(1, 2)]])
}

/// One update of the filter of [`filter_zoh`]: the state after the period over
/// which the input `u` was held.
#[inline]
pub fn zoh_step(phi: &[f64; 4], gamma: &[f64; 2], x: [f64; 2], u: f64) -> [f64; 2] {
    [phi[0] * x[0] + phi[1] * x[1] + gamma[0] * u, phi[2] * x[0] + phi[3] * x[1] + gamma[1] * u]
}

/// A low-pass filter sampled every period: none, first order `wc / (s + wc)`,
/// or the second-order `wc^2 / (s^2 + 2 zeta wc s + wc^2)` (the rig's), both
/// discretised exactly with the input held over each period (zero-order hold).
/// The output at a sample is the filter's state there, made of the inputs of the
/// samples before (the exact response of the analog filter to the held input):
/// a ZOH filter is strictly proper, so a filtered signal lags by up to one period
/// more than its corner alone says. The filter starts at rest at the first input.
#[derive(Clone, Debug, PartialEq)]
pub enum LowPass {
    /// The input passes unchanged.
    None,
    /// First order: `y[k+1] = e y[k] + (1 - e) u[k]`, `e = exp(-wc h)`.
    First {
        /// `exp(-wc h)`.
        decay: f64,
        /// The state (None before the first sample).
        y: Option<f64>,
    },
    /// Second order, states `(y, y')`.
    Second {
        /// Transition matrix over a period, row-major.
        phi: [f64; 4],
        /// Input vector over a period.
        gamma: [f64; 2],
        /// The state (None before the first sample).
        x: Option<[f64; 2]>,
    },
}

impl LowPass {
    /// The filter with corner `cutoff_hz` (0: none) and, when given, damping
    /// ratio `damping` (second order; absent: first order), sampled every `h` s.
    pub fn new(cutoff_hz: f64, damping: Option<f64>, h: f64) -> Self {
        if cutoff_hz == 0.0 {
            return LowPass::None;
        }
        let wc = 2.0 * std::f64::consts::PI * cutoff_hz;
        match damping {
            None => LowPass::First { decay: (-wc * h).exp(), y: None },
            Some(zeta) => {
                let (phi, gamma) = filter_zoh(wc, zeta, h);
                LowPass::Second { phi, gamma, x: None }
            }
        }
    }

    /// The output at this sample, `(y, y')` (y' the filtered derivative of the
    /// input, for the second-order filter; 0 otherwise), then takes `u` in.
    #[inline]
    pub fn sample(&mut self, u: f64) -> (f64, f64) {
        match self {
            LowPass::None => (u, 0.0),
            LowPass::First { decay, y } => {
                let out = *y.get_or_insert(u);
                *y = Some(*decay * out + (1.0 - *decay) * u);
                (out, 0.0)
            }
            LowPass::Second { phi, gamma, x } => {
                let out = *x.get_or_insert([u, 0.0]);
                *x = Some(zoh_step(phi, gamma, out, u));
                (out[0], out[1])
            }
        }
    }

    /// Back to the start (not started).
    pub fn reset(&mut self) {
        match self {
            LowPass::None => {}
            LowPass::First { y, .. } => *y = None,
            LowPass::Second { x, .. } => *x = None,
        }
    }
}

/// A delay of whole periods: a ring of fixed capacity made at build, so that the
/// loop allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct Delay<T: Copy> {
    ring: Vec<T>,
    next: usize,
    /// The ring holds real samples (a sensor's ring is filled with its first
    /// sample; an actuator's starts at `fill`).
    started: bool,
    fill: Option<T>,
}

impl<T: Copy> Delay<T> {
    /// A delay of `periods`; before `periods` samples have gone in, the output is
    /// `fill`, or (`None`) the first sample's value.
    pub fn new(periods: usize, fill: Option<T>, zero: T) -> Self {
        Self { ring: vec![fill.unwrap_or(zero); periods], next: 0, started: fill.is_some(), fill }
    }

    /// The value that went in `periods` samples ago; takes `x` in.
    #[inline]
    pub fn sample(&mut self, x: T) -> T {
        if self.ring.is_empty() {
            return x;
        }
        if !self.started {
            self.ring.fill(x);
            self.started = true;
        }
        let out = std::mem::replace(&mut self.ring[self.next], x);
        self.next += 1;
        if self.next == self.ring.len() {
            self.next = 0;
        }
        out
    }

    /// Back to the start.
    pub fn reset(&mut self) {
        self.next = 0;
        match self.fill {
            Some(f) => self.ring.fill(f),
            None => self.started = false,
        }
    }
}

/// White Gaussian noise of one source: its own stream, seeded from the run's
/// `sensors.seed` and the source's name, so that adding a source does not change
/// another's draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Noise {
    std: f64,
    seed: u64,
    rng: Xoshiro256PlusPlus,
}

impl Noise {
    /// Noise of standard deviation `std` (0: none, nothing drawn) for the source
    /// `name` of a run seeded with `seed`.
    pub fn new(std: f64, seed: u64, name: &str) -> Self {
        let seed = stream_seed(seed, name);
        Self { std, seed, rng: Xoshiro256PlusPlus::seed_from_u64(seed) }
    }

    /// The next draw (0 when the standard deviation is 0).
    #[inline]
    pub fn draw(&mut self) -> f64 {
        if self.std == 0.0 {
            return 0.0;
        }
        let z: f64 = StandardNormal.sample(&mut self.rng);
        self.std * z
    }

    /// Back to the stream's start.
    pub fn reset(&mut self) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(self.seed);
    }
}

/// The seed of source `name`'s stream: the run's seed mixed with the FNV-1a hash
/// of the name (the generator's own SplitMix64 seeding spreads it over the state).
pub fn stream_seed(seed: u64, name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    seed ^ h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_step_response_is_exact() {
        // y[k] = 1 - e^k for a unit step after the start at rest at 0.
        let h = 1e-3;
        let mut f = LowPass::new(10.0, None, h);
        assert_eq!(f.sample(0.0).0, 0.0);
        let e = (-2.0 * std::f64::consts::PI * 10.0 * h).exp();
        for k in 0..50 {
            let y = f.sample(1.0).0;
            assert!((y - (1.0 - e.powi(k))).abs() < 1e-14, "k {k}: {y}");
        }
    }

    #[test]
    fn second_order_filter_is_the_analog_filter_under_a_held_input() {
        // Independent recomputation: RK4 with 1000 substeps per period of
        // y'' = wc^2 (u - y) - 2 zeta wc y', the input held at each sample's value.
        let (h, zeta, hz) = (1e-3, 0.9, 40.0);
        let wc = 2.0 * std::f64::consts::PI * hz;
        let mut f = LowPass::new(hz, Some(zeta), h);
        let input = |k: usize| (0.37 * k as f64).sin() + 0.01 * k as f64;
        let mut x = [input(0), 0.0];
        let rhs = |x: [f64; 2], u: f64| [x[1], wc * wc * (u - x[0]) - 2.0 * zeta * wc * x[1]];
        for k in 0..300 {
            let (y, yd) = f.sample(input(k));
            assert!((y - x[0]).abs() < 1e-10 && (yd - x[1]).abs() < 1e-7, "k {k}: {y} {yd} vs {x:?}");
            let (u, s) = (input(k), h / 1000.0);
            for _ in 0..1000 {
                let k1 = rhs(x, u);
                let k2 = rhs([x[0] + 0.5 * s * k1[0], x[1] + 0.5 * s * k1[1]], u);
                let k3 = rhs([x[0] + 0.5 * s * k2[0], x[1] + 0.5 * s * k2[1]], u);
                let k4 = rhs([x[0] + s * k3[0], x[1] + s * k3[1]], u);
                for i in 0..2 {
                    x[i] += s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
        }
    }

    #[test]
    fn delay_shifts_by_whole_periods() {
        let mut d = Delay::new(3, Some(0.0), 0.0);
        let out: Vec<f64> = (1..=6).map(|k| d.sample(k as f64)).collect();
        assert_eq!(out, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
        let mut d = Delay::new(2, None, 0.0);
        let out: Vec<f64> = (1..=4).map(|k| d.sample(k as f64)).collect();
        assert_eq!(out, [1.0, 1.0, 1.0, 2.0]);
    }

    #[test]
    fn streams_depend_on_seed_and_name_only() {
        let draws = |seed, name| {
            let mut n = Noise::new(1.0, seed, name);
            (0..4).map(|_| n.draw()).collect::<Vec<f64>>()
        };
        assert_eq!(draws(7, "force"), draws(7, "force"));
        assert_ne!(draws(7, "force"), draws(8, "force"));
        assert_ne!(draws(7, "force"), draws(7, "strain_gauge.link2"));
    }
}
