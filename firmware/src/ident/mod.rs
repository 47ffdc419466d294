//! On-MCU parameter identification (seed, Exercise 2): recursive least squares in f32 with
//! constant memory, an excitation monitor, and the sample builders that turn a measured
//! `(q, qdd, tau)` of the payload link into one regression row of seed eqs. (8), (10) or (11).
//!
//! - [`rls`]: Bierman's square-root-free U-D recursive least squares with a forgetting factor,
//!   generic over the number of parameters `N` (`nalgebra` fixed-size storage, no heap). The
//!   covariance is kept as `P = U D U^T` (U unit upper triangular, D diagonal and clamped to
//!   `[d_min, d_max]`), so it is symmetric positive definite by construction.
//! - [`excitation`]: the condition number of the forgotten information matrix `P^-1`, turned
//!   into [`Estimate::Ready`] / [`Estimate::NotExcited`].
//! - [`link`]: regression rows `(phi, y)` for the three cases of Ex. 2 (gravity, horizontal,
//!   all unknown).
//!
//! - [`filter`]: the node's causal estimate of qdd (period mean of the velocity difference) with
//!   the same low-pass on sin q, qdd and tau, so the filtered rows stay consistent (its bias in
//!   the module doc).
//! - [`payload`]: the identification the node runs (gravity (8) or horizontal (10)), standard
//!   errors, verdict.
//!
//! The acceleration `qdd` of the seed is "estimated offline"; on the host it comes from a
//! zero-phase filter (see `host-sim`'s `ident::accel`), on the node from [`filter`].
pub mod error;
pub mod excitation;
pub mod filter;
pub mod link;
pub mod payload;
pub mod rls;

pub use error::IdentError;
pub use excitation::{Estimate, Excitation};
pub use rls::{Rls, RlsConfig, RlsStats};
