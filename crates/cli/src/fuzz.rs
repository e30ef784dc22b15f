//! What a user types into `vts train --set`, `vts rollout --task` and an `--actions` file gives
//! a value or an error, never a panic: arbitrary strings, and strings built from the real keys
//! and hostile values. Each property runs proptest's case count (`cargo xtask fuzz --cases N`
//! runs more).

use baselines::{Algo, Preset, PresetConfig};
use proptest::prelude::*;

/// Every dotted key of `table`, tables included.
fn keys(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let key = format!("{prefix}{k}");
        if let toml::Value::Table(t) = v {
            keys(t, &format!("{key}."), out);
        }
        out.push(key);
    }
}

/// The keys of MOSEAC's and CTCO's published configurations, and a few that are not keys.
fn known_keys() -> Vec<String> {
    let mut out = vec![
        String::new(),
        ".".into(),
        "reward.".into(),
        "env..t_min".into(),
        "sac.hidden.0".into(),
        "nonsense".into(),
    ];
    for algo in [Algo::Moseac, Algo::Ctco] {
        keys(&Preset::Published.table(algo).unwrap(), "", &mut out);
    }
    out
}

/// A value a hostile user types after `=`.
fn hostile_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_owned()),
        Just("-inf".to_owned()),
        Just("1e308".to_owned()),
        Just("-1".to_owned()),
        Just("0".to_owned()),
        Just("9223372036854775807".to_owned()),
        Just("18446744073709551615".to_owned()),
        Just("[100000000]".to_owned()),
        Just("[]".to_owned()),
        Just("{}".to_owned()),
        Just("{ nonsense = 1 }".to_owned()),
        Just("[[1, 2], [3]]".to_owned()),
        Just("1979-05-27T07:32:00Z".to_owned()),
        Just("\"\"".to_owned()),
        Just("=".to_owned()),
        any::<i64>().prop_map(|n| n.to_string()),
        any::<f64>().prop_map(|x| x.to_string()),
        "\\PC{0,16}",
    ]
}

proptest! {
    #[test]
    fn any_set_string_resolves_or_is_refused(
        key in prop::sample::select(known_keys()),
        value in hostile_value(),
        raw in "\\PC{0,24}",
        use_raw in any::<bool>(),
    ) {
        let set = if use_raw { raw } else { format!("{key}={value}") };
        let _ = crate::overrides::resolve(Algo::Moseac, Preset::Paper, None, &[set], &[]);
    }

    #[test]
    fn any_task_string_parses_or_is_refused(
        raw in "\\PC{0,48}",
        numbers in prop::collection::vec(hostile_value(), 0..8),
        use_raw in any::<bool>(),
    ) {
        let text = if use_raw { raw } else { numbers.join(",") };
        if let Ok(task) = crate::rollout::parse_task(&text) {
            prop_assert_eq!(text.split(',').count(), 6);
            let _ = task;
        }
    }

    #[test]
    fn any_pendulum_start_parses_and_starts_or_is_refused(
        raw in "\\PC{0,32}",
        numbers in prop::collection::vec(hostile_value(), 0..4),
        use_raw in any::<bool>(),
    ) {
        let text = if use_raw { raw } else { numbers.join(",") };
        if let Ok(start) = crate::rollout::parse_pendulum_start(&text) {
            prop_assert_eq!(text.split(',').count(), 2);
            // What `vts rollout` does next with it: the environment's own check, then a reset.
            let cfg = baselines::PendulumSection(vts_pendulum::PendulumConfig::default());
            if baselines::EnvSpec::validate_task(&cfg, 0, &start).is_ok() {
                let mut env = baselines::EnvSpec::build(&cfg, 1).unwrap();
                prop_assert!(env.reset_to(start.theta, start.thetadot).is_ok());
            }
        }
    }

    #[test]
    fn any_actions_file_parses_or_is_refused(
        raw in "(\\PC|\n){0,200}",
        lines in prop::collection::vec(prop::collection::vec(hostile_value(), 0..5), 0..6),
        use_raw in any::<bool>(),
    ) {
        let text = if use_raw {
            raw
        } else {
            lines.iter().map(|l| l.join(",")).collect::<Vec<_>>().join("\n")
        };
        if let Ok(actions) = crate::rollout::parse_actions(&text, "a.csv") {
            prop_assert!(actions.len() <= text.lines().count());
        }
    }
}
