//! `robot-tool` without a CAN interface: a missing interface fails (exit 1) with the message
//! that names it and says how to get one; a usage error exits 2; an unknown robot is named.
use std::process::Command;

fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_robot-tool"))
        .args(args)
        .output()
        .expect("robot-tool runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_missing_interface_an_unknown_robot_and_a_bad_flag_are_refused() {
    for cmd in [
        &["scan"][..],
        &["status"],
        &["param", "get", "k_u"],
        &["config", "dump"],
    ] {
        let mut args = vec!["--can", "vcan-none7"];
        args.extend_from_slice(cmd);
        let (code, err) = run(&args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.contains("vcan-none7"), "{args:?}: {err}");
        assert!(
            err.contains("vcan-run") || err.contains("type vcan"),
            "{err}"
        );
    }
    let (code, err) = run(&["--robot", "scara", "status"]);
    assert_eq!(code, Some(1));
    assert!(
        err.contains("no robot called `scara`") && err.contains("rp, rrp, link"),
        "{err}"
    );
    let (code, _) = run(&["mode", "dance"]);
    assert_eq!(code, Some(2));
}
