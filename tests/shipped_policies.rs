//! Every trained policy the repository ships (`docs/results/<folder>/policies/<algo>.safetensors`)
//! is a policy file `vts-policy` loads, made by the algorithm it is named after, with the
//! committed evaluation beside it, and acts as libtorch computes the same network from the same
//! weights: on the states of its own rollouts on the paper's evaluation tasks and on random
//! observations in the environment's ranges.

use std::path::{Path, PathBuf};

use baselines::RunConfig;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use tch::{Kind, Tensor};
use vts_core::{Action, VtsEnv};
use vts_env::{KinematicsEnv, evaluation_tasks};
use vts_policy::{Dense, Policy, PolicyFile};

/// The shipped policy files of every results folder, by path.
fn shipped() -> Vec<PathBuf> {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&results)
        .unwrap()
        .map(|e| e.unwrap().path().join("policies"))
        .filter(|p| p.is_dir())
        .flat_map(|p| std::fs::read_dir(p).unwrap().map(|e| e.unwrap().path()))
        .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
        .collect();
    files.sort();
    files
}

/// The deterministic action of `file`'s network computed by libtorch in `f64` from the file's
/// `f32` values: `x / divisor` rounded to `f32` as the training loop does, each hidden layer
/// `relu(x W + b)`, then `tanh` of the mean head (`relu6` of its first output under the
/// published duration head). In `f64` the reference's own rounding is some 1e-15, whatever
/// kernel libtorch picks on this CPU, so what the comparison measures is `vts-policy`'s `f32`
/// arithmetic, which is the same on every CPU.
fn torch_action(file: &PolicyFile, obs: &[f64]) -> Vec<f64> {
    let f64s = |v: &[f32]| Tensor::from_slice(v).to_kind(Kind::Double);
    let dense = |l: &Dense, x: &Tensor| {
        let w = f64s(&l.weight).reshape([l.inputs as i64, l.outputs as i64]);
        x.matmul(&w) + f64s(&l.bias)
    };
    let scaled: Vec<f32> = obs
        .iter()
        .zip(&file.obs_divisor)
        .map(|(o, d)| (o / d) as f32)
        .collect();
    let mut x = f64s(&scaled).reshape([1, -1]);
    for layer in &file.hidden {
        x = dense(layer, &x).relu();
    }
    let mean = dense(&file.mean, &x).reshape([-1]);
    let mut u = Vec::<f64>::try_from(mean.tanh()).unwrap();
    if file.mapping.relu6_first() {
        u[0] = Vec::<f64>::try_from(mean.get(0).clamp(0.0, 6.0).reshape([1])).unwrap()[0];
    }
    u
}

/// Asserts that `policy` gives libtorch's normalised action on `obs` to 1e-5 (two arithmetic
/// paths, compared to a tolerance).
fn assert_same_action(name: &str, policy: &mut Policy, obs: &[f64]) {
    let want = torch_action(policy.file(), obs);
    let got = policy.act_normalised(obs).unwrap();
    assert_eq!(got.len(), want.len(), "{name}");
    for (a, b) in got.iter().zip(&want) {
        assert!(
            (f64::from(*a) - b).abs() <= 1e-5,
            "{name} on {obs:?}: {got:?} (vts-policy) vs {want:?} (libtorch)"
        );
    }
}

#[test]
fn every_shipped_policy_acts_as_libtorch_computes_its_network() {
    let files = shipped();
    assert!(
        !files.is_empty(),
        "no docs/results/*/policies/*.safetensors: the repository ships its trained policies"
    );
    for path in files {
        let name = path.display().to_string();
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let mut policy = Policy::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            policy.info().algorithm,
            stem,
            "{name}: named for its algorithm"
        );
        assert!(
            path.with_extension("eval.csv").is_file(),
            "{name}: its committed evaluation (vts eval --policy) ships beside it"
        );
        let cfg = RunConfig::from_toml(&policy.info().config_toml)
            .unwrap_or_else(|e| panic!("{name}: the run's configuration: {e}"));
        assert_eq!(policy.obs_dim(), cfg.env_obs_dim(), "{name}");
        // Its mapping, divisor and reward state fit its own configuration, as `vts eval
        // --policy` requires (the libtorch reference below reads them from the file itself).
        baselines::policy_run(policy.file())
            .unwrap_or_else(|e| panic!("{name}: does not fit its run's configuration: {e}"));

        // The states it visits: rollouts of its own actions on the first evaluation tasks.
        let mut env = KinematicsEnv::new(cfg.env.clone()).unwrap();
        let mut states = 0;
        for task in evaluation_tasks(2024, 5, &cfg.env) {
            let mut obs = env.reset_to(task);
            for _ in 0..cfg.env.max_steps {
                assert_same_action(&name, &mut policy, &obs);
                states += 1;
                // The option mapping (CTCO) runs base steps of its own: its first state only.
                let &[duration, fx, fy] = policy.act_physical(&obs).unwrap() else {
                    break;
                };
                let step = env.step(&Action::new(duration, vec![fx, fy])).unwrap();
                if step.terminated || step.truncated {
                    break;
                }
                obs = step.obs;
            }
        }
        assert!(states >= 5, "{name}: {states} states");

        // Random observations: positions and velocities of a few metres (per second), the
        // last duration within the range, the last force within +-max_force newtons.
        let mut rng = Pcg64::seed_from_u64(7);
        for _ in 0..200 {
            let obs: Vec<f64> = (0..policy.obs_dim())
                .map(|i| match i {
                    8 => rng.random_range(cfg.env.t_min..=cfg.env.t_max),
                    9.. => rng.random_range(-cfg.env.max_force..=cfg.env.max_force),
                    _ => rng.random_range(-2.0..=2.0),
                })
                .collect();
            assert_same_action(&name, &mut policy, &obs);
        }
    }
}
