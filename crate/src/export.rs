//! Trajectory files: CSV with one row per step (t, q, q̇, u), or JSON, which
//! also carries the solver's multipliers where it has them and reads back
//! as the start of a warm-started solve (`spacetime solve --init`).

use crate::error::{FieldError, Short};
use crate::json;
use crate::model::dynamics::joint_positions;
use crate::model::ground::Block;
use crate::model::obstacle::Obstacle;
use crate::model::tree::character::Character;
use crate::model::tree::kinematics::Frames;
use crate::model::tree::Root;
use crate::model::{Chain, Plant, MAX_LINKS};
use crate::problem::Ocp;
use crate::solver::{Multipliers, Trajectory};
use serde::{Deserialize, Serialize};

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

/// A trajectory's fingerprint: FNV-1a (64 bit) over the little-endian bytes
/// of every state, then every control, as 16 hex digits. Two runs with
/// equal fingerprints computed the same bits, so a page or a script can
/// check a solve against the CLI's without carrying the whole trajectory.
pub fn fingerprint(traj: &Trajectory) -> String {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let h = traj
        .xs
        .iter()
        .chain(&traj.us)
        .flat_map(|v| v.to_le_bytes())
        .fold(OFFSET, |h, b| (h ^ u64::from(b)).wrapping_mul(PRIME));
    format!("{h:016x}")
}

/// CSV with header `t,q1..qm,qd1..qdm,u1..un` (m = n_x / 2 coordinates, n
/// torques: a character has more coordinates than torques); the last row
/// (t = T) has no torque.
pub fn csv(traj: &Trajectory, dt: f64) -> Result<String, FieldError> {
    check_dt(dt)?;
    let (nq, n) = (traj.nx / 2, traj.nu);
    let mut s = String::from("t");
    for (k, count) in [("q", nq), ("qd", nq), ("u", n)] {
        for i in 1..=count {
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

/// The JSON trajectory file (docs/trajectory-file.md). `--init` reads back
/// its q, q̇, u and multipliers; the rest states the problem's constants
/// and, per state, the bodies' poses, so that a script can check the
/// physics from the file alone (scripts/check_trajectory.mjs). States are
/// rows k = 0 … N (t_k = k·dt), steps rows k = 0 … N − 1.
#[derive(Serialize, Deserialize)]
struct TrajectoryFile {
    dt: f64,
    t: Vec<f64>,
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    multipliers: Option<MultiplierRows>,
    /// The rest is written for readers of the file and ignored on reading.
    #[serde(default)]
    integrator: Option<String>,
    #[serde(default)]
    gravity: Option<f64>,
    /// Coulomb friction μ of the ground contacts; null without contacts.
    #[serde(default)]
    friction: Option<f64>,
    #[serde(default)]
    x0: Vec<f64>,
    #[serde(default)]
    goal: Vec<f64>,
    /// The phase of each step; a problem without a contact schedule has one, `all`.
    #[serde(default)]
    phase: Vec<String>,
    /// `fixed` (the root's joint at the origin, every coordinate an angle)
    /// or `floating` (q starts with the root's x, y).
    #[serde(default)]
    root: Option<String>,
    #[serde(default)]
    bodies: Vec<Body>,
    /// Per state, each body's centre of mass [x, y], m.
    #[serde(default)]
    body_com: Vec<Vec<[f64; 2]>>,
    /// Per state, each body's absolute angle from the +x axis, rad.
    #[serde(default)]
    body_angle: Vec<Vec<f64>>,
    #[serde(default)]
    contacts: Vec<Contact>,
    /// Per step, each contact's ground force [fx, fy], N (zero when inactive).
    #[serde(default)]
    contact_force: Vec<Vec<[f64; 2]>>,
    /// Per step, the contacts the schedule holds on the ground.
    #[serde(default)]
    held: Vec<Vec<usize>>,
    /// State entries the terminal condition leaves free.
    #[serde(default)]
    free_terminal: Vec<usize>,
    #[serde(default)]
    obstacles: Vec<Obstacle>,
    /// Blocks on the floor y = 0 that contact points stand on and keep out of.
    #[serde(default)]
    ground: Vec<Block>,
}

/// A body of the file: its parent (null for the root) and its inertia.
#[derive(Serialize, Deserialize)]
struct Body {
    name: String,
    parent: Option<usize>,
    /// Where its joint sits on the parent, (along, across) the parent, m;
    /// null for the root.
    attach: Option<[f64; 2]>,
    mass: f64,
    inertia: f64,
    length: f64,
    com: f64,
}

/// A named contact point on a body, at `point` (along, across) the body, m.
#[derive(Serialize, Deserialize)]
struct Contact {
    name: String,
    body: usize,
    point: [f64; 2],
}

/// [`Multipliers`] by rows: `costates[t]` is λ_{t+1} (t = 0 … N − 1).
#[derive(Serialize, Deserialize)]
struct MultiplierRows {
    costates: Vec<Vec<f64>>,
    constraints: Vec<f64>,
    #[serde(default)]
    path: Vec<f64>,
}

/// A character's rows: its bodies and their poses, its phases, contact
/// points and ground forces.
fn character_rows(ocp: &Ocp, c: &Character, traj: &Trajectory, file: &mut TrajectoryFile) {
    let (tree, nq, steps) = (&c.tree, c.nq(), traj.steps());
    file.gravity = Some(tree.gravity);
    file.friction = Some(ocp.friction);
    file.phase = (0..steps).map(|t| c.schedule.name(t).to_string()).collect();
    file.held = (0..steps).map(|t| c.schedule.active(t).to_vec()).collect();
    file.ground = c.ground.clone();
    file.root = Some(
        match tree.root {
            Root::Fixed => "fixed",
            Root::Floating => "floating",
        }
        .to_string(),
    );
    file.bodies = tree
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| Body {
            name: format!("body{i}"),
            parent: b.parent,
            attach: b.parent.map(|_| tree.attachment(i)),
            mass: b.mass,
            inertia: b.inertia,
            length: b.length,
            com: b.com,
        })
        .collect();
    for t in 0..=steps {
        let q = &traj.x(t)[..nq];
        let f = Frames::<f64, MAX_LINKS>::new(tree, q);
        file.body_com.push(f.com[..tree.n()].to_vec());
        file.body_angle.push(c.body_angles(q));
    }
    file.contacts = tree
        .contacts
        .iter()
        .map(|p| Contact {
            name: p.name.clone(),
            body: p.body,
            point: [p.along, p.across],
        })
        .collect();
    let (f, nc) = (ocp.ground_forces(&traj.xs, &traj.us), tree.contacts.len());
    file.contact_force = (0..steps)
        .map(|t| {
            (t * nc..(t + 1) * nc)
                .map(|k| [f[2 * k], f[2 * k + 1]])
                .collect()
        })
        .collect();
}

/// The chain's links as bodies, each the child of the one before.
fn bodies(chain: &Chain) -> Vec<Body> {
    chain
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| Body {
            name: format!("link{}", i + 1),
            parent: i.checked_sub(1),
            attach: i.checked_sub(1).map(|p| [chain.links[p].length, 0.0]),
            mass: l.mass,
            inertia: l.inertia,
            length: l.length,
            com: l.com,
        })
        .collect()
}

/// Each link's absolute angle φ_i = q_1 + … + q_i and centre of mass, l_c
/// along the link from its proximal joint (the base at the origin).
fn poses(chain: &Chain, q: &[f64]) -> (Vec<[f64; 2]>, Vec<f64>) {
    let mut joints = [[0.0; 2]; MAX_LINKS + 1];
    joint_positions(chain, q, &mut joints);
    let mut phi = 0.0;
    chain
        .links
        .iter()
        .zip(q)
        .enumerate()
        .map(|(i, (l, qi))| {
            phi += qi;
            let (a, b, f) = (joints[i], joints[i + 1], l.com / l.length);
            ([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])], phi)
        })
        .unzip()
}

/// The JSON trajectory file of `traj`, a trajectory of `ocp`, with
/// `multipliers` when given.
pub fn json(
    ocp: &Ocp,
    traj: &Trajectory,
    multipliers: Option<&Multipliers>,
) -> Result<String, FieldError> {
    let dt = ocp.dt();
    check_dt(dt)?;
    let (n, steps, nx) = (ocp.nu(), ocp.steps, ocp.nx());
    if traj.nx != nx || traj.nu != n || traj.steps() != steps {
        return Err(FieldError::new(
            "trajectory",
            format!(
                "{} states of {} and {} controls of {} do not fit the problem's {steps} steps of nx = {nx}, nu = {n}",
                traj.xs.len() / traj.nx.max(1),
                traj.nx,
                traj.us.len() / traj.nu.max(1),
                traj.nu
            ),
        ));
    }
    let nq = nx / 2;
    let mut file = TrajectoryFile {
        dt,
        t: (0..=steps).map(|t| t as f64 * dt).collect(),
        q: (0..=steps).map(|t| traj.x(t)[..nq].to_vec()).collect(),
        qd: (0..=steps).map(|t| traj.x(t)[nq..].to_vec()).collect(),
        u: (0..steps).map(|t| traj.u(t).to_vec()).collect(),
        multipliers: multipliers.map(|m| MultiplierRows {
            costates: m.costates.chunks(traj.nx).map(<[f64]>::to_vec).collect(),
            constraints: m.constraints.clone(),
            path: m.path.clone(),
        }),
        integrator: Some(ocp.model.integrator().name().to_string()),
        gravity: None,
        friction: None,
        root: None,
        x0: ocp.x0.clone(),
        goal: ocp.goal.clone(),
        phase: vec!["all".to_string(); steps],
        bodies: Vec::new(),
        body_com: Vec::new(),
        body_angle: Vec::new(),
        contacts: Vec::new(),
        contact_force: vec![Vec::new(); steps],
        held: vec![Vec::new(); steps],
        free_terminal: ocp.free_terminal.clone(),
        obstacles: ocp.obstacles.clone(),
        ground: Vec::new(),
    };
    match &ocp.model {
        Plant::Chain(d) => {
            let chain = &d.chain;
            (file.body_com, file.body_angle) =
                (0..=steps).map(|t| poses(chain, &traj.x(t)[..nq])).unzip();
            file.gravity = Some(chain.gravity);
            file.root = Some("fixed".to_string());
            file.bodies = bodies(chain);
        }
        Plant::Character(c) => character_rows(ocp, c, traj, &mut file),
    }
    Ok(serde_json::to_string(&file).expect("plain numbers serialise"))
}

/// `rows` as N · `width` values, each row checked for its length and every
/// value for being finite (`field[t]`, `field[t][i]`).
fn flatten(
    rows: &[Vec<f64>],
    want: usize,
    width: usize,
    field: &str,
) -> Result<Vec<f64>, FieldError> {
    if rows.len() != want {
        return Err(FieldError::new(
            field,
            format!(
                "expected {want} rows for the problem's steps, got {}",
                rows.len()
            ),
        ));
    }
    let mut out = Vec::with_capacity(want * width);
    for (t, row) in rows.iter().enumerate() {
        if row.len() != width {
            return Err(FieldError::new(
                format!("{field}[{t}]"),
                format!("expected {width} values, got {}", row.len()),
            ));
        }
        if let Some(i) = row.iter().position(|v| !v.is_finite()) {
            return Err(FieldError::new(
                format!("{field}[{t}][{i}]"),
                format!("expected a finite number, got {}", Short(row[i])),
            ));
        }
        out.extend_from_slice(row);
    }
    Ok(out)
}

/// A JSON trajectory file read as the start of a solve of `ocp`: its
/// trajectory and, if it has them, its multipliers. The file must have the
/// problem's link count and steps; its `dt` and `t` are not used (a guess
/// may come from another horizon), and the states it gives only seed the
/// SQP (the other solvers roll their controls out from the problem's x₀).
pub fn read_json(text: &str, ocp: &Ocp) -> Result<(Trajectory, Option<Multipliers>), FieldError> {
    let file: TrajectoryFile = json::parse(text, "trajectory", "")?;
    // A character's q has its floating root's coordinates besides the
    // actuated joints: nq = nx / 2 need not be nu.
    let (nq, nu, steps, nx) = (ocp.model.nq(), ocp.nu(), ocp.steps, ocp.nx());
    let q = flatten(&file.q, steps + 1, nq, "q")?;
    let qd = flatten(&file.qd, steps + 1, nq, "qd")?;
    let us = flatten(&file.u, steps, nu, "u")?;
    let mut xs = Vec::with_capacity((steps + 1) * nx);
    for t in 0..=steps {
        xs.extend_from_slice(&q[t * nq..(t + 1) * nq]);
        xs.extend_from_slice(&qd[t * nq..(t + 1) * nq]);
    }
    let multipliers = match file.multipliers {
        Some(m) => {
            let m = Multipliers {
                costates: flatten(&m.costates, steps, nx, "multipliers.costates")?,
                constraints: m.constraints,
                path: m.path,
            };
            m.check(ocp, "multipliers")?;
            Some(m)
        }
        None => None,
    };
    Ok((Trajectory { nx, nu, xs, us }, multipliers))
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
        // A character's coordinates outnumber its torques: every row has as
        // many fields as the header.
        let mut c = Trajectory::zeros(14, 3, 2);
        c.us = vec![1.0; 6];
        let s = csv(&c, 0.1).unwrap();
        let header = s.lines().next().unwrap();
        assert!(
            header.starts_with("t,q1,")
                && header.contains(",q7,qd1,")
                && header.ends_with(",qd7,u1,u2,u3")
        );
        for line in s.lines() {
            assert_eq!(line.split(',').count(), 1 + 14 + 3, "{line}");
        }
    }

    #[test]
    fn the_json_file_states_the_problem_and_the_bodies_poses() {
        let (ocp, r) = seed_answer();
        let j: serde_json::Value =
            serde_json::from_str(&json(&ocp, &r.trajectory, None).unwrap()).unwrap();
        let steps = ocp.steps;
        assert_eq!(j["u"].as_array().unwrap().len(), steps);
        assert_eq!(j["q"].as_array().unwrap().len(), steps + 1);
        assert_eq!(j["phase"].as_array().unwrap().len(), steps);
        assert_eq!(j["contact_force"].as_array().unwrap().len(), steps);
        assert_eq!(j["integrator"], "euler");
        assert_eq!(j["bodies"][0]["parent"], serde_json::Value::Null);
        assert_eq!(j["bodies"][1]["parent"], 0);
        assert_eq!(j["root"], "fixed");
        assert_eq!(j["bodies"][0]["attach"], serde_json::Value::Null);
        let l1 = ocp.model.chain().unwrap().chain.links[0].length;
        assert_eq!(j["bodies"][1]["attach"], serde_json::json!([l1, 0.0]));
        assert!(j["held"]
            .as_array()
            .unwrap()
            .iter()
            .all(|h| h == &serde_json::json!([])));
        // The last state's end effector, from the file's poses, is the model's.
        let q: Vec<f64> = serde_json::from_value(j["q"][steps].clone()).unwrap();
        let (com, angle): (Vec<[f64; 2]>, Vec<f64>) = (
            serde_json::from_value(j["body_com"][steps].clone()).unwrap(),
            serde_json::from_value(j["body_angle"][steps].clone()).unwrap(),
        );
        let chain = &ocp.model.chain().unwrap().chain;
        let links = &chain.links;
        let ee = [
            com[1][0] + (links[1].length - links[1].com) * angle[1].cos(),
            com[1][1] + (links[1].length - links[1].com) * angle[1].sin(),
        ];
        let want = crate::model::dynamics::end_effector(chain, &q);
        assert!(
            (ee[0] - want[0]).abs() < 1e-12 && (ee[1] - want[1]).abs() < 1e-12,
            "{ee:?} against {want:?}"
        );
        assert!((angle[1] - (q[0] + q[1])).abs() < 1e-15);
    }

    #[test]
    fn a_json_file_of_another_size_is_refused() {
        let (ocp, _) = seed_answer();
        assert_eq!(
            json(&ocp, &Trajectory::zeros(4, 2, 3), None)
                .unwrap_err()
                .field,
            "trajectory"
        );
    }

    #[test]
    fn the_fingerprint_is_fnv1a_and_sees_the_last_bit() {
        // FNV-1a of no bytes is its offset basis.
        assert_eq!(fingerprint(&Trajectory::zeros(0, 0, 0)), "cbf29ce484222325");
        // The bytes of 1.0 (00 … 00 f0 3f), one state of one entry, no control.
        let mut one = Trajectory::zeros(1, 0, 0);
        one.xs = vec![1.0];
        let want = [0u8, 0, 0, 0, 0, 0, 0xf0, 0x3f]
            .iter()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
                (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
            });
        assert_eq!(fingerprint(&one), format!("{want:016x}"));
        let mut t = Trajectory::zeros(2, 1, 3);
        t.us = vec![1.0, 2.0, 3.0];
        let a = fingerprint(&t);
        t.us[2] = f64::from_bits(3.0f64.to_bits() + 1);
        assert_ne!(fingerprint(&t), a);
        // A state and a control swapped differ too: states come first.
        let mut u = Trajectory::zeros(2, 1, 3);
        u.xs[0] = 1.0;
        assert_ne!(fingerprint(&u), fingerprint(&Trajectory::zeros(2, 1, 3)));
    }

    #[test]
    fn a_step_that_is_not_finite_and_positive_is_refused() {
        let t = Trajectory::zeros(2, 1, 3);
        for dt in [f64::NAN, -0.1, 0.0, f64::INFINITY] {
            assert_eq!(csv(&t, dt).unwrap_err().field, "dt");
        }
    }

    fn seed_answer() -> (Ocp, crate::solver::SolveResult) {
        use crate::solver::{pd::pd_guess, solve, Settings, Silent, SolverKind};
        let ocp = crate::presets::preset("seed")
            .unwrap()
            .discretise()
            .unwrap();
        let r = solve(
            SolverKind::Sqp,
            &ocp,
            &pd_guess(&ocp, ocp.pd),
            &Settings::default(),
            &mut Silent,
        );
        (ocp, r)
    }

    #[test]
    fn a_written_file_reads_back_with_its_multipliers() {
        let (ocp, r) = seed_answer();
        let text = json(&ocp, &r.trajectory, r.multipliers.as_ref()).unwrap();
        let (traj, m) = read_json(&text, &ocp).unwrap();
        // To the bit: a warm start from a file starts where the answer was.
        assert!(
            traj == r.trajectory,
            "the trajectory does not read back exactly"
        );
        assert!(
            m == r.multipliers,
            "the multipliers do not read back exactly"
        );
        let plain = json(&ocp, &r.trajectory, None).unwrap();
        assert_eq!(read_json(&plain, &ocp).unwrap().1, None);
    }

    /// A character's rows: q and q̇ have its nq coordinates, u its nu
    /// joints (the hopper: 6 against 3).
    #[test]
    fn a_characters_file_reads_back() {
        use crate::solver::pd::pd_guess;
        let ocp = crate::presets::preset("hopper")
            .unwrap()
            .discretise()
            .unwrap();
        assert_ne!(ocp.model.nq(), ocp.nu());
        let guess = pd_guess(&ocp, ocp.pd);
        let text = json(&ocp, &guess, None).unwrap();
        let (traj, m) = read_json(&text, &ocp).unwrap();
        assert!(traj == guess, "the trajectory does not read back exactly");
        assert_eq!(m, None);
    }

    #[test]
    fn a_file_that_does_not_fit_the_problem_is_refused_at_its_field() {
        let (ocp, r) = seed_answer();
        let text = json(&ocp, &r.trajectory, r.multipliers.as_ref()).unwrap();
        let edit = |f: &dyn Fn(&mut serde_json::Value)| {
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            f(&mut v);
            read_json(&v.to_string(), &ocp).unwrap_err().field
        };
        assert_eq!(
            edit(&|v| {
                v["u"].as_array_mut().unwrap().pop();
            }),
            "u"
        );
        assert_eq!(
            edit(&|v| {
                v["q"][7].as_array_mut().unwrap().pop();
            }),
            "q[7]"
        );
        assert_eq!(
            edit(&|v| v["qd"][3][1] = serde_json::json!(null)),
            "qd[3][1]"
        );
        assert_eq!(edit(&|v| v["u"][2][0] = serde_json::json!("x")), "u[2][0]");
        assert_eq!(
            edit(&|v| {
                v["multipliers"]["constraints"]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            "multipliers.constraints"
        );
        assert_eq!(
            edit(&|v| {
                v["multipliers"]["costates"][4]
                    .as_array_mut()
                    .unwrap()
                    .pop();
            }),
            "multipliers.costates[4]"
        );
        assert_eq!(edit(&|v| v["torques"] = serde_json::json!([])), "torques");
    }
}
