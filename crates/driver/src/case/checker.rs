//! How validation reports a bad value: `file: field = value: expected ...`, all of them at once.

use std::path::Path;

/// Collects validation errors as `file: field = value: expected ...`.
pub(super) struct Checker<'a> {
    pub(super) file: &'a Path,
    pub(super) errors: Vec<String>,
}

impl Checker<'_> {
    pub(super) fn fail(&mut self, field: &str, value: impl std::fmt::Display, expected: &str) {
        self.errors.push(format!("{}: {} = {}: expected {}", self.file.display(), field, value, expected));
    }
    pub(super) fn positive(&mut self, field: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.fail(field, v, "a positive finite number");
        }
    }
    pub(super) fn finite(&mut self, field: &str, v: f64) {
        if !v.is_finite() {
            self.fail(field, v, "a finite number");
        }
    }
    pub(super) fn finite3(&mut self, field: &str, v: [f64; 3]) {
        if !v.iter().all(|x| x.is_finite()) {
            self.fail(field, format!("{v:?}"), "three finite numbers");
        }
    }
    pub(super) fn angle(&mut self, field: &str, degrees: f64) {
        if !(degrees.is_finite() && (0.0..90.0).contains(&degrees)) {
            self.fail(field, degrees, "an angle in degrees in [0, 90)");
        }
    }
}
