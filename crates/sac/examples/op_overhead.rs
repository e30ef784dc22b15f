use tch::{Kind, Tensor};
fn gemms(n: usize) -> f64 {
    tch::set_num_threads(1);
    let a = Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
    let b = Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
    let c = Tensor::zeros([256, 256], (Kind::Float, tch::Device::Cpu));
    for _ in 0..50 { let _ = a.mm_out(&c, &b); }
    let t = std::time::Instant::now();
    for _ in 0..n { let _ = a.mm_out(&c, &b); }
    t.elapsed().as_secs_f64() * 1e6 / n as f64
}
fn main() {
    let n = 3000;
    println!("one thread alone: {:.1} us per 256^3", gemms(n));
    let h = std::thread::spawn(move || gemms(n));
    let here = gemms(n);
    let there = h.join().unwrap();
    println!("two threads at once: {here:.1} and {there:.1} us per 256^3");
    tch::set_num_threads(2);
    let a = Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
    let b = Tensor::randn([256, 256], (Kind::Float, tch::Device::Cpu));
    let c = Tensor::zeros([256, 256], (Kind::Float, tch::Device::Cpu));
    for _ in 0..50 { let _ = a.mm_out(&c, &b); }
    let t = std::time::Instant::now();
    for _ in 0..n { let _ = a.mm_out(&c, &b); }
    println!("MKL two threads: {:.1} us per 256^3", t.elapsed().as_secs_f64() * 1e6 / n as f64);
}
