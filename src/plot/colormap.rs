//! Colours: the viridis map for scalar fields (perceptually uniform, readable in grey), a
//! qualitative palette for particles, and the compact number format of colour-bar labels.
use plotters::style::RGBColor;

/// Viridis sampled at t = 0, 1/8, …, 1 (matplotlib's table), interpolated linearly between.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

/// Viridis at `t` in [0, 1] (clamped; NaN gives the low end).
pub fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A linear map of the values `[min, max]` onto viridis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColorScale {
    pub min: f64,
    pub max: f64,
}

impl ColorScale {
    /// The scale over the finite values of `values` (`[0, 1]` if there are none; a constant
    /// field gets a range of 1 around its value so that it maps to mid-scale).
    pub fn of(values: impl IntoIterator<Item = f64>) -> ColorScale {
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            min = min.min(v);
            max = max.max(v);
        }
        if min > max {
            return ColorScale { min: 0.0, max: 1.0 };
        }
        if min == max {
            return ColorScale {
                min: min - 0.5,
                max: max + 0.5,
            };
        }
        ColorScale { min, max }
    }

    /// The colour of `v`.
    pub fn color(&self, v: f64) -> RGBColor {
        viridis((v - self.min) / (self.max - self.min))
    }
}

/// Ten distinguishable line colours (Tableau 10), cycled by particle id.
pub fn particle_color(id: usize) -> RGBColor {
    const TAB10: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = TAB10[id % TAB10.len()];
    RGBColor(r, g, b)
}

/// A short label for `v`: plain decimals for moderate magnitudes, else scientific notation.
pub fn format_value(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-2..1e4).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_are_matplotlibs_and_out_of_range_is_clamped() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(0.5), RGBColor(33, 144, 141));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }

    #[test]
    fn viridis_brightens_monotonically() {
        let lum = |c: RGBColor| 0.3 * c.0 as f64 + 0.59 * c.1 as f64 + 0.11 * c.2 as f64;
        for k in 0..100 {
            let (a, b) = (viridis(k as f64 / 100.0), viridis((k + 1) as f64 / 100.0));
            assert!(lum(b) >= lum(a) - 0.5, "{k}");
        }
    }

    #[test]
    fn the_scale_spans_the_finite_values() {
        let s = ColorScale::of([3.0, f64::NAN, -1.0, 2.0, f64::INFINITY]);
        assert_eq!((s.min, s.max), (-1.0, 3.0));
        assert_eq!(s.color(-1.0), viridis(0.0));
        assert_eq!(s.color(3.0), viridis(1.0));
        assert_eq!(ColorScale::of([2.0, 2.0]).color(2.0), viridis(0.5));
        assert_eq!(
            ColorScale::of([f64::NAN]),
            ColorScale { min: 0.0, max: 1.0 }
        );
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(format_value(0.0), "0");
        assert_eq!(format_value(1.5), "1.5");
        assert_eq!(format_value(34.955), "34.955");
        assert_eq!(format_value(2.0), "2");
        assert_eq!(format_value(1.234e-5), "1.23e-5");
        assert_eq!(format_value(-6.5e7), "-6.50e7");
    }
}
