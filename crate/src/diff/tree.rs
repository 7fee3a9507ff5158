//! First and second derivatives of a character's step
//! x_{t+1} = F_t(x, u) = Φ_dt(I_t(x), u) ([`crate::model::tree::phases`]):
//! the contact dynamics of step t's phase under the integrator, after the
//! plastic impact I_t at a touchdown step, and of any other function of
//! z = (x, u) through the same dynamics (the contact forces' rows,
//! `problem::contact_force`), by forward-mode hyper-dual numbers, one or
//! two directions per pass:
//!
//! * [`first_order`]: ∂f/∂z by ⌈(nx + nu)/2⌉ passes in the hyper-dual
//!   numbers below, each seeding one direction in the inner dual and the
//!   next in the outer; [`jacobian`] is F_x, F_u of the step;
//! * [`second_order`]: Σ_r w_r ∇²f_r by one pass per pair j ≤ k in
//!   `Dual<Dual<f64, 1>, 1>` (a hyper-dual number), z_j seeded in the inner
//!   dual and z_k in the outer, whose mixed part is ∂²f/∂z_j∂z_k;
//!   [`weighted_hessian`] is the step's (in DDP, w = V'_x), exactly
//!   symmetric by construction.
//!
//! One scalar type, `Dual<Dual<f64, 1>, 1>`, keeps one small instance of
//! the whole contact step beside the f64 one: duals over all of z at once
//! (up to 23 directions) made two more instances, which put the page's
//! package 57 kB (gzipped) over its budget, for about the same time (a
//! hyper-dual carries 4 numbers where a wide nested dual carries
//! 2(nx + nu + 1)).
//!
//! A tree has no closed form such as the chain's pair terms
//! ([`super::planar`]): the step goes through the constraint-space solve
//! with a pseudo-inverse and, at a touchdown, the impact, and the duals go
//! through all of it. The schedule fixes which points are held and where
//! the impacts fall, so F_t is smooth in z wherever the constraint rank is
//! locally constant, as it is for every structural redundancy (heel and toe
//! on one foot, see `model::tree::schur`).

use crate::model::tree::character::{Character, MAX_CHARACTER_DOF};
use crate::numeric::dual::Dual;
use crate::numeric::real::Real;
use nalgebra::DMatrix;

/// Entries of the largest state, and of the largest z = (x, u).
const X: usize = 2 * MAX_CHARACTER_DOF;
const Z: usize = 3 * MAX_CHARACTER_DOF;
/// Most rows of a function differentiated here.
pub const MAX_ROWS: usize = 3 * crate::model::tree::MAX_CONTACTS;
const _: () = assert!(MAX_ROWS >= X);

type D1 = Dual<f64, 1>;
type Hyper = Dual<D1, 1>;

/// A function f(x, u) of a character's state and control, generic over the
/// scalar so that duals differentiate it.
pub trait StageFunction {
    /// nx, nu and the number of rows of f.
    fn dims(&self) -> (usize, usize, usize);
    fn eval<T: Real>(&self, x: &[T], u: &[T], out: &mut [T]);
}

/// F_t of a character at step t, as a [`StageFunction`].
pub struct Step<'a> {
    pub character: &'a Character,
    pub t: usize,
}

impl StageFunction for Step<'_> {
    fn dims(&self) -> (usize, usize, usize) {
        let c = self.character;
        (c.nx(), c.nu(), c.nx())
    }
    fn eval<T: Real>(&self, x: &[T], u: &[T], out: &mut [T]) {
        self.character.step_in(self.t, x, u, out)
    }
}

/// z = (x, u) in one array, the order of the directions.
#[inline]
fn stack(nx: usize, nu: usize, x: &[f64], u: &[f64]) -> [f64; Z] {
    debug_assert!(nx + nu <= Z && x.len() >= nx && u.len() >= nu);
    let mut z = [0.0; Z];
    z[..nx].copy_from_slice(&x[..nx]);
    z[nx..nx + nu].copy_from_slice(&u[..nu]);
    z
}

/// f(x, u) into `value` (from the first pass's real parts) and ∂f/∂z into
/// `jac`, row-major: row r is `jac[r·nz .. (r+1)·nz]`, nz = nx + nu. Each
/// hyper-dual pass carries two directions, z_j in the inner dual and
/// z_{j+1} in the outer, so the first derivatives take ⌈nz/2⌉ passes of the
/// one instance [`second_order`] uses.
pub fn first_order(
    f: &impl StageFunction,
    x: &[f64],
    u: &[f64],
    value: &mut [f64],
    jac: &mut [f64],
) {
    let (nx, nu, m) = f.dims();
    let nz = nx + nu;
    let z = stack(nx, nu, x, u);
    let mut out = [Hyper::constant(D1::constant(0.0)); MAX_ROWS];
    for j in (0..nz).step_by(2) {
        let k = j + 1;
        let zd = seeded(&z, nz, j, k);
        let (zx, zu) = zd[..nz].split_at(nx);
        f.eval(zx, zu, &mut out[..m]);
        for r in 0..m {
            jac[r * nz + j] = out[r].re.eps[0];
            if k < nz {
                jac[r * nz + k] = out[r].eps[0].re;
            }
            if j == 0 {
                value[r] = out[r].re.re;
            }
        }
    }
}

/// z as hyper-duals with z_j seeded in the inner dual and z_k in the outer
/// (none where the index is nz or more).
#[inline]
fn seeded(z: &[f64; Z], nz: usize, j: usize, k: usize) -> [Hyper; Z] {
    let mut zd = [Hyper::constant(D1::constant(0.0)); Z];
    for (i, d) in zd.iter_mut().enumerate().take(nz) {
        let inner = if i == j {
            D1::var(z[i], 0)
        } else {
            D1::constant(z[i])
        };
        *d = if i == k {
            Hyper::var(inner, 0)
        } else {
            Hyper::constant(inner)
        };
    }
    zd
}

/// H = Σ_r w_r ∇²_zz f_r(x, u) into the top-left nz × nz of `h`, ordered
/// (x, u), exactly symmetric.
pub fn second_order(f: &impl StageFunction, x: &[f64], u: &[f64], w: &[f64], h: &mut DMatrix<f64>) {
    let (nx, nu, m) = f.dims();
    let nz = nx + nu;
    let z = stack(nx, nu, x, u);
    let mut out = [Hyper::constant(D1::constant(0.0)); MAX_ROWS];
    for j in 0..nz {
        for k in j..nz {
            let zd = seeded(&z, nz, j, k);
            let (zx, zu) = zd[..nz].split_at(nx);
            f.eval(zx, zu, &mut out[..m]);
            let mut s = 0.0;
            for r in 0..m {
                s += w[r] * out[r].eps[0].eps[0];
            }
            h[(j, k)] = s;
            h[(k, j)] = s;
        }
    }
}

/// F_t(x, u), F_x and F_u at (x, u). `fx` must be nx × nx and `fu` nx × nu.
///
/// F is [`Character::step`]'s to the bit, so a solver linearises exactly
/// the F it rolls out. It is evaluated in f64 beside the duals rather than
/// read off their real parts: a dual divides as a · (1/b) and the plain
/// step as a / b, so those differ from the step by rounding.
pub fn jacobian(
    c: &Character,
    t: usize,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    split_jacobian(&Step { character: c, t }, x, u, next, fx, fu);
    c.step(t, x, u, next);
}

/// [`first_order`] of a step f(x, u) ∈ R^nx, split into F_x and F_u, with
/// `next` the duals' real parts.
pub fn split_jacobian(
    f: &impl StageFunction,
    x: &[f64],
    u: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
) {
    let (nx, nu, _) = f.dims();
    let nz = nx + nu;
    let mut jac = [0.0; X * Z];
    first_order(f, x, u, next, &mut jac);
    for i in 0..nx {
        for k in 0..nx {
            fx[(i, k)] = jac[i * nz + k];
        }
        for k in 0..nu {
            fu[(i, k)] = jac[i * nz + nx + k];
        }
    }
}

/// H = Σ_i w_i ∇²_zz F_t,i(x, u), an (nx + nu) × (nx + nu) matrix ordered
/// (x, u), exactly symmetric: its blocks are F_xx·w, F_xu·w and F_uu·w.
pub fn weighted_hessian(
    c: &Character,
    t: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    h: &mut DMatrix<f64>,
) {
    second_order(&Step { character: c, t }, x, u, w, h);
}

/// [`jacobian`] and [`weighted_hessian`] at one (x, u).
#[allow(clippy::too_many_arguments)]
pub fn jacobian_and_weighted_hessian(
    c: &Character,
    t: usize,
    x: &[f64],
    u: &[f64],
    w: &[f64],
    next: &mut [f64],
    fx: &mut DMatrix<f64>,
    fu: &mut DMatrix<f64>,
    h: &mut DMatrix<f64>,
) {
    jacobian(c, t, x, u, next, fx, fu);
    weighted_hessian(c, t, x, u, w, h);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tree::fixtures::{biped, biped_pose, derivative_error, lamp, random_vec};
    use crate::model::tree::phases::{Phase, Schedule};
    use crate::model::tree::Tree;
    use crate::model::Integrator;
    use rand::{rngs::StdRng, SeedableRng};

    /// [`derivative_error`]'s bound for a correct F_z: the differences'
    /// truncation is about 1e-12 and their rounding 1e-10 of the values
    /// (measured over the cases: at most 7e-9).
    const JACOBIAN_TOLERANCE: f64 = 1e-6;
    /// `matrix_error`'s bound for a correct weighted Hessian: at its floor,
    /// 1e-3 of |H|, the differences' rounding (about 3e-11 of |wᵀF_z|) is
    /// about 2e-7 where |H| is as small as 0.2 |wᵀF_z|, as on the lamp's
    /// semi-implicit flight step (measured over the cases: 1.4e-7 there, in
    /// a zero row; 1e-10 … 5e-9 elsewhere).
    const HESSIAN_TOLERANCE: f64 = 1e-5;

    fn phase(name: &str, steps: usize, contacts: &[&str]) -> Phase {
        Phase {
            name: name.into(),
            steps,
            contacts: contacts.iter().map(|c| c.to_string()).collect(),
        }
    }

    /// One step of a character at a generic point: `label` names the kind
    /// of step t is.
    struct Case {
        label: String,
        c: Character,
        t: usize,
        x: Vec<f64>,
        u: Vec<f64>,
        w: Vec<f64>,
    }

    /// The kinds of step of every case, and their indices in its schedule.
    const KINDS: [&str; 3] = ["stance", "flight", "touchdown"];

    /// Each tree, with each integrator, at a stance step, a flight step and
    /// a touchdown step (impact, then stance): the lamp on heel and toe (4
    /// rows of rank 3 on its foot) from its standing pose, the biped on
    /// both feet from its pose, both with random velocities, torques and
    /// weights. The schedules are those of `phases`'s tests: stance, flight,
    /// and stance again on the same points.
    fn cases() -> Vec<Case> {
        let mut rng = StdRng::seed_from_u64(20);
        let trees: [(&str, Tree, Vec<f64>, [&str; 2]); 2] = [
            (
                "lamp",
                lamp(),
                vec![0.1, 0.0, 0.0, 1.4, -1.1],
                ["heel", "toe"],
            ),
            ("biped", biped(), biped_pose(), ["left foot", "right foot"]),
        ];
        let mut out = Vec::new();
        for (name, tree, pose, points) in trees {
            let phases = [
                phase("stance", 2, &points),
                phase("flight", 2, &[]),
                phase("landing", 2, &[points[1], points[0]]),
            ];
            let schedule = Schedule::new(&tree, &phases, 6).unwrap();
            for integrator in [Integrator::Euler, Integrator::SemiImplicit, Integrator::Rk4] {
                let c = Character {
                    tree: tree.clone(),
                    schedule: schedule.clone(),
                    ground: Vec::new(),
                    integrator,
                    dt: 0.01,
                };
                for (kind, t) in KINDS.into_iter().zip([1, 3, 4]) {
                    assert_eq!(c.schedule.touchdown(t), kind == "touchdown");
                    assert_eq!(c.schedule.active(t).is_empty(), kind == "flight");
                    let x = [pose.clone(), random_vec(&mut rng, c.nq(), 2.0)].concat();
                    out.push(Case {
                        label: format!("{name} {integrator:?} {kind} (t = {t})"),
                        u: random_vec(&mut rng, c.nu(), 5.0),
                        w: random_vec(&mut rng, c.nx(), 1.0),
                        c: c.clone(),
                        t,
                        x,
                    });
                }
            }
        }
        out
    }

    /// Matrices of NaN, so that an entry left unwritten shows.
    fn nan(r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_element(r, c, f64::NAN)
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|a| a.to_bits()).collect()
    }

    /// F_t at z = (x, u) by the plain step.
    fn step_z(c: &Character, t: usize, z: &[f64]) -> Vec<f64> {
        let nx = c.nx();
        let mut out = vec![0.0; nx];
        c.step(t, &z[..nx], &z[nx..], &mut out);
        out
    }

    /// The rows of [F_x F_u] at z by [`jacobian`].
    fn jacobian_rows(c: &Character, t: usize, z: &[f64]) -> Vec<Vec<f64>> {
        let (nx, nu) = (c.nx(), c.nu());
        let mut next = vec![0.0; nx];
        let (mut fx, mut fu) = (nan(nx, nx), nan(nx, nu));
        jacobian(c, t, &z[..nx], &z[nx..], &mut next, &mut fx, &mut fu);
        (0..nx)
            .map(|i| {
                (0..nx + nu)
                    .map(|k| if k < nx { fx[(i, k)] } else { fu[(i, k - nx)] })
                    .collect()
            })
            .collect()
    }

    /// wᵀF_z at z: the gradient of wᵀF_t, whose Jacobian is the weighted Hessian.
    fn weighted_gradient(c: &Character, t: usize, z: &[f64], w: &[f64]) -> Vec<f64> {
        let rows = jacobian_rows(c, t, z);
        (0..z.len())
            .map(|k| rows.iter().zip(w).map(|(r, wi)| wi * r[k]).sum())
            .collect()
    }

    fn hessian_rows(c: &Character, t: usize, z: &[f64], w: &[f64]) -> Vec<Vec<f64>> {
        let nx = c.nx();
        let n = z.len();
        let mut h = nan(n, n);
        weighted_hessian(c, t, &z[..nx], &z[nx..], w, &mut h);
        (0..n)
            .map(|i| (0..n).map(|k| h[(i, k)]).collect())
            .collect()
    }

    /// The Jacobian of step `t` against central differences of step `fd_t`.
    fn jacobian_error(c: &Character, t: usize, fd_t: usize, z: &[f64]) -> f64 {
        derivative_error(
            &|zz: &[f64]| step_z(c, fd_t, zz),
            z,
            &jacobian_rows(c, t, z),
        )
    }

    /// The largest error of `ad[r][k]` = ∂g_r/∂z_k against fourth-order
    /// central differences of `g`,
    /// [−g(z+2h) + 8g(z+h) − 8g(z−h) + g(z−2h)] / 12h with
    /// h_k = 1e-3 · max(1, |z_k|), relative to each row's largest entry but
    /// at least 1e-3 of the largest entry of all: a weighted Hessian scales
    /// with w, so unlike F_z it has no unit scale to floor at, and its rows
    /// of the root's position are zero (a translation changes no force).
    ///
    /// The floor is why the stencil is not [`derivative_error`]'s: g = wᵀF_z
    /// from the duals carries rounding of about 1e-14 of |g| even where it is
    /// constant in exact arithmetic (in those rows), and differences divide
    /// that by h. Second-order ones at h = 1e-6 err by
    /// about 3e-9 of |g| (measured on the lamp), 1e-5 of a floor of 3e-4 |g|;
    /// these by about 3e-11 of |g|, plus a truncation of h⁴·|g⁽⁵⁾|/30.
    fn matrix_error(g: &dyn Fn(&[f64]) -> Vec<f64>, z: &[f64], ad: &[Vec<f64>]) -> f64 {
        let amax = |v: &[f64]| v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
        let floor = 1e-3 * ad.iter().map(|r| amax(r)).fold(0.0, f64::max);
        let mut worst = 0.0f64;
        for k in 0..z.len() {
            let h = 1e-3 * z[k].abs().max(1.0);
            let at = |s: f64| {
                let mut zz = z.to_vec();
                zz[k] += s * h;
                g(&zz)
            };
            let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
            for (r, row) in ad.iter().enumerate() {
                let fd = (-p2[r] + 8.0 * p1[r] - 8.0 * m1[r] + m2[r]) / (12.0 * h);
                worst = worst.max((row[k] - fd).abs() / amax(row).max(floor));
            }
        }
        worst
    }

    /// The weighted Hessian of step `t` against central differences of
    /// step `fd_t`'s wᵀF_z.
    fn hessian_error(c: &Character, t: usize, fd_t: usize, z: &[f64], w: &[f64]) -> f64 {
        matrix_error(
            &|zz: &[f64]| weighted_gradient(c, fd_t, zz, w),
            z,
            &hessian_rows(c, t, z, w),
        )
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let mut worst = 0.0f64;
        for case in cases() {
            let z = [case.x.clone(), case.u.clone()].concat();
            let e = jacobian_error(&case.c, case.t, case.t, &z);
            println!("{}: F_z AD vs FD {e:.1e}", case.label);
            assert!(e < JACOBIAN_TOLERANCE, "{}: {e:e}", case.label);
            worst = worst.max(e);
        }
        println!("largest Jacobian error {worst:.1e}");
    }

    #[test]
    fn weighted_hessian_matches_central_differences_and_is_symmetric() {
        let mut worst = 0.0f64;
        for case in cases() {
            let z = [case.x.clone(), case.u.clone()].concat();
            let e = hessian_error(&case.c, case.t, case.t, &z, &case.w);
            let h = hessian_rows(&case.c, case.t, &z, &case.w);
            let scale = h.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            println!("{}: H AD vs FD {e:.1e} (|H| ≤ {scale:.1e})", case.label);
            assert!(e < HESSIAN_TOLERANCE, "{}: {e:e}", case.label);
            for (a, row) in h.iter().enumerate() {
                for (b, v) in row.iter().enumerate() {
                    assert_eq!(
                        v.to_bits(),
                        h[b][a].to_bits(),
                        "{}: H is exactly symmetric",
                        case.label
                    );
                }
            }
            worst = worst.max(e);
        }
        println!("largest Hessian error {worst:.1e}");
    }

    /// `next` of both entry points is `Character::step`'s to the bit, and
    /// the combined call's F_x, F_u and H are those of the two separate
    /// calls to the bit (F_x and F_u there come from the nested duals'
    /// outer real parts, not from a pass of their own).
    #[test]
    fn next_is_the_steps_bits_and_the_combined_call_the_separate_ones() {
        for case in cases() {
            let (c, t, x, u, w) = (&case.c, case.t, &case.x, &case.u, &case.w);
            let (nx, nu) = (c.nx(), c.nu());
            let mut step = vec![f64::NAN; nx];
            c.step(t, x, u, &mut step);
            let mut next = vec![f64::NAN; nx];
            let (mut fx, mut fu) = (nan(nx, nx), nan(nx, nu));
            jacobian(c, t, x, u, &mut next, &mut fx, &mut fu);
            assert_eq!(bits(&next), bits(&step), "{}: jacobian's F", case.label);
            let mut h = nan(nx + nu, nx + nu);
            weighted_hessian(c, t, x, u, w, &mut h);
            let mut both = vec![f64::NAN; nx];
            let (mut bx, mut bu) = (nan(nx, nx), nan(nx, nu));
            let mut bh = nan(nx + nu, nx + nu);
            jacobian_and_weighted_hessian(c, t, x, u, w, &mut both, &mut bx, &mut bu, &mut bh);
            assert_eq!(bits(&both), bits(&step), "{}: combined F", case.label);
            assert_eq!(
                bits(bx.as_slice()),
                bits(fx.as_slice()),
                "{}: F_x",
                case.label
            );
            assert_eq!(
                bits(bu.as_slice()),
                bits(fu.as_slice()),
                "{}: F_u",
                case.label
            );
            assert_eq!(bits(bh.as_slice()), bits(h.as_slice()), "{}: H", case.label);
            assert!(
                h.iter().chain(&fx).chain(&fu).all(|v| v.is_finite()),
                "{}",
                case.label
            );
        }
    }

    /// The checks above can fail: the derivatives of another kind of step
    /// of the same schedule (stance against flight, flight against
    /// touchdown, touchdown against stance) miss the differences by far
    /// more than the tolerances, and so does a derivative one entry of
    /// which is off by 1e-5 (Jacobian) or 1e-4 (Hessian) of its row.
    #[test]
    fn the_checks_reject_wrong_derivatives() {
        let (mut least_j, mut least_h) = (f64::INFINITY, f64::INFINITY);
        let all = cases();
        for (n, case) in all.iter().enumerate() {
            let other = &all[3 * (n / 3) + (n + 1) % 3];
            let (c, t, w) = (&case.c, case.t, &case.w);
            let z = [case.x.clone(), case.u.clone()].concat();
            let ej = jacobian_error(c, other.t, t, &z);
            let eh = hessian_error(c, other.t, t, &z, w);
            println!(
                "{}: derivatives of {} — F_z {ej:.1e}, H {eh:.1e}",
                case.label, other.label
            );
            assert!(ej > JACOBIAN_TOLERANCE, "{}: {ej:e}", case.label);
            assert!(eh > HESSIAN_TOLERANCE, "{}: {eh:e}", case.label);
            least_j = least_j.min(ej);
            least_h = least_h.min(eh);
            // The largest entry of all, wrong by a small fraction of itself
            // (of the metric's floor where larger: 1 for F_z, none for H).
            let perturbed = |rows: &mut Vec<Vec<f64>>, by: f64, unit: f64| {
                let v = rows
                    .iter_mut()
                    .flatten()
                    .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                    .unwrap();
                *v += by * v.abs().max(unit);
            };
            let mut rows = jacobian_rows(c, t, &z);
            perturbed(&mut rows, 1e-5, 1.0);
            let e = derivative_error(&|zz: &[f64]| step_z(c, t, zz), &z, &rows);
            assert!(e > JACOBIAN_TOLERANCE, "{}: {e:e}", case.label);
            let mut rows = hessian_rows(c, t, &z, w);
            perturbed(&mut rows, 1e-4, 0.0);
            let e = matrix_error(&|zz: &[f64]| weighted_gradient(c, t, zz, w), &z, &rows);
            assert!(e > HESSIAN_TOLERANCE, "{}: {e:e}", case.label);
        }
        println!(
            "smallest error of another step's derivatives: F_z {least_j:.1e}, H {least_h:.1e}"
        );
    }
}
