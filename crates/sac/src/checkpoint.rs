//! Checkpoints that resume a run exactly, written so that a crash never leaves one unreadable.
//!
//! The format is ours, not libtorch's pickle: a magic string, a JSON header (configuration, step
//! counters, optimiser step counts, generator state, the caller's own state), the flat parameter
//! tensors and Adam moments and the replay rows as little-endian f32, and a CRC-32 of everything
//! before it.
//!
//! A file is written to a temporary name and synced; only then does the old checkpoint become
//! the previous one ([`previous_checkpoint`], `checkpoint.prev.ckpt` beside `checkpoint.ckpt`)
//! and the new one take its name, and the directory is synced. A reader sees a whole checkpoint
//! or none, a failed write (a full disk, an I/O error) leaves the last good checkpoint where it
//! was, and a newest file damaged later still has its predecessor beside it.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::agent::{SacState, StateError};
use crate::nn::ScalarAdam;
use crate::{ReplayBuffer, Sac, SacConfig, SacError};

const MAGIC: &[u8; 8] = b"VTSCKPT\0";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct Header {
    config: SacConfig,
    obs_dim: usize,
    action_dim: usize,
    updates: u64,
    /// -inf under a fixed temperature of 0, which JSON has no number for.
    #[serde(with = "vts_core::nonfinite")]
    log_alpha: f64,
    alpha_opt: ScalarAdam,
    actor_opt_step: u64,
    critic_opt_step: u64,
    #[serde(with = "crate::pcg_as_string")]
    rng: Pcg64,
    buffer_capacity: usize,
    buffer_next: usize,
    /// Lengths of the f32 blobs that follow, in order.
    blobs: Vec<usize>,
    extra: serde_json::Value,
}

/// A loaded checkpoint: the learner, its replay buffer, and the caller's own state.
#[derive(Debug)]
pub struct Checkpoint {
    /// The learner, as it was when saved.
    pub agent: Sac,
    /// The replay buffer, as it was when saved.
    pub buffer: ReplayBuffer,
    /// Whatever the caller passed as `extra` to [`save_checkpoint`].
    pub extra: serde_json::Value,
}

struct CrcWriter<W: Write> {
    inner: W,
    crc: crc32fast::Hasher,
}

impl<W: Write> Write for CrcWriter<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

fn write_f32s(w: &mut impl Write, values: &[f32]) -> std::io::Result<()> {
    let mut bytes = Vec::with_capacity(4 * 4096);
    for chunk in values.chunks(4096) {
        bytes.clear();
        for v in chunk {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&bytes)?;
    }
    Ok(())
}

/// Saves `agent`, `buffer` and the caller's `extra` state to `path`, atomically.
pub fn save_checkpoint(
    path: &Path,
    agent: &Sac,
    buffer: &ReplayBuffer,
    extra: &serde_json::Value,
) -> Result<(), SacError> {
    let io = |e: std::io::Error| SacError::Checkpoint(format!("writing {}: {e}", path.display()));
    let state = agent.to_state();
    let blobs: Vec<Vec<f32>> = state.tensors.into();
    let (rows, next) = buffer.raw();
    let header = Header {
        config: state.config,
        obs_dim: state.obs_dim,
        action_dim: state.action_dim,
        updates: state.updates,
        log_alpha: state.log_alpha,
        alpha_opt: state.alpha_opt,
        actor_opt_step: state.actor_opt_step,
        critic_opt_step: state.critic_opt_step,
        rng: state.rng,
        buffer_capacity: buffer.capacity(),
        buffer_next: next,
        blobs: blobs.iter().map(Vec::len).chain([rows.len()]).collect(),
        extra: extra.clone(),
    };
    let header = serde_json::to_vec(&header).map_err(|e| SacError::Checkpoint(e.to_string()))?;

    let tmp = path.with_extension("tmp");
    let written = write_file(&tmp, &header, blobs, rows);
    if let Err(e) = written {
        // Whatever part of it reached the disk is of no use; the last good checkpoint is kept.
        let _ = fs::remove_file(&tmp);
        return Err(io(e));
    }
    if path.exists() {
        fs::rename(path, previous_checkpoint(path)).map_err(io)?;
    }
    fs::rename(&tmp, path).map_err(io)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // Make both renames durable.
        File::open(dir).and_then(|d| d.sync_all()).map_err(io)?;
    }
    Ok(())
}

/// Writes the checkpoint's bytes to `tmp` and syncs them to the disk.
fn write_file(
    tmp: &Path,
    header: &[u8],
    blobs: Vec<Vec<f32>>,
    rows: &[f32],
) -> std::io::Result<()> {
    let mut w = CrcWriter {
        inner: BufWriter::new(File::create(tmp)?),
        crc: crc32fast::Hasher::new(),
    };
    w.write_all(MAGIC)?;
    w.write_all(&VERSION.to_le_bytes())?;
    w.write_all(&(header.len() as u64).to_le_bytes())?;
    w.write_all(header)?;
    for blob in blobs {
        write_f32s(&mut w, &blob)?;
    }
    write_f32s(&mut w, rows)?;
    let crc = w.crc.clone().finalize();
    let mut inner = w.inner;
    inner.write_all(&crc.to_le_bytes())?;
    inner.into_inner().map_err(|e| e.into_error())?.sync_all()
}

/// Where [`save_checkpoint`] keeps the checkpoint that `path` held before its latest write:
/// `checkpoint.prev.ckpt` for `checkpoint.ckpt`.
pub fn previous_checkpoint(path: &Path) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    path.with_file_name(format!("{stem}.prev{ext}"))
}

/// Loads a checkpoint written by [`save_checkpoint`], onto the device its configuration names.
///
/// A truncated, corrupted or foreign file is an error saying so, never a panic.
pub fn load_checkpoint(path: &Path) -> Result<Checkpoint, SacError> {
    let corrupt = |why: String| SacError::Damaged {
        path: path.to_owned(),
        why,
    };
    let bytes = fs::read(path)
        .map_err(|e| SacError::Checkpoint(format!("reading {}: {e}", path.display())))?;
    if bytes.len() < 24 || &bytes[..8] != MAGIC {
        return Err(corrupt(
            "it does not start with the moseac-rs checkpoint header".into(),
        ));
    }
    let (body, tail) = bytes.split_at(bytes.len() - 4);
    let stored = u32::from_le_bytes(tail.try_into().expect("4 bytes"));
    if crc32fast::hash(body) != stored {
        return Err(corrupt(
            "its checksum does not match (truncated or damaged)".into(),
        ));
    }
    let version = u32::from_le_bytes(body[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(SacError::Checkpoint(format!(
            "{} has format version {version}, this build reads {VERSION}",
            path.display()
        )));
    }
    let header_len = u64::from_le_bytes(body[12..20].try_into().expect("8 bytes")) as usize;
    let header_end = 20usize
        .checked_add(header_len)
        .filter(|&e| e <= body.len())
        .ok_or_else(|| corrupt("header length runs past the end".into()))?;
    let header: Header = serde_json::from_slice(&body[20..header_end])
        .map_err(|e| corrupt(format!("header: {e}")))?;
    // Sizes from the file: summed without overflow, so that a damaged one is refused.
    let floats_in_file = (body.len() - header_end) / 4;
    let total = header
        .blobs
        .iter()
        .try_fold(0usize, |sum, &n| sum.checked_add(n));
    if header.blobs.len() != 8
        || total != Some(floats_in_file)
        || !(body.len() - header_end).is_multiple_of(4)
    {
        return Err(corrupt("blob sizes do not match the file".into()));
    }
    let mut floats = body[header_end..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")));
    let mut blobs: Vec<Vec<f32>> = header
        .blobs
        .iter()
        .map(|&n| floats.by_ref().take(n).collect())
        .collect();

    let rows = blobs.pop().expect("8 blobs");
    let tensors: [Vec<f32>; 7] = blobs.try_into().expect("7 blobs besides the rows");
    let agent = Sac::from_state(SacState {
        config: header.config,
        obs_dim: header.obs_dim,
        action_dim: header.action_dim,
        updates: header.updates,
        log_alpha: header.log_alpha,
        alpha_opt: header.alpha_opt,
        actor_opt_step: header.actor_opt_step,
        critic_opt_step: header.critic_opt_step,
        rng: header.rng,
        tensors,
    })
    .map_err(|e| match e {
        StateError::Invalid(e) => e,
        StateError::Size { got, want } => corrupt(format!(
            "a tensor of {got} values where the network needs {want}"
        )),
    })?;
    let buffer = ReplayBuffer::from_raw(
        header.obs_dim,
        header.action_dim,
        header.buffer_capacity,
        &rows,
        header.buffer_next,
    )
    .map_err(corrupt)?;
    Ok(Checkpoint {
        agent,
        buffer,
        extra: header.extra,
    })
}
