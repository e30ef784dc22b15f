//! Two paired columns of a CSV file, read and tested: what `cargo xtask stats` prints.

use std::path::Path;

use anyhow::{Context, Result, bail, ensure};

use super::paired::{paired, paired_markdown};

/// Reads the numeric columns `col_a` and `col_b` of the CSV file at `path` (header row first).
///
/// Cells are trimmed. Errors name the file; a missing column lists the available ones, and a
/// cell that is empty, not a number, or not finite is named by its data row and column.
pub fn read_columns(path: &Path, col_a: &str, col_b: &str) -> Result<(Vec<f64>, Vec<f64>)> {
    let shown = path.display();
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot open {shown}"))?;
    let header = reader
        .headers()
        .with_context(|| format!("{shown}: cannot read the header row"))?
        .clone();
    let index = |col: &str| -> Result<usize> {
        let hits: Vec<usize> = (0..header.len()).filter(|&i| &header[i] == col).collect();
        match hits[..] {
            [i] => Ok(i),
            [] => {
                let available: Vec<&str> = header.iter().collect();
                bail!(
                    "{shown}: no column named '{col}'; the columns are: {}",
                    available.join(", ")
                )
            }
            _ => bail!(
                "{shown}: the header names column '{col}' {} times",
                hits.len()
            ),
        }
    };
    let (ia, ib) = (index(col_a)?, index(col_b)?);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (i, record) in reader.records().enumerate() {
        let row = i + 1;
        let record = record.with_context(|| format!("{shown}: cannot read data row {row}"))?;
        for (col, idx, out) in [(col_a, ia, &mut a), (col_b, ib, &mut b)] {
            let cell = &record[idx];
            let value: f64 = cell.parse().map_err(|_| {
                let what = if cell.is_empty() {
                    "is empty".to_string()
                } else {
                    format!("'{cell}' is not a number")
                };
                anyhow::anyhow!("{shown}: data row {row}, column '{col}': {what}")
            })?;
            ensure!(
                value.is_finite(),
                "{shown}: data row {row}, column '{col}': '{cell}' is not a finite number"
            );
            out.push(value);
        }
    }
    Ok((a, b))
}

/// The statistics of the columns `col_a` and `col_b` of the CSV file at `path`, as `cargo xtask
/// stats FILE --a COL --b COL [--json]` prints them.
///
/// The differences are `a - b`. With `json` the output is one pretty-printed JSON object (see
/// [`PairedStats`](super::PairedStats); a non-finite CV, from a zero mean, is written as
/// `null`), otherwise the markdown of [`paired_markdown`].
pub fn columns_report(path: &Path, col_a: &str, col_b: &str, json: bool) -> Result<String> {
    let (a, b) = read_columns(path, col_a, col_b)?;
    let stats = paired(&a, &b)
        .with_context(|| format!("{}: columns '{col_a}' - '{col_b}'", path.display()))?;
    if json {
        Ok(serde_json::to_string_pretty(&stats)? + "\n")
    } else {
        Ok(paired_markdown(&stats, col_a, col_b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_csv(name: &str, body: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("vts-report-stats-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, body).unwrap();
        path
    }

    #[test]
    fn read_columns_reads_named_columns() {
        let path = temp_csv("ok.csv", "task, x ,y\n1, 3 ,4\n2,0.5,1e-3\n");
        let (a, b) = read_columns(&path, "y", "x").unwrap();
        assert_eq!(a, [4.0, 1e-3]);
        assert_eq!(b, [3.0, 0.5]);
    }

    #[test]
    fn read_columns_errors_are_specific() {
        let missing = Path::new("/nonexistent/stats.csv");
        let err = read_columns(missing, "a", "b").unwrap_err();
        assert!(
            format!("{err:#}").contains("cannot open /nonexistent/stats.csv"),
            "{err:#}"
        );

        let path = temp_csv("cols.csv", "task,energy_moseac,energy_seac\n1,3,4\n");
        let err = read_columns(&path, "energy_moseac", "energy").unwrap_err();
        assert!(
            err.to_string().contains(
                "no column named 'energy'; the columns are: task, energy_moseac, energy_seac"
            ),
            "{err}"
        );

        let path = temp_csv("bad.csv", "a,b\n1,2\n3,x\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string()
                .contains("data row 2, column 'b': 'x' is not a number"),
            "{err}"
        );

        let path = temp_csv("empty.csv", "a,b\n1,\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string().contains("data row 1, column 'b': is empty"),
            "{err}"
        );

        let path = temp_csv("nan.csv", "a,b\n1,2\nNaN,2\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string()
                .contains("data row 2, column 'a': 'NaN' is not a finite"),
            "{err}"
        );

        let path = temp_csv("dup.csv", "a,a,b\n1,2,3\n");
        let err = read_columns(&path, "a", "b").unwrap_err();
        assert!(
            err.to_string().contains("names column 'a' 2 times"),
            "{err}"
        );
    }
}
