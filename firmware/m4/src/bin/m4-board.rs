//! Board-like image: only the control path (`firmware_m4::board::Rig`: the real
//! `firmware::node::ControllerNode` with the RP hybrid robot on an in-memory bus), run for a number of
//! control periods. Its size is the flash/RAM budget figure and its symbol table must hold no
//! f64 routine (`scripts/m4-memory`, `scripts/test.d/26-m4-symbols`). On the host it builds as
//! an empty program.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
#[allow(unsafe_code)] // `#[entry]` expands to an exported `unsafe` trampoline.
#[cortex_m_rt::entry]
fn main() -> ! {
    use core::fmt::Write;
    use core::hint::black_box;
    use firmware::node::ManualClock;
    use firmware_m4::{board, rt};

    const TICKS: u32 = 1000;
    let mut out = rt::Out::stdout();
    let clock = ManualClock::new(0);
    let run = || -> Result<u32, board::RigError> {
        let mut rig = board::Rig::new(&clock)?;
        for _ in 0..TICKS {
            black_box(rig.tick()?);
        }
        Ok(rig.node().stats().steps)
    };
    let ok = match run() {
        Ok(steps) if steps == TICKS => {
            let _ = writeln!(
                out,
                "m4-board: {TICKS} node ticks, {steps} control steps, no fault"
            );
            true
        }
        Ok(steps) => {
            let _ = writeln!(
                out,
                "m4-board: {TICKS} node ticks but {steps} control steps"
            );
            false
        }
        Err(e) => {
            let _ = writeln!(out, "m4-board: tick failed: {}", e.what());
            false
        }
    };
    rt::exit(ok)
}

#[cfg(not(target_os = "none"))]
fn main() {}
