//! The seam between the plant and the law when the loop is not ideal: the true
//! sample goes through the sensor chains (and the modal estimator) to the
//! measured sample the law reads, and the law's commanded torque through the
//! actuator chain to the torque applied (docs/controller.md, "What each law
//! sees"). Without `[sensors]` and without an actuator delay, lag or slew limit
//! the simulator never comes here (its path is the ideal one, to the bit).

use super::period::sample_law;
use super::plant::ContactMode;
use super::simulator::{SensorReading, Simulator};
use crate::control::Sensors;
use crate::error::Error;
use crate::model::Model;
use crate::scenario::Actuator;
use crate::sensors::{ActuatorChain, SensorChain, SensorSettings};

/// The chains of a run, built once (no allocation per period).
#[derive(Clone, Debug)]
pub struct LoopChains {
    /// The sensor chains (`None`: the law reads the truth; only the actuators
    /// are not ideal).
    pub sensors: Option<SensorChain>,
    /// The actuator chain.
    pub actuator: ActuatorChain,
    /// The estimated coordinates `[theta_m; q_est]` and rates the law reads, length d.
    pub a_est: Vec<f64>,
    /// The estimated rates, length d.
    pub a_dot_est: Vec<f64>,
    /// The time (bits) of the measured sample the chains hold, if it is the
    /// current period's: a sample is taken once per period.
    pub(super) measured_at: Option<u64>,
}

impl LoopChains {
    /// The chains of `sensors` and `actuator` for `model`, sampled every `period` s.
    pub fn new(sensors: Option<&SensorSettings>, actuator: Option<&Actuator>, model: &Model, period: f64) -> Self {
        let d = model.dof();
        Self {
            sensors: sensors.map(|s| SensorChain::new(s, model, period)),
            actuator: ActuatorChain::new(actuator),
            a_est: vec![0.0; d],
            a_dot_est: vec![0.0; d],
            measured_at: None,
        }
    }

    /// The measured sample the law reads, at time `t` (`None` without `[sensors]`:
    /// the law reads the truth). The tip and its deflection are those of the
    /// estimated coordinates; the gauges and the force are the measured ones.
    #[inline]
    pub(super) fn measured_sensors<'a>(&'a self, model: &Model, t: f64) -> Option<Sensors<'a>> {
        let meas = &self.sensors.as_ref()?.measured;
        let a = &self.a_est;
        Some(Sensors {
            t,
            a,
            a_dot: &self.a_dot_est,
            tip: model.tip_position(a),
            tip_deflection: model.tip_deflection(a),
            strain_gauge_angle: meas.strain_gauge_angle,
            link1_strain_gauge_angle: meas.link1_strain_gauge_angle,
            normal_force: meas.normal_force,
            in_contact: meas.in_contact,
        })
    }

    /// Back to the start of a run.
    pub fn reset(&mut self) {
        if let Some(s) = &mut self.sensors {
            s.reset();
        }
        self.actuator.reset();
        self.a_est.fill(0.0);
        self.a_dot_est.fill(0.0);
        self.measured_at = None;
    }
}

impl Simulator {
    /// True when the law reads measurements (`[sensors]`), not the truth.
    pub fn measures(&self) -> bool {
        self.chains.as_ref().is_some_and(|c| c.sensors.is_some())
    }

    /// Gives every noise source of `[sensors]` the streams of `seed` (before the
    /// first step, or after [`Simulator::reset`]); an error without `[sensors]`.
    pub fn set_sensor_seed(&mut self, seed: u64) -> Result<(), Error> {
        if self.t != self.t0 || self.period_index != 0 || self.sampled {
            return Err(Error::InvalidArgument("the sensor seed can be set only before the run starts (or after reset)".into()));
        }
        let period = self.period;
        let Some(c) = self.chains.as_deref_mut() else {
            return Err(Error::InvalidArgument("the scenario has no [sensors] table: there is no noise to seed".into()));
        };
        let Some(s) = &c.sensors else {
            return Err(Error::InvalidArgument("the scenario has no [sensors] table: there is no noise to seed".into()));
        };
        let mut settings = s.settings().clone();
        settings.seed = i64::try_from(seed).map_err(|_| Error::InvalidArgument(format!("the sensor seed must be < 2^63, got {seed}")))?;
        c.sensors = Some(SensorChain::new(&settings, &self.plant.model, period));
        c.measured_at = None;
        Ok(())
    }

    /// Takes the measured sample at the current state if the chains do not hold
    /// this period's yet: the true sample (the normal force under the torques
    /// held so far) through the sensor chains, and the modal estimate.
    pub(super) fn measure(&mut self) -> Result<(), Error> {
        let bits = self.t.to_bits();
        if self.chains.as_ref().is_some_and(|c| c.measured_at == Some(bits)) {
            return Ok(());
        }
        let d = self.plant.model.dof();
        self.sample_truth()?;
        let force = self.plant.contact.normal_force;
        let m = &self.plant.model;
        let a = &self.y[..d];
        let c = self.chains.as_deref_mut().expect("measure needs the chains");
        let Some(s) = &mut c.sensors else { return Ok(()) };
        let v = &self.v_sample;
        let meas =
            s.sample([a[0], a[1]], [v[0], v[1]], m.link1_strain_gauge_angle(a), m.strain_gauge_angle(a), force);
        c.a_est[..2].copy_from_slice(&meas.theta);
        c.a_dot_est[..2].copy_from_slice(&meas.theta_dot);
        let (q, q_dot) = (&mut c.a_est[2..], &mut c.a_dot_est[2..]);
        s.estimator.estimate_into(meas.link1_strain_gauge_angle, meas.strain_gauge_angle, q, q_dot);
        c.measured_at = Some(bits);
        Ok(())
    }

    /// The measured sample of the current period as a reading (taken if need be).
    pub(super) fn measured_reading(&mut self) -> Result<SensorReading, Error> {
        self.measure()?;
        let c = self.chains.as_deref().expect("measured_reading needs the chains");
        let s = c.measured_sensors(&self.plant.model, self.t).expect("measured_reading needs the sensors");
        Ok(SensorReading::from(&s))
    }

    /// [`Simulator::sample_controller`] through the chains: the law reads the
    /// measured sample (or the truth when only the actuators are not ideal), its
    /// command goes through the actuator chain.
    pub(super) fn sample_through_chains(&mut self) -> Result<(), Error> {
        let d = self.plant.model.dof();
        if self.measures() {
            self.measure()?;
        } else {
            self.sample_truth()?;
        }
        let m = &self.plant.model;
        let c = self.chains.as_deref_mut().expect("sample_through_chains needs the chains");
        let p = &self.plant;
        let sensors = c.measured_sensors(m, self.t).unwrap_or_else(|| {
            Sensors::at(m, self.t, &self.y[..d], &self.v_sample, p.contact.normal_force, p.mode != ContactMode::Free)
        });
        let tau = sample_law(&mut *self.plant.control, m, &sensors, self.period, self.t)?;
        self.tau_cmd = tau;
        let (target, saturated) = c.actuator.set_point(tau);
        self.saturated = saturated;
        if c.actuator.dynamic() {
            // The applied torque is continuous across the period boundary: the
            // new period's profile starts where the last one is now.
            let start = self.plant.profile.map_or(self.plant.tau, |p| p.at(self.t));
            self.plant.profile = Some(c.actuator.profile(self.t, start, target));
            self.plant.tau = start;
            self.integrator.reset();
        } else {
            self.hold_torque(target);
        }
        Ok(())
    }
}
