//! When something happens in a run: a [`Schedule`] of steps, built from
//! times in seconds once, so that the loop asks `due(step)` and nothing
//! else converts seconds to steps.

use crate::numerics::units::steps_every;

/// The steps at which an output (a row, a checkpoint, a frame, a picture)
/// is due.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Schedule {
    /// Every this many steps, for each period (empty: not periodic).
    every: Vec<u64>,
    /// And at these steps, sorted, without repeats.
    at: Vec<u64>,
}

impl Schedule {
    /// Never due.
    pub fn never() -> Schedule {
        Schedule::default()
    }

    /// Every `seconds` (s) of simulated time with time step `dt` (s): every
    /// `round(seconds/Δt)` steps, at least every step.
    pub fn every(seconds: f64, dt: f64) -> Schedule {
        Schedule {
            every: vec![steps_every(seconds, dt)],
            at: Vec::new(),
        }
    }

    /// Every `seconds` if given, else never.
    pub fn every_opt(seconds: Option<f64>, dt: f64) -> Schedule {
        seconds.map_or_else(Schedule::never, |s| Schedule::every(s, dt))
    }

    /// At each of `times` (s): the nearest step to each.
    pub fn at(times: &[f64], dt: f64) -> Schedule {
        let mut at: Vec<u64> = times
            .iter()
            .map(|t| (t / dt).round().max(0.0) as u64)
            .collect();
        at.sort_unstable();
        at.dedup();
        Schedule {
            every: Vec::new(),
            at,
        }
    }

    /// Due when either is.
    pub fn or(mut self, other: Schedule) -> Schedule {
        self.every.extend(other.every);
        self.every.sort_unstable();
        self.every.dedup();
        self.at.extend(other.at);
        self.at.sort_unstable();
        self.at.dedup();
        self
    }

    /// Whether the schedule is due at `step`.
    pub fn due(&self, step: u64) -> bool {
        self.every.iter().any(|&e| step.is_multiple_of(e)) || self.at.binary_search(&step).is_ok()
    }

    /// The (shortest) period in steps, if periodic.
    pub fn period(&self) -> Option<u64> {
        self.every.first().copied()
    }

    /// Whether it is ever due.
    pub fn is_never(&self) -> bool {
        self.every.is_empty() && self.at.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_fall_on_the_nearest_steps() {
        let dt = 1.25e-6;
        let s = Schedule::every(1e-3, dt);
        assert_eq!(s.period(), Some(800));
        assert!(s.due(0) && s.due(800) && !s.due(799));
        assert_eq!(
            Schedule::every(1e-9, dt).period(),
            Some(1),
            "at least every step"
        );
        let p = Schedule::at(&[0.3, 0.0, 0.3], dt);
        assert!(p.due(0) && p.due(240_000) && !p.due(800));
        let both = Schedule::every(1e-3, dt).or(Schedule::at(&[0.0001], dt));
        assert!(both.due(80) && both.due(1600) && !both.due(81));
        assert!(Schedule::never().is_never() && !Schedule::never().due(0));
    }
}
