//! One level of refinement of a whole mesh.
