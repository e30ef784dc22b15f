//! The SAC update's matrix products, MKL's `sgemm_` (the one libtorch carries, which the update
//! calls) against the `gemm` crate (pure Rust, runtime dispatch) and, where the machine has them,
//! BLIS and OpenBLAS, shape by shape, on one thread.
//!
//! ```sh
//! cargo bench -p sac --bench products            # 0.5 s a shape and library
//! SECONDS=2 cargo bench -p sac --bench products  # longer
//! BLIS=/path/to/libblis.so OPENBLAS=/path/to/libopenblas.so cargo bench -p sac --bench products
//! ```
//!
//! BLIS and OpenBLAS are loaded at run time, from `$BLIS` and `$OPENBLAS` or else Debian's
//! single-threaded builds (`apt-get install libblis4-serial libopenblas0-serial`, in
//! `/usr/lib/x86_64-linux-gnu/blis-serial/` and `.../openblas-serial/`); a library the machine
//! lacks has its column left out. Each one's own `sgemm_` is looked up in its own handle, so
//! none stands in for another or for MKL's.
//!
//! Each shape is one product of the update at the paper's size (batch 256, 256x256 networks,
//! 11 observations, 3 action dimensions; the actor's head has 6 outputs, the critics' input 14),
//! in the layout the update passes it (`dW` products read their left operand transposed, the
//! backward products through `W^T` their right one), with
//! the number of times one update computes it. Each library's figure is the median of five
//! slices, the libraries alternating slice by slice so that all see the same minute of the
//! machine. The last lines weigh the shapes by their counts: the update's products on one thread
//! by each library, and by the best of them for each shape. Two more rows, counted 0 times, are
//! the hidden products of the half batch each thread takes in a two-thread update.
//!
//! It prints figures, it asserts nothing but that the libraries agree on every product.

use std::ffi::{c_char, c_int, c_void};
use std::time::Instant;

/// BLAS's `sgemm`, column-major, LP64, as MKL exports it.
type Sgemm = unsafe extern "C" fn(
    *const c_char,
    *const c_char,
    *const c_int,
    *const c_int,
    *const c_int,
    *const f32,
    *const f32,
    *const c_int,
    *const f32,
    *const c_int,
    *const f32,
    *mut f32,
    *const c_int,
);

/// One product `C[m, n] = op(A)[m, k] op(B)[k, n]`, row-major, `op(A)` a transposed view when
/// `a_transposed` (A stored `[k, m]`) and `op(B)` one when `b_transposed` (B stored `[n, k]`: the
/// backward passes' products with `W^T`), as the update computes it `per_update` times.
struct Shape {
    what: &'static str,
    m: usize,
    n: usize,
    k: usize,
    a_transposed: bool,
    b_transposed: bool,
    per_update: u32,
}

const B: usize = 256;
const H: usize = 256;

/// The products of one update (`agent/update.rs`, `nn/passes.rs`): the critic step (the actor
/// on the next observations, both target critics, both critics forward and backward with their
/// weight gradients) and the actor step (the actor, both critics forward and back to the
/// action, the actor backward with its weight gradients).
const SHAPES: [Shape; 16] = [
    Shape {
        what: "forward, critic input (14)",
        m: B,
        n: H,
        k: 14,
        a_transposed: false,
        b_transposed: false,
        per_update: 6,
    },
    Shape {
        what: "forward, actor input (11)",
        m: B,
        n: H,
        k: 11,
        a_transposed: false,
        b_transposed: false,
        per_update: 2,
    },
    Shape {
        what: "forward hidden",
        m: B,
        n: H,
        k: H,
        a_transposed: false,
        b_transposed: false,
        per_update: 8,
    },
    Shape {
        what: "dh hidden",
        m: B,
        n: H,
        k: H,
        a_transposed: false,
        b_transposed: true,
        per_update: 5,
    },
    Shape {
        what: "forward, critic head (1)",
        m: B,
        n: 1,
        k: H,
        a_transposed: false,
        b_transposed: false,
        per_update: 6,
    },
    Shape {
        what: "forward, actor head (6)",
        m: B,
        n: 6,
        k: H,
        a_transposed: false,
        b_transposed: false,
        per_update: 2,
    },
    Shape {
        what: "dW hidden",
        m: H,
        n: H,
        k: B,
        a_transposed: true,
        b_transposed: false,
        per_update: 3,
    },
    Shape {
        what: "dW critic input",
        m: 14,
        n: H,
        k: B,
        a_transposed: true,
        b_transposed: false,
        per_update: 2,
    },
    Shape {
        what: "dW actor input",
        m: 11,
        n: H,
        k: B,
        a_transposed: true,
        b_transposed: false,
        per_update: 1,
    },
    Shape {
        what: "dW critic head",
        m: H,
        n: 1,
        k: B,
        a_transposed: true,
        b_transposed: false,
        per_update: 2,
    },
    Shape {
        what: "dW actor head",
        m: H,
        n: 6,
        k: B,
        a_transposed: true,
        b_transposed: false,
        per_update: 1,
    },
    Shape {
        what: "dh, critic head",
        m: B,
        n: H,
        k: 1,
        a_transposed: false,
        b_transposed: false,
        per_update: 4,
    },
    Shape {
        what: "dh, actor head",
        m: B,
        n: H,
        k: 6,
        a_transposed: false,
        b_transposed: true,
        per_update: 1,
    },
    Shape {
        what: "critics' d action (3)",
        m: B,
        n: 3,
        k: H,
        a_transposed: false,
        b_transposed: true,
        per_update: 2,
    },
    // The two-thread update's halves of the batch (each thread's share of the hidden products),
    // for comparison with the full height: not counted in the one-thread totals.
    Shape {
        what: "half batch: forward hidden",
        m: B / 2,
        n: H,
        k: H,
        a_transposed: false,
        b_transposed: false,
        per_update: 0,
    },
    Shape {
        what: "half batch: dW hidden",
        m: H,
        n: H,
        k: B / 2,
        a_transposed: true,
        b_transposed: false,
        per_update: 0,
    },
];

fn sgemm() -> Sgemm {
    // Loads libtorch (and MKL with it) into the process before looking the symbol up.
    let _ = tch::Tensor::zeros([1], (tch::Kind::Float, tch::Device::Cpu));
    #[allow(unsafe_code)]
    // SAFETY: `dlsym` on the global namespace only reads; the symbol is BLAS's `sgemm_`.
    unsafe {
        let f: *mut c_void = libc::dlsym(libc::RTLD_DEFAULT, c"sgemm_".as_ptr());
        assert!(!f.is_null(), "this libtorch exports no sgemm_");
        std::mem::transmute::<*mut c_void, Sgemm>(f)
    }
}

/// Where a library named in `$var`, or else Debian's single-threaded build of it, lives.
struct Library {
    name: &'static str,
    var: &'static str,
    debian: &'static str,
    package: &'static str,
}

const OTHERS: [Library; 2] = [
    Library {
        name: "BLIS",
        var: "BLIS",
        debian: "/usr/lib/x86_64-linux-gnu/blis-serial/libblis.so.4",
        package: "libblis4-serial",
    },
    Library {
        name: "OpenBLAS",
        var: "OPENBLAS",
        debian: "/usr/lib/x86_64-linux-gnu/openblas-serial/libopenblas.so.0",
        package: "libopenblas0-serial",
    },
];

/// The library's `sgemm_`, from `$var` or Debian's serial build, looked up in the library's
/// own handle; `None`, with a line saying why, when there is none.
fn load(lib: &Library) -> Option<Sgemm> {
    let Library {
        name,
        var,
        debian,
        package,
    } = lib;
    let path = std::env::var(var).unwrap_or_else(|_| (*debian).to_owned());
    let c_path = std::ffi::CString::new(path.clone()).ok()?;
    #[allow(unsafe_code)]
    // SAFETY: `dlopen` of a shared library and `dlsym` in its handle; the symbol is BLAS's
    // `sgemm_`, of the type above in the LP64 builds of BLIS and OpenBLAS. The handle stays
    // open until the process ends, as the function it gives is used to the end.
    unsafe {
        let handle = libc::dlopen(c_path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL);
        if handle.is_null() {
            println!(
                "no {name} at {path} (set {var}=/path/to/the library, or apt-get install \
                 {package}): its column is left out"
            );
            return None;
        }
        let f: *mut c_void = libc::dlsym(handle, c"sgemm_".as_ptr());
        if f.is_null() {
            println!("{path} exports no sgemm_: the {name} column is left out");
            return None;
        }
        println!("{name}: {path}");
        Some(std::mem::transmute::<*mut c_void, Sgemm>(f))
    }
}

fn values(len: usize, salt: usize) -> Vec<f32> {
    (0..len)
        .map(|i| ((i * 7919 + salt * 104_729) % 1000) as f32 / 1000.0 - 0.5)
        .collect()
}

/// How an operand `op(X)[rows, cols]` lies in memory: row-major `[rows, cols]`, or, when
/// `transposed`, a transposed view of a row-major `[cols, rows]`. Returns BLAS's flag and leading
/// dimension for it (read column-major, as `blas` passes it) and its row and column strides.
fn layout(transposed: bool, rows: usize, cols: usize) -> (c_char, c_int, isize, isize) {
    if transposed {
        (b'T' as c_char, rows as c_int, 1, rows as isize)
    } else {
        (b'N' as c_char, cols as c_int, cols as isize, 1)
    }
}

/// The product through a BLAS `sgemm_` (MKL's, BLIS's or OpenBLAS's): row-major `C = op(A) B` is
/// column-major `C^T = B^T op(A)^T`.
fn blas(f: Sgemm, s: &Shape, a: &[f32], b: &[f32], c: &mut [f32]) {
    let (m, n, k) = (s.m as c_int, s.n as c_int, s.k as c_int);
    let (alpha, beta) = (1f32, 0f32);
    let (ta, lda, ..) = layout(s.a_transposed, s.m, s.k);
    let (tb, ldb, ..) = layout(s.b_transposed, s.k, s.n);
    let ldc = n;
    #[allow(unsafe_code)]
    // SAFETY: the buffers hold the shapes and leading dimensions passed, C overlaps neither.
    unsafe {
        f(
            &tb,
            &ta,
            &n,
            &m,
            &k,
            &alpha,
            b.as_ptr(),
            &ldb,
            a.as_ptr(),
            &lda,
            &beta,
            c.as_mut_ptr(),
            &ldc,
        );
    }
}

/// The same product through the `gemm` crate, on this thread.
fn gemm_crate(s: &Shape, a: &[f32], b: &[f32], c: &mut [f32]) {
    let (.., a_row, a_col) = layout(s.a_transposed, s.m, s.k);
    let (.., b_row, b_col) = layout(s.b_transposed, s.k, s.n);
    #[allow(unsafe_code)]
    // SAFETY: as for `blas`, with the strides of the same layouts.
    unsafe {
        gemm::gemm(
            s.m,
            s.n,
            s.k,
            c.as_mut_ptr(),
            1,
            s.n as isize,
            false,
            a.as_ptr(),
            a_col,
            a_row,
            b.as_ptr(),
            b_col,
            b_row,
            0.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// Products per second of `f` over one slice of `seconds`.
fn rate(seconds: f64, mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    let mut n = 0u64;
    while start.elapsed().as_secs_f64() < seconds {
        f();
        n += 1;
    }
    n as f64 / start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One library's product: `(shape, a, b, c)`.
type Product = Box<dyn Fn(&Shape, &[f32], &[f32], &mut [f32])>;

fn main() {
    tch::set_num_threads(1);
    let seconds: f64 = std::env::var("SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.5);
    let f = sgemm();
    let mut libraries: Vec<(&str, Product)> = vec![
        ("MKL", Box::new(move |s, a, b, c| blas(f, s, a, b, c))),
        ("gemm", Box::new(gemm_crate)),
    ];
    for lib in &OTHERS {
        if let Some(g) = load(lib) {
            libraries.push((lib.name, Box::new(move |s, a, b, c| blas(g, s, a, b, c))));
        }
    }
    print!("{:<28} {:>5}", "product (m x n x k)", "count");
    for (name, _) in &libraries {
        print!(" {:>13}", format!("{name} GF/s"));
    }
    for (name, _) in &libraries[1..] {
        print!(" {:>12}", format!("{name}/MKL"));
    }
    println!();
    // Each library's milliseconds for one update's products, and the best library's per shape.
    let mut total = vec![0.0; libraries.len()];
    let mut t_best = 0.0;
    for s in &SHAPES {
        let a = values(s.m * s.k, 1);
        let b = values(s.k * s.n, 2);
        let mut c: Vec<Vec<f32>> = libraries.iter().map(|_| vec![0f32; s.m * s.n]).collect();
        for ((_, product), c) in libraries.iter().zip(&mut c) {
            product(s, &a, &b, c);
        }
        for ((name, _), ci) in libraries.iter().zip(&c).skip(1) {
            let worst = c[0]
                .iter()
                .zip(ci)
                .map(|(x, y)| (x - y).abs() / (1.0 + x.abs()))
                .fold(0f32, f32::max);
            assert!(worst < 1e-4, "{}: MKL and {name} differ by {worst}", s.what);
        }
        let mut rates = vec![Vec::new(); libraries.len()];
        for _ in 0..5 {
            for (((_, product), c), r) in libraries.iter().zip(&mut c).zip(&mut rates) {
                r.push(rate(seconds / 5.0, || product(s, &a, &b, c)));
            }
        }
        let rates: Vec<f64> = rates.into_iter().map(median).collect();
        let flop = 2.0 * (s.m * s.n * s.k) as f64;
        let count = f64::from(s.per_update);
        for (t, p) in total.iter_mut().zip(&rates) {
            *t += count / p;
        }
        t_best += count / rates.iter().copied().fold(0.0, f64::max);
        print!("{:<28} {:>5}", s.what, s.per_update);
        for p in &rates {
            print!(" {:>13.1}", flop * p / 1e9);
        }
        for p in &rates[1..] {
            print!(" {:>11.2}x", p / rates[0]);
        }
        println!("   ({} x {} x {})", s.m, s.n, s.k);
    }
    print!("one update's products, one thread:");
    for ((name, _), t) in libraries.iter().zip(&total) {
        print!(" {name} {:.2} ms ({:.2}x MKL),", 1e3 * t, total[0] / t);
    }
    println!(
        " the best library per shape {:.2} ms ({:.2}x MKL)",
        1e3 * t_best,
        total[0] / t_best
    );
}
