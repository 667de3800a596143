//! Units: the library computes in CGS; scenario files and outputs carry µm
//! and µm/s, converted with [`UM`]. And how quantities are printed: times
//! to the precision of the time step, counts with their noun.

/// One micrometre in cm.
pub const UM: f64 = 1e-4;

/// Decimal places that resolve a multiple of `dt` (s): the fewest `d` for
/// which `dt·10^d` is a whole number (≥ 1) to a relative 1e-6, at most 15:
/// 8 for Δt = 1.25e-6 s, 7 for 1e-7 s, 0 for 2 s.
pub fn time_decimals(dt: f64) -> usize {
    if !(dt.is_finite() && dt > 0.0) {
        return 6;
    }
    (0..=15)
        .find(|&d| {
            let x = dt * 10f64.powi(d as i32);
            x.round() >= 1.0 && (x - x.round()).abs() <= 1e-6 * x
        })
        .unwrap_or(15)
}

/// A time `t` (s) printed to the precision of the time step `dt` (s),
/// trailing zeros removed: `format_time(0.15000000000000002, 1.25e-6)` is
/// `"0.15"`, `format_time(0.00125, 1.25e-6)` is `"0.00125"`.
pub fn format_time(t: f64, dt: f64) -> String {
    if !t.is_finite() {
        return t.to_string();
    }
    let s = format!("{:.*}", time_decimals(dt), t);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `n` and the noun, singular for one: `plural(1, "cell")` is `"1 cell"`.
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Steps of `dt` (s) in an interval of `seconds` (s), rounded, at least one:
/// how every periodic event of a run (rows, checkpoints, frames, link
/// updates, sensing, insertions) turns its interval into steps.
pub fn steps_every(seconds: f64, dt: f64) -> u64 {
    ((seconds / dt).round() as u64).max(1)
}
