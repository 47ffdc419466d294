//! Robot parameter files (TOML) for the command-line tool.
//!
//! Keys are the seed's names: RRP arm (Ex. 1) `L, m1, m2, m3, dc1, dc2, dc3, Ic1, Ic2, Ic3, g0`;
//! RP arm (Ex. 3) `I1, I2, m2, d, L`; single link (Ex. 2) `I, m_dc, l, g0` and its tip payload
//! `m_p, I_p`. All at the top level of the file, values in SI units. A missing file means the
//! firmware's documented defaults, a missing key means that key's default, an unknown key is an
//! error, and the values are validated by the firmware's constructors (the error names the key).
use std::path::Path;

use anyhow::Context;
use firmware::model::link::{Link, LinkParams, Payload};
use firmware::model::rp::{RpArm, RpParams};
use firmware::model::rrp::{RrpArm, RrpParams};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// TOML form of [`RrpParams`] (seed Ex. 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(non_snake_case)]
pub struct RrpToml {
    /// Link-1 length (m).
    pub L: f32,
    /// Link masses (kg).
    pub m1: f32,
    /// See `m1`.
    pub m2: f32,
    /// See `m1`.
    pub m3: f32,
    /// COM offsets along the DH axes (m).
    pub dc1: f32,
    /// See `dc1`.
    pub dc2: f32,
    /// See `dc1`.
    pub dc3: f32,
    /// Barycentric inertias about the plane normal (kg m^2).
    pub Ic1: f32,
    /// See `Ic1`.
    pub Ic2: f32,
    /// See `Ic1`.
    pub Ic3: f32,
    /// Gravity (m/s^2).
    pub g0: f32,
}

impl From<RrpParams> for RrpToml {
    fn from(p: RrpParams) -> Self {
        Self {
            L: p.l,
            m1: p.m1,
            m2: p.m2,
            m3: p.m3,
            dc1: p.dc1,
            dc2: p.dc2,
            dc3: p.dc3,
            Ic1: p.ic1,
            Ic2: p.ic2,
            Ic3: p.ic3,
            g0: p.g0,
        }
    }
}

impl From<RrpToml> for RrpParams {
    fn from(t: RrpToml) -> Self {
        Self {
            l: t.L,
            m1: t.m1,
            m2: t.m2,
            m3: t.m3,
            dc1: t.dc1,
            dc2: t.dc2,
            dc3: t.dc3,
            ic1: t.Ic1,
            ic2: t.Ic2,
            ic3: t.Ic3,
            g0: t.g0,
        }
    }
}

impl Default for RrpToml {
    fn default() -> Self {
        RrpParams::default().into()
    }
}

/// TOML form of [`RpParams`] (seed Ex. 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(non_snake_case)]
pub struct RpToml {
    /// Link-1 inertia about joint 1 (kg m^2).
    pub I1: f32,
    /// Link-2 barycentric inertia (kg m^2).
    pub I2: f32,
    /// Link-2 mass (kg).
    pub m2: f32,
    /// Link-2 COM offset behind the end-effector (m).
    pub d: f32,
    /// The guide x + y = L (m).
    pub L: f32,
}

impl From<RpParams> for RpToml {
    fn from(p: RpParams) -> Self {
        Self {
            I1: p.i1,
            I2: p.i2,
            m2: p.m2,
            d: p.d,
            L: p.l,
        }
    }
}

impl From<RpToml> for RpParams {
    fn from(t: RpToml) -> Self {
        Self {
            i1: t.I1,
            i2: t.I2,
            m2: t.m2,
            d: t.d,
            l: t.L,
        }
    }
}

impl Default for RpToml {
    fn default() -> Self {
        RpParams::default().into()
    }
}

/// TOML form of [`LinkParams`] and its tip [`Payload`] (seed Ex. 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
#[allow(non_snake_case)]
pub struct LinkToml {
    /// Link inertia about the joint axis (kg m^2).
    pub I: f32,
    /// Link mass times COM distance from the axis (kg m).
    pub m_dc: f32,
    /// Link length, axis to tip (m).
    pub l: f32,
    /// Gravity (m/s^2).
    pub g0: f32,
    /// Payload mass at the tip (kg), default 0.
    pub m_p: f32,
    /// Payload barycentric inertia (kg m^2), default 0.
    pub I_p: f32,
}

impl Default for LinkToml {
    fn default() -> Self {
        let p = LinkParams::default();
        let w = Payload::default();
        Self {
            I: p.i,
            m_dc: p.m_dc,
            l: p.l,
            g0: p.g0,
            m_p: w.m_p,
            I_p: w.i_p,
        }
    }
}

/// Reads a TOML parameter file into `T`, or `T::default()` without a file.
pub fn read<T: DeserializeOwned + Default>(path: Option<&Path>) -> anyhow::Result<T> {
    let Some(path) = path else {
        return Ok(T::default());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read parameter file {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("bad parameter file {}", path.display()))
}

fn source(path: Option<&Path>) -> String {
    path.map_or_else(|| "defaults".to_owned(), |p| p.display().to_string())
}

/// The RRP arm (Ex. 1) of a parameter file (or the defaults), validated by the firmware.
pub fn rrp_arm(path: Option<&Path>) -> anyhow::Result<(RrpToml, RrpArm)> {
    let t: RrpToml = read(path)?;
    let arm = RrpArm::new(t.into()).with_context(|| source(path))?;
    Ok((t, arm))
}

/// The RP arm (Ex. 3) of a parameter file (or the defaults), validated by the firmware.
pub fn rp_arm(path: Option<&Path>) -> anyhow::Result<(RpToml, RpArm)> {
    let t: RpToml = read(path)?;
    let arm = RpArm::new(t.into()).with_context(|| source(path))?;
    Ok((t, arm))
}

/// The single link and its payload (Ex. 2) of a parameter file (or the defaults), validated by
/// the firmware.
pub fn link(path: Option<&Path>) -> anyhow::Result<(LinkToml, Link, Payload)> {
    let t: LinkToml = read(path)?;
    let link = Link::new(LinkParams {
        i: t.I,
        m_dc: t.m_dc,
        l: t.l,
        g0: t.g0,
    })
    .with_context(|| source(path))?;
    let payload = Payload::new(t.m_p, t.I_p).with_context(|| source(path))?;
    Ok((t, link, payload))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_keys_take_defaults_and_unknown_keys_fail() {
        let t: RrpToml = toml::from_str("m1 = 12\nIc3 = 0.5").unwrap();
        assert_eq!(t.m1, 12.0);
        assert_eq!(t.Ic3, 0.5);
        assert_eq!(t.L, RrpParams::default().l);
        assert!(toml::from_str::<RrpToml>("m4 = 1.0").is_err());
        assert!(toml::from_str::<RpToml>("l = 1.0").is_err()); // the RP guide's key is `L`
        let t: RpToml = toml::from_str("L = 2.5\nd = -0.1").unwrap();
        assert_eq!(RpParams::from(t).l, 2.5);
        assert_eq!(RpParams::from(t).d, -0.1);
    }

    #[test]
    fn round_trip_of_defaults() {
        assert_eq!(RrpParams::from(RrpToml::default()), RrpParams::default());
        assert_eq!(RpParams::from(RpToml::default()), RpParams::default());
    }
}
