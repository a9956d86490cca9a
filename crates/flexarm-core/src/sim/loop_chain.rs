//! The seam between the plant and the law when the loop is not ideal: the true
//! sample goes through the sensor chains (and the modal estimator) to the
//! measured sample the law reads, and the law's commanded torque through the
//! actuator chain to the torque applied (docs/controller.md, "What each law
//! sees"). Without `[sensors]` and without an actuator delay, lag or slew limit
//! the simulator never comes here (its path is the ideal one, to the bit).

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
    fn measure(&mut self) -> Result<(), Error> {
        let bits = self.t.to_bits();
        if self.chains.as_ref().is_some_and(|c| c.measured_at == Some(bits)) {
            return Ok(());
        }
        let d = self.plant.model.dof();
        self.y_sample.copy_from_slice(&self.y);
        self.plant.eval(self.t, &self.y_sample, &mut self.dy_sample)?;
        let force = self.plant.contact.normal_force;
        self.v_sample.copy_from_slice(self.plant.data.velocity());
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
        let meas = c.sensors.as_ref().expect("measured_reading needs the sensors").measured;
        let m = &self.plant.model;
        Ok(SensorReading {
            t: self.t,
            a: c.a_est.clone(),
            a_dot: c.a_dot_est.clone(),
            tip: m.tip_position(&c.a_est),
            tip_deflection: m.tip_deflection(&c.a_est),
            strain_gauge_angle: meas.strain_gauge_angle,
            link1_strain_gauge_angle: meas.link1_strain_gauge_angle,
            normal_force: meas.normal_force,
            in_contact: meas.in_contact,
        })
    }

    /// [`Simulator::sample_controller`] through the chains: the law reads the
    /// measured sample (or the truth when only the actuators are not ideal), its
    /// command goes through the actuator chain.
    pub(super) fn sample_through_chains(&mut self) -> Result<(), Error> {
        let d = self.plant.model.dof();
        let measured = self.measures();
        if measured {
            self.measure()?;
        } else {
            self.y_sample.copy_from_slice(&self.y);
            self.plant.eval(self.t, &self.y_sample, &mut self.dy_sample)?;
            self.v_sample.copy_from_slice(self.plant.data.velocity());
        }
        let m = &self.plant.model;
        let c = self.chains.as_deref_mut().expect("sample_through_chains needs the chains");
        let sensors = match &c.sensors {
            Some(s) => {
                let meas = &s.measured;
                let a = &c.a_est;
                Sensors {
                    t: self.t,
                    a,
                    a_dot: &c.a_dot_est,
                    tip: m.tip_position(a),
                    tip_deflection: m.tip_deflection(a),
                    strain_gauge_angle: meas.strain_gauge_angle,
                    link1_strain_gauge_angle: meas.link1_strain_gauge_angle,
                    normal_force: meas.normal_force,
                    in_contact: meas.in_contact,
                }
            }
            None => Sensors::at(
                m,
                self.t,
                &self.y[..d],
                &self.v_sample,
                self.plant.contact.normal_force,
                self.plant.mode != ContactMode::Free,
            ),
        };
        let tau = self
            .plant
            .control
            .sample(m, &sensors, self.period)
            .map_err(|e| Error::Diverged { t: self.t, reason: format!("controller: {e}") })?;
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(Error::Diverged {
                t: self.t,
                reason: format!("controller: the {} law returned non-finite torques [{}, {}]", self.plant.control.name(), tau[0], tau[1]),
            });
        }
        self.tau_cmd = tau;
        let (target, saturated) = c.actuator.set_point(tau);
        self.saturated = saturated;
        if c.actuator.dynamic() {
            // The applied torque is continuous across the period boundary: the
            // new period's profile starts where the last one is now.
            let start = self.plant.profile.map_or(self.plant.tau, |p| p.at(self.t));
            let profile = c.actuator.profile(self.t, start, target);
            self.plant.profile = Some(profile);
            self.plant.tau = start;
            self.integrator.reset();
        } else if target != self.plant.tau {
            self.plant.set_torque(target);
            let last = &self.plant.last;
            if last.valid && last.t.to_bits() == self.t.to_bits() && last.y == self.y {
                self.integrator.reset_at_end(self.t, &self.y, &last.dydt);
            } else {
                self.integrator.reset();
            }
        }
        Ok(())
    }
}
