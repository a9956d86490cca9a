//! `flexarm sweep` through the binary: a grid and random draws over the paper case
//! shortened to 4 s (the tip touches at about 3.6 s), its rows against `flexarm run
//! --json` of the same scenarios, failed runs as rows, and bad sweep files.

mod common;

use common::{
    assert_input_error, column, example, flexarm_in, parse_csv, stderr, stdout, with_duration,
    TempDir,
};

/// `dir/short.toml` (the paper case, 4 s) and `dir/<name>` holding `sweep`.
fn setup(dir: &TempDir, name: &str, sweep: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(example("choi1998.toml")).unwrap();
    std::fs::write(dir.join("short.toml"), with_duration(&text, 4.0)).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, sweep).unwrap();
    path
}

#[test]
fn a_grid_gives_one_row_per_run_with_the_numbers_of_flexarm_run() {
    let dir = TempDir::new("sweep-grid");
    setup(
        &dir,
        "s.toml",
        "scenario = \"short.toml\"\nmetrics = [\"first_touch_s\", \"steps\", \"rhs_evals\", \"tau1_peak_nm\", \"normal_force_mean_n\"]\n\
         [grid]\n\"surface.radius\" = [0.5, 0.55]\n\"arm.link2.tip_mass\" = [0.01, -1.0]\n",
    );
    let o = flexarm_in(&dir.0, &["sweep", "s.toml", "-j", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("4 runs of choi1998 (2 ok, 2 failed)"),
        "{}",
        stdout(&o)
    );
    let text = std::fs::read_to_string(dir.join("s.csv")).unwrap();
    // The error cells hold commas: quoted. Parse the ok rows only.
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert_eq!(header, "run,arm.link2.tip_mass,surface.radius,ok,error,wall_time_s,first_touch_s,steps,rhs_evals,tau1_peak_nm,normal_force_mean_n");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4);
    // The keys in sorted order, the first varying slowest; the negative tip mass
    // fails naming its key.
    assert!(rows[0].starts_with("0,0.01,0.5,true,,"), "{}", rows[0]);
    assert!(rows[1].starts_with("1,0.01,0.55,true,,"), "{}", rows[1]);
    assert!(
        rows[2].starts_with("2,-1.0,0.5,false,") && rows[2].contains("arm.link2.tip_mass"),
        "{}",
        rows[2]
    );
    // Row 1 against `flexarm run --json` of the same scenario.
    let base = std::fs::read_to_string(dir.join("short.toml")).unwrap();
    let variant = base
        .replace("radius = 0.5 ", "radius = 0.55 ")
        .replace("tip_mass = 0.02 ", "tip_mass = 0.01 ");
    assert_ne!(variant, base);
    std::fs::write(dir.join("v.toml"), variant).unwrap();
    let run = flexarm_in(&dir.0, &["run", "v.toml", "--json", "-o", "v.mcap"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&run)).unwrap();
    let (h, cells) = parse_csv(&format!("{header}\n{}\n", rows[1]));
    let cell = |name: &str| cells[0][column(&h, name)].clone();
    assert_eq!(cell("steps"), summary["steps"].to_string());
    assert_eq!(cell("rhs_evals"), summary["rhs_evals"].to_string());
    assert_eq!(
        cell("first_touch_s").parse::<f64>().unwrap(),
        summary["first_touch_s"].as_f64().unwrap()
    );
    assert_eq!(
        cell("tau1_peak_nm").parse::<f64>().unwrap(),
        summary["tau_peak_nm"][0].as_f64().unwrap()
    );
}

#[test]
fn draws_are_reproducible_from_the_seed_and_within_their_range() {
    let dir = TempDir::new("sweep-sample");
    let sweep = "scenario = \"short.toml\"\nseed = 5\nsamples = 4\nmetrics = [\"steps\"]\n\
                 [sample]\n\"arm.link2.tip_mass\" = { uniform = [0.01, 0.03] }\n\"surface.radius\" = { normal = [0.5, 0.0] }\n";
    setup(&dir, "s.toml", sweep);
    let a = flexarm_in(&dir.0, &["sweep", "s.toml", "-o", "a.csv", "-j", "2"]);
    let b = flexarm_in(&dir.0, &["sweep", "s.toml", "-o", "b.csv", "-j", "1"]);
    assert!(a.status.success() && b.status.success(), "{}", stderr(&a));
    let strip = |t: String| -> Vec<String> {
        // Without the wall time: the rows are the same to the bit on 1 and 2 threads.
        let (h, rows) = parse_csv(&t);
        let w = column(&h, "wall_time_s");
        rows.into_iter()
            .map(|mut r| {
                r.remove(w);
                r.join(",")
            })
            .collect()
    };
    let (ra, rb) = (
        strip(std::fs::read_to_string(dir.join("a.csv")).unwrap()),
        strip(std::fs::read_to_string(dir.join("b.csv")).unwrap()),
    );
    assert_eq!(ra, rb);
    assert_eq!(ra.len(), 4);
    for r in &ra {
        let cells: Vec<&str> = r.split(',').collect();
        let m: f64 = cells[1].parse().unwrap();
        assert!((0.01..0.03).contains(&m), "{r}");
        assert_eq!(cells[2], "0.5", "{r}");
        assert_eq!(cells[3], "true", "{r}");
    }
}

#[test]
fn bad_sweep_files_exit_2_naming_the_file_and_key() {
    let dir = TempDir::new("sweep-bad");
    let cases: &[(&str, &[&str])] = &[
        (
            "[grid]\n\"surface.radiuss\" = [0.5]\n",
            &["b.toml", "surface.radiuss", "unknown"],
        ),
        (
            "[grid]\n\"surface.radius\" = []\n",
            &["b.toml", "grid.surface.radius", "non-empty array"],
        ),
        (
            "[sample]\n\"surface.radius\" = { uniform = [0.6, 0.5] }\n",
            &["sample.surface.radius.uniform", "low <= high"],
        ),
        (
            "seed = 1\n[sample]\n\"surface.radius\" = { uniform = [0.4, 0.5] }\n",
            &["samples", "required"],
        ),
        (
            "samples = 3\n[sample]\n\"surface.radius\" = { uniform = [0.4, 0.5] }\n",
            &["seed", "required"],
        ),
        (
            "samples = 3\nseed = 1\n[sample]\n\"surface.radius\" = { beta = [1, 2] }\n",
            &["unknown distribution `beta`"],
        ),
        (
            "metrics = [\"nope\"]\n[grid]\n\"surface.radius\" = [0.5]\n",
            &["metrics", "no metric `nope`", "settling_time_s"],
        ),
        ("", &["nothing to sweep"]),
    ];
    for (body, needles) in cases {
        setup(
            &dir,
            "b.toml",
            &format!("scenario = \"short.toml\"\n{body}"),
        );
        let o = flexarm_in(&dir.0, &["sweep", "b.toml"]);
        assert_input_error(&o, needles);
        assert!(!dir.join("b.csv").exists());
    }
    // A missing scenario, an unknown top-level key (TOML's own message, with the line).
    setup(
        &dir,
        "b.toml",
        "scenario = \"missing.toml\"\n[grid]\n\"surface.radius\" = [0.5]\n",
    );
    assert_input_error(&flexarm_in(&dir.0, &["sweep", "b.toml"]), &["missing.toml"]);
    setup(&dir, "b.toml", "scenario = \"short.toml\"\nbogus = 1\n");
    let o = flexarm_in(&dir.0, &["sweep", "b.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("b.toml") && stderr(&o).contains("unknown key `bogus`"),
        "{}",
        stderr(&o)
    );
    // The results are .csv or .parquet; an existing output needs --force.
    setup(
        &dir,
        "b.toml",
        "scenario = \"short.toml\"\n[grid]\n\"sim.duration\" = [0.01]\n",
    );
    assert_input_error(
        &flexarm_in(&dir.0, &["sweep", "b.toml", "-o", "r.txt"]),
        &["r.txt", ".csv", ".parquet"],
    );
    assert!(flexarm_in(&dir.0, &["sweep", "b.toml"]).status.success());
    assert_input_error(
        &flexarm_in(&dir.0, &["sweep", "b.toml"]),
        &["b.csv", "--force"],
    );
    assert!(flexarm_in(&dir.0, &["sweep", "b.toml", "--force"])
        .status
        .success());
}

#[test]
fn the_example_sweep_runs_as_the_readme_says() {
    let dir = TempDir::new("sweep-example");
    let o = flexarm_in(
        &dir.0,
        &[
            "sweep".as_ref(),
            example("sweeps/paper.toml").as_os_str(),
            "-o".as_ref(),
            "sweep.csv".as_ref(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("12 runs of choi1998 (12 ok, 0 failed)"),
        "{}",
        stdout(&o)
    );
    let (h, rows) = parse_csv(&std::fs::read_to_string(dir.join("sweep.csv")).unwrap());
    assert_eq!(rows.len(), 12);
    // The paper's circle with tip masses around the paper's: the force settles
    // near the 2.31 N of lambda1* = 1 (docs/reproduction.md).
    let f = column(&h, "normal_force_mean_n");
    for r in &rows[4..8] {
        let force: f64 = r[f].parse().unwrap();
        assert!((force - 2.31).abs() < 0.1, "{force}");
    }
}
