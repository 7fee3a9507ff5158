//! Command line: simulate the PD guess or solve a task with any solver.
//!
//! ```text
//! spacetime simulate --task seed [--integrator rk4] [--json]
//! spacetime solve --task seed --solver ddp [--json] [--out traj.csv] [--multistart 8 | --init traj.json]
//!                 [--settings JSON] [--time-limit-ms MS]
//! spacetime presets
//! ```
//!
//! Exit status: 0 on success; 1 when an argument's value is refused (the
//! message starts with its flag, `--task: …`, `--problem FILE: …`) or the
//! (last) solve does not converge; 2 for a command line clap cannot parse
//! (an unknown flag, a missing or unparsable value, a repeated flag). Every
//! failure is one line on stderr, control characters in echoed values
//! escaped; only a bare `spacetime` prints its whole help there (status 2).

#[cfg(not(target_arch = "wasm32"))]
mod cli {
    /// `println!` that ends the process quietly (status 0, as ripgrep does)
    /// once stdout is closed, e.g. by `spacetime solve … | head`, where
    /// `println!` panics; any other write error is reported and fails.
    macro_rules! out {
        ($($arg:tt)*) => {{
            use std::io::Write as _;
            if let Err(e) = writeln!(std::io::stdout().lock(), $($arg)*) {
                if e.kind() == std::io::ErrorKind::BrokenPipe {
                    std::process::exit(0);
                }
                eprintln!("error: cannot write to stdout: {e}");
                std::process::exit(1);
            }
        }};
    }

    use clap::builder::{OsStringValueParser, TypedValueParser};
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    use clap::{CommandFactory, Parser, Subcommand};
    use serde_json::json;
    use spacetime::export;
    use spacetime::presets::{catalogue, preset, PRESETS};
    use spacetime::problem::{Ocp, Problem};
    use spacetime::solver::multistart::{multistart, start_guess, DEFAULT_AMPLITUDE};
    use spacetime::solver::pd::{check_guess, pd_guess};
    use spacetime::solver::{
        solve_warm, IterationReport, Settings, SolveResult, SolverKind, Status,
    };
    use std::ffi::OsString;
    use std::path::{Path, PathBuf};
    use std::process::ExitCode;

    #[derive(Parser)]
    #[command(
        name = "spacetime",
        version,
        about = "Minimum-effort motion of a planar arm"
    )]
    struct Cli {
        #[command(subcommand)]
        command: Command,
    }

    /// A `T` parsed from an argument's text. Invalid UTF-8 is refused as an
    /// invalid value of its flag (clap's own `String` and number parsers
    /// report it without naming the flag).
    fn parsed<T>() -> impl TypedValueParser<Value = T>
    where
        T: std::str::FromStr + Clone + Send + Sync + 'static,
        T::Err: Into<Box<dyn std::error::Error + Send + Sync>>,
    {
        OsStringValueParser::new().try_map(
            |s| -> Result<T, Box<dyn std::error::Error + Send + Sync>> {
                let s = s.into_string().map_err(|_| "not valid UTF-8")?;
                s.parse::<T>().map_err(Into::into)
            },
        )
    }

    #[derive(clap::Args)]
    struct ProblemArgs {
        /// Task preset (see `spacetime presets`).
        #[arg(long, default_value = "seed", value_parser = parsed::<String>())]
        task: String,
        /// A problem as JSON (the serde form of `Problem`); overrides --task.
        #[arg(long)]
        problem: Option<std::path::PathBuf>,
        /// Integrator: euler, semi-implicit or rk4 (default: the task's, euler).
        #[arg(long, value_parser = parsed::<String>())]
        integrator: Option<String>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    }

    #[derive(Subcommand)]
    enum Command {
        /// Roll out the PD initial guess and print terminal error and J.
        Simulate {
            #[command(flatten)]
            p: ProblemArgs,
        },
        /// Solve a task: per-iteration table, then the result.
        Solve {
            #[command(flatten)]
            p: ProblemArgs,
            /// ddp, ilqr, adjoint, sqp, or all.
            #[arg(long, default_value = "ddp", value_parser = parsed::<String>())]
            solver: String,
            /// Write the trajectory (t, q, q̇, u) to FILE: .csv or .json (any
            /// case); with --solver all, one file per solver, FILE.ddp.json, ….
            #[arg(long)]
            out: Option<std::path::PathBuf>,
            /// Solve from K perturbed initial guesses (in parallel) and keep the best.
            #[arg(long, value_parser = parsed::<usize>(), conflicts_with = "init")]
            multistart: Option<usize>,
            /// Start from a trajectory file that --out wrote (JSON; its
            /// controls, states and multipliers) instead of the PD guess.
            #[arg(long)]
            init: Option<std::path::PathBuf>,
            /// Solver settings as JSON (the serde form of `Settings`).
            #[arg(long, value_parser = parsed::<String>())]
            settings: Option<String>,
            /// Wall-clock limit of each solve, ms (overrides the settings'
            /// `time_limit_ms`); past it the solve ends as `time-limit`.
            #[arg(long, value_parser = parsed::<f64>())]
            time_limit_ms: Option<f64>,
        },
        /// List the task presets (with --json: each with its full problem).
        Presets {
            #[arg(long)]
            json: bool,
        },
    }

    /// The problem of `--problem` or `--task`: its name, the discretised
    /// problem, and the flag it came from with its value (`--task seed`,
    /// `--problem p.json`), which begins any error about its content.
    fn load(p: &ProblemArgs) -> Result<(String, Ocp, String), String> {
        let (name, mut problem, from) = match &p.problem {
            Some(path) => {
                let from = format!("--problem {}", path.display());
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("{from}: cannot read: {e}"))?;
                let prob = Problem::from_json(&text).map_err(|e| format!("{from}: {e}"))?;
                (path.display().to_string(), prob, from)
            }
            None => {
                let prob = preset(&p.task).map_err(|e| format!("--task: {e}"))?;
                (p.task.clone(), prob, format!("--task {}", p.task))
            }
        };
        if let Some(i) = &p.integrator {
            problem.integrator = i
                .parse()
                .map_err(|e: spacetime::error::ProblemError| format!("--integrator: {e}"))?;
        }
        let ocp = problem.discretise().map_err(|e| format!("{from}: {e}"))?;
        Ok((name, ocp, from))
    }

    /// Terminal error when the solver's controls are re-simulated open loop
    /// from x₀: on ill-conditioned problems (chain5, explicit Euler) rounding
    /// is amplified along the horizon, so this can be far larger than the
    /// error of the solver's own trajectory.
    fn open_loop_error(ocp: &Ocp, r: &SolveResult) -> f64 {
        let mut t = r.trajectory.clone();
        t.rollout(ocp);
        ocp.terminal_error(&t.xs)
    }

    /// The result's [`Summary`](spacetime::solver::Summary) with what only
    /// the CLI knows: the task, the integrator, the open-loop error, the
    /// phases, the inequality violation and the iteration rate.
    fn summary(task: &str, ocp: &Ocp, r: &SolveResult) -> serde_json::Value {
        let mut v = serde_json::to_value(&r.summary).expect("a summary is plain data");
        let extra = json!({
            "task": task,
            "integrator": ocp.model.integrator().name(),
            "open_loop_terminal_error": open_loop_error(ocp, r),
            // The contact schedule (one phase for an arm) and the largest
            // excess over an inequality: torque bounds, obstacle margins,
            // ground clearance and contact forces.
            "phases": ocp.phases().iter().map(|(name, steps)| json!({ "name": name, "steps": steps })).collect::<Vec<_>>(),
            "inequality_violation": ocp.inequality_violation(&r.trajectory.xs, &r.trajectory.us),
            "iterations_per_s": if r.solve_ms > 0.0 { r.iterations as f64 / (r.solve_ms * 1e-3) } else { 0.0 },
        });
        if let (Some(v), serde_json::Value::Object(extra)) = (v.as_object_mut(), extra) {
            v.extend(extra);
        }
        v
    }

    fn print_row(r: &IterationReport) {
        out!(
            "{:>5} {:>14.6e} {:>11.3e} {:>11.3e} {:>8.4} {:>10.2e} {:>10.2}",
            r.iteration,
            r.cost,
            r.violation,
            r.kkt,
            r.step,
            r.regularization,
            r.elapsed_ms
        );
    }

    /// Whether `--out` names a CSV (else JSON) file, by its extension in
    /// any case; other extensions are refused before anything is solved.
    fn is_csv(path: &Path) -> Result<bool, String> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
        {
            Some(e) if e == "csv" => Ok(true),
            Some(e) if e == "json" => Ok(false),
            _ => Err(format!(
                "--out {}: use a .csv or .json file",
                path.display()
            )),
        }
    }

    /// Where one solver's trajectory goes: `--out` itself for one solver,
    /// `f.ddp.json`, `f.sqp.json`, … for `--solver all`.
    fn out_path(path: &Path, solver: &str, several: bool) -> PathBuf {
        if !several {
            return path.to_path_buf();
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("json");
        path.with_file_name(format!("{stem}.{solver}.{ext}"))
    }

    fn write_out(path: &Path, r: &SolveResult, ocp: &Ocp) -> Result<(), String> {
        let text = if is_csv(path)? {
            export::csv(&r.trajectory, ocp.dt())
        } else {
            export::json(ocp, &r.trajectory, r.multipliers.as_ref())
        }
        .map_err(|e| format!("--out {}: {e}", path.display()))?;
        std::fs::write(path, text)
            .map_err(|e| format!("--out {}: cannot write: {e}", path.display()))
    }

    fn run(cli: Cli) -> Result<(), String> {
        match cli.command {
            Command::Presets { json } => {
                if json {
                    out!(
                        "{}",
                        serde_json::to_string(&catalogue()).expect("presets are plain data")
                    );
                } else {
                    for (name, what) in PRESETS {
                        out!("{name:<14} {what}");
                    }
                }
            }
            Command::Simulate { p } => {
                let (task, ocp, from) = load(&p)?;
                let g = pd_guess(&ocp, ocp.pd);
                check_guess(&ocp, &g).map_err(|e| format!("{from}: {e}"))?;
                let cost = ocp.cost(&g.xs, &g.us);
                let err = ocp.terminal_error(&g.xs);
                if p.json {
                    out!(
                        "{}",
                        json!({"task": task, "integrator": ocp.model.integrator().name(),
                           "cost": cost, "terminal_error": err, "max_torque": g.max_torque(),
                           "steps": ocp.steps, "dt": ocp.dt()})
                    );
                } else {
                    out!(
                        "task {task}: PD guess (K_p = {}, K_v = {}), {} steps of {} s, {}",
                        ocp.pd.kp,
                        ocp.pd.kv,
                        ocp.steps,
                        ocp.dt(),
                        ocp.model.integrator().name()
                    );
                    out!(
                        "J = {cost:.6e}   terminal error = {err:.3e}   max |u| = {:.3}",
                        g.max_torque()
                    );
                }
            }
            Command::Solve {
                p,
                solver,
                out,
                multistart: starts,
                init,
                settings,
                time_limit_ms,
            } => {
                let (task, ocp, _) = load(&p)?;
                let start = match &init {
                    Some(path) => {
                        let name = path.display();
                        let text = std::fs::read_to_string(path)
                            .map_err(|e| format!("--init {name}: cannot read: {e}"))?;
                        export::read_json(&text, &ocp)
                            .map_err(|e| format!("--init {name}: {}: {}", e.field, e.message))?
                    }
                    None => (pd_guess(&ocp, ocp.pd), None),
                };
                let mut settings = Settings::from_json(settings.as_deref().unwrap_or(""))
                    .map_err(|e| format!("--settings: {e}"))?;
                if time_limit_ms.is_some() {
                    settings.time_limit_ms = time_limit_ms;
                    settings
                        .validate()
                        .map_err(|e| format!("--time-limit-ms: {e}"))?;
                }
                let kinds: Vec<SolverKind> = if solver == "all" {
                    SolverKind::ALL.to_vec()
                } else {
                    vec![solver
                        .parse()
                        .map_err(|e: spacetime::error::ProblemError| format!("--solver: {e}"))?]
                };
                if let Some(path) = &out {
                    is_csv(path)?;
                }
                let several = kinds.len() > 1;
                let mut last = None;
                for kind in kinds {
                    // With --multistart, --json adds each start's summary and
                    // the fingerprints of its start and answer (the page's
                    // search checks its bits against these).
                    let mut each_start = None;
                    let result = if let Some(k) = starts {
                        let ms = multistart(&ocp, kind, &settings, k)
                            .map_err(|e| format!("--multistart: {e}"))?;
                        if p.json {
                            let list: Vec<serde_json::Value> = ms
                                .results
                                .iter()
                                .enumerate()
                                .map(|(i, r)| {
                                    let start = start_guess(&ocp, i, DEFAULT_AMPLITUDE);
                                    let mut v = serde_json::to_value(&r.summary)
                                        .expect("a summary is plain data");
                                    v["start_fingerprint"] = export::fingerprint(&start).into();
                                    v["answer_fingerprint"] =
                                        export::fingerprint(&r.trajectory).into();
                                    v
                                })
                                .collect();
                            each_start = Some(json!({ "best": ms.best, "starts": list }));
                        } else {
                            for (i, r) in ms.results.iter().enumerate() {
                                out!("start {i:>3}: {:<16} J = {:.6e}  iterations {}  terminal error {:.2e}", r.status.name(), r.cost, r.iterations, r.terminal_error);
                            }
                        }
                        let best = ms.best.unwrap_or(0);
                        ms.results
                            .into_iter()
                            .nth(best)
                            .expect("at least one start")
                    } else {
                        if !p.json {
                            out!("{kind:?} on {task}");
                            out!(
                                "{:>5} {:>14} {:>11} {:>11} {:>8} {:>10} {:>10}",
                                "iter",
                                "J",
                                "violation",
                                "kkt",
                                "step",
                                "reg",
                                "ms"
                            );
                        }
                        let json_mode = p.json;
                        let mut obs = |r: &IterationReport| {
                            if !json_mode {
                                print_row(r);
                            }
                            true
                        };
                        solve_warm(kind, &ocp, &start.0, start.1.clone(), &settings, &mut obs)
                    };
                    let mut s = summary(&task, &ocp, &result);
                    if let (Some(v), Some(serde_json::Value::Object(extra))) =
                        (s.as_object_mut(), each_start)
                    {
                        v.extend(extra);
                    }
                    if p.json {
                        out!("{s}");
                    } else {
                        out!("{}: {}  J = {:.9e}  terminal error = {:.3e}  max |u| = {:.4}  {} iterations in {:.2} ms",
                        result.solver, result.status.name(), result.cost, result.terminal_error, result.max_torque, result.iterations, result.solve_ms);
                        match &result.status {
                            Status::Stalled(why) | Status::Diverged(why) => out!("reason: {why}"),
                            Status::ConvergedAtFloor(kkt) => out!(
                                "at the merit's rounding floor: first-order measure {kkt:.3e}, above the tolerance, within the acceptable one"
                            ),
                            _ => {}
                        }
                    }
                    if let Some(path) = &out {
                        write_out(&out_path(path, kind.name(), several), &result, &ocp)?;
                    }
                    last = Some(result);
                }
                // `converged-at-floor` is a success; every other end is not.
                if let Some(r) = last {
                    if !r.status.is_converged() {
                        return Err(format!("solver ended with status {}", r.status.name()));
                    }
                }
            }
        }
        Ok(())
    }

    /// `s` with its control characters escaped (`\n`, `\u{1b}`), so that a
    /// value echoed in a message keeps it on one line.
    fn one_line(s: &str) -> String {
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

    /// A command line clap cannot parse, as one line on stderr and status 2:
    /// clap's message with the values it quotes escaped and its tips joined
    /// on, without the usage and the `--help` hint. Help and version go to
    /// stdout with status 0, and a bare `spacetime` prints its help on
    /// stderr (status 2), as clap does.
    fn usage_error(mut e: clap::Error) -> ExitCode {
        if matches!(
            e.kind(),
            ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        ) {
            e.exit();
        }
        e.remove(ContextKind::Usage);
        let escaped: Vec<(ContextKind, ContextValue)> = e
            .context()
            .filter_map(|(kind, value)| match value {
                ContextValue::String(s) => Some((kind, ContextValue::String(one_line(s)))),
                ContextValue::Strings(v) => Some((
                    kind,
                    ContextValue::Strings(v.iter().map(|s| one_line(s)).collect()),
                )),
                _ => None,
            })
            .collect();
        for (kind, value) in escaped {
            e.insert(kind, value);
        }
        let text = e.render().to_string();
        let parts: Vec<&str> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
            .collect();
        eprintln!("{}", parts.join("; "));
        ExitCode::from(2)
    }

    /// The command line with `--flag WORD` joined into `--flag=WORD` where
    /// `--flag` takes a value and WORD starts with `-` but is none of the
    /// tool's flags (`--time-limit-ms -inf`, `--task -x`): clap would read
    /// WORD as an unknown short flag (`-i`) and report that instead of the
    /// value at its flag. A flag as WORD stays a flag, so that `--task
    /// --json` is a missing value; nothing after `--` is changed.
    fn hyphen_values(args: Vec<OsString>) -> Vec<OsString> {
        let cmd = Cli::command();
        let options: Vec<_> = cmd
            .get_subcommands()
            .flat_map(|c| c.get_arguments())
            .filter_map(|a| Some((a.get_long()?, a.get_action().takes_values())))
            .collect();
        let takes_value = |w: &str| {
            w.strip_prefix("--")
                .is_some_and(|name| options.iter().any(|&(l, v)| v && l == name))
        };
        let is_flag = |w: &str| {
            matches!(w, "-h" | "-V" | "--help" | "--version")
                || w.strip_prefix("--").is_some_and(|rest| {
                    let name = rest.split('=').next().unwrap_or(rest);
                    options.iter().any(|&(l, _)| l == name)
                })
        };
        let mut out: Vec<OsString> = Vec::with_capacity(args.len());
        let mut words = args.into_iter();
        while let Some(w) = words.next() {
            if w == "--" {
                out.push(w);
                out.extend(words);
                break;
            }
            let joined = match (w.to_str(), words.as_slice().first()) {
                (Some(flag), Some(next)) if takes_value(flag) => {
                    let next_is_value = next.to_str().map_or_else(
                        || next.as_encoded_bytes().starts_with(b"-"),
                        |n| n.starts_with('-') && n != "--" && !is_flag(n),
                    );
                    next_is_value.then(|| {
                        let mut j = OsString::from(format!("{flag}="));
                        j.push(words.next().expect("a next word"));
                        j
                    })
                }
                _ => None,
            };
            out.push(joined.unwrap_or(w));
        }
        out
    }

    pub fn main() -> ExitCode {
        let cli = match Cli::try_parse_from(hyphen_values(std::env::args_os().collect())) {
            Ok(cli) => cli,
            Err(e) => return usage_error(e),
        };
        match run(cli) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {}", one_line(&e));
                ExitCode::FAILURE
            }
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    cli::main()
}

// The CLI is native only; `cargo test --target wasm32` still builds every bin.
#[cfg(target_arch = "wasm32")]
fn main() {}
