//! Embedded font registration.
//!
//! With plotters' `ab_glyph` feature (and without `ttf`), text is drawn only
//! with fonts registered through `register_font`; plotters never asks
//! fontconfig or reads /usr/share/fonts. We register DejaVu Sans (shipped as
//! bytes by the `dejavu` crate) under the family name plotters uses for
//! `FontFamily::SansSerif`.

use std::sync::OnceLock;

use plotters::style::{register_font, FontStyle};

use crate::error::{PlotError, Result};

/// Family name every text style in this crate uses.
pub(crate) const FAMILY: &str = "sans-serif";

static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();

/// Registers the embedded fonts once per process; cheap afterwards.
pub(crate) fn ensure_fonts() -> Result<()> {
    REGISTERED
        .get_or_init(|| {
            let faces: [(FontStyle, &'static [u8]); 4] = [
                (FontStyle::Normal, dejavu::sans::regular()),
                (FontStyle::Bold, dejavu::sans::bold()),
                (FontStyle::Italic, dejavu::sans::oblique()),
                (FontStyle::Oblique, dejavu::sans::oblique()),
            ];
            for (style, bytes) in faces {
                register_font(FAMILY, style, bytes)
                    .map_err(|_| format!("DejaVu Sans ({}) is not a valid font", style.as_str()))?;
            }
            tracing::debug!("registered embedded DejaVu Sans for plotting");
            Ok(())
        })
        .clone()
        .map_err(PlotError::Font)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::style::{FontDesc, FontFamily};

    #[test]
    fn embedded_font_measures_text_without_system_fonts() {
        ensure_fonts().unwrap();
        let font = FontDesc::new(FontFamily::Name(FAMILY), 20.0, FontStyle::Normal);
        let (w, h) = font.box_size("cost E (-) √2b −1").unwrap();
        assert!(w > 100 && h > 5, "text box {w}x{h}");
        let bold = FontDesc::new(FontFamily::Name(FAMILY), 20.0, FontStyle::Bold);
        assert!(bold.box_size("Title").unwrap().0 > 0);
    }
}
