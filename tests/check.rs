//! The derivative checker catches what it must catch.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

mod common;

use common::Hs071;
use touchdown::nlp::check::{check_derivatives, CheckOptions};

const X: [f64; 4] = [1.3, 4.1, 3.7, 1.9];

#[test]
fn correct_derivatives_pass() {
    let report = check_derivatives(&mut Hs071::default(), &X, &CheckOptions::default()).unwrap();
    assert!(report.passed(), "{report}");
    assert_eq!(report.jacobian.compared, 8);
    assert_eq!(report.hessian.as_ref().unwrap().compared, 10);
}

#[test]
fn wrong_jacobian_entry_is_flagged_by_row_and_column() {
    let mut nlp = Hs071 { jacobian_error: 1e-3, ..Default::default() };
    let report =
        check_derivatives(&mut nlp, &X, &CheckOptions { hessian: false, ..Default::default() }).unwrap();
    assert!(!report.passed());
    assert_eq!(report.jacobian.failed, 1);
    let worst = &report.jacobian.worst[0];
    assert_eq!((worst.row, worst.col), (0, 1));
    assert_eq!(worst.row_name.as_deref(), Some("product"));
    assert_eq!(worst.col_name.as_deref(), Some("x1"));
}

#[test]
fn missing_sparsity_entry_is_flagged() {
    let mut nlp = Hs071 { drop_jacobian_entry: true, ..Default::default() };
    let report =
        check_derivatives(&mut nlp, &X, &CheckOptions { hessian: false, ..Default::default() }).unwrap();
    assert!(!report.passed());
    assert_eq!(report.jacobian.failed, 0);
    assert_eq!(report.jacobian.missing.len(), 1);
    let e = &report.jacobian.missing[0];
    assert_eq!((e.row, e.col), (1, 3));
    assert!((e.finite_difference - 2.0 * X[3]).abs() < 1e-6);
}
