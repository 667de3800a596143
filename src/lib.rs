//! # biofilm-ib
//!
//! An immersed-boundary simulator of biofilm formation after Dillon, Fauci,
//! Fogelson & Gaver (1996), *Modeling Biofilm Processes Using the Immersed
//! Boundary Method*, J. Comput. Phys. 129:57–73.
//!
//! Layers, from the bottom: [`grid`] and [`fft`]; the fluid solver
//! [`fluid`] (threaded on large grids by [`pool`]); the immersed-boundary coupling [`ib`]; the Lagrangian
//! structures [`structure`]; the scenario file [`scenario`]; the model, its
//! step and run loop [`simulation`]; files [`output`]; and the validation
//! cases, the convergence study and the benchmark ([`validation`],
//! [`convergence`], [`bench`](mod@bench)); parameter sweeps and ensembles over many
//! runs ([`sweep`]); [`simd`] says which vector paths the step takes.
//!
//! Units are CGS inside the library; scenario files carry units in key names.

pub mod bench;
pub mod convergence;
pub mod fft;
pub mod fluid;
pub mod grid;
pub mod ib;
pub mod links;
pub mod memory;
pub mod microbe;
pub mod output;
pub mod pool;
pub mod render;
pub mod reproduce;
pub mod scenario;
pub mod simd;
pub mod simulation;
pub mod structure;
pub mod substrate;
pub mod sweep;
pub mod validation;
