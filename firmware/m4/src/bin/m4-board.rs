//! Board-like image: only the control path (`firmware_m4::board::tick`), run for a number of ticks.
//! Its size is the flash/RAM budget figure and its symbol table must hold no f64 routine
//! (`scripts/m4-memory`, `scripts/m4-symbols`). On the host it builds as an empty program.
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
    let run = || -> Result<bool, firmware::ModelError> {
        let robots = board::Robots::with_defaults()?;
        let mut s = board::Sensors::sample(&robots.rp)?;
        let mut finite = true;
        for k in 0..TICKS {
            s.t = k as f32 * 1e-3;
            let o = board::tick(&robots, black_box(&s))?;
            finite &= o
                .rrp_tau
                .iter()
                .chain(o.rp_tau.iter())
                .all(|x| x.is_finite())
                && o.rp_lambda.is_finite();
            s.rp_tau_prev = o.rp_tau;
        }
        Ok(finite)
    };
    let ok = match run() {
        Ok(true) => {
            let _ = writeln!(out, "m4-board: {TICKS} control ticks, all outputs finite");
            true
        }
        Ok(false) => {
            let _ = writeln!(out, "m4-board: a non-finite output");
            false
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
