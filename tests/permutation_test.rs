//! `studies::stats`: the rank-sum permutation test behind `reproduce
//! --versus`'s "Outcomes over the seeds", against hand-counted exact
//! distributions and, where it draws relabellings, against full
//! enumeration.

use biofilm_ib::studies::stats::{mann_whitney_u, median, rank_sum_p, PERMUTATIONS};

/// U and the exact p-values of two three-run groups, counted by hand from
/// the 20 relabellings: U = 0 … 9 occur 1, 1, 2, 3, 3, 3, 3, 2, 1, 1 times.
#[test]
fn exact_p_values_of_three_against_three() {
    let (lo, hi) = ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
    assert_eq!(mann_whitney_u(&lo, &hi), 9.0);
    // Only U = 0 and U = 9 are as extreme: 2 of 20.
    assert_eq!(rank_sum_p(&lo, &hi), Some(0.1));
    assert_eq!(rank_sum_p(&hi, &lo), Some(0.1));
    // U = 6, |U − 4.5| = 1.5: U ≤ 3 or U ≥ 6, 14 of 20.
    let (a, b) = ([1.0, 3.0, 5.0], [2.0, 4.0, 6.0]);
    assert_eq!(mann_whitney_u(&a, &b), 6.0);
    assert_eq!(rank_sum_p(&a, &b), Some(0.7));
    // No difference at all: every relabelling is as extreme.
    assert_eq!(rank_sum_p(&[2.0, 2.0, 2.0], &[2.0, 2.0, 2.0]), Some(1.0));
    assert_eq!(rank_sum_p(&[], &[1.0]), None);
    assert_eq!(rank_sum_p(&[f64::NAN], &[1.0]), None);
}

/// All `k`-subsets of `0..n`, each as a mask (the reference).
fn subsets(n: usize, k: usize, from: usize, mask: &mut Vec<bool>, out: &mut dyn FnMut(&[bool])) {
    if k == 0 {
        out(mask);
        return;
    }
    for i in from..=n - k {
        mask[i] = true;
        subsets(n, k - 1, i + 1, mask, out);
        mask[i] = false;
    }
}

/// Nine runs against nine: 48,620 relabellings, more than
/// [`PERMUTATIONS`], so the test draws them. Its p-value is the full
/// enumeration's within four standard errors of 20,000 draws, it is the
/// same on every call, and two groups that do not overlap get a p-value
/// near the least the draws allow (2 of the 48,620 relabellings are as
/// extreme, so 20,000 draws hit them about 0.8 times).
#[test]
fn drawn_p_values_match_full_enumeration() {
    let a: Vec<f64> = (0..9).map(|i| (i as f64 * 1.7).sin() + 0.4).collect();
    let b: Vec<f64> = (0..9).map(|i| (i as f64 * 2.3 + 1.0).cos()).collect();
    let pooled: Vec<f64> = a.iter().chain(&b).copied().collect();
    let centre = 0.5 * 81.0;
    let observed = (mann_whitney_u(&a, &b) - centre).abs() - 1e-9;
    let (mut hits, mut total) = (0usize, 0usize);
    subsets(18, 9, 0, &mut vec![false; 18], &mut |m| {
        let x: Vec<f64> = pooled
            .iter()
            .zip(m)
            .filter(|(_, &t)| t)
            .map(|(v, _)| *v)
            .collect();
        let y: Vec<f64> = pooled
            .iter()
            .zip(m)
            .filter(|(_, &t)| !t)
            .map(|(v, _)| *v)
            .collect();
        total += 1;
        hits += usize::from((mann_whitney_u(&x, &y) - centre).abs() >= observed);
    });
    assert_eq!(total, 48_620);
    assert!(total > PERMUTATIONS);
    let exact = hits as f64 / total as f64;
    let drawn = rank_sum_p(&a, &b).unwrap();
    let se = (exact * (1.0 - exact) / PERMUTATIONS as f64).sqrt();
    assert!(
        (drawn - exact).abs() < 4.0 * se + 1e-4,
        "drawn {drawn} against exact {exact}"
    );
    assert!(
        exact > 0.01 && exact < 0.99,
        "a case with something to draw: {exact}"
    );
    assert_eq!(rank_sum_p(&a, &b), Some(drawn));
    let apart: Vec<f64> = b.iter().map(|x| x + 10.0).collect();
    let p = rank_sum_p(&a, &apart).unwrap();
    assert!(p <= 10.0 / (PERMUTATIONS + 1) as f64, "{p}");
    // The order of the runs does not matter.
    let mut shuffled = a.clone();
    shuffled.reverse();
    assert_eq!(rank_sum_p(&shuffled, &b), Some(drawn));
}

#[test]
fn median_of_odd_and_even_counts() {
    assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
    assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    assert!(median(&[]).is_nan());
}
