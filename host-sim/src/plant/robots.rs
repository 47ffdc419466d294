//! The seed's three robots as [`Chain`]s built from f64 descriptions (TOML keys as in the seed),
//! independent of the firmware's parameter types, and model-mismatch helpers.
//!
//! Default values (also the firmware's documented defaults where it has them):
//! - RRP (Ex. 1): `L = 0.5, m1 = 10, m2 = 2, m3 = 1, dc1 = 0.25, dc2 = 0.1, dc3 = 0.2,
//!   Ic1 = 0.3, Ic2 = 0.05, Ic3 = 0.02, g0 = 9.81`, off-plane inertias `I_off = 0.01`, stroke of
//!   q3 `[q3_min, q3_max] = [0.05, 3]` m.
//! - RP (Ex. 3): `I1 = 0.5, I2 = 0.1, m2 = 2, d = 0.2, L = 1`.
//! - Link (Ex. 2): the firmware's uniform rod `m = 2, l = 0.5, dc = l / 2, I = m l^2 / 3`, with
//!   `m_p = 0.5, I_p = 0.01, g0 = 9.81`.
use core::f64::consts::FRAC_PI_2;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::chain::{Body, Chain, DhRow, JointLimit, Link};
use super::constraint::Constraint;
use super::error::PlantError;

/// A description whose scalar fields can be mapped by TOML key (for model mismatch).
pub trait Description: Sized {
    /// The TOML keys of the fields, in declaration order.
    const KEYS: &'static [&'static str];
    /// A copy with every field replaced by `f(key, value)`.
    fn map_fields(&self, f: impl FnMut(&'static str, f64) -> f64) -> Self;
}

macro_rules! description {
    ($ty:ident { $($field:ident => $key:literal),* $(,)? }) => {
        impl Description for $ty {
            const KEYS: &'static [&'static str] = &[$($key),*];
            fn map_fields(&self, mut f: impl FnMut(&'static str, f64) -> f64) -> Self {
                Self { $($field: f($key, self.$field)),* }
            }
        }
    };
}

/// Model mismatch: a copy of `desc` with each field replaced by `f(key, value)`, e.g.
/// `perturb(&d, |k, v| if k == "m2" { 1.1 * v } else { v })`.
pub fn perturb<D: Description>(desc: &D, f: impl FnMut(&'static str, f64) -> f64) -> D {
    desc.map_fields(f)
}

/// Model mismatch by factors: multiplies the listed fields (by TOML key) by their factor;
/// an unknown key is an error.
pub fn scale<D: Description>(desc: &D, factors: &[(&str, f64)]) -> Result<D, PlantError> {
    if let Some((_, v)) = factors.iter().find(|(k, _)| !D::KEYS.contains(k)) {
        return Err(PlantError::InvalidParameter {
            what: "unknown description key in scale factors",
            link: None,
            value: *v,
        });
    }
    Ok(desc.map_fields(|key, v| {
        factors
            .iter()
            .filter(|(k, _)| *k == key)
            .fold(v, |acc, (_, s)| acc * s)
    }))
}

fn require(what: &'static str, value: f64, ok: bool) -> Result<(), PlantError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(PlantError::InvalidParameter {
            what,
            link: None,
            value,
        })
    }
}

/// Parameters of the RRP arm of Ex. 1 (SI units; TOML keys in the seed's spelling).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RrpDescription {
    /// Length of link 1, `a_1` of Table 1 (m).
    #[serde(rename = "L")]
    pub l: f64,
    /// Mass of link 1 (kg).
    pub m1: f64,
    /// Mass of link 2 (kg).
    pub m2: f64,
    /// Mass of link 3 (kg).
    pub m3: f64,
    /// COM of link 1: `^1 r_c1 = (-L + dc1, 0, 0)` (m).
    pub dc1: f64,
    /// COM of link 2: `^2 r_c2 = (0, 0, -dc2)` (m).
    pub dc2: f64,
    /// COM of link 3: `^3 r_c3 = (0, 0, -dc3)` (m).
    pub dc3: f64,
    /// `^1 I_1,zz` (kg m^2).
    #[serde(rename = "Ic1")]
    pub ic1: f64,
    /// `^2 I_2,yy` (kg m^2).
    #[serde(rename = "Ic2")]
    pub ic2: f64,
    /// `^3 I_3,yy` (kg m^2).
    #[serde(rename = "Ic3")]
    pub ic3: f64,
    /// Gravity acceleration g (m/s^2), along -y0.
    pub g0: f64,
    /// The other diagonal entries of the three barycentric inertias (kg m^2): irrelevant for
    /// planar motion.
    #[serde(rename = "I_off")]
    pub i_off: f64,
    /// Lower stop of the prismatic joint q3 (m).
    pub q3_min: f64,
    /// Upper stop of the prismatic joint q3 (m).
    pub q3_max: f64,
}

impl Default for RrpDescription {
    fn default() -> Self {
        Self {
            l: 0.5,
            m1: 10.0,
            m2: 2.0,
            m3: 1.0,
            dc1: 0.25,
            dc2: 0.1,
            dc3: 0.2,
            ic1: 0.3,
            ic2: 0.05,
            ic3: 0.02,
            g0: 9.81,
            i_off: 0.01,
            q3_min: 0.05,
            q3_max: 3.0,
        }
    }
}

description!(RrpDescription {
    l => "L", m1 => "m1", m2 => "m2", m3 => "m3", dc1 => "dc1", dc2 => "dc2", dc3 => "dc3",
    ic1 => "Ic1", ic2 => "Ic2", ic3 => "Ic3", g0 => "g0", i_off => "I_off",
    q3_min => "q3_min", q3_max => "q3_max",
});

/// The RRP arm of Ex. 1 in a vertical plane: DH of Table 1, COMs and inertias as in the seed's
/// Fig. 3, gravity `(0, -g0, 0)`, tool at the origin of frame 3, stroke `[q3_min, q3_max]`.
pub fn rrp(d: &RrpDescription) -> Result<Chain<3>, PlantError> {
    require("L", d.l, d.l > 0.0)?;
    for (k, v) in [("m1", d.m1), ("m2", d.m2), ("m3", d.m3)] {
        require(k, v, v > 0.0)?;
    }
    for (k, v) in [("dc1", d.dc1), ("dc2", d.dc2), ("dc3", d.dc3), ("g0", d.g0)] {
        require(k, v, v >= 0.0)?;
    }
    for (k, v) in [
        ("Ic1", d.ic1),
        ("Ic2", d.ic2),
        ("Ic3", d.ic3),
        ("I_off", d.i_off),
    ] {
        require(k, v, v > 0.0)?;
    }
    let off = d.i_off;
    let links = [
        Link {
            dh: DhRow::revolute(0.0, d.l, 0.0, 0.0),
            body: Body::diagonal(d.m1, Vector3::new(-d.l + d.dc1, 0.0, 0.0), off, off, d.ic1),
        },
        Link {
            dh: DhRow::revolute(FRAC_PI_2, 0.0, 0.0, 0.0),
            body: Body::diagonal(d.m2, Vector3::new(0.0, 0.0, -d.dc2), off, d.ic2, off),
        },
        Link {
            dh: DhRow::prismatic(0.0, 0.0, 0.0, 0.0),
            body: Body::diagonal(d.m3, Vector3::new(0.0, 0.0, -d.dc3), off, d.ic3, off),
        },
    ];
    Chain::new(links, Vector3::new(0.0, -d.g0, 0.0), Vector3::zeros())?.with_limits([
        None,
        None,
        Some(JointLimit {
            lower: d.q3_min,
            upper: d.q3_max,
        }),
    ])
}

/// Parameters of the RP arm of Ex. 3 on its guide `x + y = L` (horizontal plane).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RpDescription {
    /// Inertia of link 1 about the joint-1 axis, COM on the axis (kg m^2).
    #[serde(rename = "I1")]
    pub i1: f64,
    /// Barycentric inertia of link 2 about the vertical (kg m^2).
    #[serde(rename = "I2")]
    pub i2: f64,
    /// Mass of link 2 (kg).
    pub m2: f64,
    /// The COM of link 2 is at `q2 - d` from the axis along the link (m).
    pub d: f64,
    /// Offset of the guide `x + y = L` (m).
    #[serde(rename = "L")]
    pub l: f64,
}

impl Default for RpDescription {
    fn default() -> Self {
        Self {
            i1: 0.5,
            i2: 0.1,
            m2: 2.0,
            d: 0.2,
            l: 1.0,
        }
    }
}

description!(RpDescription { i1 => "I1", i2 => "I2", m2 => "m2", d => "d", l => "L" });

/// The RP arm of Ex. 3 (horizontal plane, no gravity): joint 1 revolute about z0, joint 2
/// prismatic along the link (`z_1 = (cos q1, sin q1, 0)`), tool at q2 along the link.
pub fn rp(d: &RpDescription) -> Result<Chain<2>, PlantError> {
    require("I1", d.i1, d.i1 > 0.0)?;
    require("I2", d.i2, d.i2 >= 0.0)?;
    require("m2", d.m2, d.m2 > 0.0)?;
    require("d", d.d, true)?;
    let iso = |i| Body::diagonal(0.0, Vector3::zeros(), i, i, i);
    let links = [
        Link {
            dh: DhRow::revolute(FRAC_PI_2, 0.0, 0.0, FRAC_PI_2),
            body: iso(d.i1),
        },
        Link {
            dh: DhRow::prismatic(0.0, 0.0, 0.0, 0.0),
            body: Body {
                mass: d.m2,
                com: Vector3::new(0.0, 0.0, -d.d),
                ..iso(d.i2)
            },
        },
    ];
    Chain::new(links, Vector3::zeros(), Vector3::zeros())
}

/// The guide of Ex. 3, `h(q) = x + y - L` on the tool point (seed (20)).
pub fn rp_guide(d: &RpDescription) -> Result<Constraint, PlantError> {
    require("L", d.l, d.l > 0.0)?;
    Constraint::line(Vector3::new(1.0, 1.0, 0.0), d.l)
}

/// Parameters of the payload link of Ex. 2 (vertical plane, q = 0 hanging down).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LinkDescription {
    /// Inertia of the bare link about the joint axis (kg m^2), `I >= m dc^2`.
    #[serde(rename = "I")]
    pub i: f64,
    /// Mass of the bare link (kg).
    pub m: f64,
    /// Distance of the link's COM from the joint axis (m).
    pub dc: f64,
    /// Link length: the payload's COM is at the tip, at distance l (m).
    pub l: f64,
    /// Payload mass (kg).
    pub m_p: f64,
    /// Payload barycentric inertia (kg m^2).
    #[serde(rename = "I_p")]
    pub i_p: f64,
    /// Gravity acceleration (m/s^2); 0 for the horizontal plane of Ex. 2 b).
    pub g0: f64,
}

impl Default for LinkDescription {
    fn default() -> Self {
        Self {
            i: 2.0 * 0.5 * 0.5 / 3.0,
            m: 2.0,
            dc: 0.25,
            l: 0.5,
            m_p: 0.5,
            i_p: 0.01,
            g0: 9.81,
        }
    }
}

description!(LinkDescription {
    i => "I", m => "m", dc => "dc", l => "l", m_p => "m_p", i_p => "I_p", g0 => "g0",
});

/// The single link of Ex. 2 with its tip payload welded on: one revolute joint, `q = 0` hanging
/// down along -y0, gravity `(0, -g0, 0)`, tool at the tip. Its physics is
/// `(I + I_p + m_p l^2) qdd + (m dc + m_p l) g0 sin q = tau` (seed (7)).
pub fn link(d: &LinkDescription) -> Result<Chain<1>, PlantError> {
    require("l", d.l, d.l > 0.0)?;
    require("m", d.m, d.m >= 0.0)?;
    require("dc", d.dc, d.dc >= 0.0)?;
    require("I", d.i, d.i >= d.m * d.dc * d.dc)?;
    require("m_p", d.m_p, d.m_p >= 0.0)?;
    require("I_p", d.i_p, d.i_p >= 0.0)?;
    require("g0", d.g0, d.g0 >= 0.0)?;
    // Frame 1 sits at the tip with x1 along the link, pointing away from the joint.
    let ic = d.i - d.m * d.dc * d.dc;
    let bare = Body::diagonal(d.m, Vector3::new(d.dc - d.l, 0.0, 0.0), ic, ic, ic);
    let payload = Body::diagonal(d.m_p, Vector3::zeros(), d.i_p, d.i_p, d.i_p);
    let links = [Link {
        dh: DhRow::revolute(0.0, d.l, 0.0, -FRAC_PI_2),
        body: bare.combine(&payload),
    }];
    Chain::new(links, Vector3::new(0.0, -d.g0, 0.0), Vector3::zeros())
}
