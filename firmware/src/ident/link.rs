//! Regression rows `(phi, y)` of the payload link (seed Ex. 2) for [`super::Rls`].
//!
//! Each function takes one measured sample `(q, qdd, tau)` and returns the regressor `phi`
//! (the transposed row of the seed) and the output `y` such that `phi^T theta = y`:
//!
//! | case          | seed | theta                                  | phi^T            | y          |
//! |---------------|------|----------------------------------------|------------------|------------|
//! | gravity       | (8)  | (m_p, I_p)                             | Y_p(q, qdd)      | tau_p      |
//! | horizontal    | (10) | (I_p + m_p l^2)                        | Y_p^0(qdd) = qdd | tau_p^0    |
//! | all unknown   | (11) | (m d_c + m_p l, I + I_p + m_p l^2)     | Y(q, qdd)        | tau        |
use super::filter::FilteredSample;
use crate::error::{finite_state, ModelError};
use crate::model::link::Link;
use nalgebra::{SVector, Vector1};

/// Gravity case, seed eq. (8): `phi = Y_p(q, qdd)^T`, `y = tau_p = tau - I qdd - m d_c g sin q`,
/// theta = (m_p, I_p).
pub fn payload_sample(
    link: &Link,
    q: f32,
    qdd: f32,
    tau: f32,
) -> Result<(SVector<f32, 2>, f32), ModelError> {
    let row = link.y_p(q, qdd)?;
    Ok((row.transpose(), link.tau_p(tau, q, qdd)?))
}

/// Horizontal case, seed eq. (10): `phi = qdd`, `y = tau_p^0 = tau - I qdd`,
/// theta = (I_p + m_p l^2).
pub fn horizontal_sample(
    link: &Link,
    qdd: f32,
    tau: f32,
) -> Result<(SVector<f32, 1>, f32), ModelError> {
    let phi = Vector1::new(link.y_p0_base(qdd)?);
    Ok((phi, link.tau_p0(tau, qdd)?))
}

/// All-unknown case, seed eq. (11): `phi = Y(q, qdd)^T = (g sin q, qdd)`, `y = tau`,
/// theta = (m d_c + m_p l, I + I_p + m_p l^2).
pub fn all_unknown_sample(
    link: &Link,
    q: f32,
    qdd: f32,
    tau: f32,
) -> Result<(SVector<f32, 2>, f32), ModelError> {
    let row = link.y(q, qdd)?;
    let tau = finite_state("tau", tau)?;
    Ok((row.transpose(), tau))
}

/// Gravity case, seed eq. (8), on the node's filtered channels ([`super::filter`]): the row is
/// linear in (sin q, qdd, tau), so `phi = Y_p(sin q_f, qdd_f)^T`, `y = tau_p(tau_f, ...)` with
/// every channel filtered alike; theta = (m_p, I_p).
///
/// The channels are finite ([`super::filter::CausalSampler::push`] returns no other), and
/// the RLS refuses a non-finite row (an overflow), so the row is formed here without the
/// per-value checks of [`Link::y_p_of_sin`] and [`Link::tau_p_of_sin`] (the same expressions,
/// the same bits: `ident::link::tests::the_filtered_row_is_the_model_s`), which guard arbitrary
/// inputs. Infallible; the `Result` keeps the signature of the other rows.
#[inline]
pub fn payload_sample_filtered(
    link: &Link,
    s: &FilteredSample,
) -> Result<(SVector<f32, 2>, f32), ModelError> {
    let p = link.params();
    let (sin_q, qdd) = (s.sin_q, s.qdd);
    let phi = SVector::<f32, 2>::new(p.l * p.l * qdd + p.l * p.g0 * sin_q, qdd);
    Ok((phi, s.tau - p.i * qdd - p.m_dc * p.g0 * sin_q))
}

/// Horizontal case, seed eq. (10), on the filtered channels: `phi = qdd_f`,
/// `y = tau_f - I qdd_f`; theta = (I_p + m_p l^2), the only identifiable coefficient.
pub fn horizontal_sample_filtered(
    link: &Link,
    s: &FilteredSample,
) -> Result<(SVector<f32, 1>, f32), ModelError> {
    horizontal_sample(link, s.qdd, s.tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::link::LinkParams;

    /// The unchecked filtered row has the model's bits.
    #[test]
    fn the_filtered_row_is_the_model_s() {
        let link = Link::new(LinkParams::default()).unwrap();
        for (sin_q, qdd, tau) in [
            (0.3f32, -2.5f32, 4.1f32),
            (-0.99, 17.0, -30.0),
            (0.0, 0.0, 0.0),
        ] {
            let s = FilteredSample { sin_q, qdd, tau };
            let (phi, y) = payload_sample_filtered(&link, &s).unwrap();
            let row = link.y_p_of_sin(sin_q, qdd).unwrap();
            assert_eq!(phi[0].to_bits(), row[0].to_bits());
            assert_eq!(phi[1].to_bits(), row[1].to_bits());
            let want = link.tau_p_of_sin(tau, sin_q, qdd).unwrap();
            assert_eq!(y.to_bits(), want.to_bits());
        }
    }
}
