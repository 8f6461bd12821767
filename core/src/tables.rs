//! Stencil tables.
