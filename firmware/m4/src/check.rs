//! The check harness: a check is a plain `fn(&mut Ctx) -> Result<(), Failed>` that compares
//! firmware results with references through [`Ctx`]; [`run_all`] runs a list of them and stops at
//! the first failure, which has already been printed (check, case, quantity, expected, got).
use core::fmt::{self, Write};

/// A failed comparison; the report was written to the output when it was raised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Failed;

/// The outcome of one check.
pub type Outcome = Result<(), Failed>;

/// One named check.
#[derive(Clone, Copy)]
pub struct Check {
    /// Name printed in the report.
    pub name: &'static str,
    /// The check itself.
    pub run: fn(&mut Ctx<'_>) -> Outcome,
}

/// Builds a `&[Check]` from function names: `checks![sin_cos, rrp_m_c_g]`.
#[macro_export]
macro_rules! checks {
    ($($f:ident),* $(,)?) => {
        &[$($crate::check::Check { name: stringify!($f), run: $f }),*]
    };
}

/// Tolerance of a comparison: `|got - expected| <= abs + rel * scale`, where `scale` is the largest
/// `|expected|` of the compared slice (norm-wise relative error for vectors and matrices).
#[derive(Debug, Clone, Copy)]
pub struct Tol {
    /// Absolute part.
    pub abs: f64,
    /// Relative part.
    pub rel: f64,
}

impl Tol {
    /// Relative tolerance `rel` (plus `rel` absolute, so that references near zero pass).
    pub const fn rel(rel: f64) -> Self {
        Self { abs: rel, rel }
    }
}

/// What a check talks to: the output and the running counts.
pub struct Ctx<'a> {
    out: &'a mut dyn Write,
    check: &'static str,
    compared: usize,
    /// Largest |err| / tolerance seen in the current check (how close it came to failing).
    worst: f64,
}

impl<'a> Ctx<'a> {
    /// A context printing to `out`.
    pub fn new(out: &'a mut dyn Write) -> Self {
        Self {
            out,
            check: "",
            compared: 0,
            worst: 0.0,
        }
    }

    /// Number of values compared so far (all checks).
    pub fn compared(&self) -> usize {
        self.compared
    }

    fn fail(&mut self, case: usize, args: fmt::Arguments<'_>) -> Failed {
        // Output errors cannot be reported anywhere else; the exit status still says it failed.
        let _ = writeln!(self.out, "FAIL {} case {case}: {args}", self.check);
        Failed
    }

    /// Compares `got` with `expected` element by element (`what[i]` in the report).
    pub fn close(
        &mut self,
        case: usize,
        what: &str,
        got: &[f32],
        expected: &[f64],
        tol: Tol,
    ) -> Outcome {
        if got.len() != expected.len() {
            return Err(self.fail(
                case,
                format_args!("{what}: {} values, expected {}", got.len(), expected.len()),
            ));
        }
        let scale = expected.iter().fold(0.0_f64, |s, e| s.max(e.abs()));
        let limit = tol.abs + tol.rel * scale;
        for (i, (&g, &e)) in got.iter().zip(expected).enumerate() {
            self.compared += 1;
            let err = (f64::from(g) - e).abs();
            self.worst = self.worst.max(err / limit);
            if err.is_nan() || err > limit {
                return Err(self.fail(
                    case,
                    format_args!(
                        "{what}[{i}]: expected {e:.9e}, got {g:.9e} (|err| {err:.3e} > {limit:.3e})"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Unwraps a firmware result, failing the check (with the error's `Display`) on `Err`.
    pub fn ok<T, E: fmt::Display>(
        &mut self,
        case: usize,
        what: &str,
        r: Result<T, E>,
    ) -> Result<T, Failed> {
        r.map_err(|e| self.fail(case, format_args!("{what} returned an error: {e}")))
    }

    /// Fails unless `cond` holds.
    pub fn ensure(&mut self, case: usize, what: &str, cond: bool) -> Outcome {
        self.compared += 1;
        if cond {
            Ok(())
        } else {
            Err(self.fail(case, format_args!("{what} does not hold")))
        }
    }
}

/// Runs `checks` in order, printing one line each; stops at the first failure.
pub fn run_all(out: &mut dyn Write, checks: &[Check]) -> Result<usize, Failed> {
    let mut ctx = Ctx::new(out);
    for (passed, check) in checks.iter().enumerate() {
        ctx.check = check.name;
        ctx.worst = 0.0;
        let before = ctx.compared;
        if let Err(failed) = (check.run)(&mut ctx) {
            let _ = writeln!(ctx.out, "{passed} passed, 1 failed");
            return Err(failed);
        }
        let n = ctx.compared - before;
        let _ = writeln!(
            ctx.out,
            "ok   {} ({n} values, worst error {:.1}% of tolerance)",
            check.name,
            100.0 * ctx.worst
        );
    }
    let n = ctx.compared;
    let _ = writeln!(ctx.out, "{n} values compared");
    let _ = writeln!(ctx.out, "{} passed, 0 failed", checks.len());
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::String;

    fn pass(ctx: &mut Ctx<'_>) -> Outcome {
        ctx.close(0, "x", &[1.0, 2.0], &[1.0, 2.0 + 1e-9], Tol::rel(1e-6))
    }
    fn off(ctx: &mut Ctx<'_>) -> Outcome {
        ctx.close(7, "y", &[1.0, 2.1], &[1.0, 2.0], Tol::rel(1e-3))
    }
    fn nan(ctx: &mut Ctx<'_>) -> Outcome {
        ctx.close(0, "z", &[f32::NAN], &[0.0], Tol::rel(1.0))
    }

    #[test]
    fn a_wrong_value_fails_and_names_check_case_and_index() {
        let mut out = String::new();
        assert_eq!(run_all(&mut out, checks![pass, off]), Err(Failed));
        assert!(out.contains("ok   pass"), "{out}");
        assert!(out.contains("FAIL off case 7: y[1]: expected 2.0"), "{out}");
        assert!(out.ends_with("1 passed, 1 failed\n"), "{out}");
    }

    #[test]
    fn nan_fails() {
        let mut out = String::new();
        assert_eq!(run_all(&mut out, checks![nan]), Err(Failed));
    }
}
