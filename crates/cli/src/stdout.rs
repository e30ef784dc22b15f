//! Lines on standard output that end the process the way Unix tools do when nobody reads them.
//!
//! Rust ignores SIGPIPE, so `println!` panics when the reader has gone (`vts rollout | head -1`)
//! or the output is full (`> /dev/full`). [`line`] writes instead, and on a closed pipe exits
//! quietly with 0 (the reader took what it wanted, as `yes | head -1` does), and on any other
//! error (a full disk) says so on stderr and exits with [`crate::DISK_FULL`]'s code, 1.

use std::io::Write;

/// Writes `text` and a newline to standard output; see the module's documentation for a closed
/// pipe or a full disk.
pub fn line(text: &str) {
    let mut out = std::io::stdout().lock();
    let written = writeln!(out, "{text}").and_then(|()| out.flush());
    if let Err(e) = written {
        exit_on(&e);
    }
}

/// Ends the process after a failed write to standard output.
fn exit_on(e: &std::io::Error) -> ! {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        std::process::exit(0);
    }
    eprintln!("error: writing standard output: {e}");
    std::process::exit(i32::from(crate::DISK_FULL));
}
