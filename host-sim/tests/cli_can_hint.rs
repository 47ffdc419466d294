//! `host-sim hil|controller|plant --can IFACE` with an interface that does not exist: exit
//! non-zero, and the message names the interface and says once how to get one
//! (scripts/vcan-run, or `ip link add ... type vcan`). Needs no CAN: the name lookup fails first.
use std::process::Command;

const IFACE: &str = "vcan-none7";

fn failure(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .output()
        .expect("host-sim runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} should fail; stderr: {err}");
    err
}

#[test]
fn every_can_command_says_once_how_to_get_a_missing_interface() {
    for cmd in ["hil", "controller", "plant"] {
        let err = failure(&[cmd, "--can", IFACE]);
        assert!(
            err.contains(&format!("cannot open CAN interface {IFACE}")),
            "{cmd}: {err}"
        );
        assert_eq!(err.matches("scripts/vcan-run").count(), 1, "{cmd}: {err}");
        assert_eq!(err.matches("ip link add").count(), 1, "{cmd}: {err}");
        assert_eq!(
            err.matches("os error").count(),
            1,
            "{cmd}: the OS error once: {err}"
        );
    }
}
