//! xtask's tests through its binary, one test binary (each file a module): the experiments
//! pipeline against a fake `vts` (`experiments_run`), the report it writes from shipped run
//! folders (`experiments_report`), `cargo xtask stats` (`stats_cli`), and that every relative link
//! in the repository's Markdown resolves (`doc_links`).

mod doc_links;
mod experiments_report;
mod experiments_run;
mod stats_cli;
