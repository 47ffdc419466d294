//! Every `ParamSet` the node can read is answered (issue 16: NaN, +-inf and |value| > 1e6 went
//! unanswered because the decoder refuses them): the `ParamAck` names the parameter and the
//! reason (`NotFinite`, `BeyondWire`), the parameter keeps its value, and the frame still counts
//! as refused for its value in the heartbeat's counters. A frame that names no parameter for
//! sure (wrong length, another node's id) gets no answer.
mod node_support;

use firmware::config::Described;
use firmware::model::rp::RpParams;
use firmware::node::{ManualClock, Robot};
use firmware::protocol::embedded_can::{Frame, StandardId};
use firmware::protocol::{CanFrame, ModeRequest, ParamResult};
use node_support::{acks, inject, mode, node, param, sent};

/// A `ParamSet` frame written byte by byte (the encoder refuses these values): id 1 << 5 | 7.
fn raw_param_set(node_id: u16, param_id: u16, value_bits: u32, len: usize) -> CanFrame {
    let mut d = [0u8; 8];
    d[..2].copy_from_slice(&param_id.to_le_bytes());
    d[2..6].copy_from_slice(&value_bits.to_le_bytes());
    CanFrame::new(StandardId::new(node_id << 5 | 0x07).unwrap(), &d[..len]).unwrap()
}

#[test]
fn a_param_set_the_decoder_refuses_is_answered_with_its_reason() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    sent(&mut n);
    let k_u_before = n.robot().param(param::K_U).unwrap();
    let cases = [
        (f32::NAN.to_bits(), ParamResult::NotFinite),
        (0x7FC0_0001, ParamResult::NotFinite), // another NaN payload
        (f32::INFINITY.to_bits(), ParamResult::NotFinite),
        (f32::NEG_INFINITY.to_bits(), ParamResult::NotFinite),
        (2.0e6_f32.to_bits(), ParamResult::BeyondWire),
        ((-1.0e7_f32).to_bits(), ParamResult::BeyondWire),
        (f32::MAX.to_bits(), ParamResult::BeyondWire),
    ];
    let value_errors_before = n.stats().errors.counters().value;
    for (bits, want) in cases {
        inject(&mut n, &[raw_param_set(1, param::K_U, bits, 6)]);
        n.tick();
        let a = acks(&sent(&mut n));
        assert_eq!(a.len(), 1, "value bits {bits:#010x}: {a:?}");
        assert_eq!(a[0].param_id, param::K_U, "{bits:#010x}");
        assert_eq!(a[0].result, want, "{bits:#010x}");
        assert_eq!(a[0].value, 0.0, "{bits:#010x}");
        assert_eq!(n.robot().param(param::K_U), Some(k_u_before));
    }
    // still refused frames for the heartbeat's counters
    assert_eq!(
        u32::from(n.stats().errors.counters().value - value_errors_before),
        cases.len() as u32
    );
    // an id no row has gets the decoder's reason too (not UnknownParam: the value is checked first)
    inject(&mut n, &[raw_param_set(1, 0x7777, f32::NAN.to_bits(), 6)]);
    n.tick();
    let a = acks(&sent(&mut n));
    assert_eq!(
        (a[0].param_id, a[0].result),
        (0x7777, ParamResult::NotFinite)
    );
    // the boundary itself is on the wire: 1e6 goes to the row's own checks
    let m2 = RpParams::field_named("m2").unwrap();
    inject(&mut n, &[raw_param_set(1, m2.id, 1.0e6_f32.to_bits(), 6)]);
    n.tick();
    let a = acks(&sent(&mut n));
    assert_eq!(a[0].param_id, m2.id);
    assert!(
        !matches!(
            a[0].result,
            ParamResult::NotFinite | ParamResult::BeyondWire
        ),
        "{a:?}"
    );
}

#[test]
fn a_frame_that_names_no_parameter_for_sure_is_not_answered() {
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    inject(&mut n, &[mode(ModeRequest::Config)]);
    n.tick();
    sent(&mut n);
    for f in [
        // too short, too long
        raw_param_set(1, param::K_U, f32::NAN.to_bits(), 5),
        raw_param_set(1, param::K_U, f32::NAN.to_bits(), 8),
        // another node's ParamSet
        raw_param_set(2, param::K_U, f32::NAN.to_bits(), 6),
    ] {
        inject(&mut n, &[f]);
        n.tick();
        assert!(acks(&sent(&mut n)).is_empty(), "{f:?}");
    }
}

/// `Gains` and `LambdaSourceSelect` are the RP arm's configuration messages: a node running a
/// robot without configuration messages (the RRP arm, the link) answers each with
/// `UnknownParam` (param 0) and changes nothing; the RP arm takes them.
#[test]
fn configuration_messages_of_another_robot_are_answered_unknown() {
    use firmware::control::hybrid::HybridConfig;
    use firmware::model::link::{LinkParams, Payload};
    use firmware::model::rrp::RrpParams;
    use firmware::node::{LinkControl, LinkRobot, RrpControl};
    use firmware::node::{RpRobot, RrpRobot};
    use firmware::protocol::{Gains, LambdaSourceCode, LambdaSourceSelect, Message};
    use node_support::host;

    fn answers<R: Robot>(robot: R) -> Vec<ParamResult> {
        let clock = ManualClock::new(0);
        let mut n = node_support::node_with(&clock, robot);
        inject(&mut n, &[mode(ModeRequest::Config)]);
        n.tick();
        sent(&mut n);
        let before: Vec<_> = R::FIELDS
            .iter()
            .flat_map(|s| s.iter())
            .map(|f| n.robot().param(f.id))
            .collect();
        inject(
            &mut n,
            &[
                host(Message::Gains(Gains {
                    k_u: 7.0,
                    k_lambda: 9.0,
                })),
                host(Message::LambdaSource(LambdaSourceSelect {
                    source: LambdaSourceCode::Sensor,
                })),
            ],
        );
        n.tick();
        let a = acks(&sent(&mut n));
        let after: Vec<_> = R::FIELDS
            .iter()
            .flat_map(|s| s.iter())
            .map(|f| n.robot().param(f.id))
            .collect();
        if a.iter().all(|a| a.result == ParamResult::UnknownParam) {
            assert!(a.iter().all(|a| a.param_id == 0 && a.value == 0.0), "{a:?}");
            assert_eq!(before, after);
        }
        a.iter().map(|a| a.result).collect()
    }
    let unknown = vec![ParamResult::UnknownParam; 2];
    let rrp = RrpRobot::new(RrpParams::default(), RrpControl::default()).unwrap();
    assert_eq!(answers(rrp), unknown);
    let link = LinkRobot::new(
        LinkParams::default(),
        Payload::default(),
        LinkControl::default(),
    )
    .unwrap();
    assert_eq!(answers(link), unknown);
    let rp = RpRobot::new(RpParams::default(), HybridConfig::default()).unwrap();
    assert_eq!(answers(rp), vec![ParamResult::Ok; 3]);
}
