//! Stub, filled in by its own work.
