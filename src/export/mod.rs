//! Exporters: they only format data computed by earlier stages.

pub mod dxf;
pub mod html;
pub mod png;
pub mod stroke_font;
