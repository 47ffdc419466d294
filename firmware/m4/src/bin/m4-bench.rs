//! Benchmark image: instructions per call and stack per call of every entry of
//! `firmware_m4::benches::run_all` (run under `qemu -icount shift=0`, see `scripts/m4-bench`).
#![cfg_attr(target_os = "none", no_std, no_main)]

/// Calls per measurement: 1 SysTick tick = 40 instructions, so 1000 reps resolve 0.04 instruction.
#[cfg(target_os = "none")]
const REPS: u32 = 1000;

#[cfg(target_os = "none")]
#[allow(unsafe_code)] // `#[entry]` expands to an exported `unsafe` trampoline.
#[cortex_m_rt::entry]
fn main() -> ! {
    use core::fmt::Write;
    use firmware_m4::{bench::Bench, rt};

    let mut out = rt::Out::stdout();
    let Some(p) = cortex_m::Peripherals::take() else {
        let _ = writeln!(out, "m4-bench: core peripherals already taken");
        rt::exit(false)
    };
    let mut b = match Bench::new(p.SYST, &mut out, REPS) {
        Ok(b) => b,
        Err(reading) => {
            let _ = writeln!(
                rt::Out::stdout(),
                "m4-bench: calibration failed (reading {reading}; see the calibration lines): \
                 4000 nops must read 100 SysTick ticks (qemu -icount shift=0) and a 1 KiB buffer \
                 1024..1152 stack bytes"
            );
            rt::exit(false)
        }
    };
    firmware_m4::benches::run_all(&mut b);
    let _ = b.free();
    rt::exit(true)
}

#[cfg(not(target_os = "none"))]
fn main() {}
