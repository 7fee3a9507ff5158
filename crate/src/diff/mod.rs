//! Derivatives of the discrete dynamics: the closed form of the Euler
//! schemes from the chain's pair terms, and forward-mode automatic
//! differentiation through the one generic implementation in `model`
//! (an arm's in `step`, a character's in `tree`); `plant` picks one.

mod euler;
mod planar;
pub mod plant;
pub mod step;
pub mod tree;

pub use crate::numeric::dual::Dual;
pub use crate::numeric::real::Real;
pub use crate::numeric::{dual, lanes, real};
