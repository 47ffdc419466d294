//! Host-side identification of the payload link (seed, Exercise 2), in f64.
//!
//! - [`regressor`]: the three cases (gravity (8), horizontal (10), all unknown (11) / Y').
//! - [`batch`]: stacked regressor solved by SVD, numerical rank with a stated tolerance,
//!   condition number, standard errors from the residual variance.
//! - [`base`]: identifiable base parameters found from the null space when the rank is deficient.
//! - [`accel`]: the offline acceleration estimate (zero-phase Butterworth + central differences).
//! - [`excite`] (with [`nelder_mead`]): Fourier-series exciting trajectories of minimum
//!   condition number within position/velocity limits.
//! - [`experiment`]: the whole run on the independent plant, with both estimators (this batch
//!   fit and the firmware's f32 RLS).
//! - [`node_run`]: the identification as the node runs it (the firmware's link robot against
//!   the plant, in process).
//! - [`logged`]: a user's logged data (CSV: t, q, tau, optionally qd, qdd) for `ident --input`.
//! - [`report`]: the result of `host-sim ident` as one serialisable value.
pub mod accel;
pub mod base;
pub mod batch;
pub mod excite;
pub mod experiment;
pub mod logged;
pub mod nelder_mead;
pub mod node_run;
pub mod regressor;
pub mod report;
