//! ADS1220 force-sensor driver against mocked SPI and DRDY (embedded-hal-mock, eh1).
//!
//! Expected register bytes and command codes are written out by hand from the TI ADS1220
//! datasheet (SBAS501: "Command Definitions" and "Register Map"), not taken from the driver.
use embedded_hal::spi::{ErrorKind, ErrorType, Operation, SpiDevice};
use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction as PinTx};
use embedded_hal_mock::eh1::spi::{Mock as SpiMock, Transaction as SpiTx};
use embedded_hal_mock::eh1::MockError;
use firmware::control::hybrid::{HybridConfig, HybridController, HybridInput, LambdaSource, Law};
use firmware::io::ads1220::{
    code_from_bytes, Ads1220, Ads1220Config, Ads1220Error, Calibration, DataRate, Gain,
    MainsFilter, Mux, OperatingMode, Vref,
};
use firmware::model::rp::{RpArm, RpParams};
use nalgebra::Vector2;
use proptest::prelude::*;

/// Default registers by hand from the datasheet's bit fields:
/// reg0 = MUX 0011 (AIN1/AIN2) | GAIN 111 (128) | PGA_BYPASS 0 = 0011_1110;
/// reg1 = DR 110 (1000 SPS) | MODE 00 | CM 1 | TS 0 | BCS 0 = 1100_0100;
/// reg2 = VREF 01 (REFP0/REFN0) | 50/60 00 | PSW 1 | IDAC 000 = 0100_1000; reg3 = 0.
const DEFAULT_REGS: [u8; 4] = [0b0011_1110, 0b1100_0100, 0b0100_1000, 0x00];

/// WREG of 4 registers from 0: 0100 rrnn with rr = 00, nn = 11.
const WREG_ALL: u8 = 0b0100_0011;
/// RREG of 4 registers from 0: 0010 rrnn.
const RREG_ALL: u8 = 0b0010_0011;
const RESET: u8 = 0b0000_0110;
const START: u8 = 0b0000_1000;
const RDATA: u8 = 0b0001_0000;

fn cal() -> Calibration {
    // 1 mN per count, zero at code 1000, rated 100 N.
    Calibration::new(1000, 1.0e-3, 100.0).unwrap()
}

fn single(bytes: Vec<u8>) -> Vec<SpiTx<u8>> {
    vec![
        SpiTx::transaction_start(),
        SpiTx::write_vec(bytes),
        SpiTx::transaction_end(),
    ]
}

fn init_expectations(regs: [u8; 4], readback: [u8; 4]) -> Vec<SpiTx<u8>> {
    let mut v = single(vec![RESET]);
    v.extend([
        SpiTx::transaction_start(),
        SpiTx::delay(60_000),
        SpiTx::transaction_end(),
    ]);
    let mut w = vec![WREG_ALL];
    w.extend(regs);
    v.extend(single(w));
    v.extend([
        SpiTx::transaction_start(),
        SpiTx::write_vec(vec![RREG_ALL]),
        SpiTx::read_vec(readback.to_vec()),
        SpiTx::transaction_end(),
    ]);
    if regs == readback {
        v.extend(single(vec![START]));
    }
    v
}

fn rdata(bytes: [u8; 3]) -> Vec<SpiTx<u8>> {
    vec![
        SpiTx::transaction_start(),
        SpiTx::write_vec(vec![RDATA]),
        SpiTx::read_vec(bytes.to_vec()),
        SpiTx::transaction_end(),
    ]
}

/// Big-endian 24-bit bytes of a code in [-2^23, 2^23).
fn bytes_of(code: i32) -> [u8; 3] {
    let u = (code as u32) & 0xFF_FFFF;
    [(u >> 16) as u8, (u >> 8) as u8, u as u8]
}

/// A driver initialised at t = 0 with the default config, followed by `spi_after` and `pins`.
fn ready(
    spi_after: Vec<SpiTx<u8>>,
    pins: &[PinTx],
) -> (Ads1220<SpiMock<u8>, PinMock>, SpiMock<u8>, PinMock) {
    let mut exp = init_expectations(DEFAULT_REGS, DEFAULT_REGS);
    exp.extend(spi_after);
    let spi = SpiMock::new(&exp);
    let pin = PinMock::new(pins);
    let (s2, p2) = (spi.clone(), pin.clone());
    let mut adc = Ads1220::new(spi, pin, Ads1220Config::default(), cal()).unwrap();
    adc.init(0).unwrap();
    (adc, s2, p2)
}

#[test]
fn default_registers_match_datasheet_fields() {
    assert_eq!(Ads1220Config::default().registers(), DEFAULT_REGS);
    // AIN0/AIN1 (0000), gain 1 (000), PGA bypassed (1); 20 SPS (000), turbo (10), single shot
    // (CM 0); internal ref (00), 50 Hz FIR (10), PSW open; reg3 0.
    let c = Ads1220Config {
        mux: Mux::Ain0Ain1,
        gain: Gain::G1,
        pga_bypass: true,
        data_rate: DataRate::Sps20,
        mode: OperatingMode::Turbo,
        continuous: false,
        vref: Vref::Internal,
        mains_filter: MainsFilter::Hz50,
        low_side_switch: false,
        max_age_us: 100_000,
    };
    assert_eq!(c.registers(), [0b0000_0001, 0b0001_0000, 0b0010_0000, 0]);
    assert_eq!(
        DataRate::Sps1000.samples_per_second(OperatingMode::Turbo),
        2000.0
    );
    assert_eq!(Gain::G128.factor(), 128);
}

#[test]
fn init_sends_reset_wreg_rreg_start() {
    let (adc, mut spi, mut pin) = ready(vec![], &[]);
    drop(adc);
    spi.done();
    pin.done();
}

#[test]
fn init_refuses_a_register_that_reads_back_wrong() {
    let mut back = DEFAULT_REGS;
    back[1] = 0x00; // e.g. a chip that missed the write
    let mut spi = SpiMock::new(&init_expectations(DEFAULT_REGS, back));
    let mut pin = PinMock::new(&[]);
    let mut adc = Ads1220::new(spi.clone(), pin.clone(), Ads1220Config::default(), cal()).unwrap();
    assert_eq!(
        adc.init(0),
        Err(Ads1220Error::ConfigMismatch {
            register: 1,
            wrote: DEFAULT_REGS[1],
            read: 0
        })
    );
    // Not initialised: poll is refused without touching the bus.
    assert_eq!(adc.poll(10), Err(Ads1220Error::NotInitialised));
    spi.done();
    pin.done();
}

#[test]
fn a_read_scales_to_newtons_and_feeds_the_hybrid_controller() {
    // code 0x00C738 = 51000 -> (51000 - 1000) * 1 mN = 50 N.
    let (mut adc, mut spi, mut pin) = ready(rdata([0x00, 0xC7, 0x38]), &[PinTx::get(State::Low)]);
    let r = adc.poll(500).unwrap().unwrap();
    assert_eq!(r.code, 51_000);
    assert!((r.newtons - 50.0).abs() < 1e-4, "{}", r.newtons);
    assert!(r.fresh);
    assert_eq!(r.seq, 1);
    assert_eq!(r.age_us, 0);

    // The sample is lambda_meas of the hybrid controller with the sensor source.
    let arm = RpArm::new(RpParams::default()).unwrap();
    let l = arm.params().l;
    let cfg = HybridConfig {
        law: Law::Feedback,
        lambda_source: LambdaSource::Sensor,
        ..HybridConfig::default()
    };
    let mut ctl = HybridController::new(arm, cfg).unwrap();
    // A point on the guide: q1 = 0.3, q2 = L / (sin q1 + cos q1) (seed (20)).
    let q1 = 0.3_f32;
    let input = HybridInput {
        q: Vector2::new(q1, l / (q1.sin() + q1.cos())),
        qd: Vector2::zeros(),
        joint_seq: 1,
        u_d: 0.0,
        lambda_d: 40.0,
        force: Some(r.sample()),
    };
    let out = ctl.step(&input);
    assert_eq!(out.fault, None);
    assert_eq!(out.lambda_fb, r.newtons);
    assert!((out.e_lambda - (40.0 - r.newtons)).abs() < 1e-5);
    spi.done();
    pin.done();
}

#[test]
fn negative_codes_are_sign_extended() {
    // Two's-complement 24-bit values by hand: FFFFFFh = -1, 800001h = -(2^23 - 1),
    // FFFE00h = -512, 7FFFFEh = 2^23 - 2.
    assert_eq!(code_from_bytes([0xFF, 0xFF, 0xFF]), -1);
    assert_eq!(code_from_bytes([0x80, 0x00, 0x01]), -8_388_607);
    assert_eq!(code_from_bytes([0xFF, 0xFE, 0x00]), -512);
    assert_eq!(code_from_bytes([0x7F, 0xFF, 0xFE]), 8_388_606);
    assert_eq!(code_from_bytes([0x80, 0x00, 0x00]), -8_388_608);

    // Through the driver: FFF830h = -2000 -> (-2000 - 1000) mN = -3 N.
    let (mut adc, mut spi, mut pin) = ready(rdata([0xFF, 0xF8, 0x30]), &[PinTx::get(State::Low)]);
    let r = adc.poll(100).unwrap().unwrap();
    assert_eq!(r.code, -2000);
    assert!((r.newtons + 3.0).abs() < 1e-5, "{}", r.newtons);
    spi.done();
    pin.done();
}

proptest! {
    /// Every 24-bit pattern decodes to the value of its two's-complement reading
    /// (u - 2^24 when bit 23 is set).
    #[test]
    fn sign_extension_matches_twos_complement(u in 0u32..(1 << 24)) {
        let expect = if u & (1 << 23) != 0 { i64::from(u) - (1 << 24) } else { i64::from(u) };
        let b = [(u >> 16) as u8, (u >> 8) as u8, u as u8];
        prop_assert_eq!(i64::from(code_from_bytes(b)), expect);
    }

    /// Scaling is (code - offset) * k, checked in f64.
    #[test]
    fn scaling_is_affine(code in -8_388_607i32..8_388_607, off in -100_000i32..100_000,
                         k in 1.0e-6f32..1.0e-3) {
        let c = Calibration::new(off, k, 1.0e6).unwrap();
        let expect = (f64::from(code) - f64::from(off)) * f64::from(k);
        let got = f64::from(c.newtons(code));
        prop_assert!((got - expect).abs() <= 1e-6 * expect.abs().max(1.0), "{} vs {}", got, expect);
    }
}

#[test]
fn two_point_calibration_recovers_offset_and_scale() {
    // 0 N at code 2000, 10 N at code 12000: 1 mN per count, zero at 2000.
    let c = Calibration::from_two_points(2000, 0.0, 12_000, 10.0, 50.0).unwrap();
    assert_eq!(c.offset_counts(), 2000);
    assert!((c.newtons_per_count() - 1.0e-3).abs() < 1e-9);
    assert!((c.newtons(7000) - 5.0).abs() < 1e-5);
    // A negative slope (compression read as negative codes) works the same way.
    let c = Calibration::from_two_points(-500, 0.0, -10_500, 20.0, 50.0).unwrap();
    assert_eq!(c.offset_counts(), -500);
    assert!((c.newtons(-5500) - 10.0).abs() < 1e-5);
    assert!(Calibration::from_two_points(5, 0.0, 5, 1.0, 50.0).is_err());
    assert!(Calibration::from_two_points(0, f32::NAN, 5, 1.0, 50.0).is_err());
}

#[test]
fn invalid_configuration_and_calibration_are_refused() {
    let bad = Ads1220Config {
        pga_bypass: true,
        gain: Gain::G8,
        ..Ads1220Config::default()
    };
    assert!(bad.validate().is_err());
    let bad = Ads1220Config {
        max_age_us: 0,
        ..Ads1220Config::default()
    };
    let (mut spi, mut pin) = (SpiMock::<u8>::new(&[]), PinMock::new(&[]));
    assert!(Ads1220::new(spi.clone(), pin.clone(), bad, cal()).is_err());
    spi.done();
    pin.done();
    assert!(Calibration::new(0, 0.0, 1.0).is_err());
    assert!(Calibration::new(0, f32::INFINITY, 1.0).is_err());
    assert!(Calibration::new(0, 1e-3, 0.0).is_err());
    assert!(Calibration::new(0, 1e-3, f32::NAN).is_err());
    assert!(Calibration::new(1 << 23, 1e-3, 1.0).is_err());
    assert!(Calibration::new(-(1 << 23) - 1, 1e-3, 1.0).is_err());
    assert!(Calibration::new(-(1 << 23), 1e-3, 1.0).is_ok());
}

#[test]
fn stale_when_no_fresh_sample_within_max_age() {
    // max_age_us = 3000 (default). DRDY high at t = 1000 and 3001 (no sample since init at 0),
    // a sample at 3500, DRDY high at 5000 and 6501.
    let pins = [
        PinTx::get(State::High),
        PinTx::get(State::High),
        PinTx::get(State::Low),
        PinTx::get(State::High),
        PinTx::get(State::High),
    ];
    let (mut adc, mut spi, mut pin) = ready(rdata(bytes_of(1000 + 2500)), &pins);
    assert_eq!(adc.poll(1000), Ok(None));
    assert_eq!(
        adc.poll(3001),
        Err(Ads1220Error::Stale {
            age_us: 3001,
            max_age_us: 3000
        })
    );
    let r = adc.poll(3500).unwrap().unwrap();
    assert!(r.fresh && r.seq == 1 && (r.newtons - 2.5).abs() < 1e-5);
    let r = adc.poll(5000).unwrap().unwrap();
    assert!(!r.fresh);
    assert_eq!((r.seq, r.age_us), (1, 1500));
    assert_eq!(
        adc.poll(6501),
        Err(Ads1220Error::Stale {
            age_us: 3001,
            max_age_us: 3000
        })
    );
    spi.done();
    pin.done();
}

#[test]
fn saturated_and_out_of_range_codes_are_refused_and_do_not_refresh() {
    let mut after = rdata([0x7F, 0xFF, 0xFF]);
    after.extend(rdata([0x80, 0x00, 0x00]));
    // (201000 - 1000) mN = 200 N > rated 100 N.
    after.extend(rdata(bytes_of(201_000)));
    let pins = [
        PinTx::get(State::Low),
        PinTx::get(State::Low),
        PinTx::get(State::Low),
        PinTx::get(State::High),
    ];
    let (mut adc, mut spi, mut pin) = ready(after, &pins);
    assert_eq!(
        adc.poll(100),
        Err(Ads1220Error::Saturated { code: 0x7F_FFFF })
    );
    assert_eq!(
        adc.poll(200),
        Err(Ads1220Error::Saturated { code: -0x80_0000 })
    );
    match adc.poll(300) {
        Err(Ads1220Error::OutOfRange { code, newtons }) => {
            assert_eq!(code, 201_000);
            assert!((newtons - 200.0).abs() < 1e-3);
        }
        other => panic!("expected OutOfRange, got {other:?}"),
    }
    // None of them counted as a fresh sample: stale 3 ms after init.
    assert!(matches!(adc.poll(3100), Err(Ads1220Error::Stale { .. })));
    spi.done();
    pin.done();
}

#[test]
fn single_shot_mode_restarts_after_each_read() {
    let cfg = Ads1220Config {
        continuous: false,
        ..Ads1220Config::default()
    };
    let mut regs = DEFAULT_REGS;
    regs[1] = 0b1100_0000; // CM = 0
    let mut exp = init_expectations(regs, regs);
    exp.extend(rdata(bytes_of(1000)));
    exp.extend(single(vec![START]));
    let mut spi = SpiMock::new(&exp);
    let mut pin = PinMock::new(&[PinTx::get(State::Low)]);
    let mut adc = Ads1220::new(spi.clone(), pin.clone(), cfg, cal()).unwrap();
    adc.init(0).unwrap();
    let r = adc.poll(50).unwrap().unwrap();
    assert_eq!(r.newtons, 0.0);
    spi.done();
    pin.done();
}

/// An SPI device whose every transaction fails.
struct BrokenSpi;

impl ErrorType for BrokenSpi {
    type Error = ErrorKind;
}

impl SpiDevice for BrokenSpi {
    fn transaction(&mut self, _ops: &mut [Operation<'_, u8>]) -> Result<(), ErrorKind> {
        Err(ErrorKind::ModeFault)
    }
}

#[test]
fn spi_and_pin_errors_propagate() {
    let mut pin = PinMock::new(&[]);
    let mut adc = Ads1220::new(BrokenSpi, pin.clone(), Ads1220Config::default(), cal()).unwrap();
    assert_eq!(adc.init(0), Err(Ads1220Error::Spi(ErrorKind::ModeFault)));
    pin.done();

    // A failing DRDY read.
    let err = MockError::Io(std::io::ErrorKind::NotConnected);
    let (mut adc, mut spi, mut pin) = ready(vec![], &[PinTx::get(State::Low).with_error(err)]);
    assert!(matches!(adc.poll(10), Err(Ads1220Error::Drdy(_))));
    spi.done();
    pin.done();
}

/// An SPI device that works for `ok` transactions and fails afterwards.
struct FailAfter<D> {
    inner: D,
    ok: usize,
}

impl<D: SpiDevice> ErrorType for FailAfter<D> {
    type Error = ErrorKind;
}

impl<D: SpiDevice> SpiDevice for FailAfter<D> {
    fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), ErrorKind> {
        if self.ok == 0 {
            return Err(ErrorKind::Overrun);
        }
        self.ok -= 1;
        self.inner.transaction(ops).map_err(|_| ErrorKind::Other)
    }
}

#[test]
fn spi_error_on_a_data_read_propagates() {
    // Five init transactions succeed on the mock, the RDATA one fails.
    let mut spi = SpiMock::new(&init_expectations(DEFAULT_REGS, DEFAULT_REGS));
    let mut pin = PinMock::new(&[PinTx::get(State::Low)]);
    let dev = FailAfter {
        inner: spi.clone(),
        ok: 5,
    };
    let mut adc = Ads1220::new(dev, pin.clone(), Ads1220Config::default(), cal()).unwrap();
    adc.init(0).unwrap();
    assert_eq!(adc.poll(10), Err(Ads1220Error::Spi(ErrorKind::Overrun)));
    spi.done();
    pin.done();
}
