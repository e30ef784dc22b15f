//! Checkpoints resume exactly, and a damaged one is refused with a clear error; whatever a file
//! holds (fuzzed bytes past a re-signed checksum, its header's values replaced by hostile ones),
//! reading it answers with a checkpoint or an error, never a panic.

use proptest::prelude::*;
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

/// A small valid checkpoint's bytes: obs 2, action 1, hidden [8], a buffer of 10 with 4 rows.
fn small_checkpoint() -> Vec<u8> {
    let cfg = SacConfig {
        hidden: vec![8],
        batch_size: 2,
        buffer_capacity: 10,
        ..SacConfig::default()
    };
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("sac-fuzz-src-{}-{call}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("small.ckpt");
    let mut agent = Sac::new(2, 1, &cfg, 0).unwrap();
    let mut buffer = ReplayBuffer::new(2, 1, 10);
    for i in 0..4 {
        let obs = [i as f32, 0.5];
        let a = agent.act(&obs, false);
        buffer.push(&Transition {
            obs: &obs,
            action: &a,
            reward: 1.0,
            next_obs: &[0.5, i as f32],
            terminated: false,
            truncated: false,
            discount: 0.99,
        });
    }
    save_checkpoint(&path, &agent, &buffer, &serde_json::json!({ "loop": 1 })).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    bytes
}

/// The file's layout, as `save_checkpoint` writes it: magic (8), version (4), header length
/// (8), the header's JSON, the float blobs, the CRC-32 of all of it (4).
fn split(bytes: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let header = serde_json::from_slice(&bytes[20..20 + len]).unwrap();
    (header, bytes[20 + len..bytes.len() - 4].to_vec())
}

/// A file of `header` and `blobs` with a correct header length and checksum, so that what the
/// reader meets is the header's content.
fn join(header: &[u8], blobs: &[u8]) -> Vec<u8> {
    let mut body = b"VTSCKPT\0".to_vec();
    body.extend_from_slice(&1u32.to_le_bytes());
    body.extend_from_slice(&(header.len() as u64).to_le_bytes());
    body.extend_from_slice(header);
    body.extend_from_slice(blobs);
    let crc = crc32_of(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    body
}

/// CRC-32 (IEEE), bit by bit: what crc32fast computes, written here so the test checks the
/// file as the reader does without depending on its implementation.
fn crc32_of(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Every leaf of a JSON value, as a path of keys and indices.
fn leaves(v: &serde_json::Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                path.push(k.clone());
                leaves(x, path, out);
                path.pop();
            }
        }
        serde_json::Value::Array(a) if !a.is_empty() => {
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn leaf_mut<'a>(v: &'a mut serde_json::Value, path: &[String]) -> &'a mut serde_json::Value {
    path.iter().fold(v, |v, k| match v {
        serde_json::Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
        other => &mut other[k.as_str()],
    })
}

/// Values a damaged or hostile file could hold where a number, a string or a list belongs.
fn hostile() -> impl Strategy<Value = serde_json::Value> {
    use serde_json::json;
    prop_oneof![
        Just(json!(0)),
        Just(json!(1)),
        Just(json!(-1)),
        Just(json!(u32::MAX)),
        Just(json!(1u64 << 40)),
        Just(json!(u64::MAX)),
        Just(json!(i64::MIN)),
        Just(json!(1e308)),
        Just(json!(-1e308)),
        Just(json!("NaN")),
        Just(json!("inf")),
        Just(json!(null)),
        Just(json!(true)),
        Just(json!("")),
        Just(json!([])),
        Just(json!({})),
        Just(json!([4096, 4096, 4096, 4096])),
        Just(json!([u64::MAX])),
        any::<i64>().prop_map(|x| json!(x)),
        any::<f64>().prop_map(|x| json!(x)),
    ]
}

/// Reads `bytes` as a checkpoint file, each call through a file of its own (tests run in
/// parallel).
fn load_bytes(bytes: &[u8]) -> Result<(), String> {
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("sac-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("fuzzed-{call}.ckpt"));
    std::fs::write(&path, bytes).unwrap();
    let read = load_checkpoint(&path)
        .map(|_| ())
        .map_err(|e| e.to_string());
    std::fs::remove_file(&path).ok();
    read
}

#[test]
fn the_layout_the_fuzz_rebuilds_is_the_writers() {
    let bytes = small_checkpoint();
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    assert!(
        crc32_of(body).to_le_bytes() == crc,
        "the fuzz must sign files as save_checkpoint signs them"
    );
    let (header, blobs) = split(&bytes);
    let rebuilt = join(&serde_json::to_vec(&header).unwrap(), &blobs);
    assert!(
        split(&rebuilt) == (header, blobs),
        "the rebuilt file holds the same header and blobs"
    );
    assert_eq!(load_bytes(&rebuilt), Ok(()));
}

proptest! {
    /// Bytes changed anywhere after the magic, the checksum made right again: the reader meets
    /// a broken version, header length, header or blob and must say so, not panic.
    #[test]
    fn bytes_changed_past_a_resigned_checksum_are_refused_or_read(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
    ) {
        let bytes = small_checkpoint();
        let mut body = bytes[..bytes.len() - 4].to_vec();
        for (at, value) in edits {
            let i = 8 + at.index(body.len() - 8);
            body[i] = value;
        }
        let crc = crc32_of(&body);
        body.extend_from_slice(&crc.to_le_bytes());
        let _ = load_bytes(&body);
    }

    /// One to three of the header's values replaced by hostile ones (sizes, dimensions, the
    /// buffer's position, the optimiser's state, the configuration), the file re-signed.
    #[test]
    fn hostile_header_values_are_refused_or_read(
        picks in prop::collection::vec((any::<prop::sample::Index>(), hostile()), 1..4),
    ) {
        let bytes = small_checkpoint();
        let (mut header, blobs) = split(&bytes);
        let mut paths = Vec::new();
        leaves(&header, &mut Vec::new(), &mut paths);
        for (at, value) in picks {
            let path = &paths[at.index(paths.len())];
            *leaf_mut(&mut header, path) = value;
        }
        let _ = load_bytes(&join(&serde_json::to_vec(&header).unwrap(), &blobs));
    }
}
