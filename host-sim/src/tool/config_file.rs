//! `config dump` / `config load`: the node's parameters as the simulator's parameter file
//! (`examples/*.toml`, [`crate::params`]): the same keys (the description's row names), the
//! same value forms, so one file serves the simulator and the board. `dump` writes the rows of
//! the robot's file sections (what `host-sim ... --params` takes), `--all` every row the node
//! serves (a full backup); `load` writes every key of the file the node has (plant-only keys of
//! the simulator's files are skipped and said so) and checks each answer.
use std::path::Path;

use anyhow::{bail, Context, Result};
use firmware::config::Field;

use super::link::Link;
use super::params::{from_toml, show, to_toml, NodeParams};

/// The rows `dump` writes: the robot's file rows, or with `all` every row the node serves.
pub fn dump_rows(p: &NodeParams, all: bool) -> Vec<&'static Field> {
    if all {
        p.rows().map(|(_, f)| f).collect()
    } else {
        p.file_rows().collect()
    }
}

/// Reads `rows` from the node; the TOML text (a header comment, then `name = value` lines in
/// row order, each with its unit as a comment).
pub fn dump(link: &mut Link, p: &NodeParams, rows: &[&'static Field]) -> Result<String> {
    let mut out = format!(
        "# robot-tool config dump of node {} ({}): the simulator's parameter-file keys, SI units\n",
        link.node_id(),
        p.profile.title
    );
    for f in rows {
        let v = link.get(f)?;
        let value = to_toml(f, v);
        let unit = if f.unit.is_empty() {
            String::new()
        } else {
            format!("  # {}", f.unit)
        };
        out.push_str(&format!("{} = {value}{unit}\n", f.name));
    }
    Ok(out)
}

/// A parameter file read for the node: (row, wire value) in file order, and the keys skipped
/// (plant-only).
#[derive(Debug)]
pub struct Loaded {
    /// The writes.
    pub writes: Vec<(&'static Field, f32)>,
    /// Plant-only keys of the simulator, not on the node.
    pub skipped: Vec<String>,
}

/// Reads `path` as writes for a node of `p`: an unknown key is an error naming the key and
/// the close names.
pub fn read(path: &Path, p: &NodeParams) -> Result<Loaded> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read parameter file {}", path.display()))?;
    parse(&text, p).with_context(|| format!("parameter file {}", path.display()))
}

/// [`read`] of a file's text.
pub fn parse(text: &str, p: &NodeParams) -> Result<Loaded> {
    let table: toml::Table = toml::from_str(text).context("bad TOML")?;
    let mut writes = Vec::new();
    let mut skipped = Vec::new();
    // in the description's order (a combined check sees the rows in the order it was designed
    // for), then nothing else: every key must be a row or a plant key
    for (k, v) in &table {
        if p.is_plant_key(k) {
            skipped.push(k.clone());
            continue;
        }
        let f = p.field(k)?;
        writes.push((f, from_toml(f, v)?));
    }
    let order = |f: &Field| p.rows().position(|(_, r)| r.id == f.id);
    writes.sort_by_key(|(f, _)| order(f));
    Ok(Loaded { writes, skipped })
}

/// Puts the node in Config and writes `loaded`; the lines it prints (one per key).
pub fn load(link: &mut Link, loaded: &Loaded) -> Result<Vec<String>> {
    link.enter_config()?;
    let mut lines = Vec::new();
    for (f, v) in &loaded.writes {
        let got = link.set(f, *v)?;
        if got.to_bits() != v.to_bits() {
            bail!(
                "node {} took {} = {} but reports {}",
                link.node_id(),
                f.name,
                v,
                got
            );
        }
        lines.push(format!("set {} = {}", f.name, show(f, got)));
    }
    for k in &loaded.skipped {
        lines.push(format!("skipped {k} (a key of the simulated plant only)"));
    }
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every example file of the repository reads as node writes of its robot, and the TOML a
    /// dump writes of those values parses back to the same table.
    #[test]
    fn example_files_read_and_their_dump_text_round_trips() {
        for robot in ["rp", "rrp", "link"] {
            let p = NodeParams::of(robot).unwrap();
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../examples")
                .join(format!("{robot}.toml"));
            let loaded = read(&path, &p).unwrap();
            assert!(!loaded.writes.is_empty(), "{robot}");
            let text: String = loaded
                .writes
                .iter()
                .map(|(f, v)| format!("{} = {}\n", f.name, to_toml(f, *v)))
                .collect();
            let original: toml::Table =
                toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            let dumped: toml::Table = toml::from_str(&text).unwrap();
            for (k, v) in &dumped {
                assert_eq!(Some(v), original.get(k), "{robot}: {k}");
            }
            assert_eq!(
                dumped.len() + loaded.skipped.len(),
                original.len(),
                "{robot}"
            );
        }
    }

    #[test]
    fn an_unknown_key_names_the_close_ones() {
        let p = NodeParams::of("rp").unwrap();
        let e = format!("{:#}", parse("I_1 = 0.5\n", &p).unwrap_err());
        assert!(e.contains("`I1`"), "{e}");
        let e = format!(
            "{:#}",
            parse("lambda_source = \"magic\"\n", &p).unwrap_err()
        );
        assert!(e.contains("model, sensor"), "{e}");
    }
}
