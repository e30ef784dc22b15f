//! The shipped configurations, read by every crate that reads them.

use baselines::{Algo, Preset, PresetConfig, RunConfig};
use vts_env::KinematicsEnv;

#[test]
fn every_shipped_config_is_an_algorithm_that_builds_its_environment() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut seen = Vec::new();
    for dir in ["configs", "configs/published"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            // The file is named after an algorithm `vts-run` knows.
            let algo: Algo = stem
                .parse()
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let preset = if dir == "configs" {
                Preset::Paper
            } else {
                Preset::Published
            };
            let cfg = preset.config(algo).unwrap();
            assert_eq!(cfg.algo, algo, "{}", path.display());
            if preset == Preset::Paper {
                let text = std::fs::read_to_string(&path).unwrap();
                assert_eq!(
                    RunConfig::from_toml(&text).unwrap(),
                    cfg,
                    "{}",
                    path.display()
                );
            }
            KinematicsEnv::new(cfg.env.clone())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            seen.push((preset, algo));
        }
    }
    for algo in Algo::ALL {
        for preset in Preset::ALL {
            assert!(
                seen.contains(&(preset, algo)),
                "no {preset} file for {algo}"
            );
        }
    }
}
