//! TensorBoard's own Python reader (`EventAccumulator`, from the `tensorboard` package that
//! `cargo xtask setup` installs into `.venv`) reads back every tag with the steps and values
//! written, across a resume that drops steps.

use std::path::{Path, PathBuf};
use std::process::Command;

use vts_tensorboard::{EventWriter, read_scalars};

/// The project's Python, provisioned by `cargo xtask setup` (python/requirements.txt).
fn python() -> PathBuf {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/bin/python");
    assert!(
        python.exists(),
        "{} is missing: run `cargo xtask setup`, which installs TensorBoard's reader there",
        python.display()
    );
    python
}

/// What TensorBoard reads from `dir`: (tag, step, value) in tag order, then step order.
fn tensorboard_reads(dir: &Path) -> Vec<(String, i64, f32)> {
    let script = r#"
import sys
from tensorboard.backend.event_processing import event_accumulator as ea
acc = ea.EventAccumulator(sys.argv[1], size_guidance={ea.SCALARS: 0})
acc.Reload()
for tag in sorted(acc.Tags()["scalars"]):
    for e in acc.Scalars(tag):
        print(f"{tag}\t{e.step}\t{e.value!r}")
"#;
    let out = Command::new(python())
        .arg("-c")
        .arg(script)
        .arg(dir)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "TensorBoard's reader failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .expect("utf-8")
        .lines()
        .map(|line| {
            let mut f = line.split('\t');
            let tag = f.next().expect("tag").to_owned();
            let step = f.next().expect("step").parse().expect("an integer step");
            // Python prints the float32 widened to a double, exactly; narrowing it is exact too.
            let value = f.next().expect("value").parse::<f64>().expect("a float") as f32;
            (tag, step, value)
        })
        .collect()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vts-tb-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn tensorboard_reads_every_tag_back_with_its_steps_and_values() {
    let dir = scratch("read");
    let path = dir.join("events.out.tfevents.test");
    let mut expected = Vec::new();
    let mut w = EventWriter::create(&path).expect("create");
    for step in (1..=40u64).map(|i| i * 250) {
        let loss = 1.0 / step as f64;
        let success = (step as f64 / 10_000.0).min(1.0);
        w.scalars(
            step,
            &[("train/critic_loss", loss), ("eval/success_rate", success)],
        )
        .expect("write");
        expected.push(("train/critic_loss".to_owned(), step as i64, loss as f32));
        expected.push(("eval/success_rate".to_owned(), step as i64, success as f32));
        if step % 1000 == 0 {
            w.scalars(step, &[("rollout/ep_len", (step / 1000) as f64)])
                .expect("write");
            expected.push((
                "rollout/ep_len".to_owned(),
                step as i64,
                (step / 1000) as f32,
            ));
        }
    }
    w.flush().expect("flush");
    drop(w);
    expected.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));

    assert_eq!(tensorboard_reads(&dir), expected);
    let mut ours: Vec<_> = read_scalars(&path)
        .expect("read")
        .into_iter()
        .map(|s| (s.tag, s.step, s.value))
        .collect();
    ours.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    assert_eq!(ours, expected);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn a_resumed_file_continues_the_curves_without_a_step_twice() {
    let dir = scratch("resume");
    let path = dir.join("events.out.tfevents.test");
    // The first life logs steps 1..=30, then dies in the middle of a record.
    let mut w = EventWriter::create(&path).expect("create");
    for step in 1..=30u64 {
        w.scalars(step, &[("train/actor_loss", step as f64)])
            .expect("write");
    }
    w.flush().expect("flush");
    drop(w);
    let mut bytes = std::fs::read(&path).expect("read");
    bytes.extend_from_slice(&[7, 0, 0, 0, 0, 0, 0, 0, 1, 2]);
    std::fs::write(&path, &bytes).expect("tear the tail");

    // The second life resumes from a checkpoint at step 20 and logs 21..=35, with other values.
    let mut w = EventWriter::resume(&path, 20).expect("resume");
    for step in 21..=35u64 {
        w.scalars(step, &[("train/actor_loss", -(step as f64))])
            .expect("write");
    }
    w.flush().expect("flush");
    drop(w);

    let expected: Vec<_> = (1..=35i64)
        .map(|s| {
            let v = if s <= 20 { s } else { -s };
            ("train/actor_loss".to_owned(), s, v as f32)
        })
        .collect();
    assert_eq!(tensorboard_reads(&dir), expected);
    std::fs::remove_dir_all(&dir).expect("clean up");
}

#[test]
fn resuming_a_missing_file_starts_one_and_a_foreign_file_is_refused() {
    let dir = scratch("edge");
    let fresh = dir.join("events.out.tfevents.fresh");
    let mut w = EventWriter::resume(&fresh, 100).expect("a missing file is created");
    w.scalars(101, &[("eval/success_rate", 0.5)])
        .expect("write");
    w.flush().expect("flush");
    drop(w);
    let read = read_scalars(&fresh).expect("read");
    assert_eq!(read.len(), 1);
    assert_eq!((read[0].step, read[0].value), (101, 0.5));

    let foreign = dir.join("events.out.tfevents.foreign");
    let mut w = EventWriter::create(&foreign).expect("create");
    w.flush().expect("flush");
    drop(w);
    // A file whose first record is an event but not the format record.
    let mut other = EventWriter::create(&dir.join("scratch")).expect("create");
    other.scalars(1, &[("x", 1.0)]).expect("write");
    other.flush().expect("flush");
    drop(other);
    let bytes = std::fs::read(dir.join("scratch")).expect("read");
    let header = std::fs::read(&foreign).expect("read").len();
    std::fs::write(&foreign, &bytes[header..]).expect("write a file without its header");
    let err = EventWriter::resume(&foreign, 0).expect_err("refused");
    assert!(
        err.to_string().contains("not a TensorBoard event file"),
        "{err}"
    );

    // A first record cut short (its write died) starts the file afresh; a damaged one (a byte
    // of its data flipped) is refused and the file left as it was, curves and all.
    let logged = dir.join("events.out.tfevents.logged");
    let mut w = EventWriter::create(&logged).expect("create");
    w.scalars(1, &[("x", 1.0)]).expect("write");
    w.flush().expect("flush");
    drop(w);
    let whole = std::fs::read(&logged).expect("read");
    std::fs::write(&logged, &whole[..header - 3]).expect("tear the first record");
    drop(EventWriter::resume(&logged, 0).expect("a torn first record is started afresh"));
    assert_eq!(std::fs::read(&logged).expect("read").len(), header);
    let mut damaged = whole.clone();
    damaged[14] ^= 0x10;
    std::fs::write(&logged, &damaged).expect("damage the first record");
    let err = EventWriter::resume(&logged, 0).expect_err("refused");
    assert!(
        err.to_string().contains("not a TensorBoard event file"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&logged).expect("read"),
        damaged,
        "left as it was"
    );
    std::fs::remove_dir_all(&dir).expect("clean up");
}
