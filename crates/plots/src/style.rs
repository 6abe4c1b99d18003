use plotters::style::{FontDesc, FontFamily, FontStyle, RGBColor, TextStyle};

use crate::error::{PlotError, Result};
use crate::font::FAMILY;

/// Agent colours, cycled by agent index: matplotlib's "tab10" plus two
/// dark extras so an 11-agent flock (paper Fig. 5) has no repeats.
pub const PALETTE: [RGBColor; 12] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
    RGBColor(0x39, 0x3b, 0x79),
    RGBColor(0x63, 0x79, 0x39),
];

/// Colour of agent number `i` (wraps around [`PALETTE`]).
pub(crate) fn agent_colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Figure-wide appearance. Sizes are in image pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotStyle {
    /// Image width, px (200..=8000).
    pub width_px: u32,
    /// Image height, px (200..=8000).
    pub height_px: u32,
    /// Axis-label font size, px; tick labels, legend and title scale from it.
    pub font_px: f64,
    /// Data line width, px (>= 1).
    pub line_px: u32,
    /// Optional title drawn above the figure.
    pub title: Option<String>,
}

impl Default for PlotStyle {
    /// 1500 x 1000 px, i.e. a 5 x 3.3 in figure at 300 dpi.
    fn default() -> Self {
        Self {
            width_px: 1500,
            height_px: 1000,
            font_px: 30.0,
            line_px: 3,
            title: None,
        }
    }
}

impl PlotStyle {
    /// Same style with a title.
    pub fn with_title(mut self, title: impl Into<String>) -> Self {
        self.title = Some(title.into());
        self
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let ok_dim = |d: u32| (200..=8000).contains(&d);
        if !ok_dim(self.width_px) || !ok_dim(self.height_px) {
            return Err(PlotError::InvalidInput(format!(
                "image size {}x{} px outside 200..=8000",
                self.width_px, self.height_px
            )));
        }
        if !(self.font_px.is_finite() && (4.0..=400.0).contains(&self.font_px)) {
            return Err(PlotError::InvalidInput(format!(
                "font_px {} outside 4..=400",
                self.font_px
            )));
        }
        if self.line_px == 0 || self.line_px > 100 {
            return Err(PlotError::InvalidInput(format!(
                "line_px {} outside 1..=100",
                self.line_px
            )));
        }
        Ok(())
    }

    pub(crate) fn font(&self, scale: f64) -> TextStyle<'static> {
        TextStyle::from(FontDesc::new(
            FontFamily::Name(FAMILY),
            self.font_px * scale,
            FontStyle::Normal,
        ))
    }

    /// Axis descriptions.
    pub(crate) fn label_font(&self) -> TextStyle<'static> {
        self.font(1.0)
    }

    /// Tick numbers.
    pub(crate) fn tick_font(&self) -> TextStyle<'static> {
        self.font(0.85)
    }

    /// Legend entries and annotations.
    pub(crate) fn small_font(&self) -> TextStyle<'static> {
        self.font(0.8)
    }

    pub(crate) fn title_font(&self) -> TextStyle<'static> {
        TextStyle::from(FontDesc::new(
            FontFamily::Name(FAMILY),
            self.font_px * 1.15,
            FontStyle::Bold,
        ))
    }

    /// Width of axes and reference lines, px (scales with the font).
    pub(crate) fn thin(&self) -> u32 {
        (self.font_px / 15.0).round().max(1.0) as u32
    }

    /// The same figure at `k` times the resolution (for supersampling).
    pub(crate) fn scaled(&self, k: u32) -> Self {
        Self {
            width_px: self.width_px * k,
            height_px: self.height_px * k,
            font_px: self.font_px * f64::from(k),
            line_px: self.line_px * k,
            title: self.title.clone(),
        }
    }

    /// Pixel size of `f` times the label font.
    pub(crate) fn px(&self, f: f64) -> u32 {
        (self.font_px * f).round().max(1.0) as u32
    }
}
