//! Exporters: they only format data computed by earlier stages.

pub mod dxf;
pub mod csv;
pub mod html;
pub mod obj;
pub mod png;
pub mod stage;
pub mod stroke_font;
