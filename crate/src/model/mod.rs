//! The planar chain: parameters, its dynamics in absolute angles (the
//! production step of the Euler schemes) and recursively (composite inertia
//! and Newton–Euler), the two-link closed form as an oracle, and time
//! discretisations; [`tree`], the kinematic tree of articulated
//! characters on a fixed or floating root, with contacts and impacts, and
//! [`ground`], the floor and blocks they stand on; and [`plant`], the one
//! of the two a problem steps.

pub mod chain;
pub mod discrete;
pub mod dynamics;
pub mod ground;
pub mod integrator;
pub mod kinematics;
pub mod obstacle;
pub mod pair_terms;
pub mod plant;
pub mod tree;
pub mod two_link;

pub use chain::{Chain, Link, MAX_LINKS};
pub use discrete::Discrete;
pub use integrator::{Integrator, MAX_STATE};
pub use plant::Plant;
