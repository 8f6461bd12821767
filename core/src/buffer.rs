//! [`Buffer`]: the one name for the storage a capacity error is about, whichever part of
//! the core reports it (every `Capacity { buffer, needed, provided }` carries one).

/// A piece of storage that can be too small: a caller's buffer or arena, or one of the
/// core's fixed-size tables. The error that carries it says whose (a mesh's words, a
/// flow's words); `needed` and `provided` count its elements.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Buffer {
    /// `u32` (or mesh-index) words: a [`MeshLayout`](crate::mesh::MeshLayout)'s, a
    /// [`FlowLayout`](crate::flow::FlowLayout)'s.
    Words,
    /// A mesh's bytes (tags, crease flags, face classes).
    Bytes,
    /// Scalars: a mesh's sector gammas, the arena of scalars of a flow, a height solve
    /// or a panel.
    Scalars,
    /// Vertex positions to be written: a refined mesh's, a grid's, an initial mesh's.
    Positions,
    /// Faces to be written.
    Faces,
    /// A refined boundary loop ([`crate::grid::refine_loop`]).
    Loop,
    /// Fitted control points ([`crate::fit`]).
    Control,
    /// Workspace scalars ([`crate::fit`]).
    Workspace,
    /// One stencil's vertices and weights ([`crate::eval::vertex_limit_stencil`],
    /// [`crate::tables::point_stencil`]).
    Stencil,
    /// Offsets: a height solve's row offsets, a stencil table's point offsets.
    Offsets,
    /// Entries: a stencil table's, a class table's.
    Entries,
    /// A height solve's index arena.
    Indices,
    /// A class table's classes (their hashes).
    Classes,
    /// A class table's class offsets (of keys and of points).
    ClassOffsets,
    /// A class table's key bytes.
    KeyBytes,
    /// A class table's points.
    Points,
    /// The side of the largest grid whose panel classes are made on the stack
    /// ([`crate::panel::CLASS_GRID_MAX`]).
    GridSide,
    /// A panel's arena of `u16`s.
    U16s,
    /// A panel's arena of `u8`s.
    U8s,
    /// A panel's arena of `u32`s.
    U32s,
}

impl Buffer {
    /// The name messages use: `"words"`, `"class offsets"`, `"u16s"`.
    pub const fn name(self) -> &'static str {
        match self {
            Buffer::Words => "words",
            Buffer::Bytes => "bytes",
            Buffer::Scalars => "scalars",
            Buffer::Positions => "positions",
            Buffer::Faces => "faces",
            Buffer::Loop => "loop",
            Buffer::Control => "control points",
            Buffer::Workspace => "workspace",
            Buffer::Stencil => "stencil",
            Buffer::Offsets => "offsets",
            Buffer::Entries => "entries",
            Buffer::Indices => "indices",
            Buffer::Classes => "classes",
            Buffer::ClassOffsets => "class offsets",
            Buffer::KeyBytes => "key bytes",
            Buffer::Points => "points",
            Buffer::GridSide => "grid side",
            Buffer::U16s => "u16s",
            Buffer::U8s => "u8s",
            Buffer::U32s => "u32s",
        }
    }
}

impl core::fmt::Display for Buffer {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::Buffer::{self, *};
    use std::format;

    const ALL: [Buffer; 20] = [
        Words,
        Bytes,
        Scalars,
        Positions,
        Faces,
        Loop,
        Control,
        Workspace,
        Stencil,
        Offsets,
        Entries,
        Indices,
        Classes,
        ClassOffsets,
        KeyBytes,
        Points,
        GridSide,
        U16s,
        U8s,
        U32s,
    ];

    #[test]
    fn every_buffer_has_its_own_name_and_messages_use_it() {
        for (i, a) in ALL.iter().enumerate() {
            assert_eq!(format!("{a}"), a.name());
            assert!(!a.name().is_empty());
            for b in &ALL[i + 1..] {
                assert_ne!(a.name(), b.name());
            }
        }
        let e = crate::mesh::MeshError::Capacity {
            buffer: Bytes,
            needed: 9,
            provided: 8,
        };
        assert_eq!(
            format!("{e}"),
            "capacity exceeded: the bytes buffer holds 8 elements, 9 are needed"
        );
    }
}
