//! Runs N SAC updates of the paper's size, for profilers (`valgrind --tool=callgrind`, perf).
use rand::SeedableRng;
use vts_core::Transition;
fn main() {
    sac::set_threads(1);
    if std::env::var_os("DEFAULT_MALLOC").is_none() {
        sac::tune_allocator();
    }
    let n: usize = std::env::var("N").map_or(200, |s| s.parse().unwrap());
    let cfg = sac::SacConfig::default();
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
    let t = std::time::Instant::now();
    for _ in 0..n {
        let b = buf.sample(256, &mut rng, tch::Device::Cpu);
        agent.update(&b).unwrap();
    }
    println!(
        "{:.2} ms per update",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
}
