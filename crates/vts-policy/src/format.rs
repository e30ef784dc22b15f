//! The policy file: [`PolicyFile`] as plain values, written to and read from one safetensors
//! file. This module is the format's one owner: `vts export` writes through it, [`crate::Policy`]
//! and the Python package read through it.
//!
//! Tensors (little-endian, as safetensors stores them):
//!
//! | name | dtype | shape | holds |
//! |---|---|---|---|
//! | `hidden.{i}.weight` | F32 | `[in, out]` | hidden layer `i`, `y = relu(x W + b)` (`nn.Linear` holds the transpose) |
//! | `hidden.{i}.bias` | F32 | `[out]` | its bias |
//! | `mean.weight`, `mean.bias` | F32 | `[in, action_dim]`, `[action_dim]` | the mean head, `u = tanh(h W + b)` |
//! | `obs.divisor` | F64 | `[obs_dim]` | the policy's input is `(obs[i] / divisor[i]) as f32` |
//!
//! Metadata (strings): [`keys`] names them. A CRC-32 over the other metadata and every tensor
//! (names, dtypes, shapes, bytes) catches a file damaged after it was written.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensorError, SafeTensors};

use crate::{ActionMapping, PolicyError};

/// The format version this build writes and the only one it reads.
pub const FORMAT_VERSION: u32 = 1;

/// The largest header (its JSON, in bytes) a policy file may have: 1 MiB, hundreds of times a
/// written one's.
pub const MAX_HEADER_BYTES: u64 = 1 << 20;

/// The largest policy file [`PolicyFile::read`] reads, in bytes: 512 MiB, enough for the
/// widest actor a run may train (8 layers of 4096 units hold under 512 MiB of `f32`), so that a
/// path such as `/dev/zero` is refused instead of read without end.
pub const MAX_FILE_BYTES: u64 = 512 << 20;

/// The metadata keys of a policy file.
pub mod keys {
    /// The format version, [`super::FORMAT_VERSION`] as text; its presence marks a policy file.
    pub const FORMAT_VERSION: &str = "vts_policy.format_version";
    /// The algorithm that trained the policy (`moseac`, `seac`, `ctco`, `sac-20hz`, `sac-60hz`).
    pub const ALGORITHM: &str = "algorithm";
    /// The environment step of the checkpoint the policy comes from.
    pub const ENV_STEP: &str = "env_step";
    /// The run's whole configuration, as the run directory's `config.toml` holds it.
    pub const CONFIG: &str = "config_toml";
    /// The [`crate::ActionMapping`], as JSON.
    pub const ACTION_MAPPING: &str = "action_mapping";
    /// The squashing of the mean: `tanh`, or `relu6,tanh` (relu6 on the first output, the
    /// published duration head, with a `variable_relu6` mapping).
    pub const SQUASH: &str = "squash";
    /// The git commit of the source the exporting `vts` ran from (absent when unknown).
    pub const COMMIT: &str = "commit";
    /// The state of the run's reward scheme at the checkpoint, JSON as `baselines` writes it,
    /// so that `vts eval --policy` gives the returns `vts eval --run` gives (absent when none).
    pub const REWARD_STATE: &str = "reward_state";
    /// The CRC-32 of everything else, as `crc32:` and eight hex digits.
    pub const CHECKSUM: &str = "checksum";
}

/// The squashing of every output: `tanh` of the mean.
const TANH: &str = "tanh";
/// `relu6` of the first output's mean, `tanh` of the others'.
const RELU6_TANH: &str = "relu6,tanh";

/// One dense layer, `y = x W + b`, with `W` row-major of shape `[inputs, outputs]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// The input width.
    pub inputs: usize,
    /// The output width.
    pub outputs: usize,
    /// `inputs * outputs` weights, row `k` holding input `k`'s weight to each output.
    pub weight: Vec<f32>,
    /// `outputs` biases.
    pub bias: Vec<f32>,
}

/// Where a policy comes from: the metadata of its file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicyInfo {
    /// The algorithm that trained it (`moseac`, `seac`, `ctco`, `sac-20hz`, `sac-60hz`).
    pub algorithm: String,
    /// The environment step of the checkpoint it was exported from.
    pub env_step: u64,
    /// The run's whole configuration as TOML, every key (the run directory's `config.toml`).
    pub config_toml: String,
    /// The git commit of the source of the `vts` that exported it, if known.
    pub commit: Option<String>,
    /// The state of the run's reward scheme at that step, JSON as `baselines::Reward` writes it
    /// (evaluation returns depend on it); opaque to this crate.
    pub reward_state: Option<String>,
}

/// Everything a policy file holds, as plain values: the deterministic policy
/// `tanh(mean(obs / divisor))`, its action mapping and where it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyFile {
    /// The hidden layers, a ReLU after each, input first (at least one).
    pub hidden: Vec<Dense>,
    /// The mean head: the actor's last layer without its log-std outputs.
    pub mean: Dense,
    /// The observation's scaling: the network's input `i` is `(obs[i] / obs_divisor[i]) as
    /// f32`, computed in `f64` as the training loop does (1 for an entry it leaves as it is).
    pub obs_divisor: Vec<f64>,
    /// How the squashed outputs become seconds and newtons.
    pub mapping: ActionMapping,
    /// Where the policy comes from.
    pub info: PolicyInfo,
}

/// The names of hidden layer `i`'s tensors.
fn hidden_names(i: usize) -> (String, String) {
    (format!("hidden.{i}.weight"), format!("hidden.{i}.bias"))
}
const MEAN_WEIGHT: &str = "mean.weight";
const MEAN_BIAS: &str = "mean.bias";
const OBS_DIVISOR: &str = "obs.divisor";

/// A tensor to write: its dtype, shape and little-endian bytes.
struct Raw {
    dtype: Dtype,
    shape: Vec<usize>,
    bytes: Vec<u8>,
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The CRC-32 of the metadata (but the checksum itself) and of the tensors, both in name order.
fn checksum<'a>(
    metadata: &BTreeMap<String, String>,
    tensors: impl Iterator<Item = (&'a str, Dtype, &'a [usize], &'a [u8])>,
) -> String {
    let mut h = crc32fast::Hasher::new();
    for (k, v) in metadata.iter().filter(|(k, _)| *k != keys::CHECKSUM) {
        for part in [k.as_bytes(), &[0], v.as_bytes(), &[0]] {
            h.update(part);
        }
    }
    let mut tensors: Vec<_> = tensors.collect();
    tensors.sort_by(|a, b| a.0.cmp(b.0));
    for (name, dtype, shape, bytes) in tensors {
        h.update(name.as_bytes());
        h.update(&[0]);
        h.update(format!("{dtype:?}").as_bytes());
        for &d in shape {
            h.update(&(d as u64).to_le_bytes());
        }
        h.update(bytes);
    }
    format!("crc32:{:08x}", h.finalize())
}

impl PolicyFile {
    /// The observation length the policy takes.
    pub fn obs_dim(&self) -> usize {
        self.obs_divisor.len()
    }

    /// Checks that the layers chain from the observation to the mean head and that every value
    /// is usable: what [`PolicyFile::from_bytes`] checks of a file, and [`PolicyFile::to_bytes`]
    /// of what it writes.
    pub fn validate(&self) -> Result<(), PolicyError> {
        self.mapping
            .validate()
            .map_err(|why| PolicyError::BadMetadata {
                key: keys::ACTION_MAPPING,
                why,
            })?;
        if self.hidden.is_empty() {
            return Err(PolicyError::MissingTensor {
                name: hidden_names(0).0,
            });
        }
        let mut width = self.obs_dim();
        let layers = self
            .hidden
            .iter()
            .enumerate()
            .map(|(i, l)| (hidden_names(i), l))
            .chain(std::iter::once((
                (MEAN_WEIGHT.to_owned(), MEAN_BIAS.to_owned()),
                &self.mean,
            )));
        for ((w_name, b_name), layer) in layers {
            let head = w_name == MEAN_WEIGHT;
            let outputs = if head {
                self.mapping.action_dim()
            } else {
                layer.outputs
            };
            if layer.inputs != width || layer.outputs != outputs || outputs == 0 {
                let want = if head {
                    format!(
                        "[{width}, {outputs}] (the last hidden width, and the {outputs} outputs \
                         of the {:?} action mapping)",
                        self.mapping
                    )
                } else {
                    format!("[{width}, out] (its input is the width before it), out >= 1")
                };
                return Err(PolicyError::Shape {
                    name: w_name,
                    got: vec![layer.inputs, layer.outputs],
                    want,
                });
            }
            for (name, values, len) in [
                (&w_name, &layer.weight, layer.inputs * layer.outputs),
                (&b_name, &layer.bias, layer.outputs),
            ] {
                if values.len() != len {
                    return Err(PolicyError::Shape {
                        name: name.clone(),
                        got: vec![values.len()],
                        want: format!("{len} values"),
                    });
                }
                if let Some((index, &value)) =
                    values.iter().enumerate().find(|(_, x)| !x.is_finite())
                {
                    return Err(PolicyError::BadValue {
                        name: name.clone(),
                        index,
                        value: value.into(),
                    });
                }
            }
            width = layer.outputs;
        }
        if let Some((index, &value)) = self
            .obs_divisor
            .iter()
            .enumerate()
            .find(|(_, x)| !x.is_finite() || **x == 0.0)
        {
            return Err(PolicyError::BadValue {
                name: OBS_DIVISOR.to_owned(),
                index,
                value,
            });
        }
        Ok(())
    }

    /// The metadata as written, without the checksum.
    fn metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        let mut put = |k: &str, v: String| {
            m.insert(k.to_owned(), v);
        };
        put(keys::FORMAT_VERSION, FORMAT_VERSION.to_string());
        put(keys::ALGORITHM, self.info.algorithm.clone());
        put(keys::ENV_STEP, self.info.env_step.to_string());
        put(keys::CONFIG, self.info.config_toml.clone());
        put(
            keys::ACTION_MAPPING,
            serde_json::to_string(&self.mapping).expect("an action mapping serialises"),
        );
        let squash = if self.mapping.relu6_first() {
            RELU6_TANH
        } else {
            TANH
        };
        put(keys::SQUASH, squash.to_owned());
        if let Some(c) = &self.info.commit {
            put(keys::COMMIT, c.clone());
        }
        if let Some(r) = &self.info.reward_state {
            put(keys::REWARD_STATE, r.clone());
        }
        m
    }

    /// The tensors as written.
    fn raw_tensors(&self) -> BTreeMap<String, Raw> {
        let mut t = BTreeMap::new();
        let mut dense = |(w, b): (String, String), l: &Dense| {
            t.insert(
                w,
                Raw {
                    dtype: Dtype::F32,
                    shape: vec![l.inputs, l.outputs],
                    bytes: f32_bytes(&l.weight),
                },
            );
            t.insert(
                b,
                Raw {
                    dtype: Dtype::F32,
                    shape: vec![l.outputs],
                    bytes: f32_bytes(&l.bias),
                },
            );
        };
        for (i, l) in self.hidden.iter().enumerate() {
            dense(hidden_names(i), l);
        }
        dense((MEAN_WEIGHT.to_owned(), MEAN_BIAS.to_owned()), &self.mean);
        t.insert(
            OBS_DIVISOR.to_owned(),
            Raw {
                dtype: Dtype::F64,
                shape: vec![self.obs_dim()],
                bytes: f64_bytes(&self.obs_divisor),
            },
        );
        t
    }

    /// The file's bytes, after [`PolicyFile::validate`].
    pub fn to_bytes(&self) -> Result<Vec<u8>, PolicyError> {
        self.validate()?;
        let tensors = self.raw_tensors();
        let mut metadata = self.metadata();
        let sum = checksum(
            &metadata,
            tensors
                .iter()
                .map(|(n, r)| (n.as_str(), r.dtype, r.shape.as_slice(), r.bytes.as_slice())),
        );
        metadata.insert(keys::CHECKSUM.to_owned(), sum);
        let views = tensors
            .iter()
            .map(|(n, r)| {
                TensorView::new(r.dtype, r.shape.clone(), &r.bytes).map(|v| (n.as_str(), v))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| PolicyError::Corrupted {
                why: format!("cannot lay out a tensor: {e}"),
            })?;
        let metadata: HashMap<String, String> = metadata.into_iter().collect();
        safetensors::serialize(views, Some(metadata)).map_err(|e| PolicyError::Corrupted {
            why: format!("cannot serialise: {e}"),
        })
    }

    /// Writes the file at `path` through a temporary file beside it renamed into place, so a
    /// reader sees the old file or the new one, never half of one. The temporary file is on the
    /// disk before the rename, and the directory is synced after it (where the platform allows),
    /// so a crash of the machine, not only of the process, leaves one of the two files whole.
    pub fn write(&self, path: &Path) -> Result<(), PolicyError> {
        use std::io::Write;
        let bytes = self.to_bytes()?;
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        let written = std::fs::File::create(&tmp)
            .and_then(|mut f| {
                f.write_all(&bytes)?;
                f.sync_data()
            })
            .and_then(|()| std::fs::rename(&tmp, path));
        if written.is_err() {
            // A full disk leaves no partial temporary file behind.
            let _ = std::fs::remove_file(&tmp);
        }
        written.map_err(|source| PolicyError::Io {
            path: path.to_owned(),
            source,
        })?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
            && let Ok(d) = std::fs::File::open(dir)
        {
            let _ = d.sync_all();
        }
        Ok(())
    }

    /// Reads the file at `path` (see [`PolicyFile::from_bytes`]).
    /// At most [`MAX_FILE_BYTES`] are read: a longer file (or a device without end) is refused.
    pub fn read(path: &Path) -> Result<Self, PolicyError> {
        use std::io::Read;
        let io = |source| PolicyError::Io {
            path: path.to_owned(),
            source,
        };
        let mut file = std::fs::File::open(path).map_err(io)?;
        // The length and the first byte of the header first: what is not a policy file at all
        // (`/dev/zero`, a CSV) is refused before the rest is read.
        let mut bytes = Vec::new();
        (&mut file).take(9).read_to_end(&mut bytes).map_err(io)?;
        if bytes.len() < 9 || bytes[8] != b'{' {
            return Self::from_bytes(&bytes);
        }
        file.take(MAX_FILE_BYTES + 1 - 9)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(PolicyError::NotSafetensors {
                why: format!("it is longer than a policy file's limit of {MAX_FILE_BYTES} bytes"),
            });
        }
        Self::from_bytes(&bytes)
    }

    /// Parses a policy file: a safetensors file, then its format version, then its checksum,
    /// then every tensor's presence, type, shape and values. Each failure is its own
    /// [`PolicyError`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, PolicyError> {
        let st = parse_safetensors(bytes)?;
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| PolicyError::Corrupted { why: e.to_string() })?;
        let metadata: BTreeMap<String, String> = header
            .metadata()
            .as_ref()
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default();
        let get = |key: &'static str| {
            metadata
                .get(key)
                .map(String::as_str)
                .ok_or(PolicyError::MissingMetadata { key })
        };
        let version = get(keys::FORMAT_VERSION)?;
        if version != FORMAT_VERSION.to_string() {
            return Err(PolicyError::UnknownVersion {
                found: version.to_owned(),
                supported: FORMAT_VERSION,
            });
        }
        let stored = get(keys::CHECKSUM)?;
        let views: Vec<(&str, TensorView<'_>)> = st.iter().collect();
        let computed = checksum(
            &metadata,
            views
                .iter()
                .map(|(n, v)| (*n, v.dtype(), v.shape(), v.data())),
        );
        if stored != computed {
            return Err(PolicyError::Corrupted {
                why: format!(
                    "its checksum is {computed}, its metadata says {stored}: the file changed \
                     after it was written"
                ),
            });
        }
        let squash = get(keys::SQUASH)?;
        if squash != TANH && squash != RELU6_TANH {
            return Err(PolicyError::BadMetadata {
                key: keys::SQUASH,
                why: format!(
                    "{squash:?} is not a squashing this build knows (\"tanh\" or \"relu6,tanh\")"
                ),
            });
        }
        let mapping: ActionMapping =
            serde_json::from_str(get(keys::ACTION_MAPPING)?).map_err(|e| {
                PolicyError::BadMetadata {
                    key: keys::ACTION_MAPPING,
                    why: e.to_string(),
                }
            })?;
        if (squash == RELU6_TANH) != mapping.relu6_first() {
            return Err(PolicyError::BadMetadata {
                key: keys::SQUASH,
                why: format!(
                    "{squash:?} does not fit the action mapping {:?} (relu6 goes with \
                     \"variable_relu6\", tanh with the others)",
                    get(keys::ACTION_MAPPING)?
                ),
            });
        }
        let env_step =
            get(keys::ENV_STEP)?
                .parse::<u64>()
                .map_err(|e| PolicyError::BadMetadata {
                    key: keys::ENV_STEP,
                    why: e.to_string(),
                })?;
        let info = PolicyInfo {
            algorithm: get(keys::ALGORITHM)?.to_owned(),
            env_step,
            config_toml: get(keys::CONFIG)?.to_owned(),
            commit: metadata.get(keys::COMMIT).cloned(),
            reward_state: metadata.get(keys::REWARD_STATE).cloned(),
        };

        let mut known = vec![OBS_DIVISOR.to_owned(), MEAN_WEIGHT.into(), MEAN_BIAS.into()];
        let mut hidden = Vec::new();
        loop {
            let (w, b) = hidden_names(hidden.len());
            if st.tensor(&w).is_err() && !hidden.is_empty() {
                break;
            }
            hidden.push(dense(&st, &w, &b)?);
            known.extend([w, b]);
        }
        let mean = dense(&st, MEAN_WEIGHT, MEAN_BIAS)?;
        let divisor = tensor(&st, OBS_DIVISOR, Dtype::F64, 1)?;
        let obs_divisor = divisor
            .data()
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8 bytes")))
            .collect();
        if let Some(name) = st
            .names()
            .into_iter()
            .find(|n| !known.iter().any(|k| k == n))
        {
            return Err(PolicyError::UnexpectedTensor {
                name: name.to_owned(),
            });
        }
        let file = PolicyFile {
            hidden,
            mean,
            obs_divisor,
            mapping,
            info,
        };
        file.validate()?;
        Ok(file)
    }
}

/// `bytes` as a safetensors file, each way of not being one its own error.
fn parse_safetensors(bytes: &[u8]) -> Result<SafeTensors<'_>, PolicyError> {
    let not = |why: String| Err(PolicyError::NotSafetensors { why });
    let Some(len) = bytes.get(..8) else {
        return not(format!(
            "{} bytes, shorter than the 8-byte length that starts one",
            bytes.len()
        ));
    };
    let n = u64::from_le_bytes(len.try_into().expect("8 bytes"));
    // A policy's header names a dozen tensors and holds its run's configuration: a few
    // kilobytes. Refused before safetensors parses it, which for its own limit of 100 MB of
    // tiny entries takes gigabytes and seconds.
    if n > MAX_HEADER_BYTES {
        return not(format!(
            "its first 8 bytes give a header of {n} bytes, more than a policy file's \
             {MAX_HEADER_BYTES}"
        ));
    }
    match bytes.get(8) {
        Some(b'{') => {}
        Some(_) => return not("no JSON header after the 8-byte length".into()),
        None => {
            return Err(PolicyError::Truncated {
                why: format!("it ends after the length of its {n}-byte header"),
            });
        }
    }
    if 8 + n > bytes.len() as u64 {
        return Err(PolicyError::Truncated {
            why: format!(
                "its header is {n} bytes, but only {} follow the length",
                bytes.len() - 8
            ),
        });
    }
    SafeTensors::deserialize(bytes).map_err(|e| match e {
        SafeTensorError::MetadataIncompleteBuffer => PolicyError::Truncated {
            why: "its tensors' data is not the length its header gives (cut short, or with \
                  bytes appended)"
                .into(),
        },
        other => PolicyError::Corrupted {
            why: other.to_string(),
        },
    })
}

/// The tensor `name`, checked to be of `dtype` and of `rank` dimensions.
fn tensor<'a>(
    st: &SafeTensors<'a>,
    name: &str,
    dtype: Dtype,
    rank: usize,
) -> Result<TensorView<'a>, PolicyError> {
    let t = st.tensor(name).map_err(|_| PolicyError::MissingTensor {
        name: name.to_owned(),
    })?;
    if t.dtype() != dtype {
        return Err(PolicyError::Dtype {
            name: name.to_owned(),
            got: format!("{:?}", t.dtype()),
            want: if dtype == Dtype::F32 { "F32" } else { "F64" },
        });
    }
    if t.shape().len() != rank {
        return Err(PolicyError::Shape {
            name: name.to_owned(),
            got: t.shape().to_vec(),
            want: format!("{rank} dimension(s)"),
        });
    }
    Ok(t)
}

/// The dense layer of the tensors `w` (`[in, out]`) and `b` (`[out]`).
fn dense(st: &SafeTensors<'_>, w: &str, b: &str) -> Result<Dense, PolicyError> {
    let floats = |t: &TensorView<'_>| -> Vec<f32> {
        t.data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("chunks of 4 bytes")))
            .collect()
    };
    let weight = tensor(st, w, Dtype::F32, 2)?;
    let bias = tensor(st, b, Dtype::F32, 1)?;
    let (inputs, outputs) = (weight.shape()[0], weight.shape()[1]);
    if bias.shape()[0] != outputs {
        return Err(PolicyError::Shape {
            name: b.to_owned(),
            got: bias.shape().to_vec(),
            want: format!("[{outputs}] (the outputs of `{w}`)"),
        });
    }
    Ok(Dense {
        inputs,
        outputs,
        weight: floats(&weight),
        bias: floats(&bias),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small valid policy: 3 inputs, hidden [4, 5], the variable action.
    fn sample() -> PolicyFile {
        let layer = |inputs: usize, outputs: usize, seed: f32| Dense {
            inputs,
            outputs,
            weight: (0..inputs * outputs)
                .map(|i| ((i as f32 + seed) * 0.37).sin() * 0.5)
                .collect(),
            bias: (0..outputs).map(|i| (i as f32 - seed) * 0.01).collect(),
        };
        PolicyFile {
            hidden: vec![layer(3, 4, 1.0), layer(4, 5, 2.0)],
            mean: layer(5, 3, 3.0),
            obs_divisor: vec![1.0, 1.0, 6.0],
            mapping: ActionMapping::Variable {
                t_min: 0.01,
                t_max: 1.0,
                max_force: 6.0,
            },
            info: PolicyInfo {
                algorithm: "moseac".into(),
                env_step: 1234,
                config_toml: "seed = 3\n".into(),
                commit: Some("0123abc".into()),
                reward_state: Some("{\"Moseac\":{}}".into()),
            },
        }
    }

    /// A safetensors file of `tensors` and `metadata`, its checksum made to fit, so that the
    /// checks after the checksum can be reached.
    fn craft(
        mut tensors: BTreeMap<String, Raw>,
        mut metadata: BTreeMap<String, String>,
    ) -> Vec<u8> {
        let sum = checksum(
            &metadata,
            tensors
                .iter()
                .map(|(n, r)| (n.as_str(), r.dtype, r.shape.as_slice(), r.bytes.as_slice())),
        );
        metadata.insert(keys::CHECKSUM.into(), sum);
        let views: Vec<_> = tensors
            .iter_mut()
            .map(|(n, r)| {
                (
                    n.clone(),
                    TensorView::new(r.dtype, r.shape.clone(), &r.bytes).unwrap(),
                )
            })
            .collect();
        safetensors::serialize(views, Some(metadata.into_iter().collect())).unwrap()
    }

    fn parts() -> (BTreeMap<String, Raw>, BTreeMap<String, String>) {
        let f = sample();
        (f.raw_tensors(), f.metadata())
    }

    #[test]
    fn a_relu6_head_reads_back_and_its_squash_must_fit_its_mapping() {
        let relu6 = PolicyFile {
            mapping: ActionMapping::VariableRelu6 {
                t_min: 0.01,
                t_max: 1.0,
                max_force: 6.0,
            },
            ..sample()
        };
        let bytes = relu6.to_bytes().unwrap();
        assert_eq!(PolicyFile::from_bytes(&bytes).unwrap(), relu6);
        assert_eq!(relu6.metadata()[keys::SQUASH], "relu6,tanh");
        assert_eq!(sample().metadata()[keys::SQUASH], "tanh");
        // A tanh file that claims relu6, and the reverse, are refused naming the squash.
        for (file, squash) in [(sample(), "relu6,tanh"), (relu6, "tanh")] {
            let mut m = file.metadata();
            m.insert(keys::SQUASH.into(), squash.into());
            let e = PolicyFile::from_bytes(&craft(file.raw_tensors(), m)).unwrap_err();
            assert!(
                matches!(
                    e,
                    PolicyError::BadMetadata {
                        key: keys::SQUASH,
                        ..
                    }
                ),
                "{e}"
            );
            assert!(e.to_string().contains("does not fit"), "{e}");
        }
    }

    #[test]
    fn a_file_reads_back_as_written() {
        let f = sample();
        assert_eq!(PolicyFile::from_bytes(&f.to_bytes().unwrap()).unwrap(), f);
        let none = PolicyFile {
            info: PolicyInfo {
                commit: None,
                reward_state: None,
                ..f.info.clone()
            },
            ..f
        };
        assert_eq!(
            PolicyFile::from_bytes(&none.to_bytes().unwrap()).unwrap(),
            none
        );
    }

    #[test]
    fn bytes_that_are_no_safetensors_file_say_so() {
        for bytes in [&b""[..], b"1234", b"this is a text file, not a policy"] {
            let e = PolicyFile::from_bytes(bytes).unwrap_err();
            assert!(matches!(e, PolicyError::NotSafetensors { .. }), "{e}");
        }
        let e = PolicyFile::from_bytes(&[0xff; 64]).unwrap_err();
        assert!(matches!(e, PolicyError::NotSafetensors { .. }), "{e}");
    }

    #[test]
    fn a_file_cut_anywhere_is_truncated_and_a_changed_byte_is_corrupted() {
        let bytes = sample().to_bytes().unwrap();
        for cut in [9, 20, bytes.len() / 2, bytes.len() - 1] {
            let e = PolicyFile::from_bytes(&bytes[..cut]).unwrap_err();
            assert!(
                matches!(e, PolicyError::Truncated { .. }),
                "cut at {cut}: {e}"
            );
        }
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        // Each byte of the data, and a digit of the metadata, changed in turn.
        let digit = 8 + String::from_utf8_lossy(&bytes[8..8 + n])
            .find("1234")
            .unwrap();
        for at in (8 + n..bytes.len()).step_by(7).chain([digit]) {
            let mut bad = bytes.clone();
            bad[at] = if bad[at] == b'5' {
                b'6'
            } else {
                bad[at] ^ 0x10
            };
            let e = PolicyFile::from_bytes(&bad).unwrap_err();
            assert!(matches!(e, PolicyError::Corrupted { .. }), "byte {at}: {e}");
        }
        let mut bad = bytes.clone();
        bad[8 + n / 2] = b'\x01';
        let e = PolicyFile::from_bytes(&bad).unwrap_err();
        assert!(matches!(e, PolicyError::Corrupted { .. }), "{e}");
    }

    #[test]
    fn a_safetensors_file_of_another_kind_or_version_is_refused_by_name() {
        let (t, mut m) = parts();
        m.clear();
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::MissingMetadata {
                    key: keys::FORMAT_VERSION
                }
            ),
            "{e}"
        );
        let (t, mut m) = parts();
        m.insert(keys::FORMAT_VERSION.into(), "2".into());
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::UnknownVersion { ref found, supported: 1 } if found == "2"),
            "{e}"
        );
        assert!(e.to_string().contains("version 2"), "{e}");
        let (t, mut m) = parts();
        m.insert(keys::SQUASH.into(), "clip".into());
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::BadMetadata {
                    key: keys::SQUASH,
                    ..
                }
            ),
            "{e}"
        );
        let (t, mut m) = parts();
        m.insert(
            keys::ACTION_MAPPING.into(),
            "{\"kind\":\"teleport\"}".into(),
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::BadMetadata {
                    key: keys::ACTION_MAPPING,
                    ..
                }
            ),
            "{e}"
        );
        let (t, mut m) = parts();
        m.remove(keys::CONFIG);
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::MissingMetadata { key: keys::CONFIG }),
            "{e}"
        );
    }

    #[test]
    fn missing_extra_or_misshapen_tensors_are_named() {
        for name in ["mean.bias", "hidden.0.weight", "obs.divisor"] {
            let (mut t, m) = parts();
            t.remove(name);
            let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
            assert!(
                matches!(e, PolicyError::MissingTensor { name: ref n } if n == name),
                "{e}"
            );
        }
        // A layer after a gap in the numbering.
        let (mut t, m) = parts();
        let stray = t.remove("hidden.1.bias").unwrap();
        t.insert("hidden.3.bias".into(), stray);
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::MissingTensor { name: ref n } if n == "hidden.1.bias"),
            "{e}"
        );
        let (mut t, m) = parts();
        t.insert(
            "critic.0.weight".into(),
            Raw {
                dtype: Dtype::F32,
                shape: vec![1],
                bytes: vec![0; 4],
            },
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::UnexpectedTensor { name: ref n } if n == "critic.0.weight"),
            "{e}"
        );
        // Shapes that do not chain: the mean head's width for 2 outputs, not 3.
        let (mut t, m) = parts();
        t.insert(
            "mean.weight".into(),
            Raw {
                dtype: Dtype::F32,
                shape: vec![5, 2],
                bytes: vec![0; 40],
            },
        );
        t.insert(
            "mean.bias".into(),
            Raw {
                dtype: Dtype::F32,
                shape: vec![2],
                bytes: vec![0; 8],
            },
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::Shape { name: ref n, .. } if n == "mean.weight"),
            "{e}"
        );
        // A bias that does not fit its weight, a weight of rank 1, a divisor of the wrong length.
        let (mut t, m) = parts();
        t.insert(
            "hidden.0.bias".into(),
            Raw {
                dtype: Dtype::F32,
                shape: vec![3],
                bytes: vec![0; 12],
            },
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::Shape { name: ref n, .. } if n == "hidden.0.bias"),
            "{e}"
        );
        let (mut t, m) = parts();
        t.insert(
            "hidden.1.weight".into(),
            Raw {
                dtype: Dtype::F32,
                shape: vec![20],
                bytes: vec![0; 80],
            },
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::Shape { name: ref n, .. } if n == "hidden.1.weight"),
            "{e}"
        );
        let (mut t, m) = parts();
        t.insert(
            "obs.divisor".into(),
            Raw {
                dtype: Dtype::F64,
                shape: vec![4],
                bytes: f64_bytes(&[1.0; 4]),
            },
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::Shape { name: ref n, .. } if n == "hidden.0.weight"),
            "{e}"
        );
        // Weights as F64.
        let (mut t, m) = parts();
        t.insert(
            "mean.bias".into(),
            Raw {
                dtype: Dtype::F64,
                shape: vec![3],
                bytes: f64_bytes(&[0.0; 3]),
            },
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::Dtype { name: ref n, .. } if n == "mean.bias"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_weights_and_zero_scales_are_refused_on_write_and_read() {
        let mut f = sample();
        f.hidden[1].weight[7] = f32::NAN;
        let e = f.to_bytes().unwrap_err();
        assert!(
            matches!(e, PolicyError::BadValue { ref name, index: 7, .. } if name == "hidden.1.weight"),
            "{e}"
        );
        let (mut t, m) = parts();
        t.insert(
            "obs.divisor".into(),
            Raw {
                dtype: Dtype::F64,
                shape: vec![3],
                bytes: f64_bytes(&[1.0, 0.0, 6.0]),
            },
        );
        let e = PolicyFile::from_bytes(&craft(t, m)).unwrap_err();
        assert!(
            matches!(e, PolicyError::BadValue { ref name, index: 1, .. } if name == "obs.divisor"),
            "{e}"
        );
        let mut f = sample();
        f.mapping = ActionMapping::Variable {
            t_min: 1.0,
            t_max: 0.5,
            max_force: 6.0,
        };
        let e = f.to_bytes().unwrap_err();
        assert!(
            matches!(
                e,
                PolicyError::BadMetadata {
                    key: keys::ACTION_MAPPING,
                    ..
                }
            ),
            "{e}"
        );
        // A crafted CTCO mapping whose action length would overflow is refused, not a panic.
        let mut f = sample();
        f.mapping = ActionMapping::Ctco {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 100.0,
            n_basis: usize::MAX / 2 + 1,
            dt: 0.01,
        };
        let e = f.to_bytes().unwrap_err();
        assert!(
            e.to_string()
                .contains("n_basis must be an integer from 1 to 1024"),
            "{e}"
        );
    }
}
