//! The colours of every figure: each algorithm's, the paper's five in fixed colour-blind-safe
//! colours (Okabe-Ito), others from their position; and the colours that tell apart several
//! series of one algorithm (its seeds).

use plotters::style::RGBColor;

/// Colours for series that are not one of the paper's algorithms (Okabe-Ito, then greys).
const FALLBACK_COLOURS: [RGBColor; 6] = [
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(153, 153, 153),
    RGBColor(170, 120, 60),
    RGBColor(120, 60, 170),
    RGBColor(90, 130, 40),
];

/// The colour of an algorithm in every figure: moseac, seac, ctco, sac-20hz and sac-60hz have
/// fixed colour-blind-safe colours (Okabe-Ito); other labels get a colour from their position.
///
/// Labels are matched case-insensitively, ignoring `-`, `_` and spaces, and a label that starts
/// with a known name (such as `moseac seed 1`) gets that name's colour.
pub fn algorithm_colour(label: &str, index: usize) -> RGBColor {
    let key: String = label
        .chars()
        .filter(|c| !matches!(c, '-' | '_' | ' '))
        .flat_map(char::to_lowercase)
        .collect();
    // Longest names first so that "moseac" is not taken for "seac" or "sac".
    let known: [(&str, RGBColor); 5] = [
        ("sac20hz", RGBColor(230, 159, 0)),
        ("sac60hz", RGBColor(204, 121, 167)),
        ("moseac", RGBColor(213, 94, 0)),
        ("seac", RGBColor(0, 114, 178)),
        ("ctco", RGBColor(0, 158, 115)),
    ];
    known
        .iter()
        .find(|(name, _)| key.starts_with(name))
        .map(|(_, c)| *c)
        .unwrap_or(FALLBACK_COLOURS[index % FALLBACK_COLOURS.len()])
}

/// Colours for several series of one algorithm (seeds), in order: Okabe-Ito, then black.
const SERIES_COLOURS: [RGBColor; 7] = [
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(0, 158, 115),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// The colour of the `index`-th of several series of one algorithm, so that seeds drawn
/// together can be told apart.
pub fn series_colour(index: usize) -> RGBColor {
    SERIES_COLOURS[index % SERIES_COLOURS.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_follow_the_algorithm() {
        assert_eq!(
            algorithm_colour("MOSEAC", 3),
            algorithm_colour("moseac seed 2", 0)
        );
        assert_ne!(algorithm_colour("moseac", 0), algorithm_colour("seac", 0));
        assert_ne!(
            algorithm_colour("sac-20hz", 0),
            algorithm_colour("SAC_60Hz", 0)
        );
    }

    #[test]
    fn other_labels_take_a_colour_from_their_position() {
        assert_ne!(algorithm_colour("zeta", 0), algorithm_colour("zeta", 1));
        assert_eq!(
            algorithm_colour("zeta", 0),
            algorithm_colour("eta", FALLBACK_COLOURS.len())
        );
    }
}
