//! Checkpoints resume exactly, and a damaged one is refused with a clear error.

use rand::SeedableRng;
use rand_pcg::Pcg64;
use sac::{ReplayBuffer, Sac, SacConfig, load_checkpoint, save_checkpoint};
use vts_core::Transition;

fn fill(buffer: &mut ReplayBuffer, agent: &mut Sac, n: usize) {
    for i in 0..n {
        let x = (i as f32 * 0.37).sin();
        let obs = [x, -x, 0.5];
        let a = agent.act(&obs, false);
        buffer.push(&Transition {
            obs: &obs,
            action: &a,
            reward: x,
            next_obs: &[-x, x, 0.5],
            terminated: i % 11 == 0,
            truncated: false,
            discount: 0.99,
        });
    }
}

fn train(agent: &mut Sac, buffer: &mut ReplayBuffer, rng: &mut Pcg64, steps: usize) -> Vec<f64> {
    (0..steps)
        .map(|_| {
            fill(buffer, agent, 1);
            let batch = buffer.sample(8, rng, tch::Device::Cpu);
            agent.update(&batch).unwrap().critic_loss
        })
        .collect()
}

/// Trains `cfg` for 10 updates, checkpoints, trains 10 more; then loads the checkpoint and
/// trains the same 10 again: the losses, the action and the temperature must be the same bits.
fn resumes_exactly(cfg: &SacConfig, name: &str) {
    let dir = std::env::temp_dir().join(format!("sac-ckpt-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.ckpt");

    let mut agent = Sac::new(3, 2, cfg, 42).unwrap();
    let mut buffer = ReplayBuffer::new(3, 2, cfg.buffer_capacity);
    let mut rng = Pcg64::seed_from_u64(7);
    fill(&mut buffer, &mut agent, 60); // wraps the buffer of 50
    train(&mut agent, &mut buffer, &mut rng, 10);
    let rng_json = serde_json::to_string(&rng).unwrap();
    save_checkpoint(
        &path,
        &agent,
        &buffer,
        &serde_json::json!({ "rng": rng_json }),
    )
    .unwrap();
    let straight = train(&mut agent, &mut buffer, &mut rng, 10);
    let straight_act = agent.act(&[0.1, 0.2, 0.3], false);

    let loaded = load_checkpoint(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    let (mut agent2, mut buffer2) = (loaded.agent, loaded.buffer);
    let mut rng2: Pcg64 = serde_json::from_str(loaded.extra["rng"].as_str().unwrap()).unwrap();
    assert_eq!(agent2.updates(), 10);
    assert_eq!(buffer2.len(), 50);
    let resumed = train(&mut agent2, &mut buffer2, &mut rng2, 10);
    assert_eq!(straight, resumed, "{name}: losses after resume differ");
    assert_eq!(straight_act, agent2.act(&[0.1, 0.2, 0.3], false), "{name}");
    assert_eq!(agent.alpha().to_bits(), agent2.alpha().to_bits(), "{name}");
    std::fs::remove_dir_all(&dir).ok();
}

fn small() -> SacConfig {
    SacConfig {
        hidden: vec![32, 32],
        batch_size: 8,
        buffer_capacity: 50,
        ..SacConfig::default()
    }
}

#[test]
fn a_resumed_run_repeats_an_uninterrupted_one() {
    resumes_exactly(&small(), "auto");
}

#[test]
fn a_resumed_run_repeats_under_a_fixed_temperature_and_the_relu6_head() {
    // A fixed temperature of 0 has log alpha = -inf, which JSON has no number for: the
    // checkpoint must still load (this case failed before vts_core::nonfinite; 0.05 and the
    // relu6 head passed already, and are here for coverage).
    for alpha in [0.0, 0.05] {
        let cfg = SacConfig {
            entropy: sac::Entropy::Fixed { alpha },
            ..small()
        };
        resumes_exactly(&cfg, &format!("fixed-{alpha}"));
        let agent = Sac::new(3, 2, &cfg, 1).unwrap();
        assert!((agent.alpha() - alpha).abs() <= 1e-15, "{}", agent.alpha());
    }
    let relu6 = SacConfig {
        first_squash: sac::FirstSquash::Relu6,
        ..small()
    };
    resumes_exactly(&relu6, "relu6");
}

#[test]
fn damaged_or_foreign_files_are_refused() {
    let cfg = SacConfig {
        hidden: vec![8],
        batch_size: 2,
        buffer_capacity: 10,
        ..SacConfig::default()
    };
    let dir = std::env::temp_dir().join(format!("sac-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("good.ckpt");
    let agent = Sac::new(2, 1, &cfg, 0).unwrap();
    save_checkpoint(
        &path,
        &agent,
        &ReplayBuffer::new(2, 1, 10),
        &serde_json::Value::Null,
    )
    .unwrap();
    assert!(
        !dir.join("good.tmp").exists(),
        "the temporary file is renamed away"
    );
    let bytes = std::fs::read(&path).unwrap();

    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    std::fs::write(dir.join("flipped.ckpt"), &flipped).unwrap();
    let err = load_checkpoint(&dir.join("flipped.ckpt"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("checksum"), "{err}");

    std::fs::write(dir.join("short.ckpt"), &bytes[..bytes.len() / 3]).unwrap();
    let err = load_checkpoint(&dir.join("short.ckpt"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("not a valid checkpoint"), "{err}");

    std::fs::write(
        dir.join("text.ckpt"),
        b"hello, this is not a checkpoint at all",
    )
    .unwrap();
    let err = load_checkpoint(&dir.join("text.ckpt"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("header"), "{err}");

    let err = load_checkpoint(&dir.join("missing.ckpt"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing.ckpt"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The updates a fresh agent has made, read back from a checkpoint file.
fn updates_in(path: &std::path::Path) -> u64 {
    load_checkpoint(path).unwrap().agent.updates()
}

#[test]
fn the_previous_checkpoint_stays_until_the_new_one_is_durable() {
    let cfg = SacConfig {
        hidden: vec![8],
        batch_size: 4,
        buffer_capacity: 20,
        ..SacConfig::default()
    };
    let dir = std::env::temp_dir().join(format!("sac-prev-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.ckpt");
    let previous = sac::previous_checkpoint(&path);
    assert_eq!(previous, dir.join("checkpoint.prev.ckpt"));

    let mut agent = Sac::new(3, 2, &cfg, 1).unwrap();
    let mut buffer = ReplayBuffer::new(3, 2, cfg.buffer_capacity);
    let mut rng = Pcg64::seed_from_u64(3);
    fill(&mut buffer, &mut agent, 10);
    let save = |agent: &Sac, buffer: &ReplayBuffer| {
        save_checkpoint(&path, agent, buffer, &serde_json::Value::Null)
    };
    save(&agent, &buffer).unwrap();
    assert!(!previous.exists(), "the first write has no predecessor");
    train(&mut agent, &mut buffer, &mut rng, 2);
    save(&agent, &buffer).unwrap();
    assert_eq!((updates_in(&path), updates_in(&previous)), (2, 0));
    train(&mut agent, &mut buffer, &mut rng, 3);
    save(&agent, &buffer).unwrap();
    assert_eq!((updates_in(&path), updates_in(&previous)), (5, 2));

    // A write that fails midway (the temporary file is a device that is always full) is an
    // error naming the file and the cause, and leaves both good checkpoints as they were.
    #[cfg(target_os = "linux")]
    {
        let tmp = dir.join("checkpoint.tmp");
        std::os::unix::fs::symlink("/dev/full", &tmp).unwrap();
        train(&mut agent, &mut buffer, &mut rng, 1);
        let err = save(&agent, &buffer).unwrap_err().to_string();
        assert!(
            err.contains("checkpoint.ckpt") && err.contains("No space left"),
            "{err}"
        );
        assert!(
            std::fs::symlink_metadata(&tmp).is_err(),
            "the partial file is removed"
        );
        assert_eq!((updates_in(&path), updates_in(&previous)), (5, 2));
    }
    std::fs::remove_dir_all(&dir).ok();
}
