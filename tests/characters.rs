//! Articulated characters through the whole stack: the lamp's hop as a
//! problem, solved by the SQP from the keyframe guess, its answer held to
//! the problem's constraints and to the solver-independent first-order
//! check, and that check shown to reject the answer of another problem.

use spacetime::model::tree::kinematics::contact_position;
use spacetime::model::Plant;
use spacetime::presets::preset;
use spacetime::problem::{Ocp, Problem};
use spacetime::solver::kkt::kkt;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{solve, Settings, Silent, SolveResult, SolverKind, Status};

fn run(ocp: &Ocp, kind: SolverKind) -> SolveResult {
    solve(
        kind,
        ocp,
        &pd_guess(ocp, ocp.pd),
        &Settings::default(),
        &mut Silent,
    )
}

/// The lamp hops 0.6 m: the SQP converges from the infeasible keyframe
/// guess with every defect, terminal and touchdown residual and ground
/// row within 1e-8, the foot flies clear of the ground (its heel above
/// 0.2 m mid-flight) and lands on both points, and the answer passes the
/// independent check.
#[test]
fn luxo_hop_by_the_sqp() {
    let ocp = preset("luxo_hop").unwrap().discretise().unwrap();
    let Plant::Character(c) = &ocp.model else {
        panic!("luxo_hop is a character")
    };
    let guess = pd_guess(&ocp, ocp.pd);
    assert!(
        ocp.constraint_violation(&guess.xs) > 0.1 || guess_defect(&ocp, &guess.xs, &guess.us) > 0.1,
        "the keyframe guess is far from feasible"
    );
    let r = run(&ocp, SolverKind::Sqp);
    assert_eq!(r.status, Status::Converged, "{:?}", r.status);
    let (xs, us) = (&r.trajectory.xs, &r.trajectory.us);
    let defect = guess_defect(&ocp, xs, us);
    assert!(defect <= 1e-8, "dynamics defect {defect:e}");
    assert!(
        ocp.terminal_error(xs) <= 1e-8,
        "terminal {:e}",
        ocp.terminal_error(xs)
    );
    let touchdown = ocp.constraint_violation(xs);
    assert!(
        touchdown <= 1e-8,
        "touchdown and terminal rows {touchdown:e}"
    );
    let ground = ocp.path_violation(xs);
    assert!(
        ground <= 1e-8,
        "a point below the ground in flight: {ground:e}"
    );
    let forces = ocp.stage_violation(xs, us);
    assert!(forces <= 1e-8, "the ground pulls or slips by {forces:e} N");
    let nx = ocp.nx();
    let q = |t: usize| &xs[t * nx..t * nx + c.nq()];
    let heel = c.tree.contact("heel").unwrap();
    let toe = c.tree.contact("toe").unwrap();
    assert!(
        contact_position(&c.tree, q(60), heel)[1] > 0.2,
        "the hop stays low"
    );
    for t in 80..=120 {
        for k in [heel, toe] {
            let y = contact_position(&c.tree, q(t), k)[1];
            assert!(
                y.abs() <= 1e-8,
                "point {k} at step {t} is {y:e} off the ground"
            );
        }
    }
    assert!(
        (q(120)[0] - 0.6).abs() <= 1e-8,
        "the heel lands at {}",
        q(120)[0]
    );
    let rep = kkt(&ocp, &r.trajectory);
    eprintln!(
        "luxo_hop sqp: J {:.6} in {} iterations; defect {defect:.1e}, touchdown and terminal {touchdown:.1e}, ground {ground:.1e}, forces {forces:.1e}; check: stationarity {:.1e}, violation {:.1e}",
        r.cost, r.iterations, rep.stationarity, rep.violation
    );
    assert!(
        rep.violation <= 1e-8,
        "check's violation {:e}",
        rep.violation
    );
    assert!(
        rep.stationarity <= 1e-6,
        "stationarity {:e}",
        rep.stationarity
    );
}

/// The check rejects a feasible answer of another problem: the hop's
/// optimum meets every constraint of the same hop with the first hinge's
/// torque weighted twice, but is not that problem's optimum.
#[test]
fn the_check_rejects_the_hop_of_other_weights() {
    let base = preset("luxo_hop").unwrap();
    let r = run(&base.discretise().unwrap(), SolverKind::Sqp);
    assert_eq!(r.status, Status::Converged);
    let other = Problem {
        control_weight: vec![2.0, 1.0, 1.0],
        ..base
    }
    .discretise()
    .unwrap();
    let rep = kkt(&other, &r.trajectory);
    eprintln!(
        "luxo_hop's optimum against the hop with R = diag(2, 1, 1): stationarity {:.1e}, violation {:.1e}",
        rep.stationarity, rep.violation
    );
    assert!(rep.violation <= 1e-8, "{:e}", rep.violation);
    assert!(rep.stationarity > 1e-2, "{:e}", rep.stationarity);
}

/// Bad character input is refused with the field at fault.
#[test]
fn character_errors_name_their_field() {
    let field = |f: &dyn Fn(&mut Problem)| {
        let mut p = preset("luxo_hop").unwrap();
        f(&mut p);
        let e = p.discretise().unwrap_err();
        (e.field(), e.to_string())
    };
    type Edit = Box<dyn Fn(&mut Problem)>;
    let cases: Vec<(&str, Edit)> = vec![
        (
            "tree.bodies[2].parent",
            Box::new(|p| p.tree.as_mut().unwrap().bodies[2].parent = Some(3)),
        ),
        (
            "tree.contacts[1].body",
            Box::new(|p| p.tree.as_mut().unwrap().contacts[1].body = 9),
        ),
        (
            "tree.bodies[1].mass",
            Box::new(|p| p.tree.as_mut().unwrap().bodies[1].mass = -1.0),
        ),
        ("phases", Box::new(|p| p.phases[2].steps = 39)),
        (
            "phases[1].contacts[0]",
            Box::new(|p| p.phases[1].contacts = vec!["nose".into()]),
        ),
        ("friction", Box::new(|p| p.friction = -0.5)),
        ("friction", Box::new(|p| p.friction = f64::NAN)),
        (
            "phases[0].contacts",
            Box::new(|p| {
                p.phases[0].contacts.clear();
            }),
        ),
        (
            "chain",
            Box::new(|p| p.chain = spacetime::model::Chain::uniform(2, 1.0, 1.0)),
        ),
        ("start", Box::new(|p| p.start.pop().map(|_| ()).unwrap())),
        (
            "control_weight",
            Box::new(|p| p.control_weight = vec![1.0; 6]),
        ),
    ];
    for (want, f) in cases {
        let (got, message) = field(&*f);
        assert_eq!(got, want, "{message}");
    }
    // An arm has no phases.
    let mut arm = preset("seed").unwrap();
    arm.phases = preset("luxo_hop").unwrap().phases;
    assert_eq!(arm.discretise().unwrap_err().field(), "phases");
}

/// max over t of |F_t(x_t, u_t) − x_{t+1}|.
fn guess_defect(ocp: &Ocp, xs: &[f64], us: &[f64]) -> f64 {
    let (nx, nu) = (ocp.nx(), ocp.nu());
    let mut next = vec![0.0; nx];
    let mut worst: f64 = 0.0;
    for t in 0..ocp.steps {
        ocp.model.step(
            t,
            &xs[t * nx..(t + 1) * nx],
            &us[t * nu..(t + 1) * nu],
            &mut next,
        );
        for (a, b) in next.iter().zip(&xs[(t + 1) * nx..(t + 2) * nx]) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}
