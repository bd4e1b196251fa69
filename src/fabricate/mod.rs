//! Fabrication: flat panels in their own planes, joint-gap insets, nesting on stock sheets.
