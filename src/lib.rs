//! # biofilm-ib
//!
//! An immersed-boundary simulator of biofilm formation after Dillon, Fauci,
//! Fogelson & Gaver (1996), *Modeling Biofilm Processes Using the Immersed
//! Boundary Method*, J. Comput. Phys. 129:57–73.
//!
//! The folders are the layers, each importing only those below it
//! (docs/ARCHITECTURE.md; `tests/architecture.rs` checks it):
//!
//! - [`numerics`] — grid, FFT, fluid solver, delta kernels, thread pool,
//!   SIMD switch, units; nothing of cells;
//! - [`model`] — structures, microbes, links, substrate, the cell and event
//!   types, and [`model::Model`] with its time step;
//! - [`scenario`] — the scenario file, its validation, the presets, and the
//!   model of a scenario ([`model::Model::from_scenario`]);
//! - [`run`] — [`run::Simulation`], its loop, checkpoints, output files and
//!   pictures;
//! - [`studies`] — validation, convergence, reproduction, sweeps,
//!   benchmarks.
//!
//! Units are CGS inside the library; scenario files carry units in key names.

pub mod model;
pub mod numerics;
pub mod run;
pub mod scenario;
pub mod studies;
