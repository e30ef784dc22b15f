//! A policy acts as its network says: against a reference forward pass in f64, for each action
//! mapping, and with an error for every bad observation.

use vts_policy::{ActionMapping, Dense, Policy, PolicyError, PolicyFile, PolicyInfo};

/// A small deterministic generator (xorshift), values in [-1, 1).
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn layer(g: &mut Gen, inputs: usize, outputs: usize) -> Dense {
    let scale = 1.0 / (inputs as f64).sqrt();
    Dense {
        inputs,
        outputs,
        weight: (0..inputs * outputs)
            .map(|_| (g.next() * scale) as f32)
            .collect(),
        bias: (0..outputs).map(|_| (g.next() * scale) as f32).collect(),
    }
}

/// A policy of the paper's shape (11 -> 256 -> 256 -> outputs), random weights.
fn paper_shaped(mapping: ActionMapping, seed: u64) -> PolicyFile {
    let mut g = Gen(seed);
    let mut divisor = vec![1.0; 11];
    divisor[9] = 6.0;
    divisor[10] = 6.0;
    PolicyFile {
        hidden: vec![layer(&mut g, 11, 256), layer(&mut g, 256, 256)],
        mean: layer(&mut g, 256, mapping.action_dim()),
        obs_divisor: divisor,
        mapping,
        info: PolicyInfo {
            algorithm: "moseac".into(),
            env_step: 0,
            config_toml: String::new(),
            commit: None,
            reward_state: None,
        },
    }
}

/// The deterministic action in f64 throughout, from the f32 weights.
fn reference(f: &PolicyFile, obs: &[f64]) -> Vec<f64> {
    let mut h: Vec<f64> = obs
        .iter()
        .zip(&f.obs_divisor)
        .map(|(x, d)| (x / d) as f32 as f64)
        .collect();
    let apply = |l: &Dense, h: &[f64]| -> Vec<f64> {
        (0..l.outputs)
            .map(|j| {
                l.bias[j] as f64
                    + (0..l.inputs)
                        .map(|k| h[k] * l.weight[k * l.outputs + j] as f64)
                        .sum::<f64>()
            })
            .collect()
    };
    for l in &f.hidden {
        h = apply(l, &h).into_iter().map(|x| x.max(0.0)).collect();
    }
    // relu6 of the first output under the published duration head, tanh of every other.
    apply(&f.mean, &h)
        .into_iter()
        .enumerate()
        .map(|(j, x)| {
            if j == 0 && f.mapping.relu6_first() {
                x.clamp(0.0, 6.0)
            } else {
                x.tanh()
            }
        })
        .collect()
}

fn observation(g: &mut Gen) -> Vec<f64> {
    (0..11)
        .map(|i| {
            if i >= 9 {
                g.next() * 6.0
            } else {
                g.next() * 2.0
            }
        })
        .collect()
}

#[test]
fn the_action_is_the_networks_to_f32_rounding_for_every_mapping() {
    let mappings = [
        ActionMapping::Variable {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 6.0,
        },
        ActionMapping::VariableRelu6 {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 6.0,
        },
        ActionMapping::Fixed {
            duration: 0.05,
            max_force: 6.0,
        },
        ActionMapping::Ctco {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 6.0,
            n_basis: 3,
            dt: 0.01,
        },
    ];
    let mut g = Gen(0x5eed);
    for (m, mapping) in mappings.into_iter().enumerate() {
        let file = paper_shaped(mapping, 17 + m as u64);
        let mut policy = Policy::new(file.clone()).unwrap();
        assert_eq!(policy.action_dim(), mapping.action_dim());
        for _ in 0..50 {
            let obs = observation(&mut g);
            let want = reference(&file, &obs);
            let u = policy.act_normalised(&obs).unwrap().to_vec();
            for (a, b) in u.iter().zip(&want) {
                // Sums of 256 f32 products: a few ulps of the largest partial sum.
                assert!((*a as f64 - b).abs() < 1e-5, "{mapping:?}: {a} vs {b}");
            }
            // f32 observations give the f64 ones' action where the f64 values are f32 already.
            let obs32: Vec<f32> = obs.iter().map(|&x| x as f32).collect();
            let obs64: Vec<f64> = obs32.iter().map(|&x| x.into()).collect();
            let from32 = policy.act_normalised(&obs32).unwrap().to_vec();
            assert_eq!(policy.act_normalised(&obs64).unwrap(), from32.as_slice());
            // The physical action is the mapping of the normalised one.
            let mut expect = vec![0.0; mapping.physical_dim()];
            mapping.to_physical(&u, &mut expect);
            assert_eq!(policy.act_physical(&obs).unwrap(), expect.as_slice());
        }
    }
}

#[test]
fn the_mappings_give_seconds_and_newtons() {
    let mut out = [0.0; 3];
    ActionMapping::Variable {
        t_min: 0.01,
        t_max: 1.0,
        max_force: 6.0,
    }
    .to_physical(&[1.0, -1.0, 0.5], &mut out);
    assert_eq!(out, [1.0, -6.0, 3.0]);
    ActionMapping::Fixed {
        duration: 0.05,
        max_force: 4.0,
    }
    .to_physical(&[0.25, -0.5], &mut out);
    assert_eq!(out, [0.05, 1.0, -2.0]);
    let mut out = [0.0; 5];
    ActionMapping::Ctco {
        t_min: 0.1,
        t_max: 0.3,
        max_force: 2.0,
        n_basis: 2,
        dt: 0.01,
    }
    .to_physical(&[0.0, 1.0, -1.0, 0.5, 0.0], &mut out);
    assert!((out[0] - 0.2).abs() < 1e-12);
    assert_eq!(out[1..], [2.0, -2.0, 1.0, 0.0]);
}

#[test]
fn bad_observations_are_errors_naming_the_problem() {
    let mut policy = Policy::new(paper_shaped(
        ActionMapping::Variable {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 6.0,
        },
        3,
    ))
    .unwrap();
    let e = policy.act_normalised(&[0.0f64; 10]).unwrap_err();
    assert!(
        matches!(e, PolicyError::ObsLength { got: 10, want: 11 }),
        "{e}"
    );
    let e = policy.act_physical(&[0.0f32; 12]).unwrap_err();
    assert!(
        matches!(e, PolicyError::ObsLength { got: 12, want: 11 }),
        "{e}"
    );
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut obs = [0.1f64; 11];
        obs[4] = bad;
        let e = policy.act_normalised(&obs).unwrap_err();
        assert!(
            matches!(e, PolicyError::NonFiniteObs { index: 4, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("entry 4"), "{e}");
    }
    // Finite as f64, but infinite as the network's f32 input.
    let mut obs = [0.1f64; 11];
    obs[2] = 1e300;
    let e = policy.act_normalised(&obs).unwrap_err();
    assert!(
        matches!(e, PolicyError::NonFiniteObs { index: 2, .. }),
        "{e}"
    );
    // And the policy still acts afterwards.
    assert!(policy.act_normalised(&[0.1f64; 11]).is_ok());
}

#[test]
fn load_reads_a_written_file_and_names_a_missing_one() {
    let dir = std::env::temp_dir().join(format!("vts-policy-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("policy.safetensors");
    let file = paper_shaped(
        ActionMapping::Fixed {
            duration: 0.05,
            max_force: 6.0,
        },
        9,
    );
    file.write(&path).unwrap();
    let policy = Policy::load(&path).unwrap();
    assert_eq!(policy.file(), &file);
    let e = Policy::load(dir.join("nothing.safetensors")).unwrap_err();
    assert!(
        matches!(e, PolicyError::Io { .. }) && e.to_string().contains("nothing.safetensors"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
