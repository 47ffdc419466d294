//! The node's time base: a monotonic microsecond counter (a board timer, `std::time::Instant`
//! on the host, or a test's hand-driven counter).

/// A monotonic clock in microseconds. It must never go backwards; it may wrap only after
/// 2^64 us (never, in practice).
pub trait Clock {
    /// Microseconds since an arbitrary fixed origin.
    fn now_us(&self) -> u64;
}

impl<C: Clock + ?Sized> Clock for &C {
    fn now_us(&self) -> u64 {
        (**self).now_us()
    }
}

/// A clock that moves only when told to (tests, lockstep drivers, benchmarks): share it by
/// reference (`&ManualClock` is a [`Clock`]).
#[derive(Debug, Default)]
pub struct ManualClock(core::cell::Cell<u64>);

impl ManualClock {
    /// A clock at `t_us`.
    pub const fn new(t_us: u64) -> Self {
        Self(core::cell::Cell::new(t_us))
    }

    /// Moves the clock forward by `dt_us`.
    pub fn advance(&self, dt_us: u64) {
        self.0.set(self.0.get().saturating_add(dt_us));
    }

    /// Sets the time (must not go backwards; an earlier time is ignored).
    pub fn set(&self, t_us: u64) {
        if t_us > self.0.get() {
            self.0.set(t_us);
        }
    }
}

impl Clock for ManualClock {
    fn now_us(&self) -> u64 {
        self.0.get()
    }
}
