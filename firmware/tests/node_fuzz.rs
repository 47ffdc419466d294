//! 10^5 random frames at the node (random ids, lengths, payloads, NaN and infinite floats,
//! wrong versions, interleaved with valid traffic that keeps it running): no panic, every bad
//! frame counted in its kind, every torque finite and within the limits.
mod node_support;

use firmware::node::{ManualClock, Robot};
use firmware::protocol::embedded_can::{ExtendedId, Frame, StandardId};
use firmware::protocol::{CanFrame, Message, ModeRequest, NodeState, Topology};
use node_support::*;

/// xorshift64*: a small deterministic generator (the test must be reproducible).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn bytes(&mut self, len: usize) -> Vec<u8> {
        (0..len).map(|_| self.next() as u8).collect()
    }
}

/// Command -> (DLC, addressed to which node id), from the message table in docs/protocol.md.
/// The node ids are those of the default topology (controller 1, joints 8, 9, 10, force 16).
const LAYOUT: [(u8, u8, u8); 12] = [
    (0x00, 8, 1),
    (0x01, 2, 1),
    (0x02, 8, 1),
    (0x03, 8, 1),
    (0x04, 1, 1),
    (0x05, 12, 1),
    (0x06, 12, 1),
    (0x07, 6, 1),
    (0x08, 2, 1),
    (0x09, 7, 1),
    (0x10, 7, 8),
    (0x11, 4, 16),
];

fn std_id(node: u8, cmd: u8) -> StandardId {
    StandardId::new(u16::from(node) << 5 | u16::from(cmd)).unwrap()
}

/// Bad frames by construction, per kind.
#[derive(Default, Debug)]
struct Expected {
    length: u32,
    unknown_id: u32,
    version: u32,
    value: u32,
}

const NAN_BITS: [u32; 5] = [
    0x7FC0_0000,
    0xFFC0_0001,
    0x7F80_0000,
    0xFF80_0000,
    0x7FBF_FFFF,
];

/// One frame that is bad by construction; records its kind in `exp`.
fn bad_frame(rng: &mut Rng, exp: &mut Expected) -> CanFrame {
    match rng.below(7) {
        0 => {
            // extended id
            exp.unknown_id += 1;
            let id = ExtendedId::new((rng.next() as u32) & 0x1FFF_FFFF).unwrap();
            let len = rng.below(9) as usize;
            CanFrame::new(id, &rng.bytes(len)).unwrap()
        }
        1 => {
            // remote frame under a valid id
            exp.unknown_id += 1;
            let (cmd, _, node) = LAYOUT[rng.below(12) as usize];
            CanFrame::new_remote(std_id(node, cmd), rng.below(9) as usize).unwrap()
        }
        2 => {
            // unknown command or a node id nobody has, or a message under the wrong node
            exp.unknown_id += 1;
            let (node, cmd) = loop {
                let node = rng.below(64) as u8;
                let cmd = rng.below(32) as u8;
                let known = LAYOUT.iter().any(|&(c, _, n)| c == cmd && n == node)
                    || (cmd == 0x10 && (node == 9 || node == 10));
                if !known {
                    break (node, cmd);
                }
            };
            let len = rng.below(9) as usize;
            CanFrame::new(std_id(node, cmd), &rng.bytes(len)).unwrap()
        }
        3 => {
            // right id, wrong length
            exp.length += 1;
            let (cmd, dlc, node) = LAYOUT[rng.below(12) as usize];
            let len = loop {
                let l = rng.below(9) as u8;
                if l != dlc {
                    break l;
                }
            };
            CanFrame::new(std_id(node, cmd), &rng.bytes(usize::from(len))).unwrap()
        }
        4 => {
            // mode command of another protocol version
            exp.version += 1;
            let v = loop {
                let v = rng.next() as u8;
                if v != firmware::protocol::PROTOCOL_VERSION {
                    break v;
                }
            };
            CanFrame::new(std_id(1, 0x01), &[v, rng.below(4) as u8]).unwrap()
        }
        5 => {
            // NaN / infinity in an f32 signal: set-point, gains, parameter write
            exp.value += 1;
            let bad = NAN_BITS[rng.below(5) as usize].to_le_bytes();
            let ok = 1.0f32.to_le_bytes();
            match rng.below(3) {
                0 | 1 => {
                    let cmd = if rng.below(2) == 0 { 0x02 } else { 0x03 };
                    let mut d = [0u8; 8];
                    let (a, b) = if rng.below(2) == 0 {
                        (bad, ok)
                    } else {
                        (ok, bad)
                    };
                    d[..4].copy_from_slice(&a);
                    d[4..].copy_from_slice(&b);
                    CanFrame::new(std_id(1, cmd), &d).unwrap()
                }
                _ => {
                    let mut d = [0u8; 6];
                    d[..2].copy_from_slice(&param::K_U.to_le_bytes());
                    d[2..].copy_from_slice(&bad);
                    CanFrame::new(std_id(1, 0x07), &d).unwrap()
                }
            }
        }
        _ => {
            // finite but out of range: |u_d| > 10 m/s, or an unknown mode request code
            exp.value += 1;
            if rng.below(2) == 0 {
                let mut d = [0u8; 8];
                let u =
                    (10.5 + rng.below(1000) as f32) * if rng.below(2) == 0 { 1.0 } else { -1.0 };
                d[..4].copy_from_slice(&u.to_le_bytes());
                CanFrame::new(std_id(1, 0x02), &d).unwrap()
            } else {
                let req = 4 + rng.below(252) as u8;
                CanFrame::new(
                    std_id(1, 0x01),
                    &[firmware::protocol::PROTOCOL_VERSION, req],
                )
                .unwrap()
            }
        }
    }
}

/// A frame with a valid id and length and a random payload (may or may not decode).
fn random_frame(rng: &mut Rng) -> CanFrame {
    let (cmd, dlc, node) = LAYOUT[rng.below(12) as usize];
    let node = if cmd == 0x10 {
        8 + rng.below(3) as u8
    } else {
        node
    };
    CanFrame::new(std_id(node, cmd), &rng.bytes(usize::from(dlc))).unwrap()
}

#[test]
fn hundred_thousand_random_frames() {
    const FRAMES: u32 = 100_000;
    let clock = ManualClock::new(0);
    let mut n = node(&clock);
    let tau_max = n.robot().tau_max();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut exp = Expected::default();
    let mut thrown = 0u32;
    let mut valid_sent = 0u32;
    let mut torques_seen = 0u32;
    let mut runs = 0u32;
    let mut k = 0u8;
    while thrown < FRAMES {
        // valid traffic: keep the node configured and running on a plausible state
        if n.state() != NodeState::Run {
            let req = match n.state() {
                NodeState::Fault => ModeRequest::ClearFault,
                NodeState::Init => ModeRequest::Config,
                _ => ModeRequest::Run,
            };
            inject(&mut n, &[setpoint(0.1, 5.0), mode(req)]);
            valid_sent += 2;
            runs += u32::from(req == ModeRequest::Run);
        }
        let q1 = 0.5 + 0.5 * (rng.below(1000) as f32 / 1000.0);
        let (q, qd) = on_guide(q1, 0.1);
        inject(&mut n, &sample(q, qd, k, 5.0));
        valid_sent += 3;
        k = k.wrapping_add(1);
        // then a burst of random frames
        for _ in 0..20 {
            let f = match rng.below(4) {
                0 => random_frame(&mut rng),
                _ => bad_frame(&mut rng, &mut exp),
            };
            inject(&mut n, &[f]);
            thrown += 1;
        }
        clock.advance(T_US);
        while n.bus().pending_rx() > 0 {
            n.tick();
        }
        while let Some(f) = n.bus_mut().pop_sent() {
            let (_, msg) = Topology::DEFAULT
                .decode(&f)
                .expect("the node sent an undecodable frame");
            if let Message::Torque(t) = msg {
                torques_seen += 1;
                for (x, m) in t.tau.iter().zip(tau_max) {
                    // within the limit up to the wire's documented quantisation (1 mN m)
                    assert!(
                        x.is_finite() && x.abs() <= m + 0.5e-3 + 2.0 * f32::EPSILON * m,
                        "torque {:?} vs limits {tau_max:?}",
                        t.tau
                    );
                }
            }
        }
    }
    let s = *n.stats();
    let total_rx = thrown + valid_sent;
    assert_eq!(s.rx_frames, total_rx);
    // every frame is either refused (counted by kind) or was decoded and addressed to the node
    assert_eq!(
        u64::from(s.accepted) + s.errors.total(),
        u64::from(total_rx)
    );
    // the bad-by-construction frames are all counted, each in its own kind (random payloads
    // with a valid id and length can only add refusals of value/version/unknown-id kinds)
    assert_eq!(s.errors.length, exp.length, "{s:?} vs {exp:?}");
    assert!(s.errors.unknown_id >= exp.unknown_id, "{s:?} vs {exp:?}");
    assert!(s.errors.version >= exp.version, "{s:?} vs {exp:?}");
    assert!(s.errors.value >= exp.value, "{s:?} vs {exp:?}");
    assert!(exp.length > 1000 && exp.value > 1000 && exp.version > 1000);
    // and the node kept working through it
    assert!(
        torques_seen > 1000 && runs > 0,
        "{torques_seen} torques, {runs} runs"
    );
    assert!(
        s.errors.counters().length == 255,
        "heartbeat counters saturate"
    );
}
