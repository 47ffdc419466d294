//! The three identification cases of seed Ex. 2 as f64 regressor rows for the batch estimator.
//!
//! f64 on purpose: the rank tests rely on the exact column dependence of (10) and Y', which the
//! firmware's f32 rows only hold to f32 rounding. (The firmware rows are checked against an
//! Euler-Lagrange reference in `firmware/tests/ident_link.rs`; these against the plant's inverse
//! dynamics in `host-sim/tests/ident_cases.rs`.)
use serde::Serialize;

/// Known link data the regressors need (seed Ex. 2: I, m d_c, l, g).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KnownLink {
    /// I, kg m^2.
    pub i: f64,
    /// m d_c, kg m.
    pub m_dc: f64,
    /// l, m.
    pub l: f64,
    /// g, m/s^2.
    pub g0: f64,
}

/// Which part of seed Ex. 2 is being identified.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Case {
    /// a) vertical plane, link known, payload (m_p, I_p) unknown: Y_p of (8), full rank.
    Gravity,
    /// b) horizontal plane (g = 0), payload unknown: Y_p^0 before (10), rank 1.
    Horizontal,
    /// c) vertical plane, everything unknown: Y' (after (11)), rank 2.
    AllUnknown,
}

impl Case {
    /// Parameter names of the regressor's columns (payload first, so the null-space
    /// elimination folds the payload into the others, as the seed does).
    pub fn names(&self) -> &'static [&'static str] {
        match self {
            Case::Gravity | Case::Horizontal => &["m_p", "I_p"],
            Case::AllUnknown => &["m_p", "m_dc", "I + I_p"],
        }
    }

    /// Whether the plant of this case moves under gravity.
    pub fn has_gravity(&self) -> bool {
        !matches!(self, Case::Horizontal)
    }

    /// Regressor row and output `(row, y)` for one sample `(q, qdd, tau)`:
    /// gravity (8): `(l^2 qdd + l g sin q, qdd)`, `y = tau - I qdd - m d_c g sin q`;
    /// horizontal (before (10)): `(l^2 qdd, qdd)`, `y = tau - I qdd`;
    /// all unknown (Y' after (11)): `(l^2 qdd + l g sin q, g sin q, qdd)`, `y = tau`.
    pub fn row(&self, k: &KnownLink, q: f64, qdd: f64, tau: f64) -> (Vec<f64>, f64) {
        let gs = k.g0 * q.sin();
        let l = k.l;
        match self {
            Case::Gravity => (
                vec![l * l * qdd + l * gs, qdd],
                tau - k.i * qdd - k.m_dc * gs,
            ),
            Case::Horizontal => (vec![l * l * qdd, qdd], tau - k.i * qdd),
            Case::AllUnknown => (vec![l * l * qdd + l * gs, gs, qdd], tau),
        }
    }

    /// True values of the regressor's parameters, in [`Case::names`] order.
    pub fn truth(&self, k: &KnownLink, m_p: f64, i_p: f64) -> Vec<f64> {
        match self {
            Case::Gravity | Case::Horizontal => vec![m_p, i_p],
            Case::AllUnknown => vec![m_p, k.m_dc, k.i + i_p],
        }
    }
}
