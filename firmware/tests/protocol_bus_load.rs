//! Bus load of the control schedule on CAN FD (1 Mbit/s arbitration, 5 Mbit/s data). The
//! worst-case frame time is checked against an independent bit-level model of a CAN FD data
//! frame with an 11-bit id (its fields, dynamic bit stuffing over SOF..data split by phase, the
//! fixed-stuffed CRC field), and each robot's schedule at a 1 kHz tick is printed and must stay
//! below 50 % (`cargo test --release --workspace --test protocol_bus_load -- --nocapture`).
use firmware::protocol::bus_load::{
    bus_load, data_bits, frame_time_s, nominal_bits, schedule, Traffic, DATA_BITRATE,
    NOMINAL_BITRATE, TICK_HZ,
};
use firmware::protocol::{Profile, PROFILES};
use proptest::prelude::*;

/// The DLC code of a CAN FD data length (0..=8 as is; 12, 16, 20, 24, 32, 48, 64 -> 9..=15).
fn dlc_code(len: usize) -> u8 {
    match len {
        0..=8 => len as u8,
        12 => 9,
        16 => 10,
        20 => 11,
        24 => 12,
        32 => 13,
        48 => 14,
        64 => 15,
        _ => panic!("{len} is no CAN FD length"),
    }
}

/// Bits from SOF to the end of the data field (the dynamically stuffed region) of a CAN FD
/// data frame with an 11-bit id, MSB first, with the index of the BRS bit.
fn stuffed_region(id: u16, data: &[u8]) -> (Vec<bool>, usize) {
    let mut bits = vec![false]; // SOF (dominant)
    bits.extend((0..11).rev().map(|i| id >> i & 1 == 1));
    bits.extend([false, false, true, false]); // RRS, IDE (base format), FDF (FD), res
    let brs = bits.len();
    bits.push(true); // BRS: the data phase runs at the data rate
    bits.push(false); // ESI: error active
    let dlc = dlc_code(data.len());
    bits.extend((0..4).rev().map(|i| dlc >> i & 1 == 1));
    for b in data {
        bits.extend((0..8).rev().map(|i| b >> i & 1 == 1));
    }
    (bits, brs)
}

/// Stuff bits a transmitter inserts (after five equal bits, one of the other level, which
/// itself starts the next run), as (before the bit-rate switch, after it): a stuff bit that
/// follows the BRS bit or a later one is sent at the data rate.
fn stuff_bits(bits: &[bool], brs: usize) -> (u32, u32) {
    let (mut nominal, mut data) = (0, 0);
    let mut run = 0;
    let mut last = None;
    for (i, &b) in bits.iter().enumerate() {
        if Some(b) == last {
            run += 1;
        } else {
            last = Some(b);
            run = 1;
        }
        if run == 5 {
            if i < brs {
                nominal += 1;
            } else {
                data += 1;
            }
            last = Some(!b);
            run = 1;
        }
    }
    (nominal, data)
}

/// Duration of the frame on the wire, s: the arbitration bits (SOF..BRS) and their stuff bits,
/// then CRC delimiter, ACK slot, ACK delimiter, 7 EOF and 3 IFS bits at the nominal rate; ESI,
/// DLC, data and their stuff bits, the stuff count (4), CRC-17 (21 above 16 bytes) and its
/// fixed stuff bits (6, else 7) at the data rate.
fn wire_time_s(id: u16, data: &[u8]) -> f64 {
    let (bits, brs) = stuffed_region(id, data);
    let (s_nom, s_data) = stuff_bits(&bits, brs);
    let arbitration = brs as u32 + 1;
    let (crc, fixed) = if data.len() <= 16 { (17, 6) } else { (21, 7) };
    let nominal = arbitration + s_nom + 1 + 1 + 1 + 7 + 3;
    let fast = (bits.len() as u32 - arbitration) + s_data + 4 + crc + fixed;
    f64::from(nominal) / f64::from(NOMINAL_BITRATE) + f64::from(fast) / f64::from(DATA_BITRATE)
}

const LENGTHS: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12];

#[test]
fn unstuffed_fields_are_the_standard_ones() {
    // 17 arbitration bits, then ESI + DLC + 8n data bits (ISO 11898-1:2015, FBFF format)
    for n in LENGTHS {
        let (bits, brs) = stuffed_region(0x555, &vec![0x55; n]);
        assert_eq!(brs + 1, 17);
        assert_eq!(bits.len(), 17 + 5 + 8 * n);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(5000))]
    #[test]
    fn worst_case_formula_bounds_every_frame(
        id in 0u16..0x800,
        n in proptest::sample::select(&LENGTHS[..]),
        bytes in any::<[u8; 12]>(),
    ) {
        let data = &bytes[..n];
        let bound = f64::from(frame_time_s(n as u8));
        prop_assert!(wire_time_s(id, data) <= bound * (1.0 + 1e-6));
    }
}

#[test]
fn formula_is_close_to_what_adversarial_frames_reach() {
    // Runs of 0x00 / 0xFF and 4-bit patterns stuff heavily: the bound must not be more than a
    // few nominal bit times above the worst frame found.
    for n in LENGTHS {
        let mut worst = 0.0_f64;
        for id in (0..0x800u16).step_by(3) {
            for pat in [0x00u8, 0xFF, 0x0F, 0xF0, 0x78, 0x87, 0xE1, 0x1E, 0x3C, 0xC3] {
                worst = worst.max(wire_time_s(id, &vec![pat; n]));
            }
        }
        let bound = f64::from(frame_time_s(n as u8));
        println!(
            "{n:>2} bytes: formula {:.1} us, worst frame found {:.1} us",
            bound * 1e6,
            worst * 1e6
        );
        assert!(
            worst <= bound * (1.0 + 1e-6) && bound - worst <= 3.0e-6,
            "{n} bytes: {worst} vs {bound}"
        );
    }
}

#[test]
fn formula_values_of_the_frames_in_use() {
    // by hand: 34 nominal bits; data 5 + 8n + (floor((21 + 8n) / 4) - 4) + 4 + 17 + 6
    assert_eq!(nominal_bits(7), 34);
    assert_eq!(data_bits(4), 5 + 32 + 9 + 27);
    assert_eq!(data_bits(7), 5 + 56 + 15 + 27);
    assert_eq!(data_bits(8), 5 + 64 + 17 + 27);
    assert_eq!(data_bits(12), 5 + 96 + 25 + 27);
    // 1 us per nominal bit, 0.2 us per data bit
    assert!((frame_time_s(12) - 64.6e-6).abs() < 1e-9);
    assert!((frame_time_s(7) - 54.6e-6).abs() < 1e-9);
}

fn print(robot: &Profile, traffic: &[Traffic]) -> f32 {
    println!(
        "{} ({}), CAN FD {} Mbit/s / {} Mbit/s (BRS), tick {} Hz:",
        robot.name,
        robot.title,
        NOMINAL_BITRATE / 1e6,
        DATA_BITRATE / 1e6,
        TICK_HZ
    );
    for t in traffic.iter().filter(|t| t.count > 0) {
        println!(
            "  {:>14} x{} {:>2} bytes {:>5.1} us  {:>5.0} frames/s  {:>6.2} %",
            t.message.name,
            t.count,
            t.message.dlc,
            frame_time_s(t.message.dlc) * 1e6,
            t.frames_per_second(),
            t.busy_fraction() * 100.0
        );
    }
    let load = bus_load(traffic);
    println!("  total {:.2} %", load * 100.0);
    load
}

#[test]
fn every_robot_schedule_stays_below_half_the_bus() {
    // by hand, us per second: joint state 54.6, force reading 48.6, torque 64.6 (all at 1 kHz),
    // telemetry and the RRP progress 64.6 at 100 Hz, heartbeat 64.6 at 10 Hz (12 bytes since
    // the arm token)
    let expected = [
        ("rp", 2.0 * 54.6e3 + 48.6e3 + 64.6e3 + 64.6e2 + 64.6e1),
        ("rrp", 3.0 * 54.6e3 + 64.6e3 + 64.6e2 + 64.6e1),
        ("link", 54.6e3 + 64.6e3 + 64.6e1),
    ];
    for (robot, (name, us)) in PROFILES.iter().zip(expected) {
        assert_eq!(robot.name, name);
        let load = print(robot, &schedule(robot));
        assert!((f64::from(load) - us * 1e-6).abs() < 1e-5, "{name}: {load}");
        assert!(load < 0.5, "{name}: {load}");
    }
}
