//! Derivatives of the discrete dynamics by forward-mode automatic
//! differentiation through the one generic implementation in [`crate::model`].

pub mod dual;
pub mod lanes;
mod planar;
pub mod real;
pub mod step;

pub use dual::Dual;
pub use real::Real;
