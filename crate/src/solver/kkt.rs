//! The solver-independent first-order optimality (KKT) check.
//!
//! For the Lagrangian
//!
//! ```text
//!   ℒ = J + Σ_t λ_{t+1}ᵀ (F(x_t, u_t) − x_{t+1}) + Σ_j ν_jᵀ c_j(x_{t_j}) + bound terms
//! ```
//!
//! a KKT point has multipliers λ_1 … λ_N, ν with
//!
//! ```text
//!   u-stationarity  2R u_t + F_u,tᵀ λ_{t+1} = 0          (t = 0 … N−1, free u_t,i)
//!   x-stationarity  2Q(x_t − x_g) + F_x,tᵀ λ_{t+1} − λ_t + C_tᵀ ν_t − G_tᵀ μ_t = 0   (1 ≤ t < N)
//!                   Φ_x − λ_N + C_Nᵀ ν_N − G_Nᵀ μ_N = 0
//! ```
//!
//! with μ_t ≥ 0 the multipliers of the path rows g(x_t) ≥ 0 that are
//! active (g ≤ [`ACTIVE_TOL`] m); an inactive row has μ = 0 and no column.
//! The least-squares μ is not constrained in sign: the residuals are taken
//! with max(μ, 0), so a row whose multiplier comes out negative (the
//! solution would improve by leaving the obstacle) leaves its share in the
//! x residual.
//!
//! where a u_t,i at a torque limit has its own bound multiplier, so that its
//! row only asks the sign that pushes against the limit
//! ([`projected_residual`]). [`kkt`] finds λ and ν from (x, u) alone, by
//! least squares over all these equations at once, and reports what remains.
//! It takes nothing from the solver that produced (x, u): not its
//! multipliers, not its stopping measure.
//!
//! The equations are linear in y = (λ_1, ν_1, …, λ_N, ν_N) with a block
//! bidiagonal matrix: the u-rows of step t−1 and the x-rows of step t touch
//! y_t and y_{t+1} only. They are solved as one banded least-squares problem
//! by Householder QR stage by stage (each stage's rows reduced on y_t, the
//! remainder carried to y_{t+1} and compressed to at most dim y_{t+1} rows),
//! then back substitution. That is an orthogonal factorisation of the whole
//! matrix, so the residual it leaves is the least-squares residual to within
//! ε‖A‖‖y‖, however unstable the dynamics: on chain5 (‖∂x_N/∂u_0‖ ≈ 1e18) a
//! backward sweep λ_t = F_xᵀλ_{t+1} + … from the end amplifies rounding past
//! any use, while here ‖y‖ is the size of the costates (≈ 1e4).

use super::method::{Multipliers, Trajectory};
use crate::diff::plant::jacobian;
use crate::numeric::maxima::{max_abs, max_nan, positive_part};
use crate::problem::Ocp;
use nalgebra::DMatrix;

/// What remains of the first-order conditions at (x, u) with the
/// least-squares multipliers.
#[derive(Clone, Debug, PartialEq)]
pub struct KktReport {
    /// max over t, i of the u-stationarity residual (sign-projected at active
    /// torque limits), absolute.
    pub u_residual: f64,
    /// max-abs of the x-stationarity residuals, absolute.
    pub x_residual: f64,
    /// max_t,i |2R u_t,i|, the size of the effort gradient the residuals
    /// are measured against.
    pub effort_scale: f64,
    /// max(u_residual, x_residual) / effort_scale (the absolute residual
    /// when effort_scale is 0). NaN if anything it is built from is.
    pub stationarity: f64,
    /// max-abs of the equality residuals, the dynamics defects and the bound
    /// excess.
    pub violation: f64,
    /// The least-squares λ (costates) and ν (constraints).
    pub multipliers: Multipliers,
}

/// Relative distance to a torque limit below which a component counts as active.
pub const ACTIVE_TOL: f64 = 1e-7;

/// F_x and F_u along a trajectory, and its violation: max-abs of the
/// equality residuals, the dynamics defects and the bound excess.
struct Linearisation {
    fx: Vec<DMatrix<f64>>,
    fu: Vec<DMatrix<f64>>,
    violation: f64,
}

fn linearise(ocp: &Ocp, traj: &Trajectory) -> Linearisation {
    let (nx, nu, n_steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    let mut fx = vec![DMatrix::zeros(nx, nx); n_steps];
    let mut fu = vec![DMatrix::zeros(nx, nu); n_steps];
    let mut next = vec![0.0; nx];
    let mut defect: f64 = 0.0;
    for t in 0..n_steps {
        jacobian(
            &ocp.model,
            t,
            traj.x(t),
            traj.u(t),
            &mut next,
            &mut fx[t],
            &mut fu[t],
        );
        for (a, b) in next.iter().zip(traj.x(t + 1)) {
            defect = max_nan(defect, (a - b).abs());
        }
    }
    let violation = max_nan(
        max_nan(ocp.constraint_violation(&traj.xs), defect),
        ocp.inequality_violation(&traj.xs, &traj.us),
    );
    Linearisation { fx, fu, violation }
}

/// Residual of one component g = ∂ℒ/∂u_t,i: |g| where u is free, and only
/// the part pushing into the box where u sits at a torque limit. The one
/// rule for every solver's first-order measure and for the checks. NaN for
/// a NaN g.
pub fn projected_residual(ocp: &Ocp, u: f64, i: usize, g: f64) -> f64 {
    match &ocp.umax {
        Some(lim) if u >= lim[i] - ACTIVE_TOL * lim[i].max(1.0) => positive_part(g),
        Some(lim) if u <= -lim[i] + ACTIVE_TOL * lim[i].max(1.0) => positive_part(-g),
        _ => g.abs(),
    }
}

/// Whether u_t,i is free (not at a torque limit, to [`ACTIVE_TOL`]).
fn is_free(ocp: &Ocp, u: f64, i: usize) -> bool {
    match &ocp.umax {
        None => true,
        Some(lim) => u.abs() < lim[i] - ACTIVE_TOL * lim[i].max(1.0),
    }
}

/// Rows of the least-squares problem acting on y_t (`d` columns) and
/// y_{t+1} (`e` columns), with their right-hand side.
struct Rows {
    d: usize,
    e: usize,
    /// Row-major, each row d + e + 1 long: coefficients on y_t, on y_{t+1},
    /// then the right-hand side.
    data: Vec<f64>,
}

impl Rows {
    fn new(d: usize, e: usize) -> Self {
        Rows {
            d,
            e,
            data: Vec::new(),
        }
    }

    fn width(&self) -> usize {
        self.d + self.e + 1
    }

    fn len(&self) -> usize {
        self.data.len() / self.width()
    }

    fn push(&mut self) -> &mut [f64] {
        let w = self.width();
        self.data.resize(self.data.len() + w, 0.0);
        let n = self.data.len();
        &mut self.data[n - w..]
    }

    fn at(&mut self, r: usize, c: usize) -> &mut f64 {
        let w = self.width();
        &mut self.data[r * w + c]
    }

    /// Householder QR on the first `cols` columns, applied to every column:
    /// afterwards row k < min(rows, cols) holds R's row k and the rows below
    /// are zero in those columns.
    fn triangularise(&mut self, cols: usize) {
        let (rows, w) = (self.len(), self.width());
        let mut v = vec![0.0; rows];
        for j in 0..cols.min(rows) {
            let norm = (j..rows)
                .map(|r| self.data[r * w + j].powi(2))
                .sum::<f64>()
                .sqrt();
            if norm == 0.0 || !norm.is_finite() {
                continue;
            }
            let x0 = self.data[j * w + j];
            let alpha = if x0 > 0.0 { -norm } else { norm };
            for r in j..rows {
                v[r] = self.data[r * w + j];
            }
            v[j] -= alpha;
            let vv: f64 = (j..rows).map(|r| v[r] * v[r]).sum();
            if vv == 0.0 {
                continue;
            }
            for c in j..w {
                let dot: f64 = (j..rows).map(|r| v[r] * self.data[r * w + c]).sum();
                let f = 2.0 * dot / vv;
                for r in j..rows {
                    self.data[r * w + c] -= f * v[r];
                }
            }
        }
    }
}

/// The KKT check of the module doc at (x, u).
pub fn kkt(ocp: &Ocp, traj: &Trajectory) -> KktReport {
    let (nx, nu, n_steps) = (ocp.nx(), ocp.nu(), ocp.steps);
    let plant = &ocp.model;
    let lin = linearise(ocp, traj);
    // The constraints of each step, with their Jacobians; those at step 0
    // act on the fixed x_0 and enter no stationarity row.
    let mut at_step: Vec<Vec<(usize, DMatrix<f64>)>> = vec![Vec::new(); n_steps + 1];
    let mut offset = Vec::with_capacity(ocp.constraints.len());
    let mut o = 0;
    for (k, c) in ocp.constraints.iter().enumerate() {
        offset.push(o);
        o += c.dim();
        if c.step >= 1 && c.step <= n_steps {
            let mut j = DMatrix::zeros(c.dim(), nx);
            c.jacobian(plant, traj.x(c.step), &mut j);
            at_step[c.step].push((k, j));
        }
    }
    // The active path rows of each step: (row index, −∂g/∂x).
    let p = ocp.path_rows();
    let mut path_at: Vec<Vec<(usize, Vec<f64>)>> = vec![Vec::new(); n_steps + 1];
    let (mut g, mut gj) = (vec![0.0; p], vec![0.0; p * nx]);
    for t in 1..=n_steps {
        if p == 0 {
            break;
        }
        ocp.path_jacobian(t, traj.x(t), &mut g, &mut gj);
        for r in 0..p {
            if g[r] <= ACTIVE_TOL {
                let col = gj[r * nx..(r + 1) * nx].iter().map(|v| -v).collect();
                path_at[t].push((t * p + r, col));
            }
        }
    }
    // The active stage rows of each step t = 0 … N − 1: (row index in the
    // multipliers, −∂h/∂(x, u)). Their multipliers join y_{t+1}, beside
    // λ_{t+1}: they enter step t's u-rows (in stage t + 1) and its x-rows.
    let (s, nz) = (ocp.stage_rows(), nx + nu);
    let base = (n_steps + 1) * p;
    let mut stage_at: Vec<Vec<(usize, Vec<f64>)>> = vec![Vec::new(); n_steps + 1];
    let (mut h, mut hj) = (vec![0.0; s], vec![0.0; s * nz]);
    for t in (0..n_steps).filter(|_| s > 0) {
        ocp.stage_jacobian(t, traj.x(t), traj.u(t), &mut h, &mut hj);
        for r in 0..s {
            if h[r] <= ACTIVE_TOL {
                let col = hj[r * nz..(r + 1) * nz].iter().map(|v| -v).collect();
                stage_at[t].push((base + t * s + r, col));
            }
        }
    }
    let own =
        |t: usize| nx + at_step[t].iter().map(|(_, j)| j.nrows()).sum::<usize>() + path_at[t].len();
    let dim = |t: usize| own(t) + stage_at[t - 1].len();
    // Forward: stage t's rows (the carry from t − 1, the u-rows of step
    // t − 1 and the x-rows of step t), reduced on y_t.
    let mut factors: Vec<Rows> = Vec::with_capacity(n_steps);
    let mut carry = Rows::new(dim(1), 0);
    for t in 1..=n_steps {
        let (d, e) = (dim(t), if t < n_steps { dim(t + 1) } else { 0 });
        let mut rows = Rows::new(d, e);
        let w = rows.width();
        for r in 0..carry.len() {
            let src = &carry.data[r * carry.width()..(r + 1) * carry.width()];
            let row = rows.push();
            row[..d].copy_from_slice(&src[..d]);
            row[w - 1] = src[d];
        }
        let (fu, u) = (&lin.fu[t - 1], traj.u(t - 1));
        for i in 0..nu {
            if is_free(ocp, u[i], i) {
                let row = rows.push();
                for a in 0..nx {
                    row[a] = fu[(a, i)];
                }
                for (j, (_, hcol)) in stage_at[t - 1].iter().enumerate() {
                    row[own(t) + j] = hcol[nx + i];
                }
                row[w - 1] = -2.0 * ocp.r[i] * u[i];
            }
        }
        let x = traj.x(t);
        for a in 0..nx {
            let row = rows.push();
            row[a] = -1.0;
            let mut col = nx;
            for (_, j) in &at_step[t] {
                for r in 0..j.nrows() {
                    row[col + r] = j[(r, a)];
                }
                col += j.nrows();
            }
            for (_, gcol) in &path_at[t] {
                row[col] = gcol[a];
                col += 1;
            }
            if t < n_steps {
                for b in 0..nx {
                    row[d + b] = lin.fx[t][(b, a)];
                }
                for (j, (_, hcol)) in stage_at[t].iter().enumerate() {
                    row[d + own(t + 1) + j] = hcol[a];
                }
                row[w - 1] = -2.0 * ocp.q[a] * (x[a] - ocp.goal[a]);
            } else {
                row[w - 1] = -ocp
                    .terminal_weight
                    .map_or(0.0, |wt| 2.0 * wt * (x[a] - ocp.goal[a]));
            }
        }
        rows.triangularise(d);
        // Rows below the first d are zero on y_t: they act on y_{t+1} only.
        let keep = rows.len().min(d);
        let mut next = Rows::new(e, 0);
        for r in keep..rows.len() {
            let src = rows.data[r * w..(r + 1) * w].to_vec();
            let row = next.push();
            row[..e].copy_from_slice(&src[d..d + e]);
            row[e] = src[w - 1];
        }
        // At most e of them matter; the rest are zero on y_{t+1} too, and
        // only add a constant to the residual.
        next.triangularise(e);
        next.data.truncate(next.len().min(e) * next.width());
        rows.data.truncate(keep * w);
        factors.push(rows);
        carry = next;
    }
    // Back substitution, t = N … 1.
    let mut y: Vec<Vec<f64>> = vec![Vec::new(); n_steps + 2];
    for t in (1..=n_steps).rev() {
        let f = &mut factors[t - 1];
        let (d, e, w) = (f.d, f.e, f.width());
        let k = f.len();
        let mut yt = vec![0.0; d];
        let diag = (0..k).fold(0.0f64, |m, i| m.max(f.data[i * w + i].abs()));
        for i in (0..k).rev() {
            let mut s = f.data[i * w + w - 1];
            for b in 0..e {
                s -= f.data[i * w + d + b] * y[t + 1][b];
            }
            for c in i + 1..d {
                s -= f.data[i * w + c] * yt[c];
            }
            let rii = *f.at(i, i);
            // A pivot at rounding level is a direction the equations do
            // not determine (a redundant constraint row): its component 0.
            yt[i] = if rii.abs() > 1e-13 * diag {
                s / rii
            } else {
                0.0
            };
        }
        y[t] = yt;
    }
    // The residuals, from the equations themselves.
    let lam = |t: usize| &y[t][..nx];
    let mut path = vec![0.0; (n_steps + 1) * p + n_steps * s];
    // Step t's stage multipliers, each taken as max(σ, 0).
    let sigma = |t: usize| -> Vec<f64> {
        (0..stage_at[t].len())
            .map(|j| {
                let v = y[t + 1][own(t + 1) + j];
                if v.is_nan() {
                    v
                } else {
                    v.max(0.0)
                }
            })
            .collect()
    };
    let (mut u_res, mut scale) = (0.0f64, 0.0f64);
    for t in 0..n_steps {
        let (fu, u, l1) = (&lin.fu[t], traj.u(t), lam(t + 1));
        let sig = sigma(t);
        for (j, (k, _)) in stage_at[t].iter().enumerate() {
            path[*k] = y[t + 1][own(t + 1) + j];
        }
        for i in 0..nu {
            let mut g = 2.0 * ocp.r[i] * u[i];
            for a in 0..nx {
                g += fu[(a, i)] * l1[a];
            }
            for ((_, hcol), v) in stage_at[t].iter().zip(&sig) {
                g += hcol[nx + i] * v;
            }
            u_res = max_nan(u_res, projected_residual(ocp, u[i], i, g));
            scale = max_nan(scale, (2.0 * ocp.r[i] * u[i]).abs());
        }
    }
    let mut x_res = 0.0f64;
    let mut costates = vec![0.0; n_steps * nx];
    let mut constraints = vec![0.0; ocp.constraint_rows()];
    for t in 1..=n_steps {
        let x = traj.x(t);
        let mut r: Vec<f64> = (0..nx)
            .map(|a| {
                if t < n_steps {
                    2.0 * ocp.q[a] * (x[a] - ocp.goal[a])
                } else {
                    ocp.terminal_weight
                        .map_or(0.0, |wt| 2.0 * wt * (x[a] - ocp.goal[a]))
                }
            })
            .collect();
        for a in 0..nx {
            r[a] -= lam(t)[a];
            if t < n_steps {
                for b in 0..nx {
                    r[a] += lin.fx[t][(b, a)] * lam(t + 1)[b];
                }
            }
        }
        if t < n_steps {
            for ((_, hcol), v) in stage_at[t].iter().zip(sigma(t)) {
                for a in 0..nx {
                    r[a] += hcol[a] * v;
                }
            }
        }
        let mut col = nx;
        for (k, j) in &at_step[t] {
            for q in 0..j.nrows() {
                let v = y[t][col + q];
                constraints[offset[*k] + q] = v;
                for a in 0..nx {
                    r[a] += j[(q, a)] * v;
                }
            }
            col += j.nrows();
        }
        for (i, gcol) in &path_at[t] {
            let v = y[t][col];
            path[*i] = v;
            let v = if v.is_nan() { v } else { v.max(0.0) };
            for a in 0..nx {
                r[a] += gcol[a] * v;
            }
            col += 1;
        }
        x_res = max_nan(x_res, max_abs(&r));
        costates[(t - 1) * nx..t * nx].copy_from_slice(lam(t));
    }
    let residual = max_nan(u_res, x_res);
    KktReport {
        u_residual: u_res,
        x_residual: x_res,
        effort_scale: scale,
        stationarity: if scale > 0.0 {
            residual / scale
        } else {
            residual
        },
        violation: lin.violation,
        multipliers: Multipliers {
            costates,
            constraints,
            path: if p + s == 0 { Vec::new() } else { path },
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Chain, Discrete, Integrator, Plant};
    use crate::problem::{ConstraintKind, PdGains, StateConstraint};

    /// A 1-link problem linearised to a double integrator has a closed-form
    /// optimum; here we instead check that the measure separates a
    /// stationary point from a perturbed one on a zero-gravity pendulum,
    /// where the minimum-effort solution for a rest-to-rest move is known to
    /// be antisymmetric and is found by solving the linear KKT system directly.
    #[test]
    fn measure_is_zero_at_an_lq_optimum_and_not_elsewhere() {
        // Zero gravity, 1 link, explicit Euler: x_{t+1} = A x_t + B u_t with
        // A = [[1, dt], [0, 1]], B = [0, dt / I_joint]: linear, so the
        // optimum is u = −½ R⁻¹ Bᵀ λ with λ_t = (Aᵀ)^{N−t} ν, i.e. solve for ν.
        let mut chain = Chain::uniform(1, 1.0, 1.0);
        chain.gravity = 0.0;
        let steps = 20;
        let dt = 0.05;
        let ocp = Ocp {
            model: Plant::Chain(Discrete {
                chain: chain.clone(),
                integrator: Integrator::Euler,
                dt,
            }),
            x0: vec![0.0, 0.0],
            goal: vec![1.0, 0.0],
            steps,
            r: vec![1.0],
            q: vec![0.0, 0.0],
            terminal_weight: None,
            free_terminal: vec![],
            umax: None,
            constraints: vec![StateConstraint {
                step: steps,
                kind: ConstraintKind::State {
                    index: vec![0, 1],
                    target: vec![1.0, 0.0],
                },
            }],
            obstacles: vec![],
            margin: 0.0,
            friction: 1.0,
            pd: PdGains::default(),
        };
        let ij = chain.links[0].inertia + chain.links[0].mass * 0.25;
        let a = nalgebra::Matrix2::new(1.0, dt, 0.0, 1.0);
        let bvec = nalgebra::Vector2::new(0.0, dt / ij);
        // x_N = A^N x0 + Σ A^{N−1−t} B u_t, u_t = −½ Bᵀ (Aᵀ)^{N−1−t} ν
        let mut gram = nalgebra::Matrix2::zeros();
        for t in 0..steps {
            let p = a.pow((steps - 1 - t) as u32) * bvec;
            gram += p * p.transpose();
        }
        let target = nalgebra::Vector2::new(1.0, 0.0);
        let nu = -2.0 * gram.try_inverse().unwrap() * target;
        let mut traj = Trajectory::zeros(2, 1, steps);
        for t in 0..steps {
            let p = a.pow((steps - 1 - t) as u32) * bvec;
            traj.us[t] = -0.5 * p.dot(&nu);
        }
        traj.rollout(&ocp);
        let rep = kkt(&ocp, &traj);
        assert!(rep.violation < 1e-12, "{rep:?}");
        assert!(rep.stationarity < 1e-10, "{rep:?}");
        // Perturb the controls but keep the endpoint: stationarity must fail.
        traj.us[3] += 0.1;
        traj.us[4] -= 0.2;
        traj.us[5] += 0.1;
        traj.rollout(&ocp);
        let rep = kkt(&ocp, &traj);
        assert!(rep.stationarity > 1e-3, "{rep:?}");
    }

    /// A NaN anywhere in a trajectory makes every measure NaN, where
    /// `f64::max` would drop it: the problem's terminal error, violations and
    /// J, this check, and each solver's own measures at a NaN iterate.
    #[test]
    fn measures_propagate_nan() {
        let ocp = crate::presets::preset("seed_limited")
            .unwrap()
            .discretise()
            .unwrap();
        let guess = crate::solver::pd::pd_guess(&ocp, ocp.pd);
        let (nx, nu) = (ocp.nx(), ocp.nu());
        let mut traj = guess.clone();
        traj.xs[ocp.steps * nx + 1] = f64::NAN;
        traj.xs[5 * nx] = f64::NAN;
        assert!(ocp.terminal_error(&traj.xs).is_nan());
        assert!(ocp.constraint_violation(&traj.xs).is_nan());
        assert!(ocp.cost(&traj.xs, &traj.us).is_nan());
        let rep = kkt(&ocp, &traj);
        assert!(
            rep.violation.is_nan() && rep.stationarity.is_nan(),
            "{rep:?}"
        );
        let mut traj = guess.clone();
        traj.us[7 * nu] = f64::NAN;
        assert!(ocp.bound_violation(&traj.us).is_nan());
        assert!(traj.max_torque().is_nan());
        let rep = kkt(&ocp, &traj);
        assert!(
            rep.u_residual.is_nan() && rep.stationarity.is_nan(),
            "{rep:?}"
        );
        // Each solver started at controls with one NaN: it refuses the start
        // or every measure it reports is NaN, never a finite figure.
        for kind in crate::solver::SolverKind::ALL {
            let mut m = crate::solver::method(kind, &ocp, &crate::solver::Settings::default());
            if m.start(&ocp, &traj, None).is_ok() {
                let ms = m.measures();
                assert!(
                    !(ms.cost.is_finite() && ms.violation.is_finite() && ms.kkt.is_finite()),
                    "{kind:?}: {ms:?}"
                );
            }
        }
    }
}
