//! Fuzz target: the scenario parser and validator, and what `flexarm check` and
//! `flexarm run` do with a scenario they accept before simulating (build the model,
//! evaluate the initial state, set up the simulator).
//!
//! Any panic is a bug. Beyond that it asserts that an error's line and column lie
//! inside the text, and that an accepted scenario builds its model and simulator
//! setup without an error other than the documented refusals.
#![no_main]

use flexarm_core::model::Data;
use flexarm_core::sim::Simulator;
use flexarm_core::{Error, Scenario};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match Scenario::parse(text, Some("fuzz.toml".into())) {
        Err(e) => {
            let shown = e.to_string();
            assert!(shown.starts_with("fuzz.toml"), "{shown}");
            if let Some(line) = e.line {
                assert!(line >= 1 && line <= text.lines().count() + 1, "line {line} of {shown}");
                assert!(e.column.is_some_and(|c| c >= 1), "{shown}");
            }
            if let Some(key) = &e.key {
                assert!(!key.is_empty(), "{shown}");
            }
        }
        Ok(scenario) => {
            // What check computes: the model, the initial state's tip and energy.
            let model = scenario.model().expect("an accepted scenario builds its model");
            let (a, a_dot) = scenario.initial_state();
            let tip = model.tip_position(&a);
            assert!(tip.iter().all(|x| x.is_finite()), "tip {tip:?}");
            let mut data = Data::new(&model);
            let mut p = vec![0.0; model.dof()];
            model.momentum_into(&mut data, &a, &a_dot, &mut p).expect("initial momentum");
            let h = model.hamiltonian(&mut data, &a, &p).expect("initial energy");
            assert!(h.is_finite(), "energy {h}");
            // What run does before the first step: refusals are scenario errors.
            match Simulator::new(&scenario) {
                Ok(sim) => assert_eq!(sim.t(), 0.0),
                Err(Error::Scenario(_)) => {}
                Err(e) => panic!("an accepted scenario's simulator failed to build: {e}"),
            }
        }
    }
});
