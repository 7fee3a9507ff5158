//! Range checks of the solver settings, shared by the three settings
//! structs' `validate` methods. Each names the JSON path of the field.

use crate::error::SettingsError;

/// Largest tolerance a `converged` may be decided on: the measures are
/// relative (first-order) or in radians and rad/s (violation), so a looser
/// one would call an iterate that misses the goal by degrees converged.
pub const MAX_TOLERANCE: f64 = 1e-2;

/// Largest `max_iterations` of any solver (and DDP's `stall_window`). The
/// driver keeps one iteration report, some 120 bytes, per iteration, so
/// this bounds a solve's history at about 120 MB; the presets need at most
/// a few thousand.
pub const MAX_ITERATIONS: usize = 1_000_000;

/// Largest count of an inner loop: line-search reductions and extensions,
/// QP iterations, iterations per control tick. The defaults are 2–100;
/// the bound keeps a mistyped count from making one iteration run for
/// hours.
pub const MAX_INNER_ITERATIONS: usize = 1000;

/// Largest L-BFGS memory: the pairs take 2 · memory · N · n numbers, so at
/// N = 20000 steps and n = 8 links this is 256 MB.
pub const MAX_LBFGS_MEMORY: usize = 100;

/// Checks of the fields of one settings struct, `prefix` its JSON key
/// ("" for fields at the top).
pub struct Check {
    pub prefix: &'static str,
}

impl Check {
    fn holds(
        &self,
        ok: bool,
        field: &str,
        value: f64,
        expected: &str,
    ) -> Result<(), SettingsError> {
        if ok {
            Ok(())
        } else {
            let field = if self.prefix.is_empty() {
                field.to_string()
            } else {
                format!("{}.{field}", self.prefix)
            };
            Err(SettingsError {
                field,
                value,
                expected: expected.to_string(),
            })
        }
    }
    /// In (0, [`MAX_TOLERANCE`]]: a tolerance that decides `converged`.
    pub fn tolerance(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(v > 0.0 && v <= MAX_TOLERANCE, field, v, "in (0, 1e-2]")
    }
    /// Finite and > 0.
    pub fn positive(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(v.is_finite() && v > 0.0, field, v, "finite and positive")
    }
    /// Finite and ≥ 0.
    pub fn non_negative(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(
            v.is_finite() && v >= 0.0,
            field,
            v,
            "finite and non-negative",
        )
    }
    /// ≥ 0, +∞ allowed (a threshold that may be switched off).
    pub fn threshold(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(v >= 0.0, field, v, "non-negative (+inf allowed)")
    }
    /// > 0, +∞ allowed (a limit that may be switched off).
    pub fn threshold_positive(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(v > 0.0, field, v, "positive (+inf allowed)")
    }
    /// In (0, 1): Armijo constants, backtracking and shrinking factors.
    pub fn fraction(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(v > 0.0 && v < 1.0, field, v, "in (0, 1)")
    }
    /// In [0, 1]: gains of a convex combination.
    pub fn unit(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds((0.0..=1.0).contains(&v), field, v, "in [0, 1]")
    }
    /// In (0, 1]: smallest step lengths.
    pub fn step(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(v > 0.0 && v <= 1.0, field, v, "in (0, 1]")
    }
    /// Finite and > 1: growth factors.
    pub fn growth(&self, field: &str, v: f64) -> Result<(), SettingsError> {
        self.holds(
            v.is_finite() && v > 1.0,
            field,
            v,
            "finite and greater than 1",
        )
    }
    /// `field` = `hi` ≥ `lo_field` = `lo` (a limit against its start).
    pub fn at_least(
        &self,
        field: &str,
        hi: f64,
        lo_field: &str,
        lo: f64,
    ) -> Result<(), SettingsError> {
        let expected = format!("at least {}.{lo_field} = {lo}", self.prefix);
        self.holds(hi >= lo, field, hi, &expected)
    }
    /// A count from 0 to `max` (a memory length; `max` keeps it from
    /// allocating without bound).
    pub fn at_most(&self, field: &str, n: usize, max: usize) -> Result<(), SettingsError> {
        self.holds(n <= max, field, n as f64, &format!("at most {max}"))
    }
    /// A count that must be at least 1.
    pub fn count(&self, field: &str, n: usize) -> Result<(), SettingsError> {
        self.holds(n >= 1, field, n as f64, "at least 1")
    }
    /// A count in `min..=max`.
    pub fn count_in(
        &self,
        field: &str,
        n: usize,
        min: usize,
        max: usize,
    ) -> Result<(), SettingsError> {
        self.holds(
            (min..=max).contains(&n),
            field,
            n as f64,
            &format!("a whole number in {min}..={max}"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::Settings;

    #[test]
    fn the_defaults_pass() {
        Settings::default().validate().unwrap();
    }

    /// Each of these would make a solve loop forever or stall at once
    /// (backtrack 1.5 or reg_growth 0 run for more than 60 s); each is
    /// refused with its field named.
    #[test]
    fn out_of_range_settings_are_refused_with_their_field() {
        type Case = (&'static str, fn(&mut Settings));
        let cases: Vec<Case> = vec![
            ("sqp.backtrack", |s| s.sqp.backtrack = 1.5),
            ("sqp.reg_growth", |s| s.sqp.reg_growth = 0.0),
            ("sqp.violation_cap", |s| s.sqp.violation_cap = -1.0),
            ("sqp.nonmonotone_memory", |s| {
                s.sqp.nonmonotone_memory = 1 << 20
            }),
            ("sqp.nonmonotone_slack", |s| {
                s.sqp.nonmonotone_slack = f64::NAN
            }),
            ("sqp.min_step", |s| s.sqp.min_step = 0.0),
            ("sqp.reg_max", |s| s.sqp.reg_max = 1e-3),
            ("ddp.backtrack", |s| s.ddp.backtrack = 1.0),
            ("ddp.mu_factor", |s| s.ddp.mu_factor = 1.0),
            ("ddp.tolerance", |s| s.ddp.tolerance = f64::NAN),
            ("ddp.terminal_tolerance", |s| s.ddp.terminal_tolerance = 0.5),
            ("sqp.terminal_tolerance", |s| {
                s.sqp.terminal_tolerance = 1e300
            }),
            ("adjoint.constraint_tolerance", |s| {
                s.adjoint.constraint_tolerance = 1e300
            }),
            ("ddp.max_penalty", |s| s.ddp.max_penalty = 1.0),
            ("ddp.box_qp_iterations", |s| s.ddp.box_qp_iterations = 0),
            ("adjoint.curvature", |s| s.adjoint.curvature = 1e-5),
            ("adjoint.memory", |s| s.adjoint.memory = 0),
            ("adjoint.al.growth", |s| s.adjoint.al.growth = 0.5),
            ("adjoint.feedback_gains.kp", |s| {
                s.adjoint.feedback_gains.kp = -1.0
            }),
            // Sizes that allocate or loop: each has an upper bound.
            ("adjoint.memory", |s| s.adjoint.memory = 100_000_000),
            ("ddp.max_iterations", |s| {
                s.ddp.max_iterations = 1_000_000_000_000_000_000
            }),
            ("adjoint.max_iterations", |s| {
                s.adjoint.max_iterations = MAX_ITERATIONS + 1
            }),
            ("sqp.max_iterations", |s| s.sqp.max_iterations = usize::MAX),
            ("ddp.box_qp_iterations", |s| {
                s.ddp.box_qp_iterations = 1 << 40
            }),
            ("ddp.stall_window", |s| s.ddp.stall_window = 0),
            ("ddp.stall_window", |s| s.ddp.stall_window = usize::MAX),
            ("adjoint.max_backtracks", |s| {
                s.adjoint.max_backtracks = 1 << 30
            }),
            ("adjoint.max_extensions", |s| {
                s.adjoint.max_extensions = 1 << 30
            }),
            ("sqp.max_qp_iterations", |s| {
                s.sqp.max_qp_iterations = 1_000_000
            }),
            ("time_limit_ms", |s| s.time_limit_ms = Some(0.0)),
            ("time_limit_ms", |s| s.time_limit_ms = Some(-5.0)),
            ("time_limit_ms", |s| s.time_limit_ms = Some(f64::NAN)),
        ];
        for (field, set) in cases {
            let mut s = Settings::default();
            set(&mut s);
            let e = s.validate().unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().contains(field));
        }
    }

    /// Every settings struct, at every depth, takes any subset of its
    /// fields; the rest keep their documented defaults.
    #[test]
    fn partial_nested_settings_keep_the_other_defaults() {
        let d = Settings::default();
        let s = Settings::from_json(r#"{"adjoint":{"al":{"rho_max":1e9}}}"#).unwrap();
        assert_eq!(s.adjoint.al.rho_max, 1e9);
        assert_eq!(s.adjoint.al.rho0, d.adjoint.al.rho0);
        assert_eq!(s.adjoint.memory, d.adjoint.memory);
        let s = Settings::from_json(r#"{"adjoint":{"feedback_gains":{"kp":5}}}"#).unwrap();
        assert_eq!(s.adjoint.feedback_gains.kp, 5.0);
        assert_eq!(s.adjoint.feedback_gains.kv, d.adjoint.feedback_gains.kv);
        let e = Settings::from_json(r#"{"adjoint":{"al":{"growth":0.5}}}"#).unwrap_err();
        assert_eq!(e.field, "adjoint.al.growth");
        assert_eq!(Settings::from_json("  ").unwrap(), d);
        assert_eq!(Settings::from_json("{x").unwrap_err().field, "settings");
    }

    /// The largest value of each bounded count is accepted; the bounds are
    /// the figures the settings' docs and docs/solvers.md state.
    #[test]
    fn counts_at_their_bounds_pass() {
        let mut s = Settings::default();
        s.ddp.max_iterations = MAX_ITERATIONS;
        s.adjoint.max_iterations = MAX_ITERATIONS;
        s.sqp.max_iterations = MAX_ITERATIONS;
        s.adjoint.memory = MAX_LBFGS_MEMORY;
        s.ddp.stall_window = MAX_ITERATIONS;
        s.ddp.box_qp_iterations = MAX_INNER_ITERATIONS;
        s.adjoint.max_backtracks = MAX_INNER_ITERATIONS;
        s.sqp.max_qp_iterations = MAX_INNER_ITERATIONS;
        s.time_limit_ms = Some(f64::INFINITY);
        s.validate().unwrap();
        assert_eq!((MAX_ITERATIONS, MAX_LBFGS_MEMORY), (1_000_000, 100));
        assert_eq!(MAX_INNER_ITERATIONS, 1000);
    }

    /// Parse errors and unknown fields name their path at every depth, in
    /// words rather than serde's, and without the JSON's line and column.
    #[test]
    fn settings_json_errors_name_their_path() {
        let cases = [
            (
                r#"{"sqp":{"backtrak":0.5}}"#,
                "sqp.backtrak",
                "unknown field `sqp.backtrak`: did you mean `sqp.backtrack`?",
            ),
            (
                r#"{"adjoint":{"al":{"groth":2}}}"#,
                "adjoint.al.groth",
                "unknown field `adjoint.al.groth`: did you mean `adjoint.al.growth`?",
            ),
            (
                r#"{"dpd":{}}"#,
                "dpd",
                "unknown field `dpd`: did you mean `ddp`?",
            ),
            (
                r#"{"sqp":{"backtrack":"half"}}"#,
                "sqp.backtrack",
                "sqp.backtrack: expected a number, got \"half\"",
            ),
            (
                r#"{"ddp":{"max_iterations":1e18}}"#,
                "ddp.max_iterations",
                "ddp.max_iterations: expected a whole number ≥ 0, got 1e18",
            ),
            (
                r#"{"adjoint":{"memory":100000000}}"#,
                "adjoint.memory",
                "setting adjoint.memory = 1e8 is invalid: it must be a whole number in 1..=100",
            ),
            (
                r#"{"time_limit_ms":-1}"#,
                "time_limit_ms",
                "setting time_limit_ms = -1 is invalid: it must be positive (+inf allowed)",
            ),
            (
                "[1]",
                "settings",
                "settings must be a JSON object, got an array",
            ),
        ];
        for (text, field, message) in cases {
            let e = Settings::from_json(text).unwrap_err();
            assert_eq!((e.field.as_str(), e.message.as_str()), (field, message));
        }
        let s = Settings::from_json(r#"{"time_limit_ms": 250}"#).unwrap();
        assert_eq!(s.time_limit_ms, Some(250.0));
        assert_eq!(Settings::from_json("{}").unwrap().time_limit_ms, None);
    }
}
