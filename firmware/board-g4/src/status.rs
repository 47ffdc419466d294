//! What the board shows: the LED pattern of the node state and names for the logs.
use embassy_stm32::gpio::Output;
use firmware::protocol::{FaultCode, NodeState};

/// The name of a wire code in a `CHOICES` table (`"?"` for an unknown code).
fn name(choices: &'static [(u8, &'static str)], code: u8) -> &'static str {
    choices
        .iter()
        .find(|(c, _)| *c == code)
        .map_or("?", |(_, n)| n)
}

/// Name of a node state (as in docs/robot.dbc).
pub fn state_name(s: NodeState) -> &'static str {
    name(NodeState::CHOICES, s.code())
}

/// Name of a fault code (as in docs/robot.dbc).
pub fn fault_name(f: FaultCode) -> &'static str {
    name(FaultCode::CHOICES, f.code())
}

/// The user LED LD2 (PC6, active high).
pub struct Led {
    pin: Output<'static>,
}

impl Led {
    /// Takes the pin (already an output, low).
    pub fn new(pin: Output<'static>) -> Self {
        Self { pin }
    }

    fn set(&mut self, on: bool) {
        if on {
            self.pin.set_high();
        } else {
            self.pin.set_low();
        }
    }

    /// Run: steady on; Init/Config/Stopped: 1 Hz blink (100 ms flash); Fault: 5 Hz blink.
    pub fn show(&mut self, state: NodeState, ms: u64) {
        match state {
            NodeState::Run => self.set(true),
            NodeState::Fault => self.fault_blink(ms),
            NodeState::Init | NodeState::Config | NodeState::Stopped => self.set(ms % 1000 < 100),
        }
    }

    /// The fault pattern: 5 Hz, 50 % duty.
    pub fn fault_blink(&mut self, ms: u64) {
        self.set(ms % 200 < 100);
    }
}
