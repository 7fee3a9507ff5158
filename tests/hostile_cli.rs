//! Property tests over the command line of the `spacetime` binary: random
//! argument vectors of its subcommands (and unknown ones) and its flags, in
//! any order, each flag with a valid value, a hostile one (NaN, ±inf, -1, 0,
//! 1e18, 1.5, empty, unicode, control characters, 20 000 characters, bytes
//! that are not UTF-8, malformed or out-of-range JSON, files that are
//! missing, empty, directories or invalid problems), or none; unknown flags,
//! stray words and repeated flags mixed in. Every solve is capped (valid
//! settings with a few iterations, or a valid 200 ms limit per solve), so
//! that the default 64 cases take seconds. For every case:
//!
//! - the tool ends by itself (no hang), not by a signal, without a panic,
//!   with status 0, 1 (a value refused, or a solve that did not converge)
//!   or 2 (a command line clap cannot parse);
//! - a failure is one line on stderr that names a hostile argument: a
//!   refused value begins with its flag (`error: --multistart: …`, `error:
//!   --problem FILE: …`), with the field path for JSON where the case knows
//!   it; a parse error quotes the flag or the word at fault; or it says
//!   which non-converged status the solve ended with, the status its JSON
//!   reports; a refused value prints nothing on stdout (only a file
//!   `--out` cannot write is found after the solve); a bare `spacetime`
//!   prints its help on stderr with status 2;
//! - a success with `--json` prints JSON whose status is a success, with
//!   finite measures (nothing non-finite reported as converged), and writes
//!   the `--out` files it was asked for.
//!
//! `--out` paths and the working directory of every run are in a scratch
//! directory under the system's temporary directory.
#![cfg(not(target_arch = "wasm32"))]

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use serde_json::{json, Value};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The first word of a case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sub {
    Solve,
    Simulate,
    Presets,
    Help,
    /// No subcommand: the flags follow the program's name.
    Top,
    /// A word that is none of the subcommands.
    Unknown(&'static str),
}

impl Sub {
    fn word(self) -> Option<&'static str> {
        match self {
            Sub::Solve => Some("solve"),
            Sub::Simulate => Some("simulate"),
            Sub::Presets => Some("presets"),
            Sub::Help => Some("help"),
            Sub::Top => None,
            Sub::Unknown(w) => Some(w),
        }
    }

    /// Whether the subcommand takes `flag` (read from the binary's source).
    fn accepts(self, flag: &str) -> bool {
        const PROBLEM: [&str; 6] = [
            "--task",
            "--problem",
            "--integrator",
            "--json",
            "--help",
            "-h",
        ];
        const SOLVE: [&str; 5] = [
            "--solver",
            "--out",
            "--multistart",
            "--settings",
            "--time-limit-ms",
        ];
        match self {
            Sub::Solve => PROBLEM.contains(&flag) || SOLVE.contains(&flag),
            Sub::Simulate => PROBLEM.contains(&flag),
            Sub::Presets => ["--json", "--help", "-h"].contains(&flag),
            Sub::Top => ["--help", "-h", "--version", "-V"].contains(&flag),
            Sub::Help | Sub::Unknown(_) => false,
        }
    }
}

/// The flags that take a value.
const VALUED: [&str; 8] = [
    "--task",
    "--problem",
    "--integrator",
    "--solver",
    "--out",
    "--multistart",
    "--settings",
    "--time-limit-ms",
];

/// A value as a case describes it; files, long strings and bytes are made
/// when the case runs, so that a failing case prints short.
#[derive(Clone, Debug)]
enum Arg {
    Text(&'static str),
    /// 20 000 characters.
    Long,
    /// Bytes that are not UTF-8.
    NotUtf8,
    /// A file of the fixture directory, which may be absent or a directory.
    Fixture(&'static str),
    /// A fresh file in the case's directory with this extension.
    Out(&'static str),
}

#[derive(Clone, Debug)]
enum Item {
    /// `--flag VALUE`, or `--flag=VALUE` when `joined`. `bad`: the value may
    /// be refused. `field`: what a refusal at this flag must also name (a
    /// JSON path, a field's name).
    Opt {
        flag: &'static str,
        value: Arg,
        joined: bool,
        bad: bool,
        field: Option<&'static str>,
    },
    /// `--flag` alone: a switch, or a valued flag missing its value.
    Switch(&'static str),
    /// A word that is none of the tool's flags.
    Stray(&'static str),
}

impl Item {
    fn flag(&self) -> Option<&'static str> {
        match self {
            Item::Opt { flag, .. } | Item::Switch(flag) => Some(flag),
            Item::Stray(_) => None,
        }
    }
}

#[derive(Clone, Debug)]
struct Case {
    sub: Sub,
    items: Vec<Item>,
}

impl Case {
    fn count(&self, flag: &str) -> usize {
        self.items.iter().filter(|i| i.flag() == Some(flag)).count()
    }

    /// Whether `item` may be what a refusal is about: its value may be bad,
    /// a valued flag is missing its value, the subcommand does not take the
    /// flag, the flag is repeated, or the word is unknown.
    fn hostile(&self, item: &Item) -> bool {
        match item {
            Item::Opt { flag, bad, .. } => *bad || !self.sub.accepts(flag) || self.count(flag) > 1,
            Item::Switch(flag) => {
                VALUED.contains(flag) || !self.sub.accepts(flag) || self.count(flag) > 1
            }
            Item::Stray(_) => true,
        }
    }

    /// The value of `flag`, if it is given once with one.
    fn value(&self, flag: &str) -> Option<&Arg> {
        if self.count(flag) != 1 {
            return None;
        }
        self.items.iter().find_map(|i| match i {
            Item::Opt { flag: f, value, .. } if *f == flag => Some(value),
            _ => None,
        })
    }

    /// Whether `flag` (a switch) is given and taken.
    fn switch(&self, flag: &str) -> bool {
        self.sub.accepts(flag)
            && self
                .items
                .iter()
                .any(|i| matches!(i, Item::Switch(f) if *f == flag))
    }
}

/// A case's words, its files named by their paths.
struct Resolved {
    args: Vec<OsString>,
    /// `--out`'s path, when given once with a value.
    out: Option<PathBuf>,
}

fn not_utf8() -> OsString {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        OsString::from_vec(vec![0xff, b'x', 0xfe])
    }
    #[cfg(not(unix))]
    {
        OsString::from("\u{fffd}x")
    }
}

fn resolve_arg(a: &Arg, fixtures: &Path, dir: &Path) -> OsString {
    match a {
        Arg::Text(s) => (*s).into(),
        Arg::Long => "x".repeat(20_000).into(),
        Arg::NotUtf8 => not_utf8(),
        Arg::Fixture(name) => fixtures.join(name).into(),
        Arg::Out(ext) => dir.join(format!("out.{ext}")).into(),
    }
}

fn resolve(case: &Case, fixtures: &Path, dir: &Path) -> Resolved {
    let mut args: Vec<OsString> = case.sub.word().map(OsString::from).into_iter().collect();
    for item in &case.items {
        match item {
            Item::Opt {
                flag,
                value,
                joined,
                ..
            } => {
                let v = resolve_arg(value, fixtures, dir);
                if *joined {
                    let mut w = OsString::from(format!("{flag}="));
                    w.push(v);
                    args.push(w);
                } else {
                    args.push(flag.into());
                    args.push(v);
                }
            }
            Item::Switch(flag) => args.push(flag.into()),
            Item::Stray(w) => args.push(w.into()),
        }
    }
    let out = case
        .value("--out")
        .map(|v| PathBuf::from(resolve_arg(v, fixtures, dir)));
    Resolved { args, out }
}

/// What a run left: its status (None when a signal ended it), stdout and
/// stderr.
#[derive(Debug)]
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Per-run limit: far above any capped case, so that only a hang meets it.
const DEADLINE: Duration = Duration::from_secs(30);

/// Runs the binary on `args` in `dir`, stdout and stderr to files there (a
/// pipe could fill and block a long message).
fn run(args: &[OsString], dir: &Path) -> Result<Run, String> {
    let (out_path, err_path) = (dir.join("stdout.txt"), dir.join("stderr.txt"));
    let out = std::fs::File::create(&out_path).unwrap();
    let err = std::fs::File::create(&err_path).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_spacetime"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .expect("the spacetime binary starts");
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("no exit within {DEADLINE:?}: a hang"));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let read = |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap()).into_owned();
    Ok(Run {
        code: status.code(),
        stdout: read(&out_path),
        stderr: read(&err_path),
    })
}

/// `s` with control characters escaped as the tool escapes values it echoes.
fn escaped(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// How a parse error (status 2) may quote a word: whole, or a long flag's
/// name before `=`.
fn quotes_word(msg: &str, word: &str) -> bool {
    let word = escaped(word);
    msg.contains(&format!("'{word}'"))
        || word.starts_with("--")
            && word
                .split_once('=')
                .is_some_and(|(name, _)| msg.contains(&format!("'{name}'")))
}

/// How a parse error may name `flag`: `'--task'`, `'--task <TASK>'`, or the
/// word `'--task=…'` (under `help`, which reads words as subcommands).
fn quotes_flag(msg: &str, flag: &str) -> bool {
    ["'", " <", "="]
        .iter()
        .any(|end| msg.contains(&format!("'{flag}{end}")))
}

/// Whether the one-line message `line` (status `code`) names a hostile
/// argument of `case`.
fn names_hostile(case: &Case, words: &[OsString], line: &str, code: i32) -> bool {
    let Some(msg) = line.strip_prefix("error: ") else {
        return false;
    };
    if code == 1 {
        // A refused value: the message begins with its flag, then ':' or
        // ' ' (`--problem FILE: …`), and carries the field the case knows.
        // A flag missing its value is refused at the word after it, when
        // that starts with `-` and is none of the tool's flags.
        return case.items.iter().any(|item| {
            let (flag, field) = match item {
                Item::Opt { flag, field, .. } => (flag, *field),
                Item::Switch(flag) => (flag, None),
                Item::Stray(_) => return false,
            };
            let at_flag = msg
                .strip_prefix(flag)
                .is_some_and(|rest| rest.starts_with(':') || rest.starts_with(' '));
            case.hostile(item) && at_flag && field.is_none_or(|f| msg.contains(f))
        });
    }
    // A parse error quotes a hostile flag, the word of a hostile item, or
    // an unknown subcommand.
    if let Sub::Unknown(w) = case.sub {
        if quotes_word(msg, w) {
            return true;
        }
    }
    let mut next = usize::from(case.sub.word().is_some());
    case.items.iter().any(|item| {
        let n = match item {
            Item::Opt { joined: false, .. } => 2,
            _ => 1,
        };
        let first = words[next].to_string_lossy().into_owned();
        next += n;
        case.hostile(item)
            && (item.flag().is_some_and(|f| quotes_flag(msg, f)) || quotes_word(msg, &first))
    })
}

/// Measures a converged solve must report as finite numbers.
const MEASURES: [&str; 5] = ["cost", "terminal_error", "violation", "kkt", "max_torque"];

fn is_success(status: &str) -> bool {
    status == "converged" || status == "converged-at-floor"
}

/// The JSON lines of a solve: one object per solver, each status and its
/// measures consistent.
fn check_solve_json(case: &Case, stdout: &str) -> Result<Vec<Value>, String> {
    let solvers = match case.value("--solver") {
        Some(Arg::Text("all")) => vec!["ddp", "ilqr", "adjoint", "sqp"],
        Some(Arg::Text(s)) => vec![*s],
        _ => vec!["ddp"],
    };
    let lines: Vec<&str> = stdout.lines().collect();
    if lines.len() != solvers.len() {
        return Err(format!(
            "{} JSON lines for {} solvers",
            lines.len(),
            solvers.len()
        ));
    }
    let mut out = Vec::new();
    for (line, solver) in lines.iter().zip(solvers) {
        let v: Value = serde_json::from_str(line).map_err(|e| format!("not JSON ({e}): {line}"))?;
        let status = v["status"].as_str().ok_or(format!("no status: {v}"))?;
        if v["solver"] != solver {
            return Err(format!("solver {} for {solver}", v["solver"]));
        }
        if is_success(status) {
            for k in MEASURES {
                if !v[k].as_f64().is_some_and(f64::is_finite) {
                    return Err(format!("{status} with {k} = {}: {v}", v[k]));
                }
            }
        }
        if status == "converged" {
            let (kkt, tol) = (v["kkt"].as_f64(), v["kkt_tolerance"].as_f64());
            if !matches!((kkt, tol), (Some(k), Some(t)) if k <= t) {
                return Err(format!("converged above its kkt tolerance: {v}"));
            }
        }
        out.push(v);
    }
    Ok(out)
}

/// The `--out` files of a successful solve: `path` itself, or one per
/// solver with `--solver all`.
fn check_out_files(case: &Case, path: &Path) -> Result<(), String> {
    let files: Vec<PathBuf> = if matches!(case.value("--solver"), Some(Arg::Text("all"))) {
        let stem = path.file_stem().unwrap().to_str().unwrap();
        let ext = path.extension().unwrap().to_str().unwrap();
        ["ddp", "ilqr", "adjoint", "sqp"]
            .iter()
            .map(|s| path.with_file_name(format!("{stem}.{s}.{ext}")))
            .collect()
    } else {
        vec![path.to_path_buf()]
    };
    for f in files {
        let text = std::fs::read_to_string(&f).map_err(|e| format!("{}: {e}", f.display()))?;
        let csv = f.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let ok = if csv {
            text.starts_with("t,q1,")
        } else {
            serde_json::from_str::<Value>(&text).is_ok_and(|v| v["u"].is_array())
        };
        if !ok {
            return Err(format!("{} is not a trajectory", f.display()));
        }
    }
    Ok(())
}

/// Everything the run of `case` (as `r`) must satisfy; the reason if not.
fn judge(case: &Case, r: &Resolved, run: &Run) -> Result<(), String> {
    if run.stderr.contains("panicked") || run.code == Some(101) {
        return Err("a panic".into());
    }
    let code = run.code.ok_or("ended by a signal")?;
    let help = case.sub == Sub::Help
        || ["--help", "-h", "--version", "-V"]
            .iter()
            .any(|f| case.switch(f));
    // A bare `spacetime` prints its help on stderr, as clap does.
    if case.sub == Sub::Top && case.items.is_empty() {
        return match (code, run.stderr.contains("Usage: spacetime <COMMAND>")) {
            (2, true) => Ok(()),
            _ => Err(format!("bare invocation: status {code}")),
        };
    }
    match code {
        0 => {
            if !run.stderr.is_empty() {
                return Err(format!("stderr on success: {}", run.stderr));
            }
            if run.stdout.is_empty() {
                return Err("nothing on stdout on success".into());
            }
            if help {
                return Ok(());
            }
            let json = case.switch("--json") && case.count("--json") == 1;
            match case.sub {
                Sub::Solve if json => {
                    let lines = check_solve_json(case, &run.stdout)?;
                    let last = lines.last().expect("one line at least");
                    if !is_success(last["status"].as_str().unwrap_or("")) {
                        return Err(format!("status 0 after {}", last["status"]));
                    }
                }
                Sub::Solve if !run.stdout.contains(": converged") => {
                    return Err("status 0 without a converged solve".into());
                }
                Sub::Simulate if json => {
                    let v: Value = serde_json::from_str(run.stdout.trim())
                        .map_err(|e| format!("simulate --json: {e}"))?;
                    for k in ["cost", "terminal_error", "max_torque"] {
                        if !v[k].as_f64().is_some_and(f64::is_finite) {
                            return Err(format!("simulate reported {k} = {}", v[k]));
                        }
                    }
                }
                Sub::Presets if json => {
                    let v: Value = serde_json::from_str(run.stdout.trim())
                        .map_err(|e| format!("presets --json: {e}"))?;
                    if v.as_array().is_none_or(|a| a.is_empty()) {
                        return Err(format!("presets --json: {v}"));
                    }
                }
                _ => {}
            }
            if case.sub == Sub::Solve {
                if let Some(path) = &r.out {
                    check_out_files(case, path)?;
                }
            }
            Ok(())
        }
        1 | 2 => {
            let line = run
                .stderr
                .strip_suffix('\n')
                .filter(|l| !l.contains('\n'))
                .ok_or(format!("not one line on stderr: {:?}", run.stderr))?;
            if code == 1 {
                if let Some(status) = line.strip_prefix("error: solver ended with status ") {
                    if is_success(status) {
                        return Err(format!("failed after {status}"));
                    }
                    if case.switch("--json") && case.sub == Sub::Solve {
                        let lines = check_solve_json(case, &run.stdout)?;
                        let last = &lines.last().expect("one line at least")["status"];
                        if last != status {
                            return Err(format!("the message says {status}, the JSON {last}"));
                        }
                    }
                    return Ok(());
                }
            }
            if !names_hostile(case, &r.args, line, code) {
                return Err(format!("the message names no hostile argument: {line}"));
            }
            // A refusal comes before anything is solved, except a file
            // `--out` cannot write.
            let late = line.starts_with("error: --out ") && line.contains("cannot write");
            if !late && !run.stdout.is_empty() {
                return Err(format!("output before the refusal: {}", run.stdout));
            }
            Ok(())
        }
        _ => Err(format!("status {code}")),
    }
}

/// A scratch directory under the system's temporary directory, removed
/// when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!(
            "spacetime-hostile-cli-{tag}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    /// Problem files, valid and not, and a directory named like a file.
    fn fixtures(&self) -> PathBuf {
        let dir = self.0.join("fixtures");
        std::fs::create_dir_all(dir.join("isdir.json")).unwrap();
        let seed = serde_json::to_value(spacetime::presets::preset("seed").unwrap()).unwrap();
        let with = |edit: fn(&mut Value)| {
            let mut p = seed.clone();
            edit(&mut p);
            p.to_string()
        };
        let files: [(&str, String); 11] = [
            ("seed.json", seed.to_string()),
            ("empty.json", String::new()),
            ("malformed.json", "{\"chain\": ".into()),
            ("array.json", "[1, 2]".into()),
            ("deep.json", "[".repeat(100_000)),
            ("steps_text.json", with(|p| p["steps"] = json!("x"))),
            ("zero_steps.json", with(|p| p["steps"] = json!(0))),
            ("huge_steps.json", with(|p| p["steps"] = json!(1e18))),
            (
                "unknown_field.json",
                with(|p| p["torque_limits"] = json!([1, 1])),
            ),
            (
                "bad_mass.json",
                with(|p| p["chain"]["links"][0]["mass"] = json!(-1)),
            ),
            ("overflow.json", with(|p| p["pd"]["kp"] = json!(1e300))),
        ];
        for (name, text) in files {
            std::fs::write(dir.join(name), text).unwrap();
        }
        dir
    }

    /// A fresh, empty directory for one run.
    fn case_dir(&self) -> PathBuf {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = self
            .0
            .join(format!("case{}", N.fetch_add(1, Ordering::Relaxed)));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

// ---- the generator --------------------------------------------------------

/// Hostile values for any flag.
fn generic() -> Vec<Arg> {
    use Arg::Text as T;
    vec![
        T(""),
        T("NaN"),
        T("nan"),
        T("inf"),
        T("-inf"),
        T("-1"),
        T("0"),
        T("-0"),
        T("1e18"),
        T("1.5"),
        T("1e309"),
        T("18446744073709551616"),
        T("+2"),
        T(" 3"),
        T("0x10"),
        T("ünïcødé→∞ 🚀"),
        T("a\nb"),
        T("\u{1b}[31m"),
        T("{}"),
        T("null"),
        T("-x"),
        // A flag as the value: the flag before it is missing its value.
        T("--json"),
        Arg::Long,
        Arg::NotUtf8,
    ]
}

/// The cap on solver work in valid settings: a few iterations, or enough
/// for the two-link tasks to converge.
const CAP: &str =
    r#"{"ddp":{"max_iterations":3},"adjoint":{"max_iterations":3},"sqp":{"max_iterations":3}}"#;
const CAP_CONVERGE: &str = r#"{"ddp":{"max_iterations":60},"adjoint":{"max_iterations":200},"sqp":{"max_iterations":30},"time_limit_ms":200}"#;

/// `flag`'s valid values, and its hostile ones with the field a refusal
/// must name.
fn values(flag: &'static str) -> (Vec<Arg>, Vec<(Arg, Option<&'static str>)>) {
    use Arg::{Fixture as F, Out as O, Text as T};
    let hostile = |extra: Vec<(Arg, Option<&'static str>)>| {
        let mut v: Vec<_> = generic().into_iter().map(|a| (a, None)).collect();
        v.extend(extra);
        v
    };
    match flag {
        "--task" => (
            ["seed", "swingup2", "chain5", "seed_limited"].map(T).into(),
            hostile(vec![(T("SEED"), None), (T("seed "), None)]),
        ),
        "--problem" => (
            vec![F("seed.json")],
            hostile(vec![
                (F("missing.json"), None),
                (F("isdir.json"), None),
                (F("empty.json"), None),
                (F("malformed.json"), None),
                (F("array.json"), None),
                (F("deep.json"), None),
                (F("steps_text.json"), Some("steps")),
                (F("zero_steps.json"), Some("steps")),
                (F("huge_steps.json"), Some("steps")),
                (F("unknown_field.json"), Some("torque_limits")),
                (F("bad_mass.json"), Some("mass")),
                (F("overflow.json"), Some("pd.kp")),
            ]),
        ),
        "--integrator" => (
            ["euler", "semi-implicit", "rk4"].map(T).into(),
            hostile(vec![(T("RK4"), None), (T("leapfrog"), None)]),
        ),
        "--solver" => (
            ["ddp", "ilqr", "adjoint", "sqp", "all"].map(T).into(),
            hostile(vec![
                (T("DDP"), None),
                (T("newton"), None),
                (T("ddp,sqp"), None),
            ]),
        ),
        "--out" => (
            vec![O("csv"), O("json"), O("CSV"), O("Json")],
            hostile(vec![
                (T("x.txt"), None),
                (T(".json"), None),
                (T("no/such/dir/x.json"), None),
                (F("isdir.json"), None),
            ]),
        ),
        "--multistart" => (
            ["1", "2", "3"].map(T).into(),
            hostile(vec![(T("65"), None), (T("100000000"), None)]),
        ),
        "--settings" => (
            vec![T(CAP), T(CAP_CONVERGE)],
            hostile(vec![
                (T("{"), None),
                (T("[]"), None),
                (T(r#"{"ddp":{"max_iterations":3}} x"#), None),
                (T(r#"{"max_iterations":3}"#), Some("max_iterations")),
                (
                    T(r#"{"ddp":{"max_iterations":-1}}"#),
                    Some("ddp.max_iterations"),
                ),
                (
                    T(r#"{"ddp":{"max_iterations":1e18}}"#),
                    Some("ddp.max_iterations"),
                ),
                (T(r#"{"sqp":{"tolerance":"NaN"}}"#), Some("sqp.tolerance")),
                (T(r#"{"sqp":{"tolerance":-1}}"#), Some("sqp.tolerance")),
                (T(r#"{"time_limit_ms":0}"#), Some("time_limit_ms")),
                (T(r#"{"ddp":[]}"#), Some("ddp")),
                (T(r#"{"adjoint":{"memroy":10}}"#), Some("adjoint.memroy")),
                (T(r#"{"time_limit_ms":null}"#), None),
            ]),
        ),
        "--time-limit-ms" => (
            ["200", "100", "2e2"].map(T).into(),
            hostile(vec![
                (T("1e-300"), Some("time_limit_ms")),
                (T("5e-324"), Some("time_limit_ms")),
            ]),
        ),
        _ => unreachable!("{flag} takes no value"),
    }
}

fn valid(flag: &'static str) -> BoxedStrategy<Item> {
    let (ok, _) = values(flag);
    (prop::sample::select(ok), any::<bool>())
        .prop_map(move |(value, joined)| Item::Opt {
            flag,
            value,
            joined,
            bad: false,
            field: None,
        })
        .boxed()
}

/// `flag` with a valid value, a hostile one, or none: the more often, the
/// higher `level` (0: always valid).
fn option(flag: &'static str, level: u32) -> BoxedStrategy<Item> {
    if level == 0 {
        return valid(flag);
    }
    let (_, bad) = values(flag);
    let hostile =
        (prop::sample::select(bad), any::<bool>()).prop_map(move |((value, field), joined)| {
            Item::Opt {
                flag,
                value,
                joined,
                bad: true,
                field,
            }
        });
    prop_oneof![
        8 => valid(flag),
        2 * level => hostile,
        level => Just(Item::Switch(flag)),
    ]
    .boxed()
}

fn sub() -> impl Strategy<Value = Sub> {
    prop_oneof![
        8 => Just(Sub::Solve),
        3 => Just(Sub::Simulate),
        1 => Just(Sub::Presets),
        1 => Just(Sub::Help),
        1 => Just(Sub::Top),
        1 => prop::sample::select(vec!["solv", "", "SOLVE", "ünï", "--json", "simulate "])
            .prop_map(Sub::Unknown),
    ]
}

/// Up to `level` (at most 2) of: an unknown word, a help or version flag,
/// or a valued flag with a valid value (foreign to the subcommand, or a
/// repeat).
fn extras(level: u32) -> BoxedStrategy<Vec<Item>> {
    if level == 0 {
        return Just(Vec::new()).boxed();
    }
    let extra = prop_oneof![
        prop::sample::select(vec![
            "--frobnicate",
            "--Task",
            "--time_limit_ms",
            "--multi-start",
            "-t",
            "---task",
            "-",
            "ünï",
            "--frob=1",
            "--json=true",
        ])
        .prop_map(Item::Stray),
        prop::sample::select(vec!["--help", "-h", "--version", "-V", "--json"])
            .prop_map(Item::Switch),
        prop::sample::select(VALUED.to_vec()).prop_flat_map(valid),
    ];
    prop::collection::vec(extra, 0..=level.min(2) as usize).boxed()
}

/// Each flag of `flags` with probability `p`, as [`option`] at `level`.
fn some_of(flags: &[&'static str], p: f64, level: u32) -> impl Strategy<Value = Vec<Item>> {
    flags
        .iter()
        .map(|&f| {
            let s = if f == "--json" {
                Just(Item::Switch(f)).boxed()
            } else {
                option(f, level)
            };
            prop::option::weighted(p, s)
        })
        .collect::<Vec<_>>()
        .prop_map(|v| v.into_iter().flatten().collect())
}

/// A solve's cap: valid settings (any time limit), or a valid time limit
/// (any settings).
fn caps(level: u32) -> impl Strategy<Value = Vec<Item>> {
    let limit = prop::option::weighted(0.6, option("--time-limit-ms", level));
    let settings = prop::option::weighted(0.8, option("--settings", level));
    prop_oneof![
        (valid("--settings"), limit)
            .prop_map(|(s, t)| [Some(s), t].into_iter().flatten().collect()),
        (settings, valid("--time-limit-ms"))
            .prop_map(|(s, t)| [s, Some(t)].into_iter().flatten().collect()),
    ]
}

/// A case: a subcommand and its items in random order, at a hostility
/// level of 0 (every value valid: the tool runs), 1 (now and then a hostile
/// value or word) or 3 (often several).
fn case() -> impl Strategy<Value = Case> {
    let level = prop_oneof![3 => Just(0u32), 4 => Just(1u32), 3 => Just(3u32)];
    (sub(), level).prop_flat_map(|(sub, level)| {
        const SOLVE: [&str; 6] = [
            "--task",
            "--problem",
            "--integrator",
            "--solver",
            "--out",
            "--multistart",
        ];
        let own = match sub {
            Sub::Solve => (
                some_of(&SOLVE, 0.4, level),
                some_of(&["--json"], 0.6, level),
                caps(level),
            )
                .prop_map(|(a, b, c)| [a, b, c].concat())
                .boxed(),
            Sub::Simulate => (
                some_of(&["--task", "--problem", "--integrator"], 0.5, level),
                some_of(&["--json"], 0.6, level),
            )
                .prop_map(|(a, b)| [a, b].concat())
                .boxed(),
            _ => some_of(&["--json"], 0.5, level).boxed(),
        };
        (own, extras(level)).prop_flat_map(move |(own, extra)| {
            Just([own, extra].concat())
                .prop_shuffle()
                .prop_map(move |items| Case { sub, items })
        })
    })
}

fn config() -> Config {
    Config {
        // A fixed seed: the same cases on every run, so that CI is
        // repeatable; PROPTEST_CASES raises the count for a longer search.
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(64),
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x5EED),
        ..Config::default()
    }
}

#[test]
fn random_command_lines() {
    let scratch = Scratch::new("random");
    let fixtures = scratch.fixtures();
    let mut runner = TestRunner::new(config());
    let result = runner.run(&case(), |case| {
        let dir = scratch.case_dir();
        let r = resolve(&case, &fixtures, &dir);
        let outcome = run(&r.args, &dir).and_then(|run| {
            judge(&case, &r, &run).map_err(|why| format!("{why}\nstderr: {}", run.stderr))
        });
        let _ = std::fs::remove_dir_all(&dir);
        outcome.map_err(|why| TestCaseError::fail(format!("{:?}: {why}", r.args)))
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

// ---- the checker on known answers ------------------------------------------

fn opt(flag: &'static str, value: &'static str, bad: bool) -> Item {
    Item::Opt {
        flag,
        value: Arg::Text(value),
        joined: false,
        bad,
        field: None,
    }
}

fn failed(code: i32, stderr: &str) -> Run {
    Run {
        code: Some(code),
        stdout: String::new(),
        stderr: stderr.into(),
    }
}

/// The checker refuses wrong answers: a message that does not name the
/// hostile flag (or names only a valid one), one on several lines, a panic,
/// a signal, an unknown status, and a success reporting a non-finite
/// measure as converged.
#[test]
fn the_checker_rejects_wrong_answers() {
    let dir = Path::new("/nonexistent");
    let case = Case {
        sub: Sub::Solve,
        items: vec![opt("--multistart", "0", true), opt("--task", "seed", false)],
    };
    let r = resolve(&case, dir, dir);
    let right = "error: --multistart: multistart count 0 is outside 1..=64\n";
    judge(&case, &r, &failed(1, right)).unwrap();
    for wrong in [
        failed(1, "error: multistart count 0 is outside 1..=64\n"),
        failed(1, "error: --task: multistart count 0 is outside 1..=64\n"),
        failed(1, "error: --multistart: count 0\nis outside 1..=64\n"),
        failed(2, "error: unexpected argument '-1' found\n"),
        failed(101, "thread 'main' panicked at src/bin/spacetime.rs:1:1\n"),
        failed(3, right),
        Run {
            code: None,
            stdout: String::new(),
            stderr: String::new(),
        },
        Run {
            code: Some(1),
            stdout: "J = 1\n".into(),
            stderr: right.into(),
        },
    ] {
        assert!(judge(&case, &r, &wrong).is_err(), "{wrong:?} was accepted");
    }
    // A refused JSON field must be named by its path.
    let case = Case {
        sub: Sub::Solve,
        items: vec![Item::Opt {
            flag: "--settings",
            value: Arg::Text(r#"{"sqp":{"tolerance":-1}}"#),
            joined: false,
            bad: true,
            field: Some("sqp.tolerance"),
        }],
    };
    let r = resolve(&case, dir, dir);
    let named = "error: --settings: setting sqp.tolerance = -1 is invalid\n";
    judge(&case, &r, &failed(1, named)).unwrap();
    assert!(judge(
        &case,
        &r,
        &failed(1, "error: --settings: a value is invalid\n")
    )
    .is_err());
    // A success must report converged measures as finite.
    let case = Case {
        sub: Sub::Solve,
        items: vec![Item::Switch("--json"), opt("--settings", CAP, false)],
    };
    let r = resolve(&case, dir, dir);
    let line = |cost: Value| {
        json!({"solver": "ddp", "status": "converged", "cost": cost, "terminal_error": 0.0,
               "violation": 0.0, "kkt": 1e-9, "kkt_tolerance": 1e-8, "max_torque": 1.0})
    };
    let ok = |v: Value| Run {
        code: Some(0),
        stdout: format!("{v}\n"),
        stderr: String::new(),
    };
    judge(&case, &r, &ok(line(json!(1.0)))).unwrap();
    assert!(judge(&case, &r, &ok(line(Value::Null))).is_err());
    let mut above = line(json!(1.0));
    above["kkt"] = json!(1e-3);
    assert!(judge(&case, &r, &ok(above)).is_err());
    // A failure must match the status the JSON reports.
    let mut limit = line(json!(1.0));
    limit["status"] = json!("iteration-limit");
    let mismatch = Run {
        code: Some(1),
        stdout: format!("{limit}\n"),
        stderr: "error: solver ended with status time-limit\n".into(),
    };
    assert!(judge(&case, &r, &mismatch).is_err());
}

// ---- the defects the property test found, each as its exact case -----------

/// `spacetime ARGS` in a scratch directory: its status and its one-line
/// message (failing if stderr is not exactly one line).
fn message(scratch: &Scratch, args: &[OsString]) -> (Option<i32>, String) {
    let dir = scratch.case_dir();
    let run = run(args, &dir).unwrap();
    assert!(!run.stderr.contains("panicked"), "{args:?}: {}", run.stderr);
    let line = run
        .stderr
        .strip_suffix('\n')
        .filter(|l| !l.contains('\n'))
        .unwrap_or_else(|| panic!("{args:?}: not one line: {:?}", run.stderr));
    (run.code, line.to_string())
}

fn words(args: &[&str]) -> Vec<OsString> {
    args.iter().map(OsString::from).collect()
}

/// Runs `args` and asserts its status and the start of its one line.
fn expect(scratch: &Scratch, args: &[OsString], code: i32, start: &str) {
    let (got, line) = message(scratch, args);
    assert_eq!(got, Some(code), "{args:?}: {line}");
    assert!(line.starts_with(start), "{args:?}: {line}");
}

/// Refused values and files are named at their flag: a problem file that
/// cannot be read, or whose content is invalid, an `--out` file that cannot
/// be written, and every unknown name or count.
#[test]
fn a_refused_value_begins_with_its_flag() {
    let scratch = Scratch::new("flags");
    let fx = scratch.fixtures();
    let file = |name: &str| fx.join(name).to_str().unwrap().to_string();
    let (missing, zero) = (file("missing.json"), file("zero_steps.json"));
    let refused = |args: &[&str], start: &str| expect(&scratch, &words(args), 1, start);
    refused(
        &["solve", "--problem", &missing],
        &format!("error: --problem {missing}: cannot read: "),
    );
    refused(
        &["solve", "--problem", &zero],
        &format!("error: --problem {zero}: steps N = 0 is outside"),
    );
    refused(
        &["solve", "--settings", CAP, "--out", "no/such/dir/x.json"],
        "error: --out no/such/dir/x.json: cannot write: ",
    );
    refused(
        &["solve", "--task", "nope"],
        "error: --task: unknown task 'nope'",
    );
    refused(
        &["solve", "--solver", "newton"],
        "error: --solver: unknown solver",
    );
    refused(
        &["simulate", "--integrator", "leapfrog"],
        "error: --integrator: unknown integrator",
    );
    refused(
        &["solve", "--multistart", "0"],
        "error: --multistart: multistart count 0 is outside 1..=64",
    );
}

/// A value that starts with `-` is read as the value of the flag before
/// it, unless it is one of the tool's flags (then that flag is missing its
/// value): `--time-limit-ms -inf` is refused at `--time-limit-ms`, not as an
/// unknown short flag `-i`.
#[test]
fn a_value_starting_with_a_hyphen_is_its_flags() {
    let scratch = Scratch::new("hyphen");
    let check = |args: &[&str], code, start: &str| expect(&scratch, &words(args), code, start);
    check(
        &["solve", "--time-limit-ms", "-1"],
        1,
        "error: --time-limit-ms: setting time_limit_ms = -1",
    );
    check(
        &["solve", "--time-limit-ms", "-inf"],
        1,
        "error: --time-limit-ms: setting time_limit_ms = -inf",
    );
    check(
        &["solve", "--multistart", "-1"],
        2,
        "error: invalid value '-1' for '--multistart <MULTISTART>'",
    );
    check(
        &["solve", "--task", "-x"],
        1,
        "error: --task: unknown task '-x'",
    );
    check(
        &["solve", "--settings", "-1"],
        1,
        "error: --settings: settings must be a JSON object",
    );
    check(
        &["solve", "--multistart", "--solver", "ddp"],
        2,
        "error: a value is required for '--multistart <MULTISTART>'",
    );
}

/// A value that is not UTF-8 is refused at its flag, not as "invalid UTF-8
/// was detected in one or more arguments".
#[test]
fn a_value_that_is_not_utf8_is_refused_at_its_flag() {
    let scratch = Scratch::new("utf8");
    for flag in [
        "--task",
        "--solver",
        "--settings",
        "--multistart",
        "--time-limit-ms",
    ] {
        let args = vec!["solve".into(), flag.into(), not_utf8()];
        let (code, line) = message(&scratch, &args);
        assert_eq!(code, Some(2), "{flag}: {line}");
        assert!(
            line.contains(&format!("for '{flag} <")) && line.ends_with("not valid UTF-8"),
            "{flag}: {line}"
        );
    }
}

/// Every failure is one line: a parse error without clap's usage and help
/// hint, and a value with a newline or an escape echoed escaped.
#[test]
fn a_failure_is_one_line() {
    let scratch = Scratch::new("line");
    let check = |args: &[&str], code, start: &str| expect(&scratch, &words(args), code, start);
    check(
        &["solve", "--frobnicate"],
        2,
        "error: unexpected argument '--frobnicate' found",
    );
    check(
        &["solve", "--task", "seed", "--task", "seed"],
        2,
        "error: the argument '--task <TASK>' cannot be used multiple times",
    );
    check(
        &["solve", "--task", "a\nb"],
        1,
        "error: --task: unknown task 'a\\nb'",
    );
    check(
        &["solve", "--multistart", "1\n2"],
        2,
        "error: invalid value '1\\n2' for '--multistart <MULTISTART>'",
    );
    check(
        &["solve", "--solver", "\u{1b}[31m"],
        1,
        "error: --solver: unknown solver '\\u{1b}[31m'",
    );
}

/// A bare `spacetime` prints its usage on stderr with status 2, as clap
/// does.
#[test]
fn a_bare_invocation_prints_the_usage() {
    let scratch = Scratch::new("bare");
    let r = run(&[], &scratch.case_dir()).unwrap();
    assert_eq!(r.code, Some(2), "{r:?}");
    assert!(r.stderr.contains("Usage: spacetime <COMMAND>"), "{r:?}");
}
