//! Analyses built on the integrator: classification, Lyapunov exponents, parallel sweeps.

pub mod classify;
pub mod lyapunov;
pub mod sweep;
