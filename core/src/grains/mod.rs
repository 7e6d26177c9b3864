//! Grain structures: Poisson seeds, clipped Voronoi cells, Neper regularization, mineral phases (PHYSICS.md §1).
