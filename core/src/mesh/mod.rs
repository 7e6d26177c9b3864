//! Conforming constrained-Delaunay meshing of grain structures and mesh quality statistics (PHYSICS.md §2).
