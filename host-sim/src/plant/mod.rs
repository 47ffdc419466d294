//! Independent f64 plants (in progress).
