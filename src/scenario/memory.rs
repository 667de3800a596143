//! Memory a run needs, and memory the machine has: a scenario that cannot
//! fit is refused before anything is allocated.

use crate::scenario::Scenario;

/// Fixed cost of a run apart from its grid (binary, FFT plans, buffers):
/// 10 MiB.
const BASE_BYTES: u64 = 10 << 20;
/// Bytes per grid node of the fluid state and workspace (velocity, force
/// density, FFT spectra and scratch, region, kernel scratch): measured as
/// the peak resident size of `channel-flow` at 1024×512 and 2048×1024
/// (192 B/node), rounded up.
const FLUID_BYTES_PER_NODE: u64 = 200;
/// Bytes per node of the substrate field and its advection–diffusion
/// scratch (measured: 54 B/node), rounded up.
const SUBSTRATE_BYTES_PER_NODE: u64 = 56;
/// Bytes per node of a ParaView frame or picture being written (measured:
/// 34 B/node), rounded up.
const FRAME_BYTES_PER_NODE: u64 = 48;

/// The peak memory (bytes) a run of `sc` is estimated to need, from the
/// per-node costs measured above: within 10 % above the measured peak on
/// grids from 256×128 to 2048×1024.
pub fn estimate_bytes(sc: &Scenario) -> u64 {
    let nodes = sc.domain.nx as u64 * sc.domain.ny as u64;
    let frames = sc.output.vtk_interval_s.is_some()
        || sc.output.png_interval_s.is_some()
        || !sc.output.png_times_s.is_empty();
    let per_node = FLUID_BYTES_PER_NODE
        + if sc.substrate.enabled {
            SUBSTRATE_BYTES_PER_NODE
        } else {
            0
        }
        + if frames { FRAME_BYTES_PER_NODE } else { 0 };
    BASE_BYTES.saturating_add(nodes.saturating_mul(per_node))
}

/// Memory available to this process (bytes): the smaller of the kernel's
/// `MemAvailable` and the control group's limit less its usage (less the
/// page cache it could drop); `None`
/// where neither can be read (then nothing is refused).
pub fn available_bytes() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|s| s.trim().parse::<u64>().ok())
    };
    // The group's usage counts page cache the kernel can drop for us
    // (inactive file pages): not taken.
    let reclaimable = std::fs::read_to_string("/sys/fs/cgroup/memory.stat")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("inactive_file "))
                .and_then(|v| v.trim().parse::<u64>().ok())
        })
        .unwrap_or(0);
    let cgroup = match (
        read("/sys/fs/cgroup/memory.max"),
        read("/sys/fs/cgroup/memory.current"),
    ) {
        (Some(max), Some(cur)) => Some(max.saturating_sub(cur.saturating_sub(reclaimable))),
        _ => None,
    };
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// `bytes` in MiB or GiB, one decimal.
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    }
}

/// Whether a run of `sc` fits: `Err` with the estimate and what is
/// available when it does not (the environment variable
/// `BIOFILM_MEMORY_BYTES` replaces the machine's figure, e.g. for tests);
/// `Ok(Some(warning))` when it takes more than half of it.
pub fn check(sc: &Scenario) -> Result<Option<String>, String> {
    let need = estimate_bytes(sc);
    let avail = std::env::var("BIOFILM_MEMORY_BYTES")
        .ok()
        .and_then(|s| s.parse::<u64>().ok())
        .or_else(available_bytes);
    let Some(avail) = avail else {
        return Ok(None);
    };
    let grid = format!("{}×{}", sc.domain.nx, sc.domain.ny);
    if need > avail {
        Err(format!(
            "a run on the {grid} grid needs about {} and {} is available: use a coarser grid",
            human(need),
            human(avail)
        ))
    } else if need > avail / 2 {
        Ok(Some(format!(
            "a run on the {grid} grid needs about {} of the {} available: other programs may run short, and two such runs at a time cannot fit",
            human(need),
            human(avail)
        )))
    } else {
        Ok(None)
    }
}
