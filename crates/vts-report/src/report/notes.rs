//! `## Notes`: what could not be read (a manifest, a config, a CSV file), one line each; absent
//! when everything read.

use std::fmt::Write as _;

use super::context::Report;
use crate::markdown::cell;

/// One bullet per note, or nothing.
pub fn write(r: &Report<'_>, w: &mut String) {
    if r.notes.is_empty() {
        return;
    }
    let _ = writeln!(w, "## Notes\n");
    for n in &r.notes {
        let _ = writeln!(w, "- {}", cell(n));
    }
    let _ = writeln!(w);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::context::tests::{manifest, report, runs};

    #[test]
    fn notes_are_bullets_and_none_is_no_section() {
        let (runs, m) = (runs(12_000), manifest());
        let mut r = report(&runs, &m);
        let mut md = String::new();
        write(&r, &mut md);
        assert_eq!(md, "");
        r.notes = vec!["odd: config.toml does not parse | at line 1".into()];
        write(&r, &mut md);
        assert_eq!(
            md,
            "## Notes\n\n- odd: config.toml does not parse \\| at line 1\n\n"
        );
    }
}
