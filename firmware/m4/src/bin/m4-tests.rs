//! On-target test image: runs `firmware_m4::checks::ALL` and exits non-zero on the first failure.
//! On the host this file builds as an empty program (the checks run there as a unit test).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
#[allow(unsafe_code)] // `#[entry]` expands to an exported `unsafe` trampoline.
#[cortex_m_rt::entry]
fn main() -> ! {
    use core::fmt::Write;
    use firmware_m4::rt;

    let mut out = rt::Out::stdout();
    let _ = writeln!(out, "m4-tests: firmware checks on the emulated Cortex-M4F");
    let ok = firmware_m4::check::run_all(&mut out, firmware_m4::checks::ALL).is_ok();
    rt::exit(ok)
}

#[cfg(not(target_os = "none"))]
fn main() {}
