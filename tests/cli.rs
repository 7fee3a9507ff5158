//! The command-line tool as a user runs it: its `--json` line, its errors on
//! bad input (a message and status 1, never a panic), and a closed stdout
//! (`spacetime solve … | head`), after which it stops quietly.
#![cfg(not(target_arch = "wasm32"))]

use std::io::{BufRead, BufReader};
use std::process::{Command, Output, Stdio};

fn spacetime(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spacetime"))
        .args(args)
        .output()
        .expect("the spacetime binary runs")
}

fn no_panic(o: &Output) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "stderr: {err}");
}

#[test]
fn json_line_has_the_result_and_its_timing() {
    let o = spacetime(&["solve", "--task", "seed", "--solver", "sqp", "--json"]);
    assert!(o.status.success(), "{o:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(v["status"], "converged");
    assert!(v["terminal_error"].as_f64().unwrap() <= 1e-8);
    assert!((v["cost"].as_f64().unwrap() - 17075.4983852).abs() < 1e-6);
    let (ms, per_s) = (
        v["solve_ms"].as_f64().unwrap(),
        v["iterations_per_s"].as_f64().unwrap(),
    );
    let its = v["iterations"].as_f64().unwrap();
    assert!(ms > 0.0 && (per_s - its / (ms * 1e-3)).abs() <= 1e-9 * per_s);
}

#[test]
fn bad_input_is_a_message_and_status_1() {
    let bad = std::env::temp_dir().join(format!("spacetime-cli-{}.json", std::process::id()));
    std::fs::write(&bad, "{\"chain\": ").unwrap();
    let bad_path = bad.clone();
    let bad = bad.to_str().unwrap();
    let cases: [(&[&str], &str); 9] = [
        (&["solve", "--task", "nope"], "unknown task"),
        (
            &["solve", "--task", "seed", "--solver", "newton"],
            "unknown solver",
        ),
        (&["solve", "--problem", bad], "JSON"),
        (
            &["solve", "--problem", "/nonexistent/p.json"],
            "cannot read",
        ),
        (
            &["solve", "--settings", "{\"sqp\":{\"tolerance\":-1}}"],
            "tolerance",
        ),
        (
            &["solve", "--task", "seed", "--out", "/tmp/x.txt"],
            ".csv or .json",
        ),
        (
            &["solve", "--task", "seed", "--multistart", "100000000"],
            "outside 1..=64",
        ),
        (
            &["solve", "--task", "seed", "--multistart", "0"],
            "outside 1..=64",
        ),
        (
            &["simulate", "--task", "seed", "--integrator", "leapfrog"],
            "integrator",
        ),
    ];
    for (args, what) in cases {
        let o = spacetime(args);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {o:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("error") && err.contains(what),
            "{args:?}: {err}"
        );
    }
    std::fs::remove_file(bad_path).unwrap();
}

/// `spacetime solve --task seed --solver SOLVER --out PATH`.
fn solve_seed_to(solver: &str, out: &std::path::Path) -> Output {
    let out = out.to_str().unwrap();
    spacetime(&[
        "solve", "--task", "seed", "--solver", solver, "--json", "--out", out,
    ])
}

#[test]
fn out_writes_one_file_per_solver_in_any_case_of_extension() {
    let dir = std::env::temp_dir().join(format!("spacetime-cli-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("F.JSON");
    let o = solve_seed_to("all", &out);
    assert!(o.status.success(), "{o:?}");
    for solver in ["ddp", "ilqr", "adjoint", "sqp"] {
        let f = dir.join(format!("F.{solver}.JSON"));
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
        assert_eq!(v["u"].as_array().unwrap().len(), 200, "{solver}");
    }
    assert!(
        !out.exists(),
        "with --solver all, --out itself is not written"
    );
    let csv = dir.join("one.CSV");
    let o = solve_seed_to("sqp", &csv);
    assert!(o.status.success(), "{o:?}");
    assert!(std::fs::read_to_string(&csv)
        .unwrap()
        .starts_with("t,q1,q2,"));
    // Another extension is refused before anything is solved.
    let o = spacetime(&[
        "solve", "--task", "chain5", "--solver", "ilqr", "--out", "x.txt",
    ]);
    assert!(!o.status.success());
    assert!(o.stdout.is_empty(), "a solve ran before --out was refused");
    assert!(String::from_utf8_lossy(&o.stderr).contains(".csv or .json"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The reader takes the header and closes the pipe while chain5 is being
/// solved (about 90 more rows to come): the tool must end at once, with
/// status 0 and no panic, instead of dying on the next row.
#[test]
fn closed_stdout_ends_the_tool_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_spacetime"))
        .args(["solve", "--task", "chain5", "--solver", "sqp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("Sqp on chain5"), "{first}");
    // The reader is dropped here: the pipe is closed.
    let o = child.wait_with_output().expect("wait");
    no_panic(&o);
    assert_eq!(o.status.code(), Some(0), "{o:?}");
}

/// The seed preset with `edit` applied, written to a temporary file named
/// after `tag`.
fn seed_problem_file(tag: &str, edit: impl FnOnce(&mut serde_json::Value)) -> std::path::PathBuf {
    let o = spacetime(&["presets", "--json"]);
    let all: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut p = all
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == "seed")
        .unwrap()["problem"]
        .clone();
    edit(&mut p);
    let path =
        std::env::temp_dir().join(format!("spacetime-cli-{tag}-{}.json", std::process::id()));
    std::fs::write(&path, p.to_string()).unwrap();
    path
}

/// A PD gain of 1e300 overflows the guess: `simulate` must fail naming the
/// first value that is not finite, not print `"cost": null` and succeed.
#[test]
fn simulate_refuses_a_guess_that_overflows() {
    let path = seed_problem_file("overflow", |p| p["pd"]["kp"] = serde_json::json!(1e300));
    for json in [true, false] {
        let mut args = vec!["simulate", "--problem", path.to_str().unwrap()];
        if json {
            args.push("--json");
        }
        let o = spacetime(&args);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(1), "{o:?}");
        assert!(
            o.stdout.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("the PD guess is not finite: us[") && err.contains("pd.kp"),
            "{err}"
        );
    }
    std::fs::remove_file(path).unwrap();
    let o = spacetime(&["simulate", "--task", "seed", "--json"]);
    assert!(o.status.success(), "{o:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["cost"].as_f64().unwrap().is_finite());
}

/// Problem files: a field of the wrong type and an unknown field are named
/// by their path, without the JSON's line and column.
#[test]
fn problem_errors_name_the_field() {
    type Case = (fn(&mut serde_json::Value), &'static str);
    let cases: [Case; 3] = [
        (
            |p| p["steps"] = serde_json::json!(1.5),
            "steps: expected a whole number ≥ 0, got 1.5",
        ),
        (
            |p| p["torque_limits"] = serde_json::json!([1, 1]),
            "unknown field `torque_limits`: did you mean `torque_limit`?",
        ),
        (
            |p| p["chain"]["links"][1]["mass"] = serde_json::json!("x"),
            "chain.links[1].mass: expected a number",
        ),
    ];
    for (i, (edit, what)) in cases.into_iter().enumerate() {
        let path = seed_problem_file(&format!("field{i}"), edit);
        let o = spacetime(&["solve", "--problem", path.to_str().unwrap()]);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(1), "{o:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(what) && !err.contains("column"), "{err}");
        std::fs::remove_file(path).unwrap();
    }
}

/// Sizes that would allocate without bound are refused before the solve.
#[test]
fn oversized_settings_are_refused_not_aborted() {
    for (settings, what) in [
        (r#"{"adjoint":{"memory":100000000}}"#, "adjoint.memory"),
        (
            r#"{"adjoint":{"max_iterations":1000000000000000000}}"#,
            "adjoint.max_iterations",
        ),
        (
            r#"{"adjoint":{"memroy":10}}"#,
            "did you mean `adjoint.memory`?",
        ),
    ] {
        let o = spacetime(&["solve", "--solver", "adjoint", "--settings", settings]);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(1), "{settings}: {o:?}");
        assert!(o.stdout.is_empty());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(what), "{settings}: {err}");
    }
}

/// `--time-limit-ms`: the solve ends as `time-limit` with its current,
/// finite iterate, long before it would converge, and the tool fails.
#[test]
fn a_time_limit_ends_the_solve_and_fails_the_tool() {
    let o = spacetime(&[
        "solve",
        "--task",
        "chain5",
        "--solver",
        "ddp",
        "--json",
        "--time-limit-ms",
        "0.001",
    ]);
    no_panic(&o);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "time-limit");
    // DDP converges on chain5 in 187 iterations without a limit.
    assert!(v["iterations"].as_u64().unwrap() < 187, "{v}");
    for k in ["cost", "violation", "kkt", "terminal_error"] {
        assert!(v[k].as_f64().is_some_and(f64::is_finite), "{k}: {v}");
    }
    for bad in [
        "--time-limit-ms=0",
        "--time-limit-ms=-1",
        "--time-limit-ms=NaN",
    ] {
        let o = spacetime(&["solve", bad]);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(1), "{bad}: {o:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("time_limit_ms"));
    }
}

/// A stop at the merit's rounding floor is a success with its own name and
/// measure (iLQR on swingup2 stops there).
#[test]
fn converged_at_floor_is_a_success() {
    let o = spacetime(&["solve", "--task", "swingup2", "--solver", "ilqr", "--json"]);
    assert!(o.status.success(), "{o:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "converged-at-floor");
    assert_eq!(v["reason"], v["kkt"]);
    let kkt = v["kkt"].as_f64().unwrap();
    assert!(kkt > 1e-8 && kkt <= 1e-6, "{kkt}");
    assert!(v["terminal_error"].as_f64().unwrap() <= 1e-8);
}

/// `--init` takes what `--out` wrote: from its own answer every solver stops
/// within two iterations at the same J; on a problem whose goal moved it
/// needs fewer iterations than the PD start; a file that does not fit the
/// problem is refused at its field, and `--init` with `--multistart` at the
/// command line.
#[test]
fn init_warm_starts_from_an_out_file() {
    let dir = std::env::temp_dir().join(format!("spacetime-cli-init-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json_of = |o: &Output| -> serde_json::Value {
        assert!(o.status.success(), "{o:?}");
        serde_json::from_slice(&o.stdout).expect("one JSON object")
    };
    for solver in ["ddp", "ilqr", "adjoint", "sqp"] {
        let out = dir.join(format!("{solver}.json"));
        let cold = json_of(&solve_seed_to(solver, &out));
        let out = out.to_str().unwrap();
        let warm = json_of(&spacetime(&[
            "solve", "--task", "seed", "--solver", solver, "--json", "--init", out,
        ]));
        assert!(
            warm["iterations"].as_u64().unwrap() <= 2,
            "{solver}: {warm}"
        );
        let (jc, jw) = (
            cold["cost"].as_f64().unwrap(),
            warm["cost"].as_f64().unwrap(),
        );
        assert!((jc - jw).abs() <= 1e-8 * jc, "{solver}: {jw} from {jc}");
    }
    // The seed problem with the goal's first angle 5° further.
    let o = spacetime(&["presets", "--json"]);
    let presets: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let seed = presets
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "seed")
        .unwrap();
    let mut moved = seed["problem"].clone();
    let g0 = moved["goal"][0].as_f64().unwrap();
    moved["goal"][0] = serde_json::json!(g0 + 5f64.to_radians());
    let moved_path = dir.join("moved.json");
    std::fs::write(&moved_path, moved.to_string()).unwrap();
    let moved_path = moved_path.to_str().unwrap();
    let init = dir.join("sqp.json");
    let init = init.to_str().unwrap();
    let cold = json_of(&spacetime(&[
        "solve",
        "--problem",
        moved_path,
        "--solver",
        "sqp",
        "--json",
    ]));
    let warm = json_of(&spacetime(&[
        "solve",
        "--problem",
        moved_path,
        "--solver",
        "sqp",
        "--json",
        "--init",
        init,
    ]));
    let (ic, iw) = (
        cold["iterations"].as_u64().unwrap(),
        warm["iterations"].as_u64().unwrap(),
    );
    assert!(2 * iw <= ic, "warm {iw} against the PD start's {ic}");

    // A file of another problem (chain5 has five links) names its field.
    let o = spacetime(&["solve", "--task", "chain5", "--init", init]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    no_panic(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with(&format!("error: --init {init}: q")),
        "{err}"
    );
    let o = spacetime(&["solve", "--task", "seed", "--init", "no/such/file.json"]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--init no/such/file.json: cannot read"));
    let o = spacetime(&[
        "solve",
        "--task",
        "seed",
        "--init",
        init,
        "--multistart",
        "4",
    ]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--multistart"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--multistart K --json` lists every start with the fingerprints of its
/// start and answer; the best is the lowest converged J among them, and its
/// figures are the top-level ones. Start k does not depend on K.
#[test]
fn multistart_json_lists_every_start_with_fingerprints() {
    let run = |k: &str| {
        let o = spacetime(&[
            "solve",
            "--task",
            "seed",
            "--solver",
            "sqp",
            "--multistart",
            k,
            "--json",
        ]);
        assert!(o.status.success(), "{o:?}");
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = run("5");
    let starts = v["starts"].as_array().unwrap();
    assert_eq!(starts.len(), 5);
    let hex = |s: &serde_json::Value| {
        let s = s.as_str().unwrap();
        s.len() == 16 && s.bytes().all(|b| b.is_ascii_hexdigit())
    };
    for s in starts {
        assert!(
            hex(&s["start_fingerprint"]) && hex(&s["answer_fingerprint"]),
            "{s}"
        );
    }
    let distinct: std::collections::HashSet<_> = starts
        .iter()
        .map(|s| s["start_fingerprint"].as_str().unwrap())
        .collect();
    assert_eq!(distinct.len(), 5, "every start is another guess");
    let best = v["best"].as_u64().unwrap() as usize;
    let lowest = starts
        .iter()
        .enumerate()
        .filter(|(_, s)| s["status"].as_str().unwrap().starts_with("converged"))
        .min_by(|a, b| {
            a.1["cost"]
                .as_f64()
                .unwrap()
                .total_cmp(&b.1["cost"].as_f64().unwrap())
        })
        .unwrap()
        .0;
    assert_eq!(best, lowest);
    assert_eq!(v["cost"], starts[best]["cost"]);
    let fewer = run("2");
    assert_eq!(fewer["starts"][1], {
        let mut s = starts[1].clone();
        s["solve_ms"] = fewer["starts"][1]["solve_ms"].clone();
        s
    });
}

/// `--json` states the phases (one, `all`, for a chain) and the largest
/// excess over an inequality (the torque bounds): the SQP's answers meet
/// them to 1e-8, seed_limited's with its torques at the bound.
#[test]
fn json_states_phases_and_inequality_violation() {
    for task in ["seed", "seed_limited"] {
        let o = spacetime(&["solve", "--task", task, "--solver", "sqp", "--json"]);
        assert!(o.status.success(), "{o:?}");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(
            v["phases"],
            serde_json::json!([{ "name": "all", "steps": 200 }])
        );
        let excess = v["inequality_violation"].as_f64().unwrap();
        assert!((0.0..=1e-8).contains(&excess), "{task}: {excess}");
    }
}
