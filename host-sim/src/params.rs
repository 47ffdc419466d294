//! Robot parameter files (TOML) for `model`, `run` and `hil`: one key set per robot.
//!
//! The keys are the row names of the firmware's configuration description
//! ([`firmware::config`], docs/parameters.md): RRP arm (Ex. 1) `L, m1, m2, m3, dc1, dc2, dc3,
//! Ic1, Ic2, Ic3, g0`; RP arm (Ex. 3) `I1, I2, m2, d, L`; single link (Ex. 2) `I, m_dc, l, g0`
//! and its tip payload `m_p, I_p`; plus the plant-only keys of [`PLANT_KEYS`] (the RRP plant's
//! `I_off, q3_min, q3_max`, which the firmware's model does not have). All at the top level of
//! the file, values in SI units.
//!
//! A file overlays the defaults it is applied to (the firmware's for `model`, the scenario's
//! for `run` and `hil`): only the keys it names change. A missing file is an error naming the
//! path; an unknown key is an error naming the key and the file; the values are checked
//! against their rows and by the firmware's constructors (the error names the key and file).
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use firmware::config::{self, Described};
use firmware::model::link::{Link, LinkParams, Payload};
use firmware::model::rp::{RpArm, RpParams};
use firmware::model::rrp::{RrpArm, RrpParams};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A key a robot's file may hold that only the host plant uses: (robot, key, unit, doc).
pub type PlantKey = (&'static str, &'static str, &'static str, &'static str);

/// The plant-only keys (the plant's descriptions, [`crate::plant::robots`], have them; the
/// firmware's model does not).
pub const PLANT_KEYS: &[PlantKey] = &[
    (
        "rrp",
        "I_off",
        "kg m^2",
        "The other diagonal entries of the three barycentric inertias (irrelevant for planar \
         motion; > 0), default 0.01.",
    ),
    (
        "rrp",
        "q3_min",
        "m",
        "Lower stop of the prismatic joint q3, default 0.05.",
    ),
    (
        "rrp",
        "q3_max",
        "m",
        "Upper stop of the prismatic joint q3, default 3.",
    ),
];

/// The text of docs/parameters.md: the firmware's table of every described row
/// ([`firmware::config::docs::write_markdown`]), then the plant-only keys.
pub fn markdown() -> String {
    let mut text = String::new();
    // writing into a String cannot fail
    let _ = firmware::config::docs::write_markdown(&mut text);
    text.push_str("## Plant-only keys of the parameter files (host-sim)\n\n");
    text.push_str("| robot | name | unit | description |\n| --- | --- | --- | --- |\n");
    for (robot, key, unit, doc) in PLANT_KEYS {
        text.push_str(&format!("| {robot} | `{key}` | {unit} | {doc} |\n"));
    }
    text
}

/// Every key a parameter file of `robot` may hold: its file sections' rows, then its
/// plant-only keys.
pub fn keys(robot: &str) -> anyhow::Result<Vec<&'static str>> {
    let r = config::robot(robot).with_context(|| format!("no robot called {robot}"))?;
    let rows = config::all_sections()
        .filter(|s| r.file.contains(&s.name))
        .flat_map(|s| s.fields.iter().map(|f| f.name));
    let plant = PLANT_KEYS.iter().filter(|k| k.0 == robot).map(|k| k.1);
    Ok(rows.chain(plant).collect())
}

/// A robot's parameter file, read and its keys checked.
#[derive(Debug, Clone)]
pub struct ParamFile {
    path: PathBuf,
    table: toml::Table,
}

impl ParamFile {
    /// Reads `path` as a parameter file of `robot` (`rp`, `rrp`, `link`): a missing or
    /// unreadable file, bad TOML or a key the robot does not have is an error naming the file
    /// (and the key).
    pub fn load(path: &Path, robot: &str) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read parameter file {}", path.display()))?;
        let table: toml::Table = toml::from_str(&text)
            .with_context(|| format!("bad parameter file {}", path.display()))?;
        let known = keys(robot)?;
        if let Some(k) = table.keys().find(|k| !known.contains(&k.as_str())) {
            bail!(
                "unknown key `{k}` in parameter file {} (the {robot} keys are: {})",
                path.display(),
                known.join(", ")
            );
        }
        Ok(Self {
            path: path.to_owned(),
            table,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `base` with the keys of this file that `T` has replaced by the file's values (the
    /// other keys of the robot are for other parts: the plant's, the model's).
    pub fn overlay<T: Serialize + DeserializeOwned>(&self, base: &T) -> anyhow::Result<T> {
        let mut t = toml::Table::try_from(base).context("serializing the defaults")?;
        for (k, v) in &self.table {
            if t.contains_key(k) {
                t.insert(k.clone(), v.clone());
            }
        }
        t.try_into()
            .with_context(|| format!("bad parameter file {}", self.path.display()))
    }

    /// [`Self::overlay`] for a described firmware configuration, each value then checked
    /// against its row.
    pub fn overlay_described<T>(&self, base: &T) -> anyhow::Result<T>
    where
        T: Serialize + DeserializeOwned + Described,
    {
        let t = self.overlay(base)?;
        t.check()
            .with_context(|| format!("bad parameter file {}", self.path.display()))?;
        Ok(t)
    }
}

/// The firmware configuration `T` from the defaults and, if given, the parameter file of
/// `robot` over them.
fn described<T>(path: Option<&Path>, robot: &str) -> anyhow::Result<T>
where
    T: Serialize + DeserializeOwned + Described + Default,
{
    match path {
        Some(p) => ParamFile::load(p, robot)?.overlay_described(&T::default()),
        None => Ok(T::default()),
    }
}

fn source(path: Option<&Path>) -> String {
    path.map_or_else(|| "defaults".to_owned(), |p| p.display().to_string())
}

/// The RRP arm (Ex. 1) of a parameter file over the firmware's defaults, validated.
pub fn rrp_arm(path: Option<&Path>) -> anyhow::Result<(RrpParams, RrpArm)> {
    let p: RrpParams = described(path, "rrp")?;
    let arm = RrpArm::new(p).with_context(|| source(path))?;
    Ok((p, arm))
}

/// The RP arm (Ex. 3) of a parameter file over the firmware's defaults, validated.
pub fn rp_arm(path: Option<&Path>) -> anyhow::Result<(RpParams, RpArm)> {
    let p: RpParams = described(path, "rp")?;
    let arm = RpArm::new(p).with_context(|| source(path))?;
    Ok((p, arm))
}

/// The single link's parameters and tip payload (Ex. 2), as one parameter file holds them.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LinkFile {
    /// The link (I, m_dc, l, g0).
    #[serde(flatten)]
    pub link: LinkParams,
    /// Its tip payload (m_p, I_p).
    #[serde(flatten)]
    pub payload: Payload,
}

/// The single link and its payload (Ex. 2) of a parameter file over the firmware's defaults,
/// validated.
pub fn link(path: Option<&Path>) -> anyhow::Result<(LinkFile, Link, Payload)> {
    link_over(path, &LinkFile::default())
}

/// As [`link`], over `base` instead of the firmware's defaults (`ident` overlays a file on its
/// own scenario's link and payload).
pub fn link_over(
    path: Option<&Path>,
    base: &LinkFile,
) -> anyhow::Result<(LinkFile, Link, Payload)> {
    let f = match path {
        Some(p) => {
            let file = ParamFile::load(p, "link")?;
            LinkFile {
                link: file.overlay_described(&base.link)?,
                payload: file.overlay_described(&base.payload)?,
            }
        }
        None => *base,
    };
    let link = Link::new(f.link).with_context(|| source(path))?;
    let payload = Payload::new(f.payload.m_p, f.payload.i_p).with_context(|| source(path))?;
    Ok((f, link, payload))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::robots::{RpDescription, RrpDescription};

    fn file(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("host-sim-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn table_keys<T: Serialize>(t: &T) -> Vec<String> {
        let mut k: Vec<String> = toml::Table::try_from(t).unwrap().keys().cloned().collect();
        k.sort();
        k
    }

    #[test]
    fn docs_parameters_md_is_the_generated_table() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/parameters.md");
        let want = markdown();
        if std::env::var_os("UPDATE_DOCS").is_some() {
            std::fs::write(&path, &want).unwrap();
        }
        let have = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            have == want,
            "docs/parameters.md is stale: rerun with UPDATE_DOCS=1 \
             (cargo test -p host-sim --lib params)"
        );
        // every robot key is in it
        for r in config::ROBOTS {
            for k in keys(r.name).unwrap() {
                assert!(want.contains(&format!("`{k}`")), "{k}");
            }
        }
    }

    #[test]
    fn the_plant_descriptions_have_exactly_the_robot_keys() {
        // the plant's own (f64) descriptions and the firmware's rows plus PLANT_KEYS agree
        for (robot, plant) in [
            ("rrp", table_keys(&RrpDescription::default())),
            ("rp", table_keys(&RpDescription::default())),
        ] {
            let mut k: Vec<String> = keys(robot).unwrap().iter().map(|s| s.to_string()).collect();
            k.sort();
            assert_eq!(k, plant, "{robot}");
        }
    }

    #[test]
    fn a_partial_file_changes_only_its_keys() {
        let p = file("partial.toml", "L = 0.75\nq3_max = 2.5\n");
        let f = ParamFile::load(&p, "rrp").unwrap();
        let base = RrpDescription {
            m1: 100.0,
            ..RrpDescription::default()
        };
        let d = f.overlay(&base).unwrap();
        assert_eq!(
            d,
            RrpDescription {
                l: 0.75,
                q3_max: 2.5,
                ..base
            }
        );
        // the same file for the firmware's model: q3_max is the plant's, L the model's
        let m: RrpParams = f.overlay_described(&RrpParams::default()).unwrap();
        assert_eq!(
            m,
            RrpParams {
                l: 0.75,
                ..RrpParams::default()
            }
        );
    }

    #[test]
    fn unknown_keys_bad_values_and_missing_files_name_what_and_where() {
        let p = file("typo.toml", "m_1 = 50\n");
        let e = format!("{:#}", ParamFile::load(&p, "rrp").unwrap_err());
        assert!(e.contains("`m_1`") && e.contains("typo.toml"), "{e}");
        // the RP guide's key is `L`, not `l` (the link's)
        let p = file("rp-l.toml", "l = 1.0\n");
        assert!(ParamFile::load(&p, "rp").is_err());
        let p = file("neg.toml", "I1 = -1\n");
        let e = format!("{:#}", rp_arm(Some(&p)).unwrap_err());
        assert!(e.contains("I1") && e.contains("neg.toml"), "{e}");
        let p = std::env::temp_dir().join("no-such-dir-host-sim/params.toml");
        let e = format!("{:#}", rp_arm(Some(&p)).unwrap_err());
        assert!(e.contains("no-such-dir-host-sim/params.toml"), "{e}");
    }

    #[test]
    fn integers_read_as_reals_and_the_link_file_splits() {
        let p = file("link.toml", "m_dc = 1\nm_p = 0.25\n");
        let (f, _, w) = link(Some(&p)).unwrap();
        assert_eq!(f.link.m_dc, 1.0);
        assert_eq!(f.link.l, LinkParams::default().l);
        assert_eq!(w.m_p, 0.25);
        assert_eq!(rp_arm(None).unwrap().0, RpParams::default());
    }
}
