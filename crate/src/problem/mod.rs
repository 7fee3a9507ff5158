//! The optimal-control problem, one definition shared by every solver.
//!
//! Given a chain, start x₀, goal x_g, horizon T and N steps (dt = T/N),
//! find u_0 … u_{N−1} minimising
//!
//! ```text
//!     J = Σ_{t=0}^{N−1} [ u_tᵀ R u_t + (x_t − x_g)ᵀ Q (x_t − x_g) ] + w ‖x_N − x_g‖²   (soft terminal only)
//! ```
//!
//! subject to x_{t+1} = F(x_t, u_t), x_N = x_g (hard terminal, the default),
//! via-points c_j(x_{t_j}) = 0 (Cohen 1992, Liu 1996 keyframes), torque
//! limits |u_t,i| ≤ u_max,i and path constraints g(x_t) ≥ 0 that keep every
//! link (or a character's every body) clear of the obstacles ([`path`]). R = I and Q = 0 by default: the report's Σ uᵀu,
//! with no dt factor.
//!
//! [`Problem`] is the serde type that the CLI, tests and page share;
//! [`Problem::discretise`] validates it into an [`Ocp`], which solvers read.

use crate::diff::{Dual, Real};
use crate::error::{FieldError, ProblemError};
use crate::model::ground::{self, Block};
use crate::model::obstacle::Obstacle;
use crate::model::tree::character::{Character, MAX_CHARACTER_DOF};
use crate::model::tree::kinematics::contact_position;
use crate::model::tree::phases::{Phase, Schedule};
use crate::model::tree::{Tree, MAX_CONTACTS};
use crate::model::{Chain, Discrete, Integrator, Plant, MAX_LINKS, MAX_STATE};
use crate::numeric::maxima::{max_abs, max_nan, positive_part};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// Largest N. Solver workspaces grow linearly in N (a few kB per step for
/// n = 8), so this keeps memory below a few hundred MB.
pub const MAX_STEPS: usize = 20_000;

/// Largest time step T/N, in s.
pub const MAX_DT: f64 = 0.1;

/// Most via-points. Each adds its rows (2 for an end-effector target, n for
/// joint angles) to the constraint multipliers, and DDP keeps blocks of
/// (2n + 2n) × rows numbers per step: at N = 20000 and n = 8, sixteen
/// joint-angle via-points take about 0.7 GB, the terminal condition alone
/// 80 MB.
pub const MAX_VIA_POINTS: usize = 16;

/// Most obstacles. Each adds n rows per step to the path constraints: one
/// per link of an arm, one per body of a character.
pub const MAX_OBSTACLES: usize = 16;

pub mod contact_force;
pub mod path;
pub mod violations;

/// Gains of the computed-torque PD initial guess (report §III.b, App. B).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(default)]
pub struct PdGains {
    /// K_p, s⁻². Default 25.
    pub kp: f64,
    /// K_v, s⁻¹. Default 10: with K_p = 25, critically damped (K_v = 2√K_p).
    pub kv: f64,
}

impl Default for PdGains {
    fn default() -> Self {
        PdGains { kp: 25.0, kv: 10.0 }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Terminal {
    /// x_N = x_g exactly.
    #[default]
    Hard,
    /// w ‖x_N − x_g‖² added to J.
    Soft { weight: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ViaTarget {
    /// All joint angles q at that time.
    Joints { q: Vec<f64> },
    /// The end effector's position (x, y) at that time.
    EndEffector { x: f64, y: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct ViaPoint {
    /// Time in seconds; rounded to the nearest step t = round(time / dt).
    pub time: f64,
    // An intersection rather than `extends` (see `solver::Summary::status`).
    #[serde(flatten)]
    #[cfg_attr(target_arch = "wasm32", tsify(type = "ViaTarget"))]
    pub target: ViaTarget,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(target_arch = "wasm32", derive(tsify::Tsify))]
pub struct Problem {
    /// The arm; empty (no links, the default) when the problem has a `tree`.
    #[serde(default)]
    pub chain: Chain,
    /// An articulated character in place of the arm: a planar tree on a
    /// fixed or floating root with its contact points ([`Tree`]). Its
    /// state is x = [q; q̇] over its generalised coordinates, and u drives
    /// its actuated joints.
    #[serde(default)]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub tree: Option<Tree>,
    /// The tree's contact schedule: phases in order, each a step count and
    /// the contact points held on the ground during it. They add up to
    /// `steps`. Empty means one phase without contact (only with a tree).
    #[serde(default)]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub phases: Vec<Phase>,
    /// The ground's Coulomb friction coefficient μ: a held point's force
    /// keeps |f_x| ≤ μ f_y. Default 1; an arm has no contacts.
    #[serde(default = "default_friction")]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub friction: f64,
    /// Blocks on the ground y = 0 (steps, platforms) that a tree's contact
    /// points land on and keep out of ([`crate::model::ground`]). Empty by
    /// default; only with a tree.
    #[serde(default)]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub ground: Vec<Block>,
    /// x₀ = [q; q̇], length nx (2n for an arm).
    pub start: Vec<f64>,
    /// x_g = [q; q̇], length nx.
    pub goal: Vec<f64>,
    /// T, seconds.
    pub horizon: f64,
    /// N.
    pub steps: usize,
    #[serde(default)]
    pub integrator: Integrator,
    /// Diagonal of R (length nu, n for an arm); empty means R = I.
    #[serde(default)]
    pub control_weight: Vec<f64>,
    /// Diagonal of Q (length nx); empty means Q = 0.
    #[serde(default)]
    pub state_weight: Vec<f64>,
    #[serde(default)]
    pub terminal: Terminal,
    /// The components of x_N = [q; q̇] that the hard terminal condition
    /// leaves free, as indices 0 … 2n − 1 into the state: `[2, 3]` on two
    /// links arrives at the goal angles at any velocity. Empty (the
    /// default): x_N = x_g in every component. Only with the hard terminal:
    /// a soft terminal weighs every component.
    #[serde(default)]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub free_terminal: Vec<usize>,
    /// |u_i| ≤ torque_limit[i] (length nu), or none.
    #[serde(default)]
    pub torque_limit: Option<Vec<f64>>,
    #[serde(default)]
    pub via_points: Vec<ViaPoint>,
    /// Keep-out shapes, m: at every step t = 1 … N each link of an arm, or
    /// each body of a tree, keeps at least `obstacle_margin` from each of
    /// them (see [`path`]). Empty by default.
    #[serde(default)]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub obstacles: Vec<Obstacle>,
    /// The least clearance between a link (or body) and an obstacle, m.
    /// Default 0.
    #[serde(default)]
    #[cfg_attr(target_arch = "wasm32", tsify(optional))]
    pub obstacle_margin: f64,
    #[serde(default)]
    pub pd: PdGains,
}

fn default_friction() -> f64 {
    1.0
}

/// An equality constraint c(x_t) = 0 on the state at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct StateConstraint {
    pub step: usize,
    pub kind: ConstraintKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ConstraintKind {
    /// x_t[index[r]] − target[r] = 0 for every r: the hard terminal
    /// condition on the components it fixes, and a joint-angle via-point
    /// (index 0 … n − 1).
    State { index: Vec<usize>, target: Vec<f64> },
    /// p_ee(q_t) − target = 0.
    EndEffector([f64; 2]),
    /// y_c(q_t) − h(x_c(q_t)) = 0 for each listed contact point of a
    /// character, h the ground's surface height ([`ground::height`]): the
    /// points that touch down at step t are on the ground there, before
    /// the impact of that step stops them.
    Ground(Vec<usize>),
}

/// A validated, discretised problem: what solvers see.
#[derive(Clone, Debug, PartialEq)]
pub struct Ocp {
    pub model: Plant,
    pub x0: Vec<f64>,
    pub goal: Vec<f64>,
    /// N.
    pub steps: usize,
    /// diag R.
    pub r: Vec<f64>,
    /// diag Q (all zero if unset).
    pub q: Vec<f64>,
    /// Soft terminal weight w, or `None` for the hard terminal constraint.
    pub terminal_weight: Option<f64>,
    /// The components of x_N the terminal condition leaves free (sorted).
    pub free_terminal: Vec<usize>,
    pub umax: Option<Vec<f64>>,
    /// Equality constraints, sorted by step; the hard terminal one is last.
    pub constraints: Vec<StateConstraint>,
    /// The keep-out shapes and margin of the path constraints ([`path`]).
    pub obstacles: Vec<Obstacle>,
    pub margin: f64,
    /// The ground's friction coefficient μ.
    pub friction: f64,
    pub pd: PdGains,
}

pub(crate) fn check_finite(field: &str, v: &[f64]) -> Result<(), ProblemError> {
    for (index, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(ProblemError::NonFinite {
                field: field.to_string(),
                index,
                value,
            });
        }
    }
    Ok(())
}

pub(crate) fn check_len(field: &str, v: &[f64], expected: usize) -> Result<(), ProblemError> {
    if v.len() != expected {
        return Err(ProblemError::Length {
            field: field.to_string(),
            got: v.len(),
            expected,
        });
    }
    check_finite(field, v)
}

/// A scalar field that must be finite.
pub(crate) fn check_finite_value(field: &str, value: f64) -> Result<(), ProblemError> {
    if !value.is_finite() {
        return Err(ProblemError::Invalid {
            field: field.to_string(),
            value,
            expected: "finite".into(),
        });
    }
    Ok(())
}

fn check_positive(field: &str, value: f64) -> Result<(), ProblemError> {
    if !(value.is_finite() && value > 0.0) {
        return Err(ProblemError::NonPositive {
            field: field.to_string(),
            value,
        });
    }
    Ok(())
}

impl Problem {
    /// A problem from its JSON form (not yet validated: see
    /// [`discretise`](Self::discretise)). An error names the path of the
    /// value at fault (`steps`, `chain.links[1].mass`), an unknown field and
    /// the nearest valid one, or for malformed JSON the whole `problem`.
    pub fn from_json(text: &str) -> Result<Problem, FieldError> {
        crate::json::parse(text, "problem", "")
    }

    /// Validates every field and builds the discretised problem.
    pub fn discretise(&self) -> Result<Ocp, ProblemError> {
        if let Some(tree) = &self.tree {
            tree.validate()?;
            if !self.chain.links.is_empty() {
                return Err(ProblemError::Invalid {
                    field: "chain".into(),
                    value: self.chain.links.len() as f64,
                    expected: "no links in a problem with a tree".into(),
                });
            }
            if tree.dof() > MAX_CHARACTER_DOF {
                return Err(ProblemError::Invalid {
                    field: "tree.bodies".into(),
                    value: tree.n() as f64,
                    expected: format!(
                        "at most {MAX_CHARACTER_DOF} generalised coordinates ({} bodies on a floating root)",
                        MAX_CHARACTER_DOF - 2
                    ),
                });
            }
        } else {
            self.chain.validate()?;
            if !self.phases.is_empty() {
                return Err(ProblemError::Invalid {
                    field: "phases".into(),
                    value: self.phases.len() as f64,
                    expected: "none for an arm (contact phases need a tree)".into(),
                });
            }
            if !self.ground.is_empty() {
                return Err(ProblemError::Invalid {
                    field: "ground".into(),
                    value: self.ground.len() as f64,
                    expected: "none for an arm (blocks are ground for contact points)".into(),
                });
            }
        }
        let (nq, nu) = match &self.tree {
            Some(tree) => (tree.dof(), tree.nu()),
            None => (self.chain.n(), self.chain.n()),
        };
        let nx = 2 * nq;
        check_len("start", &self.start, nx)?;
        check_len("goal", &self.goal, nx)?;
        check_positive("horizon", self.horizon)?;
        if self.steps == 0 || self.steps > MAX_STEPS {
            return Err(ProblemError::Steps {
                got: self.steps,
                max: MAX_STEPS,
            });
        }
        let dt = self.horizon / self.steps as f64;
        if !(dt > 0.0 && dt <= MAX_DT) {
            return Err(ProblemError::TimeStep {
                value: dt,
                max: MAX_DT,
            });
        }
        let model = match &self.tree {
            Some(tree) => {
                let schedule = if self.phases.is_empty() {
                    Schedule::free(self.steps)
                } else {
                    Schedule::new(tree, &self.phases, self.steps)?
                };
                ground::validate(&self.ground)?;
                schedule.check_start(tree, &self.start[..nq], &self.ground)?;
                Plant::Character(Character {
                    tree: tree.clone(),
                    schedule,
                    ground: self.ground.clone(),
                    integrator: self.integrator,
                    dt,
                })
            }
            None => Plant::Chain(Discrete {
                chain: self.chain.clone(),
                integrator: self.integrator,
                dt,
            }),
        };
        let r = if self.control_weight.is_empty() {
            vec![1.0; nu]
        } else {
            check_len("control_weight", &self.control_weight, nu)?;
            for (i, &w) in self.control_weight.iter().enumerate() {
                check_positive(&format!("control_weight[{i}]"), w)?;
            }
            self.control_weight.clone()
        };
        let q = if self.state_weight.is_empty() {
            vec![0.0; nx]
        } else {
            check_len("state_weight", &self.state_weight, nx)?;
            for (i, &w) in self.state_weight.iter().enumerate() {
                if w < 0.0 {
                    return Err(ProblemError::Invalid {
                        field: format!("state_weight[{i}]"),
                        value: w,
                        expected: "finite and non-negative".into(),
                    });
                }
            }
            self.state_weight.clone()
        };
        let terminal_weight = match self.terminal {
            Terminal::Hard => None,
            Terminal::Soft { weight } => {
                check_positive("terminal.weight", weight)?;
                Some(weight)
            }
        };
        if let Some(u) = &self.torque_limit {
            check_len("torque_limit", u, nu)?;
            for (i, &v) in u.iter().enumerate() {
                check_positive(&format!("torque_limit[{i}]"), v)?;
            }
        }
        if self.obstacles.len() > MAX_OBSTACLES {
            return Err(ProblemError::Obstacles {
                got: self.obstacles.len(),
                max: MAX_OBSTACLES,
            });
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            o.validate(k)?;
        }
        if !(self.obstacle_margin.is_finite() && self.obstacle_margin >= 0.0) {
            return Err(ProblemError::Invalid {
                field: "obstacle_margin".into(),
                value: self.obstacle_margin,
                expected: "finite and non-negative".into(),
            });
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(ProblemError::Invalid {
                field: "friction".into(),
                value: self.friction,
                expected: "finite and non-negative".into(),
            });
        }
        check_positive("pd.kp", self.pd.kp)?;
        check_finite_value("pd.kv", self.pd.kv)?;
        if self.via_points.len() > MAX_VIA_POINTS {
            return Err(ProblemError::ViaPoints {
                got: self.via_points.len(),
                max: MAX_VIA_POINTS,
            });
        }
        let mut constraints = Vec::new();
        for (index, v) in self.via_points.iter().enumerate() {
            check_finite_value(&format!("via_points[{index}].time"), v.time)?;
            // Refused before it becomes a step count, which would saturate.
            if !(v.time > 0.0 && v.time < self.horizon) {
                return Err(ProblemError::ViaTime {
                    index,
                    time: v.time,
                    horizon: self.horizon,
                });
            }
            let step = (v.time / dt).round();
            if !(step >= 1.0 && step < self.steps as f64) {
                return Err(ProblemError::ViaStep {
                    index,
                    step: step.max(0.0) as usize,
                    steps: self.steps,
                });
            }
            let step = step as usize;
            let kind = match &v.target {
                ViaTarget::Joints { q } => {
                    check_len(&format!("via_points[{index}].q"), q, nq)?;
                    ConstraintKind::State {
                        index: (0..nq).collect(),
                        target: q.clone(),
                    }
                }
                ViaTarget::EndEffector { x, y } => {
                    check_finite_value(&format!("via_points[{index}].x"), *x)?;
                    check_finite_value(&format!("via_points[{index}].y"), *y)?;
                    // A floating root reaches anywhere.
                    let reach = match &self.tree {
                        Some(_) => f64::INFINITY,
                        None => self.chain.reach(),
                    };
                    if x.hypot(*y) > reach {
                        return Err(ProblemError::Unreachable {
                            index,
                            x: *x,
                            y: *y,
                            reach,
                        });
                    }
                    ConstraintKind::EndEffector([*x, *y])
                }
            };
            constraints.push(StateConstraint { step, kind });
        }
        if let Plant::Character(c) = &model {
            let s = &c.schedule;
            for t in (1..self.steps).filter(|&t| s.touchdown(t)) {
                let before = s.active(t - 1);
                let points = s.active(t).iter().filter(|k| !before.contains(k));
                constraints.push(StateConstraint {
                    step: t,
                    kind: ConstraintKind::Ground(points.copied().collect()),
                });
            }
        }
        constraints.sort_by_key(|c| c.step);
        for (k, &i) in self.free_terminal.iter().enumerate() {
            if i >= nx || self.free_terminal[..k].contains(&i) {
                return Err(ProblemError::Invalid {
                    field: format!("free_terminal[{k}]"),
                    value: i as f64,
                    expected: format!("a state index below nx = {nx}, listed once"),
                });
            }
        }
        if terminal_weight.is_some() && !self.free_terminal.is_empty() {
            return Err(ProblemError::Invalid {
                field: "free_terminal".into(),
                value: self.free_terminal.len() as f64,
                expected: "empty with a soft terminal (it weighs every component)".into(),
            });
        }
        // In increasing order: the fixed components, and the free ones.
        let (mut index, mut free_terminal) = (Vec::new(), Vec::new());
        for i in 0..nx {
            if self.free_terminal.contains(&i) {
                free_terminal.push(i);
            } else {
                index.push(i);
            }
        }
        if terminal_weight.is_none() && !index.is_empty() {
            let mut target = Vec::with_capacity(index.len());
            for &i in &index {
                target.push(self.goal[i]);
            }
            constraints.push(StateConstraint {
                step: self.steps,
                kind: ConstraintKind::State { index, target },
            });
        }
        let ocp = Ocp {
            model,
            x0: self.start.clone(),
            goal: self.goal.clone(),
            steps: self.steps,
            r,
            q,
            terminal_weight,
            free_terminal,
            umax: self.torque_limit.clone(),
            constraints,
            obstacles: self.obstacles.clone(),
            margin: self.obstacle_margin,
            friction: self.friction,
            pd: self.pd,
        };
        let goal_fixed =
            ocp.terminal_weight.is_none() && ocp.free_terminal.iter().all(|&i| i >= nq);
        ocp.check_clear(goal_fixed)?;
        Ok(ocp)
    }
}

impl StateConstraint {
    pub fn dim(&self) -> usize {
        match &self.kind {
            ConstraintKind::State { index, .. } => index.len(),
            ConstraintKind::EndEffector(_) => 2,
            ConstraintKind::Ground(points) => points.len(),
        }
    }

    /// The rows of a kind that depends on q alone, generic over the scalar
    /// so that duals give their derivatives.
    fn pose_rows<T: Real>(&self, plant: &Plant, q: &[T], out: &mut [T]) {
        match &self.kind {
            ConstraintKind::State { .. } => unreachable!("state rows are linear in x"),
            ConstraintKind::EndEffector(p) => {
                let e = plant.end_effector(q);
                out[0] = e[0] - T::cst(p[0]);
                out[1] = e[1] - T::cst(p[1]);
            }
            ConstraintKind::Ground(points) => {
                let Plant::Character(c) = plant else {
                    unreachable!("ground rows are built for characters only")
                };
                for (o, &k) in out.iter_mut().zip(points) {
                    let p = contact_position(&c.tree, q, k);
                    *o = p[1] + (-ground::height(&c.ground, p[0].re()));
                }
            }
        }
    }

    /// c(x) into `out` (length [`dim`](Self::dim)).
    pub fn eval(&self, plant: &Plant, x: &[f64], out: &mut [f64]) {
        match &self.kind {
            ConstraintKind::State { index, target } => {
                for (r, (&i, g)) in index.iter().zip(target).enumerate() {
                    out[r] = x[i] - g;
                }
            }
            _ => self.pose_rows(plant, &x[..plant.nq()], &mut out[..self.dim()]),
        }
    }

    /// ∂c/∂x, a dim × nx matrix written into the top-left of `jac`.
    pub fn jacobian(&self, plant: &Plant, x: &[f64], jac: &mut DMatrix<f64>) {
        let (n, d) = (plant.nq(), self.dim());
        for r in 0..d {
            for c in 0..2 * n {
                jac[(r, c)] = 0.0;
            }
        }
        match &self.kind {
            ConstraintKind::State { index, .. } => {
                for (r, &i) in index.iter().enumerate() {
                    jac[(r, i)] = 1.0;
                }
            }
            _ => {
                let mut qd = [Dual::<f64, MAX_LINKS>::constant(0.0); MAX_LINKS];
                for i in 0..n {
                    qd[i] = Dual::var(x[i], i);
                }
                let mut e = [Dual::<f64, MAX_LINKS>::constant(0.0); MAX_CONTACTS];
                self.pose_rows(plant, &qd[..n], &mut e[..d]);
                for r in 0..d {
                    for i in 0..n {
                        jac[(r, i)] = e[r].eps[i];
                    }
                }
            }
        }
    }

    /// Σ_r w_r ∇²c_r(x), written into the top-left nx × nx of `h`
    /// (zero for the linear constraints).
    pub fn weighted_hessian(&self, plant: &Plant, x: &[f64], w: &[f64], h: &mut DMatrix<f64>) {
        let (n, d) = (plant.nq(), self.dim());
        for r in 0..2 * n {
            for c in 0..2 * n {
                h[(r, c)] = 0.0;
            }
        }
        if let ConstraintKind::State { .. } = self.kind {
            return;
        }
        type D1 = Dual<f64, 1>;
        type Nested = Dual<D1, MAX_LINKS>;
        for j in 0..n {
            let mut qd = [Nested::constant(D1::constant(0.0)); MAX_LINKS];
            Dual::hessian_column(&x[..n], j, &mut qd);
            let mut e = [Nested::constant(D1::constant(0.0)); MAX_CONTACTS];
            self.pose_rows(plant, &qd[..n], &mut e[..d]);
            for i in 0..n {
                h[(i, j)] = (0..d).map(|r| w[r] * e[r].eps[i].eps[0]).sum();
            }
        }
    }
}

impl Ocp {
    pub fn nx(&self) -> usize {
        self.model.nx()
    }
    pub fn nu(&self) -> usize {
        self.model.nu()
    }
    pub fn nq(&self) -> usize {
        self.model.nq()
    }
    pub fn dt(&self) -> f64 {
        self.model.dt()
    }
    pub fn has_state_cost(&self) -> bool {
        self.q.iter().any(|&w| w != 0.0)
    }

    /// The effort uᵀRu of one stage, summed in index order.
    #[inline]
    fn effort(&self, u: &[f64]) -> f64 {
        let mut c = 0.0;
        for i in 0..u.len() {
            c += self.r[i] * u[i] * u[i];
        }
        c
    }

    /// Running cost ℓ_t = uᵀRu + (x − x_g)ᵀQ(x − x_g).
    pub fn running_cost(&self, x: &[f64], u: &[f64]) -> f64 {
        let mut c = self.effort(u);
        for i in 0..x.len() {
            let d = x[i] - self.goal[i];
            c += self.q[i] * d * d;
        }
        c
    }

    /// Terminal cost: w ‖x_N − x_g‖² when soft, else 0.
    pub fn terminal_cost(&self, x: &[f64]) -> f64 {
        match self.terminal_weight {
            Some(w) => {
                w * x
                    .iter()
                    .zip(&self.goal)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
            }
            None => 0.0,
        }
    }

    /// J of a trajectory (flat xs of (N+1)·2n, us of N·n).
    pub fn cost(&self, xs: &[f64], us: &[f64]) -> f64 {
        let (nx, nu) = (self.nx(), self.nu());
        if !self.has_state_cost() {
            // Minimum effort (every preset): each state term q_i d_i² is
            // +0 for a finite state and does not change the sum, so this is
            // J to the bit; a non-finite state still makes J NaN, as the
            // terms would. `cost` is evaluated at every line-search trial of
            // the adjoint method, where skipping the zero state terms halves
            // its work.
            let mut j = 0.0;
            for u in us.chunks_exact(nu) {
                j += self.effort(u);
            }
            if !crate::numeric::dense::all_finite(&xs[..self.steps * nx]) {
                return f64::NAN;
            }
            return j + self.terminal_cost(&xs[self.steps * nx..]);
        }
        let mut j = 0.0;
        for t in 0..self.steps {
            j += self.running_cost(&xs[t * nx..(t + 1) * nx], &us[t * nu..(t + 1) * nu]);
        }
        j + self.terminal_cost(&xs[self.steps * nx..])
    }

    /// max-abs of x_N − x_g over the components the terminal condition
    /// fixes.
    pub fn terminal_error(&self, xs: &[f64]) -> f64 {
        let nx = self.nx();
        let mut worst = 0.0;
        for (i, (a, b)) in xs[self.steps * nx..].iter().zip(&self.goal).enumerate() {
            if !self.free_terminal.contains(&i) {
                worst = max_nan(worst, (a - b).abs());
            }
        }
        worst
    }

    /// max-abs of all equality-constraint residuals (terminal and via-points).
    pub fn constraint_violation(&self, xs: &[f64]) -> f64 {
        let nx = self.nx();
        let mut buf = [0.0; MAX_STATE];
        let mut worst: f64 = 0.0;
        for c in &self.constraints {
            let m = c.dim();
            c.eval(
                &self.model,
                &xs[c.step * nx..(c.step + 1) * nx],
                &mut buf[..m],
            );
            worst = max_nan(worst, max_abs(&buf[..m]));
        }
        worst
    }

    /// max over t, i of (|u_t,i| − u_max,i)₊, or 0 without limits.
    pub fn bound_violation(&self, us: &[f64]) -> f64 {
        match &self.umax {
            None => 0.0,
            Some(lim) => us
                .chunks_exact(self.nu())
                .flat_map(|u| u.iter().zip(lim).map(|(a, l)| positive_part(a.abs() - l)))
                .fold(0.0, max_nan),
        }
    }

    /// The largest excess over an inequality: the torque bounds, the path
    /// rows and the stage rows. NaN if any value is.
    pub fn inequality_violation(&self, xs: &[f64], us: &[f64]) -> f64 {
        max_nan(
            max_nan(self.bound_violation(us), self.path_violation(xs)),
            self.stage_violation(xs, us),
        )
    }

    /// The contact schedule's phases, (name, steps); an arm's one, `all`.
    pub fn phases(&self) -> Vec<(String, usize)> {
        match &self.model {
            Plant::Chain(_) => vec![("all".into(), self.steps)],
            Plant::Character(c) => c.schedule.spans().map(|(n, k)| (n.into(), k)).collect(),
        }
    }

    /// Total number of equality-constraint rows.
    pub fn constraint_rows(&self) -> usize {
        self.constraints.iter().map(|c| c.dim()).sum()
    }

    /// Clamps u into the torque box.
    pub fn project_controls(&self, u: &mut [f64]) {
        if let Some(lim) = &self.umax {
            for (i, v) in u.iter_mut().enumerate() {
                let l = lim[i % lim.len()];
                *v = v.clamp(-l, l);
            }
        }
    }
}

/// `T::re` for a slice: the plain values of a dual-valued vector.
pub fn values<T: Real>(v: &[T], out: &mut [f64]) {
    for (o, x) in out.iter_mut().zip(v) {
        *o = x.re();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;

    #[test]
    fn bad_fields_are_named_typed_errors() {
        let good = presets::preset("seed").unwrap();
        let mut p = good.clone();
        p.steps = 0;
        assert_eq!(
            p.discretise().unwrap_err(),
            ProblemError::Steps {
                got: 0,
                max: MAX_STEPS
            }
        );
        p.steps = MAX_STEPS + 1;
        assert!(matches!(p.discretise(), Err(ProblemError::Steps { .. })));
        let mut p = good.clone();
        p.horizon = -1.0;
        let e = p.discretise().unwrap_err();
        assert!(e.to_string().contains("horizon"), "{e}");
        let mut p = good.clone();
        p.start[2] = f64::NAN;
        let e = p.discretise().unwrap_err();
        assert!(matches!(&e, ProblemError::NonFinite { field, index: 2, .. } if field == "start"));
        let mut p = good.clone();
        p.goal.pop();
        assert!(matches!(
            p.discretise(),
            Err(ProblemError::Length {
                expected: 4,
                got: 3,
                ..
            })
        ));
        let mut p = good.clone();
        p.chain.links[0].mass = -2.0;
        assert!(matches!(p.discretise(), Err(ProblemError::Model(_))));
        let mut p = good.clone();
        p.via_points.push(ViaPoint {
            time: 1.0,
            target: ViaTarget::EndEffector { x: 5.0, y: 0.0 },
        });
        assert!(matches!(
            p.discretise(),
            Err(ProblemError::Unreachable { .. })
        ));
        for (time, inside) in [(2.0, false), (1e300, false), (-1.0, false), (0.001, true)] {
            let mut p = good.clone();
            p.via_points.push(ViaPoint {
                time,
                target: ViaTarget::Joints { q: vec![0.0, 0.0] },
            });
            let e = p.discretise().unwrap_err();
            // Inside the horizon but rounding to step 0: the step is named.
            if inside {
                assert!(matches!(e, ProblemError::ViaStep { step: 0, .. }), "{e}");
            } else {
                assert!(matches!(e, ProblemError::ViaTime { .. }), "{e}");
                assert!(e.to_string().len() < 90, "{e}");
            }
            assert_eq!(e.field(), "via_points[0].time");
        }
        let mut p = good;
        p.torque_limit = Some(vec![1.0, 0.0]);
        assert!(p.discretise().is_err());
    }

    /// A free terminal component is an index into the state, listed once,
    /// with the hard terminal only; the terminal constraint and the
    /// terminal error then leave it out, and an empty list changes nothing.
    #[test]
    fn free_terminal_components_are_checked_and_left_out() {
        let good = presets::preset("seed").unwrap();
        for (free, field) in [
            (vec![4], "free_terminal[0]"),
            (vec![1, usize::MAX], "free_terminal[1]"),
            (vec![2, 3, 2], "free_terminal[2]"),
        ] {
            let mut p = good.clone();
            p.free_terminal = free;
            let e = p.discretise().unwrap_err();
            assert_eq!(e.field(), field, "{e}");
        }
        let mut p = good.clone();
        p.free_terminal = vec![3];
        p.terminal = Terminal::Soft { weight: 10.0 };
        assert_eq!(p.discretise().unwrap_err().field(), "free_terminal");

        let full = good.discretise().unwrap();
        let mut p = good.clone();
        p.free_terminal = vec![3, 1];
        let ocp = p.discretise().unwrap();
        let last = ocp.constraints.last().unwrap();
        assert_eq!(
            last.kind,
            ConstraintKind::State {
                index: vec![0, 2],
                target: vec![good.goal[0], good.goal[2]],
            }
        );
        let mut xs = vec![0.0; (ocp.steps + 1) * 4];
        xs[ocp.steps * 4..].copy_from_slice(&[good.goal[0], 5.0, good.goal[2] + 1e-3, -7.0]);
        assert_eq!(ocp.terminal_error(&xs), 1e-3);
        assert_eq!(ocp.constraint_violation(&xs), 1e-3);
        assert_eq!(full.terminal_error(&xs), 7.0);

        p.free_terminal = vec![0, 1, 2, 3];
        let ocp = p.discretise().unwrap();
        assert!(ocp.constraints.is_empty());
        assert_eq!(ocp.terminal_error(&xs), 0.0);

        // Written even when empty (the JSON reader takes the fields a
        // problem writes as the fields it knows), and optional to read.
        let json = serde_json::to_string(&good).unwrap();
        assert!(json.contains(r#""free_terminal":[]"#), "{json}");
        let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
        v.as_object_mut().unwrap().remove("free_terminal");
        let back: Problem = crate::json::parse(&v.to_string(), "problem", "").unwrap();
        assert!(back.free_terminal.is_empty());
        let mut p = good;
        p.free_terminal = vec![2];
        let back: Problem =
            crate::json::parse(&serde_json::to_string(&p).unwrap(), "problem", "").unwrap();
        assert_eq!(back.free_terminal, [2]);
    }

    /// The minimum-effort shortcut of `Ocp::cost` gives the bits of the sum
    /// of running and terminal costs, and a non-finite state still gives a
    /// non-finite J.
    #[test]
    fn effort_only_cost_is_the_full_sum_and_sees_non_finite_states() {
        let mut soft = presets::preset("seed").unwrap();
        soft.terminal = Terminal::Soft { weight: 3.0 };
        for p in [presets::preset("chain5").unwrap(), soft] {
            let ocp = p.discretise().unwrap();
            assert!(!ocp.has_state_cost());
            let (nx, nu, n) = (ocp.nx(), ocp.nu(), ocp.steps);
            let xs: Vec<f64> = (0..(n + 1) * nx)
                .map(|k| (k as f64 * 0.37).sin() * 3.0)
                .collect();
            let us: Vec<f64> = (0..n * nu)
                .map(|k| (k as f64 * 0.11).cos() * 20.0)
                .collect();
            let mut full = 0.0;
            for t in 0..n {
                full += ocp.running_cost(&xs[t * nx..(t + 1) * nx], &us[t * nu..(t + 1) * nu]);
            }
            full += ocp.terminal_cost(&xs[n * nx..]);
            assert_eq!(ocp.cost(&xs, &us).to_bits(), full.to_bits());
            for bad in [f64::NAN, f64::INFINITY] {
                let mut x = xs.clone();
                x[(n / 2) * nx + 1] = bad;
                assert!(!ocp.cost(&x, &us).is_finite());
            }
        }
    }

    /// The seed preset as JSON with `edit` applied.
    fn seed_json(edit: impl FnOnce(&mut serde_json::Value)) -> String {
        let mut v = serde_json::to_value(presets::preset("seed").unwrap()).unwrap();
        edit(&mut v);
        v.to_string()
    }

    #[test]
    fn parse_errors_name_the_path_and_the_expected_type() {
        let e =
            Problem::from_json(&seed_json(|v| v["steps"] = serde_json::json!(1.5))).unwrap_err();
        assert_eq!(e.field, "steps");
        assert_eq!(e.message, "steps: expected a whole number ≥ 0, got 1.5");
        let e = Problem::from_json(&seed_json(|v| v["steps"] = serde_json::json!(-3))).unwrap_err();
        assert_eq!(e.message, "steps: expected a whole number ≥ 0, got -3");
        let e = Problem::from_json(&seed_json(|v| {
            v["chain"]["links"][1]["mass"] = serde_json::json!("heavy")
        }))
        .unwrap_err();
        assert_eq!(e.field, "chain.links[1].mass");
        assert_eq!(
            e.message,
            "chain.links[1].mass: expected a number, got \"heavy\""
        );
        let e = Problem::from_json(&seed_json(|v| v["start"] = serde_json::json!({"q": 1})))
            .unwrap_err();
        assert_eq!(e.field, "start");
        assert_eq!(e.message, "start: expected an array, got an object");
        let e = Problem::from_json(&seed_json(|v| {
            v["integrator"] = serde_json::json!("leapfrog")
        }))
        .unwrap_err();
        assert_eq!(e.field, "integrator");
        assert!(e.message.contains("leapfrog"), "{}", e.message);
        // A missing field is named by its own path; a key close to it is
        // pointed out as the likely misspelling.
        let e = Problem::from_json(&seed_json(|v| {
            let steps = v["steps"].clone();
            let o = v.as_object_mut().unwrap();
            o.remove("steps");
            o.insert("stpes".into(), steps);
        }))
        .unwrap_err();
        assert_eq!(e.field, "steps");
        assert_eq!(
            e.message,
            "steps: missing (is `stpes` a misspelling of it?)"
        );
        let e = Problem::from_json(&seed_json(|v| {
            v["chain"]["links"][0]
                .as_object_mut()
                .unwrap()
                .remove("com");
        }))
        .unwrap_err();
        assert_eq!(e.field, "chain.links[0].com");
        // Only JSON syntax errors have a position, and name the whole input.
        let e =
            Problem::from_json(&seed_json(|v| v["steps"] = serde_json::json!(1.5))).unwrap_err();
        assert!(!e.message.contains("line"), "{}", e.message);
        let e = Problem::from_json("{\"chain\": ").unwrap_err();
        assert_eq!(e.field, "problem");
        assert!(e.message.contains("line 1"), "{}", e.message);
    }

    #[test]
    fn unknown_fields_are_refused_naming_the_nearest_valid_one() {
        type Case = (fn(&mut serde_json::Value), &'static str, &'static str);
        let cases: [Case; 6] = [
            (
                |v| v["torque_limits"] = serde_json::json!([1.0, 1.0]),
                "torque_limits",
                "unknown field `torque_limits`: did you mean `torque_limit`?",
            ),
            (
                |v| v["chain"]["links"][1]["mas"] = serde_json::json!(1.0),
                "chain.links[1].mas",
                "unknown field `chain.links[1].mas`: did you mean `chain.links[1].mass`?",
            ),
            (
                |v| v["pd"]["kd"] = serde_json::json!(1.0),
                "pd.kd",
                "unknown field `pd.kd`: did you mean `pd.kp`?",
            ),
            (
                |v| v["terminal"] = serde_json::json!({"kind": "hard", "weight": 3.0}),
                "terminal.weight",
                "unknown field `terminal.weight` (the fields of terminal are: kind)",
            ),
            (
                // A via-point's target is flattened into it.
                |v| {
                    v["via_points"] = serde_json::json!([
                        {"time": 1.0, "kind": "end-effector", "x": 0.5, "y": 1.0, "z": 0.0}
                    ])
                },
                "via_points[0].z",
                "unknown field `via_points[0].z`: did you mean `via_points[0].x`?",
            ),
            (
                |v| v["colour"] = serde_json::json!("red"),
                "colour",
                "unknown field `colour` (the fields of problem are: chain, control_weight, \
                 free_terminal, friction, goal, ground, horizon, integrator, obstacle_margin, \
                 obstacles, pd, phases, start, state_weight, steps, terminal, torque_limit, tree, \
                 via_points)",
            ),
        ];
        for (edit, field, message) in cases {
            let e = Problem::from_json(&seed_json(edit)).unwrap_err();
            assert_eq!(e.field, field);
            assert_eq!(e.message, message);
        }
        // Every field a problem writes is read back.
        let p = presets::preset("seed_limited").unwrap();
        assert_eq!(
            Problem::from_json(&serde_json::to_string(&p).unwrap()).unwrap(),
            p
        );
    }

    #[test]
    fn validation_names_the_index_at_fault() {
        let good = presets::preset("seed").unwrap();
        let mut p = good.clone();
        p.state_weight = vec![0.0, 1.0, -2.0, 0.0];
        let e = p.discretise().unwrap_err();
        assert_eq!(e.field(), "state_weight[2]");
        assert_eq!(
            e.to_string(),
            "state_weight[2] must be finite and non-negative, got -2"
        );
        let mut p = good.clone();
        p.control_weight = vec![1.0, 0.0];
        assert_eq!(p.discretise().unwrap_err().field(), "control_weight[1]");
        let mut p = good.clone();
        p.torque_limit = Some(vec![1.0, -1.0]);
        assert_eq!(p.discretise().unwrap_err().field(), "torque_limit[1]");
        let mut p = good.clone();
        p.pd.kv = f64::NAN;
        let e = p.discretise().unwrap_err();
        assert_eq!(e.field(), "pd.kv");
        assert_eq!(e.to_string(), "pd.kv must be finite, got NaN");
        let mut p = good.clone();
        p.via_points.push(ViaPoint {
            time: 1.0,
            target: ViaTarget::EndEffector {
                x: 0.5,
                y: f64::INFINITY,
            },
        });
        assert_eq!(p.discretise().unwrap_err().field(), "via_points[0].y");
    }

    #[test]
    fn the_via_point_count_is_bounded() {
        let mut p = presets::preset("seed").unwrap();
        let v = ViaPoint {
            time: 1.0,
            target: ViaTarget::EndEffector { x: 0.5, y: 1.0 },
        };
        p.via_points = vec![v.clone(); MAX_VIA_POINTS];
        p.discretise().unwrap();
        p.via_points = vec![v; 100_000];
        let e = p.discretise().unwrap_err();
        assert_eq!(
            e,
            ProblemError::ViaPoints {
                got: 100_000,
                max: MAX_VIA_POINTS
            }
        );
        assert_eq!(e.field(), "via_points");
    }

    #[test]
    fn partial_pd_gains_keep_the_other_default() {
        let mut v = serde_json::to_value(presets::preset("seed").unwrap()).unwrap();
        v["pd"] = serde_json::json!({"kp": 30});
        let p = Problem::from_json(&v.to_string()).unwrap();
        assert_eq!(p.pd.kp, 30.0);
        assert_eq!(p.pd.kv, PdGains::default().kv);
    }

    #[test]
    fn json_round_trip_and_defaults() {
        let p = presets::preset("seed_limited").unwrap();
        let s = serde_json::to_string(&p).unwrap();
        let back: Problem = serde_json::from_str(&s).unwrap();
        assert_eq!(p, back);
        let minimal = r#"{"chain":{"links":[{"mass":1,"length":1,"com":0.5,"inertia":0.1}]},
            "start":[0,0],"goal":[1,0],"horizon":1,"steps":10}"#;
        let p: Problem = serde_json::from_str(minimal).unwrap();
        let ocp = p.discretise().unwrap();
        assert_eq!(ocp.r, vec![1.0]);
        assert_eq!(ocp.constraints.len(), 1);
        assert_eq!(p.pd, PdGains::default());
        assert!(serde_json::from_str::<Problem>("{\"chain\":3}").is_err());
    }

    #[test]
    fn end_effector_constraint_derivatives_match_differences() {
        let chain = Plant::Chain(Discrete {
            chain: Chain::uniform(3, 1.0, 0.7),
            integrator: Integrator::Euler,
            dt: 0.01,
        });
        let c = StateConstraint {
            step: 1,
            kind: ConstraintKind::EndEffector([0.3, 0.2]),
        };
        let x = [0.3, -0.5, 1.1, 0.0, 0.0, 0.0];
        let mut jac = DMatrix::zeros(2, 6);
        c.jacobian(&chain, &x, &mut jac);
        let w = [0.7, -1.3];
        let mut h = DMatrix::zeros(6, 6);
        c.weighted_hessian(&chain, &x, &w, &mut h);
        let eval = |x: &[f64]| {
            let mut o = [0.0; 2];
            c.eval(&chain, x, &mut o);
            o
        };
        let hstep = 1e-6;
        for k in 0..3 {
            let mut xp = x;
            let mut xm = x;
            xp[k] += hstep;
            xm[k] -= hstep;
            let (a, b) = (eval(&xp), eval(&xm));
            for r in 0..2 {
                let fd = (a[r] - b[r]) / (2.0 * hstep);
                assert!((fd - jac[(r, k)]).abs() < 1e-8);
            }
            let mut ja = DMatrix::zeros(2, 6);
            let mut jb = DMatrix::zeros(2, 6);
            c.jacobian(&chain, &xp, &mut ja);
            c.jacobian(&chain, &xm, &mut jb);
            for j in 0..3 {
                let fd = (w[0] * (ja[(0, j)] - jb[(0, j)]) + w[1] * (ja[(1, j)] - jb[(1, j)]))
                    / (2.0 * hstep);
                assert!((fd - h[(j, k)]).abs() < 1e-7);
            }
        }
    }
}
