//! Bus load of the control schedule. The worst-case frame length formula is checked against an
//! independent bit-level model of a classic CAN 2.0A data frame (fields, CRC-15, bit stuffing),
//! and the schedule's load on 1 Mbit/s at a 1 kHz tick is printed and must stay below 50 %.
use firmware::protocol::bus_load::{
    bus_load, frame_bits, rp_hybrid_schedule, rrp_schedule, Traffic, BITRATE, TICK_HZ,
};
use proptest::prelude::*;

/// Bits from SOF to the end of the CRC (the stuffed region) of a data frame, MSB first.
fn stuffed_region(id: u16, data: &[u8]) -> Vec<bool> {
    let mut bits = vec![false]; // SOF (dominant)
    bits.extend((0..11).rev().map(|i| id >> i & 1 == 1));
    bits.extend([false, false, false]); // RTR, IDE, r0
    let dlc = data.len() as u8;
    bits.extend((0..4).rev().map(|i| dlc >> i & 1 == 1));
    for b in data {
        bits.extend((0..8).rev().map(|i| b >> i & 1 == 1));
    }
    // CRC-15/CAN: polynomial 0x4599 over SOF..data, initial 0.
    let mut crc: u16 = 0;
    for &b in &bits {
        let top = (crc >> 14) & 1 == 1;
        crc = (crc << 1) & 0x7FFF;
        if b ^ top {
            crc ^= 0x4599;
        }
    }
    bits.extend((0..15).rev().map(|i| crc >> i & 1 == 1));
    bits
}

/// Number of stuff bits a transmitter inserts: after five equal bits, one of the other level
/// (which itself starts the next run).
fn stuff_bits(bits: &[bool]) -> u32 {
    let mut count = 0;
    let mut run = 0;
    let mut last = None;
    for &b in bits {
        if Some(b) == last {
            run += 1;
        } else {
            last = Some(b);
            run = 1;
        }
        if run == 5 {
            count += 1;
            last = Some(!b);
            run = 1;
        }
    }
    count
}

/// Length of the frame on the wire: stuffed region + CRC delimiter, ACK slot, ACK delimiter,
/// 7 EOF bits and the 3-bit interframe space.
fn wire_bits(id: u16, data: &[u8]) -> u32 {
    let region = stuffed_region(id, data);
    region.len() as u32 + stuff_bits(&region) + 13
}

#[test]
fn unstuffed_length_matches_the_formula_constant() {
    for n in 0..=8usize {
        let region = stuffed_region(0x555, &vec![0x55; n]);
        assert_eq!(region.len() as u32 + 13, 47 + 8 * n as u32);
    }
}

#[test]
fn crc_matches_a_published_check_value() {
    // CRC-15/CAN check value over the ASCII bytes "123456789" is 0x059E.
    let mut crc: u16 = 0;
    for byte in b"123456789" {
        for i in (0..8).rev() {
            let b = byte >> i & 1 == 1;
            let top = (crc >> 14) & 1 == 1;
            crc = (crc << 1) & 0x7FFF;
            if b ^ top {
                crc ^= 0x4599;
            }
        }
    }
    assert_eq!(crc, 0x059E);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(5000))]
    #[test]
    fn worst_case_formula_bounds_every_frame(id in 0u16..0x800, data in prop::collection::vec(any::<u8>(), 0..=8)) {
        let n = data.len() as u8;
        prop_assert!(wire_bits(id, &data) <= frame_bits(n));
    }
}

#[test]
fn formula_is_close_to_what_adversarial_frames_reach() {
    // Runs of 0x00 / 0xFF and alternating 4-bit patterns stuff heavily: the bound must not
    // be more than a few bits above the worst frame found.
    for n in 0..=8u8 {
        let mut worst = 0;
        for id in (0..0x800u16).step_by(7) {
            for pat in [0x00u8, 0xFF, 0x0F, 0xF0, 0x78, 0x87, 0xE1, 0x1E, 0x3C, 0xC3] {
                let data = vec![pat; usize::from(n)];
                worst = worst.max(wire_bits(id, &data));
            }
        }
        let bound = frame_bits(n);
        println!("dlc {n}: formula {bound} bits, worst frame found {worst} bits");
        assert!(
            worst <= bound && bound - worst <= 6,
            "dlc {n}: {worst} vs {bound}"
        );
    }
}

fn print(name: &str, traffic: &[Traffic]) -> f32 {
    println!("{name} on {} Mbit/s, tick {} Hz:", BITRATE / 1e6, TICK_HZ);
    for t in traffic.iter().filter(|t| t.count > 0) {
        println!(
            "  {:>14} x{} dlc {} {:>3} bits  {:>7.1} kbit/s  {:>6.2} %",
            t.message.name,
            t.count,
            t.message.dlc,
            frame_bits(t.message.dlc),
            t.bits_per_second() / 1e3,
            t.bits_per_second() / BITRATE * 100.0
        );
    }
    let load = bus_load(traffic, BITRATE);
    println!("  total {:.2} %", load * 100.0);
    load
}

#[test]
fn formula_values_of_the_frames_in_use() {
    // 47 + 8n + floor((34 + 8n - 1) / 4), by hand.
    assert_eq!(frame_bits(4), 47 + 32 + 16);
    assert_eq!(frame_bits(6), 47 + 48 + 20);
    assert_eq!(frame_bits(7), 47 + 56 + 22);
    assert_eq!(frame_bits(8), 47 + 64 + 24);
}

#[test]
fn control_schedules_stay_below_half_the_bus() {
    let rp = print(
        "RP arm, hybrid force/velocity (Ex. 3)",
        &rp_hybrid_schedule(),
    );
    // 2 x 115 + 95 + 125 bits per tick at 1 kHz, 135 bits at 100 Hz and at 10 Hz.
    let by_hand = (2.0 * 115.0 + 95.0 + 125.0) * 1000.0 + 135.0 * 100.0 + 135.0 * 10.0;
    assert!((rp - by_hand / 1e6).abs() < 1e-6, "{rp}");
    assert!(rp < 0.5);
    let rrp = print("RRP arm, self-motion (Ex. 1)", &rrp_schedule());
    let by_hand = (3.0 * 115.0 + 125.0) * 1000.0 + 135.0 * 10.0;
    assert!((rrp - by_hand / 1e6).abs() < 1e-6, "{rrp}");
    assert!(rrp < 0.5);
}
