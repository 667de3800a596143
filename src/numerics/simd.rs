//! Which vector paths the step takes.
//!
//! Where the CPU has AVX-512, the fluid step, the kernel weights and the
//! interpolation take hand-vectorised paths that do the same operations in
//! the same order as the portable code (and `rustfft`'s own kernels), so a
//! run's numbers do not depend on the path. Setting the environment
//! variable `BIOFILM_IB_NO_AVX512` (to anything) before the first step
//! keeps a process on the portable paths: the test that both give the same
//! files byte for byte uses it, and it is a way to rule these paths out.

use std::sync::OnceLock;

/// The name of the environment variable that turns the AVX-512 paths off.
pub const NO_AVX512_ENV: &str = "BIOFILM_IB_NO_AVX512";

/// Whether the AVX-512 paths are used: the CPU has AVX-512F (with the AVX,
/// AVX2 and FMA that come with it) and [`NO_AVX512_ENV`] is not set.
/// Decided once per process.
pub fn avx512() -> bool {
    static ON: OnceLock<bool> = OnceLock::new();
    *ON.get_or_init(|| detected() && std::env::var_os(NO_AVX512_ENV).is_none())
}

/// Whether the CPU has the features of the AVX-512 paths.
pub fn detected() -> bool {
    #[cfg(target_arch = "x86_64")]
    return is_x86_feature_detected!("avx512f")
        && is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("avx")
        && is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    false
}
