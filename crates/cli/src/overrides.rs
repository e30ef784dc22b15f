//! Building a run's configuration: the algorithm's config under a preset (`paper` or
//! `published`), then a file, then `--set key=value`.
//!
//! Everything is checked before any work starts or any directory is made: an unknown key, a
//! value of the wrong type or out of range is an error naming the key.

use std::path::Path;

use anyhow::{Context, Result, bail};
use baselines::{Algo, EnvSpec, PendulumSection, Preset, PresetConfig, RunConfig};
use toml::{Table, Value};

/// Merges `over` into `base` ([`baselines::merge`]), as an `anyhow` error.
fn merge(base: &mut Table, over: Table, path: &str) -> Result<()> {
    Ok(baselines::merge(base, over, path)?)
}

/// Parses the value of `--set key=value` as TOML, or as a bare string (`surface=ice`). A
/// number TOML cannot hold (an integer past `i64::MAX`, such as 18446744073709551615) is an
/// error naming the key, the value and the range, not a string that a number key then refuses
/// as "invalid type: string".
fn parse_value(key: &str, text: &str) -> Result<Value> {
    if let Some(v) = toml::from_str::<Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
    {
        return Ok(v);
    }
    let digits = text.strip_prefix(['+', '-']).unwrap_or(text);
    if !digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit() || c == '_') {
        bail!(
            "{key} must be an integer from {} to {} (the range of a TOML integer), got {text}",
            i64::MIN,
            i64::MAX
        );
    }
    Ok(Value::String(text.to_owned()))
}

/// `value` at the dotted path `parts`, as nested tables.
fn nested(parts: &[&str], value: Value) -> Table {
    let mut over = Table::new();
    let mut cursor = &mut over;
    for part in &parts[..parts.len() - 1] {
        cursor = cursor
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()))
            .as_table_mut()
            .expect("just inserted a table");
    }
    cursor.insert(parts[parts.len() - 1].to_owned(), value);
    over
}

/// Sets a dotted key. A key the configuration already has takes the value (a section that
/// changes its kind or its variant is replaced whole, see [`baselines::merge`]). A key it does
/// not have yet, such as an optional one the preset leaves out (`reward.alpha_m_max`), is added
/// if the configuration with it still reads as a run's; otherwise the error names the key and
/// the keys its table has.
pub fn set(table: &mut Table, key: &str, value: Value) -> Result<()> {
    set_for::<vts_env::EnvConfig>(table, key, value)
}

/// [`set`] in the configuration of a run of environment `C`.
pub fn set_for<C: EnvSpec>(table: &mut Table, key: &str, value: Value) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        bail!("--set {key}: a key is a dotted path such as sac.actor_lr");
    }
    let unknown = match merge(table, nested(&parts, value.clone()), "") {
        Ok(()) => return Ok(()),
        Err(e) => e,
    };
    // Insert it, creating tables on the way, and keep it only if the whole still reads.
    let mut with = table.clone();
    let mut cursor = &mut with;
    for part in &parts[..parts.len() - 1] {
        let slot = cursor
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        let Some(t) = slot.as_table_mut() else {
            return Err(unknown);
        };
        cursor = t;
    }
    cursor.insert(parts[parts.len() - 1].to_owned(), value);
    // Whether the key is one a configuration may have: serde alone (its unknown-field checks),
    // not the range checks, which run once every flag is in (`resolve`), so that a value may
    // wait for a later flag that makes it valid, and a bad value is reported as one.
    let text = toml::to_string(&with).expect("a TOML table serialises");
    match toml::from_str::<RunConfig<C>>(&text) {
        Ok(_) => {
            *table = with;
            Ok(())
        }
        Err(e) if e.to_string().contains("unknown field") => Err(unknown),
        Err(e) => Err(anyhow::Error::new(e).context(format!("--set {key}"))),
    }
}

/// `config` with each `--env KEY=VALUE` set in its `[env]` table (KEY an environment key such
/// as `collision` or `max_steps`), checked as a run's configuration; the error names the flag,
/// the key and, for an unknown one, the keys `[env]` has.
pub fn with_env(config: &RunConfig, envs: &[String]) -> Result<RunConfig> {
    let mut table: Table =
        toml::from_str(&config.to_toml()).expect("a run's configuration reads back as TOML");
    let keys = table
        .get("env")
        .and_then(Value::as_table)
        .map(|env| env.keys().cloned().collect::<Vec<_>>().join(", "))
        .unwrap_or_default();
    for s in envs {
        let Some((key, value)) = s.split_once('=') else {
            bail!("--env {s}: expected key=value, e.g. --env collision=endpoint");
        };
        let key = key.trim();
        if key.is_empty() || key.contains('.') {
            bail!("--env {s}: the key is one of [env]'s: {keys}");
        }
        let dotted = format!("env.{key}");
        let value = parse_value(&dotted, value.trim()).with_context(|| format!("--env {s}"))?;
        set(&mut table, &dotted, value).with_context(|| format!("--env {s}"))?;
    }
    let all = env_flags(envs);
    let text = toml::to_string(&table).expect("a TOML table serialises");
    let cfg = RunConfig::from_toml(&text).with_context(|| all.clone())?;
    cfg.validate().with_context(|| all)?;
    Ok(cfg)
}

/// The flags `--env K=V --env ...` as given, for messages.
pub fn env_flags(envs: &[String]) -> String {
    format!("--env {}", envs.join(" --env "))
}

/// Arguments of `vts config`.
#[derive(clap::Args)]
pub struct ConfigArgs {
    /// The algorithm: moseac, seac, ctco, sac-20hz or sac-60hz.
    #[arg(long, value_parser = crate::parse_algo)]
    algo: Algo,
    /// Where the values come from: paper or published (as for `vts train`).
    #[arg(long, value_parser = crate::parse_preset, default_value = "paper")]
    preset: Preset,
    /// A TOML file overriding the preset's values.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// Override one key, as a dotted path (repeatable, applied last).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

/// `vts config`: prints the configuration `vts train` would run with these flags, every key, or
/// the error it would stop with, without training. `cargo xtask experiments` checks a sweep's
/// points with it before starting any run.
pub fn print_config(args: ConfigArgs) -> Result<(), crate::Failure> {
    let cfg = resolve(
        args.algo,
        args.preset,
        args.config.as_deref(),
        &args.sets,
        &[],
    )
    .and_then(|cfg| cfg.validate().map(|()| cfg).map_err(anyhow::Error::new))
    .map_err(crate::Failure::input)?;
    print!("{}", cfg.to_toml());
    Ok(())
}

/// The resolved configuration of a new run.
pub fn resolve(
    algo: Algo,
    preset: Preset,
    file: Option<&Path>,
    sets: &[String],
    extra: &[(&str, Value)],
) -> Result<RunConfig> {
    let table = preset.table(algo)?;
    let text = layered::<vts_env::EnvConfig>(table, file, sets, extra)?;
    same_algo(RunConfig::from_toml(&text)?, algo)
}

/// The resolved configuration of a new run of `algo` on Gymnasium's Pendulum-v1 (`vts train
/// --env-kind pendulum`): `configs/pendulum/<algo>.toml`, then a file, then `--set`.
pub fn resolve_pendulum(
    algo: Algo,
    preset: Preset,
    file: Option<&Path>,
    sets: &[String],
    extra: &[(&str, Value)],
) -> Result<RunConfig<PendulumSection>> {
    if preset != Preset::Paper {
        bail!(
            "--preset {}: the pendulum has one configuration per algorithm, configs/pendulum/<algo>.toml (leave --preset out)",
            preset.name()
        );
    }
    let Some(text) = baselines::pendulum_toml(algo) else {
        bail!(
            "--algo {algo}: no configuration of it on the pendulum; moseac, seac and sac-20hz have one (configs/pendulum/)"
        );
    };
    let table: Table = toml::from_str(text).expect("the shipped pendulum configs are valid TOML");
    let text = layered::<PendulumSection>(table, file, sets, extra)?;
    same_algo(RunConfig::parse(&text)?, algo)
}

/// `table` with `file`, `sets` and `extra` laid over it, as TOML text, each key checked as one a
/// run of environment `C` may have.
fn layered<C: EnvSpec>(
    mut table: Table,
    file: Option<&Path>,
    sets: &[String],
    extra: &[(&str, Value)],
) -> Result<String> {
    if let Some(file) = file {
        let text = std::fs::read_to_string(file)
            .with_context(|| format!("reading --config {}", file.display()))?;
        let over: Table = toml::from_str(&text)
            .with_context(|| format!("parsing --config {}", file.display()))?;
        merge(&mut table, over, "").with_context(|| format!("in --config {}", file.display()))?;
    }
    for s in sets {
        let Some((key, value)) = s.split_once('=') else {
            bail!("--set {s}: expected key=value, e.g. --set sac.actor_lr=2e-4");
        };
        let value = parse_value(key.trim(), value.trim()).with_context(|| format!("--set {s}"))?;
        set_for::<C>(&mut table, key.trim(), value).with_context(|| format!("--set {s}"))?;
    }
    for (key, value) in extra {
        set_for::<C>(&mut table, key, value.clone())?;
    }
    Ok(toml::to_string(&table).expect("a TOML table serialises"))
}

/// `cfg`, if its algorithm is `algo` (`--algo`).
fn same_algo<C: EnvSpec>(cfg: RunConfig<C>, algo: Algo) -> Result<RunConfig<C>> {
    if cfg.algo != algo {
        bail!(
            "algo = {:?} in the configuration, but --algo {algo}",
            cfg.algo.name()
        );
    }
    Ok(cfg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sets(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn overrides_apply_in_order_and_name_bad_keys() {
        let cfg = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["sac.hidden=[64, 64]", "env.surface=sunny", "reward.psi=0.1"]),
            &[],
        )
        .unwrap();
        assert_eq!(cfg.sac.hidden, vec![64, 64]);
        assert_eq!(cfg.env.surface, vts_env::Surface::Sunny);

        let err = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["sac.learning_rate=1"]),
            &[],
        )
        .unwrap_err();
        let msg = format!("{err:#}");
        assert!(
            msg.contains("sac.learning_rate") && msg.contains("actor_lr"),
            "{msg}"
        );

        let err = resolve(
            Algo::Seac,
            Preset::Paper,
            None,
            &sets(&["sac.batch_size=\"big\""]),
            &[],
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("batch_size"), "{err:#}");

        let err = resolve(
            Algo::Seac,
            Preset::Paper,
            None,
            &sets(&["env.t_min=0"]),
            &[],
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("t_min"), "{err:#}");
    }

    #[test]
    fn an_unknown_variant_names_its_dotted_key_and_the_valid_values() {
        for (set, key, valid) in [
            (
                "reward.form=\"nonsense\"",
                "reward.form",
                "`definition1` or `gain_on_penalty`",
            ),
            (
                "reward.terminal=\"nonsense\"",
                "reward.terminal",
                "`unscaled` or `shaped`",
            ),
            (
                "reward.short_check=\"nonsense\"",
                "reward.short_check",
                "`keep` or `discard`",
            ),
            (
                "reward.kind=\"nonsense\"",
                "reward.kind",
                "`moseac`, `seac`, `task`",
            ),
            (
                "reward.check_every={nonsense=1}",
                "reward.check_every",
                "`env_steps` or `episodes`",
            ),
            (
                "sac.first_squash=\"nonsense\"",
                "sac.first_squash",
                "`tanh` or `relu6`",
            ),
            (
                "action.kind=\"nonsense\"",
                "action.kind",
                "`variable`, `fixed`, `ctco`",
            ),
        ] {
            let err =
                resolve(Algo::Moseac, Preset::Published, None, &sets(&[set]), &[]).unwrap_err();
            let msg = format!("{err:#}");
            assert!(
                msg.contains(&format!("{key}: unknown variant `nonsense`")) && msg.contains(valid),
                "--set {set}: {msg}"
            );
        }
    }

    #[test]
    fn set_reaches_optional_keys_and_switches_tagged_sections() {
        // An optional key the preset leaves out.
        let cfg = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["reward.alpha_m_max=3"]),
            &[],
        )
        .unwrap();
        let baselines::RewardConfig::Moseac(m) = &cfg.reward else {
            panic!("a MOSEAC reward: {:?}", cfg.reward);
        };
        assert_eq!(m.alpha_m_max, Some(3.0));
        // The later paper's name of the cap reads as the same key.
        let same = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["reward.alpha_max=3"]),
            &[],
        )
        .unwrap();
        assert_eq!(same.reward, cfg.reward);
        // An externally tagged section switched to another variant.
        let cfg = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&[
                "reward.check_every={episodes=10}",
                "sac.entropy={fixed={alpha=0.05}}",
            ]),
            &[],
        )
        .unwrap();
        let baselines::RewardConfig::Moseac(m) = &cfg.reward else {
            panic!("a MOSEAC reward: {:?}", cfg.reward);
        };
        assert_eq!(m.check_every, moseac_sched::CheckEvery::Episodes(10));
        assert_eq!(cfg.sac.entropy, sac::Entropy::Fixed { alpha: 0.05 });
        // The same range checks as a file: a bad value of an added key is refused by name, as
        // a range error, not as an unknown key.
        let err = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["reward.alpha_m_max=-1"]),
            &[],
        )
        .unwrap_err();
        let msg = format!("{err:#}");
        assert!(
            msg.contains(
                "reward.alpha_m_max must be a finite number >= alpha_m_init (1) or absent, got -1"
            ) && !msg.contains("unknown"),
            "{msg}"
        );
        // Flags that are valid together are accepted in any order, an added key among them
        // while the others are still inconsistent (reward.t_min must equal env.t_min).
        for order in [[0, 1, 2], [2, 1, 0]] {
            let flags = [
                "env.t_min=0.02",
                "reward.alpha_m_max=5.0",
                "reward.t_min=0.02",
            ];
            let flags: Vec<String> = order.iter().map(|&i| flags[i].to_owned()).collect();
            resolve(Algo::Moseac, Preset::Paper, None, &flags, &[]).unwrap();
        }
        let err = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["reward.check_every={episodes=0}"]),
            &[],
        )
        .unwrap_err();
        assert!(format!("{err:#}").contains("check_every"), "{err:#}");
        // A key no configuration has is still an unknown key, named with its table's keys.
        let err = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["reward.alpha_maximum=5"]),
            &[],
        )
        .unwrap_err();
        let msg = format!("{err:#}");
        assert!(
            msg.contains("reward.alpha_maximum") && msg.contains("psi"),
            "{msg}"
        );
    }

    #[test]
    fn a_changed_kind_replaces_the_section() {
        let cfg = resolve(
            Algo::Moseac,
            Preset::Paper,
            None,
            &sets(&["reward={kind=\"task\"}"]),
            &[],
        )
        .unwrap();
        assert_eq!(cfg.reward, baselines::RewardConfig::Task {});
    }
}
