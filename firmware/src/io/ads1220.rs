//! Driver for an ADS1220-class 24-bit delta-sigma ADC on SPI reading a strain-gauge force
//! sensor (the bridge on AIN1/AIN2), generic over `embedded_hal::spi::SpiDevice` and a
//! data-ready `embedded_hal::digital::InputPin`.
//!
//! Register map and command set as in the TI ADS1220 datasheet (SBAS501, section 8.5
//! "Programming": table "Command Definitions" and section 8.6 "Register Map"):
//!
//! | command     | code        | what it does                                          |
//! |-------------|-------------|-------------------------------------------------------|
//! | RESET       | `0000 011x` | reset to power-on state, registers 00h                |
//! | START/SYNC  | `0000 100x` | start (continuous mode: restart) conversions          |
//! | POWERDOWN   | `0000 001x` | enter power-down                                      |
//! | RDATA       | `0001 xxxx` | read the latest 24-bit result                         |
//! | RREG        | `0010 rrnn` | read nn + 1 registers from address rr                 |
//! | WREG        | `0100 rrnn` | write nn + 1 registers from address rr                |
//!
//! Configuration registers (all 00h after reset):
//! - reg 0: `MUX[3:0] GAIN[2:0] PGA_BYPASS` (MUX 0011 = AINP AIN1, AINN AIN2; GAIN 1..128 as
//!   000..111);
//! - reg 1: `DR[2:0] MODE[1:0] CM TS BCS` (DR 000..110 = 20, 45, 90, 175, 330, 600, 1000 SPS in
//!   normal mode, doubled in turbo mode; MODE 00 normal, 01 duty-cycle, 10 turbo; CM 1 =
//!   continuous conversion);
//! - reg 2: `VREF[1:0] 50/60[1:0] PSW IDAC[2:0]` (VREF 00 internal 2.048 V, 01 REFP0/REFN0,
//!   10 AIN0/REFP1 and AIN3/REFN1, 11 AVDD - AVSS; PSW closes the low-side bridge switch);
//! - reg 3: `I1MUX[2:0] I2MUX[2:0] DRDYM 0`.
//!
//! Data: 24 bits, MSB first, two's complement; an input at or beyond full scale
//! (+-V_REF / gain) clips to 7FFFFFh / 800000h. SPI mode 1 (CPOL 0, CPHA 1), SCLK period at
//! least 150 ns. After RESET the device needs 50 us + 32 t_CLK before the next command.
//! DRDY goes low when a new result is ready and returns high on the next read.
//!
//! Staleness is measured on a caller-supplied monotonic clock in microseconds (`now_us`), so the
//! driver needs no timer of its own and tests control time exactly.
use core::fmt;

use embedded_hal::digital::InputPin;
use embedded_hal::spi::{Operation, SpiDevice};

use crate::control::hybrid::ForceSample;
use crate::error::{finite, positive, ModelError};

/// SPI mode of the ADS1220: CPOL = 0, CPHA = 1 (data sampled on the falling SCLK edge).
pub const SPI_MODE: embedded_hal::spi::Mode = embedded_hal::spi::MODE_1;

/// Highest SCLK the datasheet allows (t_SCLK >= 150 ns), Hz.
pub const MAX_SCLK_HZ: u32 = 6_666_666;

/// Wait after RESET before the next command, ns: 50 us + 32 t_CLK at the 4.096 MHz internal
/// oscillator (7.8 us), rounded up.
pub const RESET_DELAY_NS: u32 = 60_000;

/// Largest positive 24-bit code (+full scale, 7FFFFFh).
pub const CODE_MAX: i32 = 0x7F_FFFF;

/// Most negative 24-bit code (-full scale, 800000h).
pub const CODE_MIN: i32 = -0x80_0000;

/// Command bytes (datasheet "Command Definitions").
pub mod cmd {
    /// RESET, `0000 011x`.
    pub const RESET: u8 = 0x06;
    /// START/SYNC, `0000 100x`.
    pub const START: u8 = 0x08;
    /// POWERDOWN, `0000 001x`.
    pub const POWERDOWN: u8 = 0x02;
    /// RDATA, `0001 xxxx`.
    pub const RDATA: u8 = 0x10;
    /// RREG base, `0010 rrnn`.
    pub const RREG: u8 = 0x20;
    /// WREG base, `0100 rrnn`.
    pub const WREG: u8 = 0x40;

    /// RREG/WREG opcode for `count` (1..=4) registers starting at `start` (0..=3): `base | rr << 2
    /// | (count - 1)`. Out-of-range arguments are masked to their 2-bit fields.
    pub const fn reg_op(base: u8, start: u8, count: u8) -> u8 {
        base | ((start & 0b11) << 2) | (count.wrapping_sub(1) & 0b11)
    }
}

/// Input multiplexer MUX[3:0] of register 0 (AINP / AINN).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Mux {
    /// AIN0 / AIN1.
    Ain0Ain1 = 0b0000,
    /// AIN0 / AIN2.
    Ain0Ain2 = 0b0001,
    /// AIN0 / AIN3.
    Ain0Ain3 = 0b0010,
    /// AIN1 / AIN2: the strain-gauge bridge of this board.
    #[default]
    Ain1Ain2 = 0b0011,
    /// AIN1 / AIN3.
    Ain1Ain3 = 0b0100,
    /// AIN2 / AIN3.
    Ain2Ain3 = 0b0101,
    /// AIN1 / AIN0.
    Ain1Ain0 = 0b0110,
    /// AIN3 / AIN2.
    Ain3Ain2 = 0b0111,
    /// (V_REFP - V_REFN) / 4 monitor.
    RefMonitor = 0b1100,
    /// (AVDD - AVSS) / 4 monitor.
    SupplyMonitor = 0b1101,
    /// AINP and AINN shorted to (AVDD + AVSS) / 2 (offset measurement).
    Shorted = 0b1110,
}

/// PGA gain GAIN[2:0] of register 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Gain {
    /// x1.
    G1 = 0b000,
    /// x2.
    G2 = 0b001,
    /// x4.
    G4 = 0b010,
    /// x8.
    G8 = 0b011,
    /// x16.
    G16 = 0b100,
    /// x32.
    G32 = 0b101,
    /// x64.
    G64 = 0b110,
    /// x128 (a 2 mV/V bridge at 5 V excitation gives 10 mV, about 60 % of full scale).
    #[default]
    G128 = 0b111,
}

impl Gain {
    /// The gain factor (1..=128).
    pub const fn factor(self) -> u8 {
        1 << (self as u8)
    }
}

/// Data-rate code DR[2:0] of register 1 (rates for normal mode; turbo mode doubles them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum DataRate {
    /// 20 SPS (the only rate with the 50/60 Hz FIR).
    Sps20 = 0b000,
    /// 45 SPS.
    Sps45 = 0b001,
    /// 90 SPS.
    Sps90 = 0b010,
    /// 175 SPS.
    Sps175 = 0b011,
    /// 330 SPS.
    Sps330 = 0b100,
    /// 600 SPS.
    Sps600 = 0b101,
    /// 1000 SPS: one sample per 1 kHz control tick.
    #[default]
    Sps1000 = 0b110,
}

/// Operating mode MODE[1:0] of register 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum OperatingMode {
    /// Normal mode (256 kHz modulator).
    #[default]
    Normal = 0b00,
    /// Duty-cycle mode (a quarter of the normal rate, low power).
    DutyCycle = 0b01,
    /// Turbo mode (512 kHz modulator, twice the normal rate).
    Turbo = 0b10,
}

impl DataRate {
    /// Output data rate in samples per second in `mode`.
    pub fn samples_per_second(self, mode: OperatingMode) -> f32 {
        let normal = match self {
            Self::Sps20 => 20.0,
            Self::Sps45 => 45.0,
            Self::Sps90 => 90.0,
            Self::Sps175 => 175.0,
            Self::Sps330 => 330.0,
            Self::Sps600 => 600.0,
            Self::Sps1000 => 1000.0,
        };
        match mode {
            OperatingMode::Normal => normal,
            OperatingMode::DutyCycle => normal * 0.25,
            OperatingMode::Turbo => normal * 2.0,
        }
    }
}

/// Voltage reference VREF[1:0] of register 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Vref {
    /// Internal 2.048 V reference.
    Internal = 0b00,
    /// External reference on REFP0/REFN0: the bridge excitation, ratiometric.
    #[default]
    Refp0 = 0b01,
    /// External reference on AIN0/REFP1, AIN3/REFN1.
    Refp1 = 0b10,
    /// Analog supply AVDD - AVSS.
    Supply = 0b11,
}

/// 50/60 Hz FIR rejection 50/60[1:0] of register 2 (only effective at 20 SPS normal mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum MainsFilter {
    /// No FIR.
    #[default]
    Off = 0b00,
    /// Simultaneous 50 and 60 Hz rejection.
    Both = 0b01,
    /// 50 Hz rejection.
    Hz50 = 0b10,
    /// 60 Hz rejection.
    Hz60 = 0b11,
}

/// Converter configuration: the four configuration registers plus the stale-sample age.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ads1220Config {
    /// Input pair (default AIN1/AIN2).
    pub mux: Mux,
    /// PGA gain (default 128).
    pub gain: Gain,
    /// Bypass the PGA (only allowed for gains 1, 2, 4; default false).
    pub pga_bypass: bool,
    /// Data rate (default 1000 SPS).
    pub data_rate: DataRate,
    /// Operating mode (default normal).
    pub mode: OperatingMode,
    /// Continuous conversion (default true; false = single shot, START per sample).
    pub continuous: bool,
    /// Reference (default REFP0/REFN0, ratiometric to the bridge excitation).
    pub vref: Vref,
    /// 50/60 Hz FIR (default off).
    pub mains_filter: MainsFilter,
    /// Close the low-side power switch PSW (bridge excitation switched by the ADC; default true).
    pub low_side_switch: bool,
    /// Longest time without a fresh sample before [`Ads1220Error::Stale`], us (default 3000 us,
    /// three samples at 1000 SPS), > 0.
    pub max_age_us: u32,
}

impl Default for Ads1220Config {
    /// AIN1/AIN2, gain 128, 1000 SPS normal, continuous, REFP0/REFN0, FIR off, PSW closed,
    /// stale after 3 ms.
    fn default() -> Self {
        Self {
            mux: Mux::Ain1Ain2,
            gain: Gain::G128,
            pga_bypass: false,
            data_rate: DataRate::Sps1000,
            mode: OperatingMode::Normal,
            continuous: true,
            vref: Vref::Refp0,
            mains_filter: MainsFilter::Off,
            low_side_switch: true,
            max_age_us: 3000,
        }
    }
}

impl Ads1220Config {
    /// Checks the fields: PGA bypass only with gains 1, 2, 4 (datasheet, "PGA"), `max_age_us` > 0.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.pga_bypass && self.gain.factor() > 4 {
            return Err(ModelError::InvalidParameter {
                name: "pga_bypass",
                value: f32::from(self.gain.factor()),
                expected: "gain 1, 2 or 4 when the PGA is bypassed",
            });
        }
        if self.max_age_us == 0 {
            return Err(ModelError::InvalidParameter {
                name: "max_age_us",
                value: 0.0,
                expected: "> 0 us",
            });
        }
        Ok(())
    }

    /// The four configuration register bytes (reg 0..=3), laid out as in the module docs.
    pub fn registers(&self) -> [u8; 4] {
        let r0 = (self.mux as u8) << 4 | (self.gain as u8) << 1 | u8::from(self.pga_bypass);
        let r1 =
            (self.data_rate as u8) << 5 | (self.mode as u8) << 3 | u8::from(self.continuous) << 2;
        let r2 = (self.vref as u8) << 6
            | (self.mains_filter as u8) << 4
            | u8::from(self.low_side_switch) << 3;
        [r0, r1, r2, 0x00]
    }
}

/// Linear calibration of the force sensor: lambda = (code - offset_counts) * newtons_per_count,
/// with the sign of seed (12) (the normal force on the guide) chosen by the sign of
/// `newtons_per_count`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    offset_counts: i32,
    newtons_per_count: f32,
    max_abs_newtons: f32,
}

impl Calibration {
    /// A validated calibration: `offset_counts` inside the 24-bit code range, `newtons_per_count`
    /// finite and non-zero, `max_abs_newtons` (the sensor's rated range; larger readings are
    /// [`Ads1220Error::OutOfRange`]) finite and > 0.
    pub fn new(
        offset_counts: i32,
        newtons_per_count: f32,
        max_abs_newtons: f32,
    ) -> Result<Self, ModelError> {
        if !(CODE_MIN..=CODE_MAX).contains(&offset_counts) {
            #[allow(clippy::cast_precision_loss)] // only shown in the error
            return Err(ModelError::InvalidParameter {
                name: "offset_counts",
                value: offset_counts as f32,
                expected: "a 24-bit code in [-8388608, 8388607]",
            });
        }
        finite("newtons_per_count", newtons_per_count)?;
        if newtons_per_count == 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "newtons_per_count",
                value: newtons_per_count,
                expected: "a non-zero scale",
            });
        }
        positive("max_abs_newtons", max_abs_newtons)?;
        Ok(Self {
            offset_counts,
            newtons_per_count,
            max_abs_newtons,
        })
    }

    /// Two-point calibration: codes `code_0`, `code_1` read under known forces `f_0`, `f_1` (N)
    /// (e.g. no load and a reference weight). Refuses equal codes or non-finite forces.
    /// Computes in f64 (soft-float on the M4F): a commissioning step, not for the control path.
    pub fn from_two_points(
        code_0: i32,
        f_0: f32,
        code_1: i32,
        f_1: f32,
        max_abs_newtons: f32,
    ) -> Result<Self, ModelError> {
        finite("f_0", f_0)?;
        finite("f_1", f_1)?;
        let dc = i64::from(code_1) - i64::from(code_0);
        if dc == 0 {
            #[allow(clippy::cast_precision_loss)] // only shown in the error
            return Err(ModelError::InvalidParameter {
                name: "code_1",
                value: code_1 as f32,
                expected: "a code different from code_0",
            });
        }
        #[allow(clippy::cast_precision_loss)] // |dc| < 2^25, exact enough in f64
        let k = (f64::from(f_1) - f64::from(f_0)) / dc as f64;
        // offset = code_0 - f_0 / k, rounded to the nearest count.
        let offset = f64::from(code_0) - f64::from(f_0) / k;
        if !offset.is_finite() || offset < f64::from(CODE_MIN) || offset > f64::from(CODE_MAX) {
            #[allow(clippy::cast_possible_truncation)] // only shown in the error
            return Err(ModelError::InvalidParameter {
                name: "offset_counts",
                value: offset as f32,
                expected: "a 24-bit code in [-8388608, 8388607]",
            });
        }
        #[allow(clippy::cast_possible_truncation)] // range checked above
        let offset = libm::round(offset) as i32;
        #[allow(clippy::cast_possible_truncation)] // a force scale, f32 is the firmware's width
        Self::new(offset, k as f32, max_abs_newtons)
    }

    /// Zero-load offset, counts.
    pub fn offset_counts(&self) -> i32 {
        self.offset_counts
    }

    /// Scale, N per count.
    pub fn newtons_per_count(&self) -> f32 {
        self.newtons_per_count
    }

    /// Rated range, N.
    pub fn max_abs_newtons(&self) -> f32 {
        self.max_abs_newtons
    }

    /// Force of a code, N (no range check).
    pub fn newtons(&self, code: i32) -> f32 {
        // Difference of two 24-bit values fits 25 bits: exact in i32 and in f32 up to 2^24.
        #[allow(clippy::cast_precision_loss)]
        let counts = code.saturating_sub(self.offset_counts) as f32;
        counts * self.newtons_per_count
    }
}

/// Sign-extends a 24-bit two's-complement result, MSB first, to i32.
pub fn code_from_bytes(b: [u8; 3]) -> i32 {
    let [msb, mid, lsb] = b;
    // Put the 24 bits in the top of an i32 and shift back arithmetically.
    i32::from_be_bytes([msb, mid, lsb, 0]) >> 8
}

/// Why a read or the initialisation failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ads1220Error<S, P> {
    /// The SPI device failed.
    Spi(S),
    /// Reading the DRDY pin failed.
    Drdy(P),
    /// The configuration read back after WREG differs (ADC missing, wiring, or SPI mode).
    ConfigMismatch {
        /// Register index 0..=3.
        register: u8,
        /// Byte written.
        wrote: u8,
        /// Byte read back.
        read: u8,
    },
    /// The code is at a full-scale clip (7FFFFFh or 800000h): input beyond +-V_REF / gain.
    Saturated {
        /// The code read.
        code: i32,
    },
    /// The scaled force is beyond the calibration's rated range.
    OutOfRange {
        /// The code read.
        code: i32,
        /// The force it scales to, N.
        newtons: f32,
    },
    /// No fresh valid sample for longer than `max_age_us`.
    Stale {
        /// Time since the last fresh valid sample (or since initialisation), us.
        age_us: u64,
        /// The configured limit, us.
        max_age_us: u32,
    },
    /// [`Ads1220::poll`] before a successful [`Ads1220::init`].
    NotInitialised,
}

/// The kind of an [`Ads1220Error`] without its payload (for logs and fault counters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Ads1220ErrorKind {
    /// [`Ads1220Error::Spi`].
    Spi,
    /// [`Ads1220Error::Drdy`].
    Drdy,
    /// [`Ads1220Error::ConfigMismatch`].
    ConfigMismatch,
    /// [`Ads1220Error::Saturated`].
    Saturated,
    /// [`Ads1220Error::OutOfRange`].
    OutOfRange,
    /// [`Ads1220Error::Stale`].
    Stale,
    /// [`Ads1220Error::NotInitialised`].
    NotInitialised,
}

impl<S, P> Ads1220Error<S, P> {
    /// The kind of this error.
    pub fn kind(&self) -> Ads1220ErrorKind {
        match self {
            Self::Spi(_) => Ads1220ErrorKind::Spi,
            Self::Drdy(_) => Ads1220ErrorKind::Drdy,
            Self::ConfigMismatch { .. } => Ads1220ErrorKind::ConfigMismatch,
            Self::Saturated { .. } => Ads1220ErrorKind::Saturated,
            Self::OutOfRange { .. } => Ads1220ErrorKind::OutOfRange,
            Self::Stale { .. } => Ads1220ErrorKind::Stale,
            Self::NotInitialised => Ads1220ErrorKind::NotInitialised,
        }
    }
}

impl<S: fmt::Debug, P: fmt::Debug> fmt::Display for Ads1220Error<S, P> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Spi(e) => write!(f, "ADS1220 SPI error: {e:?}"),
            Self::Drdy(e) => write!(f, "ADS1220 DRDY pin error: {e:?}"),
            Self::ConfigMismatch {
                register,
                wrote,
                read,
            } => write!(
                f,
                "ADS1220 register {register} reads {read:#04x} after writing {wrote:#04x}"
            ),
            Self::Saturated { code } => write!(f, "ADS1220 code {code:#08x} is at full scale"),
            Self::OutOfRange { code, newtons } => {
                write!(
                    f,
                    "ADS1220 code {code} scales to {newtons} N, beyond the rated range"
                )
            }
            Self::Stale { age_us, max_age_us } => write!(
                f,
                "ADS1220: no fresh sample for {age_us} us (limit {max_age_us} us)"
            ),
            Self::NotInitialised => write!(f, "ADS1220 not initialised"),
        }
    }
}

/// One force reading: the latest valid sample and how old it is.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LoadCellReading {
    /// Measured normal force lambda, N (sign of seed (12) via the calibration).
    pub newtons: f32,
    /// Raw 24-bit code.
    pub code: i32,
    /// Counter of valid samples (wrapping); advances once per fresh sample.
    pub seq: u32,
    /// Time since that sample was read, us.
    pub age_us: u64,
    /// The sample was read by this call.
    pub fresh: bool,
}

impl LoadCellReading {
    /// The sample as the hybrid controller's force input (lambda_meas for
    /// [`crate::control::hybrid::LambdaSource::Sensor`], seed Ex. 3 c).
    pub fn sample(&self) -> ForceSample {
        ForceSample {
            lambda: self.newtons,
            seq: self.seq,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Last {
    newtons: f32,
    code: i32,
    at_us: u64,
}

/// The ADS1220 force-sensor driver (see the module docs).
#[derive(Debug)]
pub struct Ads1220<SPI, DRDY> {
    spi: SPI,
    drdy: DRDY,
    cfg: Ads1220Config,
    cal: Calibration,
    /// Time of the last fresh valid sample, or of the initialisation.
    since_us: Option<u64>,
    last: Option<Last>,
    seq: u32,
}

/// Result type of the driver's operations.
pub type Ads1220Result<T, SPI, DRDY> = Result<
    T,
    Ads1220Error<
        <SPI as embedded_hal::spi::ErrorType>::Error,
        <DRDY as embedded_hal::digital::ErrorType>::Error,
    >,
>;

impl<SPI: SpiDevice, DRDY: InputPin> Ads1220<SPI, DRDY> {
    /// A driver over `spi` (mode [`SPI_MODE`], at most [`MAX_SCLK_HZ`]) and the active-low
    /// `drdy` pin, with a validated configuration. No bus traffic until [`Self::init`].
    pub fn new(
        spi: SPI,
        drdy: DRDY,
        cfg: Ads1220Config,
        cal: Calibration,
    ) -> Result<Self, ModelError> {
        cfg.validate()?;
        Ok(Self {
            spi,
            drdy,
            cfg,
            cal,
            since_us: None,
            last: None,
            seq: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Ads1220Config {
        &self.cfg
    }

    /// The calibration.
    pub fn calibration(&self) -> &Calibration {
        &self.cal
    }

    /// Replaces the calibration (e.g. after a zero-load tare); keeps the sample history.
    pub fn set_calibration(&mut self, cal: Calibration) {
        self.cal = cal;
    }

    /// Gives back the SPI device and the DRDY pin.
    pub fn release(self) -> (SPI, DRDY) {
        (self.spi, self.drdy)
    }

    /// RESET, wait [`RESET_DELAY_NS`], WREG of the four registers, RREG to check them, then
    /// START/SYNC (continuous mode: conversions run from here on). `now_us` starts the stale
    /// clock.
    pub fn init(&mut self, now_us: u64) -> Ads1220Result<(), SPI, DRDY> {
        self.since_us = None;
        self.last = None;
        self.command(cmd::RESET)?;
        self.spi
            .transaction(&mut [Operation::DelayNs(RESET_DELAY_NS)])
            .map_err(Ads1220Error::Spi)?;
        let regs = self.cfg.registers();
        let [r0, r1, r2, r3] = regs;
        self.spi
            .write(&[cmd::reg_op(cmd::WREG, 0, 4), r0, r1, r2, r3])
            .map_err(Ads1220Error::Spi)?;
        let mut back = [0u8; 4];
        self.spi
            .transaction(&mut [
                Operation::Write(&[cmd::reg_op(cmd::RREG, 0, 4)]),
                Operation::Read(&mut back),
            ])
            .map_err(Ads1220Error::Spi)?;
        for (register, (&wrote, &read)) in (0u8..).zip(regs.iter().zip(back.iter())) {
            if wrote != read {
                return Err(Ads1220Error::ConfigMismatch {
                    register,
                    wrote,
                    read,
                });
            }
        }
        self.command(cmd::START)?;
        self.since_us = Some(now_us);
        Ok(())
    }

    /// Sends one command byte.
    fn command(&mut self, op: u8) -> Ads1220Result<(), SPI, DRDY> {
        self.spi.write(&[op]).map_err(Ads1220Error::Spi)
    }

    /// RDATA and the 24-bit result, sign-extended.
    pub fn read_code(&mut self) -> Ads1220Result<i32, SPI, DRDY> {
        let mut b = [0u8; 3];
        self.spi
            .transaction(&mut [Operation::Write(&[cmd::RDATA]), Operation::Read(&mut b)])
            .map_err(Ads1220Error::Spi)?;
        Ok(code_from_bytes(b))
    }

    /// DRDY is low: a new result is waiting.
    pub fn data_ready(&mut self) -> Ads1220Result<bool, SPI, DRDY> {
        self.drdy.is_low().map_err(Ads1220Error::Drdy)
    }

    /// One poll at `now_us` (monotonic, us): reads a new sample when DRDY is low, then returns
    /// the latest valid reading (`fresh` tells whether it was read now), or `Ok(None)` before the
    /// first sample while still within `max_age_us` of [`Self::init`].
    ///
    /// Errors: [`Ads1220Error::Saturated`] / [`Ads1220Error::OutOfRange`] for an invalid new
    /// sample (the previous one is not refreshed by it, so a sensor that stays invalid also
    /// becomes stale), [`Ads1220Error::Stale`] when the last valid sample (or the
    /// initialisation) is older than `max_age_us`, SPI/DRDY errors as they come.
    /// In single-shot mode a START is sent after each read.
    pub fn poll(&mut self, now_us: u64) -> Ads1220Result<Option<LoadCellReading>, SPI, DRDY> {
        let mut since = self.since_us.ok_or(Ads1220Error::NotInitialised)?;
        let mut fresh = false;
        if self.data_ready()? {
            let code = self.read_code()?;
            if !self.cfg.continuous {
                self.command(cmd::START)?;
            }
            if code >= CODE_MAX || code <= CODE_MIN {
                return Err(Ads1220Error::Saturated { code });
            }
            let newtons = self.cal.newtons(code);
            if newtons.is_nan() || newtons.abs() > self.cal.max_abs_newtons {
                return Err(Ads1220Error::OutOfRange { code, newtons });
            }
            self.last = Some(Last {
                newtons,
                code,
                at_us: now_us,
            });
            self.since_us = Some(now_us);
            since = now_us;
            self.seq = self.seq.wrapping_add(1);
            fresh = true;
        }
        let age_us = now_us.saturating_sub(since);
        if age_us > u64::from(self.cfg.max_age_us) {
            return Err(Ads1220Error::Stale {
                age_us,
                max_age_us: self.cfg.max_age_us,
            });
        }
        Ok(self.last.map(|l| LoadCellReading {
            newtons: l.newtons,
            code: l.code,
            seq: self.seq,
            age_us: now_us.saturating_sub(l.at_us),
            fresh,
        }))
    }
}
