//! Power-stage enable pin against a mocked output pin (embedded-hal-mock, eh1): the pin goes
//! high only after arm + enable, and low on disable and on every fault.
use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction as PinTx};
use embedded_hal_mock::eh1::MockError;
use firmware::io::power_stage::{PowerError, PowerFault, PowerStage, PowerState};
use firmware::protocol::FaultCode;

fn io_err() -> MockError {
    MockError::Io(std::io::ErrorKind::BrokenPipe)
}

#[test]
fn starts_low_and_enables_only_after_arm() {
    let mut pin = PinMock::new(&[
        PinTx::set(State::Low),  // new
        PinTx::set(State::High), // enable after arm
        PinTx::set(State::Low),  // disable
    ]);
    let mut ps = PowerStage::new(pin.clone());
    assert_eq!(ps.state(), PowerState::Disabled);
    // Not armed: refused, no pin write.
    assert_eq!(ps.enable(), Err(PowerError::NotArmed));
    ps.arm().unwrap();
    assert_eq!(ps.state(), PowerState::Armed);
    assert!(!ps.is_enabled());
    ps.enable().unwrap();
    assert!(ps.is_enabled());
    // Enabling again writes nothing.
    ps.enable().unwrap();
    ps.disable().unwrap();
    assert_eq!(ps.state(), PowerState::Disabled);
    // Disabling consumed the arm.
    assert_eq!(ps.enable(), Err(PowerError::NotArmed));
    pin.done();
}

#[test]
fn a_fault_drives_low_and_latches_until_cleared() {
    let mut pin = PinMock::new(&[
        PinTx::set(State::Low),  // new
        PinTx::set(State::High), // enable
        PinTx::set(State::Low),  // trip
        PinTx::set(State::Low),  // second trip (still drives low)
        PinTx::set(State::Low),  // clear_fault
        PinTx::set(State::High), // enable after re-arm
    ]);
    let mut ps = PowerStage::new(pin.clone());
    ps.arm().unwrap();
    ps.enable().unwrap();
    ps.trip(FaultCode::Watchdog).unwrap();
    let latched = PowerState::Faulted(PowerFault::Node(FaultCode::Watchdog));
    assert_eq!(ps.state(), latched);
    // The first cause is kept.
    ps.trip(FaultCode::Limit).unwrap();
    assert_eq!(ps.state(), latched);
    let f = PowerFault::Node(FaultCode::Watchdog);
    assert_eq!(ps.arm(), Err(PowerError::Faulted(f)));
    assert_eq!(ps.enable(), Err(PowerError::Faulted(f)));
    ps.clear_fault().unwrap();
    assert_eq!(ps.state(), PowerState::Disabled);
    // Clearing does not arm.
    assert_eq!(ps.enable(), Err(PowerError::NotArmed));
    ps.arm().unwrap();
    ps.enable().unwrap();
    assert!(ps.is_enabled());
    pin.done();
}

#[test]
fn a_pin_error_is_a_fault() {
    let mut pin = PinMock::new(&[
        PinTx::set(State::Low),
        PinTx::set(State::High).with_error(io_err()),
        PinTx::set(State::Low), // driven low after the failed enable
    ]);
    let mut ps = PowerStage::new(pin.clone());
    ps.arm().unwrap();
    assert!(matches!(ps.enable(), Err(PowerError::Pin(_))));
    assert_eq!(ps.state(), PowerState::Faulted(PowerFault::Pin));
    assert!(!ps.is_enabled());
    pin.done();

    // A pin that cannot be driven low at start-up starts faulted.
    let mut pin = PinMock::new(&[PinTx::set(State::Low).with_error(io_err())]);
    let mut ps = PowerStage::new(pin.clone());
    assert_eq!(ps.state(), PowerState::Faulted(PowerFault::Pin));
    assert!(ps.arm().is_err());
    pin.done();

    // A failing write during a trip still leaves the stage faulted.
    let mut pin = PinMock::new(&[
        PinTx::set(State::Low),
        PinTx::set(State::Low).with_error(io_err()),
    ]);
    let mut ps = PowerStage::new(pin.clone());
    assert!(matches!(ps.trip(FaultCode::Bus), Err(PowerError::Pin(_))));
    assert!(matches!(ps.state(), PowerState::Faulted(_)));
    pin.done();
}
