//! The numerics layer: the grid, the FFT, the fluid solver, the delta
//! kernels that spread and interpolate, the thread pool, the SIMD switch,
//! units. It knows nothing of cells.

pub mod chain;
pub mod delta;
pub mod fft;
pub mod fluid;
pub mod grid;
pub mod pool;
pub mod simd;
pub mod source;
pub mod stream;
pub mod units;
