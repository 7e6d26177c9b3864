//! Contact between pieces that can touch: broad phase, potential-based narrow phase, friction, rigid platens (PHYSICS.md §5).
