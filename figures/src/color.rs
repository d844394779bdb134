//! Colours: one per state (as in the paper's figures), greys by weight.

/// An RGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// Ten well-separated colours (matplotlib's "tab10" order: blue, orange,
/// green, red, purple, brown, pink, grey, olive, cyan).
const TAB10: [Rgb; 10] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(214, 39, 40),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(127, 127, 127),
    Rgb(188, 189, 34),
    Rgb(23, 190, 207),
];

/// The colour of state `i` (0-based), cycling after ten.
pub fn state_color(i: usize) -> Rgb {
    TAB10[i % TAB10.len()]
}

/// A grey from light (`level` 0) to near black (`level` 1), clamped: darker
/// lines for heavier bottles or slower partners, as in Fig. 2B and 5B.
pub fn grey(level: f64) -> Rgb {
    let l = if level.is_finite() {
        level.clamp(0.0, 1.0)
    } else {
        0.5
    };
    let v = (200.0 - 170.0 * l).round() as u8;
    Rgb(v, v, v)
}

/// `base` mixed toward white by `amount` in [0, 1] (clamped).
pub fn lighten(base: Rgb, amount: f64) -> Rgb {
    let a = if amount.is_finite() {
        amount.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mix = |c: u8| (f64::from(c) + (255.0 - f64::from(c)) * a).round() as u8;
    Rgb(mix(base.0), mix(base.1), mix(base.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greys_darken_and_states_cycle() {
        assert!(grey(1.0).0 < grey(0.0).0);
        assert_eq!(grey(f64::NAN), grey(0.5));
        assert_eq!(state_color(3), state_color(13));
        assert_ne!(state_color(0), state_color(1));
        assert_eq!(lighten(Rgb(0, 0, 0), 1.0), Rgb(255, 255, 255));
        assert_eq!(lighten(Rgb(10, 20, 30), 0.0), Rgb(10, 20, 30));
    }
}
