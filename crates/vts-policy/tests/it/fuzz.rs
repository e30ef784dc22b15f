//! Whatever bytes a user hands in as a policy file, the parser answers with a policy or an
//! error, never a panic or an allocation past the file's limits: arbitrary bytes, a valid file
//! with bytes changed, its header's JSON edited (the declared shapes, dtypes and offsets
//! included) and its header length changed. Each property runs proptest's case count
//! (`cargo xtask fuzz --cases N` runs more).

use proptest::prelude::*;
use vts_policy::{ActionMapping, Dense, PolicyFile, PolicyInfo};

/// A small valid policy file: 3 inputs, hidden [4], the variable action.
fn valid() -> Vec<u8> {
    let layer = |inputs: usize, outputs: usize| Dense {
        inputs,
        outputs,
        weight: (0..inputs * outputs)
            .map(|i| (i as f32 * 0.37).sin())
            .collect(),
        bias: vec![0.01; outputs],
    };
    PolicyFile {
        hidden: vec![layer(3, 4)],
        mean: layer(4, 3),
        obs_divisor: vec![1.0, 1.0, 6.0],
        mapping: ActionMapping::Variable {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 6.0,
        },
        info: PolicyInfo {
            algorithm: "moseac".into(),
            env_step: 7,
            config_toml: "seed = 3\n".into(),
            commit: None,
            reward_state: None,
        },
    }
    .to_bytes()
    .unwrap()
}

/// The header's JSON and the data after it.
fn split(bytes: &[u8]) -> (String, &[u8]) {
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    (
        String::from_utf8(bytes[8..8 + n].to_vec()).unwrap(),
        &bytes[8 + n..],
    )
}

/// A file of header `json` and `data`, its length field made to fit.
fn join(json: &str, data: &[u8]) -> Vec<u8> {
    let mut out = (json.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(json.as_bytes());
    out.extend_from_slice(data);
    out
}

/// A value a hostile edit puts in a header: numbers at the edges of their types, wrong types,
/// and arbitrary text.
fn hostile_json() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_owned()),
        Just("-1".to_owned()),
        Just("18446744073709551615".to_owned()),
        Just("18446744073709551616".to_owned()),
        Just("1e308".to_owned()),
        Just("[4294967296, 4294967296]".to_owned()),
        Just("[18446744073709551615, 2]".to_owned()),
        Just("[0, 0]".to_owned()),
        Just("[]".to_owned()),
        Just("null".to_owned()),
        Just("\"F64\"".to_owned()),
        Just("\"nonsense\"".to_owned()),
        Just("{}".to_owned()),
        any::<u64>().prop_map(|n| n.to_string()),
        ".{0,12}",
    ]
}

proptest! {
    #[test]
    fn arbitrary_bytes_are_refused_without_a_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..512),
    ) {
        prop_assert!(PolicyFile::from_bytes(&bytes).is_err());
    }

    #[test]
    fn a_valid_start_then_arbitrary_bytes_is_refused_without_a_panic(
        header in proptest::collection::vec(any::<u8>(), 0..256),
        declared in prop_oneof![Just(None), any::<u64>().prop_map(Some)],
    ) {
        let n = declared.unwrap_or(header.len() as u64 + 1);
        let mut bytes = n.to_le_bytes().to_vec();
        bytes.push(b'{');
        bytes.extend_from_slice(&header);
        prop_assert!(PolicyFile::from_bytes(&bytes).is_err());
    }

    #[test]
    fn a_valid_file_with_bytes_changed_reads_or_is_refused(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in prop_oneof![Just(None), any::<prop::sample::Index>().prop_map(Some)],
    ) {
        let mut bytes = valid();
        for (at, value) in edits {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        if let Some(cut) = cut {
            bytes.truncate(cut.index(bytes.len()));
        }
        let _ = PolicyFile::from_bytes(&bytes);
    }

    #[test]
    fn a_valid_file_with_its_header_edited_reads_or_is_refused(
        at in any::<prop::sample::Index>(),
        span in 0usize..24,
        value in hostile_json(),
    ) {
        let bytes = valid();
        let (json, data) = split(&bytes);
        // A value of the header replaced: the span after a `:` or `[` (a dtype, a shape, a
        // pair of offsets, a metadata value), or anywhere.
        let starts: Vec<usize> = json.match_indices([':', '[', ',']).map(|(i, _)| i + 1).collect();
        let start = starts[at.index(starts.len())];
        let mut end = (start + span).min(json.len());
        while !json.is_char_boundary(end) {
            end -= 1;
        }
        let edited = format!("{}{value}{}", &json[..start], &json[end..]);
        let _ = PolicyFile::from_bytes(&join(&edited, data));
    }
}
