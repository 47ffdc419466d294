//! The hot path of the per-tick frames: `JointState` decode and `TorqueCommand` encode
//! without the [`Message`](super::Message) sum type, the 128-bit payload word or the error
//! payloads of the generic codec ([`super::spec`]).
//!
//! Not a second layout: every bit position, width, scale, offset and raw bound below is read
//! from the table rows ([`table::JOINT_STATE`], [`table::TORQUE_COMMAND`]) in const context by
//! [`Layout::of`], and the field order is the rows' signal order through
//! [`Payload::to_values`] / [`Payload::from_values`], as in the generic codec. A row that the
//! fast path cannot handle (a float or enumerated signal, a version byte, a field that fits no
//! 32-bit window of the payload) stops the build (the `const` assertions below).
//!
//! Equivalence with the generic codec, value for value and error for error, is what the tests
//! of this module check; [`super::Topology::decode_joint_state`] and
//! [`super::Topology::encode_torque`] are the entry points.
use super::frame::MAX_DLC;
use super::messages::{Heartbeat, JointState, RrpProgress, Telemetry, TorqueCommand};
use super::spec::{raw_to_phys, round_half_away, Encoding, MessageSpec, Payload, Role};
use super::spec::{SignalSpec, MAX_SIGNALS};
#[cfg(doc)]
use super::table;

/// One integer signal of a row, as the fast path reads and writes it (derived in const context
/// from a [`SignalSpec`] by [`Field::of`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// Bit position of the LSB in the payload (Intel numbering, as [`SignalSpec::start`]).
    pub start: u32,
    /// Width in bits.
    pub len: u32,
    /// Byte offset of the little-endian 32-bit window of the payload that holds the field
    /// (`min(start / 8, dlc - 4)`, so the window never reads past the DLC).
    pub window: usize,
    /// Bit position of the field's LSB inside that window.
    pub shift: u32,
    /// Two's complement.
    pub signed: bool,
    /// Physical units per raw count.
    pub scale: f32,
    /// Physical value of raw 0.
    pub offset: f32,
    /// Lowest accepted raw value.
    pub raw_min: i32,
    /// Highest accepted raw value.
    pub raw_max: i32,
    /// Lowest accepted physical value (`raw_min * scale + offset`, as [`Encoding::range`]).
    pub min: f32,
    /// Highest accepted physical value.
    pub max: f32,
    /// The range is symmetric about 0 (`min == -max`, offset 0): `|v| <= max` is the check.
    pub symmetric: bool,
    /// Rounding an in-range value never leaves `[raw_min, raw_max]`, so the clamp of
    /// [`SignalSpec::to_raw`] changes nothing and the fast encode leaves it out.
    pub clamp_free: bool,
    /// The fast path can handle this signal (integer, no choices, not the version byte,
    /// 1..=32 bits inside one 32-bit window of a payload of at least 4 bytes).
    pub usable: bool,
}

/// The payload as little-endian 32-bit words (the largest frame's, [`MAX_DLC`] bytes).
pub type Words = [u32; MAX_DLC / 4];

/// The bytes of payload words.
#[inline(always)]
fn bytes(words: &Words) -> [u8; MAX_DLC] {
    let [w0, w1, w2] = *words;
    let [a, b, c, d] = w0.to_le_bytes();
    let [e, f, g, h] = w1.to_le_bytes();
    let [i, j, k, l] = w2.to_le_bytes();
    [a, b, c, d, e, f, g, h, i, j, k, l]
}

/// The empty descriptor (what [`Field::of`] returns for a signal it cannot handle).
const UNUSABLE: Field = Field {
    start: 0,
    len: 0,
    window: 0,
    shift: 0,
    signed: false,
    scale: 1.0,
    offset: 0.0,
    raw_min: 0,
    raw_max: 0,
    min: 0.0,
    max: 0.0,
    symmetric: false,
    clamp_free: false,
    usable: false,
};

impl Field {
    /// The descriptor of `sig` in a payload of `dlc` bytes ([`Field::usable`] false if the
    /// fast path cannot handle it).
    pub const fn of(sig: &SignalSpec, dlc: u8) -> Field {
        let Encoding::Int {
            signed,
            scale,
            offset,
            raw_min,
            raw_max,
        } = sig.encoding
        else {
            return UNUSABLE;
        };
        let start = sig.start as u32;
        let len = sig.len as u32;
        if !sig.choices.is_empty() || sig.is_version || dlc < 4 || len == 0 || len > 32 {
            return UNUSABLE;
        }
        let last = dlc as usize - 4;
        let byte = (start / 8) as usize;
        let window = if byte < last { byte } else { last };
        let shift = start - 8 * window as u32;
        if shift + len > 32 || start + len > 8 * dlc as u32 {
            return UNUSABLE;
        }
        let min = raw_to_phys(raw_min, scale, offset);
        let max = raw_to_phys(raw_max, scale, offset);
        // The quotient is monotonic in the value and rounding is monotonic, so the bounds'
        // own raw codes bound every in-range value's.
        let lo = round_half_away((min - offset) / scale);
        let hi = round_half_away((max - offset) / scale);
        Field {
            start,
            len,
            window,
            shift,
            signed,
            scale,
            offset,
            raw_min,
            raw_max,
            min,
            max,
            symmetric: offset == 0.0 && min == -max && scale > 0.0,
            clamp_free: scale > 0.0 && lo >= raw_min && hi <= raw_max,
            usable: min.is_finite() && max.is_finite() && scale.is_finite() && scale != 0.0,
        }
    }

    /// The 32-bit window of `data` that holds this field (0 if `data` is too short: callers
    /// check the DLC first, so that never happens and the check folds away).
    #[inline(always)]
    fn load(&self, data: &[u8]) -> u32 {
        data.get(self.window..self.window + 4)
            .and_then(|w| <[u8; 4]>::try_from(w).ok())
            .map_or(0, u32::from_le_bytes)
    }

    /// The field's raw value in a payload of the row's DLC (sign-extended if signed), or
    /// `None` where [`SignalSpec::from_raw`] refuses it (outside `[raw_min, raw_max]`).
    #[inline(always)]
    fn raw(&self, data: &[u8]) -> Option<i32> {
        // Left-align the field, then shift back down: a sign extension for a signed field
        // (one `sbfx`/`ubfx` on the M4).
        let up = self.load(data) << (32 - self.shift - self.len);
        let down = 32 - self.len;
        #[allow(clippy::cast_possible_wrap)]
        let raw = if self.signed {
            (up as i32) >> down
        } else {
            (up >> down) as i32
        };
        // As `from_raw`: an unsigned field of 2^31 or more is above any i32 bound.
        let wrapped = !self.signed && (up >> down) > i32::MAX.unsigned_abs();
        if wrapped || raw < self.raw_min || raw > self.raw_max {
            return None;
        }
        Some(raw)
    }

    /// The physical value of an accepted raw value: `raw * scale + offset`, as
    /// [`SignalSpec::from_raw`]. With offset 0 and a positive scale the addition is left out:
    /// the product of an integer and a positive scale is never -0, so adding +-0 changes no bit.
    #[inline(always)]
    fn value(&self, raw: i32) -> f32 {
        if self.offset == 0.0 && self.scale > 0.0 {
            raw_to_phys(raw, self.scale, -0.0)
        } else {
            raw_to_phys(raw, self.scale, self.offset)
        }
    }

    /// `value` if it lies in the field's range, else the nearer bound (0 for NaN), and whether
    /// it was changed (the saturation flag of [`Telemetry::saturating`]).
    #[inline(always)]
    pub fn saturate(&self, value: f32) -> (f32, bool) {
        if value >= self.min && value <= self.max {
            (value, false)
        } else if value > self.max {
            (self.max, true)
        } else if value < self.min {
            (self.min, true)
        } else {
            (0.0, true)
        }
    }

    /// [`Field::encode`] of a value known to lie in the range (no check).
    #[inline(always)]
    fn encode_in_range(&self, value: f32) -> u32 {
        let mut raw = round_half_away((value - self.offset) / self.scale);
        if !self.clamp_free {
            raw = raw.max(self.raw_min).min(self.raw_max);
        }
        #[allow(clippy::cast_sign_loss)]
        self.masked(raw as u32)
    }

    /// Encodes a physical value to the field's right-aligned raw bits, or `None` where
    /// [`SignalSpec::to_raw`] refuses it (non-finite or out of range). The rounding is
    /// [`round_half_away`] of `(value - offset) / scale`, as in the generic codec.
    #[inline(always)]
    fn encode(&self, value: f32) -> Option<u32> {
        // `min`/`max` are finite, so NaN and infinities fail these comparisons.
        let in_range = if self.symmetric {
            value.abs() <= self.max
        } else {
            value >= self.min && value <= self.max
        };
        if !in_range {
            return None;
        }
        let mut raw = round_half_away((value - self.offset) / self.scale);
        if !self.clamp_free {
            raw = raw.max(self.raw_min).min(self.raw_max);
        }
        #[allow(clippy::cast_sign_loss)]
        Some(self.masked(raw as u32))
    }

    /// Encodes an integer count whose physical value is the raw value (a [`Field::is_count`]
    /// field): as [`Field::encode`] of `f32::from(n)`, without the float round trip.
    #[inline(always)]
    fn encode_count(&self, n: u8) -> Option<u32> {
        let raw = i32::from(n);
        if raw < self.raw_min || raw > self.raw_max {
            return None;
        }
        Some(self.masked(u32::from(n)))
    }

    /// The low `len` bits of `bits`.
    #[inline(always)]
    fn masked(&self, bits: u32) -> u32 {
        if self.len >= 32 {
            bits
        } else {
            bits & ((1u32 << self.len) - 1)
        }
    }

    /// ORs right-aligned `bits` into the little-endian payload words (`words[k]`: bytes
    /// `4k..4k + 4`); a field that crosses a word boundary goes into two. All positions are
    /// constants of the table, so this folds to one or two shift-or pairs.
    #[inline(always)]
    fn place(&self, bits: u32, words: &mut Words) {
        let k = (self.start / 32) as usize;
        let shift = self.start % 32;
        if let Some(w) = words.get_mut(k) {
            *w |= bits << shift;
        }
        if shift + self.len > 32 {
            if let Some(w) = words.get_mut(k + 1) {
                *w |= bits >> (32 - shift);
            }
        }
    }

    /// A plain count: unsigned, scale 1, offset 0, raw values within `0..=255`, so its
    /// physical value is its raw value exactly, in both directions.
    pub const fn is_count(&self) -> bool {
        !self.signed
            && self.scale == 1.0
            && self.offset == 0.0
            && self.raw_min >= 0
            && self.raw_max <= 255
    }
}

/// The fast-path layout of one table row: command, DLC and one [`Field`] per signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout<const N: usize> {
    /// Command number of the row.
    pub cmd: u8,
    /// Data length of the row.
    pub dlc: u8,
    /// The signals, in row order.
    pub fields: [Field; N],
    /// The row has exactly `N` signals and every one is [`Field::usable`].
    pub usable: bool,
}

impl<const N: usize> Layout<N> {
    /// The layout of `spec` (const: the per-field constants are computed at build time).
    pub const fn of(spec: &MessageSpec) -> Self {
        Self::build(spec, false)
    }

    /// The layout of `spec` with every signal an integer field of its raw code: the version
    /// byte and the choices' codes read as counts (their encodings without the version flag
    /// and the value tables); `usable` only if each is unsigned of scale 1 and offset 0
    /// ([`Field::is_code`]).
    pub const fn of_codes(spec: &MessageSpec) -> Self {
        Self::build(spec, true)
    }

    const fn build(spec: &MessageSpec, codes: bool) -> Self {
        let mut fields = [UNUSABLE; N];
        let mut usable = spec.signals.len() == N && N <= MAX_SIGNALS;
        let mut slots: &mut [Field] = &mut fields;
        let mut signals = spec.signals;
        while let (Some((slot, more_slots)), Some((sig, more_signals))) =
            (slots.split_first_mut(), signals.split_first())
        {
            let code = SignalSpec {
                choices: &[],
                is_version: false,
                ..*sig
            };
            *slot = Field::of(if codes { &code } else { sig }, spec.dlc);
            usable = usable && slot.usable && (!codes || slot.is_code());
            slots = more_slots;
            signals = more_signals;
        }
        Self {
            cmd: spec.cmd,
            dlc: spec.dlc,
            fields,
            usable,
        }
    }
}

/// The `JointState` row ([`table::JOINT_STATE`], through [`JointState::SPEC`](Payload::SPEC)),
/// as [`super::Topology::decode_joint_state`] reads it.
pub const JOINT_STATE: Layout<3> = Layout::of(<JointState as Payload>::SPEC);
/// The `TorqueCommand` row ([`table::TORQUE_COMMAND`]), as [`super::Topology::encode_torque`]
/// writes it.
pub const TORQUE_COMMAND: Layout<4> = Layout::of(<TorqueCommand as Payload>::SPEC);
/// The `Telemetry` row ([`table::TELEMETRY`]), as [`super::Topology::encode_telemetry`] writes
/// it.
pub const TELEMETRY: Layout<5> = Layout::of(<Telemetry as Payload>::SPEC);

// The addressing the entry points assume: a joint state under a joint's id, a torque command
// under the controller's.
const _: () = assert!(matches!(<JointState as Payload>::SPEC.role, Role::Joint));
const _: () = assert!(matches!(
    <TorqueCommand as Payload>::SPEC.role,
    Role::Controller
));

const _: () = assert!(
    JOINT_STATE.usable,
    "JointState row: a signal the fast decode cannot handle"
);
const _: () = assert!(
    TORQUE_COMMAND.usable,
    "TorqueCommand row: a signal the fast encode cannot handle"
);
const _: () = assert!(
    TELEMETRY.usable,
    "Telemetry row: a signal the fast encode cannot handle"
);
const _: () = assert!(matches!(
    <Telemetry as Payload>::SPEC.role,
    Role::Controller
));

/// `a == b`, in const context.
const fn same_name(a: &str, b: &str) -> bool {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.split_first(), b.split_first()) {
            (Some((x, more_a)), Some((y, more_b))) => {
                if *x != *y {
                    return false;
                }
                a = more_a;
                b = more_b;
            }
            (None, None) => return true,
            _ => return false,
        }
    }
}

/// The row's signals are named `names`, in that order.
const fn named(spec: &MessageSpec, names: &[&str]) -> bool {
    let (mut signals, mut names) = (spec.signals, names);
    loop {
        match (signals.split_first(), names.split_first()) {
            (Some((sig, more_signals)), Some((name, more_names))) => {
                if !same_name(sig.name, name) {
                    return false;
                }
                signals = more_signals;
                names = more_names;
            }
            (None, None) => return true,
            _ => return false,
        }
    }
}

// The struct fields below are matched to the row's signals by name: reordering or renaming a
// signal of either row stops the build here instead of silently swapping fields.
const _: () = assert!(
    named(<JointState as Payload>::SPEC, &["q", "qdot", "seq"]),
    "JointState row: the fast decode maps q, qdot, seq"
);
const _: () = assert!(
    named(
        <TorqueCommand as Payload>::SPEC,
        &["tau_1", "tau_2", "tau_3", "seq"]
    ),
    "TorqueCommand row: the fast encode maps tau_1..3, seq"
);
const _: () = assert!(
    named(
        <Telemetry as Payload>::SPEC,
        &["u", "e_u", "lambda", "e_lambda", "saturated"]
    ),
    "Telemetry row: the fast encode maps u, e_u, lambda, e_lambda, saturated"
);
const _: () = assert!(
    JOINT_STATE.fields[2].is_count()
        && TORQUE_COMMAND.fields[3].is_count()
        && TELEMETRY.fields[4].is_count()
);

/// Decodes a `JointState` payload: `Some` exactly where [`super::spec::decode_payload`] gives
/// `Ok`, with the same values (`raw * scale` per [`JOINT_STATE`] field; the sequence count is
/// its raw value).
#[inline(always)]
pub fn decode_joint_state(data: &[u8]) -> Option<JointState> {
    const DLC: usize = JOINT_STATE.dlc as usize;
    let [q, qdot, seq] = &JOINT_STATE.fields;
    let data: &[u8; DLC] = data.try_into().ok()?;
    let (q_raw, qdot_raw, seq_raw) = (q.raw(data)?, qdot.raw(data)?, seq.raw(data)?);
    Some(JointState {
        q: q.value(q_raw),
        qdot: qdot.value(qdot_raw),
        // A count field: 0..=255, so the conversion never fails.
        seq: u8::try_from(seq_raw).unwrap_or(u8::MAX),
    })
}

impl<const N: usize> Layout<N> {
    /// Encodes the physical values `v` (in the row's signal order) of a row of numeric
    /// signals: the [`MAX_DLC`] data bytes (the first `dlc` sent), `Some` exactly where
    /// [`super::spec::encode_payload`] gives `Ok`, with the same bytes.
    #[inline(always)]
    pub fn encode(&self, v: &[f32; N]) -> Option<[u8; MAX_DLC]> {
        let mut words: Words = [0; MAX_DLC / 4];
        for (f, &x) in self.fields.iter().zip(v) {
            f.place(f.encode(x)?, &mut words);
        }
        Some(bytes(&words))
    }
}

/// Encodes a `Telemetry` payload ([`TELEMETRY`]): `Some` exactly where
/// [`super::spec::encode_payload`] gives `Ok`, with the same bytes.
#[inline(always)]
pub fn encode_telemetry(t: &Telemetry) -> Option<[u8; MAX_DLC]> {
    let [u, e_u, lambda, e_lambda, saturated] = &TELEMETRY.fields;
    let mut words: Words = [0; MAX_DLC / 4];
    u.place(u.encode(t.u)?, &mut words);
    e_u.place(e_u.encode(t.e_u)?, &mut words);
    lambda.place(lambda.encode(t.lambda)?, &mut words);
    e_lambda.place(e_lambda.encode(t.e_lambda)?, &mut words);
    saturated.place(saturated.encode_count(t.saturated)?, &mut words);
    Some(bytes(&words))
}

/// Encodes the telemetry of `[u, e_u, lambda, e_lambda]` saturated to the wire
/// ([`Telemetry::saturating`]): the bytes [`encode_telemetry`] gives for
/// `Telemetry::saturating(v)`, for every input, without checking again what the saturation
/// put in range.
#[inline(always)]
pub fn encode_telemetry_saturating(v: [f32; 4]) -> [u8; MAX_DLC] {
    let [fu, fe, fl, fel, fs] = &TELEMETRY.fields;
    let [u, e_u, lambda, e_lambda] = v;
    let mut words: Words = [0; MAX_DLC / 4];
    let mut saturated = 0_u32;
    for (bit, (f, x)) in [(fu, u), (fe, e_u), (fl, lambda), (fel, e_lambda)]
        .into_iter()
        .enumerate()
    {
        let (y, clipped) = f.saturate(x);
        saturated |= u32::from(clipped) << bit;
        f.place(f.encode_in_range(y), &mut words);
    }
    fs.place(saturated, &mut words);
    bytes(&words)
}

/// Encodes a `TorqueCommand` payload: the [`MAX_DLC`] data bytes (the first
/// [`TORQUE_COMMAND`]`.dlc` sent), `Some` exactly where [`super::spec::encode_payload`] gives
/// `Ok`, with the same bytes.
#[inline(always)]
pub fn encode_torque_command(cmd: &TorqueCommand) -> Option<[u8; MAX_DLC]> {
    let [t1, t2, t3, seq] = &TORQUE_COMMAND.fields;
    let [v1, v2, v3] = cmd.tau;
    let mut words: Words = [0; MAX_DLC / 4];
    t1.place(t1.encode(v1)?, &mut words);
    t2.place(t2.encode(v2)?, &mut words);
    t3.place(t3.encode(v3)?, &mut words);
    seq.place(seq.encode_count(cmd.seq)?, &mut words);
    Some(bytes(&words))
}

/// Encodes a `TorqueCommand` payload whose values the caller has already put in the wire's
/// range (the node's torque clamp, min(robot limit, wire limit), and a 4-bit seq): the bytes of
/// [`encode_torque_command`] for every such command, without a range check per field (the
/// per-tick torque frame). Precondition: every torque finite with |tau_i| <= its field's
/// maximum; beyond it the frame carries the rounded value's raw bits masked to the field
/// (well-formed, not the value; asserted in debug builds). `seq` is taken mod 16.
#[inline(always)]
pub fn encode_torque_in_range(cmd: &TorqueCommand) -> [u8; MAX_DLC] {
    let [t1, t2, t3, seq] = &TORQUE_COMMAND.fields;
    let [v1, v2, v3] = cmd.tau;
    debug_assert!(
        v1.abs() <= t1.max && v2.abs() <= t2.max && v3.abs() <= t3.max,
        "torque beyond the wire's range"
    );
    let mut words: Words = [0; MAX_DLC / 4];
    t1.place(t1.encode_in_range(v1), &mut words);
    t2.place(t2.encode_in_range(v2), &mut words);
    t3.place(t3.encode_in_range(v3), &mut words);
    seq.place(seq.masked(u32::from(cmd.seq)), &mut words);
    bytes(&words)
}

/// One IEEE-754 binary32 signal of a row on a 32-bit word of the payload (derived in const
/// context from a [`SignalSpec`] by [`Float::of`]): carried bit for bit, finite and in
/// `[min, max]` as [`SignalSpec::to_raw`] accepts it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Float {
    /// Index of the payload word ([`Words`]) that holds it.
    pub word: usize,
    /// Lowest accepted value.
    pub min: f32,
    /// Highest accepted value.
    pub max: f32,
    /// The fast path can handle this signal (F32, finite bounds, on a word boundary).
    pub usable: bool,
}

/// The empty descriptor (what [`Float::of`] returns for a signal it cannot handle).
const UNUSABLE_FLOAT: Float = Float {
    word: 0,
    min: 0.0,
    max: 0.0,
    usable: false,
};

impl Float {
    /// The descriptor of `sig` in a payload of `dlc` bytes ([`Float::usable`] false if the
    /// fast path cannot handle it).
    pub const fn of(sig: &SignalSpec, dlc: u8) -> Float {
        let Encoding::F32 { min, max } = sig.encoding else {
            return UNUSABLE_FLOAT;
        };
        let start = sig.start as u32;
        Float {
            word: (start / 32) as usize,
            min,
            max,
            usable: start.is_multiple_of(32)
                && sig.len == 32
                && start + 32 <= 8 * dlc as u32
                && min.is_finite()
                && max.is_finite(),
        }
    }

    /// The bits of `value` when finite and in range (NaN fails both comparisons; the bounds are
    /// finite), else `None`.
    #[inline(always)]
    fn encode(&self, value: f32) -> Option<u32> {
        (value >= self.min && value <= self.max).then(|| value.to_bits())
    }

    #[inline(always)]
    fn place(&self, bits: u32, words: &mut Words) {
        if let Some(w) = words.get_mut(self.word) {
            *w |= bits;
        }
    }
}

/// The `RrpProgress` row (`table::RRP_PROGRESS`) as its fast encode reads it: U and p_err
/// binary32, dist_q_m a scaled integer, the motion's code as an integer field (the choice's
/// encoding without its value table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrpProgressLayout {
    /// Command number of the row.
    pub cmd: u8,
    /// Payload length.
    pub dlc: u8,
    /// U.
    pub u: Float,
    /// |p - p0|.
    pub p_err: Float,
    /// Distance to q_m.
    pub dist_q_m: Field,
    /// The motion code.
    pub motion: Field,
    /// Every field usable and the row has these four signals.
    pub usable: bool,
}

impl RrpProgressLayout {
    /// The layout of `spec` (the `RrpProgress` row; `usable` false for any other shape).
    pub const fn of(spec: &MessageSpec) -> Self {
        let (u, p_err, dist_q_m, motion, shape) = match spec.signals {
            [u, p, d, m] => {
                let m = SignalSpec { choices: &[], ..*m };
                (
                    Float::of(u, spec.dlc),
                    Float::of(p, spec.dlc),
                    Field::of(d, spec.dlc),
                    Field::of(&m, spec.dlc),
                    true,
                )
            }
            _ => (UNUSABLE_FLOAT, UNUSABLE_FLOAT, UNUSABLE, UNUSABLE, false),
        };
        Self {
            cmd: spec.cmd,
            dlc: spec.dlc,
            usable: shape
                && u.usable
                && p_err.usable
                && dist_q_m.usable
                && motion.usable
                && motion.is_count(),
            u,
            p_err,
            dist_q_m,
            motion,
        }
    }
}

/// The layout of `RrpProgress`, from its table row.
pub const RRP_PROGRESS: RrpProgressLayout = RrpProgressLayout::of(<RrpProgress as Payload>::SPEC);

const _: () = assert!(
    RRP_PROGRESS.usable
        && matches!(<RrpProgress as Payload>::SPEC.role, Role::Controller)
        && named(
            <RrpProgress as Payload>::SPEC,
            &["U", "p_err", "dist_q_m", "motion"]
        ),
    "RrpProgress row: the fast encode maps U, p_err, dist_q_m, motion"
);

/// Encodes an `RrpProgress` payload ([`RRP_PROGRESS`]): `Some` exactly where
/// [`super::spec::encode_payload`] gives `Ok`, with the same bytes (the RRP arm's telemetry
/// frame, every 10th tick of its node).
#[inline(always)]
pub fn encode_rrp_progress(p: &RrpProgress) -> Option<[u8; MAX_DLC]> {
    let l = &RRP_PROGRESS;
    let mut words: Words = [0; MAX_DLC / 4];
    l.u.place(l.u.encode(p.u)?, &mut words);
    l.p_err.place(l.p_err.encode(p.p_err)?, &mut words);
    l.dist_q_m.place(l.dist_q_m.encode(p.dist_q_m)?, &mut words);
    l.motion
        .place(l.motion.encode_count(p.motion.code())?, &mut words);
    Some(bytes(&words))
}

/// The layout of `Heartbeat`, from its table row: every signal an integer field of its raw
/// code ([`Layout::of_codes`]).
pub const HEARTBEAT: Layout<11> = Layout::of_codes(<Heartbeat as Payload>::SPEC);

const _: () = assert!(
    HEARTBEAT.usable
        && matches!(<Heartbeat as Payload>::SPEC.role, Role::Controller)
        && named(
            <Heartbeat as Payload>::SPEC,
            &[
                "version",
                "state",
                "fault",
                "err_length",
                "err_unknown_id",
                "err_version",
                "err_value",
                "seq",
                "arm_token",
                "warnings",
                "ident_state"
            ]
        ),
    "Heartbeat row: the fast encode maps version, state, fault, the four error counts, seq, \
     arm_token, warnings, ident_state"
);

impl Field {
    /// An unsigned field of scale 1 and offset 0 (a count, a code or an id): its physical value
    /// is its raw value.
    pub const fn is_code(&self) -> bool {
        !self.signed && self.scale == 1.0 && self.offset == 0.0 && self.raw_min >= 0
    }

    /// Encodes a raw code `n` of a [`Field::is_code`] field: `None` beyond its raw range (as
    /// [`SignalSpec::to_raw`] refuses `f32::from(n)` there).
    #[inline(always)]
    fn encode_code(&self, n: u16) -> Option<u32> {
        if i32::from(n) < self.raw_min || i32::from(n) > self.raw_max {
            return None;
        }
        Some(self.masked(u32::from(n)))
    }
}

/// Encodes a `Heartbeat` payload ([`HEARTBEAT`]): `Some` exactly where
/// [`super::spec::encode_payload`] gives `Ok`, with the same bytes (the generic encode took
/// ~1100 instructions per heartbeat on the M4's node tick).
#[inline(always)]
pub fn encode_heartbeat(h: &Heartbeat) -> Option<[u8; MAX_DLC]> {
    let [version, state, fault, length, unknown_id, ver, value, seq, token, warnings, ident] =
        &HEARTBEAT.fields;
    let e = &h.errors;
    let mut words: Words = [0; MAX_DLC / 4];
    for (f, n) in [
        (version, u16::from(super::PROTOCOL_VERSION)),
        (state, u16::from(h.state.code())),
        (fault, u16::from(h.fault.code())),
        (length, u16::from(e.length)),
        (unknown_id, u16::from(e.unknown_id)),
        (ver, u16::from(e.version)),
        (value, u16::from(e.value)),
        (seq, u16::from(h.seq)),
        (token, h.arm_token),
        (warnings, u16::from(h.warnings)),
        (ident, u16::from(h.ident_state.code())),
    ] {
        f.place(f.encode_code(n)?, &mut words);
    }
    Some(bytes(&words))
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::format;
    use std::vec;
    use std::vec::Vec;

    use embedded_can::{ExtendedId, Frame, Id, StandardId};
    use proptest::prelude::*;

    use super::{Field, Layout, JOINT_STATE, TORQUE_COMMAND};
    use crate::frame::NodeId;
    use crate::spec::{Encoding, Payload, SignalSpec};
    use crate::table;
    use crate::Telemetry;
    use crate::{CanFrame, JointState, Message, Node, Topology, TorqueCommand};

    /// Node ids 8, 9, 10 of the default topology plus a second topology with other ids, so a
    /// fast path that hard-coded the default ids would fail.
    fn topologies() -> [Topology; 2] {
        let id = |n| NodeId::new(n).unwrap_or(NodeId::masked(0));
        let other = Topology::new(id(5), [id(63), id(0), id(33)], id(8)).unwrap();
        [Topology::DEFAULT, other]
    }

    /// `self.decode` projected onto the fast path's answer.
    fn generic_joint_state(t: &Topology, f: &CanFrame) -> Option<(u8, JointState)> {
        match t.decode(f) {
            Ok((Node::Joint(i), Message::JointState(js))) => Some((i, js)),
            _ => None,
        }
    }

    /// Bit for bit (so -0.0 and 0.0 differ, and equal NaNs would be equal).
    fn bits(x: Option<(u8, JointState)>) -> Option<(u8, u32, u32, u8)> {
        x.map(|(i, js)| (i, js.q.to_bits(), js.qdot.to_bits(), js.seq))
    }

    fn assert_decode_agrees(t: &Topology, f: &CanFrame) {
        let fast = t.decode_joint_state(f);
        let generic = generic_joint_state(t, f);
        assert_eq!(
            bits(fast),
            bits(generic),
            "frame {f:?}: decode {:?}",
            t.decode(f)
        );
    }

    fn assert_telemetry_agrees(t: &Topology, m: &Telemetry) {
        let fast = t.encode_telemetry::<CanFrame>(m);
        let generic = t.encode::<CanFrame>(Node::Controller, &Message::Telemetry(*m));
        assert_eq!(fast, generic, "{m:?}");
        assert_eq!(format!("{fast:?}"), format!("{generic:?}"), "{m:?}");
    }

    fn assert_encode_agrees(t: &Topology, cmd: &TorqueCommand) {
        let fast = t.encode_torque::<CanFrame>(cmd);
        let generic = t.encode::<CanFrame>(Node::Controller, &Message::Torque(*cmd));
        assert_eq!(fast, generic, "{cmd:?}");
        // `==` on the errors' f32 fields does not tell -0.0 from 0.0: compare the text too.
        assert_eq!(format!("{fast:?}"), format!("{generic:?}"), "{cmd:?}");
        // The in-range encode: the same frame for every command the generic encode takes
        // (with seq mod 16).
        if let Ok(f) = generic {
            let in_range = t.encode_torque_in_range::<CanFrame>(cmd);
            if cmd.seq < 16 {
                assert_eq!(in_range, Ok(f), "in range {cmd:?}");
            }
        }
    }

    /// A frame from its parts: 11- or 29-bit id, data or remote, `dlc` bytes of `data`.
    fn frame(raw_id: u32, extended: bool, remote: bool, dlc: usize, data: [u8; 12]) -> CanFrame {
        let id = if extended {
            Id::Extended(ExtendedId::new(raw_id & 0x1FFF_FFFF).unwrap())
        } else {
            Id::Standard(StandardId::new((raw_id & 0x7FF) as u16).unwrap())
        };
        if remote {
            CanFrame::new_remote(id, dlc.min(8)).unwrap()
        } else {
            CanFrame::new(id, &data[..dlc]).unwrap()
        }
    }

    /// A joint-state payload from raw codes (two's complement truncated to the fields).
    fn joint_payload(q: i32, qdot: i32, seq: u32) -> [u8; 12] {
        let word = (q as u32 as u128 & 0xFFF_FFFF)
            | (qdot as u32 as u128 & 0xFF_FFFF) << 28
            | (u128::from(seq) & 0xF) << 52;
        let mut d = [0; 12];
        d.copy_from_slice(&word.to_le_bytes()[..12]);
        d
    }

    /// Every node id of both topologies and a few others, every command around the joint
    /// state's, the DLCs around 7, and the boundary raw codes of q (28 bits) and qdot (24 bits):
    /// -2^(n-1) (refused), -2^(n-1) + 1, -1, 0, 1, 2^(n-1) - 1, with every sequence count.
    #[test]
    fn fast_decode_agrees_on_the_boundary_codes() {
        let q_codes = [
            -(1 << 27),
            -(1 << 27) + 1,
            -1,
            0,
            1,
            (1 << 27) - 1,
            123456789,
        ];
        let qdot_codes = [-(1 << 23), -(1 << 23) + 1, -1, 0, 1, (1 << 23) - 1, -987654];
        let mut n = 0;
        for t in topologies() {
            for node_id in [0_u32, 1, 5, 8, 9, 10, 16, 33, 63, 62] {
                for cmd in [0x10_u32, 0x11, 0x00, 0x05, 0x1F] {
                    let raw_id = node_id << 5 | cmd;
                    for &q in &q_codes {
                        for &qd in &qdot_codes {
                            for seq in 0..16 {
                                let data = joint_payload(q, qd, seq);
                                for dlc in [6, 7, 8, 12] {
                                    if dlc != 7 && (seq != 3 || cmd != 0x10) {
                                        continue;
                                    }
                                    for (ext, rem) in [(false, false), (true, false), (false, true)]
                                    {
                                        if (ext || rem) && seq != 3 {
                                            continue;
                                        }
                                        assert_decode_agrees(
                                            &t,
                                            &frame(raw_id, ext, rem, dlc, data),
                                        );
                                        n += 1;
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        assert!(n > 90_000, "{n} frames");
    }

    /// One bit at a time over the whole payload (a wrong shift, width or window shows here),
    /// on top of the patterns 0, all ones and alternating bits.
    #[test]
    fn fast_decode_agrees_bit_by_bit() {
        for t in topologies() {
            for joint in 0..3_u8 {
                let node_id = u32::from(t.node_id(Node::Joint(joint)).unwrap().get());
                let raw_id = node_id << 5 | u32::from(table::cmd::JOINT_STATE);
                let all = (1_u64 << 56) - 1;
                let mut payloads: Vec<u64> = (0..56).map(|b| 1_u64 << b).collect();
                payloads.extend((0..56).map(|b| !(1_u64 << b) & all));
                payloads.extend([0, all, 0x55_5555_5555_5555, 0xAA_AAAA_AAAA_AAAA]);
                for p in payloads {
                    let mut data = [0; 12];
                    data[..8].copy_from_slice(&p.to_le_bytes());
                    let f = frame(raw_id, false, false, 7, data);
                    assert_decode_agrees(&t, &f);
                    // A valid pattern must actually decode (the test is not vacuous).
                    if generic_joint_state(&t, &f).is_some() {
                        assert_eq!(t.decode_joint_state(&f).map(|(i, _)| i), Some(joint));
                    }
                }
            }
        }
    }

    /// Values near the range ends (+-8388.607 and their neighbouring floats), every exact half
    /// of the 1 mN m quantum up to +-33 and near the range ends, and its neighbours, zeros, NaN,
    /// infinities, every seq (valid 0..=15 and refused above).
    #[test]
    fn fast_encode_agrees_on_the_edges() {
        let mut taus: Vec<f32> = Vec::new();
        for edge in [
            8388.607_f32,
            -8388.607,
            8388.608,
            -8388.608,
            0.0005,
            -0.0005,
        ] {
            for d in -40_i32..=40 {
                taus.push(f32::from_bits(edge.to_bits().wrapping_add_signed(d)));
            }
        }
        let edges = (8_388_000_i32..8_388_608).flat_map(|k| [k, -k - 1]);
        for k in (-33_000_i32..=33_000).chain(edges) {
            let half = (k as f32 + 0.5) * 0.001;
            let half_div = (k as f32 + 0.5) / 1000.0;
            for x in [half, half_div] {
                taus.extend([
                    x,
                    f32::from_bits(x.to_bits() + 1),
                    f32::from_bits(x.to_bits() - 1),
                ]);
            }
        }
        taus.extend([
            0.0,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ]);
        taus.extend([
            f32::MIN_POSITIVE,
            -f32::MIN_POSITIVE,
            f32::from_bits(1),
            f32::MAX,
        ]);
        for t in topologies() {
            for (i, &tau) in taus.iter().enumerate() {
                // Rotate the value through the three slots and vary the others and seq.
                let others = taus[(i * 7919) % taus.len()];
                let seq = (i % 256) as u8;
                for tau3 in [[tau, 1.25, -0.5], [0.0, tau, others], [others, -1.0, tau]] {
                    assert_encode_agrees(&t, &TorqueCommand { tau: tau3, seq });
                }
            }
            for seq in 0..=255 {
                assert_encode_agrees(
                    &t,
                    &TorqueCommand {
                        tau: [1.25, -0.5, 0.0],
                        seq,
                    },
                );
                assert_encode_agrees(
                    &t,
                    &TorqueCommand {
                        tau: [f32::NAN, 40.0, 0.0],
                        seq,
                    },
                );
            }
        }
    }

    /// Node ids: every joint and other node of the topologies, and any other.
    fn raw_id() -> impl Strategy<Value = u32> {
        prop_oneof![
            (
                proptest::sample::select(&[8_u32, 9, 10, 1, 16, 63, 0, 33, 5][..]),
                0_u32..32
            )
                .prop_map(|(n, c)| n << 5 | c),
            proptest::sample::select(&[8_u32, 9, 10, 63, 0, 33][..]).prop_map(|n| n << 5 | 0x10),
            any::<u32>(),
        ]
    }

    /// Raw payloads, biased to the refused and extreme codes of q and qdot.
    fn payload() -> impl Strategy<Value = [u8; 12]> {
        let q = prop_oneof![
            Just(-(1_i32 << 27)),
            Just(-(1_i32 << 27) + 1),
            Just((1_i32 << 27) - 1),
            any::<i32>()
        ];
        let qdot = prop_oneof![
            Just(-(1_i32 << 23)),
            Just(-(1_i32 << 23) + 1),
            Just((1_i32 << 23) - 1),
            any::<i32>()
        ];
        prop_oneof![
            (q, qdot, 0_u32..16, any::<u16>()).prop_map(|(q, qd, s, top)| {
                let mut d = joint_payload(q, qd, s);
                d[7..9].copy_from_slice(&top.to_le_bytes());
                d
            }),
            any::<[u8; 12]>(),
        ]
    }

    /// Floats: any bit pattern, values of the range and a bit beyond, near +-8388.607, near exact
    /// halves of the quantum, and the specials.
    /// Values for a `bits`-bit signed telemetry signal of quantum `q`: anything, the range, its
    /// edges and neighbours, halves of the quantum and their neighbours, non-finite values.
    fn telemetry_value(bits: u32, q: f32) -> impl Strategy<Value = f32> {
        let codes = (1_i32 << (bits - 1)) - 1;
        let edge = codes as f32 * q;
        prop_oneof![
            any::<u32>().prop_map(f32::from_bits),
            -1.1 * edge..1.1 * edge,
            (proptest::sample::select(vec![edge, -edge]), -64_i32..=64)
                .prop_map(|(e, d)| f32::from_bits(e.to_bits().wrapping_add_signed(d))),
            (-codes - 1..codes + 1, -3_i32..=3).prop_map(move |(k, d)| {
                let x = (k as f32 + 0.5) * q;
                f32::from_bits(x.to_bits().wrapping_add_signed(d))
            }),
            proptest::sample::select(vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -0.0]),
        ]
    }

    fn tau() -> impl Strategy<Value = f32> {
        prop_oneof![
            any::<u32>().prop_map(f32::from_bits),
            -9000.0_f32..9000.0,
            -33.0_f32..33.0,
            (
                proptest::sample::select(&[8388.607_f32, -8388.607][..]),
                -64_i32..=64
            )
                .prop_map(|(e, d)| f32::from_bits(e.to_bits().wrapping_add_signed(d))),
            (-8_388_608_i32..8_388_608, -3_i32..=3).prop_map(|(k, d)| {
                let x = (k as f32 + 0.5) * 0.001;
                f32::from_bits(x.to_bits().wrapping_add_signed(d))
            }),
            proptest::sample::select(
                &[
                    f32::NAN,
                    f32::INFINITY,
                    f32::NEG_INFINITY,
                    0.0,
                    -0.0,
                    f32::MAX
                ][..]
            ),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 20_000, ..ProptestConfig::default() })]

        /// Arbitrary frames (ids, extended/remote, DLC 0..=8, bytes): the fast decode answers
        /// exactly when the generic one decodes a joint state, with the same joint and values.
        #[test]
        fn fast_decode_agrees_with_decode(
            raw_id in raw_id(),
            extended in proptest::bool::weighted(0.1),
            remote in proptest::bool::weighted(0.1),
            dlc in prop_oneof![Just(7_usize), 0_usize..=8, Just(12_usize)],
            data in payload(),
            which in 0_usize..2,
        ) {
            let t = topologies()[which];
            assert_decode_agrees(&t, &frame(raw_id, extended, remote, dlc, data));
        }

        /// Arbitrary torque commands: the fast encode gives the same frame or the same error.
        #[test]
        fn fast_encode_agrees_with_encode(
            tau in [tau(), tau(), tau()],
            seq in prop_oneof![0_u8..16, any::<u8>()],
            which in 0_usize..2,
        ) {
            let t = topologies()[which];
            assert_encode_agrees(&t, &TorqueCommand { tau, seq });
        }

        /// Arbitrary telemetry (values of every size, the range edges +-20.97151 and +-8388.607,
        /// halves of the quanta, NaN, infinities): the fast encode gives the same frame or the
        /// same error.
        #[test]
        fn fast_telemetry_agrees_with_encode(
            v in [telemetry_value(22, 1e-5), telemetry_value(22, 1e-5), telemetry_value(24, 1e-3), telemetry_value(24, 1e-3)],
            saturated in prop_oneof![0_u8..16, any::<u8>()],
            which in 0_usize..2,
        ) {
            let t = topologies()[which];
            let [u, e_u, lambda, e_lambda] = v;
            assert_telemetry_agrees(&t, &Telemetry { u, e_u, lambda, e_lambda, saturated });
        }

        /// Saturating telemetry (any values, NaN, infinities, the range edges): the fused
        /// encode gives the frame the generic encode gives for `Telemetry::saturating`.
        #[test]
        fn fused_saturating_telemetry_agrees_with_encode(
            v in [telemetry_value(22, 1e-5), telemetry_value(22, 1e-5), telemetry_value(24, 1e-3), telemetry_value(24, 1e-3)],
            which in 0_usize..2,
        ) {
            let t = topologies()[which];
            let fused = t.encode_telemetry_saturating::<CanFrame>(v);
            let generic = t.encode::<CanFrame>(
                Node::Controller,
                &Message::Telemetry(Telemetry::saturating(v)),
            );
            prop_assert_eq!(fused, generic);
        }

        /// The field machinery against the generic `SignalSpec` codec for arbitrary integer
        /// signals (any start, width, sign and symmetric or one-sided range that fits a 32-bit
        /// window of the payload), so a changed row keeps working, not only today's.
        #[test]
        fn field_agrees_with_signal_spec(
            dlc in prop_oneof![4_u8..=8, Just(12)],
            start in 0_u8..96,
            len in 1_u8..=24,
            signed in any::<bool>(),
            scale in prop_oneof![Just(1.0_f32), Just(1e-3), Just(1e-6), Just(0.01), 1e-4_f32..10.0],
            word in any::<u128>(),
            value in prop_oneof![any::<u32>().prop_map(f32::from_bits), -1e4_f32..1e4],
        ) {
            let half = (1_i32 << (len - 1)) - 1;
            let (raw_min, raw_max) = if signed { (-half, half) } else { (0, (half << 1) | 1) };
            let sig = SignalSpec {
                name: "x",
                start,
                len,
                encoding: Encoding::Int { signed, scale, offset: 0.0, raw_min, raw_max },
                unit: crate::Unit::Si(""),
                choices: &[],
                is_version: false,
                comment: "",
            };
            let f = Field::of(&sig, dlc);
            let fits = u32::from(start) + u32::from(len) <= 8 * u32::from(dlc)
                && (u32::from(start) - 8 * (u32::from(start) / 8).min(u32::from(dlc) - 4))
                    + u32::from(len) <= 32;
            prop_assert_eq!(f.usable, fits);
            if f.usable {
                let word = word & (u128::MAX >> (128 - 8 * u32::from(dlc)));
                let data = word.to_le_bytes();
                let fast = f.raw(&data[..usize::from(dlc)]).map(|r| f.value(r).to_bits());
                let generic = sig.from_raw("m", (word >> start) as u64).ok().map(f32::to_bits);
                prop_assert_eq!(fast, generic);
                let value = value * scale;
                let bits = f.encode(value);
                prop_assert_eq!(bits, sig.to_raw("m", value).ok().map(|b| b as u32));
                if let Some(bits) = bits {
                    let mut words = [0_u32; 3];
                    f.place(bits, &mut words);
                    let [w0, w1, w2] = words.map(u128::from);
                    prop_assert_eq!(w2 << 64 | w1 << 32 | w0, u128::from(bits) << start);
                }
            }
        }
    }

    /// The layouts are the table rows: same positions, widths, encodings and physical ranges
    /// as the generic codec reads from `table.rs`, and each row's command and DLC.
    #[test]
    fn layouts_are_the_table_rows() {
        fn check<const N: usize>(layout: &Layout<N>, spec: &crate::MessageSpec) {
            assert!(layout.usable);
            assert_eq!((layout.cmd, layout.dlc), (spec.cmd, spec.dlc));
            assert_eq!(spec.signals.len(), N);
            for (f, s) in layout.fields.iter().zip(spec.signals) {
                assert_eq!(
                    (f.start, f.len),
                    (u32::from(s.start), u32::from(s.len)),
                    "{}",
                    s.name
                );
                assert_eq!(8 * f.window as u32 + f.shift, f.start, "{}", s.name);
                assert!(f.window + 4 <= usize::from(spec.dlc) && f.shift + f.len <= 32);
                let Encoding::Int {
                    signed,
                    scale,
                    offset,
                    raw_min,
                    raw_max,
                } = s.encoding
                else {
                    panic!("{}: not an integer", s.name);
                };
                assert_eq!(
                    (f.signed, f.scale, f.offset, f.raw_min, f.raw_max),
                    (signed, scale, offset, raw_min, raw_max),
                    "{}",
                    s.name
                );
                assert_eq!((f.min, f.max), s.encoding.range(), "{}", s.name);
            }
        }
        check(&JOINT_STATE, <JointState as Payload>::SPEC);
        check(&TORQUE_COMMAND, <TorqueCommand as Payload>::SPEC);
        assert!(std::ptr::eq(
            <JointState as Payload>::SPEC,
            &table::JOINT_STATE
        ));
        assert!(std::ptr::eq(
            <TorqueCommand as Payload>::SPEC,
            &table::TORQUE_COMMAND
        ));
        // The torque fields need no clamp and have a symmetric range (the cheap checks).
        for f in &TORQUE_COMMAND.fields[..3] {
            assert!(f.symmetric && f.clamp_free);
        }
    }

    /// The fast RrpProgress encode against the generic one: the same frame or the same error
    /// (text compared, so -0.0 and 0.0 differ), over values in, at and beyond every range.
    fn assert_rrp_progress_agrees(t: &Topology, p: &crate::RrpProgress) {
        let fast = t.encode_rrp_progress::<CanFrame>(p);
        let generic = t.encode::<CanFrame>(Node::Controller, &Message::RrpProgress(*p));
        assert_eq!(fast, generic, "{p:?}");
        assert_eq!(format!("{fast:?}"), format!("{generic:?}"), "{p:?}");
    }

    fn edge_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            any::<f32>(),
            -2.0e6_f32..2.0e6,
            -100.0_f32..100.0,
            prop::sample::select(vec![
                0.0,
                -0.0,
                1.0e6,
                -1.0e6,
                1.000_000_1e6,
                83.886_07,
                83.886_08,
                -83.886_08,
                f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::MIN_POSITIVE,
            ]),
        ]
    }

    proptest! {
        /// The fast heartbeat encode against the generic one over every state, fault and
        /// identification state and arbitrary counters, token and warnings (all the bytes of a
        /// 12-byte frame).
        #[test]
        fn heartbeat_fast_encode_is_the_generic_one(
            state in prop::sample::select(crate::NodeState::ALL.to_vec()),
            fault in prop::sample::select(crate::FaultCode::ALL.to_vec()),
            ident_state in prop::sample::select(crate::LinkIdentState::ALL.to_vec()),
            errors in any::<[u8; 4]>(),
            seq in any::<u8>(),
            arm_token in any::<u16>(),
            warnings in any::<u8>(),
        ) {
            use crate::Heartbeat;
            let [length, unknown_id, version, value] = errors;
            let errors = crate::ErrorCounters { length, unknown_id, version, value };
            let h = Heartbeat { state, fault, errors, seq, arm_token, warnings, ident_state };
            for t in topologies() {
                let fast = t.encode_heartbeat::<CanFrame>(&h);
                let generic = t.encode::<CanFrame>(Node::Controller, &Message::Heartbeat(h));
                prop_assert_eq!(fast, generic, "{:?}", h);
            }
        }
    }

    proptest! {
        #[test]
        fn rrp_progress_fast_encode_is_the_generic_one(
            u in edge_f32(),
            p_err in edge_f32(),
            dist in edge_f32(),
            motion in 0_u8..3,
        ) {
            let motion = crate::RrpMotionCode::from_code(motion).unwrap();
            let p = crate::RrpProgress { u, p_err, dist_q_m: dist, motion };
            for t in topologies() {
                assert_rrp_progress_agrees(&t, &p);
            }
        }
    }
}
