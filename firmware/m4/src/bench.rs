//! Instruction counts per call, from SysTick under `qemu -icount shift=0`.
//!
//! With `-icount shift=0` qemu advances virtual time by 1 ns per executed instruction and the
//! mps2-an386 core clock is 25 MHz, so SysTick (core clock, reload 0xFF_FFFF, counting down)
//! decrements once per [`INSTRUCTIONS_PER_TICK`] instructions, the same on every run. [`Bench::run`]
//! times [`Bench::reps`] calls (1 tick / reps resolution), subtracts the same loop with an empty
//! body, and also measures the stack of one call ([`crate::stack::measure`]).
//!
//! Output, one line per benchmark (parsed by `scripts/m4-bench` and `scripts/m4-memory`):
//! `bench<TAB>name<TAB>instructions/call (one decimal)<TAB>stack bytes`.
use core::fmt::Write;
use core::hint::black_box;

use cortex_m::peripheral::{syst::SystClkSource, SYST};

use crate::stack;

/// Instructions per SysTick tick under `-icount shift=0` on mps2-an386 (1 GHz / 25 MHz).
pub const INSTRUCTIONS_PER_TICK: u64 = 40;

/// SysTick reload: the full 24-bit range.
const RELOAD: u32 = 0x00FF_FFFF;

/// A benchmark runner printing to `out`.
pub struct Bench<'a> {
    syst: SYST,
    out: &'a mut dyn Write,
    reps: u32,
    /// Ticks of `reps` iterations of the empty loop.
    overhead: u32,
}

impl<'a> Bench<'a> {
    /// Starts SysTick on the core clock, checks the tick rate and measures the empty loop.
    ///
    /// Returns `Err(reading)` if 4000 `nop`s did not read as 100 ticks (qemu without
    /// `-icount shift=0`: the counts would be meaningless) or if the stack painting does not see
    /// a 1 KiB buffer (the reading is then the bytes it saw).
    pub fn new(mut syst: SYST, out: &'a mut dyn Write, reps: u32) -> Result<Self, u32> {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.clear_current();
        syst.enable_counter();
        let t0 = SYST::get_current();
        nops_4000();
        let ticks = elapsed(t0, SYST::get_current());
        let _ = writeln!(
            out,
            "calibration 4000 nops: {ticks} SysTick ticks (expected 100)"
        );
        if !(100..=101).contains(&ticks) {
            return Err(ticks);
        }
        // Stack painting self-test: a call that keeps a 1 KiB buffer must read as 1 KiB and a bit.
        let stack = stack::measure(|| {
            black_box([0x5A_u8; 1024])
                .iter()
                .map(|&x| u32::from(x))
                .sum::<u32>()
        });
        let _ = writeln!(
            out,
            "calibration 1 KiB buffer: {stack} stack bytes (expected 1024..=1152)"
        );
        if !(1024..=1024 + 128).contains(&stack) {
            return Err(stack);
        }
        let mut b = Self {
            syst,
            out,
            reps,
            overhead: 0,
        };
        b.overhead = b.ticks(0_u32, |x| x);
        let _ = writeln!(
            b.out,
            "overhead {} ticks per {reps} empty iterations (subtracted)",
            b.overhead
        );
        Ok(b)
    }

    /// Stops SysTick and gives the peripheral back.
    pub fn free(mut self) -> SYST {
        self.syst.disable_counter();
        self.syst
    }

    /// Repetitions per measurement.
    pub fn reps(&self) -> u32 {
        self.reps
    }

    fn ticks<T: Copy, R>(&mut self, input: T, mut f: impl FnMut(T) -> R) -> u32 {
        let t0 = SYST::get_current();
        for _ in 0..self.reps {
            // The result is kept by reference: it stays where the call wrote it (a large result
            // is returned in memory) and is not copied once more.
            let r = f(black_box(input));
            black_box(&r);
        }
        elapsed(t0, SYST::get_current())
    }

    /// Measures `f(input)`: prints `bench <name> <instructions/call> <stack bytes>`.
    ///
    /// `input` goes through `black_box` on every call and the result too (by reference, so that
    /// a result returned in memory is not copied again), so neither the call nor its arguments
    /// can be hoisted out of the loop. `name` is the table's first column.
    pub fn run<T: Copy, R>(&mut self, name: &str, input: T, mut f: impl FnMut(T) -> R) {
        let stack = stack::measure(|| f(black_box(input)));
        let ticks = self.ticks(input, &mut f);
        let net = u64::from(ticks.saturating_sub(self.overhead));
        let tenths =
            (net * INSTRUCTIONS_PER_TICK * 10 + u64::from(self.reps) / 2) / u64::from(self.reps);
        let _ = writeln!(
            self.out,
            "bench\t{name}\t{}.{}\t{stack}",
            tenths / 10,
            tenths % 10
        );
    }
}

impl Bench<'_> {
    /// Reports a benchmark that could not be set up (a `bench-error` line fails the scripts).
    pub fn missing(&mut self, what: &str) {
        let _ = writeln!(self.out, "bench-error {what}");
    }

    /// Reports a benchmark whose call left its nominal path (a `bench-error` line).
    pub fn expect_ok(&mut self, name: &str, ok: bool) {
        if !ok {
            let _ = writeln!(
                self.out,
                "bench-error {name}: left the nominal path (fault/reject)"
            );
        }
    }
}

/// Ticks between two readings of the down-counting 24-bit SysTick (at most one wrap).
fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & RELOAD
}

/// Exactly 4000 `nop` instructions.
#[inline(never)]
fn nops_4000() {
    #[allow(unsafe_code)]
    // SAFETY: `nop`s only.
    unsafe {
        core::arch::asm!(
            ".rept 4000",
            "nop",
            ".endr",
            options(nomem, nostack, preserves_flags)
        );
    }
}
