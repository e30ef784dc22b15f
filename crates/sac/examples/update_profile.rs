//! Runs N SAC updates of the paper's size, for profilers (`valgrind --tool=callgrind`, perf).
use rand::SeedableRng;
use vts_core::Transition;
fn main() {
    if std::env::var_os("DEFAULT_MALLOC").is_none() {
        sac::tune_allocator();
    }
    let n: usize = std::env::var("N").map_or(200, |s| s.parse().unwrap());
    let cfg = sac::SacConfig {
        threads: std::env::var("THREADS").map_or(1, |s| s.parse().unwrap()),
        ..sac::SacConfig::default()
    };
    let mut agent = sac::Sac::new(11, 3, &cfg, 0).unwrap();
    let mut buf = sac::ReplayBuffer::new(11, 3, 5000);
    for i in 0..5000 {
        let o = [(i as f32 * 0.01).sin(); 11];
        buf.push(&Transition {
            obs: &o,
            action: &[0.1, 0.2, -0.3],
            reward: 0.1,
            next_obs: &o,
            terminated: i % 50 == 0,
            truncated: false,
            discount: 0.99,
        });
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
    // Chunks of 20 updates: the fastest chunk is the figure least disturbed by other load on
    // the machine, the median the typical one.
    let mut chunks = Vec::new();
    for _ in 0..n.div_ceil(20) {
        let t = std::time::Instant::now();
        for _ in 0..20 {
            let b = buf.sample(256, &mut rng, tch::Device::Cpu);
            agent.update(&b).unwrap();
        }
        chunks.push(t.elapsed().as_secs_f64() * 1e3 / 20.0);
    }
    chunks.sort_by(f64::total_cmp);
    if let (Some(min), Some(median)) = (chunks.first(), chunks.get(chunks.len() / 2)) {
        println!("{min:.2} ms per update (fastest chunk of 20), median {median:.2} ms");
    }
}
