//! The linearised closed loop of the plant in rigid contact, on the constraint
//! manifold: reduced state `z = [theta1, q, theta1_dot, q_dot, w]` (w: the
//! controller's own states), lifted to the surface by `theta2 = f(dE)`,
//! `theta2_dot = f'(dE) dE_dot`, so that `g = g_dot = 0` exactly and the
//! Baumgarte terms vanish: the vector field is the exact constrained dynamics and
//! no eigenvalue belongs to the constraint directions. The Jacobian is a central
//! finite difference.

use crate::constraint::{CentredCircle, JointConstraint};
use crate::contact::ContactLaw;
use crate::control::literal::{Literal, LiteralOptions};
use crate::control::{ControlPhase, Controller, ControllerSettings, Realisable, Sensors};
use crate::error::Error;
use crate::model::{Data, Model};
use crate::sim::{ContactMode, Plant, SurfaceContact};

/// Which law closes the loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// The literal law in contact phase, with this reading.
    Literal(LiteralOptions),
    /// The realisable controller in contact phase.
    Realisable,
}

/// The closed loop in rigid contact as a function of the reduced state.
#[derive(Clone, Debug)]
pub struct ContactLoop {
    /// Plant (mode Rigid, controller evaluated in the right-hand side).
    pub plant: Plant,
    /// The joint constraint.
    pub constraint: JointConstraint,
    /// The law.
    pub law: Law,
    data: Data,
}

impl ContactLoop {
    /// The loop of `law` with `settings` on `surface` (elbow branch `branch`).
    pub fn new(model: Model, surface: CentredCircle, branch: f64, settings: ControllerSettings, law: Law) -> Self {
        let constraint = JointConstraint::new(surface, branch);
        let control = match law {
            Law::Literal(opt) => {
                let mut c = Literal::with_options(&model, settings, constraint, opt);
                c.phase = ControlPhase::Contact;
                Box::new(c) as Box<dyn Controller>
            }
            Law::Realisable => {
                let mut c = Realisable::new(&model, settings, constraint);
                c.phase = ControlPhase::Contact;
                Box::new(c) as Box<dyn Controller>
            }
        };
        let data = Data::new(&model);
        let mut plant = Plant::new(model);
        plant.surface = Some(SurfaceContact { surface: surface.into(), law: ContactLaw::Rigid { restitution: 0.0 } });
        plant.mode = ContactMode::Rigid;
        plant.control = control;
        plant.continuous = true;
        Self { plant, constraint, law, data }
    }

    /// Number of controller states in z: the law's integrators in contact
    /// ([`Controller::contact_states`]).
    pub fn controller_states(&self) -> usize {
        self.plant.control.contact_states()
    }

    /// Length of z: 2 (d - 1) + controller states.
    pub fn dim(&self) -> usize {
        2 * (self.plant.model.dof() - 1) + self.controller_states()
    }

    /// The full state on the surface `(a, a_dot)` of the reduced `z`.
    pub fn lift(&self, z: &[f64]) -> Result<(Vec<f64>, Vec<f64>), Error> {
        let m = &self.plant.model;
        let d = m.dof();
        let n = d - 2;
        let mut a = vec![0.0; d];
        let mut v = vec![0.0; d];
        a[0] = z[0];
        a[2..].copy_from_slice(&z[1..1 + n]);
        v[0] = z[1 + n];
        v[2..].copy_from_slice(&z[2 + n..2 + 2 * n]);
        let de = m.tip_deflection(&a);
        let e = self
            .constraint
            .elbow(m, de, m.tip_shortening(&a))
            .ok_or_else(|| Error::InvalidArgument("the surface is out of reach".into()))?;
        a[1] = e.theta2;
        v[1] = e.d1 * m.beam.tip_deflection(&v[2..]);
        if m.has_axial_shortening() {
            // theta2 = f(dE, u_l): its rate gains f_ul u_l_dot.
            let n = m.link2_modes();
            let mut du = vec![0.0; n];
            m.tip_shortening_gradient_into(&a, &mut du);
            v[1] += e.d_ul * crate::linalg::dot(&du, &v[2..2 + n]);
        }
        Ok((a, v))
    }

    /// `z_dot` at (t, z).
    pub fn field(&mut self, t: f64, z: &[f64]) -> Result<Vec<f64>, Error> {
        let d = self.plant.model.dof();
        let n = d - 2;
        let (a, v) = self.lift(z)?;
        self.plant.control.set_contact_states(&z[2 + 2 * n..])?;
        let mut y = vec![0.0; 2 * d];
        y[..d].copy_from_slice(&a);
        {
            let (ya, yp) = y.split_at_mut(d);
            self.plant.model.momentum_into(&mut self.data, ya, &v, yp)?;
        }
        let mut dy = vec![0.0; 2 * d];
        self.plant.eval(t, &y, &mut dy)?;
        // a_ddot = M^-1 (p_dot - M_dot v).
        let m = &self.plant.model;
        let mut acc = vec![0.0; d];
        m.mass_matrix_rate_times_into(&a, &v, &mut acc);
        for i in 0..d {
            acc[i] = dy[d + i] - acc[i];
        }
        m.factor_mass_matrix(&mut self.data, &a)?;
        m.solve_factored(&self.data, &mut acc);
        let mut out = Vec::with_capacity(self.dim());
        out.push(v[0]);
        out.extend_from_slice(&v[2..]);
        out.push(acc[0]);
        out.extend_from_slice(&acc[2..]);
        // The law's integrators, at the contact force of this state.
        let sensors = Sensors::at(m, t, &a, &v, self.plant.contact.mu, true);
        let k = out.len();
        out.resize(k + self.controller_states(), 0.0);
        self.plant.control.contact_state_rates(m, &sensors, &mut out[k..])?;
        Ok(out)
    }

    /// Central finite-difference Jacobian of the field at (t, z), row-major.
    pub fn jacobian(&mut self, t: f64, z: &[f64]) -> Result<Vec<f64>, Error> {
        let nz = z.len();
        let mut jac = vec![0.0; nz * nz];
        let mut zp = z.to_vec();
        for j in 0..nz {
            let h = 1e-7 * (1.0 + z[j].abs());
            zp[j] = z[j] + h;
            let fp = self.field(t, &zp)?;
            zp[j] = z[j] - h;
            let fm = self.field(t, &zp)?;
            zp[j] = z[j];
            for i in 0..nz {
                jac[i * nz + j] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        Ok(jac)
    }

    /// Eigenvalues `(re, im)` of the Jacobian at (t, z), largest real part first.
    pub fn eigenvalues(&mut self, t: f64, z: &[f64]) -> Result<Vec<(f64, f64)>, Error> {
        let nz = z.len();
        let jac = self.jacobian(t, z)?;
        if jac.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidArgument("non-finite closed-loop Jacobian".into()));
        }
        let mat = nalgebra::DMatrix::from_row_slice(nz, nz, &jac);
        let mut ev: Vec<(f64, f64)> = mat.complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect();
        ev.sort_by(|x, y| y.0.total_cmp(&x.0));
        Ok(ev)
    }
}

/// The paper's operating point in reduced coordinates: on the surface with the
/// beam undeflected (q = q_dot = 0, so theta2 = acos z(0)), theta1 = theta1*(t)
/// moving at `theta1_dot`, controller states zero.
pub fn operating_point(lp: &ContactLoop, theta1: f64, theta1_dot: f64) -> Vec<f64> {
    let n = lp.plant.model.dof() - 2;
    let mut z = vec![0.0; lp.dim()];
    z[0] = theta1;
    z[1 + n] = theta1_dot;
    z
}

/// Largest real part of the closed-loop eigenvalues at the paper's operating
/// point at time `t` (theta1 = theta1*(t), theta1_dot = the settings' rate).
pub fn max_real_part(lp: &mut ContactLoop, settings: &ControllerSettings, t: f64) -> Result<f64, Error> {
    let r = &settings.theta1_desired;
    let z = operating_point(lp, r.offset + r.rate * t, r.rate);
    Ok(lp.eigenvalues(t, &z)?[0].0)
}
