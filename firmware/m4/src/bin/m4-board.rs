//! Board-like image: only the control path (`firmware_m4::board::Board::tick`), run for a number
//! of periods. Its size is the flash/RAM budget figure and its symbol table must hold no f64
//! routine (`scripts/m4-memory`, `scripts/test.d/26-m4-symbols`). On the host it builds as an
//! empty program.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
#[allow(unsafe_code)] // `#[entry]` expands to an exported `unsafe` trampoline.
#[cortex_m_rt::entry]
fn main() -> ! {
    use core::fmt::Write;
    use core::hint::black_box;
    use firmware_m4::{board, rt};

    const TICKS: u32 = 1000;
    let mut out = rt::Out::stdout();
    let run = || -> Result<(), board::TickError> {
        let mut node = board::Board::with_defaults()?;
        let mut s = node.sample_sensors()?;
        for k in 0..TICKS {
            s.joint_seq = k;
            let o = node.tick(black_box(&s))?;
            black_box(o);
        }
        Ok(())
    };
    let ok = match run() {
        Ok(()) => {
            let _ = writeln!(out, "m4-board: {TICKS} control ticks without error");
            true
        }
        Err(e) => {
            let _ = writeln!(out, "m4-board: tick failed: {e}");
            false
        }
    };
    rt::exit(ok)
}

#[cfg(not(target_os = "none"))]
fn main() {}
