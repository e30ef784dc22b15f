//! How the report writes numbers and text into markdown: table cells, three decimals,
//! p-values and percentages.

/// Escapes text for a markdown table cell.
pub fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// A number with three decimals, or `n/a`.
pub fn f3(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "n/a".into()
    }
}

/// A p-value: three decimals, or scientific notation below 0.001.
pub fn pval(p: f64) -> String {
    if p.is_finite() && p < 1e-3 {
        format!("{p:.2e}")
    } else {
        f3(p)
    }
}

/// A success rate as a percentage, or `not evaluated`.
pub fn rate(x: Option<f64>) -> String {
    x.map_or("not evaluated".to_owned(), |r| format!("{:.1}%", 100.0 * r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_cells_are_written_as_the_tables_show_them() {
        assert_eq!(cell("a|b\nc"), "a\\|b c");
        assert_eq!(f3(0.12345), "0.123");
        assert_eq!(f3(f64::NAN), "n/a");
        assert_eq!(pval(0.0004), "4.00e-4");
        assert_eq!(pval(0.02), "0.020");
        assert_eq!(pval(f64::INFINITY), "n/a");
        assert_eq!(rate(Some(0.977)), "97.7%");
        assert_eq!(rate(None), "not evaluated");
    }
}
