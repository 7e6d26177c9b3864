//! The explicit FDEM solver: triangles, cohesive joints, time step, energy budget (PHYSICS.md §3, §4, §6).
