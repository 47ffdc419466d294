//! Stack high-water mark of one call, by stack painting.
//!
//! [`measure`] fills the free stack (from the linker's `_stack_end` up to the current stack
//! pointer) with [`PATTERN`], runs the closure once behind a non-inlined call, then scans upward
//! from `_stack_end` for the first word that is no longer the pattern. The distance from the stack
//! pointer at the call to that word is the stack the call used (its own frame included, plus the
//! few bytes of the trampoline: an upper bound).
//!
//! The only `unsafe` of the crate's measurement code: inline assembly for the painting (it must not
//! touch the stack it paints) and volatile reads of the painted words.
#![allow(unsafe_code)]

use core::arch::asm;
use core::hint::black_box;

/// The paint. A call could write this exact word and go unnoticed; the next word down would not.
pub const PATTERN: u32 = 0xCCCC_CCCC;

extern "C" {
    /// Lowest address of the stack region (cortex-m-rt `link.x`).
    static _stack_end: u32;
}

#[inline(never)]
fn call<R>(f: impl FnOnce() -> R) -> R {
    black_box(f())
}

/// Bytes of stack used by one call of `f` (high-water mark below the caller's stack pointer).
#[inline(never)]
pub fn measure<R>(f: impl FnOnce() -> R) -> u32 {
    // Only the address of the linker symbol is taken (no read).
    let bottom = core::ptr::addr_of!(_stack_end) as u32;
    let sp: u32;
    // SAFETY: writes only words strictly below the current stack pointer (free stack that no live
    // frame owns) and above `_stack_end` (the end of .bss/.uninit); uses registers only.
    unsafe {
        asm!(
            "mov {sp}, sp",
            "2:",
            "cmp {p}, {sp}",
            "bhs 3f",
            "str {pat}, [{p}], #4",
            "b 2b",
            "3:",
            p = inout(reg) bottom => _,
            sp = out(reg) sp,
            pat = in(reg) PATTERN,
            options(nostack),
        );
    }
    call(f);
    let mut addr = bottom;
    while addr < sp {
        // SAFETY: `addr` is a word-aligned address inside the stack region [_stack_end, sp).
        let word = unsafe { core::ptr::read_volatile(addr as *const u32) };
        if word != PATTERN {
            break;
        }
        addr += 4;
    }
    sp - addr
}
