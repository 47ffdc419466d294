//! Opening a CAN interface that does not exist fails with a message that names it and says,
//! once, how to get one (scripts/vcan-run, or `ip link add ... type vcan`). Needs no CAN: the
//! name lookup fails before any socket is made, on every Linux kernel.
use hal_socketcan::{CanBus, Error};
// Any embedded_can::Frame will do; socketcan's own keeps the test off the firmware's types.
use socketcan::CanFrame;

fn open_message(iface: &str) -> String {
    match CanBus::<CanFrame>::open(iface) {
        Err(e @ Error::Open { .. }) => e.to_string(),
        Err(other) => panic!("expected an open error for {iface}, got {other:?}"),
        Ok(_) => panic!("{iface} exists on this machine; the test needs a name that does not"),
    }
}

#[test]
fn a_missing_vcan_interface_says_once_how_to_get_one() {
    let iface = "vcan-none7";
    let msg = open_message(iface);
    assert!(
        msg.starts_with(&format!("cannot open CAN interface {iface}: ")),
        "{msg}"
    );
    assert_eq!(msg.matches("scripts/vcan-run").count(), 1, "{msg}");
    assert_eq!(msg.matches("ip link add").count(), 1, "{msg}");
    assert!(
        msg.contains(&format!("`VCAN_IFACES={iface} scripts/vcan-run`")),
        "{msg}"
    );
    assert!(std::error::Error::source(&CanBus::<CanFrame>::open(iface).err().unwrap()).is_none());
}
