//! The studies layer: what runs many models and reports on them —
//! validation cases, the Appendix's convergence study, the reproduction of
//! the paper's experiments, parameter sweeps, benchmarks.

pub mod bench;
pub mod convergence;
pub mod growth;
pub mod integrators;
pub mod reproduce;
pub mod stats;
pub mod sweep;
pub mod validation;
