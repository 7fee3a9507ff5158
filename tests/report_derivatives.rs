//! The 2014 report's hand-written two-link derivatives (its Appendices A–C)
//! checked against central finite differences of the closed-form M, C, G.
//! Each table is asserted to be right or asserted to be wrong, so the list in
//! the README ("which of the report's derivatives are wrong") is a tested fact.

use nalgebra::{Matrix2, Vector2};
use spacetime::model::{two_link, Chain, Link};

/// A two-link arm with unequal parameters, so that no term vanishes by accident.
fn arm() -> Chain {
    Chain {
        links: vec![
            Link {
                mass: 1.3,
                length: 0.9,
                com: 0.4,
                inertia: 0.11,
            },
            Link {
                mass: 0.8,
                length: 0.7,
                com: 0.3,
                inertia: 0.05,
            },
        ],
        gravity: 9.81,
    }
}

type X = [f64; 4];

fn mcg(c: &Chain, x: &X) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
    let (m, cv, g) = two_link::mcg(c, &x[..2], &x[2..]);
    (
        Matrix2::new(m[0][0], m[0][1], m[1][0], m[1][1]),
        Vector2::new(cv[0], cv[1]),
        Vector2::new(g[0], g[1]),
    )
}

fn bump(x: &X, k: usize, h: f64) -> X {
    let mut y = *x;
    y[k] += h;
    y
}

/// Fourth-order central difference of a matrix-valued function of x along x_k.
fn d<F: Fn(&X) -> Matrix2<f64>>(f: F, x: &X, k: usize) -> Matrix2<f64> {
    let h = 1e-3;
    (-f(&bump(x, k, 2.0 * h)) + f(&bump(x, k, h)) * 8.0 - f(&bump(x, k, -h)) * 8.0
        + f(&bump(x, k, -2.0 * h)))
        / (12.0 * h)
}

fn as_mat(v: Vector2<f64>) -> Matrix2<f64> {
    Matrix2::new(v[0], 0.0, v[1], 0.0)
}

fn rel_err(a: &Matrix2<f64>, b: &Matrix2<f64>) -> f64 {
    (a - b).amax() / a.amax().max(b.amax()).max(1e-12)
}

struct P {
    m1: f64,
    m2: f64,
    l1: f64,
    lc1: f64,
    lc2: f64,
    g: f64,
    h: f64,
}

fn params(c: &Chain) -> P {
    let (a, b) = (c.links[0], c.links[1]);
    P {
        m1: a.mass,
        m2: b.mass,
        l1: a.length,
        lc1: a.com,
        lc2: b.com,
        g: c.gravity,
        h: b.mass * a.length * b.com,
    }
}

/// Appendix A.b: ∂G/∂X_k, ∂C/∂X_k, ∂M/∂X_k as printed (state order θ₁, θ₂, θ̇₁, θ̇₂).
fn report_first(c: &Chain, x: &X, k: usize) -> (Vector2<f64>, Vector2<f64>, Matrix2<f64>) {
    let P {
        m1,
        m2,
        l1,
        lc1,
        lc2,
        g,
        h,
    } = params(c);
    let (s1, c1, s2, c2) = (x[0].sin(), x[0].cos(), x[1].sin(), x[1].cos());
    let (w1, w2) = (x[2], x[3]);
    let dg = match k {
        0 => Vector2::new(
            -m1 * lc1 * g * s1 - m2 * g * lc2 * (s1 * c2 + c1 * s2) - m2 * g * l1 * s1,
            -m2 * g * lc2 * (s1 * c2 + c1 * s2),
        ),
        1 => Vector2::new(
            -m2 * g * lc2 * (c1 * s2 + s1 * c2),
            -m2 * g * lc2 * (c1 * s2 + s1 * c2),
        ),
        _ => Vector2::zeros(),
    };
    let dc = match k {
        1 => Vector2::new(-h * c2 * (w2 * w2 + 2.0 * w1 * w2), h * c2 * w1 * w1),
        2 => Vector2::new(-2.0 * h * s2 * w2, 2.0 * h * s2 * w1),
        3 => Vector2::new(-2.0 * h * s2 * (w2 + w1), 0.0),
        _ => Vector2::zeros(),
    };
    let dm = match k {
        1 => Matrix2::new(-2.0 * h * s2, -h * s2, -h * s2, 0.0),
        _ => Matrix2::zeros(),
    };
    (dg, dc, dm)
}

/// Appendix A.c: ∂²G/∂X_k∂X_j, ∂²C/∂X_k∂X_j, and the table headed ∂²M⁻¹/∂X_k∂X_j.
fn report_second(
    c: &Chain,
    x: &X,
    k: usize,
    j: usize,
) -> (Vector2<f64>, Vector2<f64>, Matrix2<f64>) {
    let P {
        m1,
        m2,
        l1,
        lc1,
        lc2,
        g,
        h,
    } = params(c);
    let (c1, s2, c2) = (x[0].cos(), x[1].sin(), x[1].cos());
    let c12 = (x[0] + x[1]).cos();
    let (w1, w2) = (x[2], x[3]);
    let (a, b) = (k.min(j), k.max(j));
    let d2g = match (a, b) {
        (0, 0) => Vector2::new(
            -m1 * g * lc1 * c1 - m2 * g * (lc2 * c12 - l1 * c1),
            -m2 * g * lc2 * c12,
        ),
        (0, 1) | (1, 1) => Vector2::new(-m2 * g * lc2 * c12, -m2 * g * lc2 * c12),
        _ => Vector2::zeros(),
    };
    let d2c = match (a, b) {
        (1, 1) => Vector2::new(h * s2 * (w2 * w2 + 2.0 * w1 * w2), -h * s2 * w1 * w1),
        (1, 2) => Vector2::new(-2.0 * h * c2 * w2, 2.0 * h * c2 * w1),
        (2, 2) => Vector2::new(0.0, 2.0 * h * s2),
        (2, 3) => Vector2::new(-2.0 * h * s2, 0.0),
        (1, 3) => Vector2::new(-2.0 * h * c2 * (w1 + w2), 0.0),
        (3, 3) => Vector2::new(-2.0 * h * s2, 0.0),
        _ => Vector2::zeros(),
    };
    let d2minv = match (a, b) {
        (1, 1) => Matrix2::new(-2.0 * h * c2, -h * c2, -h * c2, 0.0),
        _ => Matrix2::zeros(),
    };
    (d2g, d2c, d2minv)
}

/// ∂²G/∂X_k∂X_j with the report's one wrong entry corrected.
fn corrected_d2g(c: &Chain, x: &X, k: usize, j: usize) -> Vector2<f64> {
    let P {
        m1,
        m2,
        l1,
        lc1,
        lc2,
        g,
        ..
    } = params(c);
    let mut v = report_second(c, x, k, j).0;
    if (k, j) == (0, 0) {
        v[0] = -m1 * g * lc1 * x[0].cos() - m2 * g * (lc2 * (x[0] + x[1]).cos() + l1 * x[0].cos());
    }
    v
}

fn states() -> Vec<X> {
    vec![
        [0.3, -1.1, 0.7, -1.9],
        [2.2, 0.4, -1.3, 0.6],
        [-0.9, 2.5, 2.1, 1.4],
    ]
}

#[test]
fn first_derivative_tables_are_right() {
    let c = arm();
    for x in states() {
        for k in 0..4 {
            let (dg, dc, dm) = report_first(&c, &x, k);
            let fg = d(|y| as_mat(mcg(&c, y).2), &x, k);
            let fc = d(|y| as_mat(mcg(&c, y).1), &x, k);
            let fm = d(|y| mcg(&c, y).0, &x, k);
            assert!((as_mat(dg) - fg).amax() < 1e-8, "dG/dX{k}");
            assert!((as_mat(dc) - fc).amax() < 1e-8, "dC/dX{k}");
            assert!((dm - fm).amax() < 1e-8, "dM/dX{k}");
        }
    }
}

#[test]
fn second_derivatives_of_c_are_right_and_of_g_one_entry_is_wrong() {
    let c = arm();
    for x in states() {
        for k in 0..4 {
            for j in 0..4 {
                let (d2g, d2c, _) = report_second(&c, &x, k, j);
                let fc = d(|y| as_mat(report_first(&c, y, k).1), &x, j);
                assert!((as_mat(d2c) - fc).amax() < 1e-8, "d2C/dX{k}dX{j}");
                let fgg = d(|y| d(|z| as_mat(mcg(&c, z).2), y, k), &x, j);
                let e = (as_mat(d2g) - fgg).amax();
                if (k, j) == (0, 0) {
                    // The report's ∂²G₁/∂θ₁² has − l₁ cos θ₁ inside the bracket: a
                    // sign error. The correct entry is
                    // −m₁ g l_c1 cos θ₁ − m₂ g (l_c2 cos(θ₁+θ₂) + l₁ cos θ₁).
                    assert!(e > 1e-2, "expected the report's d2G/dθ1² to be wrong");
                    assert!((corrected_d2g(&c, &x, 0, 0)[0] - fgg[(0, 0)]).abs() < 1e-6);
                    assert!((d2g[1] - fgg[(1, 0)]).abs() < 1e-6, "second row is right");
                } else {
                    assert!(e < 1e-6, "d2G/dX{k}dX{j}");
                }
            }
        }
    }
}

#[test]
fn table_headed_second_derivative_of_m_inverse_is_that_of_m() {
    // Appendix A.c's "∂²M⁻¹/∂X∂θ₂" is ∂²M/∂θ₂², not the second derivative of M⁻¹,
    // which is M⁻¹ (M_a M⁻¹ M_b + M_b M⁻¹ M_a − M_ab) M⁻¹.
    let c = arm();
    for x in states() {
        let (_, _, table) = report_second(&c, &x, 1, 1);
        let minv = |y: &X| mcg(&c, y).0.try_inverse().unwrap();
        let fd_minv = d(|y| d(minv, y, 1), &x, 1);
        let fd_m = d(|y| d(|z| mcg(&c, z).0, y, 1), &x, 1);
        assert!(rel_err(&table, &fd_m) < 1e-6);
        assert!(rel_err(&table, &fd_minv) > 1e-1);
        let (m, ..) = mcg(&c, &x);
        let mi = m.try_inverse().unwrap();
        let ma = report_first(&c, &x, 1).2;
        let right = mi * (ma * mi * ma * 2.0 - table) * mi;
        assert!(rel_err(&right, &fd_minv) < 1e-6);
    }
}

#[test]
fn appendix_c_second_derivative_of_the_dynamics_is_wrong() {
    // Appendix C: ∂f'_x/∂y = ∂²M⁻¹/∂X∂y (u − C − G) − 2 ∂M⁻¹/∂y (C_X + G_X)
    //                       − M⁻¹ (C_Xy + G_Xy), with f' = M⁻¹ (u − C − G).
    // The middle term merges ∂M⁻¹/∂X (C_y + G_y) and ∂M⁻¹/∂y (C_X + G_X), which
    // differ; and the report's ∂²M⁻¹ table is ∂²M. Compare column X_k of
    // ∂(∂f'/∂X_k)/∂y with finite differences of f' itself.
    let c = arm();
    let u = Vector2::new(3.0, -1.5);
    let fprime = |y: &X| {
        let (m, cv, g) = mcg(&c, y);
        as_mat(m.try_inverse().unwrap() * (u - cv - g))
    };
    let mut worst_report: f64 = 0.0;
    for x in states() {
        let (m, cv, g) = mcg(&c, &x);
        let mi = m.try_inverse().unwrap();
        let dminv = |k: usize| {
            let dm = report_first(&c, &x, k).2;
            -mi * dm * mi
        };
        let d2minv_right = |a: usize, b: usize| {
            let (ma, mb) = (report_first(&c, &x, a).2, report_first(&c, &x, b).2);
            let mab = report_second(&c, &x, a, b).2; // = ∂²M (see the test above)
            mi * (ma * mi * mb + mb * mi * ma - mab) * mi
        };
        for k in 0..4 {
            for y in 0..4 {
                let fd = d(|z| d(fprime, z, k), &x, y);
                let (gk, ck, _) = report_first(&c, &x, k);
                let (gy, cy, _) = report_first(&c, &x, y);
                let (gky, cky, d2m) = report_second(&c, &x, k, y);
                let report = d2m * (u - cv - g) - dminv(y) * (ck + gk) * 2.0 - mi * (cky + gky);
                let right = d2minv_right(k, y) * (u - cv - g)
                    - dminv(k) * (cy + gy)
                    - dminv(y) * (ck + gk)
                    - mi * (cky + corrected_d2g(&c, &x, k, y));
                let scale = fd.amax().max(1.0);
                assert!(
                    (as_mat(right) - fd).amax() / scale < 1e-6,
                    "correct form, k={k} y={y}"
                );
                worst_report = worst_report.max((as_mat(report) - fd).amax() / scale);
            }
        }
    }
    assert!(
        worst_report > 1e-2,
        "the report's form was expected to disagree"
    );
}
