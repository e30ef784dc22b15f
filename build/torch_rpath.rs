//! Build script shared by the crates that link libtorch (`sac`, `baselines`, `cli`).
//!
//! torch-sys finds libtorch through `LIBTORCH`, which `.cargo/config.toml` points at the link
//! `.libtorch` that `cargo xtask setup` makes. torch-sys's own rpath flag reaches only its C++
//! wrapper, not the final binaries, so this script gives every binary, test and bench of the crate
//! an rpath to `$LIBTORCH/lib`: they run with no `LD_LIBRARY_PATH`.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    let Some(libtorch) = std::env::var_os("LIBTORCH").map(PathBuf::from) else {
        fail("LIBTORCH is not set (it normally comes from .cargo/config.toml)");
    };
    let lib = libtorch.join("lib");
    if !lib.join("libtorch_cpu.so").exists() && !lib.join("libtorch_cpu.dylib").exists() {
        fail(&format!("no libtorch found at {}", libtorch.display()));
    }
    println!("cargo:rerun-if-changed={}", libtorch.display());
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
}

fn fail(what: &str) -> ! {
    eprintln!();
    eprintln!("error: {what}.");
    eprintln!(
        "  moseac-rs needs libtorch 2.15. Run `cargo xtask setup` once: it uses $LIBTORCH if you"
    );
    eprintln!(
        "  set it, else a Python that has torch 2.15, else installs torch==2.15.0 from PyPI into"
    );
    eprintln!("  .venv, and links it at .libtorch. Then build again.");
    std::process::exit(1);
}
