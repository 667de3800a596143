//! Whether two sets of runs differ by more than their seeds do: the
//! two-sided permutation test of the Mann–Whitney rank-sum statistic
//! (Mann & Whitney 1947; as a permutation test, e.g. Good, *Permutation
//! Tests*, 2nd ed., §3.5). No assumption on the outcomes' distribution,
//! which for a chaotic outcome such as Fig. 2's final flux is far from
//! normal.

use rand::seq::SliceRandom;
use rand::SeedableRng;

/// Relabellings enumerated exactly up to this many, drawn beyond it.
pub const PERMUTATIONS: usize = 20_000;

/// `U = Σ_{x∈a, y∈b} ([x < y] + ½[x = y])`: how often an `a` run lies below
/// a `b` run (0 … |a|·|b|; half of it when the two do not differ).
pub fn mann_whitney_u(a: &[f64], b: &[f64]) -> f64 {
    u_statistic(a.iter().copied(), b.iter().copied())
}

/// [`mann_whitney_u`] of two groups given as iterators.
fn u_statistic(a: impl Iterator<Item = f64>, b: impl Iterator<Item = f64> + Clone) -> f64 {
    let mut u = 0.0;
    for x in a {
        for y in b.clone() {
            if x < y {
                u += 1.0;
            } else if x == y {
                u += 0.5;
            }
        }
    }
    u
}

/// The two-sided p-value of `U` for `a` against `b`: the share of the
/// relabellings of the pooled runs into groups of `|a|` and `|b|` whose
/// `U` is at least as far from `|a|·|b|/2` as the observed one. Exact
/// (every relabelling) when there are at most [`PERMUTATIONS`], else that
/// many drawn with a fixed seed, so a report is the same every time, and
/// `(hits + 1)/(draws + 1)`.
/// `None` with an empty group or a NaN among the outcomes.
pub fn rank_sum_p(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.is_empty() || b.is_empty() || a.iter().chain(b).any(|x| x.is_nan()) {
        return None;
    }
    let (na, n) = (a.len(), a.len() + b.len());
    let centre = 0.5 * (na * b.len()) as f64;
    // A relabelling counts when its |U − centre| reaches the observed one
    // (less a rounding margin: U is a multiple of ½).
    let observed = (mann_whitney_u(a, b) - centre).abs() - 1e-9;
    let exact = binomial(n, na).is_some_and(|c| c <= PERMUTATIONS);
    let mut pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    if !exact {
        // Drawn relabellings of the sorted runs, so that the p-value does
        // not depend on the order the runs came in.
        pooled.sort_by(|x, y| x.total_cmp(y));
    }
    // U of a relabelling: the runs marked `true` as the first group.
    let u_of = |mask: &[bool]| {
        let group = |g: bool| {
            pooled
                .iter()
                .zip(mask)
                .filter(move |(_, &m)| m == g)
                .map(|(v, _)| *v)
        };
        u_statistic(group(true), group(false))
    };
    let (mut hits, mut total) = (0usize, 0usize);
    if exact {
        // Every choice of the |a| labels, in lexicographic order.
        let mut idx: Vec<usize> = (0..na).collect();
        let mut mask = vec![false; n];
        loop {
            mask.iter_mut().for_each(|m| *m = false);
            idx.iter().for_each(|&i| mask[i] = true);
            total += 1;
            hits += usize::from((u_of(&mask) - centre).abs() >= observed);
            let Some(k) = (0..na).rev().find(|&k| idx[k] < n - na + k) else {
                break;
            };
            idx[k] += 1;
            for j in k + 1..na {
                idx[j] = idx[j - 1] + 1;
            }
        }
    } else {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5eed);
        let mut mask: Vec<bool> = (0..n).map(|i| i < na).collect();
        for _ in 0..PERMUTATIONS {
            mask.shuffle(&mut rng);
            total += 1;
            hits += usize::from((u_of(&mask) - centre).abs() >= observed);
        }
    }
    // Drawn: the observed labelling counts as one more (Phipson & Smyth
    // 2010), so a p-value is never 0.
    Some(if !exact {
        (hits + 1) as f64 / (total + 1) as f64
    } else {
        hits as f64 / total as f64
    })
}

/// The median of `v` (the mean of the two middle values for an even
/// count); NaN for none.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// `C(n, k)`, `None` past `usize`.
fn binomial(n: usize, k: usize) -> Option<usize> {
    let k = k.min(n - k);
    let mut c: usize = 1;
    for i in 0..k {
        c = c.checked_mul(n - i)? / (i + 1);
    }
    Some(c)
}
