//! A policy exported from a trained run (`baselines`' `Trainer::export_policy`) and acting
//! through `vts-policy`, which links no libtorch, takes the learner's deterministic action
//! (`Sac::act(obs, true)` on the trainer's scaled observation), for each action mapping.

use baselines::{Algo, RunConfig, Trainer};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use vts_core::DurationRange;
use vts_policy::{ActionMapping, Policy, PolicyFile};

/// A tiny run of `algo` trained for 400 steps: 100 gradient steps after the warm-up, so the
/// weights are the learner's, not their initial draw.
fn trained(algo: Algo, normalize_obs: bool, squash: sac::FirstSquash) -> Trainer {
    let mut cfg: RunConfig = baselines::paper_config(algo);
    cfg.sac.first_squash = squash;
    cfg.seed = 4;
    cfg.total_steps = 400;
    cfg.sac.hidden = vec![32, 32];
    cfg.sac.batch_size = 32;
    cfg.sac.buffer_capacity = 1000;
    cfg.train.random_steps = 300;
    cfg.train.learning_starts = 300;
    cfg.train.normalize_obs = normalize_obs;
    let mut trainer = Trainer::new(cfg).unwrap();
    while !trainer.finished() {
        trainer.step().unwrap();
    }
    assert!(trainer.agent().updates() >= 100);
    trainer
}

/// An observation in the environment's ranges: positions and velocities of a few metres (per
/// second), the last force within +-max_force newtons.
fn observation(rng: &mut Pcg64, max_force: f64) -> Vec<f64> {
    (0..11)
        .map(|i| {
            if i >= 9 {
                rng.random_range(-max_force..=max_force)
            } else {
                rng.random_range(-2.0..=2.0)
            }
        })
        .collect()
}

/// `u` mapped as `baselines`' `execute` maps it (vts-core's `DurationRange`, force times
/// max_force): the reference for the physical action.
fn baselines_physical(cfg: &RunConfig, u: &[f32]) -> Vec<f64> {
    let range = DurationRange::new(cfg.env.t_min, cfg.env.t_max).unwrap();
    let force = |x: f32| x as f64 * cfg.env.max_force;
    match cfg.action {
        baselines::ActionConfig::Variable {} => {
            let duration = match cfg.sac.first_squash {
                sac::FirstSquash::Tanh => range.from_unit(u[0] as f64),
                sac::FirstSquash::Relu6 => baselines::relu6_duration(range, u[0]),
            };
            vec![duration, force(u[1]), force(u[2])]
        }
        baselines::ActionConfig::Fixed { duration } => vec![duration, force(u[0]), force(u[1])],
        baselines::ActionConfig::Ctco { .. } => std::iter::once(range.from_unit(u[0] as f64))
            .chain(u[1..].iter().map(|&w| force(w)))
            .collect(),
    }
}

#[test]
fn the_exported_policy_acts_as_the_learner_for_every_action_mapping() {
    use sac::FirstSquash::{Relu6, Tanh};
    for (algo, normalize, squash) in [
        (Algo::Moseac, true, Tanh),
        (Algo::Sac20Hz, true, Tanh),
        (Algo::Ctco, true, Tanh),
        (Algo::Moseac, false, Tanh),
        // The published code's duration head: relu6 on the first output.
        (Algo::Moseac, false, Relu6),
    ] {
        let mut trainer = trained(algo, normalize, squash);
        let bytes = trainer
            .export_policy(Some("0123abc".into()))
            .unwrap()
            .to_bytes()
            .unwrap();
        let mut policy = Policy::from_bytes(&bytes).unwrap();
        let cfg = trainer.config().clone();
        assert_eq!(policy.obs_dim(), 11);
        assert_eq!(policy.action_dim(), cfg.action_dim());
        let mut rng = Pcg64::seed_from_u64(algo as u64 + 10);
        for _ in 0..200 {
            let obs = observation(&mut rng, cfg.env.max_force);
            let want = trainer.act_deterministic(&obs);
            // Two implementations (the learner's host copy and vts-policy's loops): compared to
            // a tolerance, as two arithmetic paths always are here, though they do the same
            // operations in the same order.
            let got = policy.act_normalised(&obs).unwrap().to_vec();
            assert_eq!(got.len(), want.len());
            for (a, b) in got.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= 1e-5,
                    "{algo} {normalize} {squash:?}: {got:?} vs {want:?}"
                );
            }
            let physical = policy.act_physical(&obs).unwrap().to_vec();
            let reference = baselines_physical(&cfg, &want);
            assert_eq!(physical.len(), reference.len());
            for (a, b) in physical.iter().zip(&reference) {
                // 1e-5 of the normalised action, in seconds or newtons.
                assert!(
                    (a - b).abs() <= 1e-5 * cfg.env.max_force.max(cfg.env.t_max),
                    "{algo}: {physical:?} vs {reference:?}"
                );
            }
        }
    }
}

#[test]
fn the_file_carries_the_run_that_made_it() {
    let trainer = trained(Algo::Seac, true, sac::FirstSquash::Tanh);
    let file =
        PolicyFile::from_bytes(&trainer.export_policy(None).unwrap().to_bytes().unwrap()).unwrap();
    assert_eq!(file.info.algorithm, "seac");
    assert_eq!(file.info.env_step, 400);
    assert_eq!(file.info.commit, None);
    let (config, reward) = baselines::policy_run(&file).unwrap();
    assert_eq!(&config, trainer.config());
    assert_eq!(&reward, trainer.reward());
    let cfg = trainer.config();
    assert_eq!(
        file.mapping,
        ActionMapping::Variable {
            t_min: cfg.env.t_min,
            t_max: cfg.env.t_max,
            max_force: cfg.env.max_force
        }
    );
    // The last force (entries 9 and 10) is divided by max_force, the rest left as it is.
    let mut divisor = vec![1.0; 11];
    divisor[9] = cfg.env.max_force;
    divisor[10] = cfg.env.max_force;
    assert_eq!(file.obs_divisor, divisor);
    let widths: Vec<_> = file.hidden.iter().map(|l| (l.inputs, l.outputs)).collect();
    assert_eq!(widths, [(11, 32), (32, 32)]);
    assert_eq!((file.mean.inputs, file.mean.outputs), (32, 3));

    // A file whose mapping disagrees with the configuration it carries is refused by name.
    let mut odd = file.clone();
    odd.mapping = ActionMapping::Variable {
        t_min: cfg.env.t_min,
        t_max: cfg.env.t_max,
        max_force: cfg.env.max_force * 2.0,
    };
    let e = baselines::policy_run(&odd).unwrap_err().to_string();
    assert!(e.contains("action mapping"), "{e}");
}
