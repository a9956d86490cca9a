//! `examples/custom_controller.rs` (a user's joint PD law through
//! `Simulator::with_controller`) runs and reaches its pose.

#[path = "../examples/custom_controller.rs"]
mod example;

#[test]
fn custom_controller_example_reaches_the_pose() {
    example::main().unwrap();
}
