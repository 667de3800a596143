//! Every case of the validation registry (`studies::validation::CASES`, the
//! list `biofilm-ib validate` runs and docs/VALIDATION.md reports) passes:
//! analytic solutions, conservation laws and the paper's calibrations, each
//! with its tolerance stated in the row.
use biofilm_ib::studies::validation::CASES;

#[test]
fn every_validation_case_passes() {
    assert!(CASES.len() >= 15, "the registry holds the cases");
    let mut failed = Vec::new();
    let mut n = 0;
    for c in CASES {
        let rows = (c.run)();
        assert!(!rows.is_empty(), "{}: no rows", c.name);
        for r in rows {
            n += 1;
            if !r.pass {
                failed.push(format!(
                    "{} [{}]: expected {}, measured {}",
                    r.case, r.grid, r.expected, r.measured
                ));
            }
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {n} rows failed:\n{}",
        failed.len(),
        failed.join("\n")
    );
}
