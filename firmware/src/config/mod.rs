//! One description per configuration (mjbots/moteus' single field list): every configurable
//! field of the node and of each robot is one row of a [`described!`] struct: the seed's name
//! (the TOML key), the wire id of `ParamSet`/`ParamGet`, the unit, the range, the default and
//! the doc line. From the rows follow the struct itself and its `Default`, the const
//! [`Described::FIELDS`] table, get/set by id and by name with per-field validation
//! ([`Error`] names the field and the value), the serde form (feature `serde`; keys are the
//! row names, unknown keys refused, missing keys default) and the docs table ([`docs`]).
//!
//! Checks that combine fields (the stability bound k T_c < 2 of seed (24), a model's
//! constructor) stay in the owner's `validate`; a row only bounds its own value.
//!
//! Adding a parameter is one row (plus the code that uses its value); the wire id must be
//! unused in the node's and the robot's sections ([`ROBOTS`], checked by a test).
use core::fmt;

pub mod docs;

use crate::control::hybrid::HybridConfig;
use crate::model::link::{LinkParams, Payload};
use crate::model::rp::RpParams;
use crate::model::rrp::RrpParams;
use crate::node::link::LinkControl;
use crate::node::rrp::{RrpControl, RrpPoseRows};
use crate::node::select::Selection;
use crate::node::NodeConfig;
use crate::protocol::ParamResult;

/// What kind of value a field holds (all travel as `f32` on the wire, SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A real number in the field's range.
    Real,
    /// A whole number in the field's range.
    Integer,
    /// One of the named choices, sent as its index (the code).
    Choice(&'static [&'static str]),
}

/// One row of a description.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// The seed's symbol, also the TOML key and the name of `set_named` (`T_c`, `I1`, `L`).
    pub name: &'static str,
    /// Wire id of `ParamSet`/`ParamGet`/`ParamAck`.
    pub id: u16,
    /// SI unit ("" for pure numbers and choices). Host only: not on the MCU
    /// (`target_os = "none"`), where nothing reads it (issue 15's flash budget).
    #[cfg(not(target_os = "none"))]
    pub unit: &'static str,
    /// Lower bound (the first code for a choice).
    pub min: f32,
    /// Whether `min` itself is refused (the range is `(min, max]`).
    pub min_open: bool,
    /// Upper bound, included (the last code for a choice).
    pub max: f32,
    /// The default, in its wire form.
    pub default: f32,
    /// Real, integer or choice.
    pub kind: Kind,
    /// The field's doc comment, line by line (the user documentation). Host only, as `unit`.
    #[cfg(not(target_os = "none"))]
    pub doc: &'static [&'static str],
}

impl Field {
    /// Accepts `value` when it is finite, inside the range, and whole for an integer or a
    /// choice; otherwise [`Error::OutOfRange`] naming this field and the value. Out of line:
    /// one copy for every row's set (issue 15's flash budget; no control step sets a row).
    #[inline(never)]
    pub fn check(&'static self, value: f32) -> Result<f32, Error> {
        let above_min = if self.min_open {
            value > self.min
        } else {
            value >= self.min
        };
        let whole = match self.kind {
            Kind::Real => true,
            Kind::Integer | Kind::Choice(_) => value == libm::truncf(value),
        };
        if value.is_finite() && above_min && value <= self.max && whole {
            Ok(value)
        } else {
            Err(Error::OutOfRange { field: self, value })
        }
    }

    /// The choice called `name`, as its wire code (`None` for other kinds or names).
    pub fn choice_code(&self, name: &str) -> Option<f32> {
        let Kind::Choice(names) = self.kind else {
            return None;
        };
        #[allow(clippy::cast_precision_loss)] // a handful of choices
        names.iter().position(|n| *n == name).map(|i| i as f32)
    }

    /// The doc comment as one line (the lines joined by spaces).
    #[cfg(not(target_os = "none"))]
    pub fn doc_line(&self) -> DocLine {
        DocLine(self.doc)
    }
}

/// A field's doc comment shown on one line ([`Field::doc_line`]).
#[derive(Debug, Clone, Copy)]
pub struct DocLine(&'static [&'static str]);

impl fmt::Display for DocLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut sep = "";
        for line in self.0 {
            write!(f, "{sep}{}", line.trim())?;
            sep = " ";
        }
        Ok(())
    }
}

/// Why a get or set was refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Error {
    /// No field has this wire id.
    UnknownId(u16),
    /// No field has this name.
    UnknownName,
    /// The value is not finite, outside the field's range, or not whole where it must be.
    OutOfRange {
        /// The field.
        field: &'static Field,
        /// The value seen.
        value: f32,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownId(id) => write!(f, "no parameter has the id {id:#06x}"),
            Self::UnknownName => write!(f, "no parameter has this name"),
            Self::OutOfRange { field, value } => write!(
                f,
                "parameter {} = {value} is out of range: expected {}",
                field.name,
                docs::Range(field)
            ),
        }
    }
}

impl core::error::Error for Error {}

impl From<Error> for ParamResult {
    fn from(e: Error) -> Self {
        match e {
            Error::UnknownId(_) | Error::UnknownName => ParamResult::UnknownParam,
            Error::OutOfRange { .. } => ParamResult::OutOfRange,
        }
    }
}

/// A field's value type and its wire form (`f32`, SI units).
pub trait Value: Copy {
    /// The wire form.
    fn to_wire(self) -> f32;
    /// The value of a wire form that passed [`Field::check`] against its row; `None` where
    /// the type holds no such value (an integer beyond 2^24, a code that names no choice).
    fn from_checked(value: f32) -> Option<Self>;
    /// From the wire form, after [`Field::check`] against `field` (then [`Value::from_checked`];
    /// [`Error::OutOfRange`] with `value` for either refusal).
    fn from_wire(value: f32, field: &'static Field) -> Result<Self, Error> {
        Self::from_checked(field.check(value)?).ok_or(Error::OutOfRange { field, value })
    }
}

impl Value for f32 {
    #[inline]
    fn to_wire(self) -> f32 {
        self
    }

    #[inline]
    fn from_checked(value: f32) -> Option<Self> {
        Some(value)
    }
}

impl Value for u32 {
    #[inline]
    #[allow(clippy::cast_precision_loss)] // described integers are bounded well below 2^24
    fn to_wire(self) -> f32 {
        self as f32
    }

    fn from_checked(v: f32) -> Option<Self> {
        // whole and in [0, 2^24] after the checks: exact
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        (0.0..=16_777_216.0).contains(&v).then_some(v as u32)
    }
}

/// An enum whose variants are a field's choices ([`described_enum!`]): the discriminant is the
/// wire code, the choice name the TOML string.
pub trait Choice: Copy + Sized {
    /// The choice names, in code order.
    const CHOICES: &'static [&'static str];
    /// The wire code.
    fn code(self) -> u8;
    /// The variant of `code`, if any.
    fn from_code(code: u8) -> Option<Self>;
}

/// The wire form of a choice (its code as `f32`); for the [`Value`] impls of [`described_enum!`].
#[inline]
pub fn choice_to_wire<T: Choice>(c: T) -> f32 {
    f32::from(c.code())
}

/// A choice from its checked wire form ([`Value::from_checked`]); for the [`Value`] impls of
/// [`described_enum!`].
pub fn choice_from_checked<T: Choice>(v: f32) -> Option<T> {
    // whole and within the codes after the check
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    if (0.0..=255.0).contains(&v) {
        T::from_code(v as u8)
    } else {
        None
    }
}

/// A configuration described row by row ([`described!`]).
pub trait Described: Sized {
    /// The rows, in declaration order.
    const FIELDS: &'static [Field];

    /// The wire value of field `id`, or `None` if this configuration has no such field.
    fn get(&self, id: u16) -> Option<f32>;

    /// Sets field `id` after checking the value against its row (unchanged on error).
    fn set(&mut self, id: u16, value: f32) -> Result<(), Error>;

    /// The row of `id`.
    fn field(id: u16) -> Option<&'static Field> {
        Self::FIELDS.iter().find(|f| f.id == id)
    }

    /// The row called `name`.
    fn field_named(name: &str) -> Option<&'static Field> {
        Self::FIELDS.iter().find(|f| f.name == name)
    }

    /// The wire value of the field called `name`.
    fn get_named(&self, name: &str) -> Option<f32> {
        Self::field_named(name).and_then(|f| self.get(f.id))
    }

    /// Sets the field called `name` (checked against its row).
    fn set_named(&mut self, name: &str, value: f32) -> Result<(), Error> {
        let f = Self::field_named(name).ok_or(Error::UnknownName)?;
        self.set(f.id, value)
    }

    /// Checks every field against its row (for values that did not come through `set`, e.g.
    /// a struct literal or a deserialized file).
    fn check(&self) -> Result<(), Error> {
        Self::FIELDS.iter().try_for_each(|f| {
            let v = self.get(f.id).ok_or(Error::UnknownId(f.id))?;
            f.check(v).map(|_| ())
        })
    }
}

/// The wire id of the row called `name` in `fields`, at compile time (0 if there is none; a
/// test checks every such lookup of the firmware).
pub const fn id_of(fields: &[Field], name: &str) -> u16 {
    let mut rest = fields;
    while let [f, tail @ ..] = rest {
        if str_eq(f.name.as_bytes(), name.as_bytes()) {
            return f.id;
        }
        rest = tail;
    }
    0
}

const fn str_eq(a: &[u8], b: &[u8]) -> bool {
    let (mut a, mut b) = (a, b);
    loop {
        match (a, b) {
            ([], []) => return true,
            ([x, ra @ ..], [y, rb @ ..]) if *x == *y => {
                a = ra;
                b = rb;
            }
            _ => return false,
        }
    }
}

/// One described configuration under its title (a section of the docs table).
#[derive(Debug, Clone, Copy)]
pub struct Section {
    /// Short name (`node`, `rp.control`, `rp.model`, ...).
    pub name: &'static str,
    /// One-line title for the docs.
    pub title: &'static str,
    /// The rows.
    pub fields: &'static [Field],
}

/// A robot's configuration: the sections one node (or one TOML file) holds for it.
#[derive(Debug, Clone, Copy)]
pub struct RobotDescription {
    /// The robot's CLI name (`rp`, `rrp`, `link`).
    pub name: &'static str,
    /// The sections; the node's own section comes on top of these on a controller node.
    pub sections: &'static [Section],
    /// Which sections a TOML parameter file of this robot holds (by section name).
    pub file: &'static [&'static str],
}

impl Section {
    const fn new(name: &'static str, title: &'static str, fields: &'static [Field]) -> Self {
        Self {
            name,
            title,
            fields,
        }
    }
}

/// The node's own settings.
pub const NODE: Section = Section::new("node", "Controller node (every robot)", NodeConfig::FIELDS);

/// The RP hybrid controller's settings (seed Ex. 3, (19), (23), (24)).
pub const RP_CONTROL: Section = Section::new(
    "rp.control",
    "RP arm: hybrid force/velocity controller (seed Ex. 3, (19)/(23)/(24))",
    HybridConfig::FIELDS,
);

/// The RP arm's model parameters (seed Ex. 3).
pub const RP_MODEL: Section = Section::new(
    "rp.model",
    "RP arm on the guide x + y = L: model (seed Ex. 3)",
    RpParams::FIELDS,
);

/// The run-time robot choice (every robot's node carries it; first section of each robot).
pub const SELECT: Section = Section::new(
    "select",
    "Robot choice (one board image runs every robot)",
    Selection::FIELDS,
);

/// The RRP arm's controllers on the node (seed Ex. 1, (4), (5)).
pub const RRP_CONTROL: Section = Section::new(
    "rrp.control",
    "RRP arm: gravity hold (4) and self-motion (5) on the node (seed Ex. 1)",
    RrpControl::FIELDS,
);

/// The RRP arm's static-pose identification of rho_g and the rho_g in force (seed (4)).
pub const RRP_POSE: Section = Section::new(
    "rrp.pose",
    "RRP arm: rho_g (4) identified on the node from static poses, and the rho_g in force",
    RrpPoseRows::FIELDS,
);

/// The RRP arm's model parameters (seed Ex. 1).
pub const RRP_MODEL: Section = Section::new(
    "rrp.model",
    "RRP arm in the vertical plane: model (seed Ex. 1)",
    RrpParams::FIELDS,
);

/// The payload link's controller, identification and trajectory on the node (seed Ex. 2).
pub const LINK_CONTROL: Section = Section::new(
    "link.control",
    "Single link: payload identification on the node, then compensation (seed Ex. 2)",
    LinkControl::FIELDS,
);

/// The single link's parameters (seed Ex. 2, (2)).
pub const LINK_MODEL: Section = Section::new(
    "link.model",
    "Single link: model (seed Ex. 2, (2))",
    LinkParams::FIELDS,
);

/// The single link's tip payload (seed Ex. 2, (7)).
pub const LINK_PAYLOAD: Section = Section::new(
    "link.payload",
    "Single link: tip payload (seed Ex. 2, (7))",
    Payload::FIELDS,
);

/// One robot: its sections and which of them its parameter file holds.
const fn robot_of(
    name: &'static str,
    sections: &'static [Section],
    file: &'static [&'static str],
) -> RobotDescription {
    RobotDescription {
        name,
        sections,
        file,
    }
}

/// Every robot's description (the node's section, [`NODE`], applies to each on a node).
pub const ROBOTS: &[RobotDescription] = &[
    robot_of("rp", &[SELECT, RP_CONTROL, RP_MODEL], &["rp.model"]),
    robot_of(
        "rrp",
        &[SELECT, RRP_CONTROL, RRP_MODEL, RRP_POSE],
        &["rrp.model"],
    ),
    robot_of(
        "link",
        &[SELECT, LINK_CONTROL, LINK_MODEL, LINK_PAYLOAD],
        &["link.model", "link.payload"],
    ),
];

/// The robot called `name`.
pub fn robot(name: &str) -> Option<&'static RobotDescription> {
    ROBOTS.iter().find(|r| r.name == name)
}

/// Every section once: the node's, the robot choice, then each robot's own (what the docs
/// table and the DBC value table of parameter ids list).
pub fn all_sections() -> impl Iterator<Item = &'static Section> {
    let own = ROBOTS
        .iter()
        .flat_map(|r| r.sections.iter())
        .filter(|s| s.name != SELECT.name);
    [&NODE, &SELECT].into_iter().chain(own)
}

/// Every row with its section (see [`all_sections`]).
pub fn all_fields() -> impl Iterator<Item = (&'static Section, &'static Field)> {
    all_sections().flat_map(|s| s.fields.iter().map(move |f| (s, f)))
}

/// Describes a fieldless enum whose variants are a field's choices: the discriminant is the
/// wire code (defined here once), the string the TOML / docs name. Implements
/// [`Choice`], [`Value`], `Default` (the variant named in `default`) and, with the `serde`
/// feature, serde under the choice names.
///
/// ```
/// firmware::described_enum! {
///     /// Which way.
///     pub enum Way (default Left) {
///         /// To the left.
///         Left = 0 => "left",
///         /// To the right.
///         Right = 1 => "right",
///     }
/// }
/// use firmware::config::Choice;
/// assert_eq!(Way::Right.code(), 1);
/// assert_eq!(Way::from_code(0), Some(Way::Left));
/// assert_eq!(Way::CHOICES, &["left", "right"]);
/// ```
#[macro_export]
macro_rules! described_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident (default $default:ident) {
            $( $(#[doc = $vdoc:literal])* $variant:ident = $code:literal => $choice:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[repr(u8)]
        $vis enum $name {
            $(
                $(#[doc = $vdoc])*
                #[cfg_attr(feature = "serde", serde(rename = $choice))]
                $variant = $code,
            )+
        }

        impl Default for $name {
            fn default() -> Self {
                Self::$default
            }
        }

        impl $crate::config::Choice for $name {
            const CHOICES: &'static [&'static str] = &[$($choice),+];
            #[inline]
            fn code(self) -> u8 {
                self as u8
            }
            fn from_code(code: u8) -> Option<Self> {
                match code {
                    $($code => Some(Self::$variant),)+
                    _ => None,
                }
            }
        }

        impl $crate::config::Value for $name {
            #[inline]
            fn to_wire(self) -> f32 {
                $crate::config::choice_to_wire(self)
            }
            fn from_checked(value: f32) -> Option<Self> {
                $crate::config::choice_from_checked(value)
            }
        }
    };
}

/// Describes a configuration struct row by row; each row is
/// `/// doc` `field: Type = default, KIND(...)` with KIND one of
/// - `real("name", id, "unit", lo < x <= hi)` or `real("name", id, "unit", lo <= x <= hi)`,
/// - `integer("name", id, "unit", lo <= x <= hi)`,
/// - `choice("name", id)` for a [`described_enum!`] type.
///
/// Generates the struct (the doc comments kept), `Default` from the row defaults, and
/// [`Described`] (the `FIELDS` table, get/set by id); with the `serde` feature, serde with the
/// row names as keys (`deny_unknown_fields`, missing keys default).
///
/// ```
/// firmware::described! {
///     /// A pendulum.
///     #[derive(Debug, Clone, Copy, PartialEq)]
///     pub struct Pendulum {
///         /// Length l (m).
///         l: f32 = 0.5, real("l", 0x0100, "m", 0.0 < x <= 10.0),
///         /// Samples per period.
///         n: u32 = 4, integer("n", 0x0101, "", 1 <= x <= 100),
///     }
/// }
/// use firmware::config::{Described, Error};
/// let mut p = Pendulum::default();
/// assert_eq!(p.get(0x0100), Some(0.5));
/// p.set_named("l", 2.0).unwrap();
/// assert_eq!(p.l, 2.0);
/// assert!(matches!(p.set(0x0101, 1.5), Err(Error::OutOfRange { value, .. }) if value == 1.5));
/// assert_eq!(p.set(0x0999, 1.0), Err(Error::UnknownId(0x0999)));
/// ```
#[macro_export]
macro_rules! described {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $field:ident : $ty:ty = $default:expr,
                $kind:ident ( $fname:literal, $id:literal $($spec:tt)* )
            ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[cfg_attr(
            feature = "serde",
            derive(serde::Serialize, serde::Deserialize),
            serde(deny_unknown_fields, default)
        )]
        $vis struct $name {
            $(
                $(#[doc = $doc])*
                #[cfg_attr(feature = "serde", serde(rename = $fname))]
                pub $field: $ty,
            )+
        }

        impl Default for $name {
            /// The defaults of the description's rows.
            fn default() -> Self {
                Self { $($field: $default,)+ }
            }
        }

        impl $crate::config::Described for $name {
            const FIELDS: &'static [$crate::config::Field] = &[
                $($crate::__described_field!(
                    $ty, $default, [$($doc),*], $kind($fname, $id $($spec)*)
                ),)+
            ];

            #[inline]
            fn get(&self, id: u16) -> Option<f32> {
                // (a repeated id is an unreachable-pattern warning, denied in CI)
                match id {
                    $($id => Some($crate::config::Value::to_wire(self.$field)),)+
                    _ => None,
                }
            }

            fn set(&mut self, id: u16, value: f32) -> Result<(), $crate::config::Error> {
                let field = <Self as $crate::config::Described>::field(id)
                    .ok_or($crate::config::Error::UnknownId(id))?;
                // One check for every row (`Value::from_wire` in one place), then the row's
                // conversion and store.
                let checked = field.check(value)?;
                let stored = match id {
                    $($id => <$ty as $crate::config::Value>::from_checked(checked)
                        .map(|v| self.$field = v)
                        .is_some(),)+
                    _ => true,
                };
                if stored {
                    Ok(())
                } else {
                    Err($crate::config::Error::OutOfRange { field, value })
                }
            }
        }
    };
}

/// The `Field` of a row (internal to [`described!`]).
#[doc(hidden)]
#[macro_export]
macro_rules! __described_field {
    ($ty:ty, $default:expr, [$($doc:literal),*],
     real($name:literal, $id:literal, $unit:literal, $lo:literal $op:tt x <= $hi:literal)) => {
        $crate::config::Field {
            name: $name,
            id: $id,
            #[cfg(not(target_os = "none"))]
            unit: $unit,
            min: $lo,
            min_open: $crate::__described_open!($op),
            max: $hi,
            default: $default,
            kind: $crate::config::Kind::Real,
            #[cfg(not(target_os = "none"))]
            doc: &[$($doc),*],
        }
    };
    ($ty:ty, $default:expr, [$($doc:literal),*],
     integer($name:literal, $id:literal, $unit:literal, $lo:literal <= x <= $hi:literal)) => {
        $crate::config::Field {
            name: $name,
            id: $id,
            #[cfg(not(target_os = "none"))]
            unit: $unit,
            min: $lo as f32,
            min_open: false,
            max: $hi as f32,
            default: $default as f32,
            kind: $crate::config::Kind::Integer,
            #[cfg(not(target_os = "none"))]
            doc: &[$($doc),*],
        }
    };
    ($ty:ty, $default:expr, [$($doc:literal),*], choice($name:literal, $id:literal)) => {
        $crate::config::Field {
            name: $name,
            id: $id,
            #[cfg(not(target_os = "none"))]
            unit: "",
            min: 0.0,
            min_open: false,
            max: (<$ty as $crate::config::Choice>::CHOICES.len() - 1) as f32,
            default: $default as u8 as f32,
            kind: $crate::config::Kind::Choice(<$ty as $crate::config::Choice>::CHOICES),
            #[cfg(not(target_os = "none"))]
            doc: &[$($doc),*],
        }
    };
}

/// Whether a lower bound is open (internal to [`described!`]).
#[doc(hidden)]
#[macro_export]
macro_rules! __described_open {
    (<) => {
        true
    };
    (<=) => {
        false
    };
}
