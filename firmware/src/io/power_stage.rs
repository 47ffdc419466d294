//! The power-stage enable pin (gate-driver enable) behind an `embedded_hal::digital::OutputPin`:
//! the stage is driven only after an explicit arm followed by an enable, and any fault drives
//! the pin low and latches until [`PowerStage::clear_fault`].
//!
//! ```text
//!   Disabled --arm--> Armed --enable--> Enabled
//!      ^  ^             |                  |
//!      |  +--disable----+------disable-----+
//!      |
//!   clear_fault <-- Faulted <-- trip(any state) / pin error
//! ```
//! The pin is active high (high = power stage on). Every transition that turns the stage off
//! drives the pin low before the state changes; a failing pin write is itself a fault.
use core::fmt;

use embedded_hal::digital::OutputPin;

use crate::protocol::FaultCode;

/// Why the power stage was tripped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PowerFault {
    /// The node (or its controller, watchdog, sensors) reported this fault.
    Node(FaultCode),
    /// Writing the enable pin failed.
    Pin,
}

impl PowerFault {
    /// A numeric code for logs: the node's fault code, 0xFF for a pin failure.
    pub fn code(self) -> u8 {
        match self {
            Self::Node(c) => c.code(),
            Self::Pin => 0xFF,
        }
    }
}

/// State of the power stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PowerState {
    /// Off; must be armed before it can be enabled.
    #[default]
    Disabled,
    /// Off, armed: the next [`PowerStage::enable`] turns it on.
    Armed,
    /// On (enable pin high).
    Enabled,
    /// Off after a fault, latched until [`PowerStage::clear_fault`].
    Faulted(PowerFault),
}

#[cfg(feature = "defmt")]
impl defmt::Format for PowerState {
    fn format(&self, f: defmt::Formatter<'_>) {
        match self {
            Self::Disabled => defmt::write!(f, "Disabled"),
            Self::Armed => defmt::write!(f, "Armed"),
            Self::Enabled => defmt::write!(f, "Enabled"),
            Self::Faulted(c) => defmt::write!(f, "Faulted(code {=u8})", c.code()),
        }
    }
}

/// A refused or failed power-stage operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PowerError<E> {
    /// [`PowerStage::enable`] without a prior [`PowerStage::arm`].
    NotArmed,
    /// The stage is faulted; clear the fault first.
    Faulted(PowerFault),
    /// The enable pin could not be written (the stage is now faulted).
    Pin(E),
}

impl<E: fmt::Debug> fmt::Display for PowerError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotArmed => write!(f, "power stage not armed"),
            Self::Faulted(c) => write!(f, "power stage faulted (code {})", c.code()),
            Self::Pin(e) => write!(f, "power-stage enable pin error: {e:?}"),
        }
    }
}

/// The power-stage enable output (see the module docs).
#[derive(Debug)]
pub struct PowerStage<P> {
    pin: P,
    state: PowerState,
}

impl<P: OutputPin> PowerStage<P> {
    /// Takes the pin and drives it low (stage off, [`PowerState::Disabled`]). If that write
    /// fails the stage starts as `Faulted(Pin)`.
    pub fn new(pin: P) -> Self {
        let mut s = Self {
            pin,
            state: PowerState::Disabled,
        };
        if s.pin.set_low().is_err() {
            s.state = PowerState::Faulted(PowerFault::Pin);
        }
        s
    }

    /// The current state.
    pub fn state(&self) -> PowerState {
        self.state
    }

    /// The stage is on.
    pub fn is_enabled(&self) -> bool {
        self.state == PowerState::Enabled
    }

    /// Arms the stage (pin stays low). Refused while faulted; no change when armed or enabled.
    pub fn arm(&mut self) -> Result<(), PowerError<P::Error>> {
        match self.state {
            PowerState::Faulted(c) => Err(PowerError::Faulted(c)),
            PowerState::Disabled => {
                self.state = PowerState::Armed;
                Ok(())
            }
            PowerState::Armed | PowerState::Enabled => Ok(()),
        }
    }

    /// Turns the stage on; only from [`PowerState::Armed`] (no change when already enabled).
    pub fn enable(&mut self) -> Result<(), PowerError<P::Error>> {
        match self.state {
            PowerState::Faulted(c) => Err(PowerError::Faulted(c)),
            PowerState::Disabled => Err(PowerError::NotArmed),
            PowerState::Enabled => Ok(()),
            PowerState::Armed => match self.pin.set_high() {
                Ok(()) => {
                    self.state = PowerState::Enabled;
                    Ok(())
                }
                Err(e) => {
                    self.force_low(PowerFault::Pin);
                    Err(PowerError::Pin(e))
                }
            },
        }
    }

    /// Turns the stage off and disarms it (a fault stays latched).
    pub fn disable(&mut self) -> Result<(), PowerError<P::Error>> {
        match self.pin.set_low() {
            Ok(()) => {
                if !matches!(self.state, PowerState::Faulted(_)) {
                    self.state = PowerState::Disabled;
                }
                Ok(())
            }
            Err(e) => {
                self.latch(PowerFault::Pin);
                Err(PowerError::Pin(e))
            }
        }
    }

    /// Drives the pin low and latches `cause` (the first fault is kept until cleared). Returns
    /// the pin's error if the write failed (the state is faulted either way).
    pub fn trip(&mut self, cause: FaultCode) -> Result<(), PowerError<P::Error>> {
        self.latch(PowerFault::Node(cause));
        self.pin.set_low().map_err(|e| {
            self.latch(PowerFault::Pin);
            PowerError::Pin(e)
        })
    }

    /// Clears a latched fault: the pin is driven low again and the stage is
    /// [`PowerState::Disabled`] (it must be armed again). No change when not faulted.
    pub fn clear_fault(&mut self) -> Result<(), PowerError<P::Error>> {
        if let PowerState::Faulted(_) = self.state {
            self.pin.set_low().map_err(PowerError::Pin)?;
            self.state = PowerState::Disabled;
        }
        Ok(())
    }

    /// Gives the pin back after driving it low.
    pub fn release(mut self) -> P {
        // Best effort: the pin leaves this driver in the off state if it can be written at all.
        let _ = self.pin.set_low();
        self.pin
    }

    fn latch(&mut self, cause: PowerFault) {
        if !matches!(self.state, PowerState::Faulted(_)) {
            self.state = PowerState::Faulted(cause);
        }
    }

    fn force_low(&mut self, cause: PowerFault) {
        self.latch(cause);
        let _ = self.pin.set_low();
    }
}
