//! The model's range of validity: the largest tip deflection over link length.
//!
//! Every flexible link is an Euler-Bernoulli beam in the small-deflection
//! (linear) theory: its transverse deflection in its own rotating frame is
//! w(x, t) = phi(x) . q(t) (paper eqs. 7-8), the axial stretch and the
//! curvature's nonlinear terms are left out, and the deflected tip is placed at
//! (l, w(l)) in that frame. That is the model only while w(l) is small against l
//! (the usual bound for a linear beam is a tenth of its length). The monitor
//! follows |w(l)| / l of each flexible link from the state, at the start and at
//! the end of every control period (every step of a run without periods), not
//! from the log, whose rows may be sparser: a dot product of the modal
//! coordinates with the precomputed tip values phi(l) (for link 2 the one the
//! simulator's divergence check computes there anyway) and a running maximum,
//! the division by l at the end. `sim.deflection_warn` is the threshold past which a run says it
//! left the linear range instead of passing as "ok".

use crate::model::Model;
use serde::Serialize;

/// `sim.deflection_warn` when the scenario sets none: a tenth of the link length.
pub const DEFAULT_DEFLECTION_WARN: f64 = 0.1;

/// The largest |w_i(l_i)| of each flexible link over a run, and the threshold of
/// the linear range (see the module's documentation). Allocation-free; `Copy`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DeflectionMonitor {
    /// max |w_i(l_i)| over the states seen, m: link 1 (0 while rigid), link 2.
    pub peak_m: [f64; 2],
    /// The link lengths l_1, l_2, m.
    pub length_m: [f64; 2],
    /// Link 1 is flexible (its deflection is monitored too).
    pub link1_flexible: bool,
    /// The threshold on |w(l)| / l (`sim.deflection_warn`).
    pub warn: f64,
}

impl DeflectionMonitor {
    /// A monitor of `model`'s flexible links with the threshold `warn`; no state
    /// seen yet.
    pub fn new(model: &Model, warn: f64) -> Self {
        let p = &model.params;
        Self {
            peak_m: [0.0; 2],
            length_m: [p.link1.length, p.link2.length],
            link1_flexible: model.link1_modes() > 0,
            warn,
        }
    }

    /// Forgets the states seen (a new run).
    pub fn clear(&mut self) {
        self.peak_m = [0.0; 2];
    }

    /// Takes in the coordinates `a` (length d, or the state `[a; p]`) of one
    /// state of `model`.
    #[inline]
    pub fn observe(&mut self, model: &Model, a: &[f64]) {
        // w2(l2) = phi(l2) . q2: n multiply-adds on the tip values the beam keeps.
        self.observe_link2(model.tip_deflection(&a[..model.dof()]), model, a);
    }

    /// [`DeflectionMonitor::observe`] with link 2's tip deflection `w2 =
    /// model.tip_deflection(a)` already computed (m): the simulator's period end
    /// has it for its divergence check, so the monitor costs a max there.
    #[inline]
    pub fn observe_link2(&mut self, w2: f64, model: &Model, a: &[f64]) {
        self.peak_m[1] = self.peak_m[1].max(w2.abs());
        if self.link1_flexible {
            self.peak_m[0] = self.peak_m[0].max(model.link1_tip_deflection(a).0.abs());
        }
    }

    /// max |w_i(l_i)| / l_i of each link (link 1: 0 while rigid).
    pub fn ratios(&self) -> [f64; 2] {
        [self.peak_m[0] / self.length_m[0], self.peak_m[1] / self.length_m[1]]
    }

    /// The largest ratio over the links: `deflection_ratio_max`.
    pub fn ratio_max(&self) -> f64 {
        let [r1, r2] = self.ratios();
        r1.max(r2)
    }

    /// The link (1 or 2) whose ratio is `ratio_max` (link 2 on a tie).
    pub fn link(&self) -> u64 {
        let [r1, r2] = self.ratios();
        if r1 > r2 {
            1
        } else {
            2
        }
    }

    /// Whether the run left the linear range: `ratio_max > warn`
    /// (`beyond_linear_range`).
    pub fn beyond_linear_range(&self) -> bool {
        self.ratio_max() > self.warn
    }

    /// A sentence for a run past the threshold (`None` within it): which link,
    /// how far, against what.
    pub fn warning(&self) -> Option<String> {
        self.beyond_linear_range().then(|| {
            let k = self.link();
            format!(
                "beyond the linear range: link {k}'s tip deflection reached {:.4} of its length ({:.4e} m of {} m), \
                 past sim.deflection_warn = {}; the small-deflection beam model does not hold there",
                self.ratio_max(),
                self.peak_m[k as usize - 1],
                self.length_m[k as usize - 1],
                self.warn
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;

    #[test]
    fn the_ratio_is_the_largest_tip_deflection_over_the_length_and_names_its_link() {
        let model = Model::new(ArmParams::choi1998(2)).unwrap();
        let l2 = model.params.link2.length;
        let mut m = DeflectionMonitor::new(&model, 0.1);
        assert!(!m.link1_flexible);
        let tip = model.beam.tip.clone();
        // q = s e_1: w(l) = s phi_1(l).
        for s in [0.01, -0.04, 0.02] {
            let a = [0.3, 0.2, s, 0.0];
            m.observe(&model, &a);
        }
        let w = 0.04 * tip[0].abs();
        assert_eq!(m.peak_m, [0.0, w]);
        assert_eq!(m.ratio_max(), w / l2);
        assert_eq!(m.link(), 2);
        assert_eq!(m.beyond_linear_range(), w / l2 > 0.1);
        // Past the threshold: flagged, with a sentence naming link 2.
        let big = 0.2 * l2 / tip[0].abs();
        m.observe(&model, &[0.0, 0.0, big, 0.0]);
        assert!(m.beyond_linear_range() && (m.ratio_max() - 0.2).abs() < 1e-15);
        assert!(m.warning().unwrap().contains("link 2"), "{:?}", m.warning());
        m.clear();
        assert_eq!(m.ratio_max(), 0.0);
        assert_eq!(m.warning(), None);
    }
}
