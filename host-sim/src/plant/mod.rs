//! Independent f64 plants: the "physical robot" of every closed-loop test. Nothing here calls
//! the firmware's closed forms; one generic serial-chain routine serves all three robots.
//!
//! # Public API
//! - [`Chain<N>`]: a validated serial chain (standard DH rows [`DhRow`], per-link [`Body`]
//!   with mass, COM and barycentric inertia in link frame i, gravity in frame 0, tool point in
//!   frame N, optional [`JointLimit`] strokes). [`Chain::at`] gives a [`Pose`] at q with
//!   `mass_matrix()` M(q), `bias(qd)` b = c + g, `gravity_torque()` g(q),
//!   `inverse_dynamics(qd, qdd)`, `kinetic_energy(qd)`, `potential_energy()`,
//!   `tool_position()`, `tool_jacobian()` J_p and `tool_jdot_qd(qd)`.
//! - [`Constraint`]: `h(q) = n . p(q) - L` on the tool point, with `A(q) = n^T J_p` and
//!   `Adot qd = n^T Jdot qd`.
//! - [`forward_dynamics`]: unconstrained (Cholesky of M) or constrained (KKT of the seed's (12),
//!   `M qdd + c + g = tau + A^T lambda`), returning [`Accel`] `{ qdd, lambda }`;
//!   [`StateDynamics`] is the same factored once per state (Cholesky of M, bias, `M^-1 A^T`,
//!   tool Jacobian, h) so that any number of torques cost one triangular solve each.
//! - [`Plant<N>`]: `new(chain, constraint, (q, qd))`, `with_substeps(n)`,
//!   `step(&tau, dt)` (RK4, zero-order-hold torque, `n` sub-steps, each followed by the hard
//!   stops and the projection that keeps `|h(q)| <= 1e-9` m), `state()`, `lambda()`, `h()`,
//!   `energy()`, `contact()`, `telemetry()`, `accel(&tau)`, `dynamics()`; the plant keeps the
//!   [`StateDynamics`] of its current state, so lambda, h, accel and the next step's first RK4
//!   stage cost no further evaluation.
//! - [`robots`]: `rrp(&RrpDescription)`, `rp(&RpDescription)` + `rp_guide`,
//!   `link(&LinkDescription)`; descriptions deserialize from TOML with the seed's keys;
//!   `perturb`/`scale` build mismatched plants.
//!
//! No step allocates: all storage is fixed-size (`nalgebra` `SVector`/`SMatrix`, arrays).
mod chain;
mod constraint;
mod dynamics;
mod error;
pub mod robots;
mod sim;

pub use chain::{Body, Chain, DhRow, JointKind, JointLimit, Link, Pose};
pub use constraint::Constraint;
pub use dynamics::{forward_dynamics, Accel, StateDynamics};
pub use error::PlantError;
pub use sim::{Contact, Energy, Plant, Telemetry, H_BOUND};
