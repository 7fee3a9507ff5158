//! Spacetime optimisation of planar articulated motion: the joint torques
//! that drive a planar chain from a start state to a goal state with the
//! least effort J = Σ u_tᵀ u_t.
//!
//! * [`model`]: the chain, its recursive dynamics and integrators, and the
//!   kinematic tree of articulated characters (contacts, impacts);
//! * [`numeric`]: scalars, duals, lanes, trig, the dense kernels and the
//!   one map from a link count to the kernels' sizes;
//! * [`diff`]: derivatives by forward-mode automatic differentiation;
//! * [`problem`] and [`presets`]: the optimal-control problem;
//! * [`solver`]: PD guess, DDP/iLQR, adjoint, SQP and the KKT check;
//! * [`json`]: settings from JSON as overlays on their defaults;
//! * [`clock`]: the wall clock (web-sys `performance.now()` in wasm);
//! * [`online`]: model-predictive control, and (`--features rapier`)
//!   [`world`], the chain in an independent physics engine.
// Index loops mirror the subscripts of the maths they implement (M_ij,
// F_x[i][k], …); iterator chains would hide that correspondence.
#![allow(clippy::needless_range_loop)]

pub mod clock;
pub mod diff;
pub mod error;
pub mod export;
pub mod json;
pub mod model;
pub mod numeric;
pub mod online;
pub mod presets;
pub mod problem;
pub mod solver;
#[cfg(feature = "rapier")]
pub mod world;

#[cfg(target_arch = "wasm32")]
pub mod wasm;
