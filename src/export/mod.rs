//! Exporters: they only format data computed by earlier stages.

pub mod beam_csv;
pub mod csv;
pub mod curvature_png;
pub mod dxf;
pub mod fmt;
pub mod gcode;
pub mod glb;
pub mod html;
pub mod install;
pub mod marking;
pub mod nc1;
pub mod obj;
pub mod png;
pub mod stage;
pub mod strips;
pub mod stroke_font;
pub mod viewer;
