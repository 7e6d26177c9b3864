//! grainfrac-core: a grain-based model (GBM) of crystalline rock in the combined
//! finite-discrete element method (FDEM).
//!
//! Pipeline: [`scene`] → grains (Poisson–Voronoi, regularization, phases) → conforming mesh →
//! [`topology`] (duplicated nodes, cohesive elements) → explicit solver → lab measurements →
//! [`summary`].

pub mod contact;
pub mod cpu;
pub mod grains;
pub mod labtest;
pub mod mesh;
pub mod output;
pub mod scene;
pub mod solver;
pub mod stats;
pub mod summary;
pub mod topology;

pub use scene::{Scene, SceneError};
pub use summary::Summary;
pub use topology::{BoundaryKind, FdemMesh, Triangulation};
