//! Every configuration key refuses an out-of-range value with a message naming its full dotted
//! key, the valid range and the value given, by the path `vts train --set key=value` takes (the
//! preset's TOML table, one value changed, parsed and validated); every in-range value is
//! accepted; and every shipped configuration is valid.

use std::collections::BTreeSet;
use std::path::Path;

use baselines::{Algo, Preset, PresetConfig, RunConfig};
use proptest::prelude::*;
use toml::{Table, Value};

/// Every algorithm's configuration under every preset, as the TOML table `vts train` starts from.
fn bases() -> Vec<(String, Table)> {
    let mut out = Vec::new();
    for algo in Algo::ALL {
        for preset in Preset::ALL {
            out.push((format!("{algo}/{preset}"), preset.table(algo).unwrap()));
        }
    }
    out
}

/// Whether the dotted `key` is in `table`.
fn has(table: &Table, key: &str) -> bool {
    let mut t = table;
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        match t.get(*p).and_then(Value::as_table) {
            Some(inner) => t = inner,
            None => return false,
        }
    }
    t.contains_key(parts[parts.len() - 1])
}

/// `table` with the dotted `key` set to `value`, a table value replacing the old one whole (so
/// that `check_every = { episodes = 0 }` switches the variant).
fn with(table: &Table, key: &str, value: Value) -> Table {
    let mut table = table.clone();
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = &mut table;
    for p in &parts[..parts.len() - 1] {
        t = t.get_mut(*p).and_then(Value::as_table_mut).expect(key);
    }
    t.insert(parts[parts.len() - 1].to_owned(), value);
    table
}

/// A TOML value from its text, as `--set key=value` reads it.
fn toml_value(text: &str) -> Value {
    let mut t: Table = toml::from_str(&format!("v = {text}")).expect(text);
    t.remove("v").unwrap()
}

/// The error of the configuration `table`, or `None` when it is valid.
fn refusal(table: &Table) -> Option<String> {
    RunConfig::from_toml(&toml::to_string(table).unwrap())
        .err()
        .map(|e| e.to_string())
}

/// One out-of-range case: setting `set` to each of `bad` is refused, naming `names` (the key at
/// fault, usually `set` itself) and saying `says` (the valid range, in the message's words). It
/// applies to the configurations that have the key `when` (`set` itself, unless the key is
/// optional and absent from every shipped file).
struct Case {
    when: &'static str,
    set: &'static str,
    bad: &'static [&'static str],
    names: &'static str,
    says: &'static str,
}

const fn case(
    set: &'static str,
    bad: &'static [&'static str],
    names: &'static str,
    says: &'static str,
) -> Case {
    Case {
        when: set,
        set,
        bad,
        names,
        says,
    }
}

/// A [`case`] for an optional key, applied where the key `when` is.
const fn optional(when: &'static str, c: Case) -> Case {
    Case { when, ..c }
}

/// A range refusal: `<key> must be <range>, got <value>`.
const RANGE: &str = " must be ";

/// Every key's out-of-range values. A key whose every value of its type is valid is in
/// [`UNRESTRICTED`] instead.
const CASES: &[Case] = &[
    case("total_steps", &["0"], "total_steps", "an integer >= 1"),
    case("seed", &["-1"], "seed", "expected an integer >= 0"),
    // [env]
    case(
        "env.surface",
        &["-0.1", "nan", "inf"],
        "env.surface",
        "finite number >= 0",
    ),
    case(
        "env.surface",
        &["\"mud\""],
        "env.surface",
        "sunny, rain, snow, ice",
    ),
    case(
        "env.mass",
        &["0.0", "-3.0", "nan", "inf"],
        "env.mass",
        "> 0 kilograms",
    ),
    case(
        "env.gravity",
        &["-9.8", "nan", "-inf"],
        "env.gravity",
        ">= 0 m/s^2",
    ),
    case(
        "env.t_min",
        &["0.0", "-0.01", "nan", "inf"],
        "env.t_min",
        "> 0 seconds",
    ),
    case("env.t_min", &["2.0"], "env.t_min", "<= t_max (1)"),
    case("env.t_max", &["nan", "inf"], "env.t_max", ">= t_min (0.01)"),
    // Below t_min: the pair is out of order, reported at t_min with t_max's value.
    case("env.t_max", &["0.001"], "env.t_min", "<= t_max (0.001)"),
    case(
        "env.max_force",
        &["0.0", "-1.0", "nan", "inf"],
        "env.max_force",
        "> 0 newtons",
    ),
    case(
        "env.max_speed",
        &["0.0", "-2.0", "nan", "inf"],
        "env.max_speed",
        "> 0 m/s",
    ),
    case(
        "env.contact_radius",
        &["0.0", "-0.05", "0.6", "nan", "inf"],
        "env.contact_radius",
        "> 0 metres and <= world_half_extent / 2 (0.5)",
    ),
    case(
        "env.world_half_extent",
        &["0.0", "-1.0", "nan", "inf"],
        "env.world_half_extent",
        "> 0 metres",
    ),
    case("env.max_steps", &["0"], "env.max_steps", ">= 1"),
    case(
        "env.max_steps",
        &["-1", "5000000000"],
        "env.max_steps",
        "[0, 4294967295]",
    ),
    case(
        "env.collision",
        &["\"sideways\""],
        "env.collision",
        "`swept` or `endpoint`",
    ),
    // [sac]
    case(
        "sac.gamma",
        &["1.0", "-0.1", "1.5", "nan", "inf"],
        "sac.gamma",
        "in [0, 1)",
    ),
    case(
        "sac.hidden",
        &["[]", "[0]", "[64, 0]"],
        "sac.hidden",
        "non-empty list of widths >= 1",
    ),
    case(
        "sac.hidden",
        &["[-1]"],
        "sac.hidden",
        "expected an integer >= 0",
    ),
    case(
        "sac.batch_size",
        &["0"],
        "sac.batch_size",
        "an integer >= 1",
    ),
    case(
        "sac.batch_size",
        &["-1"],
        "sac.batch_size",
        "expected an integer >= 0",
    ),
    // Past its own limit, before the buffer it must fit in is looked at (a batch above the
    // buffer is reported at buffer_capacity, below).
    case(
        "sac.batch_size",
        &["2000000"],
        "sac.batch_size",
        "<= 16384 (transitions)",
    ),
    case(
        "sac.buffer_capacity",
        &["0", "255"],
        "sac.buffer_capacity",
        ">= batch_size (256)",
    ),
    case(
        "sac.actor_lr",
        &["0.0", "-3e-5", "nan", "inf"],
        "sac.actor_lr",
        "a finite number > 0",
    ),
    case(
        "sac.critic_lr",
        &["0.0", "-3e-5", "nan", "inf"],
        "sac.critic_lr",
        "a finite number > 0",
    ),
    case(
        "sac.entropy.auto.init",
        &["0.0", "-0.1", "nan", "inf"],
        "sac.entropy.auto.init",
        "a finite number > 0",
    ),
    case(
        "sac.entropy.auto.target",
        &["nan", "inf", "-inf"],
        "sac.entropy.auto.target",
        "a finite number of nats",
    ),
    case(
        "sac.entropy.auto.lr",
        &["0.0", "-1.0", "nan", "inf"],
        "sac.entropy.auto.lr",
        "a finite number > 0",
    ),
    case(
        "sac.entropy",
        &[
            "{ fixed = { alpha = -0.1 } }",
            "{ fixed = { alpha = nan } }",
        ],
        "sac.entropy.fixed.alpha",
        "a finite number >= 0",
    ),
    case(
        "sac.tau",
        &["0.0", "1.5", "-0.1", "nan", "inf"],
        "sac.tau",
        "in (0, 1]",
    ),
    case(
        "sac.log_std_min",
        &["2.0", "3.0", "nan", "-inf"],
        "sac.log_std_min",
        "a finite number < log_std_max (2)",
    ),
    case(
        "sac.log_std_max",
        &["nan", "inf"],
        "sac.log_std_max",
        "a finite number",
    ),
    case(
        "sac.log_std_max",
        &["-25.0"],
        "sac.log_std_min",
        "< log_std_max (-25)",
    ),
    case(
        "sac.adam_beta1",
        &["1.0", "-0.1", "nan"],
        "sac.adam_beta1",
        "in [0, 1)",
    ),
    case(
        "sac.adam_beta2",
        &["1.0", "-0.1", "inf"],
        "sac.adam_beta2",
        "in [0, 1)",
    ),
    case(
        "sac.adam_eps",
        &["0.0", "-1e-8", "nan", "inf"],
        "sac.adam_eps",
        "a finite number > 0",
    ),
    case("sac.device", &["\"tpu\""], "sac.device", "`cpu` or `cuda`"),
    case(
        "sac.first_squash",
        &["\"sigmoid\""],
        "sac.first_squash",
        "`tanh` or `relu6`",
    ),
    // [train]
    case(
        "train.random_steps",
        &["-1"],
        "train.random_steps",
        "expected an integer >= 0",
    ),
    case(
        "train.learning_starts",
        &["-1"],
        "train.learning_starts",
        "expected an integer >= 0",
    ),
    case(
        "train.update_every",
        &["0"],
        "train.update_every",
        "an integer >= 1",
    ),
    case(
        "train.gradient_steps",
        &["0"],
        "train.gradient_steps",
        "an integer >= 1",
    ),
    case(
        "train.eval_every",
        &["0"],
        "train.eval_every",
        "an integer >= 1",
    ),
    case(
        "train.eval_episodes",
        &["0"],
        "train.eval_episodes",
        "an integer >= 1",
    ),
    case(
        "train.checkpoint_every",
        &["0"],
        "train.checkpoint_every",
        "an integer >= 1",
    ),
    case(
        "train.tasks",
        &[
            "[{ agent = [1.5, 0.0], goal = [0.5, 0.5], obstacle = [0.0, 0.0] }]",
            "[{ agent = [0.0, 0.0], goal = [nan, 0.5], obstacle = [0.0, 0.0] }]",
        ],
        "train.tasks[0]",
        "finite and inside the world [-1, 1]^2",
    ),
    // [reward], MOSEAC
    case(
        "reward.psi",
        &["-1.0", "nan", "inf"],
        "reward.psi",
        "a finite number >= 0",
    ),
    case(
        "reward.alpha_m_init",
        &["-0.5", "nan", "inf"],
        "reward.alpha_m_init",
        "a finite number >= 0",
    ),
    case(
        "reward.t_min",
        &["0.0", "-0.01", "nan", "inf"],
        "reward.t_min",
        "a finite number of seconds > 0",
    ),
    optional(
        "reward.psi",
        case(
            "reward.alpha_m_max",
            &["0.5", "nan", "inf"],
            "reward.alpha_m_max",
            "a finite number >= alpha_m_init (1) or absent",
        ),
    ),
    case(
        "reward.t_min",
        &["0.02"],
        "reward.t_min",
        "equal to env.t_min (0.01) seconds",
    ),
    case(
        "reward.check_every.env_steps",
        &["0"],
        "reward.check_every.env_steps",
        "an integer >= 1",
    ),
    case(
        "reward.check_every",
        &["{ episodes = 0 }"],
        "reward.check_every.episodes",
        "an integer >= 1",
    ),
    case(
        "reward.episode_average",
        &["{ per_slots = 0 }"],
        "reward.episode_average.per_slots",
        "an integer >= 1",
    ),
    case(
        "reward.slope",
        &["{ padded = 0 }", "{ padded = 1 }", "{ padded = 1000001 }"],
        "reward.slope.padded",
        "an integer from 2 (a slope needs two points) to 1000000",
    ),
    // A value of the wrong type inside a tagged section is reported at the section; an unknown
    // variant names its key.
    case(
        "reward.slope",
        &["{ padded = -1 }"],
        "reward",
        "expected an integer >= 0",
    ),
    case(
        "reward.form",
        &["\"definition2\""],
        "reward.form",
        "`definition1`",
    ),
    case(
        "reward.terminal",
        &["\"scaled\"", "\"Unscaled\""],
        "reward.terminal",
        "`unscaled`",
    ),
    case(
        "reward.short_check",
        &["\"drop\"", "\"Keep\""],
        "reward.short_check",
        "`keep`",
    ),
    // [reward], SEAC
    case(
        "reward.w_task",
        &["0.0", "-1.0"],
        "reward.w_task",
        "a finite number > 0",
    ),
    case(
        "reward.w_task",
        &["nan", "inf"],
        "reward.w_task",
        "a finite number",
    ),
    case(
        "reward.w_energy",
        &["-0.1"],
        "reward.w_energy",
        "a finite number >= 0",
    ),
    case(
        "reward.w_energy",
        &["nan"],
        "reward.w_energy",
        "a finite number",
    ),
    case(
        "reward.w_time",
        &["-1.0"],
        "reward.w_time",
        "a finite number >= 0",
    ),
    case(
        "reward.w_time",
        &["-inf"],
        "reward.w_time",
        "a finite number",
    ),
    // [action]
    case(
        "action.duration",
        &["0.001", "2.0", "0.0", "nan", "inf"],
        "action.duration",
        "in [env.t_min, env.t_max] = [0.01, 1] seconds",
    ),
    case(
        "action.n_basis",
        &["0", "1025"],
        "action.n_basis",
        "an integer from 1 to 1024 (what a policy file can hold)",
    ),
    case(
        "action.dt",
        &["0.001", "2.0", "nan", "inf"],
        "action.dt",
        "in [env.t_min, env.t_max] = [0.01, 1] seconds",
    ),
    case(
        "action.option_reward",
        &["\"product\""],
        "action.option_reward",
        "`sum` or `integral`",
    ),
    case(
        "action.option_penalty",
        &["-0.01", "nan", "inf"],
        "action.option_penalty",
        "a finite number >= 0",
    ),
];

/// Keys whose every value of their type is valid: seeds, switches, and the warm-up counts (0 acts
/// and learns from the first step; a count past `total_steps` only makes a run that never acts
/// on, or never trains, its policy, which a short smoke run may want).
const UNRESTRICTED: &[&str] = &[
    "algo",
    "train.eval_seed",
    "train.normalize_obs",
    "train.truncation",
    "train.warmup",
    "reward.kind",
    "action.kind",
];

#[test]
fn every_out_of_range_value_is_refused_naming_its_dotted_key_and_range() {
    for c in CASES {
        let mut applied = 0;
        for (name, base) in bases().iter().filter(|(_, b)| has(b, c.when)) {
            for bad in c.bad {
                let err = refusal(&with(base, c.set, toml_value(bad)))
                    .unwrap_or_else(|| panic!("{name}: {} = {bad} was accepted", c.set));
                let at = format!("{} = {bad} ({name}): {err}", c.set);
                let named = err.starts_with(&format!("{}{RANGE}", c.names))
                    || err.starts_with(&format!("{}: ", c.names));
                assert!(named, "the message should open with {}: {at}", c.names);
                assert!(
                    err.contains(c.says),
                    "the message should say {:?}: {at}",
                    c.says
                );
                if err.contains(RANGE) {
                    assert!(
                        err.contains(", got "),
                        "the message should show the value: {at}"
                    );
                }
                assert!(!err.contains('\n'), "one line, no TOML snippet: {at}");
                applied += 1;
            }
        }
        assert!(applied > 0, "{} is in no shipped configuration", c.set);
    }
}

/// Every leaf key of `table`, dotted.
fn leaves(table: &Table, path: &str, out: &mut BTreeSet<String>) {
    for (k, v) in table {
        let key = if path.is_empty() {
            k.clone()
        } else {
            format!("{path}.{k}")
        };
        match v {
            Value::Table(t) => leaves(t, &key, out),
            _ => {
                out.insert(key);
            }
        }
    }
}

#[test]
fn every_key_of_every_shipped_configuration_has_its_range_checked() {
    let mut keys = BTreeSet::new();
    for (_, base) in bases() {
        leaves(&base, "", &mut keys);
    }
    let covered = |key: &str| {
        UNRESTRICTED.contains(&key)
            || CASES
                .iter()
                .any(|c| key == c.set || key.starts_with(&format!("{}.", c.set)))
    };
    let missing: Vec<&String> = keys.iter().filter(|k| !covered(k)).collect();
    assert!(
        missing.is_empty(),
        "keys with no out-of-range case in CASES (nor in UNRESTRICTED): {missing:?}"
    );
}

#[test]
fn a_refusal_reads_key_range_and_value() {
    let base = Preset::Paper.table(Algo::Moseac).unwrap();
    let err = refusal(&with(&base, "sac.tau", Value::Float(1.5))).unwrap();
    assert_eq!(err, "sac.tau must be in (0, 1], got 1.5");
    let err = refusal(&with(&base, "env.max_steps", Value::Integer(-1))).unwrap();
    assert_eq!(
        err,
        "env.max_steps: invalid value: integer `-1`, expected an integer in [0, 4294967295]"
    );
    // Standalone, a section's own check names the key within it.
    let sac = sac::SacConfig {
        tau: 1.5,
        ..sac::SacConfig::default()
    };
    assert_eq!(
        sac.validate().unwrap_err().to_string(),
        "tau must be in (0, 1], got 1.5"
    );
}

#[test]
fn every_shipped_configuration_is_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let names = |dir: &Path| -> BTreeSet<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    let algos: BTreeSet<String> = Algo::ALL.iter().map(|a| a.name().to_owned()).collect();
    // Every file is an algorithm's preset, so none escapes the checks below.
    assert_eq!(names(&root), algos, "configs/*.toml");
    assert_eq!(
        names(&root.join("published")),
        algos,
        "configs/published/*.toml"
    );
    for algo in Algo::ALL {
        let text = std::fs::read_to_string(root.join(format!("{algo}.toml"))).unwrap();
        let cfg = RunConfig::from_toml(&text).unwrap_or_else(|e| panic!("{algo}: {e}"));
        assert_eq!(cfg.algo, algo);
        for preset in Preset::ALL {
            let cfg = preset
                .config(algo)
                .unwrap_or_else(|e| panic!("{algo}/{preset}: {e}"));
            cfg.validate().unwrap();
        }
    }
    // The library defaults too.
    vts_env::EnvConfig::default().validate().unwrap();
    sac::SacConfig::default().validate().unwrap();
    moseac_sched::MoseacConfig::default().validate().unwrap();
    baselines::LoopConfig::<vts_env::Task>::default()
        .validate()
        .unwrap();
}

/// A float key, the values it refuses (besides NaN and the infinities) and those it accepts.
struct FloatKey {
    key: &'static str,
    refused: std::ops::Range<f64>,
    accepted: std::ops::RangeInclusive<f64>,
}

const fn float(
    key: &'static str,
    refused: std::ops::Range<f64>,
    accepted: std::ops::RangeInclusive<f64>,
) -> FloatKey {
    FloatKey {
        key,
        refused,
        accepted,
    }
}

/// Float keys whose range does not depend on another key's value at its default. A key "> 0"
/// refuses [-1e6, 0) here and 0 in [`CASES`]; "accepted" spans orders of magnitude.
const FLOATS: &[FloatKey] = &[
    float("env.mass", -1e6..0.0, 1e-6..=1e6),
    float("env.gravity", -1e6..-1e-12, 0.0..=1e3),
    float("env.max_force", -1e6..0.0, 1e-6..=1e6),
    float("env.max_speed", -1e6..0.0, 1e-6..=1e6),
    // At least 2 * contact_radius.
    float("env.world_half_extent", -1e6..0.0, 0.2..=1e6),
    float("env.contact_radius", -1e6..0.0, 1e-9..=0.5),
    // Below t_min the pair is reported at t_min (in CASES); above every fixed duration (1/20 s)
    // and CTCO's base step it is accepted.
    float("env.t_max", 0.0..0.0, 0.05..=1e6),
    float("sac.gamma", 1.0..1e6, 0.0..=0.999_999),
    float("sac.tau", 1.000_001..1e6, 1e-9..=1.0),
    float("sac.actor_lr", -1e6..0.0, 1e-12..=10.0),
    float("sac.critic_lr", -1e6..0.0, 1e-12..=10.0),
    float("sac.adam_eps", -1e6..0.0, 1e-30..=1.0),
    float("sac.adam_beta1", 1.0..1e6, 0.0..=0.999_999),
    float("sac.adam_beta2", -1e6..-1e-12, 0.0..=0.999_999),
    float("sac.log_std_min", 2.0..1e6, -1e6..=1.999),
    float("sac.entropy.auto.init", -1e6..0.0, 1e-9..=1e3),
    float("sac.entropy.auto.lr", -1e6..0.0, 1e-12..=10.0),
    float("sac.entropy.auto.target", 0.0..0.0, -1e6..=1e6),
    float("reward.psi", -1e6..-1e-12, 0.0..=1e3),
    float("reward.alpha_m_init", -1e6..-1e-12, 0.0..=1e3),
    float("reward.w_task", -1e6..0.0, 1e-9..=1e6),
    float("reward.w_energy", -1e6..-1e-12, 0.0..=1e6),
    float("reward.w_time", -1e6..-1e-12, 0.0..=1e6),
];

/// A value no float key accepts.
fn non_finite() -> impl Strategy<Value = f64> {
    prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn float_keys_refuse_non_finite_and_out_of_range_values(
        i in 0..FLOATS.len(),
        nf in non_finite(),
        unit in 0.0..1.0f64,
        pick_finite in any::<bool>(),
    ) {
        let k = &FLOATS[i];
        let r = &k.refused;
        let x = if pick_finite && r.start < r.end {
            r.start + unit * (r.end - r.start)
        } else {
            nf
        };
        let mut applied = 0;
        for (name, base) in bases().iter().filter(|(_, b)| has(b, k.key)) {
            let err = refusal(&with(base, k.key, Value::Float(x)));
            let err = err.unwrap_or_else(|| panic!("{name}: {} = {x} was accepted", k.key));
            prop_assert!(err.starts_with(&format!("{} must be ", k.key)), "{name}: {err}");
            applied += 1;
        }
        prop_assert!(applied > 0, "{} is in no shipped configuration", k.key);
    }

    #[test]
    fn float_keys_accept_every_value_in_range(i in 0..FLOATS.len(), unit in 0.0..=1.0f64) {
        let k = &FLOATS[i];
        let (lo, hi) = (*k.accepted.start(), *k.accepted.end());
        // Spread over orders of magnitude when the range is positive.
        let x = if lo > 0.0 {
            (lo.ln() + unit * (hi.ln() - lo.ln())).exp().clamp(lo, hi)
        } else {
            lo + unit * (hi - lo)
        };
        for (name, base) in bases().iter().filter(|(_, b)| has(b, k.key)) {
            let err = refusal(&with(base, k.key, Value::Float(x)));
            prop_assert!(err.is_none(), "{name}: {} = {x}: {err:?}", k.key);
        }
    }
}

/// Every key of `table`, tables included, by its dotted path, in the order of the file.
fn all_keys(table: &Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        out.push(key.clone());
        if let Value::Table(inner) = v {
            all_keys(inner, &key, out);
        }
    }
}

/// Sets the dotted `key` of `table` to `value`, unless an earlier change replaced a table on
/// its way.
fn set_leaf(table: &mut Table, key: &str, value: Value) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        match t.get_mut(*p).and_then(Value::as_table_mut) {
            Some(inner) => t = inner,
            None => return,
        }
    }
    t.insert(parts[parts.len() - 1].to_owned(), value);
}

/// The values a hostile or careless user types: the edges of every integer type, huge and tiny
/// floats, NaN and the infinities, words, empty and huge lists, tables where a number belongs.
fn hostile() -> impl Strategy<Value = Value> {
    prop_oneof![
        prop_oneof![
            Just(i64::MAX),
            Just(i64::MIN),
            Just(u32::MAX as i64 + 1),
            Just(2_147_483_648),
            Just(1_000_000_000_000),
            Just(100_000_000),
            Just(-1),
            Just(0),
            Just(1),
        ]
        .prop_map(Value::Integer),
        prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(1e308),
            Just(9e307),
            Just(1e300),
            Just(-1e300),
            Just(1e-300),
            Just(5e-324),
            Just(0.0),
            Just(-0.0),
        ]
        .prop_map(Value::Float),
        any::<i64>().prop_map(Value::Integer),
        any::<f64>().prop_map(Value::Float),
        "[a-z_]{0,12}".prop_map(Value::String),
        Just(Value::Boolean(true)),
        prop::collection::vec(
            prop_oneof![Just(100_000_000i64), Just(0), Just(4096), Just(1)],
            0..12
        )
        .prop_map(|v| Value::Array(v.into_iter().map(Value::Integer).collect())),
        Just(Value::Table(Table::new())),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// A few hundred random mutations of the shipped configurations (every `configs/*.toml`,
    /// under each preset), one to three keys each set to a hostile value, as `vts train --set`
    /// would lay them over the preset: parsing and validation return (exit 0 or 2 in `vts`),
    /// never panic, and a configuration they accept allocates no more than the documented
    /// bounds: the replay buffer, the hidden layers, the evaluation set and the environment's
    /// limits.
    #[test]
    fn mutated_configs_are_accepted_within_bounds_or_refused_by_name(
        base in 0..(Algo::ALL.len() * Preset::ALL.len()),
        picks in prop::collection::vec((any::<prop::sample::Index>(), hostile()), 1..4),
    ) {
        let (name, mut table) = bases().swap_remove(base);
        let mut keys = Vec::new();
        all_keys(&table, "", &mut keys);
        for (pick, value) in picks {
            let key = pick.get(&keys).clone();
            set_leaf(&mut table, &key, value);
        }
        let text = toml::to_string(&table).unwrap();
        match RunConfig::from_toml(&text) {
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(!msg.is_empty() && !msg.contains('\n'), "{name}: {msg}");
                // A message shows a number in at most 30 characters (1e308, not 309 digits).
                prop_assert!(
                    !msg.split(|c: char| !c.is_ascii_digit()).any(|d| d.len() > 30),
                    "{name}: {msg}"
                );
            }
            Ok(cfg) => {
                let s = &cfg.sac;
                prop_assert!(s.buffer_capacity <= sac::SacConfig::MAX_BUFFER_CAPACITY);
                prop_assert!(
                    sac::ReplayBuffer::bytes(cfg.env_obs_dim(), cfg.action_dim(), s.buffer_capacity)
                        <= sac::ReplayBuffer::bytes(11, 3, sac::SacConfig::MAX_BUFFER_CAPACITY)
                );
                prop_assert!(s.batch_size <= sac::SacConfig::MAX_BATCH_SIZE);
                prop_assert!(s.hidden.len() <= sac::SacConfig::MAX_HIDDEN_LAYERS);
                prop_assert!(s.hidden.iter().all(|&w| w <= sac::SacConfig::MAX_HIDDEN_WIDTH));
                prop_assert!(s.hidden_weights() <= sac::SacConfig::MAX_HIDDEN_WEIGHTS);
                prop_assert!(
                    cfg.train.eval_episodes <= vts_run::protocol::MAX_EVAL_TASKS as usize
                );
                let e = &cfg.env;
                prop_assert!(e.world_half_extent <= vts_env::limits::MAX_WORLD_HALF_EXTENT);
                prop_assert!(e.t_max <= vts_env::limits::MAX_T_MAX);
                // The evaluation tasks draw without panicking.
                vts_env::evaluation_tasks(cfg.train.eval_seed, 2, e);
            }
        }
    }
}

/// Every size has its bound at the bound itself and is refused one past it, by its key.
#[test]
fn each_size_is_refused_one_past_its_bound() {
    let base = baselines::paper_config(Algo::Moseac);
    let refused = |cfg: RunConfig, key: &str| {
        let msg = cfg.validate().unwrap_err().to_string();
        assert!(msg.starts_with(key), "{key}: {msg}");
    };
    let mut cfg = base.clone();
    cfg.sac.buffer_capacity = sac::SacConfig::MAX_BUFFER_CAPACITY;
    cfg.sac.batch_size = sac::SacConfig::MAX_BATCH_SIZE;
    cfg.sac.hidden = vec![sac::SacConfig::MAX_HIDDEN_WIDTH; 2];
    cfg.train.eval_episodes = vts_run::protocol::MAX_EVAL_TASKS as usize;
    cfg.validate().unwrap();
    let mut c = cfg.clone();
    c.sac.buffer_capacity += 1;
    refused(c, "sac.buffer_capacity");
    let mut c = cfg.clone();
    c.sac.batch_size += 1;
    refused(c, "sac.batch_size");
    let mut c = cfg.clone();
    c.sac.hidden = vec![sac::SacConfig::MAX_HIDDEN_WIDTH + 1];
    refused(c, "sac.hidden");
    let mut c = cfg.clone();
    c.sac.hidden = vec![1; sac::SacConfig::MAX_HIDDEN_LAYERS + 1];
    refused(c, "sac.hidden");
    let mut c = cfg.clone();
    c.sac.hidden = vec![sac::SacConfig::MAX_HIDDEN_WIDTH; 3];
    refused(c, "sac.hidden");
    let mut c = cfg;
    c.train.eval_episodes += 1;
    refused(c, "train.eval_episodes");
}

/// `algo`'s policy file at step 0 (the paper's configuration), its reward state's JSON changed by
/// `edit`, as `vts eval --policy` reads it: the error, or `None` when it is accepted.
fn policy_with_reward_state(
    algo: Algo,
    edit: impl FnOnce(&mut serde_json::Value),
) -> Option<String> {
    let mut cfg = baselines::paper_config(algo);
    cfg.sac.hidden = vec![4];
    let mut file = baselines::Trainer::new(cfg)
        .unwrap()
        .export_policy(None)
        .unwrap();
    let mut state: serde_json::Value =
        serde_json::from_str(file.info.reward_state.as_deref().unwrap()).unwrap();
    edit(&mut state);
    file.info.reward_state = Some(state.to_string());
    baselines::policy_run(&file).err().map(|e| e.to_string())
}

/// A policy file's stored reward state enters every reward it evaluates: a value out of range
/// there is refused by its key, as the same value in the configuration is, and a state of another
/// scheme than the configuration's reward is refused.
#[test]
fn a_policy_files_reward_state_out_of_range_is_refused_by_key() {
    assert_eq!(policy_with_reward_state(Algo::Moseac, |_| {}), None);
    assert_eq!(policy_with_reward_state(Algo::Seac, |_| {}), None);
    let moseac = |key: &'static str, v: serde_json::Value| {
        move |s: &mut serde_json::Value| s["moseac"][key] = v
    };
    // JSON has no NaN: serde_json writes one as null, and a hand edit writes a string.
    for (key, v, named) in [
        ("alpha_m", serde_json::json!(null), "alpha_m"),
        ("alpha_m", serde_json::json!("NaN"), "alpha_m"),
        ("alpha_m", serde_json::json!(-1.0), "alpha_m"),
        ("alpha_eps", serde_json::json!(5.0), "alpha_eps"),
    ] {
        let msg = policy_with_reward_state(Algo::Moseac, moseac(key, v.clone()))
            .unwrap_or_else(|| panic!("{key} = {v} accepted"));
        assert!(msg.contains(named), "{key} = {v}: {msg}");
    }
    let msg = policy_with_reward_state(Algo::Moseac, |s| {
        s["moseac"]["config"]["psi"] = serde_json::json!(-1.0)
    })
    .expect("psi = -1 accepted");
    assert!(msg.contains("psi"), "{msg}");
    for (key, v) in [
        ("w_task", serde_json::json!(null)),
        ("w_task", serde_json::json!(-1.0)),
        ("w_energy", serde_json::json!(-0.5)),
        ("w_time", serde_json::json!("inf")),
    ] {
        let msg = policy_with_reward_state(Algo::Seac, |s| s["seac"][key] = v.clone())
            .unwrap_or_else(|| panic!("seac {key} = {v} accepted"));
        assert!(msg.contains(&format!("seac.{key}")), "{key} = {v}: {msg}");
    }
    // SEAC's weights under a MOSEAC configuration, and the task reward under SEAC's.
    let msg = policy_with_reward_state(Algo::Moseac, |s| {
        *s = serde_json::json!({"seac": {"w_task": 1.0, "w_energy": 0.1, "w_time": 1.0}})
    })
    .expect("a SEAC state under MOSEAC accepted");
    assert!(msg.contains("reward state"), "{msg}");
    let msg = policy_with_reward_state(Algo::Seac, |s| *s = serde_json::json!("task"))
        .expect("the task reward's state under SEAC accepted");
    assert!(msg.contains("reward state"), "{msg}");
}
