//! Target runtime glue: semihosting output and exit status, panic and HardFault reporting.
//!
//! Every image ends through [`exit`]: qemu then exits with status 0 (success) or 1 (failure), so a
//! panic or a fault fails the CI job instead of hanging it.
use core::fmt::{self, Write};

use cortex_m_semihosting::{debug, hio};

/// The host's standard output over semihosting; writes are dropped if the host refuses them.
pub struct Out(Option<hio::HostStream>);

impl Out {
    /// Opens the host's standard output.
    pub fn stdout() -> Self {
        Self(hio::hstdout().ok())
    }
}

impl Write for Out {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        match &mut self.0 {
            Some(h) => h.write_str(s),
            None => Err(fmt::Error),
        }
    }
}

/// Ends the emulation with the given status (qemu exits 0 on `true`, 1 on `false`).
pub fn exit(success: bool) -> ! {
    debug::exit(if success {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    // Only reached when no debugger/emulator listens to semihosting.
    #[allow(clippy::empty_loop)]
    loop {}
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    let _ = writeln!(Out::stdout(), "PANIC: {info}");
    exit(false)
}

// cortex-m-rt requires HardFault handlers to be `unsafe fn` (they run on a corrupted state).
#[allow(unsafe_code)]
mod fault {
    use core::fmt::Write;

    use cortex_m_rt::{exception, ExceptionFrame};

    #[exception]
    unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
        let _ = writeln!(super::Out::stdout(), "HARDFAULT: {frame:?}");
        super::exit(false)
    }
}
