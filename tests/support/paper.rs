//! The paper's arm as the tests write it into their own scenarios: the `[arm]`
//! table of examples/choi1998.toml (Choi, Lee and Thompson 1998, Table 1), the one
//! place its numbers are written, so that a test's variant of the paper case
//! cannot drift from the reference scenario.

/// The `[arm]` table (`link1`, `link2`) of examples/choi1998.toml, to edit.
pub fn paper_arm() -> toml::Table {
    let paper: toml::Table = include_str!("../../examples/choi1998.toml").parse().expect("the paper case is TOML");
    match paper.get("arm") {
        Some(toml::Value::Table(arm)) => arm.clone(),
        _ => panic!("examples/choi1998.toml has no [arm] table"),
    }
}

/// `arm` as scenario text: its `[arm.link1]` and `[arm.link2]` tables, to start a
/// scenario with (the other sections follow).
pub fn arm_tables(arm: toml::Table) -> String {
    let mut root = toml::Table::new();
    root.insert("arm".into(), toml::Value::Table(arm));
    toml::to_string(&root).expect("a table of plain values")
}
