//! Lab tests on the solver: UCS, Brazilian, biaxial, tension, elastic; measurements from the platen reactions (PHYSICS.md §8).
