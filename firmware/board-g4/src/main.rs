//! `firmware::node` on a B-G431B-ESC1 (STM32G431CB, 8 MHz crystal, 170 MHz core): the RP
//! hybrid force/velocity controller of seed Ex. 3 as a CAN node.
//!
//! - FDCAN1 in CAN FD mode, 1 Mbit/s arbitration and 5 Mbit/s data with bit-rate switch (PA11
//!   RX, PB9 TX; protocol v2, docs/protocol.md) behind `embedded_can::nb::Can`
//!   ([`can::FdCanBus`]); the node receives `JointState` frames and sends `TorqueCommand`,
//!   telemetry and heartbeat frames (docs/protocol.md).
//! - A timer-driven tick (embassy-time on TIM2, [`TICK_US`]) services the node: the control step
//!   runs once per complete joint sample set, the node's own watchdog trips on missing samples.
//! - The independent watchdog (IWDG, [`IWDG_TIMEOUT_US`]) is fed once per tick: a stuck loop
//!   resets the MCU (the power-stage enable line has an external pull-down, docs/board.md).
//! - The ADS1220 strain-gauge ADC on SPI3 (`firmware::io::ads1220`) is polled every tick; its
//!   readings reach the node through its force input port (`firmware::io::LocalForce`, a
//!   `firmware::node::ForceInput`), so lambda_meas needs no CAN force sensor.
//! - The power-stage enable pin (`firmware::io::PowerStage`) is armed and enabled on entry into
//!   Run (an explicit ModeCommand), disabled on leaving Run, tripped on any node fault.
//! - defmt logs over RTT (`probe-rs run`), the green LED LD2 (PC6) shows the state.
//! - The configuration store (`firmware::persist`) in the last flash pages ([`store`]): the
//!   saved configuration is loaded at boot through the node's set path (a refused record keeps
//!   the defaults and latches `StoredConfig`); `ConfigSave` / `ConfigErase` are carried out
//!   after the tick that received them.
#![no_std]
#![no_main]

mod can;
mod status;
mod store;

use embassy_executor::Spawner;
use embassy_stm32::can::{
    filter::{StandardFilter, StandardFilterSlot},
    BufferedCanFd, CanConfigurator, IT0InterruptHandler, IT1InterruptHandler, RxFdBuf, TxFdBuf,
};
use embassy_stm32::gpio::{Input, Level, Output, Pull, Speed};
use embassy_stm32::peripherals::{FDCAN1, SPI3};
use embassy_stm32::spi::{self, Spi};
use embassy_stm32::time::Hertz;
use embassy_stm32::wdg::IndependentWatchdog;
use embassy_stm32::{bind_interrupts, rcc, Config};
use embassy_time::{Delay, Duration, Instant, Ticker};
use embedded_hal_bus::spi::ExclusiveDevice;
use firmware::control::hybrid::HybridConfig;
use firmware::io::ads1220::{self, Ads1220, Ads1220Config, Calibration};
use firmware::io::{LocalForce, PowerStage};
use firmware::model::rp::RpParams;
use firmware::node::{Clock, ControllerNode, NodeConfig, RpRobot};
use firmware::persist::{self, ConfigStore, Loaded};
use firmware::protocol::{NodeState, Topology};
use static_cell::StaticCell;
use {defmt_rtt as _, panic_probe as _};

use crate::can::FdCanBus;
use crate::status::{fault_name, state_name, Led};
use crate::store::{Watchdog, WatchedFlash, CONFIG_STORE};

/// Tick period, us: twice per 1 ms control period, so a joint sample set waits at most half a
/// period for its control step.
pub const TICK_US: u64 = 500;

/// IWDG timeout, us (100 ticks): above one flash page erase (about 22 ms, during which the
/// CPU stalls; the store pets the IWDG before each flash operation, [`store`]).
pub const IWDG_TIMEOUT_US: u32 = 50_000;

/// CAN FD arbitration (nominal) bit rate: the protocol's bus-load figures assume 1 Mbit/s
/// (`firmware::protocol::bus_load::NOMINAL_BITRATE`).
pub const CAN_BITRATE: u32 = 1_000_000;

/// CAN FD data-phase bit rate (bit-rate switch), 5 Mbit/s (`bus_load::DATA_BITRATE`); the
/// transceiver delay compensation is on, as ST recommends above 1 Mbit/s.
pub const CAN_DATA_BITRATE: u32 = 5_000_000;

// The board runs the bus the protocol's bus-load figures assume.
const _: () = assert!(
    CAN_BITRATE as f32 == firmware::protocol::bus_load::NOMINAL_BITRATE
        && CAN_DATA_BITRATE as f32 == firmware::protocol::bus_load::DATA_BITRATE
);

/// SPI clock of the ADS1220 (at most `ads1220::MAX_SCLK_HZ`).
pub const ADC_SCLK_HZ: u32 = 4_000_000;

/// Force-sensor calibration: zero-load offset (counts), scale (N per count), rated range (N).
/// Placeholder for a 2 mV/V, 500 N load cell at gain 128 on a ratiometric 5 V reference:
/// full scale 2^23 counts = V_REF / 128 = 39 mV = 19.5 mV/V, so 500 N (2 mV/V) = 860 000 counts.
/// Replace with the two-point calibration of the actual sensor (docs/board.md).
const CAL_OFFSET_COUNTS: i32 = 0;
const CAL_NEWTONS_PER_COUNT: f32 = 500.0 / 860_000.0;
const CAL_MAX_ABS_NEWTONS: f32 = 500.0;

bind_interrupts!(struct Irqs {
    FDCAN1_IT0 => IT0InterruptHandler<FDCAN1>;
    FDCAN1_IT1 => IT1InterruptHandler<FDCAN1>;
});

static CAN_TX: StaticCell<TxFdBuf<8>> = StaticCell::new();
static CAN_RX: StaticCell<RxFdBuf<32>> = StaticCell::new();

/// The node's clock: embassy-time's monotonic microseconds (TIM2).
struct BoardClock;

impl Clock for BoardClock {
    fn now_us(&self) -> u64 {
        Instant::now().as_micros()
    }
}

/// HSE 8 MHz -> PLL (/2 x85) 340 MHz VCO -> R /2 = 170 MHz SYSCLK, boost mode; FDCAN on PCLK1
/// (170 MHz, an exact divisor of 1 Mbit/s).
fn clocks() -> Config {
    let mut c = Config::default();
    c.rcc.hse = Some(rcc::Hse {
        freq: Hertz(8_000_000),
        mode: rcc::HseMode::Oscillator,
    });
    c.rcc.pll = Some(rcc::Pll {
        source: rcc::PllSource::HSE,
        prediv: rcc::PllPreDiv::DIV2,
        mul: rcc::PllMul::MUL85,
        divp: None,
        divq: None,
        divr: Some(rcc::PllRDiv::DIV2),
    });
    c.rcc.sys = rcc::Sysclk::PLL1_R;
    c.rcc.boost = true;
    c.rcc.mux.fdcansel = rcc::mux::Fdcansel::PCLK1;
    c
}

type AdcSpi = ExclusiveDevice<
    Spi<'static, embassy_stm32::mode::Blocking, spi::mode::Master>,
    Output<'static>,
    Delay,
>;
type Adc = Ads1220<AdcSpi, Input<'static>>;

/// SPI3 (PB3 SCK, PB4 MISO, PB5 MOSI), CS on PB6, DRDY on PB7; `None` (logged) when the
/// converter does not answer or reads back a wrong configuration.
fn force_sensor(
    spi3: embassy_stm32::Peri<'static, SPI3>,
    sck: embassy_stm32::Peri<'static, embassy_stm32::peripherals::PB3>,
    miso: embassy_stm32::Peri<'static, embassy_stm32::peripherals::PB4>,
    mosi: embassy_stm32::Peri<'static, embassy_stm32::peripherals::PB5>,
    cs: embassy_stm32::Peri<'static, embassy_stm32::peripherals::PB6>,
    drdy: embassy_stm32::Peri<'static, embassy_stm32::peripherals::PB7>,
) -> Option<Adc> {
    let mut cfg = spi::Config::default();
    cfg.mode = spi::MODE_1; // = ads1220::SPI_MODE (CPOL 0, CPHA 1)
    cfg.frequency = Hertz(ADC_SCLK_HZ.min(ads1220::MAX_SCLK_HZ));
    let bus = Spi::new_blocking(spi3, sck, mosi, miso, cfg);
    let cs = Output::new(cs, Level::High, Speed::VeryHigh);
    let Ok(dev) = ExclusiveDevice::new(bus, cs, Delay);
    let drdy = Input::new(drdy, Pull::Up);
    let cal = match Calibration::new(
        CAL_OFFSET_COUNTS,
        CAL_NEWTONS_PER_COUNT,
        CAL_MAX_ABS_NEWTONS,
    ) {
        Ok(c) => c,
        Err(_) => {
            defmt::error!("force sensor: invalid calibration constants");
            return None;
        }
    };
    let mut adc = match Ads1220::new(dev, drdy, Ads1220Config::default(), cal) {
        Ok(a) => a,
        Err(_) => {
            defmt::error!("force sensor: invalid ADS1220 configuration");
            return None;
        }
    };
    match adc.init(Instant::now().as_micros()) {
        Ok(()) => {
            defmt::info!(
                "force sensor: ADS1220 configured {=[u8]:#04x}",
                Ads1220Config::default().registers()
            );
            Some(adc)
        }
        Err(e) => {
            defmt::warn!(
                "force sensor: ADS1220 init failed ({}), running without local lambda_meas",
                e.kind()
            );
            None
        }
    }
}

#[embassy_executor::main]
async fn main(_spawner: Spawner) {
    let p = embassy_stm32::init(clocks());
    // Power stage off before anything else.
    let mut power = PowerStage::new(Output::new(p.PA15, Level::Low, Speed::Low));
    let mut led = Led::new(Output::new(p.PC6, Level::Low, Speed::Low));
    let iwdg: Watchdog =
        core::cell::RefCell::new(IndependentWatchdog::new(p.IWDG, IWDG_TIMEOUT_US));
    iwdg.borrow_mut().unleash();
    defmt::info!(
        "board-g4: protocol v{=u8}, tick {=u64} us, IWDG {=u32} us",
        firmware::protocol::PROTOCOL_VERSION,
        TICK_US,
        IWDG_TIMEOUT_US
    );

    let mut can_cfg = CanConfigurator::new(p.FDCAN1, p.PA11, p.PB9, Irqs);
    can_cfg.set_bitrate(CAN_BITRATE);
    can_cfg.set_fd_data_bitrate(CAN_DATA_BITRATE, true);
    can_cfg.properties().set_standard_filter(
        StandardFilterSlot::_0,
        StandardFilter::accept_all_into_fifo0(),
    );
    let can: BufferedCanFd<'static, 8, 32> = can_cfg
        .into_normal_mode()
        .buffered_fd(CAN_TX.init(TxFdBuf::new()), CAN_RX.init(RxFdBuf::new()));
    let bus = FdCanBus::new(can.writer(), can.reader());
    defmt::info!(
        "FDCAN1 CAN FD, {=u32} / {=u32} bit/s (BRS)",
        CAN_BITRATE,
        CAN_DATA_BITRATE
    );

    let mut adc = force_sensor(p.SPI3, p.PB3, p.PB4, p.PB5, p.PB6, p.PB7);

    let topology = Topology::DEFAULT;
    let robot = match RpRobot::new(RpParams::default(), HybridConfig::default()) {
        Ok(r) => r,
        Err(_) => {
            defmt::error!("default RP parameters refused; power stage stays off");
            let _ = power.disable();
            loop {
                iwdg.borrow_mut().pet();
                led.fault_blink(Instant::now().as_millis());
                embassy_time::Timer::after_millis(10).await;
            }
        }
    };
    let mut node = ControllerNode::with_force_input(
        bus,
        BoardClock,
        robot,
        LocalForce::new(),
        topology,
        NodeConfig::default(),
    );
    // the stored configuration, through the node's set path
    let flash = WatchedFlash::new(embassy_stm32::flash::Flash::new_blocking(p.FLASH), &iwdg);
    let mut store = match ConfigStore::new(flash, CONFIG_STORE) {
        Ok(s) => Some(s),
        Err(_) => {
            defmt::error!("configuration store: invalid flash range; running without one");
            None
        }
    };
    if let Some(s) = store.as_mut() {
        match persist::boot(&mut node, s) {
            Ok(Loaded::Defaults) => defmt::info!("configuration: defaults (nothing stored)"),
            Ok(Loaded::Stored(n)) => {
                defmt::info!("configuration: {=usize} stored values loaded", n)
            }
            Err(e) => defmt::warn!(
                "configuration: stored record refused ({=str}), defaults in force",
                fault_name(e.fault())
            ),
        }
    }

    let mut ticker = Ticker::every(Duration::from_micros(TICK_US));
    let mut last_state = node.state();
    let mut last_force_err = None;
    let mut error_seq: u8 = 0;
    let mut next_status_ms = 1000;
    loop {
        ticker.next().await;
        let now = Instant::now();

        if let Some(adc) = adc.as_mut() {
            let r = adc.poll(now.as_micros()).map_err(|e| e.kind());
            let err = r.err();
            if err != last_force_err {
                match err {
                    Some(k) => defmt::warn!("force sensor: {}", k),
                    None => defmt::info!("force sensor: readings again"),
                }
                last_force_err = err;
            }
            if err.is_some() {
                error_seq = error_seq.wrapping_add(1);
            }
            node.force_input_mut().publish(r, error_seq);
        }

        let report = node.tick();
        if let Some((request, result)) = store.as_mut().and_then(|s| persist::service(&mut node, s))
        {
            match result {
                Ok(n) => defmt::info!("configuration {}: done ({=usize} values)", request, n),
                Err(_) => defmt::error!("configuration {}: the flash refused it", request),
            }
        }
        let state = node.state();
        if let Some(f) = report.tripped {
            defmt::warn!("node fault: {=str}", fault_name(f));
        }
        if state != last_state {
            defmt::info!(
                "node: {=str} -> {=str}",
                state_name(last_state),
                state_name(state)
            );
        }
        // The power stage follows the node: armed and enabled on the explicit entry into Run,
        // off otherwise, latched off on a fault.
        let result = match state {
            NodeState::Run if last_state != NodeState::Run => {
                power.arm().and_then(|()| power.enable())
            }
            NodeState::Run => Ok(()),
            NodeState::Fault => power.trip(node.fault()),
            NodeState::Init | NodeState::Config | NodeState::Stopped => {
                let cleared = power.clear_fault();
                cleared.and_then(|()| power.disable())
            }
        };
        if result.is_err() {
            defmt::error!("power stage: {}", power.state());
        }
        last_state = state;

        led.show(state, now.as_millis());
        if now.as_millis() >= next_status_ms {
            next_status_ms = now.as_millis() + 1000;
            let s = node.stats();
            defmt::info!(
                "status: {=str}, power {}, rx {=u32}, refused {=u64}, steps {=u32}, missed {=u32}, tx dropped {=u32}, bus errors {=u32}",
                state_name(state),
                power.state(),
                s.rx_frames,
                s.errors.total(),
                s.steps,
                s.samples_missed,
                s.tx_dropped,
                s.rx_bus_errors
            );
        }
        iwdg.borrow_mut().pet();
    }
}
