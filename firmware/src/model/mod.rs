//! Closed-form models of the seed's three robots: pure, allocation-free functions of validated
//! parameters and state.
pub mod link;
pub mod rp;
pub mod rrp;
