//! Checks of physical parameters, shared by the library and the config layer: one message
//! format, naming the parameter (its config key where it has one).

/// A parameter outside its allowed range.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[error("{name} must be {rule}, got {value}")]
pub struct InvalidParameter {
    /// The parameter's name (a config key such as `contact.area_stiffness`).
    pub name: String,
    /// What it must be ("a finite number > 0").
    pub rule: &'static str,
    /// The value given.
    pub value: f64,
}

fn check(name: &str, value: f64, ok: bool, rule: &'static str) -> Result<(), InvalidParameter> {
    if ok {
        Ok(())
    } else {
        Err(InvalidParameter {
            name: name.to_string(),
            rule,
            value,
        })
    }
}

/// `value` is finite and > 0.
pub fn positive(name: &str, value: f64) -> Result<(), InvalidParameter> {
    check(
        name,
        value,
        value.is_finite() && value > 0.0,
        "a finite number > 0",
    )
}

/// `value` is finite and ≥ 0.
pub fn non_negative(name: &str, value: f64) -> Result<(), InvalidParameter> {
    check(
        name,
        value,
        value.is_finite() && value >= 0.0,
        "a finite number ≥ 0",
    )
}

/// `value` lies in [0, 1).
pub fn fraction(name: &str, value: f64) -> Result<(), InvalidParameter> {
    check(
        name,
        value,
        (0.0..1.0).contains(&value),
        "a number in [0, 1)",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_the_parameter_and_rejects_nan() {
        for f in [positive, non_negative, fraction] {
            let e = f("test.key", f64::NAN).unwrap_err();
            assert!(e.to_string().starts_with("test.key must be"), "{e}");
        }
        assert!(positive("k", 0.0).is_err() && positive("k", 1e-300).is_ok());
        assert!(non_negative("k", 0.0).is_ok() && non_negative("k", -1e-300).is_err());
        assert!(non_negative("k", f64::INFINITY).is_err());
        assert!(fraction("k", 0.0).is_ok() && fraction("k", 1.0).is_err());
    }
}
