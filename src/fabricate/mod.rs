//! Fabrication: flat panels in their own planes, joint-gap insets, nesting on stock sheets.

pub mod axes;
pub mod geometry;
pub mod nesting;
pub mod panels;

pub use nesting::{PanelLayout, Placement, Sheet, layout_panels, nest_panels, verify_layout};
pub use panels::{FabricationError, FabricationSettings, Panel, make_panels, panel_ids};
