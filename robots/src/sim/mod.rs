//! Simulated world (filled in by the simulation work).
