//! The label font: DejaVu Sans read once at run time and registered with plotters' ab_glyph
//! backend as `sans-serif` (plotters keeps a `'static` reference, so the bytes are leaked once).
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::style::FontStyle;

use super::PlotError;

/// Where Debian's `fonts-dejavu-core` puts the font.
pub const DEJAVU_SANS: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// The outcome of the one registration per process (an error is kept as its message).
static REGISTERED: OnceLock<Result<(), (PathBuf, String)>> = OnceLock::new();

/// Register DejaVu Sans as plotters' `sans-serif` (idempotent).
pub fn register_default() -> Result<(), PlotError> {
    REGISTERED
        .get_or_init(|| register(Path::new(DEJAVU_SANS)))
        .clone()
        .map_err(|(file, message)| PlotError::Font { file, message })
}

/// Read the TrueType font at `path` and register it for every style of `sans-serif`.
fn register(path: &Path) -> Result<(), (PathBuf, String)> {
    let fail = |m: String| (path.to_path_buf(), m);
    let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    for style in [FontStyle::Normal, FontStyle::Bold] {
        plotters::style::register_font("sans-serif", style, bytes)
            .map_err(|_| fail("not a TrueType/OpenType font".into()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_font_says_which_package_to_install() {
        let (file, message) = register(Path::new("/nonexistent/DejaVuSans.ttf")).unwrap_err();
        let e = PlotError::Font { file, message };
        let text = e.to_string();
        assert!(text.contains("/nonexistent/DejaVuSans.ttf"), "{text}");
        assert!(text.contains("fonts-dejavu-core"), "{text}");
    }

    #[test]
    fn a_file_that_is_not_a_font_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.ttf");
        std::fs::write(&path, b"not a font").unwrap();
        let (_, message) = register(&path).unwrap_err();
        assert!(message.contains("not a TrueType"), "{message}");
    }
}
