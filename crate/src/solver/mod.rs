//! Solvers of the optimal-control problem, behind one small interface.
//!
//! * [`method`]: the [`Method`] trait every solver implements, and the data
//!   it exchanges (trajectory, iteration report, status, summary, result);
//! * [`driver`]: the loop that runs a method, one iteration at a time;
//! * [`registry`]: the solvers by name, their settings, and the factory;
//! * the solvers, one folder each: [`ddp`] (DDP and iLQR), [`adjoint`] (the
//!   indirect costate method), [`sqp`] (direct spacetime SQP);
//! * [`session`]: a problem and its running solve, stepped by the caller;
//! * [`pd`] (an arm's initial guess), [`keyframe`] (a character's),
//!   [`multistart`], [`augmented`] (the
//!   augmented Lagrangian shared by DDP and the adjoint method), [`kkt`]
//!   (the optimality check), [`lqr`] (a tracking LQR about a plan, the
//!   feedback of a solver that keeps no gains) and [`settings_check`].

pub mod adjoint;
pub mod augmented;
pub mod ddp;
pub mod driver;
pub mod keyframe;
pub mod kkt;
pub mod lqr;
pub mod method;
pub mod multistart;
pub mod pd;
pub mod registry;
pub mod session;
pub mod settings_check;
pub mod sqp;

pub use driver::{run, Driver};
pub use method::{
    IterationReport, Measures, Method, Multipliers, Observer, Silent, SolveResult, Status, Summary,
    Trajectory,
};
pub use registry::{method, solve, solve_warm, Settings, SolverKind};
pub use session::Session;
