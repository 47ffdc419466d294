//! Types of the machine-readable message table, and the one generic codec that packs and
//! unpacks any row of it (little-endian / Intel bit numbering, as DBC `@1`).
use super::error::{DecodeError, ValueError};
use super::frame::MAX_DLC;
use super::PROTOCOL_VERSION;

/// Most signals in one message (the heartbeat's 11).
pub const MAX_SIGNALS: usize = 11;

/// Physical values of one message's signals, in table order (unused slots 0).
pub type Values = [f32; MAX_SIGNALS];

/// How a signal's bits map to its physical value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Encoding {
    /// Scaled integer: `phys = raw * scale + offset`, `raw` in `[raw_min, raw_max]`
    /// (two's complement when `signed`). The raw bounds are the source of truth; the physical
    /// range is derived from them, so range checks are exact integer comparisons.
    Int {
        /// Two's complement (DBC `-`) or unsigned (DBC `+`).
        signed: bool,
        /// Physical units per raw count (the quantum).
        scale: f32,
        /// Physical value of raw 0.
        offset: f32,
        /// Lowest accepted raw value.
        raw_min: i32,
        /// Highest accepted raw value.
        raw_max: i32,
    },
    /// IEEE-754 binary32 carried bit for bit (32 bits; DBC `SIG_VALTYPE_ 1`), finite and in
    /// `[min, max]`.
    F32 {
        /// Lowest accepted value.
        min: f32,
        /// Highest accepted value.
        max: f32,
    },
}

/// Text only the host reads (the DBC's comments, the docs): `text` on the host, empty on the
/// MCU (`target_os = "none"`), where nothing reads it and it would take flash (issue 15).
pub const fn host_text(text: &'static str) -> &'static str {
    if cfg!(target_os = "none") {
        ""
    } else {
        text
    }
}

/// One signal of a message (a row of the table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalSpec {
    /// Signal name (a C identifier; the DBC and cantools use it).
    pub name: &'static str,
    /// Bit position of the least significant bit (Intel numbering: byte * 8 + bit).
    pub start: u8,
    /// Width in bits (1..=32).
    pub len: u8,
    /// Integer or float encoding, with its range.
    pub encoding: Encoding,
    /// SI unit (fixed, or the joint's: rad or m, rad/s or m/s, N m or N). Host only (the DBC,
    /// the docs): not on the MCU (`target_os = "none"`, issue 15's flash budget).
    #[cfg(not(target_os = "none"))]
    pub unit: Unit,
    /// For enumerated signals, the valid codes and their names (DBC `VAL_`); empty otherwise.
    pub choices: &'static [(u8, &'static str)],
    /// This signal carries the protocol version and must equal [`PROTOCOL_VERSION`].
    pub is_version: bool,
    /// One-line description (DBC comment). Host only, as `unit`.
    #[cfg(not(target_os = "none"))]
    pub comment: &'static str,
}

/// The kind of a joint, which decides the unit of its position, velocity and effort.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Revolute: rad, rad/s, N m.
    Revolute,
    /// Prismatic: m, m/s, N.
    Prismatic,
}

/// A joint quantity whose unit follows the joint's kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointQuantity {
    /// Position q: rad or m.
    Position,
    /// Velocity qdot: rad/s or m/s.
    Velocity,
    /// Effort tau: N m (written `Nm`) or N.
    Effort,
}

impl JointQuantity {
    /// The SI unit for a joint of `kind`.
    pub const fn unit(self, kind: JointKind) -> &'static str {
        match (self, kind) {
            (Self::Position, JointKind::Revolute) => "rad",
            (Self::Position, JointKind::Prismatic) => "m",
            (Self::Velocity, JointKind::Revolute) => "rad/s",
            (Self::Velocity, JointKind::Prismatic) => "m/s",
            (Self::Effort, JointKind::Revolute) => "Nm",
            (Self::Effort, JointKind::Prismatic) => "N",
        }
    }
}

/// Which joint a joint-dependent signal belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JointRef {
    /// The joint whose node id sends the message (a `JointState`).
    Sender,
    /// Joint `i` (0-based) of a controller message (the torque command's `tau_(i+1)`).
    Index(u8),
}

/// The unit of a signal: one SI unit per signal, a joint's following that joint's kind (so a
/// DBC written for a robot names one unit per signal, never `rad|m`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Unit {
    /// A fixed SI unit (`""` for counts, codes and ids).
    Si(&'static str),
    /// The unit of a joint quantity of the referenced joint.
    Joint(JointQuantity, JointRef),
}

impl Unit {
    /// The unit string for joint kinds `kinds` (index = joint), with `sender` the sending
    /// joint of the message instance; `None` for a joint the robot does not have.
    pub fn resolve(self, kinds: &[JointKind], sender: Option<u8>) -> Option<&'static str> {
        match self {
            Self::Si(u) => Some(u),
            Self::Joint(q, r) => {
                let j = match r {
                    JointRef::Sender => sender?,
                    JointRef::Index(i) => i,
                };
                kinds.get(usize::from(j)).map(|&k| q.unit(k))
            }
        }
    }
}

/// The node whose id addresses a message (`id = node_id << 5 | cmd`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// The control node running `firmware::node` (commands to it and its outputs).
    Controller,
    /// A joint device (one node id per joint).
    Joint,
    /// The force/torque sensor at the tip.
    ForceSensor,
}

/// A bus participant, for the DBC's sender and receiver lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Endpoint {
    /// The supervising computer (set-points, gains, mode, parameters; reads telemetry).
    Host,
    /// The control node.
    Controller,
    /// Every joint device.
    Joints,
    /// The force/torque sensor.
    ForceSensor,
}

impl Endpoint {
    /// Whether this is the control node (in const context, where `==` is not available).
    pub const fn is_controller(self) -> bool {
        matches!(self, Self::Controller)
    }
}

/// One message of the set (a row of the table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageSpec {
    /// Message name (a C identifier; joint messages get the joint index appended in the DBC).
    pub name: &'static str,
    /// Command number, 0..=31 (lower 5 bits of the id).
    pub cmd: u8,
    /// Fixed data length, bytes (a CAN FD length: 0..=8 or 12; the DLC code of 12 is 9).
    pub dlc: u8,
    /// Whose node id addresses the frame.
    pub role: Role,
    /// Who sends it.
    pub sender: Endpoint,
    /// Who reads it.
    pub receivers: &'static [Endpoint],
    /// Nominal transmit period in the control schedule, s (0 = on event only).
    pub period_s: f32,
    /// One-line description (DBC comment; empty on the MCU, [`host_text`]).
    pub comment: &'static str,
    /// The signals, in the order of the typed struct's fields.
    pub signals: &'static [SignalSpec],
}

/// A typed message whose wire form is one row of the table.
pub trait Payload: Sized {
    /// Its table row.
    const SPEC: &'static MessageSpec;
    /// Physical values in the row's signal order.
    fn to_values(&self) -> Values;
    /// Builds the message from values already checked against the row.
    fn from_values(v: &Values) -> Result<Self, ValueError>;
}

/// The low `len` bits of a 32-bit word (all of them for `len >= 32`). Signals are at most 32
/// bits wide (see [`SignalSpec::len`]), so the codec works on `u32`/`i32`: on the Cortex-M4
/// every 64-bit operation is two or more instructions.
#[inline(always)]
fn mask(len: u8) -> u32 {
    if len >= 32 {
        u32::MAX
    } else {
        (1u32 << len) - 1
    }
}

impl Encoding {
    /// Physical range `[min, max]` (for an integer, computed from the raw bounds exactly as a
    /// decode computes a value, so a decoded value always lies inside it).
    pub fn range(&self) -> (f32, f32) {
        match *self {
            Self::Int {
                scale,
                offset,
                raw_min,
                raw_max,
                ..
            } => (
                raw_to_phys(raw_min, scale, offset),
                raw_to_phys(raw_max, scale, offset),
            ),
            Self::F32 { min, max } => (min, max),
        }
    }

    /// Scale and offset as written in the DBC (1 and 0 for a float).
    pub fn scale_offset(&self) -> (f32, f32) {
        match *self {
            Self::Int { scale, offset, .. } => (scale, offset),
            Self::F32 { .. } => (1.0, 0.0),
        }
    }
}

// Raw counts here are at most 28 bits wide: up to 2^24 `raw as f32` is exact, above it rounds
// to 24 significant bits, below the f32 resolution of the physical value it scales to. Both
// codecs (generic and fast) convert through this one function, so they agree bit for bit.
#[allow(clippy::cast_precision_loss)]
#[inline(always)]
pub(crate) const fn raw_to_phys(raw: i32, scale: f32, offset: f32) -> f32 {
    raw as f32 * scale + offset
}

impl SignalSpec {
    /// Physical value -> raw bits (right-aligned, masked to `len`). Refuses non-finite and
    /// out-of-range values; rounds to the nearest quantum.
    ///
    /// Always inlined: a caller of the control schedule passes a row of the constant table, so
    /// each signal's checks and scaling fold into a few instructions ([`encode_payload`]).
    #[inline(always)]
    pub fn to_raw(&self, message: &'static str, value: f32) -> Result<u64, ValueError> {
        if !value.is_finite() {
            return Err(ValueError::NonFinite {
                message,
                signal: self.name,
            });
        }
        let (min, max) = self.encoding.range();
        if !(min..=max).contains(&value) {
            return Err(ValueError::OutOfRange {
                message,
                signal: self.name,
                value,
                min,
                max,
            });
        }
        let bits = match self.encoding {
            Encoding::F32 { .. } => value.to_bits(),
            Encoding::Int {
                scale,
                offset,
                raw_min,
                raw_max,
                ..
            } => {
                // In range and finite, so the quotient is finite and within the raw bounds up
                // to f32 rounding; the bounds remove that rounding.
                let raw = round_half_away((value - offset) / scale)
                    .max(raw_min)
                    .min(raw_max);
                // Two's complement, truncated to the field.
                #[allow(clippy::cast_sign_loss)]
                let bits = raw as u32;
                bits & mask(self.len)
            }
        };
        if !self.choices.is_empty() && !self.choices.iter().any(|&(c, _)| u32::from(c) == bits) {
            return Err(ValueError::InvalidChoice {
                message,
                signal: self.name,
                raw: bits,
            });
        }
        Ok(u64::from(bits))
    }

    /// Raw bits (right-aligned) -> physical value, with the version, choice and range checks.
    /// Always inlined, as [`SignalSpec::to_raw`].
    #[inline(always)]
    pub fn from_raw(&self, message: &'static str, bits: u64) -> Result<f32, DecodeError> {
        // At most 32 bits wide: the truncation keeps the whole field.
        #[allow(clippy::cast_possible_truncation)]
        let bits = bits as u32 & mask(self.len);
        let value = match self.encoding {
            Encoding::F32 { min, max } => {
                let v = f32::from_bits(bits);
                if !v.is_finite() {
                    return Err(ValueError::NonFinite {
                        message,
                        signal: self.name,
                    }
                    .into());
                }
                if !(min..=max).contains(&v) {
                    return Err(ValueError::OutOfRange {
                        message,
                        signal: self.name,
                        value: v,
                        min,
                        max,
                    }
                    .into());
                }
                v
            }
            Encoding::Int {
                signed,
                scale,
                offset,
                raw_min,
                raw_max,
            } => {
                // Sign-extend a negative signed field (set every bit above it). An unsigned
                // field of 2^31 or more wraps here; it is refused below, before `raw` is used
                // as a number.
                #[allow(clippy::cast_possible_wrap)]
                let raw: i32 = if signed && self.len > 0 && bits >> (self.len - 1) & 1 == 1 {
                    (bits | !mask(self.len)) as i32
                } else {
                    bits as i32
                };
                if self.is_version {
                    if raw != i32::from(PROTOCOL_VERSION) {
                        return Err(DecodeError::WrongVersion {
                            message,
                            expected: PROTOCOL_VERSION,
                            seen: u8::try_from(raw).unwrap_or(u8::MAX),
                        });
                    }
                } else if !self.choices.is_empty()
                    && !self.choices.iter().any(|&(c, _)| i32::from(c) == raw)
                {
                    return Err(ValueError::InvalidChoice {
                        message,
                        signal: self.name,
                        raw: if signed {
                            u32::try_from(raw).unwrap_or(u32::MAX)
                        } else {
                            bits
                        },
                    }
                    .into());
                }
                // An unsigned field of 2^31 or more (32 bits wide) is above any i32 bound.
                let wrapped = !signed && bits > i32::MAX.unsigned_abs();
                if wrapped || raw < raw_min || raw > raw_max {
                    let (min, max) = self.encoding.range();
                    #[allow(clippy::cast_precision_loss)]
                    let counts = if signed { raw as f32 } else { bits as f32 };
                    return Err(ValueError::OutOfRange {
                        message,
                        signal: self.name,
                        value: counts * scale + offset,
                        min,
                        max,
                    }
                    .into());
                }
                raw_to_phys(raw, scale, offset)
            }
        };
        Ok(value)
    }
}

/// `x` rounded to the nearest integer, halves away from zero (as C `roundf`), for a finite
/// |x| < 2^31 (larger magnitudes saturate, as the `as` cast does; NaN gives 0). Without libm,
/// in three instructions on the Cortex-M4F (`vadd`, `vcvt`; the sign copy folds or is one bit
/// operation): `trunc(x + copysign(0.5 - 2^-25, x))`. Adding the largest `f32` below one half
/// carries into the next integer exactly when the fraction is at least 0.5: a fraction just
/// below a half (at most `0.5 - ulp(x)`) stays below the next integer after rounding, an
/// exact half reaches it (for |x| < 1 by the tie to even of `1 - 2^-25`), and from 2^23 on
/// `x` is an integer that the addition leaves alone. The tests compare it with the
/// `x - trunc(x)` formulation and with `libm::roundf`.
#[inline(always)]
pub(crate) const fn round_half_away(x: f32) -> i32 {
    /// 0.5 - 2^-25, the largest `f32` below one half.
    const JUST_BELOW_HALF: f32 = 0.499_999_97;
    #[allow(clippy::cast_possible_truncation)] // saturating by definition of `as`
    let r = (x + JUST_BELOW_HALF.copysign(x)) as i32;
    r
}

/// The packing loop of the codec (one text for [`encode_payload`] and [`encode_values`]):
/// `$values` (the row's values) of row `$spec` into the payload bytes `$data`, `?` on the
/// first refused value. A macro, not a function: [`encode_payload`] without `compact-codec` is
/// then the same code as before that feature existed (a helper function, even always inlined,
/// reshaped the emulated-M4 node tick by about one instruction).
macro_rules! pack {
    ($spec:ident, $values:ident, $data:ident) => {
        let mut word = 0u128;
        for (sig, &v) in $spec.signals.iter().zip($values.iter()) {
            let bits = sig.to_raw($spec.name, v)?;
            word |= u128::from(bits)
                .checked_shl(u32::from(sig.start))
                .unwrap_or(0);
        }
        let mut $data = [0u8; MAX_DLC];
        for (d, b) in $data.iter_mut().zip(word.to_le_bytes()) {
            *d = b;
        }
    };
}

/// The unpacking loop of the codec (one text for [`decode_payload`] and [`decode_values`], as
/// `pack`): the length check, then `$values` of row `$spec` from `$data`.
macro_rules! unpack {
    ($spec:ident, $data:ident, $values:ident) => {
        if $data.len() != usize::from($spec.dlc) {
            return Err(DecodeError::WrongLength {
                message: $spec.name,
                expected: $spec.dlc,
                seen: $data.len(),
            });
        }
        let mut buf = [0u8; 16];
        buf.get_mut(..$data.len())
            .ok_or(DecodeError::WrongLength {
                message: $spec.name,
                expected: $spec.dlc,
                seen: $data.len(),
            })?
            .copy_from_slice($data);
        let word = u128::from_le_bytes(buf);
        let mut $values: Values = [0.0; MAX_SIGNALS];
        for (sig, slot) in $spec.signals.iter().zip($values.iter_mut()) {
            // at most 32 bits wide (`mask`): the truncation keeps the field and what lies above
            #[allow(clippy::cast_possible_truncation)]
            let bits = word.checked_shr(u32::from(sig.start)).unwrap_or(0) as u64;
            *slot = sig.from_raw($spec.name, bits)?;
        }
    };
}

/// Packs a typed message into `(data, dlc)` using its table row (the payload as one
/// little-endian 128-bit word, so a signal may sit anywhere in the 12 bytes), its checks and
/// scaling folded from the constant row at each use; with the feature `compact-codec` (the
/// board image, firmware/board-g4, for issue 15's flash budget) every row through the one
/// table-walking [`encode_values`] instead: the same text (the macro `pack`), so the same bits
/// and errors. The per-tick rows have their own codec either way ([`super::fast`]: `JointState`
/// decode, `TorqueCommand`, `Telemetry`, `Heartbeat` and `RrpProgress` encode), and the board's
/// tick is well inside its period (~1k instructions at 1 kHz on 170 MHz), so the shared codec
/// of the other rows costs it nothing that matters.
#[inline(always)]
pub fn encode_payload<P: Payload>(p: &P) -> Result<([u8; MAX_DLC], u8), ValueError> {
    #[cfg(feature = "compact-codec")]
    {
        encode_values(P::SPEC, &p.to_values())
    }
    #[cfg(not(feature = "compact-codec"))]
    {
        let spec = P::SPEC;
        let values = p.to_values();
        pack!(spec, values, data);
        Ok((data, spec.dlc))
    }
}

/// [`encode_payload`] of the values `values` of row `spec`, not unrolled (one copy for every
/// row it serves).
#[inline(never)]
pub fn encode_values(
    spec: &'static MessageSpec,
    values: &Values,
) -> Result<([u8; MAX_DLC], u8), ValueError> {
    pack!(spec, values, data);
    Ok((data, spec.dlc))
}

/// Unpacks a typed message from a frame's data using its table row (length checked first);
/// with `compact-codec` through the one [`decode_values`] (as [`encode_payload`]).
#[inline(always)]
pub fn decode_payload<P: Payload>(data: &[u8]) -> Result<P, DecodeError> {
    #[cfg(feature = "compact-codec")]
    {
        Ok(P::from_values(&decode_values(P::SPEC, data)?)?)
    }
    #[cfg(not(feature = "compact-codec"))]
    {
        let spec = P::SPEC;
        unpack!(spec, data, values);
        Ok(P::from_values(&values)?)
    }
}

/// The values of row `spec` in `data` ([`decode_payload`] before the typed message), not
/// unrolled (one copy for every row it serves).
#[inline(never)]
pub fn decode_values(spec: &'static MessageSpec, data: &[u8]) -> Result<Values, DecodeError> {
    unpack!(spec, data, values);
    Ok(values)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::round_half_away;

    /// The earlier formulation of [`round_half_away`]: `t = trunc(x)`, then `x - t` (exact for
    /// |x| < 2^24) compared with +-0.5, saturating. The reference of the sweeps below.
    fn round_half_away_by_fraction(x: f32) -> i32 {
        let t = x as i32;
        let frac = x - t as f32;
        if frac >= 0.5 {
            t.saturating_add(1)
        } else if frac <= -0.5 {
            t.saturating_sub(1)
        } else {
            t
        }
    }

    /// Every 97th bit pattern of all 2^32 (every exponent, both signs, NaN and infinities),
    /// every pattern of |x| < 2^16 within 4 ulp of a half or an integer, and the extremes:
    /// [`round_half_away`] equals the fraction formulation.
    #[test]
    fn round_half_away_equals_the_fraction_formulation() {
        let check = |bits: u32| {
            let x = f32::from_bits(bits);
            assert_eq!(
                round_half_away(x),
                round_half_away_by_fraction(x),
                "x = {x:e} ({bits:#010x})"
            );
        };
        for bits in (0..=u32::MAX).step_by(97) {
            check(bits);
        }
        for k in -(1_i32 << 17)..=(1 << 17) {
            let x = k as f32 * 0.5;
            for d in 0..=4 {
                check(x.to_bits().wrapping_add(d));
                check(x.to_bits().wrapping_sub(d));
            }
        }
        for x in [
            f32::MAX,
            f32::MIN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            check(x.to_bits());
        }
        for bits in [
            0x4f00_0000,
            0xcf00_0000,
            0x4eff_ffff,
            0xceff_ffff,
            0,
            0x8000_0000,
        ] {
            check(bits);
        }
    }

    /// All 2^32 bit patterns (a minute in release: `cargo test -p firmware --release --
    /// --ignored round_half_away_exhaustive`).
    #[test]
    #[ignore = "exhaustive over all 2^32 f32 bit patterns; run by hand"]
    fn round_half_away_exhaustive() {
        for bits in 0..=u32::MAX {
            let x = f32::from_bits(bits);
            assert_eq!(
                round_half_away(x),
                round_half_away_by_fraction(x),
                "{bits:#010x}"
            );
        }
    }

    /// The codec works on 32-bit words (`mask`): every signal of the table is 1..=32 bits wide
    /// and lies inside its message's payload.
    #[test]
    fn every_signal_fits_a_32_bit_word() {
        for m in crate::table::MESSAGES {
            for s in m.signals {
                assert!(
                    (1..=32).contains(&s.len),
                    "{}.{}: {} bits",
                    m.name,
                    s.name,
                    s.len
                );
                assert!(
                    u32::from(s.start) + u32::from(s.len) <= 8 * u32::from(m.dlc),
                    "{}.{}",
                    m.name,
                    s.name
                );
            }
        }
    }

    /// The libm-free rounding equals C `roundf` (halves away from zero) wherever the codec uses
    /// it: every quarter and its neighbours up to 2^24, and a sweep of arbitrary floats.
    #[test]
    fn round_half_away_is_roundf() {
        let mut xs = std::vec::Vec::new();
        for k in -40_000_i32..=40_000 {
            let x = k as f32 * 0.25;
            xs.extend([
                x,
                f32::from_bits(x.to_bits() + 1),
                f32::from_bits(x.to_bits().wrapping_sub(1)),
            ]);
        }
        let mut state = 0x1234_5678_u32;
        for _ in 0..200_000 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let x = f32::from_bits(state);
            if x.is_finite() && x.abs() < 8.4e6 {
                xs.push(x);
            }
        }
        xs.extend([
            0.499_999_97,
            -0.499_999_97,
            8_388_607.5,
            -8_388_607.5,
            16_777_215.0,
        ]);
        for x in xs {
            assert_eq!(round_half_away(x), libm::roundf(x) as i32, "x = {x:e}");
        }
    }
}
