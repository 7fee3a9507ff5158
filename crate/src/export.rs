//! Trajectory export: CSV with one row per step (t, q, q̇, u), or JSON.

use crate::error::{FieldError, Short};
use crate::solver::Trajectory;
use serde::Serialize;

/// Refuses a step that would make the times non-finite or go backwards.
fn check_dt(dt: f64) -> Result<(), FieldError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(FieldError::new(
            "dt",
            format!("dt must be finite and positive, got {}", Short(dt)),
        ))
    }
}

/// CSV with header `t,q1..qn,qd1..qdn,u1..un`; the last row (t = T) has no torque.
pub fn csv(traj: &Trajectory, dt: f64) -> Result<String, FieldError> {
    check_dt(dt)?;
    let n = traj.nu;
    let mut s = String::from("t");
    for k in ["q", "qd", "u"] {
        for i in 1..=n {
            s.push_str(&format!(",{k}{i}"));
        }
    }
    s.push('\n');
    let steps = traj.steps();
    for t in 0..=steps {
        s.push_str(&format!("{}", t as f64 * dt));
        for v in traj.x(t) {
            s.push_str(&format!(",{v}"));
        }
        for i in 0..n {
            if t < steps {
                s.push_str(&format!(",{}", traj.u(t)[i]));
            } else {
                s.push(',');
            }
        }
        s.push('\n');
    }
    Ok(s)
}

#[derive(Serialize)]
struct Rows<'a> {
    dt: f64,
    t: Vec<f64>,
    q: Vec<&'a [f64]>,
    qd: Vec<&'a [f64]>,
    u: Vec<&'a [f64]>,
}

/// JSON object `{dt, t: [...], q: [[...]], qd: [[...]], u: [[...]]}`.
pub fn json(traj: &Trajectory, dt: f64) -> Result<String, FieldError> {
    check_dt(dt)?;
    let n = traj.nu;
    let steps = traj.steps();
    let rows = Rows {
        dt,
        t: (0..=steps).map(|t| t as f64 * dt).collect(),
        q: (0..=steps).map(|t| &traj.x(t)[..n]).collect(),
        qd: (0..=steps).map(|t| &traj.x(t)[n..]).collect(),
        u: (0..steps).map(|t| traj.u(t)).collect(),
    };
    Ok(serde_json::to_string(&rows).expect("plain numbers serialise"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_has_header_and_one_row_per_state() {
        let mut t = Trajectory::zeros(2, 1, 3);
        t.us = vec![1.0, 2.0, 3.0];
        let s = csv(&t, 0.5).unwrap();
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines[0], "t,q1,qd1,u1");
        assert_eq!(lines.len(), 5);
        assert_eq!(lines[2], "0.5,0,0,2");
        assert!(lines[4].ends_with(','));
        let j: serde_json::Value = serde_json::from_str(&json(&t, 0.5).unwrap()).unwrap();
        assert_eq!(j["u"].as_array().unwrap().len(), 3);
        assert_eq!(j["q"].as_array().unwrap().len(), 4);
    }

    #[test]
    fn a_step_that_is_not_finite_and_positive_is_refused() {
        let t = Trajectory::zeros(2, 1, 3);
        for dt in [f64::NAN, -0.1, 0.0, f64::INFINITY] {
            assert_eq!(csv(&t, dt).unwrap_err().field, "dt");
            assert_eq!(json(&t, dt).unwrap_err().field, "dt");
        }
    }
}
