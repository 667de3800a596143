//! Which vector paths the step takes: one [`Backend`] value, handed to the
//! solvers when they are built.
//!
//! Where the CPU has AVX-512, the [`Kernel`]s (one now: the FFT's
//! 64-point columns with the fluid step's in-place projection) take
//! hand-vectorised paths that do the same operations in the same order as
//! the portable code (and `rustfft`'s own kernels), so a run's numbers do
//! not depend on the backend: `tests/simd_paths.rs` runs both in one
//! process and compares the states bit for bit. [`Backend::from_env`] (the
//! default of every solver) turns on every kernel the CPU has, unless the
//! environment variable [`NO_AVX512_ENV`] is set; a [`Backend`] with single
//! kernels off is how `bench` measures what each one gains.

/// The name of the environment variable that turns the AVX-512 paths off.
pub const NO_AVX512_ENV: &str = "BIOFILM_IB_NO_AVX512";

/// The hand-vectorised kernels, each beside the portable code it must equal.
///
/// One remains: of the five measured in one process (docs/PERFORMANCE.md,
/// "Vector kernels"), the four-row 128-point row transforms, the cosine
/// weights eight points at a time, the interpolation and the advection
/// rows each saved under 3 % of a step (0.4–1.8 % in the longest runs) and
/// were dropped with their 380 lines of intrinsics; the portable code they
/// had to equal bit for bit remains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// The 64-point column transforms of the FFT on strided rows, and with
    /// them the in-place layout of the fluid step whose projection works
    /// on two rows of modes at a time (`numerics::fft`, `numerics::fluid`;
    /// grids with ny = 64 and nx a multiple of 8): about a fifth of a step
    /// at 128×64.
    InPlaceColumns64,
}

impl Kernel {
    /// Every kernel.
    pub const ALL: [Kernel; 1] = [Kernel::InPlaceColumns64];

    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::InPlaceColumns64 => "FFT columns of 64 + in-place projection",
        }
    }

    /// Whether the kernel has work on an `nx × ny` grid.
    pub fn applies(self, nx: usize, ny: usize) -> bool {
        match self {
            Kernel::InPlaceColumns64 => ny == 64 && nx.is_multiple_of(8),
        }
    }

    fn bit(self) -> u8 {
        1 << (self as u8)
    }
}

/// Which kernels take their AVX-512 path: a set of [`Kernel`]s, never one
/// the CPU lacks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Backend {
    on: u8,
}

impl Backend {
    /// The portable code everywhere.
    pub const PORTABLE: Backend = Backend { on: 0 };

    /// Every kernel this CPU can run (none without AVX-512).
    pub fn avx512() -> Backend {
        if detected() {
            Kernel::ALL
                .iter()
                .fold(Backend::PORTABLE, |b, &k| Backend { on: b.on | k.bit() })
        } else {
            Backend::PORTABLE
        }
    }

    /// The default: [`Backend::avx512`], or [`Backend::PORTABLE`] where
    /// [`NO_AVX512_ENV`] is set. Read once per process.
    pub fn from_env() -> Backend {
        static B: std::sync::OnceLock<Backend> = std::sync::OnceLock::new();
        *B.get_or_init(|| {
            if std::env::var_os(NO_AVX512_ENV).is_some() {
                Backend::PORTABLE
            } else {
                Backend::avx512()
            }
        })
    }

    /// This backend with `k` on the portable path.
    pub fn without(self, k: Kernel) -> Backend {
        Backend {
            on: self.on & !k.bit(),
        }
    }

    /// Whether `k` takes its AVX-512 path.
    pub fn uses(self, k: Kernel) -> bool {
        self.on & k.bit() != 0
    }

    /// Whether any kernel takes its AVX-512 path.
    pub fn any(self) -> bool {
        self.on != 0
    }

    /// "portable", "AVX-512", or the kernels on.
    pub fn describe(self) -> String {
        if self == Backend::PORTABLE {
            "portable".into()
        } else if self == Backend::avx512() {
            "AVX-512".into()
        } else {
            Kernel::ALL
                .iter()
                .filter(|k| self.uses(**k))
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        }
    }
}

impl Default for Backend {
    fn default() -> Self {
        Backend::from_env()
    }
}

/// Whether the default backend uses any AVX-512 path
/// (`Backend::from_env().any()`).
pub fn avx512() -> bool {
    Backend::from_env().any()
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
