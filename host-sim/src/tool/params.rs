//! The parameters a node serves, by the names of the configuration description
//! ([`firmware::config`]: the node's section, then the robot's), never by wire id: lookup with
//! close-name suggestions, values in their TOML form (numbers, whole numbers, choice names), and
//! the parameter files of the simulator (`examples/*.toml`, [`crate::params`]) as what
//! `config dump` writes and `config load` reads.
use anyhow::{bail, Context, Result};
use firmware::config::{self, Field, Kind, RobotDescription, Section};
use firmware::protocol::Profile;

use crate::gen::dbc::param_sections;
use crate::params::PLANT_KEYS;

/// What one robot's controller node serves.
#[derive(Debug, Clone)]
pub struct NodeParams {
    /// The robot's bus profile (joints, units).
    pub profile: &'static Profile,
    /// Its configuration description (sections, file sections).
    pub robot: &'static RobotDescription,
    /// The sections the node serves, node's first.
    pub sections: Vec<&'static Section>,
}

impl NodeParams {
    /// The parameters of a node running `robot` (`rp`, `rrp`, `link`).
    pub fn of(robot: &str) -> Result<Self> {
        let profile = Profile::by_name(robot).with_context(|| {
            format!(
                "no robot called `{robot}` (robots: {})",
                config::ROBOTS
                    .iter()
                    .map(|r| r.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        let desc = config::robot(robot).with_context(|| format!("no description of {robot}"))?;
        Ok(Self {
            profile,
            robot: desc,
            sections: param_sections(profile),
        })
    }

    /// Every row the node serves, with its section.
    pub fn rows(&self) -> impl Iterator<Item = (&'static Section, &'static Field)> + '_ {
        self.sections
            .iter()
            .flat_map(|s| s.fields.iter().map(move |f| (*s, f)))
    }

    /// The rows of the robot's parameter file (the simulator's `--params` keys).
    pub fn file_rows(&self) -> impl Iterator<Item = &'static Field> + '_ {
        self.rows()
            .filter(|(s, _)| self.robot.file.contains(&s.name))
            .map(|(_, f)| f)
    }

    /// The row called `name`; an unknown name is an error listing the closest names.
    pub fn field(&self, name: &str) -> Result<&'static Field> {
        if let Some((_, f)) = self.rows().find(|(_, f)| f.name == name) {
            return Ok(f);
        }
        let mut near: Vec<(usize, &str)> = self
            .rows()
            .map(|(_, f)| {
                (
                    distance(&name.to_lowercase(), &f.name.to_lowercase()),
                    f.name,
                )
            })
            .collect();
        near.sort_unstable();
        let close: Vec<&str> = near
            .iter()
            .filter(|(d, n)| *d <= 2.max(n.len() / 3))
            .take(4)
            .map(|(_, n)| *n)
            .collect();
        let all: Vec<&str> = self.rows().map(|(_, f)| f.name).collect();
        if close.is_empty() {
            bail!(
                "no parameter called `{name}` on a {} node (its parameters: {})",
                self.profile.name,
                all.join(", ")
            )
        }
        bail!(
            "no parameter called `{name}` on a {} node; did you mean {}? (all: {})",
            self.profile.name,
            close
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(" or "),
            all.join(", ")
        )
    }

    /// The row of wire id `id`.
    pub fn field_by_id(&self, id: u16) -> Option<&'static Field> {
        self.rows().map(|(_, f)| f).find(|f| f.id == id)
    }

    /// Whether `key` is a plant-only key of this robot's files (not on the node).
    pub fn is_plant_key(&self, key: &str) -> bool {
        PLANT_KEYS
            .iter()
            .any(|k| k.0 == self.profile.name && k.1 == key)
    }
}

/// Edit distance (Levenshtein) of two names, for the suggestions.
pub fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The wire value of a command-line `text` for `field`: a number, or a choice's name.
pub fn parse_value(field: &Field, text: &str) -> Result<f32> {
    if let Some(code) = field.choice_code(text) {
        return Ok(code);
    }
    let v: f32 = text.parse().with_context(|| match field.kind {
        Kind::Choice(names) => format!(
            "`{text}` is no value of {} (one of: {})",
            field.name,
            names.join(", ")
        ),
        _ => format!("`{text}` is no number (parameter {})", field.name),
    })?;
    Ok(v)
}

/// The wire value of a TOML value for `field` (what the simulator's files hold: a float, an
/// integer, or a choice's name).
pub fn from_toml(field: &Field, v: &toml::Value) -> Result<f32> {
    #[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss)]
    match v {
        toml::Value::Float(x) => Ok(*x as f32),
        toml::Value::Integer(i) => Ok(*i as f32),
        toml::Value::String(s) => field.choice_code(s).with_context(|| match field.kind {
            Kind::Choice(names) => format!(
                "`{s}` is no value of {} (one of: {})",
                field.name,
                names.join(", ")
            ),
            _ => format!("{} takes a number, not the string `{s}`", field.name),
        }),
        other => bail!("{} = {other}: a number or a choice name", field.name),
    }
}

/// The TOML form of `field`'s wire value `v`: a choice's name, a whole number, or the float
/// that prints as the shortest decimal of the `f32` (so 0.1 stays 0.1, not 0.10000000149).
pub fn to_toml(field: &Field, v: f32) -> toml::Value {
    match field.kind {
        Kind::Choice(names) => {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let i = v as usize;
            names.get(i).map_or_else(
                || toml::Value::Float(f64::from(v)),
                |n| toml::Value::String((*n).to_owned()),
            )
        }
        #[allow(clippy::cast_possible_truncation)]
        Kind::Integer => toml::Value::Integer(v as i64),
        Kind::Real => toml::Value::Float(shortest(v)),
    }
}

/// The `f64` of the shortest decimal that reads back as `v` (`f32`'s `Display`).
pub fn shortest(v: f32) -> f64 {
    format!("{v}").parse().unwrap_or(f64::from(v))
}

/// `field`'s wire value `v` for people: the choice's name or the number, and the unit.
pub fn show(field: &Field, v: f32) -> String {
    let text = match to_toml(field, v) {
        toml::Value::String(s) => s,
        other => other.to_string(),
    };
    if field.unit.is_empty() {
        text
    } else {
        format!("{text} {}", field.unit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_looked_up_and_unknown_ones_get_close_suggestions() {
        let p = NodeParams::of("rp").unwrap();
        assert_eq!(p.field("k_u").unwrap().id, 0x0011);
        let e = format!("{:#}", p.field("k_uu").unwrap_err());
        assert!(e.contains("did you mean `k_u`"), "{e}");
        let e = format!("{:#}", p.field("tc").unwrap_err());
        assert!(e.contains("`T_c`"), "{e}");
        let e = format!("{:#}", p.field("zzzzzzzzzzzz").unwrap_err());
        assert!(
            e.contains("its parameters:") && e.contains("watchdog_periods"),
            "{e}"
        );
        assert!(NodeParams::of("scara").is_err());
    }

    #[test]
    fn edit_distance_is_levenshtein() {
        assert_eq!(distance("kitten", "sitting"), 3);
        assert_eq!(distance("", "abc"), 3);
        assert_eq!(distance("T_c", "T_c"), 0);
    }

    #[test]
    fn toml_values_round_trip_through_the_wire_form() {
        let p = NodeParams::of("rp").unwrap();
        for (_, f) in p.rows() {
            let v = f.default;
            let t = to_toml(f, v);
            assert_eq!(from_toml(f, &t).unwrap(), v, "{}", f.name);
        }
        let src = p.field("lambda_source").unwrap();
        assert_eq!(parse_value(src, "sensor").unwrap(), 1.0);
        assert_eq!(shortest(0.1), 0.1);
        assert!(parse_value(p.field("k_u").unwrap(), "fast").is_err());
    }
}
