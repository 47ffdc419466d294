//! The node's sample store (`firmware::node::sample::Sampler`) at its edges, one call at a
//! time: the force bound is inclusive (a reading at the wire's full scale is a value, one f32
//! beyond is implausible), the force sequence number is the wire's 4 bits (a seq 16 apart is
//! the same sample), a joint frame exactly as old as the age bound is still used. Each is a
//! boundary the node's scenario tests do not meet exactly (found by cargo-mutants,
//! docs/safety.md "Mutation testing").
use firmware::node::sample::{ForceVerdict, JointBounds, Sampler};
use firmware::protocol::{ForceReading, ForceStatus, JointState, MAX_JOINTS};

fn reading(lambda_meas: f32, seq: u8) -> ForceReading {
    ForceReading {
        lambda_meas,
        status: ForceStatus::Ok,
        seq,
    }
}

fn above(x: f32) -> f32 {
    // the next f32 away from zero
    f32::from_bits(x.to_bits() + 1)
}

#[test]
fn a_force_at_the_bound_is_a_value_one_float_beyond_is_implausible() {
    let max = 8388.607_f32;
    for (k, (lambda, want)) in [
        (max, ForceVerdict::Kept),
        (-max, ForceVerdict::Kept),
        (above(max), ForceVerdict::Implausible),
        (-above(max), ForceVerdict::Implausible),
        (f32::NAN, ForceVerdict::Implausible),
    ]
    .into_iter()
    .enumerate()
    {
        let mut s = Sampler::new();
        let seq = u8::try_from(k).unwrap();
        assert_eq!(s.force(&reading(lambda, seq), max, 0), want, "{lambda}");
        let kept = s.latest_force().map(|(l, _)| l.to_bits());
        assert_eq!(
            kept,
            (want == ForceVerdict::Kept).then_some(lambda.to_bits())
        );
    }
}

#[test]
fn force_sequence_numbers_are_four_bits_a_seq_16_apart_is_a_repeat() {
    let mut s = Sampler::new();
    assert_eq!(s.force(&reading(1.0, 3), 100.0, 0), ForceVerdict::Kept);
    let first = s.latest_force().unwrap();
    // 19 = 3 mod 16: the same sample, not stored
    assert_eq!(s.force(&reading(2.0, 19), 100.0, 0), ForceVerdict::Kept);
    assert_eq!(s.latest_force(), Some(first));
    // 4: the next one, one sample on
    s.force(&reading(3.0, 4), 100.0, 0);
    assert_eq!(s.latest_force(), Some((3.0, first.1 + 1)));
    // 20 = 4 + 16, then 5 + 32 = 37: one sample on again
    s.force(&reading(4.0, 20), 100.0, 0);
    assert_eq!(s.latest_force(), Some((3.0, first.1 + 1)));
    s.force(&reading(5.0, 37), 100.0, 0);
    assert_eq!(s.latest_force(), Some((5.0, first.1 + 2)));
}

fn no_bounds() -> JointBounds {
    JointBounds::new(
        0.0,
        [-1e3; MAX_JOINTS],
        [1e3; MAX_JOINTS],
        [1e3; MAX_JOINTS],
    )
}

#[test]
fn a_joint_frame_exactly_as_old_as_the_bound_is_used_one_microsecond_older_is_not() {
    let max_age = 3000_u32;
    for (age, used) in [(max_age, true), (max_age + 1, false), (0, true)] {
        let mut s = Sampler::new();
        for i in 0..2 {
            let js = JointState {
                q: 0.5,
                qdot: 0.0,
                seq: 7,
            };
            assert!(s.joint(i, &js, 2, 1_000_000));
        }
        let (mut q, mut qd) = ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
        let now = 1_000_000 + u64::from(age);
        let got = s.take(2, &mut q, &mut qd, now, max_age, &no_bounds());
        assert_eq!(got.is_some(), used, "age {age} us");
    }
}

/// One set of both joints at (q, qdot), seq `seq`, received at `now`.
fn put(s: &mut Sampler, q: f32, qdot: f32, seq: u8, now: u64) {
    for i in 0..2 {
        assert!(s.joint(i, &JointState { q, qdot, seq }, 2, now));
    }
}

/// Whether the set taken now broke `b` (None: no set).
fn broken(s: &mut Sampler, q: &mut [f32; MAX_JOINTS], b: &JointBounds) -> Option<bool> {
    let mut qd = [0.0; MAX_JOINTS];
    s.take(2, q, &mut qd, 0, 1000, b).map(|x| x.broken)
}

/// The jump bound scales with the samples lost in between (n periods after n - 1 lost allow n
/// times it), and a set that breaks two bounds at once (jump and position, position and speed)
/// is broken: the bounds are ORed, they never cancel.
#[test]
fn the_jump_bound_scales_with_the_gap_and_broken_bounds_never_cancel() {
    // jump 0.1 per period; positions within [-1, 1]; speeds within 2
    let b = JointBounds::new(
        0.1,
        [-1.0; MAX_JOINTS],
        [1.0; MAX_JOINTS],
        [2.0; MAX_JOINTS],
    );
    for (dq, gap, want) in [
        (0.09, 1, false),
        (0.11, 1, true),
        // seq 3 after 0: two lost, 0.3 allowed
        (0.29, 3, false),
        (0.31, 3, true),
        (0.45, 5, false),
        (0.55, 5, true),
    ] {
        let mut s = Sampler::new();
        let mut q = [0.0; MAX_JOINTS];
        put(&mut s, 0.0, 0.0, 0, 0);
        assert_eq!(broken(&mut s, &mut q, &b), Some(false));
        put(&mut s, dq, 0.0, gap, 0);
        assert_eq!(
            broken(&mut s, &mut q, &b),
            Some(want),
            "dq {dq} after {gap}"
        );
    }
    // (the first set's q, the second's q and qdot): each breaks two bounds at once
    for (q1, q2, qd2) in [
        (0.9, 1.5, 0.0),   // a jump of 0.6 and beyond q_max
        (0.98, 1.02, 3.0), // beyond q_max and the speed (the jump 0.04 is inside)
        (0.0, 0.5, 3.0),   // a jump of 0.5 and the speed
    ] {
        let mut s = Sampler::new();
        let mut q = [0.0; MAX_JOINTS];
        put(&mut s, q1, 0.0, 0, 0);
        assert_eq!(broken(&mut s, &mut q, &b), Some(false));
        put(&mut s, q2, qd2, 1, 0);
        assert_eq!(
            broken(&mut s, &mut q, &b),
            Some(true),
            "{q1} -> {q2}, qdot {qd2}"
        );
    }
}
