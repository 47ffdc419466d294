//! The Markdown table of every described parameter (docs/parameters.md is this text; a test
//! compares them), written through `core::fmt::Write` (no heap).
use core::fmt;
#[cfg(not(target_os = "none"))]
use core::fmt::Write;

#[cfg(not(target_os = "none"))]
use super::{all_sections, Section, ROBOTS};
use super::{Field, Kind};

/// A field's range as the docs show it: `(0, 1]`, `[2, 10000], whole`, `model (0), sensor (1)`.
#[derive(Debug, Clone, Copy)]
pub struct Range<'a>(pub &'a Field);

impl fmt::Display for Range<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fd = self.0;
        match fd.kind {
            Kind::Choice(names) => {
                let mut sep = "";
                for (code, name) in names.iter().enumerate() {
                    write!(f, "{sep}`{name}` ({code})")?;
                    sep = ", ";
                }
                Ok(())
            }
            Kind::Real | Kind::Integer => {
                let open = if fd.min_open { "(" } else { "[" };
                write!(f, "{open}{}, {}]", fd.min, fd.max)?;
                if fd.kind == Kind::Integer {
                    f.write_str(", whole")?;
                }
                Ok(())
            }
        }
    }
}

/// A field's default as the docs show it (the choice name for a choice).
#[derive(Debug, Clone, Copy)]
pub struct Default<'a>(pub &'a Field);

impl fmt::Display for Default<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fd = self.0;
        if let Kind::Choice(names) = fd.kind {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            if let Some(name) = names.get(fd.default as usize) {
                return write!(f, "`{name}`");
            }
        }
        write!(f, "{}", fd.default)
    }
}

/// One section's table: name (TOML key), wire id, unit, range, default, description (host
/// only: the rows' units and docs are not on the MCU).
#[cfg(not(target_os = "none"))]
pub fn write_section(w: &mut impl Write, s: &Section) -> fmt::Result {
    writeln!(w, "## {} (`{}`)\n", s.title, s.name)?;
    writeln!(w, "| name | id | unit | range | default | description |")?;
    writeln!(w, "| --- | --- | --- | --- | --- | --- |")?;
    for f in s.fields {
        writeln!(
            w,
            "| `{}` | {:#06x} | {} | {} | {} | {} |",
            f.name,
            f.id,
            f.unit,
            Range(f),
            Default(f),
            f.doc_line()
        )?;
    }
    writeln!(w)
}

/// The whole parameter reference: a preamble, which sections each robot's TOML file holds,
/// then every section's table ([`all_sections`]); host only.
#[cfg(not(target_os = "none"))]
pub fn write_markdown(w: &mut impl Write) -> fmt::Result {
    writeln!(w, "# Parameters\n")?;
    writeln!(
        w,
        "Generated from the firmware's configuration descriptions (`firmware/src/config`, one \
         row per field; `firmware::config::docs::write_markdown`, and host-sim's plant-only keys \
         at the end); a test (`cargo test -p host-sim --lib params`) checks that this file is \
         that text. Values in SI units. `name` is the TOML key of a parameter file and the seed's symbol; \
         `id` the wire id of `ParamSet`/`ParamGet`/`ParamAck`; ranges are inclusive except at \
         `(`. On a controller node every row is writable in Config (choices by code); checks \
         that combine fields (k T_c < 2, the model's constructor) come on top of the ranges.\n"
    )?;
    writeln!(
        w,
        "Parameter files (`--params FILE` of `model`, `run`, `hil`):\n"
    )?;
    for r in ROBOTS {
        write!(w, "- `{}`:", r.name)?;
        let mut sep = " ";
        for s in r.file {
            write!(w, "{sep}`{s}`")?;
            sep = ", ";
        }
        writeln!(w)?;
    }
    writeln!(w)?;
    for s in all_sections() {
        write_section(w, s)?;
    }
    Ok(())
}
