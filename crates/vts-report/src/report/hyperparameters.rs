//! `## Hyperparameters`: each algorithm's resolved `config.toml`, one column per algorithm and
//! one row per dotted key.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use super::context::Report;
use crate::markdown::cell;

/// The table of every key of every finished algorithm's configuration.
pub fn write(r: &Report<'_>, w: &mut String) {
    let _ = writeln!(w, "## Hyperparameters\n");
    let configs: Vec<(String, BTreeMap<String, String>)> = r
        .groups
        .iter()
        .filter_map(|(algo, rs)| {
            let c = rs.iter().find_map(|r| r.config.as_ref())?;
            let mut flat = BTreeMap::new();
            flat.insert("seed".to_owned(), String::new());
            flatten("", c, &mut flat);
            let seeds: Vec<String> = rs
                .iter()
                .filter_map(|r| r.seed.map(|s| s.to_string()))
                .collect();
            flat.insert("seed".to_owned(), seeds.join(", "));
            Some((algo.clone(), flat))
        })
        .collect();
    if configs.is_empty() {
        let _ = writeln!(w, "No finished run has a `config.toml`.\n");
        return;
    }
    let _ = writeln!(
        w,
        "From each finished run's resolved `config.toml` (the seeds of all its runs in the `seed` row).\n"
    );
    let keys: BTreeSet<&String> = configs.iter().flat_map(|(_, c)| c.keys()).collect();
    let _ = write!(w, "| Key |");
    for (a, _) in &configs {
        let _ = write!(w, " {a} |");
    }
    let _ = write!(w, "\n| --- |");
    for _ in &configs {
        let _ = write!(w, " --- |");
    }
    let _ = writeln!(w);
    for k in keys {
        let _ = write!(w, "| `{k}` |");
        for (_, c) in &configs {
            let _ = write!(w, " {} |", c.get(k).map_or("—".to_owned(), |v| cell(v)));
        }
        let _ = writeln!(w);
    }
    let _ = writeln!(w);
}

/// Flattens a TOML table into dotted keys and their TOML text.
fn flatten(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            other => {
                out.insert(key, other.to_string());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{manifest, report, runs};

    #[test]
    fn flattening_gives_dotted_keys() {
        let t: toml::Table = "a = 1\n[sac]\nhidden = [256, 256]\n[sac.entropy.auto]\ninit = 0.12\n"
            .parse()
            .unwrap();
        let mut out = BTreeMap::new();
        flatten("", &t, &mut out);
        assert_eq!(out["a"], "1");
        assert_eq!(out["sac.hidden"], "[256, 256]");
        assert_eq!(out["sac.entropy.auto.init"], "0.12");
    }

    #[test]
    fn one_column_per_algorithm_and_a_dash_where_a_key_is_missing() {
        let mut runs = runs(12_000);
        runs[1]
            .config
            .as_mut()
            .unwrap()
            .insert("only_seac".into(), toml::Value::Integer(7));
        let m = manifest();
        let mut md = String::new();
        write(&report(&runs, &m), &mut md);
        for line in [
            "| Key | moseac | seac |\n| --- | --- | --- |\n",
            "| `algo` | \"moseac\" | \"seac\" |\n",
            "| `only_seac` | — | 7 |\n",
            "| `sac.hidden` | [256, 256] | [256, 256] |\n",
            "| `seed` | 0 | 0 |\n",
            "| `total_steps` | 12000 | 12000 |\n",
        ] {
            assert!(md.contains(line), "{line:?} missing:\n{md}");
        }

        let mut r = report(&runs, &m);
        r.groups.clear();
        let mut md = String::new();
        write(&r, &mut md);
        assert_eq!(
            md,
            "## Hyperparameters\n\nNo finished run has a `config.toml`.\n\n"
        );
    }
}
