//! Mesh stiffness as the dynamics consumes it: smooth pieces and exact breakpoints.

pub mod chebyshev;
pub mod pairs;

pub use chebyshev::Chebyshev;
pub use pairs::{Breakpoint, BreakpointKind, PairPiece, PairStiffness};
