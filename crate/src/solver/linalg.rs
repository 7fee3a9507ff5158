//! The dense kernels of the Riccati sweeps live on the numeric floor
//! ([`crate::numeric::dense`]); this path names them for the solvers.

pub use crate::numeric::dense::*;
